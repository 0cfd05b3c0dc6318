//! `magsonde simulate` end to end: files, determinism, and bad input.

use crate::common::magsonde;
use std::path::Path;

fn repo(path: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(path)
        .display()
        .to_string()
}

fn simulate(out: &Path, extra: &[&str]) -> std::process::Output {
    let mut cmd = magsonde();
    cmd.args(["simulate", &repo("scenarios/example.toml"), "--out"])
        .arg(out)
        .args(extra);
    cmd.output().expect("run magsonde")
}

#[test]
fn writes_records_and_meta() {
    let dir = tempfile::tempdir().unwrap();
    let out = simulate(dir.path(), &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let mut rdr = csv::Reader::from_path(dir.path().join("records.csv")).unwrap();
    let header: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    for col in [
        "record",
        "angle_deg",
        "spin_hz",
        "t_s",
        "roll_rad",
        "ideal",
        "filtered",
        "output",
    ] {
        assert!(header.iter().any(|h| h == col), "missing column {col}");
    }
    let rows: Vec<csv::StringRecord> = rdr.records().map(Result::unwrap).collect();
    // 12 angles × 10 cycles × 100 samples per cycle.
    assert_eq!(rows.len(), 12 * 1000);
    for row in &rows {
        for cell in row.iter() {
            let v: f64 = cell.parse().unwrap();
            assert!(v.is_finite());
        }
    }
    // The 8-bit ADC output is integral.
    let output_col = header.iter().position(|h| h == "output").unwrap();
    assert!(
        rows.iter()
            .all(|r| r[output_col].parse::<f64>().unwrap().fract() == 0.0)
    );

    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["seed"], 524);
    assert_eq!(meta["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(meta["records"].as_array().unwrap().len(), 12);
    assert_eq!(
        meta["scenario_resolved"]["sensor"]["bandwidth"]["cutoff_hz"],
        16.0
    );
    // Truth in meta.json: ideal DC level b + Sf |M| cos θ2 cos θm at θm = 180°.
    let dc = meta["records"][0]["ideal_dc"].as_f64().unwrap();
    let want = 88.77 - 82.0 * 0.46 * 75f64.to_radians().cos();
    assert!((dc - want).abs() < 1e-12, "{dc} vs {want}");
    // No temporary files are left behind.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let c = tempfile::tempdir().unwrap();
    assert!(simulate(a.path(), &[]).status.success());
    assert!(simulate(b.path(), &[]).status.success());
    assert!(simulate(c.path(), &["--seed", "525"]).status.success());
    let read = |d: &Path| std::fs::read(d.join("records.csv")).unwrap();
    assert_eq!(read(a.path()), read(b.path()));
    assert_ne!(read(a.path()), read(c.path()));
}

#[test]
fn bad_scenarios_exit_2_with_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str, &str)] = &[
        ("empty.toml", "", "empty.toml: the file is empty"),
        (
            "unknown.toml",
            "[sensor]\nbias = 1.0\nscale_factor = 1.0\nmount_deg = 90.0\ncolour = 1\n",
            "unknown.toml:5:1: key `sensor.colour`",
        ),
        (
            "fc.toml",
            "[sensor]\nbias = 1.0\nscale_factor = 1.0\nmount_deg = 90.0\n\
             [sensor.bandwidth]\nmodel = \"first_order\"\ncutoff_hz = -1.0\n\
             [experiment]\nfield = 1.0\nangles_deg = [0.0]\nspin_hz = 1.0\n\
             sample_rate_hz = 100.0\ncycles = 1\n",
            "fc.toml:7:13: key `sensor.bandwidth.cutoff_hz`",
        ),
    ];
    for (name, text, want) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let out = magsonde()
            .current_dir(dir.path())
            .args(["simulate", name, "--out", "o"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(want), "{name}: {stderr}");
        assert!(!dir.path().join("o").exists(), "{name}: output written");
    }
    let out = magsonde()
        .args(["simulate", "/nonexistent/file.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/file.toml"));
}
