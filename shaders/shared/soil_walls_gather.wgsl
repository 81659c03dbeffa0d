// A wall particle's sums over the soil around it, gathered pair by pair, and what it takes from
// them: the soil's stress with the self-weight term (and on a no-slip floor or ceiling under
// tilted gravity the layer's shear), its Shepard density, and a ghost velocity (no-slip: −ṽ;
// free slip: −ṽ along the wall normal, +ṽ along it) in the wall's acc.xyz (a wall does not
// move). In soil_walls's own walk and in the walls' threads of a coupled density loop
// (fluid_density_soil_walls). Twin: cpu::soil::SoilWallGather. Needs soil.wgsl and the
// bindings pos, vel, info, stress_a, stress_b and acc of the stage that includes it;
// soil_walls_gather_none.wgsl is the same interface for a density loop without it.

struct SoilWallGather {
    sw: f32,
    srho: f32,
    sgr: f32,
    sgr_solid: f32,
    // Σ ρ_s r_v W and Σ n r_v W along the vertical, for the shear of a tilted layer.
    srv: f32,
    srv_pore: f32,
    // The water density around a submerged wall (0: dry).
    rho_water: f32,
    sa: vec4<f32>,
    sb: vec2<f32>,
    sv: vec3<f32>,
}

fn soil_walls_begin() -> SoilWallGather {
    return SoilWallGather(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, vec4<f32>(0.0), vec2<f32>(0.0), vec3<f32>(0.0));
}

// Neighbour j at pair vector r (|r|² = r2, within the support). Twin: SoilWallGather::add.
fn soil_walls_pair(g: ptr<function, SoilWallGather>, j: u32, r: vec3<f32>, r2: f32) {
    let phase_j = phase_bits(info[j]);
    if COUPLED && phase_j == PHASE_WATER {
        (*g).rho_water = params.materials[info[j].y & MATERIAL_MASK].rho0;
        return;
    }
    if phase_j != PHASE_SOIL { return; }
    let v = params.dim - 1u;
    let w = kernel_w(sqrt(r2));
    let bj = stress_b[j];
    let rho_j = bj.w;
    (*g).sw += w;
    (*g).srho += rho_j * w;
    let gr = dot(params.gravity.xyz, r) * w;
    (*g).sgr += rho_j * gr;
    (*g).srv += rho_j * r[v] * w;
    let rg = params.soil[info[j].y & MATERIAL_MASK].grain_density;
    if rg > 0.0 {
        (*g).sgr_solid += rho_j / rg * gr;
        (*g).srv_pore += (1.0 - rho_j / rg) * r[v] * w;
    }
    (*g).sa += stress_a[j] * w;
    (*g).sb += bj.xy * w;
    (*g).sv += vel[j].xyz * w;
}

// Wall i's stress pair and ghost velocity, written. Twin: SoilWallGather::slots.
fn soil_walls_end(i: u32, g: SoilWallGather) {
    let sw = g.sw;
    if sw <= 0.0 {
        stress_a[i] = vec4<f32>(0.0);
        stress_b[i] = vec4<f32>(0.0);
        acc[i] = vec4<f32>(0.0);
        return;
    }
    let xi = pos[i].xyz;
    let v = params.dim - 1u;
    var st = g.sa / sw;
    var sh = g.sb / sw;     // (σ_yz, σ_zx)
    let corr = (g.sgr - g.rho_water * g.sgr_solid) / sw;
    st = vec4<f32>(st.x - corr, st.y - corr, st.z - corr, st.w);
    // A no-slip floor or ceiling under tilted gravity carries the layer's shear of its depth
    // (see the twin).
    if params.wall_slip == 1u && (xi[v] < params.domain_lo[v] || xi[v] > params.domain_hi[v]) {
        let column = (g.srv + g.rho_water * g.srv_pore) / sw;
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
        let vbar = g.sv[a] / sw;
        ghost[a] = select(vbar, -vbar, params.wall_slip == 1u || normal);
        // Free slip: mirror the stress across this normal (see the twin).
        if normal && params.wall_slip != 1u {
            if a == 0u { st.w = -st.w; sh.y = -sh.y; }
            if a == 1u { st.w = -st.w; sh.x = -sh.x; }
            if a == 2u { sh.x = -sh.x; sh.y = -sh.y; }
        }
    }
    stress_a[i] = st;
    stress_b[i] = vec4<f32>(sh, 0.0, g.srho / sw);
    acc[i] = vec4<f32>(ghost, 0.0);
}
