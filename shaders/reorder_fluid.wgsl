// Gather the density gradient the last force loop gathered (scenes where
// cpu::fluid::gradient_in_forces) into cell order through the scratch of `reorder` (free once it
// has copied back), then copy it back; where the drag gathers the porosity (coupled scenes
// without air: effects::porosity_in_drag) the porosity too, through reorder's other scratch.
// Twin: cpu::grid::reorder_fluid.
//#include params.wgsl

@group(0) @binding(1) var<storage, read> sorted: array<u32>;
@group(0) @binding(2) var<storage, read_write> density_gradient: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> tmp: array<vec4<f32>>;
// Coupled scenes only (a stub otherwise).
@group(0) @binding(4) var<storage, read_write> porosity: array<f32>;
@group(0) @binding(5) var<storage, read_write> tmp_porosity: array<vec4<f32>>;

fn porosity_in_drag() -> bool { return COUPLED && !UNSATURATED; }

@compute @workgroup_size(WG)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    tmp[k] = density_gradient[sorted[k]];
    if porosity_in_drag() { tmp_porosity[k].x = porosity[sorted[k]]; }
}

@compute @workgroup_size(WG)
fn copy_back(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    density_gradient[k] = tmp[k];
    if porosity_in_drag() { porosity[k] = tmp_porosity[k].x; }
}
