//! The level-controlled reservoir (DESIGN §2.5): between control periods, the lattice columns of the
//! reservoir's zone are filled up to the prescribed level h(t) from a pool of particles held
//! inactive since the start (ids `Scene::pool_start..`). Host-side, once per control period
//! (`simulation.control_interval`, by default the frame interval): each costs the GPU one round
//! trip.

use crate::case::{Reservoir, Scene};
use crate::engine::FrameData;
use crate::model::INACTIVE;
use crate::physics::{PHASE_SOIL, PHASE_WATER};

/// What the reservoir has done so far (saved in the checkpoint, so a resumed run fills alike).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReservoirState {
    /// Next pool id to use (the pool is used in id order).
    pub next: usize,
    /// Time at which a fill found the pool empty [s].
    pub exhausted_at: Option<f64>,
    /// Air particles the rising water has displaced out of the domain (deactivated): a scene
    /// with an atmosphere over its river.
    pub air_displaced: usize,
    /// Per control time: (t [s], prescribed level [m], lowest column surface before the fill
    /// [m], particles added).
    pub series: Vec<(f64, f64, f64, usize)>,
}

impl ReservoirState {
    pub fn new(scene: &Scene) -> Self {
        ReservoirState {
            next: scene.pool_start,
            ..Default::default()
        }
    }

    /// Pool particles never used (all inactive): not "left the domain".
    pub fn unused(&self, scene: &Scene) -> usize {
        scene.n() - self.next
    }

    /// The checkpoint section: next, exhausted flag, exhausted time, air displaced.
    /// The checkpoint section: the counts, then the control series (run.json's "control" of a
    /// resumed run goes on from it).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut vals = vec![
            self.next as f64,
            self.exhausted_at.is_some() as u8 as f64,
            self.exhausted_at.unwrap_or(0.0),
            self.air_displaced as f64,
        ];
        for &(t, h, lowest, added) in &self.series {
            vals.extend([t, h, lowest, added as f64]);
        }
        crate::engine::f64s_to_section(&vals)
    }

    pub fn from_bytes(b: &[u8]) -> anyhow::Result<Self> {
        let v = crate::engine::f64s_from_section(b);
        anyhow::ensure!(
            v.len() >= 4 && v.len().is_multiple_of(4),
            "malformed checkpoint reservoir section"
        );
        Ok(ReservoirState {
            next: v[0] as usize,
            exhausted_at: (v[1] != 0.0).then_some(v[2]),
            air_displaced: v[3] as usize,
            series: v[4..]
                .chunks_exact(4)
                .map(|c| (c[0], c[1], c[2], c[3] as usize))
                .collect(),
        })
    }
}

/// The prescribed level h(t) [m]: linear between the case's points, constant beyond the ends.
pub fn level_at(r: &Reservoir, t: f64) -> f64 {
    level_at_table(&r.level, t)
}

/// A level table's h(t) [m]: linear between its [t, h] points, constant beyond the ends.
pub fn level_at_table(l: &[Vec<f64>], t: f64) -> f64 {
    if t <= l[0][0] {
        return l[0][1];
    }
    for w in l.windows(2) {
        if t <= w[1][0] {
            let s = (t - w[0][0]) / (w[1][0] - w[0][0]);
            return w[0][1] + s * (w[1][1] - w[0][1]);
        }
    }
    l[l.len() - 1][1]
}

/// Spacing of the lattice the reservoir fills [m]: the free water's. That is the domain's
/// spacing dp, or with `simulation.equal_mass_water` the free-water lattice's dp·n^(1/dim),
/// whose sites each hold the pore-water mass n ρ0 dp^dim (= ρ0 s_f^dim) as at the start.
pub fn site_spacing(scene: &Scene) -> f64 {
    match crate::case::equal_mass_porosity(&scene.case) {
        Some(n) => crate::case::free_water_spacing(&scene.case, n),
        None => scene.spacing,
    }
}

