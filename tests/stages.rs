//! Staged runs and the level boundaries that remove water (docs/CASES.md `[[stages]]`,
//! `[[drains]]`, `reservoir.remove_above`). The resume across a stage boundary is in
//! tests/restart.rs.

mod common;

use sanso::case::parse_case;
use sanso::effects::{effects, step_passes, Effect, Pass};
use std::path::Path;

/// A still tank, 0.3 m × 0.1 m of water at dp = 0.02 m, walled on three sides, with `extra`
/// appended (a drain, a reservoir).
fn tank(extra: &str) -> String {
    format!(
        r#"
[simulation]
dim = 2
spacing = 0.02
h_over_spacing = 1.3
end_time = 0.6
frame_interval = 0.05
gravity = [0.0, -9.81]
density_diffusion = 0.1

[domain]
min = [0.0, 0.0]
max = [0.3, 0.2]
walls = ["x-", "x+", "y-"]
wall_slip = "no_slip"

[materials.water]
phase = "water"
density = 1000.0
sound_speed = 20.0
artificial_viscosity = 0.1

[[bodies]]
material = "water"
box = {{ min = [0.0, 0.0], max = [0.3, 0.1] }}
{extra}"#
    )
}

/// The water surface over `x ∈ [a, b]` [m]: the highest active water centre + dp/2.
fn surface(out: &Path, k: usize, a: f64, b: f64) -> f64 {
    let f = out.join(format!("frames/{k:06}"));
    let x = common::npy::<f32>(&f, "x.npy");
    let (phase, active) = (
        common::npy::<u8>(&f, "phase.npy"),
        common::npy::<u8>(&f, "active.npy"),
    );
    (0..phase.len())
        .filter(|&i| phase[i] == 1 && active[i] == 1)
        .filter(|&i| (x[2 * i] as f64) > a && (x[2 * i] as f64) < b)
        .map(|i| x[2 * i + 1] as f64 + 0.01)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// A drain over the right half of the tank, its level 0.05 m: the water above leaves and the
/// whole tank settles at the drain's level (the left half drains over into the right), within
/// a spacing; run.json counts the removed particles apart from `deactivated`, and the mass
/// they carried equals the water the tank lost. Control: the same drain with its level over
/// the water removes nothing and the surface stays at 0.1 m.
#[test]
fn a_drain_holds_its_level_and_counts_what_it_removed() {
    let drain = |h: f64| {
        format!("\n[[drains]]\nname = \"outlet\"\nzone = {{ min = [0.15, 0.0], max = [0.3, 0.2] }}\nlevel = [[0.0, {h}]]\n")
    };
    let scene = common::scene_from_text(&tank(&drain(0.05)), "drain.toml");
    let out = common::tmp_dir("drain");
    common::run_on("cpu-f32", &scene, &out);
    let j = common::run_json(&out);
    let d = &j["drains"][0];
    let removed = d["removed"].as_u64().unwrap();
    assert_eq!(j["deactivated"].as_u64().unwrap(), 0, "{j}");
    let last = j["frames"].as_array().unwrap().len() - 1;
    let active = common::npy::<u8>(&out.join(format!("frames/{last:06}")), "active.npy");
    let gone = active.iter().filter(|a| **a == 0).count() as u64;
    assert_eq!(removed, gone, "run.json's count is the particles that left");
    let mass = d["removed_mass"].as_f64().unwrap();
    let expect = removed as f64 * 1000.0 * 0.02 * 0.02;
    assert!(
        (mass - expect).abs() < 1e-3 * expect,
        "{mass} kg/m vs {expect}"
    );
    // About half the tank's 75 particles went (0.05 of 0.1 m held).
    assert!((30..=45).contains(&removed), "removed {removed}");
    for (a, b) in [(0.0, 0.15), (0.15, 0.3)] {
        let s = surface(&out, last, a, b);
        assert!((s - 0.05).abs() <= 0.02, "surface over [{a}, {b}] at {s} m");
    }
    // The control.
    let scene = common::scene_from_text(&tank(&drain(0.15)), "drain_over.toml");
    let out = common::tmp_dir("drain-control");
    common::run_on("cpu-f32", &scene, &out);
    let j = common::run_json(&out);
    assert_eq!(j["drains"][0]["removed"].as_u64().unwrap(), 0, "{j}");
    let s = surface(&out, j["frames"].as_array().unwrap().len() - 1, 0.0, 0.3);
    assert!((s - 0.1).abs() < 0.01, "surface at {s} m");
}

/// A two-way reservoir whose level falls from 0.1 to 0.05 m takes the water above it out
/// (counted in run.json's drains as "reservoir"); the one-way reservoir of the same table
/// leaves the tank full (the control).
#[test]
fn a_two_way_reservoir_lowers_the_water_with_its_level() {
    let reservoir = |two_way: bool| {
        format!("\n[reservoir]\nmaterial = \"water\"\nzone = {{ min = [0.0, 0.0], max = [0.3, 0.2] }}\nlevel = [[0.0, 0.1], [0.2, 0.05]]\npool = 100\nremove_above = {two_way}\n")
    };
    let run = |two_way: bool| {
        let scene = common::scene_from_text(&tank(&reservoir(two_way)), "two_way.toml");
        let out = common::tmp_dir(&format!("two-way-{two_way}"));
        common::run_on("cpu-f32", &scene, &out);
        let j = common::run_json(&out);
        let last = j["frames"].as_array().unwrap().len() - 1;
        (j, surface(&out, last, 0.0, 0.3))
    };
    let (j, s) = run(true);
    assert!((s - 0.05).abs() <= 0.015, "two-way: surface at {s} m");
    assert_eq!(j["drains"][0]["name"], "reservoir");
    assert!(j["drains"][0]["removed"].as_u64().unwrap() >= 30, "{j}");
    let (j, s) = run(false);
    assert!((s - 0.1).abs() < 0.01, "one-way: surface at {s} m");
    assert_eq!(j["drains"].as_array().unwrap().len(), 0);
}

/// A stage that holds the skeleton runs no soil stress or soil force pass (its walls still
/// take the soil's stress); released, both run again. `stage_scene` carries each key from the
/// last stage that set it.
#[test]
fn a_held_stage_runs_no_soil_stress_or_soil_force_pass() {
    let scene = common::case_with(
        "levee_sudden_rise_2d.toml",
        &[
            ("\nframe_interval = 0.05 ", "\nframe_interval = 0.01 "),
            (
                "\n[output]",
                "\n[[stages]]\nname = \"held\"\nskeleton = \"held\"\nconductivity_scale = 10.0\ngravity = [0.0, -5.0]\nduration = 0.02\n\n[[stages]]\nname = \"free\"\nskeleton = \"free\"\nduration = 0.02\n\n[output]",
            ),
        ],
    );
    let held = sanso::stages::stage_scene(&scene, 0, &[0.0]);
    let free = sanso::stages::stage_scene(&scene, 1, &[0.0, 0.02]);
    let passes = step_passes(&held);
    assert!(!passes.contains(&Pass::SoilStress) && !passes.contains(&Pass::SoilForcesDrag));
    // The walls still take the held soil's stress (in the density loop), and the fluid still
    // drags on it (in its force loop).
    assert!(
        passes.contains(&Pass::FluidDensitySoilWalls) && passes.contains(&Pass::FluidForcesDrag)
    );
    assert!(!effects(&held).contains(&Effect::SoilDeformation));
    let passes = step_passes(&free);
    assert!(passes.contains(&Pass::SoilStress) && passes.contains(&Pass::SoilForcesDrag));
    assert_eq!(step_passes(&free), step_passes(&scene));
    let k = |s: &sanso::case::Scene| {
        s.materials
            .iter()
            .find_map(|m| m.soil?.conductivity)
            .unwrap()
    };
    assert!((k(&held) - 10.0 * k(&scene)).abs() < 1e-12);
    // Not set by stage 1: kept from stage 0.
    assert!((k(&free) - k(&held)).abs() < 1e-12);
    assert_eq!(free.gravity[1], -5.0);
}

/// How often a step walks its neighbours (issue 27, item 1): a water-only step twice (density,
/// forces), a coupled one four times (density with the porosity and the walls' soil stress,
/// the fluid's forces with the drag, soil_stress, the soil's forces with the drag), and a
/// coupled frame's first step twice more: its first
/// drag sums anew (`Pass::at_frame_start`) and its porosity is made anew
/// (`Pass::frame_start_only`), which no later step runs.
#[test]
fn a_coupled_step_walks_its_neighbours_four_times_a_water_only_step_twice() {
    let walks = |scene: &sanso::case::Scene, first: bool| -> Vec<&'static str> {
        step_passes(scene)
            .into_iter()
            .filter_map(|p| p.in_step(first))
            .filter(|p| p.walks_neighbours())
            .map(|p| p.name())
            .collect()
    };
    let water = common::case_with("dam_break_2d.toml", &[]);
    assert_eq!(walks(&water, false), ["fluid_density", "fluid_forces"]);
    assert_eq!(walks(&water, true), walks(&water, false));
    let coupled = common::case_with("levee_sudden_rise_2d.toml", &[]);
    let later = [
        "fluid_density_soil_walls",
        "fluid_forces_drag",
        "soil_stress",
        "soil_forces_drag",
    ];
    assert_eq!(walks(&coupled, false), later);
    let first = walks(&coupled, true);
    assert_eq!(first[..2], ["drag", "fluid_porosity"]);
    assert_eq!(first[2..], later);
    assert!(Pass::FluidPorosity.frame_start_only());
    assert_eq!(Pass::FluidPorosity.in_step(false), None);
}

