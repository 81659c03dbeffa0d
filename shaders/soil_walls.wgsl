// Wall particles near soil take the soil's stress with the self-weight term (and on a no-slip
// floor under tilted gravity the layer's shear), its Shepard
// density, and a ghost velocity (no-slip: −ṽ; free slip: −ṽ along the wall normal, +ṽ along
// it). A wall writes only its own slots and reads only soil neighbours. Twin:
// cpu::soil::soil_walls.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include wall_neighbours.wgsl
//#include soil.wgsl

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
@group(0) @binding(5) var<storage, read_write> pres: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> stress_a: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> stress_b: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> cell_mobile: array<u32>;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    if !is_active(inf) || phase_bits(inf) != PHASE_WALL { return; }
    let xi = pos[i].xyz;
    let s2 = params.support * params.support;
    var sw = 0.0;
    var srho = 0.0;
    var sgr = 0.0;
    var sgr_solid = 0.0;
    var rho_water = 0.0;    // the water density around a submerged wall (0: dry)
    // Σ ρ_s r_v W and Σ n r_v W along the vertical, for the shear of a tilted layer.
    let v = params.dim - 1u;
    var srv = 0.0;
    var srv_pore = 0.0;
    var sa = vec4<f32>(0.0);
    var sb = vec2<f32>(0.0);
    var sv = vec3<f32>(0.0);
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
                let phase_j = phase_bits(info[j]);
                if COUPLED && phase_j == PHASE_WATER {
                    rho_water = params.materials[info[j].y & MATERIAL_MASK].rho0;
                    continue;
                }
                if phase_j != PHASE_SOIL { continue; }
                let w = kernel_w(sqrt(r2));
                let bj = stress_b[j];
                let rho_j = bj.w;
                sw += w;
                srho += rho_j * w;
                let gr = dot(params.gravity.xyz, r) * w;
                sgr += rho_j * gr;
                srv += rho_j * r[v] * w;
                let rg = params.soil[info[j].y & MATERIAL_MASK].grain_density;
                if rg > 0.0 {
                    sgr_solid += rho_j / rg * gr;
                    srv_pore += (1.0 - rho_j / rg) * r[v] * w;
                }
                sa += stress_a[j] * w;
                sb += bj.xy * w;
                sv += vel[j].xyz * w;
            }
            }
        }
    }
    if sw <= 0.0 {
        stress_a[i] = vec4<f32>(0.0);
        stress_b[i] = vec4<f32>(0.0);
        pres[i] = vec4<f32>(pres[i].x, 0.0, 0.0, 0.0);
        return;
    }
    var st = sa / sw;
    var sh = sb / sw;     // (σ_yz, σ_zx)
    let corr = (sgr - rho_water * sgr_solid) / sw;
    st = vec4<f32>(st.x - corr, st.y - corr, st.z - corr, st.w);
    // A no-slip floor or ceiling under tilted gravity carries the layer's shear of its depth
    // (see the twin).
    if params.wall_slip == 1u && (xi[v] < params.domain_lo[v] || xi[v] > params.domain_hi[v]) {
        let column = (srv + rho_water * srv_pore) / sw;
        if v == 1u {
            st.w -= params.gravity.x * column;
        } else {
            sh.y -= params.gravity.x * column;
            sh.x -= params.gravity.y * column;
        }
    }
    var ghost = vec3<f32>(0.0);
    for (var a = 0u; a < 3u; a++) {
        let normal = xi[a] < params.domain_lo[a] || xi[a] > params.domain_hi[a];
        let vbar = sv[a] / sw;
        ghost[a] = select(vbar, -vbar, params.wall_slip == 1u || normal);
        // Free slip: mirror the stress across this normal (see the twin).
        if normal && params.wall_slip != 1u {
            if a == 0u { st.w = -st.w; sh.y = -sh.y; }
            if a == 1u { st.w = -st.w; sh.x = -sh.x; }
            if a == 2u { sh.x = -sh.x; sh.y = -sh.y; }
        }
    }
    stress_a[i] = st;
    stress_b[i] = vec4<f32>(sh, 0.0, srho / sw);
    pres[i] = vec4<f32>(pres[i].x, ghost);
}
