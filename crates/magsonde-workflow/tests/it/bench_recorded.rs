//! The recorded-data benchmark: the recording's two layouts against each
//! other and against the closed forms of the sensor (Eq 4 levels, the
//! first-order analog roll-off), its determinism and reuse, and the timing
//! logic on a scripted runner.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::ffi::OsString;
use std::path::Path;

use magsonde_workflow::bench_recorded::measure::{
    ChildRun, Goal, Layout, Runner, TARGET_MB_PER_S, measure, text,
};
use magsonde_workflow::bench_recorded::{
    Freshness, RATES_HZ, RecordingConfig, RecordingFiles, ensure_recording, write_recording,
};
use magsonde_workflow::{ErrorKind, MemoryStore, Silent};

use crate::common::text as file_text;

/// A small recording: 400 Hz, about 0.6 MB (1 s records: two cycles at 2 Hz).
const SMALL: RecordingConfig = RecordingConfig {
    target_bytes: 600_000,
    sample_rate_hz: Some(400.0),
    seed: None,
};

fn written(cfg: &RecordingConfig) -> (MemoryStore, RecordingFiles) {
    let store = MemoryStore::new();
    let files = write_recording(&store, &Silent, Path::new("b"), cfg).unwrap();
    (store, files)
}

/// Every file of a store, by path.
fn all_files(store: &MemoryStore) -> BTreeMap<String, Vec<u8>> {
    store
        .paths()
        .into_iter()
        .map(|p| (p.display().to_string(), store.get(&p).unwrap()))
        .collect()
}

/// Least squares of `y ≈ a + b cos x + c sin x`: (a, √(b² + c²)).
#[allow(
    clippy::needless_range_loop,
    reason = "Gauss-Jordan elimination reads clearest with indices"
)]
fn sine_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let mut m = [[0.0; 4]; 3];
    for (&xi, &yi) in x.iter().zip(y) {
        let row = [1.0, xi.cos(), xi.sin()];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += row[i] * row[j];
            }
            m[i][3] += row[i] * yi;
        }
    }
    for col in 0..3 {
        for r in 0..3 {
            if r != col {
                let f = m[r][col] / m[col][col];
                for k in 0..4 {
                    m[r][k] -= f * m[col][k];
                }
            }
        }
    }
    let p: Vec<f64> = (0..3).map(|i| m[i][3] / m[i][i]).collect();
    (p[0], p[1].hypot(p[2]))
}

#[test]
fn the_recording_has_both_layouts_with_the_same_samples() {
    let (store, files) = written(&SMALL);
    let n = files.samples_per_record;
    assert_eq!(files.records, 12 * RATES_HZ.len());
    let rec = file_text(&store, "b/recording.csv");
    assert_eq!(rec.len() as u64, files.recording_bytes);
    // About the target: within 2 %.
    let off = rec.len() as f64 / SMALL.target_bytes as f64 - 1.0;
    assert!(off.abs() < 0.02, "{} bytes", rec.len());
    let mut lines = rec.lines();
    assert_eq!(
        lines.next(),
        Some("record,angle_deg,t_s,output,spin_hz,roll_deg")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), files.records * n);
    let sheet = file_text(&store, "b/runs/runs.csv");
    let sheet: Vec<&str> = sheet.lines().collect();
    assert_eq!(sheet[0], "file,angle_deg,spin_hz");
    let (mut largest, mut data_bytes) = (0u64, 0u64);
    for (i, block) in rows.chunks(n).enumerate() {
        let (angle, spin) = (30.0 * (i % 12) as f64, RATES_HZ[i / 12]);
        assert_eq!(sheet[i + 1], format!("r{i:03}.csv,{angle},{spin}"));
        let data = file_text(&store, &format!("b/runs/r{i:03}.csv"));
        data_bytes += data.len() as u64;
        let mut data_lines = data.lines();
        assert_eq!(data_lines.next(), Some("t_s,output,roll_deg"));
        for (k, (row, line)) in block.iter().zip(data_lines).enumerate() {
            assert_eq!(row[0], i.to_string());
            assert_eq!(row[1].parse::<f64>().unwrap(), angle);
            assert_eq!(row[4].parse::<f64>().unwrap(), spin);
            assert_eq!(line, format!("{},{},{}", row[2], row[3], row[5]));
            let t: f64 = row[2].parse().unwrap();
            assert!(
                (t - k as f64 / 400.0).abs() < 1e-12,
                "record {i} sample {k}: t {t}"
            );
        }
        largest = largest.max(block.iter().map(|r| r.join(",").len() as u64 + 1).sum());
    }
    assert_eq!(files.manifest_data_bytes, data_bytes);
    assert_eq!(files.largest_record_bytes, largest);
}

