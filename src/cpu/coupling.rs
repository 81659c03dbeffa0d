//! Soil–water coupling (DESIGN §2.2–2.3): the CPU twins of `shaders/fluid_porosity.wgsl` and
//! `shaders/drag.wgsl`. The pore-pressure force on the skeleton lives in `soil::soil_forces`,
//! the porosity's use in the fluid stages in `fluid.rs`.
//!
//! Water particles carry the partial density ρ̄ = n ρ_w (mass per mixture volume) in `vel.w`;
//! their true density is ρ̄/φ with φ the porosity around them, and their pressure follows from the
//! true density. Soil particles carry ρ̄_s = (1 − n) ρ_g.

use super::grid::{dot3, dot_in, for_each_neighbour_of, pair_vector_in, phases};
use super::{Params, Real, State, V4};
use crate::cpu::fluid::{is_fluid, WALLS_AND_FLUIDS};
use crate::model::{phase_bits, INACTIVE, MATERIAL_FIXED, MATERIAL_MASK};
pub use crate::physics::{
    porosity_from_sums, CHI_GAIN, OPEN_SPACE_MIN, PORE_WATER_SHARE, POROSITY_MIN,
};
use crate::physics::{PHASE_AIR, PHASE_SOIL, PHASE_WALL, PHASE_WATER};
use rayon::prelude::*;

/// Porosity of a soil particle from its density, n = 1 − ρ̄_s/ρ_g (0 for a dry soil).
#[inline]
pub fn soil_porosity<R: Real>(grain_density: R, rho: R) -> R {
    if grain_density > R::zero() {
        R::one() - rho / grain_density
    } else {
        R::zero()
    }
}

/// Porosity seen by each particle. Fluid: φ_i = 1 − χ_i (1 − n̄_i), where
/// 1 − n̄_i = Σ_soil (m_j/ρ_g,j) W_ij / Σ_soil V_j W_ij is the Shepard average of the soil's solid
/// fraction (exactly the soil's 1 − n inside uniform soil, whatever the offset between the two
/// layers' lattices — a kernel sum would carry a ~1 % lattice error, which the water's stiffness
/// turns into tens of kPa), and χ_i = min(1, CHI_GAIN Σ_soil V_j W / occupied) the presence of
/// soil, over the occupied part of the kernel (see [`porosity_from_sums`]): 1 inside it, beside
/// walls and at its surface against vacuum, falling to 0 over a kernel width into free water.
/// Clamped to [POROSITY_MIN, 1]. Soil: n = 1 − ρ̄/ρ_g. Walls: 1 (not porous; the fluid loops
/// divide by it).
///
/// Where air shares the soil (`unsaturated`), also the water saturation of fluid and soil
/// particles, S_w = Σ_water V_j W_ij / Σ_fluid V_j W_ij (0 where no fluid is near; walls 1):
/// each fluid particle is all water or all air, and S_w is the water's share of the pore space
/// around i. A fluid particle's sums leave itself out: its own kernel weight biased it (water
/// in sand at S_w = 0.521 saw 0.574, air 0.463); one with no fluid around keeps its own phase.
/// The drag reads it (relative permeability, at the pair's `upwind_saturation`).
///
/// The density loop (`fluid::fluid_density`) gathers these sums beside its own and writes φ
/// and S_w for the rest of the step, but the neighbours' φ it reads itself (in the density
/// diffusion and the walls' pressure) must exist before it: those are the last step's,
/// extrapolated over the step, φ + dt·φ̇ (`pres.w` and `pres.z` of a fluid particle, kept by
/// `fluid::fluid_pressure`). This pass, which only a frame's first step runs
/// (`Pass::frame_start_only`), makes them anew at the step's positions, φ with a rate of 0:
/// the host may have filled, reset or removed particles since the last step.
pub fn fluid_porosity<R: Real>(p: &Params<R>, s: &mut State<R>) {
    if p.pair_components == 2 {
        fluid_porosity_in::<R, 2>(p, s)
    } else {
        fluid_porosity_in::<R, 3>(p, s)
    }
}

/// [`fluid_porosity`] over the first `D` components of its pair vectors: in 2-D the third is zero
/// throughout and its terms add exact zeros.
fn fluid_porosity_in<R: Real, const D: usize>(p: &Params<R>, s: &mut State<R>) {
    let out: Vec<Option<R>> = (0..s.pos.len())
        .into_par_iter()
        .map(|i| {
            let info = s.info[i];
            let active_fluid = info[1] & INACTIVE == 0 && is_fluid(phase_bits(info[1]));
            active_fluid.then(|| porosity_walk_in::<R, D>(p, s, i).0)
        })
        .collect();
    for (pres, phi) in s.pres.iter_mut().zip(out) {
        if let Some(phi) = phi {
            pres[2] = R::zero();
            pres[3] = phi;
        }
    }
}

