//! Soil and water together, on both engines, against exact references:
//! - submerged column: pore water hydrostatic and σ'_v = −γ'(H − y), γ' the buoyant unit
//!   weight, within 2 % at the finer of two resolutions, the error falling;
//! - the drag: a uniform soil–water mixture with a relative velocity relaxes as
//!   Δ(t) = Δ0 e^{−t/τ}, 1/τ = K (1/ρ̄_s + 1/ρ̄_w), K = n² ρ_w g/k, with the mixture momentum
//!   conserved — for k = 1e-3 m/s (τ ≈ 4 steps) and, stiff, k = 1e-5 and 1e-7 m/s (τ ≪ dt: the
//!   layers move together at once, with the CFL step alone, no NaN);
//! - the falling-head permeameter: a pond draining through a sand column, in and out across two
//!   soil surfaces, falls at Darcy's rate with equal-mass water;
//! - water driven through a soil/free-water interface both ways carries Darcy's flux with
//!   equal-mass water, and stops on the watchdog without it.

mod common;
use sanso::case::Scene;
use sanso::cpu::CpuEngine;
use sanso::engine::Engine;
use sanso::gpu::GpuEngine;
use sanso::sim::{run, RunSummary};

fn run_scene(scene: &Scene, engine: &mut dyn Engine, tag: &str) -> RunSummary {
    run(scene, engine, &common::quiet(&common::tmp_dir(tag)))
        .unwrap_or_else(|e| panic!("{tag}: {e:#}"))
}

const WATER: u8 = 1;
const SOIL: u8 = 3;

/// (largest |σ̂'_v − exact|/(γ'H) on the column's axis at every spacing from 10 % to 90 % of H,
/// largest |p − ρ_w g (H_w − y)|/(ρ_w g H_w) over water). σ̂'_v is the SPH interpolant
/// Σ V σ W/Σ V W of the soil's stress: the symmetric momentum operator cannot see an even–odd
/// alternation of the stress between rows (±0.75 % of γ'H here), which the interpolant filters
/// as any SPH field read at a point.
fn submerged_errors(scene: &Scene, s: &RunSummary) -> (f64, f64) {
    let (h, h_w, g) = (1.0, 1.1, 9.81);
    let gamma_b = (1600.0 - 0.6 * 1000.0) * g;
    let f = &s.last;
    let kernel = sanso::kernel::Kernel::<f64>::new(scene.kernel, 2, scene.h);
    let mut sv: f64 = 0.0;
    let mut y = 0.1 * h + 0.5 * scene.spacing;
    while y < 0.9 * h {
        let (mut sw, mut ss) = (0.0, 0.0);
        for i in 0..scene.n() {
            if f.phase[i] == SOIL {
                let r = ((f.x[i][0] - 0.1).powi(2) + (f.x[i][1] - y).powi(2)).sqrt();
                let w = kernel.w(r);
                sw += w;
                ss += w * f.stress[i][1] as f64;
            }
        }
        sv = sv.max((ss / sw + gamma_b * (h - y)).abs() / (gamma_b * h));
        y += scene.spacing;
    }
    let mut p_err: f64 = 0.0;
    for i in 0..scene.n() {
        if f.phase[i] == WATER {
            let exact = 1000.0 * g * (h_w - f.x[i][1]);
            p_err = p_err.max((f.p[i] as f64 - exact).abs() / (1000.0 * g * h_w));
        }
    }
    (sv, p_err)
}

fn submerged(spacing: &str) -> Scene {
    common::case_with(
        "submerged_column_2d.toml",
        &[("spacing = 0.05 ", &format!("spacing = {spacing} "))],
    )
}

#[test]
fn submerged_column_carries_its_buoyant_weight_cpu() {
    // σ'_v sits at ~0.5 % of γ'H at both spacings (the lattice's kernel-gradient error at
    // h/dp = 1.5 is 0.7 %, independent of dp); the pore pressure's error falls with dp.
    let mut p_errs = vec![];
    for dp in ["0.05", "0.025"] {
        let scene = submerged(dp);
        let s = run_scene(
            &scene,
            &mut CpuEngine::<f64>::new(&scene),
            &format!("sub-cpu-{dp}"),
        );
        let (sv, p) = submerged_errors(&scene, &s);
        eprintln!(
            "cpu-f64 dp={dp}: σ'_v row error {:.2} % of γ'H, pore pressure {:.2} % of ρgH_w",
            100.0 * sv,
            100.0 * p
        );
        assert!(p < 0.02, "dp={dp}: pore pressure off by {:.2} %", 100.0 * p);
        assert!(sv < 0.02, "dp={dp}: σ'_v off by {:.2} % of γ'H", 100.0 * sv);
        p_errs.push(p);
    }
    assert!(
        p_errs[1] < p_errs[0],
        "the pore pressure's error does not fall: {p_errs:?}"
    );
}

/// A uniform mixture block (no gravity, no walls): soil at rest, water moving at v0 along x.
fn mixture(k: f64, end: f64) -> Scene {
    let text = format!(
        r#"
[simulation]
dim = 2
spacing = 0.005
h_over_spacing = 1.5
end_time = {end}
frame_interval = {end}
gravity = [0.0, 0.0]
density_diffusion = 0.0
[domain]
min = [0.0, 0.0]
max = [0.3, 0.3]
[materials.sand]
phase = "soil"
density = 1600.0
young_modulus = 1e6
poisson_ratio = 0.3
elastic = true
porosity = 0.4
hydraulic_conductivity = {k:e}
artificial_viscosity = 0.0
[materials.water]
phase = "water"
density = 1000.0
sound_speed = 30.0
artificial_viscosity = 0.0
[[bodies]]
material = "sand"
box = {{ min = [0.1, 0.1], max = [0.2, 0.2] }}
geostatic = false
[[bodies]]
material = "water"
box = {{ min = [0.1, 0.1], max = [0.2, 0.2] }}
hydrostatic = false
velocity = [0.01, 0.0]
"#
    );
    common::scene_from_text(&text, "mixture.toml")
}

/// Relaxation time τ [s] of the mixture block.
fn tau(k: f64) -> f64 {
    let (n, rho_s, rho_w) = (0.4, 1600.0, 400.0);
    let kd = n * n * 1000.0 * 9.81 / k;
    1.0 / (kd * (1.0 / rho_s + 1.0 / rho_w))
}

/// (mean water vx, mean soil vx) of the particles within 2 cm of the block's centre.
fn interior_velocities(s: &RunSummary) -> (f64, f64) {
    let f = &s.last;
    let (mut w, mut nw, mut so, mut ns) = (0.0, 0, 0.0, 0);
    for i in 0..f.x.len() {
        let (dx, dy) = (f.x[i][0] - 0.15, f.x[i][1] - 0.15);
        if dx.abs() > 0.02 || dy.abs() > 0.02 {
            continue;
        }
        match f.phase[i] {
            WATER => {
                w += f.v[i][0] as f64;
                nw += 1;
            }
            SOIL => {
                so += f.v[i][0] as f64;
                ns += 1;
            }
            _ => {}
        }
    }
    (w / nw as f64, so / ns as f64)
}

