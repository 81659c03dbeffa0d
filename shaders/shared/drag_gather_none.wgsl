// The interface of drag_gather.wgsl for a force loop without the drag (scenes without porous
// coupling): nothing gathered, nothing written, no bindings.

const DRAG_IN_LOOP: bool = false;

struct DragGather { unused: f32 }

fn drag_gather_begin(i: u32) -> DragGather { return DragGather(0.0); }

fn drag_gather_pair(g: ptr<function, DragGather>, i: u32, j: u32, r: vec3<f32>, r2: f32) {}

fn drag_gather_end(i: u32, a_i: vec4<f32>, phi_i: f32, g: DragGather) {}

fn drag_leave(i: u32, a_eff: vec4<f32>) {}
