//! GPU = CPU: stage-by-stage and N-step comparison of the two engines (`sanso check`).
//!
//! Tolerances (both engines run f32 and sum neighbours in the same cell-sorted order):
//! - integer buffers (cells, counts, scans, sorted order, ids) must match exactly;
//! - fields produced by a few arithmetic operations per particle (kicks, drift, equation of
//!   state, clock) within 1e-5 of the field's largest magnitude: a few f32 ulps, the room WGSL
//!   leaves for fused multiply–add and division;
//! - neighbour sums (accelerations, density rate, wall pressure) within 5e-4 of the field's
//!   largest magnitude: each of ~30 terms may carry a relative error of ~1e-7 (FMA contraction,
//!   the GPU's pow), and the terms — each up to ~100× the result in a resting fluid, where
//!   pressure balances gravity — cancel. Measured on lavapipe: 0 to 2.4e-4. A 2 % change of the
//!   artificial viscosity in the shader alone shows as 9.5e-4 and fails.
//! - an N-step run: positions within 1e-3 spacing RMS (the bound), since the two
//!   dt sequences differ in the last bits and the differences grow with the flow's sensitivity.

use crate::case::Scene;
use crate::effects::{step_passes, Pass};
use crate::engine::{Engine, Snapshot};

#[derive(Clone, Debug)]
pub struct FieldDiff {
    pub stage: String,
    pub field: &'static str,
    /// max |gpu − cpu| / max |cpu| (floats), or the fraction of differing entries (integers).
    pub rel: f64,
    pub tol: f64,
}

impl FieldDiff {
    pub fn ok(&self) -> bool {
        self.rel <= self.tol
    }
}

fn rel4(a: &[[f32; 4]], b: &[[f32; 4]], comps: std::ops::Range<usize>) -> f64 {
    let scale = b
        .iter()
        .flat_map(|v| v[comps.clone()].iter())
        .fold(0f64, |m, x| m.max(x.abs() as f64))
        .max(1e-30);
    abs4(a, b, comps) / scale
}

/// The largest |a − b| over components `comps`, for fields whose natural scale is 1.
fn abs4(a: &[[f32; 4]], b: &[[f32; 4]], comps: std::ops::Range<usize>) -> f64 {
    if a.len() != b.len() {
        return f64::INFINITY;
    }
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            comps
                .clone()
                .map(move |k| (x[k] as f64 - y[k] as f64).abs())
        })
        .fold(
            0f64,
            |m, d| if d.is_nan() { f64::INFINITY } else { m.max(d) },
        )
}

fn rel1(a: &[f32], b: &[f32]) -> f64 {
    let scale = b.iter().fold(0f64, |m, x| m.max(x.abs() as f64)).max(1e-30);
    let diff = a.iter().zip(b).fold(0f64, |m, (x, y)| {
        let d = (*x as f64 - *y as f64).abs();
        if d.is_nan() {
            f64::INFINITY
        } else {
            m.max(d)
        }
    });
    diff / scale
}

fn mismatch<T: PartialEq>(a: &[T], b: &[T]) -> f64 {
    if a.len() != b.len() {
        return 1.0;
    }
    a.iter().zip(b).filter(|(x, y)| x != y).count() as f64 / a.len().max(1) as f64
}

const TOL_LOCAL: f64 = 1e-5;
const TOL_SUM: f64 = 5e-4;

/// A particle's slots that the soil's reorder moves, by id: (id, stress_a, stress_b, acc,
/// rho_lo).
type SoilRow = (u32, [f32; 4], [f32; 4], [f32; 4], f32);

