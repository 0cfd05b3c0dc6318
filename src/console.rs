//! The terminal side of a workflow: its [`Monitor`] prints warnings and
//! notes to stderr, the study's timed steps unless `--quiet`, and a run's
//! progress bar with ETA only when stderr is a terminal; [`out`] and
//! [`print_json_or`] print a command's result on stdout.

use std::io::{IsTerminal, Write};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use indicatif::{FormattedDuration, ProgressBar, ProgressState, ProgressStyle};
use magsonde_mc::engine::Progress;
use magsonde_study::options::{Flags, Message};
use magsonde_workflow::Monitor;

use crate::error::{CliError, CliResult};

/// Print `value` on stdout as pretty JSON and a newline with `json`, else `text`.
pub fn print_json_or(json: bool, value: &impl serde::Serialize, text: &str) -> CliResult {
    if json {
        let doc = serde_json::to_string_pretty(value).map_err(CliError::runtime)?;
        out(format_args!("{doc}\n"))
    } else {
        out(format_args!("{text}"))
    }
}

/// Writes to stdout; a reader that has closed the pipe (`| head`) ends the command
/// quietly ([`CliError::Closed`]).
pub fn out(args: std::fmt::Arguments<'_>) -> CliResult {
    match std::io::stdout().lock().write_fmt(args) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(CliError::Closed),
        r => r.map_err(CliError::runtime),
    }
}

/// What the console shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConsoleConfig {
    /// Show the study's steps and the progress bar.
    pub chatty: bool,
}

/// Prints a workflow's messages to stderr.
#[derive(Debug)]
pub struct Console {
    cfg: ConsoleConfig,
    start: Instant,
    bar: OnceLock<Option<ProgressBar>>,
    read_bar: OnceLock<Option<ProgressBar>>,
}

impl Console {
    /// A console that starts its clock now.
    pub fn new(cfg: ConsoleConfig) -> Self {
        Self {
            cfg,
            start: Instant::now(),
            bar: OnceLock::new(),
            read_bar: OnceLock::new(),
        }
    }

    /// The progress bar, made at the first progress (none off a terminal). A resumed run
    /// starts at the trials done before: its ETA counts from there.
    fn bar(&self, p: &Progress) -> Option<&ProgressBar> {
        self.bar
            .get_or_init(|| {
                let since = (Instant::now(), p.trials_done);
                self.new_bar("{pos}/{len} trials", p.trials_total, p.trials_done, since)
            })
            .as_ref()
    }

    /// A bar counting `what` (none off a terminal or when not chatty), at `pos` of `len`,
    /// its elapsed time counted from the console's start and its ETA at the mean rate
    /// since the instant and position `since` ([`mean_rate_eta`]). indicatif's own ETA,
    /// from the recent rate, would read a first position above zero (the bytes read before
    /// a late bar, the trials of a resumed run) as a jump in rate, and show 0 for seconds.
    fn new_bar(
        &self,
        what: &str,
        len: u64,
        pos: u64,
        since: (Instant, u64),
    ) -> Option<ProgressBar> {
        (self.cfg.chatty && std::io::stderr().is_terminal()).then(|| {
            let bar = ProgressBar::new(len)
                .with_position(pos)
                .with_elapsed(self.start.elapsed());
            if let Ok(style) = ProgressStyle::with_template(&format!(
                "{{msg}} [{{bar:40}}] {what}, {{elapsed_precise}} elapsed, ETA {{mean_eta}}"
            )) {
                let (t0, p0) = since;
                let style = style.with_key(
                    "mean_eta",
                    move |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                        let len = s.len().map(|l| l.saturating_sub(p0));
                        let eta = mean_rate_eta(t0.elapsed(), s.pos().saturating_sub(p0), len);
                        let _ = match eta {
                            Some(eta) => write!(w, "{}", FormattedDuration(eta)),
                            None => write!(w, "-"),
                        };
                    },
                );
                bar.set_style(style.progress_chars("=> "));
            }
            bar
        })
    }
}

/// The time left at the mean rate so far: `elapsed · (len − done) / done`, for `done` of
/// `len` in `elapsed`; `None` before any progress, without a length, or past what a
/// `Duration` holds.
fn mean_rate_eta(elapsed: Duration, done: u64, len: Option<u64>) -> Option<Duration> {
    let len = len?;
    if done == 0 {
        return None;
    }
    #[allow(clippy::cast_precision_loss)]
    let left = len.saturating_sub(done) as f64 / done as f64;
    Duration::try_from_secs_f64(elapsed.as_secs_f64() * left).ok()
}

impl Monitor for Console {
    fn progress(&self, p: &Progress) {
        if let Some(bar) = self.bar(p) {
            bar.set_length(p.trials_total);
            bar.set_position(p.trials_done);
            bar.set_message(format!("point {}/{}", p.point + 1, p.points));
        }
    }

    fn progress_done(&self) {
        if let Some(Some(bar)) = self.bar.get() {
            bar.finish_and_clear();
        }
    }

    fn step(&self, what: &str) {
        if self.cfg.chatty {
            eprintln!("[{:6.1} s] {what}", self.start.elapsed().as_secs_f64());
        }
    }

    /// Bytes read, on a bar made once reading has taken a second.
    fn read_progress(&self, done: u64, total: u64) {
        if self.read_bar.get().is_none() && self.start.elapsed().as_secs_f64() < 1.0 {
            return;
        }
        if let Some(bar) = self.read_bar.get_or_init(|| {
            self.new_bar("{bytes}/{total_bytes} read", total, done, (self.start, 0))
        }) {
            bar.set_length(total);
            bar.set_position(done);
        }
    }

    fn read_done(&self) {
        if let Some(Some(bar)) = self.read_bar.get() {
            bar.finish_and_clear();
        }
    }

    fn warning(&self, message: &Message) {
        eprintln!("warning: {}", message.spelled(&Flags));
    }

    fn note(&self, text: &str) {
        eprintln!("{text}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_time_left_is_at_the_mean_rate_so_far() {
        let second = Duration::from_secs(1);
        // A third read in one second: two seconds left, however fast the bar was made.
        assert_eq!(mean_rate_eta(second, 328, Some(984)), Some(2 * second));
        assert_eq!(mean_rate_eta(second, 984, Some(984)), Some(Duration::ZERO));
        assert_eq!(mean_rate_eta(second, 990, Some(984)), Some(Duration::ZERO));
        assert_eq!(mean_rate_eta(second, 0, Some(984)), None);
        assert_eq!(mean_rate_eta(second, 5, None), None);
        assert_eq!(mean_rate_eta(second, 1, Some(u64::MAX)), None);
    }
}
