//! Geometry → particles: lattice filling of bodies, wall layers, initial state.

use super::{parse_face, Body, CaseError, CaseFile, EosKind, PhaseName};
use crate::kernel::KernelKind;
use std::collections::BTreeMap;
use std::path::Path;

pub use crate::physics::{PHASE_AIR, PHASE_SOIL, PHASE_WALL, PHASE_WATER};

/// Most particles a scene may have (ids and counts are u32 on the GPU; beyond this the host
/// memory of the scene alone exceeds ~10 GB).
pub const MAX_PARTICLES: u64 = 100_000_000;

/// A material as the solver sees it. Index 0 of [`Scene::materials`] is always the wall.
#[derive(Clone, Debug)]
pub struct MaterialModel {
    pub name: String,
    pub phase: u32,
    /// Reference density ρ0 [kg/m³].
    pub rho0: f64,
    /// Sound speed c [m/s].
    pub sound_speed: f64,
    pub eos: EosKind,
    /// Monaghan artificial viscosity α [-].
    pub alpha: f64,
    /// Fluids: dynamic viscosity μ [Pa·s] (enters the Darcy drag only).
    pub viscosity: f64,
    /// The skeleton's constants, for soil materials.
    pub soil: Option<SoilModel>,
}

/// A soil material in engineering units (DESIGN §2.4).
#[derive(Clone, Copy, Debug)]
pub struct SoilModel {
    /// Young's modulus E [Pa].
    pub young: f64,
    /// Poisson's ratio ν [-].
    pub poisson: f64,
    /// Friction angle φ [rad].
    pub friction: f64,
    /// Cohesion c [Pa].
    pub cohesion: f64,
    /// Dilatancy angle ψ [rad].
    pub dilatancy: f64,
    pub elastic_only: bool,
    /// Artificial stress coefficient ε [-].
    pub artificial_stress: f64,
    /// Velocity damping ζ [1/s].
    pub damping: f64,
    /// Porosity n [-] (None: dry, impermeable).
    pub porosity: Option<f64>,
    /// Hydraulic conductivity k [m/s].
    pub conductivity: Option<f64>,
    /// The skeleton is held in place.
    pub fixed: bool,
    /// The μ(I) rheology's constants, when tan φ depends on the shear rate.
    pub inertial: Option<InertialFriction>,
}

/// The μ(I) friction law (GDR MiDi 2004; Jop, Forterre & Pouliquen 2006): tan φ becomes
/// μ(I) = μs + (μ2 − μs)/(I0/I + 1) at the inertial number I = γ̇ d/√(P/ρ_g).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InertialFriction {
    /// μ2 = tan φ at I → ∞ [-].
    pub mu_2: f64,
    /// I0 [-].
    pub i0: f64,
    /// d [m].
    pub grain_diameter: f64,
}

impl SoilModel {
    /// Bulk modulus K = E/(3(1−2ν)) [Pa].
    pub fn bulk(&self) -> f64 {
        self.young / (3.0 * (1.0 - 2.0 * self.poisson))
    }
    /// Shear modulus G = E/(2(1+ν)) [Pa].
    pub fn shear(&self) -> f64 {
        self.young / (2.0 * (1.0 + self.poisson))
    }
    /// P-wave speed √((K + 4G/3)/ρ) [m/s], the soil's signal speed for the time step.
    pub fn p_wave_speed(&self, rho: f64) -> f64 {
        ((self.bulk() + 4.0 * self.shear() / 3.0) / rho).sqrt()
    }
    pub fn params(&self) -> crate::physics::SoilParams<f64> {
        crate::physics::SoilParams::new(
            self.young,
            self.poisson,
            self.friction.tan(),
            self.cohesion,
            self.dilatancy.tan(),
            self.elastic_only,
        )
    }
}

/// Exponent γ of the Tait law (water).
pub const TAIT_GAMMA: f64 = 7.0;
/// Exponent γ of the adiabatic law: the heat capacity ratio of air (keep in sync with
/// `ADIABATIC_GAMMA` in shaders/shared/eos.wgsl).
pub const ADIABATIC_GAMMA: f64 = 1.4;

/// Default dynamic viscosities [Pa·s] at 20 °C.
pub const WATER_VISCOSITY: f64 = 1.0e-3;
pub const AIR_VISCOSITY: f64 = 1.8e-5;

/// Largest h/dp at which the cubic spline keeps still fluid on its square lattice (2-D tank,
/// cpu-f32, 1 s: at rest at 1.3; at 1.35 the speeds start to grow by 1 s, at 1.4 they reach
/// 4 % of √(gH) at 0.8 s, at 1.5 7 % at 0.4 s). The Wendland C2 kernel is at rest at 1.5.
pub const CUBIC_STABLE_H_OVER_DP: f64 = 1.3;

impl MaterialModel {
    /// Stiffness B = ρ0 c²/γ [Pa] of the Tait (γ = 7) and adiabatic (γ = 1.4) laws; the
    /// linear law's slope is c².
    pub fn tait_b(&self) -> f64 {
        let gamma = match self.eos {
            EosKind::Adiabatic => ADIABATIC_GAMMA,
            _ => TAIT_GAMMA,
        };
        self.rho0 * self.sound_speed * self.sound_speed / gamma
    }
    /// Density at pressure p (the inverse equation of state) [kg/m³].
    pub fn density_at(&self, p: f64) -> f64 {
        match self.eos {
            EosKind::Tait => self.rho0 * (1.0 + p / self.tait_b()).max(1e-6).powf(1.0 / TAIT_GAMMA),
            EosKind::Adiabatic => {
                self.rho0
                    * (1.0 + p / self.tait_b())
                        .max(1e-6)
                        .powf(1.0 / ADIABATIC_GAMMA)
            }
            EosKind::Linear => self.rho0 + p / (self.sound_speed * self.sound_speed),
        }
    }
}

/// The equation of state of a material: the one it names, else Tait for water and the
/// adiabatic law for air.
pub fn material_eos(m: &super::Material) -> EosKind {
    m.equation_of_state.unwrap_or(match m.phase {
        PhaseName::Air => EosKind::Adiabatic,
        _ => EosKind::Tait,
    })
}

/// The dynamic viscosity of a fluid material [Pa·s]: the one it names, else water's or air's.
pub fn material_viscosity(m: &super::Material) -> f64 {
    m.viscosity.unwrap_or(match m.phase {
        PhaseName::Air => AIR_VISCOSITY,
        _ => WATER_VISCOSITY,
    })
}

