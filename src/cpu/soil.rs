//! The soil skeleton's constitutive update (DESIGN §2.4): Jaumann stress rate and the
//! Drucker–Prager return with a tension cut-off. The CPU twin of `soil_stress_update` in
//! `shaders/shared/soil.wgsl`; both engines' soil stress stage will call it per particle.
//!
//! Stress is tension-positive, stored as [xx, yy, zz, xy, yz, zx]. In plane strain (2-D)
//! ε̇_zz = 0 and σ_zz is the out-of-plane stress.

use super::Real;

pub use crate::physics::{stress_invariants, SoilParams};

/// The yield function f = α_φ I₁ + √J₂ − k_c (f ≤ 0: admissible).
pub fn yield_function<R: Real>(m: &SoilParams<R>, s: &[R; 6]) -> R {
    let (i1, sj2) = stress_invariants(s);
    m.alpha_phi * i1 + sj2 - m.k_c
}

/// The result of one constitutive update.
#[derive(Clone, Copy, Debug)]
pub struct StressUpdate<R> {
    pub stress: [R; 6],
    /// Equivalent plastic strain increment √(2/3 Δε_p:Δε_p) of this step [-].
    pub plastic_strain: R,
    /// The trial stress passed the tension cut-off: the grains lost contact (see
    /// [`soil_stress`] for what that does to the density).
    pub separated: bool,
}

/// One step of the stress: the Jaumann rate
/// σ̇ = 2G(ε̇ − ⅓ tr ε̇ I) + K tr ε̇ I + ω·σ − σ·ω (ω_ij = ½(∂v_i/∂x_j − ∂v_j/∂x_i), given as
/// [ω_xy, ω_yz, ω_zx]), an explicit trial σ* = σ + dt σ̇, then — unless elastic — the tension
/// cut-off (I₁ beyond the apex k_c/α_φ is moved back to it) and the Drucker–Prager return,
/// with α_φ from [`crate::physics::inertial_alpha_phi`] (the material's, or μ(I)'s).
/// The return is exact for this linear cone: with the potential g = α_ψ I₁ + √J₂,
/// Δλ = f*/(G + 9 K α_φ α_ψ), √J₂ ← √J₂* − G Δλ, I₁ ← I₁* − 9 K α_ψ Δλ; when √J₂ would turn
/// negative the stress returns to the apex.
pub fn soil_stress_update<R: Real>(
    m: &SoilParams<R>,
    sigma: &[R; 6],
    strain_rate: &[R; 6],
    spin: &[R; 3],
    dt: R,
) -> StressUpdate<R> {
    let l = R::lit;
    let (two, three) = (l(2.0), l(3.0));
    let e = strain_rate;
    let tr = e[0] + e[1] + e[2];
    let s = sigma;
    // Full tensors, row-major: σ and ω.
    let sg = [[s[0], s[3], s[5]], [s[3], s[1], s[4]], [s[5], s[4], s[2]]];
    let (wxy, wyz, wzx) = (spin[0], spin[1], spin[2]);
    let w = [
        [R::zero(), wxy, -wzx],
        [-wxy, R::zero(), wyz],
        [wzx, -wyz, R::zero()],
    ];
    // ω·σ − σ·ω, the corotational part.
    let mut rot = [[R::zero(); 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            let mut acc = R::zero();
            for k in 0..3 {
                acc = acc + w[a][k] * sg[k][b] - sg[a][k] * w[k][b];
            }
            rot[a][b] = acc;
        }
    }
    let lam = m.bulk - two * m.shear / three; // K − 2G/3
    let mut t = [R::zero(); 6];
    t[0] = s[0] + dt * (two * m.shear * e[0] + lam * tr + rot[0][0]);
    t[1] = s[1] + dt * (two * m.shear * e[1] + lam * tr + rot[1][1]);
    t[2] = s[2] + dt * (two * m.shear * e[2] + lam * tr + rot[2][2]);
    t[3] = s[3] + dt * (two * m.shear * e[3] + rot[0][1]);
    t[4] = s[4] + dt * (two * m.shear * e[4] + rot[1][2]);
    t[5] = s[5] + dt * (two * m.shear * e[5] + rot[0][2]);
    if m.elastic_only {
        return StressUpdate {
            stress: t,
            plastic_strain: R::zero(),
            separated: false,
        };
    }
    let (mut i1, sj2) = stress_invariants(&t);
    // The friction of this update: the material's, or μ(I)'s at this strain rate.
    let alpha_phi = crate::physics::inertial_alpha_phi(m, e, i1);
    let apex = if alpha_phi > R::zero() {
        m.k_c / alpha_phi
    } else {
        l(f64::MAX)
    };
    // Tension cut-off: no mean stress beyond the apex.
    let separated = alpha_phi > R::zero() && i1 > apex;
    if separated {
        let shift = (i1 - apex) / three;
        t[0] = t[0] - shift;
        t[1] = t[1] - shift;
        t[2] = t[2] - shift;
        i1 = apex;
    }
    let f = alpha_phi * i1 + sj2 - m.k_c;
    if f <= R::zero() {
        return StressUpdate {
            stress: t,
            plastic_strain: R::zero(),
            separated,
        };
    }
    let dl = f / (m.shear + l(9.0) * m.bulk * alpha_phi * m.alpha_psi);
    let mut sj2_new = sj2 - m.shear * dl;
    let mut i1_new = i1 - l(9.0) * m.bulk * m.alpha_psi * dl;
    let mut dl_used = dl;
    if sj2_new <= R::zero()
        || alpha_phi * i1_new + sj2_new - m.k_c > l(1e-6) * (m.k_c.abs() + i1_new.abs())
    {
        // Past the apex: return to it (cohesionless: zero stress).
        sj2_new = R::zero();
        if alpha_phi > R::zero() {
            i1_new = apex;
        }
        dl_used = sj2 / m.shear;
    }
    let mean_old = i1 / three;
    let mean_new = i1_new / three;
    let scale = if sj2 > R::zero() {
        sj2_new / sj2
    } else {
        R::zero()
    };
    let mut out = [R::zero(); 6];
    for k in 0..3 {
        out[k] = mean_new + (t[k] - mean_old) * scale;
    }
    for k in 3..6 {
        out[k] = t[k] * scale;
    }
    // Δε_p = Δλ (α_ψ I + s/(2√J₂)): √(2/3 Δε_p:Δε_p) = Δλ √(2/3 (3α_ψ² + 1/2)).
    let eq = dl_used * (two / three * (three * m.alpha_psi * m.alpha_psi + l(0.5))).sqrt();
    StressUpdate {
        stress: out,
        plastic_strain: eq,
        separated,
    }
}

