// Reduce-then-scan, part 1: the sum of each block of SCAN_BLOCK cell counts.
// Twin: cpu::grid::grid_scan_blocks.
//#include params.wgsl

const SCAN_BLOCK: u32 = 256u;
@group(0) @binding(1) var<storage, read> cell_count: array<u32>;
@group(0) @binding(2) var<storage, read_write> block_sums: array<u32>;

var<workgroup> partial: array<u32, SCAN_BLOCK>;

@compute @workgroup_size(SCAN_BLOCK)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let block = wid.x + wid.y * nwg.x;
    // Excess workgroups of a 2-D split (uniform per workgroup, so before any barrier).
    if block >= params.n_blocks { return; }
    let c = block * SCAN_BLOCK + lid.x;
    let n = params.grid_dims.w + 1u;
    partial[lid.x] = select(0u, cell_count[min(c, n - 1u)], c < n);
    workgroupBarrier();
    for (var stride = SCAN_BLOCK / 2u; stride > 0u; stride = stride / 2u) {
        if lid.x < stride { partial[lid.x] += partial[lid.x + stride]; }
        workgroupBarrier();
    }
    if lid.x == 0u { block_sums[block] = partial[0]; }
}
