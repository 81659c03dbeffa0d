//! Neighbour search by counting sort on a uniform grid: the CPU twins of `shaders/grid_*.wgsl`
//! and `shaders/reorder.wgsl`.

use super::{Params, Real, State};
use crate::model::phase_bits;
use crate::model::{INACTIVE, SCAN_BLOCK};
use crate::physics::{PHASE_AIR, PHASE_SOIL, PHASE_WALL, PHASE_WATER};
use rayon::prelude::*;

/// Cell of a position relative to the grid origin, or None when it lies outside the grid (or is
/// not finite). Same arithmetic as `cell_coords` in `shaders/shared/grid.wgsl`.
pub fn cell_coords<R: Real>(p: &Params<R>, x: &[R; 4]) -> Option<[u32; 3]> {
    let mut c = [0u32; 3];
    for a in 0..3 {
        let v = x[a];
        if !(v >= R::zero() && v <= p.grid_extent[a]) {
            return None;
        }
        let k = if p.period[a] > R::zero() {
            (v * p.cell_inv[a]).floor().to_u32().unwrap_or(0)
        } else {
            (v / p.cell_size).floor().to_u32().unwrap_or(0)
        };
        c[a] = k.min(p.grid_dims[a] - 1);
    }
    Some(c)
}

pub fn cell_index<R: Real>(p: &Params<R>, c: [u32; 3]) -> u32 {
    c[0] + p.grid_dims[0] * (c[1] + p.grid_dims[1] * c[2])
}

pub fn grid_clear<R: Real>(_p: &Params<R>, s: &mut State<R>) {
    s.cell_count.iter_mut().for_each(|c| *c = 0);
    s.cell_mobile.iter_mut().for_each(|c| *c = 0);
}

/// Cell of every particle; a particle outside the grid is deactivated for good and goes to
/// the sentinel cell `n_cells`. `cell_mobile` counts each cell's fluid and soil particles: a
/// wall's loops read only those, and skip the cells that hold none.
pub fn grid_count<R: Real>(p: &Params<R>, s: &mut State<R>) {
    let n_cells = p.n_cells;
    for i in 0..s.pos.len() {
        let mut cell = n_cells;
        if s.info[i][1] & INACTIVE == 0 {
            match cell_coords(p, &s.pos[i]) {
                Some(c) => cell = cell_index(p, c),
                None => {
                    s.info[i][1] |= INACTIVE;
                    // Leaving the grid is allowed; a non-finite position is a numerical failure.
                    if !s.pos[i][..3].iter().all(|x| x.is_finite()) {
                        s.clock.bad_id = s.clock.bad_id.min(s.info[i][0]);
                    }
                }
            }
        }
        s.cell_of[i] = cell;
        s.cell_count[cell as usize] += 1;
        if cell < n_cells && phase_bits(s.info[i][1]) != PHASE_WALL {
            s.cell_mobile[cell as usize] += 1;
        }
    }
}

/// Sum of each block of SCAN_BLOCK cell counts.
pub fn grid_scan_blocks<R: Real>(_p: &Params<R>, s: &mut State<R>) {
    let b = SCAN_BLOCK as usize;
    for (k, sum) in s.block_sums.iter_mut().enumerate() {
        let lo = k * b;
        let hi = (lo + b).min(s.cell_count.len());
        *sum = s.cell_count[lo..hi].iter().sum();
    }
}

/// Exclusive scan of the block sums, in place.
pub fn grid_scan_top<R: Real>(_p: &Params<R>, s: &mut State<R>) {
    let mut acc = 0u32;
    for v in s.block_sums.iter_mut() {
        let x = *v;
        *v = acc;
        acc += x;
    }
}

