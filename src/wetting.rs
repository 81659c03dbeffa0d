//! The wetting of a dry levee (seed fig. 10), from a finished run's frames, at several times:
//! the wetting line (the seed's 浸潤線, the top of the water in the soil, per column) and how far
//! it sags below its chord, and the front (per lattice row, the landward edge of the water in
//! the soil) with its depth into the soil from the riverside slope. A picture of the wetting
//! lines over the last time's particles, and two tables.

use crate::case::Scene;
use crate::output::read_npy;
use anyhow::{bail, Context, Result};
use std::path::Path;

/// A water particle that sees a porosity below this is in the soil [-] (as the phreatic line).
const IN_SOIL: f32 = crate::derived::PORE_WATER_POROSITY;

/// The front at one time: (t [s], per lattice row from the floor up: (z [m], x [m])), and the
/// frame's wetting line, the seed's 浸潤線 (the top of the water in the soil: the phreatic line
/// of `derived::phreatic_line`, per column (x [m], z [m])).
#[derive(Clone, Debug)]
pub struct Front {
    pub time: f64,
    pub rows: Vec<(f64, f64)>,
    pub line: Vec<(f64, f64)>,
}

/// The soil's riverside surface at the start: per lattice row, the smallest x of a soil
/// particle [m] (z [m], x [m]), from the floor up.
pub fn riverside_surface(scene: &Scene) -> Vec<(f64, f64)> {
    let dp = scene.spacing;
    let v = scene.dim as usize - 1;
    let z0 = scene.case.domain.min[v];
    let mut rows: std::collections::BTreeMap<i64, f64> = Default::default();
    for i in 0..scene.n() {
        if scene.phase_of(i) == crate::physics::PHASE_SOIL {
            let k = ((scene.pos[i][v] - z0) / dp).floor() as i64;
            let e = rows.entry(k).or_insert(f64::INFINITY);
            *e = e.min(scene.pos[i][0]);
        }
    }
    rows.into_iter()
        .map(|(k, x)| (z0 + (k as f64 + 0.5) * dp, x))
        .collect()
}

/// How far the front has gone into the soil at height `z` [m]: its x less the riverside
/// surface's at the start (None where the row has no soil).
pub fn depth_into_soil(surface: &[(f64, f64)], z: f64, front_x: f64) -> Option<f64> {
    surface
        .iter()
        .find(|(zs, _)| (zs - z).abs() < 1e-9)
        .map(|(_, xs)| front_x - xs)
}

impl Front {
    /// How far the wetting line sags below its chord inside the soil beyond `x_from` [m] (the
    /// riverside slope's point at the river's level), from the least-squares parabola
    /// z = a + b x + c x² through its points there (the line is noisy by a spacing from column
    /// to column): c L²/4 over the span L. Positive: convex downward, as the seed's fig. 10
    /// shows it.
    pub fn sag_below_chord(&self, x_from: f64) -> Option<f64> {
        let pts: Vec<(f64, f64)> = self.line.iter().copied().filter(|p| p.0 > x_from).collect();
        if pts.len() < 4 {
            return None;
        }
        let n = pts.len() as f64;
        let xm = pts.iter().map(|p| p.0).sum::<f64>() / n;
        // Normal equations of the fit in u = x − x̄: [Σ1 Σu Σu²; Σu Σu² Σu³; Σu² Σu³ Σu⁴].
        let mut m = [[0.0; 3]; 3];
        let mut r = [0.0; 3];
        for &(x, z) in &pts {
            let u = x - xm;
            let pw = [1.0, u, u * u];
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += pw[i] * pw[j];
                }
                r[i] += pw[i] * z;
            }
        }
        let det3 = |m: &[[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d = det3(&m);
        if d.abs() < 1e-30 {
            return None;
        }
        // Cramer's rule for the quadratic coefficient.
        let mut mc = m;
        for i in 0..3 {
            mc[i][2] = r[i];
        }
        let c = det3(&mc) / d;
        let span = pts[pts.len() - 1].0 - pts[0].0;
        Some(c * span * span / 4.0)
    }

    /// The front's reach along the floor [m] (its lowest row).
    pub fn at_floor(&self) -> Option<f64> {
        self.rows.first().map(|r| r.1)
    }
}

/// The front of one frame: per lattice row, the largest x of active water in the soil.
pub fn wetting_front(
    scene: &Scene,
    x: &[[f64; 2]],
    phase: &[u8],
    active: &[u8],
    porosity: &[f32],
    time: f64,
) -> Front {
    let dp = scene.spacing;
    let z0 = scene.case.domain.min[scene.dim as usize - 1];
    let mut rows: std::collections::BTreeMap<i64, f64> = Default::default();
    for i in 0..x.len() {
        let water = phase[i] as u32 == crate::physics::PHASE_WATER;
        if !water || active[i] == 0 || porosity[i] >= IN_SOIL {
            continue;
        }
        let k = ((x[i][1] - z0) / dp).floor() as i64;
        if k < 0 {
            continue; // inside the floor's wall layer: not the front
        }
        let e = rows.entry(k).or_insert(f64::NEG_INFINITY);
        *e = e.max(x[i][0]);
    }
    Front {
        time,
        rows: rows
            .into_iter()
            .map(|(k, xf)| (z0 + (k as f64 + 0.5) * dp, xf))
            .collect(),
        line: vec![],
    }
}

/// What [`wetting_study`] found: the fronts, the soil's riverside surface at the start, and
/// per front the x where the river's level met that surface then (None without a reservoir).
pub struct WettingStudy {
    pub fronts: Vec<Front>,
    pub surface: Vec<(f64, f64)>,
    pub waterline: Vec<Option<f64>>,
}

