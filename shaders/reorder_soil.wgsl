// Gather the soil stress pair (and, in coupled scenes, the fluid density's Kahan compensation and
// the accelerations, the soil's of which the next fluid force loop reads) into cell order through
// the scratch buffers of `reorder` (free once it has copied back), then copy back. The
// accelerations go through acc_eff, which the first kick has spent and the force loops write anew
// for every particle the second kick moves. Twin: cpu::soil::reorder_soil.
//#include params.wgsl

@group(0) @binding(1) var<storage, read> sorted: array<u32>;
@group(0) @binding(2) var<storage, read_write> stress_a: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> stress_b: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> tmp_a: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> tmp_b: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> rho_lo: array<f32>;
// The scratch of `info` (vec2<u32>), carrying the bits of rho_lo.
@group(0) @binding(7) var<storage, read_write> tmp_lo: array<vec2<u32>>;
@group(0) @binding(8) var<storage, read_write> acc: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> acc_eff: array<vec4<f32>>;

@compute @workgroup_size(WG)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    let j = sorted[k];
    tmp_a[k] = stress_a[j];
    tmp_b[k] = stress_b[j];
    if COUPLED {
        tmp_lo[k] = vec2<u32>(bitcast<u32>(rho_lo[j]), 0u);
        acc_eff[k] = acc[j];
    }
}

@compute @workgroup_size(WG)
fn copy_back(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = flat_index(gid, nwg);
    if k >= params.n_particles { return; }
    stress_a[k] = tmp_a[k];
    stress_b[k] = tmp_b[k];
    if COUPLED {
        rho_lo[k] = bitcast<f32>(tmp_lo[k].x);
        acc[k] = acc_eff[k];
    }
}