/// The initial state of a run: everything an engine needs, in particle-id order, world
/// coordinates, f64.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub case: CaseFile,
    pub dim: u32,
    /// Initial spacing dp [m].
    pub spacing: f64,
    /// Smoothing length h [m].
    pub h: f64,
    pub kernel: KernelKind,
    /// Gravity [m/s²] (3 components; the unused one is 0 in 2-D).
    pub gravity: [f64; 3],
    /// World position of the neighbour grid's lower corner [m]; engines store positions
    /// relative to it, which keeps f32 accuracy in domains far from the origin.
    pub grid_origin: [f64; 3],
    /// Extent of the neighbour grid [m]; particles that leave it are deactivated.
    pub grid_extent: [f64; 3],
    pub materials: Vec<MaterialModel>,
    pub pos: Vec<[f64; 3]>,
    pub vel: Vec<[f64; 3]>,
    /// Density ρ [kg/m³] (for fluids the partial density; equal to the true one without soil).
    pub density: Vec<f64>,
    /// Mass [kg] (per metre of thickness in 2-D).
    pub mass: Vec<f64>,
    /// Index into `materials`.
    pub material: Vec<u32>,
    /// Initial stress of soil particles [Pa], tension positive, [xx, yy, zz, xy, yz, zx]
    /// (zero for the others).
    pub stress: Vec<[f64; 6]>,
    /// Some porous soil starts with empty pores (no fluid at its lattice site): water entering
    /// them needs the renormalised continuity (see `effects`).
    pub empty_pores: bool,
    /// Ids from here on are the reservoir's pool: inactive at the start (= n() without one).
    pub pool_start: usize,
}

impl Scene {
    pub fn n(&self) -> usize {
        self.pos.len()
    }
    pub fn phase_of(&self, i: usize) -> u32 {
        self.materials[self.material[i] as usize].phase
    }
    /// Particle count per phase: [wall, water, air, soil].
    pub fn counts(&self) -> [usize; 4] {
        let mut c = [0; 4];
        for i in 0..self.n() {
            c[self.phase_of(i) as usize] += 1;
        }
        c
    }
    /// Largest sound speed of the scene's materials [m/s].
    pub fn max_sound_speed(&self) -> f64 {
        self.materials
            .iter()
            .skip(1)
            .map(|m| m.sound_speed)
            .fold(0.0, f64::max)
    }
    /// Warnings about a case that is valid but known to be fragile, for `run` and `info`.
    /// Air softer than a third of the water's stiffness (B_a < B_w/3): air at rest over water
    /// in a walled tank blows up at the walls within 0.15 s with B_a = 0.15 B_w, and stays at
    /// rest with 0.34 B_w and more (docs/VERIFICATION.md, "air over water").
    ///
    /// The cubic spline with h/dp above [`CUBIC_STABLE_H_OVER_DP`] in a scene of water alone:
    /// water at rest on the lattice rearranges by itself (the kernel's pairing instability),
    /// reaching 6–7 % of √(gH) within 0.3–0.7 s, and Wendland C2 keeps it at rest
    /// (docs/VERIFICATION.md, "still water and the kernel"). Not where soil or air is present:
    /// there Wendland is no verified cure (it stalls water entering empty pores and slows the
    /// bubble's start-up), so the documentation says it instead of a warning.
    pub fn warnings(&self) -> Vec<String> {
        let mut out = vec![];
        let fluids = |phase: u32| self.materials.iter().filter(move |m| m.phase == phase);
        let h_over_dp = self.case.simulation.h_over_spacing;
        let water_alone = self
            .materials
            .iter()
            .all(|m| m.phase == PHASE_WATER || m.phase == PHASE_WALL);
        if water_alone
            && self.kernel == KernelKind::CubicSpline
            && h_over_dp > CUBIC_STABLE_H_OVER_DP + 1e-9
        {
            out.push(format!(
                "the cubic spline at h_over_spacing = {h_over_dp} (above {CUBIC_STABLE_H_OVER_DP}) \
                 lets water at rest leave its lattice by itself (pairing instability: still water \
                 moves at up to 7 % of √(gH) within a second); use kernel = \"wendland_c2\" or \
                 h_over_spacing ≤ {CUBIC_STABLE_H_OVER_DP}"
            ));
        }
        for a in fluids(PHASE_AIR) {
            for w in fluids(PHASE_WATER) {
                let (ba, bw) = (a.tait_b(), w.tait_b());
                if ba < bw / 3.0 {
                    out.push(format!(
                        "air '{}' is softer than a third of water '{}' (B = ρ0 c²/γ = {ba:.3e} \
                         against {bw:.3e} Pa): air over water has blown up at walls in that \
                         range; raise the air's sound_speed to at least {:.0} m/s",
                        a.name,
                        w.name,
                        // B grows as c² whatever the equation of state.
                        a.sound_speed * (bw / 3.0 / ba).sqrt()
                    ));
                }
            }
        }
        out
    }
    /// Host-control periods per frame: frame_interval / control_interval (validated whole; 1
    /// without the key).
    pub fn control_periods(&self) -> usize {
        let s = &self.case.simulation;
        s.control_interval
            .map_or(1, |c| (s.frame_interval / c).round().max(1.0) as usize)
    }

    /// The time step at rest, C·h/c [s]: an upper bound of the first steps.
    pub fn estimated_dt(&self) -> f64 {
        self.case.simulation.cfl * self.h / self.max_sound_speed()
    }
    /// Kernel support radius 2h [m].
    pub fn support(&self) -> f64 {
        2.0 * self.h
    }
}

/// Cells of one kernel support over the scene's sites, as the engines' neighbour loops see
/// them: a whole number of cells over a periodic axis, wrapped keys and nearest images.
struct SiteCells {
    dim: usize,
    dmin: Vec<f64>,
    support: f64,
    period: [f64; 3],
    n_cells: [i64; 3],
}

impl SiteCells {
    fn new(scene: &Scene) -> Self {
        let support = scene.support();
        let mut period = [0.0f64; 3];
        let mut n_cells = [0i64; 3];
        for ax in &scene.case.domain.periodic {
            if let Some(a) = super::axis_index(ax) {
                period[a] = scene.case.domain.max[a] - scene.case.domain.min[a];
                n_cells[a] = ((period[a] / support).floor() as i64).max(1);
            }
        }
        SiteCells {
            dim: scene.dim as usize,
            dmin: scene.case.domain.min.clone(),
            support,
            period,
            n_cells,
        }
    }

    fn cell(&self, x: &[f64; 3]) -> [i64; 3] {
        let mut c = [0i64; 3];
        for a in 0..self.dim {
            c[a] = if self.period[a] > 0.0 {
                ((x[a] - self.dmin[a]) * self.n_cells[a] as f64 / self.period[a]).floor() as i64
            } else {
                ((x[a] - self.dmin[a]) / self.support).floor() as i64
            };
        }
        c
    }

    fn wrap(&self, mut k: [i64; 3]) -> [i64; 3] {
        for a in 0..3 {
            if self.period[a] > 0.0 {
                k[a] = k[a].rem_euclid(self.n_cells[a]);
            }
        }
        k
    }