#[test]
fn each_record_follows_the_sensor_closed_forms() {
    let (store, files) = written(&SMALL);
    let n = files.samples_per_record;
    let rec = file_text(&store, "b/recording.csv");
    let rows: Vec<Vec<f64>> = rec
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (b, sf, m, mount) = (88.77, 82.0, 0.46, 75f64.to_radians());
    for (i, block) in rows.chunks(n).enumerate() {
        let (theta, f) = (block[0][1].to_radians(), block[0][4]);
        // The roll reference turns at the spin rate: 360 f / fs degrees a sample.
        for w in block.windows(2) {
            let step = (w[1][5] - w[0][5]).rem_euclid(360.0);
            assert!(
                (step - 360.0 * f / 400.0).abs() < 1e-6,
                "record {i}: step {step}"
            );
        }
        // The 8-bit ADC's integer counts.
        assert!(
            block
                .iter()
                .all(|r| r[3] == r[3].round() && (0.0..=255.0).contains(&r[3]))
        );
        let roll: Vec<f64> = block.iter().map(|r| r[5] * PI / 180.0).collect();
        let out: Vec<f64> = block.iter().map(|r| r[3]).collect();
        let (level, amp) = sine_fit(&roll, &out);
        // Eq 4: b + Sf·|M|·cos θ2·cos θm; the amplitude Sf·|M|·sin θ2·|sin θm| through
        // the first-order analog filter's gain 1/√(1 + (f/fc)²) at fc = 16 Hz.
        let level_true = b + sf * m * mount.cos() * theta.cos();
        let gain = 1.0 / (1.0 + (f / 16.0).powi(2)).sqrt();
        let amp_true = sf * m * mount.sin() * theta.sin().abs() * gain;
        assert!(
            (level - level_true).abs() < 0.15,
            "record {i}: level {level} vs {level_true}"
        );
        assert!(
            (amp - amp_true).abs() < 0.15,
            "record {i}: amplitude {amp} vs {amp_true}"
        );
    }
}

#[test]
fn the_same_configuration_writes_the_same_bytes() {
    let (a, _) = written(&SMALL);
    let (b, _) = written(&SMALL);
    assert_eq!(all_files(&a), all_files(&b));
    let (c, _) = written(&RecordingConfig {
        seed: Some(7),
        ..SMALL
    });
    assert_ne!(
        a.get(Path::new("b/recording.csv")),
        c.get(Path::new("b/recording.csv"))
    );
}

#[test]
fn a_matching_recording_is_reused_and_another_is_written() {
    let store = MemoryStore::new();
    let dir = Path::new("b");
    let (first, fresh) = ensure_recording(&store, &Silent, dir, &SMALL).unwrap();
    assert_eq!(fresh, Freshness::Written);
    let (again, fresh) = ensure_recording(&store, &Silent, dir, &SMALL).unwrap();
    assert_eq!((fresh, &again), (Freshness::Reused, &first));
    let bigger = RecordingConfig {
        target_bytes: 700_000,
        ..SMALL
    };
    let (other, fresh) = ensure_recording(&store, &Silent, dir, &bigger).unwrap();
    assert_eq!(fresh, Freshness::Written);
    assert!(other.samples_per_record > first.samples_per_record);
    // A recording.csv of another size than its stamp's is written again.
    store.insert(
        "b/recording.csv",
        "record,angle_deg,t_s,output,spin_hz,roll_deg\n",
    );
    let (_, fresh) = ensure_recording(&store, &Silent, dir, &bigger).unwrap();
    assert_eq!(fresh, Freshness::Written);
}

