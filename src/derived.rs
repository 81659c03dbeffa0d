//! Derived outputs of scenes with soil, per frame: the phreatic line (the water table inside the
//! soil), the crest height, and the event log of run.json (first yield, yield reaching the
//! crest, overtopping). Host-side, from the frame the driver already holds.

use crate::case::Scene;
use crate::frames::HostFrame;
use crate::physics::{PHASE_SOIL, PHASE_WATER};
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

/// How the skeleton moves in a frame: the largest speed of an active soil particle [m/s] and
/// its largest displacement from its initial position [m] (run.json's `soil_speed_max` and
/// `soil_displacement_max`): a levee that stands keeps both small, a slide does not.
pub fn soil_motion(scene: &Scene, f: &HostFrame) -> (f32, f64) {
    let (mut speed, mut disp) = (0.0f32, 0.0f64);
    for i in 0..f.x.len() {
        if f.active[i] == 0 || f.phase[i] as u32 != PHASE_SOIL {
            continue;
        }
        speed = speed.max(f.speed(i));
        let d2: f64 = (0..3).map(|a| (f.x[i][a] - scene.pos[i][a]).powi(2)).sum();
        disp = disp.max(d2.sqrt());
    }
    (speed, disp)
}

/// The event log: each event once, when a frame first shows it. "first_yield": a soil particle's
/// ε_p passes [`YIELD_STRAIN`] (the one with the largest ε_p is named); "yield_reaches_crest":
/// a yielded particle started within 1.5 dp of the crest height; "overtopping": water beyond the
/// crest's landside edge (+x), in the upper half of the soil's height, above the soil's initial
/// surface there (outside the levee's outline, so not pore water however thin the overflowing
/// sheet is: a sheet a few spacings thick sees the soil's porosity through the kernel) and a
/// quarter spacing over the highest soil particle of its column now (not the pore water of a
/// slid slope's bulge). The run
/// adds "pore_water_reset" where a stage starts from steady seepage (src/sim.rs).
#[derive(Clone, Debug, Default)]
pub struct Events {
    pub log: Vec<serde_json::Value>,
    /// Initial height of the highest soil particle [m] (the crest), and the largest x of the
    /// soil particles within 1.5 dp of it (the crest's landside edge; levees face +x).
    crest0: f64,
    crest_x: f64,
    /// Initial height of the lowest soil particle [m].
    base0: f64,
    /// Initial soil surface: per lattice column along x, the height of the highest soil
    /// particle [m]; columns beyond the soil are absent.
    surface0: std::collections::BTreeMap<i64, f64>,
}

/// The lattice column along x that holds a point [-].
fn column_of(scene: &Scene, x: f64) -> i64 {
    ((x - scene.case.domain.min[0]) / scene.spacing).floor() as i64
}