// ---- The soil stages of the step (twins of shaders/soil_*.wgsl and reorder_soil.wgsl) ----
//
// Per-particle soil state, packed like the GPU buffers:
// - stress_a = (σ_xx, σ_yy, σ_zz, σ_xy), stress_b = (σ_yz, σ_zx, ε_p, ρ_new) for soil
//   particles (ρ_new: this step's continuity density, stored by `kick` into vel.w);
// - for wall particles the same slots hold the stress extrapolated from the soil, and ρ_new the
//   Shepard-averaged soil density;
// - pres.xyz of a soil particle: its artificial stress R_i/… (see [`artificial_stress`]);
//   pres.yzw of a wall: the ghost velocity the soil sees (written by `soil_walls` after the fluid
//   stages have used their own, and read by `soil_stress` and `soil_forces` in the same step).

use super::coupling::{self, DragGather, DragSums};
use super::grid::{dot_in, for_each_neighbour_of, pair_vector_in, phases};
use super::{Params, State, V4};
use crate::model::{phase_bits, INACTIVE, MATERIAL_MASK};
use crate::physics::{PHASE_AIR, PHASE_SOIL, PHASE_WALL, PHASE_WATER};
use rayon::prelude::*;

/// What a soil stage writes for one particle: (stress_a, stress_b, three components of `pres`),
/// or nothing.
pub type SoilSlots<R> = Option<(V4<R>, V4<R>, [R; 3])>;

/// σ as [xx, yy, zz, xy, yz, zx] from the packed pair.
#[inline]
pub fn unpack_stress<R: Real>(a: &V4<R>, b: &V4<R>) -> [R; 6] {
    [a[0], a[1], a[2], a[3], b[0], b[1]]
}

/// Gray, Monaghan & Swift (2001) artificial stress of one particle, R = −ε σ'/ρ² on each
/// tensile principal stress σ' (zero on compressive ones), rotated back. 2-D: the in-plane
/// principal frame, returned as (R_xx, R_yy, R_xy). 3-D: the diagonal approximation of Monaghan
/// (2000), (R_xx, R_yy, R_zz) with no shear part, to avoid a 3×3 eigen-solve per particle.
pub fn artificial_stress<R: Real>(dim: u32, eps: R, sigma: &[R; 6], rho: R) -> [R; 3] {
    let z = R::zero();
    if eps <= z {
        return [z; 3];
    }
    let k = -eps / (rho * rho);
    let tens = |x: R| if x > z { k * x } else { z };
    if dim == 3 {
        return [tens(sigma[0]), tens(sigma[1]), tens(sigma[2])];
    }
    let half = R::lit(0.5);
    let (sxx, syy, sxy) = (sigma[0], sigma[1], sigma[3]);
    let c = half * (sxx + syy);
    let d = half * (sxx - syy);
    let r = (d * d + sxy * sxy).sqrt();
    let (l1, l2) = (c + r, c - r);
    if l1 <= z {
        return [z; 3];
    }
    // Principal direction of l1: angle θ with tan 2θ = 2σ_xy/(σ_xx − σ_yy).
    let th = half * (R::lit(2.0) * sxy).atan2(sxx - syy);
    let (sn, cs) = th.sin_cos();
    let (r1, r2) = (tens(l1), tens(l2));
    [
        r1 * cs * cs + r2 * sn * sn,
        r1 * sn * sn + r2 * cs * cs,
        (r1 - r2) * sn * cs,
    ]
}

/// Soil strain rate, spin and stress (DESIGN §2.3, seed eq. 12), with the half-step velocities
/// at the new positions. For soil particle i:
/// L_ab = ∂v_a/∂x_b = Σ_j V_j (v_j − v_i)_a ∂W_ij/∂x_{i,b} over soil and wall neighbours (walls:
/// their ghost velocity and the initial particle volume), ε̇ = sym L, ω = skew L, then
/// [`soil_stress_update`] (Jaumann rate, Drucker–Prager return), the density by continuity
/// ρ_new = ρ − dt ρ tr L, the accumulated plastic strain, and the artificial stress.
///
/// What the soil's density is for: the particle's volume m/ρ in every SPH sum, and in coupled
/// scenes its porosity n = 1 − ρ̄_s/ρ_g. It changes with the skeleton's volumetric strain, which
/// the constitutive model makes elastic (|Δρ/ρ| ~ σ/K, 1e-3 here) plus the plastic dilatancy
/// (ψ). Where the trial stress passes the tension cut-off the grains have lost contact: the
/// particles part, the gap between them is empty space, and the continuity may not lower the
/// density (it may still raise it, on landing). Why: at a free surface that dilates — the top of
/// a tall column peeling off its back wall — the continuity otherwise charged the opening gaps
/// to the particles (a = 2, cases/column_collapse_2d.toml made tall, cpu-f32: a corner particle
/// at 0.52 ρ0 by 0.1 s, watchdog at 0.22 s). Measured on that column to 0.5 s: with this bound
/// every soil density stays within [0.9994, 1.002] ρ0, runout 0.525 m and top 0.102 m; with
/// the unbounded continuity and the watchdog's band widened to [0.05, 1.5] instead, 9
/// particles end below 0.5 ρ0 (0.25 ρ0 the least), runout 0.523 m and top 0.102 m. The bound
/// keeps the band a blow-up detector for soil without changing the flow.
pub fn soil_stress<R: Real>(p: &Params<R>, s: &mut State<R>) {
    if p.pair_components == 2 {
        soil_stress_in::<R, 2>(p, s)
    } else {
        soil_stress_in::<R, 3>(p, s)
    }
}

