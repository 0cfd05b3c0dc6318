//! The benchmarks' measurements (`magsonde bench`, docs/performance.md):
//! the reference workload report-mc timed in this process ([`report_mc`]),
//! and the [`Probe`] through which both benchmarks read what the operating
//! system tells of a process: its CPU time, its peak resident memory and the
//! machine's load. The binary's probe reads Linux's `/proc`; the crate
//! reads no file itself.

use magsonde_mc::bench::measure::{BenchPlan, measure};
use magsonde_mc::bench::results::BenchReport;
use magsonde_mc::scenario::Scenario;
use magsonde_study::options::{Opt, OptionError};

use crate::error::{Error, Result};

/// The embedded reference workload.
pub const REPORT_MC: &str = include_str!("../../../scenarios/bench/report-mc.toml");
/// Its file, for messages.
pub const REPORT_MC_FILE: &str = "scenarios/bench/report-mc.toml";

/// What the operating system tells of processes (`None` where it does not).
pub trait Probe {
    /// The peak resident memory (VmHWM) of process `pid`, in bytes.
    fn peak_rss_bytes(&self, pid: u32) -> Option<u64>;
    /// The machine's load average, as the system prints it.
    fn load_average(&self) -> Option<String>;
    /// CPU time of this whole process so far (s): unlike the wall clock it
    /// does not count time spent waiting for a core.
    fn cpu_s(&self) -> Option<f64>;
}

/// The peak resident memory of this process (MiB).
pub(crate) fn own_peak_rss_mib(probe: &dyn Probe) -> Option<f64> {
    probe
        .peak_rss_bytes(std::process::id())
        .map(|b| b as f64 / f64::from(1u32 << 20))
}

/// Time report-mc as `plan` says ([`magsonde_mc::bench::measure`]), with the
/// load average before and after and this process's peak memory.
///
/// # Errors
/// Bad input for 0 trials, rounds or threads; a runtime error when the
/// embedded scenario or the measurement fails.
pub fn report_mc(probe: &dyn Probe, plan: &BenchPlan) -> Result<BenchReport> {
    if plan.trials == 0 || plan.loop_trials == 0 || plan.repeat == 0 {
        return Err(Error::input(OptionError::AtLeast {
            options: &[Opt::Trials, Opt::LoopTrials, Opt::Repeat],
            min: 1,
        }));
    }
    if plan.threads == Some(0) {
        return Err(Error::input(OptionError::invalid(
            Opt::Threads,
            0,
            "a number of threads >= 1",
        )));
    }
    let mut sc = Scenario::parse(REPORT_MC_FILE, REPORT_MC)
        .map_err(|e| Error::runtime_from("the embedded report-mc scenario", e))?;
    sc.override_monte_carlo(Some(plan.trials), None)
        .map_err(Error::runtime)?;
    let load_before = probe.load_average();
    let mut times = measure(&sc, plan, &|| probe.cpu_s()).map_err(Error::runtime)?;
    times.load_average_before = load_before;
    times.load_average_after = probe.load_average();
    times.peak_rss_mib = own_peak_rss_mib(probe);
    Ok(BenchReport::new(times))
}
