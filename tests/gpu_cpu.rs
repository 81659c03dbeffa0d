//! GPU = CPU: every stage from one state, a 200-step run, and determinism (the same case on the
//! same adapter gives bit-identical output). Tolerances and their reasons: src/check.rs.

mod common;
use sanso::check::{check_run, check_stages};
use sanso::cpu::CpuEngine;
use sanso::engine::Engine;
use sanso::gpu::GpuEngine;
use sanso::sim::HostFrame;

/// The comparisons beyond their tolerance, one line each.
fn failures(diffs: &[sanso::check::FieldDiff]) -> Vec<String> {
    diffs
        .iter()
        .filter(|d| !d.ok())
        .map(|d| format!("{} {}: {:.3e} > {:.1e}", d.stage, d.field, d.rel, d.tol))
        .collect()
}

fn stages_agree(case: &str, edits: &[(&str, &str)]) {
    stages_agree_after(case, edits, 20);
}

/// [`stages_agree`] from the state after `warm` CPU steps.
fn stages_agree_after(case: &str, edits: &[(&str, &str)], warm: usize) {
    let Some(ctx) = common::gpu() else { return };
    let scene = common::case_with(case, edits);
    let mut gpu = GpuEngine::new(ctx, &scene).unwrap();
    let mut cpu = CpuEngine::<f32>::new(&scene);
    let diffs = check_stages(&scene, &mut gpu, &mut cpu, warm).unwrap();
    let bad = failures(&diffs);
    for d in &diffs {
        eprintln!(
            "{case} {:<16} {:<26} {:.3e} (tol {:.0e})",
            d.stage, d.field, d.rel, d.tol
        );
    }
    assert!(bad.is_empty(), "{case}: {bad:?}");
    // Every stage of the step was compared.
    for p in sanso::effects::step_passes(&scene) {
        assert!(
            diffs.iter().any(|d| d.stage == p.name()),
            "stage {} not compared",
            p.name()
        );
    }
}

#[test]
fn every_stage_agrees_hydrostatic_2d() {
    stages_agree("hydrostatic_2d.toml", &[]);
}

#[test]
fn every_stage_agrees_dam_break_2d_no_slip() {
    stages_agree("dam_break_2d.toml", &[]);
}

#[test]
fn every_stage_agrees_dam_break_3d() {
    stages_agree(
        "dam_break_3d.toml",
        &[("spacing = 0.01 ", "spacing = 0.02 ")],
    );
}

#[test]
fn every_stage_agrees_wendland_linear_eos_free_slip() {
    stages_agree(
        "dam_break_2d.toml",
        &[
            ("kernel = \"cubic_spline\"", "kernel = \"wendland_c2\""),
            (
                "equation_of_state = \"tait\"",
                "equation_of_state = \"linear\"",
            ),
            ("wall_slip = \"no_slip\"", "wall_slip = \"free_slip\""),
        ],
    );
}

#[test]
fn two_hundred_steps_agree_within_a_thousandth_of_the_spacing() {
    let Some(ctx) = common::gpu() else { return };
    let scene = common::case_with("dam_break_2d.toml", &[]);
    let mut gpu = GpuEngine::new(ctx, &scene).unwrap();
    let mut cpu = CpuEngine::<f32>::new(&scene);
    let (rms, sc, sg) = check_run(&scene, &mut gpu, &mut cpu, 200).unwrap();
    eprintln!("200 steps: RMS {rms:.3e} dp (steps cpu {sc}, gpu {sg})");
    assert!(sc >= 200 && sg >= 200, "too few steps: cpu {sc}, gpu {sg}");
    assert!(rms < 1e-3, "positions differ by {rms:.3e} spacing RMS");
}

fn run_frames(e: &mut dyn Engine) -> Vec<sanso::engine::FrameData> {
    e.prime().unwrap();
    (0..3).map(|_| e.run_frame(0.01).unwrap()).collect()
}