fn check_relaxation(engine: &str, k: f64) {
    let t = if k >= 1e-3 { tau(k) } else { 2e-4 };
    let scene = mixture(k, t);
    let tag = format!("drag-{engine}-{k:e}");
    let s = match engine {
        "cpu" => run_scene(&scene, &mut CpuEngine::<f64>::new(&scene), &tag),
        _ => {
            let Some(ctx) = common::gpu() else { return };
            run_scene(&scene, &mut GpuEngine::new(ctx, &scene).unwrap(), &tag)
        }
    };
    assert!(
        s.last.first_non_finite().is_none(),
        "{tag}: non-finite state"
    );
    let v0 = 0.01;
    let (vw, vs) = interior_velocities(&s);
    let (rs, rw) = (1600.0, 400.0);
    let vm = (rs * vs + rw * vw) / (rs + rw);
    let vm_exact = rw * v0 / (rs + rw);
    let rel = (vw - vs) / v0;
    let rel_exact = (-t / tau(k)).exp();
    // Steps: the CFL step alone, h/c, never the drag's τ.
    let dt_cfl = 0.2 * 0.0075 / 30.0;
    eprintln!(
        "{tag}: τ = {:.3e} s, t = {t:.3e} s, {} steps; Δ/Δ0 = {rel:.5} (exact {rel_exact:.5}), v_m/v_m,exact = {:.5}",
        tau(k),
        s.steps,
        vm / vm_exact
    );
    assert!(
        (vm / vm_exact - 1.0).abs() < 0.01,
        "{tag}: mixture momentum not conserved"
    );
    assert!(
        (rel - rel_exact).abs() < 0.01,
        "{tag}: Δ/Δ0 = {rel:.5}, exact {rel_exact:.5}"
    );
    assert!(
        (s.steps as f64) <= (t / dt_cfl).ceil() + 2.0,
        "{tag}: {} steps for {t:.2e} s: the drag shrank the step",
        s.steps
    );
}

#[test]
fn drag_relaxes_the_relative_velocity_exactly_cpu() {
    for k in [1e-3, 1e-5, 1e-7] {
        check_relaxation("cpu", k);
    }
}

#[test]
fn drag_relaxes_the_relative_velocity_exactly_gpu() {
    for k in [1e-3, 1e-5, 1e-7] {
        check_relaxation("gpu", k);
    }
}

/// Permeameter: q = n (v_w − v_s) over the water in a fixed, periodic soil column, against k i.
fn permeameter(engine: &str, k: &str) -> f64 {
    let scene = common::case_with(
        "permeameter_2d.toml",
        &[(
            "hydraulic_conductivity = 1e-3 ",
            &format!("hydraulic_conductivity = {k} "),
        )],
    );
    let tag = format!("perm-{engine}-{k}");
    let s = match engine {
        "cpu" => run_scene(&scene, &mut CpuEngine::<f64>::new(&scene), &tag),
        _ => {
            let ctx = common::gpu().expect("checked by the caller");
            run_scene(&scene, &mut GpuEngine::new(ctx, &scene).unwrap(), &tag)
        }
    };
    let water: Vec<usize> = (0..scene.n())
        .filter(|&i| s.last.phase[i] == WATER)
        .collect();
    let vx = water.iter().map(|&i| s.last.v[i][0] as f64).sum::<f64>() / water.len() as f64;
    let q = 0.4 * vx;
    let exact = k.parse::<f64>().unwrap() * 0.1;
    eprintln!(
        "{tag}: q = {q:.5e} m/s, k i = {exact:.5e} m/s, ratio {:.5}",
        q / exact
    );
    assert!(s.last.deactivated() == 0, "{tag}: particles lost");
    q / exact
}

#[test]
fn permeameter_gives_darcys_flux_cpu() {
    for k in ["1e-3", "1e-5"] {
        let r = permeameter("cpu", k);
        assert!((r - 1.0).abs() < 0.03, "cpu k = {k}: q/(k i) = {r:.4}");
    }
}

/// What [`falling_head`] measures over 0.2–0.6 s (frames 10–30, every 0.02 s).
struct FallingHead {
    /// The discharge through the column's middle (z = 0.15 m) over Darcy's k (H̄ + L)/L for
    /// the pond's mean depth H̄ over the window.
    discharge: f64,
    /// The discharge itself [m/s].
    discharge_m_s: f64,
    /// The column's water over its saturated content n ρ0 L (the mean over the window's frames).
    column_fill: f64,
    /// The pond's top (the mean over the lattice columns of the highest water particle): its fall
    /// over Darcy's fall k (H + L)/L integrated from its level at 0.2 s.
    surface: f64,
}

/// The falling-head permeameter (cases/falling_head_2d.toml) at spacing `dp` on cpu-f32 (finer
/// than 0.01 m, in a column 0.05 m wide), to 0.6 s, measured by [`FallingHead`] over 0.2–0.6 s,
/// after the start:
/// - the discharge is the fall of the water above the column's middle, a least-squares slope
///   over the window's frames (every particle's mass over ρ0: its volume of water), and the
///   pond's depth H the water above the column's top over the width, averaged over the frames;
/// - the column's fill is the water between its bottom and top over n L times the width.
///
/// `lattice_masses`: the case without equal-mass water (n = 0.4, the lattice's masses, the
/// continuity); `conductivity`: k in place of the case's 0.02 m/s. None where the run stops
/// before 0.6 s.
fn falling_head(dp: f64, lattice_masses: bool, conductivity: Option<&str>) -> Option<FallingHead> {
    let (l, bottom, k) = (
        0.1f64,
        0.1f64,
        conductivity.map_or(0.02, |c| c.parse().unwrap()),
    );
    let spacing = format!("spacing = {dp} ");
    let mut edits = vec![
        ("spacing = 0.01 ", spacing.as_str()),
        ("end_time = 1.0 ", "end_time = 0.6 "),
    ];
    let width = if dp < 0.01 {
        // Finer, a column half as wide: the flow is 1-D (periodic x), and 0.05 m still spans
        // 3.3 supports at dp = 0.005 (16 columns of the free water's lattice).
        edits.extend([
            ("max = [0.1, 0.35] ", "max = [0.05, 0.35] "),
            ("max = [0.1, 0.2] }", "max = [0.05, 0.2] }"),
            ("max = [0.1, 0.3] }", "max = [0.05, 0.3] }"),
        ]);
        0.05
    } else {
        0.1
    };
    if lattice_masses {
        edits.push(("equal_mass_water = true ", "equal_mass_water = false "));
        edits.push(("porosity = 0.390625 ", "porosity = 0.4 "));
    }
    let k_edit = conductivity.map(|c| format!("hydraulic_conductivity = {c} "));
    if let Some(e) = &k_edit {
        edits.push(("hydraulic_conductivity = 0.02 ", e.as_str()));
    }
    let scene = common::case_with("falling_head_2d.toml", &edits);
    let n = scene.case.materials["sand"].porosity.unwrap();
    let tag = format!(
        "{}{}",
        if lattice_masses { "-lattice" } else { "" },
        conductivity.map_or(String::new(), |c| format!("-k{c}"))
    );
    let out = common::tmp_dir(&format!("falling-head-{dp}{tag}"));
    let r = run(
        &scene,
        &mut CpuEngine::<f32>::new(&scene),
        &common::quiet(&out),
    );
    match &r {
        Ok(s) if s.time >= 0.6 - 1e-9 => {}
        other => {
            eprintln!(
                "falling head{tag}, dp = {dp}: stopped ({:?})",
                other.as_ref().err()
            );
            return None;
        }
    }
    let rho0 = 1000.0;
    // Per frame: the water above the column's middle, in the pond and in the column [m].
    let water = |frame: usize| {
        let dir = out.join("frames").join(format!("{frame:06}"));
        let x: Vec<f32> = common::npy(&dir, "x.npy");
        let phase: Vec<u8> = common::npy(&dir, "phase.npy");
        let active: Vec<u8> = common::npy(&dir, "active.npy");
        let (mut above_middle, mut pond, mut column) = (0.0, 0.0, 0.0);
        let mut top = std::collections::BTreeMap::<i64, f64>::new();
        for i in 0..phase.len() {
            if phase[i] != WATER || active[i] != 1 {
                continue;
            }
            let (xi, z) = (x[2 * i] as f64, x[2 * i + 1] as f64);
            let v = scene.mass[i] / rho0 / width;
            if z > bottom + 0.5 * l {
                above_middle += v;
            }
            if z > bottom + l {
                pond += v;
            } else if z > bottom {
                column += v;
            }
            let e = top
                .entry((xi / dp + 1e-6).floor() as i64)
                .or_insert(f64::NEG_INFINITY);
            *e = e.max(z);
        }
        let surface = top.values().sum::<f64>() / top.len() as f64;
        (above_middle, pond, column, surface)
    };
    let frames: Vec<(f64, (f64, f64, f64, f64))> =
        (10..=30).map(|f| (f as f64 * 0.02, water(f))).collect();
    let m = frames.len() as f64;
    let t_mean = frames.iter().map(|(t, _)| t).sum::<f64>() / m;
    let v_mean = frames.iter().map(|(_, w)| w.0).sum::<f64>() / m;
    let (mut stt, mut stv) = (0.0, 0.0);
    for (t, w) in &frames {
        stt += (t - t_mean) * (t - t_mean);
        stv += (t - t_mean) * (w.0 - v_mean);
    }
    let discharge = -stv / stt;
    let pond = frames.iter().map(|(_, w)| w.1).sum::<f64>() / m;
    let darcy = k * (pond + l) / l;
    let column_fill = frames.iter().map(|(_, w)| w.2 / (n * l)).sum::<f64>() / m;
    let least_fill = frames
        .iter()
        .map(|(_, w)| w.2 / (n * l))
        .fold(f64::INFINITY, f64::min);
    // Darcy's fall of the pond from its level at 0.2 s: H + L = (H_0.2 + L) e^{−k (t − 0.2)/L}.
    let (h_start, s_start) = (frames[0].1 .1, frames[0].1 .3);
    let s_end = frames[frames.len() - 1].1 .3;
    let darcy_fall = (h_start + l) * (1.0 - (-k * 0.4 / l).exp());
    let r = FallingHead {
        discharge: discharge / darcy,
        discharge_m_s: discharge,
        column_fill,
        surface: (s_start - s_end) / darcy_fall,
    };
    eprintln!(
        "falling head{tag}, dp = {dp}: over 0.2–0.6 s the discharge {discharge:.5} m/s against \
         Darcy's {darcy:.5} (ratio {:.3}, pond {pond:.4} m), the column's fill {:.3} (least \
         {least_fill:.3}), the pond's top falls at {:.3} of Darcy's rate",
        r.discharge, r.column_fill, r.surface
    );
    Some(r)
}

