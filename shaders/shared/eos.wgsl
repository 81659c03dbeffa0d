// Equations of state; the twins of pressure_eos / density_eos in src/cpu/fluid.rs.
// Heat capacity ratio of air (keep in sync with ADIABATIC_GAMMA in src/case/geometry.rs).
const ADIABATIC_GAMMA: f32 = 1.4;

fn pressure_eos(m: Material, rho: f32) -> f32 {
    if m.eos == EOS_TAIT {
        let x = rho / m.rho0;
        let x2 = x * x;
        let x4 = x2 * x2;
        return m.tait_b * (x4 * x2 * x - 1.0);
    }
    if m.eos == EOS_ADIABATIC {
        return m.tait_b * (pow(max(rho / m.rho0, 1e-6), ADIABATIC_GAMMA) - 1.0);
    }
    return m.sound_speed * m.sound_speed * (rho - m.rho0);
}

// The equation of state, with no tension where the density is summed. Twin:
// cpu::fluid::fluid_pressure_eos (why, there).
fn fluid_pressure_eos(m: Material, rho: f32) -> f32 {
    let p = pressure_eos(m, rho);
    if SUMMATION_DENSITY { return max(p, 0.0); }
    return p;
}

fn density_eos(m: Material, p: f32) -> f32 {
    if m.eos == EOS_TAIT {
        let base = max(1.0 + p / m.tait_b, 1e-6);
        return m.rho0 * pow(base, 1.0 / 7.0);
    }
    if m.eos == EOS_ADIABATIC {
        let base = max(1.0 + p / m.tait_b, 1e-6);
        return m.rho0 * pow(base, 1.0 / ADIABATIC_GAMMA);
    }
    return m.rho0 + p / (m.sound_speed * m.sound_speed);
}
