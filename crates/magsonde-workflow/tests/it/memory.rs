//! The entry points for data in memory (the Python package's): a table of
//! columns calibrated as the same file, a simulation's records against
//! records.csv, and a run stopped by its monitor's cancel flag.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use magsonde_mc::engine::Progress;
use magsonde_mc::scenario::Scenario;
use magsonde_study::columns::{Column, from_columns};
use magsonde_study::input::{Data, ReadConfig};
use magsonde_workflow::calibrate::{CalibrateJob, calibrate, calibrate_data};
use magsonde_workflow::run::{RunSettings, Workers, run_scenario};
use magsonde_workflow::simulate::{SimulateJob, simulate, simulate_records};
use magsonde_workflow::{ErrorKind, MemoryStore, Monitor, Silent};

use crate::calibrate::request;
use crate::common::{scenario, text};

const DS2: &str = include_str!("../../../../scenarios/data/arl-mr-524-table-2.csv");

fn columns_of(csv: &str) -> Vec<(String, Vec<f64>)> {
    let mut lines = csv.lines();
    let names: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for l in lines.filter(|l| !l.trim().is_empty()) {
        for (c, v) in cols.iter_mut().zip(l.split(',')) {
            c.push(v.trim().parse().unwrap());
        }
    }
    names.into_iter().zip(cols).collect()
}

fn job(data: Vec<PathBuf>) -> CalibrateJob {
    CalibrateJob {
        request: request(),
        data,
        manifest: None,
        name: None,
        plots: None,
        budget: None,
        threads: None,
        min_split_bytes: magsonde_workflow::read::MIN_SPLIT_BYTES,
    }
}

#[test]
fn a_table_of_columns_calibrates_as_its_file() {
    let store = MemoryStore::new();
    store.insert("data", DS2);
    let from_file = calibrate(&store, &Silent, &job(vec!["data".into()])).unwrap();
    let owned = columns_of(DS2);
    let cols: Vec<(String, Column<'_>)> = owned
        .iter()
        .map(|(n, v)| (n.clone(), Column::Numbers(v)))
        .collect();
    let data = from_columns("data", &cols, &ReadConfig::default()).unwrap();
    let from_memory = calibrate_data(&store, &Silent, &job(Vec::new()), "data", data).unwrap();
    // Same label, same data: the same document, byte for byte.
    assert_eq!(from_memory.json, from_file.json);
}

#[test]
fn bad_columns_are_bad_input_naming_the_row() {
    let mut owned = columns_of(DS2);
    owned[1].1[2] = f64::NAN;
    let cols: Vec<(String, Column<'_>)> = owned
        .iter()
        .map(|(n, v)| (n.clone(), Column::Numbers(v)))
        .collect();
    let err = from_columns("t", &cols, &ReadConfig::default()).unwrap_err();
    assert_eq!(
        err.to_string(),
        "t:3: column `average`: NaN is not a finite number"
    );
    let short = [("angle_deg".to_owned(), Column::Numbers(&[1.0, 2.0]))];
    let err = from_columns("t", &short, &ReadConfig::default()).unwrap_err();
    assert!(
        err.to_string().starts_with("t:1: missing column `average`"),
        "{}",
        err.message
    );
}

#[test]
fn simulated_records_are_the_rows_of_records_csv() {
    let toml = include_str!("../../../../scenarios/example.toml");
    let job = SimulateJob {
        scenario: Scenario::parse("example.toml", toml).unwrap(),
        file: "example.toml".into(),
        out: PathBuf::from("sim"),
        seed: Some(9),
        trial: 1,
        plots: None,
        force: false,
    };
    let store = MemoryStore::new();
    simulate(&store, &Silent, &job).unwrap();
    let done = simulate_records(&Silent, &job).unwrap();
    assert_eq!(done.meta, text(&store, "sim/meta.json"));
    let csv = text(&store, "sim/records.csv");
    let Data::Series(series) =
        magsonde_study::input::parse(Path::new("sim/records.csv"), &csv).unwrap()
    else {
        panic!("a time series");
    };
    assert_eq!(series.len(), done.records.len());
    for (s, (angle, r)) in series.iter().zip(&done.records) {
        assert_eq!(s.angle_deg, *angle);
        assert_eq!(s.t_s, r.t_s);
        assert_eq!(s.output, r.output);
    }
}

/// Cancels once the run has reported `after` progress calls.
struct CancelAfter {
    after: usize,
    seen: AtomicUsize,
    asked: AtomicUsize,
}

impl Monitor for CancelAfter {
    fn progress(&self, _p: &Progress) {
        self.seen.fetch_add(1, Ordering::SeqCst);
    }

    fn cancelled(&self) -> bool {
        self.asked.fetch_add(1, Ordering::SeqCst);
        self.seen.load(Ordering::SeqCst) >= self.after
    }
}

#[test]
fn a_cancelled_run_stops_with_a_runtime_error_and_no_summary() {
    let store = MemoryStore::new();
    let monitor = CancelAfter {
        after: 1,
        seen: AtomicUsize::new(0),
        asked: AtomicUsize::new(0),
    };
    let settings = RunSettings {
        workers: Workers::Threads(Some(2)),
        progress: true,
        figures: None,
        distributions: false,
    };
    let mut sc = scenario();
    sc.override_monte_carlo(Some(40_000), None).unwrap();
    let err = run_scenario(&store, &monitor, &sc, Path::new("out"), &settings).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Runtime);
    assert!(err.to_string().contains("the run was cancelled"), "{err}");
    assert!(!store.is_file_at("out/summary.json"));
    // Asked after each chunk: many times before the first wave ended.
    assert!(monitor.asked.load(Ordering::SeqCst) > 1);
}
