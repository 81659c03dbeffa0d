// The interface of soil_walls_gather.wgsl for a density loop whose walls take nothing from the
// soil (scenes without porous coupling, where soil_walls runs): nothing gathered or written.

struct SoilWallGather { unused: f32 }

fn soil_walls_begin() -> SoilWallGather { return SoilWallGather(0.0); }

fn soil_walls_pair(g: ptr<function, SoilWallGather>, j: u32, r: vec3<f32>, r2: f32) {}

fn soil_walls_end(i: u32, g: SoilWallGather) {}
