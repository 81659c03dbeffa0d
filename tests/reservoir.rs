//! The level-controlled reservoir (DESIGN §2.5), `cases/reservoir_2d.toml`: a tank 0.1 m deep
//! whose level is stepped to 0.2 m at t = 0.04 s.
//! - The level is reached at the first control time and held: every column's surface (its
//!   highest particle, half a spacing under the level on the lattice) within 1.5 dp of h(t).
//! - The water added is exactly the lattice's: 10 rows × 40 columns = 400 particles; none lost.
//! - The tank ends hydrostatic for the new level (p within 3 % of ρ g h at the floor).
//! - On the CPU engine (the GPU's fill is checked by tests/gpu_cpu.rs on this case's first
//!   frames and by tests/restart.rs's resume after a fill); a resumed run fills alike
//!   (bit-identical frames); bad keys name themselves.
//! - Under an atmosphere (air over the water, up to 0.25 m): the rise displaces the air of the
//!   10 rows it fills (400 particles, and air sunk to within 0.9 dp of a top site), the rest of
//!   the air stays above the water and at rest, and the floor is hydrostatic as without air.
//! - A new site displaces air beside it in any column (the fill called directly).

mod common;
use std::path::Path;
use std::process::Command;

fn check_level(engine: &str) {
    let scene = common::case_with("reservoir_2d.toml", &[]);
    let out = common::tmp_dir(&format!("reservoir-{engine}"));
    let Some(s) = common::run_on(engine, &scene, &out) else {
        return;
    };
    let j = common::run_json(&out);
    let r = &j["reservoir"];
    assert_eq!(r["used"], 400, "{engine}: water added {}", r["used"]);
    assert!(r["exhausted_at"].is_null());
    assert_eq!(j["deactivated"], 0, "{engine}: particles lost");
    let dp = 0.01;
    for c in r["control"].as_array().unwrap() {
        let (t, h, low) = (
            c["time"].as_f64().unwrap(),
            c["level"].as_f64().unwrap(),
            c["lowest_surface"].as_f64().unwrap(),
        );
        // Before each fill the columns may have sunk; after the step the fill holds them.
        if t > 0.05 {
            assert!(
                (h - low).abs() < 1.5 * dp,
                "{engine}: at t = {t} the lowest surface {low:.4} m is not within 1.5 dp of {h} m"
            );
        }
    }
    // Hydrostatic for the new level: the floor row's pressure, averaged over the frames after
    // the rise (the step rings acoustically at 4H/c = 32 ms, lightly damped: ±25 % at 0.3 s).
    let (p, frames) = mean_floor_pressure(&out, 4, s.frames - 1);
    let exact = 1000.0 * 9.81 * (0.2 - 0.005);
    eprintln!("{engine}: time-mean floor pressure {p:.1} Pa vs {exact:.1} Pa over {frames} frames");
    assert!(
        (p - exact).abs() < 0.03 * exact,
        "{engine}: floor pressure {p:.1} Pa"
    );
}

/// The time mean over frames `from..=to` of the mean pressure of the water's floor row (y <
/// 0.01 m) in the middle half of the tank, and the number of frames.
fn mean_floor_pressure(out: &Path, from: usize, to: usize) -> (f64, f64) {
    let (mut p_sum, mut frames) = (0.0, 0.0);
    for k in from..=to {
        let dir = out.join(format!("frames/{k:06}"));
        let x: Vec<f32> = common::npy(&dir, "x.npy");
        let p: Vec<f32> = common::npy(&dir, "p.npy");
        let ph: Vec<u8> = common::npy(&dir, "phase.npy");
        let act: Vec<u8> = common::npy(&dir, "active.npy");
        let (mut sum, mut n) = (0.0, 0.0);
        for i in 0..ph.len() {
            let (xx, yy) = (x[2 * i] as f64, x[2 * i + 1] as f64);
            if ph[i] == 1 && act[i] == 1 && yy < 0.01 && (xx - 0.2).abs() < 0.1 {
                sum += p[i] as f64;
                n += 1.0;
            }
        }
        p_sum += sum / n;
        frames += 1.0;
    }
    (p_sum / frames, frames)
}