/// The porosity and water saturation (φ, S_w) of active particle `i` ([`fluid_porosity`]) by a
/// walk of its own: for [`fluid_porosity`], and where the density loop does not walk the
/// particle's neighbours itself (a soil particle beside air, equal-mass water).
pub(crate) fn porosity_walk_in<R: Real, const D: usize>(
    p: &Params<R>,
    s: &State<R>,
    i: usize,
) -> (R, R) {
    let phase = phase_bits(s.info[i][1]);
    if phase == PHASE_WALL {
        return (R::one(), R::one());
    }
    let s2 = p.support * p.support;
    let mut sums = PorositySums::default();
    let add = |sums: &mut PorositySums<R>, j: usize| {
        let r = pair_vector_in::<R, D>(p, &s.pos[i], &s.pos[j]);
        let r2 = dot_in::<R, D>(r, r);
        if r2 < s2 {
            sums.add(p, s, i, j, r2);
        }
    };
    if phase == PHASE_SOIL && !p.unsaturated {
        return sums.porosity_and_saturation(p, s, i);
    }
    // The soil first, apart: a fluid particle with none within its support has φ = 1 whatever
    // the rest (`porosity_from_sums`), and in a saturated scene needs no other sum, which spares
    // the free water (a river, a pond) its kernel sums. Each sum takes only its own phase's
    // terms, in the list's order, so the two walks sum to the bit what one would.
    for_each_neighbour_of(p, s, i, phases(&[PHASE_SOIL]), |j| add(&mut sums, j));
    if sums.needs_others(p) {
        for_each_neighbour_of(p, s, i, WALLS_AND_FLUIDS, |j| add(&mut sums, j));
    }
    sums.porosity_and_saturation(p, s, i)
}

/// The kernel sums around particle i that its porosity and saturation come from
/// ([`fluid_porosity`]), each of one phase's neighbours.
#[derive(Default, Clone, Copy)]
pub(crate) struct PorositySums<R> {
    /// Σ_soil (m_j/ρ_g,j) W and Σ_soil V_j W.
    solid: R,
    soil: R,
    /// Σ V_j W over the fluid, over its water, and i's own term.
    fluid: R,
    water: R,
    own: R,
    /// Σ_wall V_j W.
    wall: R,
}

impl<R: Real> PorositySums<R> {
    /// Neighbour `j` of `i` at squared distance `r2` (within the support; `j == i` too).
    #[inline(always)]
    pub(crate) fn add(&mut self, p: &Params<R>, s: &State<R>, i: usize, j: usize, r2: R) {
        let phase_j = phase_bits(s.info[j][1]);
        if phase_j == PHASE_SOIL {
            let rg = p.soil[(s.info[j][1] & MATERIAL_MASK) as usize].grain_density;
            if rg > R::zero() {
                let w = p.kernel.w(r2.sqrt());
                self.solid = self.solid + s.pos[j][3] / rg * w;
                self.soil = self.soil + s.pos[j][3] / s.vel[j][3] * w;
            }
        } else if phase_j == PHASE_WALL {
            self.wall = self.wall + s.pos[j][3] / s.vel[j][3] * p.kernel.w(r2.sqrt());
        } else if is_fluid(phase_j) {
            let vw = s.pos[j][3] / s.vel[j][3] * p.kernel.w(r2.sqrt());
            self.fluid = self.fluid + vw;
            if phase_j == PHASE_WATER {
                self.water = self.water + vw;
            }
            if j == i {
                self.own = vw;
            }
        }
    }

    /// Whether the sums need the walls' and the fluid's terms once the soil's are in: where
    /// air shares the soil (the saturation), or where soil is near.
    #[inline(always)]
    pub(crate) fn needs_others(&self, p: &Params<R>) -> bool {
        p.unsaturated || self.soil > R::zero()
    }