/// Lattice index range [lo, hi] of the sites of the free-water lattice (origin the domain's
/// minimum corner, spacing [`site_spacing`]) inside [a, b] along axis `ax`.
fn site_range(scene: &Scene, ax: usize, a: f64, b: f64) -> (i64, i64) {
    let (o, ds) = (scene.case.domain.min[ax], site_spacing(scene));
    (
        ((a - o) / ds - 0.5).ceil() as i64,
        ((b - o) / ds - 0.5 - 1e-9).floor() as i64,
    )
}

/// The active particles near the zone, binned in cells of one kernel support, for
/// [`site_porosity`]: a fill adds few particles, but a search over every particle per new one
/// would cost N per particle in a 10⁷-particle 3-D reach.
pub(crate) struct NearZone {
    support: f64,
    cells: std::collections::HashMap<[i64; 3], Vec<usize>>,
    /// The period along each periodic axis [m] (0 elsewhere): a search near one face also
    /// finds the particles near the opposite one, at their nearest image.
    period: [f64; 3],
}

impl NearZone {
    /// None in scenes without soil or air: every site sees φ = 1 and has no air to displace.
    pub(crate) fn new(scene: &Scene, d: &FrameData, zone: &crate::case::BoxShape) -> Option<Self> {
        let air = crate::physics::PHASE_AIR;
        scene
            .materials
            .iter()
            .any(|m| m.soil.is_some() || m.phase == air)
            .then(|| Self::of(scene, d, zone))
    }

    /// The active particles within two supports of `zone`, by cell.
    pub(crate) fn of(scene: &Scene, d: &FrameData, zone: &crate::case::BoxShape) -> Self {
        let support = crate::kernel::Kernel::<f64>::new(scene.kernel, scene.dim, scene.h).support();
        let mut period = [0.0; 3];
        for ax in &scene.case.domain.periodic {
            if let Some(a) = crate::case::axis_index(ax) {
                period[a] = scene.case.domain.max[a] - scene.case.domain.min[a];
            }
        }
        let mut near = NearZone {
            support,
            cells: Default::default(),
            period,
        };
        let dim = scene.dim as usize;
        for k in 0..d.info.len() {
            let x = near.absolute(scene, d, k);
            let inside = (0..dim)
                .all(|a| x[a] > zone.min[a] - 2.0 * support && x[a] < zone.max[a] + 2.0 * support);
            if inside && d.info[k][1] & INACTIVE == 0 {
                near.insert(scene, d, k);
            }
        }
        near
    }

    pub(crate) fn absolute(&self, scene: &Scene, d: &FrameData, k: usize) -> [f64; 3] {
        let o = scene.grid_origin;
        [0, 1, 2].map(|a| o[a] + d.pos[k][a] as f64)
    }

    fn cell(&self, x: &[f64; 3]) -> [i64; 3] {
        x.map(|c| (c / self.support).floor() as i64)
    }

    /// Call `f(k, r²)` for each active particle k closer to `w` than `radius` (≤ the support,
    /// the cell size).
    pub(crate) fn for_each_within(
        &self,
        scene: &Scene,
        d: &FrameData,
        w: &[f64; 3],
        radius: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        let dim = scene.dim as usize;
        // The query point and, within `radius` of a periodic face, its image past the other.
        let mut images = vec![*w];
        let dmin = &scene.case.domain.min;
        for a in 0..dim {
            let p = self.period[a];
            if p <= 0.0 {
                continue;
            }
            let shift = if w[a] - dmin[a] < radius {
                p
            } else if dmin[a] + p - w[a] < radius {
                -p
            } else {
                continue;
            };
            for i in 0..images.len() {
                let mut im = images[i];
                im[a] += shift;
                images.push(im);
            }
        }
        let reach = |a: usize| if a < dim { -1..=1 } else { 0..=0 };
        for q in &images {
            let c = self.cell(q);
            for oz in reach(2) {
                for oy in reach(1) {
                    for ox in reach(0) {
                        let Some(list) = self.cells.get(&[c[0] + ox, c[1] + oy, c[2] + oz]) else {
                            continue;
                        };
                        for &k in list {
                            let x = self.absolute(scene, d, k);
                            let r2: f64 = (0..dim).map(|a| (x[a] - q[a]).powi(2)).sum();
                            if r2 < radius * radius && d.info[k][1] & INACTIVE == 0 {
                                f(k, r2);
                            }
                        }
                    }
                }
            }
        }
    }

