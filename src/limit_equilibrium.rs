//! Limit equilibrium of a 2-D slope by Bishop's simplified method of slices (Bishop 1955): the
//! factor of safety a levee engineer quotes, computed on circles and searched for its least
//! value. It is the reference `sanso fos` (strength reduction on the SPH model) is checked
//! against, and with the pore pressures of a steady seepage (src/seepage.rs) it gives a slope's
//! factor under that seepage.
//!
//! For a circle (x_c, z_c, r), slices of width b over the sliding mass, each of weight W and
//! with the pore pressure u at its base, of inclination α (positive where the base falls in the
//! direction of sliding):
//!   F = Σ [c b + (W − u b) tan φ] / m_α  /  Σ W sin α,    m_α = cos α + sin α tan φ / F,
//! iterated on F. Interslice shear forces are neglected (the "simplified" method); the normal
//! forces are what m_α carries.

/// The section and the strength: everything closures of (x, z) [m], vertical last.
pub struct Section<'a> {
    /// The ground's surface z_s(x) [m], None where there is no soil.
    pub surface: &'a dyn Fn(f64) -> Option<f64>,
    /// The rigid base's height [m]: no circle cuts below it.
    pub base: f64,
    /// The soil's unit weight γ at (x, z) [N/m³] (moist above the phreatic surface, saturated
    /// below).
    pub unit_weight: &'a dyn Fn(f64, f64) -> f64,
    /// The pore pressure u at (x, z) [Pa], ≥ 0 (no suction is counted).
    pub pore_pressure: &'a dyn Fn(f64, f64) -> f64,
    /// c' [Pa].
    pub cohesion: f64,
    /// tan φ' [-].
    pub tan_phi: f64,
    /// +1: the mass slides toward +x (a slope facing +x); −1: toward −x.
    pub facing: f64,
    /// The x range [m] inside which a circle must enter and leave the ground (a search limit
    /// as slope-stability programs give it: e.g. the landside slope and crest of a levee).
    pub x_range: [f64; 2],
}

/// One slice: weight W per unit width [N/m], base inclination α [rad], pore pressure u at the
/// base [Pa].
type Slice = (f64, f64, f64);

/// The slices a circle cuts, and their width [m].
fn slices(s: &Section, c: [f64; 3]) -> Option<(Vec<Slice>, f64)> {
    let [xc, zc, r] = c;
    if zc - r < s.base - 1e-12 || r <= 0.0 {
        return None;
    }
    let [xa, xb] = arc_under_ground(s.surface, c, 400);
    if xb <= xa || xa < s.x_range[0] || xb > s.x_range[1] {
        return None;
    }
    let ns = 80;
    let b = (xb - xa) / ns as f64;
    let mut out = Vec::with_capacity(ns);
    for k in 0..ns {
        let x = xa + (k as f64 + 0.5) * b;
        let zb = zc - (r * r - (x - xc).powi(2)).max(0.0).sqrt();
        let Some(zs) = (s.surface)(x) else {
            continue;
        };
        if zs <= zb {
            continue;
        }
        // The column's weight by the midpoint rule over 16 layers.
        let m = 16;
        let dz = (zs - zb) / m as f64;
        let w: f64 = (0..m)
            .map(|q| (s.unit_weight)(x, zb + (q as f64 + 0.5) * dz) * dz * b)
            .sum();
        let alpha = (s.facing * (xc - x) / r).clamp(-1.0, 1.0).asin();
        out.push((w, alpha, (s.pore_pressure)(x, zb).max(0.0)));
    }
    Some((out, b))
}

/// Where the lower arc of the circle (x_c, z_c, r) lies under the ground, sampled at `n`
/// points: [first x, last x] [m] (first > last where it never does).
pub fn arc_under_ground(surface: &dyn Fn(f64) -> Option<f64>, c: [f64; 3], n: usize) -> [f64; 2] {
    let [xc, zc, r] = c;
    let (mut xa, mut xb) = (f64::MAX, f64::MIN);
    for k in 0..n {
        let x = xc - r + 2.0 * r * (k as f64 + 0.5) / n as f64;
        let z = zc - (r * r - (x - xc).powi(2)).max(0.0).sqrt();
        if surface(x).is_some_and(|zs| z < zs) {
            xa = xa.min(x);
            xb = xb.max(x);
        }
    }
    [xa, xb]
}

/// Bishop's simplified factor of the circle (x_c, z_c, r); None for a circle that cuts the
/// base, leaves the ground outside `x_range`, or drives nothing.
pub fn bishop(s: &Section, c: [f64; 3]) -> Option<f64> {
    let (sl, b) = slices(s, c)?;
    if sl.is_empty() {
        return None;
    }
    let driving: f64 = sl.iter().map(|(w, a, _)| w * a.sin()).sum();
    if driving <= 0.0 {
        return None;
    }
    let mut f = 1.0;
    for _ in 0..200 {
        let resisting: f64 = sl
            .iter()
            .map(|(w, a, u)| {
                let m = a.cos() + a.sin() * s.tan_phi / f;
                if m <= 0.05 {
                    // The slice's base is too steep against the sliding for the simplified
                    // method (m_α → 0): count it without its frictional term's blow-up.
                    return s.cohesion * b / 0.05;
                }
                (s.cohesion * b + ((w - u * b).max(0.0)) * s.tan_phi) / m
            })
            .sum();
        let next = resisting / driving;
        if (next - f).abs() < 1e-10 * f.max(1e-3) {
            return Some(next);
        }
        f = next;
    }
    Some(f)
}

/// The least Bishop factor over circles and its circle: a grid of centres and radii over the
/// centres' x range `centres` [m], heights from half to 3.5 times `height` [m] (the slope's
/// height) over the base and radii up to 3.5 `height`, then a pattern search from the best,
/// halving its steps.
pub fn critical_circle(s: &Section, height: f64, centres: [f64; 2]) -> Option<(f64, [f64; 3])> {
    let h = height;
    let [x0, x1] = centres;
    let steps = 40;
    let mut found: Vec<(f64, [f64; 3])> = vec![];
    for i in 0..=steps {
        for j in 0..=steps {
            for k in 1..=steps {
                let c = [
                    x0 + (x1 - x0) * i as f64 / steps as f64,
                    s.base + 0.5 * h + 3.0 * h * j as f64 / steps as f64,
                    3.5 * h * k as f64 / steps as f64,
                ];
                if let Some(f) = bishop(s, c) {
                    found.push((f, c));
                }
            }
        }
    }
    // The pattern search from each of the grid's eight best circles: the factor's landscape
    // has shallow local minima along the base.
    found.sort_by(|a, b| a.0.total_cmp(&b.0));
    found
        .into_iter()
        .take(8)
        .map(|start| refine(s, h, start))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// A pattern search from `best`, halving its steps from 0.05 h to 1e-4 h.
fn refine(s: &Section, h: f64, mut best: (f64, [f64; 3])) -> (f64, [f64; 3]) {
    let mut step = 0.05 * h;
    while step > 1e-4 * h {
        let mut moved = false;
        // Along each axis, and along the centre's height and the radius together: the critical
        // circle often touches the base (z_c − r at its bound), a ridge no single axis follows.
        let directions = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 1.0],
        ];
        for dir in directions {
            for d in [-step, step] {
                let mut c = best.1;
                for a in 0..3 {
                    c[a] += d * dir[a];
                }
                if let Some(f) = bishop(s, c) {
                    if f < best.0 {
                        best = (f, c);
                        moved = true;
                    }
                }
            }
        }
        if !moved {
            step *= 0.5;
        }
    }
    best
}
