// The drag's neighbour sums of one particle, gathered pair by pair, and its closed form at the
// end: in the drag's own walk (a frame's first step) and in the force loops of the others
// (fluid_forces_drag, soil_forces_drag). Twin: cpu::coupling::DragGather. Needs drag.wgsl and
// the bindings clock, pos, vel, info, acc, acc_eff, saturation, drag_velocity,
// drag_acceleration and drag_surface of the stage that includes it; drag_gather_none.wgsl is
// the same interface for a force loop without the drag.

const DRAG_IN_LOOP: bool = true;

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
fn drag_leave(i: u32, a_eff: vec4<f32>) {
    acc_eff[i] = a_eff;
    drag_velocity[i] = vec4<f32>(0.0);
    drag_acceleration[i] = vec4<f32>(0.0);
    drag_surface[i] = vec4<f32>(0.0);
}

// The other layer around particle i, summed (twin: cpu::coupling::OtherLayer).
struct DragGather {
    is_soil: bool,
    phase: u32,
    mat_i: u32,
    rho_o: f32,
    k_o: f32,
    vol_o: f32,
    v_o: vec3<f32>,
    acc_o: vec3<f32>,
    fixed_o: bool,
    // A fluid particle: the direction into the soil and the soil's porosity around it.
    into_soil: vec3<f32>,
    n_o: f32,
    // Σ m_j W ρ_j: the partial density the other layer's particles carry.
    carried_o: f32,
}

fn drag_gather_begin(i: u32) -> DragGather {
    let inf = info[i];
    let phase = phase_bits(inf);
    return DragGather(phase == PHASE_SOIL, phase, inf.y & MATERIAL_MASK, 0.0, 0.0, 0.0,
                      vec3<f32>(0.0), vec3<f32>(0.0), false, vec3<f32>(0.0), 0.0, 0.0);
}

// Neighbour j at pair vector r (|r|² = r2, within the support), if of the other layer. Twin:
// cpu::coupling::DragGather::add.
fn drag_gather_pair(g: ptr<function, DragGather>, i: u32, j: u32, r: vec3<f32>, r2: f32) {
    let is_soil = (*g).is_soil;
    let ij = info[j];
    let phase_j = phase_bits(ij);
    let other = select(phase_j == PHASE_SOIL, is_fluid(phase_j), is_soil);
    if !other { return; }
    let mat_j = ij.y & MATERIAL_MASK;
    var soil_mat = mat_j;
    var soil_rho = vel[j].w;
    var fluid_mat = (*g).mat_i;
    var fluid_phase = (*g).phase;
    // The more mobile of the soil particle's and the fluid particle's saturation.
    var sat = upwind_saturation(fluid_phase, saturation_of(j), saturation_of(i));
    if is_soil {
        soil_mat = (*g).mat_i;
        soil_rho = vel[i].w;
        fluid_mat = mat_j;
        fluid_phase = phase_j;
        sat = upwind_saturation(phase_j, saturation_of(i), saturation_of(j));
    }
    let sm = params.soil[soil_mat];
    if sm.conductivity <= 0.0 { return; }
    let n = soil_porosity(sm.grain_density, soil_rho);
    let k_pair = drag_coefficient(UNSATURATED, n, params.materials[fluid_mat].drag_scale, sm.conductivity, fluid_phase, sat);
    let rr = sqrt(r2);
    let mw = pos[j].w * kernel_w(rr);
    (*g).rho_o += mw;
    (*g).carried_o += mw * vel[j].w;
    // A soil particle averages its fluid neighbours' coefficients by volume (twin).
    var kw = mw;
    if is_soil { kw = mw / vel[j].w; }
    (*g).k_o += kw * k_pair;
    (*g).vol_o += kw;
    if !is_soil {
        (*g).n_o += kw * n;
        let fv = kernel_grad_factor(rr) * pos[j].w / vel[j].w;
        (*g).into_soil += fv * r;
    }
    (*g).v_o += mw * vel[j].xyz;
    (*g).acc_o += mw * acc[j].xyz;
    if (params.materials[mat_j].flags & MATERIAL_FIXED) != 0u { (*g).fixed_o = true; }
}

// Particle i's drag-integrated acceleration for its acceleration without the drag a_i and the
// porosity phi_i it sees (a fluid particle's), and the sums it keeps for the next step's first
// drag. Twin: cpu::coupling::DragGather::drag.
fn drag_gather_end(i: u32, a_i: vec4<f32>, phi_i: f32, g: DragGather) {
    let applies = drag_applies(info[i]);
    if applies == DRAG_KEEPS { drag_leave(i, a_i); return; }
    if applies == DRAG_ZERO { drag_leave(i, vec4<f32>(0.0)); return; }
    if g.rho_o <= 0.0 || g.k_o <= 0.0 { drag_leave(i, a_i); return; }
    let h = clock.dt * 0.5;
    // The layer (twin: cpu::coupling::OtherLayer::layer).
    var share = 1.0;
    if !g.is_soil && params.drag_surface_share == 1u { share = surface_share(phi_i, g.n_o / g.vol_o); }
    var nh = vec3<f32>(0.0);
    if share < 1.0 {
        let gm = sqrt(dot(g.into_soil, g.into_soil));
        if gm > 0.0 { nh = g.into_soil / gm; }
    }
    var o = Layer(g.fixed_o, g.rho_o, g.k_o / g.vol_o, g.v_o / g.rho_o, g.acc_o / g.rho_o, nh, share);
    if g.fixed_o {
        o.velocity = vec3<f32>(0.0);
        o.acceleration = vec3<f32>(0.0);
    }
    let rho_i = vel[i].w;
    let a_eff = drag_relaxed_acceleration(a_i.xyz, vel[i].xyz, rho_i, h, o);
    acc_eff[i] = vec4<f32>(a_eff, 0.0);
    // The layer after the kick of h: the two-body solution seen from the layer's side, at the
    // partial density its particles carry (twin: cpu::coupling::DragSums::after_kick).
    var v_after = vec4<f32>(0.0, 0.0, 0.0, -1.0);
    if !g.fixed_o {
        let rho_c = g.carried_o / g.rho_o;
        let w_i = rho_i / (rho_i + rho_c);
        let inv_tau = o.k_bar * (1.0 / rho_i + 1.0 / rho_c);
        let f = relax_factor(h * inv_tau);
        let force = a_i.xyz - o.acceleration;
        let delta = vel[i].xyz - o.velocity;
        let a_m = a_i.xyz - (1.0 - w_i) * force;
        let a_eff_o = a_m - w_i * f * (force - delta * inv_tau);
        v_after = vec4<f32>(o.velocity + h * a_eff_o, g.rho_o);
    }
    drag_velocity[i] = v_after;
    drag_acceleration[i] = vec4<f32>(o.acceleration, o.k_bar);
    drag_surface[i] = vec4<f32>(nh, share);
}
