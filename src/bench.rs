//! `sanso bench`: throughput of both engines on a 3-D dam break of growing size, with the GPU
//! time of each pass from timestamp queries. Speed lives here, not in timed tests.

use crate::case::{build_scene, parse_case, Scene};
use crate::cpu::CpuEngine;
use crate::engine::Engine;
use crate::gpu::{GpuContext, GpuEngine};
use anyhow::Result;
use std::path::Path;
use std::time::Instant;

/// Which scene and numerics a benchmark runs.
#[derive(Clone, Debug)]
pub struct BenchSetup {
    /// 2 (dam_break_2d) or 3 (dam_break_3d).
    pub dim: u32,
    pub h_over_spacing: Option<f64>,
    pub kernel: Option<crate::kernel::KernelKind>,
    /// Replace the water by the dry plastic sand of `cases/column_collapse_2d.toml`.
    pub soil: bool,
    /// Fill the water's bodies with saturated sand as well (soil and water together).
    pub coupled: bool,
    /// Time this case instead of the dam break, its spacing scaled to each size.
    pub case: Option<std::path::PathBuf>,
}

/// The soil of the bench: the sand of the column collapse case.
const BENCH_SOIL: &str = r#"
phase = "soil"
density = 1800.0
young_modulus = 5e6
poisson_ratio = 0.3
tan_friction = 0.5
"#;

/// The bundled dam break (2-D or 3-D) with its spacing chosen for about `n` particles.
pub fn dam_break(setup: &BenchSetup, n: usize) -> Result<Scene> {
    if let Some(path) = &setup.case {
        anyhow::ensure!(
            !setup.soil && !setup.coupled,
            "--case times the case as it is: drop --soil and --coupled"
        );
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let mut case = parse_case(&text, path)?;
        if let Some(h) = setup.h_over_spacing {
            case.simulation.h_over_spacing = h;
        }
        if let Some(k) = setup.kernel {
            case.simulation.kernel = k;
        }
        return scale_to(case, path, n);
    }
    let (text, path) = if setup.dim == 2 {
        (
            include_str!("../cases/dam_break_2d.toml"),
            Path::new("cases/dam_break_2d.toml"),
        )
    } else {
        (
            include_str!("../cases/dam_break_3d.toml"),
            Path::new("cases/dam_break_3d.toml"),
        )
    };
    let mut case = parse_case(text, path)?;
    if let Some(h) = setup.h_over_spacing {
        case.simulation.h_over_spacing = h;
    }
    if let Some(k) = setup.kernel {
        case.simulation.kernel = k;
    }
    if setup.soil || setup.coupled {
        let mut sand: crate::case::Material = toml::from_str(BENCH_SOIL)?;
        if setup.coupled {
            sand.porosity = Some(0.4);
            sand.hydraulic_conductivity = Some(1e-3);
        } else {
            case.materials.clear();
        }
        case.materials.insert("sand".into(), sand);
        let mut soil_bodies = case.bodies.clone();
        for b in &mut soil_bodies {
            b.material = "sand".into();
        }
        if setup.coupled {
            case.bodies.extend(soil_bodies);
        } else {
            case.bodies = soil_bodies;
        }
    }
    scale_to(case, path, n)
}

/// The case at the spacing that gives about `n` particles. Bodies ∝ dp^-dim, walls
/// ∝ dp^-(dim-1): a few fixed-point steps on the total count. A periodic axis must span a whole
/// number of spacings, so the spacing is then rounded to the nearest such value.
fn scale_to(mut case: crate::case::CaseFile, path: &Path, n: usize) -> Result<Scene> {
    let dim = case.simulation.dim;
    let periodic_len = case.domain.periodic.first().map(|a| {
        let ax = match a.as_str() {
            "x" => 0,
            "y" => 1,
            _ => 2,
        };
        case.domain.max[ax] - case.domain.min[ax]
    });
    let snap = |dp: f64| match periodic_len {
        Some(l) => l / (l / dp).round().max(1.0),
        None => dp,
    };
    let mut scene = build_scene(&case, path)?;
    for _ in 0..4 {
        let dp = case.simulation.spacing * (scene.n() as f64 / n as f64).powf(1.0 / dim as f64);
        case.simulation.spacing = snap(dp);
        scene = build_scene(&case, path)?;
    }
    Ok(scene)
}

