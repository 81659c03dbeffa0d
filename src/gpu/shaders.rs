//! WGSL sources and the small include step: a line `//#include NAME.wgsl` is replaced by
//! `shaders/shared/NAME.wgsl` (each shared file at most once per stage).

/// Shared WGSL, by file name.
pub const SHARED: &[(&str, &str)] = &[
    (
        "params.wgsl",
        include_str!("../../shaders/shared/params.wgsl"),
    ),
    (
        "kernel.wgsl",
        include_str!("../../shaders/shared/kernel.wgsl"),
    ),
    ("grid.wgsl", include_str!("../../shaders/shared/grid.wgsl")),
    (
        "neighbours.wgsl",
        include_str!("../../shaders/shared/neighbours.wgsl"),
    ),
    ("eos.wgsl", include_str!("../../shaders/shared/eos.wgsl")),
    (
        "dispatch.wgsl",
        include_str!("../../shaders/shared/dispatch.wgsl"),
    ),
    (
        "soil_material.wgsl",
        include_str!("../../shaders/shared/soil_material.wgsl"),
    ),
    ("soil.wgsl", include_str!("../../shaders/shared/soil.wgsl")),
];

/// Stage shaders, by stage name (= file stem in `shaders/`).
pub const STAGES: &[(&str, &str)] = &[
    (
        "frame_begin",
        include_str!("../../shaders/frame_begin.wgsl"),
    ),
    ("kick_drift", include_str!("../../shaders/kick_drift.wgsl")),
    ("grid_clear", include_str!("../../shaders/grid_clear.wgsl")),
    ("grid_count", include_str!("../../shaders/grid_count.wgsl")),
    (
        "grid_scan_blocks",
        include_str!("../../shaders/grid_scan_blocks.wgsl"),
    ),
    (
        "grid_scan_top",
        include_str!("../../shaders/grid_scan_top.wgsl"),
    ),
    (
        "grid_scan_apply",
        include_str!("../../shaders/grid_scan_apply.wgsl"),
    ),
    (
        "grid_scatter",
        include_str!("../../shaders/grid_scatter.wgsl"),
    ),
    (
        "grid_sort_cells",
        include_str!("../../shaders/grid_sort_cells.wgsl"),
    ),
    ("reorder", include_str!("../../shaders/reorder.wgsl")),
    (
        "fluid_porosity",
        include_str!("../../shaders/fluid_porosity.wgsl"),
    ),
    ("drag", include_str!("../../shaders/drag.wgsl")),
    (
        "fluid_density_gradient",
        include_str!("../../shaders/fluid_density_gradient.wgsl"),
    ),
    (
        "fluid_density",
        include_str!("../../shaders/fluid_density.wgsl"),
    ),
    (
        "fluid_pressure",
        include_str!("../../shaders/fluid_pressure.wgsl"),
    ),
    (
        "fluid_forces",
        include_str!("../../shaders/fluid_forces.wgsl"),
    ),
    (
        "reorder_soil",
        include_str!("../../shaders/reorder_soil.wgsl"),
    ),
    (
        "soil_stress",
        include_str!("../../shaders/soil_stress.wgsl"),
    ),
    ("soil_walls", include_str!("../../shaders/soil_walls.wgsl")),
    (
        "soil_forces",
        include_str!("../../shaders/soil_forces.wgsl"),
    ),
    ("kick", include_str!("../../shaders/kick.wgsl")),
    ("dt_reduce", include_str!("../../shaders/dt_reduce.wgsl")),
];

/// Test harnesses (not solver stages) that exercise shared WGSL functions against their CPU
/// twins, e.g. the soil constitutive update.
pub const TEST_SHADERS: &[(&str, &str)] = &[(
    "test_soil_constitutive",
    include_str!("../../shaders/tests/soil_constitutive.wgsl"),
)];

/// The full source of a stage with its includes expanded (shared files may include others).
pub fn compose(stage: &str) -> Result<String, String> {
    let src = STAGES
        .iter()
        .chain(TEST_SHADERS.iter())
        .find(|(n, _)| *n == stage)
        .map(|(_, s)| *s)
        .ok_or_else(|| format!("no shader stage {stage:?}"))?;
    let mut out = String::new();
    let mut included: Vec<&str> = vec![];
    expand(stage, src, &mut included, &mut out)?;
    Ok(out)
}

fn expand(
    stage: &str,
    src: &str,
    included: &mut Vec<&'static str>,
    out: &mut String,
) -> Result<(), String> {
    for line in src.lines() {
        if let Some(name) = line.trim().strip_prefix("//#include ") {
            let name = name.trim();
            if included.contains(&name) {
                continue;
            }
            let &(key, body) = SHARED
                .iter()
                .find(|(n, _)| *n == name)
                .ok_or_else(|| format!("{stage}.wgsl includes unknown {name:?}"))?;
            included.push(key);
            out.push_str(&format!("// ---- begin {name}\n"));
            expand(stage, body, included, out)?;
            out.push_str(&format!("// ---- end {name}\n"));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    Ok(())
}

/// Parse and validate a composed stage with naga (what `cargo test` runs on every stage).
pub fn validate(stage: &str) -> Result<naga::Module, String> {
    let src = compose(stage)?;
    let module = naga::front::wgsl::parse_str(&src)
        .map_err(|e| format!("{stage}.wgsl: {}", e.emit_to_string(&src)))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .map_err(|e| format!("{stage}.wgsl: {}", e.emit_to_string(&src)))?;
    Ok(module)
}
