// Smoothing kernels; the twin of src/kernel.rs (same formulas, same branches).
const KERNEL_CUBIC_SPLINE: u32 = 0u;
const KERNEL_WENDLAND_C2: u32 = 1u;

fn kernel_w(r: f32) -> f32 {
    let q = r * params.inv_h;
    if q >= 2.0 { return 0.0; }
    let s = params.kernel_sigma;
    if params.kernel_kind == KERNEL_CUBIC_SPLINE {
        if q < 1.0 { return s * (1.0 - 1.5 * q * q + 0.75 * q * q * q); }
        let t = 2.0 - q;
        return s * 0.25 * t * t * t;
    }
    let t = 1.0 - 0.5 * q;
    if params.dim == 1u { return s * t * t * t * (1.5 * q + 1.0); }
    return s * t * t * t * t * (2.0 * q + 1.0);
}

// F(r) = (dW/dr)/r, so that ∇_i W_ij = F (x_i − x_j).
fn kernel_grad_factor(r: f32) -> f32 {
    let q = r * params.inv_h;
    if q >= 2.0 { return 0.0; }
    let s = params.kernel_sigma / (params.h * params.h);
    if params.kernel_kind == KERNEL_CUBIC_SPLINE {
        if q < 1.0 { return s * (-3.0 + 2.25 * q); }
        let t = 2.0 - q;
        return s * -0.75 * t * t / q;
    }
    let t = 1.0 - 0.5 * q;
    if params.dim == 1u { return s * -3.0 * t * t; }
    return s * -5.0 * t * t * t;
}
