// Keep in sync with SoilMaterialParams in src/model.rs and SoilParams in src/cpu/soil.rs.
struct SoilMaterial {
    bulk: f32,              // K [Pa]
    shear: f32,             // G [Pa]
    alpha_phi: f32,         // α_φ [-]
    k_c: f32,               // k_c [Pa]
    alpha_psi: f32,         // α_ψ [-]
    elastic_only: u32,
    artificial_stress: f32, // ε [-]
    damping: f32,           // ζ [1/s]
    grain_density: f32,     // ρ_g [kg/m³] (0: dry)
    conductivity: f32,      // k [m/s] (0: impermeable)
    mu_s: f32,              // μ(I): μs [-]
    mu_2: f32,              // μ(I): μ2 [-]
    inertial_i0: f32,       // μ(I): I0 [-]
    inertial_scale: f32,    // μ(I): d √ρ_g (0: rate-independent)
    pad0: u32,
    pad1: u32,
}
