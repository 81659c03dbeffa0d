//! Steady seepage through a 2-D section, solved on a grid of square cells: the groundwater-flow
//! phase that geotechnical practice computes before a deformation or stability analysis (a
//! finite-element code's "steady-state groundwater flow"), here for the start of an SPH run and
//! for the limit-equilibrium factor of safety of a slope under seepage.
//!
//! The model is the one the SPH pore water reaches at rest: Darcy's law q = −k k_r ∇H for the
//! total head H = z + p/(ρ_w g), and ∇·q = 0 in the soil. The phreatic surface is where p = 0;
//! above it the pores are drained. A cell's relative conductivity k_r is the share of its height
//! that lies below the phreatic surface, k_r = clamp(1/2 + ψ/Δ, ε, 1), with ψ = H − z the
//! pressure head at its centre and Δ the cell's size: a cell that the surface crosses conducts
//! by its saturated part, so the transmissivity of a column is that of its saturated thickness
//! to second order in Δ, and the drained zone keeps a conductivity ε k (ε = 1e-4) that keeps
//! the system regular without carrying flow.
//!
//! Boundaries, face by face: a face on ponded water (a river, a tailwater) holds H at the
//! water's level; a face open to air is a seepage face, where water leaves at p = 0 (H = z of
//! the face) and none enters; walls and the floor carry no flow. The fluxes are two-point
//! differences between cell centres (finite volumes), the conductivity between two soils their
//! harmonic mean, k_r the two cells' mean. Which seepage faces discharge, and k_r, follow the
//! heads: a Picard iteration, each step a conjugate-gradient solve, until the heads move less
//! than a ten-millionth of the head range.
//!
//! Exact checks (tests/seepage.rs): Charny's discharge of a rectangular dam,
//! q = k (h1² − h2²)/(2L), with its seepage face; and, the heads being free of k's magnitude,
//! a discharge proportional to k.

use crate::case::geometry::{body_bounds, body_contains};
use crate::case::{CaseError, CaseFile, PhaseName};
use std::path::Path;

/// The relative conductivity of a drained cell [-].
pub const DRAINED_CONDUCTIVITY: f64 = 1e-4;

/// The cell size of the steady seepage that starts a case's pore water (`steady_seepage`,
/// `pore_water = "steady_seepage"`), as a share of the spacing [-]. A quarter: on cells of half
/// a spacing the main job's raised level drove its landside slope 40 % less far at dp = 0.02
/// (1.6 against 2.8 mm in 0.5 s; Bishop's factor 0.885 against 0.869), for a solve 10× cheaper
/// (0.14 against 1.3 s at dp = 0.01).
pub const START_CELL_SHARE: f64 = 0.25;

/// The steady seepage of every section of a case: in 2-D its one section; in 3-D the x–z
/// section through each lattice row along y, each solved alone (the flow along y between
/// sections is left out: exact where the bodies do not change along y, and the plane-flow
/// approximation of a feature many heights long where they do). Rows that cut the bodies alike
/// share one solve.
#[derive(Clone, Debug)]
pub struct SectionSeepage {
    /// The distinct sections' grids and solutions.
    pub sections: Vec<(SeepageGrid, SeepageSolution)>,
    /// 3-D: the section of each lattice row along y (rows of the spacing from the domain's
    /// y min); empty in 2-D.
    row_section: Vec<usize>,
    /// 3-D: the domain's y min [m] and the rows' spacing [m].
    y0: f64,
    dp: f64,
}

impl SectionSeepage {
    /// The y of each lattice row's section of a 3-D case (its rows along y, each a spacing wide).
    fn section_rows(case: &CaseFile) -> impl Iterator<Item = f64> {
        let dp = case.simulation.spacing;
        let (y0, y1) = (case.domain.min[1], case.domain.max[1]);
        let rows = (((y1 - y0) / dp).round() as usize).max(1);
        (0..rows).map(move |r| y0 + (r as f64 + 0.5) * dp)
    }

    /// Builds (without solving) the sections of `case` with the reservoir at `river_level`:
    /// what `solve_case` would refuse about the level, found before a run reaches the stage.
    pub fn check_level(case: &CaseFile, file: &Path, river_level: f64) -> Result<(), CaseError> {
        let cell = START_CELL_SHARE * case.simulation.spacing;
        if case.simulation.dim == 2 {
            return SeepageGrid::from_case(case, file, cell, Some(river_level)).map(|_| ());
        }
        for y in Self::section_rows(case) {
            SeepageGrid::section_of_case(case, file, cell, Some(river_level), Some(y))?;
        }
        Ok(())
    }

    /// Solves the sections of `case` on cells of `START_CELL_SHARE` of its spacing, with the
    /// reservoir at `river_level` (None: its level at t = 0).
    pub fn solve_case(
        case: &CaseFile,
        file: &Path,
        river_level: Option<f64>,
    ) -> Result<SectionSeepage, CaseError> {
        let dp = case.simulation.spacing;
        let cell = START_CELL_SHARE * dp;
        let solve_grid = |grid: &SeepageGrid| {
            solve(grid)
                .map_err(|e| CaseError::new(file, "bodies", format!("the steady seepage: {e}")))
        };
        if case.simulation.dim == 2 {
            let grid = SeepageGrid::from_case(case, file, cell, river_level)?;
            let sol = solve_grid(&grid)?;
            return Ok(SectionSeepage {
                sections: vec![(grid, sol)],
                row_section: vec![],
                y0: 0.0,
                dp,
            });
        }
        let y0 = case.domain.min[1];
        let mut sections: Vec<(SeepageGrid, SeepageSolution)> = vec![];
        let mut row_section = vec![];
        for y in Self::section_rows(case) {
            let grid = SeepageGrid::section_of_case(case, file, cell, river_level, Some(y))?;
            let same = sections
                .iter()
                .position(|(g, _)| g.cells == grid.cells && g.edges == grid.edges);
            let k = match same {
                Some(k) => k,
                None => {
                    let sol = solve_grid(&grid)?;
                    sections.push((grid, sol));
                    sections.len() - 1
                }
            };
            row_section.push(k);
        }
        Ok(SectionSeepage {
            sections,
            row_section,
            y0,
            dp,
        })
    }

    /// The section that holds the point `x` (the case's coordinates, 2 or 3 of them), and the
    /// point's (x, z) in it.
    pub fn section(&self, x: &[f64]) -> (&(SeepageGrid, SeepageSolution), f64, f64) {
        let z = x[x.len() - 1];
        if self.row_section.is_empty() {
            return (&self.sections[0], x[0], z);
        }
        let r = ((x[1] - self.y0) / self.dp).floor().max(0.0) as usize;
        let k = self.row_section[r.min(self.row_section.len() - 1)];
        (&self.sections[k], x[0], z)
    }

    /// [`SeepageSolution::pressure_head`] in the section that holds `x`.
    pub fn pressure_head(&self, x: &[f64]) -> Option<f64> {
        let ((grid, sol), a, z) = self.section(x);
        sol.pressure_head(grid, a, z)
    }