/// cell_start = exclusive scan of cell_count (plus the total at the end).
pub fn grid_scan_apply<R: Real>(_p: &Params<R>, s: &mut State<R>) {
    let b = SCAN_BLOCK as usize;
    let n = s.cell_count.len();
    for (k, &offset) in s.block_sums.iter().enumerate() {
        let mut acc = offset;
        for c in k * b..((k + 1) * b).min(n) {
            s.cell_start[c] = acc;
            acc += s.cell_count[c];
        }
        if (k + 1) * b >= n {
            s.cell_start[n] = acc;
        }
    }
}

/// Each particle takes a slot in its cell's range. The order within a cell depends on thread
/// timing on the GPU; `grid_sort_cells` makes it deterministic. Leaves cell_count at zero.
pub fn grid_scatter<R: Real>(_p: &Params<R>, s: &mut State<R>) {
    for i in 0..s.pos.len() {
        let c = s.cell_of[i] as usize;
        s.cell_count[c] -= 1;
        let slot = s.cell_start[c] + s.cell_count[c];
        s.sorted[slot as usize] = i as u32;
    }
}

/// Order each cell's particles by id (insertion sort: cells hold a few dozen particles). The
/// sentinel range of inactive particles is left in scatter order, as on the GPU.
pub fn grid_sort_cells<R: Real>(_p: &Params<R>, s: &mut State<R>) {
    let n_ranges = s.cell_start.len() - 2;
    for c in 0..n_ranges {
        let (lo, hi) = (s.cell_start[c] as usize, s.cell_start[c + 1] as usize);
        for k in lo + 1..hi {
            let v = s.sorted[k];
            let key = s.info[v as usize][0];
            let mut m = k;
            while m > lo && s.info[s.sorted[m - 1] as usize][0] > key {
                s.sorted[m] = s.sorted[m - 1];
                m -= 1;
            }
            s.sorted[m] = v;
        }
    }
}

/// Gather particle data into cell order, then list each particle's candidate neighbours for
/// the loops of this step and of the steps after it while the list covers them (and the next
/// step's first drag, which precedes its drift).
pub fn reorder<R: Real>(p: &Params<R>, s: &mut State<R>) {
    let perm = &s.sorted;
    let gather4 =
        |src: &Vec<[R; 4]>| -> Vec<[R; 4]> { perm.par_iter().map(|&j| src[j as usize]).collect() };
    s.pos = gather4(&s.pos);
    s.vel = gather4(&s.vel);
    s.info = perm.iter().map(|&j| s.info[j as usize]).collect();
    let mut list = std::mem::take(&mut s.neighbours);
    list.build(p, s);
    list.kept = true;
    s.neighbours = list;
}

/// Gather what the fluid carries from one step to the next besides [`reorder`]'s fields into
/// the new cell order: `pres` (the density's rate in y, which the walls of the next density
/// loop read: `fluid::fluid_pressure`) and, where `fluid::gradient_in_forces`, the density
/// gradient of the last force loop.
pub fn reorder_fluid<R: Real>(p: &Params<R>, s: &mut State<R>) {
    let perm = &s.sorted;
    if p.density_gradient {
        s.density_gradient = perm
            .par_iter()
            .map(|&j| s.density_gradient[j as usize])
            .collect();
    }
    s.pres = perm.par_iter().map(|&j| s.pres[j as usize]).collect();
}

/// Each particle's candidate neighbours (itself included), in the order of the cell walk: every
/// particle within the support plus a skin ([`Params::list_skin`]) when the list was built.
/// Why: every loop of a step would walk the same (2·reach + 1)^dim cells, of whose candidates
/// about half lie within the support; the list walks them once, and the loops, which each test
/// the distance themselves, visit the pairs within the support in the list's order. While no
/// particle has moved more than [`LIST_SLACK`] of the skin since the build, every pair within
/// the support is still in the list ([`NeighbourList::covers`]), and the step skips the grid
/// and the reorder (`CpuEngine::step`): a particle moves ≈ 0.02 h a step at the CFL limit, so
/// one build serves several steps. Whatever rewrites the state (a snapshot or checkpoint
/// loaded, slots written, a new frame) invalidates it.
#[derive(Clone, Debug)]
pub struct NeighbourList<R> {
    /// One per `CHUNK` particles, built in parallel and kept as built (no merge copy); their
    /// buffers are reused by the next build, which then rarely allocates.
    chunks: Vec<ListChunk>,
    /// Each particle's position when the list was built.
    anchor: Vec<[R; 4]>,
    valid: bool,
    /// Built by `reorder` from the grid of the same positions, so that it may outlast the
    /// step. A list built elsewhere (`ensure`: a pass that walks neighbours before the step's
    /// grid, as a coupled step's first drag does) is built from whatever grid the state holds,
    /// which need not be its own, and serves until the next grid only.
    kept: bool,
    /// Builds so far (`sanso bench` reports them per step).
    pub builds: u64,
}

