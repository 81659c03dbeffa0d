//! Steady seepage on the grid (src/seepage.rs) against exact solutions.

mod common;

use sanso::case::load_case;
use sanso::seepage::{solve, SeepageGrid};
use std::path::Path;

/// Charny's discharge of `cases/dupuit_dam_2d.toml` at cell size `cell`: (q, q_exact, balance).
fn dupuit_dam(cell: f64, k_scale: f64) -> (f64, f64, sanso::seepage::SeepageSolution, SeepageGrid) {
    let path = Path::new("cases/dupuit_dam_2d.toml");
    let mut case = load_case(path).unwrap();
    let k = case.materials["sand"].hydraulic_conductivity.unwrap() * k_scale;
    case.materials
        .get_mut("sand")
        .unwrap()
        .hydraulic_conductivity = Some(k);
    let grid = SeepageGrid::from_case(&case, path, cell, None).unwrap();
    let s = solve(&grid).unwrap();
    let (h1, h2, l) = (0.1, 0.03, 0.15);
    let exact = k * (h1 * h1 - h2 * h2) / (2.0 * l);
    (s.inflow[0], exact, s, grid)
}

#[test]
fn a_rectangular_dam_passes_charnys_discharge_two_resolutions() {
    let mut errors = vec![];
    for cell in [0.005, 0.0025] {
        let (q, exact, s, _) = dupuit_dam(cell, 1.0);
        let (q_in, q_out, mismatch) = s.balance();
        let err = (q - exact) / exact;
        eprintln!(
            "cell {cell}: q = {q:.5e} m²/s against Charny's {exact:.5e} ({:+.2} %), in {q_in:.5e} out {q_out:.5e} (tail {:.5e}, face {:.5e}), {} iterations",
            100.0 * err,
            s.outflow[1],
            s.seepage_face,
            s.iterations
        );
        assert!(mismatch < 1e-6, "in {q_in} against out {q_out}");
        errors.push(err);
    }
    assert!(
        errors[0].abs() < 0.03,
        "cell 0.005: {:+.2} %",
        100.0 * errors[0]
    );
    assert!(
        errors[1].abs() < errors[0].abs(),
        "the error must fall: {:+.3} % then {:+.3} %",
        100.0 * errors[0],
        100.0 * errors[1]
    );
}

/// The free surface of a rectangular dam lies above Dupuit's parabola h² = h1² − (h1² − h2²) x/L
/// (the discharge is Dupuit's, the surface is not: the seepage face lifts it), starts at h1 on
/// the upstream face and leaves the downstream face above the tailwater.
#[test]
fn a_rectangular_dams_phreatic_line_lies_above_dupuits_parabola_and_exits_above_the_tailwater() {
    let (_, _, s, grid) = dupuit_dam(0.0025, 1.0);
    let (h1, h2, x0, l) = (0.1, 0.03, 0.1, 0.15);
    let line = s.phreatic_line(&grid);
    let dam: Vec<[f64; 2]> = line
        .into_iter()
        .filter(|p| p[0] > x0 && p[0] < x0 + l)
        .collect();
    assert_eq!(dam.len(), 60, "one point per column of the dam");
    for p in &dam {
        let dupuit = (h1 * h1 - (h1 * h1 - h2 * h2) * (p[0] - x0) / l).sqrt();
        assert!(
            p[1] > dupuit - 0.25 * grid.cell && p[1] < h1 + 1e-9,
            "at x = {:.4}: {:.4} m against Dupuit's {dupuit:.4}",
            p[0],
            p[1]
        );
    }
    let (first, last) = (dam[0], dam[dam.len() - 1]);
    eprintln!(
        "phreatic line: {:.4} m at x = {:.4}, {:.4} m at x = {:.4} (the seepage face {:.1} mm over h2)",
        first[1],
        first[0],
        last[1],
        last[0],
        1e3 * (last[1] - h2)
    );
    assert!(
        (first[1] - h1).abs() < 0.05 * h1,
        "upstream {:.4}",
        first[1]
    );
    assert!(last[1] > h2 + 2.0 * grid.cell, "exit {:.4}", last[1]);
}