    /// [`SeepageSolution::pressure_head_near`] in the section that holds `x`.
    pub fn pressure_head_near(&self, x: &[f64]) -> Option<f64> {
        let ((grid, sol), a, z) = self.section(x);
        sol.pressure_head_near(grid, a, z)
    }
}

/// What a cell of the grid is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SeepageCell {
    /// Soil of hydraulic conductivity k [m/s] and porosity n [-] (the water a cell stores
    /// between drained and saturated, in transient seepage).
    Soil { k: f64, n: f64 },
    /// Ponded water whose surface is at `head` [m]; `source` numbers the water body (0: the
    /// reservoir, 1…: the drains in their order).
    Ponded { head: f64, source: usize },
    /// Open to air: a soil face beside it is a seepage face.
    Air,
    /// No flow across.
    Wall,
}

/// A regular grid of square cells over a vertical section (x, z).
#[derive(Clone, Debug)]
pub struct SeepageGrid {
    /// The lower left corner of cell (0, 0) [m].
    pub origin: [f64; 2],
    /// The cells' size Δ [m].
    pub cell: f64,
    pub nx: usize,
    pub nz: usize,
    /// Cell (i, j) at i + j nx.
    pub cells: Vec<SeepageCell>,
    /// Beyond the grid's x-, x+, z- and z+ edges.
    pub edges: [SeepageCell; 4],
}

/// Heads and discharges of the steady state.
#[derive(Clone, Debug)]
pub struct SeepageSolution {
    /// Total head H of each soil cell [m]; NaN elsewhere.
    pub head: Vec<f64>,
    /// Per water body (the `source` of its cells): the discharge entering the soil from it
    /// [m²/s, per unit width].
    pub inflow: Vec<f64>,
    /// Per water body: the discharge leaving the soil into it [m²/s].
    pub outflow: Vec<f64>,
    /// The discharge leaving through seepage faces, into air [m²/s].
    pub seepage_face: f64,
    /// The lowest and highest point of the faces it leaves through [m] (x, z of each face's
    /// middle); None when no water leaves into air.
    pub seepage_face_extent: Option<[[f64; 2]; 2]>,
    /// Picard iterations taken.
    pub iterations: usize,
}

impl SeepageGrid {
    pub fn index(&self, i: usize, j: usize) -> usize {
        i + j * self.nx
    }

    /// The centre of cell (i, j) [m].
    pub fn centre(&self, i: usize, j: usize) -> [f64; 2] {
        [
            self.origin[0] + (i as f64 + 0.5) * self.cell,
            self.origin[1] + (j as f64 + 0.5) * self.cell,
        ]
    }

