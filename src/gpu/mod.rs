//! The GPU engine (wgpu + WGSL): adapter, buffers, one pipeline per stage, and the step's
//! dispatch list. Each stage's CPU twin lives in `src/cpu/` under the same name.

pub mod shaders;
pub mod stages;

use crate::case::Scene;
use crate::effects::{step_passes, Pass};
use crate::engine::{Carried, Engine, Field, FrameData, Snapshot, STATE_FIELDS};
use crate::model::{Clock, Constants, SimParams};
use anyhow::{anyhow, bail, Context, Result};
use stages::{Access, Buf, Dispatch};
use std::collections::HashMap;
use wgpu::util::DeviceExt;

/// The environment variable that lets a person skip GPU tests on a machine without any adapter.
pub const SKIP_GPU_TESTS_VAR: &str = "SANSO_SKIP_GPU_TESTS";

/// A wgpu device on a chosen adapter.
pub struct GpuContext {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// Whether timestamp queries are available (for `sanso bench`).
    pub timestamps: bool,
    /// Threads per workgroup of the per-particle and per-cell stages ([`workgroup_size`]); an
    /// engine built on this context compiles and dispatches its stages for it.
    pub workgroup_size: u32,
}

/// The workgroup size for an adapter: `SANSO_WORKGROUP_SIZE` where set (a power of two from 16 to
/// 256 within the adapter's limits), else [`crate::model::WORKGROUP`]. Measured on lavapipe
/// (docs/BENCHMARKS.md): 16 to 256 all within that machine's noise; no hardware GPU has been measured, so every
/// adapter gets 64 (two warps, one AMD wave) until one is (scripts/device_bench.sh sweeps it).
pub fn workgroup_size(lim: &wgpu::Limits) -> Result<u32> {
    let Ok(text) = std::env::var("SANSO_WORKGROUP_SIZE") else {
        return Ok(crate::model::WORKGROUP);
    };
    let wg: u32 = text
        .trim()
        .parse()
        .map_err(|_| anyhow!("SANSO_WORKGROUP_SIZE = {text:?} is not a whole number"))?;
    let most = lim
        .max_compute_invocations_per_workgroup
        .min(lim.max_compute_workgroup_size_x)
        .min(256);
    anyhow::ensure!(
        wg.is_power_of_two() && (16..=most).contains(&wg),
        "SANSO_WORKGROUP_SIZE = {wg}: a power of two from 16 to {most} (this adapter's limit)"
    );
    Ok(wg)
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// The adapters wgpu sees (honouring `WGPU_BACKEND`).
pub fn list_adapters() -> Vec<(wgpu::AdapterInfo, wgpu::Limits)> {
    let inst = instance();
    let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
    pollster::block_on(inst.enumerate_adapters(backends))
        .into_iter()
        .map(|a| (a.get_info(), a.limits()))
        .collect()
}

impl GpuContext {
    /// Open a device. `adapter_name` (or `WGPU_ADAPTER_NAME`) picks an adapter by a
    /// case-insensitive substring of its name; otherwise wgpu's default choice.
    pub fn new(adapter_name: Option<&str>) -> Result<Self> {
        let inst = instance();
        let wanted = adapter_name
            .map(|s| s.to_string())
            .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok());
        let adapter = match wanted {
            Some(name) => {
                let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
                let all = pollster::block_on(inst.enumerate_adapters(backends));
                let names: Vec<String> = all.iter().map(|a| format!("{} ({:?})", a.get_info().name, a.get_info().backend)).collect();
                all.into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&name.to_lowercase()))
                    .ok_or_else(|| anyhow!("no GPU adapter matches {name:?}; available: {names:?}"))?
            }
            None => pollster::block_on(inst.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::from_env().unwrap_or(wgpu::PowerPreference::HighPerformance),
                force_fallback_adapter: false,
                compatible_surface: None,
                apply_limit_buckets: false,
            }))
            .map_err(|e| {
                anyhow!(
                    "no GPU adapter found ({e}). On Linux install a Vulkan driver (e.g. `apt-get install -y mesa-vulkan-drivers libvulkan1`) or try WGPU_BACKEND=gl; `sanso adapters` lists what wgpu sees"
                )
            })?,
        };
        let info = adapter.get_info();
        let workgroup_size = workgroup_size(&adapter.limits())?;
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let mut features = wgpu::Features::empty();
        if timestamps {
            features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("sanso"),
            required_features: features,
            required_limits: limits,
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .with_context(|| format!("opening a device on {}", info.name))?;
        Ok(GpuContext {
            adapter,
            device,
            queue,
            info,
            timestamps,
            workgroup_size,
        })
    }

    pub fn describe(&self) -> String {
        format!(
            "gpu: {} ({:?}, {:?})",
            self.info.name, self.info.backend, self.info.device_type
        )
    }
}

/// A stage: its pipelines (one per entry point, run in order) and bind group.
struct Stage {
    pipelines: Vec<wgpu::ComputePipeline>,
    bind_group: wgpu::BindGroup,
    dispatch: Dispatch,
}

/// The GPU buffers; field meanings as in [`Snapshot`].
struct Buffers {
    params: wgpu::Buffer,
    clock: wgpu::Buffer,
    args: wgpu::Buffer,
    pos: wgpu::Buffer,
    vel: wgpu::Buffer,
    info: wgpu::Buffer,
    pos_tmp: wgpu::Buffer,
    vel_tmp: wgpu::Buffer,
    info_tmp: wgpu::Buffer,
    acc: wgpu::Buffer,
    pres: wgpu::Buffer,
    stress_a: wgpu::Buffer,
    stress_b: wgpu::Buffer,
    /// Coupled scenes only (stubs otherwise): the porosity each particle sees, and the
    /// drag-integrated accelerations the kicks apply.
    porosity: wgpu::Buffer,
    /// Air and soil together only (a stub otherwise): the water saturation.
    saturation: wgpu::Buffer,
    acc_eff: wgpu::Buffer,
    drag_velocity: wgpu::Buffer,
    drag_acceleration: wgpu::Buffer,
    drag_surface: wgpu::Buffer,
    rho_lo: wgpu::Buffer,
    /// (∇ρ̃, φ): on Antuono's δ-SPH the last force loop's gradient, in coupled scenes this
    /// step's porosity (`effects::holds_density_gradient`; a stub otherwise).
    density_gradient: wgpu::Buffer,
    rho_new: wgpu::Buffer,
    dt_cand: wgpu::Buffer,
    cell_of: wgpu::Buffer,
    cell_count: wgpu::Buffer,
    /// Fluid and soil particles of each cell, for the walls' loops.
    cell_mobile: wgpu::Buffer,
    cell_start: wgpu::Buffer,
    block_sums: wgpu::Buffer,
    sorted: wgpu::Buffer,
}

