//! `magsonde study [--full] [--out DIR] [--format png|svg] [--quiet] [--threads T]`:
//! the discrepancy study ([`magsonde_workflow::study`]). It is also what
//! `magsonde` with no arguments runs.
//!
//! The quick study (the default) runs every scenario with
//! `min(own trials, magsonde_study::discrepancy::QUICK_TRIALS)` trials; `--full` with the
//! scenarios' own. Progress lines go to stderr (not with `--quiet`), the path of
//! report.md to stdout.

use std::path::PathBuf;

use magsonde_study::discrepancy::TrialPolicy;
use magsonde_workflow::study::{self, StudyConfig};

use crate::console::{self, Console, ConsoleConfig};
use crate::error::CliResult;
use crate::io::Disk;
use crate::plots::FigureFormat;

/// Arguments of `magsonde study`.
#[derive(Debug, Clone, clap::Args)]
pub struct StudyArgs {
    /// Run every scenario with its own trial count (default: the quick study,
    /// at most 200 trials per scenario).
    #[arg(long)]
    pub full: bool,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Figure format.
    #[arg(long, value_enum, default_value_t = FigureFormat::Png)]
    pub format: FigureFormat,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Worker threads [default: all cores]. Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Override every scenario's trial count (for tests).
    #[arg(long, hide = true)]
    pub trials: Option<u64>,
}

impl StudyArgs {
    /// The quick study into `out/` with PNG figures, as `magsonde` with no
    /// arguments runs it.
    pub fn default_job() -> Self {
        Self {
            full: false,
            out: PathBuf::from("out"),
            format: FigureFormat::Png,
            quiet: false,
            threads: None,
            trials: None,
        }
    }
}

/// Run `magsonde study`.
pub fn run(args: &StudyArgs) -> CliResult {
    let console = Console::new(ConsoleConfig {
        chatty: !args.quiet,
    });
    let trials = match (args.trials, args.full) {
        (Some(t), _) => TrialPolicy::Fixed(t),
        (None, true) => TrialPolicy::Full,
        (None, false) => TrialPolicy::Quick,
    };
    let cfg = StudyConfig {
        trials,
        out: args.out.clone(),
        format: args.format.into(),
        threads: args.threads,
    };
    let outcome = study::run(&Disk, &console, &cfg)?;
    console::out(format_args!("{}\n", outcome.report.display()))
}
