// The kernel sums a particle's porosity and water saturation come from, each of one phase's
// neighbours, and the walk that gathers them alone. Reads the including stage's pos, vel, info
// and cell_start. Twin: cpu::coupling::PorositySums, porosity_walk_in.
//#include soil.wgsl

struct PorositySums {
    // Σ_soil (m_j/ρ_g,j) W and Σ_soil V_j W.
    solid: f32,
    soil: f32,
    // Σ V_j W over the fluid, over its water, and i's own term.
    fluid: f32,
    water: f32,
    own: f32,
    // Σ_wall V_j W.
    wall: f32,
}

fn no_porosity_sums() -> PorositySums {
    return PorositySums(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
}

// Neighbour j of i at squared distance r2 (within the support; j == i too).
fn add_porosity_term(sums: ptr<function, PorositySums>, i: u32, j: u32, r2: f32) {
    let phase_j = phase_bits(info[j]);
    if phase_j == PHASE_SOIL {
        let rg = params.soil[info[j].y & MATERIAL_MASK].grain_density;
        if rg > 0.0 {
            let w = kernel_w(sqrt(r2));
            (*sums).solid += pos[j].w / rg * w;
            (*sums).soil += pos[j].w / vel[j].w * w;
        }
    } else if phase_j == PHASE_WALL {
        (*sums).wall += pos[j].w / vel[j].w * kernel_w(sqrt(r2));
    } else if is_fluid(phase_j) {
        let vw = pos[j].w / vel[j].w * kernel_w(sqrt(r2));
        (*sums).fluid += vw;
        if phase_j == PHASE_WATER { (*sums).water += vw; }
        if j == i { (*sums).own = vw; }
    }
}

// (φ, S_w) of active particle i from its sums: a soil particle's porosity from its own density
// and its saturation from the sums where air shares the soil (`keep_sat` otherwise); a fluid
// particle's from the sums, S_w = 1 without air.
fn porosity_and_saturation(sums: PorositySums, i: u32, keep_sat: f32) -> vec2<f32> {
    let inf = info[i];
    let phase = phase_bits(inf);
    if phase == PHASE_WALL { return vec2<f32>(1.0); }
    let is_soil = phase == PHASE_SOIL;
    var sat = 1.0;
    if !UNSATURATED {
        if is_soil { sat = keep_sat; }
    } else if is_soil {
        sat = 0.0;
        if sums.fluid > 0.0 { sat = sums.water / sums.fluid; }
    } else {
        // A fluid particle: the fluid around it, itself left out (twin: cpu::coupling).
        let is_water = phase == PHASE_WATER;
        let f = sums.fluid - sums.own;
        let w = select(sums.water, sums.water - sums.own, is_water);
        sat = 0.0;
        if f > 0.0 { sat = w / f; } else if is_water { sat = 1.0; }
    }
    if is_soil {
        return vec2<f32>(soil_porosity(params.soil[inf.y & MATERIAL_MASK].grain_density, vel[i].w), sat);
    }
    return vec2<f32>(porosity_from_sums(sums.solid, sums.soil, sums.fluid, sums.wall,
        params.summation_density != 0u), sat);
}

// (φ, S_w) of active particle i by a walk of its own, over every phase at once (each sum takes
// its own phase's terms in the walk's order).
fn porosity_walk(i: u32, keep_sat: f32) -> vec2<f32> {
    var sums = no_porosity_sums();
    if phase_bits(info[i]) == PHASE_SOIL && !UNSATURATED {
        return porosity_and_saturation(sums, i, keep_sat);
    }
    let xi = pos[i].xyz;
    let s2 = params.support * params.support;
    let walk = neighbour_walk(xi);
    // Rows of 2·reach + 1 cells, each one slot range (two across a periodic seam).
    for (var row = 0u; row < walk.rows; row++) {
        let range = walk_row_range(walk, row);
        for (var j = range.x; j < range.y; j++) {
            let r = pair_vector(xi, pos[j].xyz);
            let r2 = dot(r, r);
            if r2 < s2 { add_porosity_term(&sums, i, j, r2); }
        }
    }
    return porosity_and_saturation(sums, i, keep_sat);
}
