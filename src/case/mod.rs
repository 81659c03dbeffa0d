//! Case files: parsing, validation and the scene they describe.
//!
//! A bad case gives a [`CaseError`] naming the file, the key and the reason; nothing here panics
//! on user input.

pub mod geometry;
pub mod schema;

pub use geometry::{build_scene, Scene};
pub use schema::*;

use std::path::{Path, PathBuf};

/// A problem with a case file: which file, which key (dotted path), and why.
#[derive(Debug, thiserror::Error)]
#[error("{}: `{key}`: {reason}", file.display())]
pub struct CaseError {
    pub file: PathBuf,
    pub key: String,
    pub reason: String,
}

impl CaseError {
    pub fn new(file: &Path, key: impl Into<String>, reason: impl Into<String>) -> Self {
        CaseError {
            file: file.to_path_buf(),
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Read and validate a case file.
pub fn load_case(path: &Path) -> Result<CaseFile, CaseError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CaseError::new(path, "(file)", format!("cannot read the case file: {e}")))?;
    parse_case(&text, path)
}

/// Parse and validate case text; `path` only names the source in errors.
pub fn parse_case(text: &str, path: &Path) -> Result<CaseFile, CaseError> {
    let de = toml::Deserializer::new(text);
    let case: CaseFile = serde_path_to_error::deserialize(de).map_err(|e| {
        let mut key = e.path().to_string();
        let inner = e.into_inner();
        // TOML syntax messages span several lines: keep the error on one.
        let mut reason = inner.message().trim().replace('\n', ": ");
        let mut at = Some("line");
        // "missing field `end_time`" at `simulation`: name the missing key itself.
        if let Some(field) = reason
            .strip_prefix("missing field `")
            .and_then(|r| r.strip_suffix('`'))
        {
            let top = key == ".";
            at = if top {
                None
            } else {
                Some("in the table at line")
            };
            key = if top {
                field.to_string()
            } else {
                format!("{key}.{field}")
            };
            reason = if top {
                "required table is missing"
            } else {
                "required key is missing"
            }
            .into();
        }
        if let (Some(span), Some(at)) = (inner.span(), at) {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            reason = format!("{reason} ({at} {line})");
        }
        CaseError::new(
            path,
            if key == "." {
                "(top level)".into()
            } else {
                key
            },
            reason,
        )
    })?;
    let mut case = case;
    expand_slopes(&mut case, path)?;
    validate(&case, path)?;
    Ok(case)
}

/// Replace each body's `slope` by the polygon it describes.
// Negated comparisons on purpose: a NaN is refused too.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn expand_slopes(case: &mut CaseFile, f: &Path) -> Result<(), CaseError> {
    let dim = case.simulation.dim as usize;
    let (dmin, dmax) = (case.domain.min.clone(), case.domain.max.clone());
    if !(dim == 2 || dim == 3) || dmin.len() != dim || dmax.len() != dim {
        return Ok(()); // validation reports it
    }
    for (i, b) in case.bodies.iter_mut().enumerate() {
        let Some(sl) = &b.slope else { continue };
        let k = |x: &str| format!("bodies[{i}].slope.{x}");
        if b.polygon.is_some() || b.box_shape.is_some() || b.circle.is_some() {
            return Err(CaseError::new(
                f,
                format!("bodies[{i}]"),
                "give one shape: `box`, `polygon`, `circle` or `slope`",
            ));
        }
        if !(sl.angle > 0.0 && sl.angle < 90.0) {
            return Err(CaseError::new(
                f,
                k("angle"),
                format!("must lie in (0°, 90°), got {}", sl.angle),
            ));
        }
        if !(sl.height > 0.0 && sl.height.is_finite()) {
            return Err(CaseError::new(
                f,
                k("height"),
                format!("must be a finite number > 0 [m], got {}", sl.height),
            ));
        }
        let base = sl.base.unwrap_or(dmin[dim - 1]);
        let crest = sl.toe - sl.height / sl.angle.to_radians().tan();
        if !(crest > dmin[0] && sl.toe <= dmax[0] && base.is_finite()) {
            return Err(CaseError::new(
                f,
                k("toe"),
                format!(
                    "the slope runs from its crest at x = {crest:.4} to its toe at x = {}: both must lie inside the domain's x range [{}, {}]",
                    sl.toe, dmin[0], dmax[0]
                ),
            ));
        }
        let x0 = dmin[0];
        b.polygon = Some(vec![
            vec![x0, base],
            vec![sl.toe, base],
            vec![crest, base + sl.height],
            vec![x0, base + sl.height],
        ]);
    }
    Ok(())
}

/// The friction angle φ [rad] of a soil material (from `friction_angle` or `tan_friction`).
pub fn soil_friction_angle(m: &Material) -> f64 {
    match (m.friction_angle, m.tan_friction) {
        (Some(deg), _) => deg.to_radians(),
        (None, Some(t)) => t.atan(),
        (None, None) => 0.0,
    }
}

// Negated comparisons on purpose: a NaN is refused too.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn validate_soil(f: &Path, name: &str, m: &Material) -> Result<(), CaseError> {
    let k = |x: &str| format!("materials.{name}.{x}");
    validate_soil_stiffness(f, &k, m)?;
    let phi_deg = validated_friction_angle(f, &k, m)?;
    validate_soil_strength(f, &k, m, phi_deg)?;
    validate_soil_pores(f, &k, m)
}

