//! The `sanso` command line.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use sanso::case::{build_scene, load_case, Scene};
use sanso::cpu::CpuEngine;
use sanso::engine::Engine;
use sanso::gpu::{GpuContext, GpuEngine};
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "sanso",
    version,
    about = "SPH for soil, water and air on WebGPU and the CPU"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum Backend {
    /// A hardware GPU when there is one, else the CPU engine (a software GPU adapter such as
    /// lavapipe is slower than the CPU engine).
    Auto,
    Gpu,
    Cpu,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum Precision {
    F32,
    F64,
}

/// Which engine a run takes (`sanso run`, `sanso fos`).
#[derive(clap::Args)]
struct EngineChoice {
    #[arg(long, value_enum, default_value = "auto")]
    backend: Backend,
    /// CPU engine precision.
    #[arg(long, value_enum, default_value = "f64")]
    precision: Precision,
    /// GPU adapter: a case-insensitive part of its name (see `sanso adapters`).
    #[arg(long)]
    adapter: Option<String>,
}

/// `sanso run`'s arguments.
#[derive(clap::Args)]
struct RunArgs {
    case: PathBuf,
    #[command(flatten)]
    engine: EngineChoice,
    /// Output folder. Default: out/<case name>.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Stop at this simulated time [s] instead of the case's end_time.
    #[arg(long)]
    until: Option<f64>,
    /// Stop after this many frames.
    #[arg(long)]
    frames: Option<usize>,
    /// Do not draw PNG pictures.
    #[arg(long)]
    no_pictures: bool,
    /// Continue the run in this output folder from its last frame (bit-identical to an
    /// uninterrupted run on the same engine and adapter); combine with --until to go further.
    #[arg(long, value_name = "OUTDIR", conflicts_with = "out")]
    resume: Option<PathBuf>,
    /// Also write ParaView files: vtk/NNNNNN.vtu per frame and frames.pvd.
    #[arg(long)]
    vtk: bool,
    /// Write the checkpoint every K frames (overrides the case's `simulation.checkpoint_every`;
    /// it is also written at the run's end, on Ctrl-C and on a breakdown).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..))]
    checkpoint_every: Option<u32>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case and write frames (.npy), run.json and pictures.
    Run(RunArgs),
    /// Factor of safety by strength reduction: run the case with c, tan φ and tan ψ divided by
    /// F, F raised (or lowered) until the slope fails, then the bracket halved. Writes fos.json
    /// and one run folder per trial (F_1.2500/ …) into --out.
    Fos {
        case: PathBuf,
        #[command(flatten)]
        engine: EngineChoice,
        /// Output folder. Default: out/<case name>_fos.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The slope fails when the control zone's mean displacement over the second half of
        /// the trial exceeds this [m]. Default: half the case's spacing.
        #[arg(long)]
        displacement: Option<f64>,
        /// The control zone: the soil particles that start in this box, min then max
        /// coordinates, vertical last (2-D: x0,y0,x1,y1) [m]. Default: every soil particle.
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        zone: Option<Vec<f64>>,
        /// First factor tried.
        #[arg(long, default_value_t = 1.0)]
        start: f64,
        /// Relative step of the search for a bracket (F × (1 + step)).
        #[arg(long, default_value_t = 0.25)]
        step: f64,
        /// Stop when the bracket's relative width is at most this.
        #[arg(long, default_value_t = 0.02)]
        tolerance: f64,
        /// End time of each trial [s] instead of the case's end_time.
        #[arg(long)]
        until: Option<f64>,
        /// Draw each trial's PNG pictures.
        #[arg(long)]
        pictures: bool,
    },
    /// Compare the GPU and CPU engines stage by stage and after N steps.
    Check {
        case: PathBuf,
        #[arg(long, default_value_t = 200)]
        steps: usize,
        #[arg(long)]
        adapter: Option<String>,
    },
    /// Steady seepage through the case's 2-D section, solved on a grid of cells (Darcy, a
    /// phreatic surface, seepage faces; the reservoir and the drains hold the heads): prints
    /// the discharges and writes seepage.json and seepage_p.png into --out.
    Seepage {
        case: PathBuf,
        /// The cells' size [m]. Default: a quarter of the case's spacing.
        #[arg(long)]
        cell: Option<f64>,
        /// The reservoir's level [m]. Default: its level at t = 0.
        #[arg(long)]
        level: Option<f64>,
        /// 3-D cases: the y [m] of the x–z section to solve (each section is solved alone).
        #[arg(long)]
        y: Option<f64>,
        /// Also Bishop's factor of safety of the slope whose circles enter and leave the ground
        /// within x0,x1 [m] (moist soil above the phreatic surface, saturated below, the pore
        /// pressure of the steady heads).
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        slope: Option<Vec<f64>>,
        /// The direction the slope's mass slides along x: +1 (a slope facing +x) or -1.
        #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
        toward: f64,
        /// Also the transient seepage from the steady seepage of the level table's first level,
        /// over this long [s] of seepage time, under the level table (`--levels`, default the
        /// reservoir's): discharges, stored water, the seepage face and (with --slope) the
        /// factor of safety over time, in seepage_transient.json.
        #[arg(long)]
        transient: Option<f64>,
        /// The transient's level table t0,h0,t1,h1,… [s, m].
        #[arg(long, value_delimiter = ',')]
        levels: Option<Vec<f64>>,
        /// The transient's time step [s]. Default: a 200th of --transient.
        #[arg(long)]
        dt: Option<f64>,
        /// The transient's record interval [s]. Default: a 20th of --transient.
        #[arg(long)]
        every: Option<f64>,
        /// Output folder. Default: out/<case name>_seepage.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Particle counts, effects, passes, estimated dt and memory of a case.
    Info { case: PathBuf },
    /// The GPU adapters wgpu sees.
    Adapters,
    /// Throughput of both engines on a 3-D dam break of growing size.
    Bench {
        /// Particle counts (approximate) to run.
        #[arg(long, value_delimiter = ',', default_value = "10000,30000,100000")]
        sizes: Vec<usize>,
        /// Steps per size and engine.
        #[arg(long, default_value_t = 20)]
        steps: usize,
        #[arg(long)]
        adapter: Option<String>,
        /// The engines to time, in this order: gpu, cpu-f32, cpu-f64 (a CPU comparison need not
        /// wait for a software GPU).
        #[arg(long, value_delimiter = ',', default_value = "gpu,cpu-f32,cpu-f64")]
        engines: Vec<String>,
        /// Skip the CPU engines (the same as --engines gpu).
        #[arg(long)]
        gpu_only: bool,
        /// 2 (dam_break_2d) or 3 (dam_break_3d).
        #[arg(long, default_value_t = 3)]
        dim: u32,
        /// Override the case's h/spacing (DualSPHysics uses √3 in 3-D, √2 in 2-D).
        #[arg(long)]
        h_over_spacing: Option<f64>,
        /// Override the kernel: cubic_spline or wendland_c2.
        #[arg(long)]
        kernel: Option<String>,
        /// Replace the water by a dry plastic soil (the collapse of a soil column): times the
        /// soil passes instead of the fluid ones.
        #[arg(long)]
        soil: bool,
        /// Fill the water with saturated sand as well: times the coupling passes.
        #[arg(long)]
        coupled: bool,
        /// Time this case instead of the dam break (e.g. cases/levee_3d.toml), its spacing
        /// scaled to each size; --dim is then the case's.
        #[arg(long)]
        case: Option<PathBuf>,
        /// Print each size's roofline first: per pass the bytes it moves at least, the
        /// neighbours it walks and its f32 arithmetic, and the step's ceilings on a GPU of
        /// --bandwidth and --flops; each engine's throughput is then also given as a fraction
        /// of the ceiling.
        #[arg(long)]
        roofline: bool,
        /// Memory bandwidth of the roofline's GPU [bytes/s] (an H100 SXM's by default).
        #[arg(long, default_value_t = sanso::roofline::H100.bandwidth)]
        bandwidth: f64,
        /// f32 throughput of the roofline's GPU [operations/s] (an H100 SXM's by default).
        #[arg(long, default_value_t = sanso::roofline::H100.flops)]
        flops: f64,
    },
    /// Numerical studies against the verification references (see docs/ACCURACY.md).
    Study {
        #[command(subcommand)]
        study: Study,
    },
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum StudyBackend {
    Cpu,
    Gpu,
    Both,
}

#[derive(Subcommand)]
enum Study {
    /// The wetting front of a finished 2-D run (a dry levee, seed fig. 10) at several times:
    /// per lattice row the landward edge of the water in the soil; writes wetting_fronts.png
    /// and wetting_fronts.csv into the run's folder and prints the front's shape.
    Wetting {
        /// The run's output folder (with case.toml, run.json and frames/).
        run: PathBuf,
        /// Times [s]; the nearest frame of each is used.
        #[arg(long, value_delimiter = ',', default_values_t = [0.5, 1.0, 2.0, 3.0])]
        times: Vec<f64>,
    },
    /// What accuracy costs: Terzaghi consolidation and the dam-break front across spacing,
    /// sound speed, CFL, kernel, δ-SPH δ, precision and engine; error against wall time.
    Accuracy {
        /// Output folder for accuracy.csv, accuracy.md, accuracy.png and the runs.
        #[arg(long, default_value = "out/study_accuracy")]
        out: PathBuf,
        /// Drop the finest spacing of each ladder.
        #[arg(long)]
        quick: bool,
        /// cpu: every setting on cpu-f64 (and the base on cpu-f32); gpu: every setting on the
        /// GPU; both: the cpu runs and the base on the GPU (add --gpu-all for every setting).
        /// A missing adapter leaves both to the CPU runs (with a warning).
        #[arg(long, value_enum, default_value = "both")]
        backend: StudyBackend,
        /// With --backend both: every setting on the GPU too, not only the base.
        #[arg(long)]
        gpu_all: bool,
        /// GPU adapter: a case-insensitive part of its name (see `sanso adapters`).
        #[arg(long)]
        adapter: Option<String>,
        /// Only this problem: consolidation or dam_break (default: both).
        #[arg(long)]
        problem: Option<String>,
        /// Run nothing: redraw accuracy.md and accuracy.png from the accuracy.csv in --out.
        #[arg(long)]
        replot: bool,
    },
}

fn load(path: &Path) -> Result<Scene> {
    let case = load_case(path)?;
    Ok(build_scene(&case, path)?)
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// A report command whose reader stops early (`sanso info case | head`) ends at once, as Unix
/// tools do, instead of panicking on the closed pipe. Not for `run`, `fos` and `study`: a run
/// piped into a reader that quits keeps going and writes its last frame and run.json.
fn end_quietly_on_a_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: restores the default disposition of SIGPIPE, before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// What `sanso fos` was asked for, beside the case and the engine.
struct FosSearch {
    displacement: Option<f64>,
    zone: Option<Vec<f64>>,
    start: f64,
    step: f64,
    tolerance: f64,
    until: Option<f64>,
    pictures: bool,
}

/// A stop request made by Ctrl-C / SIGTERM: the run finishes with a final frame and run.json
/// marked "interrupted". (The handler is the process's one; each command sets it once.)
fn stop_on_signal() -> sanso::sim::Cancel {
    let cancel = sanso::sim::Cancel::new();
    let c = cancel.clone();
    if let Err(e) = ctrlc::set_handler(move || c.request()) {
        eprintln!("warning: Ctrl-C will not stop the run cleanly: {e}");
    }
    cancel
}

/// `sanso run`: the case to its end (or `--until`/`--frames`), with progress, and the command
/// that continues it when it was interrupted.
fn run_case(a: RunArgs) -> Result<()> {
    let RunArgs {
        case,
        engine: choice,
        out,
        until,
        frames,
        no_pictures,
        resume,
        vtk,
        checkpoint_every,
    } = a;
    let scene = load(&case)?;
    let out = resume
        .clone()
        .or(out)
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
    let mut engine = make_engine(&scene, &choice)?;
    eprintln!(
        "sanso: {} — {} particles on {}",
        scene.name,
        scene.n(),
        engine.describe()
    );
    for w in scene.warnings() {
        eprintln!("warning: {w}");
    }
    let opts = sanso::sim::RunOptions {
        out_dir: out.clone(),
        case_path: Some(case.clone()),
        until,
        max_frames: frames,
        pictures: !no_pictures,
        progress: true,
        resume: resume.is_some(),
        vtk,
        cancel: stop_on_signal(),
        checkpoint_every,
    };
    let s = sanso::sim::run(&scene, engine.as_mut(), &opts)?;
    eprintln!(
        "done: {} frames, {} steps, t = {:.4} s, {:.1} s wall ({:.0} particle-steps/s), {} host readbacks → {}",
        s.frames,
        s.steps,
        s.time,
        s.wall_s,
        scene.n() as f64 * s.steps as f64 / s.wall_s,
        s.readbacks,
        out.display()
    );
    if s.status == "interrupted" {
        eprintln!(
            "interrupted at t = {:.6} s; continue with `sanso run {} --resume {}`",
            s.time,
            case.display(),
            out.display()
        );
        std::process::exit(130);
    }
    Ok(())
}

/// `sanso fos`: the factor of safety by strength reduction (src/fos.rs).
/// `sanso seepage --transient`'s options.
struct Transient {
    until: f64,
    levels: Option<Vec<f64>>,
    dt: Option<f64>,
    every: Option<f64>,
}

#[allow(clippy::too_many_arguments)]
fn seepage(
    case: &Path,
    cell: Option<f64>,
    level: Option<f64>,
    y: Option<f64>,
    slope: Option<Vec<f64>>,
    toward: f64,
    transient: Option<Transient>,
    out: Option<PathBuf>,
) -> Result<()> {
    if toward != 1.0 && toward != -1.0 {
        bail!("--toward must be 1 or -1, got {toward}");
    }
    if let Some(s) = &slope {
        if s.len() != 2 {
            bail!("--slope needs two numbers, x0,x1 [m], got {}", s.len());
        }
    }
    let slope = slope.map(|s| ([s[0].min(s[1]), s[0].max(s[1])], toward));
    let file = load_case(case)?;
    let name = case
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "case".into());
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(format!("{name}_seepage")));
    let (r, _, _) = sanso::seepage::seepage_report(&file, case, cell, level, slope, y, Some(&out))?;
    println!(
        "{name}: steady seepage on {} × {} cells of {} m, {} iterations",
        r.grid[0], r.grid[1], r.cell, r.iterations
    );
    for w in &r.waters {
        println!(
            "  {:<12} level {:.4} m: in {:.4e} m²/s, out {:.4e} m²/s",
            w.name, w.level, w.inflow, w.outflow
        );
    }
    match r.seepage_face_extent {
        Some([lo, hi]) => println!(
            "  seepage faces: out {:.4e} m²/s, from ({:.4}, {:.4}) up to ({:.4}, {:.4}) m",
            r.seepage_face, lo[0], lo[1], hi[0], hi[1]
        ),
        None => println!("  seepage faces: none"),
    }
    println!(
        "  balance: in and out differ by {:.1e} of the discharge",
        r.mismatch
    );
    println!(
        "  phreatic line: {} columns (seepage.json), highest {:.4} m",
        r.phreatic_line.len(),
        r.phreatic_line
            .iter()
            .map(|p| p[1])
            .fold(f64::MIN, f64::max)
    );
    if let Some(f) = &r.slope {
        println!(
            "  slope in x ∈ [{}, {}] m, sliding toward {}x: Bishop's F = {:.3} on the circle centred at ({:.4}, {:.4}) m of radius {:.4} m, from x = {:.4} to {:.4} m",
            f.x_range[0],
            f.x_range[1],
            if f.facing > 0.0 { "+" } else { "−" },
            f.factor,
            f.circle[0],
            f.circle[1],
            f.circle[2],
            f.entry_exit[0],
            f.entry_exit[1]
        );
    }
    if let Some(tr) = transient {
        let levels: Vec<Vec<f64>> = match &tr.levels {
            Some(v) => {
                if v.len() < 2 || v.len() % 2 != 0 {
                    bail!("--levels needs pairs t,h [s, m], got {} numbers", v.len());
                }
                v.chunks(2).map(|p| p.to_vec()).collect()
            }
            None => match &file.reservoir {
                Some(r) => r.level.clone(),
                None => bail!("--transient needs a level table: --levels, or a [reservoir]"),
            },
        };
        if levels.windows(2).any(|w| w[1][0] <= w[0][0]) {
            bail!("--levels: the times must increase");
        }
        let dt = tr.dt.unwrap_or(tr.until / 200.0);
        let every = tr.every.unwrap_or(tr.until / 20.0);
        let (recs, _, _) = sanso::seepage::transient_seepage(
            &file, case, r.cell, &levels, tr.until, dt, every, slope, y,
        )?;
        println!("  transient seepage, dt = {dt} s (seepage time):");
        println!(
            "  {:>9} {:>8} {:>11} {:>11} {:>11} {:>10} {:>8}",
            "t [s]", "level", "in [m²/s]", "out [m²/s]", "stored", "face top", "F"
        );
        for rec in &recs {
            println!(
                "  {:>9.2} {:>8.4} {:>11.4e} {:>11.4e} {:>11.4e} {:>10} {:>8}",
                rec.time,
                rec.level,
                rec.inflow,
                rec.outflow,
                rec.stored,
                rec.seepage_face_top
                    .map(|z| format!("{z:.4}"))
                    .unwrap_or_else(|| "-".into()),
                rec.factor
                    .map(|f| format!("{f:.3}"))
                    .unwrap_or_else(|| "-".into())
            );
        }
        if let Some(c) = recs
            .windows(2)
            .find(|w| w[0].factor.is_some_and(|f| f >= 1.0) && w[1].factor.is_some_and(|f| f < 1.0))
        {
            println!(
                "  the factor falls below 1 between t = {:.2} and {:.2} s",
                c[0].time, c[1].time
            );
        }
        sanso::output::write_atomic(
            &out.join("seepage_transient.json"),
            serde_json::to_string_pretty(&recs)?.as_bytes(),
        )?;
    }
    println!("  wrote {}", out.display());
    Ok(())
}

fn fos(case: &Path, engine: &EngineChoice, out: Option<PathBuf>, search: &FosSearch) -> Result<()> {
    let file = load_case(case)?;
    let name = build_scene(&file, case)?.name;
    let out = out.unwrap_or_else(|| PathBuf::from("out").join(format!("{name}_fos")));
    let dim = file.simulation.dim as usize;
    let mut opts = sanso::fos::FosOptions::new(
        &out,
        search.displacement.unwrap_or(0.5 * file.simulation.spacing),
    );
    if let Some(z) = &search.zone {
        if z.len() != 2 * dim {
            bail!(
                "--zone needs {} numbers (min then max, vertical last), got {}",
                2 * dim,
                z.len()
            );
        }
        let (mut lo, mut hi) = ([f64::NEG_INFINITY; 3], [f64::INFINITY; 3]);
        lo[..dim].copy_from_slice(&z[..dim]);
        hi[..dim].copy_from_slice(&z[dim..]);
        opts.zone = Some((lo, hi));
    }
    opts.start = search.start;
    opts.step = search.step;
    opts.tolerance = search.tolerance;
    opts.until = search.until;
    opts.pictures = search.pictures;
    opts.progress = true;
    opts.cancel = stop_on_signal();
    let mut make = |scene: &Scene| make_engine(scene, engine);
    let r = sanso::fos::factor_of_safety(&file, case, &mut make, &opts)?;
    println!(
        "factor of safety {:.3} (stands at F = {:.4}, fails at F = {:.4}; {} trials) → {}",
        r.factor,
        r.bracket.0,
        r.bracket.1,
        r.trials.len(),
        out.join("fos.json").display()
    );
    Ok(())
}

/// `sanso check`: every stage of the step, then an N-step run, GPU against cpu-f32.
fn check(case: &Path, steps: usize, adapter: Option<&str>) -> Result<()> {
    let scene = load(case)?;
    let ctx = GpuContext::new(adapter)?;
    println!("check {} on {} against cpu-f32", scene.name, ctx.describe());
    let mut gpu = GpuEngine::new(ctx, &scene)?;
    let mut cpu = CpuEngine::<f32>::new(&scene);
    let diffs = sanso::check::check_stages(&scene, &mut gpu, &mut cpu, 20)?;
    let mut bad = 0;
    println!(
        "{:<18} {:<28} {:>12} {:>10}",
        "stage", "field", "max rel diff", "tolerance"
    );
    for d in &diffs {
        println!(
            "{:<18} {:<28} {:>12.3e} {:>10.1e} {}",
            d.stage,
            d.field,
            d.rel,
            d.tol,
            if d.ok() { "ok" } else { "FAIL" }
        );
        bad += (!d.ok()) as usize;
    }
    let mut gpu = GpuEngine::new(GpuContext::new(adapter)?, &scene)?;
    let mut cpu = CpuEngine::<f32>::new(&scene);
    let (rms, sc, sg) = sanso::check::check_run(&scene, &mut gpu, &mut cpu, steps)?;
    // Both must have taken the run's steps (a watchdog stop is a disagreement too).
    let ok = rms <= 1e-3 && sc as usize >= steps && sg as usize >= steps;
    println!("{steps}-step run: position RMS difference {rms:.3e} spacing (tolerance 1e-3), steps cpu {sc} gpu {sg} {}", if ok { "ok" } else { "FAIL" });
    if bad > 0 || !ok {
        bail!("GPU and CPU disagree beyond tolerance");
    }
    Ok(())
}

/// `sanso info`: what the case builds and which passes its step runs.
fn info(case: &Path) -> Result<()> {
    let scene = load(case)?;
    let c = scene.counts();
    let consts = sanso::model::Constants::from_scene(&scene);
    println!("case        {}", scene.name);
    println!("dim         {}", scene.dim);
    println!(
        "particles   {} (wall {}, water {}, air {}, soil {})",
        scene.n(),
        c[0],
        c[1],
        c[2],
        c[3]
    );
    println!(
        "spacing     {} m, h = {} m = {} dp ({:?})",
        short(scene.spacing),
        short(scene.h),
        short(scene.h / scene.spacing),
        scene.kernel
    );
    println!(
        "grid        {:?} cells of {:.4} m",
        consts.grid_dims, consts.cell_size
    );
    let names: Vec<&str> = sanso::effects::effects(&scene)
        .iter()
        .map(|e| e.name())
        .collect();
    println!("effects     {}", names.join(", "));
    for w in scene.warnings() {
        println!("warning     {w}");
    }
    let passes: Vec<&str> = sanso::effects::step_passes(&scene)
        .iter()
        .map(|p| p.name())
        .collect();
    println!("passes      frame_begin | {}", passes.join(" → "));
    let swapped: Vec<String> = sanso::effects::step_passes(&scene)
        .iter()
        .filter_map(|p| {
            if p.frame_start_only() {
                Some(format!("{} as well, which only that step runs", p.name()))
            } else {
                (p.at_frame_start() != *p)
                    .then(|| format!("{} in place of {}", p.at_frame_start().name(), p.name()))
            }
        })
        .collect();
    if !swapped.is_empty() {
        println!("            a frame's first step: {}", swapped.join(", "));
    }
    for (i, st) in scene.case.stages.iter().enumerate() {
        // Start times are known only as the run goes; level tables are shown from the stage's start.
        let s = sanso::stages::stage_scene(&scene, i, &vec![0.0; i + 1]);
        let ends = match (st.duration, &st.steady) {
            (Some(d), _) => format!("after {d} s"),
            (_, Some(q)) => format!(
                "at steady seepage (window {} s, tolerance {}, at most {} s)",
                q.window, q.tolerance, q.max_duration
            ),
            _ => String::new(),
        };
        let names: Vec<&str> = sanso::effects::effects(&s)
            .iter()
            .map(|e| e.name())
            .collect();
        let passes: Vec<&str> = sanso::effects::step_passes(&s)
            .iter()
            .map(|p| p.name())
            .collect();
        println!("stage {i}     {:?}, ends {ends}", st.name);
        println!("  effects   {}", names.join(", "));
        println!("  passes    {}", passes.join(" → "));
        if let (Some(r), Some(_)) = (&s.case.reservoir, &st.level) {
            println!(
                "  level     h(t) = {:?} [s from the stage's start, m]",
                r.level
            );
        }
        if st.pore_water == Some(sanso::case::PoreWaterStart::SteadySeepage) {
            println!("  pore water the steady seepage of the river's level at the stage's start");
        }
    }
    let period = match scene.control_periods() {
        1 => "once per frame".to_string(),
        n => format!(
            "every {} s, {n} times a frame",
            scene.case.simulation.frame_interval / n as f64
        ),
    };
    for d in &scene.case.drains {
        println!(
            "drain       {:?}: water above h(t) = {:?} [s, m] in x ∈ [{}, {}] m is removed {period}",
            d.name, d.level, d.zone.min[0], d.zone.max[0]
        );
    }
    if let Some(r) = &scene.case.reservoir {
        println!(
            "reservoir   {} in x ∈ [{}, {}] m, level h(t) = {:?} [s, m], pool {} particles (filled {period})",
            r.material, r.zone.min[0], r.zone.max[0], r.level, r.pool
        );
    }
    if sanso::vent::scene_vents(&scene) {
        println!(
            "vent        pore air leaving the soil (φ > {:.2}) joins the atmosphere (deactivated {period})",
            sanso::vent::vent_porosity(&scene)
        );
    }
    println!(
        "dt (est.)   {:.3e} s at rest (C·h/c), ≈ {:.0} steps to end_time",
        scene.estimated_dt(),
        scene.case.simulation.end_time / scene.estimated_dt()
    );
    let mem = sanso::gpu::memory_estimate(&consts);
    println!(
        "GPU memory  {:.1} MiB ({} B per particle + {} B per cell)",
        mem as f64 / 1048576.0,
        sanso::gpu::bytes_per_particle(&consts),
        sanso::gpu::BYTES_PER_CELL
    );
    println!(
        "CPU memory  ≈ {:.1} MiB (f64 engine)",
        (scene.n() as f64 * 220.0) / 1048576.0
    );
    Ok(())
}

/// `sanso adapters`: the adapters wgpu sees and the limits that bound a run.
fn adapters() {
    let list = sanso::gpu::list_adapters();
    if list.is_empty() {
        println!(
            "no adapters (install mesa-vulkan-drivers for Vulkan lavapipe, or try WGPU_BACKEND=gl)"
        );
    }
    for (a, lim) in list {
        println!(
            "{} — {:?}, {:?}, driver {} {}",
            a.name, a.backend, a.device_type, a.driver, a.driver_info
        );
        // What bounds the largest run: one particle array of 16 B per particle must
        // fit one storage binding.
        let binding = lim.max_storage_buffer_binding_size.min(lim.max_buffer_size);
        println!(
            "    storage binding ≤ {:.0} MiB (≈ {:.1e} particles), {} storage buffers per stage",
            binding as f64 / 1048576.0,
            binding as f64 / 16.0,
            lim.max_storage_buffers_per_shader_stage
        );
    }
}

/// The engine `sanso run` asked for: `auto` takes a hardware GPU when there is one, else the CPU
/// engine (a software adapter is slower than it).
fn make_engine(scene: &Scene, choice: &EngineChoice) -> Result<Box<dyn Engine>> {
    let (backend, precision, adapter) =
        (choice.backend, choice.precision, choice.adapter.as_deref());
    let backend = match backend {
        Backend::Auto => match GpuContext::new(adapter) {
            Ok(ctx) if ctx.info.device_type != wgpu::DeviceType::Cpu => Backend::Gpu,
            Ok(ctx) => {
                eprintln!(
                    "sanso: the only GPU adapter is a software one ({}): running on the CPU engine (--backend gpu to use it anyway)",
                    ctx.info.name
                );
                Backend::Cpu
            }
            Err(_) => {
                eprintln!("sanso: no GPU adapter: running on the CPU engine");
                Backend::Cpu
            }
        },
        b => b,
    };
    let engine: Box<dyn Engine> = match (backend, precision) {
        (Backend::Gpu | Backend::Auto, _) => {
            Box::new(GpuEngine::new(GpuContext::new(adapter)?, scene)?)
        }
        (Backend::Cpu, Precision::F64) => Box::new(CpuEngine::<f64>::new(scene)),
        (Backend::Cpu, Precision::F32) => Box::new(CpuEngine::<f32>::new(scene)),
    };
    Ok(engine)
}

fn real_main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run(args) => run_case(args)?,
        Command::Check {
            case,
            steps,
            adapter,
        } => {
            check(&case, steps, adapter.as_deref())?;
        }
        Command::Fos {
            case,
            engine,
            out,
            displacement,
            zone,
            start,
            step,
            tolerance,
            until,
            pictures,
        } => {
            let search = FosSearch {
                displacement,
                zone,
                start,
                step,
                tolerance,
                until,
                pictures,
            };
            fos(&case, &engine, out, &search)?
        }
        Command::Seepage {
            case,
            cell,
            level,
            y,
            slope,
            toward,
            transient,
            levels,
            dt,
            every,
            out,
        } => {
            let transient = transient.map(|until| Transient {
                until,
                levels,
                dt,
                every,
            });
            seepage(&case, cell, level, y, slope, toward, transient, out)?
        }
        Command::Info { case } => {
            end_quietly_on_a_closed_pipe();
            info(&case)?
        }
        Command::Adapters => {
            end_quietly_on_a_closed_pipe();
            adapters()
        }
        Command::Bench {
            sizes,
            steps,
            adapter,
            engines,
            gpu_only,
            dim,
            h_over_spacing,
            kernel,
            soil,
            coupled,
            case,
            roofline,
            bandwidth,
            flops,
        } => {
            if dim != 2 && dim != 3 {
                bail!("--dim must be 2 or 3");
            }
            let kernel = match kernel.as_deref() {
                None => None,
                Some("cubic_spline") => Some(sanso::kernel::KernelKind::CubicSpline),
                Some("wendland_c2") => Some(sanso::kernel::KernelKind::WendlandC2),
                Some(k) => bail!("unknown kernel {k:?}: cubic_spline or wendland_c2"),
            };
            let setup = sanso::bench::BenchSetup {
                dim,
                h_over_spacing,
                kernel,
                soil,
                coupled,
                case,
            };
            let engines = if gpu_only {
                vec![sanso::bench::BenchEngine::Gpu]
            } else {
                engines
                    .iter()
                    .map(|e| sanso::bench::BenchEngine::parse(e))
                    .collect::<Result<Vec<_>>>()?
            };
            if !(bandwidth > 0.0 && flops > 0.0) {
                bail!("--bandwidth and --flops must be positive, got {bandwidth} and {flops}");
            }
            let machine = roofline.then_some(sanso::roofline::Machine { bandwidth, flops });
            sanso::bench::run_bench(&setup, &sizes, steps, adapter.as_deref(), &engines, machine)
                .context("benchmark")?;
        }
        Command::Study {
            study: Study::Wetting { run, times },
        } => {
            let study = sanso::wetting::wetting_study(&run, &times)?;
            println!("time [s]  front at the floor [m]  depth into the soil [m]: floor  mid-height  top row   wetting line's sag below its chord [m]");
            for (f, xw) in study.fronts.iter().zip(&study.waterline) {
                let depth = |r: Option<&(f64, f64)>| {
                    r.and_then(|(z, x)| sanso::wetting::depth_into_soil(&study.surface, *z, *x))
                        .map(|d| format!("{d:.4}"))
                        .unwrap_or("-".into())
                };
                let sag = xw
                    .and_then(|x| f.sag_below_chord(x))
                    .map(|s| format!("{s:+.4}"))
                    .unwrap_or("-".into());
                println!(
                    "{:8.3}  {:>22}  {:>34}  {:>10}  {:>7}   {:>38}",
                    f.time,
                    f.at_floor()
                        .map(|x| format!("{x:.4}"))
                        .unwrap_or("-".into()),
                    depth(f.rows.first()),
                    depth(f.rows.get(f.rows.len() / 2)),
                    depth(f.rows.last()),
                    sag,
                );
            }
            println!(
                "→ {0}/wetting_fronts.{{png,csv}}, {0}/wetting_lines.csv",
                run.display()
            );
        }
        Command::Study {
            study:
                Study::Accuracy {
                    out,
                    quick,
                    backend,
                    gpu_all,
                    adapter,
                    problem,
                    replot,
                },
        } => {
            use sanso::study::{Backends, Problem};
            if replot {
                let runs = sanso::study::read_csv(&out.join("accuracy.csv"))?;
                // Keep the GPU line of the report being redrawn.
                let md = std::fs::read_to_string(out.join("accuracy.md")).unwrap_or_default();
                let gpu = md.lines().next().and_then(|l| l.strip_prefix("GPU: "));
                sanso::study::write_report(&runs, &out, gpu)?;
                println!(
                    "{} runs redrawn → {}/accuracy.{{md,png}}",
                    runs.len(),
                    out.display()
                );
                return Ok(());
            }
            let problems = match problem.as_deref() {
                None => vec![Problem::Consolidation, Problem::DamBreak],
                Some("consolidation") => vec![Problem::Consolidation],
                Some("dam_break") => vec![Problem::DamBreak],
                Some(p) => bail!("unknown problem {p:?}: consolidation or dam_break"),
            };
            let opts = sanso::study::StudyOptions {
                out: out.clone(),
                quick,
                backends: match backend {
                    StudyBackend::Cpu => Backends::Cpu,
                    StudyBackend::Gpu => Backends::Gpu,
                    StudyBackend::Both => Backends::Both,
                },
                gpu_all,
                adapter,
                problems,
            };
            let start = std::time::Instant::now();
            let runs = sanso::study::run_study(&opts).context("accuracy study")?;
            println!(
                "{} runs in {:.0} s → {}/accuracy.{{csv,md,png}}",
                runs.len(),
                start.elapsed().as_secs_f64(),
                out.display()
            );
        }
    }
    Ok(())
}

/// A length or ratio for people: six significant digits, trailing zeros dropped (h = 1.3 dp
/// prints 0.013, not 0.013000000000000001).
fn short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (5 - x.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}
