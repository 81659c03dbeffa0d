//! The soil skeleton in whole scenes, on both engines, against exact or published references:
//! - geostatic column (elastic, laterally confined, settling from zero stress): σ'_v = −γ(H − y)
//!   within 2 % of γH and σ'_h/σ'_v = ν/(1−ν) within 3 %, at two resolutions with the error
//!   falling; a geostatic start does not shock itself;
//! - Jaumann objectivity at particle level: a pre-stressed block in rigid rotation through 90°
//!   (the SPH velocity gradient, spin and stress update, positions moved exactly) keeps I₁ and
//!   √J₂ within 1 %;
//! - a dry cohesionless slope stands at φ − 3° and slides at φ + 3°;
//! - granular column collapse at aspect ratio 0.5: the top stays at H0 within 5 %, the toe runs out;
//!   at aspect ratio 2 the column collapses with every soil density within 2 % of ρ0;
//! - E = 100 MPa soil stays stable for 10^5 steps;
//! - hard cases: the collapse at a = 8 comes to rest, E = 100 MPa collapses like 5 MPa (within
//!   25 % of its runout), a slope at φ + 10° slides without breaking down;
//! - the cubic spline's pairing (closer nearest neighbours than on Wendland C2) does not change
//!   the collapse.

mod common;
use sanso::case::Scene;
use sanso::cpu::CpuEngine;
use sanso::effects::Pass;
use sanso::engine::Engine;
use sanso::gpu::GpuEngine;
use sanso::sim::{run, RunSummary};

fn run_scene(scene: &Scene, engine: &mut dyn Engine, tag: &str) -> RunSummary {
    run(scene, engine, &common::quiet(&common::tmp_dir(tag)))
        .unwrap_or_else(|e| panic!("{tag}: {e:#}"))
}

const PHASE_SOIL: u8 = 3;

/// (largest row-mean |σ_v − σ_v,exact|/(γH), least-squares K = dσ_h/dσ_v) over soil rows deeper
/// than 10 % of H (the free surface's kernel truncation spoils the top rows, where σ ≈ 0).
fn geostatic_errors(scene: &Scene, s: &RunSummary) -> (f64, f64) {
    let (h_col, gamma) = (1.0, 1800.0 * 9.81);
    let f = &s.last;
    let soil: Vec<usize> = (0..scene.n())
        .filter(|&i| f.phase[i] == PHASE_SOIL && h_col - f.x[i][1] > 0.1 * h_col)
        .collect();
    let mut rows: std::collections::BTreeMap<i64, (f64, f64, usize)> = Default::default();
    for &i in &soil {
        let y = f.x[i][1];
        let e = rows
            .entry((y / scene.spacing).floor() as i64)
            .or_insert((0.0, 0.0, 0));
        e.0 += f.stress[i][1] as f64;
        e.1 += -gamma * (h_col - y);
        e.2 += 1;
    }
    let row_err = rows
        .values()
        .map(|(s, x, n)| ((s - x) / *n as f64).abs() / (gamma * h_col))
        .fold(0.0, f64::max);
    let (sv, sh): (Vec<f64>, Vec<f64>) = soil
        .iter()
        .map(|&i| (f.stress[i][1] as f64, f.stress[i][0] as f64))
        .unzip();
    let n = sv.len() as f64;
    let (mv, mh) = (sv.iter().sum::<f64>() / n, sh.iter().sum::<f64>() / n);
    let cov: f64 = sv.iter().zip(&sh).map(|(a, b)| (a - mv) * (b - mh)).sum();
    let var: f64 = sv.iter().map(|a| (a - mv) * (a - mv)).sum();
    (row_err, cov / var)
}

fn column(spacing: &str) -> Scene {
    common::case_with(
        "soil_column_2d.toml",
        &[("spacing = 0.05 ", &format!("spacing = {spacing} "))],
    )
}

/// Checks both bounds; returns the larger of the two errors (σ_v of γH, K of ν/(1−ν)), which
/// must fall with the spacing (σ_v alone sits at a ~0.5 % floor with mirrored walls).
fn check_geostatic(tag: &str, scene: &Scene, s: &RunSummary) -> f64 {
    let (row_err, k) = geostatic_errors(scene, s);
    let k0 = 0.3 / 0.7;
    eprintln!(
        "{tag}: σ_v row error {:.2} % of γH, K = {k:.4} ({:+.2} % of ν/(1−ν))",
        100.0 * row_err,
        100.0 * (k / k0 - 1.0)
    );
    assert!(
        row_err < 0.02,
        "{tag}: σ_v off by {:.2} % of γH",
        100.0 * row_err
    );
    assert!(
        (k / k0 - 1.0).abs() < 0.03,
        "{tag}: σ_h/σ_v = {k:.4}, expected {k0:.4}"
    );
    row_err.max((k / k0 - 1.0).abs())
}

#[test]
fn geostatic_column_cpu_two_resolutions() {
    let mut errs = vec![];
    for dp in ["0.05", "0.025"] {
        let scene = column(dp);
        let s = run_scene(
            &scene,
            &mut CpuEngine::<f64>::new(&scene),
            &format!("geo-cpu-{dp}"),
        );
        errs.push(check_geostatic(&format!("cpu-f64 dp={dp}"), &scene, &s));
    }
    assert!(
        errs[1] < errs[0],
        "the error does not fall with the spacing: {errs:?}"
    );
}