/// A soil's elasticity: E and ν, and no sound speed of its own.
fn validate_soil_stiffness(
    f: &Path,
    k: &dyn Fn(&str) -> String,
    m: &Material,
) -> Result<(), CaseError> {
    if m.sound_speed.is_some() {
        return Err(CaseError::new(
            f,
            k("sound_speed"),
            "a soil's signal speed follows from E, ν and the density, √((K + 4G/3)/ρ): remove the key",
        ));
    }
    let e = m.young_modulus.ok_or_else(|| {
        CaseError::new(f, k("young_modulus"), "a soil needs Young's modulus E [Pa]")
    })?;
    if !(e.is_finite() && e > 0.0) {
        return Err(CaseError::new(
            f,
            k("young_modulus"),
            format!("must be a finite number > 0 [Pa], got {e}"),
        ));
    }
    let nu = m.poisson_ratio.ok_or_else(|| {
        CaseError::new(f, k("poisson_ratio"), "a soil needs Poisson's ratio ν [-]")
    })?;
    if !(nu > -1.0 && nu < 0.5) {
        return Err(CaseError::new(
            f,
            k("poisson_ratio"),
            format!("must lie in (−1, 0.5) (0.5 is incompressible, which an explicit solver cannot step), got {nu}"),
        ));
    }
    Ok(())
}

/// A soil's friction angle φ [°], from `friction_angle` or `tan_friction` (0 for an elastic
/// soil that gives neither).
fn validated_friction_angle(
    f: &Path,
    k: &dyn Fn(&str) -> String,
    m: &Material,
) -> Result<f64, CaseError> {
    let phi_deg =
        match (m.friction_angle, m.tan_friction) {
            (Some(_), Some(_)) => {
                return Err(CaseError::new(
                    f,
                    k("tan_friction"),
                    "give either friction_angle [°] or tan_friction, not both",
                ))
            }
            (Some(d), None) => {
                if !(0.0..90.0).contains(&d) {
                    return Err(CaseError::new(
                        f,
                        k("friction_angle"),
                        format!("must lie in [0°, 90°), got {d}"),
                    ));
                }
                d
            }
            (None, Some(t)) => {
                if !(t >= 0.0 && t.is_finite()) {
                    return Err(CaseError::new(
                        f,
                        k("tan_friction"),
                        format!("must be a finite number ≥ 0 (φ in [0°, 90°)), got {t}"),
                    ));
                }
                t.atan().to_degrees()
            }
            (None, None) if m.elastic => 0.0,
            (None, None) => return Err(CaseError::new(
                f,
                k("friction_angle"),
                "a plastic soil needs friction_angle [°] or tan_friction (or set elastic = true)",
            )),
        };
    Ok(phi_deg)
}

/// The μ(I) keys of a soil: all three or none, on a plastic soil, μ2 > tan φ, I0 and d > 0.
fn validate_inertial_friction(
    f: &Path,
    k: &dyn Fn(&str) -> String,
    m: &Material,
    phi_deg: f64,
) -> Result<(), CaseError> {
    let given = [
        ("tan_friction_limit", m.tan_friction_limit),
        ("inertial_number_i0", m.inertial_number_i0),
        ("grain_diameter", m.grain_diameter),
    ];
    if given.iter().all(|g| g.1.is_none()) {
        return Ok(());
    }
    if let Some((missing, _)) = given.iter().find(|g| g.1.is_none()) {
        return Err(CaseError::new(
            f,
            k(missing),
            "the μ(I) friction needs tan_friction_limit, inertial_number_i0 and grain_diameter \
             together",
        ));
    }
    if m.elastic {
        return Err(CaseError::new(
            f,
            k("tan_friction_limit"),
            "an elastic soil has no friction for μ(I) to raise (remove elastic = true)",
        ));
    }
    let mu_s = phi_deg.to_radians().tan();
    let mu_2 = m.tan_friction_limit.unwrap();
    if !(mu_2.is_finite() && mu_2 > mu_s) {
        return Err(CaseError::new(
            f,
            k("tan_friction_limit"),
            format!("must be a finite number > tan φ = {mu_s:.6}, got {mu_2}"),
        ));
    }
    for (key, v, unit) in [
        ("inertial_number_i0", m.inertial_number_i0.unwrap(), ""),
        ("grain_diameter", m.grain_diameter.unwrap(), " [m]"),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(CaseError::new(
                f,
                k(key),
                format!("must be a finite number > 0{unit}, got {v}"),
            ));
        }
    }
    Ok(())
}

/// A soil's strength beyond φ: μ(I), cohesion, dilatancy, the artificial stress, damping.
fn validate_soil_strength(
    f: &Path,
    k: &dyn Fn(&str) -> String,
    m: &Material,
    phi_deg: f64,
) -> Result<(), CaseError> {
    validate_inertial_friction(f, k, m, phi_deg)?;
    if !(m.cohesion >= 0.0 && m.cohesion.is_finite()) {
        return Err(CaseError::new(
            f,
            k("cohesion"),
            format!("must be a finite number ≥ 0 [Pa], got {}", m.cohesion),
        ));
    }
    if !m.elastic && phi_deg == 0.0 && m.cohesion == 0.0 {
        return Err(CaseError::new(
            f,
            k("cohesion"),
            "a plastic soil with φ = 0 and c = 0 has no strength: give a friction angle or a cohesion",
        ));
    }
    if !(m.dilatancy_angle >= 0.0 && m.dilatancy_angle <= phi_deg) {
        return Err(CaseError::new(
            f,
            k("dilatancy_angle"),
            format!(
                "must lie in [0°, φ = {phi_deg:.3}°], got {}",
                m.dilatancy_angle
            ),
        ));
    }
    if !(m.artificial_stress >= 0.0 && m.artificial_stress <= 1.0) {
        return Err(CaseError::new(
            f,
            k("artificial_stress"),
            format!("must lie in [0, 1], got {}", m.artificial_stress),
        ));
    }
    if !(m.damping >= 0.0 && m.damping.is_finite()) {
        return Err(CaseError::new(
            f,
            k("damping"),
            format!("must be a finite number ≥ 0 [1/s], got {}", m.damping),
        ));
    }
    Ok(())
}

