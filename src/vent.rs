//! The atmosphere vent: pore air that leaves the soil joins an atmosphere at p = 0 that is not
//! simulated (an air material's `vent = true`). Host-side and once per frame, like the
//! reservoir, so the engines keep their single round trip per frame.
//!
//! Why: without an atmosphere a particle of pore air pushed out through the soil's surface is
//! in vacuum, where nothing holds it up; it falls back onto the surface and lies there as a
//! film that the next air must push through. A simulated atmosphere over a levee costs most of
//! the particles and, at the air's sound speed, most of the time steps, and its own top
//! surface against vacuum is the least stable part of such a scene (docs/experiments/
//! levee_dry_air_2d.toml). The atmosphere's pressure is the pores' reference, p = 0, so an air
//! particle outside the soil has no further effect on the soil's water and air.

use crate::case::Scene;
use crate::engine::FrameData;
use crate::model::INACTIVE;

/// What the vent has done so far (saved in the checkpoint, so a resumed run counts alike).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VentState {
    /// Air particles deactivated by the vent.
    pub vented: usize,
    /// Time of the first frame that vented air [s].
    pub first_at: Option<f64>,
}

impl VentState {
    /// The checkpoint section: vented, first flag, first time.
    pub fn to_bytes(&self) -> Vec<u8> {
        let vals = [
            self.vented as f64,
            self.first_at.is_some() as u8 as f64,
            self.first_at.unwrap_or(0.0),
        ];
        crate::engine::f64s_to_section(&vals)
    }

    pub fn from_bytes(b: &[u8]) -> anyhow::Result<Self> {
        let v = crate::engine::f64s_from_section(b);
        anyhow::ensure!(v.len() == 3, "malformed checkpoint vent section");
        Ok(VentState {
            vented: v[0] as usize,
            first_at: (v[1] != 0.0).then_some(v[2]),
        })
    }
}

/// Whether the scene vents pore air (some air material has `vent = true`).
pub fn scene_vents(scene: &Scene) -> bool {
    scene.case.materials.values().any(|m| m.vent)
}

/// The porosity above which a venting air particle counts as out of the soil: (1 + n)/2 with n
/// the scene's least soil porosity, i.e. the soil presence χ below one half (φ = 1 − χ (1 − n)).
pub fn vent_porosity(scene: &Scene) -> f64 {
    let n = scene
        .case
        .materials
        .values()
        .filter(|m| m.phase == crate::case::schema::PhaseName::Soil)
        .filter_map(crate::case::soil_porosity)
        .fold(1.0_f64, f64::min);
    0.5 * (1.0 + n)
}

/// Deactivate the venting air that has left the soil: φ above [`vent_porosity`]. Edits `d` (the
/// state after the frame) and returns the changed slots, which the caller writes into the engine.
pub fn vent_pore_air(scene: &Scene, st: &mut VentState, d: &mut FrameData, t: f64) -> Vec<usize> {
    let venting: Vec<bool> = scene
        .materials
        .iter()
        .map(|m| scene.case.materials.get(&m.name).is_some_and(|c| c.vent))
        .collect();
    let out_of_soil = vent_porosity(scene);
    let mut changed = vec![];
    for k in 0..d.info.len() {
        let flags = d.info[k][1];
        if flags & INACTIVE != 0 || !venting[crate::model::material_index(flags)] {
            continue;
        }
        if (d.porosity[k] as f64) > out_of_soil {
            d.info[k][1] |= INACTIVE;
            d.vel[k] = [0.0, 0.0, 0.0, d.vel[k][3]];
            changed.push(k);
        }
    }
    if !changed.is_empty() {
        st.vented += changed.len();
        st.first_at.get_or_insert(t);
    }
    changed
}