/// Starting at the geostatic stress (K0 = ν/(1−ν)) with no damping, the column stays at rest:
/// after 10 ms its fastest particle moves at < 0.5 % of the speed a free fall would reach (g t),
/// and ≥ 20× slower than the same column started from zero stress (which rings as the
/// compression wave reflects).
#[test]
fn geostatic_start_does_not_shock_the_column() {
    let edits = [
        ("damping = 900.0 ", "damping = 0.0 "),
        ("end_time = 0.06 ", "end_time = 0.01 "),
    ];
    let vmax = |scene: &Scene, s: &RunSummary| -> f64 {
        (0..scene.n())
            .filter(|&i| s.last.phase[i] == PHASE_SOIL)
            .map(|i| s.last.speed(i) as f64)
            .fold(0.0, f64::max)
    };
    let geo = common::case_with(
        "soil_column_2d.toml",
        &[
            edits[0],
            edits[1],
            ("geostatic = false ", "geostatic = true "),
        ],
    );
    let zero = common::case_with("soil_column_2d.toml", &edits);
    let free_fall = 9.81 * 0.01;
    let a = vmax(
        &geo,
        &run_scene(&geo, &mut CpuEngine::<f64>::new(&geo), "geo-start"),
    );
    let b = vmax(
        &zero,
        &run_scene(&zero, &mut CpuEngine::<f64>::new(&zero), "zero-start"),
    );
    eprintln!("max speed after 10 ms: geostatic start {a:.2e} m/s, zero-stress start {b:.2e} m/s (g t = {free_fall:.3})");
    assert!(
        a < 0.005 * free_fall,
        "geostatic start moves at {a:.3e} m/s"
    );
    assert!(
        b > 20.0 * a,
        "the zero-stress control should ring: {b:.3e} m/s"
    );
}

/// Rigid rotation of a pre-stressed elastic block at Ω about its centre, through 90°: positions
/// and velocities are set exactly each step (no dynamics), the engine rebuilds its grid and runs
/// `soil_stress`. Interior particles must keep I₁ and √J₂ within 1 % and σ_xx, σ_yy must trade
/// places. This exercises the SPH velocity gradient, the spin and the Jaumann rate together.
fn rigid_rotation(engine: &mut dyn Engine, scene: &Scene) -> (f64, f64, f64) {
    let omega: f64 = 2.0;
    let steps = 400;
    let dt = std::f64::consts::FRAC_PI_2 / omega / steps as f64;
    let c = [0.3, 0.3];
    let o = scene.grid_origin;
    engine.prime().unwrap();
    let x0 = scene.pos.clone();
    let passes = [
        Pass::GridClear,
        Pass::GridCount,
        Pass::GridScanBlocks,
        Pass::GridScanTop,
        Pass::GridScanApply,
        Pass::GridScatter,
        Pass::GridSortCells,
        Pass::Reorder,
        Pass::ReorderSoil,
        Pass::SoilStress,
    ];
    for k in 0..steps {
        // Midpoint of the step: positions and velocities of the rigid motion at t + dt/2.
        let th = omega * (k as f64 + 0.5) * dt;
        let mut sn = engine.snapshot().unwrap();
        for slot in 0..sn.pos.len() {
            let id = sn.info[slot][0] as usize;
            let (dx, dy) = (x0[id][0] - c[0], x0[id][1] - c[1]);
            let (s, co) = th.sin_cos();
            let (rx, ry) = (co * dx - s * dy, s * dx + co * dy);
            sn.pos[slot][0] = (c[0] + rx - o[0]) as f32;
            sn.pos[slot][1] = (c[1] + ry - o[1]) as f32;
            sn.vel[slot][0] = (-omega * ry) as f32;
            sn.vel[slot][1] = (omega * rx) as f32;
        }
        sn.clock.dt = dt as f32;
        sn.armed = true;
        engine.load_snapshot(&sn).unwrap();
        for p in passes {
            engine.run_stage(p).unwrap();
        }
    }
    let sn = engine.snapshot().unwrap();
    let (mut worst_i1, mut worst_j2, mut worst_swap) = (0f64, 0f64, 0f64);
    for slot in 0..sn.pos.len() {
        let id = sn.info[slot][0] as usize;
        let r0 = ((x0[id][0] - c[0]).powi(2) + (x0[id][1] - c[1]).powi(2)).sqrt();
        if r0 > 0.06 {
            continue; // the interior, ≥ 2h from the free surface of the 0.2 m block
        }
        let s0 = scene.stress[id];
        let a = sn.stress_a[slot];
        let s1 = [a[0] as f64, a[1] as f64, a[2] as f64, a[3] as f64, 0.0, 0.0];
        let inv = |s: &[f64; 6]| sanso::cpu::soil::stress_invariants(s);
        let (i1a, j2a) = inv(&s0);
        let (i1b, j2b) = inv(&s1);
        worst_i1 = worst_i1.max((i1b / i1a - 1.0).abs());
        worst_j2 = worst_j2.max((j2b / j2a - 1.0).abs());
        worst_swap = worst_swap.max((s1[0] - s0[1]).abs().max((s1[1] - s0[0]).abs()) / j2a);
    }
    (worst_i1, worst_j2, worst_swap)
}