/// Compare the buffers a stage writes (`before`: the state both engines started the stage from;
/// `summed`: the water's density is its kernel sum, `simulation.equal_mass_water`).
pub fn compare_stage(
    pass: Pass,
    before: &Snapshot,
    gpu: &Snapshot,
    cpu: &Snapshot,
    summed: bool,
) -> Vec<FieldDiff> {
    use Pass::*;
    match pass {
        FrameBegin | KickDrift | GridClear | GridCount | GridScanBlocks | GridScanTop
        | GridScanApply | GridScatter | GridSortCells | Reorder | ReorderFluid | Kick
        | DtReduce => compare_integrator_and_grid(pass, gpu, cpu),
        FluidDensity
        | FluidDensitySoilWalls
        | FluidPressure
        | FluidForces
        | FluidForcesDrag
        | FluidPorosity
        | Drag
        | DragFromSums => compare_fluid(pass, gpu, cpu, summed),
        ReorderSoil | SoilStress | SoilWalls | SoilForces | SoilForcesDrag => {
            compare_soil(pass, before, gpu, cpu)
        }
    }
}

/// A field's difference in `pass`'s comparison: (field, relative difference, tolerance).
fn differ(pass: Pass) -> impl Fn(&'static str, f64, f64) -> FieldDiff {
    move |field, rel, tol| FieldDiff {
        stage: pass.name().to_string(),
        field,
        rel,
        tol,
    }
}

/// The clock's largest relative difference (elapsed, dt, dt_cfl), or 1 where an integer differs.
fn clock_diff(gpu: &Snapshot, cpu: &Snapshot) -> f64 {
    let (g, c) = (&gpu.clock, &cpu.clock);
    let f = [(g.elapsed, c.elapsed), (g.dt, c.dt), (g.dt_cfl, c.dt_cfl)];
    let r = f
        .iter()
        .map(|(a, b)| ((a - b).abs() as f64) / (b.abs() as f64).max(1e-30))
        .fold(0f64, f64::max);
    let ints = (g.step != c.step || g.bad_id != c.bad_id || gpu.armed != cpu.armed) as u32 as f64;
    r.max(ints)
}

