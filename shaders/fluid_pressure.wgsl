// After the density loop: fluid particles take their pressure from their equation of state,
// and keep their density's rate over the step in pres.y for the next step's walls, and in
// coupled scenes the porosity the density loop made and its rate over the step in pres.w and
// pres.z for the next density loop; every particle's porosity goes to `porosity`; wall
// particles their density ρ(p_w) into vel.w and, on a free-slip wall, the fluid's mean
// velocity along it into vel.xyz, from the extrapolation fluid_density gathered into pres. A
// pass over the particles alone. Twin: cpu::fluid::fluid_pressure.
//#include params.wgsl
//#include eos.wgsl

@group(0) @binding(1) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read> rho_new: array<f32>;
@group(0) @binding(4) var<storage, read_write> pres: array<vec4<f32>>;
// Porosity seen by each particle, for the drag and the frames (coupled scenes; a stub
// otherwise).
@group(0) @binding(5) var<storage, read_write> porosity: array<f32>;
@group(0) @binding(6) var<storage, read_write> clock: Clock;
// (∇ρ̃, φ): w is the porosity the density loop made (coupled scenes; a stub otherwise).
@group(0) @binding(7) var<storage, read> density_gradient: array<vec4<f32>>;

// (now − before)/dt, 0 at dt = 0.
fn rate_over_step(now: f32, before: f32) -> f32 {
    if clock.dt > 0.0 { return (now - before) / clock.dt; }
    return 0.0;
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    if !is_active(inf) { pres[i] = vec4<f32>(0.0); return; }
    var phi = 1.0;
    if COUPLED {
        phi = density_gradient[i].w;
        porosity[i] = phi;
    }
    let mi = material_of(inf);
    // Soil keeps its artificial stress here (soil_stress), none while the skeleton is held.
    if mi.phase == PHASE_SOIL { pres[i] = vec4<f32>(0.0); return; }
    if mi.phase != PHASE_WALL {
        // Pore water: the equation of state of the true density ρ̄/φ (its density band is
        // fluid_density's).
        let rate = rate_over_step(rho_new[i], vel[i].w);
        var kept = vec2<f32>(0.0);
        if COUPLED { kept = vec2<f32>(rate_over_step(phi, pres[i].w), phi); }
        pres[i] = vec4<f32>(fluid_pressure_eos(mi, rho_new[i] / phi), rate, kept);
        return;
    }
    let pw = pres[i];
    vel[i].w = density_eos(mi, pw.x);
    // A free-slip wall keeps the fluid's velocity along it in vel.xyz for the next continuity
    // sum (continuity_wall_velocity in fluid_density.wgsl); walls never move. Not in coupled
    // scenes (twin: cpu::fluid::moves_in_continuity).
    if params.wall_slip != 1u && !COUPLED { vel[i] = vec4<f32>(-pw.yzw, vel[i].w); }
}