    /// The cell across face `f` (0: x−, 1: x+, 2: z−, 3: z+) of cell (i, j).
    fn across(&self, i: usize, j: usize, f: usize) -> (SeepageCell, Option<usize>) {
        let (di, dj) = [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)][f];
        let (a, b) = (i as i64 + di, j as i64 + dj);
        if a < 0 || b < 0 || a >= self.nx as i64 || b >= self.nz as i64 {
            return (self.edges[f], None);
        }
        let c = self.index(a as usize, b as usize);
        (self.cells[c], Some(c))
    }

    /// The grid of a case's 2-D section at cell size `cell`: soil where a soil body with a
    /// hydraulic conductivity holds the cell's centre (the last such body), ponded water below
    /// the reservoir's and the drains' levels at `t` [s] (or, for the reservoir, `river_level`)
    /// wherever that water reaches from its zone without crossing soil or a wall, air elsewhere.
    /// The domain's walled faces are walls; its open faces are air.
    pub fn from_case(
        case: &CaseFile,
        file: &Path,
        cell: f64,
        river_level: Option<f64>,
    ) -> Result<SeepageGrid, CaseError> {
        Self::section_of_case(case, file, cell, river_level, None)
    }

    /// As [`from_case`](Self::from_case), for the vertical x–z section at `y` [m] of a 3-D case
    /// (None in 2-D): the cells are the bodies' and the water zones' cut by that plane.
    pub fn section_of_case(
        case: &CaseFile,
        file: &Path,
        cell: f64,
        river_level: Option<f64>,
        y: Option<f64>,
    ) -> Result<SeepageGrid, CaseError> {
        let dim = case.simulation.dim as usize;
        match (dim, y) {
            (2, None) => {}
            (3, Some(y)) => {
                let (lo, hi) = (case.domain.min[1], case.domain.max[1]);
                if !(y >= lo && y < hi) {
                    return Err(CaseError::new(
                        file,
                        "(y)",
                        format!(
                            "the section's y = {y} m lies outside the domain's y range [{lo}, {hi})"
                        ),
                    ));
                }
            }
            (2, Some(_)) => {
                return Err(CaseError::new(
                    file,
                    "(y)",
                    "a 2-D case is its own section: leave out the section's y",
                ));
            }
            (3, None) => {
                return Err(CaseError::new(
                    file,
                    "simulation.dim",
                    "a 3-D case's steady seepage is solved on its x–z sections: give the section's y",
                ));
            }
            _ => {
                return Err(CaseError::new(
                    file,
                    "simulation.dim",
                    "steady seepage is solved on 2-D sections (of a 2-D case, or along y of a 3-D one)",
                ));
            }
        }
        // A section's flow stays in its plane: an axis along it may not wrap around, the axis
        // across (y, in 3-D) may.
        if case.domain.periodic.iter().any(|a| dim == 2 || a != "y") {
            return Err(CaseError::new(
                file,
                "domain.periodic",
                "steady seepage needs a closed section: only y of a 3-D case may be periodic",
            ));
        }
        if let Some(g) = &case.simulation.gravity {
            if g[..dim - 1].iter().any(|&c| c != 0.0) || g[dim - 1] >= 0.0 {
                return Err(CaseError::new(
                    file,
                    "simulation.gravity",
                    "steady seepage takes the head along the vertical: gravity must point down the last axis",
                ));
            }
        }
        if cell.is_nan() || cell <= 0.0 {
            return Err(CaseError::new(file, "(cell)", "the cell size must be > 0"));
        }
        let v = dim - 1;
        let (dmin, dmax) = (&case.domain.min, &case.domain.max);
        // A point of the section in the case's coordinates.
        let point = |x: [f64; 2]| -> Vec<f64> {
            match y {
                Some(y) => vec![x[0], y, x[1]],
                None => vec![x[0], x[1]],
            }
        };
        let nx = ((dmax[0] - dmin[0]) / cell).round() as usize;
        let nz = ((dmax[v] - dmin[v]) / cell).round() as usize;
        if nx < 2 || nz < 2 || nx * nz > 20_000_000 {
            return Err(CaseError::new(
                file,
                "(cell)",
                format!("the cell size gives a {nx} × {nz} grid: choose one with 2 … 2e7 cells"),
            ));
        }
        let mut grid = SeepageGrid {
            origin: [dmin[0], dmin[v]],
            cell,
            nx,
            nz,
            cells: vec![SeepageCell::Air; nx * nz],
            edges: [SeepageCell::Air; 4],
        };
        let faces = if dim == 3 {
            ["x-", "x+", "z-", "z+"]
        } else {
            ["x-", "x+", "y-", "y+"]
        };
        for (f, name) in faces.iter().enumerate() {
            if case.domain.walls.iter().any(|w| w == name) {
                grid.edges[f] = SeepageCell::Wall;
            }
        }
        let mut any_soil = false;
        for b in &case.bodies {
            let m = &case.materials[&b.material];
            if m.phase != PhaseName::Soil {
                continue;
            }
            let Some(k) = m.hydraulic_conductivity else {
                continue;
            };
            let n = crate::case::soil_porosity(m).unwrap_or(0.0);
            let (lo, hi) = body_bounds(b, dim, dmin, dmax);
            for j in 0..nz {
                for i in 0..nx {
                    let x = point(grid.centre(i, j));
                    if body_contains(b, &x, &lo, &hi) {
                        let c = grid.index(i, j);
                        grid.cells[c] = SeepageCell::Soil { k, n };
                        any_soil = true;
                    }
                }
            }
        }
        if !any_soil {
            return Err(CaseError::new(
                file,
                "bodies",
                "no soil with a hydraulic_conductivity fills a cell of the seepage grid",
            ));
        }
        // The water bodies: each flooded from its zone up to its level.
        let mut waters: Vec<(&crate::case::BoxShape, f64)> = vec![];
        if let Some(r) = &case.reservoir {
            let level =
                river_level.unwrap_or_else(|| crate::reservoir::level_at_table(&r.level, 0.0));
            waters.push((&r.zone, level));
        } else if river_level.is_some() {
            return Err(CaseError::new(
                file,
                "reservoir",
                "a river level was given but the case has no reservoir",
            ));
        }
        for d in &case.drains {
            waters.push((&d.zone, crate::reservoir::level_at_table(&d.level, 0.0)));
        }
        if waters.is_empty() {
            return Err(CaseError::new(
                file,
                "reservoir",
                "steady seepage needs a head: a reservoir or a drain holding a level",
            ));
        }
        for (source, (zone, level)) in waters.into_iter().enumerate() {
            // In 3-D a zone that this section does not cut floods nothing of it.
            if let Some(y) = y {
                if y < zone.min[1] || y >= zone.max[1] {
                    continue;
                }
            }
            // The reservoir (the river) floods first: the grid before it is the bare section.
            let bare = (source == 0 && case.reservoir.is_some()).then(|| grid.clone());
            grid.flood(zone, level, source);
            if let Some(bare) = bare {
                if let Some(crest) = grid.spilled_over(&bare, zone, level) {
                    return Err(CaseError::new(
                        file,
                        "reservoir.level",
                        format!(
                            "the river at {level} m stands over the soil's top ({crest} m) and would pond on its far side: \
                             a steady seepage under overflowing water is not solved; take the steady seepage of the river \
                             at the crest and raise it after (a stage's level table [[0, crest], [t, over]], docs/CASES.md)"
                        ),
                    ));
                }
            }
        }
        Ok(grid)
    }

    /// Marks ponded at `level` every non-soil cell below it that water reaches from the cells
    /// of `zone` without crossing soil or a wall (4-connected).
    fn flood(&mut self, zone: &crate::case::BoxShape, level: f64, source: usize) {
        let v = zone.min.len() - 1;
        let mut stack = vec![];
        for j in 0..self.nz {
            for i in 0..self.nx {
                let x = self.centre(i, j);
                let inside = x[0] >= zone.min[0]
                    && x[0] < zone.max[0]
                    && x[1] >= zone.min[v]
                    && x[1] < zone.max[v];
                if inside && x[1] < level && self.cells[self.index(i, j)] == SeepageCell::Air {
                    stack.push((i, j));
                }
            }
        }
        while let Some((i, j)) = stack.pop() {
            let c = self.index(i, j);
            if self.cells[c] != SeepageCell::Air || self.centre(i, j)[1] >= level {
                continue;
            }
            self.cells[c] = SeepageCell::Ponded {
                head: level,
                source,
            };
            if i > 0 {
                stack.push((i - 1, j));
            }
            if i + 1 < self.nx {
                stack.push((i + 1, j));
            }
            if j > 0 {
                stack.push((i, j - 1));
            }
            if j + 1 < self.nz {
                stack.push((i, j + 1));
            }
        }
    }

    /// Whether the river at `level` flooded from `zone` into this grid (`before`: the grid
    /// without it) reached, over the soil's top, cells below that top that it cannot reach at the top's
    /// height (the far side of a levee it overflows): the soil's top [m], else None. An
    /// overflow is a thin sheet, not a pond at the river's level.
    fn spilled_over(
        &self,
        before: &SeepageGrid,
        zone: &crate::case::BoxShape,
        level: f64,
    ) -> Option<f64> {
        let top = (0..self.nz)
            .flat_map(|j| (0..self.nx).map(move |i| (i, j)))
            .filter(|&(i, j)| matches!(self.cells[self.index(i, j)], SeepageCell::Soil { .. }))
            .map(|(i, j)| self.centre(i, j)[1] + 0.5 * self.cell)
            .fold(f64::NEG_INFINITY, f64::max);
        if level <= top {
            return None;
        }
        let mut at_top = before.clone();
        at_top.flood(zone, top, 0);
        let spilled = (0..self.nz).any(|j| {
            (0..self.nx).any(|i| {
                let c = self.index(i, j);
                self.centre(i, j)[1] < top
                    && matches!(self.cells[c], SeepageCell::Ponded { source: 0, .. })
                    && at_top.cells[c] == SeepageCell::Air
            })
        });
        spilled.then_some(top)
    }

    fn sources(&self) -> usize {
        let mut n = 0;
        for c in self.cells.iter().chain(self.edges.iter()) {
            if let SeepageCell::Ponded { source, .. } = c {
                n = n.max(source + 1);
            }
        }
        n
    }
}

/// k_r of a cell whose centre has pressure head ψ [m], for cells of size Δ [m].
pub fn relative_conductivity(psi: f64, cell: f64) -> f64 {
    (0.5 + psi / cell).clamp(DRAINED_CONDUCTIVITY, 1.0)
}

/// One face of a soil cell in the linear system of a Picard step.
#[derive(Clone, Copy)]
enum Face {
    None,
    /// To the unknown `v` with this conductance [m/s].
    Soil(usize, f64),
    /// To a fixed head: (conductance [m/s], head [m]).
    Fixed(f64, f64),
}

/// Solves for the steady heads. Errors when the grid has no soil or the iteration does not
/// settle.
pub fn solve(grid: &SeepageGrid) -> Result<SeepageSolution, String> {
    iterate(grid, None)
}

/// The saturated share S of a cell whose centre has pressure head ψ [m] (cells of size Δ): the
/// water it holds is n S Δ² per unit width. k_r is S, kept above ε.
pub fn saturated_share(psi: f64, cell: f64) -> f64 {
    (0.5 + psi / cell).clamp(0.0, 1.0)
}