#[test]
fn repeat_runs_are_bit_identical() {
    let scene = common::case_with("dam_break_2d.toml", &[]);
    let a = run_frames(&mut CpuEngine::<f64>::new(&scene));
    let b = run_frames(&mut CpuEngine::<f64>::new(&scene));
    for (x, y) in a.iter().zip(&b) {
        assert!(
            x.pos == y.pos && x.vel == y.vel && x.pres == y.pres && x.info == y.info,
            "CPU runs differ"
        );
    }
    let Some(ctx) = common::gpu() else { return };
    let ga = run_frames(&mut GpuEngine::new(ctx, &scene).unwrap());
    let gb = run_frames(&mut GpuEngine::new(common::gpu().unwrap(), &scene).unwrap());
    for (k, (x, y)) in ga.iter().zip(&gb).enumerate() {
        assert_eq!(x.clock, y.clock, "frame {k}: clocks differ");
        // Compared in particle-id order, as the output is written (inactive particles keep the
        // scatter's order inside the engine).
        let (fx, fy) = (
            HostFrame::from_engine(&scene, x, 0.0),
            HostFrame::from_engine(&scene, y, 0.0),
        );
        let bits = |f: &HostFrame| -> Vec<u64> {
            f.x.iter()
                .flat_map(|p| p.map(f64::to_bits))
                .chain(f.v.iter().flat_map(|v| v.map(|c| c.to_bits() as u64)))
                .chain(f.p.iter().map(|p| p.to_bits() as u64))
                .collect()
        };
        assert!(
            bits(&fx) == bits(&fy),
            "frame {k}: GPU runs are not bit-identical"
        );
    }
}

#[test]
fn every_stage_agrees_with_inactive_particles() {
    let Some(ctx) = common::gpu() else { return };
    let mut scene = common::case_with(
        "dam_break_2d.toml",
        &[("spacing = 0.005 ", "spacing = 0.01 ")],
    );
    // Seven water particles far above the open top: deactivated at the first grid_count.
    for i in 0..7 {
        scene.pos[3 * i][1] = 5.0 + i as f64;
    }
    let mut gpu = GpuEngine::new(ctx, &scene).unwrap();
    let mut cpu = CpuEngine::<f32>::new(&scene);
    let diffs = check_stages(&scene, &mut gpu, &mut cpu, 5).unwrap();
    let bad = failures(&diffs);
    assert!(bad.is_empty(), "{bad:?}");
    let s = cpu.snapshot().unwrap();
    assert_eq!(
        s.info
            .iter()
            .filter(|i| i[1] & sanso::model::INACTIVE != 0)
            .count(),
        7
    );
}

/// Dispatches split over y (as above 65 535 workgroups, here forced at 3) give the same stages.
#[test]
fn every_stage_agrees_with_two_dimensional_dispatches() {
    let Some(ctx) = common::gpu() else { return };
    let scene = common::case_with(
        "dam_break_2d.toml",
        &[("spacing = 0.005 ", "spacing = 0.01 ")],
    );
    let mut gpu = GpuEngine::with_max_groups(ctx, &scene, 3).unwrap();
    let mut cpu = CpuEngine::<f32>::new(&scene);
    let diffs = check_stages(&scene, &mut gpu, &mut cpu, 5).unwrap();
    let bad = failures(&diffs);
    assert!(bad.is_empty(), "{bad:?}");
    let (rms, _, _) = check_run(
        &scene,
        &mut GpuEngine::with_max_groups(common::gpu().unwrap(), &scene, 3).unwrap(),
        &mut CpuEngine::<f32>::new(&scene),
        50,
    )
    .unwrap();
    assert!(rms < 1e-3, "{rms}");
}

