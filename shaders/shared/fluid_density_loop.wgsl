// The density loop of fluid_density and fluid_density_soil_walls: bindings 1–11, the walls'
// pressure and the entry point. The stage that includes it brings the walls' soil interface
// (soil_walls_gather.wgsl, or soil_walls_gather_none.wgsl). Twin: cpu::fluid::fluid_density_in.

@group(0) @binding(1) var<storage, read_write> clock: Clock;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(5) var<storage, read> cell_start: array<u32>;
@group(0) @binding(6) var<storage, read_write> rho_new: array<f32>;
// (∇ρ̃, φ): the renormalised gradient of the true density the last force loop gathered (Antuono's
// scheme), read, and the porosity each particle sees (coupled scenes), which each particle's
// thread writes for itself (nothing in this stage reads w). A stub when neither is used.
@group(0) @binding(7) var<storage, read_write> density_gradient: array<vec4<f32>>;
// Kahan compensation of ρ̄ (coupled scenes; a stub otherwise), updated in place: this stage and
// the kick that commits rho_new run in the same steps.
@group(0) @binding(8) var<storage, read_write> rho_lo: array<f32>;
// Walls: (p_w, ghost velocity), each wall's thread writes its own; fluid: (p, the density's rate
// over the last step, and in coupled scenes the porosity's rate and the porosity), which the
// threads read of their neighbours (fluid_pressure writes it).
@group(0) @binding(9) var<storage, read_write> pres: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read> cell_mobile: array<u32>;
// Water saturation (written only when UNSATURATED; a stub otherwise).
@group(0) @binding(11) var<storage, read_write> saturation: array<f32>;

// The porosity fluid particle k saw at the last step, extrapolated over this one, φ + dt·φ̇
// (1 outside coupled scenes). Twin: cpu::fluid::porosity_before.
fn porosity_before(k: u32) -> f32 {
    if COUPLED { return pres[k].w + clock.dt * pres[k].z; }
    return 1.0;
}

// Coupled scenes: what a thread hands on of its porosity sums.
fn write_porosity(i: u32, ps: vec2<f32>) {
    density_gradient[i].w = ps.x;
    if UNSATURATED { saturation[i] = ps.y; }
}

// A wall in the continuity: at rest if no-slip or in a coupled scene; if free-slip, the fluid's
// velocity along it (the Shepard mean fluid_pressure stored in the wall's vel.xyz) and none
// across it. Twins: cpu::fluid::continuity_wall_velocity, moves_in_continuity.
fn continuity_wall_velocity(x_wall: vec3<f32>, v_fluid: vec3<f32>) -> vec3<f32> {
    var v = vec3<f32>(0.0);
    if params.wall_slip == 1u || COUPLED { return v; }
    for (var a = 0u; a < 3u; a++) {
        let normal = x_wall[a] < params.domain_lo[a] || x_wall[a] > params.domain_hi[a];
        if !normal { v[a] = v_fluid[a]; }
    }
    return v;
}

// Equal-mass water: ρ̄_i = Σ_j m_j W_ij over i's own material (j = i included) + ρ̄_i Σ_walls
// V_w W_iw. Twin: cpu::fluid::summation_density (why a sum, there).
fn summation_density(i: u32, mat_i: u32) -> f32 {
    let s2 = params.support * params.support;
    let xi = pos[i].xyz;
    var sum = pos[i].w * kernel_w(0.0);
    var wall = 0.0;
    let walk = neighbour_walk(xi);
    // Rows of 2·reach + 1 cells, each one slot range (two across a periodic seam).
    for (var row = 0u; row < walk.rows; row++) {
        let range = walk_row_range(walk, row);
        for (var j = range.x; j < range.y; j++) {
            if j == i { continue; }
            let r = pair_vector(xi, pos[j].xyz);
            let r2 = dot(r, r);
            if r2 >= s2 { continue; }
            let ij = info[j];
            if phase_bits(ij) == PHASE_WALL {
                wall += params.particle_volume * kernel_w(sqrt(r2));
            } else if (ij.y & MATERIAL_MASK) == mat_i {
                sum += pos[j].w * kernel_w(sqrt(r2));
            }
        }
    }
    return sum + vel[i].w * wall;
}

