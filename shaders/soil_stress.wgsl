// Soil strain rate, spin and stress with the half-step velocities at the new positions: the
// velocity gradient L = Σ V_j (v_j − v_i) ⊗ ∇W over soil and wall neighbours (walls: ghost
// velocity, volume dp^dim), the Jaumann update and Drucker–Prager return, continuity density,
// plastic strain and artificial stress. A soil particle writes only its own slots and reads no
// neighbour's stress. Twin: cpu::soil::soil_stress.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include soil.wgsl

@group(0) @binding(1) var<storage, read_write> clock: Clock;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(5) var<storage, read> cell_start: array<u32>;
@group(0) @binding(6) var<storage, read_write> pres: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> stress_a: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> stress_b: array<vec4<f32>>;
// Walls: the soil's ghost velocity in xyz (soil_walls, or fluid_density_soil_walls).
@group(0) @binding(9) var<storage, read> acc: array<vec4<f32>>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    if !is_active(inf) || phase_bits(inf) != PHASE_SOIL { return; }
    let m = params.soil[inf.y & MATERIAL_MASK];
    let dt = clock.dt;
    let s2 = params.support * params.support;
    let xi = pos[i].xyz;
    let v_i = vel[i].xyz;
    var l0 = vec3<f32>(0.0);
    var l1 = vec3<f32>(0.0);
    var l2 = vec3<f32>(0.0);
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
            var v_j: vec3<f32>;
            var vol_j: f32;
            if phase_j == PHASE_SOIL {
                v_j = vel[j].xyz;
                vol_j = pos[j].w / vel[j].w;
            } else if phase_j == PHASE_WALL {
                v_j = acc[j].xyz;
                vol_j = params.particle_volume;
            } else {
                continue;
            }
            let f = kernel_grad_factor(sqrt(r2));
            let dv = vol_j * (v_j - v_i);
            l0 += dv.x * f * r;
            l1 += dv.y * f * r;
            l2 += dv.z * f * r;
        }
    }
    let rate = array<f32, 6>(l0.x, l1.y, l2.z, 0.5 * (l0.y + l1.x), 0.5 * (l1.z + l2.y), 0.5 * (l2.x + l0.z));
    let spin = vec3<f32>(0.5 * (l0.y - l1.x), 0.5 * (l1.z - l2.y), 0.5 * (l2.x - l0.z));
    let sb = stress_b[i];
    let u = soil_stress_update(m, unpack_stress(stress_a[i], sb), rate, spin, dt);
    let rho = vel[i].w;
    var rho_new = rho - dt * rho * (l0.x + l1.y + l2.z);
    // Grains that lost contact open gaps between particles, not inside them (cpu::soil::soil_stress).
    if u.separated != 0u { rho_new = max(rho_new, rho); }
    let st = u.stress;
    stress_a[i] = vec4<f32>(st[0], st[1], st[2], st[3]);
    stress_b[i] = vec4<f32>(st[4], st[5], sb.z + u.plastic_strain, rho_new);
    pres[i] = vec4<f32>(artificial_stress(params.dim, m.artificial_stress, st, rho_new), 0.0);
}