impl<R> Default for NeighbourList<R> {
    fn default() -> Self {
        NeighbourList {
            chunks: vec![],
            anchor: vec![],
            valid: false,
            kept: false,
            builds: 0,
        }
    }
}

/// The share of the skin a particle may move before the list is rebuilt: half the skin for
/// each of a pair (the two may move towards each other), less 10 % for the rounding of the
/// distances the list was built from.
pub const LIST_SLACK: f64 = 0.45;

/// The pairs of particles `CHUNK·c …`: particle `CHUNK·c + k`'s neighbours are
/// `index[start[k]..start[k + 1]]`.
#[derive(Clone, Debug, Default)]
struct ListChunk {
    start: Vec<u32>,
    /// Its first `start[last]` entries are the list; the rest is room for the next build.
    index: Vec<u32>,
}

/// Particles per parallel chunk of the list's build.
const CHUNK: usize = 512;

/// A list entry is the neighbour's index with its phase (`PHASE_WALL` … `PHASE_SOIL`, two bits)
/// in the top bits: a loop that reads some phases only ([`for_each_neighbour_of`]) passes over
/// the others without loading their positions. Phases do not change while a list is valid
/// (whatever writes particles invalidates it).
const LIST_PHASE_SHIFT: u32 = 30;
const LIST_INDEX_MASK: u32 = (1 << LIST_PHASE_SHIFT) - 1;

/// The set of phases of [`for_each_neighbour_of`]: bit `PHASE_…` for each phase visited.
pub const fn phases(list: &[u32]) -> u32 {
    let mut m = 0;
    let mut k = 0;
    while k < list.len() {
        m |= 1 << list[k];
        k += 1;
    }
    m
}