/// The workgroup size is a pipeline constant the dispatch counts follow
/// (`gpu::GpuContext::workgroup_size`): the smallest and largest sizes allowed, with the
/// dispatches also split over y, give the CPU's stages and the same run as 64 does to rounding;
/// a coupled scene (drag, porosity, soil) at 16.
#[test]
fn every_stage_agrees_at_workgroup_sizes_16_and_256() {
    for (wg, file, edits) in [
        (
            16u32,
            "dam_break_2d.toml",
            &[("spacing = 0.005 ", "spacing = 0.01 ")][..],
        ),
        (
            256,
            "dam_break_2d.toml",
            &[("spacing = 0.005 ", "spacing = 0.01 ")][..],
        ),
        (16, "infiltration_air_2d.toml", &[][..]),
    ] {
        let Some(mut ctx) = common::gpu() else { return };
        ctx.workgroup_size = wg;
        let scene = common::case_with(file, edits);
        let mut gpu = GpuEngine::with_max_groups(ctx, &scene, 5).unwrap();
        let mut cpu = CpuEngine::<f32>::new(&scene);
        let diffs = check_stages(&scene, &mut gpu, &mut cpu, 5).unwrap();
        let bad = failures(&diffs);
        assert!(bad.is_empty(), "workgroup {wg}, {file}: {bad:?}");
    }
    let Some(mut ctx) = common::gpu() else { return };
    ctx.workgroup_size = 16;
    let scene = common::case_with(
        "dam_break_2d.toml",
        &[("spacing = 0.005 ", "spacing = 0.01 ")],
    );
    let (rms, _, _) = check_run(
        &scene,
        &mut GpuEngine::new(ctx, &scene).unwrap(),
        &mut CpuEngine::<f32>::new(&scene),
        50,
    )
    .unwrap();
    assert!(rms < 1e-3, "{rms}");
}

#[test]
fn every_stage_agrees_soil_column_collapse() {
    // A plastic soil in motion (yield, no-slip walls, artificial stress armed).
    stages_agree(
        "column_collapse_2d.toml",
        &[("spacing = 0.005 ", "spacing = 0.01 ")],
    );
}

#[test]
fn every_stage_agrees_soil_column_free_slip_elastic() {
    stages_agree("soil_column_2d.toml", &[]);
}

#[test]
fn soil_collapse_two_hundred_steps_agree() {
    let Some(ctx) = common::gpu() else { return };
    let scene = common::case_with(
        "column_collapse_2d.toml",
        &[("spacing = 0.005 ", "spacing = 0.01 ")],
    );
    let mut gpu = GpuEngine::new(ctx, &scene).unwrap();
    let mut cpu = CpuEngine::<f32>::new(&scene);
    let (rms, sc, sg) = check_run(&scene, &mut gpu, &mut cpu, 200).unwrap();
    eprintln!("soil 200 steps: RMS {rms:.3e} dp (steps cpu {sc}, gpu {sg})");
    assert!(sc >= 200 && sg >= 200, "too few steps: cpu {sc}, gpu {sg}");
    assert!(rms < 1e-3, "positions differ by {rms:.3e} spacing RMS");
}

#[test]
fn every_stage_agrees_submerged_column() {
    // Soil and water together: porosity, pore pressure, drag (twice a step), Kahan density.
    stages_agree("submerged_column_2d.toml", &[]);
}

#[test]
fn every_stage_agrees_periodic_permeameter() {
    // A periodic axis (split neighbour rows, nearest images) and a fixed soil.
    stages_agree("permeameter_2d.toml", &[]);
}

#[test]
fn every_stage_agrees_consolidation() {
    // Excess pore pressure, linear water EOS, a periodic column, no gravity.
    stages_agree("consolidation_1d.toml", &[]);
}

#[test]
fn every_stage_agrees_bubble() {
    // Water and air at 1000/1.2, the adiabatic law, a disc body with stacked hydrostatics.
    stages_agree("bubble_2d.toml", &[]);
}

#[test]
fn every_stage_agrees_unsaturated_column() {
    // Soil, pore water and pore air: saturation, relative permeability and the air's drag.
    stages_agree("unsaturated_column_2d.toml", &[]);
}

#[test]
fn every_stage_agrees_infiltration_air() {
    // A pond over air-filled sand: the drag's upwind saturation across a sharp wetting front,
    // and each fluid particle's saturation with itself left out.
    stages_agree("infiltration_air_2d.toml", &[]);
}

