//! The saturated levee under a rising river (seed fig. 9), `cases/levee_saturated_2d.toml` at
//! its bundled resolution (dp = 0.01 m, 15 particles over the height): the seed's model test and
//! its analysis both see the failure start at the landside toe and climb toward the crest.
//! Checked: the first soil to yield (ε_p > 1 %) lies at the landside toe (it started within
//! 0.2 m of the toe and in the lowest third of the height), no crest particle has yielded by
//! then, and the yielded landside zone reaches higher later; run.json logs the first yield
//! there; every frame carries a phreatic line inside the levee.

mod common;

const SOIL: u8 = 3;

/// Per frame: (time, highest initial height of the yielded landside particles, yielded crest
/// particles, yielded particles in all).
fn yield_history(
    out: &std::path::Path,
    scene: &sanso::case::Scene,
) -> Vec<(f64, f64, usize, usize)> {
    let j = common::run_json(out);
    let mut hist = vec![];
    for f in j["frames"].as_array().unwrap() {
        let k = f["index"].as_u64().unwrap() as usize;
        let dir = out.join(format!("frames/{k:06}"));
        let eps: Vec<f32> = common::npy(&dir, "eps_p.npy");
        let phase: Vec<u8> = common::npy(&dir, "phase.npy");
        let line: Vec<f32> = common::npy(&dir, "phreatic.npy");
        // The phreatic line crosses the levee: points inside its base [0.25, 1.1].
        let inside = line.chunks(2).filter(|p| p[0] > 0.3 && p[0] < 1.05).count();
        assert!(
            inside > 20,
            "frame {k}: phreatic line has {inside} points in the levee"
        );
        let (mut land_top, mut crest, mut all) = (-1.0f64, 0, 0);
        for i in 0..phase.len() {
            if phase[i] != SOIL || eps[i] <= 0.01 {
                continue;
            }
            all += 1;
            let (x0, z0) = (scene.pos[i][0], scene.pos[i][1]);
            if z0 > 0.12 {
                crest += 1;
            }
            if x0 > 0.9 {
                land_top = land_top.max(z0);
            }
        }
        hist.push((f["time"].as_f64().unwrap(), land_top, crest, all));
    }
    hist
}

fn check_levee(engine: &str, until: &str, expect_climb: bool) {
    let scene = common::case_with("levee_saturated_2d.toml", &[("end_time = 1.5 ", until)]);
    let out = common::tmp_dir(&format!("levee-{engine}"));
    let Some(s) = common::run_on(engine, &scene, &out) else {
        return;
    };
    assert!(s.last.first_non_finite().is_none());
    let hist = yield_history(&out, &scene);
    for h in &hist {
        eprintln!(
            "{engine}: t = {:.2} s: landside yield up to z0 = {:.3} m, crest {}, all {}",
            h.0, h.1, h.2, h.3
        );
    }
    let first = hist.iter().find(|h| h.3 > 0).expect("no soil yielded");
    assert!(
        first.1 >= 0.0,
        "{engine}: the first yield is not on the landside: {first:?}"
    );
    assert!(
        first.1 < 0.05,
        "{engine}: the first landside yield is not at the toe: {first:?}"
    );
    assert_eq!(
        first.2, 0,
        "{engine}: the crest yielded as early as the toe"
    );
    let j = common::run_json(&out);
    let ev = &j["events"][0];
    assert_eq!(ev["kind"], "first_yield");
    assert!(ev["initial_x"][0].as_f64().unwrap() > 0.9, "{ev}");
    if expect_climb {
        let last = hist.last().unwrap();
        assert!(
            last.1 >= first.1 + 0.03,
            "{engine}: the landside yield did not climb: {first:?} → {last:?}"
        );
    }
}

#[test]
fn saturated_levee_fails_from_the_landside_toe_upward_cpu() {
    check_levee("cpu-f32", "end_time = 0.6 ", true);
}

#[test]
fn saturated_levee_first_yields_at_the_landside_toe_gpu() {
    check_levee("gpu", "end_time = 0.2 ", false);
}

/// Hard case (issue 6): the river rises by half the levee's height (0.075 m) in one 0.01 s
/// control period and the run stays finite (no watchdog, no NaN) while the surge hits the
/// riverside slope.
fn sudden_rise(engine: &str, until: &str) {
    let scene = common::case_with(
        "levee_saturated_2d.toml",
        &[
            ("end_time = 1.5 ", until),
            ("frame_interval = 0.05 ", "frame_interval = 0.01 "),
            (
                "level = [[0.0, 0.1], [0.05, 0.1], [0.15, 0.14]]",
                "level = [[0.0, 0.05], [0.01, 0.05], [0.011, 0.125]]",
            ),
            ("max = [0.5, 0.1] }   # m", "max = [0.375, 0.05] }   # m"),
            ("[0.5, 0.1], [0.25, 0.1]]", "[0.375, 0.05], [0.25, 0.05]]"),
        ],
    );
    let out = common::tmp_dir(&format!("levee-rise-{engine}"));
    let Some(s) = common::run_on(engine, &scene, &out) else {
        return;
    };
    assert!(s.last.first_non_finite().is_none());
    let j = common::run_json(&out);
    let used = j["reservoir"]["used"].as_u64().unwrap();
    eprintln!(
        "{engine}: sudden rise: {used} particles added, t = {:.2} s",
        s.time
    );
    assert!(used > 150, "{engine}: the rise added {used} particles");
}

#[test]
fn sudden_rise_of_half_the_height_stays_stable_cpu() {
    sudden_rise("cpu-f32", "end_time = 0.2 ");
}

#[test]
fn sudden_rise_of_half_the_height_stays_stable_gpu() {
    sudden_rise("gpu", "end_time = 0.05 ");
}

/// The 3-D reach (`cases/levee_3d.toml`, periodic along y) against the 2-D section at the same
/// spacing (dp = 0.02 m, the reach 9 columns wide, 0.1 s: the river's rise and the first
/// seepage). The problem does not vary along y, so the 3-D solution averaged over y must be the
/// 2-D one up to the kernels' difference (the 2-D and 3-D cubic splines weigh the same lattice
/// differently): compared per lattice site of the start, the pore water's pressure and the
/// soil's vertical displacement.
/// Measured (2-core machine, 2026-12-16, 995 s with a benchmark beside it): pore pressure rms
/// 1.39 %, max 4.71 % of ρ_w g 0.14 m over 125 sites; soil Δz within 1.3e-4 m; the pressure at
/// one site varies along y by 8.7 % of that scale (f32 round-off in sums of a different order
/// per particle, grown by the acoustic noise of the rising river: the reach is y-invariant only
/// in the mean). Too slow for the suite (3-D coupled steps visit ~113 neighbours nine times):
/// run it with `cargo test --release --test levee -- --ignored`.
#[test]
#[ignore = "a 3-D run of ≈ 15 min on 2 cores: cargo test --release --test levee -- --ignored"]
fn levee_3d_reach_matches_the_2d_section() {
    let reach = common::case_with(
        "levee_3d.toml",
        &[
            ("spacing = 0.01 ", "spacing = 0.02 "),
            ("end_time = 1.5 ", "end_time = 0.1 "),
            ("max = [1.4, 0.5, 0.3]", "max = [1.4, 0.18, 0.3]"),
            ("max = [0.5, 0.5, 0.1]", "max = [0.5, 0.18, 0.1]"),
            ("max = [0.25, 0.5, 0.3]", "max = [0.25, 0.18, 0.3]"),
        ],
    );
    let section = common::case_with(
        "levee_saturated_2d.toml",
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
