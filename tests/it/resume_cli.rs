//! `magsonde run --resume DIR`: a run killed with SIGKILL midway and resumed
//! ends with the same files, byte for byte, as an uninterrupted run; damaged
//! or foreign checkpoints are refused with exit 2 naming the file.
//!
//! The reference is the uninterrupted run of the same scenario in another
//! directory. The test polls (no timed assertion): it waits, with a generous
//! overall limit, until checkpoint.json records some but not all trials, then
//! kills the process.

use crate::common::magsonde;
use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

/// 4 sweep points × 24 000 trials = 12 waves of 16 chunks of 500 trials:
/// a second or more in the test profile, so there is time to kill it midway
/// (the test retries with more trials if not).
const SCENARIO: &str = r#"
name = "resume"
[sensor]
bias = 88.77
scale_factor_axial = 82.0
scale_factor_transverse = 69.5
mount_deg = 75.0
noise = { sigma = 0.5 }
bandwidth = { model = "first_order", cutoff_hz = 16.0 }
[experiment]
field = 0.46
angles_deg = [0.0, 60.0, 120.0, 180.0]
spin_hz = 10.0
sample_rate_hz = 160.0
cycles = 2
[monte_carlo]
trials = 24000
per_trial_output = true
[[analysis.estimator]]
name = "report"
[sweep]
[[sweep.param]]
path = "experiment.spin_hz"
values = [5.0, 10.0, 15.0, 20.0]
"#;

/// The files a finished run leaves, compared byte for byte.
const OUTPUTS: &[&str] = &[
    "summary.json",
    "summary.csv",
    "trials.csv",
    "scenario.resolved.toml",
    "figures/histograms.json",
];