/// One implicit Euler step of transient seepage over `dt` [s] from `before` (the heads of the
/// same grid's soil cells a step earlier; the boundaries are `grid`'s, those at the step's end):
/// each soil cell stores n S Δ² of water, and n Δ² (S − S_before)/dt is the net inflow of its
/// faces. Below the phreatic surface the water is incompressible (S = 1); the surface moves by
/// the cells it crosses filling and draining (n is the specific yield). Picard iterations on
/// the storage linearised in the head along its chord from the step's start (a modified Picard
/// in the manner of Celia et al. 1990: the stored water is conserved to the iteration's
/// tolerance).
pub fn step(
    grid: &SeepageGrid,
    before: &SeepageSolution,
    dt: f64,
) -> Result<SeepageSolution, String> {
    iterate(grid, Some((before, dt)))
}

fn iterate(
    grid: &SeepageGrid,
    storage: Option<(&SeepageSolution, f64)>,
) -> Result<SeepageSolution, String> {
    let d = grid.cell;
    let mut unknown = vec![usize::MAX; grid.cells.len()];
    let mut soil = vec![];
    for j in 0..grid.nz {
        for i in 0..grid.nx {
            let c = grid.index(i, j);
            if let SeepageCell::Soil { .. } = grid.cells[c] {
                unknown[c] = soil.len();
                soil.push((i, j, c));
            }
        }
    }
    let n = soil.len();
    if n == 0 {
        return Err("no soil cell".into());
    }
    let heads: Vec<f64> = grid
        .cells
        .iter()
        .chain(grid.edges.iter())
        .filter_map(|c| match c {
            SeepageCell::Ponded { head, .. } => Some(*head),
            _ => None,
        })
        .collect();
    if heads.is_empty() {
        return Err("no ponded water touches the grid: no head drives the flow".into());
    }
    let h_max = heads.iter().cloned().fold(f64::MIN, f64::max);
    let z_of = |u: usize| grid.centre(soil[u].0, soil[u].1)[1];
    let z_min = (0..n).map(z_of).fold(f64::MAX, f64::min);
    let scale = (h_max - z_min).max(d);
    // Steady: saturated everywhere at the highest head, and the Picard iteration drains from
    // above. Transient: from the step's start.
    let mut h = vec![h_max; n];
    let mut stored_before = vec![0.0; n];
    let mut before_psi = vec![0.0; n];
    if let Some((before, _)) = storage {
        for u in 0..n {
            let c = soil[u].2;
            h[u] = before.head[c];
            before_psi[u] = h[u] - z_of(u);
            stored_before[u] = saturated_share(before_psi[u], d);
        }
    }
    let mut faces = vec![[Face::None; 4]; n];
    let mut diag = vec![0.0; n];
    let mut rhs = vec![0.0; n];
    let mut last_active: Vec<bool> = vec![];
    let (mut omega, mut last_change) = (0.7, f64::MAX);
    let max_iterations = 2000;
    for iteration in 1..=max_iterations {
        let kr: Vec<f64> = (0..n)
            .map(|u| relative_conductivity(h[u] - z_of(u), d))
            .collect();
        let mut active = vec![];
        for u in 0..n {
            let (i, j, c) = soil[u];
            let SeepageCell::Soil { k, n: porosity } = grid.cells[c] else {
                unreachable!()
            };
            let zc = z_of(u);
            diag[u] = 0.0;
            rhs[u] = 0.0;
            for f in 0..4 {
                let (other, oc) = grid.across(i, j, f);
                faces[u][f] = match other {
                    SeepageCell::Soil { k: k2, .. } => {
                        let v = unknown[oc.unwrap()];
                        let kf = 2.0 * k * k2 / (k + k2) * 0.5 * (kr[u] + kr[v]);
                        Face::Soil(v, kf)
                    }
                    SeepageCell::Ponded { head, .. } => Face::Fixed(2.0 * k, head),
                    SeepageCell::Air => {
                        // The face's height: its middle for a side face, the top for an upper
                        // face, the bottom for a lower one.
                        let zf = zc + [0.0, 0.0, -0.5, 0.5][f] * d;
                        let on = h[u] > zf;
                        active.push(on);
                        if on {
                            Face::Fixed(2.0 * k, zf)
                        } else {
                            Face::None
                        }
                    }
                    SeepageCell::Wall => Face::None,
                };
                match faces[u][f] {
                    Face::Soil(_, kf) => diag[u] += kf,
                    Face::Fixed(cf, hf) => {
                        diag[u] += cf;
                        rhs[u] += cf * hf;
                    }
                    Face::None => {}
                }
            }
            if let Some((_, dt)) = storage {
                // n Δ² (S(ψ) − S_before)/dt with S(ψ) ≈ S(ψ_m) + C (H − H_m), C the chord of S
                // from the step's start to the iterate (its slope where they coincide): a cell
                // wetting from drained, whose tangent is 0 on either side of its ramp, would
                // otherwise swing between empty and full.
                let psi = h[u] - zc;
                let share = saturated_share(psi, d);
                let psi_before = before_psi[u];
                let slope = if (psi - psi_before).abs() > 1e-9 * d {
                    (share - stored_before[u]) / (psi - psi_before)
                } else if share > 0.0 && share < 1.0 {
                    1.0 / d
                } else {
                    0.0
                };
                let a = porosity * d * d / dt;
                diag[u] += a * slope;
                rhs[u] += a * (stored_before[u] - share + slope * h[u]);
            }
            if diag[u] == 0.0 {
                // A soil cell closed on all sides by walls: it keeps its head.
                diag[u] = 1.0;
                rhs[u] = h[u];
            }
        }
        let mut next = h.clone();
        conjugate_gradient(&faces, &diag, &rhs, &mut next, 1e-10 * scale);
        // Under-relaxed: k_r and the seepage faces follow the heads, and a full step can
        // flip a cell back and forth across the phreatic surface. Where the heads' change
        // stops falling (a cell swinging across its ramp), the relaxation tightens.
        let mut change: f64 = 0.0;
        for u in 0..n {
            let s = omega * (next[u] - h[u]);
            change = change.max(s.abs());
            h[u] += s;
        }
        if iteration > 10 && change > 0.95 * last_change {
            omega = (0.7 * omega).max(0.05);
        }
        last_change = change;
        let settled = active == last_active;
        last_active = active;
        if settled && change < 1e-7 * scale {
            return Ok(discharges(grid, &soil, h, iteration));
        }
    }
    Err(format!(
        "the seepage iteration did not settle in {max_iterations} steps"
    ))
}

/// y = A x for the system of `faces` and `diag`.
fn apply(faces: &[[Face; 4]], diag: &[f64], x: &[f64], y: &mut [f64]) {
    for u in 0..x.len() {
        let mut s = diag[u] * x[u];
        for f in &faces[u] {
            if let Face::Soil(v, kf) = f {
                s -= kf * x[*v];
            }
        }
        y[u] = s;
    }
}

