//! The CPU reference engine: plain Rust, f32 or f64, one module per stage, each function named
//! like its shader in `shaders/`. Per-particle loops are gathers (a particle writes only its own
//! outputs), so rayon's scheduling does not change results.

pub mod coupling;
pub mod fluid;
pub mod grid;
pub mod integrate;
pub mod soil;

use crate::case::Scene;
use crate::effects::{step_passes, Pass};
use crate::engine::{with_state_field, Field, STATE_FIELDS};
use crate::engine::{Checkpoint, Engine, FrameData, Snapshot};
use crate::kernel::Kernel;
use crate::model::{Clock, Constants, MaterialParams64, INACTIVE, NO_PARTICLE};

pub use crate::physics::Real;

pub type V4<R> = [R; 4];

/// Constants of the run in the engine's precision.
#[derive(Clone, Debug)]
pub struct Params<R> {
    pub dim: u32,
    /// The components of a pair vector that the neighbour loops sum (`grid::pair_vector_in`):
    /// 2 in a 2-D scene, whose third is zero throughout, else 3. Three on a 2-D scene give the
    /// same bits (tests/grid.rs checks it).
    pub pair_components: u32,
    pub gravity: [R; 3],
    pub grid_extent: [R; 3],
    pub grid_dims: [u32; 3],
    pub n_cells: u32,
    pub kernel: Kernel<R>,
    pub no_slip: bool,
    pub h: R,
    pub support: R,
    pub cell_size: R,
    pub cfl: R,
    pub eta2: R,
    pub delta: R,
    /// δ-SPH on the renormalised density gradient (Antuono) rather than the hydrostatic part.
    pub density_gradient: bool,
    /// The continuity's divergence through B⁻¹∇W (see `fluid::fluid_density`).
    pub renormalised_continuity: bool,
    /// The water's partial density as its kernel sum (see `fluid::fluid_density`).
    pub summation_density: bool,
    /// The drag's surface share on free fluid (see `coupling::surface_share`).
    pub drag_surface_share: bool,
    /// Wall contact distance [m] (see `fluid::fluid_forces`), 0 without it.
    pub wall_contact: R,
    pub particle_volume: R,
    pub speed_limit: R,
    pub density_ratio_lo: R,
    pub density_ratio_hi: R,
    pub dt_max: R,
    pub cell_reach: u32,
    /// How far past the support the neighbour list reaches [m] (0: rebuilt every step), and
    /// over how many cells its walk goes (see `grid::NeighbourList`).
    pub list_skin: R,
    pub list_reach: u32,
    pub walled_faces: u32,
    /// Soil and water share the domain (porosity, pore pressure, drag).
    pub coupled: bool,
    /// Air and soil share the domain (saturation, relative permeability, air drag).
    pub unsaturated: bool,
    pub spacing: R,
    pub domain_lo: [R; 3],
    pub domain_hi: [R; 3],
    pub period: [R; 3],
    pub cell_inv: [R; 3],
    pub materials: Vec<MaterialR<R>>,
    /// Soil constants per material (zero for the others).
    pub soil: Vec<soil::SoilParams<R>>,
}

/// The CPU neighbour list's skin as a share of the support. The list then holds up to
/// (1 + s)^dim times the pairs within the support, which every loop reads and skips, and lasts
/// until a particle has moved 0.45 s times the support (measured: every 6 steps in the 2-D dam
/// break after the impact, every 12 in the 3-D one to 0.1 s, 16 builds in the saturated
/// levee's first 4 340 steps). 0.05 and 0.2 ran slower on the 3-D dam break
/// (docs/BENCHMARKS.md).
pub const LIST_SKIN: f64 = 0.1;

/// The neighbour list's skin [m] and the cells its walk reaches: a whole number of cells past
/// the support, or no skin where a periodic axis has too few cells for that walk (it would
/// meet a cell twice).
fn list_skin(c: &Constants) -> (f64, u32) {
    let skin = LIST_SKIN * c.support;
    let reach = ((c.support + skin) / c.cell_size).ceil() as u32;
    let fits = (0..3).all(|a| c.period[a] <= 0.0 || c.grid_dims[a] > 2 * reach);
    if fits {
        (skin, reach)
    } else {
        (0.0, c.cell_reach)
    }
}

