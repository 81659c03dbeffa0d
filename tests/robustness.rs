//! Nothing lost, nothing silent: the watchdog stops a blow-up with a diagnostic and keeps the
//! last good frame; particles that leave the domain are deactivated and counted.

mod common;

use sanso::case::Scene;
use sanso::cpu::CpuEngine;
use sanso::engine::Engine;
use sanso::gpu::GpuEngine;
use sanso::sim::run;

/// A dam break whose sound speed is far too low for its flow: densities leave the allowed band.
fn blow_up_scene() -> Scene {
    common::case_with(
        "dam_break_2d.toml",
        &[
            ("sound_speed = 20.0 ", "sound_speed = 1.0 "),
            ("spacing = 0.005 ", "spacing = 0.01 "),
        ],
    )
}

fn check_watchdog(engine: &mut dyn Engine, tag: &str) {
    let scene = blow_up_scene();
    let out = common::tmp_dir(tag);
    let err =
        run(&scene, engine, &common::quiet(&out)).expect_err("the run should have been stopped");
    let msg = format!("{err:#}");
    eprintln!("{tag}: {msg}");
    assert!(
        msg.contains("watchdog at step") && msg.contains("particle") && msg.contains("t = "),
        "diagnostic lacks step/time/particle: {msg}"
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(doc["status"], "failed");
    assert!(doc["failure"].as_str().unwrap().contains("watchdog"));
    // The last good frame is on disk and complete; no frame after it.
    let frames = doc["frames"].as_array().unwrap();
    let last = frames.last().unwrap()["index"].as_u64().unwrap();
    let dir = out.join("frames").join(format!("{last:06}"));
    for f in ["x", "v", "rho", "p", "phase", "active"] {
        assert!(
            dir.join(format!("{f}.npy")).exists(),
            "last good frame lacks {f}.npy"
        );
    }
    assert!(!out.join("frames").join(format!("{:06}", last + 1)).exists());
}

#[test]
fn watchdog_stops_a_blow_up_cpu() {
    let scene = blow_up_scene();
    check_watchdog(&mut CpuEngine::<f64>::new(&scene), "wd-cpu");
}

#[test]
fn watchdog_stops_a_blow_up_gpu() {
    let Some(ctx) = common::gpu() else { return };
    let scene = blow_up_scene();
    check_watchdog(&mut GpuEngine::new(ctx, &scene).unwrap(), "wd-gpu");
}

/// Water thrown upward through the open top of the tank.
fn leaving_scene() -> Scene {
    common::case_with(
        "dam_break_2d.toml",
        &[
            ("spacing = 0.005 ", "spacing = 0.01 "),
            ("end_time = 0.3 ", "end_time = 0.15 "),
            (
                "box = { min = [0.0, 0.0], max = [0.1, 0.2] }",
                "box = { min = [0.2, 0.1], max = [0.3, 0.2] }\nvelocity = [0.0, 3.0]",
            ),
        ],
    )
}

fn check_leaving(engine: &mut dyn Engine, tag: &str) {
    let scene = leaving_scene();
    let out = common::tmp_dir(tag);
    let s = run(&scene, engine, &common::quiet(&out)).unwrap_or_else(|e| panic!("{e:#}"));
    let gone = s.last.active.iter().filter(|a| **a == 0).count();
    let water = scene.counts()[1];
    eprintln!("{tag}: {gone} of {water} water particles left the domain");
    assert!(
        gone > water / 2,
        "only {gone} of {water} particles were deactivated"
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(doc["deactivated"].as_u64().unwrap() as usize, gone);
    // Every particle is still in the output, in id order, with finite values.
    assert_eq!(s.last.x.len(), scene.n());
    assert!(s.last.first_non_finite().is_none());
    for i in 0..scene.n() {
        if s.last.active[i] == 0 {
            assert!(
                s.last.x[i][1] > 0.29,
                "particle {i} deactivated inside the domain at {:?}",
                s.last.x[i]
            );
        }
    }
}

#[test]
fn particles_leaving_the_domain_are_deactivated_and_counted_cpu() {
    let scene = leaving_scene();
    check_leaving(&mut CpuEngine::<f64>::new(&scene), "leave-cpu");
}

#[test]
fn particles_leaving_the_domain_are_deactivated_and_counted_gpu() {
    let Some(ctx) = common::gpu() else { return };
    let scene = leaving_scene();
    check_leaving(&mut GpuEngine::new(ctx, &scene).unwrap(), "leave-gpu");
}
