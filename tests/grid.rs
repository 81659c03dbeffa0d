//! Neighbour search (count, scan, scatter, sort within cells, reorder): the GPU against its CPU
//! twin, and both against the definition (a permutation, cells ascending, ids ascending within a
//! cell, cell_start = exclusive scan of a brute-force histogram).

#![allow(clippy::needless_range_loop)]

mod common;
use sanso::case::{build_scene, parse_case, Scene};
use sanso::cpu::CpuEngine;
use sanso::effects::Pass;
use sanso::engine::{Engine, Snapshot};
use sanso::gpu::GpuEngine;
use sanso::model::{phase_bits, Constants, INACTIVE};
use sanso::physics::PHASE_WALL;
use std::path::Path;

/// A water scene of `n` particles at the given positions in a box [0, size]².
fn scene_at(size: f64, positions: &[[f64; 2]]) -> Scene {
    let text = format!(
        r#"
[simulation]
dim = 2
spacing = 0.01
end_time = 1.0
frame_interval = 0.1
[domain]
min = [0.0, 0.0]
max = [{size}, {size}]
[materials.water]
phase = "water"
density = 1000.0
sound_speed = 20.0
[[bodies]]
material = "water"
box = {{ min = [0.0, 0.0], max = [0.05, 0.05] }}
"#
    );
    let path = Path::new("grid-test.toml");
    let case = parse_case(&text, path).unwrap();
    let mut s = build_scene(&case, path).unwrap();
    let n = positions.len();
    s.pos = positions.iter().map(|p| [p[0], p[1], 0.0]).collect();
    s.vel = vec![[0.0; 3]; n];
    s.density = vec![1000.0; n];
    s.mass = vec![0.1; n];
    s.material = vec![1; n];
    s.stress = vec![[0.0; 6]; n];
    s.pool_start = n;
    s
}

/// Deterministic pseudo-random numbers in [0, 1).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

fn run_grid(e: &mut dyn Engine) -> Snapshot {
    e.set_frame_target(1.0).unwrap();
    for p in Pass::NEIGHBOUR_GRID {
        e.run_stage(p).unwrap();
    }
    e.snapshot().unwrap()
}

fn check_definition(scene: &Scene, s: &Snapshot) {
    let c = Constants::from_scene(scene);
    let n = scene.n();
    let nc = c.n_cells() as usize;
    // Brute-force histogram of the cells of the (pre-reorder) positions, in the engines'
    // f32 arithmetic (positions relative to the grid origin).
    let cell_of = |x: [f64; 3]| -> usize {
        let mut idx = [0usize; 3];
        for a in 0..3 {
            let v = (x[a] - scene.grid_origin[a]) as f32;
            if !(v >= 0.0 && v <= scene.grid_extent[a] as f32) {
                return nc;
            }
            idx[a] = ((v / c.cell_size as f32).floor() as usize).min(c.grid_dims[a] as usize - 1);
        }
        idx[0] + c.grid_dims[0] as usize * (idx[1] + c.grid_dims[1] as usize * idx[2])
    };
    let mut hist = vec![0u32; nc + 1];
    for i in 0..n {
        hist[cell_of(scene.pos[i])] += 1;
    }
    let mut acc = 0;
    for k in 0..=nc {
        assert_eq!(s.cell_start[k], acc, "cell_start[{k}]");
        acc += hist[k];
    }
    assert_eq!(s.cell_start[nc + 1], n as u32);
    check_mobile_counts(s);
    // After reorder: a permutation, sorted by (cell, id).
    let mut seen = vec![false; n];
    let mut last = (0usize, 0u32);
    for k in 0..n {
        let id = s.info[k][0] as usize;
        assert!(!seen[id], "id {id} twice");
        seen[id] = true;
        let cell = cell_of(scene.pos[id]);
        assert!(
            s.cell_start[cell] as usize <= k && k < s.cell_start[cell + 1] as usize,
            "slot {k} outside its cell's range"
        );
        // Sorted by (cell, id) — except the sentinel range of inactive particles, which keeps
        // the scatter's (timing-dependent) order.
        if k > 0 && cell < nc {
            assert!((cell, id as u32) > last, "order broken at slot {k}");
        }
        last = (cell, id as u32);
        assert_eq!(
            s.info[k][1] & INACTIVE != 0,
            cell == nc,
            "inactive flag of id {id}"
        );
    }
}