#[derive(Clone, Copy, Debug)]
pub struct MaterialR<R> {
    pub flags: u32,
    pub rho0: R,
    pub sound_speed: R,
    pub tait_b: R,
    pub alpha: R,
    pub phase: u32,
    pub eos: u32,
    pub drag_scale: R,
}

impl<R: Real> Params<R> {
    pub fn new(c: &Constants) -> Self {
        let l = R::lit;
        let (list_skin, list_reach) = list_skin(c);
        let v3 = |v: [f64; 3]| [l(v[0]), l(v[1]), l(v[2])];
        Params {
            dim: c.dim,
            pair_components: if c.dim == 2 { 2 } else { 3 },
            gravity: v3(c.gravity),
            grid_extent: v3(c.grid_extent),
            grid_dims: c.grid_dims,
            n_cells: c.n_cells(),
            kernel: Kernel::new(c.kernel, c.dim, c.h),
            no_slip: c.no_slip,
            h: l(c.h),
            support: l(c.support),
            cell_size: l(c.cell_size),
            cfl: l(c.cfl),
            eta2: l(c.eta2),
            delta: l(c.density_diffusion),
            density_gradient: c.density_gradient,
            renormalised_continuity: c.renormalised_continuity,
            summation_density: c.summation_density,
            drag_surface_share: c.drag_surface_share,
            wall_contact: l(c.wall_contact),
            particle_volume: l(c.particle_volume),
            speed_limit: l(c.speed_limit),
            density_ratio_lo: l(c.density_ratio_lo),
            density_ratio_hi: l(c.density_ratio_hi),
            dt_max: l(c.dt_max),
            cell_reach: c.cell_reach,
            list_skin: l(list_skin),
            list_reach,
            walled_faces: c.walled_faces,
            coupled: c.coupled,
            unsaturated: c.unsaturated,
            spacing: l(c.spacing),
            domain_lo: v3(c.domain_lo),
            domain_hi: v3(c.domain_hi),
            period: v3(c.period),
            cell_inv: v3(c.cell_inv),
            materials: c
                .materials
                .iter()
                .map(|m: &MaterialParams64| MaterialR {
                    flags: m.flags,
                    rho0: l(m.rho0),
                    sound_speed: l(m.sound_speed),
                    tait_b: l(m.tait_b),
                    alpha: l(m.alpha),
                    phase: m.phase,
                    eos: m.eos,
                    drag_scale: l(m.drag_scale),
                })
                .collect(),
            soil: c.soil.iter().map(|m| m.cast::<R>()).collect(),
        }
    }
}

/// The clock in the engine's precision (the twin of [`Clock`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct ClockR<R> {
    pub elapsed: R,
    pub dt: R,
    pub frame_end: R,
    pub dt_cfl: R,
    pub step: u32,
    pub bad_id: u32,
    pub bad_step: u32,
    pub bad_elapsed: R,
    pub elapsed_lo: R,
}

/// All buffers of the engine, mirroring the GPU's (see [`Snapshot`] for the meaning of each).
#[derive(Clone, Debug)]
pub struct State<R> {
    pub pos: Vec<V4<R>>,
    pub vel: Vec<V4<R>>,
    pub info: Vec<[u32; 2]>,
    pub acc: Vec<V4<R>>,
    pub pres: Vec<V4<R>>,
    /// Soil stress and state, packed (see `soil.rs`).
    pub stress_a: Vec<V4<R>>,
    pub stress_b: Vec<V4<R>>,
    /// Porosity seen by each particle [-] (coupled scenes; see `coupling.rs`).
    pub porosity: Vec<R>,
    /// Water saturation S_w of fluid and soil particles [-] (air and soil together; 1 otherwise).
    pub saturation: Vec<R>,
    /// Accelerations with the drag integrated exactly over the half step (coupled scenes): what
    /// the kicks apply [m/s²].
    pub acc_eff: Vec<V4<R>>,
    /// The other layer around each particle as the step's second drag leaves it for the next
    /// step's first (coupled scenes; see `coupling::DragSums`).
    pub drag_velocity: Vec<V4<R>>,
    pub drag_acceleration: Vec<V4<R>>,
    pub drag_surface: Vec<V4<R>>,
    /// Kahan compensation of the fluid density (coupled scenes): the true ρ̄ is vel.w − rho_lo.
    pub rho_lo: Vec<R>,
    /// (∇ρ̃ [kg/m⁴], 1) of fluid particles, from the last force loop (see
    /// `fluid::gradient_in_forces`).
    pub density_gradient: Vec<V4<R>>,
    pub rho_new: Vec<R>,
    pub dt_cand: Vec<R>,
    pub cell_of: Vec<u32>,
    pub cell_count: Vec<u32>,
    /// Fluid and soil particles of each cell (see `grid::grid_count`).
    pub cell_mobile: Vec<u32>,
    pub cell_start: Vec<u32>,
    pub block_sums: Vec<u32>,
    pub sorted: Vec<u32>,
    /// The pairs within the support, found once per grid rebuild (the CPU engine's own cache;
    /// the GPU walks the cells in every loop).
    pub neighbours: grid::NeighbourList<R>,
    pub clock: ClockR<R>,
    pub armed: bool,
}