/// The integrator's and the neighbour grid's stages: exact where the integers decide, a local
/// update's tolerance where floats are combined per particle.
fn compare_integrator_and_grid(pass: Pass, gpu: &Snapshot, cpu: &Snapshot) -> Vec<FieldDiff> {
    let d = differ(pass);
    // The cell counts, and each cell's count of fluid and soil particles, exact.
    let cell_counts = || {
        vec![
            d(
                "cell_count",
                mismatch(&gpu.cell_count, &cpu.cell_count),
                0.0,
            ),
            d(
                "cell_mobile",
                mismatch(&gpu.cell_mobile, &cpu.cell_mobile),
                0.0,
            ),
        ]
    };
    match pass {
        Pass::FrameBegin => vec![d("clock", clock_diff(gpu, cpu), TOL_LOCAL)],
        Pass::KickDrift => vec![
            d("pos.xyz", rel4(&gpu.pos, &cpu.pos, 0..3), TOL_LOCAL),
            d("vel", rel4(&gpu.vel, &cpu.vel, 0..4), TOL_LOCAL),
        ],
        Pass::GridClear => cell_counts(),
        Pass::GridCount => {
            let mut v = vec![d("cell_of", mismatch(&gpu.cell_of, &cpu.cell_of), 0.0)];
            v.extend(cell_counts());
            v.push(d("info", mismatch(&gpu.info, &cpu.info), 0.0));
            // A non-finite position is the watchdog's.
            v.push(d(
                "clock.bad_id",
                (gpu.clock.bad_id != cpu.clock.bad_id) as u32 as f64,
                0.0,
            ));
            v
        }
        Pass::GridScanBlocks => vec![d(
            "block_sums",
            mismatch(&gpu.block_sums, &cpu.block_sums),
            0.0,
        )],
        Pass::GridScanTop => vec![d(
            "block_sums",
            mismatch(&gpu.block_sums, &cpu.block_sums),
            0.0,
        )],
        Pass::GridScanApply => vec![d(
            "cell_start",
            mismatch(&gpu.cell_start, &cpu.cell_start),
            0.0,
        )],
        // The order inside a cell after the scatter depends on thread timing: compare each
        // cell's set of particles.
        Pass::GridScatter => {
            let sorted_sets = |s: &Snapshot| {
                let mut v = s.sorted.clone();
                for c in 0..s.cell_start.len() - 1 {
                    let (lo, hi) = (s.cell_start[c] as usize, s.cell_start[c + 1] as usize);
                    if lo <= hi && hi <= v.len() {
                        v[lo..hi].sort();
                    }
                }
                v
            };
            vec![
                d(
                    "sorted (as sets per cell)",
                    mismatch(&sorted_sets(gpu), &sorted_sets(cpu)),
                    0.0,
                ),
                d(
                    "cell_count",
                    mismatch(&gpu.cell_count, &cpu.cell_count),
                    0.0,
                ),
            ]
        }
        Pass::GridSortCells => {
            let active = cpu.cell_start[cpu.cell_start.len() - 2] as usize;
            let tail = |s: &Snapshot| {
                let mut v = s.sorted[active.min(s.sorted.len())..].to_vec();
                v.sort();
                v
            };
            vec![
                d(
                    "sorted (cells)",
                    mismatch(
                        &gpu.sorted[..active.min(gpu.sorted.len())],
                        &cpu.sorted[..active],
                    ),
                    0.0,
                ),
                d(
                    "sorted (inactive, as a set)",
                    mismatch(&tail(gpu), &tail(cpu)),
                    0.0,
                ),
            ]
        }
        Pass::Reorder => {
            // The sentinel range of inactive particles may be in another order: compare by id.
            let by_id = |s: &Snapshot| {
                let mut v: Vec<([u32; 2], [f32; 4], [f32; 4])> = (0..s.info.len())
                    .map(|k| (s.info[k], s.pos[k], s.vel[k]))
                    .collect();
                v.sort_by_key(|e| e.0[0]);
                v
            };
            let (g, c) = (by_id(gpu), by_id(cpu));
            let gp: Vec<[f32; 4]> = g.iter().map(|e| e.1).collect();
            let cp: Vec<[f32; 4]> = c.iter().map(|e| e.1).collect();
            let gv: Vec<[f32; 4]> = g.iter().map(|e| e.2).collect();
            let cv: Vec<[f32; 4]> = c.iter().map(|e| e.2).collect();
            let active = cpu.cell_start[cpu.cell_start.len() - 2] as usize;
            vec![
                d("pos", rel4(&gp, &cp, 0..4), 0.0),
                d("vel", rel4(&gv, &cv, 0..4), 0.0),
                d(
                    "info (cells)",
                    mismatch(&gpu.info[..active.min(gpu.info.len())], &cpu.info[..active]),
                    0.0,
                ),
            ]
        }
        // A permutation: exact, by id (the sentinel range may be in another order).
        Pass::ReorderFluid => {
            let by_id = |s: &Snapshot, f: &dyn Fn(usize) -> [f32; 4]| {
                let mut v: Vec<(u32, [f32; 4])> =
                    (0..s.info.len()).map(|k| (s.info[k][0], f(k))).collect();
                v.sort_by_key(|e| e.0);
                v.into_iter().map(|e| e.1).collect::<Vec<_>>()
            };
            let mut v = vec![d(
                "pres",
                rel4(
                    &by_id(gpu, &|k| gpu.pres[k]),
                    &by_id(cpu, &|k| cpu.pres[k]),
                    0..4,
                ),
                0.0,
            )];
            if !gpu.density_gradient.is_empty() {
                v.push(d(
                    "density_gradient",
                    rel4(
                        &by_id(gpu, &|k| gpu.density_gradient[k]),
                        &by_id(cpu, &|k| cpu.density_gradient[k]),
                        0..4,
                    ),
                    0.0,
                ));
            }
            v
        }
        Pass::Kick => vec![
            d("vel", rel4(&gpu.vel, &cpu.vel, 0..4), TOL_LOCAL),
            d("dt_cand", rel1(&gpu.dt_cand, &cpu.dt_cand), TOL_LOCAL),
            d(
                "clock.bad_id",
                (gpu.clock.bad_id != cpu.clock.bad_id) as u32 as f64,
                0.0,
            ),
        ],
        Pass::DtReduce => vec![d("clock", clock_diff(gpu, cpu), TOL_LOCAL)],
        _ => unreachable!("{} is not a stage of this group", pass.name()),
    }
}

