//! Weakly compressible fluid: the CPU twins of `shaders/fluid_pressure.wgsl` and
//! `shaders/fluid_forces.wgsl`.

use super::coupling::{self, DragGather, DragSums};
use super::grid::{dot_in, for_each_neighbour_of, pair_vector_in, phases};
use super::soil::{SoilSlots, SoilWallGather};
use super::{MaterialR, Params, Real, State, V4};
use crate::case::geometry::ADIABATIC_GAMMA;
use crate::model::{phase_bits, EOS_ADIABATIC, EOS_TAIT, INACTIVE, MATERIAL_MASK};
use crate::physics::{PHASE_AIR, PHASE_SOIL, PHASE_WALL, PHASE_WATER};
use rayon::prelude::*;

pub use crate::physics::is_fluid;

/// The neighbours the fluid loops read: the fluids and the walls (the soil only through the
/// porosity, which the density loop sums).
pub(crate) const WALLS_AND_FLUIDS: u32 = phases(&[PHASE_WALL, PHASE_WATER, PHASE_AIR]);
const FLUIDS: u32 = phases(&[PHASE_WATER, PHASE_AIR]);

/// The walls and the phase of material `mat`: the loops over the pairs of one material (a wall
/// particle may share a fluid's material slot).
fn phases_of_own<R: Real>(p: &Params<R>, mat: u32) -> u32 {
    phases(&[PHASE_WALL, p.materials[mat as usize].phase])
}

/// A fluid particle's pressure from its true density: the equation of state, but where the
/// density is summed (`summation_density`) no tension. A kernel cut by a free surface sums too
/// little, and its pressure would pull the surface's particles apart and throw the top row off
/// (a pond over sand: −55 kPa at its surface, the row flying up at 1.9 m/s); water without
/// capillarity holds no tension anyway. Twin: fluid_pressure_eos in shaders/fluid_pressure.wgsl.
#[inline]
pub fn fluid_pressure_eos<R: Real>(p: &Params<R>, m: &MaterialR<R>, rho: R) -> R {
    let pressure = pressure_eos(m, rho);
    if p.summation_density {
        pressure.max(R::zero())
    } else {
        pressure
    }
}

/// Equation of state p(ρ) [Pa]: Tait p = B((ρ/ρ0)^7 − 1) (its 7th power by multiplication, as in
/// the shader, so the engines agree to rounding), adiabatic p = B((ρ/ρ0)^1.4 − 1), or linear.
pub fn pressure_eos<R: Real>(m: &MaterialR<R>, rho: R) -> R {
    if m.eos == EOS_TAIT {
        let x = rho / m.rho0;
        let x2 = x * x;
        let x4 = x2 * x2;
        m.tait_b * (x4 * x2 * x - R::one())
    } else if m.eos == EOS_ADIABATIC {
        let x = (rho / m.rho0).max(R::lit(1e-6));
        m.tait_b * (x.powf(R::lit(ADIABATIC_GAMMA)) - R::one())
    } else {
        m.sound_speed * m.sound_speed * (rho - m.rho0)
    }
}

/// Inverse equation of state ρ(p) [kg/m³] (used for the density of wall particles).
#[inline]
pub fn density_eos<R: Real>(m: &MaterialR<R>, p: R) -> R {
    if m.eos == EOS_TAIT {
        let base = (R::one() + p / m.tait_b).max(R::lit(1e-6));
        m.rho0 * base.powf(R::lit(1.0 / 7.0))
    } else if m.eos == EOS_ADIABATIC {
        let base = (R::one() + p / m.tait_b).max(R::lit(1e-6));
        m.rho0 * base.powf(R::lit(1.0 / ADIABATIC_GAMMA))
    } else {
        m.rho0 + p / (m.sound_speed * m.sound_speed)
    }
}

/// Gain of [`pore_pressure_share`] (keep in sync with fluid_forces.wgsl).
pub const PORE_PRESSURE_GAIN: f64 = 4.0;

/// Share β = min(1, G |φ_i − φ_j|) of the pore pressure
/// p_mid = (p_i + p_j)/2 − (ρ_i − ρ_j) g·r_ij/4 (each side's pressure carried to the pair's
/// midpoint along its own hydrostatic gradient, as the walls extrapolate theirs) in the pressure
/// of a water–air pair, against Hu & Adams' (ρ_j p_i + ρ_i p_j)/(ρ_i + ρ_j). That weighting
/// gives both sides of the pair the air's pressure: a particle's own pressure enters its
/// water–air pairs with weight ≈ 1 (air) or ≈ 0 (water) and its like pairs with ½, so an
/// overpressure pushes it from the water's side toward the air's. Where water ponds on soil
/// whose pores hold air, that direction runs down the porosity ramp of `fluid_porosity`: the push
/// lowers φ and so raises the true density ρ̄/φ (ρ̄ stays: the continuity sees a displacement
/// among fluid neighbours), an instability growing at ~7000/s. p_mid takes both pressures with
/// weight ½ (no self-push) and keeps each phase hydrostatic. β = 0 in free fluid (a bubble: both
/// φ = 1) and inside uniform soil (a water table: equal φ), where nothing changes.
#[inline]
pub fn pore_pressure_share<R: Real>(phi_i: R, phi_j: R) -> R {
    (R::lit(PORE_PRESSURE_GAIN) * (phi_i - phi_j).abs()).min(R::one())
}

/// The porosity a fluid particle sees (1 outside coupled scenes).
#[inline]
pub fn porosity<R: Real>(p: &Params<R>, s: &State<R>, i: usize) -> R {
    if p.coupled {
        s.porosity[i]
    } else {
        R::one()
    }
}

/// The true density ρ̃ = ρ̄/φ of fluid particle `k` whose partial density is `rho`: `rho` itself
/// outside coupled scenes (φ = 1, and no division per pair: x/1 = x exactly, so the results are
/// the same).
#[inline(always)]
pub fn true_density<R: Real>(p: &Params<R>, s: &State<R>, k: usize, rho: R) -> R {
    if p.coupled {
        rho / s.porosity[k]
    } else {
        rho
    }
}