#[test]
fn a_zero_target_is_bad_input() {
    let store = MemoryStore::new();
    let cfg = RecordingConfig {
        target_bytes: 0,
        ..SMALL
    };
    let e = write_recording(&store, &Silent, Path::new("b"), &cfg).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Input);
    let m = e.spelled(&magsonde_study::options::Flags);
    assert!(m.starts_with("--mb: expected a size above 0"), "{m}");
    assert!(e.to_string().starts_with("mb: expected"), "{e}");
}

/// A runner with scripted wall times: the manifest twice as fast on two
/// threads, each round slower than the one before but the first.
struct Scripted {
    help: &'static str,
    calls: RefCell<Vec<Vec<String>>>,
}

impl Runner for Scripted {
    fn calibrate_help(&self) -> magsonde_workflow::Result<String> {
        Ok(self.help.to_owned())
    }

    fn run(&self, args: &[OsString]) -> magsonde_workflow::Result<ChildRun> {
        let args: Vec<String> = args.iter().map(|a| a.to_string_lossy().into()).collect();
        let round = self.calls.borrow().len() / 4;
        let manifest = args.iter().any(|a| a == "--manifest");
        let two = args.windows(2).any(|w| w[0] == "--threads" && w[1] == "2");
        let wall = if manifest && two { 1.0 } else { 2.0 } * (1.0 + round as f64);
        let stdout = r#"{"frequency": {"verdict": {"explanation": "rolloff"}}}"#.to_owned();
        self.calls.borrow_mut().push(args);
        let peak = if round == 1 { 90 << 20 } else { 10 << 20 };
        Ok(ChildRun {
            wall_s: wall,
            peak_rss_bytes: Some(peak),
            stdout,
        })
    }
}

fn small_files() -> RecordingFiles {
    RecordingFiles {
        version: magsonde_workflow::VERSION.to_owned(),
        target_bytes: 600_000_000,
        sample_rate_hz: 10_000.0,
        seed: 25,
        records: 60,
        samples_per_record: 100,
        recording_bytes: 600_000_000,
        manifest_data_bytes: 400_000_000,
        largest_record_bytes: 10 << 20,
    }
}

#[test]
fn measure_times_four_cases_and_checks_the_targets() {
    let runner = Scripted {
        help: "  --threads <N>  worker threads",
        calls: RefCell::new(Vec::new()),
    };
    let files = small_files();
    let r = measure(&runner, Path::new("d"), (&files, Freshness::Reused), 2).unwrap();
    let calls = runner.calls.borrow();
    assert_eq!(calls.len(), 8);
    assert_eq!(
        calls[0].join(" "),
        "calibrate d/recording.csv --sensor inclined --latency free --json --threads 1"
    );
    assert_eq!(
        calls[3].join(" "),
        "calibrate --manifest d/runs/runs.csv --sensor inclined --latency free --json --threads 2"
    );
    assert!(r.threads_flag && !r.written);
    // 64 MiB + 2 × 10 MiB.
    assert_eq!(r.memory_bound_mib, 84.0);
    assert_eq!(r.cases.len(), 4);
    for c in &r.cases {
        // The best round is the first; the peak the largest (the second round's).
        let wall = if c.layout == Layout::Manifest && c.threads == 2 {
            1.0
        } else {
            2.0
        };
        assert_eq!(c.wall_s, wall);
        assert_eq!(c.mb_per_s, c.bytes as f64 * 1e-6 / wall);
        assert_eq!(c.peak_rss_mib, Some(90.0));
        assert_eq!(c.verdict.as_deref(), Some("rolloff"));
    }
    let check = |name: &str| r.checks.iter().find(|c| c.name == name).unwrap();
    let one = check("recording.csv, 1 thread (MB/s)");
    assert_eq!(
        (one.value, one.target, one.goal),
        (300.0, TARGET_MB_PER_S, Goal::AtLeast)
    );
    assert!(one.pass);
    assert!(check("manifest, 1 thread (MB/s)").pass);
    let speedup = check("manifest, 2 threads / 1 thread");
    assert_eq!(speedup.value, 2.0);
    assert!(speedup.pass);
    let peak = check("manifest, 2 threads: peak RSS (MiB)");
    assert_eq!(
        (peak.value, peak.goal, peak.pass),
        (90.0, Goal::AtMost, false)
    );
    let t = text(&r);
    assert!(t.contains("PASS") && t.contains("FAIL"), "{t}");
    assert!(!t.contains('*'), "{t}");
}

