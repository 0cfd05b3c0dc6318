//! The recorded-data benchmark (issue 25, `magsonde bench recorded`): a
//! reproducible lab-size multi-rate recording, written in the two layouts
//! `magsonde calibrate` reads, and the timing of `calibrate` on it
//! ([`measure`], each case run as a child process by [`child`]; [`run`]
//! does both).
//!
//! The recording is the frequency experiment of
//! `scenarios/recorded/rolloff.toml` at lab size: the embedded scenario
//! [`SCENARIO`] (`scenarios/bench/recorded.toml`, a 16 Hz first-order analog
//! sensor at 75° with an 8-bit ADC, twelve angles, 10 kHz) simulated by
//! [`magsonde_sim::sim::Simulator`] at each rate of [`RATES_HZ`], one record
//! per angle and rate. Every record has the same number of samples, chosen
//! so that `recording.csv` reaches [`RecordingConfig::target_bytes`] (within
//! a few per cent: the row length is estimated from a probe record of each
//! rate). Record `i` (rate-major: the twelve angles at 2 Hz are records
//! 0–11) is drawn from the stream [`record_key`]`(seed, 0, i)`, so the files
//! are the same bytes for the same configuration.
//!
//! Files, in the benchmark's folder:
//! - `recording.csv`: `record,angle_deg,t_s,output,spin_hz,roll_deg`
//!   ([`RECORDING_COLUMNS`]), each record's samples in one block;
//! - `runs/runs.csv`: the run sheet `file,angle_deg,spin_hz`
//!   ([`MANIFEST_COLUMNS`]), and `runs/r000.csv`, `runs/r001.csv`, … with
//!   `t_s,output,roll_deg` ([`RUN_COLUMNS`]): the same samples;
//! - `recording.json`: the [`RecordingFiles`] stamp (configuration, sizes),
//!   written last; [`ensure_recording`] reuses the files when it matches.
//!
//! Numbers are written as `magsonde simulate` writes them
//! ([`magsonde_mc::files::simulate::push_sample_row`]): Rust's shortest
//! round-trip `Display` of `f64`; `roll_deg` is the simulator's roll angle
//! in degrees. The files are written through the caller's [`Store`] record
//! by record (each data file atomically, `recording.csv` as one atomic
//! write around them), so memory stays at one row.

pub mod child;
pub mod measure;

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use magsonde_mc::files::simulate::record_key;
use magsonde_mc::scenario::{Scenario, parse_raw};
use magsonde_sim::sim::{Sample, Simulator};
use magsonde_study::options::{Message, Opt, OptionError};
use serde::{Deserialize, Serialize};

use crate::VERSION;
use crate::bench::{Probe, own_peak_rss_mib};
use crate::error::{Error, Result};
use crate::monitor::Monitor;
use crate::store::{Store, write_text};

/// The embedded scenario of the recording.
pub const SCENARIO: &str = include_str!("../../../scenarios/bench/recorded.toml");
/// Its file, for messages.
pub const SCENARIO_FILE: &str = "scenarios/bench/recorded.toml";
/// The spin rates (Hz), one record per angle at each, in this order.
pub const RATES_HZ: [f64; 5] = [2.0, 5.0, 10.0, 20.0, 40.0];
/// The one-file layout.
pub const RECORDING_FILE: &str = "recording.csv";
/// Its header.
pub const RECORDING_COLUMNS: &str = "record,angle_deg,t_s,output,spin_hz,roll_deg";
/// The folder of the manifest layout.
pub const RUNS_DIR: &str = "runs";
/// The run sheet in [`RUNS_DIR`].
pub const MANIFEST_FILE: &str = "runs.csv";
/// The run sheet's header.
pub const MANIFEST_COLUMNS: &str = "file,angle_deg,spin_hz";
/// The header of each record's data file.
pub const RUN_COLUMNS: &str = "t_s,output,roll_deg";
/// The stamp of the written files.
pub const STAMP_FILE: &str = "recording.json";
/// Samples of the probe record that estimates the row length.
const PROBE_SAMPLES: usize = 4096;

