// A coupled step's fluid force loop: fluid_forces (fluid_force_loop.wgsl) with the drag of the
// soil around each fluid particle gathered in the same walk and integrated over the coming half
// step (drag_gather.wgsl). The soil's rows are soil_forces_drag's; the soil's accelerations this
// loop reads are the step before's, which reorder_soil carried into the cell order. Twin:
// cpu::fluid::fluid_forces_drag.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include eos.wgsl
//#include moments.wgsl
//#include soil.wgsl
//#include drag.wgsl
//#include drag_gather.wgsl
//#include fluid_force_loop.wgsl

@group(0) @binding(9) var<storage, read_write> clock: Clock;
@group(0) @binding(10) var<storage, read_write> acc_eff: array<vec4<f32>>;
// Water saturation (read only when UNSATURATED; a stub otherwise).
@group(0) @binding(11) var<storage, read> saturation: array<f32>;
// The drag sums kept for the next step's first drag (twin: cpu::coupling::DragSums).
@group(0) @binding(12) var<storage, read_write> drag_velocity: array<vec4<f32>>;
@group(0) @binding(13) var<storage, read_write> drag_acceleration: array<vec4<f32>>;
@group(0) @binding(14) var<storage, read_write> drag_surface: array<vec4<f32>>;
