// Uniform grid helpers; the twins of cell_coords / cell_index / for_each_neighbour /
// pair_vector in src/cpu/grid.rs.

// Cell of a position relative to the grid origin; x < 0 marks "outside the grid".
fn cell_coords(x: vec3<f32>) -> vec4<i32> {
    var c = vec4<i32>(0, 0, 0, 1);
    for (var a = 0u; a < 3u; a++) {
        let v = x[a];
        if !(v >= 0.0 && v <= params.grid_extent[a]) { return vec4<i32>(-1, -1, -1, 0); }
        var k: u32;
        if params.period[a] > 0.0 {
            k = u32(floor(v * params.cell_inv[a]));
        } else {
            k = u32(floor(v / params.cell_size));
        }
        c[a] = i32(min(k, params.grid_dims[a] - 1u));
    }
    return c;
}

fn cell_index(c: vec3<u32>) -> u32 {
    return c.x + params.grid_dims.x * (c.y + params.grid_dims.y * c.z);
}

// The vector from b to a, across the seam of periodic axes (the nearest image).
fn pair_vector(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    var r = a - b;
    for (var k = 0u; k < 3u; k++) {
        let l = params.period[k];
        if l > 0.0 { r[k] = r[k] - l * round(r[k] / l); }
    }
    return r;
}