fn compare(scene: &Scene) {
    let mut cpu = CpuEngine::<f32>::new(scene);
    let c = run_grid(&mut cpu);
    check_definition(scene, &c);
    for max_groups_x in [65_535, 3] {
        let Some(ctx) = common::gpu() else { return };
        // 3 workgroups per dimension at most: every dispatch is split over y.
        let mut gpu = GpuEngine::with_max_groups(ctx, scene, max_groups_x).unwrap();
        compare_gpu(&c, run_grid(&mut gpu));
    }
}

fn compare_gpu(c: &Snapshot, g: Snapshot) {
    assert_eq!(g.cell_start, c.cell_start, "cell_start");
    assert_eq!(g.cell_mobile, c.cell_mobile, "cell_mobile");
    let active = c.cell_start[c.cell_start.len() - 2] as usize;
    assert_eq!(g.sorted[..active], c.sorted[..active], "sorted");
    assert_eq!(g.info[..active], c.info[..active], "info");
    assert_eq!(g.pos[..active], c.pos[..active], "pos");
    assert_eq!(g.vel[..active], c.vel[..active], "vel");
    // The inactive tail: the same particles with the same data, in any order.
    let tail = |s: &Snapshot| {
        let mut v: Vec<(u32, u32, [u32; 4])> = (active..s.info.len())
            .map(|k| (s.info[k][0], s.info[k][1], s.pos[k].map(f32::to_bits)))
            .collect();
        v.sort();
        v
    };
    assert_eq!(tail(&g), tail(c), "inactive particles");
}

fn random(n: usize, size: f64, seed: u64) -> Vec<[f64; 2]> {
    let mut s = seed;
    (0..n)
        .map(|_| [lcg(&mut s) * size, lcg(&mut s) * size])
        .collect()
}

#[test]
fn one_particle() {
    compare(&scene_at(0.5, &[[0.2, 0.3]]));
}

#[test]
fn lengths_not_multiples_of_the_workgroup() {
    for n in [63, 65, 257, 1000] {
        compare(&scene_at(0.5, &random(n, 0.5, n as u64)));
    }
}

#[test]
fn all_particles_in_one_cell() {
    let pts: Vec<[f64; 2]> = (0..300)
        .map(|i| {
            [
                0.101 + 1e-5 * (i % 17) as f64,
                0.102 + 1e-5 * (i / 17) as f64,
            ]
        })
        .collect();
    compare(&scene_at(0.5, &pts));
}

#[test]
fn empty_cells_between_clusters_and_particles_outside() {
    let mut pts = random(200, 0.05, 7);
    pts.extend(
        random(200, 0.05, 8)
            .iter()
            .map(|p| [p[0] + 0.9, p[1] + 0.9]),
    );
    pts.push([-0.01, 0.2]); // outside: deactivated, sent to the sentinel cell
    pts.push([0.5, 1.2]);
    compare(&scene_at(1.0, &pts));
}

#[test]
fn a_million_particles_and_many_scan_blocks() {
    // 10 m box, cells of 2h = 0.026 m: 385² ≈ 148 000 cells, 580 scan blocks.
    compare(&scene_at(10.0, &random(1_000_000, 10.0, 42)));
}

/// `cell_mobile` is, cell by cell, the number of fluid and soil particles the cell holds (after
/// the reorder, its slot range), and 0 in the sentinel cell.
fn check_mobile_counts(s: &Snapshot) {
    let nc = s.cell_mobile.len() - 1;
    for k in 0..nc {
        let (lo, hi) = (s.cell_start[k] as usize, s.cell_start[k + 1] as usize);
        let mobile = (lo..hi)
            .filter(|&j| phase_bits(s.info[j][1]) != PHASE_WALL)
            .count() as u32;
        assert_eq!(s.cell_mobile[k], mobile, "cell_mobile[{k}]");
    }
    assert_eq!(s.cell_mobile[nc], 0, "the sentinel cell's cell_mobile");
}