    /// The active air particles closer to `w` than `radius`.
    fn air_within(&self, scene: &Scene, d: &FrameData, w: &[f64; 3], radius: f64) -> Vec<usize> {
        let mut found = vec![];
        self.for_each_within(scene, d, w, radius, |k, _| {
            let mat = &scene.materials[crate::model::material_index(d.info[k][1])];
            if mat.phase == crate::physics::PHASE_AIR {
                found.push(k);
            }
        });
        found
    }

    /// Whether an active particle of `phase` lies closer to `w` than `radius`.
    fn phase_within(
        &self,
        scene: &Scene,
        d: &FrameData,
        w: &[f64; 3],
        radius: f64,
        phase: u32,
    ) -> bool {
        let mut found = false;
        self.for_each_within(scene, d, w, radius, |k, _| {
            let mat = &scene.materials[crate::model::material_index(d.info[k][1])];
            found |= mat.phase == phase;
        });
        found
    }

    fn insert(&mut self, scene: &Scene, d: &FrameData, k: usize) {
        let c = self.cell(&self.absolute(scene, d, k));
        self.cells.entry(c).or_default().push(k);
    }
}

/// The porosity a fluid particle at `w` (absolute coordinates) sees: the sums of
/// `cpu::coupling::fluid_porosity` over the frame's active particles near it, in f64.
fn site_porosity(
    scene: &Scene,
    d: &FrameData,
    near: &NearZone,
    w: &[f64; 3],
    own_volume: f64,
) -> f64 {
    porosity_without(scene, d, near, w, own_volume, |_| false)
}

/// [`site_porosity`] with the particles `left_out` says left out of the sums (those about to
/// be deactivated); `own_volume` 0 for a particle of the frame (it is among its neighbours).
pub(crate) fn porosity_without(
    scene: &Scene,
    d: &FrameData,
    near: &NearZone,
    w: &[f64; 3],
    own_volume: f64,
    left_out: impl Fn(usize) -> bool,
) -> f64 {
    let kernel = crate::kernel::Kernel::<f64>::new(scene.kernel, scene.dim, scene.h);
    let (mut solid, mut soil, mut fluid, mut wall) = (0.0, 0.0, 0.0, 0.0);
    near.for_each_within(scene, d, w, kernel.support(), |k, r2| {
        if left_out(k) {
            return;
        }
        let mat = &scene.materials[crate::model::material_index(d.info[k][1])];
        let wk = kernel.w(r2.sqrt());
        let (mass, rho) = (d.pos[k][3] as f64, d.vel[k][3] as f64);
        match mat.phase {
            crate::physics::PHASE_SOIL => {
                if let Some(n) = mat.soil.as_ref().and_then(|s| s.porosity) {
                    solid += mass / (mat.rho0 / (1.0 - n)) * wk;
                    soil += mass / rho * wk;
                }
            }
            crate::physics::PHASE_WALL => wall += mass / rho * wk,
            crate::physics::PHASE_WATER | crate::physics::PHASE_AIR => {
                fluid += mass / rho * wk;
            }
            _ => {}
        }
    });
    // The particle's own term V_i W(0): with the partial mass φ ρ0 dp^dim its volume is
    // dp^dim ρ0/ρ whatever φ.
    let summed = crate::case::equal_mass_porosity(&scene.case).is_some();
    crate::physics::porosity_from_sums(
        solid,
        soil,
        fluid + own_volume * kernel.w(0.0),
        wall,
        summed,
    )
}

