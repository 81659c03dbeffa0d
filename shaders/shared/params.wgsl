// Shared declarations of every stage. Keep in sync with `SimParams`, `MaterialParams` and
// `Clock` in src/model.rs (a test checks sizes and offsets against naga's layout).

//#include soil_material.wgsl

// Threads per workgroup of the per-particle and per-cell stages: a pipeline constant, set from
// gpu::GpuContext::workgroup_size (the dispatch sizes follow it).
override WG: u32 = 64u;

// The scene's switches as pipeline-overridable constants, each the `SimParams` field of the same
// name (set per pipeline by gpu::scene_constants; keep in sync): the compiler then drops the
// branches a scene never takes, and the registers they held (the density loop's renormalised
// continuity kept 18 sums live in every scene: a quarter of that stage on lavapipe).
override COUPLED: bool = false;
override UNSATURATED: bool = false;
override DENSITY_GRADIENT: bool = false;
override RENORMALISED_CONTINUITY: bool = false;
override SUMMATION_DENSITY: bool = false;
const INACTIVE: u32 = 0x80000000u;
const MATERIAL_MASK: u32 = 0xffu;
const PHASE_SHIFT: u32 = 8u;
const NO_PARTICLE: u32 = 0xffffffffu;
const PHASE_WALL: u32 = 0u;
const PHASE_WATER: u32 = 1u;
const PHASE_AIR: u32 = 2u;
const PHASE_SOIL: u32 = 3u;
const EOS_TAIT: u32 = 0u;
const EOS_LINEAR: u32 = 1u;
const EOS_ADIABATIC: u32 = 2u;
const MATERIAL_FIXED: u32 = 1u;
// Time-step candidate of inert particles (keep in sync with DT_NONE in src/cpu/integrate.rs).
const DT_NONE: f32 = 3.0e38;

struct Material {
    rho0: f32,          // reference density [kg/m³]
    sound_speed: f32,   // c [m/s]
    tait_b: f32,        // B = ρ0 c²/γ [Pa] (Tait γ = 7, adiabatic γ = 1.4)
    alpha: f32,         // artificial viscosity α [-]
    phase: u32,
    eos: u32,
    flags: u32,         // MATERIAL_FIXED
    drag_scale: f32,    // fluids: ρ_w g μ/μ_w [kg/(m²·s²)], the Darcy drag's scale
}

struct Params {
    gravity: vec4<f32>,      // [m/s²]
    grid_extent: vec4<f32>,  // [m]
    grid_dims: vec4<u32>,    // nx, ny, nz, n_cells
    groups: vec4<u32>,       // dispatch sizes along x: particles, cells + 1, scan blocks, 1
    groups_y: vec4<u32>,     // ... and along y, when x alone would exceed the adapter's limit
    n_particles: u32,
    dim: u32,
    kernel_kind: u32,
    wall_slip: u32,          // 0 free slip, 1 no slip
    h: f32,                  // smoothing length [m]
    support: f32,            // 2h [m]
    cell_size: f32,          // [m]
    kernel_sigma: f32,       // σ_d [m^-dim]
    cfl: f32,
    eta2: f32,               // 0.01 h² [m²]
    density_diffusion: f32,  // δ [-]
    particle_volume: f32,    // dp^dim [m^dim]
    speed_limit: f32,        // [m/s]
    density_ratio_lo: f32,
    density_ratio_hi: f32,
    dt_max: f32,             // [s]
    cell_reach: u32,         // neighbour loops visit ±cell_reach cells
    walled_faces: u32,       // bit 2a (2a+1): min (max) face of axis a has walls
    spacing: f32,            // dp [m]
    n_blocks: u32,           // scan blocks
    coupled: u32,            // 1: soil and water share the domain
    unit: f32,               // exactly 1.0: keeps Kahan sums from being optimised away
    unsaturated: u32,        // 1: air and soil share the domain (saturation, air drag)
    density_gradient: u32,   // 1: δ-SPH removes the linear part (Antuono), 0: the hydrostatic part
    renormalised_continuity: u32, // 1: the continuity's divergence through B⁻¹∇W (fluid_density)
    drag_surface_share: u32, // 1: the drag along the soil's surface on free fluid takes its share
    wall_contact: f32,       // wall contact distance r0 [m], 0 without it
    summation_density: u32,  // 1: the water's partial density is its kernel sum (fluid_density)
    inv_h: f32,              // 1/h [m^-1], divided on the host as the CPU engine divides it
    pad_inv_h_0: u32,
    pad_inv_h_1: u32,
    pad_inv_h_2: u32,
    domain_lo: vec4<f32>,    // domain box relative to the grid origin [m]
    domain_hi: vec4<f32>,
    period: vec4<f32>,       // per axis: the period [m] of a periodic axis, 0 otherwise
    cell_inv: vec4<f32>,     // per axis: cells per metre of a periodic axis, 0 otherwise
    materials: array<Material, 8>,
    soil: array<SoilMaterial, 8>,
}

struct Clock {
    elapsed: f32,            // time since frame start [s]
    dt: f32,                 // step being taken [s]; 0 once the frame is done
    frame_end: f32,             // frame length [s]
    dt_cfl: f32,             // CFL step of the last reduction [s]
    step: u32,
    bad_id: atomic<u32>,     // smallest id that failed the watchdog
    bad_step: u32,
    bad_elapsed: f32,        // time into the frame when the watchdog fired [s]
    elapsed_lo: f32,         // Kahan compensation of elapsed [s]
}

@group(0) @binding(0) var<uniform> params: Params;

// The flat invocation index of a (possibly 2-D) dispatch of WG-wide workgroups.
fn flat_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG;
}

fn material_of(info: vec2<u32>) -> Material {
    return params.materials[info.y & MATERIAL_MASK];
}

fn phase_bits(info: vec2<u32>) -> u32 {
    return (info.y >> PHASE_SHIFT) & 7u;
}

fn is_active(info: vec2<u32>) -> bool {
    return (info.y & INACTIVE) == 0u;
}

fn is_fluid(phase: u32) -> bool {
    return phase == PHASE_WATER || phase == PHASE_AIR;
}
