//! The timing of `magsonde calibrate` on the benchmark's recording: which
//! command lines ([`cases`]), the rounds ([`measure`]), the targets of issue
//! 25 ([`Check`]) and the text table ([`text`]).
//!
//! The library starts no process: the caller's [`Runner`] runs the binary
//! under test as a child and reports its wall time and peak resident memory
//! (the `magsonde` binary polls the child's `/proc/<pid>/status` VmHWM, a
//! high-water mark, so the last read before the child exits is the peak
//! to within what it allocates in the last poll interval).
//!
//! Four cases, each `calibrate … --sensor inclined --latency free --json`:
//! `recording.csv` and the run sheet `runs/runs.csv`, each with
//! `--threads 1` and `--threads 2`. A binary whose `calibrate --help`
//! does not offer `--threads` is run without it (each case says so, and the
//! two-thread figures are then a second run of the default). Each figure is
//! the best wall time of the rounds (the rounds interleave the cases, so a
//! burst of load on a shared machine hits them alike) and the largest peak.
//! MB/s is the input's bytes (for the manifest: its data files) / 10⁶ over
//! the wall time.

use std::ffi::OsString;
use std::path::Path;

use magsonde_study::options::{Opt, OptionError};
use serde::Serialize;

use super::{Freshness, RecordingFiles};
use crate::VERSION;
use crate::error::{Error, Result};

/// One thread's read+reduce+fit rate target (MB/s).
pub const TARGET_MB_PER_S: f64 = 150.0;
/// Two threads' speed-up target on the manifest.
pub const TARGET_SPEEDUP: f64 = 1.8;
/// The memory bound's fixed part (bytes): 64 MiB, plus 2 × the largest record.
pub const MEMORY_BASE_BYTES: u64 = 64 << 20;

/// Runs the binary under test.
pub trait Runner {
    /// The text of `calibrate --help`.
    ///
    /// # Errors
    /// A runtime error when the binary cannot be run.
    fn calibrate_help(&self) -> Result<String>;

    /// Run the binary with `args` to its end.
    ///
    /// # Errors
    /// A runtime error when it cannot be started or fails (with its stderr).
    fn run(&self, args: &[OsString]) -> Result<ChildRun>;
}

/// What one run of the child gave.
#[derive(Debug, Clone, PartialEq)]
pub struct ChildRun {
    /// Wall time from start to exit (s).
    pub wall_s: f64,
    /// Its peak resident memory (bytes), where the platform tells.
    pub peak_rss_bytes: Option<u64>,
    /// Its standard output.
    pub stdout: String,
}

/// Which layout a case reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// `recording.csv`.
    Recording,
    /// `runs/runs.csv` and its data files.
    Manifest,
}

/// One command line to time.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// The layout it reads.
    pub layout: Layout,
    /// Threads asked for.
    pub threads: usize,
    /// Whether `--threads` is passed (the binary offers it).
    pub threads_flag: bool,
    /// The arguments after the executable.
    pub args: Vec<OsString>,
    /// Bytes of input it reads.
    pub bytes: u64,
}

/// The four cases on the recording in `dir`.
pub fn cases(dir: &Path, files: &RecordingFiles, threads_flag: bool) -> Vec<Case> {
    let mut out = Vec::new();
    for layout in [Layout::Recording, Layout::Manifest] {
        for threads in [1, 2] {
            let mut args: Vec<OsString> = vec!["calibrate".into()];
            let bytes = match layout {
                Layout::Recording => {
                    args.push(RecordingFiles::recording(dir).into());
                    files.recording_bytes
                }
                Layout::Manifest => {
                    args.push("--manifest".into());
                    args.push(RecordingFiles::manifest(dir).into());
                    files.manifest_data_bytes
                }
            };
            for a in ["--sensor", "inclined", "--latency", "free", "--json"] {
                args.push(a.into());
            }
            if threads_flag {
                args.push("--threads".into());
                args.push(threads.to_string().into());
            }
            out.push(Case {
                layout,
                threads,
                threads_flag,
                args,
                bytes,
            });
        }
    }
    out
}

/// The figures of one case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseResult {
    /// The layout it read.
    pub layout: Layout,
    /// Threads asked for.
    pub threads: usize,
    /// Whether `--threads` was passed.
    pub threads_flag: bool,
    /// The command line after the executable.
    pub command: String,
    /// Bytes of input.
    pub bytes: u64,
    /// The best wall time (s).
    pub wall_s: f64,
    /// Input MB (10⁶ bytes) per second of the best wall time.
    pub mb_per_s: f64,
    /// The largest peak resident memory of the rounds (MiB), where known.
    pub peak_rss_mib: Option<f64>,
    /// The frequency analysis' verdict (`frequency.verdict.explanation` of
    /// the JSON), if the output has one.
    pub verdict: Option<String>,
}