/// The wall contact's branch of `fluid_forces` (`physics::WALL_CONTACT`): the Dupuit dam run to
/// 0.15 s on the CPU (its reservoir filling, its drain draining), then stepped on until some
/// water particle is nearer a wall particle than the contact distance (the pore water leaving
/// the downstream face presses on the floor there: without the contact it goes through at
/// 0.16 s), then every stage from that state on both engines.
#[test]
fn every_stage_agrees_at_the_wall_contact() {
    let Some(ctx) = common::gpu() else { return };
    // Its one stage's scene (the skeleton held), which both engines run.
    let case = common::case_with("dupuit_dam_2d.toml", &[]);
    let mut scene = sanso::stages::stage_scene(&case, 0, &[0.0]);
    scene.case.simulation.end_time = 0.15;
    let r0 = (sanso::physics::WALL_CONTACT * scene.spacing) as f32;
    let mut cpu = CpuEngine::<f32>::new(&scene);
    let out = common::tmp_dir("contact-stages");
    sanso::sim::run(&scene, &mut cpu, &common::quiet(&out)).unwrap();
    sanso::check::warm_up(&mut cpu, &scene, 0).unwrap();
    let passes = sanso::effects::step_passes(&scene);
    let mut steps = 0;
    let nearest = loop {
        let s = cpu.snapshot().unwrap();
        let phase = |k: usize| scene.phase_of(s.info[k][0] as usize);
        let active = |k: usize| s.info[k][1] & sanso::model::INACTIVE == 0;
        let walls: Vec<usize> = (0..s.info.len()).filter(|&k| phase(k) == 0).collect();
        let nearest = (0..s.info.len())
            .filter(|&k| phase(k) == 1 && active(k))
            .flat_map(|k| walls.iter().map(move |&w| (k, w)))
            .map(|(k, w)| {
                let d: f32 = (0..2).map(|a| (s.pos[k][a] - s.pos[w][a]).powi(2)).sum();
                d.sqrt()
            })
            .fold(f32::MAX, f32::min);
        if nearest < 0.98 * r0 || steps >= 400 {
            break nearest;
        }
        for &p in &passes {
            cpu.run_stage(p).unwrap();
        }
        steps += 1;
    };
    eprintln!(
        "nearest water–wall distance {:.3} dp, {steps} steps after 0.15 s",
        nearest / scene.spacing as f32
    );
    assert!(nearest < r0, "no water within the contact distance");
    let mut gpu = GpuEngine::new(ctx, &scene).unwrap();
    let diffs = check_stages(&scene, &mut gpu, &mut cpu, 0).unwrap();
    for d in diffs.iter().filter(|d| d.stage == "fluid_forces") {
        eprintln!(
            "{:<16} {:<26} {:.3e} (tol {:.0e})",
            d.stage, d.field, d.rel, d.tol
        );
    }
    let bad = failures(&diffs);
    assert!(bad.is_empty(), "{bad:?}");
}

/// The μ(I) friction (`inertial_alpha_phi` in soil_stress): the granular incline after 2 000
/// CPU steps (0.33 s), flowing at a mean 0.1 m/s, so that every soil particle's friction is
/// raised by its inertial number. The control: a step from that state without μ(I) gives
/// another stress, so the stages compared the branch that μ(I) takes.
#[test]
fn every_stage_agrees_granular_incline() {
    stages_agree_after("granular_incline_2d.toml", &[], 2000);
    let with = common::case_with("granular_incline_2d.toml", &[]);
    let without = common::case_with(
        "granular_incline_2d.toml",
        &[
            ("tan_friction_limit = 0.643468 ", "# "),
            ("inertial_number_i0 = 0.279 ", "# "),
            ("grain_diameter = 0.02 ", "# "),
        ],
    );
    let mut a = CpuEngine::<f32>::new(&with);
    sanso::check::warm_up(&mut a, &with, 2000).unwrap();
    let state = a.snapshot().unwrap();
    let mut b = CpuEngine::<f32>::new(&without);
    b.load_snapshot(&state).unwrap();
    for p in sanso::effects::step_passes(&with) {
        a.run_stage(p).unwrap();
        b.run_stage(p).unwrap();
    }
    let (sa, sb) = (a.snapshot().unwrap(), b.snapshot().unwrap());
    let (mut diff, mut scale) = (0.0f64, 0.0f64);
    for (x, y) in sa.stress_a.iter().zip(&sb.stress_a) {
        for k in 0..4 {
            diff = diff.max((x[k] - y[k]).abs() as f64);
            scale = scale.max(x[k].abs() as f64);
        }
    }
    eprintln!(
        "one step with and without μ(I): stress differs by {:.2e} of its largest",
        diff / scale
    );
    assert!(diff > 1e-3 * scale, "μ(I) did not change the stress update");
}

#[test]
fn every_stage_agrees_wetting() {
    // Water–air pairs across the soil's porosity ramp (the pore pressure share).
    stages_agree("wetting_2d.toml", &[]);
}

