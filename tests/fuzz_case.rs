//! The case parser never panics: random and mutated TOML gives an error naming the problem, or a
//! valid scene. A deterministic mutation fuzzer over the bundled cases (no extra dependency).

use sanso::case::{build_scene, parse_case};
use std::path::Path;

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const TOKENS: &[&str] = &[
    "0",
    "-1",
    "1e-12",
    "1e30",
    "nan",
    "inf",
    "-inf",
    "\"x\"",
    "[]",
    "[1.0]",
    "[1.0, 2.0, 3.0, 4.0]",
    "{}",
    "true",
    "=",
    "[",
    "]",
    "\"",
    "\n",
    "[[bodies]]",
    "[materials.x]",
    "phase = \"air\"",
    "dim = 3",
    "dim = 1",
    "spacing = 0.0000001",
    "polygon = [[0.0, 0.0]]",
    "ü",
    "\u{0}",
];

fn mutate(text: &str, rng: &mut Lcg) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for _ in 0..1 + rng.below(4) {
        let n = lines.len().max(1);
        match rng.below(6) {
            0 if !lines.is_empty() => {
                lines.remove(rng.below(n));
            }
            1 if !lines.is_empty() => {
                let l = lines[rng.below(n)].clone();
                lines.insert(rng.below(n), l);
            }
            2 if !lines.is_empty() => {
                // Replace a value after '='.
                let k = rng.below(n);
                if let Some(eq) = lines[k].find('=') {
                    let tok = TOKENS[rng.below(TOKENS.len())];
                    lines[k] = format!("{}= {}", &lines[k][..eq], tok);
                }
            }
            3 => {
                let tok = TOKENS[rng.below(TOKENS.len())];
                lines.insert(rng.below(n + 1), tok.to_string());
            }
            4 if !lines.is_empty() => {
                // Flip a character.
                let k = rng.below(n);
                let mut chars: Vec<char> = lines[k].chars().collect();
                if !chars.is_empty() {
                    let c = rng.below(chars.len());
                    chars[c] = ['0', '9', '-', '.', '"', '[', ']', '=', 'e', ' '][rng.below(10)];
                }
                lines[k] = chars.into_iter().collect();
            }
            _ => {
                // Scale a number by a power of ten.
                let k = rng.below(n);
                lines[k] =
                    lines[k].replace("0.", &format!("{}0.", ["", "-", "1", "9"][rng.below(4)]));
            }
        }
    }
    lines.join("\n")
}

#[test]
fn mutated_cases_never_panic() {
    use rayon::prelude::*;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases");
    // Sorted, each case with its own seed: the same mutations on every machine and in any
    // order, so the cases can be fuzzed in parallel (scene builds dominate the time).
    let mut paths: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("toml"))
        .collect();
    paths.sort();
    let per_case: Vec<[usize; 2]> = paths
        .par_iter()
        .enumerate()
        .map(|(c, path)| {
            let mut rng = Lcg(2026 + 7919 * c as u64);
            let mut outcomes = [0usize; 2];
            let mut text = std::fs::read_to_string(path).unwrap();
            if path.ends_with("levee_3d.toml") {
                // The 3-D main job builds 1.0·10⁵ particles and solves the steady seepage of
                // its 40 sections: fuzz its keys at four times the spacing (10 sections; its
                // periodic 0.4 m spans three supports up to dp = 0.044).
                text = text.replacen("\nspacing = 0.01 ", "\nspacing = 0.04 ", 1);
            }
            if path.ends_with("levee_sudden_rise_3d.toml")
                || path.ends_with("levee_saturated_2d.toml")
            {
                // The 3-D levee's 1.1·10⁵ particles take 0.45 s to build, 8× the rest together,
                // and the main job's start solves a steady seepage on 560 × 120 cells (1.3 s):
                // fuzz the same keys at twice the spacing (1.4·10⁴ particles; 280 × 60 cells).
                text = text.replacen("\nspacing = 0.01 ", "\nspacing = 0.02 ", 1);
            }
            for _ in 0..400 {
                let m = mutate(&text, &mut rng);
                let result = std::panic::catch_unwind(|| match parse_case(&m, path) {
                    Ok(case) => build_scene(&case, path)
                        .map(|s| s.n())
                        .map_err(|e| e.to_string()),
                    Err(e) => Err(e.to_string()),
                });
                match result {
                    Ok(Ok(_)) => outcomes[0] += 1,
                    Ok(Err(msg)) => {
                        assert!(
                            msg.contains(&*path.to_string_lossy()) && msg.contains('`'),
                            "error without file or key: {msg}"
                        );
                        outcomes[1] += 1;
                    }
                    Err(_) => panic!("the parser panicked on:\n{m}"),
                }
            }
            outcomes
        })
        .collect();
    let outcomes = per_case
        .iter()
        .fold([0, 0], |a, o| [a[0] + o[0], a[1] + o[1]]);
    eprintln!(
        "mutations: {} valid scenes, {} errors",
        outcomes[0], outcomes[1]
    );
    assert!(
        outcomes[1] > outcomes[0] / 10,
        "the mutations hardly ever produced an error: {outcomes:?}"
    );
}