    /// (φ, S_w) of active particle `i` from its sums: a soil particle's porosity from its own
    /// density, its saturation kept outside unsaturated scenes; a fluid particle's from the
    /// sums, S_w = 1 outside unsaturated scenes.
    pub(crate) fn porosity_and_saturation(&self, p: &Params<R>, s: &State<R>, i: usize) -> (R, R) {
        let z = R::zero();
        let info = s.info[i];
        let phase = phase_bits(info[1]);
        if phase == PHASE_WALL {
            return (R::one(), R::one());
        }
        let is_soil = phase == PHASE_SOIL;
        let PorositySums {
            solid,
            soil,
            fluid,
            water,
            own,
            wall,
        } = *self;
        let sat = if !p.unsaturated {
            if is_soil {
                s.saturation[i]
            } else {
                R::one()
            }
        } else if is_soil {
            if fluid > z {
                water / fluid
            } else {
                z
            }
        } else {
            // A fluid particle: the saturation of the fluid around it, itself left out.
            let is_water = phase == PHASE_WATER;
            let (f, w) = (fluid - own, if is_water { water - own } else { water });
            if f > z {
                w / f
            } else if is_water {
                R::one()
            } else {
                z
            }
        };
        if is_soil {
            let m = &p.soil[(info[1] & MATERIAL_MASK) as usize];
            (soil_porosity(m.grain_density, s.vel[i][3]), sat)
        } else {
            (
                porosity_from_sums(solid, soil, fluid, wall, p.summation_density),
                sat,
            )
        }
    }
}

/// Smallest phase saturation the drag divides by (keep in sync with `SATURATION_MIN` in
/// soil.wgsl): a lone water particle in dry soil (or air in wet) drags at most 1/SATURATION_MIN
/// times the saturated coefficient, which the exact relaxation integrates like any other.
pub const SATURATION_MIN: f64 = 1e-3;

/// Drag coefficient of a soil–fluid pair [kg/(m³·s)], per unit volume of the fluid particle.
/// Per unit mixture volume the drag of phase α is K_α (v_α − v_s), K_α = (n S_α)² μ_α/(κ k_r(S_α))
/// (DESIGN §2.2) with the relative permeability k_r = S_α³ (Brooks–Corey/Irmay with residual
/// saturation 0: the cubic law) and κ = k μ_w/(ρ_w g), i.e. K_α = n² drag_scale/(k S_α). A fluid
/// particle is all water or all air and fills the pores of its own site, so the particles of
/// phase α make up S_α of the mixture: per particle volume the coefficient is K_α/S_α =
/// n² drag_scale/(k max(S_α, S_min)²), and a soil particle, which sees all the fluid around it,
/// averages it over its fluid neighbours by volume (Σ_α S_α K_α/S_α = Σ_α K_α), so that both
/// sides of the exchange carry K_α per mixture volume. A water particle then falls through air
/// at Darcy's q = k S_w³ (seepage speed k S_w²/n), checked by `tests/air.rs`. S_α = S_w for
/// water, 1 − S_w for air. Saturated scenes (no air): K = n² ρ_w g/k.
#[inline]
pub fn drag_coefficient<R: Real>(
    unsaturated: bool,
    n: R,
    drag_scale: R,
    conductivity: R,
    fluid_phase: u32,
    water_saturation: R,
) -> R {
    let k_sat = n * n * drag_scale / conductivity;
    if !unsaturated {
        return k_sat;
    }
    let s_alpha = if fluid_phase == PHASE_WATER {
        water_saturation
    } else {
        R::one() - water_saturation
    };
    let s = s_alpha.max(R::lit(SATURATION_MIN));
    k_sat / (s * s)
}

/// The water saturation of a soil–fluid pair's coefficient: of the saturation the soil particle
/// sees and the one around the fluid particle (itself left out), the one where the pair's phase
/// is the more mobile. Why: a wetting front is a shock in saturation that the kernel smears over
/// 2h. A water particle at the front has dry soil ahead, whose S_w is near 0, and with the
/// soil's S_w alone its coefficient grows as 1/S_w²: water ponded on sand whose pores hold air
/// did not enter at all in 0.6 s (Green–Ampt: 6 cm), though the air could leave through the
/// open bottom. The fluid's own side is the front's upstream state, as in the upstream mobility
/// weighting of reservoir simulators. In uniform saturation the two agree (the fluid particle
/// left out of its own sum, which biased water's S_w up from 0.521 to 0.574).
#[inline]
pub fn upwind_saturation<R: Real>(fluid_phase: u32, soil_sat: R, fluid_sat: R) -> R {
    if fluid_phase == PHASE_WATER {
        soil_sat.max(fluid_sat)
    } else {
        soil_sat.min(fluid_sat)
    }
}