/// Water crosses a soil's surface both ways at Darcy's rate: in the falling-head permeameter
/// (`cases/falling_head_2d.toml`, equal-mass water) the discharge through the column, measured
/// against Darcy's k (H + L)/L for the pond's depth H over 0.2–0.6 s, lies within 10 % at
/// dp = 0.01 and within 5 % at dp = 0.005, the error falling, and the column stays saturated
/// (its water, averaged over the window, within 5 % of n L): the pond's water enters the pores
/// as fast as they drain, and leaves at the bottom into free fall. Measured (cpu-f32, the
/// case's Wendland C2): discharge 1.021 and 1.016 of Darcy's, fill 1.017 and 0.997 (the least
/// frame 0.959 and 0.960: rows of the pore lattice cross the column's faces together); on the
/// cubic spline 1.027 and 1.010.
///
/// Controls: the same column with k = 2e-5 m/s passes nothing measurable (the flow is the
/// soil's conductivity, not a leak along the lattice); and with the lattice's masses and the
/// continuity the finer column misses the bound (or stops): its discharge 1.147 of Darcy's, its
/// column 0.767 full (on the cubic spline 1.198 and 0.857; at dp = 0.01 it passed there: 0.941,
/// fill 0.945).
///
/// The pond's top falls faster than the water leaves, 1.105 and 1.068 of Darcy's rate over the
/// window (printed, not asserted): the band within a support of a summed free surface reads
/// p = 0 and settles into the water beneath, 1.3 mm in 0.4 s in the column at k = 2e-5 m/s,
/// where no water leaves (on the cubic spline 1.30 and 1.17, 3.8 mm; docs/VERIFICATION.md).
#[test]
fn falling_head_permeameter_drains_at_darcys_rate_cpu() {
    // The runs side by side (a scene this small keeps one core busy).
    let (coarse, fine, tight, lattice) = std::thread::scope(|s| {
        let fine = s.spawn(|| falling_head(0.005, false, None));
        let lattice = s.spawn(|| falling_head(0.005, true, None));
        let coarse = falling_head(0.01, false, None);
        let tight = falling_head(0.01, false, Some("2e-5"));
        (
            coarse.unwrap(),
            fine.join().unwrap().unwrap(),
            tight.unwrap(),
            lattice.join().unwrap(),
        )
    });
    assert!(
        tight.discharge_m_s.abs() < 0.01 * coarse.discharge_m_s,
        "k = 2e-5 m/s: {:.2e} m/s against {:.2e} at k = 0.02: the water leaks",
        tight.discharge_m_s,
        coarse.discharge_m_s
    );
    assert!(
        lattice
            .as_ref()
            .is_none_or(|c| (c.discharge - 1.0).abs() >= 0.05),
        "the lattice's masses pass Darcy's discharge at dp = 0.005 too ({:.3}): the key does \
         nothing",
        lattice.as_ref().map_or(0.0, |c| c.discharge)
    );
    assert!(
        (coarse.discharge - 1.0).abs() < 0.10,
        "dp = 0.01: {:.3} of Darcy's discharge",
        coarse.discharge
    );
    assert!(
        (fine.discharge - 1.0).abs() < 0.05,
        "dp = 0.005: {:.3} of Darcy's discharge",
        fine.discharge
    );
    assert!(
        (fine.discharge - 1.0).abs() < (coarse.discharge - 1.0).abs(),
        "the error does not fall with dp: {:.3} → {:.3}",
        coarse.discharge,
        fine.discharge
    );
    for (label, r) in [("dp = 0.01", &coarse), ("dp = 0.005", &fine)] {
        assert!(
            (r.column_fill - 1.0).abs() < 0.05,
            "{label}: the column holds {:.3} of its pores' water",
            r.column_fill
        );
    }
}

/// A periodic axis, positions: a free slab of water (no gravity, no walls) streaming at 0.5 m/s
/// along a periodic x crosses the seam one and a half times and stays a uniform stream — no
/// particle lost, all inside [0, L) (a missing wrap would deactivate them).
fn periodic_stream(engine: &mut dyn Engine, scene: &Scene, tag: &str) {
    let s = run_scene(scene, engine, tag);
    let f = &s.last;
    let water: Vec<usize> = (0..scene.n()).filter(|&i| f.phase[i] == WATER).collect();
    let (mut dv, mut dp): (f64, f64) = (0.0, 0.0);
    for &i in &water {
        dv = dv.max((f.v[i][0] as f64 - 0.5).abs().max((f.v[i][1] as f64).abs()));
        dp = dp.max((f.p[i] as f64).abs());
        assert!(
            (0.0..0.2).contains(&f.x[i][0]),
            "{tag}: particle {i} outside the period"
        );
    }
    eprintln!(
        "{tag}: {} particles, |v − v0| ≤ {dv:.2e} m/s, |p| ≤ {dp:.2e} Pa after {:.2} periods",
        water.len(),
        0.5 * s.time / 0.2
    );
    assert_eq!(s.last.deactivated(), 0, "{tag}: particles lost at the seam");
    assert!(
        0.5 * s.time > 1.5 * 0.2 - 1e-9,
        "{tag}: the stream did not cross the seam"
    );
    // Half a dynamic pressure ρv²/2 = 125 Pa would be a seam error; lattice noise is ~0.
    assert!(
        dv < 1e-4,
        "{tag}: the stream's velocity changed by {dv:.3e} m/s"
    );
    assert!(dp < 1.0, "{tag}: pressure {dp:.3e} Pa appeared");
}

