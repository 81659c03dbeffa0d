//! The driver: time loop, frames, watchdog, progress. It does not know which engine it drives.

use crate::case::{ProbeKind, Scene, AXES};
use crate::engine::{Engine, FrameData};
use crate::model::NO_PARTICLE;
use crate::output;
use crate::physics::PHASE_SOIL;
use anyhow::{bail, Context, Result};
use serde_json::json;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use crate::cancel::Cancel;
use crate::frames::phase_code;
pub use crate::frames::{front, write_frame, write_picture, write_vtk_frame, HostFrame};

#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out_dir: PathBuf,
    /// The case file, copied into the output folder.
    pub case_path: Option<PathBuf>,
    /// End time override [s].
    pub until: Option<f64>,
    /// Stop after this many frames (after frame 0).
    pub max_frames: Option<usize>,
    pub pictures: bool,
    /// Print progress (a bar on a terminal, plain lines otherwise).
    pub progress: bool,
    /// Continue the run in `out_dir` from its checkpoint.
    pub resume: bool,
    /// Also write each frame as `vtk/NNNNNN.vtu` and the time series `frames.pvd` (ParaView).
    pub vtk: bool,
    /// The stop request (Ctrl-C on the command line): the run ends with a final frame and its
    /// checkpoint, run.json "interrupted".
    pub cancel: Cancel,
    /// Write the checkpoint every this many frames (overrides `simulation.checkpoint_every`).
    pub checkpoint_every: Option<u32>,
}

impl RunOptions {
    /// Output in `out`, nothing else: no pictures, no progress, no resume, no VTK (the tests'
    /// and the accuracy study's runs).
    pub fn quiet(out: &std::path::Path) -> Self {
        RunOptions {
            out_dir: out.to_path_buf(),
            case_path: None,
            until: None,
            max_frames: None,
            pictures: false,
            progress: false,
            resume: false,
            vtk: false,
            cancel: Cancel::new(),
            checkpoint_every: None,
        }
    }
}

#[derive(Clone, Debug)]
pub struct RunSummary {
    /// "completed" or "interrupted".
    pub status: String,
    pub frames: usize,
    pub steps: u32,
    pub time: f64,
    pub wall_s: f64,
    pub readbacks: u64,
    pub probes: Vec<Vec<(f64, f64)>>,
    pub last: HostFrame,
}

/// The run stopped because the state broke down (the watchdog, or a non-finite value) after a
/// good start: what a caller that expects some runs to fail (`sanso fos`) tells apart from an
/// error of input or I/O.
#[derive(Debug)]
pub struct Breakdown {
    pub message: String,
}

impl std::fmt::Display for Breakdown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Breakdown {}

struct Progress {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
}

