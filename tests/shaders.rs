//! Every WGSL stage parses and validates with naga (so a shader error fails CI even where no
//! adapter runs), and the shared structs match their Rust mirrors byte for byte.

use sanso::gpu::shaders::{validate, STAGES, TEST_SHADERS};
use sanso::model::{Clock, MaterialParams, SimParams};

#[test]
fn every_stage_validates_with_naga() {
    let mut failures = vec![];
    for (name, _) in STAGES.iter().chain(TEST_SHADERS) {
        if let Err(e) = validate(name) {
            failures.push(e);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// With every vec4 particle array split over two bindings (adapters with small bindings), each
/// stage still validates, and the rewrite left no plain access behind.
#[test]
fn every_stage_validates_with_its_particle_arrays_split() {
    use sanso::gpu::shaders::{compose, split_arrays, validate_source, vec4_bindings};
    let mut failures = vec![];
    for (name, _) in STAGES {
        let src = compose(name).unwrap();
        let bindings = vec4_bindings(&src);
        match split_arrays(&src, &bindings, 1000) {
            Ok(split) => {
                if let Err(e) = validate_source(name, &split) {
                    failures.push(e);
                }
                if !bindings.is_empty() {
                    assert!(split.contains("_at("), "{name}: nothing rewritten");
                }
            }
            Err(e) => failures.push(format!("{name}: {e}")),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn every_pass_has_a_shader() {
    for p in sanso::effects::Pass::ALL {
        assert!(
            STAGES.iter().any(|(n, _)| *n == p.name()),
            "no shaders/{}.wgsl",
            p.name()
        );
    }
    assert_eq!(
        STAGES.len(),
        sanso::effects::Pass::ALL.len(),
        "a shader without a pass"
    );
}

/// Offsets of a WGSL struct's members as naga lays them out.
fn wgsl_layout(module: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    for (h, ty) in module.types.iter() {
        if ty.name.as_deref() == Some(name) {
            if let naga::TypeInner::Struct { members, span } = &ty.inner {
                let _ = h;
                return (
                    *span,
                    members
                        .iter()
                        .map(|m| (m.name.clone().unwrap(), m.offset))
                        .collect(),
                );
            }
        }
    }
    panic!("struct {name} not found");
}

#[test]
fn shared_structs_match_rust_layouts() {
    let module = validate("fluid_forces").unwrap();
    let (size, m) = wgsl_layout(&module, "Params");
    assert_eq!(
        size as usize,
        std::mem::size_of::<SimParams>(),
        "Params size"
    );
    let off = |n: &str| {
        m.iter()
            .find(|(k, _)| k == n)
            .unwrap_or_else(|| panic!("no member {n}"))
            .1 as usize
    };
    assert_eq!(off("gravity"), std::mem::offset_of!(SimParams, gravity));
    assert_eq!(off("grid_dims"), std::mem::offset_of!(SimParams, grid_dims));
    assert_eq!(off("groups"), std::mem::offset_of!(SimParams, groups));
    assert_eq!(
        off("n_particles"),
        std::mem::offset_of!(SimParams, n_particles)
    );
    assert_eq!(off("wall_slip"), std::mem::offset_of!(SimParams, wall_slip));
    assert_eq!(off("h"), std::mem::offset_of!(SimParams, h));
    assert_eq!(off("inv_h"), std::mem::offset_of!(SimParams, inv_h));
    assert_eq!(
        off("kernel_sigma"),
        std::mem::offset_of!(SimParams, kernel_sigma)
    );
    assert_eq!(off("cfl"), std::mem::offset_of!(SimParams, cfl));
    assert_eq!(
        off("particle_volume"),
        std::mem::offset_of!(SimParams, particle_volume)
    );
    assert_eq!(
        off("speed_limit"),
        std::mem::offset_of!(SimParams, speed_limit)
    );
    assert_eq!(off("dt_max"), std::mem::offset_of!(SimParams, dt_max));
    assert_eq!(off("materials"), std::mem::offset_of!(SimParams, materials));
    let (msize, mm) = wgsl_layout(&module, "Material");
    assert_eq!(msize as usize, std::mem::size_of::<MaterialParams>());
    let moff = |n: &str| mm.iter().find(|(k, _)| k == n).unwrap().1 as usize;
    assert_eq!(moff("tait_b"), std::mem::offset_of!(MaterialParams, tait_b));
    assert_eq!(moff("phase"), std::mem::offset_of!(MaterialParams, phase));
    assert_eq!(moff("eos"), std::mem::offset_of!(MaterialParams, eos));
    let soil = validate("test_soil_constitutive").unwrap();
    let (ssize, sm) = wgsl_layout(&soil, "SoilMaterial");
    assert_eq!(
        ssize as usize,
        std::mem::size_of::<sanso::model::SoilMaterialParams>()
    );
    let soff = |n: &str| sm.iter().find(|(k, _)| k == n).unwrap().1 as usize;
    assert_eq!(
        soff("alpha_psi"),
        std::mem::offset_of!(sanso::model::SoilMaterialParams, alpha_psi)
    );
    assert_eq!(
        soff("elastic_only"),
        std::mem::offset_of!(sanso::model::SoilMaterialParams, elastic_only)
    );
    let (csize, cm) = wgsl_layout(&module, "Clock");
    assert_eq!(csize as usize, std::mem::size_of::<Clock>());
    let coff = |n: &str| cm.iter().find(|(k, _)| k == n).unwrap().1 as usize;
    assert_eq!(coff("frame_end"), std::mem::offset_of!(Clock, frame_end));
    assert_eq!(coff("step"), std::mem::offset_of!(Clock, step));
    assert_eq!(coff("bad_id"), std::mem::offset_of!(Clock, bad_id));
    assert_eq!(coff("bad_step"), std::mem::offset_of!(Clock, bad_step));
    assert_eq!(
        coff("bad_elapsed"),
        std::mem::offset_of!(Clock, bad_elapsed)
    );
}

/// A naga type as WGSL writes it (`array<vec4<f32>>`, `array<u32, 12>`, a struct's name).
fn wgsl_type(module: &naga::Module, ty: naga::Handle<naga::Type>) -> String {
    use naga::{ArraySize, ScalarKind, TypeInner};
    let scalar = |s: naga::Scalar| {
        let k = match s.kind {
            ScalarKind::Float => "f",
            ScalarKind::Uint => "u",
            ScalarKind::Sint => "i",
            ScalarKind::Bool => return "bool".to_string(),
            _ => "?",
        };
        format!("{k}{}", s.width * 8)
    };
    let t = &module.types[ty];
    match &t.inner {
        TypeInner::Scalar(s) => scalar(*s),
        TypeInner::Atomic(s) => format!("atomic<{}>", scalar(*s)),
        TypeInner::Vector { size, scalar: s } => format!("vec{}<{}>", *size as u8, scalar(*s)),
        TypeInner::Array { base, size, .. } => match size {
            ArraySize::Constant(n) => format!("array<{}, {n}>", wgsl_type(module, *base)),
            _ => format!("array<{}>", wgsl_type(module, *base)),
        },
        TypeInner::Struct { .. } => t.name.clone().unwrap_or_default(),
        other => format!("{other:?}"),
    }
}

/// Every stage's `@binding` declarations, reflected with naga, are the stage table's
/// (src/gpu/stages.rs): the same count, and binding k + 1 of the table's k-th buffer with its
/// name, element type and access. The engine builds its bind groups from the table, so a
/// swapped, missing or mistyped binding fails here, without an adapter.
#[test]
fn every_stage_binds_what_the_stage_table_declares() {
    use sanso::gpu::shaders::compose;
    use sanso::gpu::stages::{stage_decl, Access};
    let mut failures = vec![];
    for pass in sanso::effects::Pass::ALL {
        let name = pass.name();
        let src = compose(name).unwrap();
        let module = naga::front::wgsl::parse_str(&src).unwrap();
        let mut declared: Vec<(u32, String, String, Option<Access>)> = module
            .global_variables
            .iter()
            .filter_map(|(_, v)| {
                let b = v.binding.as_ref()?;
                assert_eq!(b.group, 0, "{name}: a binding outside group 0");
                let access = match v.space {
                    naga::AddressSpace::Storage { access } => {
                        Some(if access.contains(naga::StorageAccess::STORE) {
                            Access::ReadWrite
                        } else {
                            Access::Read
                        })
                    }
                    _ => None,
                };
                let var = v.name.clone().unwrap_or_default();
                Some((b.binding, var, wgsl_type(&module, v.ty), access))
            })
            .collect();
        declared.sort_by_key(|d| d.0);
        // Binding 0: the uniform Params every stage reads.
        match declared.first() {
            Some((0, _, ty, None)) if ty == "Params" => {
                declared.remove(0);
            }
            other => failures.push(format!(
                "{name}: binding 0 is {other:?}, not the uniform Params"
            )),
        }
        let decl = stage_decl(pass);
        if declared.len() != decl.bindings.len() {
            failures.push(format!(
                "{name}: the shader declares {} storage bindings, the table {}",
                declared.len(),
                decl.bindings.len()
            ));
        }
        for (k, ((binding, var, ty, access), (buf, want))) in
            declared.iter().zip(decl.bindings).enumerate()
        {
            let at = format!("{name} @binding({binding}) {var}: {ty}");
            if *binding != k as u32 + 1 {
                failures.push(format!(
                    "{at}: the table's buffer {} is binding {}",
                    k + 1,
                    k + 1
                ));
            }
            if buf.wgsl_name().is_some_and(|n| n != var) {
                failures.push(format!("{at}: the table binds {buf:?} there"));
            }
            if !buf.wgsl_types().contains(&ty.as_str()) {
                failures.push(format!("{at}: {buf:?} is {:?}", buf.wgsl_types()));
            }
            if *access != Some(*want) {
                failures.push(format!(
                    "{at}: accessed {access:?}, the table says {want:?}"
                ));
            }
        }
        for e in decl.entries {
            if !module.entry_points.iter().any(|ep| ep.name == *e) {
                failures.push(format!("{name}: no entry point {e}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The buffer a `check::compare_stage` field name compares: its leading identifier; the
/// increments Δσ_yz, Δσ_zx, Δε_p and Δρ are components of `stress_b`.
fn compared_buffer(field: &str) -> String {
    let f = field.trim_start_matches('Δ');
    if f.starts_with('σ') || f.starts_with('ε') || f.starts_with('ρ') {
        return "stress_b".into();
    }
    f.chars()
        .take_while(|c| c.is_ascii_lowercase() || *c == '_')
        .collect()
}

/// What each stage writes but the GPU = CPU comparison leaves out, and why.
const NOT_COMPARED: &[(&str, &str, &str)] = &[
    (
        "frame_begin",
        "args",
        "the indirect dispatch sizes: a wrong one shows in every later stage",
    ),
    (
        "dt_reduce",
        "args",
        "the indirect dispatch sizes: a wrong one shows in every later stage",
    ),
    ("kick_drift", "clock", READS_DT),
    ("fluid_density", "clock", READS_DT),
    ("fluid_pressure", "clock", READS_DT),
    ("soil_stress", "clock", READS_DT),
    ("drag", "clock", READS_DT),
    ("drag_from_sums", "clock", READS_DT),
    ("fluid_forces_drag", "clock", READS_DT),
    ("soil_forces_drag", "clock", READS_DT),
    (
        "reorder_soil",
        "acc_eff",
        "scratch for the accelerations' gather: spent by the first kick, written anew by the force loops for every particle the second kick moves",
    ),
];
const READS_DT: &str = "reads clock.dt only: Clock holds an atomic, so WGSL binds it read_write";

/// `check::compare_stage` and the stage table agree: every field the comparison checks is a
/// buffer the stage writes, and every buffer a stage writes is compared (or listed in
/// NOT_COMPARED with the reason), so a new output of a stage cannot go unchecked.
#[test]
fn the_gpu_cpu_comparison_covers_what_each_stage_writes() {
    use sanso::engine::Engine;
    use sanso::gpu::stages::{stage_decl, Access};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/levee_dry_air_2d.toml");
    let text = std::fs::read_to_string(&path).unwrap().replacen(
        "\nspacing = 0.01 ",
        "\nspacing = 0.02 ",
        1,
    );
    let case = sanso::case::parse_case(&text, &path).unwrap();
    let scene = sanso::case::build_scene(&case, &path).unwrap();
    let mut cpu = sanso::cpu::CpuEngine::<f32>::new(&scene);
    // A few steps, so that every field (the Kahan compensation among them) is non-zero.
    sanso::check::warm_up(&mut cpu, &scene, 3).unwrap();
    let s = cpu.snapshot().unwrap();
    let mut problems = vec![];
    for pass in sanso::effects::Pass::ALL {
        let name = pass.name();
        let compared: Vec<String> = sanso::check::compare_stage(pass, &s, &s, &s, false)
            .iter()
            .map(|d| compared_buffer(d.field))
            .collect();
        let written: Vec<&str> = stage_decl(pass)
            .bindings
            .iter()
            .filter(|(_, a)| *a == Access::ReadWrite)
            .filter_map(|(b, _)| b.wgsl_name())
            .collect();
        for c in &compared {
            if !written.contains(&c.as_str()) {
                problems.push(format!("{name}: compares {c:?}, which it does not write"));
            }
        }
        for w in &written {
            let exempt = NOT_COMPARED.iter().any(|(p, b, _)| *p == name && b == w);
            if !compared.iter().any(|c| c == w) && !exempt {
                problems.push(format!("{name}: writes {w:?}, which no comparison checks"));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The roofline's arithmetic count (`sanso::roofline::module_ops`) against a count by hand, on
/// a stage-shaped module: a neighbour loop four deep, a vector difference, a dot, a square root,
/// a called kernel and a compound sum, and integer loop counters that are not f32 work.
#[test]
fn the_roofline_counts_f32_operations_as_written() {
    let src = r#"
@group(0) @binding(0) var<storage, read_write> out: array<vec4<f32>>;
fn w(q: f32) -> f32 { return q * q * (1.0 - q); }
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    var s = vec3<f32>(0.0);
    let x = out[gid.x].xyz * 2.0;
    for (var oz = -1; oz <= 1; oz++) {
        for (var oy = -1; oy <= 1; oy++) {
            for (var part = 0u; part < 2u; part++) {
                for (var j = 0u; j < 8u; j++) {
                    let r = x - out[j].xyz;
                    let r2 = dot(r, r);
                    s += r * w(sqrt(r2));
                }
            }
        }
    }
    out[gid.x] = vec4<f32>(s, 0.0);
}
"#;
    let module = naga::front::wgsl::parse_str(src).unwrap();
    let ops = sanso::roofline::module_ops(&module).unwrap();
    // Per pair: r 3, dot 2·3 − 1 = 5, sqrt 1, w's three, r × w 3, s + … 3.
    // Per particle: x 3.
    assert_eq!(
        ops,
        sanso::roofline::ShaderOps {
            per_particle: 3,
            per_pair: 18
        }
    );
}

/// Every stage that walks neighbours does f32 work in its neighbour loop, and no other stage
/// has one: the roofline's split of each stage's arithmetic finds the loop the stages share.
#[test]
fn the_roofline_finds_each_stage_s_neighbour_loop() {
    for pass in sanso::effects::Pass::ALL {
        let ops = sanso::roofline::shader_ops(pass.name()).unwrap();
        assert_eq!(
            ops.per_pair > 0,
            pass.walks_neighbours(),
            "{}: {ops:?}",
            pass.name()
        );
    }
}

/// A water-only or dry-soil scene's stages bind at most 11 storage buffers each (the density
/// loop's: its wall threads write the walls' pressure and trim their rows to the cells with
/// fluid, and in coupled scenes its threads write the porosity and saturation they sum, three
/// more than WebGPU's default `maxStorageBuffersPerShaderStage` of 8, for two walks of the
/// neighbours less each coupled step, one less each water-only step); a coupled scene's at
/// most 14 (the force loops that gather the drag and keep its sums for the next step's first
/// drag, for one walk less each step). GL's 16 and lavapipe's 32 hold both, and the engine asks
/// for the adapter's own limits. Unsplit particle
/// arrays: the split layout asks for more and says so (`gpu::split_storage_buffers`).
#[test]
fn every_stage_of_an_uncoupled_scene_binds_at_most_eleven_storage_buffers() {
    for (file, most) in [
        ("dam_break_2d.toml", 11),
        ("dam_break_3d.toml", 11),
        ("column_collapse_2d.toml", 11),
        ("levee_sudden_rise_2d.toml", 14),
        ("levee_dry_air_2d.toml", 14),
    ] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("cases")
            .join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        let case = sanso::case::parse_case(&text, &path).unwrap();
        let scene = sanso::case::build_scene(&case, &path).unwrap();
        for pass in sanso::effects::step_passes(&scene) {
            let n = sanso::gpu::stages::stage_decl(pass).bindings.len();
            assert!(
                n <= most,
                "{file}: {} binds {n} storage buffers",
                pass.name()
            );
        }
    }
}