#[test]
fn reservoir_reaches_and_holds_its_level_cpu() {
    check_level("cpu-f32");
}

/// The same tank with air over its water up to 0.25 m (air at the atmosphere's stiffness,
/// c = 343 m/s; with c = 100 m/s, B_a = 0.15 B_w, air over water in this tank blows up at the
/// walls within 0.15 s: docs/VERIFICATION.md). 0.12 s: the rise at 0.04 s and 80 ms after it.
#[test]
fn reservoir_under_an_atmosphere_displaces_the_air_it_fills_cpu() {
    let scene = common::case_with(
        "reservoir_2d.toml",
        &[
            ("end_time = 0.3 ", "end_time = 0.12 "),
            (
                "[[bodies]]",
                "[materials.air]\nphase = \"air\"\ndensity = 1.2\nsound_speed = 343.0\n\
                 artificial_viscosity = 0.02\n\n[[bodies]]\nmaterial = \"air\"\n\
                 box = { min = [0.0, 0.0], max = [0.4, 0.25] }\nhydrostatic = true\n\n[[bodies]]",
            ),
        ],
    );
    let out = common::tmp_dir("reservoir-air");
    let s = common::run_on("cpu-f32", &scene, &out).unwrap();
    let j = common::run_json(&out);
    let r = &j["reservoir"];
    assert_eq!(r["used"], 400, "water added {}", r["used"]);
    // The air of the 10 rows filled, and any of the row above that has sunk to within 0.9 dp
    // of a top site (two at the side walls, 0.3 mm low by the step, cpu-f32).
    let displaced = r["air_displaced"].as_u64().unwrap();
    assert!(
        (400..=440).contains(&displaced),
        "air displaced {displaced}"
    );
    assert_eq!(j["deactivated"], 0, "particles lost");
    let last = out.join(format!("frames/{:06}", s.frames - 1));
    let x: Vec<f32> = common::npy(&last, "x.npy");
    let v: Vec<f32> = common::npy(&last, "v.npy");
    let ph: Vec<u8> = common::npy(&last, "phase.npy");
    let act: Vec<u8> = common::npy(&last, "active.npy");
    let (mut air, mut air_low, mut v_air, mut v_water) = (0, f64::INFINITY, 0.0f64, 0.0f64);
    for i in 0..ph.len() {
        if act[i] == 0 {
            continue;
        }
        let yy = x[2 * i + 1] as f64;
        let speed = (v[2 * i] as f64).hypot(v[2 * i + 1] as f64);
        match ph[i] {
            1 => v_water = v_water.max(speed),
            2 => {
                air += 1;
                air_low = air_low.min(yy);
                v_air = v_air.max(speed);
            }
            _ => {}
        }
    }
    // The water under the air rings from the step as it does without air (the air's weight
    // over 5 cm is 0.6 Pa): frame by frame after the step, against the same tank without air.
    let bare = common::case_with(
        "reservoir_2d.toml",
        &[("end_time = 0.3 ", "end_time = 0.12 ")],
    );
    let out_bare = common::tmp_dir("reservoir-air-bare");
    common::run_on("cpu-f32", &bare, &out_bare).unwrap();
    let exact = 1000.0 * 9.81 * (0.2 - 0.005);
    let mut worst = 0.0f64;
    for k in 3..s.frames {
        let (with_air, _) = mean_floor_pressure(&out, k, k);
        let (without, _) = mean_floor_pressure(&out_bare, k, k);
        eprintln!("frame {k}: floor pressure {with_air:.1} Pa with air, {without:.1} without");
        worst = worst.max((with_air - without).abs());
    }
    eprintln!(
        "air left {air}, lowest at {air_low:.4} m; largest speeds air {v_air:.3}, water \
         {v_water:.3} m/s"
    );
    assert_eq!(
        air as u64 + displaced,
        600,
        "the 15 rows of air: {air} left, {displaced} displaced"
    );
    assert!(
        air_low > 0.2,
        "air under the water's new surface: {air_low:.4} m"
    );
    assert!(
        worst < 0.02 * exact,
        "the floor pressure differs by {worst:.1} Pa from the tank without air"
    );
    // The water settles from the step at ~0.1 m/s; air carried with it moves alike.
    assert!(
        v_air < 0.5 && v_water < 0.5,
        "air {v_air} m/s, water {v_water} m/s"
    );
}

