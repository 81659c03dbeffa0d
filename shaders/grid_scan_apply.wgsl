// Reduce-then-scan, part 3: cell_start = block offset + exclusive scan within the block; the
// last entry, cell_start[n_cells + 1], is the particle count. Twin: cpu::grid::grid_scan_apply.
//#include params.wgsl

const SCAN_BLOCK: u32 = 256u;
@group(0) @binding(1) var<storage, read> cell_count: array<u32>;
@group(0) @binding(2) var<storage, read> block_sums: array<u32>;
@group(0) @binding(3) var<storage, read_write> cell_start: array<u32>;

var<workgroup> scan: array<u32, SCAN_BLOCK>;

@compute @workgroup_size(SCAN_BLOCK)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let block = wid.x + wid.y * nwg.x;
    // Excess workgroups of a 2-D split (uniform per workgroup, so before any barrier).
    if block >= params.n_blocks { return; }
    let c = block * SCAN_BLOCK + lid.x;
    let n = params.grid_dims.w + 1u;
    let own = select(0u, cell_count[min(c, n - 1u)], c < n);
    scan[lid.x] = own;
    workgroupBarrier();
    for (var off = 1u; off < SCAN_BLOCK; off = off * 2u) {
        var v = scan[lid.x];
        if lid.x >= off { v += scan[lid.x - off]; }
        workgroupBarrier();
        scan[lid.x] = v;
        workgroupBarrier();
    }
    let base = block_sums[block];
    if c < n {
        cell_start[c] = base + scan[lid.x] - own;
        if c == n - 1u { cell_start[n] = base + scan[lid.x]; }
    }
}
