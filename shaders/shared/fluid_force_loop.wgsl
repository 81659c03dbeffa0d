// The fluid force loop of fluid_forces and fluid_forces_drag: bindings 1–8 and the entry point.
// The stage that includes it brings the drag's interface (drag_gather.wgsl, or
// drag_gather_none.wgsl: no drag). Twin: cpu::fluid::fluid_forces_in.

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read> pres: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> rho_new: array<f32>;
@group(0) @binding(7) var<storage, read_write> acc: array<vec4<f32>>;
// (∇ρ̃, φ). Coupled scenes: the porosity each particle sees (w, from fluid_density) is read. On
// Antuono's δ-SPH the gradient (xyz) is written for the next step's density loop, component by
// component: a particle writes the bytes of its own xyz alone, and the others read only w.
// Otherwise a stub, untouched.
@group(0) @binding(8) var<storage, read_write> density_gradient: array<vec4<f32>>;

// Keep in sync with cpu::fluid::PORE_PRESSURE_GAIN.
const PORE_PRESSURE_GAIN: f32 = 4.0;

fn porosity_of(k: u32) -> f32 {
    if COUPLED { return density_gradient[k].w; }
    return 1.0;
}

fn write_gradient(i: u32, g: vec3<f32>) {
    density_gradient[i].x = g.x;
    density_gradient[i].y = g.y;
    density_gradient[i].z = g.z;
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    let fused_gradient = DENSITY_GRADIENT;
    let mat_i = inf.y & MATERIAL_MASK;
    let mi = params.materials[mat_i];
    // With the drag, only fluid rows: the soil's are the soil loop's (its accelerations the
    // step before's, which this loop reads), and a wall's acc.xyz carries the soil's ghost
    // velocity (fluid_density_soil_walls).
    if DRAG_IN_LOOP && !is_fluid(mi.phase) { return; }
    if !is_active(inf) || !is_fluid(mi.phase) {
        acc[i] = vec4<f32>(0.0);
        if fused_gradient { write_gradient(i, vec3<f32>(0.0)); }
        drag_leave(i, vec4<f32>(0.0));
        return;
    }
    let s2 = params.support * params.support;
    let xi = pos[i].xyz;
    let m_i = pos[i].w;
    let rho_i = rho_new[i];
    let v_i = vel[i].xyz;
    let p_i = pres[i].x;
    let vol_i = m_i / rho_i;
    let inv_m_i = 1.0 / m_i;
    let c_s = mi.sound_speed;
    let no_slip = params.wall_slip == 1u;
    // −∇p/ρ with ρ the true density: −(φ/ρ̄)∇p.
    let phi_i = porosity_of(i);
    // Wall contact (physics::WALL_CONTACT): the distance r0 [m], 0 for none.
    let contact = params.wall_contact;
    var a = vec3<f32>(0.0);
    var gradient = gradient_sums();
    var drag = drag_gather_begin(i);
    let walk = neighbour_walk(xi);
    // Rows of 2·reach + 1 cells, each one slot range (two across a periodic seam).
    for (var row = 0u; row < walk.rows; row++) {
        let range = walk_row_range(walk, row);
        for (var j = range.x; j < range.y; j++) {
                if j == i { continue; }
                // Distance first: most candidates lie outside the support. (Inactive
                // particles sit in the sentinel cell, which no loop visits.)
                let r = pair_vector(xi, pos[j].xyz);
                let r2 = dot(r, r);
                if r2 >= s2 { continue; }
                let ij = info[j];
                let mat_j = ij.y & MATERIAL_MASK;
                let phase_j = phase_bits(ij);
                let is_wall = phase_j == PHASE_WALL;
                if phase_j == PHASE_SOIL {
                    drag_gather_pair(&drag, i, j, r, r2);
                    continue;
                }
                if !is_wall && !is_fluid(phase_j) { continue; }
                let f = kernel_grad_factor(sqrt(r2));
                let gw = f * r;
                let pj = pres[j];
                let p_j = pj.x;
                let m_j = pos[j].w;
                // Walls: this step's extrapolated density, stored in vel.w.
                let rho_j = select(rho_new[j], vel[j].w, is_wall);
                let vol_j = m_j / rho_j;
                let v_ij = v_i - vel[j].xyz;
                // Weighted by the true densities: the partial ones jump with the porosity.
                let phi_j = porosity_of(j);
                let ti = rho_i / phi_i;
                let tj = rho_j / phi_j;
                if fused_gradient && mat_j == mat_i {
                    gradient_sums_add(&gradient, f, r, vol_j, tj - ti);
                }
                var p_tilde = (tj * p_i + ti * p_j) / (ti + tj);
                if !is_wall && phase_j != mi.phase {
                    // Water–air pair across a porosity contrast: toward one pore pressure
                    // (cpu::fluid::pore_pressure_share).
                    let beta = min(PORE_PRESSURE_GAIN * abs(phi_i - phi_j), 1.0);
                    let g_r = dot(params.gravity.xyz, r);
                    let p_mid = 0.5 * (p_i + p_j) - 0.25 * (ti - tj) * g_r;
                    p_tilde += beta * (p_mid - p_tilde);
                }
                let fp = phi_i * ((vol_i * vol_i + vol_j * vol_j) * p_tilde * inv_m_i);
                a -= fp * gw;
                if is_wall {
                    let rr = sqrt(r2);
                    if rr < contact && rr > 0.0 {
                        a += c_s * c_s / (params.spacing * contact) * ((contact - rr) / rr) * r;
                    }
                }

                if mi.alpha > 0.0 && (!is_wall || no_slip) {
                    let vv = select(v_ij, v_i - pj.yzw, is_wall);
                    let vr = dot(vv, r);
                    if vr < 0.0 {
                        // One division: μ/ρ̄_ij = h v·r / ((r² + η²) ρ̄_ij).
                        let pi_ij = -mi.alpha * c_s * (params.h * vr) / ((r2 + params.eta2) * (0.5 * (rho_i + rho_j)));
                        a -= m_j * pi_ij * gw;
                    }
                }

        }
    }
    let a_i = vec4<f32>(a + params.gravity.xyz, 0.0);
    acc[i] = a_i;
    if fused_gradient { write_gradient(i, gradient_sums_solve(gradient)); }
    drag_gather_end(i, a_i, phi_i, drag);
}