/// Air pushed out of the domain by the rising water: deactivated at rest, counted, and marked
/// for the engine's rewrite.
fn displace_air(d: &mut FrameData, st: &mut ReservoirState, changed: &mut Vec<usize>, k: usize) {
    d.info[k][1] |= INACTIVE;
    d.vel[k] = [0.0, 0.0, 0.0, d.vel[k][3]];
    st.air_displaced += 1;
    changed.push(k);
}

/// A new site displaces every air particle nearer than this many spacings, whatever its column.
pub const AIR_CLEARANCE: f64 = 0.9;

/// A site is left empty when a water particle lies nearer than this many spacings, in any
/// column: a particle at rest placed beside one in flight (a drop falling onto the surface, a
/// wave in the next column) would be squeezed to a few per cent over its density, which the
/// water's stiffness turns into tens of kPa, and it would be shot up out of the river. The
/// site is filled at a later control, once clear. (0.9 ds: water on the lattice beside the
/// site, exactly ds away, does not block it.)
pub const WATER_CLEARANCE: f64 = 0.9;

/// With equal-mass water a site is left empty when a soil particle lies nearer than this
/// fraction of dp + s_f: at the start the nearest free-water site is (dp + s_f)/2 from the
/// soil's surface row (the soil's centre dp/2 inside its surface, the water's s_f/2 outside),
/// and a skeleton at rest keeps that clearance give or take its settlement.
pub const SOIL_CLEARANCE: f64 = 0.45;

/// Fill the zone's columns up to h(t): in each column, the lattice sites below h(t) at least
/// 3/4 of a spacing above the column's highest water particle get a pool particle at rest with
/// the hydrostatic density of its depth below h(t). Edits `d` (the state after the frame) and
/// returns the changed slots, which the caller writes into the engine.
pub fn fill(scene: &Scene, st: &mut ReservoirState, d: &mut FrameData, t: f64) -> Vec<usize> {
    let Some(r) = &scene.case.reservoir else {
        return vec![];
    };
    let dim = scene.dim as usize;
    let v = dim - 1;
    let ds = site_spacing(scene);
    let equal_mass = crate::case::equal_mass_porosity(&scene.case).is_some();
    let dmin = &scene.case.domain.min;
    let h = level_at(r, t);
    let mat = scene
        .materials
        .iter()
        .position(|m| m.name == r.material)
        .expect("validated");
    let zc = ZoneColumns::survey(scene, r, st, d);
    let lowest = zc.surface.iter().copied().fold(f64::INFINITY, f64::min);
    // Every fill looks around its sites (for water in flight; and soil, air where the scene
    // has them).
    let mut near = NearZone::of(scene, d, &r.zone);
    let mut changed = vec![];
    'columns: for iy in 0..zc.ncy {
        for ix in 0..zc.ncx {
            let col = iy * zc.ncx + ix;
            let top = zc.surface[col];
            for kz in zc.kz.0..=zc.kz.1 {
                let z = dmin[v] + (kz as f64 + 0.5) * ds;
                if z >= h {
                    break;
                }
                if z < top + 0.75 * ds {
                    continue;
                }
                let mut w = [0.0; 3];
                w[0] = dmin[0] + ((zc.cx.0 + ix as i64) as f64 + 0.5) * ds;
                if dim == 3 {
                    w[1] = dmin[1] + ((zc.cy.0 + iy as i64) as f64 + 0.5) * ds;
                }
                w[v] = z;
                // Equal-mass water fills no pores: a particle of the free lattice's spacing
                // among the soil's would sum 1/n times the pore water's density. The sites the
                // start leaves free beside soil, (dp + s_f)/2 from the nearest soil particle,
                // are filled; the pores take their water from the free water, as they do
                // from the start.
                if equal_mass
                    && near.phase_within(
                        scene,
                        d,
                        &w,
                        SOIL_CLEARANCE * (scene.spacing + ds),
                        PHASE_SOIL,
                    )
                {
                    continue;
                }
                if near.phase_within(scene, d, &w, WATER_CLEARANCE * ds, PHASE_WATER) {
                    continue;
                }
                let Some(&slot) = zc.slot_of.get(&st.next) else {
                    st.exhausted_at.get_or_insert(t);
                    break 'columns;
                };
                st.next += 1;
                // The air between the water's surface and this site leaves the domain (the
                // atmosphere is open above): the water would otherwise share its sites.
                for &(k, za) in &zc.air_of[col] {
                    let below = za < z + 0.5 * ds && za > top + 0.25 * ds;
                    if below && d.info[k][1] & INACTIVE == 0 {
                        displace_air(d, st, &mut changed, k);
                    }
                }
                // Air nearer the site than its lattice neighbours, in any column (one just
                // outside the zone, over the riverside slope), would be squeezed to a fraction
                // of its volume by a particle a thousand times heavier and shot out at tens of
                // m/s: it leaves too. (0.9 ds: air on the lattice beside the zone, exactly ds
                // away, stays.)
                for k in near.air_within(scene, d, &w, AIR_CLEARANCE * ds) {
                    displace_air(d, st, &mut changed, k);
                }
                place_water(scene, mat, d, &near, slot, &w, h);
                near.insert(scene, d, slot);
                changed.push(slot);
            }
        }
    }
    st.series.push((t, h, lowest, changed.len()));
    changed.sort_unstable();
    changed
}

