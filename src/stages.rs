//! Staged analyses (the `[[stages]]` of a case; docs/CASES.md): phases run one after another
//! on one state, as geotechnical practice runs them (initial stress, steady groundwater flow,
//! coupled flow–deformation). A stage changes what the scene is at its start (the skeleton
//! held or free, the reservoir's level table, a factor on the hydraulic conductivity,
//! gravity) and ends after a duration or at steady seepage. Stage boundaries fall between
//! frames: the driver hands the engine the stage's scene ([`stage_scene`],
//! `Engine::set_scene`), whose effects decide the passes.

use crate::case::{Scene, SkeletonMode, Stage};
use crate::engine::FrameData;
use crate::model::INACTIVE;
use crate::physics::PHASE_WATER;

/// One monitored frame of the stage in progress: time [s], the water mass that has left the
/// domain by then (through open faces and removing boundaries) and the pore water stored in
/// the soil [kg, per metre of thickness in 2-D].
pub type SeepageSample = (f64, f64, f64);

/// Where a staged run stands (saved in the checkpoint, so a resumed run ends its stages alike).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageState {
    /// The stage in progress.
    pub index: usize,
    /// Start time of each stage entered so far [s].
    pub starts: Vec<f64>,
    /// End time [s] and why, of each stage ended so far.
    pub ends: Vec<(f64, String)>,
    /// The stage in progress, frame by frame (steady-seepage stages).
    pub monitor: Vec<SeepageSample>,
}

/// Why a stage ended, as run.json says it.
pub const ENDED_BY_DURATION: &str = "duration";
pub const ENDED_BY_STEADY: &str = "steady seepage";
pub const ENDED_BY_RUN_END: &str = "the run's end time";

impl StageState {
    pub fn new() -> Self {
        StageState {
            index: 0,
            starts: vec![0.0],
            ..Default::default()
        }
    }

    /// The checkpoint section: index, then the count of starts, ends and samples, then each.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut v = vec![
            self.index as f64,
            self.starts.len() as f64,
            self.ends.len() as f64,
            self.monitor.len() as f64,
        ];
        v.extend(&self.starts);
        for (t, why) in &self.ends {
            let code = [ENDED_BY_DURATION, ENDED_BY_STEADY, ENDED_BY_RUN_END]
                .iter()
                .position(|w| w == why)
                .unwrap_or(0);
            v.extend([*t, code as f64]);
        }
        for &(t, out, stored) in &self.monitor {
            v.extend([t, out, stored]);
        }
        crate::engine::f64s_to_section(&v)
    }

    pub fn from_bytes(b: &[u8]) -> anyhow::Result<Self> {
        let v = crate::engine::f64s_from_section(b);
        let bad = || anyhow::anyhow!("malformed checkpoint stages section");
        let head = v.get(..4).ok_or_else(bad)?;
        let (ns, ne, nm) = (head[1] as usize, head[2] as usize, head[3] as usize);
        anyhow::ensure!(v.len() == 4 + ns + 2 * ne + 3 * nm, bad());
        let starts = v[4..4 + ns].to_vec();
        let e0 = 4 + ns;
        let whys = [ENDED_BY_DURATION, ENDED_BY_STEADY, ENDED_BY_RUN_END];
        let ends = v[e0..e0 + 2 * ne]
            .chunks_exact(2)
            .map(|c| (c[0], whys[(c[1] as usize).min(2)].to_string()))
            .collect();
        let monitor = v[e0 + 2 * ne..]
            .chunks_exact(3)
            .map(|c| (c[0], c[1], c[2]))
            .collect();
        Ok(StageState {
            index: head[0] as usize,
            starts,
            ends,
            monitor,
        })
    }

    /// run.json's `stages`: each entered stage's name, start, end and why it ended; for the
    /// stage in progress (or the last, ended) with a steady-seepage criterion, its last window's
    /// discharge and the pore water stored at its end (see [`Self::last_window`]).
    pub fn to_json(&self, stages: &[Stage], dim: u32) -> serde_json::Value {
        let list: Vec<serde_json::Value> = self
            .starts
            .iter()
            .enumerate()
            .map(|(i, start)| {
                let end = self.ends.get(i);
                let mut entry = serde_json::json!({
                    "name": stages[i].name,
                    "start": start,
                    "end": end.map(|e| e.0),
                    "ended_by": end.map(|e| e.1.clone()),
                });
                let window = stages[i].steady.as_ref().map(|s| s.window);
                if let (true, Some(w)) = (i == self.index, window) {
                    if let Some((q, stored)) = self.last_window(w) {
                        entry["discharge"] = q.into();
                        entry["pore_water_stored"] = stored.into();
                        let per_m = if dim == 2 { " per m" } else { "" };
                        entry["units"] = serde_json::json!({
                            "discharge": format!("kg/s{per_m}"),
                            "pore_water_stored": format!("kg{per_m}"),
                        });
                    }
                }
                entry
            })
            .collect();
        serde_json::Value::Array(list)
    }

    /// Over the last window of `w` [s] of the stage in progress: the discharge, the water mass
    /// leaving the domain per second [kg/s, per metre in 2-D], and the pore water stored at its
    /// end [kg, per metre in 2-D].
    pub fn last_window(&self, w: f64) -> Option<(f64, f64)> {
        let t = self.monitor.last()?.0;
        window_figures(&self.monitor, t, w).map(|(q, _, m)| (q, m))
    }
}

