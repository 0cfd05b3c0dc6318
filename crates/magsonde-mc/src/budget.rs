//! Up-front work limits of the `magsonde` binary: a scenario whose run would simulate an absurd number
//! of samples, or whose `records.csv` would fill a disk, is refused before any
//! work starts (bad input, exit 2), with the estimate, unless `--force`. The
//! options a refusal names to go on are typed ([`Remedy`]) and spelled by the caller
//! (`--force` in the CLI, `force=True` in Python).
//!
//! The estimate of `magsonde run` is
//!
//! ```text
//! S = Σ_points  T · R · (n_kept + n_discarded) · k
//! ```
//!
//! - T: trials of the point (`monte_carlo.trials`, or `adaptive.max_trials`);
//! - R: records of one experiment (angles × `records_per_angle`);
//! - n_kept, n_discarded: kept and discarded (warm-up + settling) samples of one record;
//! - k: the filter's oversampling factor.
//!
//! `magsonde simulate` simulates one trial (T = 1, one point) and writes one
//! `records.csv` row per kept sample; its size is estimated at
//! [`BYTES_PER_CSV_ROW`] bytes a row.

use crate::scenario::Scenario;
use crate::sweep::SweepPoint;

/// An option a [`BudgetError`] names to go on, spelled by the caller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Remedy {
    /// Fewer trials: `--trials N`, `trials=N`.
    Trials,
    /// Run it anyway: `--force`, `force=True`.
    Force,
}

/// A piece of a [`BudgetError`]'s sentence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Piece {
    /// Text as it is.
    Text(String),
    /// An option to go on.
    Option(Remedy),
}

/// A run or simulation over the limits: the estimate, the limit and how to
/// go on, as text and the options it names ([`BudgetError::pieces`]).
/// `Display` spells the options as keyword arguments (`trials=N`, `force=True`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BudgetError {
    /// The sentence.
    pub pieces: Vec<Piece>,
}

impl BudgetError {
    /// `head`, then each option and the text after it.
    fn new(head: String, rest: &[(Remedy, &str)]) -> Self {
        let mut pieces = vec![Piece::Text(head)];
        for (r, t) in rest {
            pieces.push(Piece::Option(*r));
            pieces.push(Piece::Text((*t).to_owned()));
        }
        Self { pieces }
    }
}

impl std::fmt::Display for BudgetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for p in &self.pieces {
            match p {
                Piece::Text(t) => f.write_str(t)?,
                Piece::Option(Remedy::Trials) => f.write_str("trials=N")?,
                Piece::Option(Remedy::Force) => f.write_str("force=True")?,
            }
        }
        Ok(())
    }
}

impl std::error::Error for BudgetError {}

/// Most simulated samples (internal filter steps) a run may take without
/// `--force`: 10¹², several hours on a fast machine.
pub const MAX_SIMULATED_SAMPLES: f64 = 1e12;
/// Largest `records.csv` that `magsonde simulate` writes without `--force`:
/// 10¹⁰ bytes (10 GB).
pub const MAX_RECORDS_CSV_BYTES: f64 = 1e10;
/// Bytes of one `records.csv` row used for the size estimate (10 numbers in
/// shortest round-trip form, typically 120 to 180 bytes).
pub const BYTES_PER_CSV_ROW: f64 = 150.0;

/// Samples of one experiment (all records of one trial) of a scenario.
fn samples_per_trial(sc: &Scenario) -> f64 {
    let rec = &sc.experiment.record;
    let records =
        sc.experiment.angles_deg.len() as f64 * f64::from(sc.experiment.records_per_angle);
    records
        * (rec.kept_samples() as f64 + rec.discarded_samples() as f64)
        * f64::from(rec.oversampling())
}

/// The trials a run of `sc` may take at each sweep point.
fn trials(sc: &Scenario) -> f64 {
    match &sc.monte_carlo.adaptive {
        Some(a) => a.max_trials as f64,
        None => sc.monte_carlo.trials as f64,
    }
}

/// Refuse a `magsonde run` of these sweep points whose estimated work exceeds
/// [`MAX_SIMULATED_SAMPLES`] (the caller skips it for `--force`).
///
/// # Errors
/// The estimate, the limit and how to go on.
pub fn check_run(file: &str, points: &[(SweepPoint, Scenario)]) -> Result<(), BudgetError> {
    let total: f64 = points
        .iter()
        .map(|(_, sc)| trials(sc) * samples_per_trial(sc))
        .sum();
    if total > MAX_SIMULATED_SAMPLES {
        let first = points.first().map(|(_, sc)| sc);
        let detail = first.map_or_else(String::new, |sc| {
            let rec = &sc.experiment.record;
            format!(
                " ({} sweep point(s) × {} trials × {} records × ({} kept + {} discarded samples) × oversampling {})",
                points.len(),
                trials(sc),
                sc.experiment.angles_deg.len() as u64 * u64::from(sc.experiment.records_per_angle),
                rec.kept_samples(),
                rec.discarded_samples(),
                rec.oversampling()
            )
        });
        let head = format!(
            "{file}: the run would simulate about {total:.3e} samples{detail}, more than the limit of \
             {MAX_SIMULATED_SAMPLES:.0e}; expected fewer trials (`"
        );
        return Err(BudgetError::new(
            head,
            &[
                (
                    Remedy::Trials,
                    "` or `monte_carlo.trials`), shorter records or fewer sweep points, or pass ",
                ),
                (Remedy::Force, " to run it anyway"),
            ],
        ));
    }
    Ok(())
}

/// Refuse a `magsonde simulate` whose work exceeds [`MAX_SIMULATED_SAMPLES`]
/// or whose `records.csv` would exceed [`MAX_RECORDS_CSV_BYTES`] (the caller
/// skips it for `--force`).
///
/// # Errors
/// The estimate, the limit and how to go on.
pub fn check_simulate(file: &str, sc: &Scenario) -> Result<(), BudgetError> {
    let total = samples_per_trial(sc);
    if total > MAX_SIMULATED_SAMPLES {
        let head = format!(
            "{file}: simulating the records would take about {total:.3e} samples, more than the limit of \
             {MAX_SIMULATED_SAMPLES:.0e}; expected shorter records or fewer angles, or pass "
        );
        return Err(BudgetError::new(head, &[(Remedy::Force, "")]));
    }
    let records =
        sc.experiment.angles_deg.len() as f64 * f64::from(sc.experiment.records_per_angle);
    let bytes = records * sc.experiment.record.kept_samples() as f64 * BYTES_PER_CSV_ROW;
    if bytes > MAX_RECORDS_CSV_BYTES {
        let head = format!(
            "{file}: records.csv would be about {bytes:.3e} bytes ({records} records × {} samples × ~{BYTES_PER_CSV_ROW} bytes a row), \
             more than the limit of {MAX_RECORDS_CSV_BYTES:.0e} bytes; expected shorter records (`experiment.cycles` or \
             `experiment.samples`) or fewer angles, or pass ",
            sc.experiment.record.kept_samples()
        );
        return Err(BudgetError::new(head, &[(Remedy::Force, "")]));
    }
    Ok(())
}
