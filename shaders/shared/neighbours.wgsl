// The neighbour loop of the stages that walk neighbours (they bind `cell_start`); the twin of
// cpu::grid::for_each_neighbour. Usage:
//   let walk = neighbour_walk(xi);
//   for (var row = 0u; row < walk.rows; row++) { let range = walk_row_range(walk, row); … }

// Position x along axis a in cells (u, the arithmetic of cell_coords), a cell's width [m] (w)
// and the margin [cells] cell_gap leaves for rounding: 2 % of a cell, and more on long axes.
// Twin: cpu::grid::cell_axis.
fn cell_axis(x: vec3<f32>, a: u32) -> vec3<f32> {
    var u: f32;
    var w: f32;
    if params.period[a] > 0.0 {
        u = x[a] * params.cell_inv[a];
        w = 1.0 / params.cell_inv[a];
    } else {
        u = x[a] / params.cell_size;
        w = params.cell_size;
    }
    return vec3<f32>(u, w, 0.02 + 2.5e-7 * f32(params.grid_dims[a]));
}

// cell_axis of a position along x, y and z: what its walk's rows are trimmed by, once a
// particle. Twin: the `axes` of cpu::grid::walk_cell_rows.
struct CellAxes {
    x: vec3<f32>,
    y: vec3<f32>,
    z: vec3<f32>,
}

fn cell_axes(x: vec3<f32>) -> CellAxes {
    return CellAxes(cell_axis(x, 0u), cell_axis(x, 1u), cell_axis(x, 2u));
}

// The gap [m] along one axis between a position (its cell_axis) in cell c and the cell at
// offset `off` from it, less the margin; 0 for its own cell. Twin: cpu::grid::cell_gap.
fn cell_gap(axis: vec3<f32>, c: u32, off: i32) -> f32 {
    if off == 0 { return 0.0; }
    let k = f32(i32(c) + off);
    let g = select(axis.x - (k + 1.0), k - axis.x, off > 0);
    return max(g - axis.z, 0.0) * axis.y;
}

// Cells [x, y) of one row of the neighbourhood of a position (its cell_axes) in cell c: the row at offsets
// (oy, oz), cells c.x − reach … c.x + reach trimmed at both ends to those that can hold a
// particle within the support (a row that cannot is empty), which are adjacent in the sorted
// order except across a periodic seam in x, where the row splits in two (`part` 0 and 1).
// Empty outside the grid. The particles left out all lie beyond the support. Twin:
// cpu::grid::walk_cell_rows.
fn neighbour_row_cells(ax: CellAxes, c: vec3<u32>, oy: i32, oz: i32, part: u32) -> vec2<u32> {
    let gy = cell_gap(ax.y, c.y, oy);
    let gz = cell_gap(ax.z, c.z, oz);
    let rem = params.support * params.support - gy * gy - gz * gz;
    if rem <= 0.0 { return vec2<u32>(0u, 0u); }
    let dims = vec3<i32>(params.grid_dims.xyz);
    var y = i32(c.y) + oy;
    var z = i32(c.z) + oz;
    if params.period.y > 0.0 { y = (y + dims.y) % dims.y; }
    if params.period.z > 0.0 { z = (z + dims.z) % dims.z; }
    if y < 0 || y >= dims.y || z < 0 || z >= dims.z { return vec2<u32>(0u, 0u); }
    let row = cell_index(vec3<u32>(0u, u32(y), u32(z)));
    let r = i32(params.cell_reach);
    var olo = -r;
    var ohi = r;
    loop {
        if olo >= 0 { break; }
        let g = cell_gap(ax.x, c.x, olo);
        if g * g < rem { break; }
        olo++;
    }
    loop {
        if ohi <= 0 { break; }
        let g = cell_gap(ax.x, c.x, ohi);
        if g * g < rem { break; }
        ohi--;
    }
    var lo = i32(c.x) + olo;
    var hi = i32(c.x) + ohi;
    if params.period.x > 0.0 {
        if lo < 0 {
            if part == 0u { lo = 0; } else { lo = lo + dims.x; hi = dims.x - 1; }
        } else if hi >= dims.x {
            if part == 0u { hi = dims.x - 1; } else { hi = hi - dims.x; lo = 0; }
        } else if part == 1u {
            return vec2<u32>(0u, 0u);
        }
    } else {
        if part == 1u { return vec2<u32>(0u, 0u); }
        lo = max(lo, 0);
        hi = min(hi, dims.x - 1);
    }
    return vec2<u32>(row + u32(lo), row + u32(hi) + 1u);
}

// Slots [x, y) of the particles of those cells.
fn neighbour_row_range(ax: CellAxes, c: vec3<u32>, oy: i32, oz: i32, part: u32) -> vec2<u32> {
    let cells = neighbour_row_cells(ax, c, oy, oz, part);
    if cells.x == cells.y { return vec2<u32>(0u, 0u); }
    return vec2<u32>(cell_start[cells.x], cell_start[cells.y]);
}

// Rows of the neighbourhood along z: none beyond the plane in 2-D.
fn neighbour_reach_z() -> i32 {
    return select(0, i32(params.cell_reach), params.grid_dims.z > 1u);
}

// A particle's walk: its cell, its axes and its rows, numbered 0 … rows − 1 in the order of
// cpu::grid::walk_cell_rows (oz, then oy, outer; the two parts of a row across a periodic seam
// inner), so that every loop sums its pairs in one order.
struct NeighbourWalk {
    c: vec3<u32>,
    axes: CellAxes,
    rz: i32,
    ry: i32,
    rows: u32,
}

fn neighbour_walk(x: vec3<f32>) -> NeighbourWalk {
    let rz = neighbour_reach_z();
    let ry = i32(params.cell_reach);
    let rows = u32(2 * rz + 1) * u32(2 * ry + 1) * 2u;
    return NeighbourWalk(vec3<u32>(cell_coords(x).xyz), cell_axes(x), rz, ry, rows);
}

// Row `k`'s offsets (oy, oz) and part.
fn walk_row(w: NeighbourWalk, k: u32) -> vec3<i32> {
    let ny = u32(2 * w.ry + 1);
    let t = k / 2u;
    return vec3<i32>(i32(t % ny) - w.ry, i32(t / ny) - w.rz, i32(k % 2u));
}

// Slots [x, y) of row `k` of the walk (`neighbour_row_range`).
fn walk_row_range(w: NeighbourWalk, k: u32) -> vec2<u32> {
    let o = walk_row(w, k);
    return neighbour_row_range(w.axes, w.c, o.x, o.y, u32(o.z));
}
