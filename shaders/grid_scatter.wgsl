// Each particle takes a slot in its cell's range (order within a cell set by thread timing;
// grid_sort_cells makes it deterministic). Leaves cell_count at zero.
// Twin: cpu::grid::grid_scatter.
//#include params.wgsl

@group(0) @binding(1) var<storage, read> cell_of: array<u32>;
@group(0) @binding(2) var<storage, read> cell_start: array<u32>;
@group(0) @binding(3) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> sorted: array<u32>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let c = cell_of[i];
    let k = atomicSub(&cell_count[c], 1u) - 1u;
    sorted[cell_start[c] + k] = i;
}
