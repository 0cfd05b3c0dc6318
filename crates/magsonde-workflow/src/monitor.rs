//! What a workflow tells the person waiting for it while it works.

use magsonde_mc::engine::Progress;
use magsonde_study::options::Message;

/// Receives a workflow's progress and messages. The CLI prints them to
/// stderr (the progress bar only on a terminal); [`Silent`] drops them.
///
/// Calls may come from several threads at once (the study runs its
/// scenarios concurrently), so every method takes `&self`.
pub trait Monitor: Sync {
    /// A run's progress after a wave of chunks (only for runs whose
    /// settings ask for it).
    fn progress(&self, _progress: &Progress) {}

    /// The run that reported [`Monitor::progress`] has ended.
    fn progress_done(&self) {}

    /// Data files are being read: `done` of `total` bytes (calibrations; called after
    /// each piece read, from the threads reading).
    fn read_progress(&self, _done: u64, _total: u64) {}

    /// The reading that reported [`Monitor::read_progress`] has ended.
    fn read_done(&self) {}

    /// A step of a long workflow begins ("inverse fits of data sets 2 and 4").
    fn step(&self, _what: &str) {}

    /// A warning: something the user should know, which does not stop the work. The
    /// options it names are typed: the monitor spells them as its edge does (flags in
    /// the CLI, keyword arguments in Python).
    fn warning(&self, _message: &Message) {}

    /// A note: what the workflow is doing ("resuming out/x: 500 of 1000 trials done").
    fn note(&self, _text: &str) {}

    /// Whether the caller wants the work stopped (Python's Ctrl-C). A run
    /// asks after each chunk of 500 trials and each wave, whether or not its
    /// progress is reported, and stops with a runtime error.
    fn cancelled(&self) -> bool {
        false
    }
}

/// A monitor that drops everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Monitor for Silent {}
