//! The factor of safety by strength reduction: the shear-strength reduction method of finite
//! element slope practice (Zienkiewicz, Humpheson & Lewis 1975; Griffiths & Lane 1999), run
//! with SPH.
//!
//! A trial at factor F runs the case with every plastic soil's strength divided by F:
//! c_F = c/F, tan φ_F = tan φ/F, and tan ψ_F = tan ψ/F (an associated soil stays associated, a
//! non-dilatant one stays so). The slope *fails* at F when the mean displacement of the soil
//! particles in a control zone over the trial's second half exceeds a stated distance, or when
//! the run breaks down (the watchdog). The first half is left to the settling of the start (an
//! approximate initial stress, the elastic waves), whose motion ends in a slope that stands;
//! a slope past its limit keeps moving, and moves ¾ of its distance from rest in the second
//! half when it accelerates uniformly. The factor of safety is the F at which the slope passes from
//! standing to failing: F is raised (or lowered) in geometric steps until a trial of each kind
//! is found, and the bracket is then halved until its width is within the tolerance.
//!
//! The criterion measures motion, not stress, so it needs a run long enough for a slope just
//! past its limit to move by the stated distance: at a strength deficit Δ (tan β − tan φ_F on an
//! infinite slope) the sliding mass accelerates at about g cos β Δ, so a trial of duration T
//! resolves F to about Δ ≈ 8 d/(3 g T²) in tan φ_F. Elastic and settling displacements (of order
//! ρ g H²/E) must be small against the distance d.

use crate::case::{build_scene, CaseFile, PhaseName, Scene, AXES};
use crate::engine::Engine;
use crate::output::read_npy;
use crate::physics::PHASE_SOIL;
use crate::sim::{self, Breakdown, RunOptions};
use anyhow::{bail, Context, Result};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How the search runs and what counts as failure.
#[derive(Clone, Debug)]
pub struct FosOptions {
    /// Output folder: `fos.json` and one run folder per trial.
    pub out_dir: PathBuf,
    /// First factor tried [-], > 0.
    pub start: f64,
    /// Relative step of the search for a bracket: F × (1 + step) up, F / (1 + step) down [-].
    pub step: f64,
    /// The search stops when the bracket's width hi/lo − 1 is at most this [-].
    pub tolerance: f64,
    /// The slope fails when the control zone's mean displacement over the trial's second half
    /// exceeds this [m].
    pub displacement: f64,
    /// The control zone: soil particles that start within this box (min, max; vertical last) [m].
    /// None: every soil particle.
    pub zone: Option<([f64; 3], [f64; 3])>,
    /// End time of each trial [s] (None: the case's end_time).
    pub until: Option<f64>,
    /// At most this many trials.
    pub max_trials: usize,
    /// Print one line per trial on stderr.
    pub progress: bool,
    pub pictures: bool,
    /// The stop request: the trial in progress ends "interrupted" and the search fails.
    pub cancel: sim::Cancel,
}

impl FosOptions {
    pub fn new(out_dir: &Path, displacement: f64) -> Self {
        FosOptions {
            out_dir: out_dir.to_path_buf(),
            start: 1.0,
            step: 0.25,
            tolerance: 0.02,
            displacement,
            zone: None,
            until: None,
            max_trials: 24,
            progress: false,
            pictures: false,
            cancel: sim::Cancel::new(),
        }
    }
}

/// One strength-reduction trial.
#[derive(Clone, Debug)]
pub struct Trial {
    /// The strength reduction factor F [-].
    pub factor: f64,
    /// The control zone's mean displacement over the second half of the run [m] (to the last
    /// good frame, when the run broke down).
    pub displacement: f64,
    pub failed: bool,
    /// Why it counts as failed or standing, in words.
    pub reason: String,
    pub folder: PathBuf,
    pub wall_s: f64,
}

/// The factor of safety found: the bracket (largest F that stood, smallest F that failed) and
/// its midpoint.
#[derive(Clone, Debug)]
pub struct FosResult {
    pub factor: f64,
    pub bracket: (f64, f64),
    pub trials: Vec<Trial>,
}

/// The case with every plastic soil's strength divided by `factor`: c/F, tan φ/F, tan ψ/F
/// (and μ(I)'s μ2/F).
pub fn reduce_strength(case: &CaseFile, factor: f64) -> CaseFile {
    let mut c = case.clone();
    for m in c.materials.values_mut() {
        if m.phase != PhaseName::Soil || m.elastic {
            continue;
        }
        let tan_phi = crate::case::soil_friction_angle(m).tan() / factor;
        m.friction_angle = None;
        m.tan_friction = Some(tan_phi);
        m.cohesion /= factor;
        // μ(I): the whole friction law scaled, its limit with its rest.
        if let Some(mu_2) = m.tan_friction_limit.as_mut() {
            *mu_2 /= factor;
        }
        let tan_psi = m.dilatancy_angle.to_radians().tan() / factor;
        // ψ ≤ φ is required; at ψ = φ the two come from the same tangent and stay equal.
        m.dilatancy_angle = tan_psi.atan().to_degrees().min(tan_phi.atan().to_degrees());
    }
    c
}

