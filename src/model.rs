//! Physical and numerical constants, computed once on the host from the scene.
//!
//! [`Constants`] holds them in f64 for the CPU engine; [`SimParams`] is the same set as the
//! uniform struct the shaders read.

use crate::case::{EosKind, Scene, WallSlip};
use bytemuck::{Pod, Zeroable};

/// Most materials a scene may have (the wall included): the size of the uniform array.
pub const MAX_MATERIALS: usize = 8;
/// Threads per workgroup of the per-particle and per-cell stages unless the adapter's context
/// chooses another (`gpu::GpuContext::workgroup_size`; `WG`, a pipeline constant, in
/// `shaders/shared/params.wgsl`).
pub const WORKGROUP: u32 = 64;
/// Elements per block of the grid scan (keep in sync with `SCAN_BLOCK` in the scan shaders).
pub const SCAN_BLOCK: u32 = 256;
/// Grid cells per support radius. Cells of h (not 2h) with loops over ±2 cells visit 42 % fewer
/// candidate pairs in 3-D (31 % in 2-D); measured 1.3–1.6× faster on both engines
/// (docs/BENCHMARKS.md).
pub const CELL_REACH: u32 = 2;
/// Info flag: the particle left the grid and takes no further part (keep in sync with
/// `INACTIVE` in `shaders/shared/params.wgsl`).
pub const INACTIVE: u32 = 0x8000_0000;
/// Info flags: bits 0–7 the material index, bits 8–10 the phase (so neighbour loops need no
/// material lookup to skip a layer), bit 31 INACTIVE. Keep in sync with `shaders/shared/params.wgsl`.
pub const MATERIAL_MASK: u32 = 0xff;
pub const PHASE_SHIFT: u32 = 8;
pub fn info_flags(material: u32, phase: u32) -> u32 {
    material | (phase << PHASE_SHIFT)
}
pub fn material_index(flags: u32) -> usize {
    (flags & MATERIAL_MASK) as usize
}
pub fn phase_bits(flags: u32) -> u32 {
    (flags >> PHASE_SHIFT) & 7
}
/// `Clock::bad_id` when no particle failed the watchdog.
pub const NO_PARTICLE: u32 = 0xFFFF_FFFF;

/// Equation-of-state codes (keep in sync with `EOS_*` in `shaders/shared/params.wgsl`).
pub const EOS_TAIT: u32 = 0;
pub const EOS_LINEAR: u32 = 1;
pub const EOS_ADIABATIC: u32 = 2;

/// One material as the shaders see it. Keep in sync with `Material` in
/// `shaders/shared/params.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct MaterialParams {
    /// Reference density ρ0 [kg/m³].
    pub rho0: f32,
    /// Sound speed c [m/s].
    pub sound_speed: f32,
    /// Stiffness B = ρ0 c²/γ [Pa] of the Tait (γ = 7) and adiabatic (γ = 1.4) laws.
    pub tait_b: f32,
    /// Monaghan artificial viscosity α [-].
    pub alpha: f32,
    /// Phase code (PHASE_*).
    pub phase: u32,
    /// Equation of state (EOS_*).
    pub eos: u32,
    /// MATERIAL_FIXED: the particles of this material never move.
    pub flags: u32,
    /// Fluids: the Darcy drag scale ρ_w g μ/μ_w [kg/(m²·s²)] (ρ_w, μ_w of the scene's water, g
    /// standard): the drag coefficient of a soil of conductivity k on this fluid at saturation S
    /// is (n S)² drag_scale/(k k_r(S)).
    pub drag_scale: f32,
}

/// `MaterialParams::flags` bit: a fixed material (keep in sync with params.wgsl).
pub const MATERIAL_FIXED: u32 = 1;
/// Gravity that converts a hydraulic conductivity k into a permeability, μ/κ = ρ_w g/k [m/s²]:
/// k is defined with standard gravity whatever the scene's gravity (keep in sync with
/// `G_STANDARD` in soil.wgsl).
pub const G_STANDARD: f64 = 9.81;