/// What recording to write.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordingConfig {
    /// The size `recording.csv` should reach (bytes).
    pub target_bytes: u64,
    /// The sample rate (Hz); `None`: the scenario's 10 kHz.
    pub sample_rate_hz: Option<f64>,
    /// The master seed; `None`: the scenario's.
    pub seed: Option<u64>,
}

/// The written recording: its configuration and sizes (`recording.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingFiles {
    /// The program version that wrote the files.
    pub version: String,
    /// [`RecordingConfig::target_bytes`].
    pub target_bytes: u64,
    /// The sample rate (Hz).
    pub sample_rate_hz: f64,
    /// The master seed.
    pub seed: u64,
    /// Records (angles × rates).
    pub records: usize,
    /// Samples of each record.
    pub samples_per_record: usize,
    /// Size of `recording.csv` (bytes).
    pub recording_bytes: u64,
    /// Total size of the manifest's data files, without the run sheet (bytes).
    pub manifest_data_bytes: u64,
    /// The largest record's rows in `recording.csv` (bytes; larger than
    /// its data file of the manifest layout, which has fewer columns).
    pub largest_record_bytes: u64,
}

impl RecordingFiles {
    /// `dir/recording.csv`.
    pub fn recording(dir: &Path) -> PathBuf {
        dir.join(RECORDING_FILE)
    }

    /// `dir/runs/runs.csv`.
    pub fn manifest(dir: &Path) -> PathBuf {
        dir.join(RUNS_DIR).join(MANIFEST_FILE)
    }
}

/// Whether [`ensure_recording`] wrote the files or found them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Freshness {
    /// Written now.
    Written,
    /// The stamp matched the configuration and every file its size.
    Reused,
}

/// One record of the recording.
#[derive(Debug, Clone, Copy)]
struct Planned {
    index: usize,
    rate: usize,
    angle_deg: f64,
}

/// The simulators of the rates, the record list and the seed.
struct Plan {
    sims: Vec<(f64, Scenario, Simulator)>,
    records: Vec<Planned>,
    seed: u64,
    sample_rate_hz: f64,
}

/// A run of the recorded-data benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedBenchJob {
    /// The recording's folder.
    pub dir: PathBuf,
    /// The recording.
    pub recording: RecordingConfig,
    /// Write the recording again even if `dir` holds it.
    pub rewrite: bool,
    /// Rounds; each wall time is the best round.
    pub repeat: u32,
    /// The executable under test, run as a child for each case.
    pub exe: PathBuf,
}

/// The benchmark of `job`: the recording written (or reused,
/// [`ensure_recording`]), each case timed as a child process
/// ([`child::ChildProcess`], [`measure::measure`]), with the load average
/// before and after and this process's peak memory, all read by `probe`.
///
/// # Errors
/// Bad input for 0 rounds (before anything is written); as
/// [`write_recording`] and [`measure::measure`].
pub fn run(
    store: &dyn Store,
    monitor: &dyn Monitor,
    probe: &dyn Probe,
    job: &RecordedBenchJob,
) -> Result<measure::RecordedBenchReport> {
    if job.repeat == 0 {
        return Err(Error::input(OptionError::invalid(
            Opt::Repeat,
            0,
            "at least 1 round",
        )));
    }
    let (files, freshness) = if job.rewrite {
        let files = write_recording(store, monitor, &job.dir, &job.recording)?;
        (files, Freshness::Written)
    } else {
        ensure_recording(store, monitor, &job.dir, &job.recording)?
    };
    let load_before = probe.load_average();
    let child = child::ChildProcess {
        exe: job.exe.clone(),
        probe,
    };
    let mut report = measure::measure(&child, &job.dir, (&files, freshness), job.repeat)?;
    report.load_average_before = load_before;
    report.load_average_after = probe.load_average();
    report.own_peak_rss_mib = own_peak_rss_mib(probe);
    Ok(report)
}

