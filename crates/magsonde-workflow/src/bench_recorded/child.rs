//! The binary under test run as a child process ([`ChildProcess`], the
//! [`Runner`] of `magsonde bench recorded`): its wall time from the start
//! to its exit, and its peak resident memory, the largest of the caller's
//! [`Probe`] reads every [`POLL`] while it runs (VmHWM is a high-water
//! mark, so the last read before the exit misses at most what the child
//! allocates in its last poll interval; no figure where the probe has none).

use std::ffi::OsString;
use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use super::measure::{ChildRun, Runner};
use crate::bench::Probe;
use crate::error::{Error, Result};

/// How often the child's memory is read.
pub const POLL: Duration = Duration::from_millis(5);

/// An executable run as a child, its memory read through `probe`.
pub struct ChildProcess<'a> {
    /// The executable.
    pub exe: PathBuf,
    /// What reads its memory.
    pub probe: &'a dyn Probe,
}

impl std::fmt::Debug for ChildProcess<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ChildProcess")
            .field("exe", &self.exe)
            .finish_non_exhaustive()
    }
}

/// What the waiting thread hands back: the exit, the wall time, stdout and stderr.
type Waited = (std::io::Result<ExitStatus>, Duration, Vec<u8>, Vec<u8>);

/// Read both pipes of `child` to their ends, then wait for it.
fn wait_for(mut child: std::process::Child, start: Instant) -> Waited {
    let (mut out, mut err) = (child.stdout.take(), child.stderr.take());
    let mut stdout = Vec::new();
    let read_err = std::thread::spawn(move || {
        let mut stderr = Vec::new();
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
}

impl Runner for ChildProcess<'_> {
    fn calibrate_help(&self) -> Result<String> {
        let out = Command::new(&self.exe)
            .args(["calibrate", "--help"])
            .output()
            .map_err(|e| Error::runtime_from(format!("cannot run {}", self.exe.display()), e))?;
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    }

    fn run(&self, args: &[OsString]) -> Result<ChildRun> {
        let shown = args
            .iter()
            .map(|a| a.to_string_lossy())
            .collect::<Vec<_>>()
            .join(" ");
        let fail = |what: &str, e: std::io::Error| {
            Error::runtime_from(format!("{what} `magsonde {shown}`"), e)
        };
        let start = Instant::now();
        let child = Command::new(&self.exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| fail("cannot start", e))?;
        let pid = child.id();
        let waiter = std::thread::spawn(move || wait_for(child, start));
        let mut peak = None;
        while !waiter.is_finished() {
            if let Some(h) = self.probe.peak_rss_bytes(pid) {
                peak = Some(peak.map_or(h, |p: u64| p.max(h)));
            }
            std::thread::sleep(POLL);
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
