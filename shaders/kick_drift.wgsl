// First half kick and drift: v += dt/2 a, x += dt v.
// Twin: cpu::integrate::kick_drift.
//#include params.wgsl

@group(0) @binding(1) var<storage, read_write> clock: Clock;
@group(0) @binding(2) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> acc: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> info: array<vec2<u32>>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    if !is_active(inf) || phase_bits(inf) == PHASE_WALL
        || (material_of(inf).flags & MATERIAL_FIXED) != 0u { return; }
    let dt = clock.dt;
    let half = dt * 0.5;
    let a = acc[i];
    var v = vel[i];
    var x = pos[i];
    v = vec4<f32>(v.xyz + half * a.xyz, v.w);
    x = vec4<f32>(x.xyz + dt * v.xyz, x.w);
    // Periodic axes: back into [0, L).
    for (var k = 0u; k < 3u; k++) {
        let l = params.period[k];
        if l > 0.0 { x[k] = x[k] - l * floor(x[k] / l); }
    }
    vel[i] = v;
    pos[i] = x;
}