pub struct GpuEngine {
    ctx: GpuContext,
    params: SimParams,
    /// What `params` was made from (a stage's constants must be compatible).
    consts: Constants,
    n: usize,
    n_cells: usize,
    n_blocks: usize,
    buf: Buffers,
    stages: HashMap<Pass, Stage>,
    passes: Vec<Pass>,
    readbacks: u64,
    /// The readback buffer, kept between frames (replaced only by a larger one): a frame's
    /// readback allocates nothing.
    staging: Option<wgpu::Buffer>,
    /// Last known CFL step, to plan the number of steps of a frame.
    dt_hint: f64,
    /// The host wrote particles (a resume, the reservoir's fill, the vent) since the grid was
    /// built: a coupled step's first pass (drag) walks neighbours, so the next frame rebuilds
    /// the grid before it, which keeps a resumed run bit-identical.
    grid_stale: bool,
    dt_estimate: f64,
    /// First particle of the upper part of the split vec4 arrays (None: one binding each).
    split_at: Option<u32>,
    /// (lower part, upper part) of each split array.
    split_hi: Vec<(wgpu::Buffer, wgpu::Buffer)>,
    cancel: crate::cancel::Cancel,
}

/// Bytes of GPU memory per grid cell (cell_count, cell_mobile, cell_start).
pub const BYTES_PER_CELL: u64 = 12;

/// The size of each storage buffer of a scene [bytes] (before the 16-byte minimum of a stub):
/// particle arrays hold n elements, or none where the scene never uses them (soil, coupling,
/// saturation, density-gradient fields); cell arrays n_cells + 1 (+ 2 for the scan's ends).
/// The engine allocates from it, and the roofline of `sanso bench --roofline` reads it.
pub fn buffer_bytes(c: &Constants, b: Buf) -> u64 {
    let n = c.n_particles as u64;
    let cells = c.n_cells() as u64;
    let soil = c
        .materials
        .iter()
        .any(|m| m.phase == crate::case::geometry::PHASE_SOIL);
    let on = |yes: bool, bytes: u64| if yes { bytes } else { 0 };
    match b {
        Buf::Clock => std::mem::size_of::<Clock>() as u64,
        Buf::Args => 48,
        Buf::Pos | Buf::Vel | Buf::PosTmp | Buf::VelTmp | Buf::Acc | Buf::Pres => 16 * n,
        Buf::Info | Buf::InfoTmp => 8 * n,
        Buf::StressA | Buf::StressB => on(soil, 16 * n),
        Buf::Porosity | Buf::RhoLo => on(c.coupled, 4 * n),
        Buf::AccEff | Buf::DragVelocity | Buf::DragAcceleration | Buf::DragSurface => {
            on(c.coupled, 16 * n)
        }
        Buf::KickAcc => buffer_bytes(c, if c.coupled { Buf::AccEff } else { Buf::Acc }),
        Buf::Saturation => on(c.unsaturated, 4 * n),
        Buf::DensityGradient => on(c.holds_density_gradient(), 16 * n),
        Buf::RhoNew | Buf::DtCand | Buf::CellOf | Buf::Sorted => 4 * n,
        Buf::CellCount | Buf::CellMobile => 4 * (cells + 1),
        Buf::CellStart => 4 * (cells + 2),
        Buf::BlockSums => 4 * (cells + 1).div_ceil(crate::model::SCAN_BLOCK as u64),
    }
}

/// The engine's buffers, each once (`KickAcc` is `Acc` or `AccEff`).
const ALLOCATED: [Buf; 28] = [
    Buf::Clock,
    Buf::Args,
    Buf::Pos,
    Buf::Vel,
    Buf::Info,
    Buf::PosTmp,
    Buf::VelTmp,
    Buf::InfoTmp,
    Buf::Acc,
    Buf::AccEff,
    Buf::DragVelocity,
    Buf::DragAcceleration,
    Buf::DragSurface,
    Buf::Pres,
    Buf::StressA,
    Buf::StressB,
    Buf::Porosity,
    Buf::Saturation,
    Buf::RhoLo,
    Buf::DensityGradient,
    Buf::RhoNew,
    Buf::DtCand,
    Buf::CellOf,
    Buf::CellCount,
    Buf::CellMobile,
    Buf::CellStart,
    Buf::BlockSums,
    Buf::Sorted,
];

/// Storage buffers per stage the split layout needs: the widest stage's bindings, each vec4
/// particle array bound twice. Coupled scenes add the drag's stages (the soil's force loop
/// with the drag binds 24 split, above GL's 16: there a coupled scene's particle arrays cannot
/// be split).
pub fn split_storage_buffers(coupled: bool) -> u32 {
    use crate::gpu::stages::stage_decl;
    let coupled_only = [
        Pass::FluidPorosity,
        Pass::FluidDensitySoilWalls,
        Pass::FluidForcesDrag,
        Pass::SoilForcesDrag,
        Pass::Drag,
        Pass::DragFromSums,
    ];
    Pass::ALL
        .iter()
        .filter(|p| coupled || !coupled_only.contains(p))
        .map(|&p| {
            let b = stage_decl(p).bindings;
            let vec4 = b
                .iter()
                .filter(|(x, _)| x.wgsl_types() == ["array<vec4<f32>>"]);
            (b.len() + vec4.count()) as u32
        })
        .max()
        .unwrap_or(0)
}

/// Where the vec4 particle arrays are split over two bindings on an adapter whose largest storage
/// binding is `binding` bytes: None when one binding holds all `n` particles, else the first
/// particle of the upper part (a whole number of workgroups).
pub fn split_point(binding: u64, n: u64) -> Option<u32> {
    if n * 16 <= binding {
        return None;
    }
    let wg = crate::model::WORKGROUP as u64;
    Some(((binding / 16) / wg * wg) as u32)
}

