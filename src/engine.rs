//! The interface between the driver and the two engines (CPU reference, GPU).

use crate::case::Scene;
use crate::effects::Pass;
use crate::model::{Clock, Constants};

/// Everything an engine holds, as f32 arrays in the engine's internal (cell-sorted) order. Used
/// by `sanso check` to compare the engines stage by stage and to start both from one state.
/// Field meanings follow the GPU buffers (see `shaders/shared/params.wgsl`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    /// xyz position relative to the grid origin [m], w mass [kg].
    pub pos: Vec<[f32; 4]>,
    /// xyz velocity [m/s], w density [kg/m³].
    pub vel: Vec<[f32; 4]>,
    /// x particle id, y material index | INACTIVE.
    pub info: Vec<[u32; 2]>,
    /// xyz acceleration [m/s²], w unused; walls: xyz the soil's ghost velocity [m/s]
    /// (`soil_walls`; a wall does not move).
    pub acc: Vec<[f32; 4]>,
    /// Fluid: x pressure [Pa], y the density's rate over the last step [kg/(m³ s)], which the
    /// next density loop's walls extrapolate with (`cpu::fluid::fluid_pressure`). Walls: x the
    /// extrapolated fluid pressure [Pa], yzw the fluid's ghost velocity [m/s]. Soil: xyz the artificial stress R/ρ² terms [m²/s²] (2-D: xx, yy, xy;
    /// 3-D: xx, yy, zz).
    pub pres: Vec<[f32; 4]>,
    /// Soil: (σ_xx, σ_yy, σ_zz, σ_xy) [Pa], tension positive; walls: the extrapolated stress.
    pub stress_a: Vec<[f32; 4]>,
    /// Soil: (σ_yz, σ_zx [Pa], accumulated plastic strain ε_p [-], ρ_new [kg/m³]); walls: the
    /// extrapolated (σ_yz, σ_zx, 0, ρ).
    pub stress_b: Vec<[f32; 4]>,
    /// Porosity seen by each particle [-] (coupled scenes: fluid φ from the soil around it,
    /// soil 1 − ρ̄/ρ_g; otherwise 1).
    pub porosity: Vec<f32>,
    /// Water saturation S_w = Σ_water V W / Σ_fluid V W of fluid and soil particles [-] (air and
    /// soil together; otherwise 1). The drag reads it at the step's start.
    pub saturation: Vec<f32>,
    /// Accelerations the kicks apply, with the drag integrated over the half step [m/s²]
    /// (coupled scenes).
    pub acc_eff: Vec<[f32; 4]>,
    /// The other layer around each particle as a step's second drag leaves it for the next
    /// step's first (coupled scenes, `cpu::coupling::DragSums`): (v̄_o after the kick [m/s],
    /// ρ̄_o [kg/m³], −1 fixed, 0 none), (ā_o [m/s²], K̄ [kg/(m³ s)]), (normal into the soil,
    /// share of the drag along its surface).
    pub drag_velocity: Vec<[f32; 4]>,
    pub drag_acceleration: Vec<[f32; 4]>,
    pub drag_surface: Vec<[f32; 4]>,
    /// Kahan compensation of the fluid density [kg/m³] (coupled scenes).
    pub rho_lo: Vec<f32>,
    /// Fluid particles: the renormalised gradient of the true density [kg/m⁴] (xyz; w = 1) for
    /// the density loop, from the last step's `fluid_forces` (`cpu::fluid::gradient_in_forces`).
    pub density_gradient: Vec<[f32; 4]>,
    /// Density after this step's continuity update [kg/m³] (fluid_density → kick).
    pub rho_new: Vec<f32>,
    /// Per-particle time-step candidate [s].
    pub dt_cand: Vec<f32>,
    pub cell_of: Vec<u32>,
    pub cell_count: Vec<u32>,
    /// Fluid and soil particles of each cell (`n_cells + 1` entries, the sentinel's 0): a
    /// wall's loops skip the cells that hold none.
    pub cell_mobile: Vec<u32>,
    pub cell_start: Vec<u32>,
    pub block_sums: Vec<u32>,
    pub sorted: Vec<u32>,
    pub clock: Clock,
    /// Whether the step's dispatches are armed (false once the frame is done or failed).
    pub armed: bool,
}