/// A new site displaces air nearer than 0.9 dp in any column, not only the air of its own
/// column. Air that has drifted to within a fraction of a spacing of a site just outside the
/// zone (over the riverside slope of a levee) was left in place: squeezed by the new water
/// particle, it was shot through the floor at 35 m/s within 8 ms (the dry levee with pore air
/// and a rising river, cpu-f32). The fill is called directly on the tank under an atmosphere,
/// its zone cut to the left half, with one air particle of the first column outside the zone
/// moved to 0.55 dp from the zone's last new site of the first row.
#[test]
fn a_new_site_displaces_air_beside_it_outside_the_zone() {
    use sanso::engine::Engine;
    let scene = common::case_with(
        "reservoir_2d.toml",
        &[
            (
                "zone = { min = [0.0, 0.0], max = [0.4, 0.4] }",
                "zone = { min = [0.0, 0.0], max = [0.2, 0.4] }",
            ),
            (
                "[[bodies]]",
                "[materials.air]\nphase = \"air\"\ndensity = 1.2\nsound_speed = 343.0\n\
                 artificial_viscosity = 0.02\n\n[[bodies]]\nmaterial = \"air\"\n\
                 box = { min = [0.0, 0.0], max = [0.4, 0.25] }\nhydrostatic = true\n\n[[bodies]]",
            ),
        ],
    );
    let mut engine = sanso::cpu::CpuEngine::<f32>::new(&scene);
    let mut d = engine.run_frame(1e-4).unwrap();
    let o = scene.grid_origin;
    let at = |d: &sanso::engine::FrameData, k: usize| {
        [o[0] + d.pos[k][0] as f64, o[1] + d.pos[k][1] as f64]
    };
    let is_air = |d: &sanso::engine::FrameData, k: usize| {
        let m = &scene.materials[sanso::model::material_index(d.info[k][1])];
        m.phase == sanso::case::geometry::PHASE_AIR && d.info[k][1] & sanso::model::INACTIVE == 0
    };
    // The zone's last column is centred at x = 0.195 m; its first new site after the step to
    // 0.2 m is the row at y = 0.105 m (the water's top row is at 0.095 m).
    let (dp, site) = (0.01, [0.195, 0.105]);
    let near_air = |d: &sanso::engine::FrameData, w: [f64; 2]| {
        (0..d.info.len())
            .filter(|&k| is_air(d, k))
            .map(|k| (k, (at(d, k)[0] - w[0]).hypot(at(d, k)[1] - w[1])))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap()
    };
    let (moved, r) = near_air(&d, [0.205, 0.105]);
    assert!(r < 0.1 * dp, "no air on the lattice at (0.205, 0.105): {r}");
    d.pos[moved][0] = (0.2005 - o[0]) as f32;
    let mut st = sanso::reservoir::ReservoirState::new(&scene);
    let slots = sanso::reservoir::fill(&scene, &mut st, &mut d, 0.05);
    assert!(!slots.is_empty());
    assert!(
        !is_air(&d, moved),
        "the air particle at 0.55 dp from the site {site:?}, one column outside the zone, stayed"
    );
    // Ten rows of the zone's 20 columns are filled; their air leaves, and the moved particle.
    assert_eq!(st.air_displaced, 201, "air displaced");
    // No active air is nearer than 0.9 dp to any water particle the fill placed.
    for &k in &slots {
        if d.info[k][1] & sanso::model::INACTIVE == 0 && !is_air(&d, k) {
            let (a, r) = near_air(&d, at(&d, k));
            assert!(
                r >= sanso::reservoir::AIR_CLEARANCE * dp - 1e-6,
                "air {a} at {r:.4} m from new water {k}"
            );
        }
    }
}