    /// Distance to the nearest image (|d| < 1.5 L here: both lie in the box).
    fn distance(&self, x: &[f64; 3], y: &[f64; 3]) -> f64 {
        (0..3)
            .map(|a| {
                let mut d = x[a] - y[a];
                if self.period[a] > 0.0 {
                    if d >= 0.5 * self.period[a] {
                        d -= self.period[a];
                    } else if d <= -0.5 * self.period[a] {
                        d += self.period[a];
                    }
                }
                d * d
            })
            .sum::<f64>()
            .sqrt()
    }

    /// The keys of the cells within one support of cell `c`.
    fn near(&self, c: [i64; 3]) -> impl Iterator<Item = [i64; 3]> + '_ {
        let reach: i64 = if self.dim == 3 { 1 } else { 0 };
        (-reach..=reach).flat_map(move |dz| {
            (-1..=1).flat_map(move |dy| {
                (-1..=1).map(move |dx| self.wrap([c[0] + dx, c[1] + dy, c[2] + dz]))
            })
        })
    }
}

/// Water in the pores of soil: each fluid particle's mass and density become φ ρ0 dp^dim and
/// φ ρ(p), with φ the porosity the engines' `fluid_porosity` will compute at t = 0 (the same
/// kernel sums of the soil, the fluid and the walls, so the pore water starts at its intended
/// pressure rather than at a lattice error times the water's stiffness).
fn fill_pores(scene: &mut Scene) -> Vec<f64> {
    let summed = super::equal_mass_porosity(&scene.case).is_some();
    let grain: Vec<f64> = scene
        .materials
        .iter()
        .map(|m| match m.soil {
            Some(s) => match (s.porosity, s.conductivity) {
                (Some(n), Some(_)) => m.rho0 / (1.0 - n),
                _ => 0.0,
            },
            None => 0.0,
        })
        .collect();
    if grain.iter().all(|g| *g == 0.0) {
        return vec![1.0; scene.n()];
    }
    let kernel = crate::kernel::Kernel::<f64>::new(scene.kernel, scene.dim, scene.h);
    let support = scene.support();
    let grid = SiteCells::new(scene);
    let cell = |x: &[f64; 3]| grid.cell(x);
    let mut soil_cells: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    let mut wall_cells: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    let mut fluid_cells: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    let is_fluid = |m: &MaterialModel| m.phase == PHASE_WATER || m.phase == PHASE_AIR;
    for i in 0..scene.n() {
        if grain[scene.material[i] as usize] > 0.0 {
            soil_cells.entry(cell(&scene.pos[i])).or_default().push(i);
        } else if scene.materials[scene.material[i] as usize].phase == PHASE_WALL {
            wall_cells.entry(cell(&scene.pos[i])).or_default().push(i);
        } else if is_fluid(&scene.materials[scene.material[i] as usize]) {
            fluid_cells.entry(cell(&scene.pos[i])).or_default().push(i);
        }
    }
    // All φ first (from the true densities), then the partial masses and densities. Each
    // site's φ is its own sum: computed in parallel (10⁷ particles), the same in any order.
    use rayon::prelude::*;
    let scene_ref = &*scene;
    let phis: Vec<f64> = (0..scene_ref.n())
        .into_par_iter()
        .map(|i| {
            let scene = scene_ref;
            let m = &scene.materials[scene.material[i] as usize];
            if m.soil.is_some() || m.phase == PHASE_WALL {
                return 1.0;
            }
            let c = cell(&scene.pos[i]);
            let (mut solid, mut soil, mut fluid, mut wall) = (0.0, 0.0, 0.0, 0.0);
            let r = |j: usize| grid.distance(&scene.pos[i], &scene.pos[j]);
            for key in grid.near(c) {
                for &j in soil_cells.get(&key).into_iter().flatten() {
                    let rj = r(j);
                    if rj < support {
                        let w = kernel.w(rj);
                        solid += scene.mass[j] / grain[scene.material[j] as usize] * w;
                        soil += scene.mass[j] / scene.density[j] * w;
                    }
                }
                for &j in wall_cells.get(&key).into_iter().flatten() {
                    let rj = r(j);
                    if rj < support {
                        wall += scene.mass[j] / scene.density[j] * kernel.w(rj);
                    }
                }
                for &j in fluid_cells.get(&key).into_iter().flatten() {
                    let rj = r(j);
                    if rj < support {
                        // V = m/ρ̄ as the engines will see it: V_site ρ0/ρ(p).
                        // (m = ρ0 V_site before the fill: bit for bit ρ0 dp^dim on the
                        // soil's lattice, ρ0 V_site on the free water's own.)
                        fluid += scene.mass[j] / scene.density[j] * kernel.w(rj);
                    }
                }
            }
            crate::physics::porosity_from_sums(solid, soil, fluid, wall, summed)
        })
        .collect();
    for (i, phi) in phis.iter().enumerate() {
        scene.mass[i] *= phi;
        scene.density[i] *= phi;
    }
    phis
}

/// Equal-mass water: each water particle's mass set so that the engines' first summed density
/// (`cpu::fluid::summation_density`) is the density the start intends, φ ρ(p): on a lattice of
/// spacing s every site's kernel sum is the lattice's S = Σ_k W(|k| s), so a pore-water particle
/// (on the soil's lattice) takes n ρ(p)/S_dp and a free-water particle (on its own lattice of
/// s_f) ρ(p)/S_f, the pressure p its site's. A summed density has no memory of the start: on the
/// lattices as filled (m = ρ0 V_site) it would read S V_site ρ0, off ρ0 by up to a percent on the
/// soil's lattice at h = 1.5 dp, without the hydrostatic compression, and a stiff water turns
/// 0.1 % into ρ0 c² · 10⁻³ (400 Pa at c = 20 m/s, a 4 cm head). The masses vary with p alone,
/// smoothly, so the sum of a kernel over both lattices (the porosity's ramp across the soil's
/// surface) meets the porosity there (`physics::porosity_from_sums` with `summed`): the falling
/// head's column starts hydrostatic within 50 Pa. Matching each particle's own sum instead
/// (Jacobi sweeps m_i ← m_i ρ̄_i/Σ_j m_j W_ij, the ramp left out) rang from the ramp and the
/// free surface into the water: rows alternating 0 and 2.4 kPa. The masses end within 3 % of
/// n ρ0 dp^dim (the factor n is what matters).
fn calibrate_summed_masses(scene: &mut Scene, porosity: &[f64]) {
    let n = super::equal_mass_porosity(&scene.case).expect("equal-mass water");
    let kernel = crate::kernel::Kernel::<f64>::new(scene.kernel, scene.dim, scene.h);
    let (dp, dim) = (scene.spacing, scene.dim as usize);
    let sf = super::free_water_spacing(&scene.case, n);
    let (s_pore, s_free) = (kernel.lattice_sum(dp, dim), kernel.lattice_sum(sf, dim));
    let lo = scene.case.domain.min.clone();
    for i in 0..scene.n() {
        if scene.phase_of(i) != PHASE_WATER {
            continue;
        }
        // The soil's lattice has its sites at (k + ½) dp from the domain's corner; the free
        // water's at (k + ½) s_f, s_f = (5/8) dp or another ratio whose sites never meet them.
        let on_pore_lattice = (0..dim).all(|a| {
            let u = (scene.pos[i][a] - lo[a]) / dp - 0.5;
            (u - u.round()).abs() < 1e-6
        });
        // fill_pores scaled the density by φ: the site's true density ρ(p).
        let rho_true = scene.density[i] / porosity[i];
        scene.mass[i] = if on_pore_lattice {
            n * rho_true / s_pore
        } else {
            rho_true / s_free
        };
    }
}