impl Progress {
    fn new(enabled: bool, frames: usize) -> Self {
        if !enabled {
            return Progress {
                bar: None,
                plain: false,
            };
        }
        if std::io::stderr().is_terminal() {
            let bar = indicatif::ProgressBar::new(frames as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:30} frame {pos}/{len}  {msg}  ETA {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            Progress {
                bar: Some(bar),
                plain: false,
            }
        } else {
            Progress {
                bar: None,
                plain: true,
            }
        }
    }
    /// `stage`: the name of the stage in progress, in staged runs.
    fn frame(
        &self,
        k: usize,
        total: usize,
        t: f64,
        steps: u32,
        steps_per_s: f64,
        stage: Option<&str>,
    ) {
        let mut msg = format!("t = {t:.4} s  steps {steps}  {steps_per_s:.0} steps/s");
        if let Some(name) = stage {
            msg.push_str(&format!("  stage {name:?}"));
        }
        if let Some(b) = &self.bar {
            b.set_position(k as u64);
            b.set_message(msg);
        } else if self.plain {
            eprintln!("frame {k}/{total}  {msg}");
        }
    }
    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}

/// Run a scene to its end time (or the options' limits), writing frames into `opts.out_dir`.
pub fn run(scene: &Scene, engine: &mut dyn Engine, opts: &RunOptions) -> Result<RunSummary> {
    let sim = &scene.case.simulation;
    let end = opts.until.unwrap_or(sim.end_time);
    let interval = sim.frame_interval;
    let mut n_frames = ((end / interval) - 1e-9).ceil().max(0.0) as usize;
    if let Some(m) = opts.max_frames {
        n_frames = n_frames.min(m);
    }
    let out = &opts.out_dir;
    std::fs::create_dir_all(out.join("frames"))
        .with_context(|| format!("creating {}", out.display()))?;
    if let Some(cp) = &opts.case_path {
        std::fs::copy(cp, out.join("case.toml"))
            .with_context(|| format!("copying {}", cp.display()))?;
    }
    let pictures = opts.pictures && scene.dim == 2 && scene.case.output.picture_field != "none";
    if pictures {
        std::fs::create_dir_all(out.join("pictures"))?;
    }
    let run_json = RunJson::new(scene, out, engine.describe());
    engine.set_cancel(opts.cancel.clone());
    let mut rec = HostRecord::new(scene);
    let staged = !scene.case.stages.is_empty();
    let progress = Progress::new(opts.progress, n_frames);
    // Where the loop starts: frame 0 of a new run, or after the last frame of a resumed one.
    let (first_k, mut t, mut last_step) = if opts.resume {
        rec.resume(out, scene, engine)?
    } else {
        (0, 0.0f64, 0u32)
    };
    // The scene of the stage in progress: what the engine runs and the host controls follow.
    let mut stage_scene = crate::stages::stage_scene(scene, rec.stages.index, &rec.stages.starts);
    if staged {
        engine.set_scene(&stage_scene)?;
    }
    let mut stages_done = staged && rec.stages.ends.len() == scene.case.stages.len();
    let mut cadence = CheckpointCadence::new(opts.checkpoint_every.or(sim.checkpoint_every));
    // The last complete frame's checkpoint while it is not yet on disk.
    let mut unwritten: Option<Vec<u8>> = None;
    // An engine or I/O error inside the loop still leaves run.json saying why, and the last
    // complete frame's checkpoint.
    macro_rules! or_fail {
        ($e:expr) => {
            match $e {
                Ok(v) => v,
                Err(err) => {
                    let err = anyhow::Error::from(err);
                    let why = Some(format!("{err:#}"));
                    let _ = run_json.write("failed", &rec, engine.readbacks(), why, 0);
                    if let Some(bytes) = unwritten.take() {
                        let _ = write_checkpoint(out, &bytes);
                    }
                    return Err(err);
                }
            }
        };
    }
    let mut last: Option<HostFrame> = None;
    let mut last_wall = Instant::now();
    let mut status = "completed";
    for k in first_k..=n_frames {
        let target = (k as f64 * interval).min(end);
        // Frame 0 primes: accelerations and the first dt at t = 0, no time advance.
        let (mut d, t_period) = if k == 0 {
            (or_fail!(engine.run_frame(0.0)), t)
        } else {
            or_fail!(rec.run_frame_in_periods(&stage_scene, engine, t, target))
        };
        let cut_short = d.clock.dt > 0.0 && opts.cancel.requested();
        let time = if cut_short {
            t_period + d.clock.elapsed as f64
        } else {
            target
        };
        let mut frame = HostFrame::from_engine(scene, &d, time);
        if let Some(msg) = breakdown(scene, &d, &frame, t_period, time) {
            if let Some(bytes) = unwritten.take() {
                write_checkpoint(out, &bytes)?;
            }
            let why = Some(msg.clone());
            run_json.write("failed", &rec, engine.readbacks(), why, frame.deactivated())?;
            progress.finish();
            if k == 0 {
                bail!("the initial state is invalid: {msg}");
            }
            return Err(Breakdown {
                message: format!(
                    "{msg}; the last good frame ({}) is kept in {}",
                    k - 1,
                    out.display()
                ),
            }
            .into());
        }
        t = time;
        // The host's controls between frames (the reservoir's fill up to h(t), the vent); the
        // frame and the checkpoint hold their result.
        if !cut_short && or_fail!(rec.apply_host_controls(&stage_scene, engine, &mut d, t)) {
            frame = HostFrame::from_engine(scene, &d, time);
        }
        // The stage in progress: monitored, ended, and the next one's scene handed over.
        if staged && !cut_short && !stages_done {
            if let Some(next) = or_fail!(rec.advance_stage(scene, &d, t, interval)) {
                stage_scene = next;
                or_fail!(engine.set_scene(&stage_scene));
                // A stage that starts from the steady seepage of its river level.
                let stage = &scene.case.stages[rec.stages.index];
                if stage.pore_water == Some(crate::case::PoreWaterStart::SteadySeepage) {
                    let r = stage_scene.case.reservoir.as_ref().expect("validated");
                    let level = crate::reservoir::level_at(r, t);
                    let reset = or_fail!(crate::seepage::reset_pore_water(
                        &stage_scene,
                        &mut rec.reservoir,
                        &mut d,
                        level
                    ));
                    or_fail!(engine.write_slots(&d, &reset.slots));
                    frame = HostFrame::from_engine(scene, &d, time);
                    rec.events.log.push(json!({
                        "kind": "pore_water_reset",
                        "time": t,
                        "stage": stage.name,
                        "level": level,
                        "set": reset.set,
                        "placed": reset.added,
                    }));
                    eprintln!(
                        "stage {:?}: the pore water takes the steady seepage of the river at {level:.4} m ({} particles set, {} placed from the pool)",
                        stage.name, reset.set, reset.added
                    );
                }
            }
            stages_done = rec.stages.ends.len() == scene.case.stages.len();
        }
        or_fail!(write_frame(out, k, scene, &frame)
            .with_context(|| format!("writing frame {k} in {}", out.display())));
        // A frame cut short keeps the last complete frame's checkpoint: `--resume` redoes the
        // whole frame from it, bit-identical to a run never stopped (a partial frame's clock,
        // continued in a new frame, would land its steps differently in the last bits). Every
        // complete frame's checkpoint is made; it goes to disk when `CheckpointCadence` says,
        // and the last one made when the run ends, stops or breaks down.
        if !cut_short {
            let tag = [k as f64, t, frame.step as f64, 1.0];
            let bytes = or_fail!(checkpoint_bytes(
                scene,
                engine,
                &d,
                &rec.reservoir,
                &rec.vent,
                &rec.drains,
                &rec.stages,
                tag
            ));
            if cadence.due(k) {
                let written = Instant::now();
                or_fail!(write_checkpoint(out, &bytes));
                cadence.wrote(written.elapsed().as_secs_f64());
                unwritten = None;
            } else {
                unwritten = Some(bytes);
            }
        }
        record_probes(scene, &frame, t, &mut rec.probes);
        if opts.vtk {
            or_fail!(write_vtk_series(out, k, t, &frame, &rec.frames));
        }
        if pictures {
            let field = &scene.case.output.picture_field;
            let path = out.join("pictures").join(format!("{k:06}_{field}.png"));
            let arrows = scene.case.output.picture_arrows;
            or_fail!(write_picture(&path, scene, &frame, field, arrows));
        }
        let wall = last_wall.elapsed().as_secs_f64().max(1e-9);
        let sps = frame.step.saturating_sub(last_step) as f64 / wall;
        last_step = frame.step;
        last_wall = Instant::now();
        let wall_total = run_json.started.elapsed().as_secs_f64();
        let fj = rec.frame_record(scene, &frame, k, t, wall_total, !cut_short);
        rec.frames.push(fj);
        let stage_name = staged.then(|| scene.case.stages[rec.stages.index].name.as_str());
        progress.frame(k, n_frames, t, frame.step, sps, stage_name);
        let deact = frame.deactivated();
        last = Some(frame);
        if cut_short || opts.cancel.requested() {
            // run.json is written once more below, marked "interrupted".
            status = "interrupted";
            break;
        }
        if stages_done {
            break;
        }
        run_json.write("running", &rec, engine.readbacks(), None, deact)?;
    }
    progress.finish();
    if let Some(bytes) = unwritten.take() {
        write_checkpoint(out, &bytes)?;
    }
    let last = last.ok_or_else(|| anyhow::anyhow!("nothing to run: the output folder already reaches t = {t} s (use --until to go further)"))?;
    run_json.write(status, &rec, engine.readbacks(), None, last.deactivated())?;
    Ok(RunSummary {
        status: status.into(),
        frames: rec.frames.len(),
        steps: last.step,
        time: t,
        wall_s: run_json.started.elapsed().as_secs_f64(),
        readbacks: engine.readbacks(),
        probes: rec.probes,
        last,
    })
}

/// Why the state after a frame cannot go on, if it cannot: the watchdog's finding (the step,
/// time and particle, described), or the first non-finite value.
fn breakdown(scene: &Scene, d: &FrameData, frame: &HostFrame, t: f64, time: f64) -> Option<String> {
    if d.clock.bad_id != NO_PARTICLE {
        let id = d.clock.bad_id as usize;
        let what = describe_bad(scene, frame, id);
        let when = t + d.clock.bad_elapsed as f64;
        return Some(format!(
            "watchdog at step {} (t = {when:.6} s): particle {id}: {what}",
            d.clock.bad_step
        ));
    }
    frame.first_non_finite().map(|(i, f)| {
        format!(
            "non-finite {f} at particle {i} by step {} (t ≤ {time:.6} s)",
            d.clock.step
        )
    })
}

/// What the host keeps across a run's frames besides the engine's state: the host controls'
/// states, the derived events, the stages, the probes' series and run.json's frame list.
struct HostRecord {
    reservoir: crate::reservoir::ReservoirState,
    vent: crate::vent::VentState,
    events: crate::derived::Events,
    drains: crate::reservoir::DrainState,
    stages: crate::stages::StageState,
    probes: Vec<Vec<(f64, f64)>>,
    frames: Vec<serde_json::Value>,
    /// The scene has soil (its frames record the soil's motion and events).
    soil_scene: bool,
}

impl HostRecord {
    fn new(scene: &Scene) -> Self {
        HostRecord {
            reservoir: crate::reservoir::ReservoirState::new(scene),
            vent: crate::vent::VentState::default(),
            events: crate::derived::Events::new(scene),
            drains: crate::reservoir::DrainState::new(scene),
            stages: crate::stages::StageState::new(),
            probes: vec![vec![]; scene.case.probes.len()],
            frames: vec![],
            soil_scene: scene.counts()[PHASE_SOIL as usize] > 0,
        }
    }

