//! Air in the pores (DESIGN §2.2): the drag on air through soil and the unsaturated column.
//! - Air drag: a uniform soil–air mixture with a relative velocity relaxes as Δ0 e^{−t/τ},
//!   1/τ = K_a (1/ρ̄_s + 1/ρ̄_a), K_a = n² ρ_w g (μ_a/μ_w)/k (dry soil: S_a = 1, k_r = 1), both
//!   engines; the mixture momentum is conserved.
//! - Unsaturated column: soil with water below a table and air above stays at rest, the pore
//!   water hydrostatic within 5 % of ρ_w g H_w, the saturation 1 below the table and 0 above.
//! - Partly saturated sand (S_w = 0.5, no capillarity): the initial saturation is what the case
//!   asks for, and the water drains at the seepage speed of the cubic relative permeability,
//!   k S_w²/n, within 5 %.

mod common;
use sanso::case::Scene;
use sanso::sim::RunSummary;

const WATER: u8 = 1;
const AIR: u8 = 2;
const SOIL: u8 = 3;

fn run_on(engine: &str, scene: &Scene, tag: &str) -> Option<RunSummary> {
    common::run_on(engine, scene, &common::tmp_dir(tag))
}

/// A uniform block of dry sand (no gravity, no walls) whose pore air moves at v0 along x.
fn air_mixture(k: f64, end: f64) -> Scene {
    let text = format!(
        r#"
[simulation]
dim = 2
spacing = 0.005
h_over_spacing = 1.5
end_time = {end:e}
frame_interval = {end:e}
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
[materials.air]
phase = "air"
density = 1.2
sound_speed = 343.0
viscosity = 1.8e-5
artificial_viscosity = 0.0
[[bodies]]
material = "sand"
box = {{ min = [0.1, 0.1], max = [0.2, 0.2] }}
geostatic = false
[[bodies]]
material = "air"
box = {{ min = [0.1, 0.1], max = [0.2, 0.2] }}
hydrostatic = false
velocity = [0.01, 0.0]
"#
    );
    common::scene_from_text(&text, "air_mixture.toml")
}

const RHO_S: f64 = 1600.0;
const RHO_A: f64 = 0.4 * 1.2;

fn tau_air(k: f64) -> f64 {
    // μ_a/μ_w with the default water viscosity (the scene has no water: 1e-3 Pa·s).
    let kd = 0.4 * 0.4 * 1000.0 * 9.81 * (1.8e-5 / 1.0e-3) / k;
    1.0 / (kd * (1.0 / RHO_S + 1.0 / RHO_A))
}

fn check_air_relaxation(engine: &str, k: f64) {
    let t = tau_air(k);
    let scene = air_mixture(k, t);
    let tag = format!("airdrag-{engine}-{k:e}");
    let Some(s) = run_on(engine, &scene, &tag) else {
        return;
    };
    let f = &s.last;
    let (mut va, mut na, mut vs, mut ns) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..f.x.len() {
        if (f.x[i][0] - 0.15).abs() > 0.02 || (f.x[i][1] - 0.15).abs() > 0.02 {
            continue;
        }
        match f.phase[i] {
            AIR => {
                va += f.v[i][0] as f64;
                na += 1.0;
            }
            SOIL => {
                vs += f.v[i][0] as f64;
                ns += 1.0;
            }
            _ => {}
        }
    }
    let (va, vs) = (va / na, vs / ns);
    let rel = (va - vs) / 0.01;
    let exact = (-1.0f64).exp();
    let vm = (RHO_S * vs + RHO_A * va) / (RHO_S + RHO_A);
    let vm_exact = RHO_A * 0.01 / (RHO_S + RHO_A);
    eprintln!(
        "{tag}: τ = {t:.3e} s, {} steps; Δ/Δ0 = {rel:.5} (exact {exact:.5}), v_m/v_m,exact = {:.4}",
        s.steps,
        vm / vm_exact
    );
    assert!((rel - exact).abs() < 0.01, "{tag}: Δ/Δ0 = {rel:.5}");
    assert!(
        (vm / vm_exact - 1.0).abs() < 0.02,
        "{tag}: mixture momentum"
    );
}

#[test]
fn air_drag_relaxes_exactly_cpu() {
    for k in [1e-3, 1e-1] {
        check_air_relaxation("cpu", k);
    }
}