/// What the driver reads at the end of a frame (one host round trip on the GPU).
#[derive(Clone, Debug)]
pub struct FrameData {
    pub clock: Clock,
    pub pos: Vec<[f32; 4]>,
    pub vel: Vec<[f32; 4]>,
    pub info: Vec<[u32; 2]>,
    pub pres: Vec<[f32; 4]>,
    /// Accelerations of the last force evaluation, without the drag (the next step's first
    /// pass, `drag` in coupled scenes, rebuilds `acc_eff` from them; otherwise the first kick
    /// uses them): with pos, vel, info and clock, the complete state between frames.
    pub acc: Vec<[f32; 4]>,
    /// Soil stress (see [`Snapshot::stress_a`]); empty-sized scenes without soil carry zeros.
    pub stress_a: Vec<[f32; 4]>,
    pub stress_b: Vec<[f32; 4]>,
    /// Porosity seen by each particle (see [`Snapshot::porosity`]).
    pub porosity: Vec<f32>,
    /// Water saturation (see [`Snapshot::saturation`]; part of the exact state).
    pub saturation: Vec<f32>,
    /// Kahan compensation of the fluid density (coupled scenes; part of the exact state).
    pub rho_lo: Vec<f32>,
    /// The density gradient the last force loop gathered (see [`Snapshot::density_gradient`];
    /// part of the exact state where `Carried::GradientInForces`, zeros elsewhere).
    pub density_gradient: Vec<[f32; 4]>,
}

/// A per-particle field of the exact state between frames: what [`FrameData`] carries, each
/// engine's checkpoint saves and restores, and (where `slot`) [`Engine::write_slots`] writes for
/// the particles the host's controls change. A new field of that state is one entry of
/// [`STATE_FIELDS`] and one arm of each accessor (`FrameData::field_bytes`, the engines').
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    Pos,
    Vel,
    Info,
    Acc,
    Pres,
    StressA,
    StressB,
    Porosity,
    Saturation,
    RhoLo,
    DensityGradient,
}

/// The scenes in which the GPU engine carries a field (elsewhere its buffer is a stub; the CPU
/// engine holds every field).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Carried {
    Always,
    Soil,
    /// Soil and water or air together (porous coupling).
    Coupled,
    /// Air and soil together (partial saturation).
    Unsaturated,
    /// Scenes whose force loop gathers the next step's density gradient (Antuono's δ-SPH:
    /// `cpu::fluid::gradient_in_forces`).
    GradientInForces,
}

/// One field's declaration.
#[derive(Clone, Copy, Debug)]
pub struct FieldDecl {
    pub field: Field,
    /// Its checkpoint section.
    pub name: &'static str,
    /// 4-byte components per particle: 4 (vec4), 2 (the info pair of u32), 1 (a scalar).
    pub components: usize,
    pub carried: Carried,
    /// Set by the host's controls (the reservoir's fill, the vent) and written by `write_slots`.
    pub slot: bool,
}

/// The exact per-particle state between frames (with the clock, which each engine saves in its
/// own sections). The frame's grid is rebuilt from it (see [`Engine::write_slots`]); the
/// drag-integrated accelerations of coupled scenes are rebuilt by the step's first pass.
pub const STATE_FIELDS: [FieldDecl; 11] = {
    use Carried::*;
    use Field::*;
    const fn f(
        field: Field,
        name: &'static str,
        components: usize,
        carried: Carried,
        slot: bool,
    ) -> FieldDecl {
        FieldDecl {
            field,
            name,
            components,
            carried,
            slot,
        }
    }
    [
        f(Pos, "pos", 4, Always, true),
        f(Vel, "vel", 4, Always, true),
        f(Info, "info", 2, Always, true),
        f(Acc, "acc", 4, Always, true),
        f(Pres, "pres", 4, Always, true),
        f(StressA, "stress_a", 4, Soil, false),
        f(StressB, "stress_b", 4, Soil, false),
        // The step's first pass (drag) reads the last step's porosity and saturation.
        f(Porosity, "porosity", 1, Coupled, true),
        f(Saturation, "saturation", 1, Unsaturated, true),
        f(RhoLo, "rho_lo", 1, Coupled, true),
        // The first density loop reads the last force loop's gradient; a slot the host fills
        // keeps the inactive particle's zero gradient, as in the run that continues.
        f(
            DensityGradient,
            "density_gradient",
            4,
            GradientInForces,
            false,
        ),
    ]
};

