// Darcy drag between soil and fluid (water, air), integrated exactly over the coming half step: the
// accelerations the kicks apply, and the other layer around each particle as the next step's
// first drag (drag_from_sums) will find it. See cpu::coupling::drag (its twin) for the equations.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include soil.wgsl
//#include drag.wgsl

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

// Twin: cpu::coupling::upwind_saturation.
fn upwind_saturation(fluid_phase: u32, soil_sat: f32, fluid_sat: f32) -> f32 {
    if fluid_phase == PHASE_WATER { return max(soil_sat, fluid_sat); }
    return min(soil_sat, fluid_sat);
}

fn saturation_of(k: u32) -> f32 {
    if UNSATURATED { return saturation[k]; }
    return 1.0;
}

// The drag leaves a_eff = a (or 0), and no layer for the next step's first drag.
fn leave_alone(i: u32, a_eff: vec4<f32>) {
    acc_eff[i] = a_eff;
    drag_velocity[i] = vec4<f32>(0.0);
    drag_acceleration[i] = vec4<f32>(0.0);
    drag_surface[i] = vec4<f32>(0.0);
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    let a_i = acc[i];
    let phase = phase_bits(inf);
    let mat_i = inf.y & MATERIAL_MASK;
    let applies = drag_applies(inf);
    if applies == DRAG_KEEPS { leave_alone(i, a_i); return; }
    if applies == DRAG_ZERO { leave_alone(i, vec4<f32>(0.0)); return; }
    let is_soil = phase == PHASE_SOIL;
    let h = clock.dt * 0.5;
    let s2 = params.support * params.support;
    let xi = pos[i].xyz;
    var rho_o = 0.0;
    var k_o = 0.0;
    var vol_o = 0.0;
    var v_o = vec3<f32>(0.0);
    var acc_o = vec3<f32>(0.0);
    var fixed_o = false;
    // A fluid particle: the direction into the soil and the soil's porosity around it (twin).
    var into_soil = vec3<f32>(0.0);
    var n_o = 0.0;
    // Σ m_j W ρ_j: the partial density the other layer's particles carry (twin:
    // cpu::coupling::OtherLayer::carried).
    var carried_o = 0.0;
    let c = vec3<u32>(cell_coords(xi).xyz);
    let axes = cell_axes(xi);
    let rz = neighbour_reach_z();
    let ry = i32(params.cell_reach);
    for (var oz = -rz; oz <= rz; oz++) {
        for (var oy = -ry; oy <= ry; oy++) {
            // A row of 2·reach + 1 cells is one slot range (two across a periodic seam).
            for (var part = 0u; part < 2u; part++) {
                let range = neighbour_row_range(axes, c, oy, oz, part);
                for (var j = range.x; j < range.y; j++) {
                let r = pair_vector(xi, pos[j].xyz);
                let r2 = dot(r, r);
                if r2 >= s2 { continue; }
                let ij = info[j];
                let phase_j = phase_bits(ij);
                let other = select(phase_j == PHASE_SOIL, is_fluid(phase_j), is_soil);
                if !other { continue; }
                let mat_j = ij.y & MATERIAL_MASK;
                var soil_mat = mat_j;
                var soil_rho = vel[j].w;
                var fluid_mat = mat_i;
                var fluid_phase = phase;
                // The more mobile of the soil particle's and the fluid particle's saturation
                // (twin: cpu::coupling::upwind_saturation).
                var sat = upwind_saturation(phase, saturation_of(j), saturation_of(i));
                if is_soil {
                    soil_mat = mat_i;
                    soil_rho = vel[i].w;
                    fluid_mat = mat_j;
                    fluid_phase = phase_j;
                    sat = upwind_saturation(phase_j, saturation_of(i), saturation_of(j));
                }
                let sm = params.soil[soil_mat];
                if sm.conductivity <= 0.0 { continue; }
                let n = soil_porosity(sm.grain_density, soil_rho);
                let k_pair = drag_coefficient(UNSATURATED, n, params.materials[fluid_mat].drag_scale, sm.conductivity, fluid_phase, sat);
                let mw = pos[j].w * kernel_w(sqrt(r2));
                rho_o += mw;
                carried_o += mw * vel[j].w;
                // A soil particle averages its fluid neighbours' coefficients by volume (twin).
                var kw = mw;
                if is_soil { kw = mw / vel[j].w; }
                k_o += kw * k_pair;
                vol_o += kw;
                if !is_soil {
                    n_o += kw * n;
                    let fv = kernel_grad_factor(sqrt(r2)) * pos[j].w / vel[j].w;
                    into_soil += fv * r;
                }
                v_o += mw * vel[j].xyz;
                acc_o += mw * acc[j].xyz;
                if (params.materials[mat_j].flags & MATERIAL_FIXED) != 0u { fixed_o = true; }
            }
            }
        }
    }
    if rho_o <= 0.0 || k_o <= 0.0 { leave_alone(i, a_i); return; }
    // The layer (twin: cpu::coupling::OtherLayer::layer).
    var share = 1.0;
    if !is_soil && params.drag_surface_share == 1u { share = surface_share(porosity[i], n_o / vol_o); }
    var nh = vec3<f32>(0.0);
    if share < 1.0 {
        let gm = sqrt(dot(into_soil, into_soil));
        if gm > 0.0 { nh = into_soil / gm; }
    }
    var o = Layer(fixed_o, rho_o, k_o / vol_o, v_o / rho_o, acc_o / rho_o, nh, share);
    if fixed_o {
        o.velocity = vec3<f32>(0.0);
        o.acceleration = vec3<f32>(0.0);
    }
    let rho_i = vel[i].w;
    let a_eff = drag_relaxed_acceleration(a_i.xyz, vel[i].xyz, rho_i, h, o);
    acc_eff[i] = vec4<f32>(a_eff, 0.0);
    // The layer after the kick of h: the two-body solution seen from the layer's side, at the
    // partial density its particles carry (twin: cpu::coupling::DragSums::after_kick).
    var v_after = vec4<f32>(0.0, 0.0, 0.0, -1.0);
    if !fixed_o {
        let rho_c = carried_o / rho_o;
        let w_i = rho_i / (rho_i + rho_c);
        let inv_tau = o.k_bar * (1.0 / rho_i + 1.0 / rho_c);
        let f = relax_factor(h * inv_tau);
        let force = a_i.xyz - o.acceleration;
        let delta = vel[i].xyz - o.velocity;
        let a_m = a_i.xyz - (1.0 - w_i) * force;
        let a_eff_o = a_m - w_i * f * (force - delta * inv_tau);
        v_after = vec4<f32>(o.velocity + h * a_eff_o, rho_o);
    }
    drag_velocity[i] = v_after;
    drag_acceleration[i] = vec4<f32>(o.acceleration, o.k_bar);
    drag_surface[i] = vec4<f32>(nh, share);
}