/// The porosity fluid particle `k` saw at the last step, extrapolated over this one,
/// φ + dt·φ̇ (its `pres.w` and `pres.z`: [`fluid_pressure`]; a frame's first step makes φ anew
/// with a rate of 0: `coupling::fluid_porosity`), for the density loop, which makes this step's
/// beside it: an error of dt² φ̈. 1 outside coupled scenes.
#[inline(always)]
pub fn porosity_before<R: Real>(p: &Params<R>, s: &State<R>, k: usize) -> R {
    if p.coupled {
        s.pres[k][3] + s.clock.dt * s.pres[k][2]
    } else {
        R::one()
    }
}

/// The true density ρ̄/φ of fluid particle `k` whose partial density is `rho`, with the
/// porosity of [`porosity_before`]: `rho` itself outside coupled scenes (no division per pair).
#[inline(always)]
pub fn true_density_before<R: Real>(p: &Params<R>, s: &State<R>, k: usize, rho: R) -> R {
    if p.coupled {
        rho / porosity_before(p, s, k)
    } else {
        rho
    }
}

/// After the density loop: fluid particles take p from their equation of state of ρ_new/φ, and
/// keep the rate of their density over the step, (ρ_new − ρ)/dt [kg/(m³ s)], in `pres.y` for
/// the next step's walls ([`wall_pressure_in`]; 0 at dt = 0), and in coupled scenes the
/// porosity φ the density loop made and its rate over the step in `pres.w` and `pres.z`, for
/// the next density loop ([`porosity_before`]); every particle's φ goes to `porosity` (the drag
/// and the frames read it there, the loops from the gradient's w); wall particles take their density
/// ρ_w = ρ(p_w) (their own material's equation of state) into `vel.w`, so the fluid loops read it
/// like a fluid particle's, and on a free-slip wall the fluid's mean velocity along it into
/// `vel.xyz`, both from the extrapolation that `fluid_density` gathered. A pass over the
/// particles alone: it walks no neighbours. Twin: shaders/fluid_pressure.wgsl.
pub fn fluid_pressure<R: Real>(p: &Params<R>, s: &mut State<R>) {
    let dt = s.clock.dt;
    let z = R::zero();
    let free_slip = moves_in_continuity(p);
    let (info, rho_new, gradient) = (&s.info, &s.rho_new, &s.density_gradient);
    let coupled = p.coupled;
    s.pres
        .par_iter_mut()
        .zip(s.vel.par_iter_mut())
        .zip(s.porosity.par_iter_mut())
        .enumerate()
        .for_each(|(i, ((pres, vel), porosity))| {
            let info = info[i];
            if info[1] & INACTIVE != 0 {
                *pres = [z; 4];
                return;
            }
            let phi = if coupled { gradient[i][3] } else { R::one() };
            if coupled {
                *porosity = phi;
            }
            let mi = &p.materials[(info[1] & MATERIAL_MASK) as usize];
            if mi.phase == PHASE_WALL {
                vel[3] = density_eos(mi, pres[0]);
                if free_slip {
                    // The fluid's velocity along a free-slip wall, for the next continuity sum
                    // (`continuity_wall_velocity`); walls never move, so vel.xyz is free.
                    for a in 0..3 {
                        vel[a] = -pres[1 + a];
                    }
                }
                return;
            }
            // Soil keeps its artificial stress here (soil_stress), none while the skeleton is
            // held.
            if mi.phase == PHASE_SOIL {
                *pres = [z; 4];
                return;
            }
            // Pore water: the equation of state of the true density ρ̄/φ.
            let rate = |new: R, old: R| if dt > z { (new - old) / dt } else { z };
            let (phi_rate, phi_kept) = if coupled {
                (rate(phi, pres[3]), phi)
            } else {
                (z, z)
            };
            *pres = [
                fluid_pressure_eos(p, mi, rho_new[i] / phi),
                rate(rho_new[i], vel[3]),
                phi_rate,
                phi_kept,
            ];
        });
}

/// A wall particle's pressure extrapolated from the fluid around it with the body-force term,
/// p_w = (Σ p_f W + g·Σ ρ_f r_wf W)/Σ W, and the mirrored ("ghost") velocity −Σ v_f W/Σ W for
/// no-slip walls (Adami, Hu & Adams 2012, eqs. 22, 27), as (p_w, ghost velocity); zero with no
/// fluid in its support. Gathered by the wall's thread of `fluid_density`, so a step walks the
/// neighbours once less (a water-only step twice instead of three times). That loop makes the
/// fluid's new densities beside it, so the wall takes each fluid neighbour's density
/// extrapolated over the step from the rate of the last one, ρ_f + dt·ρ̇_f (ρ_f its `vel.w`,
/// ρ̇_f its `pres.y`: `fluid_pressure`), an error of dt² ρ̈, over the porosity likewise
/// extrapolated ([`porosity_before`]). With ρ_f alone the walls' pressure
/// lagged the fluid's by a step, an error of dt ∂p/∂t: after the sudden rise of
/// `cases/reservoir_2d.toml` the floor pressure's ringing moved by up to 125 Pa of its ±900 Pa
/// (half that at half the step); with the rate, by 8 Pa. Positions and velocities are the
/// step's own. Twin: wall_pressure in shaders/shared/fluid_density_loop.wgsl.
///
/// `SOIL_WALLS` (`fluid_density_soil_walls`): the same walk also gathers the wall's sums over
/// the soil ([`SoilWallGather`]), returned beside.
fn wall_pressure_in<R: Real, const D: usize, const SOIL_WALLS: bool>(
    p: &Params<R>,
    s: &State<R>,
    i: usize,
) -> (V4<R>, SoilWallGather<R>) {
    let z = R::zero();
    let s2 = p.support * p.support;
    let (mut sw, mut spw) = (z, z);
    let mut srw = [z; 3];
    let mut svw = [z; 3];
    let mut soil = SoilWallGather::default();
    let seen = if SOIL_WALLS {
        FLUIDS | SoilWallGather::<R>::seen(p)
    } else {
        FLUIDS
    };
    for_each_neighbour_of(p, s, i, seen, |j| {
        let r = pair_vector_in::<R, D>(p, &s.pos[i], &s.pos[j]);
        let r2 = dot_in::<R, D>(r, r);
        if r2 >= s2 {
            return;
        }
        if SOIL_WALLS {
            soil.add::<D>(p, s, j, r, r2);
        }
        let ij = s.info[j];
        if !is_fluid(phase_bits(ij[1])) {
            return;
        }
        let mj = &p.materials[(ij[1] & MATERIAL_MASK) as usize];
        let w = p.kernel.w(r2.sqrt());
        let rho_j = true_density_before(p, s, j, s.vel[j][3] + s.clock.dt * s.pres[j][1]);
        sw = sw + w;
        spw = spw + fluid_pressure_eos(p, mj, rho_j) * w;
        for a in 0..D {
            srw[a] = srw[a] + rho_j * r[a] * w;
            svw[a] = svw[a] + s.vel[j][a] * w;
        }
    });
    let pressure = if sw > z {
        let pw = (spw + dot_in::<R, D>(p.gravity, srw)) / sw;
        [pw, -svw[0] / sw, -svw[1] / sw, -svw[2] / sw]
    } else {
        [z; 4]
    };
    (pressure, soil)
}

