//! SPH smoothing kernels (DESIGN.md §2.3, seed eq. 8).
//!
//! Both kernels have compact support of radius `2h`. The CPU twin of
//! `shaders/shared/kernel.wgsl`: same formulas, same branch structure, so the two engines agree
//! to rounding.

use num_traits::Float;
use serde::{Deserialize, Serialize};

/// Which smoothing function a scene uses. Keep the discriminants in sync with
/// `KERNEL_*` in `shaders/shared/kernel.wgsl`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    /// Cubic B-spline (Monaghan & Lattanzio 1985), the seed's eq. (8).
    #[default]
    CubicSpline = 0,
    /// Wendland C2 (Wendland 1995): smoother, no pairing instability, a little more costly.
    WendlandC2 = 1,
}

/// A kernel of a given kind, dimension and smoothing length, with its normalisation precomputed.
#[derive(Clone, Copy, Debug)]
pub struct Kernel<R> {
    pub kind: KernelKind,
    pub dim: u32,
    /// Smoothing length h [m].
    pub h: R,
    /// Normalisation σ_d [m^-dim] such that ∫ W dV = 1.
    pub sigma: R,
    /// σ_d/h² [m^-dim-2], the scale of [`Kernel::grad_factor`], computed once (the same
    /// arithmetic as per call, so the same value: a division fewer per pair).
    grad_scale: R,
    /// 1/h [m^-1]: q = r/h as a product (the divider is the pair loops' bottleneck on the CPU).
    inv_h: R,
}

/// Normalisation constant σ_d of a kernel [m^-dim].
pub fn kernel_sigma(kind: KernelKind, dim: u32, h: f64) -> f64 {
    use std::f64::consts::PI;
    match (kind, dim) {
        (KernelKind::CubicSpline, 1) => 2.0 / (3.0 * h),
        (KernelKind::CubicSpline, 2) => 10.0 / (7.0 * PI * h * h),
        (KernelKind::CubicSpline, _) => 1.0 / (PI * h * h * h),
        (KernelKind::WendlandC2, 1) => 5.0 / (8.0 * h),
        (KernelKind::WendlandC2, 2) => 7.0 / (4.0 * PI * h * h),
        (KernelKind::WendlandC2, _) => 21.0 / (16.0 * PI * h * h * h),
    }
}

impl<R: Float> Kernel<R> {
    pub fn new(kind: KernelKind, dim: u32, h: f64) -> Self {
        let (hr, sigma) = (
            R::from(h).unwrap(),
            R::from(kernel_sigma(kind, dim, h)).unwrap(),
        );
        Kernel {
            kind,
            dim,
            h: hr,
            sigma,
            grad_scale: sigma / (hr * hr),
            inv_h: R::one() / hr,
        }
    }

    /// Σ_k W(|k| s) over the sites k of a square (cubic) lattice of spacing `s` [m] in `dim`
    /// dimensions [m^-dim]: the kernel sum of any site of the infinite lattice.
    pub fn lattice_sum(&self, s: R, dim: usize) -> R {
        let support = self.support();
        let reach = (support / s).to_f64().unwrap_or(0.0).ceil() as i64;
        let range = |a: usize| if a < dim { -reach..=reach } else { 0..=0 };
        let mut sum = R::zero();
        for kz in range(2) {
            for ky in range(1) {
                for kx in range(0) {
                    let r = s * R::from(((kx * kx + ky * ky + kz * kz) as f64).sqrt()).unwrap();
                    if r < support {
                        sum = sum + self.w(r);
                    }
                }
            }
        }
        sum
    }

    /// Support radius 2h [m]: W and ∇W vanish beyond it.
    pub fn support(&self) -> R {
        self.h + self.h
    }

    /// W(r) [m^-dim].
    pub fn w(&self, r: R) -> R {
        let q = r * self.inv_h;
        let one = R::one();
        let two = one + one;
        if q >= two {
            return R::zero();
        }
        match self.kind {
            KernelKind::CubicSpline => {
                if q < one {
                    self.sigma * (one - c::<R>(1.5) * q * q + c::<R>(0.75) * q * q * q)
                } else {
                    let t = two - q;
                    self.sigma * c::<R>(0.25) * t * t * t
                }
            }
            KernelKind::WendlandC2 => {
                let t = one - c::<R>(0.5) * q;
                if self.dim == 1 {
                    self.sigma * t * t * t * (c::<R>(1.5) * q + one)
                } else {
                    self.sigma * t * t * t * t * (two * q + one)
                }
            }
        }
    }