/// The share of the Darcy drag that acts on a fluid particle's motion along the soil's surface:
/// (1 − φ_f)/(1 − n) within [0, 1], φ_f the porosity the particle sees and n the soil's — 1
/// inside the soil (φ_f = n there exactly, by the Shepard form of [`fluid_porosity`]), falling
/// to 0 over the porosity ramp of the surface. The drag on its motion across the surface (along
/// Σ_soil V ∇W) stays whole. Why: a free-water particle within a kernel's reach of the soil took
/// the soil's full coefficient (the pair average is normalised by the soil around it), so a
/// river over a slope or a crest was held like pore water and could not overtop; but the drag
/// across the surface damps the free water over it, and the verified results need it (a share
/// on the whole drag put Terzaghi at 2.85 % of u0 and threw the coarse submerged column off by
/// 145 %, docs/VERIFICATION.md). The soil side keeps the whole coefficient. The case key
/// `simulation.drag_surface_share = false` turns it off; `cases/surface_slide_2d.toml` checks it
/// against free water sliding along a fixed bed.
#[inline]
pub fn surface_share<R: Real>(phi_f: R, n: R) -> R {
    if n >= R::one() {
        return R::one();
    }
    ((R::one() - phi_f) / (R::one() - n))
        .max(R::zero())
        .min(R::one())
}

/// (1 − e^{−x})/x, by its series where x is small (f32 would cancel).
#[inline]
pub fn relax_factor<R: Real>(x: R) -> R {
    if x < R::lit(1e-3) {
        R::one() - x * (R::lit(0.5) - x / R::lit(6.0))
    } else {
        (R::one() - (-x).exp()) / x
    }
}

/// Darcy drag, integrated exactly over the coming half step h = dt/2 (DESIGN §2.3: semi-implicit,
/// stable for any permeability). Per unit mixture volume the drag on the skeleton is
/// f = K (v_w − v_s), K = n² ρ_w g/k (`G_STANDARD`), n the soil's porosity — Darcy's law
/// q = n (v_w − v_s) = −k ∇h in steady flow. For particle i of one layer, the other layer around
/// it gives ρ̄_o = Σ m_j W, its velocity v̄_o and non-drag acceleration ā_o (mass-weighted) and
/// K̄ (the pairs' K, mass-weighted). The two-phase system then relaxes exactly:
/// the relative velocity Δ = v_i − v̄_o obeys dΔ/dt = F − Δ/τ, F = a_i − ā_o,
/// 1/τ = K̄ (1/ρ̄_i + 1/ρ̄_o), while the mixture velocity moves with the mixture acceleration. The
/// kick's acceleration is then
/// a_eff = a_m + w_o (1 − e^{−h/τ})/h (F τ − Δ),  a_m = (ρ̄_i a_i + ρ̄_o ā_o)/(ρ̄_i + ρ̄_o),
/// w_o = ρ̄_o/(ρ̄_i + ρ̄_o): for k → ∞ the plain a_i, for k → 0 the layers move as one (undrained)
/// with their relative velocity at its terminal value F τ. A fixed soil acts as infinitely heavy.
/// Particles without the other layer around keep a_eff = a.
///
/// This is the drag before the step's second kick, and before the first kick of a frame's
/// first step. It also leaves the other layer around each particle, as the next step's first
/// kick will find it, in `drag_velocity`, `drag_acceleration` and `drag_surface`
/// ([`DragSums`]): the next step's first drag ([`drag_from_sums`]) then walks no neighbours.
pub fn drag<R: Real>(p: &Params<R>, s: &mut State<R>) {
    if p.pair_components == 2 {
        drag_in::<R, 2>(p, s)
    } else {
        drag_in::<R, 3>(p, s)
    }
}

/// [`drag`] over the first `D` components of its pair vectors: in 2-D the third is zero
/// throughout and its terms add exact zeros.
fn drag_in<R: Real, const D: usize>(p: &Params<R>, s: &mut State<R>) {
    let out: Vec<(V4<R>, DragSums<R>)> = (0..s.pos.len())
        .into_par_iter()
        .map(|i| {
            let mut gather = DragGather::new(s, i);
            if matches!(drag_applies(p, s.info[i]), DragApplies::Relaxes) {
                let s2 = p.support * p.support;
                for_each_neighbour_of(p, s, i, gather.other_layer(), |j| {
                    let r = pair_vector_in::<R, D>(p, &s.pos[i], &s.pos[j]);
                    let r2 = dot_in::<R, D>(r, r);
                    if r2 < s2 {
                        gather.add(p, s, i, j, r, r2);
                    }
                });
            }
            gather.drag(p, s, i, s.acc[i], s.porosity[i])
        })
        .collect();
    s.acc_eff = out.iter().map(|x| x.0).collect();
    s.drag_velocity = out.iter().map(|x| x.1.velocity).collect();
    s.drag_acceleration = out.iter().map(|x| x.1.acceleration).collect();
    s.drag_surface = out.iter().map(|x| x.1.surface).collect();
}