/// `$body` with `$v` bound to the vector of state field `$f` of `$state` (`ref`: shared, `mut`:
/// mutable): the one map from [`Field`] to the field names that [`FrameData`] and the CPU
/// engine's state share.
macro_rules! with_state_field {
    (@arms $f:expr, $v:ident, $body:expr, $($variant:ident => $place:expr),*) => {
        match $f {
            $($crate::engine::Field::$variant => {
                let $v = $place;
                $body
            })*
        }
    };
    (ref $state:expr, $f:expr, |$v:ident| $body:expr) => {
        with_state_field!(@arms $f, $v, $body,
            Pos => &$state.pos, Vel => &$state.vel, Info => &$state.info, Acc => &$state.acc,
            Pres => &$state.pres, StressA => &$state.stress_a, StressB => &$state.stress_b,
            Porosity => &$state.porosity, Saturation => &$state.saturation,
            RhoLo => &$state.rho_lo, DensityGradient => &$state.density_gradient)
    };
    (mut $state:expr, $f:expr, |$v:ident| $body:expr) => {
        with_state_field!(@arms $f, $v, $body,
            Pos => &mut $state.pos, Vel => &mut $state.vel, Info => &mut $state.info,
            Acc => &mut $state.acc, Pres => &mut $state.pres, StressA => &mut $state.stress_a,
            StressB => &mut $state.stress_b, Porosity => &mut $state.porosity,
            Saturation => &mut $state.saturation, RhoLo => &mut $state.rho_lo,
            DensityGradient => &mut $state.density_gradient)
    };
}
pub(crate) use with_state_field;

impl FrameData {
    /// A field's values as bytes (f32 or u32, `components` per particle).
    pub fn field_bytes(&self, f: Field) -> &[u8] {
        with_state_field!(ref self, f, |v| bytemuck::cast_slice(v))
    }
}

/// A checkpoint: named byte sections behind a magic and the engine's name, so that a resume on
/// another engine or precision is refused rather than silently inexact.
pub struct Checkpoint {
    pub engine: String,
    pub sections: Vec<(String, Vec<u8>)>,
}

const CHECKPOINT_MAGIC: &[u8; 8] = b"SANSOCK1";

/// A checkpoint section of host-side numbers (the reservoir's, the vent's, the frame tag):
/// f64 little-endian.
pub fn f64s_to_section(vals: &[f64]) -> Vec<u8> {
    vals.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The numbers of a section written by [`f64s_to_section`].
pub fn f64s_from_section(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

impl Checkpoint {
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = CHECKPOINT_MAGIC.to_vec();
        let put = |out: &mut Vec<u8>, b: &[u8]| {
            out.extend_from_slice(&(b.len() as u64).to_le_bytes());
            out.extend_from_slice(b);
        };
        put(&mut out, self.engine.as_bytes());
        out.extend_from_slice(&(self.sections.len() as u64).to_le_bytes());
        for (name, bytes) in &self.sections {
            put(&mut out, name.as_bytes());
            put(&mut out, bytes);
        }
        out
    }

    pub fn from_bytes(b: &[u8]) -> anyhow::Result<Self> {
        use anyhow::{bail, Context};
        if b.len() < 8 || &b[..8] != CHECKPOINT_MAGIC {
            bail!("not a sanso checkpoint");
        }
        let mut at = 8usize;
        let mut take = |n: usize| -> anyhow::Result<&[u8]> {
            let s = b.get(at..at + n).context("truncated checkpoint")?;
            at += n;
            Ok(s)
        };
        let len = |x: &[u8]| u64::from_le_bytes(x.try_into().unwrap()) as usize;
        let n = len(take(8)?);
        let engine = String::from_utf8(take(n)?.to_vec())?;
        let count = len(take(8)?);
        let mut sections = vec![];
        for _ in 0..count {
            let n = len(take(8)?);
            let name = String::from_utf8(take(n)?.to_vec())?;
            let n = len(take(8)?);
            sections.push((name, take(n)?.to_vec()));
        }
        Ok(Checkpoint { engine, sections })
    }

    pub fn section(&self, name: &str) -> anyhow::Result<&[u8]> {
        self.sections
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, b)| b.as_slice())
            .ok_or_else(|| anyhow::anyhow!("checkpoint lacks {name}"))
    }
}

