// The soil skeleton's constitutive update: Jaumann stress rate and the Drucker–Prager return
// with a tension cut-off. The twin of src/cpu/soil.rs (same formulas, same branches; see there
// for the equations). Stress is tension-positive, [xx, yy, zz, xy, yz, zx].

//#include soil_material.wgsl

struct StressUpdate {
    stress: array<f32, 6>,
    plastic_strain: f32,
    // The trial stress passed the tension cut-off: the grains lost contact (1) or not (0).
    separated: u32,
}

// (I₁, √J₂)
fn stress_invariants(s: array<f32, 6>) -> vec2<f32> {
    let i1 = s[0] + s[1] + s[2];
    let m = i1 / 3.0;
    let dx = s[0] - m;
    let dy = s[1] - m;
    let dz = s[2] - m;
    let j2 = 0.5 * (dx * dx + dy * dy + dz * dz) + s[3] * s[3] + s[4] * s[4] + s[5] * s[5];
    return vec2<f32>(i1, sqrt(max(j2, 0.0)));
}

// The Drucker–Prager α_φ of one update: the material's, or with μ(I) that of
// μ = μs + (μ2 − μs) I/(I0 + I), I = γ̇ d √ρ_g/√P. Twin: physics::inertial_alpha_phi (why,
// there).
fn inertial_alpha_phi(m: SoilMaterial, e: array<f32, 6>, i1: f32) -> f32 {
    let pressure = -i1 / 3.0;
    if m.inertial_scale <= 0.0 || pressure <= 0.0 { return m.alpha_phi; }
    let mean = (e[0] + e[1] + e[2]) / 3.0;
    let dx = e[0] - mean;
    let dy = e[1] - mean;
    let dz = e[2] - mean;
    let dd = dx * dx + dy * dy + dz * dz + 2.0 * (e[3] * e[3] + e[4] * e[4] + e[5] * e[5]);
    let shear_rate = sqrt(2.0 * dd);
    let inertial = shear_rate * m.inertial_scale / sqrt(pressure);
    let mu = m.mu_s + (m.mu_2 - m.mu_s) * inertial / (m.inertial_i0 + inertial);
    return mu / sqrt(9.0 + 12.0 * mu * mu);
}

fn soil_stress_update(m: SoilMaterial, s: array<f32, 6>, e: array<f32, 6>, spin: vec3<f32>, dt: f32) -> StressUpdate {
    let tr = e[0] + e[1] + e[2];
    let sg = mat3x3<f32>(vec3<f32>(s[0], s[3], s[5]), vec3<f32>(s[3], s[1], s[4]), vec3<f32>(s[5], s[4], s[2]));
    let wxy = spin.x;
    let wyz = spin.y;
    let wzx = spin.z;
    // Row-major ω as in the CPU twin: w[a][b]; WGSL matrices are column-major, so build the
    // products element by element.
    var w: array<array<f32, 3>, 3>;
    w[0] = array<f32, 3>(0.0, wxy, -wzx);
    w[1] = array<f32, 3>(-wxy, 0.0, wyz);
    w[2] = array<f32, 3>(wzx, -wyz, 0.0);
    var rot: array<array<f32, 3>, 3>;
    for (var a = 0u; a < 3u; a++) {
        for (var b = 0u; b < 3u; b++) {
            var acc = 0.0;
            for (var k = 0u; k < 3u; k++) {
                acc = acc + w[a][k] * sg[b][k] - sg[k][a] * w[k][b];
            }
            rot[a][b] = acc;
        }
    }
    let lam = m.bulk - 2.0 * m.shear / 3.0;
    var t: array<f32, 6>;
    t[0] = s[0] + dt * (2.0 * m.shear * e[0] + lam * tr + rot[0][0]);
    t[1] = s[1] + dt * (2.0 * m.shear * e[1] + lam * tr + rot[1][1]);
    t[2] = s[2] + dt * (2.0 * m.shear * e[2] + lam * tr + rot[2][2]);
    t[3] = s[3] + dt * (2.0 * m.shear * e[3] + rot[0][1]);
    t[4] = s[4] + dt * (2.0 * m.shear * e[4] + rot[1][2]);
    t[5] = s[5] + dt * (2.0 * m.shear * e[5] + rot[0][2]);
    if m.elastic_only != 0u {
        return StressUpdate(t, 0.0, 0u);
    }
    let inv = stress_invariants(t);
    var i1 = inv.x;
    let sj2 = inv.y;
    // The friction of this update: the material's, or μ(I)'s at this strain rate.
    let alpha_phi = inertial_alpha_phi(m, e, i1);
    var apex = 3.4e38;
    if alpha_phi > 0.0 { apex = m.k_c / alpha_phi; }
    let separated = alpha_phi > 0.0 && i1 > apex;
    if separated {
        let shift = (i1 - apex) / 3.0;
        t[0] = t[0] - shift;
        t[1] = t[1] - shift;
        t[2] = t[2] - shift;
        i1 = apex;
    }
    let f = alpha_phi * i1 + sj2 - m.k_c;
    if f <= 0.0 {
        return StressUpdate(t, 0.0, select(0u, 1u, separated));
    }
    let dl = f / (m.shear + 9.0 * m.bulk * alpha_phi * m.alpha_psi);
    var sj2_new = sj2 - m.shear * dl;
    var i1_new = i1 - 9.0 * m.bulk * m.alpha_psi * dl;
    var dl_used = dl;
    if sj2_new <= 0.0 || alpha_phi * i1_new + sj2_new - m.k_c > 1e-6 * (abs(m.k_c) + abs(i1_new)) {
        sj2_new = 0.0;
        if alpha_phi > 0.0 { i1_new = apex; }
        dl_used = sj2 / m.shear;
    }
    let mean_old = i1 / 3.0;
    let mean_new = i1_new / 3.0;
    var scale = 0.0;
    if sj2 > 0.0 { scale = sj2_new / sj2; }
    var out: array<f32, 6>;
    for (var k = 0u; k < 3u; k++) { out[k] = mean_new + (t[k] - mean_old) * scale; }
    for (var k = 3u; k < 6u; k++) { out[k] = t[k] * scale; }
    let eq = dl_used * sqrt(2.0 / 3.0 * (3.0 * m.alpha_psi * m.alpha_psi + 0.5));
    return StressUpdate(out, eq, select(0u, 1u, separated));
}

