//! `magsonde bench recorded [--mb 300] [--dir DIR] [--repeat R] [--json]`: time
//! `magsonde calibrate` on a lab-size recording (issue 25, docs/performance.md).
//!
//! The recording is written by `magsonde_workflow::bench_recorded` into DIR
//! (`recording.csv`, `runs/runs.csv` with one data file per record, and the
//! stamp `recording.json`) unless DIR holds it already for the same
//! arguments and program version (`--rewrite` writes it again). Each case
//! then runs this executable as a child process; its wall time is measured
//! from the start to its exit, and its peak resident memory is the largest
//! VmHWM of `/proc/<pid>/status` read every 5 ms while it runs (VmHWM is a
//! high-water mark, so the last read before the exit misses at most what
//! the child allocates in its last 5 ms; no figure off Linux).
//!
//! The verdicts are reported, not enforced: the exit code is 0 unless the
//! benchmark itself fails.

use std::ffi::OsString;
use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;
use magsonde_workflow::Error;
use magsonde_workflow::bench_recorded::measure::{ChildRun, Runner, measure, text};
use magsonde_workflow::bench_recorded::{RecordingConfig, ensure_recording, write_recording};

use super::bench::{proc_field, vm_hwm};
use crate::console::{Console, ConsoleConfig};
use crate::error::{CliError, CliResult};
use crate::io::Disk;

/// Arguments of `magsonde bench recorded`.
#[derive(Debug, clap::Args)]
pub struct RecordedArgs {
    /// Size of recording.csv (megabytes, 10^6 bytes).
    #[arg(long, default_value_t = 300.0)]
    pub mb: f64,
    /// Folder of the recording (written if absent).
    #[arg(long, default_value = "out/bench-recorded")]
    pub dir: PathBuf,
    /// Rounds; each wall time is the best round.
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
    /// Write the recording again even if DIR holds it.
    #[arg(long)]
    pub rewrite: bool,
    /// Sample rate of the records (Hz) [default: the scenario's 10 kHz]; lower for a quick check.
    #[arg(long)]
    pub sample_rate_hz: Option<f64>,
    /// Master seed [default: the scenario's].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Print the results as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Run `magsonde bench recorded`.
pub fn run(args: &RecordedArgs) -> CliResult {
    if !(args.mb.is_finite() && args.mb > 0.0) {
        return Err(CliError::input(anyhow::anyhow!(
            "--mb {}: expected a size in megabytes above 0, such as --mb 300",
            args.mb
        )));
    }
    if args.repeat == 0 {
        return Err(CliError::input(anyhow::anyhow!(
            "--repeat 0: expected at least 1 round"
        )));
    }
    let cfg = RecordingConfig {
        target_bytes: (args.mb * 1e6).round() as u64,
        sample_rate_hz: args.sample_rate_hz,
        seed: args.seed,
    };
    let console = Console::new(ConsoleConfig { chatty: true });
    let (files, freshness) = if args.rewrite {
        let files = write_recording(&Disk, &console, &args.dir, &cfg)?;
        (files, magsonde_workflow::bench_recorded::Freshness::Written)
    } else {
        ensure_recording(&Disk, &console, &args.dir, &cfg)?
    };
    let exe = std::env::current_exe()
        .context("cannot find this executable to run calibrate")
        .map_err(CliError::runtime)?;
    let load_before = proc_field("/proc/loadavg", "");
    let mut report = measure(&Child { exe }, &args.dir, (&files, freshness), args.repeat)?;
    report.load_average_before = load_before;
    report.load_average_after = proc_field("/proc/loadavg", "");
    report.own_peak_rss_mib = vm_hwm(std::process::id()).map(|b| b as f64 / f64::from(1u32 << 20));
    if args.json {
        let t = serde_json::to_string_pretty(&report)
            .context("cannot serialize the report")
            .map_err(CliError::runtime)?;
        println!("{t}");
    } else {
        print!("{}", text(&report));
    }
    Ok(())
}

/// This executable, run as a child.
struct Child {
    exe: PathBuf,
}

impl Runner for Child {
    fn calibrate_help(&self) -> magsonde_workflow::Result<String> {
        let out = Command::new(&self.exe)
            .args(["calibrate", "--help"])
            .output()
            .map_err(|e| Error::runtime_from(format!("cannot run {}", self.exe.display()), e))?;
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    }

    fn run(&self, args: &[OsString]) -> magsonde_workflow::Result<ChildRun> {
        let shown = args
            .iter()
            .map(|a| a.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" ");
        let fail = |what: &str, e: std::io::Error| {
            Error::runtime_from(format!("{what} `magsonde {shown}`"), e)
        };
        let start = Instant::now();
        let mut child = Command::new(&self.exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| fail("cannot start", e))?;
        let pid = child.id();
        let (mut out, mut err) = (child.stdout.take(), child.stderr.take());
        let waiter = std::thread::spawn(move || {
            let mut stdout = Vec::new();
            let mut stderr = Vec::new();
            let read_err = std::thread::spawn(move || {
                if let Some(e) = err.as_mut() {
                    let _ = e.read_to_end(&mut stderr);
                }
                stderr
            });
            if let Some(o) = out.as_mut() {
                let _ = o.read_to_end(&mut stdout);
            }
            let status = child.wait();
            let wall = start.elapsed();
            (status, wall, stdout, read_err.join().unwrap_or_default())
        });
        let mut peak = None;
        while !waiter.is_finished() {
            if let Some(h) = vm_hwm(pid) {
                peak = Some(peak.map_or(h, |p: u64| p.max(h)));
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let (status, wall, stdout, stderr) = waiter
            .join()
            .map_err(|_| Error::runtime(format!("the wait for `magsonde {shown}` panicked")))?;
        let status = status.map_err(|e| fail("cannot wait for", e))?;
        if !status.success() {
            let tail = String::from_utf8_lossy(&stderr);
            return Err(Error::runtime(format!(
                "`magsonde {shown}` failed ({status}): {}",
                tail.trim()
            )));
        }
        Ok(ChildRun {
            wall_s: wall.as_secs_f64(),
            peak_rss_bytes: peak,
            stdout: String::from_utf8_lossy(&stdout).into_owned(),
        })
    }
}