/// Search the factor of safety of the case in `case` (read from `path`, which names it in
/// errors): `make_engine` builds the engine of each trial's scene.
pub fn factor_of_safety(
    case: &CaseFile,
    path: &Path,
    make_engine: &mut dyn FnMut(&Scene) -> Result<Box<dyn Engine>>,
    opts: &FosOptions,
) -> Result<FosResult> {
    if !(opts.start > 0.0 && opts.start.is_finite()) {
        bail!(
            "the first factor must be finite and > 0, got {}",
            opts.start
        );
    }
    if !(opts.step > 0.0 && opts.step.is_finite()) {
        bail!("the step must be finite and > 0, got {}", opts.step);
    }
    if !(opts.tolerance > 0.0 && opts.tolerance < opts.step) {
        bail!(
            "the tolerance must lie in (0, step = {}), got {}",
            opts.step,
            opts.tolerance
        );
    }
    if !(opts.displacement > 0.0 && opts.displacement.is_finite()) {
        bail!(
            "the failure displacement must be finite and > 0 [m], got {}",
            opts.displacement
        );
    }
    let plastic = case
        .materials
        .values()
        .any(|m| m.phase == PhaseName::Soil && !m.elastic);
    if !plastic {
        bail!("the case has no plastic soil: there is no strength to reduce");
    }
    std::fs::create_dir_all(&opts.out_dir)
        .with_context(|| format!("cannot create {}", opts.out_dir.display()))?;

    let mut trials: Vec<Trial> = vec![];
    let mut stood: Option<f64> = None;
    let mut failed: Option<f64> = None;
    let mut factor = opts.start;
    loop {
        if trials.len() >= opts.max_trials {
            write_fos_json(case, opts, &trials, None)?;
            bail!(
                "no bracket within {} trials (stood up to {:?}, failed from {:?})",
                opts.max_trials,
                stood,
                failed
            );
        }
        let t = run_trial(case, path, factor, make_engine, opts)?;
        if opts.progress {
            eprintln!(
                "F = {:.4}: {} ({}; {:.1} s)",
                t.factor,
                if t.failed { "fails" } else { "stands" },
                t.reason,
                t.wall_s
            );
        }
        if t.failed {
            failed = Some(failed.map_or(factor, |f: f64| f.min(factor)));
        } else {
            stood = Some(stood.map_or(factor, |f: f64| f.max(factor)));
        }
        trials.push(t);
        write_fos_json(case, opts, &trials, None)?;
        factor = match (stood, failed) {
            (None, Some(hi)) => {
                if hi < 1e-3 {
                    bail!("the slope fails even at F = {hi:.4}: it does not stand at all");
                }
                hi / (1.0 + opts.step)
            }
            (Some(lo), None) => {
                if lo > 1e3 {
                    bail!("the slope stands even at F = {lo:.4}: no failure by this criterion");
                }
                lo * (1.0 + opts.step)
            }
            (Some(lo), Some(hi)) => {
                if hi / lo - 1.0 <= opts.tolerance {
                    let result = FosResult {
                        factor: 0.5 * (lo + hi),
                        bracket: (lo, hi),
                        trials,
                    };
                    write_fos_json(case, opts, &result.trials, Some(&result))?;
                    return Ok(result);
                }
                0.5 * (lo + hi)
            }
            (None, None) => unreachable!("a trial either stood or failed"),
        };
    }
}

fn run_trial(
    case: &CaseFile,
    path: &Path,
    factor: f64,
    make_engine: &mut dyn FnMut(&Scene) -> Result<Box<dyn Engine>>,
    opts: &FosOptions,
) -> Result<Trial> {
    let reduced = reduce_strength(case, factor);
    let scene = build_scene(&reduced, path)?;
    let folder = opts.out_dir.join(format!("F_{factor:.4}"));
    if folder.exists() {
        std::fs::remove_dir_all(&folder)
            .with_context(|| format!("cannot clear {}", folder.display()))?;
    }
    let mut engine = make_engine(&scene)?;
    let mut ro = RunOptions::quiet(&folder);
    ro.until = opts.until;
    ro.pictures = opts.pictures;
    ro.cancel = opts.cancel.clone();
    let t0 = Instant::now();
    let breakdown = match sim::run(&scene, engine.as_mut(), &ro) {
        Ok(s) if s.status == "interrupted" => bail!("interrupted at F = {factor:.4}"),
        Ok(_) => None,
        Err(e) => match e.downcast_ref::<Breakdown>() {
            Some(b) => Some(b.message.clone()),
            None => return Err(e.context(format!("the trial at F = {factor:.4}"))),
        },
    };
    let wall_s = t0.elapsed().as_secs_f64();
    let end = opts.until.unwrap_or(scene.case.simulation.end_time);
    let displacement = zone_displacement(&scene, &folder, opts.zone, 0.5 * end)?;
    let (failed, reason) = match breakdown {
        Some(msg) => (true, format!("the run broke down: {msg}")),
        None if displacement > opts.displacement => (
            true,
            format!(
                "mean displacement {:.3e} m > {:.3e} m over the second half",
                displacement, opts.displacement
            ),
        ),
        None => (
            false,
            format!(
                "mean displacement {:.3e} m ≤ {:.3e} m over the second half",
                displacement, opts.displacement
            ),
        ),
    };
    Ok(Trial {
        factor,
        displacement,
        failed,
        reason,
        folder,
        wall_s,
    })
}