/// A wall's walk (`walk_cell_rows` with `mobile_only`, the twin of `mobile_row_range` that
/// fluid_density.wgsl and soil_walls.wgsl use) visits, for every wall, exactly the fluid and
/// soil particles within the support that the full walk visits, in the same order, and skips
/// the cells that hold only walls. The control: the full walk of the same walls reads several
/// times the slots. The GPU's trimmed loops are checked against the CPU twins' outputs in
/// tests/gpu_cpu.rs; this test checks the counts on both engines.
#[test]
fn a_walls_walk_skips_only_the_cells_without_fluid_or_soil() {
    use sanso::cpu::grid::walk_cell_rows;
    for (file, spacing) in [
        ("dam_break_2d.toml", None),
        ("levee_dry_air_2d.toml", Some("0.02")),
        ("levee_sudden_rise_3d.toml", Some("0.025")),
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("cases")
            .join(file);
        let mut text = std::fs::read_to_string(&path).unwrap();
        if let Some(sp) = spacing {
            let at = text.find("\nspacing = ").expect("a spacing key");
            let end = at + 1 + text[at + 1..].find('\n').unwrap();
            text.replace_range(at..end, &format!("\nspacing = {sp}"));
        }
        let case = parse_case(&text, &path).unwrap();
        let scene = build_scene(&case, &path).unwrap();
        let mut cpu = CpuEngine::<f32>::new(&scene);
        let snap = run_grid(&mut cpu);
        check_mobile_counts(&snap);
        if let Some(ctx) = common::gpu() {
            let mut gpu = GpuEngine::new(ctx, &scene).unwrap();
            compare_gpu(&snap, run_grid(&mut gpu));
        }
        let (p, st) = (&cpu.params, &cpu.state);
        let s2 = p.support * p.support;
        let (mut walls, mut idle, mut full_slots, mut trimmed_slots) = (0, 0, 0usize, 0usize);
        for i in 0..st.pos.len() {
            if phase_bits(st.info[i][1]) != PHASE_WALL || st.info[i][1] & INACTIVE != 0 {
                continue;
            }
            walls += 1;
            let near = |mobile_only: bool, slots_read: &mut usize| {
                let mut v = vec![];
                walk_cell_rows(p, st, i, mobile_only, |slots| {
                    *slots_read += slots.len();
                    for j in slots {
                        let d = sanso::cpu::grid::pair_vector(p, &st.pos[i], &st.pos[j]);
                        let mobile = phase_bits(st.info[j][1]) != PHASE_WALL;
                        if mobile && sanso::cpu::grid::dot3(d, d) < s2 {
                            v.push(j);
                        }
                    }
                });
                v
            };
            let full = near(false, &mut full_slots);
            let before = trimmed_slots;
            let trimmed = near(true, &mut trimmed_slots);
            assert_eq!(
                trimmed, full,
                "{file}: wall slot {i}'s fluid and soil neighbours"
            );
            idle += (trimmed_slots == before) as usize;
        }
        eprintln!(
            "{file}: {walls} walls, {idle} read no slot; slots read {trimmed_slots} against \
             {full_slots} by the full walk"
        );
        assert!(
            idle > 0 && idle < walls,
            "{file}: {idle} of {walls} walls idle"
        );
        assert!(
            2 * trimmed_slots < full_slots,
            "{file}: the trimmed walk reads {trimmed_slots} slots against {full_slots}"
        );
    }
}

/// The pairs within the support of particle `i`, by the walk of every one of the
/// (2·reach + 1)^dim cells around its cell, in the loops' order (z, y rows; a row's slots
/// ascending, the part below a periodic seam in x first): the definition the trimmed walk of
/// `walk_cell_rows` must keep; and the number of slots it reads.
fn full_walk_pairs(
    p: &sanso::cpu::Params<f32>,
    s: &sanso::cpu::State<f32>,
    i: usize,
) -> (Vec<usize>, usize) {
    use sanso::cpu::grid::{cell_coords, cell_index, dot3, pair_vector};
    let Some(c) = cell_coords(p, &s.pos[i]) else {
        return (vec![], 0);
    };
    let r = p.cell_reach as i32;
    let rz = if p.grid_dims[2] > 1 { r } else { 0 };
    let dims = p.grid_dims.map(|d| d as i32);
    let s2 = p.support * p.support;
    let mut out = vec![];
    let mut read = 0;
    for oz in -rz..=rz {
        for oy in -r..=r {
            let wrap = |v: i32, a: usize| {
                if p.period[a] > 0.0 {
                    (v + dims[a]) % dims[a]
                } else {
                    v
                }
            };
            let (y, z) = (wrap(c[1] as i32 + oy, 1), wrap(c[2] as i32 + oz, 2));
            if y < 0 || y >= dims[1] || z < 0 || z >= dims[2] {
                continue;
            }
            let mut xs: Vec<i32> = (-r..=r).map(|o| wrap(c[0] as i32 + o, 0)).collect();
            xs.retain(|&x| x >= 0 && x < dims[0]);
            // Slot order within the row: the cells in ascending x, which puts the part below
            // the seam first, as the loops' `part` 0 does.
            let mut parts: Vec<Vec<i32>> = vec![vec![]];
            let c0 = c[0] as i32;
            let (below, above): (Vec<i32>, Vec<i32>) =
                xs.iter().partition(|&&x| (x - c0).abs() <= r);
            parts[0] = below;
            parts.push(above);
            for part in parts {
                let (Some(&lo), Some(&hi)) = (part.iter().min(), part.iter().max()) else {
                    continue;
                };
                let a = cell_index(p, [lo as u32, y as u32, z as u32]) as usize;
                let b = cell_index(p, [hi as u32, y as u32, z as u32]) as usize + 1;
                read += (s.cell_start[b] - s.cell_start[a]) as usize;
                for j in s.cell_start[a] as usize..s.cell_start[b] as usize {
                    let d = pair_vector(p, &s.pos[i], &s.pos[j]);
                    if dot3(d, d) < s2 {
                        out.push(j);
                    }
                }
            }
        }
    }
    (out, read)
}

