//! The `sanso` command line, driven as a user drives it: the real binary, real case files.
//!
//! Bad cases must fail with a non-zero status and one line `error: FILE: `KEY`: REASON` on stderr
//! (never a panic); `sanso info` must describe every bundled case; a short CPU run must leave a
//! complete output folder. No test here touches the GPU (`run --backend cpu` only).

mod common;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root: the working directory of every command.
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, empty folder for one test under the system temporary folder.
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sanso-cli-{}-{test}", std::process::id()));
    if dir.exists() {
        std::fs::remove_dir_all(&dir).unwrap();
    }
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn sanso(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sanso"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("cannot start the sanso binary")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A small valid 2-D case. Line numbers matter to the syntax and key tests:
/// line 3 is `spacing`, line 7 is `[domain]`.
const BASE: &str = r#"[simulation]
dim = 2
spacing = 0.01
end_time = 0.1
frame_interval = 0.05

[domain]
min = [0.0, 0.0]
max = [0.4, 0.5]
walls = ["x-", "x+", "y-"]

[materials.water]
phase = "water"
density = 1000.0
sound_speed = 20.0

[[bodies]]
material = "water"
box = { min = [0.0, 0.0], max = [0.4, 0.3] }
"#;

/// `BASE` with `from` (which must occur exactly once) replaced by `to`.
fn edit(from: &str, to: &str) -> String {
    assert_eq!(
        BASE.matches(from).count(),
        1,
        "{from:?} must occur once in the base case"
    );
    BASE.replacen(from, to, 1)
}

/// Write `case` into the test's folder and run `sanso info` on it.
fn info_of(test: &str, case: &str) -> (PathBuf, Output) {
    let path = scratch(test).join(format!("{test}.toml"));
    std::fs::write(&path, case).unwrap();
    let out = sanso(&["info", path.to_str().unwrap()]);
    (path, out)
}

/// `sanso info` on a bad case fails with one line naming the file, the key and a reason.
fn assert_case_error(test: &str, case: &str, key: &str, reason_words: &[&str]) {
    let (path, out) = info_of(test, case);
    assert_rejected(&path, &out, key, reason_words);
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

fn assert_rejected(path: &Path, out: &Output, key: &str, reason_words: &[&str]) {
    let err = text(&out.stderr);
    assert!(
        !out.status.success(),
        "a bad case must fail; stdout:\n{}\nstderr:\n{err}",
        text(&out.stdout)
    );
    assert!(
        !err.contains("panicked"),
        "a bad case must not panic:\n{err}"
    );
    let head = format!("{}: `{key}`: ", path.display());
    assert!(
        err.contains(&head),
        "stderr must name the file and the key as {head:?}:\n{err}"
    );
    let reason = &err[err.find(&head).unwrap() + head.len()..];
    for w in reason_words {
        assert!(reason.contains(w), "the reason must say {w:?}:\n{err}");
    }
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "the error must be one line:\n{err}"
    );
    assert!(err.starts_with("error: "), "{err}");
}

// ---------------------------------------------------------------- bad cases

#[test]
fn base_case_is_valid() {
    let (_, out) = info_of("base_case_is_valid", BASE);
    assert!(
        out.status.success(),
        "the base case of these tests must be valid:\n{}",
        text(&out.stderr)
    );
}

#[test]
fn unknown_key_is_rejected() {
    let case = edit("spacing = 0.01\n", "spacing = 0.01\nspacng = 0.01\n");
    assert_case_error(
        "unknown_key",
        &case,
        "simulation.spacng",
        &["unknown field", "spacing", "(line 4)"],
    );
}

#[test]
fn missing_required_key_is_rejected() {
    let case = edit("end_time = 0.1\n", "");
    assert_case_error("missing_key", &case, "simulation.end_time", &["missing"]);
}

#[test]
fn missing_required_table_is_rejected() {
    let case = edit(
        "[domain]\nmin = [0.0, 0.0]\nmax = [0.4, 0.5]\nwalls = [\"x-\", \"x+\", \"y-\"]\n",
        "",
    );
    assert_case_error("missing_table", &case, "domain", &["missing"]);
}

#[test]
fn wrong_type_is_rejected() {
    let case = edit("spacing = 0.01", "spacing = \"fine\"");
    assert_case_error(
        "wrong_type",
        &case,
        "simulation.spacing",
        &["invalid type", "(line 3)"],
    );
}

#[test]
fn negative_spacing_is_rejected() {
    let case = edit("spacing = 0.01", "spacing = -0.01");
    assert_case_error(
        "negative_spacing",
        &case,
        "simulation.spacing",
        &["> 0", "-0.01"],
    );
}

#[test]
fn zero_spacing_is_rejected() {
    let case = edit("spacing = 0.01", "spacing = 0.0");
    assert_case_error("zero_spacing", &case, "simulation.spacing", &["> 0"]);
}

#[test]
fn nan_spacing_is_rejected() {
    // TOML 1.0 has `nan` and `inf` float literals.
    let case = edit("spacing = 0.01", "spacing = nan");
    assert_case_error(
        "nan_spacing",
        &case,
        "simulation.spacing",
        &["finite", "NaN"],
    );
}

#[test]
fn zero_density_is_rejected() {
    let case = edit("density = 1000.0", "density = 0.0");
    assert_case_error("zero_density", &case, "materials.water.density", &["> 0"]);
}

#[test]
fn negative_density_is_rejected() {
    let case = edit("density = 1000.0", "density = -1000.0");
    assert_case_error(
        "negative_density",
        &case,
        "materials.water.density",
        &["> 0", "-1000"],
    );
}

#[test]
fn infinite_density_is_rejected() {
    let case = edit("density = 1000.0", "density = inf");
    assert_case_error(
        "infinite_density",
        &case,
        "materials.water.density",
        &["finite"],
    );
}

#[test]
fn body_outside_the_domain_is_rejected() {
    let case = edit("max = [0.4, 0.3]", "max = [0.6, 0.3]");
    assert_case_error(
        "body_outside",
        &case,
        "bodies[0]",
        &["outside the domain", "along x"],
    );
}

#[test]
fn unknown_material_in_a_body_is_rejected() {
    let case = edit("material = \"water\"", "material = \"mud\"");
    assert_case_error(
        "unknown_material",
        &case,
        "bodies[0].material",
        &["no material named", "mud", "water"],
    );
}

#[test]
fn unknown_wall_face_is_rejected() {
    let case = edit(
        "walls = [\"x-\", \"x+\", \"y-\"]",
        "walls = [\"x-\", \"w-\"]",
    );
    assert_case_error(
        "unknown_face",
        &case,
        "domain.walls[1]",
        &["unknown face", "w-", "x+"],
    );
}

#[test]
fn dim_4_is_rejected() {
    let case = edit("dim = 2", "dim = 4");
    assert_case_error("dim_4", &case, "simulation.dim", &["must be 2 or 3", "4"]);
}

#[test]
fn toml_syntax_error_names_the_file_and_the_line() {
    let case = edit("[domain]\n", "[domain\n");
    let (path, out) = info_of("syntax_error", &case);
    let err = text(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains(&format!("{}: ", path.display())),
        "stderr must name the file:\n{err}"
    );
    assert!(
        err.contains("(line 7)"),
        "stderr must give the line of the broken header:\n{err}"
    );
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "the error must be one line:\n{err}"
    );
}

