// The drag before a step's first kick, from the other layer the last step's second drag left
// around each particle: no neighbour walk. Twin: cpu::coupling::drag_from_sums.
//#include params.wgsl
//#include soil.wgsl
//#include drag.wgsl

@group(0) @binding(1) var<storage, read_write> clock: Clock;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> acc: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> acc_eff: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> drag_velocity: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> drag_acceleration: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> drag_surface: array<vec4<f32>>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let a_i = acc[i];
    let applies = drag_applies(info[i]);
    if applies == DRAG_KEEPS { acc_eff[i] = a_i; return; }
    if applies == DRAG_ZERO { acc_eff[i] = vec4<f32>(0.0); return; }
    let sums_v = drag_velocity[i];
    if sums_v.w == 0.0 { acc_eff[i] = a_i; return; }
    let o = layer_from_sums(sums_v, drag_acceleration[i], drag_surface[i]);
    let v = vel[i];
    acc_eff[i] = vec4<f32>(drag_relaxed_acceleration(a_i.xyz, v.xyz, v.w, clock.dt * 0.5, o), 0.0);
}
