//! The soil skeleton's constitutive update (DESIGN §2.4): Jaumann stress rate and the
//! Drucker–Prager return with a tension cut-off. The CPU twin of `soil_stress_update` in
//! `shaders/shared/soil.wgsl`; both engines' soil stress stage will call it per particle.
//!
//! Stress is tension-positive, stored as [xx, yy, zz, xy, yz, zx]. In plane strain (2-D)
//! ε̇_zz = 0 and σ_zz is the out-of-plane stress.

use super::Real;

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
        }
    }
}

/// I₁ = tr σ and √J₂ of a stress.
pub fn stress_invariants<R: Real>(s: &[R; 6]) -> (R, R) {
    let i1 = s[0] + s[1] + s[2];
    let m = i1 / R::lit(3.0);
    let (dx, dy, dz) = (s[0] - m, s[1] - m, s[2] - m);
    let j2 = R::lit(0.5) * (dx * dx + dy * dy + dz * dz) + s[3] * s[3] + s[4] * s[4] + s[5] * s[5];
    (i1, j2.max(R::zero()).sqrt())
}

/// The yield function f = α_φ I₁ + √J₂ − k_c (f ≤ 0: admissible).
pub fn yield_function<R: Real>(m: &SoilParams<R>, s: &[R; 6]) -> R {
    let (i1, sj2) = stress_invariants(s);
    m.alpha_phi * i1 + sj2 - m.k_c
}

/// The result of one constitutive update.
#[derive(Clone, Copy, Debug)]
pub struct StressUpdate<R> {
    pub stress: [R; 6],
    /// Equivalent plastic strain increment √(2/3 Δε_p:Δε_p) of this step [-].
    pub plastic_strain: R,
}