/// [`soil_stress`] over the first `D` components of its pair vectors: in 2-D the third is zero
/// throughout and its terms add exact zeros.
fn soil_stress_in<R: Real, const D: usize>(p: &Params<R>, s: &mut State<R>) {
    let dt = s.clock.dt;
    let out: Vec<SoilSlots<R>> = (0..s.pos.len())
        .into_par_iter()
        .map(|i| {
            let info = s.info[i];
            if info[1] & INACTIVE != 0 || phase_bits(info[1]) != PHASE_SOIL {
                return None;
            }
            let m = &p.soil[(info[1] & MATERIAL_MASK) as usize];
            let z = R::zero();
            let s2 = p.support * p.support;
            let v_i = [s.vel[i][0], s.vel[i][1], s.vel[i][2]];
            let mut l = [[z; 3]; 3];
            for_each_neighbour_of(p, s, i, phases(&[PHASE_WALL, PHASE_SOIL]), |j| {
                if j == i {
                    return;
                }
                let r = pair_vector_in::<R, D>(p, &s.pos[i], &s.pos[j]);
                let r2 = dot_in::<R, D>(r, r);
                if r2 >= s2 {
                    return;
                }
                let phase_j = phase_bits(s.info[j][1]);
                let (v_j, vol_j) = if phase_j == PHASE_SOIL {
                    (
                        [s.vel[j][0], s.vel[j][1], s.vel[j][2]],
                        s.pos[j][3] / s.vel[j][3],
                    )
                } else if phase_j == PHASE_WALL {
                    ([s.acc[j][0], s.acc[j][1], s.acc[j][2]], p.particle_volume)
                } else {
                    return;
                };
                let f = p.kernel.grad_factor(r2.sqrt());
                for a in 0..D {
                    let dv = vol_j * (v_j[a] - v_i[a]);
                    for b in 0..3 {
                        l[a][b] = l[a][b] + dv * f * r[b];
                    }
                }
            });
            let half = R::lit(0.5);
            let rate = [
                l[0][0],
                l[1][1],
                l[2][2],
                half * (l[0][1] + l[1][0]),
                half * (l[1][2] + l[2][1]),
                half * (l[2][0] + l[0][2]),
            ];
            let spin = [
                half * (l[0][1] - l[1][0]),
                half * (l[1][2] - l[2][1]),
                half * (l[2][0] - l[0][2]),
            ];
            let sigma = unpack_stress(&s.stress_a[i], &s.stress_b[i]);
            let u = soil_stress_update(m, &sigma, &rate, &spin, dt);
            let rho = s.vel[i][3];
            let mut rho_new = rho - dt * rho * (l[0][0] + l[1][1] + l[2][2]);
            if u.separated {
                rho_new = rho_new.max(rho);
            }
            let st = u.stress;
            let eps_p = s.stress_b[i][2] + u.plastic_strain;
            let art = artificial_stress(p.dim, m.artificial_stress, &st, rho_new);
            Some((
                [st[0], st[1], st[2], st[3]],
                [st[4], st[5], eps_p, rho_new],
                art,
            ))
        })
        .collect();
    for (i, o) in out.into_iter().enumerate() {
        if let Some((a, b, art)) = o {
            s.stress_a[i] = a;
            s.stress_b[i] = b;
            s.pres[i] = [art[0], art[1], art[2], R::zero()];
        }
    }
}

/// Wall particles near soil (Bui et al. 2008 style; the stress analogue of Adami et al. 2012):
/// stress σ_w = (Σ σ_s W − I g·Σ ρ'_s r_ws W)/Σ W (the self-weight between soil and wall added to
/// the normal stresses, so that a wall carries a resting column; ρ'_s is the soil's density, or
/// below water — a wall with water around it — its buoyant density ρ̄_s − (1 − n) ρ_w, since the
/// effective stress grows with γ' there), density ρ_w = Σ ρ_s W/Σ W, and, on a no-slip floor or
/// ceiling under gravity with a horizontal component g_a (an infinite slope in its own frame),
/// the shear σ_av −= g_a Σ ρ_sat r_v W/Σ W: a layer's ∂σ_av/∂z = −ρ g_a carried on into the wall,
/// with the saturated density ρ̄_s + n ρ_w below water because the seepage's drag hands the pore
/// water's weight along the layer to the skeleton. Without it the floor carried the shear of
/// the soil beside it, not of its own depth, and an infinite slope slid on its base at 93 % of
/// its limit. Then the ghost velocity from
/// ṽ = Σ v_s W/Σ W: −ṽ for no-slip walls; for free-slip walls −ṽ along the axes on which the wall
/// particle lies outside the domain (the wall normal) and +ṽ along the others, and the stress
/// mirrored like the velocity (σ_w = R σ Rᵀ, R the reflection: the shear components that involve
/// the normal change sign), so that the wall carries no shear traction. Copied unmirrored, the
/// walls carried the soil's shear and a vertical-shear mode of a confined column grew slowly
/// until its top corners tore (found by a helper's experiments; docs/VERIFICATION.md).
pub fn soil_walls<R: Real>(p: &Params<R>, s: &mut State<R>) {
    if p.pair_components == 2 {
        soil_walls_in::<R, 2>(p, s)
    } else {
        soil_walls_in::<R, 3>(p, s)
    }
}

