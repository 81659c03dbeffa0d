// Gather what the fluid carries from one step to the next besides reorder's fields into cell
// order, through the scratch of `reorder` (free once it has copied back): pres (the fluid's
// density rate in y, which the next density loop's walls read) and, where
// cpu::fluid::gradient_in_forces, the density gradient the last force loop gathered. Twin:
// cpu::grid::reorder_fluid.
//#include params.wgsl

@group(0) @binding(1) var<storage, read> sorted: array<u32>;
@group(0) @binding(2) var<storage, read_write> density_gradient: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> tmp: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> pres: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> tmp_pres: array<vec4<f32>>;

@compute @workgroup_size(WG)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    if DENSITY_GRADIENT { tmp[k] = density_gradient[sorted[k]]; }
    tmp_pres[k] = pres[sorted[k]];
}

@compute @workgroup_size(WG)
fn copy_back(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    if DENSITY_GRADIENT { density_gradient[k] = tmp[k]; }
    pres[k] = tmp_pres[k];
}
