// The renormalised gradient of the fluid's true density ρ̃ = ρ̄/φ for Antuono et al.'s (2010)
// δ-SPH, over the pairs the density loop diffuses (fluid particles of one material):
// ⟨∇ρ̃⟩_i = B_i⁻¹ Σ_j (ρ̃_j − ρ̃_i) ∇W_ij V_j, B_i = Σ_j V_j ∇W_ij ⊗ r_ji. Written as (∇ρ̃, φ):
// the density loop reads its porosity from here, a binding fewer. Without the Antuono scheme
// (coupled scenes still run this stage) it writes (0, 0, 0, φ). Twin:
// cpu::fluid::fluid_density_gradient.
//#include params.wgsl
//#include kernel.wgsl
//#include grid.wgsl
//#include neighbours.wgsl
//#include moments.wgsl

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> info: array<vec2<u32>>;
@group(0) @binding(4) var<storage, read> cell_start: array<u32>;
// Porosity seen by each particle (coupled scenes; a stub read only when COUPLED).
@group(0) @binding(5) var<storage, read> porosity: array<f32>;
@group(0) @binding(6) var<storage, read_write> density_gradient: array<vec4<f32>>;

fn porosity_of(k: u32) -> f32 {
    if COUPLED { return porosity[k]; }
    return 1.0;
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= params.n_particles { return; }
    let inf = info[i];
    let phi_i = porosity_of(i);
    let mat_i = inf.y & MATERIAL_MASK;
    if !is_active(inf) || !is_fluid(params.materials[mat_i].phase) || !DENSITY_GRADIENT {
        density_gradient[i] = vec4<f32>(0.0, 0.0, 0.0, phi_i);
        return;
    }
    let s2 = params.support * params.support;
    let xi = pos[i].xyz;
    let rho_true_i = vel[i].w / phi_i;
    var sums = gradient_sums();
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
                    if j == i { continue; }
                    let r = pair_vector(xi, pos[j].xyz);
                    let r2 = dot(r, r);
                    if r2 >= s2 || (info[j].y & MATERIAL_MASK) != mat_i { continue; }
                    let f = kernel_grad_factor(sqrt(r2));
                    let vj = vel[j];
                    let vol_j = pos[j].w / vj.w;
                    gradient_sums_add(&sums, f, r, vol_j, vj.w / porosity_of(j) - rho_true_i);
                }
            }
        }
    }
    density_gradient[i] = vec4<f32>(gradient_sums_solve(sums), phi_i);
}
