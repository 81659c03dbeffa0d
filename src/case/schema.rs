//! The case file schema (TOML). Every key, its unit and its default is documented in
//! `docs/CASES.md`; keep the two in step.

use crate::kernel::KernelKind;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    pub simulation: Simulation,
    pub domain: Domain,
    pub materials: BTreeMap<String, Material>,
    #[serde(default)]
    pub bodies: Vec<Body>,
    #[serde(default)]
    pub probes: Vec<Probe>,
    #[serde(default)]
    pub output: Output,
    /// A level-controlled reservoir (optional).
    #[serde(default)]
    pub reservoir: Option<Reservoir>,
    /// Level boundaries that remove the water above their level (a tailwater, a drain).
    #[serde(default)]
    pub drains: Vec<Drain>,
    /// The analysis phases, in order (optional; without them the run is one stage to
    /// `simulation.end_time`).
    #[serde(default)]
    pub stages: Vec<Stage>,
}

/// A level boundary that removes: at the end of every frame, the free water inside `zone`
/// above the level h(t) is taken out of the domain (deactivated) and counted in run.json's
/// `drains` (not in `deactivated`). A tailwater held at h2, a drain at the landside toe.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drain {
    /// A name for run.json [-].
    pub name: String,
    /// The box the level is held in [m]; free of soil.
    pub zone: BoxShape,
    /// The level h(t): [[t, h], …] as the reservoir's (t [s] strictly increasing, h [m]).
    pub level: Vec<Vec<f64>>,
}

/// One phase of a staged analysis. Keys left out keep the previous stage's value (the first
/// stage's: the case's own).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    /// The stage's name, in run.json and the log [-].
    pub name: String,
    /// "held": every soil skeleton is held in place (no soil stress or soil force pass runs);
    /// "free": the skeleton moves (soils the case marks `fixed` stay held).
    #[serde(default)]
    pub skeleton: Option<SkeletonMode>,
    /// The reservoir's level table for this stage, times from the stage's start [[s, m], …].
    #[serde(default)]
    pub level: Option<Vec<Vec<f64>>>,
    /// A factor on every soil's hydraulic conductivity k [-], > 0 (relative to the case's k).
    #[serde(default)]
    pub conductivity_scale: Option<f64>,
    /// Gravity in this stage [m/s²].
    #[serde(default)]
    pub gravity: Option<Vec<f64>>,
    /// The stage ends after this long [s] (a whole number of frame intervals).
    #[serde(default)]
    pub duration: Option<f64>,
    /// The stage ends at steady seepage.
    #[serde(default)]
    pub steady: Option<Steady>,
    /// "steady_seepage": at the stage's start the pore water takes the steady seepage of the
    /// reservoir's level then (src/seepage.rs), as a phase of a staged analysis takes the
    /// groundwater flow of its water level. Default: the pore water goes on as it is.
    #[serde(default)]
    pub pore_water: Option<PoreWaterStart>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoreWaterStart {
    SteadySeepage,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SkeletonMode {
    Held,
    Free,
}

/// Steady seepage: over each of the last two windows, the discharge Q (the water mass leaving
/// through open faces and drains per second) and the pore water stored in the soil (the area
/// under the phreatic line × n ρ_w) change by less than `tolerance`, relative.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Steady {
    /// The window W [s] (a whole number of frame intervals, ≥ 1).
    pub window: f64,
    /// Relative tolerance [-], in (0, 1).
    pub tolerance: f64,
    /// The stage fails if it is not steady after this long [s].
    pub max_duration: f64,
}