/// The heads solve Laplace's equation under k-free boundary conditions: ten times k gives the
/// same heads and ten times the discharge (the statement that lets a held stage run at a larger
/// k to reach steady seepage sooner).
#[test]
fn the_steady_heads_do_not_depend_on_the_magnitude_of_k() {
    let (q1, _, s1, _) = dupuit_dam(0.005, 1.0);
    let (q10, _, s10, _) = dupuit_dam(0.005, 10.0);
    let dh = s1
        .head
        .iter()
        .zip(&s10.head)
        .filter(|(a, _)| !a.is_nan())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(dh < 1e-6, "heads differ by {dh:.2e} m");
    assert!((q10 / q1 - 10.0).abs() < 1e-5, "q ×{:.6}", q10 / q1);
}

/// A long unconfined aquifer of saturated depth D = 0.05 m on an impermeable floor, its head at
/// x = 0 raised by s0 = 1 mm: the linearised Boussinesq equation's solution (Dupuit–Forchheimer,
/// e.g. Bear 1972), s(x, t) = s0 erfc(x/(2√(κ t))), κ = k h̄/n with h̄ = D + s0/2, and the volume
/// that has entered, n s0 · 2√(κ t/π). The linearisation holds to about s0/D = 2 %, and the
/// Dupuit assumption to (D/√(κ t))² ≈ 8 % of the curvature (at 1.6 D the grid's rise lay 10 %
/// short). Returns the grid's rise at x = 0.2 m at t = 25 s, the reference, and the stored
/// water's change against the reference volume.
fn boussinesq_rise(cell: f64, dt: f64) -> (f64, f64, f64, f64) {
    let (d, s0, k, n) = (0.05, 0.001, 1e-2, 0.4);
    let text = format!(
        r#"
[simulation]
dim = 2
spacing = 0.01
end_time = 1.0
frame_interval = 0.1
[domain]
min = [0.0, 0.0]
max = [0.85, 0.1]
walls = ["x-", "x+", "y-"]
[materials.sand]
phase = "soil"
density = 1590.0
young_modulus = 1e7
poisson_ratio = 0.3
tan_friction = 0.5
porosity = {n}
hydraulic_conductivity = {k}
[materials.water]
phase = "water"
density = 1000.0
sound_speed = 10.0
[[bodies]]
material = "sand"
box = {{ min = [0.05, 0.0], max = [0.85, 0.07] }}
[[bodies]]
material = "water"
box = {{ min = [0.0, 0.0], max = [0.05, 0.05] }}
[reservoir]
material = "water"
zone = {{ min = [0.0, 0.0], max = [0.05, 0.1] }}
level = [[0.0, {d}]]
pool = 100
"#
    );
    let path = Path::new("boussinesq.toml");
    let case = sanso::case::parse_case(&text, path).unwrap();
    let levels = vec![vec![0.0, d], vec![dt, d + s0]];
    let (t, x) = (25.0, 0.2);
    let (recs, grid, sol) =
        sanso::seepage::transient_seepage(&case, path, cell, &levels, t, dt, t, None, None)
            .unwrap();
    let last = recs.last().unwrap();
    // The balance of the stored water: implicit Euler conserves it to the Picard iteration's
    // tolerance (10⁻⁷ of the head range per step; 3e-5 of the change measured).
    assert!(
        (last.stored_change - last.net_inflow).abs() < 1e-4 * last.stored_change.abs().max(1e-9),
        "stored {:.6e} m² against the inflow's {:.6e} m²",
        last.stored_change,
        last.net_inflow
    );
    // The water table x into the soil (which starts at 0.05 m): the phreatic line's height.
    let line = sol.phreatic_line(&grid);
    let p = line
        .iter()
        .min_by(|a, b| (a[0] - 0.05 - x).abs().total_cmp(&(b[0] - 0.05 - x).abs()))
        .unwrap();
    let rise = p[1] - d;
    let kappa = k * (d + 0.5 * s0) / n;
    let exact = s0 * erfc(x / (2.0 * (kappa * t).sqrt()));
    let volume = n * s0 * 2.0 * (kappa * t / std::f64::consts::PI).sqrt();
    (rise, exact, last.stored_change, volume)
}

/// The complementary error function (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7).
fn erfc(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let y = t
        * (0.254829592
            + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))))
        * (-x * x).exp();
    if x >= 0.0 {
        y
    } else {
        2.0 - y
    }
}