/// The fluid and coupling stages: neighbour sums within TOL_SUM, per-particle results within
/// TOL_LOCAL.
fn compare_fluid(pass: Pass, gpu: &Snapshot, cpu: &Snapshot, summed: bool) -> Vec<FieldDiff> {
    let d = differ(pass);
    match pass {
        // ρ_new = ρ + dt·dρ/dt: the sum's error enters scaled by dt, so compare the increment.
        Pass::FluidDensity | Pass::FluidDensitySoilWalls => {
            let inc = |s: &Snapshot| {
                s.rho_new
                    .iter()
                    .zip(&s.vel)
                    .map(|(r, v)| r - v[3])
                    .collect::<Vec<f32>>()
            };
            // A summed density (equal-mass water) is a fresh sum of some thirty terms in each
            // engine's own order, not ρ plus an increment: two sums differ by a few ulps of ρ
            // whatever their accuracy. Where the change is small beside ρ (water that starts
            // at its calibrated density: the submerged column's first summed step changes ρ by
            // 2e-5 of it, and GL's sums differ from the CPU's by a third of an ulp, 1.6e-3 of
            // the change) the bound widens by 4ε of the density. The continuity's increment
            // keeps TOL_SUM.
            let scale = |x: &[f32]| x.iter().fold(0f64, |m, x| m.max(x.abs() as f64)).max(1e-30);
            let ulps = if summed {
                4.0 * f32::EPSILON as f64 * scale(&cpu.rho_new) / scale(&inc(cpu))
            } else {
                0.0
            };
            let mut v = vec![
                d("rho_new − rho", rel1(&inc(gpu), &inc(cpu)), TOL_SUM + ulps),
                d("rho_new", rel1(&gpu.rho_new, &cpu.rho_new), TOL_LOCAL),
                // The walls' extrapolated pressure and ghost velocity (a neighbour sum); the
                // other particles' entries are the stage's inputs, untouched by both.
                d("pres (walls)", rel4(&gpu.pres, &cpu.pres, 0..4), TOL_SUM),
                // Coupled scenes: the watchdog's density band on the true density.
                d(
                    "clock.bad_id",
                    (gpu.clock.bad_id != cpu.clock.bad_id) as u32 as f64,
                    0.0,
                ),
            ];
            // Coupled scenes: the Kahan compensation (a few ulps of ρ̄, so compared against
            // the increment's scale; a compiler that reassociated it away gives zeros here).
            if cpu.rho_lo.iter().any(|x| *x != 0.0) {
                let scale = inc(cpu).iter().fold(0f32, |m, x| m.max(x.abs())).max(1e-30);
                let diff = gpu
                    .rho_lo
                    .iter()
                    .zip(&cpu.rho_lo)
                    .fold(0f32, |m, (a, b)| m.max((a - b).abs()));
                v.push(d("rho_lo (Kahan)", (diff / scale) as f64, TOL_SUM));
            }
            // Coupled scenes: the porosity the same walk sums (a ratio of neighbour sums), in
            // the gradient's w, and the saturation (all ones without air).
            if !gpu.density_gradient.is_empty() {
                v.push(d(
                    "density_gradient.w (porosity)",
                    rel4(&gpu.density_gradient, &cpu.density_gradient, 3..4),
                    TOL_SUM,
                ));
            }
            v.push(d(
                "saturation",
                rel1(&gpu.saturation, &cpu.saturation),
                TOL_SUM,
            ));
            if pass == Pass::FluidDensitySoilWalls {
                v.extend(soil_wall_fields(pass, gpu, cpu));
            }
            v
        }
        Pass::FluidPressure => vec![
            d("pres", rel4(&gpu.pres, &cpu.pres, 0..4), TOL_SUM),
            d(
                "vel.w (wall density)",
                rel4(&gpu.vel, &cpu.vel, 3..4),
                TOL_SUM,
            ),
            // The porosity handed on (a copy: exact).
            d("porosity", rel1(&gpu.porosity, &cpu.porosity), TOL_LOCAL),
        ],
        // Where the loop gathers the next step's density gradient (a sum through an inverse,
        // as the gradient stage's), that too; elsewhere the field is untouched, or absent.
        Pass::FluidForces | Pass::FluidForcesDrag => {
            let mut v = vec![d("acc.xyz", rel4(&gpu.acc, &cpu.acc, 0..3), TOL_SUM)];
            if !gpu.density_gradient.is_empty() {
                v.push(d(
                    "density_gradient.xyz",
                    rel4(&gpu.density_gradient, &cpu.density_gradient, 0..3),
                    TOL_SUM,
                ));
            }
            if pass == Pass::FluidForcesDrag {
                v.extend(drag_fields(pass, gpu, cpu));
            }
            v
        }
        // The fluid's porosity for the next density loop, and its rate (set to 0).
        Pass::FluidPorosity => vec![d(
            "pres.zw (porosity, its rate)",
            rel4(&gpu.pres, &cpu.pres, 2..4),
            TOL_SUM,
        )],
        Pass::Drag => drag_fields(pass, gpu, cpu),
        // Per particle from the kept sums, but the closed form's terms cancel where the
        // coupling is stiff (Δ/τ far above the result): the drag's tolerance.
        Pass::DragFromSums => vec![d(
            "acc_eff.xyz",
            rel4(&gpu.acc_eff, &cpu.acc_eff, 0..3),
            TOL_SUM,
        )],

        _ => unreachable!("{} is not a stage of this group", pass.name()),
    }
}

