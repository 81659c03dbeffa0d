// Fluid particles: pressure from their equation of state. Wall particles: pressure
// extrapolated from the surrounding fluid with the body-force term and, for no-slip walls, the
// mirrored velocity (Adami, Hu & Adams 2012), and the wall density ρ(p_w) into vel.w; a
// free-slip wall also keeps the fluid's mean velocity in vel.xyz (a wall writes only its own vel
// and reads only fluid neighbours). Twin: cpu::fluid::fluid_pressure.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include wall_neighbours.wgsl
//#include eos.wgsl

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read> rho_new: array<f32>;
@group(0) @binding(6) var<storage, read_write> pres: array<vec4<f32>>;
// Porosity seen by each particle (coupled scenes; read only when COUPLED).
@group(0) @binding(7) var<storage, read> porosity: array<f32>;
@group(0) @binding(8) var<storage, read> cell_mobile: array<u32>;

// The equation of state, with no tension where the density is summed. Twin:
// cpu::fluid::fluid_pressure_eos (why, there).
fn fluid_pressure_eos(m: Material, rho: f32) -> f32 {
    let p = pressure_eos(m, rho);
    if SUMMATION_DENSITY { return max(p, 0.0); }
    return p;
}

fn porosity_of(k: u32) -> f32 {
    if COUPLED { return porosity[k]; }
    return 1.0;
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    if !is_active(inf) { pres[i] = vec4<f32>(0.0); return; }
    let mi = material_of(inf);
    // Soil keeps its artificial stress here (soil_stress), none while the skeleton is held.
    if mi.phase == PHASE_SOIL { pres[i] = vec4<f32>(0.0); return; }
    if mi.phase != PHASE_WALL {
        // Pore water: the equation of state of the true density ρ̄/φ (its density band is
        // fluid_density's).
        pres[i] = vec4<f32>(fluid_pressure_eos(mi, rho_new[i] / porosity_of(i)), 0.0, 0.0, 0.0);
        return;
    }
    let xi = pos[i].xyz;
    let s2 = params.support * params.support;
    var sw = 0.0;
    var spw = 0.0;
    var srw = vec3<f32>(0.0);
    var svw = vec3<f32>(0.0);
    let c = vec3<u32>(cell_coords(xi).xyz);
    let axes = cell_axes(xi);
    let rz = neighbour_reach_z();
    let ry = i32(params.cell_reach);
    for (var oz = -rz; oz <= rz; oz++) {
        for (var oy = -ry; oy <= ry; oy++) {
            // A row of 2·reach + 1 cells is one slot range (two across a periodic seam).
            for (var part = 0u; part < 2u; part++) {
                let range = mobile_row_range(axes, c, oy, oz, part);
                for (var j = range.x; j < range.y; j++) {
                    let r = pair_vector(xi, pos[j].xyz);
                    let r2 = dot(r, r);
                    if r2 >= s2 { continue; }
                    let ij = info[j];
                    if !is_fluid(phase_bits(ij)) { continue; }
                    let mj = material_of(ij);
                    let w = kernel_w(sqrt(r2));
                    let rho_j = rho_new[j] / porosity_of(j);
                    sw += w;
                    spw += fluid_pressure_eos(mj, rho_j) * w;
                    srw += rho_j * r * w;
                    svw += vel[j].xyz * w;
            }
            }
        }
    }
    // A free-slip wall keeps the fluid's velocity along it in vel.xyz for the next continuity
    // sum (continuity_wall_velocity in fluid_density.wgsl); walls never move.
    // Not in coupled scenes (twin: cpu::fluid::moves_in_continuity).
    let free_slip = params.wall_slip != 1u && !COUPLED;
    if sw > 0.0 {
        let pw = (spw + dot(params.gravity.xyz, srw)) / sw;
        pres[i] = vec4<f32>(pw, -svw / sw);
        vel[i].w = density_eos(mi, pw);
        if free_slip { vel[i] = vec4<f32>(svw / sw, vel[i].w); }
    } else {
        pres[i] = vec4<f32>(0.0);
        vel[i].w = density_eos(mi, 0.0);
        if free_slip { vel[i] = vec4<f32>(vec3<f32>(0.0), vel[i].w); }
    }
}