fn stream_scene() -> Scene {
    let text = r#"
[simulation]
dim = 2
spacing = 0.01
h_over_spacing = 1.5
end_time = 0.6
frame_interval = 0.2
gravity = [0.0, 0.0]
[domain]
min = [0.0, 0.0]
max = [0.2, 0.15]
periodic = ["x"]
[materials.water]
phase = "water"
density = 1000.0
sound_speed = 20.0
[[bodies]]
material = "water"
box = { min = [0.0, 0.03], max = [0.2, 0.1] }
velocity = [0.5, 0.0]
"#;
    common::scene_from_text(text, "stream.toml")
}

/// A periodic axis, neighbours: a layer of water at rest on a floor, periodic in x, stays
/// hydrostatic. A seam the neighbour loops could not see across would be two free vertical
/// faces, and the layer would slump from both (a dam break); one seen twice would double the
/// pressure there.
#[test]
fn a_periodic_layer_at_rest_stays_hydrostatic_across_the_seam() {
    let text = r#"
[simulation]
dim = 2
spacing = 0.01
h_over_spacing = 1.5
end_time = 0.3
frame_interval = 0.1
[domain]
min = [0.0, 0.0]
max = [0.2, 0.15]
walls = ["y-"]
periodic = ["x"]
[materials.water]
phase = "water"
density = 1000.0
sound_speed = 20.0
[[bodies]]
material = "water"
box = { min = [0.0, 0.0], max = [0.2, 0.1] }
"#;
    let scene = common::scene_from_text(text, "layer.toml");
    let check = |s: &RunSummary, tag: &str| {
        let f = &s.last;
        let (mut dp, mut dx): (f64, f64) = (0.0, 0.0);
        for i in 0..scene.n() {
            if f.phase[i] != WATER {
                continue;
            }
            let y = f.x[i][1];
            if y < 0.08 {
                dp = dp.max((f.p[i] as f64 - 9810.0 * (0.1 - y)).abs() / 981.0);
            }
            dx = dx.max(
                (f.x[i][0] - scene.pos[i][0])
                    .abs()
                    .min(0.2 - (f.x[i][0] - scene.pos[i][0]).abs()),
            );
        }
        eprintln!(
            "{tag}: p within {:.2} % of ρgH below 0.08 m, largest x displacement {:.2e} m",
            100.0 * dp,
            dx
        );
        assert!(dp < 0.02, "{tag}: pressure off by {:.2} %", 100.0 * dp);
        assert!(dx < 0.1 * 0.01, "{tag}: the layer moved {dx:.3e} m along x");
    };
    let s = run_scene(&scene, &mut CpuEngine::<f64>::new(&scene), "layer-cpu");
    check(&s, "layer-cpu");
    let Some(ctx) = common::gpu() else { return };
    let s = run_scene(
        &scene,
        &mut GpuEngine::new(ctx, &scene).unwrap(),
        "layer-gpu",
    );
    check(&s, "layer-gpu");
}

#[test]
fn a_periodic_stream_crosses_the_seam_unchanged() {
    let scene = stream_scene();
    periodic_stream(&mut CpuEngine::<f64>::new(&scene), &scene, "stream-cpu");
    let Some(ctx) = common::gpu() else { return };
    periodic_stream(
        &mut GpuEngine::new(ctx, &scene).unwrap(),
        &scene,
        "stream-gpu",
    );
}

/// Periodic input errors name their key.
#[test]
fn bad_periodic_axes_name_their_key() {
    let base = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/permeameter_2d.toml"),
    )
    .unwrap();
    for (a, b) in [
        ("periodic = [\"x\"]", "periodic = [\"q\"]"),
        (
            "walls = [\"y-\", \"y+\"]",
            "walls = [\"x-\", \"y-\", \"y+\"]",
        ),
        ("max = [0.2, 0.1] ", "max = [0.05, 0.1] "),
    ] {
        assert!(base.contains(a), "{a}");
        let text = base.replacen(a, b, 1).replacen(
            "max = [0.2, 0.1] }",
            "max = [0.05, 0.1] }",
            if b.contains("0.05") { 2 } else { 0 },
        );
        let err = sanso::case::parse_case(&text, std::path::Path::new("bad.toml"))
            .expect_err(&format!("{b} must be refused"));
        assert!(err.to_string().contains("domain.periodic[0]"), "{b}: {err}");
    }
    // The lattice must close across the seam: 20.49 spacings is refused.
    let frac = base.replacen("max = [0.2, 0.1] ", "max = [0.2049, 0.1] ", 1);
    let err = sanso::case::parse_case(&frac, std::path::Path::new("bad.toml")).unwrap_err();
    assert!(
        err.to_string().contains("whole number of spacings"),
        "{err}"
    );
    // A slope in a case whose dimension is invalid: an error, not a panic.
    let dim0 = "[simulation]\ndim = 0\nspacing = 0.01\nend_time = 1.0\nframe_interval = 0.1\n[domain]\nmin = []\nmax = []\n[materials.s]\nphase = \"soil\"\ndensity = 1.0\nyoung_modulus = 1.0\npoisson_ratio = 0.3\nelastic = true\n[[bodies]]\nmaterial = \"s\"\nslope = { angle = 30.0, height = 0.1, toe = 0.2 }\n";
    assert!(sanso::case::parse_case(dim0, std::path::Path::new("bad.toml")).is_err());
    let no_k = base.replacen("hydraulic_conductivity = 1e-3 ", "", 1);
    let err = sanso::case::parse_case(&no_k, std::path::Path::new("bad.toml")).unwrap_err();
    assert!(err.to_string().contains("hydraulic_conductivity"), "{err}");
    for (a, b, key) in [
        ("porosity = 0.4 ", "porosity = 1.2 ", "porosity"),
        ("porosity = 0.4 ", "porosity = 0.0 ", "porosity"),
        (
            "hydraulic_conductivity = 1e-3 ",
            "hydraulic_conductivity = -1.0 ",
            "hydraulic_conductivity",
        ),
        (
            "hydraulic_conductivity = 1e-3 ",
            "hydraulic_conductivity = 0.0 ",
            "hydraulic_conductivity",
        ),
    ] {
        let err =
            sanso::case::parse_case(&base.replacen(a, b, 1), std::path::Path::new("bad.toml"))
                .expect_err(&format!("{b} must be refused"));
        assert!(
            err.to_string().contains(&format!("materials.sand.{key}")),
            "{b}: {err}"
        );
    }
}

/// Terzaghi (seed fig. 6), double drainage: the largest |u − u_exact|/u0 over the pore water
/// inside the layer but for its two face rows (the interface rows, where the porosity the water
/// sees passes from n to 1) at T_v = 0.05, 0.2 and 0.5, each within 2 % of u0 (the issue's
/// bound), with u_exact = u0 sin(πζ/D) exp(−π² T_v), ζ = z − z_0 above the lower face,
/// T_v = c_v t/D², c_v = k/(γ_w (1/M + n/K_w)) (see the case file). Returns the errors.
///
/// The δ-SPH term is Antuono's, which leaves linear density fields alone. Fourtakas's (the
/// hydrostatic part only) diffused the smooth pore pressure with a diffusivity of order δ h c_s
/// (0.045 m²/s at dp = 0.01, beside c_v = 0.39 m²/s): 4.3 % of u0 at D/20, 2.7 % at D/40.
/// See docs/VERIFICATION.md.
const TERZAGHI_TOLERANCE: f64 = 0.02;

