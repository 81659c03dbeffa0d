//! The 3-D reach (`cases/levee_sudden_rise_3d.toml`, periodic along y) against the 2-D section at the same
//! spacing (dp = 0.02 m, the reach 9 columns wide, 0.1 s: the river's rise and the first
//! seepage). The problem does not vary along y, so the 3-D solution averaged over y must be the
//! 2-D one up to the kernels' difference (the 2-D and 3-D cubic splines weigh the same lattice
//! differently): compared per lattice site of the start, the pore water's pressure and the
//! soil's vertical displacement.
//! Measured (2-core machine, 2026-12-16, 995 s with a benchmark beside it): pore pressure rms
//! 1.39 %, max 4.71 % of ρ_w g 0.14 m over 125 sites; soil Δz within 1.3e-4 m; the pressure at
//! one site varies along y by 8.7 % of that scale (f32 round-off in sums of a different order
//! per particle, grown by the acoustic noise of the rising river: the reach is y-invariant only
//! in the mean). Too slow for the suite (3-D coupled steps visit ~113 neighbours nine times):
//! run it with `cargo run --release --example levee_3d_vs_2d`.
// The integration tests' helpers (bundled cases with edits, runs on a named engine).
#[path = "../tests/common/mod.rs"]
mod common;

const SOIL: u8 = 3;

fn main() {
    let reach = common::case_with(
        "levee_sudden_rise_3d.toml",
        &[
            ("spacing = 0.01 ", "spacing = 0.02 "),
            ("end_time = 1.5 ", "end_time = 0.1 "),
            ("max = [1.4, 0.5, 0.3]", "max = [1.4, 0.18, 0.3]"),
            ("max = [0.5, 0.5, 0.1]", "max = [0.5, 0.18, 0.1]"),
            ("max = [0.25, 0.5, 0.3]", "max = [0.25, 0.18, 0.3]"),
        ],
    );
    let section = common::case_with(
        "levee_sudden_rise_2d.toml",
        &[
            ("spacing = 0.01 ", "spacing = 0.02 "),
            ("end_time = 1.5 ", "end_time = 0.1 "),
        ],
    );
    let s3 = common::run_on("cpu-f32", &reach, &common::tmp_dir("levee3d")).unwrap();
    let s2 = common::run_on("cpu-f32", &section, &common::tmp_dir("levee3d-2d")).unwrap();
    let key = |x: f64, z: f64| ((x / 0.02).floor() as i64, (z / 0.02).floor() as i64);
    // (phase, site) → (Σ p, Σ Δz, n, min p, max p) over the reach's y.
    type Sums = (f64, f64, f64, f64, f64);
    let mut sum3: std::collections::BTreeMap<(u8, (i64, i64)), Sums> = Default::default();
    for i in 0..reach.n() {
        let f = &s3.last;
        if f.active[i] == 0 || (f.phase[i] != 1 && f.phase[i] != SOIL) || i >= reach.pool_start {
            continue;
        }
        let (x0, z0) = (reach.pos[i][0], reach.pos[i][2]);
        let e =
            sum3.entry((f.phase[i], key(x0, z0)))
                .or_insert((0.0, 0.0, 0.0, f64::MAX, f64::MIN));
        let p = f.p[i] as f64;
        e.0 += p;
        e.1 += f.x[i][2] - z0;
        e.2 += 1.0;
        e.3 = e.3.min(p);
        e.4 = e.4.max(p);
    }
    let p_scale = 1000.0 * 9.81 * 0.14;
    let (mut p_err, mut p_rms, mut n_p, mut dz_err, mut dz_max, mut spread) =
        (0.0f64, 0.0, 0.0, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..section.n() {
        let f = &s2.last;
        if f.active[i] == 0 || i >= section.pool_start {
            continue;
        }
        let (x0, z0) = (section.pos[i][0], section.pos[i][1]);
        // Pore water (in the levee's base) and the soil.
        let inside = x0 > 0.3 && x0 < 1.05;
        let Some(&(sp, sdz, n, lo, hi)) = sum3.get(&(f.phase[i], key(x0, z0))) else {
            continue;
        };
        if f.phase[i] == 1 && inside {
            let d = (sp / n - f.p[i] as f64).abs() / p_scale;
            p_err = p_err.max(d);
            p_rms += d * d;
            n_p += 1.0;
            spread = spread.max((hi - lo) / p_scale);
        }
        if f.phase[i] == SOIL {
            let dz2 = f.x[i][1] - z0;
            dz_err = dz_err.max((sdz / n - dz2).abs());
            dz_max = dz_max.max(dz2.abs());
        }
    }
    let p_rms = (p_rms / n_p).sqrt();
    eprintln!(
        "levee 3-D vs 2-D at 0.1 s: pore pressure max {:.2} %, rms {:.2} % of ρ_w g 0.14 m over {n_p} sites; spread along y {:.2e}; soil Δz differs by ≤ {:.2e} m (largest Δz {:.2e} m)",
        100.0 * p_err,
        100.0 * p_rms,
        spread,
        dz_err,
        dz_max
    );
    assert!(n_p > 50.0, "only {n_p} pore-water sites compared");
    assert!(p_rms < 0.03, "pore pressure rms {:.2} %", 100.0 * p_rms);
    assert!(p_err < 0.10, "pore pressure max {:.2} %", 100.0 * p_err);
    assert!(spread < 0.15, "the reach varies along y: {spread:.2e}");
}