/// The unsaturated column's pore pressure peaks at 0.02 s, at the table's top row (5.38 % of
/// ρ_w g H_w with the drag at the sand's saturation (79404f5); 3.95 % at 0.03 s, 2.55 % at
/// 0.05 s; with the upwind saturation (ea016ea) the test's metric reads 2.01 % at 0.05 s).
/// tests/gpu_cpu.rs compares the GPU engine with this one on the same scene.
fn check_unsaturated_column(engine: &str) {
    let scene = common::case_with("unsaturated_column_2d.toml", &[]);
    let tag = format!("unsaturated-{engine}");
    let Some(s) = run_on(engine, &scene, &tag) else {
        return;
    };
    let f = &s.last;
    assert!(f.first_non_finite().is_none(), "{tag}: non-finite state");
    let (g, hw) = (9.81, 0.1);
    let (mut p_err, mut vmax) = (0.0f64, 0.0f64);
    for i in 0..f.x.len() {
        if f.phase[i] == WATER {
            p_err = p_err.max((f.p[i] as f64 - 1000.0 * g * (hw - f.x[i][1])).abs());
        }
        if f.phase[i] != 0 {
            vmax = vmax.max(f.speed(i) as f64);
        }
        if f.phase[i] == SOIL {
            let y = f.x[i][1];
            let sat = f.saturation[i];
            if y < 0.07 {
                assert!(sat > 0.95, "{tag}: soil at y = {y:.3} has S = {sat}");
            }
            if y > 0.13 {
                assert!(sat < 0.05, "{tag}: soil at y = {y:.3} has S = {sat}");
            }
        }
    }
    let rel = p_err / (1000.0 * g * hw);
    eprintln!(
        "{tag}: pore water p within {:.2} % of ρ_w g H_w, largest speed {vmax:.2e} m/s",
        100.0 * rel
    );
    assert!(
        rel < 0.05,
        "{tag}: pore water pressure off by {:.3} of ρ g H",
        rel
    );
    assert!(vmax < 5e-3, "{tag}: the column moves at {vmax:.2e} m/s");
}

#[test]
fn unsaturated_column_stays_at_rest_cpu() {
    check_unsaturated_column("cpu");
}

/// Hard case: water ponded on dry sand with pore air (`cases/wetting_2d.toml`) runs its 0.05 s
/// without the watchdog (it fired at 0.011 s before the pore
/// pressure of water–air pairs across the soil's porosity ramp), the soil at rest (< 5 mm/s).
fn check_wetting(engine: &str) {
    let scene = common::case_with("wetting_2d.toml", &[]);
    let tag = format!("wetting-{engine}");
    let Some(s) = run_on(engine, &scene, &tag) else {
        return;
    };
    assert!(
        s.last.first_non_finite().is_none(),
        "{tag}: non-finite state"
    );
    let f = &s.last;
    let soil_v = (0..f.x.len())
        .filter(|&i| f.phase[i] == SOIL)
        .map(|i| f.speed(i) as f64)
        .fold(0.0, f64::max);
    eprintln!("{tag}: {} steps, soil at most {soil_v:.2e} m/s", s.steps);
    assert!(soil_v < 5e-3, "{tag}: the soil moves at {soil_v:.2e} m/s");
}

#[test]
fn water_ponded_on_dry_sand_stays_stable_cpu() {
    check_wetting("cpu");
}

