//! The atmosphere vent: pore air that leaves the soil joins an atmosphere at p = 0 that is not
//! simulated (an air material's `vent = true`). Host-side and once per control period, like the
//! reservoir.
//!
//! Why: without an atmosphere a particle of pore air pushed out through the soil's surface is
//! in vacuum, where nothing holds it up; it falls back onto the surface and lies there as a
//! film that the next air must push through. A simulated atmosphere over a levee costs most of
//! the particles and, at the air's sound speed, most of the time steps, and its own top
//! surface against vacuum is the least stable part of such a scene (docs/VERIFICATION.md,
//! "Tried and not taken"). The atmosphere's pressure is the pores' reference, p = 0, so an air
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
///
/// The fluid particles beside the vented air keep their true density ρ̄/φ, hence their
/// pressure: the vented air leaves their kernels' free fluid, so the soil presence χ they see
/// rises and φ falls, and their partial density ρ̄ (a continuity variable, blind to neighbours
/// vanishing) is scaled by φ_after/φ_before. Without it a pore-air particle at the surface
/// whose vented neighbours had held its φ at 0.62 read ρ̄/φ = 1.53 ρ0 in the next step, the
/// watchdog (`cases/levee_dry_air_2d.toml` at 0.45 s, dp = 0.01).
pub fn vent_pore_air(scene: &Scene, st: &mut VentState, d: &mut FrameData, t: f64) -> Vec<usize> {
    let venting: Vec<bool> = scene
        .materials
        .iter()
        .map(|m| scene.case.materials.get(&m.name).is_some_and(|c| c.vent))
        .collect();
    let out_of_soil = vent_porosity(scene);
    let vented: Vec<usize> = (0..d.info.len())
        .filter(|&k| {
            let flags = d.info[k][1];
            flags & INACTIVE == 0
                && venting[crate::model::material_index(flags)]
                && (d.porosity[k] as f64) > out_of_soil
        })
        .collect();
    if vented.is_empty() {
        return vec![];
    }
    let mut changed = keep_true_density_beside(scene, d, &vented);
    for &k in &vented {
        d.info[k][1] |= INACTIVE;
        d.vel[k] = [0.0, 0.0, 0.0, d.vel[k][3]];
    }
    st.vented += vented.len();
    st.first_at.get_or_insert(t);
    changed.extend(vented);
    // A density set anew starts without compensation.
    for &k in &changed {
        d.rho_lo[k] = 0.0;
    }
    changed
}

/// Most passes of the fixed point in [`keep_true_density_beside`].
const VENT_ITERATIONS: usize = 8;

/// Give each active fluid particle within a kernel support of the `leaving` ones the partial
/// density ρ̄ = ρ_true φ of the porosity it will see without them, ρ_true = ρ̄/φ its true density
/// now (φ by the sums of `cpu::coupling::fluid_porosity`, in f64). Returns the particles changed.
fn keep_true_density_beside(scene: &Scene, d: &mut FrameData, leaving: &[usize]) -> Vec<usize> {
    let domain = crate::case::BoxShape {
        min: scene.case.domain.min.clone(),
        max: scene.case.domain.max.clone(),
    };
    let Some(near) = crate::reservoir::NearZone::new(scene, d, &domain) else {
        return vec![];
    };
    let gone: std::collections::BTreeSet<usize> = leaving.iter().copied().collect();
    let support = crate::kernel::Kernel::<f64>::new(scene.kernel, scene.dim, scene.h).support();
    let mut beside = std::collections::BTreeSet::new();
    for &k in leaving {
        let w = near.absolute(scene, d, k);
        near.for_each_within(scene, d, &w, support, |j, _| {
            let phase = scene.materials[crate::model::material_index(d.info[j][1])].phase;
            if !gone.contains(&j) && crate::physics::is_fluid(phase) {
                beside.insert(j);
            }
        });
    }
    let beside: Vec<usize> = beside.into_iter().collect();
    let porosity = |d: &FrameData, j: usize, left_out: &dyn Fn(usize) -> bool| {
        let w = near.absolute(scene, d, j);
        crate::reservoir::porosity_without(scene, d, &near, &w, 0.0, left_out)
    };
    // The true density each keeps: its partial density over the porosity it sees now.
    let rho_true: Vec<f64> = beside
        .iter()
        .map(|&j| d.vel[j][3] as f64 / porosity(d, j, &|_| false))
        .collect();
    // ρ̄_j = ρ_true,j φ_j(ρ̄): φ_j counts its neighbours' volumes m/ρ̄, so iterate to the fixed
    // point (a smaller ρ̄ is a larger volume, more free fluid, a smaller χ: it converges).
    for _ in 0..VENT_ITERATIONS {
        let next: Vec<f64> = beside
            .iter()
            .zip(&rho_true)
            .map(|(&j, &rt)| rt * porosity(d, j, &|k| gone.contains(&k)))
            .collect();
        let mut change: f64 = 0.0;
        for (&j, &rho) in beside.iter().zip(&next) {
            change = change.max((rho / d.vel[j][3] as f64 - 1.0).abs());
            d.vel[j][3] = rho as f32;
            // A density set anew has no rate (`cpu::fluid::fluid_pressure`'s pres.y).
            d.pres[j][1] = 0.0;
        }
        if change < 1e-6 {
            break;
        }
    }
    beside
}