impl<R: Real> State<R> {
    /// A state field's values as bytes (R or u32, `components` per particle).
    fn field_bytes(&self, f: Field) -> &[u8] {
        with_state_field!(ref self, f, |v| bytemuck::cast_slice(v))
    }

    /// Replace a state field by `bytes` (as [`State::field_bytes`] wrote them), checking the count.
    fn set_field_bytes(&mut self, f: Field, bytes: &[u8]) -> anyhow::Result<()> {
        self.neighbours.invalidate();
        fn take<T: bytemuck::Pod>(v: &mut Vec<T>, b: &[u8], f: Field) -> anyhow::Result<()> {
            let new: Vec<T> = bytemuck::pod_collect_to_vec(b);
            anyhow::ensure!(
                new.len() == v.len() && b.len() == new.len() * std::mem::size_of::<T>(),
                "checkpoint {f:?} is not of {} particles",
                v.len()
            );
            *v = new;
            Ok(())
        }
        with_state_field!(mut self, f, |v| take(v, bytes, f))
    }

    /// Particle `k`'s value of a state field from a frame (f32, the host's).
    fn set_field_from_frame(&mut self, f: Field, d: &FrameData, k: usize) {
        self.neighbours.invalidate();
        let l = |x: f32| R::lit(x as f64);
        let v4 = |a: &[f32; 4]| [l(a[0]), l(a[1]), l(a[2]), l(a[3])];
        match f {
            Field::Pos => self.pos[k] = v4(&d.pos[k]),
            Field::Vel => self.vel[k] = v4(&d.vel[k]),
            Field::Info => self.info[k] = d.info[k],
            Field::Acc => self.acc[k] = v4(&d.acc[k]),
            Field::Pres => self.pres[k] = v4(&d.pres[k]),
            Field::StressA => self.stress_a[k] = v4(&d.stress_a[k]),
            Field::StressB => self.stress_b[k] = v4(&d.stress_b[k]),
            Field::Porosity => self.porosity[k] = l(d.porosity[k]),
            Field::Saturation => self.saturation[k] = l(d.saturation[k]),
            Field::RhoLo => self.rho_lo[k] = l(d.rho_lo[k]),
            Field::DensityGradient => self.density_gradient[k] = v4(&d.density_gradient[k]),
        }
    }

