//! Checkpoint and restart, interrupts, killed writers (nothing lost, nothing silent):
//! - `--resume` continues a stopped run bit-identically to an uninterrupted one (CPU and GPU);
//! - Ctrl-C (SIGINT) ends a run with a final frame and run.json "interrupted", exit code 130,
//!   and `--resume` then completes it;
//! - a writer killed with SIGKILL leaves no partial `.npy` that looks complete.

mod common;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn sanso() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sanso"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// A small dam break case file in `dir`.
fn small_case(dir: &Path, end: f64) -> PathBuf {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dam_break_2d.toml"),
    )
    .unwrap();
    let text = text
        .replacen("spacing = 0.005 ", "spacing = 0.01 ", 1)
        .replacen("end_time = 0.3 ", &format!("end_time = {end} "), 1);
    let p = dir.join("small_dam_break.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run_ok(args: &[&str]) {
    let o = sanso().args(args).output().unwrap();
    assert!(
        o.status.success(),
        "sanso {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn frame_bytes(out: &Path, k: usize) -> Vec<(String, Vec<u8>)> {
    // Soil and coupled scenes write more fields; compare whatever the frame holds.
    let extra = ["stress", "eps_p", "porosity"]
        .into_iter()
        .filter(|f| out.join(format!("frames/{k:06}/{f}.npy")).exists());
    ["x", "v", "rho", "p", "phase", "active"]
        .into_iter()
        .chain(extra)
        .map(|f| {
            (
                f.to_string(),
                std::fs::read(out.join(format!("frames/{k:06}/{f}.npy"))).unwrap(),
            )
        })
        .collect()
}

fn resume_is_bit_identical(backend: &str) {
    let dir = common::tmp_dir(&format!("resume-{backend}"));
    let case = small_case(&dir, 0.04);
    resume_is_bit_identical_case(backend, &case);
}

/// The submerged soil column (soil, water, drag, Kahan-compensated pore water), short: a resume
/// must rebuild the neighbour grid for the drag, the step's first pass.
fn coupled_case(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/submerged_column_2d.toml"),
    )
    .unwrap();
    let text = text
        .replacen("end_time = 0.1 ", "end_time = 0.02 ", 1)
        .replacen("frame_interval = 0.02 ", "frame_interval = 0.005 ", 1);
    let p = dir.join("small_submerged.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn resume_of_a_coupled_run_is_bit_identical_cpu() {
    let dir = common::tmp_dir("resume-coupled-cpu");
    resume_is_bit_identical_case("cpu", &coupled_case(&dir));
}

#[test]
fn resume_of_a_coupled_run_is_bit_identical_gpu() {
    if common::gpu().is_none() {
        return;
    }
    let dir = common::tmp_dir("resume-coupled-gpu");
    resume_is_bit_identical_case("gpu", &coupled_case(&dir));
}

fn resume_is_bit_identical_case(backend: &str, case: &Path) {
    let dir = case.parent().unwrap();
    let (a, b) = (dir.join("a"), dir.join("b"));
    let c = case.to_str().unwrap();
    run_ok(&[
        "run",
        c,
        "--backend",
        backend,
        "--no-pictures",
        "--out",
        a.to_str().unwrap(),
    ]);
    run_ok(&[
        "run",
        c,
        "--backend",
        backend,
        "--no-pictures",
        "--out",
        b.to_str().unwrap(),
        "--frames",
        "2",
    ]);
    assert!(!b.join("frames/000003").exists());
    run_ok(&[
        "run",
        c,
        "--backend",
        backend,
        "--no-pictures",
        "--resume",
        b.to_str().unwrap(),
    ]);
    for k in [3, 4] {
        for ((name, x), (_, y)) in frame_bytes(&a, k).iter().zip(frame_bytes(&b, k)) {
            assert!(
                *x == y,
                "{backend}: frame {k} {name}.npy differs after resume"
            );
        }
    }
    let ja: serde_json::Value = common::run_json(&a);
    let jb: serde_json::Value = common::run_json(&b);
    assert_eq!(jb["status"], "completed");
    let steps = |j: &serde_json::Value| {
        j["frames"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["step"].as_u64().unwrap())
            .collect::<Vec<_>>()
    };
    assert_eq!(steps(&ja), steps(&jb), "{backend}: step counts differ");
    assert_eq!(
        ja["probes"][0]["series"], jb["probes"][0]["series"],
        "{backend}: probe series differ"
    );
}

#[test]
fn resume_is_bit_identical_cpu() {
    resume_is_bit_identical("cpu");
}

#[test]
fn resume_is_bit_identical_gpu() {
    if common::gpu().is_none() {
        return;
    }
    resume_is_bit_identical("gpu");
}

#[test]
fn resume_on_another_engine_is_refused() {
    let dir = common::tmp_dir("resume-other");
    let case = small_case(&dir, 0.02);
    let out = dir.join("o");
    run_ok(&[
        "run",
        case.to_str().unwrap(),
        "--backend",
        "cpu",
        "--no-pictures",
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "1",
    ]);
    let o = sanso()
        .args([
            "run",
            case.to_str().unwrap(),
            "--backend",
            "cpu",
            "--precision",
            "f32",
            "--resume",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("checkpoint is of engine"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Start a CPU run of a case long enough to be caught mid-way, once a frame exists.
fn start_long_run(out: &Path, dir: &Path) -> (std::process::Child, PathBuf) {
    start_long_run_with(out, dir, &[], 2)
}

/// [`start_long_run`] with more arguments to `sanso run`, once frame `frame` exists.
fn start_long_run_with(
    out: &Path,
    dir: &Path,
    extra: &[&str],
    frame: usize,
) -> (std::process::Child, PathBuf) {
    let case = small_case(dir, 5.0);
    let child = sanso()
        .args([
            "run",
            case.to_str().unwrap(),
            "--backend",
            "cpu",
            "--no-pictures",
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while !out.join(format!("frames/{frame:06}")).exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the run wrote no frame {frame}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    (child, case)
}

/// The stop request belongs to its run (`RunOptions::cancel`, which Ctrl-C makes on the
/// command line): of two runs of one scene side by side in one process, the one asked to stop
/// (once its frame 2 is written) ends "interrupted" with a final frame and its last complete
/// frame's checkpoint (written although checkpoints go to disk every fourth frame) while the
/// other completes; resumed, the stopped run's frames are the other's bit for bit, the one it
/// was cut inside redone.
#[test]
fn a_stop_request_stops_its_own_run_and_the_resume_continues_it_cpu() {
    let scene = common::case_with(
        "dam_break_2d.toml",
        &[
            ("spacing = 0.005 ", "spacing = 0.01 "),
            ("end_time = 0.3 ", "end_time = 0.2 "),
        ],
    );
    let dir = common::tmp_dir("cancel");
    let (a, b) = (dir.join("whole"), dir.join("stopped"));
    let cancel = sanso::sim::Cancel::new();
    let (whole, stopped) = std::thread::scope(|s| {
        let whole = s.spawn(|| common::run_on("cpu-f32", &scene, &a).unwrap());
        let stopped = s.spawn(|| {
            // Checkpoints to disk every 4 frames: the stop writes the last complete one.
            let opts = sanso::sim::RunOptions {
                cancel: cancel.clone(),
                checkpoint_every: Some(4),
                ..common::quiet(&b)
            };
            let mut engine = sanso::cpu::CpuEngine::<f32>::new(&scene);
            sanso::sim::run(&scene, &mut engine, &opts).unwrap()
        });
        let t0 = Instant::now();
        while !b.join("frames/000002").exists() {
            assert!(t0.elapsed() < Duration::from_secs(60), "no frame 2");
            std::thread::sleep(Duration::from_millis(1));
        }
        // Into frame 3 (a frame takes ~0.1 s here), so that the cut falls inside it; one at a
        // frame's end must resume alike too.
        std::thread::sleep(Duration::from_millis(40));
        cancel.request();
        (whole.join().unwrap(), stopped.join().unwrap())
    });
    assert_eq!(whole.status, "completed");
    assert_eq!(stopped.status, "interrupted");
    assert_eq!(common::run_json(&b)["status"], "interrupted");
    assert!(
        stopped.time < 0.2 - 1e-9,
        "the stopped run reached its end: {} s",
        stopped.time
    );
    let inside = (stopped.time / 0.01 - (stopped.time / 0.01).round()).abs() > 1e-6;
    eprintln!(
        "stopped at t = {:.6} s ({} a frame) after {} frames (whole: {} frames)",
        stopped.time,
        if inside { "inside" } else { "at the end of" },
        stopped.frames,
        whole.frames
    );
    let ck = sanso::engine::Checkpoint::from_bytes(
        &std::fs::read(b.join(sanso::sim::CHECKPOINT)).unwrap(),
    )
    .unwrap();
    let at = sanso::engine::f64s_from_section(ck.section("frame").unwrap())[0];
    assert!(
        at >= 2.0,
        "the stop left frame {at}'s checkpoint, not the last complete frame's"
    );
    let resumed = common::run_span("cpu-f32", &scene, &b, 0.2, true).unwrap();
    assert_eq!(resumed.status, "completed");
    assert_frame_folders_identical("cancel", &a, &b);
    assert_eq!(
        frame_steps(&a),
        frame_steps(&b),
        "step counts differ after the resume"
    );
}

#[test]
fn sigint_writes_a_final_frame_and_resume_completes() {
    let dir = common::tmp_dir("sigint");
    let out = dir.join("o");
    let (mut child, case) = start_long_run(&out, &dir);
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(130),
        "exit status after SIGINT: {status:?}"
    );
    let doc: serde_json::Value = common::run_json(&out);
    assert_eq!(doc["status"], "interrupted");
    let frames = doc["frames"].as_array().unwrap();
    let last = frames.last().unwrap()["index"].as_u64().unwrap() as usize;
    frame_bytes(&out, last); // the final frame is complete
    assert!(last < 500, "the run was not interrupted");
    // Resume to a shorter end than the case's, to keep the test short.
    let until = ((last + 3) as f64 * 0.01).to_string();
    run_ok(&[
        "run",
        case.to_str().unwrap(),
        "--backend",
        "cpu",
        "--no-pictures",
        "--resume",
        out.to_str().unwrap(),
        "--until",
        &until,
    ]);
    let doc: serde_json::Value = common::run_json(&out);
    assert_eq!(doc["status"], "completed");
    let times: Vec<f64> = doc["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["time"].as_f64().unwrap())
        .collect();
    assert!(
        times.windows(2).all(|w| w[1] > w[0]),
        "frame times not increasing: {times:?}"
    );
    assert!((times.last().unwrap() - (last + 3) as f64 * 0.01).abs() < 1e-9);
}

/// With `--checkpoint-every 4` the checkpoint goes to disk every fourth frame: a run killed
/// (SIGKILL: no handler runs) once frame 6 is written holds a checkpoint of a multiple of four
/// frames and frames beyond it. Resumed, it redoes those frames, and every frame and step
/// count equals an uninterrupted run's bit for bit.
#[test]
fn a_run_killed_between_checkpoints_resumes_from_the_last_one_bit_identically() {
    let dir = common::tmp_dir("checkpoint-every");
    let out = dir.join("killed");
    let (mut child, case) = start_long_run_with(&out, &dir, &["--checkpoint-every", "4"], 6);
    child.kill().unwrap();
    child.wait().unwrap();
    let ck = sanso::engine::Checkpoint::from_bytes(
        &std::fs::read(out.join(sanso::sim::CHECKPOINT)).unwrap(),
    )
    .unwrap();
    let at = sanso::engine::f64s_from_section(ck.section("frame").unwrap())[0] as usize;
    let on_disk = std::fs::read_dir(out.join("frames"))
        .unwrap()
        .filter_map(|e| e.unwrap().file_name().to_str()?.parse::<usize>().ok())
        .max()
        .unwrap();
    eprintln!("killed with frame {on_disk} on disk and frame {at}'s checkpoint");
    assert!(at >= 4 && at.is_multiple_of(4), "checkpoint of frame {at}");
    assert!(on_disk > at, "no frame beyond the checkpoint ({on_disk})");
    let until = ((on_disk + 2) as f64 * 0.01).to_string();
    let (case_s, out_s) = (case.to_str().unwrap(), out.to_str().unwrap());
    let whole = dir.join("whole");
    // The killed run resumed, and an uninterrupted one, to the same end.
    for (flag, folder) in [("--resume", out_s), ("--out", whole.to_str().unwrap())] {
        run_ok(&[
            "run",
            case_s,
            "--backend",
            "cpu",
            "--no-pictures",
            flag,
            folder,
            "--until",
            &until,
        ]);
    }
    assert_frame_folders_identical("checkpoint-every", &whole, &out);
    assert_eq!(
        frame_steps(&whole),
        frame_steps(&out),
        "step counts differ after the resume"
    );
}

#[test]
fn a_killed_writer_leaves_no_partial_npy() {
    let dir = common::tmp_dir("sigkill");
    let out = dir.join("o");
    let (mut child, _) = start_long_run(&out, &dir);
    std::thread::sleep(Duration::from_millis(300));
    child.kill().unwrap();
    child.wait().unwrap();
    // Every frame folder with a final name is complete and every .npy in it parses to its full
    // length; unfinished work only ever carries a temporary name.
    let mut complete = 0;
    for entry in std::fs::read_dir(out.join("frames")).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if name.starts_with('.') {
            assert!(
                name.ends_with(".tmp") || name.ends_with(".old"),
                "unexpected {name}"
            );
            continue;
        }
        for f in ["x", "v", "rho", "p", "phase", "active"] {
            let bytes = std::fs::read(path.join(format!("{f}.npy")))
                .unwrap_or_else(|_| panic!("{name} lacks {f}.npy"));
            let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
            let expected: u64 = npy.shape().iter().product();
            assert_eq!(npy.len(), expected, "{name}/{f}.npy");
            let size = match f {
                "phase" | "active" => 1,
                _ => 4,
            };
            assert!(
                bytes.len() as u64 >= expected * size,
                "{name}/{f}.npy is truncated"
            );
        }
        complete += 1;
    }
    assert!(complete >= 3);
    serde_json::from_str::<serde_json::Value>(
        &std::fs::read_to_string(out.join("run.json")).unwrap(),
    )
    .expect("run.json is whole");
}

/// Each frame's step count in run.json.
fn frame_steps(o: &Path) -> Vec<u64> {
    let j = common::run_json(o);
    let f = j["frames"].as_array().unwrap();
    f.iter().map(|f| f["step"].as_u64().unwrap()).collect()
}

/// Every file of every frame folder of two runs, byte for byte (frame k of `a` against `b`).
fn assert_frame_folders_identical(tag: &str, a: &Path, b: &Path) {
    let frames = |o: &Path| {
        let mut v: Vec<PathBuf> = std::fs::read_dir(o.join("frames"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        v.sort();
        v
    };
    let (fa, fb) = (frames(a), frames(b));
    assert!(fa.len() >= 2, "{tag}: only {} frames", fa.len());
    assert_eq!(fa.len(), fb.len(), "{tag}: frame counts differ");
    for (da, db) in fa.iter().zip(&fb) {
        let mut names: Vec<_> = std::fs::read_dir(da)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        for name in names {
            let x = std::fs::read(da.join(&name)).unwrap();
            let y = std::fs::read(db.join(&name))
                .unwrap_or_else(|e| panic!("{tag}: {}: {e}", db.join(&name).display()));
            assert!(
                x == y,
                "{tag}: {}/{} differs after resume",
                da.file_name().unwrap().to_string_lossy(),
                name.to_string_lossy()
            );
        }
    }
}

/// A bundled case for a resume test: `edits` to its text (a coarser spacing), frames every
/// `interval` s, ending at `end` s.
fn resume_scene(case: &str, edits: &[(&str, &str)], interval: f64, end: f64) -> sanso::case::Scene {
    let mut scene = common::case_with(case, edits);
    scene.case.simulation.frame_interval = interval;
    scene.case.simulation.end_time = end;
    scene
}

/// Run `scene` straight to its end and again stopped at each of `stops` [s] and resumed there:
/// every frame file of the two runs is identical. Where `must_fill`, the reservoir must have
/// filled at one of the stops (its checkpoint then holds particles the host wrote), or the test
/// would not test that.
fn resumes_alike(
    engine: &str,
    case: &str,
    scene: &sanso::case::Scene,
    stops: &[f64],
    must_fill: bool,
) -> PathBuf {
    let tag = format!("{case} on {engine}");
    let dir = common::tmp_dir(&format!(
        "resume-all-{engine}-{}",
        case.trim_end_matches(".toml")
    ));
    let (a, b) = (dir.join("straight"), dir.join("resumed"));
    let end = scene.case.simulation.end_time;
    let Some(sa) = common::run_span(engine, scene, &a, end, false) else {
        return a;
    };
    for (i, &t) in stops.iter().chain([end].iter()).enumerate() {
        common::run_span(engine, scene, &b, t, i > 0);
    }
    assert!(
        (sa.time - end).abs() < 1e-9,
        "{tag}: ended at {} s",
        sa.time
    );
    assert_frame_folders_identical(&tag, &a, &b);
    let (ja, jb) = (common::run_json(&a), common::run_json(&b));
    for key in [
        "deactivated",
        "reservoir",
        "vent",
        "drains",
        "stages",
        "events",
        "probes",
    ] {
        assert_eq!(
            ja[key], jb[key],
            "{tag}: run.json {key} differs after resume"
        );
    }
    let steps = |j: &serde_json::Value| -> Vec<u64> {
        let f = j["frames"].as_array().unwrap();
        f.iter().map(|f| f["step"].as_u64().unwrap()).collect()
    };
    assert_eq!(steps(&ja), steps(&jb), "{tag}: step counts differ");
    if must_fill {
        let control = ja["reservoir"]["control"].as_array().unwrap();
        let filled_at_a_stop = control.iter().any(|c| {
            c["added"].as_u64().unwrap() > 0
                && stops
                    .iter()
                    .any(|s| (c["time"].as_f64().unwrap() - s).abs() < 1e-9)
        });
        assert!(
            filled_at_a_stop,
            "{tag}: no fill at a stop {stops:?}: {control:?}"
        );
    }
    a
}

/// Every bundled case resumes bit for bit on the CPU engine (f64, the default precision),
/// stopped after each of its first two frames (`common::SMALL_CASES`: coarse, short); the
/// reservoir cases run on to a fill and are stopped right after it, where the host has written
/// particles that the checkpoint must carry (a fill followed by a resume differed from the
/// next frame on until write_slots carried the porosity and the next frame rebuilt the grid,
/// 8c2819b).
#[test]
fn every_bundled_case_resumes_bit_identically_cpu() {
    // Reservoir cases: (case, frame interval [s], stops [s], end [s]) with a fill at a stop.
    let fills: &[(&str, f64, &[f64], f64)] = &[
        ("critical_gradient_2d.toml", 0.01, &[0.13], 0.15),
        ("levee_dry_2d.toml", 0.05, &[0.05, 0.1], 0.15),
        ("levee_sudden_rise_2d.toml", 0.05, &[0.05, 0.1], 0.15),
        ("reservoir_2d.toml", 0.02, &[0.02, 0.04], 0.06),
    ];
    common::bundled_cases();
    for &(case, edits, interval) in common::SMALL_CASES {
        let started = Instant::now();
        let fill = fills.iter().find(|f| f.0 == case);
        let (interval, stops, end) = match fill {
            Some(&(_, i, stops, end)) => (i, stops.to_vec(), end),
            None => (interval, vec![interval, 2.0 * interval], 3.0 * interval),
        };
        let scene = resume_scene(case, edits, interval, end);
        resumes_alike("cpu", case, &scene, &stops, fill.is_some());
        eprintln!(
            "{case}: {} particles, {:.1} s",
            scene.n(),
            started.elapsed().as_secs_f64()
        );
    }
}

/// The sudden-rise levee staged (skeleton held with k × 10, then released as the river rises, the level
/// table from the stage's start) resumes bit for bit, stopped inside the first stage, at the
/// boundary and inside the second: the checkpoint holds the stage, its start and its monitor.
#[test]
fn a_staged_run_resumed_across_a_stage_boundary_is_bit_identical_cpu() {
    let mut scene = common::case_with(
        "levee_sudden_rise_2d.toml",
        &[
            ("\nspacing = 0.01 ", "\nspacing = 0.02 "),
            ("\nframe_interval = 0.05 ", "\nframe_interval = 0.01 "),
            ("\n[output]", STAGED_LEVEE),
        ],
    );
    scene.case.simulation.end_time = 0.06;
    let straight = resumes_alike("cpu", "staged_levee", &scene, &[0.01, 0.02, 0.04], false);
    let j = common::run_json(&straight);
    let stages = j["stages"].as_array().unwrap();
    let got: Vec<(f64, f64)> = stages
        .iter()
        .map(|s| (s["start"].as_f64().unwrap(), s["end"].as_f64().unwrap()))
        .collect();
    assert_eq!(got.len(), 2, "{stages:?}");
    for ((a, b), (ea, eb)) in got.iter().zip([(0.0, 0.02), (0.02, 0.06)]) {
        assert!((a - ea).abs() < 1e-9 && (b - eb).abs() < 1e-9, "{stages:?}");
    }
    // The held skeleton does not move; released, it does (the control).
    let soil_x = |k: usize| -> Vec<f32> {
        let f = straight.join(format!("frames/{k:06}"));
        let (x, phase) = (
            common::npy::<f32>(&f, "x.npy"),
            common::npy::<u8>(&f, "phase.npy"),
        );
        let dim = x.len() / phase.len();
        (0..phase.len())
            .filter(|&i| phase[i] == 3)
            .flat_map(|i| x[i * dim..(i + 1) * dim].to_vec())
            .collect()
    };
    assert_eq!(soil_x(0), soil_x(2), "the held skeleton moved");
    let moved = soil_x(2)
        .iter()
        .zip(soil_x(6))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(
        moved > 1e-6,
        "the released skeleton did not move ({moved} m)"
    );
    // With a later end time, the run still ends with its last stage.
    scene.case.simulation.end_time = 0.1;
    let out = common::tmp_dir("staged-levee-ends");
    let s = common::run_on("cpu-f32", &scene, &out).unwrap();
    assert!((s.time - 0.06).abs() < 1e-9, "ended at {} s", s.time);
    assert_eq!(
        common::run_json(&out)["frames"].as_array().unwrap().len(),
        7
    );
}

/// Two stages for the sudden-rise levee: steady seepage with the skeleton held (k × 10), then the
/// skeleton released as the river rises from the second stage's start.
const STAGED_LEVEE: &str = r#"
[[stages]]
name = "steady seepage"
skeleton = "held"
conductivity_scale = 10.0
duration = 0.02

[[stages]]
name = "rise"
skeleton = "free"
conductivity_scale = 1.0
level = [[0.0, 0.1], [0.02, 0.14]]
duration = 0.04

[output]"#;

/// A coupled scene with a reservoir resumes bit for bit on the GPU, stopped right after a fill.
/// The river's rise starts at 0.01 s and runs ten times as fast as the case's, so that a fill
/// comes at the fourth frame (0.15 s of the case's own table took 62 s on lavapipe; 0.05 s, 16 s).
#[test]
fn a_coupled_run_resumed_after_a_fill_is_bit_identical_gpu() {
    let case = "critical_gradient_2d.toml";
    let mut edits = common::SMALL_CASES
        .iter()
        .find(|c| c.0 == case)
        .unwrap()
        .1
        .to_vec();
    edits.push((
        "level = [[0.0, 0.38], [0.1, 0.38], [1.2, 0.82]]",
        "level = [[0.0, 0.38], [0.01, 0.38], [0.1, 0.74]]",
    ));
    let scene = resume_scene(case, &edits, 0.01, 0.05);
    resumes_alike("gpu", case, &scene, &[0.04], true);
}
