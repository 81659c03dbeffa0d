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
    let doc: serde_json::Value = common::run_json(&out);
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
    let gone = s.last.deactivated();
    let water = scene.counts()[1];
    eprintln!("{tag}: {gone} of {water} water particles left the domain");
    assert!(
        gone > water / 2,
        "only {gone} of {water} particles were deactivated"
    );
    let doc: serde_json::Value = common::run_json(&out);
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

/// A dam break 1000 m from the origin (in x and in the vertical) gives the same front as at the
/// origin within 1 %: positions are stored relative to the grid's corner, so f32 keeps its
/// resolution (a plain f32 position there would have a resolution of 6e-5 m, 1 % of dp).
fn shifted_front(engine_for: &dyn Fn(&Scene) -> Box<dyn Engine>, tag: &str) {
    let base = [
        ("spacing = 0.005 ", "spacing = 0.01 "),
        ("end_time = 0.3 ", "end_time = 0.15 "),
    ];
    let at_origin = common::case_with("dam_break_2d.toml", &base);
    let mut shifted_edits = base.to_vec();
    shifted_edits.extend([
        ("min = [0.0, 0.0]", "min = [1000.0, 1000.0]"),
        ("max = [0.5, 0.3]", "max = [1000.5, 1000.3]"),
        (
            "box = { min = [0.0, 0.0], max = [0.1, 0.2] }",
            "box = { min = [1000.0, 1000.0], max = [1000.1, 1000.2] }",
        ),
    ]);
    let far = common::case_with("dam_break_2d.toml", &shifted_edits);
    let a = run(
        &at_origin,
        engine_for(&at_origin).as_mut(),
        &common::quiet(&common::tmp_dir(&format!("{tag}-0"))),
    )
    .unwrap();
    let b = run(
        &far,
        engine_for(&far).as_mut(),
        &common::quiet(&common::tmp_dir(&format!("{tag}-far"))),
    )
    .unwrap();
    assert_eq!(a.probes[0].len(), b.probes[0].len());
    let mut worst: f64 = 0.0;
    for ((t, xa), (_, xb)) in a.probes[0].iter().zip(&b.probes[0]) {
        let rel = ((xb - 1000.0) - xa).abs() / xa;
        worst = worst.max(rel);
        assert!(
            rel < 0.01,
            "t = {t}: front {xa} at the origin, {} far away",
            xb - 1000.0
        );
    }
    eprintln!("{tag}: largest relative front difference {worst:.2e}");
}

#[test]
fn far_from_the_origin_cpu_f32() {
    shifted_front(&|s| Box::new(CpuEngine::<f32>::new(s)), "far-cpu");
}

#[test]
fn far_from_the_origin_gpu() {
    if common::gpu().is_none() {
        return;
    }
    shifted_front(
        &|s| Box::new(GpuEngine::new(common::gpu().unwrap(), s).unwrap()),
        "far-gpu",
    );
}

