//! The docs name what exists: every test that docs/VERIFICATION.md cites as carrying a check is
//! a `#[test]` function of the suite.

use std::path::Path;

/// The `` `BINARY::FUNCTION` `` names in a text (BINARY a file stem under tests/).
fn cited_tests(text: &str) -> Vec<(String, String)> {
    let mut out = vec![];
    for quoted in text.split('`').skip(1).step_by(2) {
        let Some((bin, func)) = quoted.split_once("::") else {
            continue;
        };
        let ident = |s: &str| {
            !s.is_empty()
                && s.chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        };
        if ident(bin) && ident(func) {
            out.push((bin.to_string(), func.to_string()));
        }
    }
    out
}

/// Whether `source` declares `#[test] fn func()` (attributes between the two allowed).
fn declares_test(source: &str, func: &str) -> bool {
    let lines: Vec<&str> = source.lines().collect();
    lines.iter().enumerate().any(|(i, l)| {
        l.trim_start().starts_with(&format!("fn {func}()"))
            && lines[..i]
                .iter()
                .rev()
                .take_while(|p| p.trim_start().starts_with("#["))
                .any(|p| p.trim() == "#[test]")
    })
}

#[test]
fn every_test_verification_names_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/VERIFICATION.md")).unwrap();
    let cited = cited_tests(&doc);
    assert!(
        cited.len() >= 50,
        "only {} tests cited: the format changed?",
        cited.len()
    );
    let missing: Vec<String> = cited
        .iter()
        .filter(|(bin, func)| {
            let src = std::fs::read_to_string(root.join("tests").join(format!("{bin}.rs")));
            !src.is_ok_and(|s| declares_test(&s, func))
        })
        .map(|(b, f)| format!("{b}::{f}"))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/VERIFICATION.md cites tests that do not exist: {missing:?}"
    );
}

#[test]
fn the_citation_check_tells_a_test_from_a_helper() {
    let src = "fn helper() {}\n#[test]\n#[should_panic]\nfn real() {}\n";
    assert!(declares_test(src, "real"));
    assert!(!declares_test(src, "helper"));
    assert!(!declares_test(src, "absent"));
    let cited = cited_tests("a `water::dam_break` b `x` c `not a::name` `A::b`");
    assert_eq!(cited, vec![("water".to_string(), "dam_break".to_string())]);
}