    pub fn from_scene(scene: &Scene, p: &Params<R>) -> Self {
        let n = scene.n();
        let l = R::lit;
        let mut pos = Vec::with_capacity(n);
        let mut vel = Vec::with_capacity(n);
        let mut info = Vec::with_capacity(n);
        for i in 0..n {
            let x = scene.pos[i];
            let o = scene.grid_origin;
            pos.push([
                l(x[0] - o[0]),
                l(x[1] - o[1]),
                l(x[2] - o[2]),
                l(scene.mass[i]),
            ]);
            let v = scene.vel[i];
            vel.push([l(v[0]), l(v[1]), l(v[2]), l(scene.density[i])]);
            // The reservoir's pool waits inactive (in the sentinel cell) until it is needed.
            let pooled = if i >= scene.pool_start { INACTIVE } else { 0 };
            info.push([
                i as u32,
                crate::model::info_flags(scene.material[i], scene.phase_of(i)) | pooled,
            ]);
        }
        let mut stress_a = Vec::with_capacity(n);
        let mut stress_b = Vec::with_capacity(n);
        for i in 0..n {
            let st = scene.stress[i];
            let rho = if scene.phase_of(i) == crate::physics::PHASE_SOIL {
                l(scene.density[i])
            } else {
                R::zero()
            };
            stress_a.push([l(st[0]), l(st[1]), l(st[2]), l(st[3])]);
            stress_b.push([l(st[4]), l(st[5]), R::zero(), rho]);
        }
        let nc = p.n_cells as usize;
        let blocks = (nc + 1).div_ceil(crate::model::SCAN_BLOCK as usize);
        State {
            pos,
            vel,
            info,
            acc: vec![[R::zero(); 4]; n],
            pres: vec![[R::zero(); 4]; n],
            stress_a,
            stress_b,
            porosity: vec![R::one(); n],
            saturation: vec![R::one(); n],
            acc_eff: vec![[R::zero(); 4]; n],
            drag_velocity: vec![[R::zero(); 4]; n],
            drag_acceleration: vec![[R::zero(); 4]; n],
            drag_surface: vec![[R::zero(); 4]; n],
            rho_lo: vec![R::zero(); n],
            density_gradient: vec![[R::zero(), R::zero(), R::zero(), R::one()]; n],
            rho_new: scene.density.iter().map(|d| l(*d)).collect(),
            dt_cand: vec![R::zero(); n],
            cell_of: vec![0; n],
            cell_count: vec![0; nc + 1],
            cell_mobile: vec![0; nc + 1],
            cell_start: vec![0; nc + 2],
            block_sums: vec![0; blocks],
            sorted: vec![0; n],
            neighbours: grid::NeighbourList::default(),
            clock: ClockR {
                bad_id: NO_PARTICLE,
                ..Default::default()
            },
            armed: false,
        }
    }

    pub fn is_active(&self, i: usize) -> bool {
        self.info[i][1] & INACTIVE == 0
    }
}

pub struct CpuEngine<R: Real> {
    pub params: Params<R>,
    pub state: State<R>,
    passes: Vec<Pass>,
    /// The next step is a frame's first (`Pass::at_frame_start`).
    frame_first: bool,
    /// What `params` was made from (a stage's constants must be compatible).
    constants: Constants,
    cancel: crate::cancel::Cancel,
}

impl<R: Real> CpuEngine<R> {
    pub fn new(scene: &Scene) -> Self {
        let c = Constants::from_scene(scene);
        let params = Params::new(&c);
        let state = State::from_scene(scene, &params);
        CpuEngine {
            params,
            state,
            passes: step_passes(scene),
            frame_first: true,
            constants: c,
            cancel: Default::default(),
        }
    }

    /// The neighbour-grid stages (and the scene's other reorders) once, whatever the dispatch
    /// arming: the stages of the GPU's `rebuild_grid`.
    fn rebuild_grid(&mut self) {
        let armed = self.state.armed;
        self.state.armed = true;
        for pass in Pass::NEIGHBOUR_GRID.into_iter().chain(Pass::REORDERS) {
            if self.passes.contains(&pass) {
                self.stage(pass);
            }
        }
        self.state.armed = armed;
    }

    /// One step as a frame runs it: the grid and the reorders only where the neighbour list
    /// no longer covers the particles' moves.
    pub fn step(&mut self) {
        let mut regrid = true;
        let first = std::mem::take(&mut self.frame_first);
        for i in 0..self.passes.len() {
            let Some(p) = self.passes[i].in_step(first) else {
                continue;
            };
            if self.runs(p, &mut regrid) {
                self.stage(p);
            }
        }
    }

    /// Whether a step runs `pass`: the grid and the reorders (which then would not change the
    /// order) are skipped while the neighbour list covers the particles' moves, decided at the
    /// grid's first pass and carried in `regrid` through the step.
    fn runs(&self, pass: Pass, regrid: &mut bool) -> bool {
        if pass == Pass::GridClear {
            *regrid = !self.state.neighbours.covers(&self.params, &self.state);
        }
        *regrid || !(Pass::NEIGHBOUR_GRID.contains(&pass) || Pass::REORDERS.contains(&pass))
    }

