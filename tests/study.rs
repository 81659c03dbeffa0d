//! `sanso study accuracy`: the study machinery on one tiny configuration — Terzaghi
//! consolidation at dp = 0.02 m on cpu-f64 — and its report files.

mod common;
use sanso::study::{run_one, settings, write_report, EngineKind, Problem, Setting};

#[test]
fn accuracy_study_measures_terzaghi_at_dp_002_and_writes_the_report() {
    let setting = Setting {
        axis: "spacing",
        spacing: 0.02,
        ..Setting::base(Problem::Consolidation)
    };
    // The setting is one of the study's own (the coarse end of the ladder, kept by --quick).
    assert!(settings(Problem::Consolidation, true).contains(&setting));
    let dir = common::tmp_dir("study-accuracy");
    let r = run_one(&setting, EngineKind::CpuF64, None, &dir.join("run")).unwrap();
    eprintln!(
        "{}\n{}",
        sanso::study::table_header(),
        sanso::study::table_line(&r)
    );
    assert_eq!(r.status, "ok");
    assert!(r.steps > 0 && r.particles > 0 && r.wall_s > 0.0);
    assert!(
        r.error.is_finite() && r.error < 0.05,
        "Terzaghi error {:.2} % (detail {})",
        100.0 * r.error,
        r.detail
    );
    write_report(std::slice::from_ref(&r), &dir, None).unwrap();
    for f in ["accuracy.csv", "accuracy.md", "accuracy.png"] {
        let len = std::fs::metadata(dir.join(f)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{f} not written");
    }
    let csv = std::fs::read_to_string(dir.join("accuracy.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2, "{csv}");
    assert!(
        csv.contains("consolidation,spacing,dp=0.02,cpu-f64"),
        "{csv}"
    );
    let png = std::fs::read(dir.join("accuracy.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}
