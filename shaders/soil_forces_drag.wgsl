// A coupled step's soil force loop: soil_forces (soil_force_loop.wgsl) with the drag of the
// fluid around each soil particle gathered in the same walk (the fluid's accelerations of this
// step, from fluid_forces_drag) and integrated over the coming half step (drag_gather.wgsl).
// Twin: cpu::soil::soil_forces_drag.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include soil.wgsl
//#include drag.wgsl
//#include drag_gather.wgsl
//#include soil_force_loop.wgsl

@group(0) @binding(9) var<storage, read_write> clock: Clock;
@group(0) @binding(10) var<storage, read_write> acc_eff: array<vec4<f32>>;
// Water saturation (read only when UNSATURATED; a stub otherwise).
@group(0) @binding(11) var<storage, read> saturation: array<f32>;
// The drag sums kept for the next step's first drag (twin: cpu::coupling::DragSums).
@group(0) @binding(12) var<storage, read_write> drag_velocity: array<vec4<f32>>;
@group(0) @binding(13) var<storage, read_write> drag_acceleration: array<vec4<f32>>;
@group(0) @binding(14) var<storage, read_write> drag_surface: array<vec4<f32>>;