// A wall's pressure extrapolated from the fluid around it with the body-force term, and the
// mirrored velocity for no-slip walls (Adami, Hu & Adams 2012), from each fluid neighbour's
// density extrapolated over the step from the rate of the last (vel.w + dt·pres.y: this loop
// makes the new densities beside it; why, in the twin). In the same walk the wall takes the
// soil's stress where the stage brings soil_walls_gather.wgsl (fluid_density_soil_walls).
// Twin: cpu::fluid::wall_pressure_in.
fn wall_pressure(i: u32) -> vec4<f32> {
    let xi = pos[i].xyz;
    let s2 = params.support * params.support;
    var sw = 0.0;
    var spw = 0.0;
    var srw = vec3<f32>(0.0);
    var svw = vec3<f32>(0.0);
    var soil = soil_walls_begin();
    let walk = neighbour_walk(xi);
    // Rows of 2·reach + 1 cells, each one slot range (two across a periodic seam).
    for (var row = 0u; row < walk.rows; row++) {
        let range = walk_mobile_row_range(walk, row);
        for (var j = range.x; j < range.y; j++) {
                let r = pair_vector(xi, pos[j].xyz);
                let r2 = dot(r, r);
                if r2 >= s2 { continue; }
                soil_walls_pair(&soil, j, r, r2);
                let ij = info[j];
                if !is_fluid(phase_bits(ij)) { continue; }
                let mj = material_of(ij);
                let w = kernel_w(sqrt(r2));
                let vj = vel[j];
                let rho_j = (vj.w + clock.dt * pres[j].y) / porosity_before(j);
                sw += w;
                spw += fluid_pressure_eos(mj, rho_j) * w;
                srw += rho_j * r * w;
                svw += vj.xyz * w;
        }
    }
    soil_walls_end(i, soil);
    if sw > 0.0 {
        return vec4<f32>((spw + dot(params.gravity.xyz, srw)) / sw, -svw / sw);
    }
    return vec4<f32>(0.0);
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    let rho_i = vel[i].w;
    if !is_active(inf) { rho_new[i] = rho_i; return; }
    let mat_i = inf.y & MATERIAL_MASK;
    let mi = params.materials[mat_i];
    let phase = phase_bits(inf);
    if phase == PHASE_WALL {
        rho_new[i] = rho_i;
        pres[i] = wall_pressure(i);
        if COUPLED { write_porosity(i, vec2<f32>(1.0)); }
        return;
    }
    if !is_fluid(phase) {
        rho_new[i] = rho_i;
        // Soil: its porosity from its density, its saturation where air is near from a walk of
        // its own (this loop's walk is the fluid's).
        if COUPLED { write_porosity(i, porosity_walk(i, 1.0)); }
        return;
    }
    if SUMMATION_DENSITY {
        // Only in coupled scenes (the effect needs a porous soil): the band on ρ̄/φ as below.
        let t = summation_density(i, mat_i);
        rho_lo[i] = 0.0;
        rho_new[i] = t;
        let ps = porosity_walk(i, 1.0);
        write_porosity(i, ps);
        // Only the band's top: a summed density falls by geometry at a free surface (see the
        // twin).
        let ratio = (t / ps.x) / mi.rho0;
        if !(ratio <= params.density_ratio_hi) {
            atomicMin(&clock.bad_id, inf.x);
        }
        return;
    }
    let s2 = params.support * params.support;
    let xi = pos[i].xyz;
    let v_i = vel[i].xyz;
    let c_s = mi.sound_speed;
    // The diffusion takes i's porosity as its neighbours', extrapolated, not the φ_i this walk
    // sums (why, in the twin).
    let phi_star = porosity_before(i);
    let rho_true_i = rho_i / phi_star;
    var sums = no_porosity_sums();
    // Read once: the pair loop below needs only the neighbour's gradient.
    var grad_i = vec3<f32>(0.0);
    if DENSITY_GRADIENT { grad_i = density_gradient[i].xyz; }
    var drho = 0.0;
    let walk = neighbour_walk(xi);
    // Renormalised: B and G_ac = Σ V_j (v_i − v_j)_a ∇W_c in this loop, Σ_a (B⁻¹ G_a)_a after it
    // (B⁻¹ acts linearly; see the twin).
    var bm = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    var gm = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    // Rows of 2·reach + 1 cells, each one slot range (two across a periodic seam).
    for (var row = 0u; row < walk.rows; row++) {
        let range = walk_row_range(walk, row);
        for (var j = range.x; j < range.y; j++) {
                // Distance first: most candidates lie outside the support. (Inactive
                // particles sit in the sentinel cell, which no loop visits.)
                let r = pair_vector(xi, pos[j].xyz);
                let r2 = dot(r, r);
                if r2 >= s2 { continue; }
                if COUPLED { add_porosity_term(&sums, i, j, r2); }
                if j == i { continue; }
                let ij = info[j];
                let mat_j = ij.y & MATERIAL_MASK;
                let phase_j = phase_bits(ij);
                let is_wall = phase_j == PHASE_WALL;
                if !is_wall && !is_fluid(phase_j) { continue; }
                let f = kernel_grad_factor(sqrt(r2));
                let gw = f * r;
                let vj = vel[j];
                // Walls carry their last extrapolated density in vel.w.
                let vol_j = pos[j].w / vj.w;
                var v_ij = v_i - vj.xyz;
                if is_wall { v_ij = v_i - continuity_wall_velocity(pos[j].xyz, vj.xyz); }
                if RENORMALISED_CONTINUITY {
                    for (var a = 0; a < 3; a++) {
                        for (var k = 0; k < 3; k++) {
                            bm[a][k] = bm[a][k] - gw[a] * vol_j * r[k];
                            gm[a][k] = gm[a][k] + vol_j * v_ij[a] * gw[k];
                        }
                    }
                } else {
                    drho += rho_i * vol_j * dot(v_ij, gw);
                }
                if params.density_diffusion > 0.0 && mat_j == mat_i {
                    // On true densities (see the twin).
                    let d = vj.w / porosity_before(j) - rho_true_i;
                    var psi: f32;
                    if DENSITY_GRADIENT {
                        // Antuono: ψ = 2 (ρ̃_j − ρ̃_i) − (⟨∇ρ̃⟩_i + ⟨∇ρ̃⟩_j)·r_ji, r_ji = −r.
                        let gsum = grad_i + density_gradient[j].xyz;
                        let linear = -(gsum.x * r.x + gsum.y * r.y + gsum.z * r.z);
                        psi = 2.0 * d - linear;
                    } else {
                        // Fourtakas: ψ = 2 (ρ̃_j − ρ̃_i − Δρ^H), Δρ^H = −ρ0 g·r/c².
                        psi = 2.0 * (d + mi.rho0 * dot(params.gravity.xyz, r) / (c_s * c_s));
                    }
                    drho += phi_star * (params.density_diffusion * params.h * c_s * psi * (-f * r2) / (r2 + params.eta2) * vol_j);
                }
        }
    }
    if RENORMALISED_CONTINUITY {
        for (var a = 0; a < 3; a++) {
            drho += rho_i * solve_moments(bm, gm[a])[a];
        }
    }
    if COUPLED {
        let ps = porosity_and_saturation(sums, i, 1.0);
        let phi_i = ps.x;
        write_porosity(i, ps);
        let lo = rho_lo[i];
        let y = clock.dt * drho - lo;
        // × unit (= 1): stops the compiler from reducing (t − ρ) − y to 0.
        let t = (rho_i + y) * params.unit;
        rho_lo[i] = (t - rho_i) - y;
        rho_new[i] = t;
        // The watchdog's density band on the true density ρ̄/φ (the kick sees only the partial
        // density).
        let ratio = (t / phi_i) / mi.rho0;
        if !(ratio >= params.density_ratio_lo && ratio <= params.density_ratio_hi) {
            atomicMin(&clock.bad_id, inf.x);
        }
    } else {
        rho_new[i] = rho_i + clock.dt * drho;
    }
}