/// A free-water site of the soil's lattice, kept for `fill_free_water`.
struct FreeWaterSite {
    material: u32,
    /// Pressure at the site [Pa].
    p: f64,
    /// Height of the site [m].
    z: f64,
    hydrostatic: bool,
    v: [f64; 3],
}

/// Equal-mass water (`simulation.equal_mass_water`): the free water fills its own lattice of
/// spacing s_f = dp·n^(1/dim) over the cells of the soil's lattice it occupies, each site of
/// mass ρ0 s_f^dim (n ρ0 dp^dim, a pore-water particle's) before the pore fill. A fine site's
/// pressure is its cell's, moved hydrostatically to its own height.
fn fill_free_water(scene: &mut Scene, free: &BTreeMap<[i64; 3], FreeWaterSite>, g_vert: f64) {
    let dim = scene.dim as usize;
    let dp = scene.spacing;
    let n = super::equal_mass_porosity(&scene.case).expect("equal-mass water");
    let sf = super::free_water_spacing(&scene.case, n);
    let (dmin, dmax) = (scene.case.domain.min.clone(), scene.case.domain.max.clone());
    let mut count = [1i64; 3];
    for a in 0..dim {
        count[a] = ((dmax[a] - dmin[a]) / sf).ceil() as i64;
    }
    for kz in 0..count[2] {
        for ky in 0..count[1] {
            for kx in 0..count[0] {
                let idx = [kx, ky, kz];
                let mut x = [0.0; 3];
                let mut cell = [0i64; 3];
                for a in 0..dim {
                    x[a] = dmin[a] + (idx[a] as f64 + 0.5) * sf;
                    cell[a] = ((x[a] - dmin[a]) / dp).floor() as i64;
                }
                if (0..dim).any(|a| x[a] >= dmax[a]) {
                    continue;
                }
                let Some(site) = free.get(&cell) else {
                    continue;
                };
                let m = &scene.materials[site.material as usize];
                let p = if site.hydrostatic {
                    site.p + m.rho0 * g_vert * (site.z - x[dim - 1])
                } else {
                    site.p
                };
                scene.pos.push(x);
                scene.vel.push(site.v);
                scene.density.push(m.density_at(p));
                scene.mass.push(m.rho0 * sf.powi(dim as i32));
                scene.material.push(site.material);
                scene.stress.push([0.0; 6]);
            }
        }
    }
}

/// Reference density of the scene's water [kg/m³] (1000 when there is none).
fn scene_water_density(materials: &[MaterialModel]) -> f64 {
    materials
        .iter()
        .find(|m| m.phase == PHASE_WATER)
        .map(|m| m.rho0)
        .unwrap_or(1000.0)
}

/// The geostatic stress at vertical effective stress magnitude `sv` = ρ g d [Pa]: σ_v = −sv,
/// σ_h = −K0 sv on both horizontal axes (in plane strain the out-of-plane one; for an elastic
/// confined medium ν(σ_h + σ_v) = K0 σ_v there too), and the shear `shear[a]` [Pa] between
/// horizontal axis a and the vertical. The shear is ρ g_a d where gravity has a horizontal
/// component g_a: the exact stress of an infinite layer under tilted gravity (an infinite slope
/// in its own frame), ∂σ_av/∂z + ρ g_a = 0 with no traction at the surface. When that state
/// lies outside the Drucker–Prager cone (a plastic soil with a small φ and a large ν, or a
/// layer tilted near its friction angle), the deviator is scaled back to 99 % of the cone so
/// the start is admissible; the soil then settles from slightly above its limiting state.
pub fn geostatic_stress(sm: &SoilModel, sv: f64, k0: f64, shear: [f64; 2], dim: usize) -> [f64; 6] {
    let mut s = [-k0 * sv, -k0 * sv, -k0 * sv, 0.0, 0.0, 0.0];
    s[dim - 1] = -sv;
    // [xx, yy, zz, xy, yz, zx]: the vertical is y in 2-D, z in 3-D.
    if dim == 2 {
        s[3] = shear[0];
    } else {
        s[5] = shear[0];
        s[4] = shear[1];
    }
    if sm.elastic_only || sv <= 0.0 {
        return s;
    }
    let p = sm.params();
    let (i1, sj2) = crate::physics::stress_invariants(&s);
    let limit = 0.99 * (p.k_c - p.alpha_phi * i1);
    if sj2 > limit && sj2 > 0.0 {
        let scale = limit.max(0.0) / sj2;
        let mean = i1 / 3.0;
        for v in s.iter_mut().take(3) {
            *v = mean + (*v - mean) * scale;
        }
        for v in s.iter_mut().skip(3) {
            *v *= scale;
        }
    }
    s
}