/// [`soil_walls`] over the first `D` components of its pair vectors: in 2-D the third is zero
/// throughout and its terms add exact zeros.
fn soil_walls_in<R: Real, const D: usize>(p: &Params<R>, s: &mut State<R>) {
    let out: Vec<SoilSlots<R>> = (0..s.pos.len())
        .into_par_iter()
        .map(|i| {
            let info = s.info[i];
            if info[1] & INACTIVE != 0 || phase_bits(info[1]) != PHASE_WALL {
                return None;
            }
            let s2 = p.support * p.support;
            let mut g = SoilWallGather::default();
            for_each_neighbour_of(p, s, i, SoilWallGather::<R>::seen(p), |j| {
                let r = pair_vector_in::<R, D>(p, &s.pos[i], &s.pos[j]);
                let r2 = dot_in::<R, D>(r, r);
                if r2 < s2 {
                    g.add::<D>(p, s, j, r, r2);
                }
            });
            Some(g.slots(p, s, i))
        })
        .collect();
    write_soil_walls(s, out);
}

/// Write what [`SoilWallGather::slots`] gave the walls (`Some`): their stress pair and, in
/// `acc.xyz`, the soil's ghost velocity (a wall does not move: its acceleration is free).
pub fn write_soil_walls<R: Real>(s: &mut State<R>, out: Vec<SoilSlots<R>>) {
    for (i, o) in out.into_iter().enumerate() {
        if let Some((a, b, g)) = o {
            s.stress_a[i] = a;
            s.stress_b[i] = b;
            s.acc[i] = [g[0], g[1], g[2], R::zero()];
        }
    }
}

/// A wall particle's sums over the soil around it for [`soil_walls`], gathered pair by pair: in
/// soil_walls's own walk, or in the walls' threads of a coupled density loop
/// (`fluid::fluid_density_soil_walls`), which walk the same neighbours for the walls' pressure.
/// Twin: `SoilWallGather` in shaders/shared/soil_walls_gather.wgsl.
#[derive(Default)]
pub struct SoilWallGather<R> {
    sw: R,
    srho: R,
    sgr: R,
    sgr_solid: R,
    /// Σ ρ_s r_v W and Σ n r_v W along the vertical, for the shear of a tilted layer.
    srv: R,
    srv_pore: R,
    /// The water density around a submerged wall (0: dry).
    rho_water: R,
    ss: [R; 6],
    sv: [R; 3],
}

impl<R: Real> SoilWallGather<R> {
    /// The phases a wall's sums read (a [`phases`] set): the soil, and the water that tells
    /// whether the wall is submerged.
    pub fn seen(p: &Params<R>) -> u32 {
        if p.coupled {
            phases(&[PHASE_WATER, PHASE_SOIL])
        } else {
            phases(&[PHASE_SOIL])
        }
    }

    /// Add neighbour j at pair vector `r` (|r|² = `r2`, within the support).
    #[inline(always)]
    pub fn add<const D: usize>(&mut self, p: &Params<R>, s: &State<R>, j: usize, r: [R; 3], r2: R) {
        let z = R::zero();
        let phase_j = phase_bits(s.info[j][1]);
        if p.coupled && phase_j == PHASE_WATER {
            self.rho_water = p.materials[(s.info[j][1] & MATERIAL_MASK) as usize].rho0;
            return;
        }
        if phase_j != PHASE_SOIL {
            return;
        }
        let v = p.dim as usize - 1;
        let w = p.kernel.w(r2.sqrt());
        let rho_j = s.stress_b[j][3];
        let sj = unpack_stress(&s.stress_a[j], &s.stress_b[j]);
        self.sw = self.sw + w;
        self.srho = self.srho + rho_j * w;
        let gr = dot_in::<R, D>(p.gravity, r) * w;
        self.sgr = self.sgr + rho_j * gr;
        // (1 − n) = ρ̄_s/ρ_g: the solid fraction, for the buoyancy below water.
        let rg = p.soil[(s.info[j][1] & MATERIAL_MASK) as usize].grain_density;
        self.srv = self.srv + rho_j * r[v] * w;
        if rg > z {
            self.sgr_solid = self.sgr_solid + rho_j / rg * gr;
            self.srv_pore = self.srv_pore + (R::one() - rho_j / rg) * r[v] * w;
        }
        for k in 0..6 {
            self.ss[k] = self.ss[k] + sj[k] * w;
        }
        for a in 0..D {
            self.sv[a] = self.sv[a] + s.vel[j][a] * w;
        }
    }

    /// Wall i's stress pair and the soil's ghost velocity (see [`soil_walls`]).
    pub fn slots(&self, p: &Params<R>, s: &State<R>, i: usize) -> (V4<R>, V4<R>, [R; 3]) {
        let z = R::zero();
        let sw = self.sw;
        if sw <= z {
            return ([z; 4], [z; 4], [z; 3]);
        }
        let v = p.dim as usize - 1;
        let mut st = [z; 6];
        for k in 0..6 {
            st[k] = self.ss[k] / sw;
        }
        let weight = (self.sgr - self.rho_water * self.sgr_solid) / sw;
        for sk in st.iter_mut().take(3) {
            *sk = *sk - weight;
        }
        let x_v = s.pos[i][v];
        if p.no_slip && (x_v < p.domain_lo[v] || x_v > p.domain_hi[v]) {
            let column = (self.srv + self.rho_water * self.srv_pore) / sw;
            // [xx, yy, zz, xy, yz, zx]: (x, y) in 2-D; (x, z) and (y, z) in 3-D.
            if v == 1 {
                st[3] = st[3] - p.gravity[0] * column;
            } else {
                st[5] = st[5] - p.gravity[0] * column;
                st[4] = st[4] - p.gravity[1] * column;
            }
        }
        let mut ghost = [z; 3];
        for a in 0..3 {
            let x = s.pos[i][a];
            let normal = x < p.domain_lo[a] || x > p.domain_hi[a];
            let vbar = self.sv[a] / sw;
            ghost[a] = if p.no_slip || normal { -vbar } else { vbar };
            // Free slip: mirror the stress across this normal (st = [xx, yy, zz, xy, yz,
            // zx]); a corner wall flips σ_xy twice and keeps it.
            if normal && !p.no_slip {
                let (k1, k2) = match a {
                    0 => (3, 5),
                    1 => (3, 4),
                    _ => (4, 5),
                };
                st[k1] = -st[k1];
                st[k2] = -st[k2];
            }
        }
        (
            [st[0], st[1], st[2], st[3]],
            [st[4], st[5], z, self.srho / sw],
            ghost,
        )
    }
}