/// The reservoir zone's lattice columns, surveyed before a fill: x (2-D) or (x, y) (3-D)
/// lattice index ranges, each column's highest water particle, its air, and the pool's free
/// slots.
struct ZoneColumns {
    cx: (i64, i64),
    cy: (i64, i64),
    /// The zone's vertical lattice range.
    kz: (i64, i64),
    ncx: usize,
    ncy: usize,
    /// Per column (y outer): the highest water particle's height [m], or a spacing under the
    /// zone's lowest site.
    surface: Vec<f64>,
    /// Per column: air in it (an atmosphere over the river, pore air of a gravel zone), as
    /// (slot, height [m]): the water placed there displaces it.
    air_of: Vec<Vec<(usize, f64)>>,
    /// Pool id → slot of the unused pool particles.
    slot_of: std::collections::BTreeMap<usize, usize>,
}

impl ZoneColumns {
    fn survey(scene: &Scene, r: &Reservoir, st: &ReservoirState, d: &FrameData) -> Self {
        let dim = scene.dim as usize;
        let v = dim - 1;
        let ds = site_spacing(scene);
        let dmin = &scene.case.domain.min;
        let o = scene.grid_origin;
        let cx = site_range(scene, 0, r.zone.min[0], r.zone.max[0]);
        let cy = if dim == 3 {
            site_range(scene, 1, r.zone.min[1], r.zone.max[1])
        } else {
            (0, 0)
        };
        let kz = site_range(scene, v, r.zone.min[v], r.zone.max[v]);
        let ncx = (cx.1 - cx.0 + 1).max(0) as usize;
        let ncy = (cy.1 - cy.0 + 1).max(0) as usize;
        let z_floor = dmin[v] + (kz.0 as f64 + 0.5) * ds - ds;
        let mut surface = vec![z_floor; ncx * ncy];
        let mut air_of: Vec<Vec<(usize, f64)>> = vec![vec![]; ncx * ncy];
        let mut slot_of = std::collections::BTreeMap::new();
        for k in 0..d.info.len() {
            let id = d.info[k][0] as usize;
            let inactive = d.info[k][1] & INACTIVE != 0;
            if id >= st.next && inactive {
                slot_of.insert(id, k);
                continue;
            }
            let phase = scene.materials[crate::model::material_index(d.info[k][1])].phase;
            let air = phase == crate::physics::PHASE_AIR;
            if inactive || (phase != crate::physics::PHASE_WATER && !air) {
                continue;
            }
            let x: Vec<f64> = (0..dim).map(|a| o[a] + d.pos[k][a] as f64).collect();
            let col = |a: usize, c: (i64, i64)| -> Option<usize> {
                let i = ((x[a] - dmin[a]) / ds - 0.5).round() as i64;
                (i >= c.0 && i <= c.1).then_some((i - c.0) as usize)
            };
            let (Some(ix), Some(iy)) = (col(0, cx), if dim == 3 { col(1, cy) } else { Some(0) })
            else {
                continue;
            };
            if x[v] < r.zone.min[v] - ds || x[v] > r.zone.max[v] + ds {
                continue;
            }
            if air {
                air_of[iy * ncx + ix].push((k, x[v]));
                continue;
            }
            let s = &mut surface[iy * ncx + ix];
            *s = s.max(x[v]);
        }
        ZoneColumns {
            cx,
            cy,
            kz,
            ncx,
            ncy,
            surface,
            air_of,
            slot_of,
        }
    }
}

