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
        sanso::seepage::transient_seepage(&case, path, cell, &levels, t, dt, t, None).unwrap();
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