#[test]
fn a_raised_head_spreads_into_an_unconfined_aquifer_as_boussinesq_says_two_resolutions() {
    let mut errors = vec![];
    for (cell, dt) in [(0.005, 1.0), (0.0025, 0.5)] {
        let (rise, exact, stored, volume) = boussinesq_rise(cell, dt);
        let err = (rise - exact) / exact;
        let err_v = (stored - volume) / volume;
        eprintln!(
            "cell {cell} m, dt {dt} s: the water table at x = 0.2 m rose {:.4} mm against {:.4} mm ({:+.2} %); stored {stored:.4e} m² against {volume:.4e} ({:+.2} %)",
            1e3 * rise,
            1e3 * exact,
            100.0 * err,
            100.0 * err_v
        );
        assert!(err_v.abs() < 0.05, "volume {:+.2} %", 100.0 * err_v);
        errors.push(err);
    }
    assert!(errors[0].abs() < 0.05, "{:+.2} %", 100.0 * errors[0]);
    assert!(
        errors[1].abs() < errors[0].abs(),
        "the error must fall: {:+.2} % then {:+.2} %",
        100.0 * errors[0],
        100.0 * errors[1]
    );
}

/// The 3-D main job's sections (`cases/levee_3d.toml`, cells of 5 mm): one outside the seam is
/// the 2-D main job's section cell for cell, so its heads and discharge are the 2-D case's
/// exactly; the section through the seam, whose mouth lies above the first river level,
/// passes the same discharge at 0.10 m (the seam drained: within 0.1 %) and at 0.14 m, with
/// the river over its mouth, more of it, out of a seepage face reaching higher up the landside
/// slope, whose Bishop factor falls below the plain section's. The control of the seam's effect
/// is the plain section of the same case and level.
#[test]
fn a_3d_levees_sections_solve_alone_and_its_seam_matters_once_the_river_covers_its_mouth() {
    let cell = 0.005;
    let slope = Some(([0.625, 1.4], 1.0));
    let report = |file: &str, level: f64, y: Option<f64>| {
        let path = Path::new(file);
        let case = load_case(path).unwrap();
        sanso::seepage::seepage_report(&case, path, Some(cell), Some(level), slope, y, None)
            .unwrap()
    };
    for level in [0.1, 0.14] {
        let (flat, g2, s2) = report("cases/levee_saturated_2d.toml", level, None);
        let (plain, g3, s3) = report("cases/levee_3d.toml", level, Some(0.05));
        let (seam, _, _) = report("cases/levee_3d.toml", level, Some(0.2));
        let q = |r: &sanso::seepage::SeepageReport| r.waters[0].inflow;
        let top = |r: &sanso::seepage::SeepageReport| r.seepage_face_extent.unwrap()[1][1];
        let f = |r: &sanso::seepage::SeepageReport| r.slope.as_ref().unwrap().factor;
        eprintln!(
            "river at {level} m: 2-D q = {:.5e} m²/s, F = {:.3}; 3-D plain q = {:.5e}, face top {:.4} m, F = {:.3}; seam q = {:.5e}, face top {:.4} m, F = {:.3}",
            q(&flat),
            f(&flat),
            q(&plain),
            top(&plain),
            f(&plain),
            q(&seam),
            top(&seam),
            f(&seam)
        );
        let bits = |h: &[f64]| h.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert!(
            g2.cells == g3.cells && bits(&s2.head) == bits(&s3.head),
            "the plain 3-D section is not the 2-D one"
        );
        assert_eq!(q(&flat), q(&plain));
        if level < 0.12 {
            assert!(
                (q(&seam) / q(&plain) - 1.0).abs() < 1e-3 && (f(&seam) - f(&plain)).abs() < 1e-3,
                "the drained seam changed the first level's seepage"
            );
        } else {
            assert!(
                q(&seam) > 1.3 * q(&plain)
                    && top(&seam) > top(&plain) + 0.02
                    && f(&seam) < f(&plain) - 0.05,
                "the river over the seam's mouth did not carry its head into the levee"
            );
        }
    }
}