/// The uniform block of every stage. Keep in sync with `Params` in
/// `shaders/shared/params.wgsl` (a test checks size and offsets).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct SimParams {
    /// Gravity [m/s²] (xyz, w unused).
    pub gravity: [f32; 4],
    /// Grid extent [m] (xyz, w unused). Positions are relative to the grid origin.
    pub grid_extent: [f32; 4],
    /// Cells along x, y, z, and their product n_cells (the sentinel cell n_cells holds
    /// inactive particles).
    pub grid_dims: [u32; 4],
    /// Dispatch sizes in workgroups along x: particles, cells (+ sentinel), scan blocks, 1. A
    /// count above the adapter's per-dimension limit is split over y (`groups_y`); shaders
    /// flatten (x, y) and skip the excess.
    pub groups: [u32; 4],
    pub groups_y: [u32; 4],
    pub n_particles: u32,
    pub dim: u32,
    pub kernel_kind: u32,
    /// 0 free slip, 1 no slip.
    pub wall_slip: u32,
    /// Smoothing length h [m].
    pub h: f32,
    /// Support radius 2h [m].
    pub support: f32,
    /// Grid cell size, ≥ the support [m].
    pub cell_size: f32,
    /// Kernel normalisation σ_d [m^-dim].
    pub kernel_sigma: f32,
    /// Courant number [-].
    pub cfl: f32,
    /// η² = 0.01 h², the regulariser of 1/r² [m²].
    pub eta2: f32,
    /// δ-SPH coefficient [-]; 0 = off.
    pub density_diffusion: f32,
    /// dp^dim, the initial particle volume [m^dim].
    pub particle_volume: f32,
    /// Watchdog: a speed above this is a blow-up [m/s].
    pub speed_limit: f32,
    /// Watchdog: density ratio ρ/ρ0 allowed band [-].
    pub density_ratio_lo: f32,
    pub density_ratio_hi: f32,
    /// Largest allowed step [s].
    pub dt_max: f32,
    /// Cells per support radius: neighbour loops visit ±cell_reach cells (cell = 2h/cell_reach).
    pub cell_reach: u32,
    /// Bit 2a (2a+1): the min (max) face of axis a is lined with walls.
    pub walled_faces: u32,
    /// Initial particle spacing dp [m].
    pub spacing: f32,
    /// Scan blocks: ⌈(n_cells + 1)/SCAN_BLOCK⌉.
    pub n_blocks: u32,
    /// 1 when soil and water share the domain (porosity, pore pressure, drag), else 0.
    pub coupled: u32,
    /// Exactly 1.0: the shaders multiply a Kahan sum by it so that no compiler can prove
    /// (a + b) − a = b and drop the compensation (lavapipe's LLVM did).
    pub unit: f32,
    /// 1 when air and soil share the domain: saturation, relative permeability and air drag.
    pub unsaturated: u32,
    /// 1 when the density diffusion removes the density's linear part through the gradient the
    /// last force loop gathered (Antuono et al. 2010), 0 for the hydrostatic part alone.
    pub density_gradient: u32,
    /// 1 when the continuity's velocity divergence takes the renormalised kernel gradient
    /// B_i⁻¹ ∇W_ij (`fluid_density`), 0 for ∇W_ij.
    pub renormalised_continuity: u32,
    /// 1 when the drag along the soil's surface on a free-fluid particle takes the share
    /// (1 − φ_f)/(1 − n) (`drag`), 0 for the whole drag in every direction.
    pub drag_surface_share: u32,
    /// Wall contact distance r0 = WALL_CONTACT · dp [m] (`fluid_forces`), 0 without it.
    pub wall_contact: f32,
    /// 1 when the water's partial density is its kernel sum (`fluid_density`), 0 for the
    /// continuity.
    pub summation_density: u32,
    /// 1/h [m^-1] as the CPU engine divides it (f32: 1 / f32(h)), so that q = r·(1/h) rounds
    /// alike on both engines (a shader's own 1.0/h need not be correctly rounded: GL's is not).
    pub inv_h: f32,
    pub _pad_inv_h: [u32; 3],
    /// The domain box (without wall layers) relative to the grid origin [m]: a fluid particle
    /// past the first wall layer (half a spacing beyond a walled face) has penetrated the wall.
    pub domain_lo: [f32; 4],
    pub domain_hi: [f32; 4],
    /// Per axis: the period L [m] of a periodic axis, 0 otherwise.
    pub period: [f32; 4],
    /// Per axis: cells per metre of a periodic axis (a whole number of cells spans L), 0 otherwise.
    pub cell_inv: [f32; 4],
    pub materials: [MaterialParams; MAX_MATERIALS],
    /// Soil constants per material (zero for the others).
    pub soil: [SoilMaterialParams; MAX_MATERIALS],
}

