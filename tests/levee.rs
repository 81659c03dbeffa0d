//! The saturated levee (seed figs. 7 and 9). The main job, `cases/levee_saturated_2d.toml`:
//! started from the steady seepage of its first river level it stands, and under the raised
//! level's steady seepage it slides from the landside toe upward, as Bishop's factors of the
//! same section and seepage say (F = 1.10 and 0.86); the level held, it stands (the control).
//! Soaked from the river at its crest and the river raised over it, it overtops and the
//! overflow carries the crest away; the river held at the crest, it does not.
//! `cases/levee_sudden_rise_2d.toml` (a straight phreatic line to the landside toe, c = 0):
//! that initial state gives way by itself, the first soil to yield (ε_p > 1 %) at the landside
//! toe (started within 0.2 m of the toe and in the lowest third of the height), no crest
//! particle yielded by then, the yielded zone climbing; every frame carries a phreatic line
//! inside the levee. The surge of a sudden rise and the dry levee's wetting follow.

mod common;

use sanso::case::Scene;
use sanso::sim::RunSummary;
use std::path::{Path, PathBuf};

const SOIL: u8 = 3;

/// Each frame run.json lists: its time [s] and its folder.
fn frame_dirs(out: &std::path::Path) -> Vec<(f64, std::path::PathBuf)> {
    let j = common::run_json(out);
    j["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            let k = f["index"].as_u64().unwrap() as usize;
            (
                f["time"].as_f64().unwrap(),
                out.join(format!("frames/{k:06}")),
            )
        })
        .collect()
}