/// Jacobi-preconditioned conjugate gradients, from `x` as given, until the residual's largest
/// component over the diagonal (a head) is under `tol` [m].
fn conjugate_gradient(faces: &[[Face; 4]], diag: &[f64], b: &[f64], x: &mut [f64], tol: f64) {
    let n = x.len();
    let mut r = vec![0.0; n];
    apply(faces, diag, x, &mut r);
    for u in 0..n {
        r[u] = b[u] - r[u];
    }
    let mut z: Vec<f64> = (0..n).map(|u| r[u] / diag[u]).collect();
    let mut p = z.clone();
    let mut rz: f64 = (0..n).map(|u| r[u] * z[u]).sum();
    let mut ap = vec![0.0; n];
    for _ in 0..20 * n + 100 {
        if z.iter().all(|v| v.abs() < tol) {
            return;
        }
        apply(faces, diag, &p, &mut ap);
        let pap: f64 = (0..n).map(|u| p[u] * ap[u]).sum();
        if pap <= 0.0 {
            return;
        }
        let a = rz / pap;
        for u in 0..n {
            x[u] += a * p[u];
            r[u] -= a * ap[u];
            z[u] = r[u] / diag[u];
        }
        let rz_next: f64 = (0..n).map(|u| r[u] * z[u]).sum();
        let beta = rz_next / rz;
        rz = rz_next;
        for u in 0..n {
            p[u] = z[u] + beta * p[u];
        }
    }
}

fn discharges(
    grid: &SeepageGrid,
    soil: &[(usize, usize, usize)],
    h: Vec<f64>,
    iterations: usize,
) -> SeepageSolution {
    let d = grid.cell;
    let sources = grid.sources();
    let mut inflow = vec![0.0; sources];
    let mut outflow = vec![0.0; sources];
    let mut seepage_face = 0.0;
    let mut extent: Option<[[f64; 2]; 2]> = None;
    let mut head = vec![f64::NAN; grid.cells.len()];
    for (u, &(i, j, c)) in soil.iter().enumerate() {
        head[c] = h[u];
        let SeepageCell::Soil { k, .. } = grid.cells[c] else {
            unreachable!()
        };
        let zc = grid.centre(i, j)[1];
        for f in 0..4 {
            match grid.across(i, j, f).0 {
                SeepageCell::Ponded { head: hp, source } => {
                    // The flux into the soil per unit width: conductance × head difference,
                    // the face Δ long and the centre Δ/2 away.
                    let q = 2.0 * k * (hp - h[u]);
                    if q > 0.0 {
                        inflow[source] += q;
                    } else {
                        outflow[source] -= q;
                    }
                }
                SeepageCell::Air => {
                    let zf = zc + [0.0, 0.0, -0.5, 0.5][f] * d;
                    if h[u] > zf {
                        seepage_face += 2.0 * k * (h[u] - zf);
                        let xf = grid.centre(i, j)[0] + [-0.5, 0.5, 0.0, 0.0][f] * d;
                        let e = extent.get_or_insert([[xf, zf], [xf, zf]]);
                        if zf < e[0][1] {
                            e[0] = [xf, zf];
                        }
                        if zf > e[1][1] {
                            e[1] = [xf, zf];
                        }
                    }
                }
                _ => {}
            }
        }
    }
    SeepageSolution {
        head,
        inflow,
        outflow,
        seepage_face,
        seepage_face_extent: extent,
        iterations,
    }
}

impl SeepageSolution {
    /// The pressure head ψ = H − z [m] at a point of the section, from the head of the soil cell
    /// that holds it (None outside soil).
    pub fn pressure_head(&self, grid: &SeepageGrid, x: f64, z: f64) -> Option<f64> {
        let i = ((x - grid.origin[0]) / grid.cell).floor();
        let j = ((z - grid.origin[1]) / grid.cell).floor();
        if i < 0.0 || j < 0.0 || i >= grid.nx as f64 || j >= grid.nz as f64 {
            return None;
        }
        let hc = self.head[grid.index(i as usize, j as usize)];
        (!hc.is_nan()).then_some(hc - z)
    }

    /// The pressure head at (x, z) as `pressure_head` gives it, or, where the cell holding the
    /// point is not soil (a particle site on a slope's surface whose cell's centre lies outside
    /// it), from the head of the nearest soil cell within two cells. None farther from soil.
    pub fn pressure_head_near(&self, grid: &SeepageGrid, x: f64, z: f64) -> Option<f64> {
        if let Some(psi) = self.pressure_head(grid, x, z) {
            return Some(psi);
        }
        let i = ((x - grid.origin[0]) / grid.cell).floor() as i64;
        let j = ((z - grid.origin[1]) / grid.cell).floor() as i64;
        let mut best: Option<(f64, f64)> = None;
        for b in j - 2..=j + 2 {
            for a in i - 2..=i + 2 {
                if a < 0 || b < 0 || a >= grid.nx as i64 || b >= grid.nz as i64 {
                    continue;
                }
                let hc = self.head[grid.index(a as usize, b as usize)];
                if hc.is_nan() {
                    continue;
                }
                let c = grid.centre(a as usize, b as usize);
                let d2 = (c[0] - x).powi(2) + (c[1] - z).powi(2);
                if best.is_none_or(|(d, _)| d2 < d) {
                    best = Some((d2, hc));
                }
            }
        }
        best.map(|(_, hc)| hc - z)
    }

    /// The phreatic surface, one point per grid column that holds soil: the height at which
    /// the column's saturated share ends (its cells' k_r summed from the bottom of the soil),
    /// as (x, z) [m]. Columns whose soil is drained throughout are left out.
    pub fn phreatic_line(&self, grid: &SeepageGrid) -> Vec<[f64; 2]> {
        let mut line = vec![];
        for i in 0..grid.nx {
            let mut top: Option<f64> = None;
            for j in 0..grid.nz {
                let hc = self.head[grid.index(i, j)];
                if hc.is_nan() {
                    continue;
                }
                let zc = grid.centre(i, j)[1];
                let kr = (0.5 + (hc - zc) / grid.cell).clamp(0.0, 1.0);
                if kr > 0.0 {
                    top = Some(zc - 0.5 * grid.cell + kr * grid.cell);
                }
            }
            if let Some(z) = top {
                line.push([grid.centre(i, 0)[0], z]);
            }
        }
        line
    }

    /// Total discharge in and out [m²/s], and their mismatch relative to the larger.
    pub fn balance(&self) -> (f64, f64, f64) {
        let q_in: f64 = self.inflow.iter().sum();
        let q_out: f64 = self.outflow.iter().sum::<f64>() + self.seepage_face;
        (
            q_in,
            q_out,
            (q_in - q_out).abs() / q_in.max(q_out).max(1e-300),
        )
    }
}

