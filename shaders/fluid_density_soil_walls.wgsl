// A coupled step's density loop where walls border the soil: fluid_density
// (fluid_density_loop.wgsl) whose walls' threads also take the soil's stress, density and ghost
// velocity (soil_walls_gather.wgsl) in the walk that gathers their pressure, from the inputs
// soil_walls would read after it (the fluid stages change neither the soil's stress nor its
// velocity). Twin: cpu::fluid::fluid_density_soil_walls.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include wall_neighbours.wgsl
//#include moments.wgsl
//#include eos.wgsl
//#include porosity.wgsl
//#include soil.wgsl
//#include soil_walls_gather.wgsl
//#include fluid_density_loop.wgsl

@group(0) @binding(12) var<storage, read_write> stress_a: array<vec4<f32>>;
@group(0) @binding(13) var<storage, read_write> stress_b: array<vec4<f32>>;
// Walls: the soil's ghost velocity in xyz (a wall does not move).
@group(0) @binding(14) var<storage, read_write> acc: array<vec4<f32>>;
