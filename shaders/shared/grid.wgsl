// Uniform grid helpers; the twins of cell_coords / cell_index in src/cpu/grid.rs.

// Cell of a position relative to the grid origin; x < 0 marks "outside the grid".
fn cell_coords(x: vec3<f32>) -> vec4<i32> {
    var c = vec4<i32>(0, 0, 0, 1);
    for (var a = 0u; a < 3u; a++) {
        let v = x[a];
        if !(v >= 0.0 && v <= params.grid_extent[a]) { return vec4<i32>(-1, -1, -1, 0); }
        let k = u32(floor(v / params.cell_size));
        c[a] = i32(min(k, params.grid_dims[a] - 1u));
    }
    return c;
}

fn cell_index(c: vec3<u32>) -> u32 {
    return c.x + params.grid_dims.x * (c.y + params.grid_dims.y * c.z);
}

// The block of cells around cell c: lower and upper corners (inclusive).
fn neighbour_cells_lo(c: vec3<u32>) -> vec3<u32> {
    let r = vec3<u32>(params.cell_reach);
    return select(vec3<u32>(0u), c - r, c > r);
}
fn neighbour_cells_hi(c: vec3<u32>) -> vec3<u32> {
    return min(c + vec3<u32>(params.cell_reach), params.grid_dims.xyz - vec3<u32>(1u));
}