/// What `sanso seepage` writes: seepage.json and seepage_p.png.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SeepageReport {
    /// 3-D cases: the y of the x–z section solved [m].
    pub section_y: Option<f64>,
    /// The cell size Δ [m].
    pub cell: f64,
    /// The grid's columns and rows.
    pub grid: [usize; 2],
    /// The reservoir's level the heads were solved for [m] (None without a reservoir).
    pub river_level: Option<f64>,
    /// Per water body (the reservoir first, then the drains): its name, its level [m], the
    /// discharge entering the soil from it and leaving into it [m²/s].
    pub waters: Vec<WaterBalance>,
    /// The discharge through seepage faces, into air [m²/s].
    pub seepage_face: f64,
    /// The lowest and the highest point water leaves into air from, (x, z) [m].
    pub seepage_face_extent: Option<[[f64; 2]; 2]>,
    /// |in − out| / max(in, out) [-].
    pub mismatch: f64,
    pub iterations: usize,
    /// The phreatic surface, (x, z) per grid column [m].
    pub phreatic_line: Vec<[f64; 2]>,
    /// Bishop's factor of the slope asked for, under this seepage.
    pub slope: Option<SlopeFactor>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct WaterBalance {
    pub name: String,
    pub level: f64,
    pub inflow: f64,
    pub outflow: f64,
}

/// Solves a case's steady seepage (the reservoir at `river_level`, default its level at t = 0)
/// on cells of size `cell` (default a quarter of the case's spacing), with Bishop's factor of
/// the slope `slope` = (the circles' entry and exit range [m], the direction of sliding ±1)
/// when asked, and writes seepage.json and a picture of the pore pressure into `out`.
pub fn seepage_report(
    case: &CaseFile,
    file: &Path,
    cell: Option<f64>,
    river_level: Option<f64>,
    slope: Option<([f64; 2], f64)>,
    section_y: Option<f64>,
    out: Option<&Path>,
) -> anyhow::Result<(SeepageReport, SeepageGrid, SeepageSolution)> {
    let cell = cell.unwrap_or(0.25 * case.simulation.spacing);
    let grid = SeepageGrid::section_of_case(case, file, cell, river_level, section_y)?;
    let sol = solve(&grid).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
    let mut waters = vec![];
    if let Some(r) = &case.reservoir {
        waters.push((
            "reservoir".to_string(),
            river_level.unwrap_or(crate::reservoir::level_at_table(&r.level, 0.0)),
        ));
    }
    for d in &case.drains {
        waters.push((
            d.name.clone(),
            crate::reservoir::level_at_table(&d.level, 0.0),
        ));
    }
    let waters = waters
        .into_iter()
        .enumerate()
        .map(|(s, (name, level))| WaterBalance {
            name,
            level,
            inflow: sol.inflow.get(s).copied().unwrap_or(0.0),
            outflow: sol.outflow.get(s).copied().unwrap_or(0.0),
        })
        .collect();
    let (_, _, mismatch) = sol.balance();
    let report = SeepageReport {
        section_y,
        cell,
        grid: [grid.nx, grid.nz],
        river_level: case
            .reservoir
            .as_ref()
            .map(|r| river_level.unwrap_or(crate::reservoir::level_at_table(&r.level, 0.0))),
        waters,
        seepage_face: sol.seepage_face,
        seepage_face_extent: sol.seepage_face_extent,
        mismatch,
        iterations: sol.iterations,
        phreatic_line: sol.phreatic_line(&grid),
        slope: match slope {
            Some((range, facing)) => Some(slope_factor(case, file, &grid, &sol, range, facing)?),
            None => None,
        },
    };
    if let Some(out) = out {
        std::fs::create_dir_all(out)?;
        crate::output::write_atomic(
            &out.join("seepage.json"),
            serde_json::to_string_pretty(&report)?.as_bytes(),
        )?;
        write_pressure_picture(case, file, &grid, &sol, &report, &out.join("seepage_p.png"))?;
    }
    Ok((report, grid, sol))
}

/// The pore pressure ρ_w g ψ of each soil cell (drained cells at their suction-free 0), the
/// phreatic line over it.
fn write_pressure_picture(
    case: &CaseFile,
    file: &Path,
    grid: &SeepageGrid,
    sol: &SeepageSolution,
    report: &SeepageReport,
    path: &Path,
) -> anyhow::Result<()> {
    let rho_w = water_density(case);
    let g = gravity_magnitude(case);
    let mut points = vec![];
    let mut values = vec![];
    for j in 0..grid.nz {
        for i in 0..grid.nx {
            let hc = sol.head[grid.index(i, j)];
            if hc.is_nan() {
                continue;
            }
            let x = grid.centre(i, j);
            points.push([x[0] as f32, x[1] as f32]);
            values.push((rho_w * g * (hc - x[1])).max(0.0) as f32);
        }
    }
    let line: Vec<[f32; 2]> = report
        .phreatic_line
        .iter()
        .map(|p| [p[0] as f32, p[1] as f32])
        .collect();
    let name = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let title = format!(
        "{name}   steady seepage, q = {:.3e} m2/s",
        report.waters.iter().map(|w| w.inflow).sum::<f64>()
    );
    let spec = crate::output::picture::PictureSpec {
        width_px: case.output.picture_width.max(400),
        box_min: [case.domain.min[0], case.domain.min[1]],
        box_max: [case.domain.max[0], case.domain.max[1]],
        points: &points,
        values: &values,
        radius_m: 0.6 * grid.cell,
        field_name: "p",
        units: "Pa",
        title: &title,
        range: None,
        colormap: crate::output::picture::Colormap::Viridis,
        arrows: None,
        polylines: &[line],
    };
    crate::output::picture::write_png(&spec, path)?;
    Ok(())
}

/// ρ_w of the case's water [kg/m³] (its first water material; 1000 without one).
fn water_density(case: &CaseFile) -> f64 {
    case.materials
        .values()
        .find(|m| m.phase == PhaseName::Water)
        .map(|m| m.density)
        .unwrap_or(1000.0)
}

/// |g| of the case [m/s²] (9.81 by default).
pub fn gravity_magnitude(case: &CaseFile) -> f64 {
    match &case.simulation.gravity {
        Some(g) => g.iter().map(|c| c * c).sum::<f64>().sqrt(),
        None => 9.81,
    }
}

/// Bishop's least factor of safety of the section's slope under this steady seepage.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SlopeFactor {
    /// F [-].
    pub factor: f64,
    /// The critical circle: centre x, centre z, radius [m].
    pub circle: [f64; 3],
    /// Where it enters and leaves the ground [m].
    pub entry_exit: [f64; 2],
    /// The search limits the circle's entry and exit kept to [m], and the direction of
    /// sliding (+1: toward +x).
    pub x_range: [f64; 2],
    pub facing: f64,
}

