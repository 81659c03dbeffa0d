//! The physics shared by every layer above it: phase codes, the precision trait, and the closed
//! forms the engines, the case builder and the host controls (reservoir, vent) evaluate alike.
//! Keep the constants in sync with `shaders/shared/params.wgsl` and `shaders/shared/soil.wgsl`.

use num_traits::Float;

/// Phase codes as written to `phase.npy` and read by the shaders (keep in sync with
/// `PHASE_*` in `shaders/shared/params.wgsl`).
pub const PHASE_WALL: u32 = 0;
pub const PHASE_WATER: u32 = 1;
pub const PHASE_AIR: u32 = 2;
pub const PHASE_SOIL: u32 = 3;

/// A float the CPU engine can run in.
pub trait Real: Float + Send + Sync + std::fmt::Debug + Default + bytemuck::Pod + 'static {
    fn lit(x: f64) -> Self {
        Self::from(x).unwrap()
    }
}
impl Real for f32 {}
impl Real for f64 {}

/// Water and air: the weakly compressible fluids.
#[inline]
pub fn is_fluid(phase: u32) -> bool {
    phase == PHASE_WATER || phase == PHASE_AIR
}

/// Wall contact distance [dp]: a fluid particle nearer than WALL_CONTACT · dp to a wall particle
/// is pushed back by a spring of its own stiffness, a = c²/(dp r0) (r0 − r) (`fluid_forces` in
/// both engines; the case key `simulation.wall_contact = false` turns it off). Zero at rest,
/// where the nearest wall particle is a spacing away. Why:
/// the wall's Adami pressure is an average over the fluid beside it, so a particle in suction
/// there (pore water leaving a soil face over a floor, at −2 kPa where hydrostatic is +300 Pa)
/// gives the wall its own low pressure and is pushed through by the water above it:
/// `cases/dupuit_dam_2d.toml` went through its floor at 0.16 s; with this (and its drain acting
/// every 5 ms, `simulation.control_interval`) it runs for 8 s and more.
pub const WALL_CONTACT: f64 = 0.7;

/// Smallest porosity a fluid particle may see: keeps ρ̄/φ finite where soil packs closer than
/// its lattice (keep in sync with `POROSITY_MIN` in soil.wgsl).
pub const POROSITY_MIN: f64 = 0.05;

/// Smallest open share of a kernel, 1 − Σ_wall V W, that bounds χ's denominator (keep in sync
/// with soil.wgsl): a fluid particle pressed into a wall's corner keeps a finite χ.
pub const OPEN_SPACE_MIN: f64 = 0.25;

/// Share of the soil's kernel sum Σ_soil V W that its own pore water is taken to fill in the
/// fluid's sum Σ_fluid V W (keep in sync with soil.wgsl). Fluid beyond it is free water or air
/// outside the soil. 1 would be exact for pore water that tiles its pores; the pore water's
/// continuity density does not track its packing, and its sum falls to 0.6–0.9 of the soil's
/// in a seeping column (the falling head), which read as free space at 1 and held the inflow
/// back to half of Darcy's rate. At 0.8 pore water up to (CHI_GAIN − 1 + 0.8) = 1.05 times the
/// soil's sum still reads as pore water, so a mixture's surface against vacuum keeps χ = 1.
pub const PORE_WATER_SHARE: f64 = 0.8;