/// Check a scene against an adapter's limits before allocating anything: the largest single
/// binding (the cell arrays; particle arrays of 16 B, which are split over two bindings past
/// the limit where the adapter has the storage buffers for it) and the dispatch sizes. The
/// error gives the numbers and the largest run that fits.
pub fn check_fits(lim: &wgpu::Limits, c: &Constants, workgroup: u32) -> Result<()> {
    let n = c.n_particles as u64;
    let binding = lim.max_storage_buffer_binding_size.min(lim.max_buffer_size);
    let per_particle = 16u64;
    let can_split = lim.max_storage_buffers_per_shader_stage >= split_storage_buffers(c.coupled);
    let parts = if can_split { 2 } else { 1 };
    let particles_fit = match split_point(binding, n) {
        None => true,
        Some(at) => can_split && n - at as u64 <= binding / per_particle,
    };
    let cells = (c.n_cells() as u64 + 2) * 4;
    let total = memory_estimate(c);
    if !particles_fit || cells > binding {
        bail!(
            "{n} particles ({} cells) need {} bytes ({:.1} MiB) per particle array and {cells} bytes for the cell array, against this adapter's storage binding limit of {binding} bytes ({:.1} MiB){}; in all the run needs {:.1} MiB. The largest run that fits has about {} particles",
            c.n_cells(),
            n * per_particle,
            (n * per_particle) as f64 / 1048576.0,
            binding as f64 / 1048576.0,
            if can_split {
                ", two bindings per particle array"
            } else {
                " (it has too few storage buffers per stage to split the arrays over two)"
            },
            total as f64 / 1048576.0,
            parts * (binding / per_particle)
        );
    }
    let wg_limit = lim.max_compute_workgroups_per_dimension as u64;
    let wg = workgroup as u64;
    let total = (n.div_ceil(wg)).max((c.n_cells() as u64 + 1).div_ceil(wg));
    if total > wg_limit * wg_limit {
        bail!(
            "{n} particles need {total} workgroups in one dispatch, above this adapter's limit of {wg_limit}² (x × y): the largest run that fits has {} particles",
            wg_limit * wg_limit * wg
        );
    }
    Ok(())
}

/// GPU memory per particle of a scene [bytes]: its particle arrays.
pub fn bytes_per_particle(c: &Constants) -> u64 {
    let n = (c.n_particles as u64).max(1);
    let per_cell = [
        Buf::CellCount,
        Buf::CellMobile,
        Buf::CellStart,
        Buf::BlockSums,
    ];
    ALLOCATED
        .iter()
        .filter(|b| !per_cell.contains(b) && !matches!(b, Buf::Clock | Buf::Args))
        .map(|&b| buffer_bytes(c, b))
        .sum::<u64>()
        / n
}

/// GPU memory a scene needs [bytes].
pub fn memory_estimate(c: &Constants) -> u64 {
    ALLOCATED
        .iter()
        .map(|&b| buffer_bytes(c, b).max(16))
        .sum::<u64>()
        + std::mem::size_of::<SimParams>() as u64
}

impl GpuEngine {
    pub fn new(ctx: GpuContext, scene: &Scene) -> Result<Self> {
        let max_x = ctx.device.limits().max_compute_workgroups_per_dimension;
        Self::with_max_groups(ctx, scene, max_x)
    }

    /// As [`GpuEngine::new`], splitting dispatches over y beyond `max_groups_x` workgroups
    /// (tests use a small value to exercise the split on small scenes).
    pub fn with_max_groups(ctx: GpuContext, scene: &Scene, max_groups_x: u32) -> Result<Self> {
        let lim = ctx.device.limits();
        let binding = lim.max_storage_buffer_binding_size.min(lim.max_buffer_size);
        let split = split_point(binding, scene.n() as u64);
        Self::with_options(ctx, scene, max_groups_x, split)
    }