impl<R: Real> NeighbourList<R> {
    fn build(&mut self, p: &Params<R>, s: &State<R>) {
        assert!(
            s.pos.len() <= LIST_INDEX_MASK as usize + 1,
            "the CPU neighbour list holds at most 2^30 particles"
        );
        let radius = p.support + p.list_skin;
        let s2 = radius * radius;
        let reach = p.list_reach;
        let n = s.pos.len();
        self.chunks.resize_with(n.div_ceil(CHUNK), Default::default);
        let periodic = p.period.iter().any(|&l| l > R::zero());
        self.chunks
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, chunk)| {
                let range = c * CHUNK..((c + 1) * CHUNK).min(n);
                chunk.start.clear();
                let index = &mut chunk.index;
                // Written without a branch on the distance (about half the candidates pass,
                // unpredictably): each candidate is stored, and kept by advancing `len`.
                let mut len = 0usize;
                for i in range {
                    chunk.start.push(len as u32);
                    let xi = s.pos[i];
                    // A wall's loops (`fluid_pressure`, `soil_walls`) read only its fluid and soil
                    // neighbours: its list leaves the walls out, and a wall far from both has none.
                    let wall_i = phase_bits(s.info[i][1]) == PHASE_WALL;
                    walk_cell_rows_within(p, s, i, wall_i, reach, radius, |slots| {
                        if len + slots.len() > index.len() {
                            index.resize((2 * index.len()).max(len + slots.len()).max(4096), 0);
                        }
                        // pair_vector's arithmetic, its seam term only where there is one.
                        let r = |xj: &[R; 4]| {
                            if periodic {
                                pair_vector(p, &xi, xj)
                            } else {
                                [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]]
                            }
                        };
                        let slots_info = &s.info[slots.clone()];
                        if wall_i {
                            for (k, (xj, inf)) in
                                s.pos[slots.clone()].iter().zip(slots_info).enumerate()
                            {
                                let j = slots.start + k;
                                let d = r(xj);
                                let phase = phase_bits(inf[1]);
                                index[len] = j as u32 | phase << LIST_PHASE_SHIFT;
                                len += (dot3(d, d) < s2 && phase != PHASE_WALL) as usize;
                            }
                        } else {
                            for (k, (xj, inf)) in
                                s.pos[slots.clone()].iter().zip(slots_info).enumerate()
                            {
                                let d = r(xj);
                                index[len] = (slots.start + k) as u32
                                    | phase_bits(inf[1]) << LIST_PHASE_SHIFT;
                                len += (dot3(d, d) < s2) as usize;
                            }
                        }
                    });
                }
                chunk.start.push(len as u32);
            });
        self.anchor.clear();
        self.anchor.extend_from_slice(&s.pos);
        self.valid = true;
        self.kept = false;
        self.builds += 1;
    }

    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Whether the list still holds every pair within the support: it is valid, it has a skin,
    /// and no active particle has moved more than [`LIST_SLACK`] of it since the build (nearest
    /// image across a periodic seam) or left the grid (which `grid_count` must see).
    pub fn covers(&self, p: &Params<R>, s: &State<R>) -> bool {
        if !(self.valid && self.kept)
            || p.list_skin <= R::zero()
            || self.anchor.len() != s.pos.len()
        {
            return false;
        }
        let lim = p.list_skin * R::lit(LIST_SLACK);
        let lim2 = lim * lim;
        s.pos
            .par_iter()
            .zip(self.anchor.par_iter())
            .zip(s.info.par_iter())
            .all(|((x, a), inf)| {
                if inf[1] & INACTIVE != 0 {
                    return true;
                }
                let inside = (0..3).all(|k| x[k] >= R::zero() && x[k] <= p.grid_extent[k]);
                let d = pair_vector(p, x, a);
                // Written so that a NaN position fails it.
                inside && dot3(d, d) <= lim2
            })
    }

    /// Build the list if the particles moved since it was last built.
    pub fn ensure(p: &Params<R>, s: &mut State<R>) {
        if !s.neighbours.valid {
            let mut list = std::mem::take(&mut s.neighbours);
            list.build(p, s);
            s.neighbours = list;
        }
    }
}

/// Visit particle `i`'s neighbours within the support, from the neighbour list
/// ([`NeighbourList::ensure`] must have run since the particles last moved). Each loop still
/// tests the distance itself, so that walking the cells would visit the same pairs in the
/// same order.
#[inline(always)]
pub fn for_each_neighbour<R: Real>(p: &Params<R>, s: &State<R>, i: usize, f: impl FnMut(usize)) {
    const EVERY_PHASE: u32 = phases(&[PHASE_WALL, PHASE_WATER, PHASE_AIR, PHASE_SOIL]);
    for_each_neighbour_of(p, s, i, EVERY_PHASE, f)
}

/// [`for_each_neighbour`] restricted to the neighbours whose phase is in `phases` (a
/// [`phases`] set), in the same order: a loop that returns early on the other phases visits
/// the same pairs in the same order, and sums alike to the bit.
#[inline(always)]
pub fn for_each_neighbour_of<R: Real>(
    _p: &Params<R>,
    s: &State<R>,
    i: usize,
    phases: u32,
    mut f: impl FnMut(usize),
) {
    let nb = &s.neighbours;
    assert!(nb.valid, "neighbour list used after the particles moved");
    let chunk = &nb.chunks[i / CHUNK];
    let k = i % CHUNK;
    for &e in &chunk.index[chunk.start[k] as usize..chunk.start[k + 1] as usize] {
        if phases >> (e >> LIST_PHASE_SHIFT) & 1 != 0 {
            f((e & LIST_INDEX_MASK) as usize);
        }
    }
}