/// The least Bishop factor (src/limit_equilibrium.rs) of circles entering and leaving the ground
/// within `x_range` and sliding toward `facing` (±1 along x), with the soil moist (ρ̄_s g) above
/// the phreatic surface and saturated ((ρ̄_s + n ρ_w) g) below it, and the pore pressure
/// ρ_w g ψ of the steady heads; c and tan φ of the section's soil. Its soils may differ only in
/// their hydraulic conductivity.
pub fn slope_factor(
    case: &CaseFile,
    file: &Path,
    grid: &SeepageGrid,
    sol: &SeepageSolution,
    x_range: [f64; 2],
    facing: f64,
) -> Result<SlopeFactor, CaseError> {
    let soils: Vec<&crate::case::Material> = case
        .bodies
        .iter()
        .map(|b| &case.materials[&b.material])
        .filter(|m| m.phase == PhaseName::Soil)
        .collect();
    let Some(soil) = soils.first() else {
        return Err(CaseError::new(
            file,
            "bodies",
            "no soil body: no slope to analyse",
        ));
    };
    // Soils that differ only in their conductivity (a permeable lens) are one soil to the
    // slices: the strength and the weight are what they sum.
    let same_slices = |m: &crate::case::Material| {
        m.density == soil.density
            && m.cohesion == soil.cohesion
            && crate::case::soil_friction_angle(m) == crate::case::soil_friction_angle(soil)
            && crate::case::soil_porosity(m) == crate::case::soil_porosity(soil)
    };
    if soils.iter().any(|m| !same_slices(m)) {
        return Err(CaseError::new(
            file,
            "bodies",
            "the slope's factor is computed for sections whose soils share their density, \
             cohesion, friction and porosity (they may differ in hydraulic_conductivity)",
        ));
    }
    let tan_phi = crate::case::soil_friction_angle(soil).tan();
    let n = crate::case::soil_porosity(soil).unwrap_or(0.0);
    let rho_w = water_density(case);
    let g = gravity_magnitude(case);
    // The ground: each column's highest soil cell's top, linear between column centres.
    let tops: Vec<Option<f64>> = (0..grid.nx)
        .map(|i| {
            (0..grid.nz)
                .rev()
                .find(|&j| matches!(grid.cells[grid.index(i, j)], SeepageCell::Soil { .. }))
                .map(|j| grid.centre(i, j)[1] + 0.5 * grid.cell)
        })
        .collect();
    let surface = |x: f64| -> Option<f64> {
        let u = (x - grid.origin[0]) / grid.cell - 0.5;
        let i = u.floor();
        if i < 0.0 || i + 1.0 >= grid.nx as f64 {
            return None;
        }
        let (a, b) = (tops[i as usize]?, tops[i as usize + 1]?);
        let t = u - i;
        Some(a + t * (b - a))
    };
    let base = (0..grid.nx)
        .filter_map(|i| {
            (0..grid.nz)
                .find(|&j| matches!(grid.cells[grid.index(i, j)], SeepageCell::Soil { .. }))
                .map(|j| grid.centre(i, j)[1] - 0.5 * grid.cell)
        })
        .fold(f64::MAX, f64::min);
    let psi = |x: f64, z: f64| {
        sol.pressure_head(grid, x, z.max(base + 1e-9))
            .unwrap_or(0.0)
    };
    let unit_weight = |x: f64, z: f64| {
        let wet = if psi(x, z) > 0.0 { n * rho_w } else { 0.0 };
        g * (soil.density + wet)
    };
    let pore_pressure = |x: f64, z: f64| rho_w * g * psi(x, z).max(0.0);
    let section = crate::limit_equilibrium::Section {
        surface: &surface,
        base,
        unit_weight: &unit_weight,
        pore_pressure: &pore_pressure,
        cohesion: soil.cohesion,
        tan_phi,
        facing,
        x_range,
    };
    let height = tops.iter().flatten().fold(f64::MIN, |a, &b| a.max(b)) - base;
    let centres = [x_range[0] - height, x_range[1] + height];
    let (factor, circle) = crate::limit_equilibrium::critical_circle(&section, height, centres)
        .ok_or_else(|| {
            CaseError::new(
                file,
                "(slope)",
                "no circle enters and leaves the ground within the slope's x range",
            )
        })?;
    let entry_exit = crate::limit_equilibrium::arc_under_ground(&surface, circle, 2000);
    Ok(SlopeFactor {
        factor,
        circle,
        entry_exit,
        x_range,
        facing,
    })
}

/// What [`reset_pore_water`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PoreWaterReset {
    /// The river level whose steady seepage the pore water took [m].
    pub level: f64,
    /// Pore-water particles given the steady pressure.
    pub set: usize,
    /// Pool particles placed in pores the steady seepage saturates that held no water.
    pub added: usize,
    /// The slots changed, in order.
    pub slots: Vec<usize>,
}

/// A stage's start from the steady seepage of the river at `level` (`pore_water =
/// "steady_seepage"`): every active water particle in a soil cell of the section's grid (cells
/// of `START_CELL_SHARE` dp on the case's geometry) below the steady phreatic surface takes the seepage's pore
/// pressure ρ_w g ψ, with the partial density φ ρ(p) of the porosity it sees; each soil
/// particle in the saturated zone with no water particle within dp/2 of it gets one from the
/// reservoir's pool at its position, of the pore water's mass n ρ0 dp^dim. Pore water above
/// the new phreatic surface is left to drain. The skeleton is not touched: its effective stress
/// follows the new pore pressure through the coupling.
pub fn reset_pore_water(
    scene: &crate::case::Scene,
    pool: &mut crate::reservoir::ReservoirState,
    d: &mut crate::engine::FrameData,
    level: f64,
) -> anyhow::Result<PoreWaterReset> {
    use crate::model::{material_index, INACTIVE};
    use crate::physics::{PHASE_SOIL, PHASE_WATER};
    let file = Path::new(&scene.name);
    let dp = scene.spacing;
    let dim = scene.dim as usize;
    let seep = SectionSeepage::solve_case(&scene.case, file, Some(level))
        .map_err(|e| anyhow::anyhow!("the steady seepage of {level} m: {e}"))?;
    let r = scene
        .case
        .reservoir
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("a pore-water reset needs a reservoir"))?;
    let water = scene
        .materials
        .iter()
        .position(|m| m.name == r.material)
        .expect("validated");
    let wm = &scene.materials[water];
    let g = -scene.gravity[dim - 1];
    let o = scene.grid_origin;
    let at = |pos: &[f32; 4]| -> [f64; 3] {
        let mut x = [0.0; 3];
        for a in 0..dim {
            x[a] = o[a] + pos[a] as f64;
        }
        x
    };
    let mut out = PoreWaterReset {
        level,
        ..Default::default()
    };
    // The water particles by lattice cell, to find the pores without water.
    let cell_of = |x: [f64; 3]| {
        [
            (x[0] / dp).floor() as i64,
            (x[1] / dp).floor() as i64,
            (x[2] / dp).floor() as i64,
        ]
    };
    let mut water_cells: std::collections::HashMap<[i64; 3], Vec<[f64; 3]>> =
        std::collections::HashMap::new();
    for k in 0..d.info.len() {
        let info = d.info[k][1];
        let m = &scene.materials[material_index(info)];
        if info & INACTIVE != 0 || m.phase != PHASE_WATER {
            continue;
        }
        let x = at(&d.pos[k]);
        water_cells.entry(cell_of(x)).or_default().push(x);
        let Some(psi) = seep.pressure_head(&x[..dim]) else {
            continue;
        };
        if psi < 0.0 {
            continue;
        }
        let p = m.rho0 * g * psi;
        let phi = d.porosity[k] as f64;
        d.vel[k][3] = (phi * m.density_at(p)) as f32;
        // A density set anew has no rate (`cpu::fluid::fluid_pressure`'s pres.y).
        d.pres[k] = [p as f32, 0.0, 0.0, 0.0];
        d.rho_lo[k] = 0.0;
        out.set += 1;
        out.slots.push(k);
    }
    // The pool's free slots, in id order.
    let mut free: std::collections::BTreeMap<usize, usize> = std::collections::BTreeMap::new();
    for k in 0..d.info.len() {
        let id = d.info[k][0] as usize;
        if id >= pool.next && d.info[k][1] & INACTIVE != 0 {
            free.insert(id, k);
        }
    }
    let vol = dp.powi(dim as i32);
    // The lattice cells within one of a cell, in the case's dimensions.
    let reach: Vec<[i64; 3]> = (-1..=1)
        .flat_map(|a| (-1..=1).flat_map(move |b| (-1..=1).map(move |c| [a, b, c])))
        .filter(|o| dim == 3 || o[2] == 0)
        .collect();
    for s in 0..d.info.len() {
        let info = d.info[s][1];
        let m = &scene.materials[material_index(info)];
        if info & INACTIVE != 0 || m.phase != PHASE_SOIL {
            continue;
        }
        let Some(n) = m.soil.as_ref().and_then(|sm| sm.porosity) else {
            continue;
        };
        let x = at(&d.pos[s]);
        let Some(psi) = seep.pressure_head(&x[..dim]) else {
            continue;
        };
        if psi < 0.0 {
            continue;
        }
        let c = cell_of(x);
        let wet = reach.iter().any(|o| {
            water_cells
                .get(&[c[0] + o[0], c[1] + o[1], c[2] + o[2]])
                .is_some_and(|v| {
                    v.iter().any(|w| {
                        (0..dim).map(|a| (w[a] - x[a]).powi(2)).sum::<f64>() < 0.25 * dp * dp
                    })
                })
        });
        if wet {
            continue;
        }
        let Some((&id, &slot)) = free.iter().next() else {
            anyhow::bail!(
                "the reservoir's pool ran out filling the pores of the steady seepage of {level} m: raise reservoir.pool"
            );
        };
        free.remove(&id);
        pool.next = pool.next.max(id + 1);
        let p = wm.rho0 * g * psi;
        let pos = [
            d.pos[s][0],
            d.pos[s][1],
            d.pos[s][2],
            (n * wm.rho0 * vol) as f32,
        ];
        let vel = [
            d.vel[s][0],
            d.vel[s][1],
            d.vel[s][2],
            (n * wm.density_at(p)) as f32,
        ];
        crate::reservoir::activate_water(d, slot, pos, vel, p, n);
        water_cells.entry(c).or_default().push(x);
        out.added += 1;
        out.slots.push(slot);
    }
    out.slots.sort_unstable();
    Ok(out)
}

