//! The terminal side of a workflow: its [`Monitor`] prints warnings and
//! notes to stderr, the study's timed steps unless `--quiet`, and a run's
//! progress bar with ETA only when stderr is a terminal; [`out`] and
//! [`print_json_or`] print a command's result on stdout.

use std::io::{IsTerminal, Write};
use std::sync::OnceLock;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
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

    /// The progress bar, made at the first progress (none off a terminal).
    fn bar(&self) -> Option<&ProgressBar> {
        self.bar
            .get_or_init(|| self.new_bar("{pos}/{len} trials"))
            .as_ref()
    }

    /// A bar counting `what` (none off a terminal or when not chatty).
    fn new_bar(&self, what: &str) -> Option<ProgressBar> {
        (self.cfg.chatty && std::io::stderr().is_terminal()).then(|| {
            let bar = ProgressBar::new(0);
            if let Ok(style) = ProgressStyle::with_template(&format!(
                "{{msg}} [{{bar:40}}] {what}, {{elapsed_precise}} elapsed, ETA {{eta_precise}}"
            )) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar
        })
    }
}

impl Monitor for Console {
    fn progress(&self, p: &Progress) {
        if let Some(bar) = self.bar() {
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
        if let Some(bar) = self
            .read_bar
            .get_or_init(|| self.new_bar("{bytes}/{total_bytes} read"))
        {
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