/// Pool particle `slot` made water of material `mat` at site `w` [m], at rest, with the
/// hydrostatic pressure of its depth below the level `h` [m].
fn place_water(
    scene: &Scene,
    mat: usize,
    d: &mut FrameData,
    near: &NearZone,
    slot: usize,
    w: &[f64; 3],
    h: f64,
) {
    let dim = scene.dim as usize;
    let v = dim - 1;
    let o = scene.grid_origin;
    let m = &scene.materials[mat];
    let g = -scene.gravity[v];
    let z = w[v];
    let p = m.rho0 * g * (h - z);
    let rho_true = m.density_at(p);
    // As at the start (geometry: pore water), a particle placed in the pores carries the
    // partial mass φ ρ0 dp^dim: a zone may lie in fixed soil (a reservoir filled through
    // gravel), and one beside soil sees φ < 1. Equal-mass water carries what a free-water
    // site of the start carries, ρ(p)/S_f with S_f its lattice's kernel sum (geometry's
    // calibrate_summed_masses), wherever it is placed (its site lies outside the pores).
    let vol = site_spacing(scene).powi(dim as i32);
    let has_soil = scene.materials.iter().any(|m| m.soil.is_some());
    let phi = if has_soil {
        site_porosity(scene, d, near, w, vol * m.rho0 / rho_true)
    } else {
        1.0
    };
    let mass = if crate::case::equal_mass_porosity(&scene.case).is_some() {
        let kernel = crate::kernel::Kernel::<f64>::new(scene.kernel, scene.dim, scene.h);
        (rho_true / kernel.lattice_sum(site_spacing(scene), dim)) as f32
    } else {
        (phi * m.rho0 * vol) as f32
    };
    let pos = [
        (w[0] - o[0]) as f32,
        (w[1] - o[1]) as f32,
        (w[2] - o[2]) as f32,
        mass,
    ];
    // The partial density of the porosity the site sees: beside soil a free particle sees
    // φ < 1 (the soil's presence fades over a kernel width), and the true density ρ̄/φ must be
    // the hydrostatic one.
    let vel = [0.0, 0.0, 0.0, (phi * rho_true) as f32];
    activate_water(d, slot, pos, vel, p, phi);
}

/// Makes pool particle `slot` active water at `pos` (grid-relative position, mass) and `vel`
/// (velocity, partial density), at pressure p [Pa] and porosity φ [-], fully saturated, at rest
/// otherwise: the reservoir's fill and a stage's pore-water reset place water alike.
pub fn activate_water(
    d: &mut FrameData,
    slot: usize,
    pos: [f32; 4],
    vel: [f32; 4],
    p: f64,
    phi: f64,
) {
    d.pos[slot] = pos;
    d.vel[slot] = vel;
    d.info[slot][1] &= !INACTIVE;
    d.acc[slot] = [0.0; 4];
    d.pres[slot] = [p as f32, 0.0, 0.0, 0.0];
    d.rho_lo[slot] = 0.0;
    d.porosity[slot] = phi as f32;
    d.saturation[slot] = 1.0;
}

