//! No NaN or infinity ever reaches an output file.
//!
//! `magsonde simulate`, `calibrate --json` and `run` are run on edge-case
//! inputs (aliased sampling, noise-free data whose fits are exact, a single
//! angle whose design is rank-deficient in every trial, zero-amplitude
//! records, outlier policies that remove or downweight observations) and
//! every text file they write, and the JSON on stdout, is scanned for the
//! tokens `NaN`, `inf`, `-inf`, `Infinity` (case-insensitive, as whole
//! tokens, so `influence` does not count). A quantity that is undefined must
//! be an empty cell or `null`, never a non-finite number.

use std::path::{Path, PathBuf};
use std::process::Command;

fn magsonde(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_magsonde"))
        .args(args)
        .output()
        .expect("run magsonde")
}

/// The non-finite tokens of a text: whole words such as `NaN`, `inf`,
/// `Infinity` (a leading sign is part of the separator).
fn nonfinite_tokens(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '.'))
        .filter(|t| {
            let t = t.trim_matches('.').to_ascii_lowercase();
            t == "nan" || t == "inf" || t == "infinity"
        })
        .map(str::to_owned)
        .collect()
}

fn text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            text_files(&p, out);
        } else if matches!(
            p.extension().and_then(|e| e.to_str()),
            Some("csv" | "json" | "toml" | "md" | "svg")
        ) {
            out.push(p);
        }
    }
}

fn assert_clean(what: &str, text: &str) {
    let bad = nonfinite_tokens(text);
    assert!(bad.is_empty(), "{what}: non-finite tokens {bad:?}");
}

fn assert_dir_clean(dir: &Path) -> usize {
    let mut files = Vec::new();
    text_files(dir, &mut files);
    for f in &files {
        assert_clean(
            &f.display().to_string(),
            &std::fs::read_to_string(f).unwrap(),
        );
    }
    files.len()
}

#[test]
fn the_scanner_finds_nonfinite_tokens() {
    assert_eq!(nonfinite_tokens("1,NaN,2"), ["NaN"]);
    assert_eq!(nonfinite_tokens("x = -inf"), ["inf"]);
    assert_eq!(nonfinite_tokens("[Infinity, 1e308]"), ["Infinity"]);
    assert!(nonfinite_tokens("influence, nanoseconds, 1e-5, info").is_empty());
}

