//! `magsonde merge DIR... [--out OUT] [--format png|svg] [--no-plots]`: combine the shards of
//! a run (`magsonde run --shard K/N`) into the outputs of the single run,
//! byte-identical to the single run's ([`magsonde_workflow::merge`]).

use std::path::PathBuf;

use magsonde_workflow::merge::{MergeConfig, merge};

use crate::cmd::run::print_report;
use crate::error::CliResult;
use crate::io::Disk;
use crate::plots::FigureFormat;

/// Arguments of `magsonde merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The shard directories written by `magsonde run --shard K/N`, all N of
    /// them, in any order.
    #[arg(required = true, num_args = 1..)]
    pub dirs: Vec<PathBuf>,
    /// Output directory [default: out/<scenario name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Format of the figures in OUT/figures/ (as `magsonde run`).
    #[arg(long, value_enum, default_value_t = FigureFormat::Png)]
    pub format: FigureFormat,
    /// Write no figures (and no figures/histograms.json).
    #[arg(long)]
    pub no_plots: bool,
}

/// Run `magsonde merge`.
pub fn run(args: &MergeArgs) -> CliResult {
    let cfg = MergeConfig {
        dirs: args.dirs.clone(),
        out: args.out.clone(),
        figures: (!args.no_plots).then_some(args.format.into()),
    };
    let outcome = merge(&Disk, &cfg)?;
    print_report(&outcome.result, &outcome.out)
}