    /// As [`GpuEngine::with_max_groups`], with the vec4 particle arrays split over two bindings
    /// at particle `split_at` (chosen from the adapter's binding limit by the other
    /// constructors; tests split small scenes to exercise the layout).
    pub fn with_options(
        ctx: GpuContext,
        scene: &Scene,
        max_groups_x: u32,
        split_at: Option<u32>,
    ) -> Result<Self> {
        let consts = Constants::from_scene(scene);
        let split_at = split_at.filter(|&a| (a as usize) < scene.n());
        let params = consts.sim_params_split(
            max_groups_x.min(ctx.device.limits().max_compute_workgroups_per_dimension),
            ctx.workgroup_size,
        );
        let n = scene.n();
        let n_cells = consts.n_cells() as usize;
        let n_blocks = params.n_blocks as usize;
        check_fits(&ctx.device.limits(), &consts, ctx.workgroup_size)?;
        let (need, have) = (
            split_storage_buffers(consts.coupled),
            ctx.device.limits().max_storage_buffers_per_shader_stage,
        );
        if split_at.is_some() && have < need {
            bail!("this scene's particle arrays split over two bindings need {need} storage buffers per stage; this adapter has {have}");
        }
        let d = &ctx.device;
        let storage = |label: &str, size: u64| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16),
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_DST
                    | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let n64 = n as u64;
        // Upper parts of split particle arrays, by their lower part.
        let split_hi = std::cell::RefCell::new(Vec::<(wgpu::Buffer, wgpu::Buffer)>::new());
        // A vec4 particle array of `count` particles (n, or 0 for a stub): split at `split_at`.
        let storage4 = |label: &str, count: u64| match split_at {
            Some(at) if count == n64 => {
                let lo = storage(label, at as u64 * 16);
                let hi = storage(&format!("{label}_hi"), (n64 - at as u64) * 16);
                split_hi.borrow_mut().push((lo.clone(), hi));
                lo
            }
            _ => storage(label, count * 16),
        };
        let size = |b: Buf| buffer_bytes(&consts, b);
        let buf = Buffers {
            params: d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("params"),
                contents: bytemuck::bytes_of(&params),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            }),
            clock: storage("clock", size(Buf::Clock)),
            args: d.create_buffer(&wgpu::BufferDescriptor {
                label: Some("args"),
                size: size(Buf::Args),
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::INDIRECT
                    | wgpu::BufferUsages::COPY_DST
                    | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            pos: storage4("pos", size(Buf::Pos) / 16),
            vel: storage4("vel", size(Buf::Vel) / 16),
            info: storage("info", size(Buf::Info)),
            pos_tmp: storage4("pos_tmp", size(Buf::PosTmp) / 16),
            vel_tmp: storage4("vel_tmp", size(Buf::VelTmp) / 16),
            info_tmp: storage("info_tmp", size(Buf::InfoTmp)),
            acc: storage4("acc", size(Buf::Acc) / 16),
            pres: storage4("pres", size(Buf::Pres) / 16),
            stress_a: storage4("stress_a", size(Buf::StressA) / 16),
            stress_b: storage4("stress_b", size(Buf::StressB) / 16),
            porosity: storage("porosity", size(Buf::Porosity)),
            saturation: storage("saturation", size(Buf::Saturation)),
            acc_eff: storage4("acc_eff", size(Buf::AccEff) / 16),
            drag_velocity: storage4("drag_velocity", size(Buf::DragVelocity) / 16),
            drag_acceleration: storage4("drag_acceleration", size(Buf::DragAcceleration) / 16),
            drag_surface: storage4("drag_surface", size(Buf::DragSurface) / 16),
            rho_lo: storage("rho_lo", size(Buf::RhoLo)),
            density_gradient: storage4("density_gradient", size(Buf::DensityGradient) / 16),
            rho_new: storage("rho_new", size(Buf::RhoNew)),
            dt_cand: storage("dt_cand", size(Buf::DtCand)),
            cell_of: storage("cell_of", size(Buf::CellOf)),
            cell_count: storage("cell_count", size(Buf::CellCount)),
            cell_mobile: storage("cell_mobile", size(Buf::CellMobile)),
            cell_start: storage("cell_start", size(Buf::CellStart)),
            block_sums: storage("block_sums", size(Buf::BlockSums)),
            sorted: storage("sorted", size(Buf::Sorted)),
        };
        let split_hi = split_hi.into_inner();
        let passes = step_passes(scene);
        let mut eng = GpuEngine {
            ctx,
            params,
            consts,
            n,
            n_cells,
            n_blocks,
            buf,
            stages: HashMap::new(),
            passes: passes.clone(),
            readbacks: 0,
            staging: None,
            dt_hint: 0.0,
            grid_stale: false,
            dt_estimate: scene.estimated_dt(),
            split_at,
            split_hi,
            cancel: Default::default(),
        };
        let mut needed = passes;
        needed.push(Pass::FrameBegin);
        eng.build_stages(&needed)?;
        // Initial state.
        let cpu = crate::cpu::CpuEngine::<f32>::new(scene);
        let mut s0 = cpu_snapshot(cpu);
        s0.armed = false;
        eng.load_snapshot(&s0)?;
        Ok(eng)
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// The stages this engine built pipelines for (the scene's effects decide).
    pub fn built_stages(&self) -> Vec<&'static str> {
        let mut v: Vec<&'static str> = self.stages.keys().map(|p| p.name()).collect();
        v.sort();
        v
    }

    /// The buffer a stage table entry names.
    fn buffer(&self, buf: Buf) -> &wgpu::Buffer {
        let b = &self.buf;
        match buf {
            Buf::Clock => &b.clock,
            Buf::Args => &b.args,
            Buf::Pos => &b.pos,
            Buf::Vel => &b.vel,
            Buf::Info => &b.info,
            Buf::PosTmp => &b.pos_tmp,
            Buf::VelTmp => &b.vel_tmp,
            Buf::InfoTmp => &b.info_tmp,
            Buf::Acc => &b.acc,
            // Coupled scenes kick with the drag-integrated accelerations.
            Buf::KickAcc if self.coupled() => &b.acc_eff,
            Buf::KickAcc => &b.acc,
            Buf::AccEff => &b.acc_eff,
            Buf::DragVelocity => &b.drag_velocity,
            Buf::DragAcceleration => &b.drag_acceleration,
            Buf::DragSurface => &b.drag_surface,
            Buf::Pres => &b.pres,
            Buf::StressA => &b.stress_a,
            Buf::StressB => &b.stress_b,
            Buf::Porosity => &b.porosity,
            Buf::Saturation => &b.saturation,
            Buf::RhoLo => &b.rho_lo,
            Buf::DensityGradient => &b.density_gradient,
            Buf::RhoNew => &b.rho_new,
            Buf::DtCand => &b.dt_cand,
            Buf::CellOf => &b.cell_of,
            Buf::CellCount => &b.cell_count,
            Buf::CellMobile => &b.cell_mobile,
            Buf::CellStart => &b.cell_start,
            Buf::BlockSums => &b.block_sums,
            Buf::Sorted => &b.sorted,
        }
    }

    /// Pipelines for those of `passes` that have none yet (and for what a frame's first step
    /// runs in their place).
    fn build_stages(&mut self, passes: &[Pass]) -> Result<()> {
        for p in passes.iter().flat_map(|&p| [p, p.at_frame_start()]) {
            if !self.stages.contains_key(&p) {
                let st = self.build_stage(p)?;
                self.stages.insert(p, st);
            }
        }
        Ok(())
    }

    fn build_stage(&self, pass: Pass) -> Result<Stage> {
        let b = &self.buf;
        let decl = stages::stage_decl(pass);
        let bindings: Vec<(&wgpu::Buffer, Access)> = decl
            .bindings
            .iter()
            .map(|&(buf, access)| (self.buffer(buf), access))
            .collect();
        let (entries, dispatch) = (decl.entries, decl.dispatch);
        let d = &self.ctx.device;
        let mut layout_entries = vec![wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }];
        let mut group_entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: b.params.as_entire_binding(),
        }];
        // The split arrays' upper parts bind at binding + SPLIT_BINDING_OFFSET.
        let mut split_bindings = vec![];
        for (k, (buffer, access)) in bindings.iter().enumerate() {
            let ty = match access {
                Access::Read => wgpu::BufferBindingType::Storage { read_only: true },
                Access::ReadWrite => wgpu::BufferBindingType::Storage { read_only: false },
            };
            let mut parts = vec![(k as u32 + 1, *buffer)];
            if let Some(hi) = self.upper_part(buffer) {
                split_bindings.push(k as u32 + 1);
                parts.push((k as u32 + 1 + shaders::SPLIT_BINDING_OFFSET, hi));
            }
            for (binding, part) in parts {
                layout_entries.push(wgpu::BindGroupLayoutEntry {
                    binding,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                });
                group_entries.push(wgpu::BindGroupEntry {
                    binding,
                    resource: part.as_entire_binding(),
                });
            }
        }
        let storage_buffers = layout_entries.len() as u32 - 1;
        let limit = self
            .ctx
            .device
            .limits()
            .max_storage_buffers_per_shader_stage;
        if storage_buffers > limit {
            bail!(
                "stage {} binds {storage_buffers} storage buffers{}, above this adapter's {limit} per stage (maxStorageBuffersPerShaderStage); the GL backend offers 16 and Vulkan adapters more",
                pass.name(),
                if self.split_at.is_some() { " with its particle arrays split" } else { "" }
            );
        }
        let name = pass.name();
        let bgl = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(name),
            entries: &layout_entries,
        });
        let bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(name),
            layout: &bgl,
            entries: &group_entries,
        });
        let layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(name),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let mut src = shaders::compose(name).map_err(|e| anyhow!(e))?;
        if let (Some(at), false) = (self.split_at, split_bindings.is_empty()) {
            src = shaders::split_arrays(&src, &split_bindings, at).map_err(|e| anyhow!(e))?;
        }
        let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(name),
            source: wgpu::ShaderSource::Wgsl(src.into()),
        });
        let constants = scene_constants(&self.params, self.ctx.workgroup_size);
        let pipelines = entries
            .iter()
            .map(|e| {
                d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(name),
                    layout: Some(&layout),
                    module: &module,
                    entry_point: Some(e),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    cache: None,
                })
            })
            .collect();
        Ok(Stage {
            pipelines,
            bind_group,
            dispatch,
        })
    }

    fn encode_stage(&self, cp: &mut wgpu::ComputePass, pass: Pass) {
        let st = &self.stages[&pass];
        cp.set_bind_group(0, &st.bind_group, &[]);
        for p in &st.pipelines {
            cp.set_pipeline(p);
            match st.dispatch {
                Dispatch::Particles => cp.dispatch_workgroups_indirect(&self.buf.args, 0),
                Dispatch::Cells => cp.dispatch_workgroups_indirect(&self.buf.args, 12),
                Dispatch::ScanBlocks => cp.dispatch_workgroups_indirect(&self.buf.args, 24),
                Dispatch::Single => cp.dispatch_workgroups_indirect(&self.buf.args, 36),
                Dispatch::Direct(g) => cp.dispatch_workgroups(g, 1, 1),
            }
        }
    }

    /// Encode and submit `steps` steps, in command buffers of at most 128 steps.
    fn submit_steps(&self, steps: usize, frame_begin: bool) {
        let mut left = steps;
        let mut first = frame_begin;
        // At most two command buffers in flight (a wait, not a readback), so that an interrupt
        // stops the frame within ~256 steps.
        let mut in_flight: std::collections::VecDeque<wgpu::SubmissionIndex> = Default::default();
        while left > 0 || first {
            if in_flight.len() >= 2 {
                let idx = in_flight.pop_front().unwrap();
                let _ = self.ctx.device.poll(wgpu::PollType::Wait {
                    submission_index: Some(idx),
                    timeout: None,
                });
            }
            if !first && self.cancel.requested() {
                return;
            }
            let chunk = left.min(128);
            let mut enc = self
                .ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("steps"),
                });
            {
                let mut cp = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("steps"),
                    timestamp_writes: None,
                });
                let mut frame_start = false;
                if first {
                    self.encode_stage(&mut cp, Pass::FrameBegin);
                    first = false;
                    frame_start = true;
                }
                for _ in 0..chunk {
                    for p in self.passes.iter().filter_map(|p| p.in_step(frame_start)) {
                        self.encode_stage(&mut cp, p);
                    }
                    frame_start = false;
                }
            }
            in_flight.push_back(self.ctx.queue.submit([enc.finish()]));
            left -= chunk;
        }
    }

    /// Copy buffers into one staging buffer, wait, and return their bytes: one host round trip.
    fn read_buffers(&mut self, list: &[&wgpu::Buffer]) -> Result<Vec<Vec<u8>>> {
        let mut offsets = vec![];
        let mut total = 0u64;
        // A split array reads back as one: its lower part, then its upper part.
        let sizes: Vec<u64> = list
            .iter()
            .map(|b| b.size() + self.upper_part(b).map_or(0, |h| h.size()))
            .collect();
        for size in &sizes {
            offsets.push(total);
            total += size.div_ceil(256) * 256;
        }
        if self.staging.as_ref().is_none_or(|b| b.size() < total) {
            self.staging = Some(self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("staging"),
                size: total,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        let staging = self.staging.clone().unwrap();
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback"),
            });
        for (b, off) in list.iter().zip(&offsets) {
            enc.copy_buffer_to_buffer(b, 0, &staging, *off, b.size());
            if let Some(hi) = self.upper_part(b) {
                enc.copy_buffer_to_buffer(hi, 0, &staging, *off + b.size(), hi.size());
            }
        }
        self.ctx.queue.submit([enc.finish()]);
        let slice = staging.slice(..total);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.ctx
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| anyhow!("GPU poll failed: {e}"))?;
        rx.recv()
            .map_err(|e| anyhow!("map callback lost: {e}"))?
            .map_err(|e| anyhow!("mapping the readback buffer failed: {e}"))?;
        let view = slice.get_mapped_range().map_err(|e| anyhow!("{e}"))?;
        let out = sizes
            .iter()
            .zip(&offsets)
            .map(|(size, off)| view[*off as usize..(*off + size) as usize].to_vec())
            .collect();
        drop(view);
        staging.unmap();
        self.readbacks += 1;
        Ok(out)
    }

    /// The frame clock alone: one round trip of 32 bytes.
    fn read_clock(&mut self) -> Result<Clock> {
        let clock = self.buf.clock.clone();
        let raw = self.read_buffers(&[&clock])?;
        Ok(*bytemuck::from_bytes::<Clock>(
            &raw[0][..std::mem::size_of::<Clock>()],
        ))
    }

    fn read_frame(&mut self) -> Result<FrameData> {
        let b = &self.buf;
        let list = [
            &b.clock,
            &b.pos,
            &b.vel,
            &b.info,
            &b.pres,
            &b.acc,
            &b.stress_a,
            &b.stress_b,
            &b.porosity,
            &b.rho_lo,
            &b.saturation,
            // Only the gradient is state (coupled scenes remake the porosity within the step):
            // elsewhere the clock stands in, unread.
            if self.carries(Carried::GradientInForces) {
                &b.density_gradient
            } else {
                &b.clock
            },
        ];
        let list: Vec<wgpu::Buffer> = list.iter().map(|x| (*x).clone()).collect();
        let refs: Vec<&wgpu::Buffer> = list.iter().collect();
        let raw = self.read_buffers(&refs)?;
        let n = self.n;
        Ok(FrameData {
            clock: *bytemuck::from_bytes::<Clock>(&raw[0][..std::mem::size_of::<Clock>()]),
            pos: cast_vec(&raw[1], n),
            vel: cast_vec(&raw[2], n),
            info: cast_vec(&raw[3], n),
            pres: cast_vec(&raw[4], n),
            acc: cast_vec(&raw[5], n),
            stress_a: self.soil_vec(&raw[6]),
            stress_b: self.soil_vec(&raw[7]),
            porosity: self.porosity_vec(&raw[8]),
            rho_lo: if self.coupled() {
                cast_vec(&raw[9], n)
            } else {
                vec![0.0; n]
            },
            saturation: self.saturation_vec(&raw[10]),
            density_gradient: if self.carries(Carried::GradientInForces) {
                cast_vec(&raw[11], n)
            } else {
                vec![[0.0; 4]; n]
            },
        })
    }

    /// A soil buffer as n vec4s (zeros in scenes without soil, whose buffers are stubs).
    fn soil_vec(&self, raw: &[u8]) -> Vec<[f32; 4]> {
        if raw.len() >= self.n * 16 {
            cast_vec(raw, self.n)
        } else {
            vec![[0.0; 4]; self.n]
        }
    }

    /// A vec4 particle array of coupled scenes (zeros elsewhere, as the CPU holds them).
    fn coupled_vec(&self, raw: &[u8]) -> Vec<[f32; 4]> {
        if self.coupled() {
            cast_vec(raw, self.n)
        } else {
            vec![[0.0; 4]; self.n]
        }
    }

    fn coupled(&self) -> bool {
        self.params.coupled == 1
    }

    fn unsaturated(&self) -> bool {
        self.params.unsaturated == 1
    }

    /// The upper part of a split particle array.
    fn upper_part(&self, lower: &wgpu::Buffer) -> Option<&wgpu::Buffer> {
        self.split_hi
            .iter()
            .find(|(lo, _)| lo == lower)
            .map(|(_, hi)| hi)
    }

    /// Where the particle arrays are split, if they are (None: one binding each).
    pub fn split_at(&self) -> Option<u32> {
        self.split_at
    }

    /// Write `data` at byte `offset` of a buffer, across the two parts of a split array.
    fn put(&self, buffer: &wgpu::Buffer, offset: u64, data: &[u8]) {
        let q = &self.ctx.queue;
        let Some(hi) = self.upper_part(buffer) else {
            q.write_buffer(buffer, offset, data);
            return;
        };
        let lo_len = buffer.size();
        let end = offset + data.len() as u64;
        if offset < lo_len {
            let cut = (end.min(lo_len) - offset) as usize;
            q.write_buffer(buffer, offset, &data[..cut]);
        }
        if end > lo_len {
            let start = offset.max(lo_len);
            let from = (start - offset) as usize;
            q.write_buffer(hi, start - lo_len, &data[from..]);
        }
    }

    fn holds_density_gradient(&self) -> bool {
        self.consts.holds_density_gradient()
    }

    fn saturation_vec(&self, raw: &[u8]) -> Vec<f32> {
        if self.unsaturated() {
            cast_vec(raw, self.n)
        } else {
            vec![1.0; self.n]
        }
    }

    fn porosity_vec(&self, raw: &[u8]) -> Vec<f32> {
        if self.coupled() {
            cast_vec(raw, self.n)
        } else {
            vec![1.0; self.n]
        }
    }

    fn has_soil(&self) -> bool {
        let b = &self.buf.stress_a;
        b.size() + self.upper_part(b).map_or(0, |h| h.size()) >= self.n as u64 * 16 && self.n > 0
    }

    /// Run `steps` steps with every stage in its own compute pass and timestamps around each:
    /// GPU seconds per stage (summed over steps), of the steps after a frame's first. None when
    /// the adapter has no timestamps.
    pub fn profile_steps(&mut self, steps: usize) -> Result<Option<Vec<(&'static str, f64)>>> {
        if !self.ctx.timestamps {
            return Ok(None);
        }
        let passes: Vec<Pass> = self
            .passes
            .iter()
            .filter_map(|p| p.in_step(false))
            .collect();
        let np = passes.len();
        let qs = self.ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("ts"),
            ty: wgpu::QueryType::Timestamp,
            count: (2 * np) as u32,
        });
        let resolve = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ts-resolve"),
            size: (16 * np) as u64,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let mut totals = vec![0f64; np];
        let period = self.ctx.queue.get_timestamp_period() as f64 * 1e-9;
        for _ in 0..steps {
            let mut enc = self
                .ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("profile"),
                });
            for (k, &p) in passes.iter().enumerate() {
                let mut cp = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(p.name()),
                    timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                        query_set: &qs,
                        beginning_of_pass_write_index: Some(2 * k as u32),
                        end_of_pass_write_index: Some(2 * k as u32 + 1),
                    }),
                });
                self.encode_stage(&mut cp, p);
            }
            enc.resolve_query_set(&qs, 0..(2 * np) as u32, &resolve, 0);
            self.ctx.queue.submit([enc.finish()]);
            let raw = self.read_buffers(&[&resolve.clone()])?;
            let ts: Vec<u64> = cast_vec(&raw[0], 2 * np);
            for k in 0..np {
                totals[k] += ts[2 * k + 1].saturating_sub(ts[2 * k]) as f64 * period;
            }
        }
        Ok(Some(
            passes
                .iter()
                .zip(totals)
                .map(|(p, t)| (p.name(), t))
                .collect(),
        ))
    }
}