fn sanso() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sanso"))
}

#[test]
fn a_resumed_reservoir_run_fills_alike() {
    let dir = common::tmp_dir("reservoir-resume");
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/reservoir_2d.toml");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let run_ok = |args: &[&str]| {
        let o = sanso().args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let c = case.to_str().unwrap();
    let (a_s, b_s) = (a.to_str().unwrap(), b.to_str().unwrap());
    run_ok(&[
        "run",
        c,
        "--backend",
        "cpu",
        "--no-pictures",
        "--out",
        a_s,
        "--until",
        "0.1",
    ]);
    // Stop after frame 1 (t = 0.02 s), before the step rise at the frame of 0.04 s.
    run_ok(&[
        "run",
        c,
        "--backend",
        "cpu",
        "--no-pictures",
        "--out",
        b_s,
        "--frames",
        "1",
    ]);
    run_ok(&[
        "run",
        c,
        "--backend",
        "cpu",
        "--no-pictures",
        "--resume",
        b_s,
        "--until",
        "0.1",
    ]);
    common::assert_frames_identical(&a, &b, 2..=5);
    let (ja, jb) = (common::run_json(&a), common::run_json(&b));
    assert_eq!(ja["reservoir"]["used"], jb["reservoir"]["used"]);
}

#[test]
fn bad_reservoir_keys_name_themselves() {
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/reservoir_2d.toml"),
    )
    .unwrap();
    for (from, to, key) in [
        (
            "material = \"water\"\nzone",
            "material = \"oil\"\nzone",
            "reservoir.material",
        ),
        (
            "max = [0.4, 0.4] }   # m: the whole",
            "max = [0.5, 0.4] }   # m: the whole",
            "reservoir.zone",
        ),
        (
            "[0.03, 0.1], [0.04, 0.2]",
            "[0.03, 0.1], [0.03, 0.2]",
            "reservoir.level[2]",
        ),
        ("pool = 600 ", "pool = 0 ", "reservoir.pool"),
    ] {
        assert!(base.contains(from), "{from}");
        let text = base.replacen(from, to, 1);
        let err = sanso::case::parse_case(&text, Path::new("r.toml")).unwrap_err();
        assert!(err.to_string().contains(key), "{key}: {err}");
    }
}

