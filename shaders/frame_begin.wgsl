// Once per frame, after the host has written clock.frame_end: start the frame clock and arm the
// step's indirect dispatches. Twin: cpu::integrate::frame_begin.
//#include params.wgsl
//#include dispatch.wgsl

@compute @workgroup_size(1)
fn main() {
    clock.elapsed = 0.0;
    clock.elapsed_lo = 0.0;
    let ok = atomicLoad(&clock.bad_id) == NO_PARTICLE;
    clock.dt = select(0.0, min(clock.dt_cfl, clock.frame_end), ok);
    set_armed(ok);
}