    /// Take up the run in `out` from its checkpoint: the engine's state, and the host's from the
    /// checkpoint's sections and run.json. Returns the first frame to run, the time and step.
    fn resume(
        &mut self,
        out: &Path,
        scene: &Scene,
        engine: &mut dyn Engine,
    ) -> Result<(usize, f64, u32)> {
        let (k, t0, step) = resume_from(out, engine, &mut self.frames, &mut self.probes)?;
        resume_host_side(
            out,
            scene,
            t0,
            &mut self.events,
            &mut self.reservoir,
            &mut self.vent,
        )?;
        let ck = crate::engine::Checkpoint::from_bytes(&std::fs::read(out.join(CHECKPOINT))?)?;
        if !self.drains.removed.is_empty() {
            self.drains = crate::reservoir::DrainState::from_bytes(ck.section("drains")?)?;
        }
        if !scene.case.stages.is_empty() {
            self.stages = crate::stages::StageState::from_bytes(ck.section("stages")?)?;
        }
        eprintln!("resuming after frame {k} (t = {t0:.6} s, step {step})");
        Ok((k + 1, t0, step))
    }

    /// The frame from `t` to `target` [s] in the scene's control periods
    /// (`simulation.control_interval`), the host's controls applied at the end of each but the
    /// last (the frame loop applies them with the frame). Returns the state and the time its
    /// last period began; a period that ends early (a stop request, the watchdog) ends the
    /// frame there.
    fn run_frame_in_periods(
        &mut self,
        scene: &Scene,
        engine: &mut dyn Engine,
        t: f64,
        target: f64,
    ) -> Result<(FrameData, f64)> {
        let periods = if host_controls(scene) {
            scene.control_periods()
        } else {
            1
        };
        let mut start = t;
        for j in 1..periods {
            let end = t + (target - t) * j as f64 / periods as f64;
            let mut d = engine.run_frame(end - start)?;
            if d.clock.dt > 0.0 || d.clock.bad_id != NO_PARTICLE {
                return Ok((d, start));
            }
            self.apply_host_controls(scene, engine, &mut d, end)?;
            start = end;
        }
        Ok((engine.run_frame(target - start)?, start))
    }