/// Write what a force loop's drag ([`DragGather::drag`]) gave the particles whose thread it
/// is (`Some`): their drag-integrated acceleration and the sums kept for the next step's first
/// drag. The other rows are another loop's.
pub fn write_drag<R: Real>(
    s: &mut State<R>,
    out: impl Iterator<Item = Option<(V4<R>, DragSums<R>)>>,
) {
    for (i, o) in out.enumerate() {
        if let Some((a_eff, sums)) = o {
            s.acc_eff[i] = a_eff;
            s.drag_velocity[i] = sums.velocity;
            s.drag_acceleration[i] = sums.acceleration;
            s.drag_surface[i] = sums.surface;
        }
    }
}

/// The first drag of a step after a frame's first (see [`drag`] for the closed form): the other
/// layer around each particle from the last step's second drag ([`DragSums`]), not from its
/// neighbours. Between that drag and this one the particles have not moved and the forces are
/// the same; only the second kick has changed velocities and densities. Particle i's own velocity
/// and density are read anew; the other layer's velocity was moved by its kick with the local
/// mixture's acceleration (see [`DragSums::after_kick`]). The one neighbour walk of the
/// drag per step is then the second drag's; measured against the exact sums in
/// docs/PHYSICS.md ("The drag's neighbour sums, once a step").
pub fn drag_from_sums<R: Real>(p: &Params<R>, s: &mut State<R>) {
    let h = s.clock.dt * R::lit(0.5);
    let out: Vec<V4<R>> = (0..s.pos.len())
        .into_par_iter()
        .map(|i| {
            let a_i = s.acc[i];
            match drag_applies(p, s.info[i]) {
                DragApplies::Keeps => return a_i,
                DragApplies::Zero => return [R::zero(); 4],
                DragApplies::Relaxes => {}
            }
            let sums = DragSums {
                velocity: s.drag_velocity[i],
                acceleration: s.drag_acceleration[i],
                surface: s.drag_surface[i],
            };
            match sums.layer() {
                None => a_i,
                Some(layer) => drag_relaxed_acceleration(s, i, a_i, h, &layer),
            }
        })
        .collect();
    s.acc_eff = out;
}

/// What the drag does to a particle before any sum (twin: `drag_applies` in
/// shaders/shared/drag.wgsl).
enum DragApplies {
    /// Inactive, or a wall: a_eff = a.
    Keeps,
    /// A fixed material: at rest.
    Zero,
    /// Soil or fluid: the closed form.
    Relaxes,
}

fn drag_applies<R: Real>(p: &Params<R>, info: [u32; 2]) -> DragApplies {
    let phase = phase_bits(info[1]);
    if info[1] & INACTIVE != 0 || (phase != PHASE_SOIL && !is_fluid(phase)) {
        DragApplies::Keeps
    } else if p.materials[(info[1] & MATERIAL_MASK) as usize].flags & MATERIAL_FIXED != 0 {
        DragApplies::Zero
    } else {
        DragApplies::Relaxes
    }
}

/// The other layer around a particle as the drag's closed form uses it.
struct Layer<R> {
    /// Infinitely heavy and at rest (a fixed soil among the neighbours).
    fixed: bool,
    /// ρ̄_o [kg/m³], K̄ [kg/(m³ s)], v̄_o [m/s], ā_o [m/s²].
    rho: R,
    k_bar: R,
    velocity: [R; 3],
    acceleration: [R; 3],
    /// Around a fluid particle: the unit normal into the soil and the share of the drag along
    /// the surface ([`surface_share`]); 1 elsewhere.
    normal: [R; 3],
    share: R,
}

/// The other layer around particle i as the second drag of a step leaves it for the next
/// step's first (keep in sync with shaders/shared/drag.wgsl's `drag_sums_*`): three vec4 per
/// particle, zero where the drag leaves a_eff = a.
#[derive(Clone, Copy, Debug)]
pub struct DragSums<R> {
    /// (v̄_o after the second kick [m/s], ρ̄_o [kg/m³]; −1: a fixed layer, 0: no layer).
    pub velocity: V4<R>,
    /// (ā_o [m/s²], K̄ [kg/(m³ s)]).
    pub acceleration: V4<R>,
    /// (unit normal into the soil, the share of the drag along the surface).
    pub surface: V4<R>,
}