fn cast_vec<T: bytemuck::Pod>(bytes: &[u8], n: usize) -> Vec<T> {
    let sz = std::mem::size_of::<T>();
    bytes[..n * sz]
        .chunks_exact(sz)
        .map(bytemuck::pod_read_unaligned)
        .collect()
}

/// The pipeline-overridable constants of every stage (shaders/shared/params.wgsl's `override`s):
/// the workgroup size the dispatches are counted in, and the scene's switches, fixed for the
/// engine's life (`engine::stage_compatible`), so that each pipeline is compiled for the
/// branches its scene takes.
pub fn scene_constants(p: &SimParams, workgroup: u32) -> [(&'static str, f64); 6] {
    let on = |x: u32| (x != 0) as u32 as f64;
    [
        ("WG", workgroup as f64),
        ("COUPLED", on(p.coupled)),
        ("UNSATURATED", on(p.unsaturated)),
        ("DENSITY_GRADIENT", on(p.density_gradient)),
        ("RENORMALISED_CONTINUITY", on(p.renormalised_continuity)),
        ("SUMMATION_DENSITY", on(p.summation_density)),
    ]
}

fn cpu_snapshot(mut cpu: crate::cpu::CpuEngine<f32>) -> Snapshot {
    cpu.snapshot().expect("cpu snapshot")
}

impl Engine for GpuEngine {
    fn describe(&self) -> String {
        self.ctx.describe()
    }

    fn prime(&mut self) -> Result<Clock> {
        Ok(self.run_frame(0.0)?.clock)
    }

    fn run_frame(&mut self, interval: f64) -> Result<FrameData> {
        if self.grid_stale && self.coupled() {
            self.rebuild_grid();
        }
        self.set_frame_target_only(interval);
        let dt = if self.dt_hint > 0.0 {
            self.dt_hint
        } else {
            self.dt_estimate
        };
        let planned = if interval <= 0.0 {
            1
        } else {
            (interval / dt * 1.1).ceil() as usize + 2
        };
        self.submit_steps(planned, true);
        let mut data = self.read_frame()?;
        let mut clock = data.clock;
        let mut topped_up = false;
        while clock.dt > 0.0 && !self.cancel.requested() {
            // The step shrank during the frame: top up (an extra round trip, of the clock
            // alone; the state is read once the frame is done).
            let left = (clock.frame_end - clock.elapsed) as f64;
            let more = (left / (clock.dt_cfl as f64).max(1e-12) * 1.2).ceil() as usize + 2;
            self.submit_steps(more.min(planned.max(16)), false);
            let before = clock.elapsed;
            clock = self.read_clock()?;
            topped_up = true;
            if clock.dt > 0.0 && clock.elapsed == before {
                bail!(
                    "the frame clock stalled at {:.9} s into the frame (steps of {:.3e} s no longer change it in f32): use a shorter frame_interval",
                    before,
                    clock.dt
                );
            }
        }
        if topped_up {
            data = self.read_frame()?;
        }
        if data.clock.dt_cfl > 0.0 {
            self.dt_hint = data.clock.dt_cfl as f64;
        }
        Ok(data)
    }

    fn readbacks(&self) -> u64 {
        self.readbacks
    }

    fn run_stage(&mut self, pass: Pass) -> Result<()> {
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("stage"),
            });
        {
            let mut cp = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("stage"),
                timestamp_writes: None,
            });
            self.encode_stage(&mut cp, pass);
        }
        self.ctx.queue.submit([enc.finish()]);
        Ok(())
    }

    fn snapshot(&mut self) -> Result<Snapshot> {
        let b = &self.buf;
        let list: Vec<wgpu::Buffer> = [
            &b.pos,
            &b.vel,
            &b.info,
            &b.acc,
            &b.pres,
            &b.dt_cand,
            &b.cell_of,
            &b.cell_count,
            &b.cell_start,
            &b.block_sums,
            &b.sorted,
            &b.clock,
            &b.args,
            &b.rho_new,
            &b.stress_a,
            &b.stress_b,
            &b.porosity,
            &b.acc_eff,
            &b.rho_lo,
            &b.saturation,
            &b.density_gradient,
            &b.cell_mobile,
            &b.drag_velocity,
            &b.drag_acceleration,
            &b.drag_surface,
        ]
        .iter()
        .map(|x| (*x).clone())
        .collect();
        let refs: Vec<&wgpu::Buffer> = list.iter().collect();
        let raw = self.read_buffers(&refs)?;
        let (n, nc, nb) = (self.n, self.n_cells, self.n_blocks);
        let args: Vec<u32> = cast_vec(&raw[12], 12);
        Ok(Snapshot {
            pos: cast_vec(&raw[0], n),
            vel: cast_vec(&raw[1], n),
            info: cast_vec(&raw[2], n),
            acc: cast_vec(&raw[3], n),
            pres: cast_vec(&raw[4], n),
            dt_cand: cast_vec(&raw[5], n),
            cell_of: cast_vec(&raw[6], n),
            cell_count: cast_vec(&raw[7], nc + 1),
            cell_start: cast_vec(&raw[8], nc + 2),
            block_sums: cast_vec(&raw[9], nb),
            sorted: cast_vec(&raw[10], n),
            clock: *bytemuck::from_bytes::<Clock>(&raw[11][..std::mem::size_of::<Clock>()]),
            armed: args[0] != 0,
            rho_new: cast_vec(&raw[13], n),
            stress_a: self.soil_vec(&raw[14]),
            stress_b: self.soil_vec(&raw[15]),
            porosity: self.porosity_vec(&raw[16]),
            acc_eff: self.coupled_vec(&raw[17]),
            rho_lo: if self.coupled() {
                cast_vec(&raw[18], n)
            } else {
                vec![0.0; n]
            },
            saturation: self.saturation_vec(&raw[19]),
            density_gradient: if self.holds_density_gradient() {
                cast_vec(&raw[20], n)
            } else {
                vec![[0.0, 0.0, 0.0, 1.0]; n]
            },
            cell_mobile: cast_vec(&raw[21], nc + 1),
            drag_velocity: self.coupled_vec(&raw[22]),
            drag_acceleration: self.coupled_vec(&raw[23]),
            drag_surface: self.coupled_vec(&raw[24]),
        })
    }

    fn load_snapshot(&mut self, s: &Snapshot) -> Result<()> {
        let b = &self.buf;
        self.put(&b.pos, 0, bytemuck::cast_slice(&s.pos));
        self.put(&b.vel, 0, bytemuck::cast_slice(&s.vel));
        self.put(&b.info, 0, bytemuck::cast_slice(&s.info));
        self.put(&b.acc, 0, bytemuck::cast_slice(&s.acc));
        self.put(&b.pres, 0, bytemuck::cast_slice(&s.pres));
        self.put(&b.dt_cand, 0, bytemuck::cast_slice(&s.dt_cand));
        self.put(&b.rho_new, 0, bytemuck::cast_slice(&s.rho_new));
        self.put(&b.cell_of, 0, bytemuck::cast_slice(&s.cell_of));
        self.put(&b.cell_count, 0, bytemuck::cast_slice(&s.cell_count));
        self.put(&b.cell_mobile, 0, bytemuck::cast_slice(&s.cell_mobile));
        self.put(&b.cell_start, 0, bytemuck::cast_slice(&s.cell_start));
        self.put(&b.block_sums, 0, bytemuck::cast_slice(&s.block_sums));
        self.put(&b.sorted, 0, bytemuck::cast_slice(&s.sorted));
        self.put(&b.clock, 0, bytemuck::bytes_of(&s.clock));
        if self.has_soil() {
            self.put(&b.stress_a, 0, bytemuck::cast_slice(&s.stress_a));
            self.put(&b.stress_b, 0, bytemuck::cast_slice(&s.stress_b));
        }
        if self.coupled() {
            self.put(&b.porosity, 0, bytemuck::cast_slice(&s.porosity));
            self.put(&b.acc_eff, 0, bytemuck::cast_slice(&s.acc_eff));
            self.put(&b.drag_velocity, 0, bytemuck::cast_slice(&s.drag_velocity));
            self.put(
                &b.drag_acceleration,
                0,
                bytemuck::cast_slice(&s.drag_acceleration),
            );
            self.put(&b.drag_surface, 0, bytemuck::cast_slice(&s.drag_surface));
            self.put(&b.rho_lo, 0, bytemuck::cast_slice(&s.rho_lo));
        }
        if self.unsaturated() {
            self.put(&b.saturation, 0, bytemuck::cast_slice(&s.saturation));
        }
        if self.holds_density_gradient() {
            self.put(
                &b.density_gradient,
                0,
                bytemuck::cast_slice(&s.density_gradient),
            );
        }
        let g = if s.armed { self.params.groups } else { [0; 4] };
        let h = self.params.groups_y;
        let args: [u32; 12] = [g[0], h[0], 1, g[1], h[1], 1, g[2], h[2], 1, g[3], h[3], 1];
        self.put(&b.args, 0, bytemuck::cast_slice(&args));
        Ok(())
    }

    fn set_frame_target(&mut self, interval: f64) -> Result<()> {
        self.set_frame_target_only(interval);
        self.submit_steps(0, true);
        Ok(())
    }

    fn save_state(&mut self, last: &FrameData) -> Result<crate::engine::Checkpoint> {
        let mut sections = vec![("clock".into(), bytemuck::bytes_of(&last.clock).to_vec())];
        for fd in &STATE_FIELDS {
            sections.push((fd.name.into(), last.field_bytes(fd.field).to_vec()));
        }
        Ok(crate::engine::Checkpoint {
            // The adapter too: another adapter's arithmetic would continue the run inexactly.
            engine: self.describe(),
            sections,
        })
    }

    fn set_scene(&mut self, scene: &Scene) -> Result<()> {
        let c = Constants::from_scene(scene);
        crate::engine::stage_compatible(&self.consts, &c)?;
        let mut params = c.sim_params_split(1, self.ctx.workgroup_size);
        // The dispatch sizes follow the particle and cell counts, which a stage keeps.
        params.groups = self.params.groups;
        params.groups_y = self.params.groups_y;
        self.ctx
            .queue
            .write_buffer(&self.buf.params, 0, bytemuck::bytes_of(&params));
        self.params = params;
        self.passes = step_passes(scene);
        self.build_stages(&self.passes.clone())?;
        self.consts = c;
        self.dt_estimate = scene.estimated_dt();
        Ok(())
    }

    fn set_cancel(&mut self, cancel: crate::cancel::Cancel) {
        self.cancel = cancel;
    }

    fn write_slots(&mut self, d: &FrameData, slots: &[usize]) -> Result<()> {
        for (a, e) in crate::engine::slot_runs(slots) {
            anyhow::ensure!(e <= self.n, "slot {} out of range", e - 1);
            for fd in STATE_FIELDS
                .iter()
                .filter(|fd| fd.slot && self.carries(fd.carried))
            {
                let size = fd.components * 4;
                let bytes = &d.field_bytes(fd.field)[a * size..e * size];
                self.put(self.field_buffer(fd.field), (a * size) as u64, bytes);
            }
            let rho: Vec<f32> = d.vel[a..e].iter().map(|v| v[3]).collect();
            self.put(&self.buf.rho_new, a as u64 * 4, bytemuck::cast_slice(&rho));
        }
        self.grid_stale = true;
        Ok(())
    }

    fn restore_state(&mut self, c: &crate::engine::Checkpoint) -> Result<()> {
        anyhow::ensure!(
            c.engine == self.describe(),
            "the checkpoint is of engine {:?}, this run is {:?}: resume on the engine and \
             adapter that wrote it (another adapter's arithmetic would not continue it exactly)",
            c.engine,
            self.describe()
        );
        let n = self.n;
        let clock = c.section("clock")?;
        anyhow::ensure!(
            clock.len() == std::mem::size_of::<Clock>(),
            "malformed checkpoint clock"
        );
        for fd in STATE_FIELDS.iter().filter(|fd| self.carries(fd.carried)) {
            let bytes = c.section(fd.name)?;
            anyhow::ensure!(
                bytes.len() == n * fd.components * 4,
                "checkpoint {} is not of {n} particles",
                fd.name
            );
            self.put(self.field_buffer(fd.field), 0, bytes);
        }
        self.put(&self.buf.clock, 0, clock);
        self.put(&self.buf.args, 0, &[0u8; 48]);
        self.dt_hint = bytemuck::pod_read_unaligned::<Clock>(clock).dt_cfl as f64;
        self.grid_stale = true;
        Ok(())
    }
}