    /// dW/dr [m^-dim-1] (≤ 0).
    pub fn dw_dr(&self, r: R) -> R {
        let q = r * self.inv_h;
        let one = R::one();
        let two = one + one;
        if q >= two {
            return R::zero();
        }
        let s = self.sigma / self.h;
        match self.kind {
            KernelKind::CubicSpline => {
                if q < one {
                    s * (c::<R>(-3.0) * q + c::<R>(2.25) * q * q)
                } else {
                    let t = two - q;
                    s * c::<R>(-0.75) * t * t
                }
            }
            KernelKind::WendlandC2 => {
                let t = one - c::<R>(0.5) * q;
                if self.dim == 1 {
                    s * c::<R>(-3.0) * q * t * t
                } else {
                    s * c::<R>(-5.0) * q * t * t * t
                }
            }
        }
    }

    /// F(r) = (dW/dr)/r [m^-dim-2], so that ∇_i W_ij = F(r_ij) (x_i − x_j). Finite at r → 0.
    pub fn grad_factor(&self, r: R) -> R {
        let q = r * self.inv_h;
        let one = R::one();
        let two = one + one;
        if q >= two {
            return R::zero();
        }
        let s = self.grad_scale;
        match self.kind {
            KernelKind::CubicSpline => {
                if q < one {
                    s * (c::<R>(-3.0) + c::<R>(2.25) * q)
                } else {
                    let t = two - q;
                    s * c::<R>(-0.75) * t * t / q
                }
            }
            KernelKind::WendlandC2 => {
                let t = one - c::<R>(0.5) * q;
                if self.dim == 1 {
                    s * c::<R>(-3.0) * t * t
                } else {
                    s * c::<R>(-5.0) * t * t * t
                }
            }
        }
    }
}