/// Below this determinant of the moment matrix B (1 in a full support, ¼ at a flat free surface
/// in 2-D, ⅛ in 3-D) a particle's neighbours do not span its space, and the gradient is left
/// unrenormalised (keep in sync with shared/moments.wgsl).
pub const GRADIENT_MIN_DET: [f64; 4] = [0.0, 0.0, 1e-2, 1e-3];

/// The renormalised gradient of the fluid's true density ρ̃ = ρ̄/φ (Antuono et al. 2010) for the
/// δ-SPH term of `fluid_density`, over the pairs of one material:
/// ⟨∇ρ̃⟩_i = B_i⁻¹ Σ_j (ρ̃_j − ρ̃_i) ∇W_ij V_j,  B_i = Σ_j V_j ∇W_ij ⊗ r_ji,
/// exact for any linear field, whatever the neighbourhood (B = I inside a full support). It is
/// gathered in the force loop (`fluid_forces`) of the step before, in every scene on Antuono's
/// δ-SPH (keep in sync with fluid_forces.wgsl and `effects::step_passes`). The force loop of
/// step n visits the pairs at x_{n+1} with the densities ρ̄_{n+1} and the porosities φ(x_{n+1})
/// that step n + 1's density loop diffuses, so the gradient it gathers is that step's but for
/// the positions: x_{n+1} instead of x_{n+2}, a drift of |v| dt ≈ 0.02 h at the CFL limit
/// (and the porosity's change over that drift). A stage of its own would walk the neighbours
/// once more each step (a quarter of a water-only step, an eighth of a coupled one).
pub fn gradient_in_forces<R: Real>(p: &Params<R>) -> bool {
    p.density_gradient
}

/// The pair sums of the renormalised density gradient: B = Σ_j V_j ∇W_ij ⊗ r_ji and
/// g = Σ_j (ρ̃_j − ρ̃_i) ∇W_ij V_j, gathered by `fluid_forces` ([`gradient_in_forces`]).
/// With ∇W = f r, B = −Σ V f r ⊗ r is symmetric: its diagonal and upper triangle are summed,
/// in 2-D the plane's alone.
#[derive(Clone, Copy)]
pub struct GradientSums<R> {
    /// B_xx, B_yy, B_zz, B_xy, B_xz, B_yz.
    b: [R; 6],
    g: [R; 3],
}

impl<R: Real> Default for GradientSums<R> {
    fn default() -> Self {
        GradientSums {
            b: [R::zero(); 6],
            g: [R::zero(); 3],
        }
    }
}

impl<R: Real> GradientSums<R> {
    /// Pair i–j at r = x_i − x_j with ∇W = f r, volume V_j and d = ρ̃_j − ρ̃_i.
    #[inline]
    pub fn add(&mut self, dim: u32, f: R, r: [R; 3], vol_j: R, d: R) {
        let (b, g) = (&mut self.b, &mut self.g);
        // V ∇W; B gains −V ∇W ⊗ r (r_ji = −r).
        let gw = [f * r[0] * vol_j, f * r[1] * vol_j, f * r[2] * vol_j];
        g[0] = g[0] + d * gw[0];
        g[1] = g[1] + d * gw[1];
        b[0] = b[0] - gw[0] * r[0];
        b[1] = b[1] - gw[1] * r[1];
        b[3] = b[3] - gw[0] * r[1];
        if dim == 3 {
            g[2] = g[2] + d * gw[2];
            b[2] = b[2] - gw[2] * r[2];
            b[4] = b[4] - gw[0] * r[2];
            b[5] = b[5] - gw[1] * r[2];
        }
    }

    /// ⟨∇ρ̃⟩ = B⁻¹ g ([`solve_moments`]).
    pub fn solve(&self, dim: u32) -> [R; 3] {
        let b = &self.b;
        let m = [[b[0], b[3], b[4]], [b[3], b[1], b[5]], [b[4], b[5], b[2]]];
        solve_moments(dim, &m, self.g)
    }
}

/// x = B⁻¹ g by Cramer's rule in the particle's dimension (the shader's twin), or g itself where
/// det B < [`GRADIENT_MIN_DET`].
pub fn solve_moments<R: Real>(dim: u32, b: &[[R; 3]; 3], g: [R; 3]) -> [R; 3] {
    let z = R::zero();
    let min_det = R::lit(GRADIENT_MIN_DET[dim as usize]);
    if dim == 2 {
        let det = b[0][0] * b[1][1] - b[0][1] * b[1][0];
        if det <= min_det {
            return g;
        }
        return [
            (b[1][1] * g[0] - b[0][1] * g[1]) / det,
            (b[0][0] * g[1] - b[1][0] * g[0]) / det,
            z,
        ];
    }
    // Cofactors: B⁻¹ = adj(B)/det.
    let c00 = b[1][1] * b[2][2] - b[1][2] * b[2][1];
    let c01 = b[1][2] * b[2][0] - b[1][0] * b[2][2];
    let c02 = b[1][0] * b[2][1] - b[1][1] * b[2][0];
    let det = b[0][0] * c00 + b[0][1] * c01 + b[0][2] * c02;
    if det <= min_det {
        return g;
    }
    let c10 = b[0][2] * b[2][1] - b[0][1] * b[2][2];
    let c11 = b[0][0] * b[2][2] - b[0][2] * b[2][0];
    let c12 = b[0][1] * b[2][0] - b[0][0] * b[2][1];
    let c20 = b[0][1] * b[1][2] - b[0][2] * b[1][1];
    let c21 = b[0][2] * b[1][0] - b[0][0] * b[1][2];
    let c22 = b[0][0] * b[1][1] - b[0][1] * b[1][0];
    // (B⁻¹)_ac = C_ca / det.
    [
        (c00 * g[0] + c10 * g[1] + c20 * g[2]) / det,
        (c01 * g[0] + c11 * g[1] + c21 * g[2]) / det,
        (c02 * g[0] + c12 * g[1] + c22 * g[2]) / det,
    ]
}