fn terzaghi(engine: &str, spacing: &str) -> Vec<sanso::study::TerzaghiError> {
    let wide = spacing != "0.01";
    let mut edits: Vec<(&str, String)> = vec![("spacing = 0.01 ", format!("spacing = {spacing} "))];
    if wide {
        // A periodic axis spans ≥ 3 supports.
        edits.push(("max = [0.1, 0.55]", "max = [0.2, 0.55]".into()));
        edits.push((
            "max = [0.1, 0.45] }   # m: D",
            "max = [0.2, 0.45] }   # m: D".into(),
        ));
        edits.push((
            "max = [0.1, 0.45] }\nhydrostatic",
            "max = [0.2, 0.45] }\nhydrostatic".into(),
        ));
        edits.push(("max = [0.1, 0.05] }", "max = [0.2, 0.05] }".into()));
        edits.push(("max = [0.1, 0.5] }", "max = [0.2, 0.5] }".into()));
    }
    let e: Vec<(&str, &str)> = edits.iter().map(|(a, b)| (*a, b.as_str())).collect();
    let scene = common::case_with("consolidation_1d.toml", &e);
    let tag = format!("terzaghi-{engine}-{spacing}");
    let out = common::tmp_dir(&tag);
    let s = match engine {
        "cpu" => run(
            &scene,
            &mut CpuEngine::<f64>::new(&scene),
            &common::quiet(&out),
        ),
        _ => {
            let ctx = common::gpu().expect("checked by the caller");
            run(
                &scene,
                &mut GpuEngine::new(ctx, &scene).unwrap(),
                &common::quiet(&out),
            )
        }
    }
    .unwrap_or_else(|e| panic!("{tag}: {e:#}"));
    assert_eq!(s.frames, 11, "{tag}: frames");
    // The metric of `sanso study accuracy` (sanso::study::terzaghi_errors), c = 30 m/s.
    let errors = sanso::study::terzaghi_errors(&out, &scene, 30.0).unwrap();
    for (e, tv_want) in errors.iter().zip([0.05, 0.2, 0.5]) {
        let tv = e.tv;
        assert!((tv - tv_want).abs() < 1e-3, "T_v {tv}");
        eprintln!(
            "{tag}: T_v = {tv:.3}: max |u − u_exact| = {:.2} % of u0, rms {:.3} %",
            100.0 * e.max,
            100.0 * e.rms
        );
        assert!(
            e.max < TERZAGHI_TOLERANCE,
            "{tag}: T_v = {tv:.2}: u off by {:.2} % of u0 (tolerance {:.1} %)",
            100.0 * e.max,
            100.0 * TERZAGHI_TOLERANCE
        );
    }
    errors
}

/// Both resolutions within 2 %, and the profile's RMS error falls from D/20 to D/40 at every
/// T_v (the largest error sits on the rows next to the faces and falls little: 1.78 → 1.43 %
/// at T_v = 0.05).
#[test]
fn terzaghi_consolidation_cpu_two_resolutions() {
    let coarse = terzaghi("cpu", "0.02");
    let fine = terzaghi("cpu", "0.01");
    for (c, f) in coarse.iter().zip(&fine) {
        assert!(
            f.rms < c.rms,
            "T_v = {:.2}: the RMS error does not fall: {:.4} → {:.4}",
            c.tv,
            c.rms,
            f.rms
        );
    }
}

/// Critical gradient (`cases/critical_gradient_2d.toml`, at dp = 0.02 m: 10 rows over L): a
/// reservoir rising behind an impermeable partition drives water up through a sand column; the
/// column lifts when the gradient across it reaches i_c = (G_s − 1)/(1 + e) (0.99 here). Per
/// frame, i is the least-squares slope −dH/dz of the head H = p/γ_w + z of the pore water in the
/// column's middle (x ∈ [0.18, 0.27] m, one spacing inside its current base and top); the lift
/// is the first frame with the sand's mean upward speed above 2 mm/s (0.2 % of its settling
/// noise is 0.5 mm/s), after the first 0.1 s (the start-up, when the geostatic stress settles
/// against the fixed gravel and partition at up to 2 mm/s). Checked: the column is at rest
/// while i < 0.8 i_c, and i at the lift is within 10 % of i_c.
fn critical_gradient(engine: &str) {
    let scene = common::case_with(
        "critical_gradient_2d.toml",
        &[("spacing = 0.01 ", "spacing = 0.02 ")],
    );
    let tag = format!("critical-{engine}");
    let out = common::tmp_dir(&tag);
    let frame_dir = |frame: usize| out.join("frames").join(format!("{frame:06}"));
    // The column's sand (above the gravel, right of the partition), from frame 0.
    let sand = || -> Vec<usize> {
        let x0: Vec<f32> = common::npy(&frame_dir(0), "x.npy");
        let phase0: Vec<u8> = common::npy(&frame_dir(0), "phase.npy");
        (0..scene.n())
            .filter(|&k| phase0[k] == SOIL && x0[2 * k] > 0.14 && x0[2 * k + 1] > 0.08)
            .collect()
    };
    let sand_speed = |frame: usize, sand: &[usize]| -> f64 {
        let v: Vec<f32> = common::npy(&frame_dir(frame), "v.npy");
        sand.iter().map(|&k| v[2 * k + 1] as f64).sum::<f64>() / sand.len() as f64
    };
    // The sand's mean upward speed that marks the lift [m/s].
    const LIFT_SPEED: f64 = 2e-3;
    // The run stops at the first 0.1 s span whose last frame is past the start-up and lifted.
    let lifted = |_: &std::path::Path, s: &sanso::sim::RunSummary| {
        let last = s.frames - 1;
        last >= 10 && sand_speed(last, &sand()) > LIFT_SPEED
    };
    let Some(s) = common::run_until(engine, &scene, &out, 0.1, lifted) else {
        return;
    };
    let (rho_w, g, dp) = (1000.0, 9.81, 0.02);
    let (g_s, e) = (2650.0 / 1000.0, 0.4 / 0.6);
    let i_c = (g_s - 1.0) / (1.0 + e);
    let sand = sand();
    let mut lift = None;
    let mut i_rest_max: f64 = 0.0;
    let mut history = vec![];
    for frame in 0..s.frames {
        let dir = frame_dir(frame);
        let x: Vec<f32> = common::npy(&dir, "x.npy");
        let p: Vec<f32> = common::npy(&dir, "p.npy");
        let phase: Vec<u8> = common::npy(&dir, "phase.npy");
        let active: Vec<u8> = common::npy(&dir, "active.npy");
        let mid = |k: usize| x[2 * k] > 0.18 && x[2 * k] < 0.27;
        let ys = sand
            .iter()
            .filter(|&&k| mid(k))
            .map(|&k| x[2 * k + 1] as f64);
        let (base, top) = ys.fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
        // Least squares of H against z over the pore water inside the column.
        let (mut n, mut sz, mut sh, mut szz, mut szh) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for k in 0..scene.n() {
            let z = x[2 * k + 1] as f64;
            if phase[k] != WATER || active[k] == 0 || !mid(k) || z < base + dp || z > top - dp {
                continue;
            }
            let h = p[k] as f64 / (rho_w * g) + z;
            n += 1.0;
            sz += z;
            sh += h;
            szz += z * z;
            szh += z * h;
        }
        let i = -(n * szh - sz * sh) / (n * szz - sz * sz);
        let vy = sand_speed(frame, &sand);
        history.push(format!("{:.2}:{i:.3}/{:.1}", frame as f64 * 0.01, vy * 1e3));
        if frame < 10 {
            // The start-up: the geostatic stress settles against the fixed neighbours.
            continue;
        }
        if vy > LIFT_SPEED {
            lift = Some((frame, i));
            break;
        }
        if i < 0.8 * i_c {
            assert!(
                vy.abs() < 1e-3,
                "{tag}: the column moves at {vy:.2e} m/s at i = {i:.3} < 0.8 i_c; {}",
                history.join(" ")
            );
        }
        i_rest_max = i_rest_max.max(i);
    }
    eprintln!("{tag}: t:i/v_sand[mm/s] {}", history.join(" "));
    let (frame, i) = lift.unwrap_or_else(|| {
        panic!("{tag}: the column never lifted (largest i {i_rest_max:.3}, i_c = {i_c:.3})")
    });
    eprintln!(
        "{tag}: lift at t = {:.2} s with i = {i:.3}, i_c = {i_c:.3}: {:+.1} %",
        frame as f64 * 0.01,
        100.0 * (i / i_c - 1.0)
    );
    assert!(
        (i / i_c - 1.0).abs() < 0.10,
        "{tag}: lift at i = {i:.3}, i_c = {i_c:.3}"
    );
}

