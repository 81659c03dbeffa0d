// Cell of each particle, the count of each cell and its count of fluid and soil particles
// (which the walls' loops read). A particle outside the grid is deactivated for good and
// counted in the sentinel cell. Twin: cpu::grid::grid_count.
//#include params.wgsl
//#include grid.wgsl

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> info: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read_write> cell_of: array<u32>;
@group(0) @binding(4) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read_write> clock: Clock;
@group(0) @binding(6) var<storage, read_write> cell_mobile: array<atomic<u32>>;

fn finite3(x: vec3<f32>) -> bool {
    let b = bitcast<vec3<u32>>(x) & vec3<u32>(0x7f800000u);
    return all(b != vec3<u32>(0x7f800000u));
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    var cell = params.grid_dims.w;
    let inf = info[i];
    if is_active(inf) {
        let c = cell_coords(pos[i].xyz);
        if c.w == 1 {
            cell = cell_index(vec3<u32>(c.xyz));
            if phase_bits(inf) != PHASE_WALL { atomicAdd(&cell_mobile[cell], 1u); }
        } else {
            info[i] = vec2<u32>(inf.x, inf.y | INACTIVE);
            // Leaving the grid is allowed; a non-finite position is a numerical failure.
            if !finite3(pos[i].xyz) { atomicMin(&clock.bad_id, inf.x); }
        }
    }
    cell_of[i] = cell;
    atomicAdd(&cell_count[cell], 1u);
}