/// The drag-integrated acceleration mixes neighbour sums (other layer's velocity and
/// acceleration) with the exponential factor: a neighbour-sum tolerance. So do the sums
/// it keeps; the normal into the soil as (1 − share) n̂, which is continuous where the
/// share reaches 1 (there the normal is not kept, and the two engines' shares may fall
/// on either side of 1 by an ulp), against its natural scale 1: inside a soil every
/// share is 1 to rounding and the field's own largest value is rounding noise.
///
/// In a force loop that gathers the drag, the closed form takes the loop's own acceleration,
/// which carries the force sum's rounding already. The closed form is linear in it with
/// weights in [0, 1], so that error passes into a_eff at most at its own size: there a_eff is
/// measured against the scale of the accelerations, not its own, which in a stiff coupling is
/// the small difference of the force and the nearly equal drag (on lavapipe the periodic
/// permeameter of tests/gpu_cpu.rs differed by 5.2e-4 of a_eff's own scale; `sanso check
/// cases/permeameter_2d.toml --steps 20` gives 7.9e-6 of the accelerations').
fn drag_fields(pass: Pass, gpu: &Snapshot, cpu: &Snapshot) -> Vec<FieldDiff> {
    let d = differ(pass);
    let in_loop = matches!(pass, Pass::FluidForcesDrag | Pass::SoilForcesDrag);
    let acc_eff = if in_loop {
        let scale = [&cpu.acc, &cpu.acc_eff]
            .iter()
            .flat_map(|v| v.iter().flat_map(|x| x[..3].iter()))
            .fold(0f64, |m, x| m.max(x.abs() as f64))
            .max(1e-30);
        abs4(&gpu.acc_eff, &cpu.acc_eff, 0..3) / scale
    } else {
        rel4(&gpu.acc_eff, &cpu.acc_eff, 0..3)
    };
    let surface = |s: &Snapshot| -> Vec<[f32; 4]> {
        s.drag_surface
            .iter()
            .map(|v| {
                let t = 1.0 - v[3];
                [t * v[0], t * v[1], t * v[2], v[3]]
            })
            .collect()
    };
    let (va, vb) = (&gpu.drag_velocity, &cpu.drag_velocity);
    let (aa, ab) = (&gpu.drag_acceleration, &cpu.drag_acceleration);
    let (sa, sb) = (surface(gpu), surface(cpu));
    vec![
        d("acc_eff.xyz", acc_eff, TOL_SUM),
        d("drag_velocity.xyz", rel4(va, vb, 0..3), TOL_SUM),
        d(
            "drag_velocity.w (layer density)",
            rel4(va, vb, 3..4),
            TOL_SUM,
        ),
        d("drag_acceleration.xyz", rel4(aa, ab, 0..3), TOL_SUM),
        d("drag_acceleration.w (K̄)", rel4(aa, ab, 3..4), TOL_SUM),
        d("drag_surface (1 − share) n̂", abs4(&sa, &sb, 0..3), TOL_SUM),
        d("drag_surface.w (share)", rel4(&sa, &sb, 3..4), TOL_SUM),
    ]
}

