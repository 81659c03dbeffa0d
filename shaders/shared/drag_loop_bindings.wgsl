// Bindings 9–14 of a force loop that gathers the drag (fluid_forces_drag, soil_forces_drag),
// after its loop's own 1–8: what drag_gather.wgsl reads and writes besides them. Keep in sync
// with gpu::stages::DRAG_IN_LOOP.

@group(0) @binding(9) var<storage, read_write> clock: Clock;
@group(0) @binding(10) var<storage, read_write> acc_eff: array<vec4<f32>>;
// Water saturation (read only when UNSATURATED; a stub otherwise).
@group(0) @binding(11) var<storage, read> saturation: array<f32>;
// The drag sums kept for the next step's first drag (twin: cpu::coupling::DragSums).
@group(0) @binding(12) var<storage, read_write> drag_velocity: array<vec4<f32>>;
@group(0) @binding(13) var<storage, read_write> drag_acceleration: array<vec4<f32>>;
@group(0) @binding(14) var<storage, read_write> drag_surface: array<vec4<f32>>;