/// Simulation clock and watchdog state, on the GPU a storage buffer written only by the
/// `frame_begin` and `dt_reduce` stages (and `bad_id` by `kick`). Keep in sync with `Clock` in
/// `shaders/shared/params.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq, Default)]
pub struct Clock {
    /// Time since the frame began [s] (f32 on the GPU is accurate enough within a frame; the
    /// host keeps absolute time in f64).
    pub elapsed: f32,
    /// Step of the current step [s] (0 when the frame is done).
    pub dt: f32,
    /// Frame length [s], set by the host at frame start.
    pub frame_end: f32,
    /// Time step from the CFL condition at the last reduction [s].
    pub dt_cfl: f32,
    /// Steps taken (all frames).
    pub step: u32,
    /// Smallest id of a particle that failed the watchdog, or NO_PARTICLE.
    pub bad_id: u32,
    /// Step at which the watchdog fired.
    pub bad_step: u32,
    /// Time into the frame at which the watchdog fired [s].
    pub bad_elapsed: f32,
    /// Kahan compensation of `elapsed` (the negated low-order part lost by the last additions),
    /// so that long frames of small steps do not stall or drift in f32.
    pub elapsed_lo: f32,
}

/// Constants in f64, for the CPU engine and for building [`SimParams`].
#[derive(Clone, Debug)]
pub struct Constants {
    pub dim: u32,
    pub gravity: [f64; 3],
    pub grid_extent: [f64; 3],
    pub grid_dims: [u32; 3],
    pub n_particles: u32,
    pub kernel: crate::kernel::KernelKind,
    pub no_slip: bool,
    pub h: f64,
    pub support: f64,
    pub cell_size: f64,
    pub cfl: f64,
    pub eta2: f64,
    pub density_diffusion: f64,
    /// The density diffusion removes the linear part of the density through its renormalised
    /// gradient (Antuono et al. 2010); false: only the hydrostatic part (Fourtakas et al. 2019).
    pub density_gradient: bool,
    /// See [`SimParams::renormalised_continuity`].
    pub renormalised_continuity: bool,
    /// See [`SimParams::summation_density`].
    pub summation_density: bool,
    /// See [`SimParams::drag_surface_share`].
    pub drag_surface_share: bool,
    /// See [`SimParams::wall_contact`] [m].
    pub wall_contact: f64,
    pub particle_volume: f64,
    pub speed_limit: f64,
    pub density_ratio_lo: f64,
    pub density_ratio_hi: f64,
    pub dt_max: f64,
    /// Cells per support radius (see [`SimParams::cell_reach`]).
    pub cell_reach: u32,
    /// See [`SimParams::walled_faces`], [`SimParams::domain_lo`].
    pub walled_faces: u32,
    pub spacing: f64,
    pub domain_lo: [f64; 3],
    pub domain_hi: [f64; 3],
    /// See [`SimParams::period`], [`SimParams::cell_inv`].
    pub period: [f64; 3],
    pub cell_inv: [f64; 3],
    pub materials: Vec<MaterialParams64>,
    /// Soil constants per material (zero for the others).
    pub soil: Vec<crate::physics::SoilParams<f64>>,
    /// Soil and water share the domain.
    pub coupled: bool,
    /// Air and soil share the domain (see [`SimParams::unsaturated`]).
    pub unsaturated: bool,
}

