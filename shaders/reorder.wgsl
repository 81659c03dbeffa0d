// Gather particle data into cell order (entry `gather`, into scratch buffers), then copy it
// back (entry `copy_back`). Copying back rather than swapping keeps the state in one place even
// when a step's dispatches are disarmed. Twin: cpu::grid::reorder.
//#include params.wgsl

@group(0) @binding(1) var<storage, read> sorted: array<u32>;
@group(0) @binding(2) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> info: array<vec2<u32>>;
@group(0) @binding(5) var<storage, read_write> pos_tmp: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> vel_tmp: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> info_tmp: array<vec2<u32>>;

@compute @workgroup_size(WG)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    let j = sorted[k];
    pos_tmp[k] = pos[j];
    vel_tmp[k] = vel[j];
    info_tmp[k] = info[j];
}

@compute @workgroup_size(WG)
fn copy_back(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    pos[k] = pos_tmp[k];
    vel[k] = vel_tmp[k];
    info[k] = info_tmp[k];
}