/// A soil's pores: porosity or void ratio, and the conductivity that needs them.
fn validate_soil_pores(
    f: &Path,
    k: &dyn Fn(&str) -> String,
    m: &Material,
) -> Result<(), CaseError> {
    match (m.porosity, m.void_ratio) {
        (Some(_), Some(_)) => {
            return Err(CaseError::new(
                f,
                k("void_ratio"),
                "give either porosity or void_ratio, not both",
            ))
        }
        (Some(n), None) if !(n > 0.0 && n < 1.0) => {
            return Err(CaseError::new(
                f,
                k("porosity"),
                format!("must lie in (0, 1), got {n}"),
            ))
        }
        (None, Some(e)) if !(e > 0.0 && e.is_finite()) => {
            return Err(CaseError::new(
                f,
                k("void_ratio"),
                format!("must be a finite number > 0, got {e}"),
            ))
        }
        _ => {}
    }
    if let Some(kk) = m.hydraulic_conductivity {
        if !(kk > 0.0 && kk.is_finite()) {
            return Err(CaseError::new(
                f,
                k("hydraulic_conductivity"),
                format!("must be a finite number > 0 [m/s], got {kk}"),
            ));
        }
        if soil_porosity(m).is_none() {
            return Err(CaseError::new(
                f,
                k("porosity"),
                "a permeable soil needs its porosity (or void_ratio)",
            ));
        }
    }
    Ok(())
}

/// The porosity n of a soil material, from `porosity` or `void_ratio`.
pub fn soil_porosity(m: &Material) -> Option<f64> {
    m.porosity.or(m.void_ratio.map(|e| e / (1.0 + e)))
}

fn finite_pos(file: &Path, key: &str, v: f64) -> Result<(), CaseError> {
    if !v.is_finite() || v <= 0.0 {
        return Err(CaseError::new(
            file,
            key,
            format!("must be a finite number > 0, got {v}"),
        ));
    }
    Ok(())
}

fn vec_dim(file: &Path, key: &str, v: &[f64], dim: usize) -> Result<(), CaseError> {
    if v.len() != dim {
        return Err(CaseError::new(
            file,
            key,
            format!("needs {dim} components (dim = {dim}), got {}", v.len()),
        ));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(CaseError::new(
            file,
            key,
            format!("components must be finite, got {x}"),
        ));
    }
    Ok(())
}

pub const AXES: [&str; 3] = ["x", "y", "z"];

/// The index of an axis name ("x", "y", "z").
pub fn axis_index(s: &str) -> Option<usize> {
    AXES.iter().position(|a| *a == s)
}

/// Parse a face name like "x-" into (axis, is_max).
pub fn parse_face(s: &str, dim: usize) -> Option<(usize, bool)> {
    let axis = AXES[..dim]
        .iter()
        .position(|a| s.len() == 2 && s.starts_with(a))?;
    match &s[1..] {
        "-" => Some((axis, false)),
        "+" => Some((axis, true)),
        _ => None,
    }
}

/// The whole case, section by section; each error names the file and the key.
fn validate(c: &CaseFile, f: &Path) -> Result<(), CaseError> {
    validate_simulation(c, f)?;
    validate_domain(c, f)?;
    validate_materials(c, f)?;
    validate_bodies(c, f)?;
    if let Some(r) = &c.reservoir {
        validate_reservoir(c, r, f)?;
    }
    validate_drains(c, f)?;
    validate_stages(c, f)?;
    validate_equal_mass_water(c, f)?;
    validate_probes_and_output(c, f)
}

/// The porosity whose pore-water mass every water particle carries, when
/// `simulation.equal_mass_water` is on: that of the scene's one porous soil.
pub fn equal_mass_porosity(c: &CaseFile) -> Option<f64> {
    if !c.simulation.equal_mass_water {
        return None;
    }
    c.materials
        .values()
        .filter(|m| m.hydraulic_conductivity.is_some())
        .find_map(soil_porosity)
}

/// Spacing of the free-water lattice of `simulation.equal_mass_water` [m]: dp·n^(1/dim), so
/// that a free-water site holds the mass n ρ0 dp^dim of a pore-water one.
pub fn free_water_spacing(c: &CaseFile, n: f64) -> f64 {
    c.simulation.spacing * n.powf(1.0 / c.simulation.dim as f64)
}