#[derive(Clone, Copy, Debug)]
pub struct MaterialParams64 {
    pub flags: u32,
    pub rho0: f64,
    pub sound_speed: f64,
    pub tait_b: f64,
    pub alpha: f64,
    pub phase: u32,
    pub eos: u32,
    /// See [`MaterialParams::drag_scale`].
    pub drag_scale: f64,
}

impl Constants {
    pub fn from_scene(scene: &Scene) -> Self {
        let dim = scene.dim;
        let support = scene.support();
        let cell_reach = CELL_REACH;
        let cell_size = support / cell_reach as f64;
        let mut grid_dims = [1u32; 3];
        let (mut period, mut cell_inv) = ([0.0; 3], [0.0; 3]);
        for a in 0..dim as usize {
            grid_dims[a] = ((scene.grid_extent[a] / cell_size).ceil() as u32).max(1);
            if scene
                .case
                .domain
                .periodic
                .iter()
                .any(|ax| crate::case::axis_index(ax) == Some(a))
            {
                // A whole number of cells of at least cell_size spans the period, so that the
                // ±cell_reach cells around a cell cover the support across the seam too.
                let l = scene.grid_extent[a];
                let n = ((l / cell_size).floor() as u32).max(1);
                grid_dims[a] = n;
                period[a] = l;
                cell_inv[a] = n as f64 / l;
            }
        }
        // The hydraulic conductivity k is the water's: μ/κ = ρ_w g/k for the scene's water.
        let water = scene
            .materials
            .iter()
            .find(|m| m.phase == crate::physics::PHASE_WATER);
        let (rho_w, mu_w) = water
            .map(|m| (m.rho0, m.viscosity))
            .unwrap_or((1000.0, crate::case::geometry::WATER_VISCOSITY));
        let materials: Vec<MaterialParams64> = scene
            .materials
            .iter()
            .map(|m| MaterialParams64 {
                drag_scale: rho_w * G_STANDARD * (m.viscosity / mu_w),
                flags: if m.soil.is_some_and(|s| s.fixed) {
                    MATERIAL_FIXED
                } else {
                    0
                },
                rho0: m.rho0,
                sound_speed: m.sound_speed,
                tait_b: m.tait_b(),
                alpha: m.alpha,
                phase: m.phase,
                eos: match m.eos {
                    EosKind::Tait => EOS_TAIT,
                    EosKind::Linear => EOS_LINEAR,
                    EosKind::Adiabatic => EOS_ADIABATIC,
                },
            })
            .collect();
        let soil = scene
            .materials
            .iter()
            .map(|m| match &m.soil {
                Some(sm) => {
                    let mut p = sm.params();
                    p.artificial_stress = sm.artificial_stress;
                    p.damping = sm.damping;
                    if let (Some(n), Some(k)) = (sm.porosity, sm.conductivity) {
                        p.grain_density = m.rho0 / (1.0 - n);
                        p.conductivity = k;
                    }
                    if let Some(inr) = &sm.inertial {
                        // ρ_g of I: the grains' density where a porosity is given, else the
                        // material's.
                        let rho_g = sm.porosity.map_or(m.rho0, |n| m.rho0 / (1.0 - n));
                        p.mu_2 = inr.mu_2;
                        p.inertial_i0 = inr.i0;
                        p.inertial_scale = inr.grain_diameter * rho_g.sqrt();
                    }
                    p
                }
                None => crate::physics::SoilParams::new(0.0, 0.0, 0.0, 0.0, 0.0, true),
            })
            .collect();
        let c_max = scene.max_sound_speed();
        let mut walled_faces = 0u32;
        for w in &scene.case.domain.walls {
            if let Some((axis, is_max)) = crate::case::parse_face(w, dim as usize) {
                walled_faces |= 1 << (2 * axis + is_max as usize);
            }
        }
        let (mut domain_lo, mut domain_hi) = ([0.0; 3], [0.0; 3]);
        for a in 0..dim as usize {
            domain_lo[a] = scene.case.domain.min[a] - scene.grid_origin[a];
            domain_hi[a] = scene.case.domain.max[a] - scene.grid_origin[a];
        }
        Constants {
            dim,
            gravity: scene.gravity,
            grid_extent: scene.grid_extent,
            grid_dims,
            n_particles: scene.n() as u32,
            kernel: scene.kernel,
            no_slip: scene.case.domain.wall_slip == WallSlip::NoSlip,
            h: scene.h,
            support,
            cell_size,
            cfl: scene.case.simulation.cfl,
            eta2: 0.01 * scene.h * scene.h,
            density_diffusion: scene.case.simulation.density_diffusion,
            density_gradient: crate::effects::has(scene, crate::effects::Effect::DensityGradient),
            renormalised_continuity: crate::effects::has(
                scene,
                crate::effects::Effect::RenormalisedContinuity,
            ),
            summation_density: crate::effects::has(scene, crate::effects::Effect::SummationDensity),
            drag_surface_share: scene.case.simulation.drag_surface_share,
            wall_contact: if scene.case.simulation.wall_contact {
                crate::physics::WALL_CONTACT * scene.spacing
            } else {
                0.0
            },
            particle_volume: scene.spacing.powi(dim as i32),
            speed_limit: 2.0 * c_max,
            density_ratio_lo: 0.5,
            density_ratio_hi: 1.5,
            dt_max: scene.case.simulation.frame_interval,
            cell_reach,
            walled_faces,
            spacing: scene.spacing,
            domain_lo,
            domain_hi,
            period,
            cell_inv,
            materials,
            soil,
            coupled: crate::effects::has(scene, crate::effects::Effect::PorousCoupling),
            unsaturated: crate::effects::has(scene, crate::effects::Effect::PartialSaturation),
        }
    }