/// Whether free-slip walls move with the fluid in the continuity: not where walls are no-slip,
/// and not in coupled scenes. There, in the U-tube of cases/critical_gradient_2d.toml, a water
/// particle went through the floor at 1.17 s on both engines with it (the flow turns along the
/// floor under fixed gravel; not understood; f5ca496), so coupled scenes keep their walls at rest
/// in the sum (keep in sync with fluid_pressure.wgsl and fluid_density.wgsl).
pub fn moves_in_continuity<R: Real>(p: &Params<R>) -> bool {
    !p.no_slip && !p.coupled
}

/// The velocity of wall particle j in fluid particle i's continuity sum: at rest on a no-slip
/// wall and in coupled scenes ([`moves_in_continuity`]); on a free-slip wall the fluid's
/// velocity along it (`v_fluid`, the Shepard mean of the fluid around j that the last
/// `fluid_pressure` stored in j's `vel.xyz`) and none across it (across every face it lies
/// beyond: corners). Why: at rest in that sum, a free-slip floor under
/// a stream of speed u turns the wall lattice into a density forcing at u/dp
/// (Σ_walls V_j u·∇W_ij is periodic in x/dp), which rings the layer above; at its quarter-wave
/// resonance c/4H = u/dp the floor pressure swung by ±4 ρgH (cases/wall_stream_2d.toml). A
/// free-slip wall resists no tangential motion, and the fluid's own velocity along it completes
/// the kernel for the divergence along the wall. (The fluid particle's own v_i instead removed
/// the ringing as well but not that completion: the hydrostatic tank's error at dp = 0.01 rose
/// from 0.38 % to 0.66 %, against 0.49 % with the Shepard mean.)
pub fn continuity_wall_velocity<R: Real>(p: &Params<R>, x_wall: &V4<R>, v_fluid: [R; 3]) -> [R; 3] {
    let mut v = [R::zero(); 3];
    if !moves_in_continuity(p) {
        return v;
    }
    for a in 0..3 {
        let normal = x_wall[a] < p.domain_lo[a] || x_wall[a] > p.domain_hi[a];
        if !normal {
            v[a] = v_fluid[a];
        }
    }
    v
}

/// Equal-mass water (`simulation.equal_mass_water`): the partial density of fluid particle i
/// as its kernel sum over the particles of its own material, ρ̄_i = Σ_j m_j W_ij (j = i
/// included), with the walls' share of the kernel filled at i's own last density, the term
/// ρ̄_i Σ_walls V_w W_iw (a wall mirrors the fluid beside it). Soil does not enter: pore water
/// and skeleton overlap, and the soil's share of the mixture is the porosity's (ρ̄/φ is the
/// true density).
///
/// Why a sum and not the continuity: a particle crossing the soil's surface must change its
/// partial density by the factor n while its porosity φ, a kernel sum of the soil, changes by
/// n; the continuity integrates the first from the velocity divergence, step by step, and
/// its error accumulates with every crossing (cases/interface_flow_2d.toml: the mean true
/// density +10 % within 1 s, the run stopped at 0.11–1.26 s), while the sum is a function of
/// where the particles are, as φ is, and cannot drift. With every particle of one mass the
/// sum also gives n ρ0 in the pores and ρ0 in free water without any weighting: the
/// particles' number density carries the porosity.
pub fn summation_density<R: Real>(p: &Params<R>, s: &State<R>, i: usize) -> R {
    if p.pair_components == 2 {
        summation_density_in::<R, 2>(p, s, i)
    } else {
        summation_density_in::<R, 3>(p, s, i)
    }
}

/// [`summation_density`] over the first `D` components of its pair vectors: in 2-D the third is zero
/// throughout and its terms add exact zeros.
fn summation_density_in<R: Real, const D: usize>(p: &Params<R>, s: &State<R>, i: usize) -> R {
    let s2 = p.support * p.support;
    let mat_i = s.info[i][1] & MATERIAL_MASK;
    let mut sum = s.pos[i][3] * p.kernel.w(R::zero());
    let mut wall = R::zero();
    for_each_neighbour_of(p, s, i, phases_of_own(p, mat_i), |j| {
        if j == i {
            return;
        }
        let r = pair_vector_in::<R, D>(p, &s.pos[i], &s.pos[j]);
        let r2 = dot_in::<R, D>(r, r);
        if r2 >= s2 {
            return;
        }
        let ij = s.info[j][1];
        if phase_bits(ij) == PHASE_WALL {
            wall = wall + p.particle_volume * p.kernel.w(r2.sqrt());
        } else if ij & MATERIAL_MASK == mat_i {
            sum = sum + s.pos[j][3] * p.kernel.w(r2.sqrt());
        }
    });
    sum + s.vel[i][3] * wall
}