/// Position `x` along axis `a` in cells (`u`, the arithmetic of `cell_coords`), a cell's width
/// [m] (`w`) and the margin [cells] that [`cell_gap`] leaves for rounding: 2 % of a cell, and
/// more on long axes, where a coordinate in cells carries more ulps. Same arithmetic as
/// `cell_axis` in shaders/shared/neighbours.wgsl.
#[inline(always)]
pub fn cell_axis<R: Real>(p: &Params<R>, x: &[R; 4], a: usize) -> [R; 3] {
    let (u, w) = if p.period[a] > R::zero() {
        (x[a] * p.cell_inv[a], R::one() / p.cell_inv[a])
    } else {
        (x[a] / p.cell_size, p.cell_size)
    };
    let tol = R::lit(0.02) + R::lit(2.5e-7) * R::lit(p.grid_dims[a] as f64);
    [u, w, tol]
}

/// The gap [m] along one axis between a position (its [`cell_axis`]) in cell `c` and the cell
/// at offset `off` from it, less the margin; 0 for its own cell. Same arithmetic as `cell_gap`
/// in shaders/shared/neighbours.wgsl.
#[inline(always)]
pub fn cell_gap<R: Real>(axis: [R; 3], c: u32, off: i32) -> R {
    if off == 0 {
        return R::zero();
    }
    let [u, w, tol] = axis;
    let k = R::lit((c as i32 + off) as f64);
    let g = if off > 0 { k - u } else { u - (k + R::one()) };
    (g - tol).max(R::zero()) * w
}

/// Visit the slot ranges of the (2·CELL_REACH + 1)^dim cells around particle `i`'s cell that can
/// hold a particle within its support, in the fixed order of the shaders' neighbour loops (z, y
/// outer; one contiguous slot range per row of cells, two across a periodic seam). A row whose
/// cells all lie farther than the support is left out, and each row is trimmed at both ends to
/// the cells within it (the support's sphere meets about 60 % of the 125 cells in 3-D): the
/// particles left out are all beyond the support, so the loops' pairs and their order do not
/// change. With `mobile_only` (a wall's walk) each range is trimmed further to the cells from
/// the first to the last that hold fluid or soil (`cell_mobile`), as `mobile_row_range` in
/// shaders/shared/wall_neighbours.wgsl does: the same fluid and soil neighbours in the same
/// order, without the wall-only cells.
#[inline(always)]
pub fn walk_cell_rows<R: Real>(
    p: &Params<R>,
    s: &State<R>,
    i: usize,
    mobile_only: bool,
    f: impl FnMut(std::ops::Range<usize>),
) {
    walk_cell_rows_within(p, s, i, mobile_only, p.cell_reach, p.support, f)
}