/// A level-controlled reservoir (DESIGN §2.5): at the end of every control period
/// (`simulation.control_interval`, by default the frame interval), the columns of `zone` whose
/// water surface lies below the prescribed level h(t) are filled up to it from a pool of
/// particles held inactive since the start (a step rise happens at the first control time after
/// it).
/// With `remove_above` it also takes out the water above its level (a two-way level boundary).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reservoir {
    /// The fluid material that fills it (a water material).
    pub material: String,
    /// The box whose lattice columns are kept filled [m]; free of soil.
    pub zone: BoxShape,
    /// The level h(t): [[t, h], …] with t [s] strictly increasing and h [m] the vertical
    /// coordinate of the surface, linear between points and constant beyond the ends.
    pub level: Vec<Vec<f64>>,
    /// Particles held in reserve [-], > 0.
    pub pool: u64,
    /// Also remove the free water above h(t) in the zone, counted in run.json's
    /// `reservoir.removed`. Default false.
    #[serde(default)]
    pub remove_above: bool,
}
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// 2 or 3. The vertical axis is the last one (y in 2-D, z in 3-D).
    pub dim: u32,
    /// Initial particle spacing dp [m].
    pub spacing: f64,
    /// Smoothing length over spacing, h/dp [-]. Default 1.3.
    #[serde(default = "default_h_over_spacing")]
    pub h_over_spacing: f64,
    /// Smoothing kernel. Default cubic_spline.
    #[serde(default)]
    pub kernel: KernelKind,
    /// Simulated time at which the run ends [s].
    pub end_time: f64,
    /// Simulated time between output frames [s].
    pub frame_interval: f64,
    /// Period of the host's controls (the reservoir's fill, the drains, the vent) [s]: a whole
    /// fraction of `frame_interval`. Default: `frame_interval`.
    #[serde(default)]
    pub control_interval: Option<f64>,
    /// Write the checkpoint every this many frames [frames], ≥ 1, and at the run's end, on a
    /// stop request and on a breakdown (the last complete frame's). Default: by the measured
    /// cost of a write, at most a twentieth of the wall time.
    #[serde(default)]
    pub checkpoint_every: Option<u32>,
    /// Courant number C in dt = C·min(h/(c+|v|), √(h/|a|)) [-]. Default 0.2.
    #[serde(default = "default_cfl")]
    pub cfl: f64,
    /// Gravity [m/s²], one component per axis. Default: −9.81 along the last axis.
    #[serde(default)]
    pub gravity: Option<Vec<f64>>,
    /// δ-SPH density diffusion coefficient δ [-] (Molteni & Colagrossi 2009). 0 turns the
    /// effect off. Default 0.1.
    #[serde(default = "default_density_diffusion")]
    pub density_diffusion: f64,
    /// What the density diffusion leaves alone. Default `antuono`.
    #[serde(default)]
    pub density_diffusion_scheme: DensityDiffusionScheme,
    /// The continuity's velocity divergence through the renormalised kernel gradient B⁻¹∇W
    /// (exact for any linear velocity, whatever the neighbourhood). Default: true where soil
    /// and a fluid share the domain and some soil starts with empty pores (water entering them
    /// throws the pond out within 0.1 s without it), false otherwise.
    #[serde(default)]
    pub renormalised_continuity: Option<bool>,
    /// Scale the Darcy drag on a free-fluid particle's motion along the soil's surface by the
    /// soil's presence there, (1 − φ_f)/(1 − n) (`surface_share` in src/cpu/coupling.rs), so
    /// that free water slides over soil rather than being held like pore water. Default true;
    /// false gives every fluid particle in the porosity ramp the whole drag, in every direction.
    #[serde(default = "default_true")]
    pub drag_surface_share: bool,
    /// Push a fluid particle back from a wall particle nearer than `physics::WALL_CONTACT`
    /// spacings (zero at rest). Default true; false leaves the wall to its Adami pressure alone.
    #[serde(default = "default_true")]
    pub wall_contact: bool,
    /// Every water particle carries the pore water's mass n ρ0 dp^dim: free water fills a
    /// lattice of spacing dp·n^(1/dim) (pore water keeps the soil's lattice), and the water's
    /// partial density is its kernel sum (summation density), so that a particle crossing the
    /// soil's surface takes the volume the porosity there gives it (issue 28). Default false.
    #[serde(default)]
    pub equal_mass_water: bool,
}