/// The fluid density loop (continuity, DESIGN §2.3), with the half-step velocities:
/// ρ_i ← ρ_i + dt·(ρ_i Σ V_j (v_i − v_j)·∇W_ij + D_i), where D_i is the δ-SPH density diffusion
/// (Molteni & Colagrossi 2009) between particles of one fluid,
/// D_i = δ h c Σ ψ_ij (r_ji·∇W_ij)/(r² + η²) V_j, on the true densities ρ̃ = ρ̄/φ, with
/// - `antuono` (Antuono et al. 2010): ψ_ij = 2 (ρ̃_j − ρ̃_i) − (⟨∇ρ̃⟩_i + ⟨∇ρ̃⟩_j)·r_ji, zero on
///   any linear field (the gradients the force loop gathered: [`gradient_in_forces`]);
/// - `fourtakas` (Fourtakas et al. 2019): ψ_ij = 2 (ρ̃_j − ρ̃_i − Δρ^H_ij), Δρ^H_ij = −ρ0 g·r_ij/c²,
///   zero on the hydrostatic field only. On a smooth pore pressure it acts as a diffusivity of
///   order δ h c, which speeds up consolidation (4 % of u0 at D/20 in Terzaghi's test).
///
/// With `renormalised_continuity` the divergence takes B_i⁻¹∇W_ij, B_i = Σ_j V_j ∇W_ij ⊗ r_ji
/// over the same pairs (fluid and walls; gathered in the one loop with G_ac = Σ V_j (v_i − v_j)_a ∂_c W,
/// then Σ_a (B⁻¹G_a)_a by [`solve_moments`]), so it is exact for any linear
/// velocity field in any neighbourhood. Why it matters: a water particle that enters soil must
/// lose 1 − n of its partial density ρ̄ = φ ρ̃ while its φ falls across the porosity ramp, and
/// only the divergence can take it away. Entering empty pores it has neighbours on one side
/// only; the plain sum then finds about half the divergence, the true density ρ̄/φ rises, its
/// pressure pushes it further down the ramp, and the loop runs away (water ponded on dry sand:
/// watchdog at 0.025 s; with the renormalised divergence the wetting front follows Green–Ampt,
/// tests/infiltration.rs). Forced on, Terzaghi's consolidation does not change (1.52 % against 1.51 % at
/// D/40).
///
/// Updating ρ with the velocities after the first half kick makes the density–velocity pair a
/// symplectic (leapfrog) update, stable up to the acoustic CFL limit; kicking ρ like v is not.
/// Walls enter with the density of the last step's extrapolation (committed by `fluid_pressure`)
/// and the velocity of [`continuity_wall_velocity`]; each wall's own thread of this loop gathers
/// this step's extrapolation ([`wall_pressure_in`]) into `pres`.
pub fn fluid_density<R: Real>(p: &Params<R>, s: &mut State<R>) {
    if p.pair_components == 2 {
        fluid_density_in::<R, 2, false>(p, s)
    } else {
        fluid_density_in::<R, 3, false>(p, s)
    }
}

/// [`fluid_density`] whose walls' threads also take the soil's stress, density and ghost
/// velocity ([`super::soil::soil_walls`]) in the walk that gathers their pressure: a coupled
/// step's density loop where walls border the soil. The soil's stress and velocity do not
/// change in the fluid stages, so the walls take what soil_walls after them would.
pub fn fluid_density_soil_walls<R: Real>(p: &Params<R>, s: &mut State<R>) {
    if p.pair_components == 2 {
        fluid_density_in::<R, 2, true>(p, s)
    } else {
        fluid_density_in::<R, 3, true>(p, s)
    }
}

/// [`fluid_density`] over the first `D` components of its pair vectors: in 2-D the third is zero
/// throughout and its terms add exact zeros. `SOIL_WALLS`: [`fluid_density_soil_walls`].
fn fluid_density_in<R: Real, const D: usize, const SOIL_WALLS: bool>(
    p: &Params<R>,
    s: &mut State<R>,
) {
    let dt = s.clock.dt;
    // Each particle's volume m/ρ, divided once here rather than once per pair.
    let volume: Vec<R> = s
        .pos
        .par_iter()
        .zip(s.vel.par_iter())
        .map(|(x, v)| x[3] / v[3])
        .collect();
    // A particle's results, and with `SOIL_WALLS` a wall's soil slots.
    let row = |i: usize| -> (DensityOut<R>, SoilSlots<R>) {
        let info = s.info[i];
        let lo = if p.coupled { s.rho_lo[i] } else { R::zero() };
        let kept = DensityOut {
            rho: s.vel[i][3],
            lo,
            wall: None,
            porosity: None,
        };
        if info[1] & INACTIVE != 0 {
            return (kept, None);
        }
        let phase = phase_bits(info[1]);
        if phase == PHASE_WALL {
            let (pressure, soil) = wall_pressure_in::<R, D, SOIL_WALLS>(p, s, i);
            let out = DensityOut {
                wall: Some(pressure),
                porosity: p.coupled.then_some((R::one(), R::one())),
                ..kept
            };
            return (out, SOIL_WALLS.then(|| soil.slots(p, s, i)));
        }
        if !is_fluid(phase) {
            // Soil: its porosity from its density, its saturation where air is near from
            // a walk of its own (this loop's walk is the fluid's).
            let porosity = p
                .coupled
                .then(|| super::coupling::porosity_walk_in::<R, D>(p, s, i));
            return (DensityOut { porosity, ..kept }, None);
        }
        // A water-only scene's continuity without renormalisation, compiled apart: the
        // porosity loads and the moments' sums leave its loop (2–6 % of the pass, measured).
        if !p.coupled && !p.renormalised_continuity {
            (fluid_density_of::<R, D, true>(p, s, &volume, i, dt), None)
        } else {
            (fluid_density_of::<R, D, false>(p, s, &volume, i, dt), None)
        }
    };
    let n = s.pos.len();
    // Without the walls' soil slots the rows are collected alone (a water-only step's 32 B a
    // particle, not 80).
    let (out, soil_walls): (Vec<DensityOut<R>>, Vec<SoilSlots<R>>) = if SOIL_WALLS {
        (0..n).into_par_iter().map(row).unzip()
    } else {
        ((0..n).into_par_iter().map(|i| row(i).0).collect(), vec![])
    };
    if p.coupled {
        s.rho_lo = out.iter().map(|x| x.lo).collect();
    }
    for (i, x) in out.iter().enumerate() {
        if let Some(pw) = x.wall {
            s.pres[i] = pw;
        }
        if let Some((phi, sat)) = x.porosity {
            s.density_gradient[i][3] = phi;
            s.saturation[i] = sat;
        }
    }
    if SOIL_WALLS {
        super::soil::write_soil_walls(s, soil_walls);
    }
    s.rho_new = out.into_iter().map(|x| x.rho).collect();
    // Coupled scenes: the watchdog's density band on the true density of the fluid (the kick
    // sees only the partial one), where the density is made.
    if p.coupled {
        density_band(p, s);
    }
}

/// What [`fluid_density`] makes for one particle.
struct DensityOut<R> {
    /// ρ_new and its Kahan compensation (coupled scenes).
    rho: R,
    lo: R,
    /// A wall's [`wall_pressure_in`].
    wall: Option<V4<R>>,
    /// Coupled scenes: the (φ, S_w) the particle sees (`coupling::fluid_porosity`).
    porosity: Option<(R, R)>,
}