/// Particle arrays split over two bindings (what an adapter whose largest storage binding holds
/// fewer than N vec4s gets: 128 MiB is 8.4·10⁶ particles), here forced at about N/2 on small
/// scenes: every stage still agrees with the CPU, and a few frames are bit-identical to the
/// unsplit layout (the same arithmetic, only the memory differs). Scenes: water with walls, a
/// coupled layer (porosity, drag, density gradient), soil, air in soil.
#[test]
fn split_particle_arrays_change_nothing() {
    if common::gpu().is_none() {
        return;
    }
    for (case, edits) in [
        (
            "dam_break_2d.toml",
            vec![("spacing = 0.005 ", "spacing = 0.01 ")],
        ),
        ("consolidation_1d.toml", vec![]),
        ("column_collapse_2d.toml", vec![]),
        ("wetting_2d.toml", vec![]),
    ] {
        let scene = common::case_with(case, &edits);
        // Not a multiple of anything, so a workgroup straddles the seam.
        let half = scene.n() as u32 / 2 + 7;
        let at = Some(half);
        // A coupled scene's drag binds 19 storage buffers split: an adapter with fewer (GL's
        // 16) refuses the split layout with a clear error, and runs such scenes unsplit only.
        let consts = sanso::model::Constants::from_scene(&scene);
        let need = sanso::gpu::split_storage_buffers(consts.coupled);
        let have = common::gpu()
            .unwrap()
            .device
            .limits()
            .max_storage_buffers_per_shader_stage;
        if have < need {
            let e = GpuEngine::with_options(common::gpu().unwrap(), &scene, 65_535, at);
            let msg = format!("{:#}", e.err().expect("the split layout is refused"));
            assert!(
                msg.contains(&format!("need {need} storage buffers")),
                "{msg}"
            );
            eprintln!("{case}: NOT SPLIT on this adapter ({have} storage buffers per stage, the split layout needs {need}): {msg}");
            continue;
        }
        let mut gpu = GpuEngine::with_options(common::gpu().unwrap(), &scene, 65_535, at).unwrap();
        assert_eq!(gpu.split_at(), at, "{case}: not split");
        let mut cpu = CpuEngine::<f32>::new(&scene);
        let diffs = check_stages(&scene, &mut gpu, &mut cpu, 5).unwrap();
        let bad = failures(&diffs);
        assert!(bad.is_empty(), "{case}, split: {bad:?}");
        let mut split =
            GpuEngine::with_options(common::gpu().unwrap(), &scene, 65_535, at).unwrap();
        let mut whole = GpuEngine::new(common::gpu().unwrap(), &scene).unwrap();
        assert_eq!(whole.split_at(), None);
        let short = |e: &mut dyn Engine| -> Vec<sanso::engine::FrameData> {
            e.prime().unwrap();
            (0..2).map(|_| e.run_frame(0.001).unwrap()).collect()
        };
        let a = short(&mut split);
        let b = short(&mut whole);
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            assert_eq!(x.clock, y.clock, "{case} frame {k}: clocks differ");
            assert!(
                x.pos == y.pos && x.vel == y.vel && x.pres == y.pres && x.stress_a == y.stress_a,
                "{case} frame {k}: the split layout is not bit-identical"
            );
        }
        eprintln!(
            "{case}: split at {} of {}: stages agree, frames bit-identical",
            half,
            scene.n()
        );
    }
}

#[test]
fn every_stage_agrees_interface_flow_equal_mass_water() {
    // Equal-mass water: the free water's own lattice and the summation density, 300 steps in,
    // where the water crosses the soil's surface both ways.
    stages_agree_after("interface_flow_2d.toml", &[], 300);
}

#[test]
fn every_stage_agrees_falling_head_equal_mass_water() {
    // Equal-mass water with free surfaces: the pressure without tension where the summed density
    // falls (the pond's surface, the drops under the column), 400 steps in.
    stages_agree_after("falling_head_2d.toml", &[], 400);
    // Beside walls (the sum's wall term) and a free surface over a settling soil.
    stages_agree(
        "submerged_column_2d.toml",
        &[("[simulation]\n", "[simulation]\nequal_mass_water = true\n")],
    );
}

