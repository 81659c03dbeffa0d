//! A frame on the host: the engines' state in particle-id order and world coordinates, what is
//! derived from it for probes, and its writers (`.npy` folders, VTK, pictures).

use crate::case::Scene;
use crate::engine::FrameData;
use crate::model::INACTIVE;
use crate::output::{self, picture};
use crate::physics::{PHASE_SOIL, PHASE_WALL};
use anyhow::{Context, Result};
use std::path::Path;

/// A frame in particle-id order and world coordinates.
#[derive(Clone, Debug)]
pub struct HostFrame {
    pub time: f64,
    pub step: u32,
    pub x: Vec<[f64; 3]>,
    pub v: Vec<[f32; 3]>,
    pub rho: Vec<f32>,
    pub p: Vec<f32>,
    pub phase: Vec<u8>,
    pub active: Vec<u8>,
    /// Stress [Pa], tension positive, [xx, yy, zz, xy, yz, zx] (soil: the effective stress; walls:
    /// the stress extrapolated from the soil; fluids: zero). In 2-D plane strain zz is the
    /// out-of-plane stress.
    pub stress: Vec<[f32; 6]>,
    /// Accumulated equivalent plastic strain [-] (soil).
    pub eps_p: Vec<f32>,
    /// Porosity [-]: what each water particle sees (1 in free water), the soil's own n.
    pub porosity: Vec<f32>,
    /// Water saturation S_w [-] of fluid and soil particles where air shares the soil (the
    /// water's share of the pore fluid around each particle); 1 otherwise, walls 0.
    pub saturation: Vec<f32>,
}

impl HostFrame {
    pub fn from_engine(scene: &Scene, d: &FrameData, time: f64) -> Self {
        let n = scene.n();
        let o = scene.grid_origin;
        let mut f = HostFrame {
            time,
            step: d.clock.step,
            x: vec![[0.0; 3]; n],
            v: vec![[0.0; 3]; n],
            rho: vec![0.0; n],
            p: vec![0.0; n],
            phase: vec![0; n],
            active: vec![0; n],
            stress: vec![[0.0; 6]; n],
            eps_p: vec![0.0; n],
            porosity: vec![1.0; n],
            saturation: vec![1.0; n],
        };
        for k in 0..n {
            let id = d.info[k][0] as usize;
            let q = d.pos[k];
            f.x[id] = [o[0] + q[0] as f64, o[1] + q[1] as f64, o[2] + q[2] as f64];
            // Walls never move; a free-slip wall's vel.xyz holds the fluid's velocity along it
            // (cpu::fluid::continuity_wall_velocity), not its own.
            f.v[id] = if crate::model::phase_bits(d.info[k][1]) == PHASE_WALL {
                [0.0; 3]
            } else {
                [d.vel[k][0], d.vel[k][1], d.vel[k][2]]
            };
            f.rho[id] = d.vel[k][3];
            f.p[id] = d.pres[k][0];
            let mat = crate::model::material_index(d.info[k][1]);
            f.phase[id] = scene.materials[mat].phase as u8;
            f.active[id] = (d.info[k][1] & INACTIVE == 0) as u8;
            let phase = f.phase[id] as u32;
            if phase == PHASE_SOIL || phase == PHASE_WALL {
                let (a, b) = (d.stress_a[k], d.stress_b[k]);
                f.stress[id] = [a[0], a[1], a[2], a[3], b[0], b[1]];
            }
            if phase == PHASE_SOIL {
                f.eps_p[id] = d.stress_b[k][2];
            }
            f.porosity[id] = if phase == PHASE_WALL {
                0.0
            } else {
                d.porosity[k]
            };
            f.saturation[id] = if phase == PHASE_WALL {
                0.0
            } else {
                d.saturation[k]
            };
        }
        f
    }

    /// First particle (by id) with a non-finite field, and which field.
    pub fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        for i in 0..self.x.len() {
            if !self.x[i].iter().all(|c| c.is_finite()) {
                return Some((i, "x"));
            }
            if !self.v[i].iter().all(|c| c.is_finite()) {
                return Some((i, "v"));
            }
            if !self.rho[i].is_finite() {
                return Some((i, "rho"));
            }
            if !self.p[i].is_finite() {
                return Some((i, "p"));
            }
        }
        None
    }

    /// Particles that have left the domain.
    pub fn deactivated(&self) -> usize {
        self.active.iter().filter(|a| **a == 0).count()
    }

    pub fn speed(&self, i: usize) -> f32 {
        let v = self.v[i];
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    }
}

/// The value of a front probe: the largest (or smallest) coordinate along `axis` of the active
/// particles of `phase`.
pub fn front(frame: &HostFrame, phase: u8, axis: usize, max: bool) -> Option<f64> {
    let it = (0..frame.x.len())
        .filter(|&i| frame.active[i] == 1 && frame.phase[i] == phase)
        .map(|i| frame.x[i][axis]);
    if max {
        it.fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
    } else {
        it.fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.min(x))))
    }
}