    /// Wall time of each pass of the step [s], summed over `steps` steps, in step order (a
    /// pass dispatched twice a step is listed twice): the CPU side of `sanso bench`'s
    /// per-pass table. The steps run even past the frame's end, as the GPU's profile does, and
    /// are steps after a frame's first (`Pass::in_step`).
    pub fn profile_steps(&mut self, steps: usize) -> Vec<(&'static str, f64)> {
        let passes: Vec<Pass> = self
            .passes
            .iter()
            .filter_map(|p| p.in_step(false))
            .collect();
        let mut t = vec![0.0; passes.len()];
        let armed = self.state.armed;
        for _ in 0..steps {
            self.state.armed = true;
            let mut regrid = true;
            for (k, time) in t.iter_mut().enumerate() {
                let pass = passes[k];
                let t0 = std::time::Instant::now();
                // As `step` decides it, the test of the list timed with the grid's first pass.
                if self.runs(pass, &mut regrid) {
                    self.stage(pass);
                }
                *time += t0.elapsed().as_secs_f64();
            }
        }
        self.state.armed = armed;
        passes.iter().map(|p| p.name()).zip(t).collect()
    }

    fn stage(&mut self, pass: Pass) {
        let (p, s) = (&self.params, &mut self.state);
        // Like the GPU's indirect dispatches: once disarmed only the direct dispatches
        // (frame_begin, and dt_reduce, which is idempotent then) run.
        if !s.armed && pass != Pass::FrameBegin && pass != Pass::DtReduce {
            return;
        }
        if pass.walks_neighbours() {
            grid::NeighbourList::ensure(p, s);
        }
        match pass {
            Pass::FrameBegin => integrate::frame_begin(p, s),
            Pass::KickDrift => integrate::kick_drift(p, s),
            Pass::GridClear => grid::grid_clear(p, s),
            Pass::GridCount => grid::grid_count(p, s),
            Pass::GridScanBlocks => grid::grid_scan_blocks(p, s),
            Pass::GridScanTop => grid::grid_scan_top(p, s),
            Pass::GridScanApply => grid::grid_scan_apply(p, s),
            Pass::GridScatter => grid::grid_scatter(p, s),
            Pass::GridSortCells => grid::grid_sort_cells(p, s),
            Pass::Reorder => grid::reorder(p, s),
            Pass::FluidDensity => fluid::fluid_density(p, s),
            Pass::FluidDensitySoilWalls => fluid::fluid_density_soil_walls(p, s),
            Pass::FluidPressure => fluid::fluid_pressure(p, s),
            Pass::FluidForces => fluid::fluid_forces(p, s),
            Pass::FluidForcesDrag => fluid::fluid_forces_drag(p, s),
            Pass::ReorderSoil => soil::reorder_soil(p, s),
            Pass::ReorderFluid => grid::reorder_fluid(p, s),
            Pass::SoilStress => soil::soil_stress(p, s),
            Pass::SoilWalls => soil::soil_walls(p, s),
            Pass::SoilForces => soil::soil_forces(p, s),
            Pass::SoilForcesDrag => soil::soil_forces_drag(p, s),
            Pass::FluidPorosity => coupling::fluid_porosity(p, s),
            Pass::Drag => coupling::drag(p, s),
            Pass::DragFromSums => coupling::drag_from_sums(p, s),
            Pass::Kick => integrate::kick(p, s),
            Pass::DtReduce => integrate::dt_reduce(p, s),
        }
    }

    fn frame_data(&self) -> FrameData {
        let s = self.snapshot_ref();
        FrameData {
            clock: s.clock,
            pos: s.pos,
            vel: s.vel,
            info: s.info,
            pres: s.pres,
            acc: s.acc,
            stress_a: s.stress_a,
            stress_b: s.stress_b,
            porosity: s.porosity,
            saturation: s.saturation,
            rho_lo: s.rho_lo,
            density_gradient: s.density_gradient,
        }
    }

