// Gather the density gradient the last force loop gathered (scenes where
// cpu::fluid::gradient_in_forces) into cell order through the scratch of `reorder` (free once it
// has copied back), then copy it back. Twin: cpu::grid::reorder_fluid.
//#include params.wgsl

@group(0) @binding(1) var<storage, read> sorted: array<u32>;
@group(0) @binding(2) var<storage, read_write> density_gradient: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> tmp: array<vec4<f32>>;

@compute @workgroup_size(WG)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    tmp[k] = density_gradient[sorted[k]];
}

@compute @workgroup_size(WG)
fn copy_back(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    density_gradient[k] = tmp[k];
}