/// The scene of stage `index` (entered at `starts[index]`): the base scene with every change
/// of stages 0..=index, each key as the last stage that set it. Level tables are shifted to
/// the start of the stage that set them.
pub fn stage_scene(base: &Scene, index: usize, starts: &[f64]) -> Scene {
    let mut s = base.clone();
    let stages = &base.case.stages;
    let dim = base.dim as usize;
    for (i, st) in stages.iter().enumerate().take(index + 1) {
        if let Some(mode) = st.skeleton {
            for (m, b) in s.materials.iter_mut().zip(&base.materials) {
                if let (Some(sm), Some(bm)) = (m.soil.as_mut(), b.soil.as_ref()) {
                    sm.fixed = mode == SkeletonMode::Held || bm.fixed;
                }
            }
        }
        if let Some(scale) = st.conductivity_scale {
            for (m, b) in s.materials.iter_mut().zip(&base.materials) {
                if let (Some(sm), Some(bm)) = (m.soil.as_mut(), b.soil.as_ref()) {
                    sm.conductivity = bm.conductivity.map(|k| k * scale);
                }
            }
        }
        if let Some(g) = &st.gravity {
            s.gravity = [0.0; 3];
            s.gravity[..dim].copy_from_slice(&g[..dim]);
        }
        if let (Some(level), Some(r)) = (&st.level, s.case.reservoir.as_mut()) {
            let t0 = starts.get(i).copied().unwrap_or(0.0);
            r.level = level.iter().map(|th| vec![th[0] + t0, th[1]]).collect();
        }
    }
    s
}

/// The water mass that has left the domain [kg]: water particles inactive that are not the
/// reservoir's unused pool (ids from `next_pool` on).
pub fn water_left(scene: &Scene, d: &FrameData, next_pool: usize) -> f64 {
    let mut m = 0.0;
    for k in 0..d.info.len() {
        let [id, info] = d.info[k];
        let water = scene.materials[crate::model::material_index(info)].phase == PHASE_WATER;
        if water && info & INACTIVE != 0 && (id as usize) < next_pool {
            m += d.pos[k][3] as f64;
        }
    }
    m
}

/// The pore water stored in the soil [kg]: active water particles that see the soil (a
/// porosity below 1). Proportional to the area under the phreatic line.
pub fn pore_water_stored(scene: &Scene, d: &FrameData) -> f64 {
    if d.porosity.is_empty() {
        return 0.0;
    }
    let mut m = 0.0;
    for k in 0..d.info.len() {
        let info = d.info[k][1];
        let water = scene.materials[crate::model::material_index(info)].phase == PHASE_WATER;
        if water && info & INACTIVE == 0 && d.porosity[k] < 0.999 {
            m += d.pos[k][3] as f64;
        }
    }
    m
}

/// The sample of `monitor` nearest to time `t` (frames are evenly spaced).
fn sample_at(monitor: &[SeepageSample], t: f64) -> Option<SeepageSample> {
    monitor
        .iter()
        .copied()
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
}

/// The discharge over the window ending at `t` [kg/s] and the change of storage over it [kg],
/// with the storage at its end.
fn window_figures(monitor: &[SeepageSample], t: f64, w: f64) -> Option<(f64, f64, f64)> {
    let (a, b) = (sample_at(monitor, t - w)?, sample_at(monitor, t)?);
    ((b.0 - a.0) > 0.5 * w).then(|| ((b.1 - a.1) / (b.0 - a.0), b.2 - a.2, b.2))
}

/// Whether the stage in progress has ended at `t` (after its frame's sample was recorded), and
/// why; an error when a steady-seepage stage ran out of time.
pub fn stage_ended(
    stage: &Stage,
    st: &StageState,
    t: f64,
    frame_interval: f64,
) -> anyhow::Result<Option<&'static str>> {
    let start = st.starts[st.index];
    let eps = 1e-6 * frame_interval;
    if let Some(d) = stage.duration {
        return Ok((t - start >= d - eps).then_some(ENDED_BY_DURATION));
    }
    let Some(s) = &stage.steady else {
        return Ok(None);
    };
    if t - start >= 2.0 * s.window - eps {
        let now = window_figures(&st.monitor, t, s.window);
        let before = window_figures(&st.monitor, t - s.window, s.window);
        if let (Some((q1, dm, m)), Some((q0, _, _))) = (now, before) {
            let q_steady = (q1 - q0).abs() <= s.tolerance * q1.abs() && q1 > 0.0;
            let m_steady = dm.abs() <= s.tolerance * m.abs();
            if q_steady && m_steady {
                return Ok(Some(ENDED_BY_STEADY));
            }
            if t - start >= s.max_duration - eps {
                anyhow::bail!(
                    "stage {:?} is not steady after {} s (its steady.max_duration): over the last window of {} s the discharge changed by {:.1} % ({:.4e} → {:.4e} kg/s) and the pore water stored by {:.1} % (tolerance {:.1} %)",
                    stage.name,
                    s.max_duration,
                    s.window,
                    100.0 * (q1 - q0).abs() / q1.abs().max(1e-30),
                    q0,
                    q1,
                    100.0 * dm.abs() / m.abs().max(1e-30),
                    100.0 * s.tolerance
                );
            }
        }
    }
    Ok(None)
}
