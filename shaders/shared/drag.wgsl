// The drag's closed form, shared by the two drag stages. Twin: cpu::coupling (Layer, DragSums,
// drag_relaxed_acceleration). Needs soil.wgsl (relax_factor).

// What the drag does to a particle before any sum (twin: cpu::coupling::drag_applies): keeps its
// acceleration (inactive, or a wall), zeroes it (a fixed material), or relaxes it.
const DRAG_KEEPS: u32 = 0u;
const DRAG_ZERO: u32 = 1u;
const DRAG_RELAXES: u32 = 2u;

fn drag_applies(inf: vec2<u32>) -> u32 {
    let phase = phase_bits(inf);
    if !is_active(inf) || (phase != PHASE_SOIL && !is_fluid(phase)) { return DRAG_KEEPS; }
    if (params.materials[inf.y & MATERIAL_MASK].flags & MATERIAL_FIXED) != 0u { return DRAG_ZERO; }
    return DRAG_RELAXES;
}

// The other layer around a particle (twin: cpu::coupling::Layer).
struct Layer {
    fixed: bool,
    rho: f32,           // ρ̄_o [kg/m³]
    k_bar: f32,         // K̄ [kg/(m³ s)]
    velocity: vec3<f32>,     // v̄_o [m/s]
    acceleration: vec3<f32>, // ā_o [m/s²]
    normal: vec3<f32>,  // unit normal into the soil (fluid particles at its surface)
    share: f32,         // the drag's share along the surface (1 elsewhere)
}

// Particle i's acceleration with the drag of `o` integrated exactly over the half step h [s]
// (the closed form of cpu::coupling::drag's comment). Twin: cpu::coupling::drag_relaxed_acceleration.
fn drag_relaxed_acceleration(a_i: vec3<f32>, v_i: vec3<f32>, rho_i: f32, h: f32, o: Layer) -> vec3<f32> {
    var inv_o = 1.0 / o.rho;
    var w_o = o.rho / (rho_i + o.rho);
    if o.fixed {
        inv_o = 0.0;
        w_o = 1.0;
    }
    let inv_tau = o.k_bar * (1.0 / rho_i + inv_o);
    let f = relax_factor(h * inv_tau);
    let delta = v_i - o.velocity;
    let force = a_i - o.acceleration;
    let a_m = a_i - w_o * force;
    if o.share >= 1.0 {
        return a_m + w_o * f * (force - delta * inv_tau);
    }
    // Whole across the soil's surface, the share along it.
    let nh = o.normal;
    let inv_tau_t = inv_tau * o.share;
    let f_t = relax_factor(h * inv_tau_t);
    let dn = dot(delta, nh) * nh;
    let fnr = dot(force, nh) * nh;
    return a_m + w_o * f * (fnr - dn * inv_tau) + w_o * f_t * ((force - fnr) - (delta - dn) * inv_tau_t);
}

// The layer the second drag left in the three vec4 of a particle's drag sums (None: velocity.w
// = 0). Twin: cpu::coupling::DragSums::layer.
fn layer_from_sums(velocity: vec4<f32>, acceleration: vec4<f32>, surface: vec4<f32>) -> Layer {
    return Layer(velocity.w < 0.0, velocity.w, acceleration.w, velocity.xyz, acceleration.xyz, surface.xyz, surface.w);
}