    fn snapshot_ref(&self) -> Snapshot {
        let s = &self.state;
        let f = |x: R| x.to_f32().unwrap();
        let v4 = |v: &Vec<V4<R>>| {
            v.iter()
                .map(|a| [f(a[0]), f(a[1]), f(a[2]), f(a[3])])
                .collect()
        };
        Snapshot {
            pos: v4(&s.pos),
            vel: v4(&s.vel),
            info: s.info.clone(),
            acc: v4(&s.acc),
            pres: v4(&s.pres),
            stress_a: v4(&s.stress_a),
            stress_b: v4(&s.stress_b),
            porosity: s.porosity.iter().map(|x| f(*x)).collect(),
            saturation: s.saturation.iter().map(|x| f(*x)).collect(),
            acc_eff: v4(&s.acc_eff),
            drag_velocity: v4(&s.drag_velocity),
            drag_acceleration: v4(&s.drag_acceleration),
            drag_surface: v4(&s.drag_surface),
            rho_lo: s.rho_lo.iter().map(|x| f(*x)).collect(),
            density_gradient: v4(&s.density_gradient),
            rho_new: s.rho_new.iter().map(|x| f(*x)).collect(),
            dt_cand: s.dt_cand.iter().map(|x| f(*x)).collect(),
            cell_of: s.cell_of.clone(),
            cell_count: s.cell_count.clone(),
            cell_mobile: s.cell_mobile.clone(),
            cell_start: s.cell_start.clone(),
            block_sums: s.block_sums.clone(),
            sorted: s.sorted.clone(),
            clock: Clock {
                elapsed: f(s.clock.elapsed),
                dt: f(s.clock.dt),
                frame_end: f(s.clock.frame_end),
                dt_cfl: f(s.clock.dt_cfl),
                step: s.clock.step,
                bad_id: s.clock.bad_id,
                bad_step: s.clock.bad_step,
                bad_elapsed: f(s.clock.bad_elapsed),
                elapsed_lo: f(s.clock.elapsed_lo),
            },
            armed: s.armed,
        }
    }
}

impl<R: Real> Engine for CpuEngine<R> {
    fn describe(&self) -> String {
        format!(
            "cpu-{}",
            if std::mem::size_of::<R>() == 8 {
                "f64"
            } else {
                "f32"
            }
        )
    }

    fn prime(&mut self) -> anyhow::Result<Clock> {
        self.set_frame_target(0.0)?;
        self.step();
        Ok(self.snapshot_ref().clock)
    }

    fn run_frame(&mut self, interval: f64) -> anyhow::Result<FrameData> {
        // Each frame starts from a list built from its first state, so that a run resumed from
        // a frame's checkpoint sums in the same order as the run that wrote it. A coupled
        // step's first pass (drag) walks neighbours before the step's grid: the frame sorts the
        // particles first, as the resumed run must (its host may have written particles).
        self.state.neighbours.invalidate();
        if self.params.coupled {
            self.rebuild_grid();
        }
        self.set_frame_target(interval)?;
        // The frame's steps run on a thread of rayon's pool: its passes' parallel loops then
        // start from a worker (no hand-off to the pool and wait per pass, ~10 % of a small
        // scene's step). A stop request ends the frame early; the driver writes that state.
        let cancel = self.cancel.clone();
        rayon::scope(|_| {
            while self.state.armed && !cancel.requested() {
                self.step();
            }
        });
        Ok(self.frame_data())
    }

    fn readbacks(&self) -> u64 {
        0
    }

    fn run_stage(&mut self, pass: Pass) -> anyhow::Result<()> {
        self.stage(pass);
        Ok(())
    }

    fn snapshot(&mut self) -> anyhow::Result<Snapshot> {
        Ok(self.snapshot_ref())
    }

    fn load_snapshot(&mut self, sn: &Snapshot) -> anyhow::Result<()> {
        let l = |x: f32| R::lit(x as f64);
        let v4 = |v: &Vec<[f32; 4]>| {
            v.iter()
                .map(|a| [l(a[0]), l(a[1]), l(a[2]), l(a[3])])
                .collect()
        };
        let s = &mut self.state;
        s.neighbours.invalidate();
        s.pos = v4(&sn.pos);
        s.vel = v4(&sn.vel);
        s.info = sn.info.clone();
        s.acc = v4(&sn.acc);
        s.pres = v4(&sn.pres);
        s.stress_a = v4(&sn.stress_a);
        s.stress_b = v4(&sn.stress_b);
        s.porosity = sn.porosity.iter().map(|x| l(*x)).collect();
        s.saturation = sn.saturation.iter().map(|x| l(*x)).collect();
        s.acc_eff = v4(&sn.acc_eff);
        s.drag_velocity = v4(&sn.drag_velocity);
        s.drag_acceleration = v4(&sn.drag_acceleration);
        s.drag_surface = v4(&sn.drag_surface);
        s.rho_lo = sn.rho_lo.iter().map(|x| l(*x)).collect();
        s.density_gradient = v4(&sn.density_gradient);
        s.dt_cand = sn.dt_cand.iter().map(|x| l(*x)).collect();
        s.rho_new = sn.rho_new.iter().map(|x| l(*x)).collect();
        s.cell_of = sn.cell_of.clone();
        s.cell_count = sn.cell_count.clone();
        s.cell_mobile = sn.cell_mobile.clone();
        s.cell_start = sn.cell_start.clone();
        s.block_sums = sn.block_sums.clone();
        s.sorted = sn.sorted.clone();
        let c = sn.clock;
        s.clock = ClockR {
            elapsed: l(c.elapsed),
            dt: l(c.dt),
            frame_end: l(c.frame_end),
            dt_cfl: l(c.dt_cfl),
            step: c.step,
            bad_id: c.bad_id,
            bad_step: c.bad_step,
            bad_elapsed: l(c.bad_elapsed),
            elapsed_lo: l(c.elapsed_lo),
        };
        s.armed = sn.armed;
        Ok(())
    }