    pub fn n_cells(&self) -> u32 {
        self.grid_dims[0] * self.grid_dims[1] * self.grid_dims[2]
    }

    /// Whether the force loop gathers the next step's density gradient, which is then part of
    /// the exact state (`cpu::fluid::gradient_in_forces`' rule; `effects::step_passes` gives
    /// such scenes `reorder_fluid`).
    pub fn gradient_in_forces(&self) -> bool {
        self.density_gradient
    }

    /// Whether the state holds a density gradient (`effects::holds_density_gradient`).
    pub fn holds_density_gradient(&self) -> bool {
        crate::effects::holds_density_gradient(self.coupled, self.density_gradient)
    }

    /// The uniform block with dispatches of `workgroup` threads per group split so that no
    /// dimension exceeds `max_groups_x`.
    pub fn sim_params_split(&self, max_groups_x: u32, workgroup: u32) -> SimParams {
        let n_cells = self.n_cells();
        let groups = |n: u32, per: u32| n.div_ceil(per).max(1);
        let total = [
            groups(self.n_particles, workgroup),
            groups(n_cells + 1, workgroup),
            groups(n_cells + 1, SCAN_BLOCK),
            1,
        ];
        let gx = total.map(|g| g.min(max_groups_x));
        let gy = total.map(|g| g.div_ceil(max_groups_x));
        let mut materials = [MaterialParams::zeroed(); MAX_MATERIALS];
        for (d, m) in materials.iter_mut().zip(&self.materials) {
            *d = MaterialParams {
                rho0: m.rho0 as f32,
                sound_speed: m.sound_speed as f32,
                tait_b: m.tait_b as f32,
                alpha: m.alpha as f32,
                phase: m.phase,
                eos: m.eos,
                flags: m.flags,
                drag_scale: m.drag_scale as f32,
            };
        }
        let mut soil = [SoilMaterialParams::zeroed(); MAX_MATERIALS];
        for (d, m) in soil.iter_mut().zip(&self.soil) {
            *d = SoilMaterialParams::from(m);
        }
        let g = &self.gravity;
        let e = &self.grid_extent;
        SimParams {
            gravity: [g[0] as f32, g[1] as f32, g[2] as f32, 0.0],
            grid_extent: [e[0] as f32, e[1] as f32, e[2] as f32, 0.0],
            grid_dims: [
                self.grid_dims[0],
                self.grid_dims[1],
                self.grid_dims[2],
                n_cells,
            ],
            groups: gx,
            groups_y: gy,
            n_particles: self.n_particles,
            dim: self.dim,
            kernel_kind: self.kernel as u32,
            wall_slip: self.no_slip as u32,
            h: self.h as f32,
            support: self.support as f32,
            cell_size: self.cell_size as f32,
            kernel_sigma: crate::kernel::kernel_sigma(self.kernel, self.dim, self.h) as f32,
            cfl: self.cfl as f32,
            eta2: self.eta2 as f32,
            density_diffusion: self.density_diffusion as f32,
            particle_volume: self.particle_volume as f32,
            speed_limit: self.speed_limit as f32,
            density_ratio_lo: self.density_ratio_lo as f32,
            density_ratio_hi: self.density_ratio_hi as f32,
            dt_max: self.dt_max as f32,
            cell_reach: self.cell_reach,
            walled_faces: self.walled_faces,
            spacing: self.spacing as f32,
            n_blocks: total[2],
            coupled: self.coupled as u32,
            unit: 1.0,
            unsaturated: self.unsaturated as u32,
            density_gradient: self.density_gradient as u32,
            renormalised_continuity: self.renormalised_continuity as u32,
            drag_surface_share: self.drag_surface_share as u32,
            wall_contact: self.wall_contact as f32,
            summation_density: self.summation_density as u32,
            inv_h: 1.0 / (self.h as f32),
            _pad_inv_h: [0; 3],
            domain_lo: [
                self.domain_lo[0] as f32,
                self.domain_lo[1] as f32,
                self.domain_lo[2] as f32,
                0.0,
            ],
            domain_hi: [
                self.domain_hi[0] as f32,
                self.domain_hi[1] as f32,
                self.domain_hi[2] as f32,
                0.0,
            ],
            period: [
                self.period[0] as f32,
                self.period[1] as f32,
                self.period[2] as f32,
                0.0,
            ],
            cell_inv: [
                self.cell_inv[0] as f32,
                self.cell_inv[1] as f32,
                self.cell_inv[2] as f32,
                0.0,
            ],
            materials,
            soil,
        }
    }
}