/// Soil momentum (seed eq. 11) at the new stress and density, for soil particle i:
/// a_i = Σ_j m_j (σ_i/ρ_i² + σ_j/ρ_j² + (R_i + R_j) f_ij^4)·∇_i W_ij − Σ_j m_j Π_ij ∇_i W_ij + g − ζ v_i,
/// with f_ij = W_ij/W(dp) (Gray et al. 2001), Monaghan's Π_ij as for the fluid (against walls
/// with their ghost velocity), walls of mass ρ_w V0 and stress as set by [`soil_walls`] (no
/// artificial stress), and ζ the material's settling damping (0 by default).
pub fn soil_forces<R: Real>(p: &Params<R>, s: &mut State<R>) {
    if p.pair_components == 2 {
        soil_forces_in::<R, 2, false>(p, s)
    } else {
        soil_forces_in::<R, 3, false>(p, s)
    }
}

/// [`soil_forces`] with the drag of the fluid around each soil particle gathered in the same
/// walk and integrated over the coming half step (`coupling::DragGather`): a coupled step's
/// soil force loop, after the fluid's (whose accelerations of this step it reads).
pub fn soil_forces_drag<R: Real>(p: &Params<R>, s: &mut State<R>) {
    if p.pair_components == 2 {
        soil_forces_in::<R, 2, true>(p, s)
    } else {
        soil_forces_in::<R, 3, true>(p, s)
    }
}

/// What a soil force loop's thread writes: the acceleration and, folding in the drag, its
/// result.
type SoilForceRow<R> = (V4<R>, Option<(V4<R>, DragSums<R>)>);