    fn set_frame_target(&mut self, interval: f64) -> anyhow::Result<()> {
        self.state.clock.frame_end = R::lit(interval);
        self.stage(Pass::FrameBegin);
        self.frame_first = true;
        Ok(())
    }

    fn save_state(&mut self, _last: &FrameData) -> anyhow::Result<Checkpoint> {
        let s = &self.state;
        let c = &s.clock;
        let clock: Vec<R> = vec![
            c.elapsed,
            c.dt,
            c.frame_end,
            c.dt_cfl,
            c.bad_elapsed,
            c.elapsed_lo,
        ];
        let ints = [c.step, c.bad_id, c.bad_step, s.armed as u32];
        let mut sections: Vec<(String, Vec<u8>)> = STATE_FIELDS
            .iter()
            .map(|fd| (fd.name.into(), s.field_bytes(fd.field).to_vec()))
            .collect();
        sections.push(("clock_real".into(), bytemuck::cast_slice(&clock).to_vec()));
        sections.push(("clock_int".into(), bytemuck::cast_slice(&ints).to_vec()));
        Ok(Checkpoint {
            engine: self.describe(),
            sections,
        })
    }

    fn set_scene(&mut self, scene: &Scene) -> anyhow::Result<()> {
        let c = Constants::from_scene(scene);
        crate::engine::stage_compatible(&self.constants, &c)?;
        self.params = Params::new(&c);
        self.passes = step_passes(scene);
        self.constants = c;
        Ok(())
    }

    fn set_cancel(&mut self, cancel: crate::cancel::Cancel) {
        self.cancel = cancel;
    }

    fn write_slots(&mut self, d: &FrameData, slots: &[usize]) -> anyhow::Result<()> {
        let s = &mut self.state;
        for &k in slots {
            anyhow::ensure!(k < s.pos.len(), "slot {k} out of range");
            for fd in STATE_FIELDS.iter().filter(|fd| fd.slot) {
                s.set_field_from_frame(fd.field, d, k);
            }
            s.rho_new[k] = R::lit(d.vel[k][3] as f64);
        }
        Ok(())
    }

    fn restore_state(&mut self, c: &Checkpoint) -> anyhow::Result<()> {
        anyhow::ensure!(
            c.engine == self.describe(),
            "the checkpoint is of engine {:?}, this run is {:?}",
            c.engine,
            self.describe()
        );
        let cr: Vec<R> = bytemuck::pod_collect_to_vec(c.section("clock_real")?);
        let ci: Vec<u32> = bytemuck::pod_collect_to_vec(c.section("clock_int")?);
        anyhow::ensure!(cr.len() == 6 && ci.len() == 4, "malformed checkpoint clock");
        let s = &mut self.state;
        for fd in &STATE_FIELDS {
            s.set_field_bytes(fd.field, c.section(fd.name)?)?;
        }
        s.clock = ClockR {
            elapsed: cr[0],
            dt: cr[1],
            frame_end: cr[2],
            dt_cfl: cr[3],
            bad_elapsed: cr[4],
            elapsed_lo: cr[5],
            step: ci[0],
            bad_id: ci[1],
            bad_step: ci[2],
        };
        s.armed = ci[3] != 0;
        Ok(())
    }
}