/// [`walk_cell_rows`] out to `radius` [m] over ±`reach` cells (the CPU list's walk, which
/// reaches past the support by the skin).
#[inline(always)]
pub fn walk_cell_rows_within<R: Real>(
    p: &Params<R>,
    s: &State<R>,
    i: usize,
    mobile_only: bool,
    reach: u32,
    radius: R,
    mut f: impl FnMut(std::ops::Range<usize>),
) {
    let x = &s.pos[i];
    let Some(c) = cell_coords(p, x) else {
        return;
    };
    let r = reach as i32;
    let rz = if p.grid_dims[2] > 1 { r } else { 0 };
    let dims = p.grid_dims.map(|d| d as i32);
    let periodic = |a: usize| p.period[a] > R::zero();
    let s2 = radius * radius;
    let axes = [0, 1, 2].map(|a| cell_axis(p, x, a));
    for oz in -rz..=rz {
        let gz = cell_gap(axes[2], c[2], oz);
        for oy in -r..=r {
            let gy = cell_gap(axes[1], c[1], oy);
            let rem = s2 - gy * gy - gz * gz;
            if rem <= R::zero() {
                continue;
            }
            let (mut y, mut z) = (c[1] as i32 + oy, c[2] as i32 + oz);
            if periodic(1) {
                y = (y + dims[1]) % dims[1];
            }
            if periodic(2) {
                z = (z + dims[2]) % dims[2];
            }
            if y < 0 || y >= dims[1] || z < 0 || z >= dims[2] {
                continue;
            }
            let (mut olo, mut ohi) = (-r, r);
            let gx2 = |o: i32| {
                let g = cell_gap(axes[0], c[0], o);
                g * g
            };
            while olo < 0 && gx2(olo) >= rem {
                olo += 1;
            }
            while ohi > 0 && gx2(ohi) >= rem {
                ohi -= 1;
            }
            let row = cell_index(p, [0, y as u32, z as u32]) as usize;
            // The cells of a row are adjacent in the sorted order: one slot range, or two
            // across a periodic seam (the same parts, in the same order, as
            // `neighbour_row_cells` in shaders/shared/neighbours.wgsl).
            let (lo, hi) = (c[0] as i32 + olo, c[0] as i32 + ohi);
            let parts: [(i32, i32); 2] = if !periodic(0) {
                [(lo.max(0), hi.min(dims[0] - 1)), (0, -1)]
            } else if lo < 0 {
                [(0, hi), (lo + dims[0], dims[0] - 1)]
            } else if hi >= dims[0] {
                [(lo, dims[0] - 1), (0, hi - dims[0])]
            } else {
                [(lo, hi), (0, -1)]
            };
            for (a, b) in parts {
                if b < a {
                    continue;
                }
                let (mut a, mut b) = (row + a as usize, row + b as usize + 1);
                if mobile_only {
                    while a < b && s.cell_mobile[a] == 0 {
                        a += 1;
                    }
                    while b > a && s.cell_mobile[b - 1] == 0 {
                        b -= 1;
                    }
                    if a == b {
                        continue;
                    }
                }
                f(s.cell_start[a] as usize..s.cell_start[b] as usize);
            }
        }
    }
}

#[inline]
pub fn dot3<R: Real>(a: [R; 3], b: [R; 3]) -> R {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// [`dot3`] over the first `D` components (a 2-D scene's third is zero: the same sum less an
/// exact zero).
#[inline(always)]
pub fn dot_in<R: Real, const D: usize>(a: [R; 3], b: [R; 3]) -> R {
    if D == 2 {
        a[0] * b[0] + a[1] * b[1]
    } else {
        dot3(a, b)
    }
}

/// The vector from b to a, across the seam of periodic axes (the nearest image). The twin of
/// `pair_vector` in shaders/shared/grid.wgsl.
#[inline]
pub fn pair_vector<R: Real>(p: &Params<R>, a: &[R; 4], b: &[R; 4]) -> [R; 3] {
    pair_vector_in::<R, 3>(p, a, b)
}

/// [`pair_vector`] over the first `D` components (the third zero in 2-D).
#[inline(always)]
pub fn pair_vector_in<R: Real, const D: usize>(p: &Params<R>, a: &[R; 4], b: &[R; 4]) -> [R; 3] {
    let mut r = [
        a[0] - b[0],
        a[1] - b[1],
        if D == 2 { R::zero() } else { a[2] - b[2] },
    ];
    for k in 0..D {
        let l = p.period[k];
        // Within 0.49 of a period r/l rounds to 0 (its rounding cannot reach ½), and r stays:
        // the division and the round (a libm call on baseline x86-64) only near the seam.
        if l > R::zero() && r[k].abs() >= R::lit(0.49) * l {
            r[k] = r[k] - l * (r[k] / l).round();
        }
    }
    r
}