/// One record of a transient seepage (`sanso seepage --transient`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct TransientRecord {
    /// Seepage time [s] from the start.
    pub time: f64,
    /// The reservoir's level [m].
    pub level: f64,
    /// Discharge entering the soil from the water bodies, and leaving it (into them and through
    /// seepage faces) [m²/s].
    pub inflow: f64,
    pub outflow: f64,
    /// The water stored in the soil's pores, Σ n S Δ² [m² per unit width].
    pub stored: f64,
    /// The stored water's change since the start against the time integral of inflow − outflow
    /// [m²]: equal, to the solver's tolerance, for the implicit Euler steps.
    pub stored_change: f64,
    pub net_inflow: f64,
    /// The highest point water leaves into air from [m], if any.
    pub seepage_face_top: Option<f64>,
    /// Bishop's factor of the slope asked for, under this seepage.
    pub factor: Option<f64>,
}

/// The water a solution stores in the pores, Σ n S Δ² [m²].
pub fn stored_water(grid: &SeepageGrid, sol: &SeepageSolution) -> f64 {
    let mut v = 0.0;
    for j in 0..grid.nz {
        for i in 0..grid.nx {
            let c = grid.index(i, j);
            if let SeepageCell::Soil { n, .. } = grid.cells[c] {
                let z = grid.centre(i, j)[1];
                v += n * saturated_share(sol.head[c] - z, grid.cell) * grid.cell * grid.cell;
            }
        }
    }
    v
}

/// Transient seepage under the level table `levels` ([[t, h], …], seepage time [s]) from the
/// steady seepage of its level at t = 0, stepped by `dt` [s] to `until` [s], recorded every
/// `every` [s] (a whole number of steps), with Bishop's factor of `slope` (entry and exit range
/// [m], direction ±1) at each record. The drains hold their levels at t = 0. Returns the records
/// and the last step's grid and heads.
#[allow(clippy::too_many_arguments)]
pub fn transient_seepage(
    case: &CaseFile,
    file: &Path,
    cell: f64,
    levels: &[Vec<f64>],
    until: f64,
    dt: f64,
    every: f64,
    slope: Option<([f64; 2], f64)>,
    section_y: Option<f64>,
) -> anyhow::Result<(Vec<TransientRecord>, SeepageGrid, SeepageSolution)> {
    anyhow::ensure!(
        dt > 0.0 && until > 0.0 && every >= dt,
        "the transient needs dt > 0, until > 0 and every ≥ dt"
    );
    let level = |t: f64| crate::reservoir::level_at_table(levels, t);
    let grid0 = SeepageGrid::section_of_case(case, file, cell, Some(level(0.0)), section_y)?;
    let mut sol = solve(&grid0).map_err(|e| anyhow::anyhow!("the start's steady seepage: {e}"))?;
    let stored0 = stored_water(&grid0, &sol);
    let record = |t: f64,
                  grid: &SeepageGrid,
                  sol: &SeepageSolution,
                  net: f64|
     -> anyhow::Result<TransientRecord> {
        let (inflow, outflow, _) = sol.balance();
        let stored = stored_water(grid, sol);
        Ok(TransientRecord {
            time: t,
            level: level(t),
            inflow,
            outflow,
            stored,
            stored_change: stored - stored0,
            net_inflow: net,
            seepage_face_top: sol.seepage_face_extent.map(|e| e[1][1]),
            factor: match slope {
                Some((range, facing)) => {
                    Some(slope_factor(case, file, grid, sol, range, facing)?.factor)
                }
                None => None,
            },
        })
    };
    let mut out = vec![record(0.0, &grid0, &sol, 0.0)?];
    let steps = (until / dt).round() as usize;
    let per_record = ((every / dt).round() as usize).max(1);
    let mut net = 0.0;
    let mut grid = grid0.clone();
    for k in 1..=steps {
        let t = k as f64 * dt;
        grid = SeepageGrid::section_of_case(case, file, cell, Some(level(t)), section_y)?;
        sol = step(&grid, &sol, dt)
            .map_err(|e| anyhow::anyhow!("the transient seepage at t = {t} s: {e}"))?;
        let (inflow, outflow, _) = sol.balance();
        net += dt * (inflow - outflow);
        if k % per_record == 0 || k == steps {
            out.push(record(t, &grid, &sol, net)?);
        }
    }
    Ok((out, grid, sol))
}