// Gray, Monaghan & Swift (2001) artificial stress of one particle: −ε σ'/ρ² on each tensile
// principal stress. 2-D: in-plane principal frame, (R_xx, R_yy, R_xy); 3-D: the diagonal
// approximation, (R_xx, R_yy, R_zz). Twin: cpu::soil::artificial_stress.
fn artificial_stress(dim: u32, eps: f32, s: array<f32, 6>, rho: f32) -> vec3<f32> {
    if eps <= 0.0 { return vec3<f32>(0.0); }
    let k = -eps / (rho * rho);
    if dim == 3u {
        return vec3<f32>(select(0.0, k * s[0], s[0] > 0.0), select(0.0, k * s[1], s[1] > 0.0),
                         select(0.0, k * s[2], s[2] > 0.0));
    }
    let c = 0.5 * (s[0] + s[1]);
    let d = 0.5 * (s[0] - s[1]);
    let r = sqrt(d * d + s[3] * s[3]);
    let l1 = c + r;
    let l2 = c - r;
    if l1 <= 0.0 { return vec3<f32>(0.0); }
    let th = 0.5 * atan2(2.0 * s[3], s[0] - s[1]);
    let sn = sin(th);
    let cs = cos(th);
    let r1 = select(0.0, k * l1, l1 > 0.0);
    let r2 = select(0.0, k * l2, l2 > 0.0);
    return vec3<f32>(r1 * cs * cs + r2 * sn * sn, r1 * sn * sn + r2 * cs * cs, (r1 - r2) * sn * cs);
}

fn unpack_stress(a: vec4<f32>, b: vec4<f32>) -> array<f32, 6> {
    return array<f32, 6>(a.x, a.y, a.z, a.w, b.x, b.y);
}

// Keep in sync with POROSITY_MIN, SATURATION_MIN in src/cpu/coupling.rs.
const POROSITY_MIN: f32 = 0.05;
const SATURATION_MIN: f32 = 1e-3;

// Drag coefficient of a soil–fluid pair [kg/(m³·s)], n² drag_scale/(k max(S_α, S_min)) with
// S_α the fluid's phase saturation. Twin: cpu::coupling::drag_coefficient.
fn drag_coefficient(unsaturated: bool, n: f32, drag_scale: f32, conductivity: f32, fluid_phase: u32, water_saturation: f32) -> f32 {
    let k_sat = n * n * drag_scale / conductivity;
    if !unsaturated { return k_sat; }
    var s_alpha = water_saturation;
    if fluid_phase != 1u { s_alpha = 1.0 - water_saturation; }  // 1u: PHASE_WATER
    let s = max(s_alpha, SATURATION_MIN);
    return k_sat / (s * s);
}
// The share of the drag on a fluid particle's motion along the soil's surface:
// (1 − φ_f)/(1 − n) in [0, 1] (twin: cpu::coupling::surface_share).
fn surface_share(phi_f: f32, n: f32) -> f32 {
    if n >= 1.0 { return 1.0; }
    return clamp((1.0 - phi_f) / (1.0 - n), 0.0, 1.0);
}

const CHI_GAIN: f32 = 1.25;
// Keep in sync with OPEN_SPACE_MIN and PORE_WATER_SHARE in src/cpu/coupling.rs.
const OPEN_SPACE_MIN: f32 = 0.25;
const PORE_WATER_SHARE: f32 = 0.8;

// χ: the soil's share of the occupied kernel, soil plus the fluid beyond its pore water, at
// most the open space 1 − Σ_wall V W; with `summed` (a summed partial density) the soil's
// share of the open space, without the gain. Twin: physics::porosity_from_sums (why, there).
fn porosity_from_sums(solid: f32, soil: f32, fluid: f32, wall: f32, summed: bool) -> f32 {
    if soil <= 0.0 { return 1.0; }
    let open = max(1.0 - wall, OPEN_SPACE_MIN);
    var chi: f32;
    if summed {
        chi = min(soil / open, 1.0);
    } else {
        let free = max(fluid - PORE_WATER_SHARE * soil, 0.0);
        chi = min(CHI_GAIN * soil / min(soil + free, open), 1.0);
    }
    return min(max(1.0 - chi * (solid / soil), POROSITY_MIN), 1.0);
}

fn soil_porosity(grain_density: f32, rho: f32) -> f32 {
    if grain_density > 0.0 { return 1.0 - rho / grain_density; }
    return 0.0;
}

// (1 − e^{−x})/x, by its series where x is small. Twin: cpu::coupling::relax_factor.
fn relax_factor(x: f32) -> f32 {
    if x < 1e-3 { return 1.0 - x * (0.5 - x / 6.0); }
    return (1.0 - exp(-x)) / x;
}