/// [`soil_forces`] over the first `D` components of its pair vectors: in 2-D the third is zero
/// throughout and its terms add exact zeros. `DRAG`: [`soil_forces_drag`].
fn soil_forces_in<R: Real, const D: usize, const DRAG: bool>(p: &Params<R>, s: &mut State<R>) {
    let inv_w_dp = R::one() / p.kernel.w(p.spacing);
    // Per particle once rather than per pair: the fluid's volume m/ρ and every particle's
    // 1/ρ_s² (the soil's density in stress_b.w; 0 where it is not positive: such a wall
    // carries nothing). Same bits as per pair.
    let n = s.pos.len();
    let (volume, inv_rho2): (Vec<R>, Vec<R>) = (0..n)
        .into_par_iter()
        .map(|j| {
            let rho = s.stress_b[j][3];
            let inv = if rho > R::zero() {
                R::one() / (rho * rho)
            } else {
                R::zero()
            };
            (s.pos[j][3] / s.vel[j][3], inv)
        })
        .unzip();
    let (pos, vel, infos, pres, stress_a, stress_b, volume, inv_rho2) = (
        &s.pos[..n],
        &s.vel[..n],
        &s.info[..n],
        &s.pres[..n],
        &s.stress_a[..n],
        &s.stress_b[..n],
        &volume[..n],
        &inv_rho2[..n],
    );
    let row = |i: usize| -> Option<SoilForceRow<R>> {
        let info = s.info[i];
        if phase_bits(info[1]) != PHASE_SOIL {
            return None;
        }
        let z = R::zero();
        if info[1] & INACTIVE != 0 {
            return Some(([z; 4], DRAG.then(|| ([z; 4], DragSums::none()))));
        }
        let mat = (info[1] & MATERIAL_MASK) as usize;
        let (m, mi) = (&p.soil[mat], &p.materials[mat]);
        let s2 = p.support * p.support;
        let rho_i = s.stress_b[i][3];
        let sig_i = unpack_stress(&s.stress_a[i], &s.stress_b[i]);
        let ri2 = R::one() / (rho_i * rho_i);
        let art_i = [s.pres[i][0], s.pres[i][1], s.pres[i][2]];
        let use_art = m.artificial_stress > z;
        let v_i = [s.vel[i][0], s.vel[i][1], s.vel[i][2]];
        let mut acc = [z; 3];
        // Pore pressure around the particle: Σ V p W, Σ V W, Σ V p ∇W, Σ V ∇W over water.
        let pore = p.coupled && m.grain_density > z;
        let (mut spw, mut sw) = (z, z);
        let (mut spg, mut sg) = ([z; 3], [z; 3]);
        // Dry, the fluid around is not read.
        let seen = if pore || DRAG {
            phases(&[PHASE_WALL, PHASE_WATER, PHASE_AIR, PHASE_SOIL])
        } else {
            phases(&[PHASE_WALL, PHASE_SOIL])
        };
        let mut drag = DragGather::new(s, i);
        for_each_neighbour_of(p, s, i, seen, |j| {
            // One bounds check for the arrays cut to n.
            if j == i || j >= n {
                return;
            }
            let r = pair_vector_in::<R, D>(p, &pos[i], &pos[j]);
            let r2 = dot_in::<R, D>(r, r);
            if r2 >= s2 {
                return;
            }
            let phase_j = phase_bits(infos[j][1]);
            let is_wall = phase_j == PHASE_WALL;
            let is_fluid = crate::cpu::fluid::is_fluid(phase_j);
            if DRAG && is_fluid {
                drag.add(p, s, i, j, r, r2);
            }
            // Walls complete the kernel with the fluid pressure extrapolated into them.
            if pore && (is_fluid || is_wall) {
                let rr = r2.sqrt();
                let vol_j = if is_wall {
                    p.particle_volume
                } else {
                    volume[j]
                };
                let (w, f) = (p.kernel.w(rr), p.kernel.grad_factor(rr));
                let p_j = pres[j][0];
                sw = sw + vol_j * w;
                spw = spw + vol_j * p_j * w;
                for a in 0..D {
                    sg[a] = sg[a] + vol_j * f * r[a];
                    spg[a] = spg[a] + vol_j * p_j * f * r[a];
                }
                if !is_wall {
                    return;
                }
            }
            if !is_wall && phase_j != PHASE_SOIL {
                return;
            }
            let rho_j = stress_b[j][3];
            // A wall at the very edge of the support may see no soil at all in f32
            // (W rounds to 0 there): it carries nothing.
            if rho_j <= z {
                return;
            }
            let m_j = if is_wall {
                rho_j * p.particle_volume
            } else {
                pos[j][3]
            };
            let sig_j = unpack_stress(&stress_a[j], &stress_b[j]);
            let rj2 = inv_rho2[j];
            // T = σ_i/ρ_i² + σ_j/ρ_j², symmetric, as [xx, yy, zz, xy, yz, zx].
            let mut t = [z; 6];
            for k in 0..6 {
                t[k] = sig_i[k] * ri2 + sig_j[k] * rj2;
            }
            let rr = r2.sqrt();
            if use_art {
                let fw = p.kernel.w(rr) * inv_w_dp;
                let f4 = (fw * fw) * (fw * fw);
                let art_j = if is_wall {
                    [z; 3]
                } else {
                    [pres[j][0], pres[j][1], pres[j][2]]
                };
                if p.dim == 3 {
                    for k in 0..3 {
                        t[k] = t[k] + (art_i[k] + art_j[k]) * f4;
                    }
                } else {
                    t[0] = t[0] + (art_i[0] + art_j[0]) * f4;
                    t[1] = t[1] + (art_i[1] + art_j[1]) * f4;
                    t[3] = t[3] + (art_i[2] + art_j[2]) * f4;
                }
            }
            let f = p.kernel.grad_factor(rr);
            let g = [f * r[0], f * r[1], f * r[2]];
            if D == 2 {
                acc[0] = acc[0] + m_j * (t[0] * g[0] + t[3] * g[1]);
                acc[1] = acc[1] + m_j * (t[3] * g[0] + t[1] * g[1]);
            } else {
                acc[0] = acc[0] + m_j * (t[0] * g[0] + t[3] * g[1] + t[5] * g[2]);
                acc[1] = acc[1] + m_j * (t[3] * g[0] + t[1] * g[1] + t[4] * g[2]);
                acc[2] = acc[2] + m_j * (t[5] * g[0] + t[4] * g[1] + t[2] * g[2]);
            }
            if mi.alpha > z {
                let v_j = if is_wall {
                    [s.acc[j][0], s.acc[j][1], s.acc[j][2]]
                } else {
                    [vel[j][0], vel[j][1], vel[j][2]]
                };
                let vv = [v_i[0] - v_j[0], v_i[1] - v_j[1], v_i[2] - v_j[2]];
                let vr = dot_in::<R, D>(vv, r);
                if vr < z {
                    // One division, as the fluid's twin.
                    let pi_ij = -mi.alpha * mi.sound_speed * (p.h * vr)
                        / ((r2 + p.eta2) * (R::lit(0.5) * (rho_i + rho_j)));
                    for a in 0..D {
                        acc[a] = acc[a] - m_j * pi_ij * g[a];
                    }
                }
            }
        });
        // −(1 − n)∇p per mixture volume, i.e. −∇p/ρ_g per unit soil mass, with ∇p in the
        // difference form Σ V_j (p_j − p̃_i) ∇W (p̃_i the Shepard pore pressure): a uniform
        // pressure gives no force.
        if pore && sw > z {
            let p_tilde = spw / sw;
            for a in 0..D {
                acc[a] = acc[a] - (spg[a] - p_tilde * sg[a]) / m.grain_density;
            }
        }
        let a_i = [
            acc[0] + p.gravity[0] - m.damping * v_i[0],
            acc[1] + p.gravity[1] - m.damping * v_i[1],
            acc[2] + p.gravity[2] - m.damping * v_i[2],
            z,
        ];
        Some((a_i, DRAG.then(|| drag.drag(p, s, i, a_i, R::one()))))
    };
    let n = s.pos.len();
    if !DRAG {
        // The accelerations alone (a soil step collects 20 B a particle, not the drag's 100).
        let out: Vec<Option<V4<R>>> = (0..n)
            .into_par_iter()
            .map(|i| row(i).map(|o| o.0))
            .collect();
        for (a, o) in s.acc.iter_mut().zip(out) {
            if let Some(o) = o {
                *a = o;
            }
        }
        return;
    }
    let out: Vec<Option<SoilForceRow<R>>> = (0..n).into_par_iter().map(row).collect();
    for (a, o) in s.acc.iter_mut().zip(&out) {
        if let Some(o) = o {
            *a = o.0;
        }
    }
    coupling::write_drag(s, out.into_iter().map(|o| o.and_then(|o| o.1)));
}