/// The part of the density field the δ-SPH term must not diffuse.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DensityDiffusionScheme {
    /// Antuono et al. (2010): any linear field, through a renormalised density gradient (one
    /// more neighbour pass). Diffuses only the noise, so a smooth pore pressure keeps its
    /// decay (Terzaghi's consolidation).
    #[default]
    Antuono,
    /// Fourtakas et al. (2019): the hydrostatic density alone. Cheaper, but diffuses any smooth
    /// non-hydrostatic field with a diffusivity of order δ h c.
    Fourtakas,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum WallSlip {
    /// Walls exert no tangential (viscous) force on the fluid.
    #[default]
    FreeSlip,
    /// Fluid velocity is mirrored in the wall (Adami et al. 2012), so the wall drags the fluid.
    NoSlip,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner of the domain [m].
    pub min: Vec<f64>,
    /// Upper corner of the domain [m].
    pub max: Vec<f64>,
    /// Faces lined with fixed wall particles: "x-", "x+", "y-", "y+", "z-", "z+".
    #[serde(default)]
    pub walls: Vec<String>,
    /// Tangential condition of fluid on walls: "free_slip" (default) or "no_slip".
    #[serde(default)]
    pub wall_slip: WallSlip,
    /// Number of wall particle layers. Default: enough to cover the kernel support, ⌈2h/dp⌉.
    #[serde(default)]
    pub wall_layers: Option<u32>,
    /// Periodic axes, e.g. ["x"]: a particle leaving one face enters through the opposite one
    /// and neighbours see across it. Such an axis has no walls.
    #[serde(default)]
    pub periodic: Vec<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhaseName {
    Water,
    Air,
    Soil,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EosKind {
    /// Tait: p = B((ρ/ρ0)^7 − 1), B = ρ0 c²/7.
    #[default]
    Tait,
    /// Linear: p = c² (ρ − ρ0).
    Linear,
    /// Adiabatic gas: p = B((ρ/ρ0)^γ − 1), γ = 1.4, B = ρ0 c²/γ. With c the true sound speed
    /// (343 m/s for air at 20 °C) B is the atmospheric pressure and p the gauge pressure of air
    /// compressed isentropically from its reference state. The default for air.
    Adiabatic,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// "water", "air" or "soil".
    pub phase: PhaseName,
    /// Reference (intrinsic) density ρ0 [kg/m³].
    pub density: f64,
    /// Numerical sound speed c [m/s] of the weakly compressible fluid. Rule of thumb: ≥ 10×
    /// the largest flow speed, e.g. 10·√(2 g H).
    #[serde(default)]
    pub sound_speed: Option<f64>,
    /// Equation of state: "tait" (default for water), "linear" or "adiabatic" (default for air).
    #[serde(default)]
    pub equation_of_state: Option<EosKind>,
    /// Fluid: dynamic viscosity μ [Pa·s]. It enters the Darcy drag through the soil (the
    /// intrinsic permeability is κ = k μ_w/(ρ_w g), with k and μ_w those of the scene's water);
    /// the fluids' own momentum uses the artificial viscosity. Default 1.0e-3 for water,
    /// 1.8e-5 for air.
    #[serde(default)]
    pub viscosity: Option<f64>,
    /// Monaghan artificial viscosity α [-]. Default 0.1.
    #[serde(default = "default_alpha")]
    pub artificial_viscosity: f64,
    /// Soil: Young's modulus E [Pa].
    #[serde(default)]
    pub young_modulus: Option<f64>,
    /// Soil: Poisson's ratio ν [-], in (−1, 0.5).
    #[serde(default)]
    pub poisson_ratio: Option<f64>,
    /// Soil: internal friction angle φ [degrees], in [0, 90). Give this or `tan_friction`.
    #[serde(default)]
    pub friction_angle: Option<f64>,
    /// Soil: tan φ [-] (instead of `friction_angle`).
    #[serde(default)]
    pub tan_friction: Option<f64>,
    /// Soil: cohesion c [Pa]. Default 0.
    #[serde(default)]
    pub cohesion: f64,
    /// Soil: dilatancy angle ψ [degrees], in [0, φ]. Default 0 (no plastic volume change).
    #[serde(default)]
    pub dilatancy_angle: f64,
    /// Soil: tan of the friction angle at a large inertial number, μ2 [-]: with it the soil's
    /// tan φ follows the μ(I) rheology (GDR MiDi 2004; Jop, Forterre & Pouliquen 2006),
    /// μ(I) = μs + (μ2 − μs)/(I0/I + 1), μs = tan φ, I = γ̇ d/√(P/ρ_g). Give it with
    /// `inertial_number_i0` and `grain_diameter`; > tan φ. Default: none (a rate-independent
    /// friction).
    #[serde(default)]
    pub tan_friction_limit: Option<f64>,
    /// Soil, μ(I): the inertial number I0 [-] at which tan φ lies halfway from μs to μ2; > 0.
    #[serde(default)]
    pub inertial_number_i0: Option<f64>,
    /// Soil, μ(I): the grain diameter d [m]; > 0.
    #[serde(default)]
    pub grain_diameter: Option<f64>,
    /// Soil: elastic only (no plastic return). Default false.
    #[serde(default)]
    pub elastic: bool,
    /// Soil: artificial stress coefficient ε against the tensile instability (Gray, Monaghan &
    /// Swift 2001) [-]. Acts only where a principal stress is tensile. Default 0.3.
    #[serde(default = "default_artificial_stress")]
    pub artificial_stress: f64,
    /// Soil: velocity damping ζ [1/s], a −= ζ v, for quasi-static settling (a documented
    /// relaxation stage, not physics). Default 0.
    #[serde(default)]
    pub damping: f64,
    /// Soil: porosity n [-], in (0, 1) (or give `void_ratio`). Needed where water fills the pores.
    #[serde(default)]
    pub porosity: Option<f64>,
    /// Soil: void ratio e = n/(1 − n) [-], > 0 (instead of `porosity`).
    #[serde(default)]
    pub void_ratio: Option<f64>,
    /// Soil: hydraulic conductivity k [m/s] for water, > 0 (Darcy: q = −k ∇h).
    #[serde(default)]
    pub hydraulic_conductivity: Option<f64>,
    /// Soil: the skeleton is held in place (a permeameter's fixed column). Default false.
    #[serde(default)]
    pub fixed: bool,
    /// Air: pore air that leaves the soil joins an atmosphere at p = 0 that is not simulated.
    /// At the end of each frame an air particle more outside the soil than in (its porosity
    /// φ > (1 + n)/2, n the scene's least soil porosity) is deactivated and counted in
    /// run.json (`air_vented`). For pore air with no atmosphere over the soil. Default false.
    #[serde(default)]
    pub vent: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxShape {
    /// Lower corner [m].
    pub min: Vec<f64>,
    /// Upper corner [m].
    pub max: Vec<f64>,
}

/// A disc in 2-D, a sphere in 3-D.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleShape {
    /// Centre [m], one coordinate per axis.
    pub center: Vec<f64>,
    /// Radius [m], > 0.
    pub radius: f64,
}

/// An initial excess pore pressure p_e = amplitude · cos(2π (z − origin)/wavelength).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExcessPressure {
    /// A [Pa].
    pub amplitude: f64,
    /// λ [m], > 0.
    pub wavelength: f64,
    /// Vertical coordinate of the crest [m]. Default: the domain's lowest vertical coordinate.
    #[serde(default)]
    pub origin: Option<f64>,
}

/// A slope (embankment face) facing +x: the body fills x from the domain's lower x bound to the
/// toe, from `base` up to `base + height`, behind a face of angle `angle` rising from the toe.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlopeShape {
    /// Slope angle β from the horizontal [degrees], in (0, 90).
    pub angle: f64,
    /// Height of the slope [m].
    pub height: f64,
    /// x of the toe, where the face meets the base [m].
    pub toe: f64,
    /// Vertical coordinate of the base [m]. Default: the domain's lower bound.
    #[serde(default)]
    pub base: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// Name of a `[materials.NAME]` table.
    pub material: String,
    /// An axis-aligned box.
    #[serde(default, rename = "box")]
    pub box_shape: Option<BoxShape>,
    /// A polygon in the (x, vertical) plane, vertices [[x, z], …] [m], counter-clockwise or not.
    /// In 3-D it is extruded along y over `extrude` (default: the whole domain).
    #[serde(default)]
    pub polygon: Option<Vec<Vec<f64>>>,
    /// A disc (2-D) or sphere (3-D).
    #[serde(default)]
    pub circle: Option<CircleShape>,
    /// A slope facing +x, described by its angle (expanded into `polygon`).
    #[serde(default)]
    pub slope: Option<SlopeShape>,
    /// 3-D polygons only: [y_min, y_max] of the extrusion [m].
    #[serde(default)]
    pub extrude: Option<Vec<f64>>,
    /// Start the fluid at hydrostatic pressure below the body's top (true, default) or at
    /// rest density everywhere (false). A fluid body under another hydrostatic fluid body (an
    /// air bubble in water) starts at the pressure of the fluid column above it in each lattice
    /// column plus its own weight.
    #[serde(default = "default_true")]
    pub hydrostatic: bool,
    /// Water: an excess pressure on top of the hydrostatic one, p_e = A cos(2π (z − origin)/λ)
    /// along the vertical z. Where the water fills soil, the skeleton carries it at t = 0 as
    /// after an instant one-dimensional load: σ'_v += p_e (the total vertical stress unchanged)
    /// and σ'_h += K0 p_e (the oedometric ratio, so that the excess's dissipation leaves the
    /// skeleton unstressed).
    #[serde(default)]
    pub excess_pressure: Option<ExcessPressure>,
    /// Fluid: the share S of the body's lattice sites it takes [-], in (0, 1]; default 1. The
    /// sites are picked by a low-discrepancy pattern (even at every scale, deterministic); the
    /// others keep the fluid an earlier body put there. A water body with `saturation = S`
    /// listed after a pore-air body over the same soil starts that soil at water saturation S.
    #[serde(default)]
    pub saturation: Option<f64>,
    /// Initial velocity [m/s]. Default zero.
    #[serde(default)]
    pub velocity: Option<Vec<f64>>,
    /// Soil: start at the geostatic stress of self-weight below the body's surface, σ_v = −ρ g d
    /// at depth d, σ_h = K0 σ_v (true, default), or at zero stress (false).
    #[serde(default = "default_true")]
    pub geostatic: bool,
    /// Soil: lateral earth pressure coefficient K0 = σ_h/σ_v [-] of the geostatic start.
    /// Default ν/(1−ν) (a laterally confined elastic medium).
    #[serde(default)]
    pub k0: Option<f64>,
    /// Water, 2-D: fill the soil's pores inside the body's shape where the steady seepage of
    /// the case (src/seepage.rs: the reservoir at its level at t = 0 and the drains holding
    /// the heads, on cells of a quarter spacing) leaves them saturated, at that seepage's pore
    /// pressure ρ_w g ψ instead of the hydrostatic column; the soil under it starts at the
    /// effective stress of that pore pressure. No free water: the shape's sites outside soil
    /// stay empty. Default false.
    #[serde(default)]
    pub steady_seepage: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProbeKind {
    /// The leading edge of a phase along an axis: the largest (or smallest) coordinate of its
    /// active particles.
    Front,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    pub kind: ProbeKind,
    /// "water", "air" or "soil".
    pub phase: PhaseName,
    /// "x", "y" or "z".
    pub axis: String,
    /// "max" (default: the front moving toward +axis) or "min".
    #[serde(default = "default_max")]
    pub direction: String,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Field that colours the per-frame PNG pictures of 2-D runs ("p", "rho", "speed",
    /// "phase", "vx", "vy"), or "none". Default "p".
    #[serde(default = "default_picture_field")]
    pub picture_field: String,
    /// Width of the pictures [px]. Default 1000.
    #[serde(default = "default_picture_width")]
    pub picture_width: u32,
    /// Draw velocity arrows on the pictures. Default false.
    #[serde(default)]
    pub picture_arrows: bool,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            picture_field: default_picture_field(),
            picture_width: default_picture_width(),
            picture_arrows: false,
        }
    }
}

fn default_h_over_spacing() -> f64 {
    1.3
}
fn default_cfl() -> f64 {
    0.2
}
fn default_density_diffusion() -> f64 {
    0.1
}
fn default_alpha() -> f64 {
    0.1
}
fn default_artificial_stress() -> f64 {
    0.3
}
fn default_true() -> bool {
    true
}
fn default_max() -> String {
    "max".into()
}
fn default_picture_field() -> String {
    "p".into()
}
fn default_picture_width() -> u32 {
    1000
}