/// Twice the signed area of a polygon (shoelace).
pub fn polygon_area(poly: &[Vec<f64>]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (&poly[i], &poly[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

fn point_in_polygon(poly: &[Vec<f64>], x: f64, y: f64) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (xi, yi, xj, yj) = (poly[i][0], poly[i][1], poly[j][0], poly[j][1]);
        if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Whether a body that takes the share `share` of its sites takes lattice site `idx`: the
/// additive recurrence of Roberts' R_3 sequence, u = frac(Σ α_a i_a),
/// is near-uniform over every window of sites, so a share S gives S of the sites in any patch
/// of a few spacings (a kernel's reach) — unlike a random pick, which clusters.
pub fn takes_site(idx: [i64; 3], share: f64) -> bool {
    if share >= 1.0 {
        return true;
    }
    // α_a = 1/φ₃^(a+1), φ₃ = 1.2207440846 (the root of x⁴ = x + 1).
    const ALPHA: [f64; 3] = [
        0.819_172_513_396_164,
        0.671_043_606_703_789,
        0.549_700_477_901_970,
    ];
    let u: f64 = (0..3).map(|a| ALPHA[a] * idx[a] as f64).sum::<f64>();
    u.rem_euclid(1.0) < share
}

/// The scene's materials: index 0 is the wall, then the case's materials in name order, with
/// each name's index. The wall takes the water's equation of state (else the first fluid's): its
/// density only sets its volume, and the interface-weighted pressure of a water–wall pair must
/// weigh the two alike.
fn scene_materials(case: &CaseFile) -> (Vec<MaterialModel>, BTreeMap<String, u32>) {
    let first_fluid = case
        .materials
        .values()
        .find(|m| m.phase == PhaseName::Water)
        .or_else(|| case.materials.values().find(|m| m.phase != PhaseName::Soil));
    let wall_rho0 = first_fluid.map(|m| m.density).unwrap_or(1000.0);
    let mut materials = vec![MaterialModel {
        name: "wall".into(),
        phase: PHASE_WALL,
        rho0: wall_rho0,
        sound_speed: first_fluid.and_then(|m| m.sound_speed).unwrap_or(0.0),
        eos: first_fluid.map(material_eos).unwrap_or(EosKind::Tait),
        alpha: 0.0,
        viscosity: WATER_VISCOSITY,
        soil: None,
    }];
    let mut mat_index = BTreeMap::new();
    for (name, m) in &case.materials {
        mat_index.insert(name.clone(), materials.len() as u32);
        materials.push(MaterialModel {
            name: name.clone(),
            phase: match m.phase {
                PhaseName::Water => PHASE_WATER,
                PhaseName::Air => PHASE_AIR,
                PhaseName::Soil => PHASE_SOIL,
            },
            rho0: m.density,
            sound_speed: m.sound_speed.unwrap_or(0.0),
            eos: material_eos(m),
            alpha: m.artificial_viscosity,
            viscosity: material_viscosity(m),
            soil: None,
        });
        if m.phase == PhaseName::Soil {
            let sm = SoilModel {
                young: m.young_modulus.unwrap_or(0.0),
                poisson: m.poisson_ratio.unwrap_or(0.0),
                friction: super::soil_friction_angle(m),
                cohesion: m.cohesion,
                dilatancy: m.dilatancy_angle.to_radians(),
                elastic_only: m.elastic,
                artificial_stress: m.artificial_stress,
                damping: m.damping,
                porosity: super::soil_porosity(m),
                conductivity: m.hydraulic_conductivity,
                fixed: m.fixed,
                inertial: m.tan_friction_limit.map(|mu_2| InertialFriction {
                    mu_2,
                    i0: m.inertial_number_i0.expect("validated"),
                    grain_diameter: m.grain_diameter.expect("validated"),
                }),
            };
            let last = materials.last_mut().unwrap();
            last.sound_speed = sm.p_wave_speed(m.density);
            last.soil = Some(sm);
        }
    }
    (materials, mat_index)
}

/// Build the initial particle state of a validated case.
pub fn build_scene(case: &CaseFile, file: &Path) -> Result<Scene, CaseError> {
    let s = &case.simulation;
    let dim = s.dim as usize;
    let dp = s.spacing;
    let h = s.h_over_spacing * dp;
    let mut gravity = [0.0; 3];
    match &s.gravity {
        Some(g) => gravity[..dim].copy_from_slice(g),
        None => gravity[dim - 1] = -9.81,
    }
    let g_vert = -gravity[dim - 1];

    let (materials, mat_index) = scene_materials(case);

    let dmin = &case.domain.min;
    let site = |a: usize, i: i64| dmin[a] + (i as f64 + 0.5) * dp;
    let vol = dp.powi(dim as i32);

    check_lattice_size(case, dim, dp, h, file)?;
    // The steady seepage that `steady_seepage` water bodies start from.
    let seep = if case.bodies.iter().any(|b| b.steady_seepage) {
        Some(crate::seepage::SectionSeepage::solve_case(
            case, file, None,
        )?)
    } else {
        None
    };
    let seepage_head = |x: &[f64]| -> Option<f64> { seep.as_ref()?.pressure_head_near(x) };
    let sites = fill_sites(case, &materials, &mat_index, dim, dp, &seepage_head);
    if sites.is_empty() {
        return Err(CaseError::new(
            file,
            "bodies",
            "the bodies contain no particle site: make them larger than the spacing",
        ));
    }

    // The top of each lattice column of each body, for the hydrostatic start of fluids and the
    // geostatic start of soil under a sloping surface.
    let mut column_top: BTreeMap<(usize, i64, i64), f64> = BTreeMap::new();
    // ... and the water surface over each lattice column (for the buoyant weight of soil).
    // With it, the water saturation S of the body that sets it (its pores hold S of water).
    let mut water_top: BTreeMap<(i64, i64), (f64, f64)> = BTreeMap::new();
    for ((idx, layer), (bi, mi)) in &sites {
        let bi = *bi;
        let z_top = site(dim - 1, idx[dim - 1]) + 0.5 * dp;
        let col = if dim == 3 {
            (bi, idx[0], idx[1])
        } else {
            (bi, idx[0], 0)
        };
        let e = column_top.entry(col).or_insert(f64::NEG_INFINITY);
        *e = e.max(z_top);
        // The water table of the soil: the highest water site that fills soil pores (pore air
        // buoys the skeleton by ρ_a/ρ_w of that, nothing; a pond above acts through the pore
        // fluid's pressure, which the start carries in full). Water with `saturation` S < 1
        // shares the pores with air: the pore fluid's pressure, and with it the buoyancy, is
        // S of the water's (Bishop's χ = S, as the skeleton's pore-pressure force reads it).
        if *layer == 0
            && materials[*mi as usize].phase == PHASE_WATER
            && sites.contains_key(&(*idx, 1u8))
        {
            let share = case.bodies[bi].saturation.unwrap_or(1.0);
            let e = water_top
                .entry((col.1, col.2))
                .or_insert((f64::NEG_INFINITY, share));
            if z_top > e.0 {
                *e = (z_top, share);
            }
        }
    }
    // The soil of other bodies above each soil body in its lattice column (a lens inside a
    // levee is under the levee's soil above it): per (body, column) the mass per unit area of
    // the soil sites of other bodies above the body's own top [kg/m²], and per column the top
    // of all its soil [m].
    let mut soil_above: BTreeMap<(usize, i64, i64), f64> = BTreeMap::new();
    let mut soil_top: BTreeMap<(i64, i64), f64> = BTreeMap::new();
    {
        // Per lattice column: (z [m], body, ρ0 [kg/m³]) of each soil site.
        type ColumnSites = Vec<(f64, usize, f64)>;
        let mut soil_sites: BTreeMap<(i64, i64), ColumnSites> = BTreeMap::new();
        for ((idx, layer), (bi, mi)) in &sites {
            if *layer != 1 {
                continue;
            }
            let col = if dim == 3 {
                (idx[0], idx[1])
            } else {
                (idx[0], 0)
            };
            let z = site(dim - 1, idx[dim - 1]);
            soil_sites
                .entry(col)
                .or_default()
                .push((z, *bi, materials[*mi as usize].rho0));
            let e = soil_top.entry(col).or_insert(f64::NEG_INFINITY);
            *e = e.max(z + 0.5 * dp);
        }
        for (col, list) in &soil_sites {
            let mut bodies: Vec<usize> = list.iter().map(|s| s.1).collect();
            bodies.sort_unstable();
            bodies.dedup();
            for bi in bodies {
                let top = column_top[&(bi, col.0, col.1)];
                let above: f64 = list
                    .iter()
                    .filter(|s| s.1 != bi && s.0 > top)
                    .map(|s| s.2 * dp)
                    .sum();
                if above > 0.0 {
                    soil_above.insert((bi, col.0, col.1), above);
                }
            }
        }
    }
    // The lattice columns whose pore water a steady-seepage body put there.
    let seepage_pore_water: BTreeMap<(i64, i64), ()> = sites
        .iter()
        .filter(|((idx, layer), (bi, _))| {
            *layer == 0 && case.bodies[*bi].steady_seepage && sites.contains_key(&(*idx, 1u8))
        })
        .map(|((idx, _), _)| ((idx[0], if dim == 3 { idx[1] } else { 0 }), ()))
        .collect();
    // Porous soil whose pores hold no fluid at some site: water may enter empty pores there.
    let empty_pores = sites.iter().any(|((idx, layer), (_, mi))| {
        *layer == 1
            && materials[*mi as usize]
                .soil
                .is_some_and(|sm| sm.conductivity.is_some())
            && !sites.contains_key(&(*idx, 0u8))
    });
    let rho_water = scene_water_density(&materials);
    // Excess pore pressure of each fluid site (the soil at the same site carries it at t = 0).
    let excess = |bi: usize, z: f64| -> f64 {
        match &case.bodies[bi].excess_pressure {
            Some(e) => {
                let o = e.origin.unwrap_or(dmin[dim - 1]);
                e.amplitude * (2.0 * std::f64::consts::PI * (z - o) / e.wavelength).cos()
            }
            None => 0.0,
        }
    };
    let excess_at: BTreeMap<[i64; 3], f64> = sites
        .iter()
        .filter(|((_, layer), (bi, _))| *layer == 0 && case.bodies[*bi].excess_pressure.is_some())
        .map(|((idx, _), (bi, _))| (*idx, excess(*bi, site(dim - 1, idx[dim - 1]))))
        .collect();

    // Hydrostatic start: ρ0 g (top − z) below the top of the body's lattice column, plus, where
    // that column
    // lies under another hydrostatic fluid body (a bubble in water), that body's pressure at
    // the interface.
    let fluid_site = |idx: &[i64; 3]| sites.get(&(*idx, 0u8)).copied();
    let rho0_of: Vec<f64> = materials.iter().map(|m| m.rho0).collect();
    // The top site of each fluid site's unbroken run of its own body up its lattice column,
    // found once per column from the top down (the sites are ordered with the vertical index
    // last, so a column's sites come in ascending height): walking up from every site instead
    // costs the column's height per particle, seconds at 10⁵ particles.
    let v = dim - 1;
    let mut run_top: BTreeMap<[i64; 3], [i64; 3]> = BTreeMap::new();
    for ((idx, layer), (bi, _)) in sites.iter().rev() {
        if *layer != 0 {
            continue;
        }
        let mut above = *idx;
        above[v] += 1;
        let top = match fluid_site(&above) {
            Some((bj, _)) if bj == *bi => run_top[&above],
            _ => *idx,
        };
        run_top.insert(*idx, top);
    }
    let hydrostatic_pressure = |idx: &[i64; 3]| -> f64 {
        let v = dim - 1;
        let mut p = 0.0;
        let mut cur = *idx;
        let Some((mut bi, mut mi)) = fluid_site(&cur) else {
            return 0.0;
        };
        loop {
            let rho0 = rho0_of[mi as usize];
            let z = site(v, cur[v]);
            // The top of this body in this column.
            let k = run_top[&cur];
            let mut above = k;
            above[v] += 1;
            match fluid_site(&above) {
                Some((bj, mj)) if bj != bi && case.bodies[bj].hydrostatic => {
                    // Up to the interface between the two bodies, then on through the other.
                    let z_face = site(v, k[v]) + 0.5 * dp;
                    let rho_above = rho0_of[mj as usize];
                    // p(face) = p(above) + ρ_above g dp/2; p(above) comes next round.
                    p += rho0 * g_vert * (z_face - z) + rho_above * g_vert * 0.5 * dp;
                    cur = above;
                    bi = bj;
                    mi = mj;
                }
                _ => {
                    // Below the top of this body's own lattice column (the Dupuit start under a
                    // sloping water table; for a flat-topped body the body's top).
                    let col = if dim == 3 {
                        (bi, cur[0], cur[1])
                    } else {
                        (bi, cur[0], 0)
                    };
                    p += rho0 * g_vert * (column_top[&col] - z);
                    return p;
                }
            }
        }
    };

    let mut scene = Scene {
        empty_pores,
        name: file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "case".into()),
        case: case.clone(),
        dim: s.dim,
        spacing: dp,
        h,
        kernel: s.kernel,
        gravity,
        grid_origin: [0.0; 3],
        grid_extent: [0.0; 3],
        materials,
        pos: vec![],
        vel: vec![],
        density: vec![],
        mass: vec![],
        material: vec![],
        stress: vec![],
        pool_start: 0,
    };

    // Sites are iterated in (k, j, i) order of the BTreeMap key [i, j, k]... sort by z, y, x
    // so that ids run along x fastest, like a lattice.
    let mut ordered: Vec<_> = sites.iter().collect();
    ordered.sort_by_key(|((idx, layer), _)| (idx[2], idx[1], idx[0], *layer));
    // Equal-mass water: the free water's sites of the soil's lattice, refilled on its own.
    let equal_mass = super::equal_mass_porosity(case).is_some();
    let mut free_water: BTreeMap<[i64; 3], FreeWaterSite> = BTreeMap::new();
    for ((idx, layer), &(bi, mi)) in ordered {
        let b = &case.bodies[bi];
        let m = &scene.materials[mi as usize];
        let mut x = [0.0; 3];
        for a in 0..dim {
            x[a] = site(a, idx[a]);
        }
        let p = if b.steady_seepage {
            m.rho0 * g_vert * seepage_head(&x[..dim]).unwrap_or(0.0).max(0.0)
        } else if b.hydrostatic {
            hydrostatic_pressure(idx)
        } else {
            0.0
        } + excess(bi, x[dim - 1]);
        if equal_mass && *layer == 0 && !sites.contains_key(&(*idx, 1u8)) {
            let mut v = [0.0; 3];
            if let Some(bv) = &b.velocity {
                v[..dim].copy_from_slice(bv);
            }
            free_water.insert(
                *idx,
                FreeWaterSite {
                    material: mi,
                    p,
                    z: x[dim - 1],
                    hydrostatic: b.hydrostatic,
                    v,
                },
            );
            continue;
        }
        let mut stress = [0.0; 6];
        let rho = match &m.soil {
            Some(sm) => {
                if b.geostatic {
                    let col = if dim == 3 {
                        (bi, idx[0], idx[1])
                    } else {
                        (bi, idx[0], 0)
                    };
                    let z = x[dim - 1];
                    let depth = column_top[&col] - z;
                    let above = soil_above.get(&col).copied().unwrap_or(0.0);
                    let top = soil_top[&(col.1, col.2)];
                    // Below the water table the skeleton carries its buoyant weight only.
                    let (submerged, share) = water_top
                        .get(&(col.1, col.2))
                        .map(|&(wt, share)| ((wt.min(top) - z).max(0.0), share))
                        .unwrap_or((0.0, 1.0));
                    let n = sm.porosity.unwrap_or(0.0);
                    // The effective stress: the total vertical stress less the pore pressure,
                    // the steady seepage's where it starts the pore water, else hydrostatic
                    // under the column's water table.
                    let sv = match seepage_pore_water.get(&(col.1, col.2)) {
                        Some(_) => {
                            let pore = rho_water
                                * g_vert
                                * seepage_head(&x[..dim]).unwrap_or(0.0).max(0.0);
                            // Ponded water over the column (the river over its slope) weighs on
                            // it by its pressure at the soil's surface.
                            let mut surface = x;
                            surface[dim - 1] = top;
                            let pond = rho_water
                                * g_vert
                                * seepage_head(&surface[..dim]).unwrap_or(0.0).max(0.0);
                            g_vert * (m.rho0 * depth + above + n * share * rho_water * submerged)
                                + pond
                                - pore
                        }
                        None => {
                            g_vert
                                * (m.rho0 * depth + above
                                    - (1.0 - n) * share * rho_water * submerged)
                        }
                    };
                    let k0 = b.k0.unwrap_or(sm.poisson / (1.0 - sm.poisson));
                    // The along-layer weight of the pore water reaches the skeleton by the drag
                    // of the seepage it drives, so the skeleton carries the saturated weight's
                    // shear.
                    let column_mass = m.rho0 * depth + above + n * share * rho_water * submerged;
                    // Along x, and in 3-D along y: the horizontal axes.
                    let shear_y = if dim == 3 { gravity[1] } else { 0.0 };
                    let shear = [gravity[0] * column_mass, shear_y * column_mass];
                    stress = geostatic_stress(sm, sv, k0, shear, dim);
                }
                // An excess pore pressure at this site: the skeleton carries it as after an
                // instant one-dimensional load: the total vertical stress σ'_v − p unchanged,
                // σ'_h by the oedometric ratio K0 (tension positive).
                if let Some(pe) = excess_at.get(idx) {
                    let k0 = b.k0.unwrap_or(sm.poisson / (1.0 - sm.poisson));
                    for (a, st) in stress.iter_mut().take(3).enumerate() {
                        *st += if a == dim - 1 { *pe } else { k0 * *pe };
                    }
                }
                m.rho0
            }
            None => m.density_at(p),
        };
        let mut v = [0.0; 3];
        if let Some(bv) = &b.velocity {
            v[..dim].copy_from_slice(bv);
        }
        scene.pos.push(x);
        scene.vel.push(v);
        scene.density.push(rho);
        scene.mass.push(m.rho0 * vol);
        scene.material.push(mi);
        scene.stress.push(stress);
    }

    if !free_water.is_empty() {
        fill_free_water(&mut scene, &free_water, g_vert);
    }
    let (grow_lo, grow_hi) = add_walls(&mut scene);
    // After the walls: the porosity counts the walls' share of a kernel.
    let porosity = fill_pores(&mut scene);
    if equal_mass {
        calibrate_summed_masses(&mut scene, &porosity);
    }
    add_reservoir_pool(&mut scene, &mat_index);
    let (dmin, dmax) = (&case.domain.min, &case.domain.max);
    for a in 0..dim {
        scene.grid_origin[a] = dmin[a] - grow_lo[a] as f64 * dp;
        scene.grid_extent[a] = (dmax[a] - dmin[a]) + (grow_lo[a] + grow_hi[a]) as f64 * dp;
    }
    Ok(scene)
}

/// Refuse a scene that cannot be stored before filling anything: the lattice of the domain
/// grown by its walls bounds the particle count (a mistyped spacing must not hang the machine).
// `!(x <= limit)` on purpose: a NaN bound is refused too.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn check_lattice_size(
    case: &CaseFile,
    dim: usize,
    dp: f64,
    h: f64,
    file: &Path,
) -> Result<(), CaseError> {
    let (dmin, dmax) = (&case.domain.min, &case.domain.max);
    let layers_est = case
        .domain
        .wall_layers
        .map(|l| l as f64)
        .unwrap_or((2.0 * h / dp).ceil());
    let sites_bound: f64 = (0..dim)
        .map(|a| (dmax[a] - dmin[a]) / dp + 2.0 * layers_est + 1.0)
        .product();
    // Equal-mass water fills its free water on a lattice of s_f = dp·n^(1/dim): 1/n as many
    // sites (a mistyped porosity of 1e-12 must not fill 10¹⁵ of them).
    let free_bound: f64 = super::equal_mass_porosity(case).map_or(0.0, |n| {
        let sf = super::free_water_spacing(case, n);
        (0..dim).map(|a| (dmax[a] - dmin[a]) / sf + 1.0).product()
    });
    let bound = sites_bound + free_bound;
    if !(bound <= MAX_PARTICLES as f64) {
        let lattice = if free_bound > 0.0 {
            " (the free water on its equal-mass lattice of spacing dp·n^(1/dim))"
        } else {
            ""
        };
        return Err(CaseError::new(
            file,
            "simulation.spacing",
            format!(
                "the domain holds up to {bound:.3e} particles at this spacing{lattice}, above the limit of {MAX_PARTICLES}: use a larger spacing or a smaller domain"
            ),
        ));
    }
    Ok(())
}

/// A body's bounding box [lo, hi) in the domain's axes.
pub(crate) fn body_bounds(
    b: &Body,
    dim: usize,
    dmin: &[f64],
    dmax: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    if let Some(bx) = &b.box_shape {
        return (bx.min.clone(), bx.max.clone());
    }
    if let Some(c) = &b.circle {
        return (
            c.center.iter().map(|x| x - c.radius).collect(),
            c.center.iter().map(|x| x + c.radius).collect(),
        );
    }
    let poly = b.polygon.as_ref().unwrap();
    let mut lo = vec![0.0; dim];
    let mut hi = vec![0.0; dim];
    lo[0] = poly.iter().map(|v| v[0]).fold(f64::INFINITY, f64::min);
    hi[0] = poly.iter().map(|v| v[0]).fold(f64::NEG_INFINITY, f64::max);
    lo[dim - 1] = poly.iter().map(|v| v[1]).fold(f64::INFINITY, f64::min);
    hi[dim - 1] = poly.iter().map(|v| v[1]).fold(f64::NEG_INFINITY, f64::max);
    if dim == 3 {
        let e = b.extrude.clone().unwrap_or(vec![dmin[1], dmax[1]]);
        lo[1] = e[0];
        hi[1] = e[1];
    }
    (lo, hi)
}

/// Whether the site at `x` (inside the body's bounds [lo, hi)) lies in the body's shape.
pub(crate) fn body_contains(b: &Body, x: &[f64], lo: &[f64], hi: &[f64]) -> bool {
    let dim = x.len();
    (0..dim).all(|a| x[a] >= lo[a] && x[a] < hi[a])
        && match &b.polygon {
            Some(poly) => point_in_polygon(poly, x[0], x[dim - 1]),
            None => true,
        }
        && match &b.circle {
            Some(c) => {
                let r2: f64 = (0..dim).map(|a| (x[a] - c.center[a]).powi(2)).sum();
                r2 < c.radius * c.radius
            }
            None => true,
        }
}

/// The lattice sites the bodies fill, body by body, keyed by (lattice index, layer) with the
/// body's and material's index. Bodies fill two layers (DESIGN §2.1): the fluid layer (water,
/// air, layer 0) and the solid layer (soil, layer 1), which overlap — water fills the pores of
/// soil at the same site. Within a layer a later body replaces an earlier one at the same site.
fn fill_sites(
    case: &CaseFile,
    materials: &[MaterialModel],
    mat_index: &BTreeMap<String, u32>,
    dim: usize,
    dp: f64,
    seepage_head: &dyn Fn(&[f64]) -> Option<f64>,
) -> BTreeMap<([i64; 3], u8), (usize, u32)> {
    let (dmin, dmax) = (&case.domain.min, &case.domain.max);
    let site = |a: usize, i: i64| dmin[a] + (i as f64 + 0.5) * dp;
    let mut sites = BTreeMap::new();
    for (bi, b) in case.bodies.iter().enumerate() {
        let mi = mat_index[&b.material];
        let layer = (materials[mi as usize].phase == PHASE_SOIL) as u8;
        let (lo, hi) = body_bounds(b, dim, dmin, dmax);
        let mut range = [(0i64, 0i64); 3];
        for a in 0..dim {
            let i0 = ((lo[a] - dmin[a]) / dp - 0.5).ceil() as i64;
            let i1 = ((hi[a] - dmin[a]) / dp - 0.5).floor() as i64;
            range[a] = (i0.max(0), i1);
        }
        for k in range[2].0..=range[2].1 {
            for j in range[1].0..=range[1].1 {
                for i in range[0].0..=range[0].1 {
                    let idx = [i, j, k];
                    let x: Vec<f64> = (0..dim).map(|a| site(a, idx[a])).collect();
                    let inside_domain = (0..dim).all(|a| x[a] > dmin[a] && x[a] < dmax[a]);
                    // A steady-seepage body takes the soil's saturated pores alone.
                    let saturated = || {
                        !b.steady_seepage || seepage_head(&x[..dim]).is_some_and(|psi| psi >= 0.0)
                    };
                    if inside_domain
                        && body_contains(b, &x, &lo, &hi)
                        && takes_site(idx, b.saturation.unwrap_or(1.0))
                        && saturated()
                    {
                        sites.insert((idx, layer), (bi, mi));
                    }
                }
            }
        }
    }
    sites
}

/// Walls: the lattice sites of the domain box grown by `wall_layers` on each walled face,
/// outside the domain itself, appended to the scene. Returns the layers added below and above
/// the domain along each axis.
fn add_walls(scene: &mut Scene) -> ([i64; 3], [i64; 3]) {
    let case = &scene.case;
    let (dim, dp, h) = (scene.dim as usize, scene.spacing, scene.h);
    let (dmin, dmax) = (case.domain.min.clone(), case.domain.max.clone());
    let site = |a: usize, i: i64| dmin[a] + (i as f64 + 0.5) * dp;
    let layers = case
        .domain
        .wall_layers
        .map(|l| l as i64)
        .unwrap_or(((2.0 * h) / dp - 1e-9).ceil() as i64);
    let mut grow_lo = [0i64; 3];
    let mut grow_hi = [0i64; 3];
    for w in &case.domain.walls {
        let (a, is_max) = parse_face(w, dim).unwrap();
        if is_max {
            grow_hi[a] = layers;
        } else {
            grow_lo[a] = layers;
        }
    }
    let n_in: Vec<i64> = (0..dim)
        .map(|a| ((dmax[a] - dmin[a]) / dp).round() as i64)
        .collect();
    let mut wall_range = [(0i64, 0i64); 3];
    for a in 0..dim {
        wall_range[a] = (-grow_lo[a], n_in[a] - 1 + grow_hi[a]);
    }
    let wall_m = &scene.materials[0];
    let (wall_rho, wall_mass) = (wall_m.rho0, wall_m.rho0 * dp.powi(dim as i32));
    for k in wall_range[2].0..=wall_range[2].1 {
        for j in wall_range[1].0..=wall_range[1].1 {
            for i in wall_range[0].0..=wall_range[0].1 {
                let idx = [i, j, k];
                let x: Vec<f64> = (0..dim).map(|a| site(a, idx[a])).collect();
                let inside_domain = (0..dim).all(|a| x[a] > dmin[a] && x[a] < dmax[a]);
                if inside_domain {
                    continue;
                }
                let mut p = [0.0; 3];
                p[..dim].copy_from_slice(&x);
                scene.pos.push(p);
                scene.vel.push([0.0; 3]);
                scene.density.push(wall_rho);
                scene.mass.push(wall_mass);
                scene.material.push(0);
                scene.stress.push([0.0; 6]);
            }
        }
    }
    (grow_lo, grow_hi)
}

/// The reservoir's pool: inactive water particles, last in id order (at the domain's lower
/// corner until the reservoir places them).
fn add_reservoir_pool(scene: &mut Scene, mat_index: &BTreeMap<String, u32>) {
    scene.pool_start = scene.pos.len();
    let Some(r) = &scene.case.reservoir else {
        return;
    };
    let dim = scene.dim as usize;
    let mi = mat_index[&r.material];
    let m = &scene.materials[mi as usize];
    // The mass of a site of the lattice the reservoir fills (equal-mass water: s_f^dim ρ0).
    let ds = crate::reservoir::site_spacing(scene);
    let (rho0, mass) = (m.rho0, m.rho0 * ds.powi(dim as i32));
    let mut corner = [0.0; 3];
    corner[..dim].copy_from_slice(&scene.case.domain.min[..dim]);
    for _ in 0..r.pool {
        scene.pos.push(corner);
        scene.vel.push([0.0; 3]);
        scene.density.push(rho0);
        scene.mass.push(mass);
        scene.material.push(mi);
        scene.stress.push([0.0; 6]);
    }
}