/// φ from the sums Σ_soil (m/ρ_g) W, Σ_soil V W, Σ_fluid V W and Σ_wall V W (see
/// `cpu::coupling::fluid_porosity`). χ is the soil's share of the occupied part of the kernel: the soil plus
/// the free fluid (the fluid beyond PORE_WATER_SHARE of the soil's sum), at most the kernel's
/// open space 1 − Σ_wall V W. Against a pond the occupied space is the whole open kernel, so χ
/// falls across the soil's surface whatever the pore water's packing; against vacuum it is the
/// soil's own sum, so pore water at the surface stays in its pores (χ = 1).
///
/// `summed`: the fluid's partial density is its kernel sum (`simulation.equal_mass_water`).
/// Then χ is the soil's share of the open kernel, Σ_soil V W/(1 − Σ_wall V W), without the
/// gain: the sum ρ̄ = Σ m W averages the pore water (n ρ0) and the free water (ρ0) over the
/// kernel with the soil's own weights, and ρ̄/φ is the true density only where φ averages alike.
/// The gained χ saturates before the soil fills the kernel: across a pond's bed it read the top
/// row of pore water at +16–20 % of ρ0 at rest (the falling head's start: 100–140 kPa, the
/// pond thrown out of the domain) and the free water over it at −5 to −10 % (p = 0: a void
/// band). Against vacuum this χ falls too, and the surface's summed water reads a pressure of
/// 0 there, as at any free surface.
#[inline]
pub fn porosity_from_sums<R: Real>(solid: R, soil: R, fluid: R, wall: R, summed: bool) -> R {
    if soil <= R::zero() {
        return R::one();
    }
    let open = (R::one() - wall).max(R::lit(OPEN_SPACE_MIN));
    let chi = if summed {
        (soil / open).min(R::one())
    } else {
        let free = (fluid - R::lit(PORE_WATER_SHARE) * soil).max(R::zero());
        let occupied = (soil + free).min(open);
        (R::lit(CHI_GAIN) * soil / occupied).min(R::one())
    };
    (R::one() - chi * (solid / soil))
        .max(R::lit(POROSITY_MIN))
        .min(R::one())
}

/// Gain of the soil-presence fraction χ (see `cpu::coupling::fluid_porosity`): χ saturates at 1 where the
/// soil's kernel sum reaches 1/CHI_GAIN of the occupied kernel, so the lattices' ±2 % sum noise
/// inside soil never shows (keep in sync with soil.wgsl).
pub const CHI_GAIN: f64 = 1.25;

/// Elastic–perfectly plastic Drucker–Prager soil, constants derived once from the engineering
/// ones. Keep in sync with `SoilMaterial` in `shaders/shared/soil.wgsl`.
#[derive(Clone, Copy, Debug)]
pub struct SoilParams<R> {
    /// Bulk modulus K = E/(3(1−2ν)) [Pa].
    pub bulk: R,
    /// Shear modulus G = E/(2(1+ν)) [Pa].
    pub shear: R,
    /// α_φ = tan φ/√(9 + 12 tan²φ) [-] (plane-strain match to Mohr–Coulomb, Bui et al. 2008).
    pub alpha_phi: R,
    /// k_c = 3c/√(9 + 12 tan²φ) [Pa].
    pub k_c: R,
    /// α_ψ, as α_φ with the dilatancy angle ψ (ψ = 0: no plastic volume change).
    pub alpha_psi: R,
    /// Skip the plastic return (an elastic material).
    pub elastic_only: bool,
    /// Artificial stress coefficient ε [-] (Gray, Monaghan & Swift 2001).
    pub artificial_stress: R,
    /// Velocity damping ζ [1/s] of the quasi-static settling option.
    pub damping: R,
    /// Grain density ρ_g [kg/m³] (0: dry soil).
    pub grain_density: R,
    /// Hydraulic conductivity k [m/s] (0: impermeable).
    pub conductivity: R,
    /// μ(I): tan φ at rest, μs [-] (the tan φ of α_φ).
    pub mu_s: R,
    /// μ(I): tan φ at a large inertial number, μ2 [-].
    pub mu_2: R,
    /// μ(I): I0 [-].
    pub inertial_i0: R,
    /// μ(I): d √ρ_g [m (kg/m³)^½], so that I = γ̇ d √ρ_g/√P (0: tan φ does not depend on
    /// the shear rate).
    pub inertial_scale: R,
}

