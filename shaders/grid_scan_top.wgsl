// Reduce-then-scan, part 2: exclusive scan of the block sums by one workgroup (each thread
// scans a contiguous chunk; no inter-workgroup forward progress is assumed).
// Twin: cpu::grid::grid_scan_top.
//#include params.wgsl

const SCAN_BLOCK: u32 = 256u;
@group(0) @binding(1) var<storage, read_write> block_sums: array<u32>;

var<workgroup> chunk_sum: array<u32, SCAN_BLOCK>;

@compute @workgroup_size(SCAN_BLOCK)
fn main(@builtin(local_invocation_id) lid: vec3<u32>) {
    let nb = params.n_blocks;
    let per = (nb + SCAN_BLOCK - 1u) / SCAN_BLOCK;
    let lo = min(lid.x * per, nb);
    let hi = min(lo + per, nb);
    var s = 0u;
    for (var k = lo; k < hi; k++) { s += block_sums[k]; }
    chunk_sum[lid.x] = s;
    workgroupBarrier();
    // Hillis–Steele inclusive scan of the chunk sums.
    for (var off = 1u; off < SCAN_BLOCK; off = off * 2u) {
        var v = chunk_sum[lid.x];
        if lid.x >= off { v += chunk_sum[lid.x - off]; }
        workgroupBarrier();
        chunk_sum[lid.x] = v;
        workgroupBarrier();
    }
    var acc = chunk_sum[lid.x] - s;
    for (var k = lo; k < hi; k++) {
        let x = block_sums[k];
        block_sums[k] = acc;
        acc += x;
    }
}