/// The fronts and wetting lines of the run in `out` at the frames nearest `times` [s], the
/// picture `out/wetting_fronts.png` (the wetting lines) and the tables
/// `out/wetting_fronts.csv` (per row) and `out/wetting_lines.csv` (per column).
pub fn wetting_study(out: &Path, times: &[f64]) -> Result<WettingStudy> {
    let case_path = out.join("case.toml");
    let case = crate::case::load_case(&case_path)?;
    let mut scene = crate::case::build_scene(&case, &case_path)?;
    if scene.dim != 2 {
        bail!(
            "the wetting study draws 2-D runs; {} is {}-D",
            scene.name,
            scene.dim
        );
    }
    let doc: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("run.json")).context("reading run.json")?,
    )?;
    if let Some(name) = doc["case"].as_str() {
        scene.name = name.to_string();
    }
    let frames: Vec<(usize, f64)> = doc["frames"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|f| Some((f["index"].as_u64()? as usize, f["time"].as_f64()?)))
        .collect();
    if frames.is_empty() {
        bail!("{} has no frames", out.display());
    }
    let mut fronts = vec![];
    let mut last = None;
    for &t in times {
        let &(k, tk) = frames
            .iter()
            .min_by(|a, b| (a.1 - t).abs().total_cmp(&(b.1 - t).abs()))
            .unwrap();
        let dir = out.join(format!("frames/{k:06}"));
        let xs: Vec<f32> = read_npy(&dir, "x.npy")?;
        let x: Vec<[f64; 2]> = xs
            .chunks_exact(2)
            .map(|c| [c[0] as f64, c[1] as f64])
            .collect();
        let phase: Vec<u8> = read_npy(&dir, "phase.npy")?;
        let active: Vec<u8> = read_npy(&dir, "active.npy")?;
        let porosity: Vec<f32> = read_npy(&dir, "porosity.npy")?;
        let mut front = wetting_front(&scene, &x, &phase, &active, &porosity, tk);
        let line: Vec<f32> = read_npy(&dir, "phreatic.npy").unwrap_or_default();
        front.line = line
            .chunks_exact(2)
            .map(|c| (c[0] as f64, c[1] as f64))
            .collect();
        fronts.push(front);
        last = Some((x, phase, active, tk));
    }
    let (x, phase, active, t_last) = last.expect("times given");
    // The table: one row per (time, height).
    let surface = riverside_surface(&scene);
    let mut csv = String::from("time_s,z_m,front_x_m,depth_into_soil_m\n");
    for f in &fronts {
        for (z, xf) in &f.rows {
            let depth = depth_into_soil(&surface, *z, *xf)
                .map(|d| format!("{d:.5}"))
                .unwrap_or_default();
            csv.push_str(&format!("{},{z:.5},{xf:.5},{depth}\n", f.time));
        }
    }
    crate::output::write_atomic(&out.join("wetting_fronts.csv"), csv.as_bytes())?;
    let mut csv = String::from("time_s,x_m,z_m\n");
    for f in &fronts {
        for (x, z) in &f.line {
            csv.push_str(&format!("{},{x:.5},{z:.5}\n", f.time));
        }
    }
    crate::output::write_atomic(&out.join("wetting_lines.csv"), csv.as_bytes())?;
    // The picture: the last time's particles by phase, every front dashed.
    let idx: Vec<usize> = (0..x.len()).filter(|&i| active[i] == 1).collect();
    let points: Vec<[f32; 2]> = idx
        .iter()
        .map(|&i| [x[i][0] as f32, x[i][1] as f32])
        .collect();
    let values: Vec<f32> = idx.iter().map(|&i| phase[i] as f32).collect();
    let lines: Vec<Vec<[f32; 2]>> = fronts
        .iter()
        .map(|f| {
            f.rows
                .iter()
                .map(|(z, xf)| [*xf as f32, *z as f32])
                .collect()
        })
        .collect();
    let (lo, hi) = crate::frames::picture_box(&scene);
    let listed: Vec<String> = fronts.iter().map(|f| format!("{:.2}", f.time)).collect();
    let title = format!(
        "{}   wetting lines at t = {} s (particles at {t_last:.2} s)",
        scene.name,
        listed.join(", ")
    );
    let spec = crate::output::picture::PictureSpec {
        width_px: scene.case.output.picture_width,
        box_min: lo,
        box_max: hi,
        points: &points,
        values: &values,
        radius_m: 0.65 * scene.spacing,
        field_name: "phase",
        units: "",
        title: &title,
        range: None,
        colormap: crate::output::picture::Colormap::Phase,
        arrows: None,
        polylines: &lines,
    };
    let png = out.join("wetting_fronts.png");
    crate::output::picture::write_png(&spec, &png)
        .with_context(|| format!("writing {}", png.display()))?;
    // The river's level at a frame's time is its stage's level table (run.json's stages,
    // each with its start).
    let starts: Vec<f64> = doc["stages"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|s| s["start"].as_f64())
        .collect();
    let waterline = fronts
        .iter()
        .map(|f| {
            let stage = starts.iter().rposition(|&t0| t0 <= f.time + 1e-9);
            let staged = stage.map(|i| crate::stages::stage_scene(&scene, i, &starts));
            let case = &staged.as_ref().unwrap_or(&scene).case;
            let h = crate::reservoir::level_at(case.reservoir.as_ref()?, f.time);
            // The highest row of the slope under the river's level.
            surface.iter().rev().find(|r| r.0 <= h).map(|r| r.1)
        })
        .collect();
    Ok(WettingStudy {
        fronts,
        surface,
        waterline,
    })
}