/// Per frame: (time, highest initial height of the yielded landside particles, yielded crest
/// particles, yielded particles in all).
fn yield_history(
    out: &std::path::Path,
    scene: &sanso::case::Scene,
) -> Vec<(f64, f64, usize, usize)> {
    let mut hist = vec![];
    for (time, dir) in frame_dirs(out) {
        let eps: Vec<f32> = common::npy(&dir, "eps_p.npy");
        let phase: Vec<u8> = common::npy(&dir, "phase.npy");
        let line: Vec<f32> = common::npy(&dir, "phreatic.npy");
        // The phreatic line crosses the levee: points inside its base [0.25, 1.1].
        let inside = line.chunks(2).filter(|p| p[0] > 0.3 && p[0] < 1.05).count();
        assert!(
            inside > 20,
            "t = {time} s: phreatic line has {inside} points in the levee"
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
        hist.push((time, land_top, crest, all));
    }
    hist
}

/// The saturated levee (seed fig. 9) on `engine` until what is checked has happened, at most
/// `until`: the first yield at the landside toe and none on the crest, and with `expect_climb`
/// the landside yield 3 cm higher. Measured (cpu-f32, frames every 0.05 s): the first yield at
/// 0.10 s at z0 = 0.005 m, 0.045 m by 0.20 s, where the run stops.
fn check_levee(engine: &str, until: &str, expect_climb: bool) {
    let scene = common::case_with("levee_sudden_rise_2d.toml", &[("end_time = 1.5 ", until)]);
    let out = common::tmp_dir(&format!("levee-{engine}"));
    // What the test looks for has happened: a first yield, and (expect_climb) its climb.
    let seen = |out: &Path, _: &RunSummary| {
        let hist = yield_history(out, &scene);
        match hist.iter().find(|h| h.3 > 0) {
            Some(first) => !expect_climb || hist.last().unwrap().1 >= first.1 + 0.03,
            None => false,
        }
    };
    let Some(s) = common::run_until(engine, &scene, &out, 0.05, seen) else {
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
fn a_straight_phreatic_line_start_gives_way_from_the_landside_toe_upward_cpu() {
    check_levee("cpu-f32", "end_time = 0.3 ", true);
}

/// Hard case (issue 6): the river rises by half the levee's height (0.075 m) in one 0.01 s
/// control period and the run stays finite (no watchdog, no NaN) while the surge hits the
/// riverside slope.
fn sudden_rise(engine: &str, until: &str) {
    let scene = common::case_with(
        "levee_sudden_rise_2d.toml",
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

/// Per frame of a dry-levee run: (time, wetted particles — water inside the soil, φ < 0.7 —,
/// the wetted zone's landward extent [m] (its 95th percentile of x), phreatic points inside
/// the levee's base).
fn wetting_history(out: &std::path::Path) -> Vec<(f64, usize, f64, usize)> {
    let mut hist = vec![];
    for (time, dir) in frame_dirs(out) {
        let x: Vec<f32> = common::npy(&dir, "x.npy");
        let phase: Vec<u8> = common::npy(&dir, "phase.npy");
        let active: Vec<u8> = common::npy(&dir, "active.npy");
        let phi: Vec<f32> = common::npy(&dir, "porosity.npy");
        let line: Vec<f32> = common::npy(&dir, "phreatic.npy");
        let mut wet: Vec<f32> = (0..phase.len())
            .filter(|&i| phase[i] == 1 && active[i] == 1 && phi[i] < 0.7)
            .map(|i| x[2 * i])
            .collect();
        wet.sort_by(f32::total_cmp);
        let extent = if wet.is_empty() {
            0.0
        } else {
            wet[(wet.len() * 95 / 100).min(wet.len() - 1)] as f64
        };
        let inside = line.chunks(2).filter(|p| p[0] > 0.25 && p[0] < 1.1).count();
        hist.push((time, wet.len(), extent, inside));
    }
    hist
}

/// The dry levee (seed figs. 8 and 10, `cases/levee_dry_2d.toml`, empty pores, staged: the
/// first level for 0.05 s, then the river raised with the skeleton held and k × 10) run to
/// `until`: the water enters the riverside slope and the wetted zone grows and moves landward;
/// a phreatic line (the wetted zone's top) is extracted in every frame; no water is lost.
fn check_dry_levee(engine: &str, until: &str) -> Vec<(f64, usize, f64, usize)> {
    // E = 1 MPa instead of the case's 5 MPa: the first stage's step is the soil's (2.2× longer
    // here); the second holds the skeleton, and the wetting does not depend on the stiffness.
    let scene = common::case_with(
        "levee_dry_2d.toml",
        &[
            ("end_time = 2.05 ", until),
            ("young_modulus = 5e6 ", "young_modulus = 1e6 "),
        ],
    );
    let out = common::tmp_dir(&format!("levee-dry-{engine}"));
    let Some(s) = common::run_on(engine, &scene, &out) else {
        return vec![];
    };
    assert!(s.last.first_non_finite().is_none());
    // run.json counts the particles that left the domain (not the reservoir's unused pool).
    assert_eq!(
        common::run_json(&out)["deactivated"],
        0,
        "{engine}: particles lost"
    );
    let hist = wetting_history(&out);
    for h in &hist {
        eprintln!(
            "{engine}: dry levee t = {:.2} s: {} wetted, landward extent {:.3} m, phreatic points {}",
            h.0, h.1, h.2, h.3
        );
        assert!(h.3 > 5, "t = {}: {} phreatic points in the levee", h.0, h.3);
    }
    // The river rises over 0.1 s and its fill must not throw water up: no water more than
    // three spacings over the highest level of any stage (measured: 1.4 cm over it as the rise
    // ends, 0.1 cm after; the reservoir's fill placing particles against water in flight threw
    // spray to 0.29 m, 15 cm over the river, before `reservoir::WATER_CLEARANCE`).
    let stage_levels = scene.case.stages.iter().filter_map(|st| st.level.as_ref());
    let river = stage_levels
        .flatten()
        .map(|p| p[1])
        .fold(f64::NEG_INFINITY, f64::max);
    let mut highest = f64::NEG_INFINITY;
    for (_, dir) in frame_dirs(&out) {
        let x: Vec<f32> = common::npy(&dir, "x.npy");
        let phase: Vec<u8> = common::npy(&dir, "phase.npy");
        let active: Vec<u8> = common::npy(&dir, "active.npy");
        for i in (0..phase.len()).filter(|&i| phase[i] == 1 && active[i] == 1) {
            highest = highest.max(x[2 * i + 1] as f64);
        }
    }
    eprintln!(
        "{engine}: dry levee: the highest water {highest:.3} m, the river at most {river:.3} m"
    );
    assert!(
        highest < river + 3.0 * scene.spacing,
        "{engine}: water thrown up to {highest:.3} m over a river at {river:.3} m"
    );
    for w in hist.windows(2).skip(1) {
        assert!(
            w[1].1 as f64 >= 0.9 * w[0].1 as f64,
            "the wetted zone shrank: {} → {} at t = {}",
            w[0].1,
            w[1].1,
            w[1].0
        );
    }
    hist
}

/// The wetting has advanced since the first frame after the start (0.05 s): twice the wetted
/// particles, and the front more than a spacing landward.
fn dry_levee_advanced(hist: &[(f64, usize, f64, usize)]) -> Result<(), String> {
    let (Some(first), Some(last)) = (hist.get(1), hist.last()) else {
        return Err("fewer than two frames".into());
    };
    if last.1 < 2 * first.1 {
        return Err(format!(
            "wetted particles {} at {} s → {} at {} s: the water does not enter",
            first.1, first.0, last.1, last.0
        ));
    }
    if last.2 <= first.2 + 0.01 {
        return Err(format!(
            "the front did not move landward: {:.3} → {:.3} m",
            first.2, last.2
        ));
    }
    Ok(())
}

/// The staged dry levee to 1.0 s (cpu-f32, dp = 0.01): it wets, and the wetting study of the
/// run (`sanso study wetting`) finds the seed's wetting line: the front running ahead along
/// the floor of where it stands at mid-height, and beyond the river's waterline on the
/// riverside slope a line not concave (the least-squares parabola's sag over the span above
/// −dp/2; its convexity is not resolved at this size). Measured: see docs/VERIFICATION.md.
#[test]
fn dry_levee_wets_from_the_riverside_slope_cpu() {
    let hist = check_dry_levee("cpu-f32", "end_time = 1.0 ");
    if let Err(why) = dry_levee_advanced(&hist) {
        panic!("{why}");
    }
    let out = common::tmp_dir_keep("levee-dry-cpu-f32");
    let scene = common::case_with("levee_dry_2d.toml", &[]);
    std::fs::write(out.join("case.toml"), toml::to_string(&scene.case).unwrap()).unwrap();
    let study = sanso::wetting::wetting_study(&out, &[0.05, 0.5, 1.0]).unwrap();
    let fronts = &study.fronts;
    let depth = |f: &sanso::wetting::Front, row: usize| {
        let (z, x) = f.rows[row];
        sanso::wetting::depth_into_soil(&study.surface, z, x).unwrap()
    };
    for (f, xw) in fronts.iter().zip(&study.waterline) {
        eprintln!(
            "t = {:.2} s: the front at the floor {:.3} m ({:.3} m into the soil), at mid-height {:.3} m into it; the wetting line's sag beyond the waterline {:?} m",
            f.time,
            f.at_floor().unwrap(),
            depth(f, 0),
            depth(f, f.rows.len() / 2),
            xw.and_then(|x| f.sag_below_chord(x))
        );
    }
    let (a, b) = (fronts[0].at_floor().unwrap(), fronts[2].at_floor().unwrap());
    assert!(b > a + 2.0 * scene.spacing, "{a} → {b} m");
    let last = &fronts[2];
    let sag = study.waterline[2]
        .and_then(|x| last.sag_below_chord(x))
        .expect("no wetting line beyond the waterline at 1 s");
    // The sag of a fit through the 4–7 points beyond the waterline is within the run's chaos
    // by 1 s: perturbations that change no physics moved it between −3.3 and +4.9 mm
    // (docs/VERIFICATION.md, "What is weak"), so at this size the test asks only that the line
    // is not concave beyond half a spacing; the lag in the centre is the next assertion.
    assert!(
        sag > -0.5 * scene.spacing,
        "the wetting line at 1 s is concave: sag {sag:+.4} m"
    );
    assert!(
        depth(last, 0) > depth(last, last.rows.len() / 2) + 2.0 * scene.spacing,
        "at 1 s the front does not run ahead along the floor"
    );
    for f in [
        "wetting_fronts.png",
        "wetting_fronts.csv",
        "wetting_lines.csv",
    ] {
        assert!(out.join(f).exists(), "{f} not written");
    }
}

/// The dry levee with air in its pores (seed fig. 10 as the seed poses it,
/// `cases/levee_dry_air_2d.toml`), at dp = 0.02 m to 0.2 s (the air's true sound speed makes
/// the step 17 times the water's alone; dp = 0.01 is measured in the case's header): the
/// water enters the riverside slope and the air gives way. Checked: nothing lost and nothing
/// non-finite; every air particle is either in the pores or vented through the vent (none
/// lost); the pore air landward of the crest's riverside edge (x > 0.6 m) stays under 10 % of
/// the river's head ρ_w g 0.14 m = 137 Pa in every frame (the estimate: ≤ 90 Pa to push the
/// air 0.5 m out at Darcy's flux; a closed levee would hold its air at the river's pressure);
/// the wetted zone grows; a phreatic line in every frame.
#[test]
fn dry_levee_with_pore_air_wets_as_the_air_gives_way_cpu() {
    let scene = common::case_with(
        "levee_dry_air_2d.toml",
        &[
            ("spacing = 0.01 ", "spacing = 0.02 "),
            ("end_time = 1.0 ", "end_time = 0.2 "),
        ],
    );
    let out = common::tmp_dir("levee-dry-air-cpu-f32");
    let s = common::run_on("cpu-f32", &scene, &out).unwrap();
    assert!(s.last.first_non_finite().is_none());
    let j = common::run_json(&out);
    assert_eq!(j["status"], "completed");
    assert_eq!(j["deactivated"], 0, "particles lost: {}", j["deactivated"]);
    let air0 = (0..scene.n()).filter(|&i| scene.phase_of(i) == 2).count();
    let air_now = (0..scene.n())
        .filter(|&i| s.last.phase[i] == 2 && s.last.active[i] == 1)
        .count();
    let vented = j["vent"]["air_vented"].as_u64().unwrap() as usize;
    assert_eq!(air_now + vented, air0, "air unaccounted for: {}", j["vent"]);
    let hist = wetting_history(&out);
    let limit = 0.1 * 1000.0 * 9.81 * 0.14;
    for ((time, dir), h) in frame_dirs(&out).into_iter().zip(&hist) {
        let x: Vec<f32> = common::npy(&dir, "x.npy");
        let p: Vec<f32> = common::npy(&dir, "p.npy");
        let phase: Vec<u8> = common::npy(&dir, "phase.npy");
        let active: Vec<u8> = common::npy(&dir, "active.npy");
        let p_far = (0..phase.len())
            .filter(|&i| phase[i] == 2 && active[i] == 1 && x[2 * i] > 0.6)
            .map(|i| p[i] as f64)
            .fold(0.0, f64::max);
        eprintln!(
            "pore air: t = {time:.2} s: {} wetted, landward extent {:.3} m, phreatic points {}, \
             pore air at x > 0.6 m at most {p_far:.1} Pa",
            h.1, h.2, h.3
        );
        assert!(
            p_far < limit,
            "t = {time}: the pore air holds {p_far:.0} Pa"
        );
        assert!(h.3 > 5, "t = {time}: {} phreatic points in the levee", h.3);
    }
    let (first, last) = (hist[0], *hist.last().unwrap());
    // Measured: 2 → 4 wetted, the far pore air at most 16.7 Pa, none vented yet (cpu-f32; to
    // 0.3 s: 2 → 6, 19 Pa, 1 vented, the GPU alike).
    assert!(
        last.1 > first.1,
        "the wetted zone did not grow: {} → {}",
        first.1,
        last.1
    );
}

/// What an overtopping run shows: the run.json events, the crest's surface rows' mean landward
/// displacement [m] and the crest's settlement [m] (the drop of the highest soil over the
/// crest's initial span, 0.625–0.725 m).
struct Overtopping {
    events: Vec<serde_json::Value>,
    crest_shift: f64,
    settlement: f64,
}

/// What the run in `out` shows at its last frame `s`.
fn overtopping_measure(scene: &Scene, out: &Path, s: &RunSummary, tag: &str) -> Overtopping {
    assert!(
        s.last.first_non_finite().is_none(),
        "{tag}: non-finite state"
    );
    let dp = scene.spacing;
    let soil: Vec<usize> = (0..scene.n())
        .filter(|&i| scene.phase_of(i) == SOIL as u32)
        .collect();
    let top0 = soil
        .iter()
        .map(|&i| scene.pos[i][1])
        .fold(f64::MIN, f64::max);
    let crest: Vec<usize> = soil
        .iter()
        .copied()
        .filter(|&i| scene.pos[i][1] > top0 - 1.5 * dp)
        .collect();
    let f = &s.last;
    let crest_shift = crest
        .iter()
        .map(|&i| f.x[i][0] - scene.pos[i][0])
        .sum::<f64>()
        / crest.len() as f64;
    let top = soil
        .iter()
        .filter(|&&i| f.active[i] == 1 && f.x[i][0] > 0.625 && f.x[i][0] < 0.725)
        .map(|&i| f.x[i][1])
        .fold(f64::MIN, f64::max);
    let events = common::run_json(out)["events"].as_array().unwrap().clone();
    Overtopping {
        events,
        crest_shift,
        settlement: top0 - top,
    }
}

fn overtopped(r: &Overtopping) -> bool {
    r.events.iter().any(|e| e["kind"] == "overtopping")
}

/// The main job's third stage, overtopping (the end of seed fig. 9), at dp = 0.0125 m (12
/// particles over the height) with its first two stages cut to one frame each (0.05 s): the
/// pore water takes the steady seepage of the river at the crest (0.15 m), and the river rises
/// 5 cm over it. run.json logs "overtopping", and the overflow carries the crest's surface rows
/// landward by more than two spacings and lowers the crest by more than half of one. The
/// control is the same run with the river held at the crest: the same soaked levee, no
/// overflow, no overtopping logged, its crest creeping (the landside slope's own slip) by less
/// than a third of that. The two runs go side by side, a frame (0.05 s) at a time, and stop
/// together once the crest is carried (at most 1.4 s).
/// Measured: overtopping logged at 1.05 s, when the crest rows had moved 4.27 cm landward and
/// the crest settled 1.32 cm; with the river at the crest 0.86 and 0.22 cm (2 × 40 s).
#[test]
fn the_main_job_overtops_once_the_river_is_raised_over_its_crest_cpu() {
    // E = 1 MPa instead of the case's 5 MPa: the soil's P-wave speed sets the step (65 m/s →
    // 29 m/s), and the stiffness plays no part in what is checked.
    const COARSE: [(&str, &str); 6] = [
        ("\nspacing = 0.01 ", "\nspacing = 0.0125 "),
        ("end_time = 2.5 ", "end_time = 1.4 "),
        ("young_modulus = 5e6 ", "young_modulus = 1e6 "),
        ("duration = 0.5 ", "duration = 0.05 "),
        ("duration = 1.0 ", "duration = 0.05 "),
        ("duration = 1.0 ", "duration = 1.3 "),
    ];
    let mut held = COARSE.to_vec();
    held.push((
        "level = [[0.0, 0.15], [0.05, 0.2]]",
        "level = [[0.0, 0.15]]",
    ));
    let dp = 0.0125;
    let over_scene = common::case_with("levee_saturated_2d.toml", &COARSE);
    let held_scene = common::case_with("levee_saturated_2d.toml", &held);
    let (over_out, held_out) = (
        common::tmp_dir("levee-main-over"),
        common::tmp_dir("levee-main-over-held"),
    );
    let carried =
        |r: &Overtopping| overtopped(r) && r.crest_shift > 2.0 * dp && r.settlement > 0.5 * dp;
    let mut t = 0.0;
    let (over, held) = loop {
        t = ((t + 0.05) * 20.0f64).round() / 20.0;
        let span = |scene: &Scene, out: &Path, tag: &str| {
            let s = common::run_span("cpu-f32", scene, out, t, t > 0.05 + 1e-9).unwrap();
            overtopping_measure(scene, out, &s, tag)
        };
        let (over, held) = std::thread::scope(|s| {
            let a = s.spawn(|| span(&over_scene, &over_out, "over"));
            let b = s.spawn(|| span(&held_scene, &held_out, "held"));
            (a.join().unwrap(), b.join().unwrap())
        });
        if t >= 1.4 - 1e-9 || carried(&over) {
            break (over, held);
        }
    };
    for (r, tag) in [(&over, "over the crest"), (&held, "at the crest")] {
        eprintln!(
            "cpu-f32 river {tag} at {t:.2} s: crest rows moved {:.4} m landward, crest settled {:.4} m, events {:?}",
            r.crest_shift,
            r.settlement,
            r.events
                .iter()
                .map(|e| (e["kind"].clone(), e["time"].clone()))
                .collect::<Vec<_>>()
        );
    }
    // Both runs soaked the levee at the third stage's start from the river at the crest.
    for r in [&over, &held] {
        let resets: Vec<_> = r
            .events
            .iter()
            .filter(|e| e["kind"] == "pore_water_reset")
            .collect();
        assert_eq!(resets.len(), 2, "{resets:?}");
        assert!((resets[1]["time"].as_f64().unwrap() - 0.1).abs() < 1e-9);
        assert_eq!(resets[1]["level"].as_f64().unwrap(), 0.15);
    }
    assert!(
        overtopped(&over),
        "no overtopping logged: {:?}",
        over.events
    );
    assert!(
        !overtopped(&held),
        "overtopping logged with the river at the crest: {:?}",
        held.events
    );
    assert!(
        over.crest_shift > 2.0 * dp && over.settlement > 0.5 * dp,
        "the overflow did not carry the crest: {:.4} m landward, {:.4} m down",
        over.crest_shift,
        over.settlement
    );
    assert!(
        held.crest_shift < over.crest_shift / 3.0 && held.settlement < over.settlement / 2.0,
        "the crest moved as much without overflow: {:.4} m landward, {:.4} m down",
        held.crest_shift,
        held.settlement
    );
}

/// A frame of [`landside_history`]: (time [s], mean displacement [m], yielded, highest z0 [m]).
type Landside = (f64, f64, usize, f64);

/// Per frame of a run of `cases/levee_saturated_2d.toml`: (time, the landside slope's mean
/// displacement [m], landside particles past 1 % plastic strain, the highest initial height
/// among them [m]). The landside slope: the soil that starts at x ∈ [0.725, 1.1] m.
fn landside_history(out: &Path, scene: &Scene) -> Vec<Landside> {
    let zone: Vec<usize> = (0..scene.n())
        .filter(|&i| {
            scene.phase_of(i) == SOIL as u32 && scene.pos[i][0] >= 0.725 && scene.pos[i][0] <= 1.1
        })
        .collect();
    let mut hist = vec![];
    for (time, dir) in frame_dirs(out) {
        let x: Vec<f32> = common::npy(&dir, "x.npy");
        let eps: Vec<f32> = common::npy(&dir, "eps_p.npy");
        let mut sum = 0.0;
        let (mut yielded, mut top) = (0, -1.0f64);
        for &i in &zone {
            let p0 = scene.pos[i];
            sum +=
                ((x[2 * i] as f64 - p0[0]).powi(2) + (x[2 * i + 1] as f64 - p0[1]).powi(2)).sqrt();
            if eps[i] > 0.01 {
                yielded += 1;
                top = top.max(p0[1]);
            }
        }
        hist.push((time, sum / zone.len() as f64, yielded, top));
    }
    hist
}

/// The main job (seed figs. 7 and 9 as a phased analysis runs them), at dp = 0.02 m (7 particles
/// over the height) with its stages shortened to 0.3 s and 0.5 s (cpu-f32, two runs side by
/// side, about 20 s): started from the steady seepage of the first level (0.1 m, Bishop's
/// F = 1.10 under it) the levee stands; when the river is raised to 0.14 m and the pore water
/// takes that level's steady seepage (F = 0.86) the landside slope slides. The control is the
/// same run with the second stage at the first level (its pore water reset to the same steady
/// seepage): it goes on standing. The runs are bit-identical through the first stage.
/// Measured: first stage 0.16 mm mean displacement of the landside slope; second stage 2.7 mm
/// more when raised against 0.4 mm more in the control, 61 landside particles past 1 % plastic
/// strain against 16, the first of them at the toe.
#[test]
fn the_main_job_stands_at_the_first_level_and_slides_when_the_river_is_raised_cpu() {
    let levels = ["0.14", "0.1"];
    let runs: Vec<Option<(f64, Vec<Landside>, PathBuf)>> = std::thread::scope(|s| {
        let handles: Vec<_> = levels
            .iter()
            .map(|level| {
                s.spawn(move || {
                    let scene = common::case_with(
                        "levee_saturated_2d.toml",
                        &[
                            ("spacing = 0.01 ", "spacing = 0.02 "),
                            ("end_time = 2.5 ", "end_time = 0.8 "),
                            ("duration = 0.5 ", "duration = 0.3 "),
                            ("duration = 1.0 ", "duration = 0.5 "),
                            (
                                "level = [[0.0, 0.14]]",
                                &format!("level = [[0.0, {level}]]"),
                            ),
                        ],
                    );
                    // The limit-equilibrium reference of the same section, seepage and
                    // strength.
                    let (report, _, _) = sanso::seepage::seepage_report(
                        &scene.case,
                        Path::new("cases/levee_saturated_2d.toml"),
                        None,
                        Some(level.parse().unwrap()),
                        Some(([0.625, 1.4], 1.0)),
                        None,
                        None,
                    )
                    .unwrap();
                    let out = common::tmp_dir(&format!("levee-main-{level}"));
                    let s = common::run_on("cpu-f32", &scene, &out)?;
                    assert!(s.last.first_non_finite().is_none());
                    let hist = landside_history(&out, &scene);
                    Some((report.slope.unwrap().factor, hist, out))
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let [Some(raised), Some(held)] = [runs[0].clone(), runs[1].clone()] else {
        return;
    };
    for ((f, hist, _), level) in [&raised, &held].into_iter().zip(levels) {
        for h in hist {
            eprintln!(
                "second stage at {level} m (Bishop F = {f:.3}): t = {:.2} s: landside mean displacement {:.2e} m, {} yielded, up to z0 = {:.3} m",
                h.0, h.1, h.2, h.3
            );
        }
    }
    assert!(
        raised.0 < 0.95 && held.0 > 1.05,
        "Bishop's factors {:.3} (0.14 m) and {:.3} (0.1 m) do not bracket 1",
        raised.0,
        held.0
    );
    // Through the first stage the two runs are one.
    let at = |hist: &[Landside], t: f64| *hist.iter().find(|h| (h.0 - t).abs() < 1e-9).unwrap();
    // (The frame at 0.3 s is written after the second stage's start has reset the pore water.)
    let split = 0.3;
    let x = |out: &Path| -> Vec<f32> { common::npy(&out.join("frames/000005"), "x.npy") };
    assert!(
        x(&raised.2) == x(&held.2),
        "the runs differ before the second stage"
    );
    let dp = 0.02;
    let first = at(&raised.1, split);
    assert!(
        first.1 < 0.05 * dp,
        "the first stage's landside slope moved {:.2e} m on average (stands: < dp/20)",
        first.1
    );
    let onset = raised.1.iter().find(|h| h.2 > 0).unwrap();
    assert!(
        onset.3 < 0.05,
        "the first landside yield is not at the toe: {onset:?}"
    );
    let (a, b) = (held.1.last().unwrap(), raised.1.last().unwrap());
    let (moved_held, moved_raised) = (a.1 - first.1, b.1 - first.1);
    assert!(
        moved_held < 0.05 * dp,
        "the control's landside slope moved {moved_held:.2e} m in the second stage (stands: < dp/20)"
    );
    assert!(
        moved_raised > 0.1 * dp && moved_raised > 5.0 * moved_held,
        "raised, the landside slope moved {moved_raised:.2e} m in the second stage against the control's {moved_held:.2e} m"
    );
    assert!(
        b.3 >= 0.1,
        "raised, the plastic zone did not climb to 2/3 of the height: {b:?}"
    );
    // run.json logs each reset: raised, pool particles filled the newly saturated pores; held
    // at the first level, none were needed.
    let reset = |out: &Path| -> serde_json::Value {
        let j = common::run_json(out);
        let e = j["events"].as_array().unwrap();
        e.iter()
            .find(|e| e["kind"] == "pore_water_reset")
            .cloned()
            .expect("no pore_water_reset event")
    };
    let (r, h) = (reset(&raised.2), reset(&held.2));
    assert!(
        (r["time"].as_f64().unwrap() - split).abs() < 1e-9,
        "the reset at {r}"
    );
    assert!(r["placed"].as_u64().unwrap() > 0, "{r}");
    assert_eq!(h["placed"].as_u64().unwrap(), 0, "{h}");
}

/// The 3-D main job (`cases/levee_3d.toml`: a periodic reach 0.4 m long with a gravelly seam
/// over y ∈ [0.15, 0.25] m whose mouth lies above the first river level) at dp = 0.025 m, its
/// first stage cut to 0.01 s and its second to 0.05 s (cpu-f32, about 20 s). The control is
/// the first stage, the seam in place but dry: every row along y moves alike. Raised over the
/// seam's mouth, the river's head reaches into the levee over the seam (the section's Bishop
/// factor 0.77 against 0.87 elsewhere): the landside slope moves most over the seam, and the
/// rows farthest from it (0.1 m and more from its edges) least.
/// Measured: through the first stage all rows 0.022 mm; 0.05 s after the rise 0.218–0.220 mm over
/// the seam, falling along y to 0.202–0.203 mm in the farthest rows (+8 %).
#[test]
fn the_3d_main_job_slides_first_over_its_seam_once_the_river_covers_its_mouth_cpu() {
    let scene = common::case_with(
        "levee_3d.toml",
        &[
            ("\nspacing = 0.01 ", "\nspacing = 0.025 "),
            ("end_time = 1.5 ", "end_time = 0.06 "),
            ("frame_interval = 0.05 ", "frame_interval = 0.01 "),
            ("pool = 15000", "pool = 1200"),
            ("duration = 0.5 ", "duration = 0.01 "),
            ("duration = 1.0 ", "duration = 0.05 "),
        ],
    );
    let out = common::tmp_dir("levee-3d-seam");
    let Some(s) = common::run_on("cpu-f32", &scene, &out) else {
        return;
    };
    assert!(s.last.first_non_finite().is_none());
    // The landside slope's soil (x0 ∈ [0.725, 1.1] m), by lattice row along y.
    let dp = scene.spacing;
    let rows = ((scene.case.domain.max[1] - scene.case.domain.min[1]) / dp).round() as usize;
    let mut members: Vec<Vec<usize>> = vec![vec![]; rows];
    for i in 0..scene.pool_start {
        let p = scene.pos[i];
        if scene.phase_of(i) == SOIL as u32 && p[0] >= 0.725 && p[0] <= 1.1 {
            members[(p[1] / dp).floor() as usize].push(i);
        }
    }
    let row_y = |r: usize| (r as f64 + 0.5) * dp;
    let profile = |dir: &Path| -> Vec<f64> {
        let x: Vec<f32> = common::npy(dir, "x.npy");
        members
            .iter()
            .map(|m| {
                m.iter()
                    .map(|&i| {
                        let p0 = scene.pos[i];
                        ((x[3 * i] as f64 - p0[0]).powi(2) + (x[3 * i + 2] as f64 - p0[2]).powi(2))
                            .sqrt()
                    })
                    .sum::<f64>()
                    / m.len() as f64
            })
            .collect()
    };
    let frames = frame_dirs(&out);
    let at = |t: f64| {
        profile(
            &frames
                .iter()
                .find(|f| (f.0 - t).abs() < 1e-9)
                .unwrap_or_else(|| panic!("no frame at {t} s"))
                .1,
        )
    };
    let (first, last) = (at(0.01), at(0.06));
    for r in 0..rows {
        eprintln!(
            "row y = {:.4} m: the landside slope's mean displacement {:.3} mm after the first stage, {:.3} mm 0.05 s after the rise",
            row_y(r),
            1e3 * first[r],
            1e3 * last[r]
        );
    }
    let mean = |v: &[f64], pick: &dyn Fn(f64) -> bool| {
        let sel: Vec<f64> = (0..rows)
            .filter(|&r| pick(row_y(r)))
            .map(|r| v[r])
            .collect();
        sel.iter().sum::<f64>() / sel.len() as f64
    };
    let all = mean(&first, &|_| true);
    let spread = first.iter().fold(0.0f64, |m, d| m.max((d - all).abs()));
    assert!(
        spread < 0.01 * all,
        "through the first stage the dry seam's rows moved apart: {:.3e} m about {:.3e} m",
        spread,
        all
    );
    let over = mean(&last, &|y| (0.15..0.25).contains(&y));
    // The farthest rows: 0.1 m and more from the seam's edges, around the periodic reach.
    let far = mean(&last, &|y| !(0.05..0.35).contains(&y));
    assert!(
        over > 1.04 * far,
        "raised, the slope over the seam moved {over:.3e} m against {far:.3e} m far from it"
    );
    let peak = (0..rows)
        .max_by(|&a, &b| last[a].total_cmp(&last[b]))
        .unwrap();
    assert!(
        (0.15..0.25).contains(&row_y(peak)),
        "raised, the slope moved most at y = {:.3} m, not over the seam",
        row_y(peak)
    );
}