#[test]
fn upward_seepage_lifts_the_column_at_the_critical_gradient_cpu() {
    critical_gradient("cpu-f32");
}

/// Per frame after the first of a `cases/surface_slide_2d.toml` run, relative errors
/// (pore water against (q/n)(1 − e^{−t/τ}), far free water against g_y t, the free water
/// within 3 cm of the soil's surfaces against g_y t): each the mean vertical velocity of its
/// band. Bands: pore 0.03–0.07 m (a support of 0.03 m and more from both surfaces at x = 0
/// and 0.1, at either spacing), the 3 cm layers 0.1–0.13 and 0.17–0.2 m, far 0.13–0.17 m.
fn slide_errors(out: &std::path::Path, frames: usize) -> Vec<(f64, f64, f64, f64)> {
    let (g_y, k, n) = (4.905, 0.1, 0.4);
    let tau = k / (n * 9.81);
    (1..frames)
        .map(|frame| {
            let dir = out.join("frames").join(format!("{frame:06}"));
            let x: Vec<f32> = common::npy(&dir, "x.npy");
            let v: Vec<f32> = common::npy(&dir, "v.npy");
            let phase: Vec<u8> = common::npy(&dir, "phase.npy");
            let t = frame as f64 * 0.02;
            let band = |inside: &dyn Fn(f64) -> bool| {
                let (mut sum, mut cnt) = (0.0, 0.0);
                for i in (0..phase.len()).filter(|&i| phase[i] == WATER) {
                    if inside(x[2 * i] as f64) {
                        sum += v[2 * i + 1] as f64;
                        cnt += 1.0;
                    }
                }
                sum / cnt
            };
            let pore = band(&|x| x > 0.03 && x < 0.07);
            let far = band(&|x| x > 0.13 && x < 0.17);
            let layer = band(&|x| (x > 0.1 && x < 0.13) || x > 0.17);
            let relax = k * (g_y / 9.81) / n * (1.0 - (-t / tau).exp());
            (
                t,
                pore / relax - 1.0,
                far / (g_y * t) - 1.0,
                layer / (g_y * t) - 1.0,
            )
        })
        .collect()
}

/// Free water slides over a fixed gravel bed (`cases/surface_slide_2d.toml`, exact: pore water
/// relaxing to Darcy's seepage speed, inviscid free water accelerating at g_y everywhere): the
/// pore and the far free water within 2 % every frame; the free water within 3 cm of the soil
/// within 20 % of g_y t at dp = 0.01 and 12 % at 0.005 (measured 15.2 % and 9.9 % at 0.1 s),
/// the error falling; and with `drag_surface_share = false` that layer is held like pore water
/// (36.7 % off at dp = 0.01), which is what the share is for: a river over a crest.
#[test]
fn free_water_slides_over_a_porous_bed_cpu_two_resolutions() {
    let mut last = vec![];
    for (dp, tol) in [("spacing = 0.01 ", 0.20), ("spacing = 0.005", 0.12)] {
        let scene = common::case_with("surface_slide_2d.toml", &[("spacing = 0.01 ", dp)]);
        let out = common::tmp_dir(&format!("slide-{}", dp.trim_end()));
        let s = common::run_on("cpu-f32", &scene, &out).unwrap();
        assert_eq!(s.frames, 6, "{dp}: frames");
        for (t, pore, far, layer) in slide_errors(&out, s.frames) {
            eprintln!(
                "slide {dp}: t = {t:.2} s: pore {:+.2} %, far {:+.2} %, 3 cm layer {:+.2} %",
                100.0 * pore,
                100.0 * far,
                100.0 * layer
            );
            assert!(
                pore.abs() < 0.02,
                "{dp} t = {t}: pore water off by {pore:.4}"
            );
            assert!(
                far.abs() < 0.02,
                "{dp} t = {t}: far free water off by {far:.4}"
            );
            assert!(
                layer.abs() < tol,
                "{dp} t = {t}: the layer off by {layer:.4}"
            );
        }
        last.push(slide_errors(&out, s.frames).last().unwrap().3.abs());
    }
    assert!(last[1] < last[0], "the layer's error must fall: {last:?}");
    let scene = common::case_with(
        "surface_slide_2d.toml",
        &[("drag_surface_share = true ", "drag_surface_share = false")],
    );
    let out = common::tmp_dir("slide-no-share");
    let s = common::run_on("cpu-f32", &scene, &out).unwrap();
    let held = slide_errors(&out, s.frames).last().unwrap().3;
    eprintln!(
        "slide without the share: 3 cm layer {:+.2} % at 0.1 s",
        100.0 * held
    );
    assert!(
        held < -0.25,
        "without the surface share the layer still slides ({held:.4}): the key does nothing"
    );
}

/// The porosity a water particle sees, from its kernel sums (`porosity_from_sums`), where the
/// falling head and the mixture surfaces put it (n = 0.4: solid/soil = 0.6). Inside soil and at
/// a surface against vacuum (both sums halved, the pore water tiling its pores) it is n; beside
/// a wall (soil and pore water fill the open 0.7) it is n; at a surface against a pond the pond
/// fills the kernel's other half, so χ stays well under the fluid-sum χ (replaced in 5224650)
/// even when the pore water's own sum is sparse (0.6 of the soil's, as measured in the seeping
/// column); without soil it is 1.
#[test]
fn porosity_from_sums_reads_the_soil_share_of_the_occupied_kernel() {
    use sanso::cpu::coupling::porosity_from_sums as phi;
    let n = 0.4;
    let at = |soil: f64, fluid: f64, wall: f64| phi(soil * (1.0 - n), soil, fluid, wall, false);
    assert!((at(1.0, 1.0, 0.0) - n).abs() < 1e-12, "inside soil");
    assert!(
        (at(1.0, 0.6, 0.0) - n).abs() < 1e-12,
        "inside soil, sparse pore water"
    );
    assert!(
        (at(0.5, 0.5, 0.0) - n).abs() < 1e-12,
        "surface against vacuum"
    );
    assert!(
        (at(0.25, 0.26, 0.0) - n).abs() < 1e-12,
        "corner against vacuum"
    );
    assert!((at(0.7, 0.7, 0.3) - n).abs() < 1e-12, "beside a wall");
    // Against a pond: soil 0.5, pore water 0.6 × 0.5, pond 0.5. The free fluid is
    // 0.8 − 0.8 · 0.5 = 0.4, so χ = 1.25 · 0.5/0.9 = 0.694: near the open kernel's 0.625,
    // far from the fluid sum's 1.25 · 0.5/0.8 = 0.781 that held the falling head back.
    let pond = at(0.5, 0.5 + 0.3, 0.0);
    let chi = 1.25 * 0.5 / 0.9;
    assert!(
        (pond - (1.0 - chi * (1.0 - n))).abs() < 1e-12,
        "surface against a pond: φ = {pond}"
    );
    assert!(
        pond > 1.0 - 0.781 * (1.0 - n) + 0.03,
        "φ = {pond} reads the pond as soil"
    );
    assert_eq!(at(0.0, 1.0, 0.0), 1.0, "no soil");
}

