//! Derived outputs of scenes with soil, per frame: the phreatic line (the water table inside the
//! soil), the crest height, and the event log of run.json (first yield, yield reaching the
//! crest, overtopping). Host-side, from the frame the driver already holds.

use crate::case::geometry::{PHASE_SOIL, PHASE_WATER};
use crate::case::Scene;
use crate::sim::HostFrame;
use serde_json::json;

/// Accumulated plastic strain above which a soil particle counts as yielded [-].
pub const YIELD_STRAIN: f32 = 0.01;
/// A water particle that sees a porosity below this is pore water (inside the soil, or within
/// the kernel's reach of its surface) [-].
pub const PORE_WATER_POROSITY: f32 = 0.95;

/// The phreatic line: per lattice column of the domain (x in 2-D; x and y in 3-D), the highest
/// active pore-water particle, as points (x, z) or (x, y, z) ordered by column. Where free water
/// stands over the soil, this is the soil's surface (the pore water's top), not the free surface.
pub fn phreatic_line(scene: &Scene, f: &HostFrame) -> Vec<Vec<f64>> {
    let dim = scene.dim as usize;
    let v = dim - 1;
    let dp = scene.spacing;
    let lo = &scene.case.domain.min;
    let mut top: std::collections::BTreeMap<(i64, i64), f64> = Default::default();
    for i in 0..f.x.len() {
        if f.active[i] == 0
            || f.phase[i] as u32 != PHASE_WATER
            || f.porosity[i] >= PORE_WATER_POROSITY
        {
            continue;
        }
        let col = |a: usize| ((f.x[i][a] - lo[a]) / dp).floor() as i64;
        let key = (col(0), if dim == 3 { col(1) } else { 0 });
        let e = top.entry(key).or_insert(f64::NEG_INFINITY);
        *e = e.max(f.x[i][v]);
    }
    top.into_iter()
        .map(|((ix, iy), z)| {
            let mut p = vec![lo[0] + (ix as f64 + 0.5) * dp];
            if dim == 3 {
                p.push(lo[1] + (iy as f64 + 0.5) * dp);
            }
            p.push(z);
            p
        })
        .collect()
}

/// The event log: each event once, when a frame first shows it. "first_yield": a soil particle's
/// ε_p passes [`YIELD_STRAIN`] (the one with the largest ε_p is named); "yield_reaches_crest":
/// a yielded particle started within 1.5 dp of the crest height; "overtopping": free water (not
/// pore water) beyond the crest's landside edge (+x) in the upper half of the soil's height.
#[derive(Clone, Debug, Default)]
pub struct Events {
    pub log: Vec<serde_json::Value>,
    /// Initial height of the highest soil particle [m] (the crest), and the largest x of the
    /// soil particles within 1.5 dp of it (the crest's landside edge; levees face +x).
    crest0: f64,
    crest_x: f64,
    /// Initial height of the lowest soil particle [m].
    base0: f64,
}

impl Events {
    pub fn new(scene: &Scene) -> Self {
        let v = scene.dim as usize - 1;
        let soil: Vec<usize> = (0..scene.n())
            .filter(|&i| scene.phase_of(i) == PHASE_SOIL)
            .collect();
        let crest0 = soil
            .iter()
            .map(|&i| scene.pos[i][v])
            .fold(f64::NEG_INFINITY, f64::max);
        let crest_x = soil
            .iter()
            .filter(|&&i| scene.pos[i][v] >= crest0 - 1.5 * scene.spacing)
            .map(|&i| scene.pos[i][0])
            .fold(f64::NEG_INFINITY, f64::max);
        let base0 = soil
            .iter()
            .map(|&i| scene.pos[i][v])
            .fold(f64::INFINITY, f64::min);
        Events {
            log: vec![],
            crest0,
            crest_x,
            base0,
        }
    }

    fn happened(&self, kind: &str) -> bool {
        self.log.iter().any(|e| e["kind"] == kind)
    }

    /// The crest height now: the highest active soil particle [m].
    pub fn crest(&self, f: &HostFrame, dim: usize) -> f64 {
        (0..f.x.len())
            .filter(|&i| f.active[i] == 1 && f.phase[i] as u32 == PHASE_SOIL)
            .map(|i| f.x[i][dim - 1])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Record what this frame shows for the first time.
    pub fn observe(&mut self, scene: &Scene, f: &HostFrame) {
        let dim = scene.dim as usize;
        let v = dim - 1;
        let dp = scene.spacing;
        let yielded: Vec<usize> = (0..f.x.len())
            .filter(|&i| {
                f.active[i] == 1 && f.phase[i] as u32 == PHASE_SOIL && f.eps_p[i] > YIELD_STRAIN
            })
            .collect();
        let at = |i: usize| f.x[i][..dim].to_vec();
        if !yielded.is_empty() && !self.happened("first_yield") {
            let i = *yielded
                .iter()
                .max_by(|a, b| f.eps_p[**a].total_cmp(&f.eps_p[**b]))
                .unwrap();
            self.log.push(json!({"kind": "first_yield", "time": f.time, "particles": yielded.len(), "x": at(i), "initial_x": scene.pos[i][..dim].to_vec()}));
        }
        if !self.happened("yield_reaches_crest") {
            if let Some(&i) = yielded
                .iter()
                .find(|&&i| scene.pos[i][v] >= self.crest0 - 1.5 * dp)
            {
                self.log.push(json!({"kind": "yield_reaches_crest", "time": f.time, "x": at(i), "initial_x": scene.pos[i][..dim].to_vec()}));
            }
        }
        if !self.happened("overtopping") {
            let over = (0..f.x.len()).find(|&i| {
                f.active[i] == 1
                    && f.phase[i] as u32 == PHASE_WATER
                    && f.porosity[i] >= PORE_WATER_POROSITY
                    && f.x[i][0] > self.crest_x + dp
                    && f.x[i][v] > 0.5 * (self.base0 + self.crest0)
            });
            if let Some(i) = over {
                self.log
                    .push(json!({"kind": "overtopping", "time": f.time, "x": at(i)}));
            }
        }
    }
}