fn rotation_scene() -> Scene {
    let text = r#"
[simulation]
dim = 2
spacing = 0.01
h_over_spacing = 1.5
end_time = 1.0
frame_interval = 0.1
gravity = [0.0, 0.0]
[domain]
min = [0.0, 0.0]
max = [0.6, 0.6]
[materials.block]
phase = "soil"
density = 2000.0
young_modulus = 1e7
poisson_ratio = 0.25
elastic = true
artificial_stress = 0.0
[[bodies]]
material = "block"
box = { min = [0.2, 0.2], max = [0.4, 0.4] }
geostatic = false
"#;
    let mut scene = common::scene_from_text(text, "rotation.toml");
    for st in scene.stress.iter_mut() {
        *st = [-2e4, -1e4, -0.75e4, 3e3, 0.0, 0.0];
    }
    scene
}

#[test]
fn jaumann_rigid_rotation_keeps_invariants_on_both_engines() {
    let scene = rotation_scene();
    let (i1, j2, swap) = rigid_rotation(&mut CpuEngine::<f64>::new(&scene), &scene);
    eprintln!("cpu-f64: I1 {:.3e}, √J2 {:.3e}, swap {:.3e}", i1, j2, swap);
    assert!(i1 < 0.01 && j2 < 0.01, "cpu: I1 {i1:.3e}, √J2 {j2:.3e}");
    // After 90° σ_xx ↔ σ_yy (within a few % of √J₂: the SPH spin carries the kernel's 1 % lattice
    // normalisation error into the angle).
    assert!(
        swap < 0.1,
        "cpu: σ_xx, σ_yy did not trade places: {swap:.3e}"
    );
    let Some(ctx) = common::gpu() else { return };
    let (i1, j2, swap) = rigid_rotation(&mut GpuEngine::new(ctx, &scene).unwrap(), &scene);
    eprintln!("gpu: I1 {:.3e}, √J2 {:.3e}, swap {:.3e}", i1, j2, swap);
    assert!(i1 < 0.01 && j2 < 0.01, "gpu: I1 {i1:.3e}, √J2 {j2:.3e}");
    assert!(
        swap < 0.1,
        "gpu: σ_xx, σ_yy did not trade places: {swap:.3e}"
    );
}