/// The porosity a summed water particle sees (`porosity_from_sums` with `summed`,
/// equal-mass water): the soil's share of the open kernel, without the gain, so that across a
/// soil's surface φ averages the pores' n and the free water's 1 with the soil's weights, as the
/// summed partial density averages n ρ0 and ρ0: half a kernel of soil under a pond reads
/// 0.5 n + 0.5 = 0.7 (the gained χ: 1 − 0.694 · 0.6 = 0.583, whose ρ̄/φ read the bed at
/// +20 %). Inside soil and beside a wall it is n; against vacuum it is 0.7 too (the sum reads
/// 0.5 n ρ0 there, so ρ̄/φ is under ρ0 and the pressure 0, as at any free surface).
#[test]
fn summed_water_reads_the_soil_share_of_the_open_kernel() {
    use sanso::cpu::coupling::porosity_from_sums as phi;
    let n = 0.4;
    let at = |soil: f64, fluid: f64, wall: f64| phi(soil * (1.0 - n), soil, fluid, wall, true);
    assert!((at(1.0, 1.0, 0.0) - n).abs() < 1e-12, "inside soil");
    assert!((at(1.02, 0.9, 0.0) - n).abs() < 1e-12, "a soil sum over 1");
    assert!((at(0.7, 0.7, 0.3) - n).abs() < 1e-12, "beside a wall");
    let average = 0.5 * n + 0.5;
    assert!((at(0.5, 0.8, 0.0) - average).abs() < 1e-12, "under a pond");
    assert!(
        (at(0.5, 0.5, 0.0) - average).abs() < 1e-12,
        "against vacuum"
    );
    assert_eq!(at(0.0, 1.0, 0.0), 1.0, "no soil");
}

/// The first drag of a step from the sums the last step's force loops kept (`drag_from_sums`;
/// `fluid_forces_drag` and `soil_forces_drag` gather them, the fluid's with the soil's
/// accelerations of the step before) against the drag summed anew over the neighbours at the same
/// moment (after the second kick and the new dt), cpu-f64, 40 steps into five coupled scenes: a
/// consolidating layer, a settling submerged column, water wetting sand with air in its pores, the
/// saturated levee, upward seepage at the critical gradient. The error is measured on what the drag
/// changes, max |a_kept − a_summed| / max |a_summed − a|, and must stay below 0.5 %. The kept sums
/// move the other layer's velocity over the kick by the two-body solution seen from its side, at
/// the partial density its particles carry (`cpu::coupling::DragSums::after_kick`). Control: the
/// same sums without that move (the drag summed after the force loops at dt = 0 keeps the layer's
/// velocity before the kick) are further off where the mixture accelerates (all but the
/// consolidating layer, nearly at rest, where both are within 0.2 %). Measured: 0.16, 0.071, 0.001,
/// 0.137, 0.042 % against 0.15, 0.63, 0.007, 0.60, 0.18 % for the control (with the drag summed in
/// a walk of its own after both force loops, e96ba46: 0.16, 0.089, 0.001, 0.093, 0.038 %). Other
/// moves measured here: the two-body prediction with the layer's kernel sum ρ̄_o (593dac7) 1.2,
/// 0.24, 0.002, 8.0, 0.039 %; the mixture's acceleration alone (3b67fad) 0.19, 0.28, 0.003, 0.32,
/// 0.036 %, which also broke the exact relaxation of `drag_relaxes_the_relative_velocity_exactly_*`
/// (Δ/Δ0 0.3617 for 0.3679); the two smoothed layers (6848acb, i's own layer summed too, a quarter
/// more work in the drag's loop) 0.12, 0.042, 0.000, 0.044, 0.020 %.
#[test]
fn the_kept_drag_sums_give_the_summed_drag_cpu() {
    use sanso::effects::{step_passes, Pass};
    use sanso::engine::Snapshot;
    fn first_drag(e: &mut CpuEngine<f64>, s: &Snapshot, pass: Pass) -> Vec<[f32; 4]> {
        e.load_snapshot(s).unwrap();
        e.run_stage(pass).unwrap();
        e.snapshot().unwrap().acc_eff
    }
    for (case, accelerates) in [
        ("consolidation_1d.toml", false),
        ("submerged_column_2d.toml", true),
        ("wetting_2d.toml", true),
        ("levee_sudden_rise_2d.toml", true),
        ("critical_gradient_2d.toml", true),
    ] {
        let scene = common::case_with(case, &[]);
        let mut e = CpuEngine::<f64>::new(&scene);
        sanso::check::warm_up(&mut e, &scene, 40).unwrap();
        let passes = step_passes(&scene);
        let second = passes.iter().position(|p| *p == Pass::Kick).unwrap();
        for &p in &passes[..second] {
            e.run_stage(p).unwrap();
        }
        let before_drag = e.snapshot().unwrap();
        for &p in &passes[second..] {
            e.run_stage(p).unwrap();
        }
        let after_kick = e.snapshot().unwrap();
        let summed = first_drag(&mut e, &after_kick, Pass::Drag);
        let kept = first_drag(&mut e, &after_kick, Pass::DragFromSums);
        let mut at_rest = before_drag.clone();
        at_rest.clock.dt = 0.0;
        e.load_snapshot(&at_rest).unwrap();
        e.run_stage(Pass::Drag).unwrap();
        let mut unmoved = after_kick.clone();
        unmoved.drag_velocity = e.snapshot().unwrap().drag_velocity;
        let stale = first_drag(&mut e, &unmoved, Pass::DragFromSums);
        let max_diff = |x: &[[f32; 4]], y: &[[f32; 4]]| {
            x.iter()
                .zip(y)
                .flat_map(|(a, b)| (0..3).map(move |k| (a[k] as f64 - b[k] as f64).abs()))
                .fold(0.0, f64::max)
        };
        let drag = max_diff(&summed, &after_kick.acc);
        let err_kept = max_diff(&kept, &summed) / drag;
        let err_stale = max_diff(&stale, &summed) / drag;
        eprintln!(
            "{case}: the drag changes a by up to {drag:.3e} m/s²; kept sums off by {:.3} % of it, without the kick's move {:.3} %",
            100.0 * err_kept,
            100.0 * err_stale
        );
        assert!(drag > 0.0, "{case}: no drag to compare");
        assert!(
            err_kept < 0.005,
            "{case}: the kept sums are off by {:.2} % of the drag",
            100.0 * err_kept
        );
        if accelerates {
            assert!(
                err_stale > 1.5 * err_kept,
                "{case}: the control ({:.3} %) is not worse than the kept sums ({:.3} %)",
                100.0 * err_stale,
                100.0 * err_kept
            );
        }
    }
}