/// Total energy (kinetic + gravitational + the Tait fluid's internal energy) of a tank at rest
/// stays bounded over 10^5 steps: artificial viscosity may only dissipate.
#[test]
fn hundred_thousand_steps_keep_the_energy_bounded() {
    let scene = common::case_with(
        "hydrostatic_2d.toml",
        &[
            ("spacing = 0.01 ", "spacing = 0.02 "),
            ("end_time = 1.0 ", "end_time = 27.0 "),
            ("frame_interval = 0.05 ", "frame_interval = 1.0 "),
            // Half the case's width: the energy's budget is per column of particles.
            ("max = [0.4, 0.5]", "max = [0.2, 0.5]"),
            ("max = [0.4, 0.3]", "max = [0.2, 0.3]"),
        ],
    );
    let water = &scene.materials[1];
    let (rho0, b) = (water.rho0, water.tait_b());
    let g = 9.81;
    let energy = |f: &sanso::sim::HostFrame| -> (f64, f64) {
        let (mut kin, mut tot) = (0.0, 0.0);
        for i in 0..scene.n() {
            if f.phase[i] != 1 {
                continue;
            }
            let m = scene.mass[i];
            let v2 = f.v[i].iter().map(|c| (*c as f64).powi(2)).sum::<f64>();
            let x = f.rho[i] as f64 / rho0;
            let internal = b / rho0 * (x.powi(6) / 6.0 + 1.0 / x - 7.0 / 6.0);
            kin += 0.5 * m * v2;
            tot += 0.5 * m * v2 + m * g * f.x[i][1] + m * internal;
        }
        (kin, tot)
    };
    let mut engine = CpuEngine::<f64>::new(&scene);
    let out = common::tmp_dir("energy");
    // Frame by frame, keeping the energies.
    engine.prime().unwrap();
    let mut series = vec![];
    let mut steps = 0;
    let mut t = 0.0;
    while steps < 100_000 {
        let d = engine.run_frame(1.0).unwrap();
        t += 1.0;
        steps = d.clock.step;
        let f = sanso::sim::HostFrame::from_engine(&scene, &d, t);
        assert!(
            f.first_non_finite().is_none(),
            "non-finite state at t = {t}"
        );
        assert_eq!(
            d.clock.bad_id,
            sanso::model::NO_PARTICLE,
            "watchdog fired at t = {t}"
        );
        series.push(energy(&f));
        assert!(t < 60.0, "too few steps per second of simulated time");
    }
    let _ = out;
    let mass: f64 = (0..scene.n())
        .filter(|&i| scene.phase_of(i) == 1)
        .map(|i| scene.mass[i])
        .sum();
    let scale = mass * g * 0.3; // the column's potential energy
    let e0 = series[0].1;
    let drift = series
        .iter()
        .map(|(_, e)| (e - e0) / scale)
        .fold(0f64, |m, d| m.max(d));
    let kin = series.iter().map(|(k, _)| k / scale).fold(0f64, f64::max);
    let at = |k: usize| (series[k].1 - e0) / scale;
    eprintln!(
        "{steps} steps over {t} s: energy rise {drift:.2e} (after 1, 9, 18, 26 s: {:.2e} {:.2e} {:.2e} {:.2e}), largest kinetic energy {kin:.2e} of m g H",
        at(0), at(8), at(17), at(series.len() - 1)
    );
    // Artificial viscosity only dissipates; the slow density drift of the tank (see
    // docs/VERIFICATION.md) stores ~5e-5 m g H per second as compression energy: bounded by 5e-3.
    assert!(drift < 5e-3, "total energy rose by {drift:.2e} m g H");
    assert!(kin < 1e-4, "kinetic energy reached {kin:.2e} m g H");
}

/// A fluid particle past the first wall layer is a penetration: the watchdog names the wall.
fn check_penetration(make: &dyn Fn(&Scene) -> Box<dyn Engine>, tag: &str) {
    let mut scene = common::case_with(
        "dam_break_2d.toml",
        &[("spacing = 0.005 ", "spacing = 0.01 ")],
    );
    // Put the first water particle 0.8 dp below the floor (the first wall layer is at 0.5 dp).
    scene.pos[0][1] = -0.008;
    let out = common::tmp_dir(tag);
    let err = run(&scene, make(&scene).as_mut(), &common::quiet(&out))
        .expect_err("penetration not caught");
    let msg = format!("{err:#}");
    eprintln!("{tag}: {msg}");
    assert!(
        msg.contains("penetrated the wall y-") && msg.contains("particle 0"),
        "{msg}"
    );
}

#[test]
fn wall_penetration_stops_the_run_cpu() {
    check_penetration(&|s| Box::new(CpuEngine::<f64>::new(s)), "pen-cpu");
}

#[test]
fn wall_penetration_stops_the_run_gpu() {
    if common::gpu().is_none() {
        return;
    }
    check_penetration(
        &|s| Box::new(GpuEngine::new(common::gpu().unwrap(), s).unwrap()),
        "pen-gpu",
    );
}