/// What the walls take from the soil (`soil_walls`, or the walls' threads of a coupled density
/// loop): neighbour sums, each compared over the walls' rows alone, where the soil's ghost
/// velocity shares `acc` with the other particles' accelerations.
fn soil_wall_fields(pass: Pass, gpu: &Snapshot, cpu: &Snapshot) -> Vec<FieldDiff> {
    let d = differ(pass);
    let walls = |s: &Snapshot, f: fn(&Snapshot) -> &Vec<[f32; 4]>| -> Vec<[f32; 4]> {
        f(s).iter()
            .zip(&s.info)
            .filter(|(_, inf)| crate::model::phase_bits(inf[1]) == crate::physics::PHASE_WALL)
            .map(|(v, _)| *v)
            .collect()
    };
    let pair = |f: fn(&Snapshot) -> &Vec<[f32; 4]>| (walls(gpu, f), walls(cpu, f));
    let (ga, ca) = pair(|s| &s.stress_a);
    let (gb, cb) = pair(|s| &s.stress_b);
    let (gg, cg) = pair(|s| &s.acc);
    vec![
        d("stress_a (walls)", rel4(&ga, &ca, 0..4), TOL_SUM),
        d("stress_b (walls)", rel4(&gb, &cb, 0..4), TOL_SUM),
        d(
            "acc.xyz (walls: the soil's ghost velocity)",
            rel4(&gg, &cg, 0..3),
            TOL_SUM,
        ),
    ]
}