    fn apply_host_controls(
        &mut self,
        scene: &Scene,
        engine: &mut dyn Engine,
        d: &mut FrameData,
        t: f64,
    ) -> Result<bool> {
        apply_host_controls(
            scene,
            engine,
            &mut self.reservoir,
            &mut self.vent,
            &mut self.drains,
            d,
            t,
        )
    }

    /// Monitor the stage in progress at time `t` and end it if its criterion is met; returns the
    /// next stage's scene when one begins.
    fn advance_stage(
        &mut self,
        scene: &Scene,
        d: &FrameData,
        t: f64,
        interval: f64,
    ) -> Result<Option<Scene>> {
        let stages = &mut self.stages;
        stages.monitor.push((
            t,
            crate::stages::water_left(scene, d, self.reservoir.next),
            crate::stages::pore_water_stored(scene, d),
        ));
        let stage = &scene.case.stages[stages.index];
        let Some(why) = crate::stages::stage_ended(stage, stages, t, interval)? else {
            return Ok(None);
        };
        stages.ends.push((t, why.to_string()));
        let figures = stage
            .steady
            .as_ref()
            .and_then(|s| stages.last_window(s.window))
            .map(|(q, m)| format!(": discharge {q:.4e} kg/s, pore water stored {m:.4e} kg"))
            .unwrap_or_default();
        eprintln!(
            "stage {:?} ended at t = {t:.4} s ({why}){figures}",
            stage.name
        );
        if stages.index + 1 == scene.case.stages.len() {
            return Ok(None);
        }
        stages.index += 1;
        stages.starts.push(t);
        stages.monitor.clear();
        Ok(Some(crate::stages::stage_scene(
            scene,
            stages.index,
            &stages.starts,
        )))
    }