/// A scene too large for the adapter is refused before allocating, with the numbers and the
/// largest run that fits.
#[test]
fn too_large_for_the_adapter_is_a_clear_error() {
    let scene = common::case_with("hydrostatic_2d.toml", &[]);
    let mut c = sanso::model::Constants::from_scene(&scene);
    let limits = wgpu::Limits {
        max_storage_buffer_binding_size: 128 << 20,
        ..wgpu::Limits::downlevel_defaults()
    };
    assert!(sanso::gpu::check_fits(&limits, &c, sanso::model::WORKGROUP).is_ok());
    c.n_particles = 10_000_000;
    let msg = format!(
        "{:#}",
        sanso::gpu::check_fits(&limits, &c, sanso::model::WORKGROUP).unwrap_err()
    );
    eprintln!("{msg}");
    assert!(
        msg.contains("10000000 particles")
            && msg.contains("134217728")
            && msg.contains("too few storage buffers")
            && msg.contains("largest run that fits has about 8388608"),
        "{msg}"
    );
    // With 16 storage buffers per stage the particle arrays split over two bindings: 10⁷
    // fits, 2·10⁷ does not.
    let limits = wgpu::Limits {
        max_storage_buffers_per_shader_stage: 16,
        ..limits
    };
    assert!(sanso::gpu::check_fits(&limits, &c, sanso::model::WORKGROUP).is_ok());
    assert_eq!(
        sanso::gpu::split_point(128 << 20, 10_000_000),
        Some(8_388_608)
    );
    c.n_particles = 20_000_000;
    let msg = format!(
        "{:#}",
        sanso::gpu::check_fits(&limits, &c, sanso::model::WORKGROUP).unwrap_err()
    );
    assert!(
        msg.contains("two bindings per particle array")
            && msg.contains("largest run that fits has about 16777216"),
        "{msg}"
    );
}

/// The f32 frame clock is compensated (Kahan): 2·10^6 steps of 2.5e-5 s add up to 50 s exactly
/// enough to end the frame on time; plain f32 summation would stall or drift by percents.
#[test]
fn long_frames_of_small_steps_keep_time_in_f32() {
    let scene = common::case_with(
        "hydrostatic_2d.toml",
        &[("spacing = 0.01 ", "spacing = 0.05 ")],
    );
    let mut e = CpuEngine::<f32>::new(&scene);
    let dt = 2.5e-5f32;
    e.state.clock.frame_end = 50.0;
    e.state.clock.dt = dt;
    e.state.clock.elapsed = 0.0;
    e.state.armed = true;
    let dt_cand = vec![dt; e.state.dt_cand.len()];
    let mut steps = 0u64;
    while e.state.armed {
        e.state.dt_cand.copy_from_slice(&dt_cand);
        sanso::cpu::integrate::dt_reduce(&e.params, &mut e.state);
        steps += 1;
        assert!(steps < 2_100_000, "the frame never ended");
    }
    let c = e.state.clock;
    let t = c.elapsed as f64 - c.elapsed_lo as f64;
    eprintln!("{steps} steps, elapsed {t}");
    assert!(
        (steps as f64 - 2e6).abs() <= 1.0,
        "{steps} steps for 50 s of 2.5e-5 s"
    );
    assert!((t - 50.0).abs() < 1e-4, "elapsed {t}");
}