/// The soil stages (with the reorder of the soil's state).
fn compare_soil(pass: Pass, before: &Snapshot, gpu: &Snapshot, cpu: &Snapshot) -> Vec<FieldDiff> {
    let d = differ(pass);
    match pass {
        Pass::ReorderSoil => {
            // Compare by id (the sentinel range may be in another order).
            let by_id = |s: &Snapshot| {
                let mut v: Vec<SoilRow> = (0..s.info.len())
                    .map(|k| {
                        let lo = s.rho_lo.get(k).copied().unwrap_or(0.0);
                        (s.info[k][0], s.stress_a[k], s.stress_b[k], s.acc[k], lo)
                    })
                    .collect();
                v.sort_by_key(|e| e.0);
                v
            };
            let (g, c) = (by_id(gpu), by_id(cpu));
            let pick = |v: &[SoilRow], k: usize| -> Vec<[f32; 4]> {
                v.iter()
                    .map(|e| match k {
                        0 => e.1,
                        1 => e.2,
                        _ => e.3,
                    })
                    .collect()
            };
            vec![
                d("stress_a", rel4(&pick(&g, 0), &pick(&c, 0), 0..4), 0.0),
                d("stress_b", rel4(&pick(&g, 1), &pick(&c, 1), 0..4), 0.0),
                d("acc", rel4(&pick(&g, 2), &pick(&c, 2), 0..4), 0.0),
                d(
                    "rho_lo",
                    mismatch(
                        &g.iter().map(|e| e.4.to_bits()).collect::<Vec<_>>(),
                        &c.iter().map(|e| e.4.to_bits()).collect::<Vec<_>>(),
                    ),
                    0.0,
                ),
            ]
        }
        // σ_new = σ + dt·σ̇(L): the neighbour sum enters scaled by dt, so compare the increment
        // against the increment's scale (TOL_SUM) and the result as a local update.
        Pass::SoilStress => {
            let inc = |s: &Snapshot, a: bool| -> Vec<[f32; 4]> {
                let (now, old) = if a {
                    (&s.stress_a, &before.stress_a)
                } else {
                    (&s.stress_b, &before.stress_b)
                };
                now.iter()
                    .zip(old)
                    .map(|(x, y)| [x[0] - y[0], x[1] - y[1], x[2] - y[2], x[3] - y[3]])
                    .collect()
            };
            // Each engine rounds σ_new to f32, so two increments can differ by an ulp of the
            // stress whatever the sum's accuracy: where the increment is small beside the
            // stress (a quasi-static layer: on the granular incline ε·σ is 1.1e-3 of the
            // increment's scale, and the engines' increments differ by 3.6e-4 or 7.3e-4, one or
            // two ulps, as the kernel's rounding goes) the bound widens by 2ε of the stress.
            let scale = |x: &[[f32; 4]], comps: std::ops::Range<usize>| {
                x.iter()
                    .flat_map(|v| v[comps.clone()].iter())
                    .fold(0f64, |m, x| m.max(x.abs() as f64))
                    .max(1e-30)
            };
            let inc_tol = |a: bool, comps: std::ops::Range<usize>| {
                let field = if a { &cpu.stress_a } else { &cpu.stress_b };
                let ulps = 2.0 * f32::EPSILON as f64 * scale(field, comps.clone())
                    / scale(&inc(cpu, a), comps);
                TOL_SUM + ulps
            };
            vec![
                d(
                    "Δstress_a",
                    rel4(&inc(gpu, true), &inc(cpu, true), 0..4),
                    inc_tol(true, 0..4),
                ),
                d(
                    "Δσ_yz, Δσ_zx",
                    rel4(&inc(gpu, false), &inc(cpu, false), 0..2),
                    inc_tol(false, 0..2),
                ),
                d(
                    "Δε_p",
                    rel4(&inc(gpu, false), &inc(cpu, false), 2..3),
                    TOL_SUM,
                ),
                d(
                    "Δρ",
                    rel4(&inc(gpu, false), &inc(cpu, false), 3..4),
                    TOL_SUM,
                ),
                d(
                    "stress_a",
                    rel4(&gpu.stress_a, &cpu.stress_a, 0..4),
                    TOL_LOCAL,
                ),
                d(
                    "stress_b",
                    rel4(&gpu.stress_b, &cpu.stress_b, 0..4),
                    TOL_LOCAL,
                ),
                d(
                    "pres (artificial stress)",
                    rel4(&gpu.pres, &cpu.pres, 0..3),
                    TOL_SUM,
                ),
            ]
        }
        Pass::SoilWalls => soil_wall_fields(pass, gpu, cpu),
        Pass::SoilForces => vec![d("acc.xyz", rel4(&gpu.acc, &cpu.acc, 0..3), TOL_SUM)],
        Pass::SoilForcesDrag => {
            let mut v = vec![d("acc.xyz", rel4(&gpu.acc, &cpu.acc, 0..3), TOL_SUM)];
            v.extend(drag_fields(pass, gpu, cpu));
            v
        }
        _ => unreachable!("{} is not a stage of this group", pass.name()),
    }
}