/// The recording of `cfg` in `dir`: the files as they are when the stamp
/// matches `cfg` (and this program version) and every file has its stamped
/// size, else written ([`write_recording`]).
///
/// # Errors
/// As [`write_recording`].
pub fn ensure_recording(
    store: &dyn Store,
    monitor: &dyn Monitor,
    dir: &Path,
    cfg: &RecordingConfig,
) -> Result<(RecordingFiles, Freshness)> {
    if let Some(files) = stamped(store, dir, cfg) {
        return Ok((files, Freshness::Reused));
    }
    Ok((
        write_recording(store, monitor, dir, cfg)?,
        Freshness::Written,
    ))
}

/// The stamp of `dir` when it matches `cfg` and the files on disk.
fn stamped(store: &dyn Store, dir: &Path, cfg: &RecordingConfig) -> Option<RecordingFiles> {
    let text = store.read_text(&dir.join(STAMP_FILE)).ok()?;
    let files: RecordingFiles = serde_json::from_str(&text).ok()?;
    let plan = plan(cfg, 1).ok()?;
    let same = files.version == VERSION
        && files.target_bytes == cfg.target_bytes
        && files.seed == plan.seed
        && files.sample_rate_hz == plan.sample_rate_hz
        && files.records == plan.records.len();
    let len = |p: &Path| store.file_len(p).ok();
    let sizes = len(&RecordingFiles::recording(dir)) == Some(files.recording_bytes)
        && store.is_file(&RecordingFiles::manifest(dir));
    (same && sizes).then_some(files)
}

/// Write the recording of `cfg` into `dir` (both layouts and the stamp).
///
/// # Errors
/// Bad input for a target or sample rate the scenario refuses; runtime
/// errors for simulation and storage failures.
pub fn write_recording(
    store: &dyn Store,
    monitor: &dyn Monitor,
    dir: &Path,
    cfg: &RecordingConfig,
) -> Result<RecordingFiles> {
    let n = samples_for_target(cfg)?;
    let plan = plan(cfg, n)?;
    let runs = dir.join(RUNS_DIR);
    store.ensure_dir(&runs)?;
    crate::store::remove_if_present(store, &dir.join(STAMP_FILE))?;
    let mut sizes = Sizes::default();
    store.write_atomic(&RecordingFiles::recording(dir), &mut |w| {
        sizes = Sizes::default();
        w.write_all(format!("{RECORDING_COLUMNS}\n").as_bytes())?;
        sizes.recording += RECORDING_COLUMNS.len() as u64 + 1;
        for rec in &plan.records {
            write_record(store, &runs, &plan, rec, w, &mut sizes).map_err(io::Error::other)?;
        }
        Ok(())
    })?;
    write_text(store, &runs.join(MANIFEST_FILE), &run_sheet(&plan))?;
    let files = RecordingFiles {
        version: VERSION.to_owned(),
        target_bytes: cfg.target_bytes,
        sample_rate_hz: plan.sample_rate_hz,
        seed: plan.seed,
        records: plan.records.len(),
        samples_per_record: n,
        recording_bytes: sizes.recording,
        manifest_data_bytes: sizes.runs,
        largest_record_bytes: sizes.largest,
    };
    let stamp = serde_json::to_string_pretty(&files)
        .map_err(|e| Error::runtime_from("cannot serialize the recording's stamp", e))?;
    write_text(store, &dir.join(STAMP_FILE), &format!("{stamp}\n"))?;
    monitor.note(&format!(
        "wrote {} records of {n} samples: {} ({:.1} MB) and {} ({} data files, {:.1} MB)",
        files.records,
        RecordingFiles::recording(dir).display(),
        files.recording_bytes as f64 * 1e-6,
        RecordingFiles::manifest(dir).display(),
        files.records,
        files.manifest_data_bytes as f64 * 1e-6,
    ));
    Ok(files)
}