/// `simulation.equal_mass_water`: one porous soil (its porosity sets the mass), water and no
/// air, and periodic axes that span a whole number of free-water spacings. A reservoir fills
/// the free-water lattice (`reservoir::site_spacing`).
fn validate_equal_mass_water(c: &CaseFile, f: &Path) -> Result<(), CaseError> {
    if !c.simulation.equal_mass_water {
        return Ok(());
    }
    let key = "simulation.equal_mass_water";
    let porous: Vec<f64> = c
        .materials
        .values()
        .filter(|m| m.hydraulic_conductivity.is_some())
        .filter_map(soil_porosity)
        .collect();
    let Some(&n) = porous.first() else {
        return Err(CaseError::new(
            f,
            key,
            "needs a porous soil (porosity and hydraulic_conductivity): its porosity sets the \
             water's particle mass",
        ));
    };
    if porous.iter().any(|&m| (m - n).abs() > 1e-12) {
        return Err(CaseError::new(
            f,
            key,
            format!(
                "needs one porosity among the porous soils (one pore-water mass), got {porous:?}"
            ),
        ));
    }
    if c.materials.values().any(|m| m.phase == PhaseName::Air) {
        return Err(CaseError::new(
            f,
            key,
            "is for water alone: air's particles keep the lattice's mass (a scene with air \
             cannot use it yet)",
        ));
    }
    let sf = free_water_spacing(c, n);
    for ax in &c.domain.periodic {
        if let Some(a) = axis_index(ax) {
            let span = c.domain.max[a] - c.domain.min[a];
            let k = span / sf;
            if (k - k.round()).abs() > 1e-6 {
                return Err(CaseError::new(
                    f,
                    key,
                    format!(
                        "the periodic axis {ax} spans {span} m, not a whole number of free-water \
                         spacings dp·n^(1/dim) = {sf} m ({k:.4} of them): choose the spacing or \
                         the porosity so that it does (n = 0.390625 = (5/8)² in 2-D gives 5/8 dp)"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// A level table `[[t, h], …]`: at least one pair, times strictly increasing, every level
/// inside the domain's vertical extent. (Negated comparisons on purpose: a NaN fails them.)
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn validate_level(c: &CaseFile, f: &Path, key: &str, level: &[Vec<f64>]) -> Result<(), CaseError> {
    let v = c.simulation.dim as usize - 1;
    let (lo, hi) = (c.domain.min[v], c.domain.max[v]);
    if level.is_empty() {
        return Err(CaseError::new(f, key, "needs at least one [t, h] pair"));
    }
    let mut t_prev = f64::NEG_INFINITY;
    for (j, th) in level.iter().enumerate() {
        let kj = format!("{key}[{j}]");
        vec_dim(f, &kj, th, 2)?;
        if !(th[0] > t_prev) {
            return Err(CaseError::new(f, kj, "times must increase strictly"));
        }
        if !(th[1] >= lo && th[1] <= hi) {
            return Err(CaseError::new(
                f,
                kj,
                format!(
                    "the level {} m lies outside the domain's vertical extent [{lo}, {hi}] m",
                    th[1]
                ),
            ));
        }
        t_prev = th[0];
    }
    Ok(())
}

/// A box inside the domain, with max > min along every axis.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn validate_zone(c: &CaseFile, f: &Path, key: &str, z: &BoxShape) -> Result<(), CaseError> {
    let dim = c.simulation.dim as usize;
    let d = &c.domain;
    vec_dim(f, &format!("{key}.min"), &z.min, dim)?;
    vec_dim(f, &format!("{key}.max"), &z.max, dim)?;
    for a in 0..dim {
        let inside = z.min[a] >= d.min[a] && z.max[a] <= d.max[a];
        if !(z.max[a] > z.min[a]) || !inside {
            return Err(CaseError::new(
                f,
                key,
                format!(
                    "must be a box with max > min inside the domain along {}",
                    AXES[a]
                ),
            ));
        }
    }
    Ok(())
}

/// `[[drains]]`: a name each, a zone, a level table.
fn validate_drains(c: &CaseFile, f: &Path) -> Result<(), CaseError> {
    for (i, d) in c.drains.iter().enumerate() {
        let k = |x: &str| format!("drains[{i}].{x}");
        if d.name.is_empty() || c.drains[..i].iter().any(|o| o.name == d.name) {
            return Err(CaseError::new(f, k("name"), "must be non-empty and unique"));
        }
        validate_zone(c, f, &k("zone"), &d.zone)?;
        validate_level(c, f, &k("level"), &d.level)?;
    }
    Ok(())
}

/// Whether water can leave the scene: an open face (neither walled nor periodic, the top
/// aside), a drain, or a two-way reservoir. A steady-seepage criterion needs one.
pub fn has_drained_face(c: &CaseFile) -> bool {
    let dim = c.simulation.dim as usize;
    // The top (the vertical axis's max face) drains nothing.
    let open_face = (0..dim).any(|a| {
        let periodic = c.domain.periodic.iter().any(|p| p == AXES[a]);
        let walled = |side: &str| {
            c.domain
                .walls
                .iter()
                .any(|w| *w == format!("{}{side}", AXES[a]))
        };
        !periodic && (!walled("-") || (a + 1 < dim && !walled("+")))
    });
    open_face || !c.drains.is_empty() || c.reservoir.as_ref().is_some_and(|r| r.remove_above)
}

/// Whether `x` is a whole number of frame intervals (to 1e-6 of one).
fn whole_frames(c: &CaseFile, x: f64) -> bool {
    let n = x / c.simulation.frame_interval;
    n >= 1.0 - 1e-6 && (n - n.round()).abs() < 1e-6
}

/// `[[stages]]`: each ends (a duration, or steady seepage with a longest duration), at frame
/// boundaries; what it changes is well-formed.
fn validate_stages(c: &CaseFile, f: &Path) -> Result<(), CaseError> {
    let dim = c.simulation.dim as usize;
    let fi = c.simulation.frame_interval;
    for (i, st) in c.stages.iter().enumerate() {
        let k = |x: &str| format!("stages[{i}].{x}");
        if st.name.is_empty() || c.stages[..i].iter().any(|o| o.name == st.name) {
            return Err(CaseError::new(f, k("name"), "must be non-empty and unique"));
        }
        if let Some(level) = &st.level {
            if c.reservoir.is_none() {
                return Err(CaseError::new(
                    f,
                    k("level"),
                    "sets the reservoir's level, but the case has no [reservoir]",
                ));
            }
            validate_level(c, f, &k("level"), level)?;
        }
        if st.pore_water.is_some() {
            let why = if i == 0 {
                Some("the first stage starts from the bodies: give the pore water's body `steady_seepage = true`")
            } else if c.reservoir.is_none() {
                Some("the steady seepage is that of the reservoir's level: the case has no [reservoir]")
            } else {
                seepage_sections_refused(c, dim)
            };
            if let Some(why) = why {
                return Err(CaseError::new(f, k("pore_water"), why));
            }
            // The reset's level: the stage's own table at its start (a stage without one keeps
            // the river where the run has it; that level is checked when the stage starts).
            if let Some(level) = &st.level {
                let start = crate::reservoir::level_at_table(level, 0.0);
                crate::seepage::SectionSeepage::check_level(c, f, start).map_err(|e| {
                    CaseError::new(
                        f,
                        k("level"),
                        format!("its start's steady seepage: {}", e.reason),
                    )
                })?;
            }
        }
        if let Some(s) = st.conductivity_scale {
            if !(s.is_finite() && s > 0.0) {
                return Err(CaseError::new(
                    f,
                    k("conductivity_scale"),
                    format!("must be finite and > 0, got {s}"),
                ));
            }
        }
        if let Some(g) = &st.gravity {
            vec_dim(f, &k("gravity"), g, dim)?;
        }
        match (st.duration, &st.steady) {
            (Some(_), Some(_)) => {
                return Err(CaseError::new(
                    f,
                    k("duration"),
                    "a stage ends either after a duration or at steady seepage, not both",
                ))
            }
            (None, None) => {
                return Err(CaseError::new(
                    f,
                    format!("stages[{i}]"),
                    "never ends: give it a `duration` [s] or a `steady` criterion",
                ))
            }
            (Some(d), None) => {
                if !(d.is_finite() && whole_frames(c, d)) {
                    return Err(CaseError::new(
                        f,
                        k("duration"),
                        format!(
                            "must be a whole number (≥ 1) of frame intervals ({fi} s), got {d}"
                        ),
                    ));
                }
            }
            (None, Some(s)) => {
                if !has_drained_face(c) {
                    return Err(CaseError::new(
                        f,
                        k("steady"),
                        "steady seepage needs a face the water leaves by: an open domain face, a [[drains]] entry or a reservoir with remove_above",
                    ));
                }
                if !(s.window.is_finite() && whole_frames(c, s.window)) {
                    return Err(CaseError::new(
                        f,
                        k("steady.window"),
                        format!(
                            "must be a whole number (≥ 1) of frame intervals ({fi} s), got {}",
                            s.window
                        ),
                    ));
                }
                if !(s.tolerance > 0.0 && s.tolerance < 1.0) {
                    return Err(CaseError::new(
                        f,
                        k("steady.tolerance"),
                        format!("must lie in (0, 1), got {}", s.tolerance),
                    ));
                }
                if !(s.max_duration.is_finite() && s.max_duration >= 2.0 * s.window) {
                    return Err(CaseError::new(
                        f,
                        k("steady.max_duration"),
                        format!(
                            "must be finite and at least two windows ({} s), got {}",
                            2.0 * s.window,
                            s.max_duration
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// `[simulation]`: dimension, spacing, h, times, CFL, gravity.
fn validate_simulation(c: &CaseFile, f: &Path) -> Result<(), CaseError> {
    let s = &c.simulation;
    if s.dim != 2 && s.dim != 3 {
        return Err(CaseError::new(
            f,
            "simulation.dim",
            format!("must be 2 or 3, got {}", s.dim),
        ));
    }
    let dim = s.dim as usize;
    finite_pos(f, "simulation.spacing", s.spacing)?;
    finite_pos(f, "simulation.h_over_spacing", s.h_over_spacing)?;
    if !(1.0..=3.0).contains(&s.h_over_spacing) {
        return Err(CaseError::new(
            f,
            "simulation.h_over_spacing",
            format!("must lie in [1, 3], got {}", s.h_over_spacing),
        ));
    }
    finite_pos(f, "simulation.end_time", s.end_time)?;
    finite_pos(f, "simulation.frame_interval", s.frame_interval)?;
    if let Some(ci) = s.control_interval {
        finite_pos(f, "simulation.control_interval", ci)?;
        let n = s.frame_interval / ci;
        if !(n >= 1.0 - 1e-6 && (n - n.round()).abs() < 1e-6) {
            return Err(CaseError::new(
                f,
                "simulation.control_interval",
                format!(
                    "must divide frame_interval = {} s into whole periods, got {ci} s",
                    s.frame_interval
                ),
            ));
        }
    }
    if s.checkpoint_every == Some(0) {
        return Err(CaseError::new(
            f,
            "simulation.checkpoint_every",
            "must be a whole number of frames ≥ 1, got 0",
        ));
    }
    finite_pos(f, "simulation.cfl", s.cfl)?;
    if s.cfl > 1.0 {
        return Err(CaseError::new(
            f,
            "simulation.cfl",
            format!("must be ≤ 1 for an explicit scheme, got {}", s.cfl),
        ));
    }
    if let Some(g) = &s.gravity {
        vec_dim(f, "simulation.gravity", g, dim)?;
    }
    if !(s.density_diffusion.is_finite() && (0.0..=1.0).contains(&s.density_diffusion)) {
        return Err(CaseError::new(
            f,
            "simulation.density_diffusion",
            format!("must lie in [0, 1], got {}", s.density_diffusion),
        ));
    }
    Ok(())
}

/// `[domain]`: its box, walls, periodic axes and wall layers.
fn validate_domain(c: &CaseFile, f: &Path) -> Result<(), CaseError> {
    let dim = c.simulation.dim as usize;
    let s = &c.simulation;
    let d = &c.domain;
    vec_dim(f, "domain.min", &d.min, dim)?;
    vec_dim(f, "domain.max", &d.max, dim)?;
    for a in 0..dim {
        if d.max[a] <= d.min[a] {
            return Err(CaseError::new(
                f,
                "domain.max",
                format!("must exceed domain.min along {}", AXES[a]),
            ));
        }
        if (d.max[a] - d.min[a]) < 2.0 * s.spacing {
            return Err(CaseError::new(
                f,
                "domain.max",
                format!(
                    "domain is thinner than two particle spacings along {}",
                    AXES[a]
                ),
            ));
        }
    }
    for (i, w) in d.walls.iter().enumerate() {
        if parse_face(w, dim).is_none() {
            let names: Vec<String> = AXES[..dim]
                .iter()
                .flat_map(|a| [format!("{a}-"), format!("{a}+")])
                .collect();
            return Err(CaseError::new(
                f,
                format!("domain.walls[{i}]"),
                format!("unknown face {w:?}; faces are {}", names.join(", ")),
            ));
        }
    }
    for (i, ax) in d.periodic.iter().enumerate() {
        let key = format!("domain.periodic[{i}]");
        let a = match axis_index(ax) {
            Some(a) if a < dim => a,
            _ => {
                return Err(CaseError::new(
                    f,
                    key,
                    format!("unknown axis {ax:?}; axes are {:?}", &AXES[..dim]),
                ))
            }
        };
        if d.walls
            .iter()
            .any(|w| parse_face(w, dim).is_some_and(|(wa, _)| wa == a))
        {
            return Err(CaseError::new(
                f,
                key,
                format!("axis {ax} is periodic: remove its walls from domain.walls"),
            ));
        }
        let support = 2.0 * s.h_over_spacing * s.spacing;
        // The lattice must close on itself across the seam: a whole number of spacings.
        let cells = (d.max[a] - d.min[a]) / s.spacing;
        if (cells - cells.round()).abs() > 1e-6 * cells.max(1.0) {
            return Err(CaseError::new(
                f,
                key,
                format!(
                    "a periodic axis must span a whole number of spacings (the lattice meets itself across the seam), got {cells:.6} spacings"
                ),
            ));
        }
        if d.max[a] - d.min[a] < 3.0 * support {
            return Err(CaseError::new(
                f,
                key,
                format!(
                    "a periodic axis must span at least three kernel supports (3·2h = {:.4} m), got {:.4} m",
                    3.0 * support,
                    d.max[a] - d.min[a]
                ),
            ));
        }
    }
    if let Some(n) = d.wall_layers {
        if n == 0 || n > 10 {
            return Err(CaseError::new(
                f,
                "domain.wall_layers",
                format!("must lie in 1..=10, got {n}"),
            ));
        }
    }

    if c.materials.is_empty() {
        return Err(CaseError::new(
            f,
            "materials",
            "the case defines no material",
        ));
    }
    Ok(())
}

/// `[materials.*]`: each material's values, and what a mixture of them needs.
fn validate_materials(c: &CaseFile, f: &Path) -> Result<(), CaseError> {
    let max_materials = crate::model::MAX_MATERIALS - 1;
    if c.materials.len() > max_materials {
        return Err(CaseError::new(
            f,
            "materials",
            format!(
                "at most {max_materials} materials (the walls take one more slot), got {}",
                c.materials.len()
            ),
        ));
    }
    for (name, m) in &c.materials {
        let k = |x: &str| format!("materials.{name}.{x}");
        finite_pos(f, &k("density"), m.density)?;
        match m.phase {
            PhaseName::Water | PhaseName::Air => {
                let cs = m.sound_speed.ok_or_else(|| {
                    CaseError::new(f, k("sound_speed"), "a fluid needs a sound speed [m/s]")
                })?;
                finite_pos(f, &k("sound_speed"), cs)?;
            }
            PhaseName::Soil => validate_soil(f, name, m)?,
        }
        if m.phase != PhaseName::Soil {
            for (key, given) in [
                ("young_modulus", m.young_modulus.is_some()),
                ("poisson_ratio", m.poisson_ratio.is_some()),
                ("friction_angle", m.friction_angle.is_some()),
                ("tan_friction", m.tan_friction.is_some()),
                ("cohesion", m.cohesion != 0.0),
                ("dilatancy_angle", m.dilatancy_angle != 0.0),
                ("elastic", m.elastic),
                ("tan_friction_limit", m.tan_friction_limit.is_some()),
                ("inertial_number_i0", m.inertial_number_i0.is_some()),
                ("grain_diameter", m.grain_diameter.is_some()),
                ("damping", m.damping != 0.0),
                ("porosity", m.porosity.is_some()),
                ("void_ratio", m.void_ratio.is_some()),
                ("hydraulic_conductivity", m.hydraulic_conductivity.is_some()),
                ("fixed", m.fixed),
            ] {
                if given {
                    return Err(CaseError::new(
                        f,
                        k(key),
                        "is a soil key; this material is a fluid",
                    ));
                }
            }
        }
        if m.phase == PhaseName::Soil {
            for (key, given) in [
                ("viscosity", m.viscosity.is_some()),
                ("equation_of_state", m.equation_of_state.is_some()),
            ] {
                if given {
                    return Err(CaseError::new(
                        f,
                        k(key),
                        "is a fluid key; this material is a soil",
                    ));
                }
            }
        }
        if let Some(mu) = m.viscosity {
            finite_pos(f, &k("viscosity"), mu)?;
        }
        if m.vent && m.phase != PhaseName::Air {
            return Err(CaseError::new(
                f,
                k("vent"),
                "is an air key: only pore air vents to the atmosphere",
            ));
        }
        if !(m.artificial_viscosity.is_finite() && (0.0..=2.0).contains(&m.artificial_viscosity)) {
            return Err(CaseError::new(
                f,
                k("artificial_viscosity"),
                format!("must lie in [0, 2], got {}", m.artificial_viscosity),
            ));
        }
    }

    // Soil and water together: every soil must say how water flows through it.
    if c.materials.values().any(|m| m.phase != PhaseName::Soil) {
        for (name, m) in &c.materials {
            if m.phase == PhaseName::Soil && m.hydraulic_conductivity.is_none() {
                return Err(CaseError::new(
                    f,
                    format!("materials.{name}.hydraulic_conductivity"),
                    "a case with water or air needs each soil's hydraulic conductivity k [m/s] (and porosity)",
                ));
            }
        }
    }
    let porous = |m: &Material| {
        m.phase == PhaseName::Soil && (m.porosity.is_some() || m.void_ratio.is_some())
    };
    if let Some((name, _)) = c.materials.iter().find(|(_, m)| m.vent) {
        if !c.materials.values().any(porous) {
            return Err(CaseError::new(
                f,
                format!("materials.{name}.vent"),
                "vents pore air, but no soil has pores (porosity or void_ratio)",
            ));
        }
    }
    Ok(())
}

/// `[[bodies]]`: at least one, each of a known material, inside the domain.
fn validate_bodies(c: &CaseFile, f: &Path) -> Result<(), CaseError> {
    if c.bodies.is_empty() {
        return Err(CaseError::new(
            f,
            "bodies",
            "the case has no [[bodies]]: nothing to simulate",
        ));
    }
    for (i, b) in c.bodies.iter().enumerate() {
        validate_body_keys(c, b, i, f)?;
        validate_body_shape(c, b, i, f)?;
    }
    Ok(())
}

/// A body's material and its phase-specific keys (velocity, saturation, excess pressure, K0).
fn validate_body_keys(c: &CaseFile, b: &Body, i: usize, f: &Path) -> Result<(), CaseError> {
    let dim = c.simulation.dim as usize;
    let k = |x: &str| format!("bodies[{i}].{x}");
    if !c.materials.contains_key(&b.material) {
        let names: Vec<&String> = c.materials.keys().collect();
        return Err(CaseError::new(
            f,
            k("material"),
            format!("no material named {:?}; defined: {names:?}", b.material),
        ));
    }
    if let Some(v) = &b.velocity {
        vec_dim(f, &k("velocity"), v, dim)?;
    }
    if let Some(sat) = b.saturation {
        if !(sat > 0.0 && sat <= 1.0) {
            return Err(CaseError::new(
                f,
                k("saturation"),
                format!("must lie in (0, 1], got {sat}"),
            ));
        }
        if c.materials[&b.material].phase == PhaseName::Soil {
            return Err(CaseError::new(
                f,
                k("saturation"),
                "is a fluid key (the share of the sites this fluid takes); this body is soil",
            ));
        }
    }
    if let Some(e) = &b.excess_pressure {
        if c.materials[&b.material].phase != PhaseName::Water {
            return Err(CaseError::new(
                f,
                k("excess_pressure"),
                "is a water key; this body is not water",
            ));
        }
        let origin_ok = e.origin.is_none_or(|o| o.is_finite());
        let ok = e.amplitude.is_finite() && e.wavelength > 0.0 && e.wavelength.is_finite();
        if !ok || !origin_ok {
            return Err(CaseError::new(
                f,
                k("excess_pressure"),
                "needs a finite amplitude [Pa], a finite wavelength > 0 [m] and a finite origin [m]",
            ));
        }
    }
    if b.steady_seepage {
        if c.materials[&b.material].phase != PhaseName::Water {
            return Err(CaseError::new(
                f,
                k("steady_seepage"),
                "is a water key; this body is not water",
            ));
        }
        if let Some(why) = seepage_sections_refused(c, dim) {
            return Err(CaseError::new(f, k("steady_seepage"), why));
        }
        if c.reservoir.is_none() && c.drains.is_empty() {
            return Err(CaseError::new(
                f,
                k("steady_seepage"),
                "the steady seepage needs a head: a [reservoir] or [[drains]] holding a level",
            ));
        }
        if b.saturation.is_some() || b.excess_pressure.is_some() {
            return Err(CaseError::new(
                f,
                k("steady_seepage"),
                "takes its pressure and its sites from the seepage: leave out saturation and excess_pressure",
            ));
        }
    }
    if let Some(k0) = b.k0 {
        if !(k0.is_finite() && k0 > 0.0 && k0 <= 10.0) {
            return Err(CaseError::new(
                f,
                k("k0"),
                format!("must lie in (0, 10], got {k0}"),
            ));
        }
        if c.materials[&b.material].phase != PhaseName::Soil {
            return Err(CaseError::new(
                f,
                k("k0"),
                "is a soil key; this body is a fluid",
            ));
        }
    }
    Ok(())
}

/// Why the steady seepage cannot be solved on the case's sections, if it cannot: it is solved
/// on closed vertical x–z sections (src/seepage.rs), so a 2-D case may not wrap around and a
/// 3-D case only along y, across its sections.
fn seepage_sections_refused(c: &CaseFile, dim: usize) -> Option<&'static str> {
    if dim == 2 && !c.domain.periodic.is_empty() {
        Some("steady seepage is solved on closed sections: a 2-D case may not be periodic")
    } else if dim == 3 && c.domain.periodic.iter().any(|a| a != "y") {
        Some("steady seepage is solved on closed x–z sections: a 3-D case may be periodic along y only")
    } else {
        None
    }
}

/// A body's one shape (box, polygon with its extrusion, or circle), inside the domain.
fn validate_body_shape(c: &CaseFile, b: &Body, i: usize, f: &Path) -> Result<(), CaseError> {
    let dim = c.simulation.dim as usize;
    let d = &c.domain;
    let k = |x: &str| format!("bodies[{i}].{x}");
    let shapes =
        b.box_shape.is_some() as u32 + b.polygon.is_some() as u32 + b.circle.is_some() as u32;
    if let Some(c) = &b.circle {
        if shapes == 1 {
            vec_dim(f, &k("circle.center"), &c.center, dim)?;
            finite_pos(f, &k("circle.radius"), c.radius)?;
        }
    }
    let (lo, hi) = match (&b.box_shape, &b.polygon) {
        _ if shapes > 1 => {
            return Err(CaseError::new(
                f,
                format!("bodies[{i}]"),
                "give one shape: `box`, `polygon`, `circle` or `slope`",
            ))
        }
        (None, None) if b.circle.is_some() => {
            let c = b.circle.as_ref().unwrap();
            (
                c.center.iter().map(|x| x - c.radius).collect(),
                c.center.iter().map(|x| x + c.radius).collect(),
            )
        }
        (None, None) => {
            return Err(CaseError::new(
                f,
                format!("bodies[{i}]"),
                "needs a shape: `box`, `polygon`, `circle` or `slope`",
            ))
        }
        (Some(_), Some(_)) => unreachable!("two shapes are refused above"),
        (Some(bx), None) => {
            vec_dim(f, &k("box.min"), &bx.min, dim)?;
            vec_dim(f, &k("box.max"), &bx.max, dim)?;
            for a in 0..dim {
                if bx.max[a] <= bx.min[a] {
                    return Err(CaseError::new(
                        f,
                        k("box.max"),
                        format!("must exceed box.min along {}", AXES[a]),
                    ));
                }
            }
            (bx.min.clone(), bx.max.clone())
        }
        (None, Some(poly)) => {
            if poly.len() < 3 {
                return Err(CaseError::new(f, k("polygon"), "needs at least 3 vertices"));
            }
            let mut lo = vec![f64::INFINITY; dim];
            let mut hi = vec![f64::NEG_INFINITY; dim];
            for (j, v) in poly.iter().enumerate() {
                vec_dim(f, &format!("bodies[{i}].polygon[{j}]"), v, 2)?;
                // vertex = (x, vertical)
                let (ax, av) = (0, dim - 1);
                lo[ax] = lo[ax].min(v[0]);
                hi[ax] = hi[ax].max(v[0]);
                lo[av] = lo[av].min(v[1]);
                hi[av] = hi[av].max(v[1]);
            }
            if dim == 3 {
                let (ylo, yhi) = match &b.extrude {
                    Some(e) => {
                        vec_dim(f, &k("extrude"), e, 2)?;
                        if e[1] <= e[0] {
                            return Err(CaseError::new(
                                f,
                                k("extrude"),
                                "needs [y_min, y_max] with y_max > y_min",
                            ));
                        }
                        (e[0], e[1])
                    }
                    None => (d.min[1], d.max[1]),
                };
                lo[1] = ylo;
                hi[1] = yhi;
            } else if b.extrude.is_some() {
                return Err(CaseError::new(
                    f,
                    k("extrude"),
                    "only 3-D cases extrude polygons",
                ));
            }
            if geometry::polygon_area(poly).abs() < 1e-30 {
                return Err(CaseError::new(f, k("polygon"), "has zero area"));
            }
            (lo, hi)
        }
    };
    let eps = 1e-9
        * (1.0
            + d.max
                .iter()
                .chain(d.min.iter())
                .fold(0.0f64, |m, x| m.max(x.abs())));
    for a in 0..dim {
        if lo[a] < d.min[a] - eps || hi[a] > d.max[a] + eps {
            return Err(CaseError::new(
                f,
                format!("bodies[{i}]"),
                format!(
                    "lies outside the domain along {}: [{}, {}] is not inside [{}, {}]",
                    AXES[a], lo[a], hi[a], d.min[a], d.max[a]
                ),
            ));
        }
    }
    Ok(())
}

/// `[[probes]]` and `[output]`.
fn validate_probes_and_output(c: &CaseFile, f: &Path) -> Result<(), CaseError> {
    let dim = c.simulation.dim as usize;
    for (i, p) in c.probes.iter().enumerate() {
        if !AXES[..dim].contains(&p.axis.as_str()) {
            return Err(CaseError::new(
                f,
                format!("probes[{i}].axis"),
                format!("unknown axis {:?}", p.axis),
            ));
        }
        if p.direction != "max" && p.direction != "min" {
            return Err(CaseError::new(
                f,
                format!("probes[{i}].direction"),
                format!("must be \"max\" or \"min\", got {:?}", p.direction),
            ));
        }
    }
    let pf = [
        "p",
        "rho",
        "speed",
        "phase",
        "vx",
        "vy",
        "vz",
        "stress_xx",
        "stress_yy",
        "stress_zz",
        "stress_xy",
        "mean_stress",
        "eps_p",
        "saturation",
        "none",
    ];
    if !pf.contains(&c.output.picture_field.as_str()) {
        return Err(CaseError::new(
            f,
            "output.picture_field",
            format!("unknown field {:?}; one of {pf:?}", c.output.picture_field),
        ));
    }
    if !(16..=8192).contains(&c.output.picture_width) {
        return Err(CaseError::new(
            f,
            "output.picture_width",
            format!("must lie in 16..=8192 px, got {}", c.output.picture_width),
        ));
    }
    Ok(())
}

/// The `[reservoir]` table: a water material, a zone inside the domain, a level table with
/// strictly increasing times, a pool within the particle limit.
// Negated comparisons on purpose: a NaN is refused too.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn validate_reservoir(c: &CaseFile, r: &Reservoir, f: &Path) -> Result<(), CaseError> {
    let k = |x: &str| format!("reservoir.{x}");
    match c.materials.get(&r.material) {
        Some(m) if m.phase == PhaseName::Water => {}
        _ => {
            return Err(CaseError::new(
                f,
                k("material"),
                format!("{:?} is not a water material of this case", r.material),
            ))
        }
    }
    validate_zone(c, f, "reservoir.zone", &r.zone)?;
    validate_level(c, f, "reservoir.level", &r.level)?;
    if r.pool == 0 || r.pool > geometry::MAX_PARTICLES {
        return Err(CaseError::new(
            f,
            k("pool"),
            format!(
                "must lie in [1, {}], got {}",
                geometry::MAX_PARTICLES,
                r.pool
            ),
        ));
    }
    Ok(())
}