/// Whether a figure should reach its target from below or stay under it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Goal {
    /// `value ≥ target`.
    AtLeast,
    /// `value ≤ target`.
    AtMost,
}

/// One target of issue 25 with its verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// What is checked.
    pub name: String,
    /// The measured figure.
    pub value: f64,
    /// The target.
    pub target: f64,
    /// Its direction.
    pub goal: Goal,
    /// Whether the target is met.
    pub pass: bool,
}

impl Check {
    fn new(name: String, value: f64, target: f64, goal: Goal) -> Self {
        let pass = match goal {
            Goal::AtLeast => value >= target,
            Goal::AtMost => value <= target,
        };
        Check {
            name,
            value,
            target,
            goal,
            pass,
        }
    }
}

/// The benchmark's results (`--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordedBenchReport {
    /// "magsonde".
    pub program: &'static str,
    /// The program version.
    pub version: &'static str,
    /// Rounds; each wall time is the best round.
    pub repeat: u32,
    /// The recording.
    pub files: RecordingFiles,
    /// Whether the recording was written for this run (else reused).
    pub written: bool,
    /// Whether the binary offers `--threads`.
    pub threads_flag: bool,
    /// The memory bound: 64 MiB + 2 × the largest record (MiB).
    pub memory_bound_mib: f64,
    /// The cases.
    pub cases: Vec<CaseResult>,
    /// The targets.
    pub checks: Vec<Check>,
    /// The benchmark process's own peak resident memory (MiB; the writer's
    /// when the files were written now), where the platform tells.
    pub own_peak_rss_mib: Option<f64>,
    /// `/proc/loadavg` before the rounds (Linux).
    pub load_average_before: Option<String>,
    /// `/proc/loadavg` after the rounds (Linux).
    pub load_average_after: Option<String>,
}

/// Time the cases on the recording `files` in `dir`, best of `repeat`
/// rounds; `freshness` says whether the recording was written for this run.
///
/// # Errors
/// Bad input for `repeat = 0`; the runner's errors; a runtime error for a
/// run whose wall time is not positive.
pub fn measure(
    runner: &dyn Runner,
    dir: &Path,
    (files, freshness): (&RecordingFiles, Freshness),
    repeat: u32,
) -> Result<RecordedBenchReport> {
    if repeat == 0 {
        return Err(Error::input(OptionError::invalid(
            Opt::Repeat,
            0,
            "at least 1 round",
        )));
    }
    let threads_flag = runner.calibrate_help()?.contains("--threads");
    let cases = cases(dir, files, threads_flag);
    let mut best: Vec<Option<ChildRun>> = vec![None; cases.len()];
    for _ in 0..repeat {
        for (case, slot) in cases.iter().zip(&mut best) {
            let run = runner.run(&case.args)?;
            if !(run.wall_s > 0.0 && run.wall_s.is_finite()) {
                return Err(Error::runtime(format!(
                    "{}: wall time {} s; expected a positive time",
                    command(case),
                    run.wall_s
                )));
            }
            *slot = Some(match slot.take() {
                None => run,
                Some(old) => better(old, run),
            });
        }
    }
    let results: Vec<CaseResult> = cases
        .iter()
        .zip(best)
        .filter_map(|(c, r)| r.map(|r| case_result(c, &r)))
        .collect();
    let memory_bound = MEMORY_BASE_BYTES + 2 * files.largest_record_bytes;
    Ok(RecordedBenchReport {
        program: "magsonde",
        version: VERSION,
        repeat,
        files: files.clone(),
        written: freshness == Freshness::Written,
        threads_flag,
        memory_bound_mib: mib(memory_bound),
        checks: checks(&results, mib(memory_bound)),
        cases: results,
        own_peak_rss_mib: None,
        load_average_before: None,
        load_average_after: None,
    })
}

/// The faster run, with the larger peak of the two.
fn better(a: ChildRun, b: ChildRun) -> ChildRun {
    let peak = match (a.peak_rss_bytes, b.peak_rss_bytes) {
        (Some(x), Some(y)) => Some(x.max(y)),
        (x, y) => x.or(y),
    };
    let mut best = if b.wall_s < a.wall_s { b } else { a };
    best.peak_rss_bytes = peak;
    best
}

fn mib(bytes: u64) -> f64 {
    bytes as f64 / f64::from(1u32 << 20)
}

/// The command line of `case` after the executable.
fn command(case: &Case) -> String {
    let args: Vec<String> = case
        .args
        .iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    args.join(" ")
}