pub(crate) fn phase_code(p: crate::case::PhaseName) -> u8 {
    use crate::physics::{PHASE_AIR, PHASE_SOIL, PHASE_WATER};
    (match p {
        crate::case::PhaseName::Water => PHASE_WATER,
        crate::case::PhaseName::Air => PHASE_AIR,
        crate::case::PhaseName::Soil => PHASE_SOIL,
    }) as u8
}

/// Write a frame folder `frames/NNNNNN/` atomically (built under a temporary name, then renamed).
pub fn write_frame(out: &Path, index: usize, scene: &Scene, f: &HostFrame) -> Result<()> {
    let dim = scene.dim as usize;
    let n = scene.n() as u64;
    let frames = out.join("frames");
    let dir = frames.join(format!("{index:06}"));
    let tmp = frames.join(format!(".{index:06}.tmp"));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp)?;
    }
    std::fs::create_dir_all(&tmp)?;
    let x: Vec<f32> =
        f.x.iter()
            .flat_map(|p| p[..dim].iter().map(|c| *c as f32).collect::<Vec<_>>())
            .collect();
    let v: Vec<f32> = f.v.iter().flat_map(|p| p[..dim].to_vec()).collect();
    output::write_npy(&tmp.join("x.npy"), &[n, dim as u64], &x)?;
    output::write_npy(&tmp.join("v.npy"), &[n, dim as u64], &v)?;
    output::write_npy(&tmp.join("rho.npy"), &[n], &f.rho)?;
    output::write_npy(&tmp.join("p.npy"), &[n], &f.p)?;
    output::write_npy(&tmp.join("phase.npy"), &[n], &f.phase)?;
    output::write_npy(&tmp.join("active.npy"), &[n], &f.active)?;
    if scene.counts()[PHASE_SOIL as usize] > 0 {
        let st: Vec<f32> = f.stress.iter().flatten().copied().collect();
        output::write_npy(&tmp.join("stress.npy"), &[n, 6], &st)?;
        output::write_npy(&tmp.join("eps_p.npy"), &[n], &f.eps_p)?;
    }
    if crate::effects::has(scene, crate::effects::Effect::PorousCoupling) {
        output::write_npy(&tmp.join("porosity.npy"), &[n], &f.porosity)?;
    }
    if crate::effects::has(scene, crate::effects::Effect::PartialSaturation) {
        output::write_npy(&tmp.join("saturation.npy"), &[n], &f.saturation)?;
    }
    if has_pore_water(scene) {
        let line = crate::derived::phreatic_line(scene, f);
        let flat: Vec<f32> = line.iter().flatten().map(|c| *c as f32).collect();
        output::write_npy(
            &tmp.join("phreatic.npy"),
            &[line.len() as u64, dim as u64],
            &flat,
        )?;
    }
    // Replacing a frame (a resumed run redoes one): move the old one aside first, so that a
    // crash never leaves frame `index` missing.
    let old = frames.join(format!(".{index:06}.old"));
    if dir.exists() {
        if old.exists() {
            std::fs::remove_dir_all(&old)?;
        }
        std::fs::rename(&dir, &old)?;
    }
    std::fs::rename(&tmp, &dir)?;
    if old.exists() {
        std::fs::remove_dir_all(&old)?;
    }
    Ok(())
}

/// The box a 2-D scene's pictures show [m]: the neighbour grid, (x, vertical).
pub fn picture_box(scene: &Scene) -> ([f64; 2], [f64; 2]) {
    let d = scene.dim as usize;
    let lo = [scene.grid_origin[0], scene.grid_origin[d - 1]];
    let hi = [
        lo[0] + scene.grid_extent[0],
        lo[1] + scene.grid_extent[d - 1],
    ];
    (lo, hi)
}

/// Soil and water together: frames carry the phreatic line, pictures draw it.
fn has_pore_water(scene: &Scene) -> bool {
    let c = scene.counts();
    c[PHASE_SOIL as usize] > 0 && c[crate::physics::PHASE_WATER as usize] > 0
}

/// Write a frame as `vtk/NNNNNN.vtu`: the same fields as the `.npy` frames, 3-D points and
/// vectors (z = 0 in 2-D).
pub fn write_vtk_frame(out: &Path, index: usize, f: &HostFrame) -> Result<()> {
    use crate::output::vtk::{write_vtu, Field};
    std::fs::create_dir_all(out.join("vtk"))?;
    let points: Vec<[f32; 3]> =
        f.x.iter()
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect();
    let v: Vec<f32> = f.v.iter().flatten().copied().collect();
    let stress: Vec<f32> = f.stress.iter().flatten().copied().collect();
    let has_soil = f.phase.iter().any(|p| *p as u32 == PHASE_SOIL);
    let has_fluid = f.phase.iter().any(|p| crate::physics::is_fluid(*p as u32));
    let soil_fields = if has_soil {
        let mut v = vec![
            Field::F32 {
                name: "stress",
                components: 6,
                data: &stress,
            },
            Field::F32 {
                name: "eps_p",
                components: 1,
                data: &f.eps_p,
            },
        ];
        if has_fluid {
            // The same fields as porosity.npy and saturation.npy.
            v.push(Field::F32 {
                name: "porosity",
                components: 1,
                data: &f.porosity,
            });
            v.push(Field::F32 {
                name: "saturation",
                components: 1,
                data: &f.saturation,
            });
        }
        v
    } else {
        vec![]
    };
    write_vtu(
        &out.join("vtk").join(format!("{index:06}.vtu")),
        &points,
        &[
            Field::F32 {
                name: "v",
                components: 3,
                data: &v,
            },
            Field::F32 {
                name: "rho",
                components: 1,
                data: &f.rho,
            },
            Field::F32 {
                name: "p",
                components: 1,
                data: &f.p,
            },
            Field::U8 {
                name: "phase",
                data: &f.phase,
            },
            Field::U8 {
                name: "active",
                data: &f.active,
            },
        ]
        .into_iter()
        .chain(soil_fields)
        .collect::<Vec<_>>(),
    )?;
    Ok(())
}