/// Bad stage input is one clear error naming the key.
#[test]
fn bad_stage_input_is_one_clear_error() {
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dupuit_dam_2d.toml"),
    )
    .unwrap();
    let stage = "steady = { window = 1.0, tolerance = 0.01, max_duration = 12.0 }";
    let cases: &[(&str, &str, &str, &str)] = &[
        ("a stage that never ends", stage, "", "never ends"),
        (
            "a duration off the frames",
            stage,
            "duration = 0.07",
            "whole number",
        ),
        (
            "both ends",
            stage,
            "duration = 0.5\nsteady = { window = 0.5, tolerance = 0.02, max_duration = 6.0 }",
            "either",
        ),
        (
            "a level out of the domain",
            "level = [[0.0, 0.03]]        # [s, m]: h2",
            "level = [[0.0, 0.5]]",
            "outside the domain",
        ),
        (
            "a steady criterion without a drained face",
            "[[drains]]\nname = \"tailwater\"\nzone = { min = [0.26, 0.0], max = [0.35, 0.2] }  # m: a spacing clear of the dam's face\nlevel = [[0.0, 0.03]]        # [s, m]: h2",
            "",
            "needs a face",
        ),
        (
            "a control interval off the frames",
            "control_interval = 0.005 ",
            "control_interval = 0.007 ",
            "whole periods",
        ),
        (
            "no checkpoints",
            "control_interval = 0.005 ",
            "control_interval = 0.005\ncheckpoint_every = 0\n",
            "≥ 1",
        ),
        (
            "a window too long for max_duration",
            stage,
            "steady = { window = 0.5, tolerance = 0.02, max_duration = 0.6 }",
            "two windows",
        ),
    ];
    for (what, from, to, says) in cases {
        assert!(base.contains(from), "{what}: {from:?} not in the case");
        let text = base.replacen(from, to, 1);
        let err = parse_case(&text, Path::new("dupuit.toml"))
            .err()
            .unwrap_or_else(|| panic!("{what}: accepted"))
            .to_string();
        assert!(err.contains(says) && !err.contains('\n'), "{what}: {err}");
    }
}

