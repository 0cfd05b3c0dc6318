//! `magsonde design`: experiment design for a calibration (see docs/design.md).
//!
//! The work is `magsonde_workflow::design`: the computation
//! `magsonde_study::design::compute`, the text and figures
//! `magsonde_report::design`. Outputs: a table on stdout (or `--json`), and
//! with `--out DIR` the files `design.json`, `design_se.<ext>` and
//! `frequency_power.<ext>`.

use std::path::PathBuf;

use magsonde_study::design::{DesignRequest, ScenarioInput, SensorKind, VerifyMode};
use magsonde_workflow::design::{DesignJob, design};
use magsonde_workflow::run::read_scenario;

use crate::console::print_json_or;
use crate::error::CliResult;
use crate::io::Disk;
use crate::plots::FigureFormat;

/// How the predictions are checked by Monte Carlo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum VerifyArg {
    /// Record-level: the design's linear model, Gaussian record errors, rounding.
    Record,
    /// Time series through `magsonde_mc::engine` (needs --scenario).
    Engine,
}

/// Which sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SensorArg {
    /// Sensor orthogonal to the spin axis (Eq 3).
    Orthogonal,
    /// Sensor inclined at --mount-deg (Eq 4/5).
    Inclined,
}

/// Arguments of `magsonde design`.
#[derive(Debug, clap::Args)]
pub struct DesignArgs {
    /// Scenario TOML (as for `magsonde run`): sensor, noise, ADC, filter,
    /// record settings and the first estimator's reductions; the record-level
    /// σ is derived from its per-sample model.
    #[arg(long, conflicts_with_all = ["sensor", "mount_deg", "field", "sigma", "lsb", "scale_factor", "bias"])]
    pub scenario: Option<PathBuf>,
    /// Monte Carlo check: `record` (fast, record-level) or `engine` (time series;
    /// default with --scenario).
    #[arg(long, value_enum)]
    pub verify: Option<VerifyArg>,
    /// Pilot records per angle for the record σ of a scenario.
    #[arg(long, default_value_t = 1000)]
    pub pilot_records: usize,
    /// Sensor model.
    #[arg(long, value_enum, default_value_t = SensorArg::Inclined)]
    pub sensor: SensorArg,
    /// Mount angle θ₂ of the inclined sensor (degrees).
    #[arg(long, default_value_t = 75.0)]
    pub mount_deg: f64,
    /// Field magnitude |M| (field units).
    #[arg(long, default_value_t = 0.46)]
    pub field: f64,
    /// Budget N of records per calibration (default: the scenario's, else 12).
    #[arg(long)]
    pub records: Option<usize>,
    /// Record-level noise σ of the average and the amplitude (bits).
    #[arg(long, default_value_t = 0.5)]
    pub sigma: f64,
    /// Quantization step of the recorded values (bits; 0 = none).
    #[arg(long, default_value_t = 1.0)]
    pub lsb: f64,
    /// True axial scale factor Sf₁ (bits per field unit).
    #[arg(long, default_value_t = 82.0)]
    pub scale_factor: f64,
    /// True bias b (bits).
    #[arg(long, default_value_t = 88.77)]
    pub bias: f64,
    /// Ratio Sf₂/Sf₁ under Eq 5, for the Eq 4-vs-Eq 5 power.
    #[arg(long, default_value_t = 0.97)]
    pub sf_ratio: f64,
    /// Interior points of the compromise design.
    #[arg(long, default_value_t = 3)]
    pub interior: usize,
    /// Quadratic coefficient δ (bits) of the curvature to detect in each line.
    #[arg(long, default_value_t = 2.0)]
    pub curvature: f64,
    /// Candidate first-order cutoff of the roll-off hypothesis (Hz).
    #[arg(long, conflicts_with = "mount_error_deg")]
    pub cutoff_hz: Option<f64>,
    /// Candidate mount error (degrees); the roll-off with the same ratio at --spin-hz is tested.
    #[arg(long, allow_negative_numbers = true)]
    pub mount_error_deg: Option<f64>,
    /// Lowest spin rate of the frequency plans, as a multiple of the cutoff.
    #[arg(long, default_value_t = 0.3)]
    pub rate_lo: f64,
    /// Highest spin rate of the frequency plans, as a multiple of the cutoff.
    #[arg(long, default_value_t = 2.0)]
    pub rate_hi: f64,
    /// Spin rate of the calibration, the reference rate of --mount-error-deg
    /// (Hz; default: the scenario's, else 10).
    #[arg(long)]
    pub spin_hz: Option<f64>,
    /// Monte Carlo trials per check (0 = no Monte Carlo; default 2000 record-level, 1000 engine).
    #[arg(long)]
    pub verify_trials: Option<usize>,
    /// Seed of the Monte Carlo checks.
    #[arg(long, default_value_t = 524)]
    pub seed: u64,
    /// Candidate-grid step (degrees).
    #[arg(long, default_value_t = 1.0)]
    pub grid_step: f64,
    /// Output directory for design.json and the figures.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Figure format.
    #[arg(long, value_enum, default_value_t = FigureFormat::Png)]
    pub format: FigureFormat,
}

impl DesignArgs {
    /// The library request: the scenario file read and parsed (bad input,
    /// exit 2, if it cannot be).
    fn request(&self) -> CliResult<DesignRequest> {
        let scenario = match &self.scenario {
            Some(path) => {
                let (label, scenario) = read_scenario(&Disk, path)?;
                Some(ScenarioInput { label, scenario })
            }
            None => None,
        };
        Ok(DesignRequest {
            scenario,
            verify: self.verify.map(|v| match v {
                VerifyArg::Record => VerifyMode::Record,
                VerifyArg::Engine => VerifyMode::Engine,
            }),
            pilot_records: self.pilot_records,
            sensor: match self.sensor {
                SensorArg::Orthogonal => SensorKind::Orthogonal,
                SensorArg::Inclined => SensorKind::Inclined,
            },
            mount_deg: self.mount_deg,
            field: self.field,
            records: self.records,
            sigma: self.sigma,
            lsb: self.lsb,
            scale_factor: self.scale_factor,
            bias: self.bias,
            sf_ratio: self.sf_ratio,
            interior: self.interior,
            curvature: self.curvature,
            cutoff_hz: self.cutoff_hz,
            mount_error_deg: self.mount_error_deg,
            rate_lo: self.rate_lo,
            rate_hi: self.rate_hi,
            spin_hz: self.spin_hz,
            verify_trials: self.verify_trials,
            seed: self.seed,
            grid_step: self.grid_step,
        })
    }
}

/// Run `magsonde design`.
pub fn run(args: &DesignArgs) -> CliResult {
    let job = DesignJob {
        request: args.request()?,
        out: args.out.clone(),
        format: args.format.into(),
    };
    let outcome = design(&Disk, &job)?;
    print_json_or(args.json, &outcome.report, &outcome.text)
}
