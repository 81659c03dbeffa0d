// Gather the soil stress pair (and, in coupled scenes, the fluid density's Kahan compensation)
// into cell order through the scratch buffers of `reorder` (free once it has copied back), then
// copy back. Twin: cpu::soil::reorder_soil.
//#include params.wgsl

@group(0) @binding(1) var<storage, read> sorted: array<u32>;
@group(0) @binding(2) var<storage, read_write> stress_a: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> stress_b: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> tmp_a: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> tmp_b: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> rho_lo: array<f32>;
// The scratch of `info` (vec2<u32>), carrying the bits of rho_lo.
@group(0) @binding(7) var<storage, read_write> tmp_lo: array<vec2<u32>>;

@compute @workgroup_size(WG)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    let j = sorted[k];
    tmp_a[k] = stress_a[j];
    tmp_b[k] = stress_b[j];
    if COUPLED { tmp_lo[k] = vec2<u32>(bitcast<u32>(rho_lo[j]), 0u); }
}

@compute @workgroup_size(WG)
fn copy_back(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    stress_a[k] = tmp_a[k];
    stress_b[k] = tmp_b[k];
    if COUPLED { rho_lo[k] = bitcast<f32>(tmp_lo[k].x); }
}