/// `cases/partial_saturation_2d.toml`, an endless column (periodic both ways, the sand fixed):
/// at t = 0 the saturation S_w the sand sees averages 0.5 within 0.01 and lies within 0.15 of
/// it away from the seam in y (the low-discrepancy pattern through the kernel). Then the mean vertical
/// velocity of all the water is −k S̄²/n within 5 %, S̄ the sand's mean S_w, at every frame
/// from 0.01 s (the drag's relaxation time is ≈ 1 ms). Measured (cpu-f32): +0.1 % at 0.01 s,
/// +0.9 % at 0.05 s.
/// With the drag at the fluid particle's own S_w (which counts its own kernel weight: water
/// sees 0.574) it was +20 %.
fn check_partial_drainage(engine: &str) {
    let scene = common::case_with("partial_saturation_2d.toml", &[]);
    let tag = format!("partial-{engine}");
    let out = common::tmp_dir(&tag);
    let Some(s) = common::run_on(engine, &scene, &out) else {
        return;
    };
    let (k, n) = (1e-2, 0.4);
    for frame in 0..s.frames {
        let dir = out.join("frames").join(format!("{frame:06}"));
        let v: Vec<f32> = common::npy(&dir, "v.npy");
        let phase: Vec<u8> = common::npy(&dir, "phase.npy");
        let sat: Vec<f32> = common::npy(&dir, "saturation.npy");
        let mean = |sel: &dyn Fn(usize) -> bool, f: &dyn Fn(usize) -> f64| {
            let (mut sum, mut cnt) = (0.0, 0.0);
            for i in (0..scene.n()).filter(|&i| sel(i)) {
                sum += f(i);
                cnt += 1.0;
            }
            sum / cnt
        };
        let soil = |i: usize| phase[i] == SOIL;
        let water = |i: usize| phase[i] == WATER;
        let s_w = mean(&soil, &|i| sat[i] as f64);
        if frame == 0 {
            // Away from the periodic seam in y, where the pattern does not wrap.
            let x: Vec<f32> = common::npy(&dir, "x.npy");
            let spread = (0..scene.n())
                .filter(|&i| soil(i) && x[2 * i + 1] > 0.03 && x[2 * i + 1] < 0.17)
                .map(|i| (sat[i] as f64 - 0.5).abs())
                .fold(0.0, f64::max);
            eprintln!("{tag}: t = 0: S_w = {s_w:.4} on average, within {spread:.3} of 0.5");
            assert!((s_w - 0.5).abs() < 0.01, "{tag}: S_w = {s_w} at t = 0");
            assert!(spread < 0.15, "{tag}: S_w strays {spread} from 0.5");
            continue;
        }
        let v_w = mean(&water, &|i| v[2 * i + 1] as f64);
        let exact = -k * s_w * s_w / n;
        eprintln!(
            "{tag}: t = {:.2} s: S_w = {s_w:.3}, v_w = {:.3} mm/s, k S²/n = {:.3} mm/s ({:+.1} %)",
            frame as f64 * 0.01,
            v_w * 1e3,
            exact * 1e3,
            100.0 * (v_w / exact - 1.0)
        );
        assert!(
            (v_w / exact - 1.0).abs() < 0.05,
            "{tag}: drainage at {v_w:.3e} m/s at t = {:.2} s, exact {exact:.3e}",
            frame as f64 * 0.01
        );
    }
}

#[test]
fn partly_saturated_sand_drains_at_the_cubic_law_cpu() {
    check_partial_drainage("cpu-f32");
}

/// The bundled partly saturated case, its path and text, for the key-error tests to edit.
fn partial_saturation_case() -> (std::path::PathBuf, String) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/partial_saturation_2d.toml");
    let base = std::fs::read_to_string(&path).unwrap();
    (path, base)
}

#[test]
fn bad_saturation_names_its_key() {
    let (path, base) = partial_saturation_case();
    for bad in ["1.5", "0.0", "-0.2", "nan"] {
        let text = base.replacen("saturation = 0.5 ", &format!("saturation = {bad} "), 1);
        let err = sanso::case::parse_case(&text, &path).expect_err(bad);
        assert!(
            err.to_string().contains("bodies[2].saturation"),
            "{bad}: {err}"
        );
    }
    let on_soil = base.replacen(
        "box = { min = [0.0, 0.0], max = [0.2, 0.2] }\n",
        "box = { min = [0.0, 0.0], max = [0.2, 0.2] }\nsaturation = 0.5\n",
        1,
    );
    let err = sanso::case::parse_case(&on_soil, &path).expect_err("soil");
    assert!(err.to_string().contains("bodies[0].saturation"), "{err}");
}

/// The atmosphere vent (`vent = true`, src/vent.rs): a periodic layer of fixed sand 5 cm deep
/// whose pores and the 3 cm above it hold air. After the first frame the air more outside the
/// soil than in (φ > (1 + n)/2 = 0.7) has joined the atmosphere, deactivated and counted apart
/// from particles lost; the pore air stays, and so does the air within the soil's kernel edge,
/// at rest (|p| < 1 kPa after 12 steps).
/// A periodic layer of fixed sand 5 cm deep whose pores and the 3 cm above it hold air that
/// vents; one frame of 1e-4 s.
fn vent_scene() -> sanso::case::Scene {
    let text = r#"
[simulation]
dim = 2
spacing = 0.01
h_over_spacing = 1.5
end_time = 1e-4
frame_interval = 1e-4
gravity = [0.0, 0.0]
[domain]
min = [0.0, 0.0]
max = [0.1, 0.1]
periodic = ["x"]
[materials.sand]
phase = "soil"
density = 1600.0
young_modulus = 1e7
poisson_ratio = 0.3
elastic = true
fixed = true
porosity = 0.4
hydraulic_conductivity = 1e-2
[materials.air]
phase = "air"
density = 1.2
sound_speed = 343.0
vent = true
[[bodies]]
material = "sand"
box = { min = [0.0, 0.0], max = [0.1, 0.05] }
geostatic = false
[[bodies]]
material = "air"
box = { min = [0.0, 0.0], max = [0.1, 0.08] }
hydrostatic = false
"#;
    common::scene_from_text(text, "vent.toml")
}

