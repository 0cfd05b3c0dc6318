//! `magsonde run` end to end: outputs, thread-count independence, bad input.

use crate::common::magsonde;
use std::path::Path;

use crate::common::TWO_POINT_SCENARIO as SCENARIO;

fn run(dir: &Path, file: &Path, extra: &[&str]) -> std::process::Output {
    magsonde()
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(dir)
        .arg("--quiet")
        .args(extra)
        .output()
        .expect("run magsonde")
}

#[test]
fn one_and_two_threads_give_identical_files() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cli.toml");
    std::fs::write(&file, SCENARIO).unwrap();
    let (a, b) = (dir.path().join("t1"), dir.path().join("t2"));
    for (out, t) in [(&a, "1"), (&b, "2")] {
        let o = run(out, &file, &["--threads", t]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // 1700 trials = 4 chunks of 500 (the last partial) per point.
    for f in [
        "summary.json",
        "summary.csv",
        "trials.csv",
        "scenario.resolved.toml",
    ] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs between 1 and 2 threads");
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(json["points"].as_array().unwrap().len(), 2);
    // 2 points × (report: 4 quantities + sine: 7).
    assert_eq!(json["rows"].as_array().unwrap().len(), 22);
    assert!(
        !String::from_utf8_lossy(&std::fs::read(a.join("summary.json")).unwrap()).contains("NaN")
    );
    let trials = std::fs::read_to_string(a.join("trials.csv")).unwrap();
    assert_eq!(trials.lines().count(), 1 + 2 * 1700 * 11);
    let csv = std::fs::read_to_string(a.join("summary.csv")).unwrap();
    assert!(csv.starts_with("sweep_point,sweep.experiment.spin_hz,estimator,quantity,truth,"));
    // The resolved scenario repeats the run: same summary.
    let c = dir.path().join("t3");
    let o = run(&c, &a.join("scenario.resolved.toml"), &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (x, y) = (
        std::fs::read_to_string(a.join("summary.csv")).unwrap(),
        std::fs::read_to_string(c.join("summary.csv")).unwrap(),
    );
    assert_eq!(x, y);
}

#[test]
fn bad_scenarios_exit_2_naming_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            SCENARIO.replace("level = \"sine3\"", "level = \"p2p\""),
            "cli.toml:23:9: key `analysis.estimator.1.level`",
        ),
        (
            SCENARIO.replace("values = [5.0, 10.0]", "values = [5.0, -10.0]"),
            "cli.toml:29:10: key `sweep.param.0.values`: sweep point 1 sets `experiment.spin_hz` = -10",
        ),
        (
            SCENARIO.replace("joint = true", "joint = true\nsmoothing = 3"),
            "cli.toml:26:1: key `analysis.estimator.1.smoothing`",
        ),
    ];
    for (text, want) in cases {
        let file = dir.path().join("cli.toml");
        std::fs::write(&file, &text).unwrap();
        let o = run(&dir.path().join("o"), &file, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(want), "expected `{want}` in: {err}");
    }
}
