// Order each cell's particles by id: a deterministic order whatever the scatter's timing.
// (Inactive particles, in the sentinel range, keep the scatter's order; outputs are written in
// id order, so they stay deterministic.)
// One thread per cell, insertion sort (cells hold a few dozen particles).
// Twin: cpu::grid::grid_sort_cells.
//#include params.wgsl

@group(0) @binding(1) var<storage, read> cell_start: array<u32>;
@group(0) @binding(2) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read_write> sorted: array<u32>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let c = flat_index(gid, nwg);
    // Cells only: the sentinel range of inactive particles is never read by a neighbour loop,
    // and sorting it (one thread, O(k²)) would stall runs with many inactive particles.
    if c >= params.grid_dims.w { return; }
    let lo = cell_start[c];
    let hi = cell_start[c + 1u];
    for (var k = lo + 1u; k < hi; k++) {
        let v = sorted[k];
        let key = info[v].x;
        var m = k;
        loop {
            if m <= lo { break; }
            let prev = sorted[m - 1u];
            if info[prev].x <= key { break; }
            sorted[m] = prev;
            m -= 1u;
        }
        sorted[m] = v;
    }
}
