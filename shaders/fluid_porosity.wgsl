// A frame's first step only (coupled scenes): the porosity each fluid particle sees at the
// step's positions into pres.w, with a rate of 0 in pres.z, where the density loop reads its
// neighbours' (the other steps read the last step's, extrapolated; the host may have written,
// reset or removed particles since). Twin: cpu::coupling::fluid_porosity.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include porosity.wgsl

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read_write> pres: array<vec4<f32>>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    if !is_active(inf) || !is_fluid(phase_bits(inf)) { return; }
    // porosity_walk's loop, here in the entry point, where the roofline finds it.
    var sums = no_porosity_sums();
    let xi = pos[i].xyz;
    let s2 = params.support * params.support;
    let walk = neighbour_walk(xi);
    // Rows of 2·reach + 1 cells, each one slot range (two across a periodic seam).
    for (var row = 0u; row < walk.rows; row++) {
        let range = walk_row_range(walk, row);
        for (var j = range.x; j < range.y; j++) {
            let r = pair_vector(xi, pos[j].xyz);
            let r2 = dot(r, r);
            if r2 < s2 { add_porosity_term(&sums, i, j, r2); }
        }
    }
    let phi = porosity_and_saturation(sums, i, 1.0).x;
    pres[i] = vec4<f32>(pres[i].xy, 0.0, phi);
}
