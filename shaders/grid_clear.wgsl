// Zero the cell counts and the cells' fluid and soil counts (n_cells + 1 entries: the last is
// the sentinel cell of inactive particles). Twin: cpu::grid::grid_clear.
//#include params.wgsl

@group(0) @binding(1) var<storage, read_write> cell_count: array<u32>;
@group(0) @binding(2) var<storage, read_write> cell_mobile: array<u32>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let c = flat_index(gid, nwg);
    if c <= params.grid_dims.w {
        cell_count[c] = 0u;
        cell_mobile[c] = 0u;
    }
}