/// One active fluid particle's new density in [`fluid_density`], and in coupled scenes its
/// porosity and saturation from the sums of the same walk.
fn fluid_density_of<R: Real, const D: usize, const PLAIN: bool>(
    p: &Params<R>,
    s: &State<R>,
    volume: &[R],
    i: usize,
    dt: R,
) -> DensityOut<R> {
    // `PLAIN`: neither coupled nor renormalised (known to the compiler).
    let coupled = !PLAIN && p.coupled;
    let renormalised = !PLAIN && p.renormalised_continuity;
    let z = R::zero();
    let info = s.info[i];
    let rho_i = s.vel[i][3];
    let lo = if coupled { s.rho_lo[i] } else { R::zero() };
    let mat_i = info[1] & MATERIAL_MASK;
    let mi = &p.materials[mat_i as usize];
    let two = R::lit(2.0);
    let s2 = p.support * p.support;
    if p.summation_density {
        return DensityOut {
            rho: summation_density_in::<R, D>(p, s, i),
            lo: z,
            wall: None,
            porosity: p
                .coupled
                .then(|| super::coupling::porosity_walk_in::<R, D>(p, s, i)),
        };
    }
    let v_i = [s.vel[i][0], s.vel[i][1], s.vel[i][2]];
    let c = mi.sound_speed;
    // The diffusion takes i's porosity as its neighbours', extrapolated (`porosity_before`),
    // not the φ_i this walk sums: on a uniform porosity ψ then vanishes whatever the
    // extrapolation's error, and the increment depends on the step's inputs alone.
    let phi_star = if PLAIN {
        R::one()
    } else {
        porosity_before(p, s, i)
    };
    let rho_true_i = rho_i / phi_star;
    let mut drho = z;
    let mut sums = super::coupling::PorositySums::default();
    if coupled {
        // The soil first, apart (as `coupling::fluid_porosity` walks it): without soil near,
        // the walk below needs no porosity terms in a saturated scene.
        for_each_neighbour_of(p, s, i, phases(&[PHASE_SOIL]), |j| {
            let r = pair_vector_in::<R, D>(p, &s.pos[i], &s.pos[j]);
            let r2 = dot_in::<R, D>(r, r);
            if r2 < s2 {
                sums.add(p, s, i, j, r2);
            }
        });
    }
    let porosity_terms = coupled && sums.needs_others(p);
    // Renormalised: the moment matrix B and the velocity-difference sums
    // G_ac = Σ V_j (v_i − v_j)_a ∇W_c over the same loop; B⁻¹ acts linearly, so
    // Σ V_j (v_i − v_j)·(B⁻¹∇W) = Σ_a (B⁻¹ G_a)_a after it.
    let mut bm = [[z; 3]; 3];
    let mut gm = [[z; 3]; 3];
    // Every array the pairs index cut to one length, and j checked against it once: the
    // compiler then drops the per-array bounds checks (8 % of the loops' time, measured).
    let n = s.pos.len();
    let (pos, vel, info, gradient, volume) = (
        &s.pos[..n],
        &s.vel[..n],
        &s.info[..n],
        &s.density_gradient[..n],
        &volume[..n],
    );
    for_each_neighbour_of(p, s, i, WALLS_AND_FLUIDS, |j| {
        if j >= n {
            unreachable!("a neighbour index beyond the particles");
        }
        // Distance first: most candidates lie outside the support. (Inactive
        // particles sit in the sentinel cell, which no loop visits.)
        let r = pair_vector_in::<R, D>(p, &pos[i], &pos[j]);
        let r2 = dot_in::<R, D>(r, r);
        if r2 >= s2 {
            return;
        }
        if porosity_terms {
            sums.add(p, s, i, j, r2);
        }
        if j == i {
            return;
        }
        let ij = info[j];
        let mat_j = ij[1] & MATERIAL_MASK;
        let phase_j = phase_bits(ij[1]);
        let is_wall = phase_j == PHASE_WALL;
        if !is_wall && !is_fluid(phase_j) {
            return;
        }
        let f = p.kernel.grad_factor(r2.sqrt());
        let gw = [f * r[0], f * r[1], f * r[2]];
        // Walls carry their density from the last extrapolation in vel.w.
        let vol_j = volume[j];
        let v_j = if is_wall {
            continuity_wall_velocity(p, &pos[j], [vel[j][0], vel[j][1], vel[j][2]])
        } else {
            [vel[j][0], vel[j][1], vel[j][2]]
        };
        let v_ij = [v_i[0] - v_j[0], v_i[1] - v_j[1], v_i[2] - v_j[2]];
        if renormalised {
            for a in 0..D {
                for c in 0..D {
                    bm[a][c] = bm[a][c] - gw[a] * vol_j * r[c];
                    gm[a][c] = gm[a][c] + vol_j * v_ij[a] * gw[c];
                }
            }
        } else {
            drho = drho + rho_i * vol_j * dot_in::<R, D>(v_ij, gw);
        }
        if p.delta > z && mat_j == mat_i {
            // On the true densities: partial densities jump with the porosity at the
            // soil's surface, which diffusion must not smooth away.
            let rho_true_j = if PLAIN {
                vel[j][3]
            } else {
                true_density_before(p, s, j, vel[j][3])
            };
            let d = rho_true_j - rho_true_i;
            let psi = if p.density_gradient {
                let (gi, gj) = (&gradient[i], &gradient[j]);
                // (⟨∇ρ̃⟩_i + ⟨∇ρ̃⟩_j)·r_ji, r_ji = −r.
                let linear =
                    -((gi[0] + gj[0]) * r[0] + (gi[1] + gj[1]) * r[1] + (gi[2] + gj[2]) * r[2]);
                two * d - linear
            } else {
                two * (d + mi.rho0 * dot_in::<R, D>(p.gravity, r) / (c * c))
            };
            drho = drho + phi_star * (p.delta * p.h * c * psi * (-f * r2) / (r2 + p.eta2) * vol_j);
        }
    });
    if renormalised {
        for a in 0..D {
            drho = drho + rho_i * solve_moments(p.dim, &bm, gm[a])[a];
        }
    }
    if !coupled {
        return DensityOut {
            rho: rho_i + dt * drho,
            lo,
            wall: None,
            porosity: None,
        };
    }
    let (phi_i, sat) = sums.porosity_and_saturation(p, s, i);
    // Kahan-compensated: in slow seepage the increments fall below half an ulp of
    // ρ̄, and the stiff pore water turns each lost ulp into ~1 Pa (see rho_lo).
    let y = dt * drho - lo;
    let t = rho_i + y;
    DensityOut {
        rho: t,
        lo: (t - rho_i) - y,
        wall: None,
        porosity: Some((phi_i, sat)),
    }
}

