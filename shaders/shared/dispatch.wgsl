// The indirect dispatch arguments of every per-step stage (x, y, z triples at word offsets
// 0 particles, 3 cells + 1, 6 scan blocks, 9 single). Zero workgroups = the step is a no-op,
// which is how the GPU stops at a frame's end without a host round trip.
@group(0) @binding(1) var<storage, read_write> clock: Clock;
@group(0) @binding(2) var<storage, read_write> args: array<u32, 12>;

fn set_armed(on: bool) {
    let g = select(vec4<u32>(0u), params.groups, on);
    let h = params.groups_y;
    args[0] = g.x; args[1] = h.x; args[2] = 1u;
    args[3] = g.y; args[4] = h.y; args[5] = 1u;
    args[6] = g.z; args[7] = h.z; args[8] = 1u;
    args[9] = g.w; args[10] = h.w; args[11] = 1u;
}