/// Largest displacement of a soil particle over the slope height after the run.
fn slope_motion(angle: f64, engine: &str, spacing: &str, until: &str) -> f64 {
    let scene = common::case_with(
        "slope_2d.toml",
        &[
            ("angle = 23.57", &format!("angle = {angle}")),
            ("spacing = 0.005 ", &format!("spacing = {spacing} ")),
            ("end_time = 0.4 ", &format!("end_time = {until} ")),
        ],
    );
    let tag = format!("slope-{engine}-{angle}-{spacing}");
    let s = match engine {
        "cpu" => run_scene(&scene, &mut CpuEngine::<f64>::new(&scene), &tag),
        _ => {
            let ctx = common::gpu().expect("checked by the caller");
            run_scene(&scene, &mut GpuEngine::new(ctx, &scene).unwrap(), &tag)
        }
    };
    let d = (0..scene.n())
        .filter(|&i| s.last.phase[i] == PHASE_SOIL)
        .map(|i| {
            let (a, b) = (s.last.x[i], scene.pos[i]);
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max);
    eprintln!("{tag}: largest displacement {:.2} % of H", 100.0 * d / 0.1);
    d / 0.1
}

const PHI_DEG: f64 = 26.565_051;

#[test]
fn slope_stands_below_phi_and_slides_above_cpu() {
    let stand = slope_motion(PHI_DEG - 3.0, "cpu", "0.01", "0.3");
    let slide = slope_motion(PHI_DEG + 3.0, "cpu", "0.01", "0.3");
    assert!(
        stand < 0.04,
        "the φ − 3° slope moved {:.1} % of H",
        100.0 * stand
    );
    assert!(
        slide > 0.10,
        "the φ + 3° slope moved only {:.1} % of H",
        100.0 * slide
    );
}

/// (top of the soil / H0, toe runout / L0) after the collapse.
fn collapse(engine: &mut dyn Engine, scene: &Scene, tag: &str) -> (f64, f64) {
    let s = run_scene(scene, engine, tag);
    let soil = (0..scene.n()).filter(|&i| s.last.phase[i] == PHASE_SOIL);
    let top = soil.clone().map(|i| s.last.x[i][1]).fold(0.0, f64::max);
    let toe = soil.map(|i| s.last.x[i][0]).fold(0.0, f64::max);
    let toe0 = (0..scene.n())
        .filter(|&i| scene.phase_of(i) == 3)
        .map(|i| scene.pos[i][0])
        .fold(0.0, f64::max);
    let top0 = (0..scene.n())
        .filter(|&i| scene.phase_of(i) == 3)
        .map(|i| scene.pos[i][1])
        .fold(0.0, f64::max);
    let (h0, l0) = (0.1, 0.2);
    eprintln!(
        "{tag}: top {:.4} m (initial {top0:.4}), runout ΔL/L0 = {:.3}",
        top,
        (toe - toe0) / l0
    );
    ((top - top0).abs() / h0, (toe - toe0) / l0)
}

fn collapse_scene() -> Scene {
    common::case_with(
        "column_collapse_2d.toml",
        &[
            ("spacing = 0.005 ", "spacing = 0.01 "),
            ("end_time = 0.5 ", "end_time = 0.4 "),
        ],
    )
}

#[test]
fn column_collapse_keeps_its_top_and_runs_out_cpu() {
    let scene = collapse_scene();
    let (dtop, run) = collapse(&mut CpuEngine::<f64>::new(&scene), &scene, "collapse-cpu");
    assert!(
        dtop < 0.05,
        "cpu: the top moved {:.1} % of H0",
        100.0 * dtop
    );
    assert!(run > 0.25, "cpu: the toe ran out only {:.2} L0", run);
}

/// The soil at the end of a run: its density range [kg/m³], its highest and furthest particle
/// [m], its fastest speed [m/s].
struct SoilAtEnd {
    rho_lo: f32,
    rho_hi: f32,
    top: f64,
    toe: f64,
    fastest: f32,
}

fn soil_at_end(scene: &Scene, s: &RunSummary) -> SoilAtEnd {
    let soil: Vec<usize> = (0..scene.n())
        .filter(|&i| s.last.phase[i] == PHASE_SOIL)
        .collect();
    let (rho_lo, rho_hi) = soil.iter().fold((f32::MAX, 0f32), |(lo, hi), &i| {
        (lo.min(s.last.rho[i]), hi.max(s.last.rho[i]))
    });
    SoilAtEnd {
        rho_lo,
        rho_hi,
        top: soil.iter().map(|&i| s.last.x[i][1]).fold(0.0, f64::max),
        toe: soil.iter().map(|&i| s.last.x[i][0]).fold(0.0, f64::max),
        fastest: soil.iter().map(|&i| s.last.speed(i)).fold(0.0, f32::max),
    }
}

/// A tall column (a = H0/L0 = 2, the column of `cases/column_collapse_2d.toml` made 0.1 m wide
/// and 0.2 m high, dp = 0.01 m, cpu-f32) collapses and comes to rest by 0.8 s without the
/// watchdog: the top rows that peel off the back wall lose contact, and their density stays at
/// ρ0 (within [0.99, 1.02] ρ0 everywhere; `cpu::soil::soil_stress`). With the plain continuity
/// the same run stopped at 0.28 s on a particle at 0.5 ρ0. The column has collapsed (its top
/// below 0.8 H0, its toe out by more than L0) and rests (no soil faster than 2 cm/s, 1.4 % of
/// √(g H0)).
#[test]
fn a_tall_column_collapses_with_its_density_at_rest_cpu() {
    let scene = common::case_with(
        "column_collapse_2d.toml",
        &[
            ("spacing = 0.005 ", "spacing = 0.01 "),
            ("end_time = 0.5 ", "end_time = 0.8 "),
            ("max = [0.6, 0.15] ", "max = [0.9, 0.25] "),
            (
                "box = { min = [0.0, 0.0], max = [0.2, 0.1] }",
                "box = { min = [0.0, 0.0], max = [0.1, 0.2] }",
            ),
        ],
    );
    let s = run_scene(&scene, &mut CpuEngine::<f32>::new(&scene), "tall-column");
    let SoilAtEnd {
        rho_lo: lo,
        rho_hi: hi,
        top,
        toe,
        fastest: speed,
    } = soil_at_end(&scene, &s);
    eprintln!(
        "tall column at 0.8 s: ρ/ρ0 in [{:.4}, {:.4}], top {top:.3} m, toe {toe:.3} m, fastest {speed:.4} m/s",
        lo / 1800.0,
        hi / 1800.0
    );
    assert!(
        lo >= 0.99 * 1800.0 && hi <= 1.02 * 1800.0,
        "soil density left [0.99, 1.02] ρ0: [{lo}, {hi}] kg/m³"
    );
    assert!(
        top < 0.8 * 0.2,
        "the column did not collapse: top at {top:.3} m"
    );
    assert!(toe > 0.1 + 0.1, "the toe ran out only to {toe:.3} m");
    assert!(speed < 0.02, "the column is not at rest: {speed:.4} m/s");
}

/// Nearest-neighbour distances of the soil particles at the end of a run, over the spacing:
/// (mean, standard deviation). The lattice starts at 1 and 0.
fn soil_neighbour_spread(scene: &Scene, s: &RunSummary) -> (f64, f64) {
    let soil: Vec<[f64; 3]> = (0..scene.n())
        .filter(|&i| s.last.phase[i] == PHASE_SOIL)
        .map(|i| s.last.x[i])
        .collect();
    let d: Vec<f64> = soil
        .iter()
        .enumerate()
        .map(|(i, p)| {
            soil.iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
                .fold(f64::MAX, f64::min)
                / scene.spacing
        })
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64;
    (mean, var.sqrt())
}

/// Issue 26's stratified particles: the cubic spline at h/dp = 1.5 pairs (the tensile
/// instability: still water leaves its lattice on it, docs/VERIFICATION.md), and the collapse
/// pictures show the column falling in aligned strips. Measured by the nearest-neighbour
/// distances at rest, against the same collapse on the Wendland C2 kernel, which does not pair
/// (the control): the cubic spline packs its particles closer (mean 0.895 against 0.925 dp at
/// dp = 0.01, cpu-f32, 0.4 s; spreads 0.137 and 0.132 dp), and the collapse does not change with
/// it: the top is the same and the runouts differ by 1.6 % (toes at 0.346 and 0.349 m, L0 =
/// 0.2 m). Bounds: the cubic's mean distance at least 0.01 dp below Wendland's (the pairing is
/// seen), tops within 2 % of H0 and runouts ΔL within 5 % of each other.
#[test]
fn stratified_particles_do_not_change_the_collapse_cpu() {
    let cubic = collapse_scene();
    let wendland = common::case_with(
        "column_collapse_2d.toml",
        &[
            ("spacing = 0.005 ", "spacing = 0.01 "),
            ("end_time = 0.5 ", "end_time = 0.4 "),
            (
                "h_over_spacing = 1.5 ",
                "h_over_spacing = 1.5\nkernel = \"wendland_c2\" ",
            ),
        ],
    );
    let (a, b) = std::thread::scope(|t| {
        let a = t.spawn(|| {
            let s = run_scene(&cubic, &mut CpuEngine::<f32>::new(&cubic), "strata-cubic");
            (soil_neighbour_spread(&cubic, &s), soil_at_end(&cubic, &s))
        });
        let b = t.spawn(|| {
            let s = run_scene(
                &wendland,
                &mut CpuEngine::<f32>::new(&wendland),
                "strata-wendland",
            );
            (
                soil_neighbour_spread(&wendland, &s),
                soil_at_end(&wendland, &s),
            )
        });
        (a.join().unwrap(), b.join().unwrap())
    });
    let (((m_c, sd_c), end_c), ((m_w, sd_w), end_w)) = (a, b);
    eprintln!(
        "nearest neighbours at rest: cubic {m_c:.3} ± {sd_c:.3} dp, Wendland {m_w:.3} ± {sd_w:.3} dp; top {:.4} / {:.4} m, toe {:.4} / {:.4} m",
        end_c.top, end_w.top, end_c.toe, end_w.toe
    );
    assert!(
        m_c < m_w - 0.01,
        "the cubic spline's particles are not packed closer: {m_c:.3} against {m_w:.3} dp"
    );
    assert!(
        (end_c.top - end_w.top).abs() < 0.02 * 0.1,
        "tops {:.4} and {:.4} m",
        end_c.top,
        end_w.top
    );
    let l0 = 0.2;
    assert!(
        ((end_c.toe - l0) / (end_w.toe - l0) - 1.0).abs() < 0.05,
        "runouts to {:.4} and {:.4} m",
        end_c.toe,
        end_w.toe
    );
}

/// The tallest column of the sweep, a = H0/L0 = 8 (`cases/column_collapse_2d.toml` made 0.05 m
/// wide and 0.4 m high, dp = 0.01 m, cpu-f32, 1.2 s): a hard case that must stay stable. It runs
/// to its end without the watchdog, every soil density stays within [0.99, 1.02] ρ0, the column
/// has collapsed (top below H0/2, toe out by more than 4 L0) and has nearly come to rest (no soil
/// faster than 2 % of the free-fall speed √(2 g H0) = 2.8 m/s). Measured: ρ/ρ0 in [0.9991,
/// 1.0025], top 0.105 m (H∞/L0 = 2.1), toe 0.703 m (ΔL/L0 = 13.1), fastest 3.9 cm/s.
#[test]
fn a_column_of_aspect_ratio_eight_collapses_and_comes_to_rest_cpu() {
    let scene = common::case_with(
        "column_collapse_2d.toml",
        &[
            ("spacing = 0.005 ", "spacing = 0.01 "),
            ("end_time = 0.5 ", "end_time = 1.2 "),
            ("frame_interval = 0.05 ", "frame_interval = 0.1 "),
            ("max = [0.6, 0.15] ", "max = [0.9, 0.45] "),
            (
                "box = { min = [0.0, 0.0], max = [0.2, 0.1] }",
                "box = { min = [0.0, 0.0], max = [0.05, 0.4] }",
            ),
        ],
    );
    let (h0, l0) = (0.4, 0.05);
    let s = run_scene(&scene, &mut CpuEngine::<f32>::new(&scene), "column-a8");
    let SoilAtEnd {
        rho_lo: lo,
        rho_hi: hi,
        top,
        toe,
        fastest,
    } = soil_at_end(&scene, &s);
    let speed = fastest as f64;
    eprintln!(
        "a = 8 at 1.2 s: ρ/ρ0 in [{:.4}, {:.4}], top {top:.3} m, toe {toe:.3} m (ΔL/L0 = {:.1}), fastest {speed:.4} m/s",
        lo / 1800.0,
        hi / 1800.0,
        (toe - l0) / l0
    );
    assert!(
        lo >= 0.99 * 1800.0 && hi <= 1.02 * 1800.0,
        "soil density left [0.99, 1.02] ρ0: [{lo}, {hi}] kg/m³"
    );
    assert!(
        top < 0.5 * h0,
        "the column did not collapse: top at {top:.3} m"
    );
    assert!(toe > l0 + 4.0 * l0, "the toe ran out only to {toe:.3} m");
    let free_fall = (2.0 * 9.81 * h0).sqrt();
    assert!(
        speed < 0.02 * free_fall,
        "the column is still moving at {speed:.4} m/s"
    );
}

/// The seed's stiff soil (E = 100 MPa) in the collapse at a = 0.5 (dp = 0.01 m, cpu-f32, 0.5 s),
/// beside the bundled E = 5 MPa: a hard case that must stay stable (45 000 steps), and a check
/// that the collapse is governed by φ rather than E. Both keep their top within 5 % of H0; the
/// stiff column's runout lies within 25 % of the soft one's. Measured: the top 0.0950 m in both;
/// ΔL/L0 = 0.673 against 0.794 (−15 %). The difference is the artificial viscosity, which scales
/// with the signal speed c_p ∝ √E (4.5× at 100 MPa) and resists the shearing flow at any rate.
#[test]
fn the_seeds_stiff_soil_collapses_like_the_soft_one_cpu() {
    let with_e = |e: &str| {
        common::case_with(
            "column_collapse_2d.toml",
            &[
                ("spacing = 0.005 ", "spacing = 0.01 "),
                ("young_modulus = 5e6 ", &format!("young_modulus = {e} ")),
            ],
        )
    };
    let (soft, stiff) = (with_e("5e6"), with_e("100e6"));
    let ((top_soft, run_soft), (top_stiff, run_stiff)) = std::thread::scope(|s| {
        let a = s.spawn(|| collapse(&mut CpuEngine::<f32>::new(&soft), &soft, "collapse-5MPa"));
        let b = s.spawn(|| {
            collapse(
                &mut CpuEngine::<f32>::new(&stiff),
                &stiff,
                "collapse-100MPa",
            )
        });
        (a.join().unwrap(), b.join().unwrap())
    });
    assert!(
        top_soft < 0.05 && top_stiff < 0.05,
        "the top moved {:.1} % (5 MPa), {:.1} % (100 MPa) of H0",
        100.0 * top_soft,
        100.0 * top_stiff
    );
    assert!(
        run_soft > 0.25 && (run_stiff / run_soft - 1.0).abs() < 0.25,
        "runout ΔL/L0 {run_stiff:.3} at 100 MPa against {run_soft:.3} at 5 MPa"
    );
}

/// A slope 10° steeper than its friction angle (β = φ + 10° = 36.6°) slides without the run
/// breaking down: the hard case of a slide that does not stop (dp = 0.01 m, 0.3 s, cpu-f64).
/// `run_scene` fails on the watchdog or a non-finite value; the slope must have slid (more than
/// the 10 % of H the φ + 3° slope moves).
#[test]
fn a_slope_ten_degrees_past_its_friction_angle_slides_without_breaking_down_cpu() {
    let slide = slope_motion(PHI_DEG + 10.0, "cpu", "0.01", "0.3");
    assert!(
        slide > 0.10,
        "the φ + 10° slope moved only {:.1} % of H",
        100.0 * slide
    );
}

/// Bad soil values give an error naming the key.
#[test]
fn bad_soil_values_name_their_key() {
    let base = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/column_collapse_2d.toml"),
    )
    .unwrap();
    let cases: [(&str, &str, &str); 8] = [
        (
            "poisson_ratio = 0.3 ",
            "poisson_ratio = 0.5 ",
            "materials.sand.poisson_ratio",
        ),
        (
            "poisson_ratio = 0.3 ",
            "poisson_ratio = 0.7 ",
            "materials.sand.poisson_ratio",
        ),
        (
            "young_modulus = 5e6 ",
            "young_modulus = 0.0 ",
            "materials.sand.young_modulus",
        ),
        (
            "young_modulus = 5e6 ",
            "young_modulus = -1e6 ",
            "materials.sand.young_modulus",
        ),
        (
            "tan_friction = 0.5 ",
            "friction_angle = 90.0 ",
            "materials.sand.friction_angle",
        ),
        (
            "tan_friction = 0.5 ",
            "friction_angle = -5.0 ",
            "materials.sand.friction_angle",
        ),
        (
            "tan_friction = 0.5 ",
            "tan_friction = -0.1 ",
            "materials.sand.tan_friction",
        ),
        (
            "dilatancy_angle = 0.0 ",
            "dilatancy_angle = 40.0 ",
            "materials.sand.dilatancy_angle",
        ),
    ];
    for (a, b, key) in cases {
        let text = base.replacen(a, b, 1);
        let err = sanso::case::parse_case(&text, std::path::Path::new("bad.toml"))
            .expect_err(&format!("{b} must be refused"));
        let msg = err.to_string();
        assert!(msg.contains(key) && msg.contains("bad.toml"), "{b}: {msg}");
    }
    let fluid_key = base.replacen(
        "phase = \"soil\"",
        "phase = \"water\"\nsound_speed = 10.0",
        1,
    );
    let err = sanso::case::parse_case(&fluid_key, std::path::Path::new("bad.toml")).unwrap_err();
    assert!(
        err.to_string().contains("materials.sand.young_modulus"),
        "{err}"
    );
}