/// Bytes written so far.
#[derive(Debug, Default)]
struct Sizes {
    recording: u64,
    runs: u64,
    largest: u64,
}

/// The data file of record `index`.
fn run_file(index: usize) -> String {
    format!("r{index:03}.csv")
}

/// The run sheet of `plan`.
fn run_sheet(plan: &Plan) -> String {
    let mut s = format!("{MANIFEST_COLUMNS}\n");
    for r in &plan.records {
        let spin_hz = plan.sims[r.rate].0;
        // Writing into a String cannot fail.
        let _ = writeln!(s, "{},{},{spin_hz}", run_file(r.index), r.angle_deg);
    }
    s
}

/// Simulate record `rec` once and write its rows into `all`
/// (`recording.csv`) and into its own data file in `runs`.
fn write_record(
    store: &dyn Store,
    runs: &Path,
    plan: &Plan,
    rec: &Planned,
    all: &mut dyn io::Write,
    sizes: &mut Sizes,
) -> Result {
    let (spin_hz, scenario, sim) = &plan.sims[rec.rate];
    let true_angle = scenario.experiment.true_angle_deg(rec.angle_deg);
    let mut rng = record_key(plan.seed, 0, rec.index).rng();
    let (mut row_all, mut row_run) = (String::new(), String::new());
    let (mut bytes_all, mut bytes_run) = (0u64, RUN_COLUMNS.len() as u64 + 1);
    store.write_atomic(&runs.join(run_file(rec.index)), &mut |w| {
        w.write_all(format!("{RUN_COLUMNS}\n").as_bytes())?;
        let mut failed: Option<io::Error> = None;
        sim.stream(true_angle, &mut rng, |s| {
            if failed.is_some() {
                return;
            }
            let written = push_rows(rec, *spin_hz, &s, (&mut row_all, &mut row_run))
                .and_then(|()| all.write_all(row_all.as_bytes()))
                .and_then(|()| w.write_all(row_run.as_bytes()));
            match written {
                Ok(()) => {
                    bytes_all += row_all.len() as u64;
                    bytes_run += row_run.len() as u64;
                }
                Err(e) => failed = Some(e),
            }
        })
        .map_err(io::Error::other)?;
        failed.map_or(Ok(()), Err)
    })?;
    sizes.recording += bytes_all;
    sizes.runs += bytes_run;
    sizes.largest = sizes.largest.max(bytes_all);
    Ok(())
}

/// The row of sample `s` of record `rec` (spin rate `spin_hz`) in each
/// layout: `recording.csv`'s into `rows.0`, the data file's into `rows.1`.
///
/// # Errors
/// A value that is not finite (invalid data), naming the record and sample.
fn push_rows(
    rec: &Planned,
    spin_hz: f64,
    s: &Sample,
    rows: (&mut String, &mut String),
) -> io::Result<()> {
    let roll_deg = s.roll_rad.to_degrees();
    if let Some(bad) = [s.t_s, s.output, roll_deg].iter().find(|v| !v.is_finite()) {
        return Err(io::Error::other(format!(
            "record {} sample {} is not finite ({bad}); the recording is not written",
            rec.index, s.index
        )));
    }
    let (all, run) = rows;
    all.clear();
    run.clear();
    // Writing into a String cannot fail.
    let _ = writeln!(run, "{},{},{roll_deg}", s.t_s, s.output);
    let _ = writeln!(
        all,
        "{},{},{},{},{spin_hz},{roll_deg}",
        rec.index, rec.angle_deg, s.t_s, s.output
    );
    Ok(())
}