#[test]
fn missing_case_file_is_reported() {
    let path = scratch("missing_file").join("no_such_case.toml");
    let out = sanso(&["info", path.to_str().unwrap()]);
    assert_rejected(&path, &out, "(file)", &["cannot read"]);
}

#[test]
fn run_of_a_bad_case_fails_before_writing_anything() {
    let dir = scratch("run_bad_case");
    let path = dir.join("bad.toml");
    std::fs::write(&path, edit("density = 1000.0", "density = 0.0")).unwrap();
    let out_dir = dir.join("out");
    let out = sanso(&[
        "run",
        path.to_str().unwrap(),
        "--backend",
        "cpu",
        "--no-pictures",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_rejected(&path, &out, "materials.water.density", &["> 0"]);
    assert!(
        !out_dir.exists(),
        "a rejected case must leave no output folder"
    );
}

// ---------------------------------------------------------------- bundled cases

fn bundled_cases() -> Vec<PathBuf> {
    let mut cases: Vec<PathBuf> = std::fs::read_dir(root().join("cases"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.strip_prefix(root()).unwrap().to_path_buf())
        .collect();
    cases.sort();
    cases
}

/// Whether every material of a case is water.
fn water_only(case: &Path) -> bool {
    let table: toml::Table = std::fs::read_to_string(root().join(case))
        .unwrap()
        .parse()
        .unwrap();
    let materials = table["materials"].as_table().unwrap();
    materials
        .values()
        .all(|m| m["phase"].as_str() == Some("water"))
}

/// The rest of the stdout line that starts with `label`.
fn line_of<'a>(stdout: &'a str, label: &str) -> Option<&'a str> {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix(label))
        .map(str::trim)
}

/// Air softer than a third of the water (B = ρ0 c²/γ) is valid but warned about, with the sound
/// speed that would clear it; the bundled cases carry no warning (checked below).
#[test]
fn info_warns_of_air_softer_than_the_water() {
    let air = |c: f64| {
        edit(
            "[[bodies]]",
            &format!(
                "[materials.air]\nphase = \"air\"\ndensity = 1.2\nsound_speed = {c}\n\n\
                 [[bodies]]\nmaterial = \"air\"\nbox = {{ min = [0.0, 0.3], max = [0.4, 0.4] }}\n\n\
                 [[bodies]]"
            ),
        )
    };
    // Water: B_w = 1000·20²/7 = 57143 Pa; a third of it needs c_a ≥ √(19048·1.4/1.2) = 149 m/s.
    let (w, stdout) = info_warning("soft-air", &air(100.0));
    let w = w.unwrap_or_else(|| panic!("no warning for air at c = 100 m/s:\n{stdout}"));
    assert!(w.contains("'air'") && w.contains("149 m/s"), "{w}");
    let (w, stdout) = info_warning("stiff-air", &air(160.0));
    assert!(w.is_none(), "{stdout}");
}

/// `sanso info` on `case` (which must be valid): its warning line, if any, and its whole output.
fn info_warning(test: &str, case: &str) -> (Option<String>, String) {
    let (path, out) = info_of(test, case);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{test}: {}", text(&out.stderr));
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
    (line_of(&stdout, "warning").map(str::to_string), stdout)
}

/// The cubic spline above h/dp = 1.3 in a scene of water alone is valid but warned about, naming
/// the cure; Wendland at the same h and the cubic spline at 1.3 are not (tests/water.rs has why).
#[test]
fn info_warns_of_the_cubic_spline_above_h_1_3() {
    let with = |extra: &str| edit("spacing = 0.01\n", &format!("spacing = 0.01\n{extra}"));
    let (w, stdout) = info_warning("wide-cubic", &with("h_over_spacing = 1.5\n"));
    let w = w.unwrap_or_else(|| panic!("no warning for the cubic spline at h = 1.5 dp:\n{stdout}"));
    assert!(w.contains("wendland_c2") && w.contains("1.3"), "{w}");
    for (tag, extra) in [
        (
            "wide-wendland",
            "h_over_spacing = 1.5\nkernel = \"wendland_c2\"\n",
        ),
        ("narrow-cubic", "h_over_spacing = 1.3\n"),
    ] {
        let (w, stdout) = info_warning(tag, &with(extra));
        assert!(w.is_none(), "{tag}: {stdout}");
    }
}

#[test]
fn info_describes_every_bundled_case() {
    let cases = bundled_cases();
    for name in ["dam_break_2d", "dam_break_3d", "hydrostatic_2d"] {
        assert!(
            cases.iter().any(|c| c.file_stem().unwrap() == name),
            "cases/{name}.toml is missing"
        );
    }
    for case in &cases {
        let out = sanso(&["info", case.to_str().unwrap()]);
        let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
        assert!(
            out.status.success(),
            "sanso info {}:\n{stderr}",
            case.display()
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(
            line_of(&stdout, "warning").is_none(),
            "{}: a bundled case with a warning:\n{stdout}",
            case.display()
        );
        let effects = line_of(&stdout, "effects")
            .unwrap_or_else(|| panic!("{}: no effects line:\n{stdout}", case.display()));
        let passes = line_of(&stdout, "passes")
            .unwrap_or_else(|| panic!("{}: no passes line:\n{stdout}", case.display()));
        assert!(
            effects.contains("neighbour_grid"),
            "{}: {effects}",
            case.display()
        );
        let names: Vec<&str> = passes
            .split(|c: char| c.is_whitespace() || c == '|' || c == '→')
            .filter(|s| !s.is_empty())
            .collect();
        for p in ["frame_begin", "kick_drift", "kick", "dt_reduce"] {
            assert!(
                names.contains(&p),
                "{}: pass {p} missing from {passes}",
                case.display()
            );
        }
        if water_only(case) {
            assert!(
                effects.contains("weakly_compressible_fluid"),
                "{}: {effects}",
                case.display()
            );
            let at = |p: &str| {
                names
                    .iter()
                    .position(|n| *n == p)
                    .unwrap_or_else(|| panic!("{}: pass {p} missing from {passes}", case.display()))
            };
            assert!(
                at("fluid_density") < at("fluid_pressure")
                    && at("fluid_pressure") < at("fluid_forces"),
                "{}: {passes}",
                case.display()
            );
            for n in &names {
                for w in ["soil", "drag", "air"] {
                    assert!(
                        !n.contains(w),
                        "{}: a water-only case runs pass {n}: {passes}",
                        case.display()
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------- a short CPU run

/// Every path under `dir`, recursively.
fn walk(dir: &Path, into: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            walk(&p, into);
        }
        into.push(p);
    }
}

#[test]
fn cpu_run_writes_a_complete_output_folder() {
    let out_dir = scratch("cpu_run").join("out");
    let out = sanso(&[
        "run",
        "cases/hydrostatic_2d.toml",
        "--backend",
        "cpu",
        "--until",
        "0.02",
        "--no-pictures",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let stderr = text(&out.stderr);
    assert!(
        out.status.success(),
        "sanso run --backend cpu failed:\n{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");

    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("run.json")).expect("run.json"))
            .expect("run.json is not JSON");
    assert_eq!(run["status"], "completed", "{run:#}");
    assert_eq!(run["backend"], "cpu");
    let frames = run["frames"].as_array().expect("run.json lists no frames");
    // frame_interval 0.05 s, --until 0.02 s: frame 0 at t = 0 and frame 1 at t = 0.02 s.
    assert_eq!(frames.len(), 2, "{frames:?}");
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f["index"], k as u64);
    }
    assert_eq!(frames[0]["time"], 0.0);
    assert!(
        (frames[1]["time"].as_f64().unwrap() - 0.02).abs() < 1e-12,
        "{frames:?}"
    );
    assert!(run["counts"]["total"].as_u64().unwrap() > 0);

    for k in 0..frames.len() {
        let dir = out_dir.join("frames").join(format!("{k:06}"));
        for field in ["x", "v", "rho", "p", "phase", "active"] {
            let f = dir.join(format!("{field}.npy"));
            let bytes = std::fs::read(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            assert!(
                bytes.starts_with(b"\x93NUMPY"),
                "{} is not a .npy file",
                f.display()
            );
        }
    }

    let mut all = vec![];
    walk(&out_dir, &mut all);
    let leftovers: Vec<&PathBuf> = all
        .iter()
        .filter(|p| p.file_name().unwrap().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(
        leftovers.is_empty(),
        "temporary files left behind: {leftovers:?}"
    );
    std::fs::remove_dir_all(out_dir.parent().unwrap()).ok();
}

/// Polygon bodies: the lattice sites inside a triangle are filled (even–odd rule), and none
/// outside it; in 3-D the polygon is extruded along y.
#[test]
fn polygon_bodies_fill_the_polygon_only() {
    use sanso::case::{build_scene, parse_case};
    let text = r#"
[simulation]
dim = 2
spacing = 0.01
end_time = 0.1
frame_interval = 0.1
[domain]
min = [0.0, 0.0]
max = [1.0, 1.0]
[materials.water]
phase = "water"
density = 1000.0
sound_speed = 20.0
[[bodies]]
material = "water"
polygon = [[0.0, 0.0], [0.995, 0.0], [0.0, 0.995]]
"#;
    let path = std::path::Path::new("poly.toml");
    let scene = build_scene(&parse_case(text, path).unwrap(), path).unwrap();
    // Sites (i+½, j+½)·dp with x + y < 0.995: i + j + 1 < 99.5, i.e. i + j ≤ 98: 99·100/2 sites
    // (no site lies on the hypotenuse).
    assert_eq!(scene.n(), 4950);
    assert!(scene.pos.iter().all(|p| p[0] + p[1] < 1.0));
    let text3 = text
        .replace("dim = 2", "dim = 3")
        .replace("min = [0.0, 0.0]", "min = [0.0, 0.0, 0.0]")
        .replace("max = [1.0, 1.0]", "max = [1.0, 0.05, 1.0]")
        .replace(
            "polygon = [[0.0, 0.0], [0.995, 0.0], [0.0, 0.995]]",
            "polygon = [[0.0, 0.0], [0.995, 0.0], [0.0, 0.995]]\nextrude = [0.0, 0.03]",
        );
    let scene3 = build_scene(&parse_case(&text3, path).unwrap(), path).unwrap();
    assert_eq!(scene3.n(), 4950 * 3);
    assert!(scene3.pos.iter().all(|p| p[0] + p[2] < 1.0 && p[1] < 0.03));
}

/// A water-only scene builds no soil, drag or air pipeline: the GPU engine builds exactly the
/// scene's passes (plus frame_begin).
#[test]
fn gpu_builds_only_the_scene_passes() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for name in [
        "hydrostatic_2d.toml",
        "dam_break_2d.toml",
        "dam_break_3d.toml",
    ] {
        let path = root.join("cases").join(name);
        let mut case = sanso::case::load_case(&path).unwrap();
        case.simulation.spacing *= 2.0;
        let scene = sanso::case::build_scene(&case, &path).unwrap();
        let Some(ctx) = common::gpu() else { return };
        let engine = sanso::gpu::GpuEngine::new(ctx, &scene).unwrap();
        let mut want: Vec<&str> = sanso::effects::step_passes(&scene)
            .iter()
            .map(|p| p.name())
            .collect();
        want.push("frame_begin");
        want.sort();
        assert_eq!(engine.built_stages(), want, "{name}");
        assert!(!want
            .iter()
            .any(|p| p.contains("soil") || p.contains("drag") || p.contains("air")));
    }
}

/// `--vtk` writes a `.vtu` per frame and a `.pvd` time series listing them.
#[test]
fn vtk_output_for_paraview() {
    let out = std::env::temp_dir().join(format!("sanso-cli-{}-vtk", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_sanso"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "run",
            "cases/hydrostatic_2d.toml",
            "--backend",
            "cpu",
            "--until",
            "0.1",
            "--no-pictures",
            "--vtk",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for k in 0..3 {
        let f = std::fs::read(out.join(format!("vtk/{k:06}.vtu"))).unwrap();
        assert!(
            f.starts_with(b"<?xml") && f.ends_with(b"</VTKFile>\n"),
            "frame {k}"
        );
        let head = String::from_utf8_lossy(&f[..2000.min(f.len())]).to_string();
        for name in ["\"v\"", "\"rho\"", "\"p\"", "\"phase\"", "\"active\""] {
            assert!(head.contains(name), "frame {k} lacks {name}");
        }
    }
    let pvd = std::fs::read_to_string(out.join("frames.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 3, "{pvd}");
    assert!(pvd.contains("timestep=\"0.1\"") && pvd.contains("vtk/000002.vtu"));
}

/// `sanso fos` as a user runs it: a short search on the bundled infinite slope leaves fos.json
/// with the bracket and a run folder per trial; bad requests fail with one clear line.
#[test]
fn fos_brackets_a_factor_and_refuses_what_it_cannot_do() {
    let out = scratch("fos");
    let o = sanso(&[
        "fos",
        "cases/infinite_slope_2d.toml",
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
        "--until",
        "0.1",
        "--displacement",
        "0.0002",
        "--step",
        "0.5",
        "--tolerance",
        "0.2",
    ]);
    assert!(o.status.success(), "sanso fos failed: {}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("factor of safety"),
        "{}",
        text(&o.stdout)
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fos.json")).unwrap()).unwrap();
    assert_eq!(doc["status"], "bracketed");
    let (lo, hi) = (
        doc["bracket"][0].as_f64().unwrap(),
        doc["bracket"][1].as_f64().unwrap(),
    );
    assert!(lo < hi && hi / lo - 1.0 <= 0.2 + 1e-12, "bracket {lo} {hi}");
    for t in doc["trials"].as_array().unwrap() {
        let folder = out.join(t["folder"].as_str().unwrap());
        assert!(folder.join("run.json").exists(), "{}", folder.display());
    }

    let o = sanso(&["fos", "cases/hydrostatic_2d.toml", "--backend", "cpu"]);
    assert!(!o.status.success());
    assert!(
        text(&o.stderr).contains("no plastic soil"),
        "{}",
        text(&o.stderr)
    );
    let o = sanso(&[
        "fos",
        "cases/infinite_slope_2d.toml",
        "--backend",
        "cpu",
        "--zone",
        "0,0,1",
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o.stderr).contains("--zone needs 4 numbers"),
        "{}",
        text(&o.stderr)
    );
}

/// `sanso info` says what a frame's first step runs besides the others: in a coupled scene the
/// drag summed anew and the porosity made anew (`Pass::at_frame_start`,
/// `Pass::frame_start_only`); a water-only scene's first step is like the others.
#[test]
fn info_names_what_a_frames_first_step_runs() {
    let info = |case: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_sanso"))
            .args(["info", case])
            .current_dir(root())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o.stderr));
        text(&o.stdout)
    };
    let coupled = info("cases/levee_sudden_rise_2d.toml");
    let first = coupled
        .lines()
        .find(|l| l.contains("a frame's first step:"))
        .unwrap_or_else(|| panic!("no frame-first line in:\n{coupled}"));
    assert!(
        first.contains("drag in place of drag_from_sums")
            && first.contains("fluid_porosity as well, which only that step runs"),
        "{first}"
    );
    let water = info("cases/dam_break_2d.toml");
    assert!(!water.contains("a frame's first step:"), "{water}");
}

/// `sanso info case | head`: a reader that closes the pipe before the report is written ends
/// the command quietly (SIGPIPE's default on Unix), without a panic on stderr.
#[test]
fn info_into_a_closed_pipe_ends_quietly() {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_sanso"))
        .args(["info", "cases/levee_sudden_rise_2d.toml"])
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Closed before the child has parsed its case: its first write meets a closed pipe.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        out.status.success() || out.status.code().is_none(),
        "{:?}: {err}",
        out.status
    );
}

/// The μ(I) keys: all three together, on a plastic soil, μ2 above tan φ, I0 and d positive,
/// and none on a fluid; each refused with its key.
#[test]
fn bad_inertial_friction_keys_name_themselves() {
    let sand = |extra: &str| {
        edit(
            "[[bodies]]",
            &format!(
                "[materials.sand]\nphase = \"soil\"\ndensity = 1600.0\nyoung_modulus = 1e6\n\
                 poisson_ratio = 0.3\ntan_friction = 0.4\nporosity = 0.4\n\
                 hydraulic_conductivity = 1e-3\n{extra}\n\n[[bodies]]"
            ),
        )
    };
    let all = "tan_friction_limit = 0.6\ninertial_number_i0 = 0.3\ngrain_diameter = 0.001";
    let (path, out) = info_of("mu_i_ok", &sand(all));
    assert!(out.status.success(), "{}", text(&out.stderr));
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
    assert_case_error(
        "mu_i_missing",
        &sand("tan_friction_limit = 0.6\ninertial_number_i0 = 0.3"),
        "materials.sand.grain_diameter",
        &["together"],
    );
    assert_case_error(
        "mu_i_low",
        &sand(&all.replace("limit = 0.6", "limit = 0.3")),
        "materials.sand.tan_friction_limit",
        &["> tan φ"],
    );
    assert_case_error(
        "mu_i_i0",
        &sand(&all.replace("i0 = 0.3", "i0 = 0.0")),
        "materials.sand.inertial_number_i0",
        &["> 0"],
    );
    assert_case_error(
        "mu_i_d",
        &sand(&all.replace("diameter = 0.001", "diameter = -1.0")),
        "materials.sand.grain_diameter",
        &["> 0", "[m]"],
    );
    assert_case_error(
        "mu_i_elastic",
        &sand(&format!("{all}\nelastic = true")),
        "materials.sand.tan_friction_limit",
        &["elastic"],
    );
    assert_case_error(
        "mu_i_fluid",
        &edit(
            "sound_speed = 20.0",
            "sound_speed = 20.0\ngrain_diameter = 0.001",
        ),
        "materials.water.grain_diameter",
        &["soil key"],
    );
}

/// `sanso seepage` on the main job: the steady seepage and the landside slope's factor, then the
/// transient as the river rises 0.10 → 0.14 m over 10 s (the GeoStudio workflow: transient
/// seepage, the factor of safety over time): the factor starts above 1 and falls below it as
/// the seepage follows the rise. The control: the level held, the factor stays where it was.
/// Bad options are one clear line.
#[test]
fn seepage_reports_the_factor_falling_as_the_river_rises_and_refuses_bad_options() {
    let run = |tag: &str, levels: &str| -> Vec<serde_json::Value> {
        let out = scratch(tag);
        let o = sanso(&[
            "seepage",
            "cases/levee_saturated_2d.toml",
            "--cell",
            "0.01",
            "--slope",
            "0.625,1.4",
            "--transient",
            "40",
            "--levels",
            levels,
            "--dt",
            "2",
            "--every",
            "10",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(
            o.status.success(),
            "sanso seepage failed: {}",
            text(&o.stderr)
        );
        assert!(
            text(&o.stdout).contains("Bishop's F"),
            "{}",
            text(&o.stdout)
        );
        for f in ["seepage.json", "seepage_p.png", "seepage_transient.json"] {
            assert!(out.join(f).exists(), "{f} not written");
        }
        let doc: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("seepage_transient.json")).unwrap(),
        )
        .unwrap();
        doc.as_array().unwrap().clone()
    };
    let factor = |r: &serde_json::Value| r["factor"].as_f64().unwrap();
    let rise = run("seepage-rise", "0,0.1,10,0.14");
    let held = run("seepage-held", "0,0.1");
    let (first, last) = (factor(&rise[0]), factor(rise.last().unwrap()));
    eprintln!(
        "rise: F {first:.3} → {last:.3}; held: {:.3} → {:.3}",
        factor(&held[0]),
        factor(held.last().unwrap())
    );
    assert!(first > 1.0 && last < 1.0, "rise: F {first:.3} → {last:.3}");
    for r in &held {
        assert!((factor(r) - first).abs() < 0.01, "held: F {:.3}", factor(r));
    }
    // Bad options, and the sections: a 3-D case is solved section by section, so it needs the
    // section's y, inside its domain; a 2-D case has none.
    const MAIN: &str = "cases/levee_saturated_2d.toml";
    for (args, says) in [
        (vec![MAIN, "--slope", "0.6"], "--slope needs two numbers"),
        (vec![MAIN, "--toward", "2"], "--toward must be 1 or -1"),
        (
            vec![MAIN, "--transient", "10", "--levels", "0,0.1,5"],
            "--levels needs pairs",
        ),
        (vec![MAIN, "--cell", "0"], "cell size"),
        (vec!["cases/levee_3d.toml"], "give the section's y"),
        (
            vec!["cases/levee_3d.toml", "--y", "0.5"],
            "outside the domain's y range",
        ),
        (vec![MAIN, "--y", "0.1"], "leave out the section's y"),
    ] {
        let mut a = vec!["seepage"];
        a.extend(args.iter());
        let o = sanso(&a);
        assert!(!o.status.success(), "{args:?} accepted");
        assert!(
            text(&o.stderr).contains(says),
            "{args:?}: {}",
            text(&o.stderr)
        );
    }
    let o = sanso(&["seepage", "cases/dam_break_2d.toml"]);
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("no soil"), "{}", text(&o.stderr));
}

/// A river over the soil's top has no steady seepage on the grid (its flood would pond the far
/// side of the levee it overflows): `sanso seepage --level` over the crest, and a stage whose
/// reset starts over it, are one error line each, the stage's at load. The control: the same
/// stage starting at the crest and rising over it after (the bundled main job) loads, and the
/// seepage at the crest's level solves.
#[test]
fn a_steady_seepage_under_an_overflowing_river_is_refused() {
    const MAIN: &str = "cases/levee_saturated_2d.toml";
    let o = sanso(&["seepage", MAIN, "--level", "0.2", "--cell", "0.01"]);
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(
        err.contains("`reservoir.level`")
            && err.contains("the river at 0.2 m stands over the soil's top (0.15 m)"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let out = scratch("seepage-at-crest");
    let o = sanso(&[
        "seepage",
        MAIN,
        "--level",
        "0.15",
        "--cell",
        "0.01",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let main = std::fs::read_to_string(root().join(MAIN)).unwrap();
    let (_, info) = info_of("overflow-ok", &main);
    assert!(info.status.success(), "{}", text(&info.stderr));
    let from = "level = [[0.0, 0.15], [0.05, 0.2]]";
    assert_eq!(main.matches(from).count(), 1);
    assert_case_error(
        "overflow-reset",
        &main.replacen(from, "level = [[0.0, 0.2]]", 1),
        "stages[2].level",
        &["stands over the soil's top (0.15 m)", "at the crest"],
    );
}

/// The steady-seepage keys refuse what they cannot do, each with its key and reason: a soil body
/// that asks for `steady_seepage`, a case with no head for it, a first stage that asks for a
/// pore-water reset (the bodies start the first stage), a reset with no reservoir.
#[test]
fn bad_steady_seepage_keys_name_themselves() {
    let main = std::fs::read_to_string(root().join("cases/levee_saturated_2d.toml")).unwrap();
    let main_with = |from: &str, to: &str| {
        assert_eq!(main.matches(from).count(), 1, "{from:?}");
        main.replacen(from, to, 1)
    };
    assert_case_error(
        "seepage_on_soil",
        &main_with("\nk0 = 0.6 ", "\nsteady_seepage = true\nk0 = 0.6 "),
        "bodies[1].steady_seepage",
        &["water key"],
    );
    assert_case_error(
        "seepage_no_head",
        &edit(
            "max = [0.4, 0.3] }\n",
            "max = [0.4, 0.3] }\nsteady_seepage = true\n",
        ),
        "bodies[0].steady_seepage",
        &["needs a head"],
    );
    assert_case_error(
        "reset_first_stage",
        &main_with(
            "name = \"first level\"\n",
            "name = \"first level\"\npore_water = \"steady_seepage\"\n",
        ),
        "stages[0].pore_water",
        &["first stage", "steady_seepage = true"],
    );
    let staged = format!(
        "{BASE}\n[[stages]]\nname = \"a\"\nduration = 0.05\n\n[[stages]]\nname = \"b\"\n\
         pore_water = \"steady_seepage\"\nduration = 0.05\n"
    );
    assert_case_error(
        "reset_no_reservoir",
        &staged,
        "stages[1].pore_water",
        &["no [reservoir]"],
    );
}