/// With `simulation.equal_mass_water` the reservoir fills the free water's lattice (spacing
/// s_f = dp·n^(1/dim)) with particles of the pore water's mass, a free-water site's of the
/// start, ρ(p)/S_f (S_f the lattice's kernel sum: within a percent of n ρ0 dp^dim), and leaves
/// the pores alone: the Dupuit dam (n = (5/8)², s_f = 5/8 dp) with its zone widened over the dam and
/// its level raised to 0.17 m, over the crest at 0.14 m, called directly after a first step.
/// The control, the same fill on the soil's lattice (n = 0.4, the key off), places water inside
/// the dam's empty pores.
#[test]
fn an_equal_mass_reservoir_fills_the_free_lattice_and_not_the_pores() {
    use sanso::engine::Engine;
    let fill = |equal_mass: bool| {
        let mut edits = vec![
            (
                "zone = { min = [0.0, 0.0], max = [0.1, 0.2] }",
                "zone = { min = [0.0, 0.0], max = [0.2, 0.2] }",
            ),
            ("level = [[0.0, 0.1]] ", "level = [[0.0, 0.17]] "),
            ("pool = 3000 ", "pool = 6000 "),
        ];
        if equal_mass {
            edits.push(("porosity = 0.4 ", "porosity = 0.390625 "));
            edits.push((
                "density_diffusion = 0.1      # -",
                "density_diffusion = 0.1\nequal_mass_water = true",
            ));
        }
        let scene = common::case_with("dupuit_dam_2d.toml", &edits);
        let mut engine = sanso::cpu::CpuEngine::<f64>::new(&scene);
        let mut d = engine.run_frame(1e-4).unwrap();
        let mut st = sanso::reservoir::ReservoirState::new(&scene);
        let slots = sanso::reservoir::fill(&scene, &mut st, &mut d, 0.05);
        (scene, d, slots)
    };
    let (dp, rho0) = (0.01, 1000.0);
    let (scene, d, slots) = fill(true);
    let sf = 0.625 * dp;
    assert_eq!(sanso::reservoir::site_spacing(&scene), sf);
    let o = scene.grid_origin;
    let at = |d: &sanso::engine::FrameData, k: usize| {
        [o[0] + d.pos[k][0] as f64, o[1] + d.pos[k][1] as f64]
    };
    let soil: Vec<[f64; 2]> = (0..d.info.len())
        .filter(|&k| {
            let m = &scene.materials[sanso::model::material_index(d.info[k][1])];
            m.phase == sanso::case::geometry::PHASE_SOIL
        })
        .map(|k| at(&d, k))
        .collect();
    let clearance = sanso::reservoir::SOIL_CLEARANCE * (dp + sf);
    let mut over_dam = 0;
    let lattice_sum =
        sanso::kernel::Kernel::<f64>::new(scene.kernel, scene.dim, scene.h).lattice_sum(sf, 2);
    for &k in &slots {
        let w = at(&d, k);
        let mass = d.pos[k][3] as f64;
        let water = &scene.materials[sanso::model::material_index(d.info[k][1])];
        let expected = water.density_at(rho0 * 9.81 * (0.17 - w[1])) / lattice_sum;
        assert!(
            (mass / expected - 1.0).abs() < 1e-6 && (mass / (rho0 * sf * sf) - 1.0).abs() < 0.01,
            "particle {k} at {w:?}: mass {mass:.4e} kg/m against ρ(p)/S_f = {expected:.4e} \
             (ρ0 s_f² = {:.4e})",
            rho0 * sf * sf
        );
        for (a, c) in w.iter().enumerate() {
            let site = c / sf - 0.5;
            assert!(
                (site - site.round()).abs() < 1e-4,
                "particle {k}: axis {a} at {c} m is off the free lattice"
            );
        }
        assert!(w[1] < 0.17, "particle {k} above the level: {w:?}");
        let near = soil
            .iter()
            .map(|s| (s[0] - w[0]).hypot(s[1] - w[1]))
            .fold(f64::INFINITY, f64::min);
        assert!(
            near >= clearance,
            "particle {k} at {w:?} lies {near:.4} m from soil (clearance {clearance:.4} m)"
        );
        if w[0] > 0.1 && w[0] < 0.2 {
            assert!(w[1] > 0.14, "particle {k} at {w:?}: inside the dam");
            over_dam += 1;
        }
    }
    // Headwater: 16 columns from its top centre 0.096875 m to 0.17 m, 11 sites each; over the
    // dam's 16 columns, the sites above 0.14 m + the clearance to 0.17 m, 4 each.
    eprintln!(
        "equal-mass fill: {} particles, {over_dam} over the dam",
        slots.len()
    );
    assert_eq!(slots.len(), 16 * 11 + 16 * 4, "particles placed");
    // The control: on the soil's lattice the fill puts water into the dam's empty pores.
    let (scene, d, slots) = fill(false);
    assert_eq!(sanso::reservoir::site_spacing(&scene), dp);
    let in_pores = slots
        .iter()
        .filter(|&&k| {
            let w = at(&d, k);
            w[0] > 0.1 && w[0] < 0.2 && w[1] < 0.14
        })
        .count();
    eprintln!(
        "lattice fill: {} particles, {in_pores} in the dam's pores",
        slots.len()
    );
    assert!(in_pores > 0, "the control placed no water in the pores");
}
