//! A scenario read ([`read_scenario`]) and made ready to run: the trial and seed overrides applied, the
//! sweep points and the size of the work checked before anything is
//! written, and the scenario's warnings told.

use magsonde_mc::budget::{BudgetError, Piece, Remedy, check_run};
use magsonde_mc::scenario::Scenario;
use magsonde_study::options::{Message, Opt, OptionError};

use crate::error::{Error, Result};
use crate::monitor::Monitor;
use crate::store::Store;

/// The scenario file `path` read through `store` and parsed, with its name
/// for messages (the path as given).
///
/// # Errors
/// Bad input for a file that cannot be read or parsed.
pub fn read_scenario(store: &dyn Store, path: &std::path::Path) -> Result<(String, Scenario)> {
    let file = path.display().to_string();
    let text = store.read_text(path)?;
    let scenario = Scenario::parse(&file, &text).map_err(Error::input)?;
    Ok((file, scenario))
}

/// What the caller asks of a scenario before it runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunOverrides {
    /// Trials instead of the scenario's (fixed-count runs); not 0.
    pub trials: Option<u64>,
    /// Master seed instead of the scenario's.
    pub seed: Option<u64>,
    /// The run is one shard of several (an adaptive run cannot be).
    pub sharded: bool,
    /// Run even when the work exceeds `magsonde_mc::budget`'s limit.
    pub force: bool,
}

/// The scenario `parse` gives (called once the overrides are checked), the
/// overrides applied and checked: its sweep points valid and, unless
/// `force`, its work within the limits ([`check_run`]). The scenario's
/// warnings go to `monitor`, each after `file: `.
///
/// # Errors
/// Bad input for `trials = 0`, a scenario `parse` refuses, overrides it
/// cannot take, an adaptive run asked to shard, and work over the limit.
pub fn prepare(
    monitor: &dyn Monitor,
    file: &str,
    parse: impl FnOnce() -> Result<Scenario>,
    o: &RunOverrides,
) -> Result<Scenario> {
    if o.trials == Some(0) {
        return Err(Error::input(OptionError::invalid(
            Opt::Trials,
            0,
            "a number of trials >= 1",
        )));
    }
    let mut sc = parse()?;
    sc.override_monte_carlo(o.trials, o.seed)
        .map_err(Error::input)?;
    if o.sharded && sc.monte_carlo.adaptive.is_some() {
        return Err(Error::input(OptionError::Unfit {
            file: file.to_owned(),
            option: Opt::Shard,
            why: "an adaptive run (`[monte_carlo.adaptive]`) cannot be sharded, its blocks must \
                  run in order to decide when to stop; expected a fixed `monte_carlo.trials`",
        }));
    }
    let points = sc.points().map_err(Error::input)?;
    if !o.force {
        check_run(file, &points).map_err(|e| Error::input_message(budget_message(&e)))?;
    }
    drop(points);
    for w in &sc.warnings {
        monitor.warning(&format!("{file}: {w}").into());
    }
    Ok(sc)
}

/// A work limit's refusal ([`magsonde_mc::budget`]) with the options it names to go on
/// as [`Opt`]s: `--trials N`, `--force` in the CLI, `trials=N`, `force=True` in Python.
#[must_use]
pub fn budget_message(e: &BudgetError) -> Message {
    e.pieces.iter().fold(Message::default(), |m, p| match p {
        Piece::Text(t) => m.text(t),
        Piece::Option(Remedy::Trials) => m.setting(Opt::Trials, "N"),
        Piece::Option(Remedy::Force) => m.switch(Opt::Force),
    })
}
