// Second half kick and the new density, the watchdog (non-finite values, speed beyond the limit, density outside
// its band: the smallest failing id goes to clock.bad_id) and each particle's time-step
// candidate dt_i = C·min(h/(c + |v_i|), √(h/|a_i|)). Twin: cpu::integrate::kick.
//#include params.wgsl

@group(0) @binding(1) var<storage, read_write> clock: Clock;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> acc: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(6) var<storage, read_write> dt_cand: array<f32>;
@group(0) @binding(7) var<storage, read> rho_new: array<f32>;
// Soil keeps its continuity density in stress_b.w (soil_stress).
@group(0) @binding(8) var<storage, read> stress_b: array<vec4<f32>>;

fn finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    if !is_active(inf) || phase_bits(inf) == PHASE_WALL
        || (material_of(inf).flags & MATERIAL_FIXED) != 0u { dt_cand[i] = DT_NONE; return; }
    let m = material_of(inf);
    let half = clock.dt * 0.5;
    let a = acc[i];
    var v = vel[i];
    var rho = rho_new[i];
    if phase_bits(inf) == PHASE_SOIL { rho = stress_b[i].w; }
    v = vec4<f32>(v.xyz + half * a.xyz, rho);
    vel[i] = v;
    let speed = sqrt(dot(v.xyz, v.xyz));
    let amag = sqrt(dot(a.xyz, a.xyz));
    // Pore water (coupled scenes) has its density band checked on the true density in
    // fluid_density.
    var ratio = v.w / m.rho0;
    if COUPLED && is_fluid(m.phase) { ratio = 1.0; }
    let x = pos[i];
    let ok_finite = finite(v.x) && finite(v.y) && finite(v.z) && finite(v.w)
        && finite(x.x) && finite(x.y) && finite(x.z);
    // Penetration: past the first wall layer (half a spacing beyond a walled face).
    var inside = true;
    for (var a = 0u; a < params.dim; a++) {
        let margin = 0.5 * params.spacing;
        if (params.walled_faces & (1u << (2u * a))) != 0u && x[a] < params.domain_lo[a] - margin { inside = false; }
        if (params.walled_faces & (1u << (2u * a + 1u))) != 0u && x[a] > params.domain_hi[a] + margin { inside = false; }
    }
    let ok = ok_finite && inside && speed <= params.speed_limit
        && ratio >= params.density_ratio_lo && ratio <= params.density_ratio_hi;
    if !ok { atomicMin(&clock.bad_id, inf.x); }
    let dt_v = params.h / (m.sound_speed + speed);
    let dt_a = sqrt(params.h / max(amag, 1e-20));
    dt_cand[i] = params.cfl * min(dt_v, dt_a);
}
