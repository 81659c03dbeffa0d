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
    let Some(ctx) = common::gpu() else { return };
    let scene = common::case_with(case, edits);
    let mut gpu = GpuEngine::new(ctx, &scene).unwrap();
    let mut cpu = CpuEngine::<f32>::new(&scene);
    let diffs = check_stages(&scene, &mut gpu, &mut cpu, 20).unwrap();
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
            (0..2).map(|_| e.run_frame(0.002).unwrap()).collect()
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
fn every_stage_agrees_surface_slide_with_and_without_the_share() {
    // Free water sliding along a fixed bed: the drag's surface share, on and off.
    stages_agree("surface_slide_2d.toml", &[]);
    stages_agree(
        "surface_slide_2d.toml",
        &[("drag_surface_share = true ", "drag_surface_share = false")],
    );
}
