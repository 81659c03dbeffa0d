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
    (
        "wall_neighbours.wgsl",
        include_str!("../../shaders/shared/wall_neighbours.wgsl"),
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
    (
        "moments.wgsl",
        include_str!("../../shaders/shared/moments.wgsl"),
    ),
    ("drag.wgsl", include_str!("../../shaders/shared/drag.wgsl")),
    (
        "drag_gather.wgsl",
        include_str!("../../shaders/shared/drag_gather.wgsl"),
    ),
    (
        "drag_loop_bindings.wgsl",
        include_str!("../../shaders/shared/drag_loop_bindings.wgsl"),
    ),
    (
        "drag_gather_none.wgsl",
        include_str!("../../shaders/shared/drag_gather_none.wgsl"),
    ),
    (
        "soil_walls_gather.wgsl",
        include_str!("../../shaders/shared/soil_walls_gather.wgsl"),
    ),
    (
        "soil_walls_gather_none.wgsl",
        include_str!("../../shaders/shared/soil_walls_gather_none.wgsl"),
    ),
    (
        "fluid_density_loop.wgsl",
        include_str!("../../shaders/shared/fluid_density_loop.wgsl"),
    ),
    (
        "fluid_force_loop.wgsl",
        include_str!("../../shaders/shared/fluid_force_loop.wgsl"),
    ),
    (
        "soil_force_loop.wgsl",
        include_str!("../../shaders/shared/soil_force_loop.wgsl"),
    ),
    (
        "porosity.wgsl",
        include_str!("../../shaders/shared/porosity.wgsl"),
    ),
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
        "drag_from_sums",
        include_str!("../../shaders/drag_from_sums.wgsl"),
    ),
    (
        "fluid_density",
        include_str!("../../shaders/fluid_density.wgsl"),
    ),
    (
        "fluid_density_soil_walls",
        include_str!("../../shaders/fluid_density_soil_walls.wgsl"),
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
        "fluid_forces_drag",
        include_str!("../../shaders/fluid_forces_drag.wgsl"),
    ),
    (
        "reorder_soil",
        include_str!("../../shaders/reorder_soil.wgsl"),
    ),
    (
        "reorder_fluid",
        include_str!("../../shaders/reorder_fluid.wgsl"),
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
    (
        "soil_forces_drag",
        include_str!("../../shaders/soil_forces_drag.wgsl"),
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
    validate_source(stage, &compose(stage)?)
}

/// The storage bindings of a composed stage that hold vec4 particle arrays (what
/// [`split_arrays`] can split).
pub fn vec4_bindings(src: &str) -> Vec<u32> {
    src.lines()
        .filter(|l| l.contains("var<storage") && l.contains("array<vec4<f32>>"))
        .filter_map(|l| {
            let b = l.split("@binding(").nth(1)?;
            b.split(')').next()?.parse().ok()
        })
        .collect()
}

/// Parse and validate a stage's (possibly rewritten) source with naga.
pub fn validate_source(stage: &str, src: &str) -> Result<naga::Module, String> {
    let src = src.to_string();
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

/// Offset of the second binding of a split particle array: binding B's upper part is B + 16.
pub const SPLIT_BINDING_OFFSET: u32 = 16;

/// Rewrite a composed stage so that the vec4 particle arrays bound at `bindings` are split over
/// two storage bindings: particles [0, split_at) in the declared one, the rest in a second at
/// binding + [`SPLIT_BINDING_OFFSET`] (for adapters whose largest storage binding holds fewer
/// than N vec4s: 128 MiB is 8.4·10⁶ particles). Every access `NAME[k]` becomes `NAME_at(k)`, a
/// write `NAME[k] = v;` becomes `NAME_put(k, v);` and a component write `NAME[k].w = v;` a read,
/// modify and put. The shaders themselves stay plain arrays: unsplit runs compile them as
/// written.
pub fn split_arrays(src: &str, bindings: &[u32], split_at: u32) -> Result<String, String> {
    let mut out = src.to_string();
    let mut helpers = format!("const SPLIT_AT: u32 = {split_at}u;\n");
    for &b in bindings {
        let tag = format!("@binding({b}) var<storage, ");
        let at = out
            .find(&tag)
            .ok_or_else(|| format!("no binding {b} to split"))?;
        let line_end = at + out[at..].find('\n').unwrap_or(out.len() - at);
        let decl = out[at..line_end].to_string();
        let access = decl[tag.len()..]
            .split('>')
            .next()
            .unwrap_or("")
            .trim()
            .to_string();
        let name = decl[tag.len()..]
            .split('>')
            .nth(1)
            .and_then(|r| r.split(':').next())
            .map(|n| n.trim().to_string())
            .ok_or_else(|| format!("binding {b}: unreadable declaration {decl:?}"))?;
        if !decl.contains("array<vec4<f32>>") {
            return Err(format!("binding {b} ({name}) is not an array<vec4<f32>>"));
        }
        let hi = format!(
            "\n@group(0) @binding({}) var<storage, {access}> {name}_hi: array<vec4<f32>>;",
            b + SPLIT_BINDING_OFFSET
        );
        out.insert_str(line_end, &hi);
        helpers.push_str(&format!(
            "fn {name}_at(k: u32) -> vec4<f32> {{ if k < SPLIT_AT {{ return {name}[k]; }} return {name}_hi[k - SPLIT_AT]; }}\n"
        ));
        if access == "read_write" {
            helpers.push_str(&format!(
                "fn {name}_put(k: u32, v: vec4<f32>) {{ if k < SPLIT_AT {{ {name}[k] = v; }} else {{ {name}_hi[k - SPLIT_AT] = v; }} }}\n"
            ));
        }
        out = rewrite_accesses(&out, &name)?;
    }
    out.push_str("// ---- split particle arrays\n");
    out.push_str(&helpers);
    Ok(out)
}

/// Whether byte `i` of `s` starts the identifier `name` followed by `[`.
fn access_at(s: &str, i: usize, name: &str) -> bool {
    let bytes = s.as_bytes();
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    s[i..].starts_with(name)
        && bytes.get(i + name.len()) == Some(&b'[')
        && (i == 0 || !(ident(bytes[i - 1]) || bytes[i - 1] == b'.'))
}

/// The index of the `]` matching the `[` at `open`.
fn matching_bracket(s: &str, open: usize) -> Result<usize, String> {
    let mut depth = 0;
    for (k, c) in s[open..].char_indices() {
        match c {
            '[' => depth += 1,
            ']' => {
                depth -= 1;
                if depth == 0 {
                    return Ok(open + k);
                }
            }
            _ => {}
        }
    }
    Err(format!("unbalanced [ at byte {open}"))
}

fn rewrite_accesses(src: &str, name: &str) -> Result<String, String> {
    // Writes first, statement by statement (each on its own line in these shaders).
    let mut lines = vec![];
    for line in src.lines() {
        lines.push(rewrite_write(line, name)?);
    }
    let s = lines.join("\n") + "\n";
    // Then every remaining read.
    let mut out = String::with_capacity(s.len());
    let mut i = 0;
    while i < s.len() {
        if access_at(&s, i, name) {
            let open = i + name.len();
            let close = matching_bracket(&s, open)?;
            let index = rewrite_accesses_inline(&s[open + 1..close], name)?;
            out.push_str(&format!("{name}_at({index})"));
            i = close + 1;
        } else {
            let c = s[i..].chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
        }
    }
    Ok(out)
}

/// Reads inside an index expression (e.g. `pos[sorted[pos_index]]`).
fn rewrite_accesses_inline(s: &str, name: &str) -> Result<String, String> {
    let r = rewrite_accesses(s, name)?;
    Ok(r.trim_end_matches('\n').to_string())
}

/// `NAME[k] = v;` → `NAME_put(k, v);`, `NAME[k].c = v;` → read, modify, put. Other lines as they
/// are.
fn rewrite_write(line: &str, name: &str) -> Result<String, String> {
    let mut i = 0;
    while i < line.len() {
        if access_at(line, i, name) {
            let open = i + name.len();
            let close = matching_bracket(line, open)?;
            let rest = &line[close + 1..];
            let (component, after) = match rest.strip_prefix('.') {
                Some(r) => {
                    let n = r.chars().take_while(|c| "xyzw".contains(*c)).count();
                    (Some(&r[..n]), &r[n..])
                }
                None => (None, rest),
            };
            let after_trim = after.trim_start();
            let is_assign = after_trim.starts_with('=') && !after_trim.starts_with("==");
            if !is_assign {
                i = close + 1;
                continue;
            }
            if after_trim.starts_with("+=") || after_trim.starts_with("-=") {
                return Err(format!("compound write to {name} is not supported: {line}"));
            }
            let rhs_and_tail = &after_trim[1..];
            let semi = rhs_and_tail
                .find(';')
                .ok_or_else(|| format!("write to {name} without ';': {line}"))?;
            let rhs = rhs_and_tail[..semi].trim();
            let tail = &rhs_and_tail[semi + 1..];
            let index = &line[open + 1..close];
            let head = &line[..i];
            let stmt = match component {
                None => format!("{name}_put({index}, {rhs});"),
                Some(c) => format!(
                    "{{ var split_tmp = {name}_at({index}); split_tmp.{c} = {rhs}; {name}_put({index}, split_tmp); }}"
                ),
            };
            // The rest of the line may hold another statement (`... ; return; }`).
            let tail = rewrite_write(tail, name)?;
            return Ok(format!("{head}{stmt}{tail}"));
        }
        let c = line[i..].chars().next().unwrap();
        i += c.len_utf8();
    }
    Ok(line.to_string())
}