/// Per lattice column along x, the height of the highest of `points` in it [m].
fn column_tops<'a>(
    scene: &Scene,
    points: impl Iterator<Item = &'a [f64; 3]>,
) -> std::collections::BTreeMap<i64, f64> {
    let v = scene.dim as usize - 1;
    let mut tops: std::collections::BTreeMap<i64, f64> = Default::default();
    for x in points {
        let e = tops
            .entry(column_of(scene, x[0]))
            .or_insert(f64::NEG_INFINITY);
        *e = e.max(x[v]);
    }
    tops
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
        let surface0 = column_tops(scene, soil.iter().map(|&i| &scene.pos[i]));
        Events {
            log: vec![],
            crest0,
            crest_x,
            base0,
            surface0,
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
            // The soil's surface now, per column: a slid slope bulges over its initial outline,
            // and the pore water in the bulge (a steady-seepage reset fills it) is not overflow.
            let surface_now = column_tops(
                scene,
                (0..f.x.len())
                    .filter(|&i| f.active[i] == 1 && f.phase[i] as u32 == PHASE_SOIL)
                    .map(|i| &f.x[i]),
            );
            let over = (0..f.x.len()).find(|&i| {
                let c = column_of(scene, f.x[i][0]);
                let outline = self.surface0.get(&c).copied().unwrap_or(f64::NEG_INFINITY);
                let now = surface_now.get(&c).copied().unwrap_or(f64::NEG_INFINITY);
                f.active[i] == 1
                    && f.phase[i] as u32 == PHASE_WATER
                    && f.x[i][0] > self.crest_x + dp
                    && f.x[i][v] > 0.5 * (self.base0 + self.crest0)
                    && f.x[i][v] > outline
                    && f.x[i][v] > now + 0.25 * dp
            });
            if let Some(i) = over {
                self.log
                    .push(json!({"kind": "overtopping", "time": f.time, "x": at(i)}));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::{build_scene, load_case};

    /// A frame of the scene as it starts: every particle where it was placed, active (the
    /// reservoir's pool too, parked at the domain's corner), free water's porosity 1.
    fn initial_frame(scene: &Scene) -> HostFrame {
        let n = scene.n();
        HostFrame {
            time: 0.0,
            step: 0,
            x: scene.pos.clone(),
            v: vec![[0.0; 3]; n],
            rho: vec![1000.0; n],
            p: vec![0.0; n],
            phase: (0..n).map(|i| scene.phase_of(i) as u8).collect(),
            active: vec![1; n],
            stress: vec![[0.0; 6]; n],
            eps_p: vec![0.0; n],
            porosity: vec![1.0; n],
            saturation: vec![1.0; n],
        }
    }

    /// The overtopping event fires for river water over the landside slope's surface, however
    /// thin the sheet (it sees the soil's porosity through the kernel), and not for pore water
    /// that seeps landward inside the levee or for the river standing on the riverside.
    #[test]
    fn overtopping_is_water_outside_the_levee_beyond_its_crest() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("cases/levee_overtopping_2d.toml");
        let scene = build_scene(&load_case(&path).unwrap(), &path).unwrap();
        let river = (0..scene.pool_start)
            .find(|&i| scene.phase_of(i) == PHASE_WATER && scene.pos[i][0] < 0.2)
            .unwrap();
        let observed = |at: [f64; 3], porosity: f32| {
            let mut f = initial_frame(&scene);
            f.x[river] = at;
            f.porosity[river] = porosity;
            let mut ev = Events::new(&scene);
            ev.observe(&scene, &f);
            ev.happened("overtopping")
        };
        // Two spacings beyond the crest's landside edge (the last soil within 1.5 dp of the
        // crest's height), over the slope's top particle there.
        let (ev, dp) = (Events::new(&scene), scene.spacing);
        let x = ev.crest_x + 2.0 * dp;
        let top = ev.surface0[&column_of(&scene, x)];
        assert!(!observed(scene.pos[river], 1.0), "the river at rest");
        assert!(
            observed([x, top + 0.5 * dp, 0.0], 1.0),
            "free water over the slope"
        );
        assert!(
            observed([x, top + 0.5 * dp, 0.0], 0.6),
            "a thin sheet over the slope"
        );
        assert!(
            !observed([x, top - 2.0 * dp, 0.0], 0.4),
            "pore water inside the slope"
        );
        assert!(
            !observed([0.9, 0.07, 0.0], 0.4),
            "seepage in the lower half"
        );
        // The slope's top particle in that column pushed a spacing over the outline (a slid
        // slope's bulge), with pore water beside it at its height.
        let bulge = (0..scene.n())
            .filter(|&i| {
                scene.phase_of(i) == PHASE_SOIL
                    && column_of(&scene, scene.pos[i][0]) == column_of(&scene, x)
            })
            .max_by(|&a, &b| scene.pos[a][1].total_cmp(&scene.pos[b][1]))
            .unwrap();
        let mut f = initial_frame(&scene);
        f.x[bulge][1] += dp;
        f.x[river] = [f.x[bulge][0] + 0.2 * dp, f.x[bulge][1], 0.0];
        f.porosity[river] = 0.4;
        let mut ev = Events::new(&scene);
        ev.observe(&scene, &f);
        assert!(
            !ev.happened("overtopping"),
            "pore water in a bulge of the slope"
        );
        f.x[river][1] += 0.5 * dp;
        ev.observe(&scene, &f);
        assert!(ev.happened("overtopping"), "water over the bulge");
        assert!(
            !observed([0.7, 0.16, 0.0], 1.0),
            "water on the crest, not beyond it"
        );
    }
}