/// The steady-seepage criterion on made-up monitors: a discharge and a storage that have
/// settled end the stage; a discharge still rising by 5 % per window does not, and at
/// `max_duration` it is an error that says by how much it changed.
#[test]
fn the_steady_criterion_ends_a_settled_stage_and_not_a_rising_one() {
    let stage: sanso::case::Stage = toml::from_str(
        "name = \"s\"\nsteady = { window = 0.5, tolerance = 0.02, max_duration = 3.0 }",
    )
    .unwrap();
    let monitor = |rate: &dyn Fn(f64) -> f64, t_end: f64| {
        let mut st = sanso::stages::StageState::new();
        let mut out = 0.0;
        let n = (t_end / 0.05).round() as usize;
        for k in 0..=n {
            let t = k as f64 * 0.05;
            st.monitor.push((t, out, 10.0));
            out += rate(t) * 0.05;
        }
        st
    };
    let settled = monitor(&|_| 2.0, 1.0);
    assert_eq!(
        sanso::stages::stage_ended(&stage, &settled, 1.0, 0.05).unwrap(),
        Some(sanso::stages::ENDED_BY_STEADY)
    );
    let rising = |t: f64| 2.0 * (1.0 + 0.1 * t);
    let st = monitor(&rising, 1.5);
    assert_eq!(
        sanso::stages::stage_ended(&stage, &st, 1.5, 0.05).unwrap(),
        None
    );
    let st = monitor(&rising, 3.0);
    let err = sanso::stages::stage_ended(&stage, &st, 3.0, 0.05)
        .unwrap_err()
        .to_string();
    assert!(err.contains("not steady") && err.contains('%'), "{err}");
}

/// `simulation.control_interval`: the host's controls act every control period inside a frame.
/// The Dupuit dam to 0.1 s with frames of 0.05 s and controls every 0.005 s gives the frame at
/// 0.1 s of a run whose frames (and so controls) are 0.005 s apart, bit for bit; with the
/// controls once a frame (no key) the drain and the reservoir act 10× less often and the frame
/// differs.
#[test]
fn the_host_controls_act_every_control_period_cpu() {
    let run = |tag: &str, edits: &[(&str, &str)]| {
        let mut e = vec![("end_time = 12.0 ", "end_time = 0.1 ")];
        e.extend_from_slice(edits);
        let scene = common::case_with("dupuit_dam_2d.toml", &e);
        let out = common::tmp_dir(&format!("control-{tag}"));
        common::run_on("cpu-f32", &scene, &out).unwrap();
        let last = std::fs::read_dir(out.join("frames")).unwrap().count() - 1;
        ["x", "v", "rho", "p", "active"]
            .map(|f| std::fs::read(out.join(format!("frames/{last:06}/{f}.npy"))).unwrap())
    };
    let periods = run("periods", &[]);
    let frames = run(
        "frames",
        &[
            ("frame_interval = 0.05 ", "frame_interval = 0.005 "),
            ("control_interval = 0.005 ", "# control_interval = 0.005 "),
        ],
    );
    let once = run(
        "once",
        &[("control_interval = 0.005 ", "# control_interval = 0.005 ")],
    );
    assert!(periods == frames, "control periods differ from frames");
    assert!(periods != once, "the control period changed nothing");
}
