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
