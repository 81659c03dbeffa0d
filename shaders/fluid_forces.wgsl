// The fused fluid force loop at the new density: pressure force (Hu & Adams 2006 form),
// Monaghan artificial viscosity, wall contact, gravity, and on Antuono's δ-SPH the next step's
// density gradient (cpu::fluid::gradient_in_forces). See cpu::fluid::fluid_forces (its
// twin). The loop itself is fluid_force_loop.wgsl, shared with fluid_forces_drag.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include eos.wgsl
//#include moments.wgsl
//#include drag_gather_none.wgsl
//#include fluid_force_loop.wgsl