fn run_to_end(args: &[&str]) -> Output {
    let o = magsonde().args(args).output().expect("run magsonde");
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// (trials_done, trials_total) recorded in DIR/checkpoint.json, if it is
/// there and readable.
fn checkpoint_progress(dir: &Path) -> Option<(u64, u64)> {
    let text = std::fs::read_to_string(dir.join("checkpoint.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    Some((v["trials_done"].as_u64()?, v["trials_total"].as_u64()?))
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn killed_run_resumes_to_identical_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("resume.toml");
    // Start the run and poll until a checkpoint records at least one sweep
    // point but not all of the trials. If a fast machine finishes before that, retry with 4 times
    // the trials (so the test needs no timing assumption either way).
    let mut trials = 24_000u64;
    let mut attempt = 0;
    let (killed, at) = loop {
        attempt += 1;
        let killed = tmp.path().join(format!("killed-{attempt}"));
        std::fs::write(
            &file,
            SCENARIO.replace("trials = 24000", &format!("trials = {trials}")),
        )
        .unwrap();
        let mut child = magsonde()
            .arg("run")
            .arg(&file)
            .arg("--out")
            .arg(&killed)
            .args(["--quiet", "--format", "svg", "--threads", "2"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start magsonde");
        let limit = Instant::now() + Duration::from_secs(120);
        let at = loop {
            if let Some((done, total)) = checkpoint_progress(&killed) {
                // Past the first of the 4 sweep points: the checkpoint then
                // holds a finished point and one in progress (or finished).
                if done >= total / 4 && done < total {
                    break Some((done, total));
                }
            }
            if let Some(status) = child.try_wait().unwrap() {
                assert!(status.success(), "the run failed: {status}");
                break None;
            }
            assert!(Instant::now() < limit, "no checkpoint within 120 s");
            std::thread::sleep(Duration::from_millis(10));
        };
        if let Some(at) = at {
            child.kill().unwrap(); // SIGKILL on Unix
            child.wait().unwrap();
            break (killed, at);
        }
        assert!(
            attempt < 4,
            "every run ended before it could be killed midway"
        );
        trials *= 4;
    };
    eprintln!("killed after {} of {} trials", at.0, at.1);
    // Killed midway: the last checkpoint is incomplete and there is no summary.
    let (done, total) = checkpoint_progress(&killed).expect("checkpoint after the kill");
    assert!(done >= at.0 && done < total, "{done} of {total}");
    assert!(!killed.join("summary.json").exists());
    assert!(killed.join("trials.csv.partial").exists());

    // Damaged or foreign checkpoints are refused (on copies).
    type Tamper = fn(&Path);
    let cases: &[(&str, Tamper, &[&str])] = &[
        (
            "edited scenario",
            |d| {
                let p = d.join("scenario.resolved.toml");
                let t = std::fs::read_to_string(&p).unwrap();
                std::fs::write(&p, t.replace("bias = 88.77", "bias = 88.78")).unwrap();
            },
            &["scenario.resolved.toml", "hash", "differs", "edited"],
        ),
        (
            "other version",
            |d| {
                let p = d.join("checkpoint.json");
                let t = std::fs::read_to_string(&p).unwrap();
                let v = format!("\"version\":\"{}\"", env!("CARGO_PKG_VERSION"));
                assert!(t.contains(&v));
                std::fs::write(&p, t.replacen(&v, "\"version\":\"9.9.9\"", 1)).unwrap();
            },
            &[
                "checkpoint.json",
                "written by magsonde 9.9.9",
                "this is magsonde",
            ],
        ),
        (
            // A checkpoint of format version 1 (before the noise-free
            // statistics): no `format_version` field.
            "old format",
            |d| {
                let p = d.join("checkpoint.json");
                let t = std::fs::read_to_string(&p).unwrap();
                let v = "\"format_version\":2,";
                assert!(t.contains(v));
                std::fs::write(&p, t.replacen(v, "", 1)).unwrap();
            },
            &[
                "checkpoint.json",
                "format version 1",
                "expected version 2",
                "rerun from the start",
            ],
        ),
        (
            "truncated trials",
            |d| {
                let p = d.join("trials.csv.partial");
                std::fs::OpenOptions::new()
                    .write(true)
                    .open(&p)
                    .unwrap()
                    .set_len(10)
                    .unwrap();
            },
            &["trials.csv.partial", "10 bytes", "the checkpoint recorded"],
        ),
        (
            "garbled checkpoint",
            |d| std::fs::write(d.join("checkpoint.json"), "{ nope").unwrap(),
            &["checkpoint.json", "not a checkpoint"],
        ),
    ];
    for (i, (what, tamper, want)) in cases.iter().enumerate() {
        let copy = tmp.path().join(format!("tampered-{i}"));
        copy_dir(&killed, &copy);
        tamper(&copy);
        let o = magsonde()
            .arg("run")
            .arg("--resume")
            .arg(&copy)
            .arg("--quiet")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        for w in *want {
            assert!(err.contains(w), "{what}: expected `{w}` in: {err}");
        }
        assert!(!copy.join("summary.json").exists(), "{what}");
    }

    // Resume, and compare with an uninterrupted run.
    let k = killed.to_str().unwrap();
    let o = run_to_end(&["run", "--resume", k, "--quiet", "--threads", "2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("resuming"), "{err}");
    assert!(!killed.join("checkpoint.json").exists());
    assert!(!killed.join("trials.csv.partial").exists());
    let whole = tmp.path().join("whole");
    run_to_end(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        whole.to_str().unwrap(),
        "--quiet",
        "--format",
        "svg",
        "--threads",
        "1",
    ]);
    for f in OUTPUTS {
        let (a, b) = (
            std::fs::read(killed.join(f)).unwrap(),
            std::fs::read(whole.join(f)).unwrap(),
        );
        assert!(a == b, "{f} differs after the resume");
    }
    // Every figure too.
    let mut figures = 0;
    for e in std::fs::read_dir(whole.join("figures")).unwrap() {
        let name = e.unwrap().file_name();
        let (a, b) = (
            std::fs::read(killed.join("figures").join(&name)).unwrap(),
            std::fs::read(whole.join("figures").join(&name)).unwrap(),
        );
        assert!(a == b, "figure {name:?} differs after the resume");
        figures += 1;
    }
    assert!(figures > 4, "{figures} figures");
    let lines = std::fs::read_to_string(whole.join("trials.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(lines as u64, 1 + 4 * trials * 4);

    // The run is complete now: a second resume is refused.
    let o = magsonde().args(["run", "--resume", k]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("checkpoint.json") && err.contains("complete"),
        "{err}"
    );
}

#[test]
fn resume_needs_a_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let o = magsonde()
        .arg("run")
        .arg("--resume")
        .arg(tmp.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("checkpoint.json: no checkpoint"), "{err}");
    // Neither a scenario nor --resume.
    let o = magsonde().arg("run").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    // An interrupted adaptive run has no checkpoint, and says why.
    let adaptive = tmp.path().join("adaptive");
    std::fs::create_dir_all(&adaptive).unwrap();
    std::fs::write(
        adaptive.join("scenario.resolved.toml"),
        SCENARIO.replace(
            "trials = 24000\nper_trial_output = true\n",
            "[monte_carlo.adaptive]\ntolerance = 0.01\nblock_size = 500\nmax_trials = 2000\n",
        ),
    )
    .unwrap();
    let o = magsonde()
        .arg("run")
        .arg("--resume")
        .arg(&adaptive)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("adaptive") && err.contains("cannot be resumed"),
        "{err}"
    );
}

#[test]
fn a_fresh_run_discards_a_stale_checkpoint_with_a_warning() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("small.toml");
    std::fs::write(&file, SCENARIO.replace("trials = 24000", "trials = 300")).unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("checkpoint.json"), "{}").unwrap();
    std::fs::write(out.join(".checkpoint.json.tmp-1"), "half").unwrap();
    let o = run_to_end(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--no-plots",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning:") && err.contains("discarded"),
        "{err}"
    );
    assert!(out.join("summary.json").is_file());
    assert!(!out.join("checkpoint.json").exists());
    assert!(!out.join(".checkpoint.json.tmp-1").exists());
}