impl GpuEngine {
    /// The buffer of a state field: its stage-table buffer (one map from names to buffers).
    fn field_buffer(&self, f: Field) -> &wgpu::Buffer {
        self.buffer(match f {
            Field::Pos => Buf::Pos,
            Field::Vel => Buf::Vel,
            Field::Info => Buf::Info,
            Field::Acc => Buf::Acc,
            Field::Pres => Buf::Pres,
            Field::StressA => Buf::StressA,
            Field::StressB => Buf::StressB,
            Field::Porosity => Buf::Porosity,
            Field::Saturation => Buf::Saturation,
            Field::RhoLo => Buf::RhoLo,
            Field::DensityGradient => Buf::DensityGradient,
        })
    }

    /// Whether this scene's buffers carry a field (the others are stubs).
    fn carries(&self, c: Carried) -> bool {
        match c {
            Carried::Always => true,
            Carried::Soil => self.has_soil(),
            Carried::Coupled => self.coupled(),
            Carried::Unsaturated => self.unsaturated(),
            Carried::GradientInForces => self.consts.gradient_in_forces(),
        }
    }

    /// Run the neighbour-grid stages once, whatever the dispatch arming, then disarm.
    fn rebuild_grid(&mut self) {
        let g = self.params.groups;
        let h = self.params.groups_y;
        let args: [u32; 12] = [g[0], h[0], 1, g[1], h[1], 1, g[2], h[2], 1, g[3], h[3], 1];
        self.ctx
            .queue
            .write_buffer(&self.buf.args, 0, bytemuck::cast_slice(&args));
        for p in Pass::NEIGHBOUR_GRID.iter().chain(Pass::REORDERS.iter()) {
            if self.stages.contains_key(p) {
                let _ = self.run_stage(*p);
            }
        }
        self.put(&self.buf.args, 0, &[0u8; 48]);
        self.grid_stale = false;
    }

    fn set_frame_target_only(&mut self, interval: f64) {
        // clock.frame_end is the third f32 of Clock (byte offset 8).
        self.ctx
            .queue
            .write_buffer(&self.buf.clock, 8, bytemuck::bytes_of(&(interval as f32)));
    }
}