#[inline]
fn c<R: Float>(x: f64) -> R {
    R::from(x).unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lattice points (spacing dp) around the origin, offset so that the origin is off-lattice.
    fn lattice(dim: u32, dp: f64, reach: f64, offset: f64) -> Vec<[f64; 3]> {
        let n = (reach / dp).ceil() as i64 + 1;
        let mut out = Vec::new();
        let r = |i: i64| (i as f64 + offset) * dp;
        let zs: Vec<i64> = if dim == 3 {
            (-n..=n).collect()
        } else {
            vec![0]
        };
        let ys: Vec<i64> = if dim >= 2 {
            (-n..=n).collect()
        } else {
            vec![0]
        };
        for &k in &zs {
            for &j in &ys {
                for i in -n..=n {
                    let y = if dim >= 2 { r(j) } else { 0.0 };
                    let z = if dim == 3 { r(k) } else { 0.0 };
                    out.push([r(i), y, z]);
                }
            }
        }
        out
    }

    #[test]
    fn partition_of_unity_and_zero_gradient_on_lattices() {
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            for dim in 1..=3u32 {
                for h_over_dp in [1.2, 1.3, 1.5, 2.0] {
                    let dp = 0.01;
                    let k = Kernel::<f64>::new(kind, dim, h_over_dp * dp);
                    let vol = dp.powi(dim as i32);
                    for offset in [0.0, 0.37] {
                        let pts = lattice(dim, dp, 2.0 * k.h, offset);
                        let mut sum = 0.0;
                        let mut grad = [0.0f64; 3];
                        for p in &pts {
                            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                            let w = k.w(r);
                            assert!(w >= 0.0, "{kind:?} dim {dim}: W < 0 at r = {r}");
                            sum += vol * w;
                            let f = k.grad_factor(r);
                            for a in 0..3 {
                                // ∇ at the origin of W(|0 − x_j|): F(r) (0 − x_j)
                                grad[a] += vol * f * (-p[a]);
                            }
                        }
                        // Lattice sums of a kernel are not exactly one; the error is set by h/dp
                        // (measured: ≤ 1.8 % at h/dp = 1.2, ≤ 0.12 % at h/dp = 2) and falls as
                        // h/dp grows, SPH's convergence variable.
                        let (tol, gtol) = if h_over_dp >= 2.0 {
                            (0.0015, 0.01)
                        } else {
                            (0.02, 0.05)
                        };
                        assert!(
                            (sum - 1.0).abs() < tol,
                            "{kind:?} dim {dim} h/dp {h_over_dp}: ΣVW = {sum}"
                        );
                        let gmag = (grad[0].powi(2) + grad[1].powi(2) + grad[2].powi(2)).sqrt();
                        // Gradient sums vanish by symmetry at offset 0; off-lattice they are small
                        // against the scale 1/h.
                        assert!(
                            gmag * k.h < gtol,
                            "{kind:?} dim {dim} h/dp {h_over_dp}: |ΣV∇W| h = {}",
                            gmag * k.h
                        );
                    }
                }
            }
        }
    }

    /// `lattice_sum` is the kernel sum of a lattice site, Σ_j W(|x_i − x_j|) over the lattice
    /// of the test's own points, in 2-D and 3-D (1-D is not a lattice the solver fills), and
    /// times dp^dim it lies within the partition-of-unity tolerance of 1.
    #[test]
    fn lattice_sum_is_a_sites_kernel_sum() {
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            for dim in 2..=3u32 {
                for h_over_dp in [1.3, 1.5, 2.0] {
                    let dp = 0.01;
                    let k = Kernel::<f64>::new(kind, dim, h_over_dp * dp);
                    let brute: f64 = lattice(dim, dp, 2.0 * k.h, 0.0)
                        .iter()
                        .map(|p| k.w((p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()))
                        .sum();
                    let s = k.lattice_sum(dp, dim as usize);
                    assert!(
                        (s / brute - 1.0).abs() < 1e-12,
                        "{kind:?} dim {dim} h/dp {h_over_dp}: {s} against {brute}"
                    );
                    assert!((s * dp.powi(dim as i32) - 1.0).abs() < 0.02);
                }
            }
        }
    }

    #[test]
    fn continuum_normalisation_by_quadrature() {
        // ∫ W dV = 1 by radial quadrature: the normalisation constants are right in each dim.
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            for dim in 1..=3u32 {
                let k = Kernel::<f64>::new(kind, dim, 0.7);
                let n = 200_000;
                let dr = 2.0 * k.h / n as f64;
                let mut s = 0.0;
                for i in 0..n {
                    let r = (i as f64 + 0.5) * dr;
                    let shell = match dim {
                        1 => 2.0,
                        2 => 2.0 * std::f64::consts::PI * r,
                        _ => 4.0 * std::f64::consts::PI * r * r,
                    };
                    s += k.w(r) * shell * dr;
                }
                assert!((s - 1.0).abs() < 1e-6, "{kind:?} dim {dim}: ∫W = {s}");
            }
        }
    }

    #[test]
    fn derivative_matches_finite_difference_and_support_is_compact() {
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            for dim in 1..=3u32 {
                let k = Kernel::<f64>::new(kind, dim, 0.5);
                for i in 1..200 {
                    let r = i as f64 * 0.0051;
                    let e = 1e-6;
                    let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
                    let an = k.dw_dr(r);
                    assert!(
                        (fd - an).abs() < 1e-5 * (1.0 + an.abs()),
                        "{kind:?} {dim} r={r}: {fd} vs {an}"
                    );
                    assert!(an <= 0.0);
                    assert!((k.grad_factor(r) * r - an).abs() < 1e-9 * (1.0 + an.abs()));
                }
                assert_eq!(k.w(1.0), 0.0);
                assert_eq!(k.w(1.3), 0.0);
                assert_eq!(k.dw_dr(1.0), 0.0);
                assert!(k.w(0.999) > 0.0);
            }
        }
    }

    #[test]
    fn f32_matches_f64() {
        let k32 = Kernel::<f32>::new(KernelKind::CubicSpline, 2, 0.013);
        let k64 = Kernel::<f64>::new(KernelKind::CubicSpline, 2, 0.013);
        for i in 0..100 {
            let r = i as f64 * 0.00026;
            let a = k32.w(r as f32) as f64;
            let b = k64.w(r);
            assert!((a - b).abs() <= 1e-6 * k64.w(0.0));
        }
    }
}
