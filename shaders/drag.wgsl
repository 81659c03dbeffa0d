// Darcy drag between soil and fluid, integrated exactly over the coming half step, in a walk of
// its own: the drag before a frame's first kick (the other steps' drag is gathered in the force
// loops, fluid_forces_drag and soil_forces_drag, and kept for the next step's first kick,
// drag_from_sums). See cpu::coupling::drag (its twin) for the equations.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include soil.wgsl
//#include drag.wgsl
//#include drag_gather.wgsl

@group(0) @binding(1) var<storage, read_write> clock: Clock;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(5) var<storage, read> cell_start: array<u32>;
@group(0) @binding(6) var<storage, read> acc: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> acc_eff: array<vec4<f32>>;
// Water saturation of fluid particles (read only when UNSATURATED).
@group(0) @binding(8) var<storage, read> saturation: array<f32>;
// Porosity each fluid particle sees (the density loop's, handed on by fluid_pressure), for the drag's surface share.
@group(0) @binding(9) var<storage, read> porosity: array<f32>;
// The drag sums (twin: cpu::coupling::DragSums).
@group(0) @binding(10) var<storage, read_write> drag_velocity: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> drag_acceleration: array<vec4<f32>>;
@group(0) @binding(12) var<storage, read_write> drag_surface: array<vec4<f32>>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    var g = drag_gather_begin(i);
    if drag_applies(info[i]) == DRAG_RELAXES {
        let s2 = params.support * params.support;
        let xi = pos[i].xyz;
        let walk = neighbour_walk(xi);
        // Rows of 2·reach + 1 cells, each one slot range (two across a periodic seam).
        for (var row = 0u; row < walk.rows; row++) {
            let range = walk_row_range(walk, row);
            for (var j = range.x; j < range.y; j++) {
                let r = pair_vector(xi, pos[j].xyz);
                let r2 = dot(r, r);
                if r2 < s2 { drag_gather_pair(&g, i, j, r, r2); }
            }
        }
    }
    drag_gather_end(i, acc[i], porosity[i], g);
}