    /// run.json's entry for frame `k` at `t` (and, in soil scenes, the events it shows).
    fn frame_record(
        &mut self,
        scene: &Scene,
        frame: &HostFrame,
        k: usize,
        t: f64,
        wall_s: f64,
        complete: bool,
    ) -> serde_json::Value {
        let mut fj = json!({"index": k, "time": t, "step": frame.step, "wall_time_s": wall_s, "complete": complete});
        if !scene.case.stages.is_empty() {
            fj["stage"] = json!(self.stages.index);
        }
        if self.soil_scene {
            self.events.observe(scene, frame);
            fj["crest"] = json!(self.events.crest(frame, scene.dim as usize));
            let (speed, displacement) = crate::derived::soil_motion(scene, frame);
            fj["soil_speed_max"] = json!(speed);
            fj["soil_displacement_max"] = json!(displacement);
        }
        fj
    }
}

/// The writer of a run's run.json: what does not change over the run, and the clock.
struct RunJson<'a> {
    scene: &'a Scene,
    out: &'a Path,
    engine_desc: String,
    effects: Vec<&'static str>,
    passes: Vec<&'static str>,
    /// Particles per phase (wall, water, air, soil).
    counts: [usize; 4],
    started: Instant,
}

impl<'a> RunJson<'a> {
    fn new(scene: &'a Scene, out: &'a Path, engine_desc: String) -> Self {
        RunJson {
            scene,
            out,
            engine_desc,
            effects: crate::effects::effects(scene)
                .iter()
                .map(|e| e.name())
                .collect(),
            passes: crate::effects::step_passes(scene)
                .iter()
                .map(|p| p.name())
                .collect(),
            counts: scene.counts(),
            started: Instant::now(),
        }
    }

    /// Write run.json with `status` (and `failure`), `deactivated` the inactive particles of the
    /// last frame.
    fn write(
        &self,
        status: &str,
        rec: &HostRecord,
        readbacks: u64,
        failure: Option<String>,
        deactivated: usize,
    ) -> Result<()> {
        let scene = self.scene;
        let (res, vent, drains) = (&rec.reservoir, &rec.vent, &rec.drains);
        let counts = self.counts;
        let reservoir_json = scene.case.reservoir.as_ref().map(|r| {
            json!({
                "material": r.material,
                "pool": r.pool,
                "used": res.next - scene.pool_start,
                "exhausted_at": res.exhausted_at,
                "air_displaced": res.air_displaced,
                "remove_above": r.remove_above,
                "control": res.series.iter().map(|(t, h, s, n)| json!({"time": t, "level": h, "lowest_surface": s, "added": n})).collect::<Vec<_>>(),
                "units": {"time": "s", "level": "m", "lowest_surface": "m (before the fill)"},
            })
        });
        // Pool particles never used are inactive but have not left the domain; air the river
        // displaced is counted apart.
        let deactivated = deactivated
            .saturating_sub(res.unused(scene) + res.air_displaced + vent.vented + drains.count());
        let drains_json: Vec<serde_json::Value> = crate::reservoir::removing_boundaries(scene)
            .iter()
            .zip(&drains.removed)
            .map(|((_, _, name), (n, m, first))| json!({"name": name, "removed": n, "removed_mass": m, "first_at": first, "units": {"removed_mass": if scene.dim == 2 { "kg/m" } else { "kg" }, "first_at": "s"}}))
            .collect();
        let stages_json = (!scene.case.stages.is_empty())
            .then(|| rec.stages.to_json(&scene.case.stages, scene.dim));
        let vent_json = crate::vent::scene_vents(scene).then(|| {
            json!({"air_vented": vent.vented, "first_at": vent.first_at, "out_of_soil_porosity": crate::vent::vent_porosity(scene), "units": {"first_at": "s"}})
        });
        let probe_json: Vec<serde_json::Value> = scene
            .case
            .probes
            .iter()
            .zip(&rec.probes)
            .map(|(p, v)| json!({"kind": format!("{:?}", p.kind).to_lowercase(), "phase": format!("{:?}", p.phase).to_lowercase(), "axis": p.axis, "direction": p.direction, "unit": "m", "series": v.iter().map(|(t, x)| json!([t, x])).collect::<Vec<_>>()}))
            .collect();
        let doc = json!({
            "sanso_version": env!("CARGO_PKG_VERSION"),
            "case": scene.name,
            "status": status,
            "failure": failure,
            "backend": if self.engine_desc.starts_with("cpu") { "cpu" } else { "gpu" },
            "engine": self.engine_desc,
            "dim": scene.dim,
            "counts": {"wall": counts[0], "water": counts[1], "air": counts[2], "soil": counts[3], "total": scene.n()},
            "deactivated": deactivated,
            "reservoir": reservoir_json,
            "vent": vent_json,
            "drains": drains_json,
            "stages": stages_json,
            "events": rec.events.log,
            "effects": self.effects,
            "passes": self.passes,
            "spacing": scene.spacing, "h": scene.h,
            "units": {"x": "m", "v": "m/s", "rho": "kg/m^3", "p": "Pa", "time": "s", "phase": "0 wall, 1 water, 2 air, 3 soil", "active": "1 active, 0 left the domain"},
            "frames": rec.frames,
            "host_readbacks": readbacks,
            "wall_time_s": self.started.elapsed().as_secs_f64(),
            "probes": probe_json,
        });
        output::write_atomic(
            &self.out.join("run.json"),
            serde_json::to_string_pretty(&doc)?.as_bytes(),
        )?;
        Ok(())
    }
}