/// Gather the soil state (the stress pair) and, in coupled scenes, the fluid density's Kahan
/// compensation and the accelerations (the soil's, which the next fluid force loop reads) into
/// the new cell order, like `grid::reorder`.
pub fn reorder_soil<R: Real>(_p: &Params<R>, s: &mut State<R>) {
    let perm = &s.sorted;
    let gather4 =
        |src: &Vec<[R; 4]>| -> Vec<[R; 4]> { perm.par_iter().map(|&j| src[j as usize]).collect() };
    s.stress_a = gather4(&s.stress_a);
    s.stress_b = gather4(&s.stress_b);
    if _p.coupled {
        s.rho_lo = perm.iter().map(|&j| s.rho_lo[j as usize]).collect();
        // The fluid's force loop reads the soil's acceleration of the step before
        // (`coupling::DragGather`).
        s.acc = gather4(&s.acc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The seed's soil: E = 100 MPa, ν = 0.3, tan φ = 0.5, c = 0.
    fn seed_soil() -> SoilParams<f64> {
        SoilParams::new(100e6, 0.3, 0.5, 0.0, 0.0, false)
    }

    #[test]
    fn confined_compression_is_elastic_with_k0() {
        // tan φ = 1: with tan φ = 0.5 the K0 = ν/(1−ν) state of ν = 0.3 lies outside the
        // plane-strain-matched Drucker–Prager cone (f > 0), though inside Mohr–Coulomb.
        let m = SoilParams::<f64>::new(100e6, 0.3, 1.0, 0.0, 0.0, false);
        // Vertical (y) shortening in plane strain: ε̇_yy < 0, ε̇_xx = ε̇_zz = 0.
        let sv = -1e4 / 0.7;
        let s0 = [sv * 0.3 / 0.7, sv, sv * 0.3 / 0.7, 0.0, 0.0, 0.0];
        let r = stress_invariants(&s0);
        assert!(m.alpha_phi * r.0 + r.1 < 0.0, "start inside the cone");
        let u = soil_stress_update(&m, &s0, &[0.0, -1e-3, 0.0, 0.0, 0.0, 0.0], &[0.0; 3], 1e-2);
        let dsv = u.stress[1] - s0[1];
        let dsh = u.stress[0] - s0[0];
        // Constrained modulus K + 4G/3 and lateral ratio ν/(1−ν).
        assert!((dsv / -1e-5 - (m.bulk + 4.0 * m.shear / 3.0)).abs() < 1e-6 * m.bulk);
        assert!((dsh / dsv - 0.3 / 0.7).abs() < 1e-12);
        assert_eq!(u.plastic_strain, 0.0);
    }

    fn lcg(s: &mut u64) -> f64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    #[test]
    fn return_never_leaves_the_cone_and_plastic_states_end_on_it() {
        let mut seed = 99;
        for (k, m) in [
            seed_soil(),
            SoilParams::new(100e6, 0.3, 0.5, 5e3, 0.0, false),
            SoilParams::new(20e6, 0.25, 0.8, 1e4, 0.2, false),
            SoilParams::new(50e6, 0.35, 0.0, 2e4, 0.0, false),
        ]
        .iter()
        .enumerate()
        {
            let mut plastic = 0;
            for _ in 0..20_000 {
                let p = 1e5 * (lcg(&mut seed) - 0.3);
                let s: [f64; 6] = std::array::from_fn(|i| {
                    if i < 3 {
                        p + 3e4 * lcg(&mut seed)
                    } else {
                        3e4 * lcg(&mut seed)
                    }
                });
                let e: [f64; 6] = std::array::from_fn(|_| 1e-2 * lcg(&mut seed));
                let w: [f64; 3] = std::array::from_fn(|_| 1e-1 * lcg(&mut seed));
                let u = soil_stress_update(m, &s, &e, &w, 1e-3);
                let (i1, sj2) = stress_invariants(&u.stress);
                let scale = 1e-9 * (i1.abs() + sj2 + m.k_c + 1.0);
                let f = yield_function(m, &u.stress);
                assert!(
                    f <= scale * 1e3,
                    "material {k}: f = {f} after the return (σ = {:?})",
                    u.stress
                );
                if u.plastic_strain > 0.0 {
                    plastic += 1;
                    let at_apex = sj2 <= scale * 1e3;
                    assert!(
                        f.abs() <= scale * 1e3 || at_apex,
                        "material {k}: plastic state off the cone, f = {f}"
                    );
                }
            }
            assert!(
                plastic > 1000,
                "material {k}: the test hardly reached plasticity ({plastic})"
            );
        }
    }

    #[test]
    fn k0_state_of_the_seed_soil_is_at_yield_in_drucker_prager() {
        // A fact the geostatic initialisation of issue 3 must respect: σ_h/σ_v = ν/(1−ν) with
        // ν = 0.3 and tan φ = 0.5 violates the plane-strain-matched cone.
        let m = seed_soil();
        let sv = -1e5;
        let k0 = 0.3 / 0.7;
        assert!(yield_function(&m, &[k0 * sv, sv, k0 * sv, 0.0, 0.0, 0.0]) > 0.0);
    }

    #[test]
    fn elastic_states_are_not_returned() {
        let m = seed_soil();
        let s = [-8e4, -1e5, -8e4, 1e3, 0.0, 0.0];
        let u = soil_stress_update(&m, &s, &[1e-6, -1e-6, 0.0, 0.0, 0.0, 0.0], &[0.0; 3], 1e-3);
        let mut e = SoilParams {
            elastic_only: true,
            ..m
        };
        let v = soil_stress_update(&e, &s, &[1e-6, -1e-6, 0.0, 0.0, 0.0, 0.0], &[0.0; 3], 1e-3);
        assert_eq!(u.stress, v.stress);
        assert_eq!(u.plastic_strain, 0.0);
        e.elastic_only = false;
        assert!(yield_function(&e, &u.stress) < 0.0);
    }

    #[test]
    fn jaumann_rate_is_objective_in_rigid_rotation() {
        // A pre-stressed block rotating rigidly about z through 90°: ε̇ = 0, spin ω_xy = −Ω
        // for v = Ω × x. Invariants must stay, and σ_xx and σ_yy must trade places.
        let m = SoilParams::<f64>::new(100e6, 0.3, 0.5, 0.0, 0.0, true);
        let omega = 2.0;
        let n = 4000;
        let dt = std::f64::consts::FRAC_PI_2 / omega / n as f64;
        let s0 = [-1e5, -3e5, -2e5, 0.0, 0.0, 0.0];
        let mut s = s0;
        for k in 0..n {
            s = soil_stress_update(&m, &s, &[0.0; 6], &[-omega, 0.0, 0.0], dt).stress;
            if k + 1 == n / 2 {
                // At 45° the stress has turned with the material: σ_xy = (σ_xx − σ_yy)/2 of
                // the start (R σ Rᵀ), which also fixes the sign of the corotational term.
                let want = 0.5 * (s0[0] - s0[1]);
                assert!(
                    (s[3] - want).abs() < 0.02 * want.abs(),
                    "σ_xy at 45°: {} (want {want})",
                    s[3]
                );
            }
        }
        let (a, b) = (stress_invariants(&s0), stress_invariants(&s));
        assert!((b.0 - a.0).abs() / a.0.abs() < 0.01, "I1 {} → {}", a.0, b.0);
        assert!((b.1 - a.1).abs() / a.1 < 0.01, "√J2 {} → {}", a.1, b.1);
        assert!(
            (s[0] - s0[1]).abs() < 0.02 * s0[1].abs() && (s[1] - s0[0]).abs() < 0.02 * s0[1].abs(),
            "{s:?}"
        );
    }

    #[test]
    fn simple_shear_saturates_at_the_mohr_coulomb_strength() {
        // Isochoric simple shear at constant mean stress (ψ = 0): √J₂ rises elastically, then
        // stays at −α_φ I₁ + k_c.
        for c in [0.0, 1e4] {
            let m = SoilParams::<f64>::new(100e6, 0.3, 0.5, c, 0.0, false);
            let mut s = [-1e5, -1e5, -1e5, 0.0, 0.0, 0.0];
            let mut eps_p = 0.0;
            for _ in 0..2000 {
                let u =
                    soil_stress_update(&m, &s, &[0.0, 0.0, 0.0, 1e-2, 0.0, 0.0], &[0.0; 3], 1e-3);
                s = u.stress;
                eps_p += u.plastic_strain;
            }
            let (i1, sj2) = stress_invariants(&s);
            assert!((i1 + 3e5).abs() < 1e-6 * 3e5, "mean stress drifted: {i1}");
            let strength = -m.alpha_phi * i1 + m.k_c;
            assert!(
                (sj2 - strength).abs() < 1e-9 * strength,
                "√J2 = {sj2}, strength {strength}"
            );
            // Total shear strain 2·ε_xy = 0.04; the elastic part is √J2/G ≈ 2e-4.
            assert!(eps_p > 0.01, "plastic strain {eps_p}");
        }
    }

    #[test]
    fn simple_shear_saturates_at_the_mu_of_its_inertial_number() {
        // Shear with μ(I): √J₂ saturates at −α(μ(I)) I₁ with I = γ̇ d √ρ_g/√P, for shear rates
        // from quasi-static to I ≫ I0, above the static strength.
        let (mu_s, mu_2, i0, d, rho_g) = (0.38, 0.64, 0.279, 1e-3, 2650.0);
        let pressure = 1e4;
        // x–y shear, y–z shear (3-D) and pure shear: each of shear rate γ̇ = √(2 D′:D′).
        let rates = |g: f64| {
            [
                [0.0, 0.0, 0.0, 0.5 * g, 0.0, 0.0],
                [0.0, 0.0, 0.0, 0.0, 0.5 * g, 0.0],
                [0.5 * g, -0.5 * g, 0.0, 0.0, 0.0, 0.0],
            ]
        };
        for (gamma, form) in [0.0, 10.0, 100.0, 1000.0, 1e4]
            .into_iter()
            .flat_map(|g| (0..3).map(move |k| (g, k)))
        {
            let mut m = SoilParams::<f64>::new(100e6, 0.3, mu_s, 0.0, 0.0, false);
            m.mu_2 = mu_2;
            m.inertial_i0 = i0;
            m.inertial_scale = d * f64::sqrt(rho_g);
            let mut s = [-pressure, -pressure, -pressure, 0.0, 0.0, 0.0];
            // As many steps as it takes to pass the elastic range.
            let dt = if gamma > 0.0 { 0.02 / gamma } else { 1.0 };
            let rate = rates(gamma)[form];
            for _ in 0..200 {
                s = soil_stress_update(&m, &s, &rate, &[0.0; 3], dt).stress;
            }
            let (i1, sj2) = stress_invariants(&s);
            let inertial = gamma * d / (pressure / rho_g).sqrt();
            let mu = mu_s + (mu_2 - mu_s) * inertial / (i0 + inertial);
            let strength = -i1 * mu / (9.0 + 12.0 * mu * mu).sqrt();
            if gamma == 0.0 {
                assert_eq!(sj2, 0.0, "at rest the stress stays isotropic");
                continue;
            }
            assert!(
                (sj2 - strength).abs() < 1e-9 * strength,
                "form {form}, γ̇ = {gamma}/s, I = {inertial:.4}: √J2 = {sj2}, μ(I)'s strength \
                 {strength}"
            );
            // The rate-independent soil saturates at μs's strength, below.
            let static_strength = -i1 * m.alpha_phi;
            assert!(strength > static_strength, "γ̇ = {gamma}/s");
        }
    }
}