#[test]
fn every_stage_agrees_surface_slide_with_and_without_the_share() {
    // Free water sliding along a fixed bed: the drag's surface share, on and off.
    stages_agree("surface_slide_2d.toml", &[]);
    stages_agree(
        "surface_slide_2d.toml",
        &[("drag_surface_share = true ", "drag_surface_share = false")],
    );
}

/// How far two frames of one scene are apart, over the active fluid and soil particles:
/// positions (RMS and largest, over the spacing); velocities and pressures as the RMS of the
/// difference over the RMS of the field, and the largest difference over the largest value; the
/// particles active on one engine only.
struct FrameGap {
    x_rms: f64,
    x_max: f64,
    v_rms: f64,
    v_max: f64,
    p_rms: f64,
    p_max: f64,
    active_differ: usize,
}

fn frame_gap(scene: &sanso::case::Scene, a: &HostFrame, b: &HostFrame) -> FrameGap {
    let (mut x2, mut x_max, mut count) = (0.0, 0f64, 0usize);
    let (mut dv2, mut v2, mut dv_max, mut v_max) = (0.0, 0.0, 0f64, 0f64);
    let (mut dp2, mut p2, mut dp_max, mut p_max) = (0.0, 0.0, 0f64, 0f64);
    let mut active_differ = 0;
    for i in 0..scene.n() {
        if a.active[i] != b.active[i] {
            active_differ += 1;
            continue;
        }
        if a.active[i] == 0 || a.phase[i] == 0 {
            continue;
        }
        count += 1;
        let d2: f64 = (0..3).map(|k| (a.x[i][k] - b.x[i][k]).powi(2)).sum();
        x2 += d2;
        x_max = x_max.max(d2.sqrt());
        let dv: f64 = (0..3)
            .map(|k| (a.v[i][k] as f64 - b.v[i][k] as f64).powi(2))
            .sum();
        let v: f64 = (0..3).map(|k| (a.v[i][k] as f64).powi(2)).sum();
        (dv2, v2) = (dv2 + dv, v2 + v);
        (dv_max, v_max) = (dv_max.max(dv.sqrt()), v_max.max(v.sqrt()));
        let (dp, p) = ((a.p[i] as f64 - b.p[i] as f64).abs(), (a.p[i] as f64).abs());
        (dp2, p2) = (dp2 + dp * dp, p2 + p * p);
        (dp_max, p_max) = (dp_max.max(dp), p_max.max(p));
    }
    let m = count.max(1) as f64;
    // Still scenes move by far less than √(g dp): 1 % of it, not their own speed, is their scale.
    let v_floor = (9.81 * scene.spacing).sqrt() * 1e-2;
    // A thin layer's pressures are a few spacings' head: the head of one, ρ_w g dp, is theirs.
    let p_floor = 1000.0 * 9.81 * scene.spacing;
    FrameGap {
        x_rms: (x2 / m).sqrt() / scene.spacing,
        x_max: x_max / scene.spacing,
        v_rms: (dv2 / m).sqrt() / (v2 / m).sqrt().max(v_floor),
        v_max: dv_max / v_max.max(v_floor),
        p_rms: (dp2 / m).sqrt() / (p2 / m).sqrt().max(p_floor),
        p_max: dp_max / p_max.max(p_floor),
        active_differ,
    }
}