/// A dry soil scene runs no fluid pass; an elastic one no plastic return; soil passes in order.
#[test]
fn soil_scenes_run_only_their_passes() {
    let names = |s: &Scene| -> Vec<&'static str> {
        sanso::effects::step_passes(s)
            .iter()
            .map(|p| p.name())
            .collect()
    };
    let col = column("0.05");
    let p = names(&col);
    assert!(!p.iter().any(|n| n.starts_with("fluid")), "{p:?}");
    assert_eq!(
        p[p.iter().position(|n| *n == "reorder").unwrap() + 1],
        "reorder_soil"
    );
    assert_eq!(
        &p[p.len() - 5..],
        &[
            "soil_walls",
            "soil_stress",
            "soil_forces",
            "kick",
            "dt_reduce"
        ]
    );
    let e = sanso::effects::effects(&col);
    assert!(
        e.contains(&sanso::effects::Effect::Soil)
            && !e.contains(&sanso::effects::Effect::SoilPlasticity),
        "{e:?}"
    );
    let e = sanso::effects::effects(&collapse_scene());
    assert!(
        e.contains(&sanso::effects::Effect::SoilPlasticity)
            && !e.contains(&sanso::effects::Effect::WeaklyCompressibleFluid),
        "{e:?}"
    );
}