/// Neighbour pairs within the support (both directions counted), from the CPU engine's grid.
fn interactions(e: &CpuEngine<f32>) -> u64 {
    let (p, s) = (&e.params, &e.state);
    let s2 = p.support * p.support;
    let mut count = 0u64;
    for i in 0..s.pos.len() {
        crate::cpu::grid::for_each_neighbour(p, s, i, |j| {
            if j != i {
                let d: f32 = (0..3).map(|k| (s.pos[i][k] - s.pos[j][k]).powi(2)).sum();
                if d < s2 {
                    count += 1;
                }
            }
        });
    }
    count
}

pub struct BenchRow {
    pub engine: String,
    pub particles: usize,
    pub steps: usize,
    pub seconds: f64,
    pub particle_steps_per_s: f64,
    pub interactions_per_s: f64,
    pub passes: Option<Vec<(&'static str, f64)>>,
    pub bytes_per_particle: f64,
    /// The CPU engine's neighbour-list builds over the timed steps (its list outlasts a step
    /// while particles move less than its skin: from rest, one build serves many).
    pub list_builds: Option<u64>,
}

/// An engine `sanso bench` can time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BenchEngine {
    Gpu,
    CpuF32,
    CpuF64,
}

impl BenchEngine {
    pub fn parse(s: &str) -> Result<Self> {
        Ok(match s {
            "gpu" => BenchEngine::Gpu,
            "cpu-f32" => BenchEngine::CpuF32,
            "cpu-f64" => BenchEngine::CpuF64,
            _ => anyhow::bail!("unknown engine {s:?}: gpu, cpu-f32 or cpu-f64"),
        })
    }
}

fn time_engine(e: &mut dyn Engine, steps: usize) -> Result<(usize, f64)> {
    let c = e.prime()?;
    let interval = c.dt_cfl as f64 * steps as f64;
    let t0 = Instant::now();
    let d = e.run_frame(interval)?;
    Ok((d.clock.step as usize, t0.elapsed().as_secs_f64()))
}

