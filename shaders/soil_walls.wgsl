// Wall particles near soil take the soil's stress, density and ghost velocity
// (soil_walls_gather.wgsl) in a walk of their own: scenes without porous coupling (in a coupled
// step the density loop's walls do it, fluid_density_soil_walls). A wall writes only its own
// slots and reads only soil (and water) neighbours. Twin: cpu::soil::soil_walls.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include wall_neighbours.wgsl
//#include soil.wgsl
//#include soil_walls_gather.wgsl

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
// Walls: the soil's ghost velocity in xyz.
@group(0) @binding(5) var<storage, read_write> acc: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> stress_a: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> stress_b: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> cell_mobile: array<u32>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    if !is_active(inf) || phase_bits(inf) != PHASE_WALL { return; }
    let xi = pos[i].xyz;
    let s2 = params.support * params.support;
    var g = soil_walls_begin();
    let walk = neighbour_walk(xi);
    // Rows of 2·reach + 1 cells, each one slot range (two across a periodic seam).
    for (var row = 0u; row < walk.rows; row++) {
        let range = walk_mobile_row_range(walk, row);
        for (var j = range.x; j < range.y; j++) {
            let r = pair_vector(xi, pos[j].xyz);
            let r2 = dot(r, r);
            if r2 < s2 { soil_walls_pair(&g, j, r, r2); }
        }
    }
    soil_walls_end(i, g);
}