impl<R: Real> SoilParams<R> {
    /// From Young's modulus E [Pa], Poisson's ratio ν, tan φ, cohesion c [Pa] and tan ψ.
    pub fn new(
        young: f64,
        poisson: f64,
        tan_phi: f64,
        cohesion: f64,
        tan_psi: f64,
        elastic_only: bool,
    ) -> Self {
        let l = R::lit;
        let d_phi = (9.0 + 12.0 * tan_phi * tan_phi).sqrt();
        let d_psi = (9.0 + 12.0 * tan_psi * tan_psi).sqrt();
        SoilParams {
            bulk: l(young / (3.0 * (1.0 - 2.0 * poisson))),
            shear: l(young / (2.0 * (1.0 + poisson))),
            alpha_phi: l(tan_phi / d_phi),
            k_c: l(3.0 * cohesion / d_phi),
            alpha_psi: l(tan_psi / d_psi),
            elastic_only,
            artificial_stress: R::zero(),
            damping: R::zero(),
            grain_density: R::zero(),
            conductivity: R::zero(),
            mu_s: l(tan_phi),
            mu_2: l(tan_phi),
            inertial_i0: R::one(),
            inertial_scale: R::zero(),
        }
    }

    /// The same constants in another precision.
    pub fn cast<S: Real>(&self) -> SoilParams<S> {
        let c = |x: R| S::lit(x.to_f64().unwrap());
        SoilParams {
            bulk: c(self.bulk),
            shear: c(self.shear),
            alpha_phi: c(self.alpha_phi),
            k_c: c(self.k_c),
            alpha_psi: c(self.alpha_psi),
            elastic_only: self.elastic_only,
            artificial_stress: c(self.artificial_stress),
            damping: c(self.damping),
            grain_density: c(self.grain_density),
            conductivity: c(self.conductivity),
            mu_s: c(self.mu_s),
            mu_2: c(self.mu_2),
            inertial_i0: c(self.inertial_i0),
            inertial_scale: c(self.inertial_scale),
        }
    }
}

/// The Drucker–Prager friction coefficient α_φ of one stress update. Rate-independent soil:
/// the material's. With μ(I) (GDR MiDi 2004; Jop, Forterre & Pouliquen 2006): the inertial
/// number I = γ̇ d √ρ_g/√P of the shear rate γ̇ = √(2 D′:D′) (D′ the deviatoric strain rate;
/// γ̇ is the shear rate of a simple shear) and the mean pressure P = −I₁/3 of the trial stress,
/// then μ(I) = μs + (μ2 − μs) I/(I0 + I) in place of tan φ in α_φ = tan φ/√(9 + 12 tan²φ),
/// so that at rest the soil is the rate-independent one. In steady simple shear (plastic flow
/// only, ψ = 0: the normal stresses equal) the cone gives τ/P = 3 α_φ = μ/√(1 + 4μ²/3). Where
/// P ≤ 0 (the grains out of contact) the friction is μs. Twin: inertial_alpha_phi in
/// shaders/shared/soil.wgsl.
pub fn inertial_alpha_phi<R: Real>(m: &SoilParams<R>, rate: &[R; 6], i1: R) -> R {
    let z = R::zero();
    let pressure = -i1 / R::lit(3.0);
    if m.inertial_scale <= z || pressure <= z {
        return m.alpha_phi;
    }
    let mean = (rate[0] + rate[1] + rate[2]) / R::lit(3.0);
    let (dx, dy, dz) = (rate[0] - mean, rate[1] - mean, rate[2] - mean);
    let dd = dx * dx
        + dy * dy
        + dz * dz
        + R::lit(2.0) * (rate[3] * rate[3] + rate[4] * rate[4] + rate[5] * rate[5]);
    let shear_rate = (R::lit(2.0) * dd).sqrt();
    let inertial = shear_rate * m.inertial_scale / pressure.sqrt();
    let mu = m.mu_s + (m.mu_2 - m.mu_s) * inertial / (m.inertial_i0 + inertial);
    mu / (R::lit(9.0) + R::lit(12.0) * mu * mu).sqrt()
}

/// I₁ = tr σ and √J₂ of a stress.
pub fn stress_invariants<R: Real>(s: &[R; 6]) -> (R, R) {
    let i1 = s[0] + s[1] + s[2];
    let m = i1 / R::lit(3.0);
    let (dx, dy, dz) = (s[0] - m, s[1] - m, s[2] - m);
    let j2 = R::lit(0.5) * (dx * dx + dy * dy + dz * dz) + s[3] * s[3] + s[4] * s[4] + s[5] * s[5];
    (i1, j2.max(R::zero()).sqrt())
}