/// The seed's stiff soil (E = 100 MPa, plastic) in a walled column for 10^5 steps on the CPU
/// engine (tests/gpu_cpu.rs compares the GPU engine with it on this scene): no NaN, and the kinetic
/// energy stays far below the potential energy the column could release (bounded, no growth).
#[test]
fn stiff_soil_is_stable_for_a_hundred_thousand_steps() {
    let stiff = |steps: f64| {
        let dt =
            0.2 * 1.5 * 0.05 / ((100e6 / (3.0 * 0.4) + 4.0 / 3.0 * 100e6 / 2.6) / 1800.0f64).sqrt();
        common::case_with(
            "soil_column_2d.toml",
            &[
                ("elastic = true ", "elastic = false\ntan_friction = 0.5 "),
                ("damping = 900.0 ", "damping = 0.0 "),
                ("geostatic = false ", "geostatic = true "),
                ("end_time = 0.06 ", &format!("end_time = {} ", steps * dt)),
                (
                    "frame_interval = 0.01 ",
                    &format!("frame_interval = {} ", steps * dt / 4.0),
                ),
            ],
        )
    };
    let check = |scene: &Scene, s: &RunSummary, tag: &str, want: f64| {
        assert!(
            s.last.first_non_finite().is_none(),
            "{tag}: non-finite state"
        );
        let ke: f64 = (0..scene.n())
            .filter(|&i| s.last.phase[i] == PHASE_SOIL)
            .map(|i| 0.5 * scene.mass[i] * (s.last.speed(i) as f64).powi(2))
            .sum();
        let mass: f64 = (0..scene.n())
            .filter(|&i| scene.phase_of(i) == 3)
            .map(|i| scene.mass[i])
            .sum();
        // Potential energy scale: the column's weight over one spacing of settlement.
        let pe = mass * 9.81 * scene.spacing;
        eprintln!(
            "{tag}: {} steps, kinetic energy {ke:.3e} J = {:.2e} of m g dp",
            s.steps,
            ke / pe
        );
        assert!(
            s.steps as f64 >= 0.95 * want,
            "{tag}: only {} steps",
            s.steps
        );
        assert!(ke < 1e-3 * pe, "{tag}: kinetic energy {ke:.3e} J grew");
    };
    let scene = stiff(1e5);
    let s = run_scene(&scene, &mut CpuEngine::<f32>::new(&scene), "stiff-cpu");
    check(&scene, &s, "cpu-f32", 1e5);
}

