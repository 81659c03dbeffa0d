// Soil momentum (seed eq. 11) at the new stress and density: Σ m_j (σ_i/ρ_i² + σ_j/ρ_j² +
// (R_i + R_j) f^4)·∇W − Σ m_j Π_ij ∇W + g − ζ v. Walls: mass ρ_w dp^dim, their extrapolated
// stress, ghost velocity, no artificial stress. Twin: cpu::soil::soil_forces. The loop itself
// is soil_force_loop.wgsl, shared with soil_forces_drag.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include soil.wgsl
//#include drag_gather_none.wgsl
//#include soil_force_loop.wgsl