/// What a resumed run's host keeps from before its checkpoint at `t0`: run.json's events up to
/// it, and the reservoir's and the vent's state from their checkpoint sections.
fn resume_host_side(
    out: &Path,
    scene: &Scene,
    t0: f64,
    events: &mut crate::derived::Events,
    reservoir: &mut crate::reservoir::ReservoirState,
    vent: &mut crate::vent::VentState,
) -> Result<()> {
    let vents = crate::vent::scene_vents(scene);
    if let Ok(text) = std::fs::read_to_string(out.join("run.json")) {
        let doc: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
        events.log = doc["events"]
            .as_array()
            .cloned()
            .unwrap_or_default()
            .into_iter()
            .filter(|e| e["time"].as_f64().is_some_and(|te| te <= t0))
            .collect();
    }
    // The host-side controls' own sections of the checkpoint.
    if scene.case.reservoir.is_some() || vents {
        let ck = crate::engine::Checkpoint::from_bytes(&std::fs::read(out.join(CHECKPOINT))?)?;
        if scene.case.reservoir.is_some() {
            *reservoir = crate::reservoir::ReservoirState::from_bytes(ck.section("reservoir")?)?;
        }
        if vents {
            *vent = crate::vent::VentState::from_bytes(ck.section("vent")?)?;
        }
    }
    Ok(())
}

/// Whether the scene has controls the host applies between control periods (a reservoir, a
/// drain, a vent).
fn host_controls(scene: &Scene) -> bool {
    scene.case.reservoir.is_some()
        || !scene.case.drains.is_empty()
        || crate::vent::scene_vents(scene)
}

/// The host's controls at the end of a control period, on the state `d` reached at time `t`:
/// the drains take out the water above their levels, the reservoir fills its zone up to h(t),
/// pore air that has left the soil joins the atmosphere. What they change is written into the
/// engine; returns whether anything changed.
fn apply_host_controls(
    scene: &Scene,
    engine: &mut dyn Engine,
    reservoir: &mut crate::reservoir::ReservoirState,
    vent: &mut crate::vent::VentState,
    drains: &mut crate::reservoir::DrainState,
    d: &mut FrameData,
    t: f64,
) -> Result<bool> {
    let mut changed = false;
    if !drains.removed.is_empty() {
        let slots = crate::reservoir::remove_above_levels(scene, drains, d, t);
        if !slots.is_empty() {
            engine.write_slots(d, &slots)?;
            changed = true;
        }
    }
    if scene.case.reservoir.is_some() {
        let slots = crate::reservoir::fill(scene, reservoir, d, t);
        if !slots.is_empty() {
            engine.write_slots(d, &slots)?;
            changed = true;
        }
    }
    if crate::vent::scene_vents(scene) {
        let slots = crate::vent::vent_pore_air(scene, vent, d, t);
        if !slots.is_empty() {
            engine.write_slots(d, &slots)?;
            changed = true;
        }
    }
    Ok(changed)
}

