// The neighbour loop of a wall particle, which reads only fluid and soil neighbours (the stages
// that bind `cell_mobile`, counted by grid_count); the twin of cpu::grid::walk_cell_rows with
// `mobile_only`. Most walls lie deep in the wall layers or beside empty space: their rows hold
// no fluid or soil, and they read a few counts instead of every wall particle around them.

// Slots [x, y) of one row of the neighbourhood (see `neighbour_row_range`), trimmed to the cells
// from the first to the last that hold fluid or soil: the same fluid and soil neighbours in
// the same order.
fn mobile_row_range(ax: CellAxes, c: vec3<u32>, oy: i32, oz: i32, part: u32) -> vec2<u32> {
    let cells = neighbour_row_cells(ax, c, oy, oz, part);
    var a = cells.x;
    var b = cells.y;
    while a < b && cell_mobile[a] == 0u { a++; }
    while b > a && cell_mobile[b - 1u] == 0u { b--; }
    if a == b { return vec2<u32>(0u, 0u); }
    return vec2<u32>(cell_start[a], cell_start[b]);
}

// Slots of row `k` of the walk (`walk_row_range`), trimmed as `mobile_row_range`.
fn walk_mobile_row_range(w: NeighbourWalk, k: u32) -> vec2<u32> {
    let o = walk_row(w, k);
    return mobile_row_range(w.axes, w.c, o.x, o.y, u32(o.z));
}