impl<R: Real> DragSums<R> {
    /// No layer: the drag leaves a_eff = a.
    pub fn none() -> Self {
        let z = [R::zero(); 4];
        DragSums {
            velocity: z,
            acceleration: z,
            surface: z,
        }
    }

    /// The layer around particle i after the kick of `h` [s]: its mean velocity moved by the
    /// exact two-body solution of [`drag`] seen from the layer's side, a_eff,o = a_m − w_i f
    /// (F − Δ/τ) (F = a_i − ā_o, Δ = v_i − v̄_o, a_m = a_i − (1 − w_i) F), with the layer at the
    /// partial density its particles carry, ρ̂_o = Σ m_j W ρ̄_j / Σ m_j W, in w_i = ρ̄_i/(ρ̄_i + ρ̂_o)
    /// and 1/τ = K̄ (1/ρ̄_i + 1/ρ̂_o). Why ρ̂_o and not the kernel sum ρ̄_o = Σ m_j W of i's own
    /// drag: each neighbour j relaxes at its own partial density, and at a layer's edge the
    /// kernel sum around i is cut short. With ρ̄_o (the two-body prediction
    /// ā_o + (ρ̄_i/ρ̄_o)(a_i − a_eff,i) of 593dac7) a sparse layer around i followed i alone: 8 %
    /// off at the saturated levee's phreatic line, 0.09 % with ρ̂_o
    /// (`coupling::the_kept_drag_sums_give_the_summed_drag_cpu` measures both). In a uniform
    /// mixture the two agree and the move is exact.
    fn after_kick(
        s: &State<R>,
        i: usize,
        a_i: V4<R>,
        sums: &OtherLayer<R>,
        h: R,
        layer: &Layer<R>,
    ) -> Self {
        let z = R::zero();
        let mut velocity = [z, z, z, layer.rho];
        if layer.fixed {
            velocity[3] = -R::one();
        } else {
            let rho_i = s.vel[i][3];
            let rho_o = sums.carried / sums.rho;
            let w_i = rho_i / (rho_i + rho_o);
            let inv_tau = layer.k_bar * (R::one() / rho_i + R::one() / rho_o);
            let f = relax_factor(h * inv_tau);
            for a in 0..3 {
                let force = a_i[a] - layer.acceleration[a];
                let delta = s.vel[i][a] - layer.velocity[a];
                let a_m = a_i[a] - (R::one() - w_i) * force;
                let a_eff_o = a_m - w_i * f * (force - delta * inv_tau);
                velocity[a] = layer.velocity[a] + h * a_eff_o;
            }
        }
        let [ax, ay, az] = layer.acceleration;
        let [nx, ny, nz] = layer.normal;
        DragSums {
            velocity,
            acceleration: [ax, ay, az, layer.k_bar],
            surface: [nx, ny, nz, layer.share],
        }
    }

    /// The layer these sums describe (None: no layer, a_eff = a).
    fn layer(&self) -> Option<Layer<R>> {
        let (v, a, n) = (self.velocity, self.acceleration, self.surface);
        if v[3] == R::zero() {
            return None;
        }
        Some(Layer {
            fixed: v[3] < R::zero(),
            rho: v[3],
            k_bar: a[3],
            velocity: [v[0], v[1], v[2]],
            acceleration: [a[0], a[1], a[2]],
            normal: [n[0], n[1], n[2]],
            share: n[3],
        })
    }
}

/// The other layer around particle i, as the drag sees it (kernel-weighted sums over the soil
/// around a fluid particle, or the fluid around a soil particle); all zero before the sums.
#[derive(Default)]
struct OtherLayer<R> {
    /// ρ̄_o = Σ m_j W [kg/m³].
    rho: R,
    /// Σ (m_j W, or its volume m_j W/ρ_j around soil) K_pair, and the weights' sum: K̄ is their
    /// ratio [kg/(m³ s)].
    k_sum: R,
    weight: R,
    /// Σ m_j W v_j and Σ m_j W a_j (divided by ρ̄_o: the layer's velocity and acceleration).
    momentum: [R; 3],
    force: [R; 3],
    /// A fixed soil among the neighbours: the layer is infinitely heavy and at rest.
    fixed: bool,
    /// Around a fluid particle: Σ_soil V_j ∇W_ij (the direction into the soil) and the weighted
    /// sum of the soil's porosity (over `weight`: the porosity n around it).
    into_soil: [R; 3],
    porosity_sum: R,
    /// Σ m_j W ρ_j: over `rho`, the partial density the layer's particles carry (mass-weighted),
    /// for the layer's move over the kick (`DragSums::after_kick`).
    carried: R,
}