/// The level boundaries that remove water: each `[[drains]]` entry, then the reservoir when
/// it is two-way (`remove_above`), as (zone, level table, name).
pub fn removing_boundaries(scene: &Scene) -> Vec<(&crate::case::BoxShape, &[Vec<f64>], String)> {
    let mut v: Vec<_> = scene
        .case
        .drains
        .iter()
        .map(|d| (&d.zone, d.level.as_slice(), d.name.clone()))
        .collect();
    if let Some(r) = scene.case.reservoir.as_ref().filter(|r| r.remove_above) {
        v.push((&r.zone, r.level.as_slice(), "reservoir".to_string()));
    }
    v
}

/// What the removing level boundaries have taken out, per boundary (saved in the checkpoint).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DrainState {
    /// Per boundary of [`removing_boundaries`]: particles removed, their mass [kg, per metre
    /// of thickness in 2-D], and the time of the first removal [s].
    pub removed: Vec<(usize, f64, Option<f64>)>,
}

impl DrainState {
    pub fn new(scene: &Scene) -> Self {
        DrainState {
            removed: vec![(0, 0.0, None); removing_boundaries(scene).len()],
        }
    }
    pub fn count(&self) -> usize {
        self.removed.iter().map(|r| r.0).sum()
    }
    pub fn mass(&self) -> f64 {
        self.removed.iter().map(|r| r.1).sum()
    }
    pub fn to_bytes(&self) -> Vec<u8> {
        let vals: Vec<f64> = self
            .removed
            .iter()
            .flat_map(|&(n, m, first)| {
                [
                    n as f64,
                    m,
                    first.is_some() as u8 as f64,
                    first.unwrap_or(0.0),
                ]
            })
            .collect();
        crate::engine::f64s_to_section(&vals)
    }
    pub fn from_bytes(b: &[u8]) -> anyhow::Result<Self> {
        let v = crate::engine::f64s_from_section(b);
        anyhow::ensure!(
            v.len().is_multiple_of(4),
            "malformed checkpoint drains section"
        );
        Ok(DrainState {
            removed: v
                .chunks_exact(4)
                .map(|c| (c[0] as usize, c[1], (c[2] != 0.0).then_some(c[3])))
                .collect(),
        })
    }
}

/// How far below h(t) a removing boundary takes water out [free-water spacings,
/// [`site_spacing`]]: a particle whose centre lies above h − ds/4 goes, so the surface (half a
/// spacing above the top centres) is held within a quarter spacing of h, and a column at rest
/// with its surface at h stays.
pub const REMOVE_BELOW_LEVEL: f64 = 0.25;

/// Take out the water above each removing boundary's level h(t) in its zone: deactivated at
/// rest, counted. Edits `d` and returns the changed slots.
pub fn remove_above_levels(
    scene: &Scene,
    st: &mut DrainState,
    d: &mut FrameData,
    t: f64,
) -> Vec<usize> {
    let dim = scene.dim as usize;
    let v = dim - 1;
    let o = scene.grid_origin;
    let mut changed = vec![];
    for (b, (zone, level, _)) in removing_boundaries(scene).into_iter().enumerate() {
        let h = level_at_table(level, t) - REMOVE_BELOW_LEVEL * site_spacing(scene);
        for k in 0..d.info.len() {
            let info = d.info[k][1];
            let mat = &scene.materials[crate::model::material_index(info)];
            if info & INACTIVE != 0 || mat.phase != crate::physics::PHASE_WATER {
                continue;
            }
            let x: Vec<f64> = (0..dim).map(|a| o[a] + d.pos[k][a] as f64).collect();
            let inside = (0..dim).all(|a| x[a] >= zone.min[a] && x[a] <= zone.max[a]);
            if inside && x[v] > h {
                d.info[k][1] |= INACTIVE;
                d.vel[k] = [0.0, 0.0, 0.0, d.vel[k][3]];
                let r = &mut st.removed[b];
                r.0 += 1;
                r.1 += d.pos[k][3] as f64;
                r.2.get_or_insert(t);
                changed.push(k);
            }
        }
    }
    changed.sort_unstable();
    changed.dedup();
    changed
}
