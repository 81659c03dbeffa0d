//! Water entering dry soil: ponded infiltration into an empty-pored sand column against the
//! exact Green–Ampt front (cases/infiltration_2d.toml), at two resolutions, and the same case
//! on the GPU engine. The step every dry-levee run takes: water crossing the soil's surface.
//! And the same column with air in its pores, open below (cases/infiltration_air_2d.toml): the
//! water must push the air out, against the same Green–Ampt front.

mod common;

use std::path::Path;

const N: f64 = 0.4; // porosity
const K: f64 = 0.01; // m/s, hydraulic conductivity
const H0: f64 = 0.1; // m, pond depth at t = 0
const SURFACE: f64 = 0.1; // m, the soil's surface

/// Green–Ampt without suction, the pond draining into the pores (H = H0 − n z):
/// n dz/dt = k (H0 + (1 − n) z)/z, i.e. t(z) = n/(k(1−n)) [z − a ln(1 + z/a)], a = H0/(1 − n).
fn green_ampt_time(z: f64) -> f64 {
    let a = H0 / (1.0 - N);
    N / (K * (1.0 - N)) * (z - a * (1.0 + z / a).ln())
}

/// The front depth at time t: t(z) inverted by bisection (t is increasing in z).
fn green_ampt_front(t: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if green_ampt_time(mid) < t {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Depth of the wetting front below the soil's surface in one frame: in each lattice column
/// pair, the lowest active water particle, averaged over the columns.
fn front_depth(frame: &Path, dp: f64) -> f64 {
    let x: Vec<f32> = common::npy(frame, "x.npy");
    let phase: Vec<u8> = common::npy(frame, "phase.npy");
    let active: Vec<u8> = common::npy(frame, "active.npy");
    let mut lowest = std::collections::BTreeMap::<i64, f64>::new();
    for i in 0..phase.len() {
        if phase[i] != 1 || active[i] == 0 {
            continue;
        }
        let col = (x[2 * i] as f64 / (2.0 * dp)).floor() as i64;
        let y = x[2 * i + 1] as f64;
        let e = lowest.entry(col).or_insert(f64::INFINITY);
        *e = e.min(y);
    }
    let mean = lowest.values().sum::<f64>() / lowest.len() as f64;
    SURFACE - mean
}

/// Water that has crossed the soil's surface in one frame, as a depth of free water I (m):
/// the masses of the water particles below the surface over ρ0 W. A particle's mass is
/// φ(0) ρ0 dp² (the pond's lowest rows start with φ < 1 beside the soil), read from frame 0.
fn infiltrated_depth(frame: &Path, frame0: &Path, dp: f64) -> f64 {
    let x: Vec<f32> = common::npy(frame, "x.npy");
    let phase: Vec<u8> = common::npy(frame, "phase.npy");
    let active: Vec<u8> = common::npy(frame, "active.npy");
    let phi0: Vec<f32> = common::npy(frame0, "porosity.npy");
    let width = 0.1;
    (0..phase.len())
        .filter(|&i| phase[i] == 1 && active[i] != 0 && (x[2 * i + 1] as f64) < SURFACE)
        .map(|i| phi0[i] as f64 * dp * dp / width)
        .sum()
}

/// Relative errors against Green–Ampt at t = 0.2, 0.4, 0.6 s on `engine`: of the front,
/// (z − z_GA)/z_GA, and of the infiltrated volume, (I/n − z_GA)/z_GA.
fn infiltrate(engine: &str, spacing: f64, until: f64) -> (Vec<f64>, Vec<f64>) {
    let sp = format!("spacing = {spacing} ");
    let end = format!("end_time = {until} ");
    let scene = common::case_with(
        "infiltration_2d.toml",
        &[("spacing = 0.01 ", &sp), ("end_time = 0.6 ", &end)],
    );
    assert!(
        sanso::effects::has(&scene, sanso::effects::Effect::RenormalisedContinuity),
        "coupled scenes renormalise the continuity by default"
    );
    let tag = format!("infiltration-{engine}-{spacing}");
    let out = common::tmp_dir(&tag);
    let Some(s) = common::run_on(engine, &scene, &out) else {
        return (vec![], vec![]);
    };
    assert_eq!(
        s.last.deactivated(),
        0,
        "{tag}: water splashed out of the domain"
    );
    let (mut fronts, mut volumes) = (vec![], vec![]);
    let frame0 = out.join("frames").join(format!("{:06}", 0));
    for (frame, t) in [(4usize, 0.2), (8, 0.4), (12, 0.6)] {
        if t > until + 1e-9 {
            break;
        }
        let dir = out.join("frames").join(format!("{frame:06}"));
        let z = front_depth(&dir, spacing);
        let depth = infiltrated_depth(&dir, &frame0, spacing) / N;
        let z_exact = green_ampt_front(t);
        let (e, ev) = ((z - z_exact) / z_exact, (depth - z_exact) / z_exact);
        eprintln!(
            "{tag}: t = {t:.1} s: front {z:.4} m, volume I/n {depth:.4} m, Green–Ampt {z_exact:.4} m, \
             errors {:+.1} % / {:+.1} %",
            100.0 * e,
            100.0 * ev
        );
        fronts.push(e);
        volumes.push(ev);
    }
    (fronts, volumes)
}

#[test]
fn green_ampt_front_solves_its_equation() {
    // The closed form t(z) satisfies n dz/dt = k (H0 + (1 − n) z)/z: check by differences.
    for z in [0.01, 0.05, 0.1] {
        let dz = 1e-6;
        let dtdz = (green_ampt_time(z + dz) - green_ampt_time(z - dz)) / (2.0 * dz);
        let want = N * z / (K * (H0 + (1.0 - N) * z));
        assert!((dtdz - want).abs() < 1e-6 * want, "z {z}: {dtdz} vs {want}");
        assert!((green_ampt_front(green_ampt_time(z)) - z).abs() < 1e-9);
    }
}

/// The water follows Green–Ampt. The volume that has crossed the surface is Green–Ampt's own
/// quantity, I = n z: measured (cpu-f64) −45/−12/−9 % at dp = 0.01 (one row of 10 particles is
/// 0.025 m of z there) and −10/−2/+7 % at dp = 0.005 (t = 0.2/0.4/0.6 s). The front (the lowest
/// particle) lags further, and the lag falls with dp: −40/−26/−20 % and −16/−11/−10 %. It
/// carries two offsets besides the flow: the lowest particle's centre sits above the front it
/// wets, and the pore water packs ~1.2× closer than its partial density says (continuity does
/// not see the packing), so the same volume fills a shallower front.
///
/// At t = 0.2 s, with seven rows in at dp = 0.005, the volume depends on rounding: −2.8 % and
/// −10.0 % at 0c8705d in f64 and f32, −10.2 % and −6.4 % with the CPU list's skin (the same
/// pairs summed in another order); at 0.4 and 0.6 s the four lie within −3.5 … +1.6 % and
/// +2.0 … +8.0 %. So the fine volume is held to 10 % from 0.4 s, and to the coarse bound (15 %)
/// at 0.2 s.
#[test]
fn wetting_front_follows_green_ampt_cpu_two_resolutions() {
    let (coarse, coarse_v) = infiltrate("cpu", 0.01, 0.6);
    let (fine, fine_v) = infiltrate("cpu", 0.005, 0.6);
    for (k, (c, f)) in coarse.iter().zip(&fine).enumerate() {
        assert!(
            f.abs() < c.abs(),
            "frame {k}: the front error must fall with dp ({:.1} % → {:.1} %)",
            100.0 * c,
            100.0 * f
        );
    }
    for (k, e) in fine_v.iter().enumerate() {
        let bound = if k == 0 { 0.15 } else { 0.10 };
        assert!(
            e.abs() < bound,
            "dp = 0.005, frame {k}: infiltrated volume {:+.1} % of Green–Ampt's",
            100.0 * e
        );
    }
    for (k, e) in coarse_v.iter().enumerate().skip(1) {
        assert!(
            e.abs() < 0.15,
            "dp = 0.01, frame {k}: infiltrated volume {:+.1} % of Green–Ampt's",
            100.0 * e
        );
    }
    // By 0.6 s the front is 6 spacings deep at dp = 0.01 and 12 at 0.005.
    assert!(
        coarse[2].abs() < 0.25,
        "dp = 0.01, t = 0.6 s: front {:.1} %",
        100.0 * coarse[2]
    );
    for k in [1, 2] {
        assert!(
            fine[k].abs() < 0.15,
            "dp = 0.005, frame {k}: front {:.1} %",
            100.0 * fine[k]
        );
    }
}

/// Why the continuity is renormalised in coupled scenes: with the plain divergence the first
/// rows of water to enter the empty pores see neighbours on one side only. Their density
/// error either drives the pressure that throws the pond out, trips the watchdog, or lets the
/// entering water jet ahead of its volume. Measured (cpu-f64, dp = 0.01): the watchdog at
/// 0.024 s, a water particle at 0.50 ρ0 entering the pores (2239e1b); with the density
/// gradient a step fresher (its own stage, f93059e) the run went on to 0.6 s with the front
/// +31 % of Green–Ampt and the volume that crossed −27 %; with the density loop reading the
/// porosity from the step before, extrapolated (the porosity summed in that loop), front
/// +33.4 %, volume −37.8 %: the front runs ahead of the water that has entered. Renormalised,
/// the front lies within 25 % (above) and behind its volume, as packed water does.
#[test]
fn plain_continuity_fails_where_water_enters_empty_pores_cpu() {
    let scene = common::case_with(
        "infiltration_2d.toml",
        &[(
            "density_diffusion = 0.1      # -",
            "density_diffusion = 0.1\nrenormalised_continuity = false",
        )],
    );
    assert!(!sanso::effects::has(
        &scene,
        sanso::effects::Effect::RenormalisedContinuity
    ));
    let out = common::tmp_dir("infiltration-plain");
    let r = sanso::sim::run(
        &scene,
        &mut sanso::cpu::CpuEngine::<f64>::new(&scene),
        &common::quiet(&out),
    );
    match r {
        Ok(s) if s.last.deactivated() > 0 => {
            eprintln!(
                "plain continuity: {} particles thrown out of the domain",
                s.last.deactivated()
            );
        }
        Ok(_) => {
            let dir = out.join("frames").join(format!("{:06}", 12));
            let frame0 = out.join("frames").join(format!("{:06}", 0));
            let z_exact = green_ampt_front(0.6);
            let front = (front_depth(&dir, 0.01) - z_exact) / z_exact;
            let volume = (infiltrated_depth(&dir, &frame0, 0.01) / N - z_exact) / z_exact;
            eprintln!(
                "plain continuity: t = 0.6 s: front {:+.1} %, volume {:+.1} % of Green–Ampt",
                100.0 * front,
                100.0 * volume
            );
            assert!(
                front.abs() > 0.25 || volume.abs() > 0.25,
                "the plain continuity was expected to miss Green–Ampt here"
            );
        }
        Err(e) => {
            let err = format!("{e:#}");
            eprintln!("plain continuity: {err}");
            assert!(err.contains("watchdog"), "{err}");
        }
    }
}

/// The infiltration-air column at spacing `dp` (0.01 m: the case; 0.02 m: widened to 0.2 m, a
/// periodic axis spans at least three supports), cpu-f32 to 0.3 s. Returns the front's relative
/// errors against Green–Ampt at 0.2 and 0.3 s, after checking at each that the displaced air
/// has left through the open bottom (as many rows of it as the front has gone down, give or
/// take 1.5; 2 at dp = 0.02) and, at the end, that no water has.
fn displace_pore_air(dp: f64) -> [f64; 2] {
    let coarse = [
        ("spacing = 0.01 ", "spacing = 0.02 "),
        ("max = [0.1, 0.25]", "max = [0.2, 0.25]"),
        ("max = [0.1, 0.1]", "max = [0.2, 0.1]"),
        ("max = [0.1, 0.1]", "max = [0.2, 0.1]"),
        ("max = [0.1, 0.2]", "max = [0.2, 0.2]"),
    ];
    let edits: &[(&str, &str)] = if dp == 0.01 { &[] } else { &coarse };
    assert!(dp == 0.01 || dp == 0.02);
    let columns = (if dp == 0.01 { 0.1 } else { 0.2 } / dp).round();
    let scene = common::case_with("infiltration_air_2d.toml", edits);
    let out = common::tmp_dir(&format!("infiltration-air-cpu-{dp}"));
    let s = common::run_on("cpu-f32", &scene, &out).expect("the CPU engine always runs");
    assert!(s.time >= 0.3 - 1e-9);
    let count = |frame: usize, ph: u8| {
        let dir = out.join("frames").join(format!("{frame:06}"));
        let phase: Vec<u8> = common::npy(&dir, "phase.npy");
        let active: Vec<u8> = common::npy(&dir, "active.npy");
        (0..phase.len())
            .filter(|&i| phase[i] == ph && active[i] == 1)
            .count()
    };
    let (air0, water0) = (count(0, 2), count(0, 1));
    // At dp = 0.02 the lowest water particle's centre lags the water that has entered by up to
    // two rows (0.2 s: 2 rows of air gone, the front 0.13 spacings deep).
    let slack = if dp == 0.01 { 1.5 } else { 2.0 };
    let mut errors = [0.0; 2];
    for (k, (frame, t)) in [(4usize, 0.2), (6, 0.3)].into_iter().enumerate() {
        let dir = out.join("frames").join(format!("{frame:06}"));
        let z = front_depth(&dir, dp);
        let z_exact = green_ampt_front(t);
        errors[k] = (z - z_exact) / z_exact;
        let rows_left = (air0 - count(frame, 2)) as f64 / columns;
        eprintln!(
            "infiltration-air, dp = {dp}: t = {t:.1} s: front {z:.4} m, Green–Ampt {z_exact:.4} m, \
             error {:+.1} %, air rows gone {rows_left}",
            100.0 * errors[k]
        );
        assert!(
            (rows_left - z / dp).abs() <= slack,
            "dp = {dp}, t = {t} s: {rows_left} rows of air left for a front {:.1} spacings deep",
            z / dp
        );
    }
    // Only air leaves: the water stays in the column.
    assert_eq!(count(6, 1), water0, "dp = {dp}: water left the column");
    errors
}

/// Water displaces pore air that can leave (cases/infiltration_air_2d.toml, cpu-f32, 0.3 s):
/// the front goes in and follows Green–Ampt within 55 % at 0.2 and 0.3 s at dp = 0.01 (measured
/// −41 % and −44 %; the empty-pored column above: −41 % at 0.2 s), and the error falls from
/// dp = 0.02 (measured −92 % and −62 %: a lag of 1.3–1.8 spacings at both, the lowest
/// particle's centre above the pores it wets). The air it displaces leaves through the open
/// bottom. Finer than 0.01 a water particle entering the pores packs to 1.5 ρ0 within 0.04 s
/// (dp = 0.005 and 0.0067; with Wendland C2 or h/dp = 1.3 alike: docs/VERIFICATION.md). With
/// the pair's coefficient at the soil particle's saturation (before `upwind_saturation`) the
/// pond did not enter at all: the front stayed half a spacing above the surface to 0.6 s
/// (−111 %).
#[test]
fn water_displaces_pore_air_along_green_ampt_cpu() {
    let fine = displace_pore_air(0.01);
    let coarse = displace_pore_air(0.02);
    for (k, t) in [0.2, 0.3].into_iter().enumerate() {
        assert!(
            fine[k].abs() < 0.55,
            "t = {t} s: the front is off by {:+.1} % at dp = 0.01",
            100.0 * fine[k]
        );
        assert!(
            fine[k].abs() < coarse[k].abs(),
            "t = {t} s: the error does not fall from dp = 0.02 ({:+.1} %) to 0.01 ({:+.1} %)",
            100.0 * coarse[k],
            100.0 * fine[k]
        );
    }
}