/// Advance an engine by `steps` steps of its own (frame target set far ahead).
pub fn warm_up(e: &mut dyn Engine, scene: &Scene, steps: usize) -> anyhow::Result<()> {
    e.prime()?;
    e.set_frame_target(1e9)?;
    let passes = step_passes(scene);
    for step in 0..steps {
        for p in passes.iter().filter_map(|p| p.in_step(step == 0)) {
            e.run_stage(p)?;
        }
    }
    Ok(())
}

/// Every stage of the step from one state: both engines start each stage from the CPU's
/// state, so a disagreement points at one stage. A pass that only a frame's first step runs
/// (`Pass::frame_start_only`) is compared from that state, and the next starts from the same
/// state, as a later step of the frame would.
pub fn check_stages(
    scene: &Scene,
    gpu: &mut dyn Engine,
    cpu: &mut dyn Engine,
    warm_steps: usize,
) -> anyhow::Result<Vec<FieldDiff>> {
    warm_up(cpu, scene, warm_steps)?;
    let mut state = cpu.snapshot()?;
    let summed = crate::case::equal_mass_porosity(&scene.case).is_some();
    let mut out = vec![];
    for pass in step_passes(scene) {
        // A pass that a frame's first step runs in this one's place (the drag's own walk) is
        // compared from the same state, which it does not advance.
        let first = pass.at_frame_start();
        if first != pass {
            gpu.load_snapshot(&state)?;
            cpu.load_snapshot(&state)?;
            gpu.run_stage(first)?;
            cpu.run_stage(first)?;
            out.extend(compare_stage(
                first,
                &state,
                &gpu.snapshot()?,
                &cpu.snapshot()?,
                summed,
            ));
        }
        gpu.load_snapshot(&state)?;
        cpu.load_snapshot(&state)?;
        gpu.run_stage(pass)?;
        cpu.run_stage(pass)?;
        let g = gpu.snapshot()?;
        let c = cpu.snapshot()?;
        out.extend(compare_stage(pass, &state, &g, &c, summed));
        // A comparison of two no-ops proves nothing: stages that always change the state must.
        // (The grid stages may legitimately rebuild what the last step left when no particle
        // changed cells, walls beside a soil at rest take the same stress again, and pore
        // water at rest sees the porosity the last step handed on, with a rate of 0.)
        let must_change = !matches!(
            pass,
            Pass::GridClear
                | Pass::GridScanApply
                | Pass::GridSortCells
                | Pass::Reorder
                | Pass::ReorderSoil
                | Pass::ReorderFluid
                | Pass::SoilWalls
                | Pass::FluidPorosity
        );
        if must_change && c == state {
            out.push(FieldDiff {
                stage: pass.name().into(),
                field: "(stage changed nothing)",
                rel: 1.0,
                tol: 0.0,
            });
        }
        if !pass.frame_start_only() {
            state = c;
        }
    }
    Ok(out)
}

/// RMS position difference over the spacing after both engines ran the same simulated time,
/// with the number of steps each took.
pub fn check_run(
    scene: &Scene,
    gpu: &mut dyn Engine,
    cpu: &mut dyn Engine,
    steps: usize,
) -> anyhow::Result<(f64, u32, u32)> {
    let c0 = cpu.prime()?;
    gpu.prime()?;
    let interval = c0.dt_cfl as f64 * steps as f64;
    let a = cpu.run_frame(interval)?;
    let b = gpu.run_frame(interval)?;
    let fa = crate::sim::HostFrame::from_engine(scene, &a, interval);
    let fb = crate::sim::HostFrame::from_engine(scene, &b, interval);
    let mut s = 0.0;
    for i in 0..scene.n() {
        for k in 0..3 {
            s += (fa.x[i][k] - fb.x[i][k]).powi(2);
        }
    }
    let rms = (s / scene.n() as f64).sqrt() / scene.spacing;
    Ok((rms, a.clock.step, b.clock.step))
}