/// Every bundled scene (small: `common::SMALL_CASES`) on the GPU against cpu-f32: every stage
/// of its step from one state (src/check.rs's tolerances), then the driver's first frames
/// (the priming frame and one of `interval`, with the reservoir's fill and the vent where the
/// case has them; 20 to 210 steps) within:
/// - positions 2e-3 spacing RMS and 2e-2 spacing at most: the engines' dt sequences differ in
///   the last bits (f32 sums in the same order, but FMA contraction and the GPU's pow), which
///   the flow amplifies over the steps (measured over twice the steps: at most 8e-6 RMS, 9e-5 largest);
/// - pressures 1e-2 RMS and 0.2 at the worst particle, of the field or of ρ_w g dp (a thin
///   layer's scale): a particle's pressure is c² times its density's difference, which
///   positions 1e-5 dp apart change by a few 1e-4 relative (measured over twice the steps: at most 1.2e-3 RMS);
/// - velocities 5e-2 RMS and 0.2 at the worst particle, of the largest speed or of 1 % of
///   √(g dp) in a scene at rest: the lightest phase's velocity follows the pressure gradient
///   over its own density, 1000× the water's (pore air beside pore water in wetting_2d:
///   2.2e-2 RMS, 9e-2 at one particle over twice the steps; every other scene 3e-3 RMS or
///   less);
/// - the same particles active (deactivation is a threshold: one particle in a thousand at it
///   on one engine only is allowed);
/// - at most frames + 3 host readbacks on the GPU (one per frame; a frame whose step shrank
///   tops up once).
///
/// The physics of each scene is verified on the CPU engine by its own test (docs/VERIFICATION.md).
#[test]
fn every_bundled_scene_runs_alike_on_both_engines() {
    if common::gpu().is_none() {
        return;
    }
    common::bundled_cases();
    let mut bad = vec![];
    for &(case, edits, interval) in common::SMALL_CASES {
        let started = std::time::Instant::now();
        let mut scene = common::case_with(case, edits);
        let mut gpu = GpuEngine::new(common::gpu().unwrap(), &scene).unwrap();
        let mut cpu = CpuEngine::<f32>::new(&scene);
        let diffs = check_stages(&scene, &mut gpu, &mut cpu, 5).unwrap();
        bad.extend(failures(&diffs).into_iter().map(|f| format!("{case}: {f}")));
        for p in sanso::effects::step_passes(&scene) {
            if !diffs.iter().any(|d| d.stage == p.name()) {
                bad.push(format!("{case}: stage {} not compared", p.name()));
            }
        }
        scene.case.simulation.frame_interval = interval;
        scene.case.simulation.end_time = interval;
        let dir = common::tmp_dir(&format!("alike-{}", case.trim_end_matches(".toml")));
        let c = common::run_on("cpu-f32", &scene, &dir.join("cpu")).unwrap();
        let g = common::run_on("gpu", &scene, &dir.join("gpu")).unwrap();
        let gap = frame_gap(&scene, &c.last, &g.last);
        eprintln!(
            "{case:<28} {:>6} particles, {:>5} steps: x {:.1e} rms {:.1e} max dp, v {:.1e} rms \
             {:.1e} max, p {:.1e} rms {:.1e} max, active differ {}, readbacks {} for {} frames \
             ({:.1} s)",
            scene.n(),
            c.steps,
            gap.x_rms,
            gap.x_max,
            gap.v_rms,
            gap.v_max,
            gap.p_rms,
            gap.p_max,
            gap.active_differ,
            g.readbacks,
            g.frames,
            started.elapsed().as_secs_f64()
        );
        let checks = [
            ("x rms [dp]", gap.x_rms, 2e-3),
            ("x max [dp]", gap.x_max, 2e-2),
            ("v rms", gap.v_rms, 5e-2),
            ("v max", gap.v_max, 0.2),
            ("p rms", gap.p_rms, 1e-2),
            ("p max", gap.p_max, 0.2),
            (
                "active differ",
                gap.active_differ as f64,
                (scene.n() / 1000) as f64,
            ),
            ("readbacks", g.readbacks as f64, (g.frames + 3) as f64),
        ];
        for (what, value, bound) in checks {
            if value > bound {
                bad.push(format!("{case}: {what} {value:.3e} > {bound:.1e}"));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The main job's second stage starts by resetting the pore water to the raised level's steady
/// seepage on the host (particles written, pool particles placed) and both engines run on from
/// it alike: the main job at dp = 0.02 m, its first stage two frames of 0.01 s, two frames
/// after the reset; the last frame compared with the bounds of the bundled scenes' check. The
/// control: the reset placed particles (the pool was used), so the GPU ran from a written state.
#[test]
fn the_main_job_runs_alike_on_both_engines_after_its_pore_water_reset_gpu() {
    if common::gpu().is_none() {
        return;
    }
    let mut scene = common::case_with(
        "levee_saturated_2d.toml",
        &[
            ("\nspacing = 0.01 ", "\nspacing = 0.02 "),
            ("frame_interval = 0.05 ", "frame_interval = 0.01 "),
            ("duration = 0.5 ", "duration = 0.02 "),
        ],
    );
    scene.case.simulation.end_time = 0.04;
    let dir = common::tmp_dir("alike-main-job-reset");
    let c = common::run_on("cpu-f32", &scene, &dir.join("cpu")).unwrap();
    let g = common::run_on("gpu", &scene, &dir.join("gpu")).unwrap();
    let gap = frame_gap(&scene, &c.last, &g.last);
    let used = |out: &std::path::Path| common::run_json(out)["reservoir"]["used"].as_u64().unwrap();
    eprintln!(
        "main job after its reset: x {:.1e} rms {:.1e} max dp, v {:.1e} rms {:.1e} max, p {:.1e} rms {:.1e} max, active differ {}; pool used {} / {}",
        gap.x_rms, gap.x_max, gap.v_rms, gap.v_max, gap.p_rms, gap.p_max, gap.active_differ,
        used(&dir.join("cpu")), used(&dir.join("gpu"))
    );
    assert!(
        gap.x_rms < 2e-3 && gap.x_max < 2e-2,
        "x {:.2e} / {:.2e} dp",
        gap.x_rms,
        gap.x_max
    );
    assert!(
        gap.v_rms < 5e-2 && gap.v_max < 0.2,
        "v {:.2e} / {:.2e}",
        gap.v_rms,
        gap.v_max
    );
    assert!(
        gap.p_rms < 1e-2 && gap.p_max < 0.2,
        "p {:.2e} / {:.2e}",
        gap.p_rms,
        gap.p_max
    );
    assert!(
        gap.active_differ <= scene.n() / 1000,
        "active differ {}",
        gap.active_differ
    );
    let (uc, ug) = (used(&dir.join("cpu")), used(&dir.join("gpu")));
    assert!(uc == ug && uc > 0, "pool used: cpu {uc}, gpu {ug}");
}

/// A frame whose step shrinks as it runs is topped up on the GPU by reading the clock alone,
/// and the state once the frame is done: a block of water in free fall (no walls; its speed
/// reaches 2.9 m/s against c = 10 m/s within the 0.3 s frame, so the step shrinks by a fifth and
/// the steps planned from the frame's start fall short). The GPU needs more readbacks than
/// frames (the control: it topped up), its block falls ½ g t² (the mean of a body under
/// internal forces that cancel, and gravity alone), and it ends where the CPU engine's does.
#[test]
fn a_frame_whose_step_shrinks_is_topped_up_on_the_clock_alone_gpu() {
    if common::gpu().is_none() {
        return;
    }
    let text = r#"
[simulation]
dim = 2
spacing = 0.02
end_time = 0.3
frame_interval = 0.3
gravity = [0.0, -9.81]

[domain]
min = [0.0, -1.0]
max = [0.4, 0.3]

[materials.water]
phase = "water"
density = 1000.0
sound_speed = 10.0

[[bodies]]
material = "water"
box = { min = [0.1, 0.1], max = [0.3, 0.2] }
"#;
    let scene = common::scene_from_text(text, "free_fall.toml");
    let dir = common::tmp_dir("free-fall");
    let c = common::run_on("cpu-f32", &scene, &dir.join("cpu")).unwrap();
    let g = common::run_on("gpu", &scene, &dir.join("gpu")).unwrap();
    assert!(
        g.readbacks > g.frames as u64,
        "no top-up: {} readbacks for {} frames",
        g.readbacks,
        g.frames
    );
    let fall = |f: &HostFrame| {
        let n = scene.n();
        (0..n).map(|i| scene.pos[i][1] - f.x[i][1]).sum::<f64>() / n as f64
    };
    let exact = 0.5 * 9.81 * 0.3 * 0.3;
    let (fc, fg) = (fall(&c.last), fall(&g.last));
    eprintln!(
        "free fall over 0.3 s: cpu {fc:.6} m, gpu {fg:.6} m, exact {exact:.6} m; {} readbacks for {} frames",
        g.readbacks, g.frames
    );
    assert!((fg - exact).abs() < 1e-3 * exact, "gpu fell {fg} m");
    let gap = frame_gap(&scene, &c.last, &g.last);
    assert!(gap.x_rms < 2e-3, "x rms {:.1e} dp", gap.x_rms);
}
