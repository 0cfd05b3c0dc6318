//! `magsonde bench` as a user runs it: a small run reports every figure and
//! verdict (values finite and positive, the two workloads' mean ratios
//! close to each other), `magsonde bench recorded` on a small recording
//! (every case run, each child's verdict read back), and bad arguments are
//! bad input (exit 2). No assertion on speed: figures depend on the machine
//! (docs/performance.md).

use crate::common::magsonde;

#[test]
fn small_bench_reports_every_figure() {
    let out = magsonde()
        .args([
            "bench",
            "--trials",
            "60",
            "--loop-trials",
            "60",
            "--repeat",
            "1",
            "--json",
        ])
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["samples_per_trial"], 18_000);
    for key in [
        "reference_loop",
        "generator_block_kernel",
        "generator_general_kernel",
        "engine_1_thread",
        "engine_n_threads",
    ] {
        let ns = v[key]["wall_ns_per_sample"].as_f64().unwrap_or(f64::NAN);
        assert!(ns.is_finite() && ns > 0.0, "{key}: {ns}");
    }
    for key in [
        "reference_loop_trials_per_s",
        "engine_1_thread_trials_per_s",
        "engine_n_threads_trials_per_s",
    ] {
        let x = v[key].as_f64().unwrap_or(f64::NAN);
        assert!(x.is_finite() && x > 0.0, "{key}: {x}");
    }
    let checks = v["checks"].as_array().expect("checks");
    assert!(!checks.is_empty());
    for c in checks {
        let value = c["value"].as_f64().unwrap();
        assert!(value.is_finite() && value > 0.0);
        assert_eq!(
            c["pass"].as_bool().unwrap(),
            value >= c["target"].as_f64().unwrap()
        );
    }
    // 60 trials each: the two mean ratios agree to a few MC errors
    // (sd 0.007 per trial, so 4·0.007·√(2/60) ≈ 0.005).
    let (e, l) = (
        v["ratio_mean_engine"].as_f64().unwrap(),
        v["ratio_mean_loop"].as_f64().unwrap(),
    );
    assert!((e - l).abs() < 0.006, "engine {e} vs loop {l}");

    // The table form names every figure.
    let out = magsonde()
        .args([
            "bench",
            "--trials",
            "20",
            "--loop-trials",
            "10",
            "--repeat",
            "1",
        ])
        .output()
        .expect("runs");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for word in [
        "reference hand loop",
        "block kernel",
        "general kernel",
        "engine, 1 thread",
        "target >= 0.80",
    ] {
        assert!(text.contains(word), "missing {word:?} in\n{text}");
    }
}

#[test]
fn bad_arguments_are_bad_input() {
    for args in [
        &["bench", "--trials", "0"][..],
        &["bench", "--repeat", "0"],
        &["bench", "--threads", "0"],
        &["bench", "--loop-trials", "x"],
        &["bench", "--trials", "5", "recorded"],
    ] {
        let out = magsonde().args(args).output().expect("runs");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!out.stderr.is_empty());
    }
    // Refused before any file is written.
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec");
    for bad in [&["--mb", "0"][..], &["--mb", "1", "--repeat", "0"]] {
        let out = magsonde()
            .args(["bench", "recorded", "--dir"])
            .arg(&rec)
            .args(bad)
            .output()
            .expect("runs");
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        assert!(!rec.exists(), "{bad:?}");
    }
}

#[test]
fn recorded_bench_runs_calibrate_on_both_layouts() {
    let dir = tempfile::tempdir().unwrap();
    let out = magsonde()
        .args([
            "bench",
            "recorded",
            "--mb",
            "1.5",
            "--sample-rate-hz",
            "400",
        ])
        .args(["--repeat", "1", "--json", "--dir"])
        .arg(dir.path())
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let bytes = std::fs::metadata(dir.path().join("recording.csv"))
        .unwrap()
        .len();
    assert_eq!(v["files"]["recording_bytes"].as_u64(), Some(bytes));
    assert!(dir.path().join("runs/runs.csv").is_file());
    assert_eq!(v["written"], true);
    let cases = v["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 4);
    for c in cases {
        // Each child calibrated the recording and found its roll-off.
        assert_eq!(c["verdict"], "rolloff", "{c}");
        let (b, wall) = (c["bytes"].as_f64().unwrap(), c["wall_s"].as_f64().unwrap());
        assert!(wall > 0.0 && b > 0.0);
        assert!((c["mb_per_s"].as_f64().unwrap() - b * 1e-6 / wall).abs() < 1e-9);
        if cfg!(target_os = "linux") {
            assert!(c["peak_rss_mib"].as_f64().unwrap() > 1.0, "{c}");
        }
    }
    for c in v["checks"].as_array().expect("checks") {
        let (value, target) = (c["value"].as_f64().unwrap(), c["target"].as_f64().unwrap());
        let pass = if c["goal"] == "at_least" {
            value >= target
        } else {
            value <= target
        };
        assert_eq!(c["pass"].as_bool(), Some(pass), "{c}");
    }
    // Again: the files are reused.
    let again = magsonde()
        .args([
            "bench",
            "recorded",
            "--mb",
            "1.5",
            "--sample-rate-hz",
            "400",
        ])
        .args(["--repeat", "1", "--dir"])
        .arg(dir.path())
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&again.stdout);
    assert!(
        again.status.success() && text.contains("files reused"),
        "{text}"
    );
    assert!(text.contains("targets (issue 25)"), "{text}");
}