/// `walk_cell_rows` leaves out the rows and the cells at a row's ends that lie beyond the
/// support (the twin of `neighbour_row_cells` in shaders/shared/neighbours.wgsl, which every GPU
/// loop walks): for every particle it finds every pair of the full walk, in its order, on a 2-D
/// dam break, a column periodic in x, the 3-D levee periodic in y and a random cloud with
/// particles on cell faces; and it reads fewer candidates than the full walk (measured: 33 %
/// fewer in 3-D, 8–12 % in 2-D; asserted: 30 % and 5 %). The GPU's loops are checked against
/// the CPU twins' outputs in tests/gpu_cpu.rs.
#[test]
fn the_trimmed_cell_walk_keeps_every_pair_of_the_full_walk_in_order() {
    use sanso::cpu::grid::walk_cell_rows;
    let mut cloud = random(3000, 0.3, 11);
    // Particles on cell faces and corners, where the gap is 0 up to rounding.
    let cs = 0.013;
    for k in 0..20 {
        cloud.push([cs * (k % 7) as f64, cs * (k / 7) as f64 + 0.05]);
    }
    let scenes: Vec<(String, Scene)> = vec![
        ("cloud".into(), scene_at(0.3, &cloud)),
        {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dam_break_2d.toml");
            let text = std::fs::read_to_string(&path).unwrap();
            let case = parse_case(&text, &path).unwrap();
            ("dam_break_2d".into(), build_scene(&case, &path).unwrap())
        },
        {
            // Periodic in x: a row split at the seam.
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/infiltration_2d.toml");
            let text = std::fs::read_to_string(&path).unwrap();
            let case = parse_case(&text, &path).unwrap();
            ("infiltration_2d".into(), build_scene(&case, &path).unwrap())
        },
        {
            let path =
                Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/levee_sudden_rise_3d.toml");
            let text = std::fs::read_to_string(&path).unwrap().replacen(
                "\nspacing = 0.01 ",
                "\nspacing = 0.025 ",
                1,
            );
            let case = parse_case(&text, &path).unwrap();
            (
                "levee_sudden_rise_3d".into(),
                build_scene(&case, &path).unwrap(),
            )
        },
    ];
    for (name, scene) in &scenes {
        let mut cpu = CpuEngine::<f32>::new(scene);
        run_grid(&mut cpu);
        let (p, st) = (&cpu.params, &cpu.state);
        let s2 = p.support * p.support;
        let (mut read, mut full, mut full_read) = (0usize, 0usize, 0usize);
        for i in 0..st.pos.len() {
            let mut got = vec![];
            walk_cell_rows(p, st, i, false, |slots| {
                read += slots.len();
                for j in slots {
                    let d = sanso::cpu::grid::pair_vector(p, &st.pos[i], &st.pos[j]);
                    if sanso::cpu::grid::dot3(d, d) < s2 {
                        got.push(j);
                    }
                }
            });
            let (want, want_read) = full_walk_pairs(p, st, i);
            assert_eq!(got, want, "{name}: slot {i}'s pairs");
            full += want.len();
            full_read += want_read;
        }
        eprintln!(
            "{name}: {read} candidates read for {full} pairs, against {full_read} by the full walk"
        );
        let most = if scene.dim == 3 { 0.7 } else { 0.95 };
        assert!(
            (read as f64) < most * full_read as f64,
            "{name}: the trimmed walk reads {read} slots against the full walk's {full_read}"
        );
    }
}