/// The drag's neighbour sums of one particle, gathered pair by pair: in [`drag`]'s own walk (a
/// frame's first step), and in the force loops of the other steps (`fluid::fluid_forces_drag`,
/// `soil::soil_forces_drag`), which walk the same neighbours for their own sums. Twin:
/// `DragGather` in shaders/shared/drag_gather.wgsl.
///
/// In a force loop the other layer's acceleration a_j is what its own force loop last wrote:
/// the soil's, read by the fluid's loop (which runs first), is the step before's (carried
/// through the reorder by `soil::reorder_soil`); the fluid's, read by the soil's loop, is this
/// step's. Measured against the drag summed after both loops in docs/BENCHMARKS.md ("The drag
/// in the force loops").
pub struct DragGather<R> {
    is_soil: bool,
    phase: u32,
    mat_i: usize,
    o: OtherLayer<R>,
}

impl<R: Real> DragGather<R> {
    pub fn new(s: &State<R>, i: usize) -> Self {
        let info = s.info[i];
        let phase = phase_bits(info[1]);
        DragGather {
            is_soil: phase == PHASE_SOIL,
            phase,
            mat_i: (info[1] & MATERIAL_MASK) as usize,
            o: OtherLayer::default(),
        }
    }

    /// The phases of the other layer (a [`phases`] set).
    pub fn other_layer(&self) -> u32 {
        if self.is_soil {
            phases(&[PHASE_WATER, PHASE_AIR])
        } else {
            phases(&[PHASE_SOIL])
        }
    }

    /// Add neighbour j at pair vector `r` (|r|² = `r2`, within the support) if it is of the
    /// other layer.
    #[inline(always)]
    pub fn add(&mut self, p: &Params<R>, s: &State<R>, i: usize, j: usize, r: [R; 3], r2: R) {
        let z = R::zero();
        let (is_soil, o) = (self.is_soil, &mut self.o);
        let ij = s.info[j];
        let phase_j = phase_bits(ij[1]);
        let other = if is_soil {
            is_fluid(phase_j)
        } else {
            phase_j == PHASE_SOIL
        };
        if !other {
            return;
        }
        let mat_j = (ij[1] & MATERIAL_MASK) as usize;
        // The pair's coefficient, from the soil of the pair and the fluid's phase and
        // viscosity, at the upwind saturation of the pair (`upwind_saturation`).
        let (soil_mat, soil_rho, fluid_mat, fluid_phase, sat) = if is_soil {
            let sat = upwind_saturation(phase_j, s.saturation[i], s.saturation[j]);
            (self.mat_i, s.vel[i][3], mat_j, phase_j, sat)
        } else {
            let sat = upwind_saturation(self.phase, s.saturation[j], s.saturation[i]);
            (mat_j, s.vel[j][3], self.mat_i, self.phase, sat)
        };
        let sm = &p.soil[soil_mat];
        if sm.conductivity <= z {
            return;
        }
        let n = soil_porosity(sm.grain_density, soil_rho);
        let k_pair = drag_coefficient(
            p.unsaturated,
            n,
            p.materials[fluid_mat].drag_scale,
            sm.conductivity,
            fluid_phase,
            sat,
        );
        let w = p.kernel.w(r2.sqrt());
        let mw = s.pos[j][3] * w;
        o.rho = o.rho + mw;
        o.carried = o.carried + mw * s.vel[j][3];
        // A soil particle averages its fluid neighbours' coefficients by volume: each phase α
        // fills S_α of the pores around it (see drag_coefficient).
        let kw = if is_soil { mw / s.vel[j][3] } else { mw };
        o.k_sum = o.k_sum + kw * k_pair;
        o.weight = o.weight + kw;
        if !is_soil {
            o.porosity_sum = o.porosity_sum + kw * n;
            let fv = p.kernel.grad_factor(r2.sqrt()) * s.pos[j][3] / s.vel[j][3];
            for a in 0..3 {
                o.into_soil[a] = o.into_soil[a] + fv * r[a];
            }
        }
        for a in 0..3 {
            o.momentum[a] = o.momentum[a] + mw * s.vel[j][a];
            o.force[a] = o.force[a] + mw * s.acc[j][a];
        }
        if p.materials[mat_j].flags & MATERIAL_FIXED != 0 {
            o.fixed = true;
        }
    }