/// The watchdog's density band on the true density ρ̄/φ of coupled scenes' fluid.
fn density_band<R: Real>(p: &Params<R>, s: &mut State<R>) {
    for i in 0..s.pos.len() {
        let info = s.info[i];
        let mi = &p.materials[(info[1] & MATERIAL_MASK) as usize];
        if info[1] & INACTIVE == 0 && is_fluid(mi.phase) {
            let ratio = s.rho_new[i] / s.density_gradient[i][3] / mi.rho0;
            // A summed density falls by geometry at a free surface (a drop: its own
            // kernel alone), which is no blow-up: only the band's top applies there.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(ratio <= p.density_ratio_hi)
                || (!p.summation_density && !(ratio >= p.density_ratio_lo))
            {
                s.clock.bad_id = s.clock.bad_id.min(info[0]);
            }
        }
    }
}

/// The fused fluid force loop, at the new density. For fluid particle i and each neighbour j:
/// - pressure force (Hu & Adams 2006; Adami et al. 2012):
///   a_i −= (1/m_i) (V_i² + V_j²) p̃_ij ∇W_ij, p̃_ij = (ρ_j p_i + ρ_i p_j)/(ρ_i + ρ_j)
/// - Monaghan artificial viscosity: a_i −= m_j Π_ij ∇W_ij, Π_ij = −α c h v_ij·r_ij /(ρ̄_ij (r² + η²))
///   when v_ij·r_ij < 0; against walls only when they are no-slip, with the ghost velocity
/// - wall contact: a_i += c²/(dp r0) (r0 − r)/r · r_ij for a wall particle nearer than
///   r0 = WALL_CONTACT · dp (`crate::physics::WALL_CONTACT`)
/// - gravity;
/// - where [`gradient_in_forces`], the density gradient of the next step's density loop, over
///   the pairs of one material (written to `density_gradient`).
pub fn fluid_forces<R: Real>(p: &Params<R>, s: &mut State<R>) {
    // Outside coupled scenes compiled apart (`PLAIN`), as `fluid_density_of`.
    match (p.pair_components == 2, p.coupled) {
        (true, false) => fluid_forces_in::<R, 2, false, true>(p, s),
        (true, true) => fluid_forces_in::<R, 2, false, false>(p, s),
        (false, false) => fluid_forces_in::<R, 3, false, true>(p, s),
        (false, true) => fluid_forces_in::<R, 3, false, false>(p, s),
    }
}

/// [`fluid_forces`] with the drag of the soil around each fluid particle gathered in the same
/// walk and integrated over the coming half step (`coupling::DragGather`): a coupled step's
/// fluid force loop. The soil's acceleration it reads is the step before's (the soil's own
/// loop runs after this one). Only fluid rows are written: the soil's are the soil loop's, and
/// a wall's acc.xyz carries the soil's ghost velocity (`fluid_density_soil_walls`).
pub fn fluid_forces_drag<R: Real>(p: &Params<R>, s: &mut State<R>) {
    if p.pair_components == 2 {
        fluid_forces_in::<R, 2, true, false>(p, s)
    } else {
        fluid_forces_in::<R, 3, true, false>(p, s)
    }
}

/// What a fluid force loop's thread writes: the acceleration, the density gradient (with w)
/// and, folding in the drag, its result (`None`: a row the loop leaves alone).
type FluidForceRow<R> = Option<(V4<R>, V4<R>, Option<(V4<R>, DragSums<R>)>)>;