#[test]
fn a_binary_without_threads_runs_the_default_and_says_so() {
    let runner = Scripted {
        help: "  --manifest <RUNS.csv>",
        calls: RefCell::new(Vec::new()),
    };
    let files = small_files();
    let r = measure(&runner, Path::new("d"), (&files, Freshness::Written), 1).unwrap();
    assert!(!r.threads_flag && r.written);
    assert!(
        runner
            .calls
            .borrow()
            .iter()
            .all(|a| !a.contains(&"--threads".to_owned()))
    );
    let t = text(&r);
    assert!(t.contains("no --threads"), "{t}");
    assert!(t.contains("1*"), "{t}");
    let e = measure(&runner, Path::new("d"), (&files, Freshness::Written), 0).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Input);
}

/// A probe with fixed figures.
struct Fixed;

impl magsonde_workflow::bench::Probe for Fixed {
    fn peak_rss_bytes(&self, _pid: u32) -> Option<u64> {
        Some(42)
    }

    fn load_average(&self) -> Option<String> {
        Some("0.5".into())
    }

    fn cpu_s(&self) -> Option<f64> {
        None
    }
}

#[test]
fn the_child_runner_hands_back_the_child_s_output_and_the_probe_s_peak() {
    use magsonde_workflow::bench_recorded::child::ChildProcess;
    let sh = ChildProcess {
        exe: "/bin/sh".into(),
        probe: &Fixed,
    };
    let args: Vec<OsString> = ["-c", "echo out; echo err >&2; sleep 0.05"]
        .iter()
        .map(OsString::from)
        .collect();
    let run = sh.run(&args).unwrap();
    assert_eq!(run.stdout, "out\n");
    assert_eq!(run.peak_rss_bytes, Some(42));
    assert!(run.wall_s > 0.0);
    let fails: Vec<OsString> = ["-c", "echo broken >&2; exit 3"]
        .iter()
        .map(OsString::from)
        .collect();
    let e = sh.run(&fails).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Runtime);
    assert!(
        e.to_string().contains("failed") && e.to_string().ends_with("broken"),
        "{e}"
    );
}

#[test]
fn report_mc_refuses_zero_counts_before_any_work() {
    use magsonde_mc::bench::measure::BenchPlan;
    use magsonde_study::options::Names;
    let plan = BenchPlan {
        trials: 1,
        loop_trials: 0,
        repeat: 1,
        threads: None,
    };
    let e = magsonde_workflow::bench::report_mc(&Fixed, &plan).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Input);
    assert_eq!(
        e.spelled(&Names),
        "trials, loop_trials and repeat must be at least 1"
    );
    let threads = BenchPlan {
        loop_trials: 1,
        threads: Some(0),
        ..plan
    };
    let e = magsonde_workflow::bench::report_mc(&Fixed, &threads).unwrap_err();
    assert_eq!(
        e.spelled(&Names),
        "threads=0: expected a number of threads >= 1"
    );
}