pub fn run_bench(
    setup: &BenchSetup,
    sizes: &[usize],
    steps: usize,
    adapter: Option<&str>,
    engines: &[BenchEngine],
    roofline: Option<crate::roofline::Machine>,
) -> Result<()> {
    let mut rows = vec![];
    let mut ceilings = vec![];
    for &n in sizes {
        let scene = dam_break(setup, n)?;
        eprintln!(
            "{} {}-D, {} particles ({} {}), {:?}, h/dp = {:.3}, dp = {:.4} m",
            if let Some(c) = &setup.case {
                c.display().to_string()
            } else if setup.coupled {
                "saturated soil collapse".into()
            } else if setup.soil {
                "soil collapse".into()
            } else {
                "dam break".into()
            },
            scene.dim,
            scene.n(),
            scene.counts()[1] + scene.counts()[2] + scene.counts()[3],
            if setup.case.is_some() {
                "fluid + soil"
            } else if setup.coupled {
                "soil + water"
            } else if setup.soil {
                "soil"
            } else {
                "water"
            },
            scene.kernel,
            scene.h / scene.spacing,
            scene.spacing
        );
        let np = scene.n();
        if let Some(m) = roofline {
            let costs = crate::roofline::roofline(&scene)?;
            println!("\nRoofline, {np} particles (bytes and operations per particle per step):\n");
            println!("{}", crate::roofline::roofline_table(&costs, m));
            ceilings.push((np, crate::roofline::ceiling(&costs, m)));
        }
        let mut cpu = CpuEngine::<f32>::new(&scene);
        cpu.prime()?;
        let pairs = interactions(&cpu) as f64;
        for &engine in engines {
            let mut list_builds = None;
            let (name, st, secs, passes, bytes_per_particle) = if engine == BenchEngine::Gpu {
                let ctx = GpuContext::new(adapter)?;
                let name = ctx.describe();
                let mut gpu = GpuEngine::new(ctx, &scene)?;
                let (st, secs) = time_engine(&mut gpu, steps)?;
                gpu.set_frame_target(1e9)?;
                let passes = gpu
                    .profile_steps(5)?
                    .map(|v| v.into_iter().map(|(n, t)| (n, t / 5.0)).collect());
                let consts = crate::model::Constants::from_scene(&scene);
                let bytes = crate::gpu::memory_estimate(&consts) as f64 / np as f64;
                (name, st, secs, passes, bytes)
            } else {
                let (name, st, secs, passes, builds) = if engine == BenchEngine::CpuF32 {
                    time_cpu::<f32>(&scene, steps)?
                } else {
                    time_cpu::<f64>(&scene, steps)?
                };
                list_builds = Some(builds);
                (name, st, secs, Some(passes), f64::NAN)
            };
            rows.push(BenchRow {
                engine: name,
                particles: np,
                steps: st,
                seconds: secs,
                particle_steps_per_s: np as f64 * st as f64 / secs,
                interactions_per_s: pairs * st as f64 / secs,
                passes,
                bytes_per_particle,
                list_builds,
            });
            print_row(rows.last().unwrap());
        }
    }
    println!();
    println!("| engine | particles | steps | wall s | particle-steps/s | interactions/s | GPU B/particle |{}", if roofline.is_some() { " of the ceiling |" } else { "" });
    println!(
        "|---|---:|---:|---:|---:|---:|---:|{}",
        if roofline.is_some() { "---:|" } else { "" }
    );
    for r in &rows {
        let of_ceiling = ceilings
            .iter()
            .find(|c| c.0 == r.particles)
            .map(|c| format!(" {:.2e} |", r.particle_steps_per_s / c.1))
            .unwrap_or_default();
        println!(
            "| {} | {} | {} | {:.2} | {:.3e} | {:.3e} | {} |{of_ceiling}",
            r.engine,
            r.particles,
            r.steps,
            r.seconds,
            r.particle_steps_per_s,
            r.interactions_per_s,
            if r.bytes_per_particle.is_finite() {
                format!("{:.0}", r.bytes_per_particle)
            } else {
                "–".into()
            }
        );
    }
    for r in rows.iter().filter(|r| r.passes.is_some()) {
        println!();
        let builds = r
            .list_builds
            .map(|b| format!(" (neighbour list built {b} times in {} steps)", r.steps))
            .unwrap_or_default();
        println!(
            "Time per pass, {} particles ({}), ms per step{builds}:",
            r.particles, r.engine
        );
        let p = r.passes.as_ref().unwrap();
        let total: f64 = p.iter().map(|x| x.1).sum();
        for (name, t) in p {
            println!(
                "  {:<18} {:>9.3} ms  {:>5.1} %",
                name,
                t * 1e3,
                100.0 * t / total
            );
        }
        println!("  {:<18} {:>9.3} ms", "total", total * 1e3);
    }
    Ok(())
}

/// Each pass's name and time [s per step], in step order.
type PassTimes = Vec<(&'static str, f64)>;

/// A CPU engine's throughput over `steps` steps of one frame, then its time per pass over
/// the same number of steps (at most 5) [s per step], and its list builds in the timed frame.
fn time_cpu<R: crate::cpu::Real>(
    scene: &Scene,
    steps: usize,
) -> Result<(String, usize, f64, PassTimes, u64)> {
    let mut e = CpuEngine::<R>::new(scene);
    e.prime()?;
    let before = e.state.neighbours.builds;
    let (st, secs) = time_engine(&mut e, steps)?;
    let builds = e.state.neighbours.builds - before;
    let k = steps.clamp(1, 5);
    let passes = e
        .profile_steps(k)
        .into_iter()
        .map(|(n, t)| (n, t / k as f64))
        .collect();
    Ok((e.describe(), st, secs, passes, builds))
}

fn print_row(r: &BenchRow) {
    eprintln!(
        "{:<40} N = {:>8}  {:>6} steps  {:>8.2} s  {:.3e} particle-steps/s",
        r.engine, r.particles, r.steps, r.seconds, r.particle_steps_per_s
    );
}
