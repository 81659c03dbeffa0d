// The fluid density loop with the half-step velocities: ρ_new = ρ + dt·(continuity + δ-SPH
// diffusion of what is not linear (Antuono) or not hydrostatic (Fourtakas)). See cpu::fluid::fluid_density (its twin) for the
// equations and why this is a loop of its own. A wall particle's thread gathers the wall's
// pressure instead (wall_pressure). In coupled scenes the same walk sums the porosity and
// saturation each particle sees (porosity.wgsl), while it reads its neighbours' porosity from
// the step before, extrapolated over the step (porosity_before).
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include wall_neighbours.wgsl
//#include moments.wgsl
//#include eos.wgsl
//#include porosity.wgsl
// The loop itself is fluid_density_loop.wgsl, shared with fluid_density_soil_walls.
//#include soil_walls_gather_none.wgsl
//#include fluid_density_loop.wgsl