pub trait Engine {
    /// "cpu-f64", "gpu: llvmpipe (Vulkan)", …
    fn describe(&self) -> String;
    /// Run one frame of simulated length `interval` [s] (from the current state, which must be
    /// primed) until its end or the watchdog fires, and read the state back.
    fn run_frame(&mut self, interval: f64) -> anyhow::Result<FrameData>;
    /// Compute accelerations and the first time step of the initial state (no time advances).
    fn prime(&mut self) -> anyhow::Result<Clock>;
    /// Host round trips (GPU → host reads) so far.
    fn readbacks(&self) -> u64;
    /// Run a single stage on the current state (for stage-by-stage checks).
    fn run_stage(&mut self, pass: Pass) -> anyhow::Result<()>;
    fn snapshot(&mut self) -> anyhow::Result<Snapshot>;
    fn load_snapshot(&mut self, s: &Snapshot) -> anyhow::Result<()>;
    /// Arm a frame of length `interval` (the `frame_begin` stage with its host-set target).
    fn set_frame_target(&mut self, interval: f64) -> anyhow::Result<()>;
    /// The exact state after a frame (`last` is that frame's data, which on the GPU already
    /// holds everything: no extra readback).
    fn save_state(&mut self, last: &FrameData) -> anyhow::Result<Checkpoint>;
    /// Continue from a checkpoint of the same engine and precision.
    fn restore_state(&mut self, c: &Checkpoint) -> anyhow::Result<()>;
    /// Overwrite the particles at buffer positions `slots` (the engine's sorted order, as in
    /// `d`) with their pos, vel, info, acc, pres, porosity, saturation and density compensation
    /// from `d`, between frames (the reservoir's newly filled particles, the vent's). The next
    /// frame of a coupled scene rebuilds the neighbour grid first (its first pass walks
    /// neighbours), as a resume does: after this call the engine holds exactly what
    /// [`Engine::save_state`] saves and [`Engine::restore_state`] restores.
    fn write_slots(&mut self, d: &FrameData, slots: &[usize]) -> anyhow::Result<()>;
    /// Between frames, take the constants and the passes of `scene`, a stage of the scene the
    /// engine was built for: the same particles and fields, with the skeleton held or
    /// released, the conductivities scaled, another gravity (see `crate::stages`). The state
    /// is kept as it is.
    fn set_scene(&mut self, scene: &Scene) -> anyhow::Result<()>;
    /// The stop request this engine polls between steps (`run_frame` then returns the state
    /// reached, its clock short of the frame's end). An engine starts with one never made.
    fn set_cancel(&mut self, cancel: crate::cancel::Cancel);
}

/// Why `next` cannot be a stage of a scene whose constants are `now`: the buffers and the
/// fields each engine holds follow from these, and the GPU's pipelines are compiled for them
/// (`gpu::scene_constants`), so a stage must not change them.
pub fn stage_compatible(now: &Constants, next: &Constants) -> anyhow::Result<()> {
    anyhow::ensure!(
        now.n_particles == next.n_particles
            && now.coupled == next.coupled
            && now.unsaturated == next.unsaturated
            && now.density_gradient == next.density_gradient
            && now.renormalised_continuity == next.renormalised_continuity
            && now.summation_density == next.summation_density
            && now.grid_dims == next.grid_dims
            && now.materials.len() == next.materials.len(),
        "a stage changed the scene's particles or fields (only the skeleton, the conductivities and gravity may change)"
    );
    Ok(())
}

/// `slots` (sorted) as runs of consecutive positions, [start, end).
pub fn slot_runs(slots: &[usize]) -> Vec<(usize, usize)> {
    let mut runs: Vec<(usize, usize)> = vec![];
    for &k in slots {
        match runs.last_mut() {
            Some(r) if r.1 == k => r.1 = k + 1,
            _ => runs.push((k, k + 1)),
        }
    }
    runs
}