fn case_result(case: &Case, run: &ChildRun) -> CaseResult {
    let verdict = serde_json::from_str::<serde_json::Value>(&run.stdout)
        .ok()
        .and_then(|v| {
            v.pointer("/frequency/verdict/explanation")?
                .as_str()
                .map(str::to_owned)
        });
    CaseResult {
        layout: case.layout,
        threads: case.threads,
        threads_flag: case.threads_flag,
        command: command(case),
        bytes: case.bytes,
        wall_s: run.wall_s,
        mb_per_s: case.bytes as f64 * 1e-6 / run.wall_s,
        peak_rss_mib: run.peak_rss_bytes.map(mib),
        verdict,
    }
}

/// The name of a layout in the table.
fn layout_name(layout: Layout) -> &'static str {
    match layout {
        Layout::Recording => "recording.csv",
        Layout::Manifest => "manifest",
    }
}

/// The targets: one thread ≥ 150 MB/s on each layout, two threads ≥ 1.8 ×
/// one on the manifest, every peak within the bound.
fn checks(results: &[CaseResult], bound_mib: f64) -> Vec<Check> {
    let find = |layout, threads| {
        results
            .iter()
            .find(|r| r.layout == layout && r.threads == threads)
    };
    let mut out = Vec::new();
    for layout in [Layout::Recording, Layout::Manifest] {
        if let Some(r) = find(layout, 1) {
            out.push(Check::new(
                format!("{}, 1 thread (MB/s)", layout_name(layout)),
                r.mb_per_s,
                TARGET_MB_PER_S,
                Goal::AtLeast,
            ));
        }
    }
    if let (Some(one), Some(two)) = (find(Layout::Manifest, 1), find(Layout::Manifest, 2)) {
        out.push(Check::new(
            "manifest, 2 threads / 1 thread".to_owned(),
            one.wall_s / two.wall_s,
            TARGET_SPEEDUP,
            Goal::AtLeast,
        ));
    }
    for r in results {
        if let Some(peak) = r.peak_rss_mib {
            out.push(Check::new(
                format!(
                    "{}, {} thread{}: peak RSS (MiB)",
                    layout_name(r.layout),
                    r.threads,
                    if r.threads == 1 { "" } else { "s" }
                ),
                peak,
                bound_mib,
                Goal::AtMost,
            ));
        }
    }
    out
}

/// The readable report: the recording, a row per case and the targets.
pub fn text(r: &RecordedBenchReport) -> String {
    let f = &r.files;
    let mut s = format!(
        "magsonde bench recorded: {} records × {} samples at {} Hz (seed {}), best of {}{}\n",
        f.records,
        f.samples_per_record,
        f.sample_rate_hz,
        f.seed,
        r.repeat,
        if r.written {
            ", files written now"
        } else {
            ", files reused"
        }
    );
    s += &format!(
        "recording.csv {:.1} MB, manifest data files {:.1} MB; largest record {} bytes; \
         memory bound 64 MiB + 2 × largest = {:.1} MiB\n",
        f.recording_bytes as f64 * 1e-6,
        f.manifest_data_bytes as f64 * 1e-6,
        f.largest_record_bytes,
        r.memory_bound_mib
    );
    if !r.threads_flag {
        s += "calibrate has no --threads yet: every case runs the default (marked *)\n";
    }
    if let Some(p) = r.own_peak_rss_mib {
        s += &format!("peak memory of this process (the writer's, if it wrote): {p:.1} MiB\n");
    }
    if let Some(l) = &r.load_average_before {
        let after = r.load_average_after.as_deref().unwrap_or("?");
        s += &format!("load average before: {l}; after: {after}\n");
    }
    s += &format!(
        "\n{:<15} {:>8} {:>9} {:>9} {:>10} {:>9}  verdict\n",
        "input", "threads", "MB", "wall s", "MB/s", "peak MiB"
    );
    for c in &r.cases {
        let threads = format!("{}{}", c.threads, if c.threads_flag { "" } else { "*" });
        let peak = c
            .peak_rss_mib
            .map_or_else(|| "?".to_owned(), |p| format!("{p:.1}"));
        s += &format!(
            "{:<15} {threads:>8} {:>9.1} {:>9.3} {:>10.1} {peak:>9}  {}\n",
            layout_name(c.layout),
            c.bytes as f64 * 1e-6,
            c.wall_s,
            c.mb_per_s,
            c.verdict.as_deref().unwrap_or("-")
        );
    }
    s += "\ntargets (issue 25):\n";
    for c in &r.checks {
        let op = match c.goal {
            Goal::AtLeast => ">=",
            Goal::AtMost => "<=",
        };
        s += &format!(
            "  {:<40} {:>9.2} {op} {:<9.2} {}\n",
            c.name,
            c.value,
            c.target,
            if c.pass { "PASS" } else { "FAIL" }
        );
    }
    s
}