/// A soil material as the shaders see it. Keep in sync with `SoilMaterial` in
/// `shaders/shared/soil.wgsl` (a test checks the layout).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct SoilMaterialParams {
    pub bulk: f32,
    pub shear: f32,
    pub alpha_phi: f32,
    pub k_c: f32,
    pub alpha_psi: f32,
    pub elastic_only: u32,
    /// Artificial stress coefficient ε [-].
    pub artificial_stress: f32,
    /// Velocity damping ζ [1/s].
    pub damping: f32,
    /// Grain density ρ_g = ρ̄_s0/(1 − n0) [kg/m³] (0: dry soil).
    pub grain_density: f32,
    /// Hydraulic conductivity k [m/s] (0: impermeable).
    pub conductivity: f32,
    /// μ(I): μs, μ2, I0 [-] and d √ρ_g (0: rate-independent), see
    /// `physics::inertial_alpha_phi`.
    pub mu_s: f32,
    pub mu_2: f32,
    pub inertial_i0: f32,
    pub inertial_scale: f32,
    pub _pad: [u32; 2],
}

impl From<&crate::physics::SoilParams<f64>> for SoilMaterialParams {
    fn from(m: &crate::physics::SoilParams<f64>) -> Self {
        SoilMaterialParams {
            bulk: m.bulk as f32,
            shear: m.shear as f32,
            alpha_phi: m.alpha_phi as f32,
            k_c: m.k_c as f32,
            alpha_psi: m.alpha_psi as f32,
            elastic_only: m.elastic_only as u32,
            artificial_stress: m.artificial_stress as f32,
            damping: m.damping as f32,
            grain_density: m.grain_density as f32,
            conductivity: m.conductivity as f32,
            mu_s: m.mu_s as f32,
            mu_2: m.mu_2 as f32,
            inertial_i0: m.inertial_i0 as f32,
            inertial_scale: m.inertial_scale as f32,
            _pad: [0; 2],
        }
    }
}
