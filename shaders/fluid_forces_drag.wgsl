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
//#include drag_loop_bindings.wgsl
//#include fluid_force_loop.wgsl