/// The scenario at each rate with `samples` samples per record, and the
/// records.
fn plan(cfg: &RecordingConfig, samples: usize) -> Result<Plan> {
    let mut raw = parse_raw(SCENARIO_FILE, SCENARIO).map_err(Error::runtime)?;
    if let Some(fs) = cfg.sample_rate_hz {
        raw.experiment.sample_rate_hz = fs;
    }
    raw.experiment.samples = Some(samples as u64);
    raw.experiment.cycles = None;
    let mut sims = Vec::with_capacity(RATES_HZ.len());
    for &f in &RATES_HZ {
        raw.experiment.spin_hz = f;
        let sc = Scenario::from_raw(SCENARIO_FILE, SCENARIO, raw.clone()).map_err(|e| {
            let what = Message::from(format!(
                "the benchmark recording at {f} Hz cannot be simulated ("
            ))
            .option(Opt::SampleRateHz)
            .text(")");
            Error::input_message_from(what, e)
        })?;
        let sim = Simulator::new(sc.sensor.clone(), sc.experiment.record.clone())
            .map_err(|e| Error::input_from(format!("the recording at {f} Hz"), e))?;
        sims.push((f, sc, sim));
    }
    let angles = sims[0].1.experiment.record_angles();
    let records = (0..RATES_HZ.len())
        .flat_map(|rate| angles.iter().map(move |&a| (rate, a)))
        .enumerate()
        .map(|(index, (rate, angle_deg))| Planned {
            index,
            rate,
            angle_deg,
        })
        .collect();
    let seed = cfg.seed.unwrap_or(sims[0].1.monte_carlo.seed);
    let sample_rate_hz = sims[0].1.experiment.record.fs_hz();
    Ok(Plan {
        sims,
        records,
        seed,
        sample_rate_hz,
    })
}

/// The samples per record that make `recording.csv` about
/// `cfg.target_bytes` long, at least one: the target over the mean row
/// length of one record at each rate (the first angle's), measured on a
/// probe of [`PROBE_SAMPLES`] samples and again at the length that gives
/// (the rows' time stamps grow longer with the record).
///
/// # Errors
/// As [`plan`]; a target of zero bytes is bad input.
fn samples_for_target(cfg: &RecordingConfig) -> Result<usize> {
    if cfg.target_bytes == 0 {
        return Err(Error::input_message(
            Message::default()
                .option(Opt::Mb)
                .text(": expected a size above 0 (megabytes of recording.csv)"),
        ));
    }
    let body = cfg
        .target_bytes
        .saturating_sub(RECORDING_COLUMNS.len() as u64 + 1) as f64;
    let mut n = PROBE_SAMPLES;
    for _ in 0..2 {
        let per_sample = probe_bytes(cfg, n)? / n as f64;
        n = ((body / per_sample).floor() as usize).max(1);
    }
    Ok(n)
}

/// The bytes of `recording.csv`'s rows of every record when each has `n`
/// samples: the first angle's record at each rate stands for every angle at
/// that rate, its rows corrected for the other records' numbers and angles.
fn probe_bytes(cfg: &RecordingConfig, n: usize) -> Result<f64> {
    let probe = plan(cfg, n)?;
    let per_angle = probe.records.len() / RATES_HZ.len();
    let mut total = 0.0;
    for rec in probe.records.iter().step_by(per_angle) {
        let (spin_hz, sc, sim) = &probe.sims[rec.rate];
        let mut rng = record_key(probe.seed, 0, rec.index).rng();
        let (mut all, mut run, mut bytes) = (String::new(), String::new(), 0usize);
        let mut bad = None;
        sim.stream(
            sc.experiment.true_angle_deg(rec.angle_deg),
            &mut rng,
            |s| match push_rows(rec, *spin_hz, &s, (&mut all, &mut run)) {
                Ok(()) => bytes += all.len(),
                Err(e) => bad = Some(e),
            },
        )
        .map_err(|e| Error::runtime_from("the probe record", e))?;
        if let Some(e) = bad {
            return Err(Error::runtime(e));
        }
        let lead = |r: &Planned| format!("{},{}", r.index, r.angle_deg).len() as f64;
        let others: f64 = probe.records[rec.index..rec.index + per_angle]
            .iter()
            .map(|r| lead(r) - lead(rec))
            .sum();
        total += bytes as f64 * per_angle as f64 + others * n as f64;
    }
    Ok(total)
}