const BASE: &str = r#"
[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0

[experiment]
field = 0.46
angles_deg = [0.0, 45.0, 90.0, 135.0, 180.0]
spin_hz = 10.0
sample_rate_hz = 200.0
cycles = 2

[monte_carlo]
seed = 3
trials = 6
per_trial_output = true
"#;

fn edit(old: &str, new: &str) -> String {
    assert!(BASE.contains(old), "{old}");
    BASE.replacen(old, new, 1)
}

#[test]
fn simulate_and_run_edge_cases_write_only_finite_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let noisy = "[sensor.noise]\nsigma = 0.5\n\n[experiment]";
    let estimators = "\n[[analysis.estimator]]\nname = \"report\"\n\n[[analysis.estimator]]\n\
                      name = \"robust\"\nlevel = \"sine3\"\namplitude = \"sine3\"\noutliers = \"tukey\"\n\
                      joint = true\n";
    let cases = [
        // Noise-free: every fit is exact (perfect-fit errors in each trial).
        ("noise_free", BASE.to_owned()),
        // fs < 2·f_spin: aliased, a warning.
        (
            "aliased",
            edit("sample_rate_hz = 200.0", "sample_rate_hz = 15.0")
                .replace("cycles = 2", "cycles = 4"),
        ),
        // One angle: rank-deficient in every trial.
        (
            "one_angle",
            edit(
                "angles_deg = [0.0, 45.0, 90.0, 135.0, 180.0]",
                "angles_deg = [30.0, 30.0, 30.0, 30.0]",
            ),
        ),
        // Angles 0 and 180 only: all amplitudes are (almost) zero.
        (
            "zero_amplitude",
            edit(
                "angles_deg = [0.0, 45.0, 90.0, 135.0, 180.0]",
                "angles_deg = [0.0, 180.0, 0.0, 180.0]",
            )
            .replace("[experiment]", noisy),
        ),
        // Noisy, several estimators, a sweep up to a steep roll-off.
        (
            "sweep",
            format!(
                "{}{estimators}\n[sweep]\n[[sweep.param]]\npath = \"sensor.bandwidth.cutoff_hz\"\nvalues = [0.5, 1000.0]\n",
                edit(
                    "[experiment]",
                    "[sensor.bandwidth]\nmodel = \"first_order\"\ncutoff_hz = 16.0\n\n[sensor.noise]\nsigma = 0.5\n\n[experiment]"
                )
            ),
        ),
    ];
    for (name, text) in cases {
        let file = tmp.path().join(format!("{name}.toml"));
        std::fs::write(&file, text).unwrap();
        let f = file.to_str().unwrap();
        let sim_dir = tmp.path().join(format!("{name}-sim"));
        let o = magsonde(&["simulate", f, "--out", sim_dir.to_str().unwrap()]);
        assert!(
            o.status.success(),
            "{name} simulate: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(assert_dir_clean(&sim_dir) >= 2, "{name}");
        let run_dir = tmp.path().join(format!("{name}-run"));
        let o = magsonde(&[
            "run",
            f,
            "--out",
            run_dir.to_str().unwrap(),
            "--quiet",
            "--format",
            "svg",
        ]);
        assert!(
            o.status.success(),
            "{name} run: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert_clean(
            &format!("{name} run stdout"),
            &String::from_utf8_lossy(&o.stdout),
        );
        assert!(assert_dir_clean(&run_dir) >= 4, "{name}");
        // Calibrating the simulated records: Ok or a clean error, never NaN.
        let o = magsonde(&[
            "calibrate",
            sim_dir.join("records.csv").to_str().unwrap(),
            "--sensor",
            "inclined",
            "--json",
        ]);
        assert!(
            matches!(o.status.code(), Some(0 | 2)),
            "{name} calibrate: {:?}",
            o.status
        );
        assert_clean(
            &format!("{name} calibrate --json"),
            &String::from_utf8_lossy(&o.stdout),
        );
    }
}

#[test]
fn calibrate_json_edge_cases_are_finite() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_inputs");
    let tab = corpus.join("tab_bom_crlf.csv");
    let ser = corpus.join("ser_ok.csv");
    let tab = tab.to_str().unwrap();
    let ser = ser.to_str().unwrap();
    let runs: &[&[&str]] = &[
        &[tab, "--sensor", "inclined"],
        &[tab, "--sensor", "orthogonal"],
        &[tab, "--sensor", "inclined", "--outliers", "bonferroni"],
        &[tab, "--sensor", "inclined", "--outliers", "huber"],
        &[tab, "--sensor", "inclined", "--outliers", "tukey"],
        &[
            tab,
            "--sensor",
            "inclined",
            "--outliers",
            "manual:1,2,3,4,5",
        ],
        &[tab, "--sensor", "inclined", "--mount-deg", "89.999"],
        &[ser, "--sensor", "inclined", "--reduce", "sine4"],
        &[ser, "--sensor", "inclined", "--reduce", "sine3"],
        &[ser, "--sensor", "inclined", "--reduce", "midrange,rms"],
        &[ser, "--sensor", "orthogonal", "--reduce", "mean_all"],
    ];
    for args in runs {
        let mut a = vec!["calibrate"];
        a.extend_from_slice(args);
        a.push("--json");
        let o = magsonde(&a);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let out = String::from_utf8_lossy(&o.stdout);
        let _: serde_json::Value = serde_json::from_str(&out).expect("valid JSON");
        assert_clean(&format!("{args:?}"), &out);
    }
}
