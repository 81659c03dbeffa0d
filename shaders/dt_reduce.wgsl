// Global min of the time-step candidates (one workgroup, strided: min is order-independent,
// so the result is deterministic), then the clock: elapsed += dt, the next dt clamped to the
// frame's end, and the dispatches disarmed at the end or when the watchdog fired.
// Twin: cpu::integrate::dt_reduce.
//#include params.wgsl
//#include dispatch.wgsl

const RED: u32 = 256u;
@group(0) @binding(3) var<storage, read> dt_cand: array<f32>;

var<workgroup> mins: array<f32, RED>;

@compute @workgroup_size(RED)
fn main(@builtin(local_invocation_id) lid: vec3<u32>) {
    var m = DT_NONE;
    for (var k = lid.x; k < params.n_particles; k += RED) { m = min(m, dt_cand[k]); }
    mins[lid.x] = m;
    workgroupBarrier();
    for (var stride = RED / 2u; stride > 0u; stride = stride / 2u) {
        if lid.x < stride { mins[lid.x] = min(mins[lid.x], mins[lid.x + stride]); }
        workgroupBarrier();
    }
    if lid.x != 0u { return; }
    // Kahan summation of the frame clock (true time = elapsed − elapsed_lo).
    let y = clock.dt - clock.elapsed_lo;
    // × unit (= 1): stops the compiler from reducing (t − elapsed) − y to 0.
    let t = (clock.elapsed + y) * params.unit;
    clock.elapsed_lo = (t - clock.elapsed) - y;
    clock.elapsed = t;
    if clock.dt > 0.0 { clock.step += 1u; }
    clock.dt_cfl = min(mins[0], params.dt_max);
    let rem = (clock.frame_end - clock.elapsed) + clock.elapsed_lo;
    if atomicLoad(&clock.bad_id) != NO_PARTICLE {
        clock.bad_step = clock.step;
        clock.bad_elapsed = clock.elapsed;
        clock.dt = 0.0;
        set_armed(false);
    } else if rem <= clock.frame_end * 1e-6 {
        clock.dt = 0.0;
        set_armed(false);
    } else {
        clock.dt = min(clock.dt_cfl, rem);
    }
}