/// Draw a 2-D frame coloured by `field`.
pub fn write_picture(
    path: &Path,
    scene: &Scene,
    f: &HostFrame,
    field: &str,
    arrows: bool,
) -> Result<()> {
    let d = scene.dim as usize;
    let idx: Vec<usize> = (0..f.x.len()).filter(|&i| f.active[i] == 1).collect();
    let points: Vec<[f32; 2]> = idx
        .iter()
        .map(|&i| [f.x[i][0] as f32, f.x[i][d - 1] as f32])
        .collect();
    // Walls are drawn grey (NaN) in every field but "phase", and stay out of the colour range.
    let wall = |i: usize, v: f32| {
        if f.phase[i] as u32 == PHASE_WALL {
            f32::NAN
        } else {
            v
        }
    };
    let (values, units, cmap): (Vec<f32>, &str, picture::Colormap) = match field {
        "p" => (
            idx.iter().map(|&i| wall(i, f.p[i])).collect(),
            "Pa",
            picture::Colormap::Viridis,
        ),
        "rho" => (
            idx.iter().map(|&i| wall(i, f.rho[i])).collect(),
            "kg/m3",
            picture::Colormap::Coolwarm,
        ),
        "speed" => (
            idx.iter().map(|&i| wall(i, f.speed(i))).collect(),
            "m/s",
            picture::Colormap::Viridis,
        ),
        "vx" => (
            idx.iter().map(|&i| wall(i, f.v[i][0])).collect(),
            "m/s",
            picture::Colormap::Coolwarm,
        ),
        "vy" | "vz" => (
            idx.iter().map(|&i| wall(i, f.v[i][d - 1])).collect(),
            "m/s",
            picture::Colormap::Coolwarm,
        ),
        "saturation" => (
            idx.iter()
                .map(|&i| {
                    if f.phase[i] as u32 == PHASE_WALL {
                        f32::NAN
                    } else {
                        f.saturation[i]
                    }
                })
                .collect(),
            "-",
            picture::Colormap::Viridis,
        ),
        "stress_xx" | "stress_yy" | "stress_zz" | "stress_xy" | "mean_stress" | "eps_p" => {
            let soil = |i: usize, v: f32| {
                if f.phase[i] as u32 == PHASE_SOIL {
                    v
                } else {
                    f32::NAN
                }
            };
            let pick = |i: usize| -> f32 {
                let st = &f.stress[i];
                match field {
                    "stress_xx" => st[0],
                    "stress_yy" => st[1],
                    "stress_zz" => st[2],
                    "stress_xy" => st[3],
                    "mean_stress" => (st[0] + st[1] + st[2]) / 3.0,
                    _ => f.eps_p[i],
                }
            };
            (
                idx.iter().map(|&i| soil(i, pick(i))).collect(),
                if field == "eps_p" { "-" } else { "Pa" },
                if field == "eps_p" {
                    picture::Colormap::Viridis
                } else {
                    picture::Colormap::Coolwarm
                },
            )
        }
        _ => (
            idx.iter().map(|&i| f.phase[i] as f32).collect(),
            "",
            picture::Colormap::Phase,
        ),
    };
    let vel: Vec<[f32; 2]> = idx.iter().map(|&i| [f.v[i][0], f.v[i][d - 1]]).collect();
    let lines: Vec<Vec<[f32; 2]>> = has_pore_water(scene)
        .then(|| {
            crate::derived::phreatic_line(scene, f)
                .iter()
                .map(|p| [p[0] as f32, p[1] as f32])
                .collect()
        })
        .into_iter()
        .collect();
    let (lo, hi) = picture_box(scene);
    let title = format!("{}   t = {:.4} s", scene.name, f.time);
    let spec = picture::PictureSpec {
        width_px: scene.case.output.picture_width,
        box_min: lo,
        box_max: hi,
        points: &points,
        values: &values,
        radius_m: 0.65 * scene.spacing,
        field_name: field,
        units,
        title: &title,
        range: None,
        colormap: cmap,
        arrows: if arrows { Some(&vel) } else { None },
        polylines: &lines,
    };
    picture::write_png(&spec, path).with_context(|| format!("writing {}", path.display()))
}