/// Particle `i`'s neighbours within the support in the CPU engine's list (its stale entries
/// beyond the support dropped, as every loop drops them), sorted.
fn listed_pairs(p: &sanso::cpu::Params<f32>, s: &sanso::cpu::State<f32>, i: usize) -> Vec<usize> {
    use sanso::cpu::grid::{dot3, for_each_neighbour, pair_vector};
    let s2 = p.support * p.support;
    let mut got = vec![];
    for_each_neighbour(p, s, i, |j| {
        let d = pair_vector(p, &s.pos[i], &s.pos[j]);
        if dot3(d, d) < s2 {
            got.push(j);
        }
    });
    got.sort_unstable();
    got
}

/// Every pair within the support, by testing all pairs, of the particles a loop visits from
/// `i` (a wall's loops read only fluid and soil), sorted; and how many the list misses.
fn missed_pairs(p: &sanso::cpu::Params<f32>, s: &sanso::cpu::State<f32>) -> (usize, usize) {
    use sanso::cpu::grid::{dot3, pair_vector};
    let s2 = p.support * p.support;
    let n = s.pos.len();
    let active = |k: usize| s.info[k][1] & INACTIVE == 0;
    let (mut pairs, mut missed) = (0, 0);
    for i in (0..n).filter(|&i| active(i)) {
        let wall_i = phase_bits(s.info[i][1]) == PHASE_WALL;
        let want: Vec<usize> = (0..n)
            .filter(|&j| active(j) && !(wall_i && phase_bits(s.info[j][1]) == PHASE_WALL))
            .filter(|&j| {
                let d = pair_vector(p, &s.pos[i], &s.pos[j]);
                dot3(d, d) < s2
            })
            .collect();
        let got = listed_pairs(p, s, i);
        pairs += want.len();
        missed += want
            .iter()
            .filter(|j| got.binary_search(j).is_err())
            .count();
    }
    (pairs, missed)
}

/// The CPU engine keeps its neighbour list over several steps while no particle has moved more
/// than 0.45 of the list's skin (`NeighbourList::covers`), skipping the grid and the reorder:
/// on the 2-D dam break through its impact on the far wall, after every 7th of 350 steps, the
/// list holds every pair within the support (checked against all pairs), while it was built
/// in fewer than a third of the steps. Control: the same list kept without the test of the
/// displacement (the step's other passes only) misses pairs once the fastest particles have
/// moved past the skin.
#[test]
fn the_cpu_list_holds_every_pair_within_the_support_for_as_long_as_it_is_kept() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dam_break_2d.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let case = parse_case(&text, &path).unwrap();
    let scene = build_scene(&case, &path).unwrap();
    let steps = 350;
    // Late in the collapse, where the front runs at ≈ 2 √(g a) and splashes.
    let mut cpu = CpuEngine::<f32>::new(&scene);
    cpu.prime().unwrap();
    cpu.run_frame(0.2).unwrap();
    assert!(
        cpu.params.list_skin > 0.0,
        "the dam break's list has a skin"
    );
    cpu.set_frame_target(1.0).unwrap();
    let first = cpu.state.neighbours.builds;
    let (mut checked, mut pairs) = (0, 0);
    for k in 0..steps {
        cpu.step();
        if k % 7 == 6 {
            let (n, missed) = missed_pairs(&cpu.params, &cpu.state);
            assert_eq!(missed, 0, "step {k}: the list misses {missed} of {n} pairs");
            checked += 1;
            pairs += n;
        }
    }
    let builds = cpu.state.neighbours.builds - first;
    assert!(pairs > 0 && checked == steps / 7);
    assert!(
        builds > 0 && 3 * builds < steps as u64,
        "the list was built {builds} times in {steps} steps"
    );

    // Control: keep the list without testing how far the particles moved.
    let mut cpu = CpuEngine::<f32>::new(&scene);
    cpu.prime().unwrap();
    cpu.run_frame(0.2).unwrap();
    cpu.set_frame_target(1.0).unwrap();
    let passes: Vec<Pass> = sanso::effects::step_passes(&scene)
        .into_iter()
        .filter(|p| !Pass::NEIGHBOUR_GRID.contains(p))
        .collect();
    let mut missed_at = None;
    for k in 0..steps {
        for &p in &passes {
            cpu.run_stage(p).unwrap();
        }
        if k % 7 == 6 {
            let (_, missed) = missed_pairs(&cpu.params, &cpu.state);
            if missed > 0 {
                missed_at = Some(k);
                break;
            }
        }
    }
    assert!(
        missed_at.is_some(),
        "a list kept {steps} steps without the displacement test still held every pair"
    );
}