/// An I/O error in the middle of a run leaves run.json "failed" with the reason, not "running".
#[test]
fn an_io_error_is_recorded_in_run_json() {
    let scene = common::case_with(
        "hydrostatic_2d.toml",
        &[("spacing = 0.01 ", "spacing = 0.04 ")],
    );
    let out = common::tmp_dir("io-error");
    // A plain file where frame 2's folder goes, and where it would be moved aside: the frame
    // cannot be replaced.
    std::fs::create_dir_all(out.join("frames")).unwrap();
    std::fs::write(out.join("frames/000002"), b"in the way").unwrap();
    std::fs::create_dir_all(out.join("frames/.000002.old/blocker")).unwrap();
    let err = run(
        &scene,
        &mut CpuEngine::<f64>::new(&scene),
        &common::quiet(&out),
    )
    .expect_err("the I/O error was swallowed");
    let doc: serde_json::Value = common::run_json(&out);
    eprintln!("{err:#}");
    assert_eq!(doc["status"], "failed");
    assert!(!doc["failure"].as_str().unwrap().is_empty());
    assert_eq!(
        doc["frames"].as_array().unwrap().len(),
        2,
        "frames 0 and 1 stay listed"
    );
}

/// The watchdog's density band holds for soil too (a dilating surface does not lower a soil
/// particle's density, `cpu::soil::soil_stress`, so the band is left to real failures): a
/// particle inside the resting collapse column packed to 1.7 ρ0 or torn to 0.35 ρ0 stops the
/// next frame on that particle, and the same column untouched runs on.
#[test]
fn the_density_band_stops_a_packed_or_torn_soil_particle_cpu() {
    let scene = common::case_with(
        "column_collapse_2d.toml",
        &[("spacing = 0.005 ", "spacing = 0.01 ")],
    );
    for (factor, tag) in [(1.0f32, "untouched"), (1.7, "packed"), (0.35, "torn")] {
        let mut e = CpuEngine::<f64>::new(&scene);
        e.prime().unwrap();
        let mut sn = e.snapshot().unwrap();
        let soil: Vec<usize> = (0..sn.info.len())
            .filter(|&k| scene.phase_of(sn.info[k][0] as usize) == 3)
            .collect();
        let k = soil[soil.len() / 2];
        sn.vel[k][3] *= factor;
        e.load_snapshot(&sn).unwrap();
        let d = e.run_frame(2e-3).unwrap();
        let bad = d.clock.bad_id;
        eprintln!("{tag}: bad_id {bad:#x} (particle {})", sn.info[k][0]);
        if factor == 1.0 {
            assert_eq!(bad, sanso::model::NO_PARTICLE, "{tag}: the watchdog fired");
        } else {
            assert_eq!(
                bad, sn.info[k][0],
                "{tag}: the watchdog missed the particle"
            );
        }
    }
}

/// Wall contact (`simulation.wall_contact`, `physics::WALL_CONTACT`): in the Dupuit dam
/// (`cases/dupuit_dam_2d.toml`, held, k = 0.1 m/s) the pore water leaving the downstream face
/// over the floor is in suction, so the floor's Adami pressure, an average over the water
/// beside it, is low, and the water above pushes it through. With the contact the run
/// completes 0.4 s; the control without it stops on the watchdog's wall penetration (measured
/// at 0.16 s).
#[test]
fn the_wall_contact_keeps_seeping_water_above_the_floor_cpu() {
    for contact in [true, false] {
        let edits = [
            ("end_time = 12.0 ", "end_time = 0.4 "),
            (
                "density_diffusion = 0.1      # -",
                if contact {
                    "density_diffusion = 0.1"
                } else {
                    "density_diffusion = 0.1\nwall_contact = false"
                },
            ),
        ];
        let scene = common::case_with("dupuit_dam_2d.toml", &edits);
        let out = common::tmp_dir(&format!("wall-contact-{contact}"));
        let r = run(
            &scene,
            &mut CpuEngine::<f32>::new(&scene),
            &common::quiet(&out),
        );
        eprintln!("wall contact {contact}: {:?}", r.as_ref().map(|s| s.time));
        match (contact, r) {
            (true, r) => assert!(r.is_ok_and(|s| s.time >= 0.4 - 1e-9), "with contact"),
            (false, Ok(s)) => panic!("without contact the run completed to {} s", s.time),
            (false, Err(e)) => assert!(
                format!("{e:#}").contains("penetrated the wall y-"),
                "without contact: {e:#}"
            ),
        }
    }
}