/// [`fluid_forces`] over the first `D` components: in 2-D the third is zero throughout, and
/// its terms add exact zeros. `DRAG`: [`fluid_forces_drag`]. `PLAIN`: not coupled (every
/// porosity 1, the true densities the partial ones: the same bits without the loads).
fn fluid_forces_in<R: Real, const D: usize, const DRAG: bool, const PLAIN: bool>(
    p: &Params<R>,
    s: &mut State<R>,
) {
    let fused_gradient = gradient_in_forces(p);
    // Each particle's volume m/ρ (walls: the density of this step's extrapolation, in vel.w),
    // divided once here rather than once per pair.
    let volume: Vec<R> = (0..s.pos.len())
        .into_par_iter()
        .map(|j| {
            let wall = phase_bits(s.info[j][1]) == PHASE_WALL;
            s.pos[j][3] / if wall { s.vel[j][3] } else { s.rho_new[j] }
        })
        .collect();
    // Every array the pairs index cut to one length: one bounds check per pair.
    let n = s.pos.len();
    let (pos, vel, infos, pres, rho_new, volume) = (
        &s.pos[..n],
        &s.vel[..n],
        &s.info[..n],
        &s.pres[..n],
        &s.rho_new[..n],
        &volume[..n],
    );
    let row = |i: usize| -> FluidForceRow<R> {
        let z = R::zero();
        // No gradient: (0, 0, 0, φ = 1), as the stage writes outside soil; the drag keeps
        // the acceleration (0) and no layer.
        let drag_none = || DRAG.then(|| ([z; 4], DragSums::none()));
        let none = Some(([z; 4], [z, z, z, R::one()], drag_none()));
        let info = s.info[i];
        // Soil and walls: the soil loop's rows (and the walls' acc.xyz holds the soil's
        // ghost velocity, `fluid_density_soil_walls`).
        if DRAG && !is_fluid(phase_bits(info[1])) {
            return None;
        }
        if info[1] & INACTIVE != 0 {
            return none;
        }
        let mat_i = info[1] & MATERIAL_MASK;
        let mi = &p.materials[mat_i as usize];
        if !is_fluid(mi.phase) {
            return none;
        }
        let mut drag = DragGather::new(s, i);
        let s2 = p.support * p.support;
        let rho_i = s.rho_new[i];
        let m_i = s.pos[i][3];
        let p_i = s.pres[i][0];
        let v_i = [s.vel[i][0], s.vel[i][1], s.vel[i][2]];
        let vol_i = m_i / rho_i;
        let inv_m_i = R::one() / m_i;
        let c = mi.sound_speed;
        // The pressure acceleration is −∇p/ρ with ρ the true density: −(φ/ρ̄)∇p.
        let phi_i = if PLAIN { R::one() } else { porosity(p, s, i) };
        // Wall contact (`physics::WALL_CONTACT`): the distance r0 [m], 0 for none.
        let contact = p.wall_contact;
        let mut acc = [z; 3];
        let mut gradient = GradientSums::default();
        let seen = if DRAG {
            WALLS_AND_FLUIDS | phases(&[PHASE_SOIL])
        } else {
            WALLS_AND_FLUIDS
        };
        for_each_neighbour_of(p, s, i, seen, |j| {
            // One check for the arrays cut to n below (as in `fluid_density_of`).
            if j == i || j >= n {
                return;
            }
            // Distance first: most candidates lie outside the support. (Inactive
            // particles sit in the sentinel cell, which no loop visits.)
            let r = pair_vector_in::<R, D>(p, &pos[i], &pos[j]);
            let r2 = dot_in::<R, D>(r, r);
            if r2 >= s2 {
                return;
            }
            let ij = infos[j];
            let phase_j = phase_bits(ij[1]);
            let is_wall = phase_j == PHASE_WALL;
            if DRAG && phase_j == PHASE_SOIL {
                drag.add(p, s, i, j, r, r2);
                return;
            }
            if !is_wall && !is_fluid(phase_j) {
                return;
            }
            let f = p.kernel.grad_factor(r2.sqrt());
            let gw = [f * r[0], f * r[1], f * r[2]];
            let p_j = pres[j][0];
            let m_j = pos[j][3];
            // Walls: the density of this step's extrapolation, stored in vel.w.
            let rho_j = if is_wall { vel[j][3] } else { rho_new[j] };
            let vol_j = volume[j];
            // Weighted by the true densities: the partial ones jump with the porosity.
            let (phi_j, ti, tj) = if PLAIN {
                (R::one(), rho_i, rho_j)
            } else {
                (
                    porosity(p, s, j),
                    rho_i / phi_i,
                    true_density(p, s, j, rho_j),
                )
            };
            if fused_gradient && ij[1] & MATERIAL_MASK == mat_i {
                // D, not p.dim: a 2-D scene's third components are exact zeros.
                gradient.add(D as u32, f, r, vol_j, tj - ti);
            }
            let mut p_tilde = (tj * p_i + ti * p_j) / (ti + tj);
            if !is_wall && phase_j != mi.phase {
                // A water–air pair across a porosity contrast (the soil's surface): toward
                // one pore pressure, each side carried to the midpoint along its own
                // hydrostatic gradient (see `pore_pressure_share`).
                let beta = pore_pressure_share(phi_i, phi_j);
                let g_r = dot_in::<R, D>(p.gravity, r);
                let p_mid = (p_i + p_j) * R::lit(0.5) - (ti - tj) * g_r * R::lit(0.25);
                p_tilde = p_tilde + beta * (p_mid - p_tilde);
            }
            let fp = (vol_i * vol_i + vol_j * vol_j) * p_tilde * inv_m_i;
            let fp = if PLAIN { fp } else { phi_i * fp };
            for a in 0..D {
                acc[a] = acc[a] - fp * gw[a];
            }
            if is_wall {
                let rr = r2.sqrt();
                if rr < contact && rr > z {
                    let k = c * c / (p.spacing * contact) * ((contact - rr) / rr);
                    for a in 0..D {
                        acc[a] = acc[a] + k * r[a];
                    }
                }
            }
            if mi.alpha > z && (!is_wall || p.no_slip) {
                let vv = if is_wall {
                    [
                        v_i[0] - pres[j][1],
                        v_i[1] - pres[j][2],
                        v_i[2] - pres[j][3],
                    ]
                } else {
                    [v_i[0] - vel[j][0], v_i[1] - vel[j][1], v_i[2] - vel[j][2]]
                };
                let vr = dot_in::<R, D>(vv, r);
                if vr < z {
                    // One division: μ/ρ̄_ij = h v·r / ((r² + η²) ρ̄_ij).
                    let pi_ij = -mi.alpha * c * (p.h * vr)
                        / ((r2 + p.eta2) * (R::lit(0.5) * (rho_i + rho_j)));
                    for a in 0..D {
                        acc[a] = acc[a] - m_j * pi_ij * gw[a];
                    }
                }
            }
        });
        let g = gradient.solve(p.dim);
        let a_i = [
            acc[0] + p.gravity[0],
            acc[1] + p.gravity[1],
            acc[2] + p.gravity[2],
            z,
        ];
        let drag = DRAG.then(|| drag.drag(p, s, i, a_i, phi_i));
        Some((a_i, [g[0], g[1], g[2], R::one()], drag))
    };
    let n = s.pos.len();
    if !DRAG {
        // Every row is written, and no drag: the rows without their Option (a water-only
        // step collects 32 B a particle, not the drag's 100).
        let out: Vec<(V4<R>, V4<R>)> = (0..n)
            .into_par_iter()
            .map(|i| {
                row(i)
                    .map(|x| (x.0, x.1))
                    .expect("every row without the drag")
            })
            .collect();
        if fused_gradient {
            // The porosity (w) stays: this step's, from `fluid_density` (1 outside coupled
            // scenes).
            for (g, x) in s.density_gradient.iter_mut().zip(&out) {
                g[..3].copy_from_slice(&x.1[..3]);
            }
        }
        s.acc = out.into_iter().map(|x| x.0).collect();
        return;
    }
    let out: Vec<FluidForceRow<R>> = (0..n).into_par_iter().map(row).collect();
    if fused_gradient {
        for (g, x) in s
            .density_gradient
            .iter_mut()
            .zip(&out)
            .filter_map(|(g, x)| Some((g, x.as_ref()?)))
        {
            g[..3].copy_from_slice(&x.1[..3]);
        }
    }
    for (a, x) in s.acc.iter_mut().zip(&out) {
        if let Some(x) = x {
            *a = x.0;
        }
    }
    coupling::write_drag(s, out.into_iter().map(|x| x.and_then(|x| x.2)));
}