/// The mean displacement [m] of the soil particles that start inside `zone`, from the first
/// frame at or after `from` [s] to the last frame in `run`. Displacements are summed frame by
/// frame, each step of a periodic axis taken as the nearest image, so a layer that slides across
/// the seam is followed.
pub fn zone_displacement(
    scene: &Scene,
    run: &Path,
    zone: Option<([f64; 3], [f64; 3])>,
    from: f64,
) -> Result<f64> {
    let dim = scene.dim as usize;
    let members: Vec<usize> = (0..scene.n())
        .filter(|&i| scene.phase_of(i) == PHASE_SOIL)
        .filter(|&i| match zone {
            None => true,
            Some((lo, hi)) => {
                (0..dim).all(|a| scene.pos[i][a] >= lo[a] && scene.pos[i][a] <= hi[a])
            }
        })
        .collect();
    if members.is_empty() {
        bail!("the control zone holds no soil particle");
    }
    let mut period = [0.0f64; 3];
    let d = &scene.case.domain;
    for ax in &d.periodic {
        if let Some(a) = AXES.iter().position(|n| n == ax) {
            period[a] = d.max[a] - d.min[a];
        }
    }
    let frames_dir = run.join("frames");
    let mut frames: Vec<usize> = std::fs::read_dir(&frames_dir)
        .with_context(|| format!("{}", frames_dir.display()))?
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok())
        .collect();
    frames.sort_unstable();
    let first = (from / scene.case.simulation.frame_interval - 1e-9)
        .ceil()
        .max(0.0) as usize;
    frames.retain(|&k| k >= first);
    let mut prev: Option<Vec<[f64; 3]>> = None;
    let mut disp = vec![[0.0f64; 3]; members.len()];
    for k in frames {
        let x: Vec<f32> = read_npy(&frames_dir.join(format!("{k:06}")), "x.npy")?;
        let at = |i: usize| {
            let mut p = [0.0; 3];
            for a in 0..dim {
                p[a] = x[i * dim + a] as f64;
            }
            p
        };
        let Some(prev) = prev.as_mut() else {
            prev = Some(members.iter().map(|&i| at(i)).collect());
            continue;
        };
        for (m, &i) in members.iter().enumerate() {
            for a in 0..dim {
                let now = x[i * dim + a] as f64;
                let mut step = now - prev[m][a];
                if period[a] > 0.0 {
                    step -= period[a] * (step / period[a]).round();
                }
                disp[m][a] += step;
                prev[m][a] = now;
            }
        }
    }
    let total: f64 = disp
        .iter()
        .map(|u| u.iter().map(|c| c * c).sum::<f64>().sqrt())
        .sum();
    Ok(total / members.len() as f64)
}

fn write_fos_json(
    case: &CaseFile,
    opts: &FosOptions,
    trials: &[Trial],
    result: Option<&FosResult>,
) -> Result<()> {
    let trials_json: Vec<_> = trials
        .iter()
        .map(|t| {
            json!({
                "factor": t.factor,
                "failed": t.failed,
                "mean_displacement": t.displacement,
                "reason": t.reason,
                "folder": t.folder.file_name().map(|f| f.to_string_lossy().to_string()),
                "wall_s": t.wall_s,
            })
        })
        .collect();
    let doc = json!({
        "method": "strength reduction: c/F, tan φ/F, tan ψ/F",
        "criterion": {
            "mean_displacement_m": opts.displacement,
            "measured_from_s": 0.5 * opts.until.unwrap_or(case.simulation.end_time),
            "zone": opts.zone.map(|(lo, hi)| json!({"min": lo, "max": hi})),
            "until_s": opts.until.unwrap_or(case.simulation.end_time),
        },
        "status": if result.is_some() { "bracketed" } else { "searching" },
        "factor_of_safety": result.map(|r| r.factor),
        "bracket": result.map(|r| [r.bracket.0, r.bracket.1]),
        "tolerance": opts.tolerance,
        "trials": trials_json,
    });
    crate::output::write_atomic(
        &opts.out_dir.join("fos.json"),
        serde_json::to_string_pretty(&doc)?.as_bytes(),
    )?;
    Ok(())
}