    /// Particle i's drag-integrated acceleration over the coming half step, for its
    /// acceleration without the drag `a_i` [m/s²] and the porosity `phi_i` it sees (read of a
    /// fluid particle), and the sums it keeps for the next step's first drag ([`DragSums`]).
    pub fn drag(
        &self,
        p: &Params<R>,
        s: &State<R>,
        i: usize,
        a_i: V4<R>,
        phi_i: R,
    ) -> (V4<R>, DragSums<R>) {
        match drag_applies(p, s.info[i]) {
            DragApplies::Keeps => return (a_i, DragSums::none()),
            DragApplies::Zero => return ([R::zero(); 4], DragSums::none()),
            DragApplies::Relaxes => {}
        }
        let o = &self.o;
        if o.rho <= R::zero() || o.k_sum <= R::zero() {
            return (a_i, DragSums::none());
        }
        let h = s.clock.dt * R::lit(0.5);
        let layer = o.layer(p, self.is_soil, phi_i);
        let a_eff = drag_relaxed_acceleration(s, i, a_i, h, &layer);
        (a_eff, DragSums::after_kick(s, i, a_i, o, h, &layer))
    }
}

impl<R: Real> OtherLayer<R> {
    /// What the sums say of the layer around particle i (`rho` and `k_sum` positive): a soil
    /// particle, or a fluid one that sees the porosity `phi_i`.
    fn layer(&self, p: &Params<R>, is_soil: bool, phi_i: R) -> Layer<R> {
        let z = R::zero();
        let (rho_o, vol_o) = (self.rho, self.weight);
        let share = if is_soil || !p.drag_surface_share {
            R::one()
        } else {
            surface_share(phi_i, self.porosity_sum / vol_o)
        };
        let mut normal = [z; 3];
        if share < R::one() {
            let gm = dot3(self.into_soil, self.into_soil).sqrt();
            if gm > z {
                normal = self.into_soil.map(|x| x / gm);
            }
        }
        let (mut velocity, mut acceleration) = ([z; 3], [z; 3]);
        if !self.fixed {
            velocity = self.momentum.map(|x| x / rho_o);
            acceleration = self.force.map(|x| x / rho_o);
        }
        Layer {
            fixed: self.fixed,
            rho: rho_o,
            k_bar: self.k_sum / vol_o,
            velocity,
            acceleration,
            normal,
            share,
        }
    }
}

/// Particle i's acceleration with the drag of the `other` layer integrated exactly over the half
/// step `h` [s] (the closed form of [`drag`]'s comment; along the soil's surface with the share
/// of [`surface_share`]), `a_i` its acceleration without the drag.
fn drag_relaxed_acceleration<R: Real>(
    s: &State<R>,
    i: usize,
    a_i: V4<R>,
    h: R,
    other: &Layer<R>,
) -> V4<R> {
    let z = R::zero();
    let rho_i = s.vel[i][3];
    // A fixed layer: infinitely heavy, at rest.
    let (inv_o, w_o) = if other.fixed {
        (z, R::one())
    } else {
        (R::one() / other.rho, other.rho / (rho_i + other.rho))
    };
    let inv_tau = other.k_bar * (R::one() / rho_i + inv_o);
    let f = relax_factor(h * inv_tau);
    let mut delta = [z; 3];
    let mut force = [z; 3];
    for a in 0..3 {
        delta[a] = s.vel[i][a] - other.velocity[a];
        force[a] = a_i[a] - other.acceleration[a];
    }
    let share = other.share;
    let mut out = [z; 4];
    if share >= R::one() {
        for a in 0..3 {
            let a_m = a_i[a] - w_o * force[a];
            // w_o (1 − e^{−h/τ})/h (Fτ − Δ) = w_o f (F − Δ/τ), finite as τ → 0.
            out[a] = a_m + w_o * f * (force[a] - delta[a] * inv_tau);
        }
        return out;
    }
    // Across the soil's surface (along its normal) the drag acts in full; along it with the
    // share of the soil's presence at the particle.
    let nh = other.normal;
    let inv_tau_t = inv_tau * share;
    let f_t = relax_factor(h * inv_tau_t);
    let (d_n, f_n) = (dot3(delta, nh), dot3(force, nh));
    for a in 0..3 {
        let a_m = a_i[a] - w_o * force[a];
        let (dn, fnr) = (d_n * nh[a], f_n * nh[a]);
        out[a] = a_m
            + w_o * f * (fnr - dn * inv_tau)
            + w_o * f_t * ((force[a] - fnr) - (delta[a] - dn) * inv_tau_t);
    }
    out
}
