//! The interface between the driver and the two engines (CPU reference, GPU).

use crate::effects::Pass;
use crate::model::Clock;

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
    /// xyz acceleration [m/s²], w unused.
    pub acc: Vec<[f32; 4]>,
    /// x pressure [Pa], yzw the no-slip ghost velocity of wall particles [m/s].
    pub pres: Vec<[f32; 4]>,
    /// Density after this step's continuity update [kg/m³] (fluid_density → kick).
    pub rho_new: Vec<f32>,
    /// Per-particle time-step candidate [s].
    pub dt_cand: Vec<f32>,
    pub cell_of: Vec<u32>,
    pub cell_count: Vec<u32>,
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
}