fn check_vent(engine: &str) {
    let scene = vent_scene();
    let tag = format!("vent-{engine}");
    let out = common::tmp_dir(&tag);
    let Some(s) = common::run_on(engine, &scene, &out) else {
        return;
    };
    let f = &s.last;
    let air: Vec<usize> = (0..scene.n()).filter(|&i| f.phase[i] == AIR).collect();
    let vented: Vec<usize> = air.iter().copied().filter(|&i| f.active[i] == 0).collect();
    // Rows of air at y = 0.005 … 0.075: the top two (0.065, 0.075) are over 1.5 dp clear of the
    // soil's top row (0.045); the pore air below 0.045 − h has only soil and pore air around it.
    let row = |i: usize| ((f.x[i][1] - 0.005) / 0.01).round() as i64;
    for &i in &air {
        let r = row(i);
        if f.active[i] == 1 {
            assert!(
                f.porosity[i] <= 0.7,
                "{tag}: air at row {r} kept, φ = {}",
                f.porosity[i]
            );
        }
        if r >= 6 {
            assert_eq!(
                f.active[i], 0,
                "{tag}: air at row {r} (y = {:.3}) not vented",
                f.x[i][1]
            );
        }
        if r <= 3 {
            assert_eq!(f.active[i], 1, "{tag}: pore air at row {r} vented");
        }
    }
    // The kept air stays at rest: the vent gives the fluid beside it the partial density of the
    // porosity it sees without the vented air. Without that the top pore-air row's φ fell
    // 0.45 → 0.40 at one step, ρ̄/φ = 1.13 ρ0 and 18.7 kPa, still 3.3 kPa after 12 steps.
    let p_max = air
        .iter()
        .filter(|&&i| f.active[i] == 1)
        .map(|&i| (f.p[i] as f64).abs())
        .fold(0.0, f64::max);
    let doc = common::run_json(&out);
    eprintln!(
        "{tag}: {} of {} air particles vented, the kept air's |p| ≤ {p_max:.0} Pa; run.json: {}",
        vented.len(),
        air.len(),
        doc["vent"]
    );
    assert!(p_max < 1000.0, "{tag}: the kept air rings at {p_max:.0} Pa");
    assert_eq!(
        doc["vent"]["air_vented"].as_u64(),
        Some(vented.len() as u64)
    );
    assert_eq!(
        doc["deactivated"].as_u64(),
        Some(0),
        "{tag}: vented air counted as lost"
    );
}

#[test]
fn air_out_of_the_soil_vents_to_the_atmosphere_cpu() {
    check_vent("cpu-f32");
}

#[test]
fn air_out_of_the_soil_vents_to_the_atmosphere_gpu() {
    check_vent("gpu");
}

/// A run stopped after its first frame and resumed vents alike: the same frames, bit for bit,
/// and the same count (the checkpoint's vent section).
#[test]
fn a_resumed_venting_run_vents_alike() {
    use sanso::cpu::CpuEngine;
    let scene = vent_scene();
    let (a, b) = (
        common::tmp_dir("vent-whole"),
        common::tmp_dir("vent-resumed"),
    );
    let whole = sanso::sim::RunOptions {
        until: Some(3e-4),
        ..common::quiet(&a)
    };
    sanso::sim::run(&scene, &mut CpuEngine::<f32>::new(&scene), &whole).unwrap();
    let first = sanso::sim::RunOptions {
        max_frames: Some(1),
        ..common::quiet(&b)
    };
    sanso::sim::run(&scene, &mut CpuEngine::<f32>::new(&scene), &first).unwrap();
    let rest = sanso::sim::RunOptions {
        until: Some(3e-4),
        resume: true,
        ..common::quiet(&b)
    };
    sanso::sim::run(&scene, &mut CpuEngine::<f32>::new(&scene), &rest).unwrap();
    common::assert_frames_identical(&a, &b, 2..=3);
    let (ja, jb) = (common::run_json(&a), common::run_json(&b));
    assert_eq!(ja["vent"], jb["vent"]);
    assert!(ja["vent"]["air_vented"].as_u64().unwrap() > 0);
}

#[test]
fn vent_on_a_water_names_its_key() {
    let (path, base) = partial_saturation_case();
    let text = base.replacen("phase = \"water\"\n", "phase = \"water\"\nvent = true\n", 1);
    assert_ne!(text, base);
    let err = sanso::case::parse_case(&text, &path).expect_err("vent on water");
    assert!(err.to_string().contains(".vent"), "{err}");
}