/// The 3-D main job's start (`cases/levee_3d.toml` at dp = 0.02 m) against the 2-D main job's:
/// outside the seam every soil particle starts at the 2-D section's effective stress (from the
/// same steady seepage's pore pressure), site for site, along the whole reach; and the seam's
/// particles, a body inside the levee's body, start under the levee's sand above them (the
/// overburden of every soil body over a site, not only its own body's: the 2-D sand's stress
/// at the same site, where the seam's own 3 cm would give at most a third of it). The soil under
/// the river carries the pond's weight: every site starts in compression.
#[test]
fn the_3d_main_jobs_start_is_the_2d_sections_along_its_length_seam_included() {
    let coarse = [("\nspacing = 0.01 ", "\nspacing = 0.02 ")];
    let flat = common::case_with("levee_saturated_2d.toml", &coarse);
    let reach = common::case_with("levee_3d.toml", &coarse);
    let key = |x: f64, z: f64| ((x / 1e-4).round() as i64, (z / 1e-4).round() as i64);
    const SOIL: u32 = sanso::physics::PHASE_SOIL;
    // Under the river the pond's weight is on the soil: no site starts in tension.
    let g = 9.81;
    for i in (0..flat.pool_start).filter(|&i| flat.phase_of(i) == SOIL) {
        let [x, z, _] = flat.pos[i];
        assert!(
            flat.stress[i][1] < 0.0,
            "the soil at ({x:.3}, {z:.3}) starts in tension: σ_v = {:.1} Pa (a pond of ρ_w g h = {:.0} Pa over it)",
            flat.stress[i][1],
            1000.0 * g * (0.1 - (x - 0.25) / 2.5).max(0.0)
        );
    }
    let mut sites = std::collections::HashMap::new();
    for i in (0..flat.pool_start).filter(|&i| flat.phase_of(i) == SOIL) {
        sites.insert(
            (key(flat.pos[i][0], flat.pos[i][1]), flat.phase_of(i)),
            (flat.stress[i][1], flat.stress[i][0]),
        );
    }
    let seam_material = reach
        .materials
        .iter()
        .position(|m| m.name == "seam")
        .unwrap() as u32;
    let (mut compared, mut seam_sites, mut worst_seam_row) = (0, 0, 0.0f64);
    for i in 0..reach.pool_start {
        let p = reach.pos[i];
        if reach.phase_of(i) != SOIL {
            continue;
        }
        let Some(&(sv, sh)) = sites.get(&(key(p[0], p[2]), SOIL)) else {
            panic!("a soil site at {p:?} that the 2-D section does not hold");
        };
        let in_seam = reach.material[i] == seam_material;
        if in_seam {
            seam_sites += 1;
        }
        // Outside the seam's sections, stresses from the same depths by other sums: within
        // rounding. In them, the drained seam still conducts 30 × 1e-4 of the sand: the heads
        // move by a few 1e-4 of their range (the discharge by 2e-4); allow 1 Pa.
        let seam_row = (0.15..0.25).contains(&p[1]);
        let tol = |b: f64| {
            if seam_row {
                1.0 + 1e-3 * b.abs()
            } else {
                1e-9 * (1.0 + b.abs())
            }
        };
        let (dv, dh) = (
            (reach.stress[i][2] - sv).abs(),
            (reach.stress[i][0] - sh).abs(),
        );
        if seam_row {
            worst_seam_row = worst_seam_row.max(dv);
        }
        assert!(
            dv <= tol(sv) && dh <= tol(sh),
            "site ({:.3}, {:.3}, {:.3}){}: σ_v, σ_h = {:.6}, {:.6} Pa in 3-D against {sv:.6}, {sh:.6} Pa in 2-D",
            p[0],
            p[1],
            p[2],
            if in_seam { " in the seam" } else { "" },
            reach.stress[i][2],
            reach.stress[i][0]
        );
        compared += 1;
    }
    eprintln!(
        "{compared} sites compared, {seam_sites} of them in the seam; σ_v within {worst_seam_row:.3} Pa in the seam's sections"
    );
    assert!(
        seam_sites > 0
            && compared
                == reach.pool_start
                    - (0..reach.pool_start)
                        .filter(|&i| reach.phase_of(i) != SOIL)
                        .count()
    );
}