/// The exact state after a frame, so that `--resume` continues bit-identically, as checkpoint
/// bytes: the engine's, the host controls' and the frame's tag (index, time, step, complete).
// Each host control's state is its own checkpoint section.
#[allow(clippy::too_many_arguments)]
fn checkpoint_bytes(
    scene: &Scene,
    engine: &mut dyn Engine,
    d: &FrameData,
    reservoir: &crate::reservoir::ReservoirState,
    vent: &crate::vent::VentState,
    drains: &crate::reservoir::DrainState,
    stages: &crate::stages::StageState,
    tag: [f64; 4],
) -> Result<Vec<u8>> {
    let mut ck = engine.save_state(d)?;
    if !drains.removed.is_empty() {
        ck.sections.push(("drains".into(), drains.to_bytes()));
    }
    if !scene.case.stages.is_empty() {
        ck.sections.push(("stages".into(), stages.to_bytes()));
    }
    if scene.case.reservoir.is_some() {
        ck.sections.push(("reservoir".into(), reservoir.to_bytes()));
    }
    if crate::vent::scene_vents(scene) {
        ck.sections.push(("vent".into(), vent.to_bytes()));
    }
    ck.sections
        .push(("frame".into(), crate::engine::f64s_to_section(&tag)));
    Ok(ck.to_bytes())
}

/// When a complete frame's checkpoint goes to disk: every `every` frames where the case or the
/// command line says, else by the measured cost of a write, so that writing takes at most
/// 1/[`CHECKPOINT_COST_SHARE`] of the run's wall time. On disk a checkpoint is the whole state
/// (≈ 116 B a particle) and synced: 13 MB for the 3-D levee's 111 600 particles, ≈ 0.1 s on the
/// 2-core machine (docs/BENCHMARKS.md), nothing against its CPU frames of ≈ 1 000 steps, but a
/// tenth of a frame at 10⁸ particle-steps/s, and 1.2 GB at 10⁷ particles. The frame 0
/// checkpoint is always written.
struct CheckpointCadence {
    every: Option<usize>,
    last_write: Instant,
    write_secs: f64,
}

/// The share of wall time the automatic cadence gives to writing checkpoints, inverted [-].
const CHECKPOINT_COST_SHARE: f64 = 20.0;

impl CheckpointCadence {
    fn new(every: Option<u32>) -> Self {
        CheckpointCadence {
            every: every.map(|e| e.max(1) as usize),
            last_write: Instant::now(),
            write_secs: 0.0,
        }
    }

    fn due(&self, k: usize) -> bool {
        match self.every {
            Some(e) => k.is_multiple_of(e),
            None => {
                k == 0
                    || self.last_write.elapsed().as_secs_f64()
                        >= CHECKPOINT_COST_SHARE * self.write_secs
            }
        }
    }

    fn wrote(&mut self, secs: f64) {
        self.write_secs = secs;
        self.last_write = Instant::now();
    }
}

/// Write a checkpoint's bytes as `out`'s checkpoint (atomically: a kill leaves the old one).
fn write_checkpoint(out: &Path, bytes: &[u8]) -> Result<()> {
    output::write_atomic(&out.join(CHECKPOINT), bytes)
        .with_context(|| format!("writing {}/{CHECKPOINT}", out.display()))
}

/// Each probe's value at time `t`, appended to its series.
fn record_probes(scene: &Scene, frame: &HostFrame, t: f64, probes: &mut [Vec<(f64, f64)>]) {
    for (p, series) in scene.case.probes.iter().zip(probes) {
        match p.kind {
            ProbeKind::Front => {
                let axis = AXES.iter().position(|a| *a == p.axis).unwrap();
                let phase = phase_code(p.phase);
                if let Some(v) = front(frame, phase, axis, p.direction == "max") {
                    series.push((t, v));
                }
            }
        }
    }
}

/// Frame `k` as VTK, and the time series `frames.pvd` of every frame so far (`frames_json`'s
/// and this one at `t`).
fn write_vtk_series(
    out: &Path,
    k: usize,
    t: f64,
    frame: &HostFrame,
    frames_json: &[serde_json::Value],
) -> Result<()> {
    write_vtk_frame(out, k, frame)?;
    let mut series: Vec<(f64, String)> = frames_json
        .iter()
        .map(|f| {
            let index = f["index"].as_u64().unwrap_or(0);
            (
                f["time"].as_f64().unwrap_or(0.0),
                format!("vtk/{index:06}.vtu"),
            )
        })
        .collect();
    series.push((t, format!("vtk/{k:06}.vtu")));
    output::write_atomic(&out.join("frames.pvd"), &output::vtk::pvd_bytes(&series))?;
    Ok(())
}