/// Bagnold's profile of `cases/granular_incline_2d.toml` (see its comment): the velocity
/// u(y) = (2/3)(I_θ/d)√(g cos θ)[H^{3/2} − (H − y)^{3/2}] [m/s] at the height y [m].
fn bagnold_velocity(y: f64) -> f64 {
    let (h, d, g_cos) = (0.05f64, 0.02f64, 9.002273f64);
    let (mu_s, mu_2, i0, mu_theta) = (0.381863f64, 0.643468f64, 0.279f64, 0.5f64);
    let i_theta = i0 * (mu_theta - mu_s) / (mu_2 - mu_theta);
    2.0 / 3.0 * i_theta / d * g_cos.sqrt() * (h.powf(1.5) - (h - y.min(h)).powf(1.5))
}

/// The incline at spacing `dp` (finer than 0.005 m, a period half as long: the flow is uniform
/// along x) on cpu-f32 to `until`; `edits` on the case. Returns, per frame from `from` on, the
/// layer's mean velocity down the slope [m/s], and over those frames the mean height and
/// velocity (y [m], u [m/s]) of each band 5 mm thick.
fn incline_flow(
    dp: f64,
    edits: &[(&str, &str)],
    until: f64,
    from: usize,
) -> (Vec<f64>, Vec<(f64, f64)>) {
    let spacing = format!("spacing = {dp} ");
    let end = format!("end_time = {until} ");
    let mut all = vec![
        ("spacing = 0.005 ", spacing.as_str()),
        ("end_time = 5.0 ", end.as_str()),
    ];
    if dp < 0.005 {
        all.extend([
            ("max = [0.05, 0.08] ", "max = [0.025, 0.08] "),
            ("max = [0.05, 0.05] }", "max = [0.025, 0.05] }"),
        ]);
    }
    all.extend_from_slice(edits);
    let scene = common::case_with("granular_incline_2d.toml", &all);
    assert_eq!(
        sanso::effects::has(&scene, sanso::effects::Effect::InertialFriction),
        edits.is_empty(),
        "μ(I) is listed where the case gives its keys, and only there"
    );
    let tag = format!("incline-{dp}-{}", edits.len());
    let out = common::tmp_dir(&tag);
    let s = common::run_on("cpu-f32", &scene, &out).expect("the CPU engine always runs");
    assert!(s.time >= until - 1e-9, "{tag}: stopped at {} s", s.time);
    let frames = (until / 0.05).round() as usize;
    let (mut means, mut bands) = (
        vec![],
        std::collections::BTreeMap::<i64, (f64, f64, f64)>::new(),
    );
    for k in from..=frames {
        let dir = out.join("frames").join(format!("{k:06}"));
        let x: Vec<f32> = common::npy(&dir, "x.npy");
        let v: Vec<f32> = common::npy(&dir, "v.npy");
        let phase: Vec<u8> = common::npy(&dir, "phase.npy");
        let soil: Vec<usize> = (0..phase.len())
            .filter(|&i| phase[i] == PHASE_SOIL)
            .collect();
        means.push(soil.iter().map(|&i| v[2 * i] as f64).sum::<f64>() / soil.len() as f64);
        for &i in &soil {
            let y = x[2 * i + 1] as f64;
            let b = bands.entry((y / 0.005).floor() as i64).or_default();
            *b = (b.0 + y, b.1 + v[2 * i] as f64, b.2 + 1.0);
        }
    }
    let bands = bands.values().map(|b| (b.0 / b.2, b.1 / b.2)).collect();
    (means, bands)
}

