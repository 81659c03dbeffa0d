// The soil force loop of soil_forces and soil_forces_drag: bindings 1–8 and the entry point.
// The stage that includes it brings the drag's interface (drag_gather.wgsl, or
// drag_gather_none.wgsl: no drag). Twin: cpu::soil::soil_forces_in.

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read> pres: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> stress_a: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> stress_b: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> acc: array<vec4<f32>>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    if phase_bits(inf) != PHASE_SOIL { return; }
    if !is_active(inf) {
        acc[i] = vec4<f32>(0.0);
        drag_leave(i, vec4<f32>(0.0));
        return;
    }
    let mat = inf.y & MATERIAL_MASK;
    let m = params.soil[mat];
    let mi = params.materials[mat];
    let s2 = params.support * params.support;
    let rho_i = stress_b[i].w;
    let sig_i = unpack_stress(stress_a[i], stress_b[i]);
    let ri2 = 1.0 / (rho_i * rho_i);
    let art_i = pres[i].xyz;
    let use_art = m.artificial_stress > 0.0;
    let inv_w_dp = 1.0 / kernel_w(params.spacing);
    let xi = pos[i].xyz;
    let v_i = vel[i].xyz;
    var a = vec3<f32>(0.0);
    // Pore pressure around the particle (see the twin).
    let pore = COUPLED && m.grain_density > 0.0;
    var spw = 0.0;
    var sw = 0.0;
    var spg = vec3<f32>(0.0);
    var sg = vec3<f32>(0.0);
    var drag = drag_gather_begin(i);
    let walk = neighbour_walk(xi);
    // Rows of 2·reach + 1 cells, each one slot range (two across a periodic seam).
    for (var row = 0u; row < walk.rows; row++) {
        let range = walk_row_range(walk, row);
        for (var j = range.x; j < range.y; j++) {
            if j == i { continue; }
            let r = pair_vector(xi, pos[j].xyz);
            let r2 = dot(r, r);
            if r2 >= s2 { continue; }
            let phase_j = phase_bits(info[j]);
            let is_wall = phase_j == PHASE_WALL;
            if is_fluid(phase_j) { drag_gather_pair(&drag, i, j, r, r2); }
            // Walls complete the kernel with the fluid pressure extrapolated into them.
            if pore && (is_fluid(phase_j) || is_wall) {
                let rw = sqrt(r2);
                let vol_j = select(pos[j].w / vel[j].w, params.particle_volume, is_wall);
                let w = kernel_w(rw);
                let fg = kernel_grad_factor(rw);
                let p_j = pres[j].x;
                sw += vol_j * w;
                spw += vol_j * p_j * w;
                sg += vol_j * fg * r;
                spg += vol_j * p_j * fg * r;
                if !is_wall { continue; }
            }
            if !is_wall && phase_j != PHASE_SOIL { continue; }
            let bj = stress_b[j];
            let rho_j = bj.w;
            // A wall at the very edge of the support may see no soil (W rounds to 0).
            if rho_j <= 0.0 { continue; }
            let m_j = select(pos[j].w, rho_j * params.particle_volume, is_wall);
            let sig_j = unpack_stress(stress_a[j], bj);
            let rj2 = 1.0 / (rho_j * rho_j);
            var t: array<f32, 6>;
            for (var k = 0u; k < 6u; k++) { t[k] = sig_i[k] * ri2 + sig_j[k] * rj2; }
            let rr = sqrt(r2);
            if use_art {
                let fw = kernel_w(rr) * inv_w_dp;
                let f4 = (fw * fw) * (fw * fw);
                let art_j = select(pres[j].xyz, vec3<f32>(0.0), is_wall);
                if params.dim == 3u {
                    for (var k = 0u; k < 3u; k++) { t[k] = t[k] + (art_i[k] + art_j[k]) * f4; }
                } else {
                    t[0] = t[0] + (art_i.x + art_j.x) * f4;
                    t[1] = t[1] + (art_i.y + art_j.y) * f4;
                    t[3] = t[3] + (art_i.z + art_j.z) * f4;
                }
            }
            let f = kernel_grad_factor(rr);
            let g = f * r;
            a += m_j * vec3<f32>(t[0] * g.x + t[3] * g.y + t[5] * g.z,
                                 t[3] * g.x + t[1] * g.y + t[4] * g.z,
                                 t[5] * g.x + t[4] * g.y + t[2] * g.z);
            if mi.alpha > 0.0 {
                let v_j = select(vel[j].xyz, acc[j].xyz, is_wall);
                let vr = dot(v_i - v_j, r);
                if vr < 0.0 {
                    // One division, as the fluid's twin.
                    let pi_ij = -mi.alpha * mi.sound_speed * (params.h * vr) / ((r2 + params.eta2) * (0.5 * (rho_i + rho_j)));
                    a -= m_j * pi_ij * g;
                }
            }
        }
    }
    if pore && sw > 0.0 {
        let p_tilde = spw / sw;
        a -= (spg - p_tilde * sg) / m.grain_density;
    }
    let a_i = vec4<f32>(a + params.gravity.xyz - m.damping * v_i, 0.0);
    acc[i] = a_i;
    drag_gather_end(i, a_i, 1.0, drag);
}
