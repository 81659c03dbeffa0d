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
//#include drag_loop_bindings.wgsl
//#include soil_force_loop.wgsl