/// The checkpoint file of an output folder: the exact engine state after its last frame.
pub const CHECKPOINT: &str = "checkpoint.bin";

/// Restore an engine from `out`'s checkpoint and take run.json's frames and probe series up to the
/// checkpoint's frame (a kill between the two writes leaves run.json a frame behind or ahead; the
/// checkpoint decides). Returns the index, time and step of the last frame to keep; a frame cut
/// short by an interrupt is run again.
fn resume_from(
    out: &Path,
    engine: &mut dyn Engine,
    frames_json: &mut Vec<serde_json::Value>,
    probes: &mut [Vec<(f64, f64)>],
) -> Result<(usize, f64, u32)> {
    let doc: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("run.json"))
            .with_context(|| format!("reading {}/run.json to resume", out.display()))?,
    )
    .context("run.json is not valid JSON")?;
    let bytes = std::fs::read(out.join(CHECKPOINT))
        .with_context(|| format!("reading {}/{CHECKPOINT} to resume", out.display()))?;
    let ck = crate::engine::Checkpoint::from_bytes(&bytes)?;
    engine.restore_state(&ck)?;
    let tag = crate::engine::f64s_from_section(ck.section("frame")?);
    anyhow::ensure!(tag.len() == 4, "malformed checkpoint frame tag");
    let (k, t, step) = (tag[0] as usize, tag[1], tag[2] as u32);
    // Only complete frames are checkpointed (see `run`): the tag's last entry is 1.
    anyhow::ensure!(tag[3] != 0.0, "the checkpoint is of a frame cut short");
    *frames_json = doc["frames"]
        .as_array()
        .cloned()
        .unwrap_or_default()
        .into_iter()
        .filter(|f| f["index"].as_u64().is_some_and(|i| i as usize <= k))
        .collect();
    for (p, saved) in probes
        .iter_mut()
        .zip(doc["probes"].as_array().into_iter().flatten())
    {
        *p = saved["series"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|v| Some((v[0].as_f64()?, v[1].as_f64()?)))
            .filter(|(time, _)| *time <= t)
            .collect();
    }
    Ok((k, t, step))
}

fn describe_bad(scene: &Scene, f: &HostFrame, id: usize) -> String {
    if id >= f.x.len() {
        return "unknown particle".into();
    }
    let c = crate::model::Constants::from_scene(scene);
    let rho0 = scene.materials[scene.material[id] as usize].rho0 as f32;
    let x = f.x[id];
    let at = format!("at x = [{:.4}, {:.4}, {:.4}] m", x[0], x[1], x[2]);
    // Water in soil carries its partial density: the band is on the true one, ρ̄/φ.
    let phi = if crate::physics::is_fluid(f.phase[id] as u32) && f.porosity[id] > 0.0 {
        f.porosity[id]
    } else {
        1.0
    };
    let (speed, ratio) = (f.speed(id), f.rho[id] / phi / rho0);
    let dim = scene.dim as usize;
    let d = &scene.case.domain;
    let half = 0.5 * scene.spacing;
    let penetrated = d
        .walls
        .iter()
        .filter_map(|w| crate::case::parse_face(w, dim).map(|(a, mx)| (w, a, mx)))
        .find(|&(_, a, mx)| {
            if mx {
                x[a] > d.max[a] + half
            } else {
                x[a] < d.min[a] - half
            }
        });
    let field = if let Some((w, _, _)) = penetrated {
        format!("penetrated the wall {w} (past its first layer of particles), speed {speed:.3} m/s")
    } else if !f.v[id].iter().all(|c| c.is_finite())
        || !f.rho[id].is_finite()
        || !x.iter().all(|c| c.is_finite())
    {
        "non-finite position, velocity or density".to_string()
    } else if speed as f64 > c.speed_limit {
        format!(
            "speed {speed:.3} m/s above the limit {:.3} m/s (2× the largest sound speed)",
            c.speed_limit
        )
    } else {
        format!(
            "density ratio ρ/ρ0 = {ratio:.4} outside [{}, {}]",
            c.density_ratio_lo, c.density_ratio_hi
        )
    };
    format!("{field}, {at}")
}