/// The μ(I) rheology (`tan_friction_limit`, `inertial_number_i0`, `grain_diameter`): a dry
/// granular layer on an incline between its static and its limiting friction flows steadily
/// with Bagnold's profile (`cases/granular_incline_2d.toml`; the exact solution in its
/// comment). The layer's mean velocity over 2.5–3 s lies within 10 % of Bagnold's
/// ū = (3/5) u(H) at dp = 0.005 and within 6 % at 0.0025, the error falling, and each band
/// above the base within 8 % at 0.0025 (the lowest band, beside the no-slip base's ghosts, is
/// left out). Measured (cpu-f32, 8c9ba76): −7.3 % and −4.5 %, the bands −3.2 … −5.1 %. These include the
/// last of the approach from rest: the plateau the flow reaches by 4–5 s lies at −4.4 % and
/// −3.2 % (8 s runs), so the error falls with dp there too; most of it is the artificial
/// viscosity (α = 0.1): at α = 0.02 the coarse layer holds −2.5 % (cpu-f32; −1.2 % at 4 s on
/// cpu-f64). The control: without μ(I) (tan φ = μs at every rate, below
/// tan θ) the layer has no steady state and accelerates, past twice Bagnold's ū within 1 s.
#[test]
fn a_granular_layer_flows_down_an_incline_with_bagnolds_profile_cpu_two_resolutions() {
    let exact = 0.6 * bagnold_velocity(0.05);
    let ((coarse, _), (fine, bands), control) = std::thread::scope(|s| {
        let fine = s.spawn(|| incline_flow(0.0025, &[], 3.0, 50));
        let coarse = incline_flow(0.005, &[], 3.0, 50);
        let control = incline_flow(
            0.005,
            &[
                ("tan_friction_limit = 0.643468 ", "# "),
                ("inertial_number_i0 = 0.279 ", "# "),
                ("grain_diameter = 0.02 ", "# "),
            ],
            1.0,
            10,
        );
        (coarse, fine.join().unwrap(), control.0)
    });
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ec, ef) = (mean(&coarse) / exact - 1.0, mean(&fine) / exact - 1.0);
    eprintln!(
        "incline: ū over 2.5–3 s {:.4} / {:.4} m/s (dp = 0.005 / 0.0025) against Bagnold's \
         {exact:.4} m/s: {:+.1} / {:+.1} %",
        mean(&coarse),
        mean(&fine),
        100.0 * ec,
        100.0 * ef
    );
    assert!(
        ec.abs() < 0.10,
        "dp = 0.005: ū {:+.1} % of Bagnold's",
        100.0 * ec
    );
    assert!(
        ef.abs() < 0.06,
        "dp = 0.0025: ū {:+.1} % of Bagnold's",
        100.0 * ef
    );
    assert!(ef.abs() < ec.abs(), "the error does not fall with dp");
    for &(y, u) in bands.iter().skip(1) {
        let e = u / bagnold_velocity(y) - 1.0;
        eprintln!(
            "  y = {y:.4} m: u {u:.4} m/s, {:+.1} % of Bagnold's",
            100.0 * e
        );
        assert!(
            e.abs() < 0.08,
            "dp = 0.0025, y = {y:.4} m: {:+.1} %",
            100.0 * e
        );
    }
    let (half, end) = (control[0], control[control.len() - 1]);
    eprintln!("without μ(I): ū {half:.3} m/s at 0.5 s, {end:.3} m/s at 1 s");
    assert!(
        end > 2.0 * exact && end > 1.5 * half,
        "without μ(I) the layer should accelerate past Bagnold's ū: {half:.3} → {end:.3} m/s"
    );
}

/// μ(I) in the seed's stiff soil: the granular incline at E = 100 MPa (a step 30× shorter)
/// flows for 0.1 s without breaking down, its mean velocity between rest and a frictionless
/// slide's g sin θ t. Measured (cpu-f32): 0.032 m/s at 0.1 s against 0.053 m/s at E = 0.1 MPa:
/// the artificial viscosity grows with c_p ∝ √E (docs/PHYSICS.md).
#[test]
fn a_stiff_granular_layer_flows_on_its_incline_without_breaking_down_cpu() {
    let scene = common::case_with(
        "granular_incline_2d.toml",
        &[
            ("young_modulus = 1e5 ", "young_modulus = 1e8 "),
            ("end_time = 5.0 ", "end_time = 0.1 "),
        ],
    );
    let out = common::tmp_dir("incline-stiff");
    let s = run(
        &scene,
        &mut CpuEngine::<f32>::new(&scene),
        &common::quiet(&out),
    )
    .expect("the stiff layer breaks down");
    let soil: Vec<usize> = (0..scene.n())
        .filter(|&i| s.last.phase[i] == PHASE_SOIL)
        .collect();
    let mean = soil.iter().map(|&i| s.last.v[i][0] as f64).sum::<f64>() / soil.len() as f64;
    let frictionless = 3.898099 * 0.1;
    eprintln!(
        "stiff incline: ū {mean:.4} m/s at 0.1 s (frictionless {frictionless:.3}), {} steps",
        s.steps
    );
    assert!(
        mean > 0.01 && mean < frictionless,
        "ū {mean:.4} m/s at 0.1 s"
    );
}