/// The CPU list's entries carry their neighbour's phase (`for_each_neighbour_of`): on the
/// main job's coupled start (walls, river and pore water, soil), for every particle and every
/// set of phases, the filtered walk visits exactly the entries of the whole walk whose phase is
/// in the set, in the same order. Control: the whole walk holds every phase, so a filter that
/// passed everything (or nothing) would fail on some set.
#[test]
fn the_cpu_lists_phase_filter_keeps_the_walks_order() {
    use sanso::cpu::grid::{for_each_neighbour, for_each_neighbour_of, phases};
    use sanso::physics::{PHASE_AIR, PHASE_SOIL, PHASE_WATER};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/levee_saturated_2d.toml");
    let text = std::fs::read_to_string(&path).unwrap().replacen(
        "\nspacing = 0.01 ",
        "\nspacing = 0.02 ",
        1,
    );
    let scene = build_scene(&parse_case(&text, &path).unwrap(), &path).unwrap();
    let mut cpu = CpuEngine::<f32>::new(&scene);
    cpu.prime().unwrap();
    for p in Pass::NEIGHBOUR_GRID {
        cpu.run_stage(p).unwrap();
    }
    let (p, s) = (&cpu.params, &mut cpu.state);
    sanso::cpu::grid::NeighbourList::ensure(p, s);
    let all = [PHASE_WALL, PHASE_WATER, PHASE_AIR, PHASE_SOIL];
    let mut seen = [0usize; 4];
    for i in 0..s.pos.len() {
        let mut whole = vec![];
        for_each_neighbour(p, s, i, |j| whole.push(j));
        for &j in &whole {
            seen[phase_bits(s.info[j][1]) as usize] += 1;
        }
        for set in 0u32..16 {
            let chosen: Vec<u32> = all
                .iter()
                .copied()
                .filter(|&ph| set >> ph & 1 != 0)
                .collect();
            let mut got = vec![];
            for_each_neighbour_of(p, s, i, phases(&chosen), |j| got.push(j));
            let want: Vec<usize> = whole
                .iter()
                .copied()
                .filter(|&j| chosen.contains(&phase_bits(s.info[j][1])))
                .collect();
            assert_eq!(got, want, "particle {i}, phases {chosen:?}");
        }
    }
    assert!(
        seen[PHASE_WALL as usize] > 0
            && seen[PHASE_WATER as usize] > 0
            && seen[PHASE_SOIL as usize] > 0,
        "the walk met walls, water and soil: {seen:?}"
    );
}

/// The CPU neighbour loops of a 2-D scene sum two components of each pair vector
/// (`Params::pair_components`): the third is zero there, and its terms only added exact zeros.
/// Every bundled 2-D scene (`common::SMALL_CASES`, one frame, cpu-f32) run over three components
/// gives the same frame to the bit: positions, velocities, pressures, accelerations, stresses
/// and porosities.
#[test]
fn two_dimensional_pair_loops_over_two_components_change_nothing() {
    common::bundled_cases();
    let mut compared = 0;
    for &(case, edits, interval) in common::SMALL_CASES {
        let scene = common::case_with(case, edits);
        if scene.case.simulation.dim != 2 {
            continue;
        }
        let mut two = CpuEngine::<f32>::new(&scene);
        let mut three = CpuEngine::<f32>::new(&scene);
        assert_eq!(two.params.pair_components, 2, "{case}");
        three.params.pair_components = 3;
        let (a, b) = (
            two.run_frame(interval).unwrap(),
            three.run_frame(interval).unwrap(),
        );
        assert!(a.clock.step > 0, "{case}: no step");
        let same = a.clock == b.clock
            && a.pos == b.pos
            && a.vel == b.vel
            && a.pres == b.pres
            && a.acc == b.acc
            && a.stress_a == b.stress_a
            && a.stress_b == b.stress_b
            && a.porosity == b.porosity;
        assert!(same, "{case}: the 2-D loops differ from the 3-D ones");
        compared += 1;
    }
    eprintln!("{compared} 2-D scenes: the same frames over two and three components");
    assert!(compared >= 20, "only {compared} 2-D scenes");
}