/// Time-mean Darcy flux along x through the whole periodic box of `cases/interface_flow_2d.toml`
/// between frames `f1` and `f2` [m/s]: Σ V_i Δx_i / (A Δt) over the water, with V_i = m_i/ρ0
/// each particle's water volume and Δx_i its displacement unwrapped across the periodic seam
/// frame by frame (a particle moves far less than half the period in a frame). In steady flow
/// every cross-section carries the same flux, so the box's mean is it, and a displacement over
/// many frames averages the flow's noise exactly where a frame's velocities sample it.
fn interface_flux(scene: &Scene, out: &std::path::Path, f1: usize, f2: usize) -> f64 {
    let (lo, hi) = (&scene.case.domain.min, &scene.case.domain.max);
    let (period, area) = (hi[0] - lo[0], (hi[0] - lo[0]) * (hi[1] - lo[1]));
    let x_at = |f: usize| -> Vec<f32> {
        common::npy(&out.join("frames").join(format!("{f:06}")), "x.npy")
    };
    let phase: Vec<u8> = common::npy(&out.join("frames").join("000000"), "phase.npy");
    let mut moved = vec![0.0f64; phase.len()];
    let mut prev = x_at(f1);
    for f in f1 + 1..=f2 {
        let cur = x_at(f);
        for i in 0..phase.len() {
            let mut d = (cur[2 * i] - prev[2 * i]) as f64;
            if d > 0.5 * period {
                d -= period;
            } else if d < -0.5 * period {
                d += period;
            }
            moved[i] += d;
        }
        prev = cur;
    }
    let dt = (f2 - f1) as f64 * scene.case.simulation.frame_interval;
    let rho0 = 1000.0;
    (0..phase.len())
        .filter(|&i| phase[i] == WATER)
        .map(|i| scene.mass[i] / rho0 * moved[i])
        .sum::<f64>()
        / (area * dt)
}

/// Water driven through a soil/free-water interface both ways (`cases/interface_flow_2d.toml`:
/// a doubly periodic box, half fixed gravel, k = 0.1 m/s, i = 0.5; exact Darcy flux
/// q = k i L/L_s = 0.1 m/s): with equal-mass water the flux over 0.2–0.4 s lies within 3 % of q
/// at dp = 0.01 and at dp = 0.005 (a box half as high, the flow being uniform in y), the error
/// falling. Measured (cpu-f32, the case's Wendland C2): +0.67 % and +0.43 % (on the cubic
/// spline +1.20 % and +0.51 %, over 0.2–1 s +1.4 % and +0.7 %); at the
/// case's former α = 0.1, −5.4 % and −5.8 %: the artificial viscosity's loss where the water
/// changes speed at the soil's faces, which does not fall with dp (the case's comment).
/// The control, the same case with the lattice's masses and the continuity,
/// stops on the watchdog before 0.4 s (at 0.13 s, a water particle at the soil's exit face at
/// 1.53 ρ0): the key is what carries the water across.
#[test]
fn water_crosses_the_soils_surface_at_darcys_flux_both_ways_cpu() {
    let q = 0.1;
    let mut errors = Vec::new();
    for (label, edits, tol) in [
        ("dp = 0.01", vec![], 0.03),
        (
            "dp = 0.005",
            vec![
                ("spacing = 0.01 ", "spacing = 0.005 "),
                ("max = [0.2, 0.1] ", "max = [0.2, 0.05] "),
                ("max = [0.1, 0.1] }", "max = [0.1, 0.05] }"),
                ("max = [0.2, 0.1] }", "max = [0.2, 0.05] }"),
            ],
            0.03,
        ),
    ] {
        let mut edits = edits;
        edits.push(("end_time = 1.0 ", "end_time = 0.4 "));
        let scene = common::case_with("interface_flow_2d.toml", &edits);
        let out = common::tmp_dir(&format!("interface-{}", label.replace(' ', "")));
        let s = common::run_on("cpu-f32", &scene, &out).unwrap();
        assert_eq!(s.frames, 9, "{label}: frames");
        let flux = interface_flux(&scene, &out, 4, 8);
        let e = flux / q - 1.0;
        eprintln!(
            "interface flow {label}: Darcy flux over 0.2-0.4 s {flux:.5} m/s ({:+.2} %)",
            100.0 * e
        );
        assert!(e.abs() < tol, "{label}: flux {flux} against {q}");
        errors.push(e.abs());
    }
    assert!(
        errors[1] < errors[0],
        "the flux's error does not fall with dp: {errors:?}"
    );
    // Control: the lattice's masses, the continuity.
    let scene = common::case_with(
        "interface_flow_2d.toml",
        &[
            ("equal_mass_water = true ", "equal_mass_water = false "),
            ("end_time = 1.0 ", "end_time = 0.4 "),
        ],
    );
    let out = common::tmp_dir("interface-control");
    let r = run(
        &scene,
        &mut CpuEngine::<f32>::new(&scene),
        &common::quiet(&out),
    );
    let err = format!("{:#}", r.expect_err("the control must stop"));
    eprintln!("interface flow without equal-mass water: {err}");
    assert!(err.contains("watchdog"), "{err}");
}

/// Equal-mass water fills the soil's pores and the free water alike with one mass, n ρ0 dp²:
/// every water particle of `cases/interface_flow_2d.toml`, in the porosity's ramp across the
/// soil's surface too, carries it within 3 % (the calibration of the start's summed density
/// divides by the lattices' kernel sums and multiplies by ρ(p)/ρ0), and the free water fills
/// 1/n as many sites per area; and invalid uses of the key are refused, each with its reason.
#[test]
fn equal_mass_water_carries_one_mass_and_refuses_what_it_cannot_fill() {
    let scene = common::case_with("interface_flow_2d.toml", &[]);
    let (n, dp, rho0) = (0.390625, 0.01, 1000.0);
    let pore_mass = n * rho0 * dp * dp;
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    let (mut pore, mut free) = (0usize, 0usize);
    for i in 0..scene.n() {
        if scene.phase_of(i) != WATER as u32 {
            continue;
        }
        let (x, m) = (scene.pos[i][0], scene.mass[i]);
        lo = lo.min(m / pore_mass);
        hi = hi.max(m / pore_mass);
        assert!(
            (m / pore_mass - 1.0).abs() < 0.03,
            "particle {i} at x = {x:.4}: mass {:.4} of n ρ0 dp²",
            m / pore_mass
        );
        if x < 0.1 {
            pore += 1;
        } else {
            free += 1;
        }
    }
    eprintln!(
        "equal-mass water: {pore} pore and {free} free particles, masses {lo:.3} … {hi:.3} of n ρ0 dp²"
    );
    assert_eq!(pore, 100, "the pores keep the soil's lattice");
    assert_eq!(
        free, 256,
        "the free water fills (dp/s_f)² = 1/n times the sites"
    );
    let refused = |edits: &[(&str, &str)], why: &str| {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/interface_flow_2d.toml");
        let mut text = std::fs::read_to_string(&path).unwrap();
        for (a, b) in edits {
            assert!(text.contains(a), "edit target {a:?}");
            text = text.replacen(a, b, 1);
        }
        let err = sanso::case::parse_case(&text, &path)
            .expect_err(why)
            .to_string();
        eprintln!("refused: {err}");
        assert!(
            err.contains("equal_mass_water") && err.contains(why),
            "{err}"
        );
    };
    refused(
        &[("porosity = 0.390625 ", "porosity = 0.4 ")],
        "whole number of free-water spacings",
    );
    // A porosity of 1e-12 puts the free water on a lattice of 1e-8 m: refused by its count
    // before anything is filled (it allocated 6 GB and more).
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/interface_flow_2d.toml");
    let text = std::fs::read_to_string(&path).unwrap().replacen(
        "porosity = 0.390625 ",
        "porosity = 1e-12 ",
        1,
    );
    let case = sanso::case::parse_case(&text, &path).expect("a valid case");
    let err = sanso::case::build_scene(&case, &path)
        .expect_err("10¹⁴ free-water sites")
        .to_string();
    eprintln!("refused: {err}");
    assert!(err.contains("equal-mass lattice"), "{err}");
    refused(
        &[(
            "[materials.water]",
            "[materials.air]\nphase = \"air\"\ndensity = 1.2\nsound_speed = 30.0\n\n[materials.water]",
        )],
        "water alone",
    );
}
