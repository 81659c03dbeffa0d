//! Time integration (kick–drift–kick, DESIGN §2.6): the CPU twins of `shaders/frame_begin.wgsl`,
//! `kick_drift.wgsl`, `kick.wgsl` and `dt_reduce.wgsl`.
//!
//! One step: v_{n+½} = v_n + ½dt a_n, x_{n+1} = x_n + dt v_{n+½} (kick_drift); the density
//! ρ_{n+1} = ρ_n + dt·dρ/dt(x_{n+1}, v_{n+½}) (fluid_density); forces at x_{n+1}, ρ_{n+1};
//! v_{n+1} = v_{n+½} + ½dt a_{n+1} (kick); the next dt from the new state (dt_reduce).

use super::{Params, Real, State};
use crate::model::{material_index, phase_bits, INACTIVE, MATERIAL_FIXED, NO_PARTICLE};
use crate::physics::{PHASE_SOIL, PHASE_WALL};
use rayon::prelude::*;

/// Time step candidates of inert particles: never the minimum.
pub const DT_NONE: f64 = 3.0e38;

/// Neither a wall, nor inactive, nor of a fixed material.
fn movable<R: Real>(p: &Params<R>, info: [u32; 2]) -> bool {
    info[1] & INACTIVE == 0
        && phase_bits(info[1]) != PHASE_WALL
        && p.materials[material_index(info[1])].flags & MATERIAL_FIXED == 0
}

/// Start a frame: elapsed = 0, first dt = min(dt_cfl, target), dispatches armed (unless the
/// watchdog has fired).
pub fn frame_begin<R: Real>(_p: &Params<R>, s: &mut State<R>) {
    let c = &mut s.clock;
    c.elapsed = R::zero();
    c.elapsed_lo = R::zero();
    c.dt = c.dt_cfl.min(c.frame_end);
    s.armed = c.bad_id == NO_PARTICLE;
    if !s.armed {
        c.dt = R::zero();
    }
}

pub fn kick_drift<R: Real>(p: &Params<R>, s: &mut State<R>) {
    let dt = s.clock.dt;
    let half = dt * R::lit(0.5);
    // Coupled scenes kick with the drag-integrated accelerations.
    let acc = if p.coupled { &s.acc_eff } else { &s.acc };
    let (pos, vel, info) = (&mut s.pos, &mut s.vel, &s.info);
    pos.par_iter_mut()
        .zip(vel.par_iter_mut())
        .enumerate()
        .for_each(|(i, (x, v))| {
            if !movable(p, info[i]) {
                return;
            }
            let a = acc[i];
            for k in 0..3 {
                v[k] = v[k] + half * a[k];
                x[k] = x[k] + dt * v[k];
                // Periodic axes: back into [0, L).
                let l = p.period[k];
                if l > R::zero() {
                    x[k] = x[k] - l * (x[k] / l).floor();
                }
            }
        });
}

#[inline]
fn finite_bits(x: f32) -> bool {
    x.to_bits() & 0x7f80_0000 != 0x7f80_0000
}

/// Second half kick and the new density; the watchdog (non-finite values, speed beyond the limit, density outside
/// its band) and each particle's time-step candidate
/// dt_i = C·min(h/(c + |v_i|), √(h/|a_i|)).
// Negated comparisons on purpose in the watchdog: a NaN fails them.
#[allow(clippy::neg_cmp_op_on_partial_ord, clippy::nonminimal_bool)]
pub fn kick<R: Real>(p: &Params<R>, s: &mut State<R>) {
    let dt = s.clock.dt;
    let half = dt * R::lit(0.5);
    let none = R::lit(DT_NONE);
    let acc = if p.coupled { &s.acc_eff } else { &s.acc };
    let (vel, info, pos, rho_new, stress_b) =
        (&mut s.vel, &s.info, &s.pos, &s.rho_new, &s.stress_b);
    let results: Vec<(R, u32)> = vel
        .par_iter_mut()
        .enumerate()
        .map(|(i, v)| {
            if !movable(p, info[i]) {
                return (none, NO_PARTICLE);
            }
            let a = acc[i];
            for k in 0..3 {
                v[k] = v[k] + half * a[k];
            }
            // Soil keeps its continuity density with its stress (soil_stress).
            v[3] = if phase_bits(info[i][1]) == PHASE_SOIL {
                stress_b[i][3]
            } else {
                rho_new[i]
            };
            let m = &p.materials[material_index(info[i][1])];
            let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let amag = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            // Pore water (coupled scenes) has its density band checked on the true density in
            // fluid_density.
            let ratio = if p.coupled && crate::cpu::fluid::is_fluid(m.phase) {
                R::one()
            } else {
                v[3] / m.rho0
            };
            let finite = [v[0], v[1], v[2], v[3], pos[i][0], pos[i][1], pos[i][2]]
                .iter()
                .all(|x| finite_bits(x.to_f32().unwrap_or(f32::NAN)));
            let margin = R::lit(0.5) * p.spacing;
            let inside = (0..p.dim as usize).all(|a| {
                let x = pos[i][a];
                !((p.walled_faces & (1 << (2 * a)) != 0 && x < p.domain_lo[a] - margin)
                    || (p.walled_faces & (1 << (2 * a + 1)) != 0 && x > p.domain_hi[a] + margin))
            });
            let bad = !finite
                || !inside
                || !(speed <= p.speed_limit)
                || !(ratio >= p.density_ratio_lo && ratio <= p.density_ratio_hi);
            let dt_v = p.h / (m.sound_speed + speed);
            let dt_a = (p.h / amag.max(R::lit(1e-20))).sqrt();
            (
                p.cfl * dt_v.min(dt_a),
                if bad { info[i][0] } else { NO_PARTICLE },
            )
        })
        .collect();
    let mut bad = s.clock.bad_id;
    for (k, (d, b)) in results.into_iter().enumerate() {
        s.dt_cand[k] = d;
        bad = bad.min(b);
    }
    s.clock.bad_id = bad;
}

/// Advance the clock by the step just taken, reduce the next dt, and disarm at the frame's end
/// or when the watchdog fired.
pub fn dt_reduce<R: Real>(p: &Params<R>, s: &mut State<R>) {
    let m = s.dt_cand.iter().fold(R::lit(DT_NONE), |a, &b| a.min(b));
    let c = &mut s.clock;
    // Kahan summation of the frame clock (true time = elapsed − elapsed_lo).
    let y = c.dt - c.elapsed_lo;
    let t = c.elapsed + y;
    c.elapsed_lo = (t - c.elapsed) - y;
    c.elapsed = t;
    if c.dt > R::zero() {
        c.step += 1;
    }
    c.dt_cfl = m.min(p.dt_max);
    let rem = (c.frame_end - c.elapsed) + c.elapsed_lo;
    if c.bad_id != NO_PARTICLE {
        c.bad_step = c.step;
        c.bad_elapsed = c.elapsed;
        c.dt = R::zero();
        s.armed = false;
    } else if rem <= c.frame_end * R::lit(1e-6) {
        c.dt = R::zero();
        s.armed = false;
    } else {
        c.dt = c.dt_cfl.min(rem);
    }
}