/// One step of the stress: the Jaumann rate
/// σ̇ = 2G(ε̇ − ⅓ tr ε̇ I) + K tr ε̇ I + ω·σ − σ·ω (ω_ij = ½(∂v_i/∂x_j − ∂v_j/∂x_i), given as
/// [ω_xy, ω_yz, ω_zx]), an explicit trial σ* = σ + dt σ̇, then — unless elastic — the tension
/// cut-off (I₁ beyond the apex k_c/α_φ is moved back to it) and the Drucker–Prager return.
/// The return is exact for this linear cone: with the potential g = α_ψ I₁ + √J₂,
/// Δλ = f*/(G + 9 K α_φ α_ψ), √J₂ ← √J₂* − G Δλ, I₁ ← I₁* − 9 K α_ψ Δλ; when √J₂ would turn
/// negative the stress returns to the apex.
pub fn soil_stress_update<R: Real>(
    m: &SoilParams<R>,
    sigma: &[R; 6],
    strain_rate: &[R; 6],
    spin: &[R; 3],
    dt: R,
) -> StressUpdate<R> {
    let l = R::lit;
    let (two, three) = (l(2.0), l(3.0));
    let e = strain_rate;
    let tr = e[0] + e[1] + e[2];
    let s = sigma;
    // Full tensors, row-major: σ and ω.
    let sg = [[s[0], s[3], s[5]], [s[3], s[1], s[4]], [s[5], s[4], s[2]]];
    let (wxy, wyz, wzx) = (spin[0], spin[1], spin[2]);
    let w = [
        [R::zero(), wxy, -wzx],
        [-wxy, R::zero(), wyz],
        [wzx, -wyz, R::zero()],
    ];
    // ω·σ − σ·ω, the corotational part.
    let mut rot = [[R::zero(); 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            let mut acc = R::zero();
            for k in 0..3 {
                acc = acc + w[a][k] * sg[k][b] - sg[a][k] * w[k][b];
            }
            rot[a][b] = acc;
        }
    }
    let lam = m.bulk - two * m.shear / three; // K − 2G/3
    let mut t = [R::zero(); 6];
    t[0] = s[0] + dt * (two * m.shear * e[0] + lam * tr + rot[0][0]);
    t[1] = s[1] + dt * (two * m.shear * e[1] + lam * tr + rot[1][1]);
    t[2] = s[2] + dt * (two * m.shear * e[2] + lam * tr + rot[2][2]);
    t[3] = s[3] + dt * (two * m.shear * e[3] + rot[0][1]);
    t[4] = s[4] + dt * (two * m.shear * e[4] + rot[1][2]);
    t[5] = s[5] + dt * (two * m.shear * e[5] + rot[0][2]);
    if m.elastic_only {
        return StressUpdate {
            stress: t,
            plastic_strain: R::zero(),
        };
    }
    let (mut i1, sj2) = stress_invariants(&t);
    let apex = if m.alpha_phi > R::zero() {
        m.k_c / m.alpha_phi
    } else {
        l(f64::MAX)
    };
    // Tension cut-off: no mean stress beyond the apex.
    if m.alpha_phi > R::zero() && i1 > apex {
        let shift = (i1 - apex) / three;
        t[0] = t[0] - shift;
        t[1] = t[1] - shift;
        t[2] = t[2] - shift;
        i1 = apex;
    }
    let f = m.alpha_phi * i1 + sj2 - m.k_c;
    if f <= R::zero() {
        return StressUpdate {
            stress: t,
            plastic_strain: R::zero(),
        };
    }
    let dl = f / (m.shear + l(9.0) * m.bulk * m.alpha_phi * m.alpha_psi);
    let mut sj2_new = sj2 - m.shear * dl;
    let mut i1_new = i1 - l(9.0) * m.bulk * m.alpha_psi * dl;
    let mut dl_used = dl;
    if sj2_new <= R::zero()
        || m.alpha_phi * i1_new + sj2_new - m.k_c > l(1e-6) * (m.k_c.abs() + i1_new.abs())
    {
        // Past the apex: return to it (cohesionless: zero stress).
        sj2_new = R::zero();
        if m.alpha_phi > R::zero() {
            i1_new = apex;
        }
        dl_used = sj2 / m.shear;
    }
    let mean_old = i1 / three;
    let mean_new = i1_new / three;
    let scale = if sj2 > R::zero() {
        sj2_new / sj2
    } else {
        R::zero()
    };
    let mut out = [R::zero(); 6];
    for k in 0..3 {
        out[k] = mean_new + (t[k] - mean_old) * scale;
    }
    for k in 3..6 {
        out[k] = t[k] * scale;
    }
    // Δε_p = Δλ (α_ψ I + s/(2√J₂)): √(2/3 Δε_p:Δε_p) = Δλ √(2/3 (3α_ψ² + 1/2)).
    let eq = dl_used * (two / three * (three * m.alpha_psi * m.alpha_psi + l(0.5))).sqrt();
    StressUpdate {
        stress: out,
        plastic_strain: eq,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The seed's soil: E = 100 MPa, ν = 0.3, tan φ = 0.5, c = 0.
    fn seed_soil() -> SoilParams<f64> {
        SoilParams::new(100e6, 0.3, 0.5, 0.0, 0.0, false)
    }

    #[test]
    fn confined_compression_is_elastic_with_k0() {
        // tan φ = 1: with tan φ = 0.5 the K0 = ν/(1−ν) state of ν = 0.3 lies outside the
        // plane-strain-matched Drucker–Prager cone (f > 0), though inside Mohr–Coulomb.
        let m = SoilParams::<f64>::new(100e6, 0.3, 1.0, 0.0, 0.0, false);
        // Vertical (y) shortening in plane strain: ε̇_yy < 0, ε̇_xx = ε̇_zz = 0.
        let sv = -1e4 / 0.7;
        let s0 = [sv * 0.3 / 0.7, sv, sv * 0.3 / 0.7, 0.0, 0.0, 0.0];
        let r = stress_invariants(&s0);
        assert!(m.alpha_phi * r.0 + r.1 < 0.0, "start inside the cone");
        let u = soil_stress_update(&m, &s0, &[0.0, -1e-3, 0.0, 0.0, 0.0, 0.0], &[0.0; 3], 1e-2);
        let dsv = u.stress[1] - s0[1];
        let dsh = u.stress[0] - s0[0];
        // Constrained modulus K + 4G/3 and lateral ratio ν/(1−ν).
        assert!((dsv / -1e-5 - (m.bulk + 4.0 * m.shear / 3.0)).abs() < 1e-6 * m.bulk);
        assert!((dsh / dsv - 0.3 / 0.7).abs() < 1e-12);
        assert_eq!(u.plastic_strain, 0.0);
    }

    fn lcg(s: &mut u64) -> f64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    #[test]
    fn return_never_leaves_the_cone_and_plastic_states_end_on_it() {
        let mut seed = 99;
        for (k, m) in [
            seed_soil(),
            SoilParams::new(100e6, 0.3, 0.5, 5e3, 0.0, false),
            SoilParams::new(20e6, 0.25, 0.8, 1e4, 0.2, false),
            SoilParams::new(50e6, 0.35, 0.0, 2e4, 0.0, false),
        ]
        .iter()
        .enumerate()
        {
            let mut plastic = 0;
            for _ in 0..20_000 {
                let p = 1e5 * (lcg(&mut seed) - 0.3);
                let s: [f64; 6] = std::array::from_fn(|i| {
                    if i < 3 {
                        p + 3e4 * lcg(&mut seed)
                    } else {
                        3e4 * lcg(&mut seed)
                    }
                });
                let e: [f64; 6] = std::array::from_fn(|_| 1e-2 * lcg(&mut seed));
                let w: [f64; 3] = std::array::from_fn(|_| 1e-1 * lcg(&mut seed));
                let u = soil_stress_update(m, &s, &e, &w, 1e-3);
                let (i1, sj2) = stress_invariants(&u.stress);
                let scale = 1e-9 * (i1.abs() + sj2 + m.k_c + 1.0);
                let f = yield_function(m, &u.stress);
                assert!(
                    f <= scale * 1e3,
                    "material {k}: f = {f} after the return (σ = {:?})",
                    u.stress
                );
                if u.plastic_strain > 0.0 {
                    plastic += 1;
                    let at_apex = sj2 <= scale * 1e3;
                    assert!(
                        f.abs() <= scale * 1e3 || at_apex,
                        "material {k}: plastic state off the cone, f = {f}"
                    );
                }
            }
            assert!(
                plastic > 1000,
                "material {k}: the test hardly reached plasticity ({plastic})"
            );
        }
    }

    #[test]
    fn k0_state_of_the_seed_soil_is_at_yield_in_drucker_prager() {
        // A fact the geostatic initialisation of issue 3 must respect: σ_h/σ_v = ν/(1−ν) with
        // ν = 0.3 and tan φ = 0.5 violates the plane-strain-matched cone.
        let m = seed_soil();
        let sv = -1e5;
        let k0 = 0.3 / 0.7;
        assert!(yield_function(&m, &[k0 * sv, sv, k0 * sv, 0.0, 0.0, 0.0]) > 0.0);
    }

    #[test]
    fn elastic_states_are_not_returned() {
        let m = seed_soil();
        let s = [-8e4, -1e5, -8e4, 1e3, 0.0, 0.0];
        let u = soil_stress_update(&m, &s, &[1e-6, -1e-6, 0.0, 0.0, 0.0, 0.0], &[0.0; 3], 1e-3);
        let mut e = SoilParams {
            elastic_only: true,
            ..m
        };
        let v = soil_stress_update(&e, &s, &[1e-6, -1e-6, 0.0, 0.0, 0.0, 0.0], &[0.0; 3], 1e-3);
        assert_eq!(u.stress, v.stress);
        assert_eq!(u.plastic_strain, 0.0);
        e.elastic_only = false;
        assert!(yield_function(&e, &u.stress) < 0.0);
    }

    #[test]
    fn jaumann_rate_is_objective_in_rigid_rotation() {
        // A pre-stressed block rotating rigidly about z through 90°: ε̇ = 0, spin ω_xy = −Ω
        // for v = Ω × x. Invariants must stay, and σ_xx and σ_yy must trade places.
        let m = SoilParams::<f64>::new(100e6, 0.3, 0.5, 0.0, 0.0, true);
        let omega = 2.0;
        let n = 4000;
        let dt = std::f64::consts::FRAC_PI_2 / omega / n as f64;
        let s0 = [-1e5, -3e5, -2e5, 0.0, 0.0, 0.0];
        let mut s = s0;
        for k in 0..n {
            s = soil_stress_update(&m, &s, &[0.0; 6], &[-omega, 0.0, 0.0], dt).stress;
            if k + 1 == n / 2 {
                // At 45° the stress has turned with the material: σ_xy = (σ_xx − σ_yy)/2 of
                // the start (R σ Rᵀ), which also fixes the sign of the corotational term.
                let want = 0.5 * (s0[0] - s0[1]);
                assert!(
                    (s[3] - want).abs() < 0.02 * want.abs(),
                    "σ_xy at 45°: {} (want {want})",
                    s[3]
                );
            }
        }
        let (a, b) = (stress_invariants(&s0), stress_invariants(&s));
        assert!((b.0 - a.0).abs() / a.0.abs() < 0.01, "I1 {} → {}", a.0, b.0);
        assert!((b.1 - a.1).abs() / a.1 < 0.01, "√J2 {} → {}", a.1, b.1);
        assert!(
            (s[0] - s0[1]).abs() < 0.02 * s0[1].abs() && (s[1] - s0[0]).abs() < 0.02 * s0[1].abs(),
            "{s:?}"
        );
    }

    #[test]
    fn simple_shear_saturates_at_the_mohr_coulomb_strength() {
        // Isochoric simple shear at constant mean stress (ψ = 0): √J₂ rises elastically, then
        // stays at −α_φ I₁ + k_c.
        for c in [0.0, 1e4] {
            let m = SoilParams::<f64>::new(100e6, 0.3, 0.5, c, 0.0, false);
            let mut s = [-1e5, -1e5, -1e5, 0.0, 0.0, 0.0];
            let mut eps_p = 0.0;
            for _ in 0..2000 {
                let u =
                    soil_stress_update(&m, &s, &[0.0, 0.0, 0.0, 1e-2, 0.0, 0.0], &[0.0; 3], 1e-3);
                s = u.stress;
                eps_p += u.plastic_strain;
            }
            let (i1, sj2) = stress_invariants(&s);
            assert!((i1 + 3e5).abs() < 1e-6 * 3e5, "mean stress drifted: {i1}");
            let strength = -m.alpha_phi * i1 + m.k_c;
            assert!(
                (sj2 - strength).abs() < 1e-9 * strength,
                "√J2 = {sj2}, strength {strength}"
            );
            // Total shear strain 2·ε_xy = 0.04; the elastic part is √J2/G ≈ 2e-4.
            assert!(eps_p > 0.01, "plastic strain {eps_p}");
        }
    }
}
