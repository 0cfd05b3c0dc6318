//! Experiment design for a calibration (`magsonde design`; see docs/design.md).
//!
//! For a sensor model and a budget of N records it computes the D- and
//! A-optimal angle sets and the compromise (extremes plus k interior points),
//! predicts the standard errors of b, Sf_avg and Sf_amp for these and for the
//! report's four angle sets, the power to detect a quadratic term and Eq 5
//! against Eq 4, and the cheapest frequency plan that tells a bandwidth
//! roll-off from a mount error.
//!
//! The record noise is given at record level (`--sigma`, `--lsb`) or derived
//! from a scenario's per-sample model (`--scenario`: theory where it exists
//! and a pilot time-series simulation, [`check`]). Every prediction is
//! checked by a seeded Monte Carlo simulation: record-level (`--verify
//! record`: the linear model with Gaussian errors, rounded to the LSB, fitted
//! by `magsonde_est::ols`) or through the time-series engine (`--verify
//! engine`, the default with a scenario). [`compute`] returns the
//! [`DesignReport`]; `magsonde_report::design` renders it as text and
//! figures.

use magsonde_est::calib::SensorGeometry;
use magsonde_est::design::{
    self, Criterion, DesignConfig, FrequencyConfig, FrequencyPlan, Line, OptimalDesign, Prediction,
    Truth,
};
use magsonde_est::ols::{self, ExactFit, FitConfig};
use magsonde_mc::scenario::{ANGLE_SETS, Scenario};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Serialize;

use crate::options::{Message, Opt, OptionError};

pub mod check;
mod engine;

pub use engine::{EngineCheck, EngineSe, PlanEngineCheck, RateNoise, RecordNoise, floored};

/// A design request that cannot be computed: bad input (the request, or the
/// scenario, is out of range) or a computation that failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DesignError {
    /// An option out of range.
    #[error(transparent)]
    Option(#[from] OptionError),
    /// The request (or its scenario) cannot be right.
    #[error("{0}")]
    Input(String),
    /// A valid request whose computation failed.
    #[error("{0}")]
    Runtime(String),
}

/// Result alias of the design workflow.
pub type DesignResult<T> = Result<T, DesignError>;

/// A scenario given to the design, with the name its messages use.
#[derive(Debug, Clone)]
pub struct ScenarioInput {
    /// The file name (or another label) used in messages and in the report.
    pub label: String,
    /// The parsed scenario.
    pub scenario: Scenario,
}

/// Serialized as its label and the scenario's resolved TOML (every default
/// filled in), the scenario's canonical text.
impl Serialize for ScenarioInput {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::{Error as _, SerializeStruct as _};
        let resolved = self.scenario.resolved_toml().map_err(S::Error::custom)?;
        let mut st = s.serialize_struct("ScenarioInput", 2)?;
        st.serialize_field("label", &self.label)?;
        st.serialize_field("resolved", &resolved)?;
        st.end()
    }
}

/// Significance level of every test.
pub const ALPHA: f64 = 0.05;
/// Power wanted of the frequency plan.
pub const TARGET_POWER: f64 = 0.95;
/// |z| of (MC − predicted)/MC error above which a prediction is flagged as failing.
pub const Z_FAIL: f64 = 3.0;

/// How the predictions are checked by Monte Carlo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VerifyMode {
    /// Record-level: the design's linear model, Gaussian record errors, rounding.
    Record,
    /// Time series through `magsonde_mc::engine` (needs --scenario).
    Engine,
}

/// Default Monte Carlo trials of the record-level check.
pub const DEFAULT_RECORD_TRIALS: usize = 2000;
/// Default Monte Carlo trials of the engine check.
pub const DEFAULT_ENGINE_TRIALS: usize = 1000;

/// Which sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// Sensor orthogonal to the spin axis (Eq 3).
    Orthogonal,
    /// Sensor inclined at --mount-deg (Eq 4/5).
    Inclined,
}

/// What to design: the sensor model or scenario, the budget, the hypotheses
/// and the Monte Carlo check (the options of `magsonde design`).
#[derive(Debug, Clone, Serialize)]
pub struct DesignRequest {
    /// Scenario TOML (as for `magsonde run`): sensor, noise, ADC, filter,
    /// record settings and the first estimator's reductions; the record-level
    /// σ is derived from its per-sample model.
    pub scenario: Option<ScenarioInput>,
    /// Monte Carlo check: `record` (fast, record-level) or `engine` (time series;
    /// default with --scenario).
    pub verify: Option<VerifyMode>,
    /// Pilot records per angle for the record σ of a scenario.
    pub pilot_records: usize,
    /// Sensor model.
    pub sensor: SensorKind,
    /// Mount angle θ₂ of the inclined sensor (degrees).
    pub mount_deg: f64,
    /// Field magnitude |M| (field units).
    pub field: f64,
    /// Budget N of records per calibration (default: the scenario's, else 12).
    pub records: Option<usize>,
    /// Record-level noise σ of the average and the amplitude (bits).
    pub sigma: f64,
    /// Quantization step of the recorded values (bits; 0 = none).
    pub lsb: f64,
    /// True axial scale factor Sf₁ (bits per field unit).
    pub scale_factor: f64,
    /// True bias b (bits).
    pub bias: f64,
    /// Ratio Sf₂/Sf₁ under Eq 5, for the Eq 4-vs-Eq 5 power.
    pub sf_ratio: f64,
    /// Interior points of the compromise design.
    pub interior: usize,
    /// Quadratic coefficient δ (bits) of the curvature to detect in each line.
    pub curvature: f64,
    /// Candidate first-order cutoff of the roll-off hypothesis (Hz).
    pub cutoff_hz: Option<f64>,
    /// Candidate mount error (degrees); the roll-off with the same ratio at --spin-hz is tested.
    pub mount_error_deg: Option<f64>,
    /// Lowest spin rate of the frequency plans, as a multiple of the cutoff.
    pub rate_lo: f64,
    /// Highest spin rate of the frequency plans, as a multiple of the cutoff.
    pub rate_hi: f64,
    /// Spin rate of the calibration, the reference rate of --mount-error-deg
    /// (Hz; default: the scenario's, else 10).
    pub spin_hz: Option<f64>,
    /// Monte Carlo trials per check (0 = no Monte Carlo; default 2000 record-level, 1000 engine).
    pub verify_trials: Option<usize>,
    /// Seed of the Monte Carlo checks.
    pub seed: u64,
    /// Candidate-grid step (degrees).
    pub grid_step: f64,
}

/// Monte Carlo standard deviation of an estimate and its MC error s/√(2(T − 1)).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct McSe {
    /// Predicted se.
    pub predicted: f64,
    /// Monte Carlo sd of the estimates.
    pub mc: f64,
    /// Monte Carlo error of `mc`.
    pub mc_error: f64,
    /// (mc − predicted)/mc_error.
    pub z: f64,
    /// Monte Carlo mean minus the true value (quantization can bias the estimates).
    pub bias: f64,
    /// MC error of `bias`, sd/√T.
    pub bias_error: f64,
    /// |z| ≤ [`Z_FAIL`].
    pub holds: bool,
}

/// Monte Carlo rejection rate with its binomial MC error.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct McRate {
    /// Predicted power.
    pub predicted: f64,
    /// Monte Carlo rejection rate.
    pub mc: f64,
    /// Binomial MC error √(p(1 − p)/T).
    pub mc_error: f64,
}

/// One design row.
#[derive(Debug, Clone, Serialize)]
pub struct DesignRow {
    /// Name of the design.
    pub name: String,
    /// Angles (degrees).
    pub angles_deg: Vec<f64>,
    /// Predicted errors and criteria.
    pub prediction: Prediction,
    /// Power of the quadratic-term test in the average line (None: untestable).
    pub curvature_power_average: Option<f64>,
    /// Power of the quadratic-term test in the amplitude line.
    pub curvature_power_amplitude: Option<f64>,
    /// Power of the ratio test R = 1 when R = --sf-ratio (inclined only;
    /// noncentral t, `magsonde_est::design::ratio_test_power`). With
    /// --scenario: at the ratio the filter and the noise bias give, with the
    /// pilot's se's.
    pub eq4_vs_eq5_power: Option<f64>,
    /// The same power by the normal approximation (for comparison).
    pub eq4_vs_eq5_power_normal: Option<f64>,
    /// With --scenario: the rejection rate of the ratio test when Eq 4 holds
    /// (α unless the filter or the noise bias moves R̂ from 1).
    pub eq4_rejection: Option<f64>,
    /// With --scenario: the factor E[R̂]/R from the filter and noise bias (pilot).
    pub ratio_factor: Option<f64>,
    /// With --scenario: se and bias predicted from the pilot's per-angle record errors.
    pub record_model: Option<design::RecordPrediction>,
    /// Record-level Monte Carlo checks (None without them).
    pub mc: Option<DesignMc>,
    /// Time-series engine checks (None without them).
    pub engine: Option<EngineCheck>,
}

/// Monte Carlo checks of one design.
#[derive(Debug, Clone, Serialize)]
pub struct DesignMc {
    /// Trials.
    pub trials: usize,
    /// se(b̂).
    pub se_bias: McSe,
    /// se(Sf_avg) (inclined).
    pub se_sf_avg: Option<McSe>,
    /// se(Sf_amp).
    pub se_sf_amp: McSe,
    /// Curvature power, average line.
    pub curvature_average: Option<McRate>,
    /// Eq 4-vs-Eq 5 power.
    pub eq4_vs_eq5: Option<McRate>,
}

/// The frequency plan and its checks.
#[derive(Debug, Clone, Serialize)]
pub struct PlanReport {
    /// Cutoff of the roll-off hypothesis (Hz).
    pub cutoff_hz: f64,
    /// Angle set used at every rate.
    pub angle_set: String,
    /// The plan (None: no plan in the family reaches the power).
    pub plan: Option<FrequencyPlan>,
    /// Predicted power against repeats for the chosen number of rates.
    pub power_curve: Vec<(usize, f64)>,
    /// MC rejection rate under the roll-off (power).
    pub mc_power: Option<McRate>,
    /// MC rejection rate under a constant ratio (size; predicted = α).
    pub mc_size: Option<McRate>,
    /// Reference rate (Hz) at which the mount error matches the roll-off.
    pub reference_hz: f64,
    /// With --scenario: the record σ at each rate the plan search used.
    pub rate_noise: Vec<RateNoise>,
    /// Time-series engine check of the plan (power and size).
    pub engine: Option<PlanEngineCheck>,
    /// Fewest and most rates of the plans searched.
    pub rate_range: [usize; 2],
    /// Why at least `rate_range[0]` rates ([`min_rates_reason`]).
    pub min_rates_reason: Message,
}

/// Why a frequency plan has at least [`design::MIN_PLAN_RATES`] rates: "the default
/// frequency analysis (`--latency auto`) fits the read-out delay only from phases at >= 3
/// rates …" ([`design::MIN_PLAN_RATES_REASON`]).
#[must_use]
pub fn min_rates_reason() -> Message {
    Message::from("the default frequency analysis (")
        .setting(Opt::Latency, "auto")
        .text(") ")
        .text(design::MIN_PLAN_RATES_REASON)
}

/// Most rates of a frequency plan searched.
pub const MAX_PLAN_RATES: usize = 5;

/// Everything `magsonde design` computes.
#[derive(Debug, Clone, Serialize)]
pub struct DesignReport {
    /// Program version.
    pub version: &'static str,
    /// The model.
    pub config: DesignConfig,
    /// Records per calibration.
    pub records: usize,
    /// True Sf₁, b, ratio.
    pub truth: (f64, f64, f64),
    /// Curvature δ tested.
    pub curvature: f64,
    /// Seed.
    pub seed: u64,
    /// The Monte Carlo check that was run (None: no Monte Carlo).
    pub verify: Option<VerifyMode>,
    /// With --scenario: how the record σ was derived (theory and pilot).
    pub record_noise: Option<RecordNoise>,
    /// The designs.
    pub designs: Vec<DesignRow>,
    /// The frequency plan (inclined sensor only).
    pub frequency: Option<PlanReport>,
}

fn inp(e: impl std::fmt::Display) -> DesignError {
    DesignError::Input(e.to_string())
}

fn check_args(args: &DesignRequest) -> DesignResult<()> {
    let is = |option, value: &dyn std::fmt::Display, then| {
        Err(OptionError::is(option, value, then).into())
    };
    for (option, v) in [
        (Opt::ScaleFactor, args.scale_factor),
        (Opt::Bias, args.bias),
        (Opt::Curvature, args.curvature),
        (Opt::SpinHz, args.spin_hz.unwrap_or(10.0)),
    ] {
        if !v.is_finite() {
            return is(option, &v, "expected a finite number");
        }
    }
    if args.scale_factor == 0.0 {
        return is(Opt::ScaleFactor, &0, "expected a non-zero scale factor");
    }
    if !(args.sf_ratio.is_finite() && args.sf_ratio > 0.0) {
        return is(Opt::SfRatio, &args.sf_ratio, "expected > 0");
    }
    if let Some(f) = args.spin_hz.filter(|f| *f <= 0.0) {
        return is(Opt::SpinHz, &f, "expected > 0");
    }
    if let Some(n) = args.records {
        if n < 3 {
            return is(Opt::Records, &n, "a calibration needs at least 3");
        }
        if n > 10_000 {
            return is(Opt::Records, &n, "at most 10000 are supported");
        }
    }
    if args.verify_trials.is_some_and(|t| t > 1_000_000) {
        return Err(OptionError::Above {
            option: Opt::VerifyTrials,
            limit: 1_000_000,
        }
        .into());
    }
    if args.pilot_records < 10 || args.pilot_records > 1_000_000 {
        return is(
            Opt::PilotRecords,
            &args.pilot_records,
            "expected 10 to 1000000",
        );
    }
    if args.verify == Some(VerifyMode::Engine) && args.scenario.is_none() {
        return Err(OptionError::Needs {
            option: Opt::Verify,
            value: "engine",
            needs: Opt::Scenario,
            form: "FILE",
            why: "the time-series model to simulate",
        }
        .into());
    }
    Ok(())
}

/// The sensor, truth and record noise of the problem.
struct Problem {
    cfg: DesignConfig,
    n: usize,
    sf_axial: f64,
    bias: f64,
    spin_hz: f64,
    model: Option<engine::ScenarioModel>,
}

fn problem(args: &DesignRequest) -> DesignResult<Problem> {
    if let Some(input) = &args.scenario {
        let m = engine::load(input, args)?;
        let cfg = DesignConfig {
            geometry: m.geometry,
            field: m.field,
            sigma: m.noise.sigma_average,
            lsb: 0.0,
            amplitude_sigma: Some(m.noise.sigma_amplitude),
        };
        if args.records.is_none() && m.records < 3 {
            return Err(OptionError::Give {
                what: format!("the scenario has {} records", m.records),
                option: Opt::Records,
                form: "at least 3",
            }
            .into());
        }
        return Ok(Problem {
            cfg,
            n: args.records.unwrap_or(m.records),
            sf_axial: m.sf_axial,
            bias: m.bias,
            spin_hz: args.spin_hz.unwrap_or(m.spin_hz),
            model: Some(m),
        });
    }
    let geometry = match args.sensor {
        SensorKind::Orthogonal => SensorGeometry::Orthogonal,
        SensorKind::Inclined => SensorGeometry::Inclined {
            mount_deg: args.mount_deg,
        },
    };
    Ok(Problem {
        cfg: DesignConfig {
            geometry,
            field: args.field,
            sigma: args.sigma,
            lsb: args.lsb,
            amplitude_sigma: None,
        },
        n: args.records.unwrap_or(12),
        sf_axial: args.scale_factor,
        bias: args.bias,
        spin_hz: args.spin_hz.unwrap_or(10.0),
        model: None,
    })
}

/// Compute the report.
///
/// # Errors
/// [`DesignError::Option`] or [`DesignError::Input`] for a request out of range; [`DesignError::Runtime`]
/// for a computation that failed.
pub fn compute(args: &DesignRequest) -> DesignResult<DesignReport> {
    check_args(args)?;
    let pb = problem(args)?;
    let cfg = pb.cfg;
    let geometry = cfg.geometry;
    cfg.validate().map_err(inp)?;
    let (verify, trials) = verify_mode(args, pb.model.is_some());
    let n = pb.n;
    let named = candidate_designs(args, &cfg, n)?;
    let truth = Truth {
        sf_axial: pb.sf_axial,
        ratio: args.sf_ratio,
    };
    let record_models = match &pb.model {
        Some(m) => Some(engine::record_predictions(m, args, &cfg, &named)?.0),
        None => None,
    };
    let cx = RowContext {
        args,
        pb: &pb,
        cfg: &cfg,
        truth,
        verify,
        trials,
    };
    let mut designs = Vec::new();
    for (k, (name, angles)) in named.into_iter().enumerate() {
        let rm = record_models.as_ref().map(|v| v[k]);
        designs.push(design_row(&cx, k, name, angles, rm)?);
    }
    if let (Some(VerifyMode::Engine), Some(m)) = (verify, &pb.model) {
        let checks = engine::verify_designs(m, args, &designs, trials)?;
        for (row, c) in designs.iter_mut().zip(checks) {
            row.engine = Some(c);
        }
    }
    let frequency = match geometry {
        SensorGeometry::Orthogonal => None,
        SensorGeometry::Inclined { mount_deg } => {
            Some(plan(args, &pb, &cfg, mount_deg, &designs, verify, trials)?)
        }
    };
    Ok(DesignReport {
        version: env!("CARGO_PKG_VERSION"),
        config: cfg,
        records: n,
        truth: (pb.sf_axial, pb.bias, args.sf_ratio),
        curvature: args.curvature,
        seed: args.seed,
        verify,
        record_noise: pb.model.map(|m| m.noise),
        designs,
        frequency,
    })
}

/// The check of the predictions and its trials: --verify, else engine trials with a
/// scenario and record trials without; no check with a single trial.
fn verify_mode(args: &DesignRequest, has_model: bool) -> (Option<VerifyMode>, usize) {
    let verify = match args.verify {
        Some(v) => Some(v),
        None if has_model => Some(VerifyMode::Engine),
        None => Some(VerifyMode::Record),
    };
    let trials = args.verify_trials.unwrap_or(match verify {
        Some(VerifyMode::Engine) => DEFAULT_ENGINE_TRIALS,
        _ => DEFAULT_RECORD_TRIALS,
    });
    (verify.filter(|_| trials > 1), trials)
}

/// The designs compared: the named angle sets, the D- and A-optimal designs of N records
/// on the grid, and (with --interior) the extremes plus interior angles.
fn candidate_designs(
    args: &DesignRequest,
    cfg: &DesignConfig,
    n: usize,
) -> DesignResult<Vec<(String, Vec<f64>)>> {
    let grid = design::angle_grid(args.grid_step).map_err(inp)?;
    let mut named: Vec<(String, Vec<f64>)> = ANGLE_SETS
        .iter()
        .map(|(name, a)| (name.to_string(), a.to_vec()))
        .collect();
    let d = optimal_design(cfg, n, &grid, Criterion::D)?;
    let a = optimal_design(cfg, n, &grid, Criterion::A)?;
    named.push((format!("D-optimal N={n}"), d.angles_deg));
    named.push((format!("A-optimal N={n}"), a.angles_deg));
    if args.interior > 0 {
        let c = design::compromise_design(cfg, n, args.interior, &grid).map_err(inp)?;
        named.push((
            format!("extremes + {} interior N={n}", args.interior),
            c.angles_deg,
        ));
    }
    Ok(named)
}

/// What every design row shares: the request, the problem, the design configuration, the
/// truth of the ratio test and the check with its trials.
struct RowContext<'a> {
    args: &'a DesignRequest,
    pb: &'a Problem,
    cfg: &'a DesignConfig,
    truth: Truth,
    verify: Option<VerifyMode>,
    trials: usize,
}

/// The ratio tests of an inclined sensor's design: the Eq 4 vs Eq 5 power (from the record
/// model with a scenario), its normal approximation, the rejection under Eq 4 and the
/// ratio factor of the record model.
#[derive(Default)]
struct RatioTests {
    eq: Option<f64>,
    eqn: Option<f64>,
    eq4: Option<f64>,
    factor: Option<f64>,
}

/// The ratio tests of one design (none for an orthogonal sensor).
fn ratio_tests(
    cx: &RowContext<'_>,
    angles: &[f64],
    rm: Option<&design::RecordPrediction>,
) -> DesignResult<RatioTests> {
    let (cfg, args, pb) = (cx.cfg, cx.args, cx.pb);
    let mut t = RatioTests::default();
    if let SensorGeometry::Inclined { .. } = cfg.geometry {
        t.eqn = Some(design::ratio_power_normal(cfg, angles, &cx.truth, ALPHA).map_err(inp)?);
        match (&pb.model, rm) {
            (Some(m), Some(rp)) => {
                let sf2 = m.scenario.sensor.transfer.sf_transverse();
                t.eq = engine::ratio_rejection(m, rp, args.sf_ratio)?;
                t.eq4 = engine::ratio_rejection(m, rp, sf2 / pb.sf_axial.abs())?;
                t.factor = Some(engine::ratio_factor(m, rp));
            }
            _ => t.eq = Some(design::ratio_power(cfg, angles, &cx.truth, ALPHA).map_err(inp)?),
        }
    }
    Ok(t)
}

/// One design's row: its prediction, curvature powers and ratio tests, with the record
/// trials' check (stream `k`) under [`VerifyMode::Record`].
fn design_row(
    cx: &RowContext<'_>,
    k: usize,
    name: String,
    angles: Vec<f64>,
    rm: Option<design::RecordPrediction>,
) -> DesignResult<DesignRow> {
    let (cfg, args) = (cx.cfg, cx.args);
    let prediction = design::predict(cfg, &angles).map_err(inp)?;
    let cp = |line| design::curvature_power(cfg, &angles, line, args.curvature, ALPHA).map_err(inp);
    let ratio = ratio_tests(cx, &angles, rm.as_ref())?;
    let mut row = DesignRow {
        name,
        prediction,
        curvature_power_average: cp(Line::Average)?,
        curvature_power_amplitude: cp(Line::Amplitude)?,
        eq4_vs_eq5_power: ratio.eq,
        eq4_vs_eq5_power_normal: ratio.eqn,
        eq4_rejection: ratio.eq4,
        ratio_factor: ratio.factor,
        record_model: rm,
        mc: None,
        engine: None,
        angles_deg: angles,
    };
    if cx.verify == Some(VerifyMode::Record) {
        row.mc = Some(verify_design(args, cx.pb, cfg, &row, k as u64, cx.trials)?);
    }
    Ok(row)
}

fn optimal_design(
    cfg: &DesignConfig,
    n: usize,
    grid: &[f64],
    crit: Criterion,
) -> DesignResult<OptimalDesign> {
    design::optimal_design(cfg, n, grid, crit).map_err(inp)
}

/// Standard normal draw: `rand_distr`'s ziggurat `StandardNormal`, the same
/// sampler the simulator's noise uses.
fn normal(rng: &mut Xoshiro256PlusPlus) -> f64 {
    rng.sample(StandardNormal)
}

fn quantize(y: f64, lsb: f64) -> f64 {
    if lsb > 0.0 {
        (y / lsb).round() * lsb
    } else {
        y
    }
}

/// The record-level model: averages and amplitudes of one simulated calibration.
struct Sim<'a> {
    bias: f64,
    sf: f64,
    seed: u64,
    cfg: &'a DesignConfig,
}

impl Sim<'_> {
    /// (averages, amplitudes) at `angles` with transverse scale Sf₂ = `sf2`
    /// and `curv` added as δ·cos²θm to the averages.
    fn draw(
        &self,
        rng: &mut Xoshiro256PlusPlus,
        angles: &[f64],
        sf2: f64,
        curv: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let (s2, c2) = match self.cfg.geometry {
            SensorGeometry::Orthogonal => (1.0, 0.0),
            SensorGeometry::Inclined { mount_deg } => mount_deg.to_radians().sin_cos(),
        };
        let m = self.cfg.field;
        let mut avg = Vec::with_capacity(angles.len());
        let mut amp = Vec::with_capacity(angles.len());
        for &a in angles {
            let (s, c) = a.to_radians().sin_cos();
            let ya = self.bias + self.sf * m * c2 * c + curv * c * c + self.cfg.sigma * normal(rng);
            let sa = self.cfg.amplitude_sigma.unwrap_or(self.cfg.sigma);
            let yp = sf2 * m * s2.abs() * s.abs() + sa * normal(rng);
            avg.push(quantize(ya, self.cfg.lsb));
            amp.push(quantize(yp, self.cfg.lsb));
        }
        (avg, amp)
    }
}

/// Least-squares options of the Monte Carlo fits: quantized records can fit a
/// line exactly (every record of a group rounds to the same code), which is
/// then a zero-variance fit rather than an error.
fn mc_fit_config() -> FitConfig {
    FitConfig {
        exact_fit: ExactFit::ZeroVariance,
        ..FitConfig::default()
    }
}

fn fit_line(x: &[f64], y: &[f64]) -> DesignResult<ols::LinearFit> {
    ols::fit_line(x, y, &mc_fit_config()).map_err(|e| DesignError::Runtime(e.to_string()))
}

/// (R̂, se(R̂), Welch df) from the two line fits: `calib::ratio_delta`, the
/// calibration's own delta method. An average slope of exactly 0 (which
/// noise never gives) has no ratio: NaN, which rejects nothing.
fn ratio_of(avg: &ols::LinearFit, amp: &ols::LinearFit, mount_deg: f64) -> (f64, f64, f64) {
    let slope = |f: &ols::LinearFit| (f.params[1], f.bse[1], f.df_resid as f64);
    magsonde_est::calib::ratio_delta(slope(avg), slope(amp), mount_deg.to_radians()).unwrap_or((
        f64::NAN,
        f64::NAN,
        f64::NAN,
    ))
}

fn mc_se(values: &[f64], predicted: f64, truth: f64) -> McSe {
    let t = values.len() as f64;
    let mean = values.iter().sum::<f64>() / t;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (t - 1.0)).sqrt();
    let err = sd / (2.0 * (t - 1.0)).sqrt();
    let z = if err > 0.0 {
        (sd - predicted) / err
    } else {
        f64::INFINITY
    };
    McSe {
        predicted,
        mc: sd,
        mc_error: err,
        z: if z.is_finite() { z } else { 1e9 },
        bias: mean - truth,
        bias_error: sd / t.sqrt(),
        holds: z.abs() <= Z_FAIL,
    }
}

fn mc_rate(hits: usize, trials: usize, predicted: f64) -> McRate {
    let p = hits as f64 / trials as f64;
    McRate {
        predicted,
        mc: p,
        mc_error: (p * (1.0 - p) / trials as f64).sqrt(),
    }
}

fn verify_design(
    args: &DesignRequest,
    pb: &Problem,
    cfg: &DesignConfig,
    row: &DesignRow,
    stream: u64,
    trials: usize,
) -> DesignResult<DesignMc> {
    let sim = Sim {
        bias: pb.bias,
        sf: pb.sf_axial,
        seed: args.seed,
        cfg,
    };
    let angles = &row.angles_deg;
    let x: Vec<f64> = angles.iter().map(|a| a.to_radians().cos()).collect();
    let z: Vec<f64> = angles.iter().map(|a| a.to_radians().sin().abs()).collect();
    let (s2, c2) = match cfg.geometry {
        SensorGeometry::Orthogonal => (1.0, 0.0),
        SensorGeometry::Inclined { mount_deg } => mount_deg.to_radians().sin_cos(),
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(args.seed ^ (stream.wrapping_mul(0x9E37)));
    let (mut b, mut sfa, mut sfp) = (Vec::new(), Vec::new(), Vec::new());
    let mut curv_hits = 0;
    let mut ratio_hits = 0;
    for _ in 0..trials {
        // se check under Eq 4 (Sf₂ = Sf₁), no curvature.
        let (avg, amp) = sim.draw(&mut rng, angles, pb.sf_axial, 0.0);
        let fa = fit_line(&z, &amp)?;
        sfp.push(fa.params[1] / (cfg.field * s2.abs()));
        match cfg.geometry {
            SensorGeometry::Orthogonal => b.push(avg.iter().sum::<f64>() / avg.len() as f64),
            SensorGeometry::Inclined { .. } => {
                let fv = fit_line(&x, &avg)?;
                b.push(fv.params[0]);
                sfa.push(fv.params[1] / (cfg.field * c2));
            }
        }
        // Curvature power: δ cos²θm in the averages.
        if row.curvature_power_average.is_some() {
            let (avg, _) = sim.draw(&mut rng, angles, pb.sf_axial, args.curvature);
            let (_, pv) = design::quadratic_term_test(&x, &avg)
                .map_err(|e| DesignError::Runtime(e.to_string()))?;
            if pv < ALPHA {
                curv_hits += 1;
            }
        }
        // Eq 4 vs Eq 5: Sf₂ = ratio·Sf₁.
        if let SensorGeometry::Inclined { mount_deg } = cfg.geometry {
            let (avg, amp) = sim.draw(&mut rng, angles, args.sf_ratio * pb.sf_axial, 0.0);
            let (r, se, df) = ratio_of(&fit_line(&x, &avg)?, &fit_line(&z, &amp)?, mount_deg);
            // A zero estimated se (both lines fitted exactly after
            // rounding) rejects whenever R̂ ≠ 1.
            let reject = if se > 0.0 {
                ols::t_two_sided_p((r - 1.0) / se, df) < ALPHA
            } else {
                r != 1.0
            };
            if reject {
                ratio_hits += 1;
            }
        }
    }
    let p = &row.prediction;
    Ok(DesignMc {
        trials,
        se_bias: mc_se(&b, p.se_bias, pb.bias),
        se_sf_avg: p.se_sf_avg.map(|s| mc_se(&sfa, s, pb.sf_axial)),
        se_sf_amp: mc_se(&sfp, p.se_sf_amp, pb.sf_axial),
        curvature_average: row
            .curvature_power_average
            .map(|pw| mc_rate(curv_hits, trials, pw)),
        eq4_vs_eq5: row
            .eq4_vs_eq5_power
            .map(|pw| mc_rate(ratio_hits, trials, pw)),
    })
}

/// The frequency plan of an inclined sensor: the rates and repeats that reach the target
/// power with the D-optimal angle set, the power curve over repeats, and its check
/// (record or engine trials).
fn plan(
    args: &DesignRequest,
    pb: &Problem,
    cfg: &DesignConfig,
    mount_deg: f64,
    designs: &[DesignRow],
    verify: Option<VerifyMode>,
    trials: usize,
) -> DesignResult<PlanReport> {
    let cutoff_hz = plan_cutoff(args, mount_deg, pb.spin_hz)?;
    // The D-optimal design of the budget is the angle set used at each rate.
    let set = designs
        .iter()
        .find(|d| d.name.starts_with("D-optimal"))
        .ok_or_else(|| DesignError::Runtime("no D-optimal design".into()))?;
    let fcfg = FrequencyConfig {
        cutoff_hz,
        angles_deg: set.angles_deg.clone(),
        sf_axial: pb.sf_axial,
        alpha: ALPHA,
        power: TARGET_POWER,
        // At least 3 rates: the default analysis fits the delay (design::MIN_PLAN_RATES).
        rate_counts: (design::MIN_PLAN_RATES..=MAX_PLAN_RATES).collect(),
        range: (args.rate_lo, args.rate_hi),
        max_repeats: 20,
    };
    let PlanSearch {
        found,
        power_curve,
        rate_noise,
    } = search_plan(args, pb, cfg, &fcfg)?;
    let (mut mc_power, mut mc_size, mut engine) = (None, None, None);
    if let (Some(p), Some(VerifyMode::Engine), Some(m)) = (&found, verify, &pb.model) {
        engine = Some(engine::verify_plan(
            m,
            args,
            p,
            &fcfg.angles_deg,
            cutoff_hz,
            pb.spin_hz,
            trials,
        )?);
    }
    if let (Some(p), Some(VerifyMode::Record)) = (&found, verify) {
        let sim = Sim {
            bias: pb.bias,
            sf: pb.sf_axial,
            seed: args.seed,
            cfg,
        };
        let (power, size) = record_plan_check(&sim, mount_deg, p, &fcfg, trials)?;
        mc_power = Some(power);
        mc_size = Some(size);
    }
    Ok(PlanReport {
        cutoff_hz,
        angle_set: set.name.clone(),
        plan: found,
        power_curve,
        mc_power,
        mc_size,
        reference_hz: pb.spin_hz,
        rate_noise,
        engine,
        rate_range: [design::MIN_PLAN_RATES, MAX_PLAN_RATES],
        min_rates_reason: min_rates_reason(),
    })
}

/// What the plan's search finds: the plan (if any rates reach the power), the power of
/// its rates (or K = 3 geometric rates) over repeats, and the per-rate record noise.
struct PlanSearch {
    found: Option<FrequencyPlan>,
    power_curve: Vec<(usize, f64)>,
    rate_noise: Vec<RateNoise>,
}

/// Searches the plan of `fcfg` and computes its power curve over 1..=max repeats.
fn search_plan(
    args: &DesignRequest,
    pb: &Problem,
    cfg: &DesignConfig,
    fcfg: &FrequencyConfig,
) -> DesignResult<PlanSearch> {
    let cutoff_hz = fcfg.cutoff_hz;
    // With a scenario, the record σ depends on the spin rate (records of a
    // fixed number of cycles get shorter at higher rates): per-rate model.
    let mut rate_model = pb
        .model
        .as_ref()
        .map(|m| engine::RateModel::new(m, args, cutoff_hz, *cfg));
    let mut cfg_at = |f: f64| match rate_model.as_mut() {
        Some(rm) => rm.at(f),
        None => Ok(*cfg),
    };
    let found = design::frequency_plan_at(&mut cfg_at, fcfg).map_err(inp)?;
    let k = found.as_ref().map_or(3, |p| p.rates_hz.len());
    let rates = design::geometric_rates(cutoff_hz, k, fcfg.range);
    let mut power_curve = Vec::new();
    for rep in 1..=fcfg.max_repeats {
        power_curve.push((
            rep,
            design::plan_power_at(&mut cfg_at, fcfg, &rates, rep)
                .map_err(inp)?
                .power,
        ));
    }
    let rate_noise: Vec<RateNoise> = rate_model
        .map(|rm| rm.cache.into_values().collect())
        .unwrap_or_default();
    Ok(PlanSearch {
        found,
        power_curve,
        rate_noise,
    })
}

/// The roll-off cutoff of the plan: --cutoff-hz (> 0), else the cutoff whose ratio at the
/// reference rate equals the --mount-error-deg's, else 16 Hz.
fn plan_cutoff(args: &DesignRequest, mount_deg: f64, spin_hz: f64) -> DesignResult<f64> {
    Ok(match (args.cutoff_hz, args.mount_error_deg) {
        (Some(fc), _) => {
            if !(fc.is_finite() && fc > 0.0) {
                return Err(OptionError::is(Opt::CutoffHz, fc, "expected > 0").into());
            }
            fc
        }
        (None, Some(e)) => {
            design::cutoff_matching_mount_error(mount_deg, e, spin_hz).ok_or_else(|| {
                inp(format!(
                    "a mount error of {e}° at θ₂ = {mount_deg}° gives a ratio >= 1; \
                     no first-order roll-off reproduces it"
                ))
            })?
        }
        (None, None) => 16.0,
    })
}

/// Record trials of the plan `p`: the rejection rate of the χ² constancy test under the
/// roll-off truth (power) and under a constant ratio, the roll-off's at the mean rate
/// Σ fₖ / K (size).
fn record_plan_check(
    sim: &Sim<'_>,
    mount_deg: f64,
    p: &FrequencyPlan,
    fcfg: &FrequencyConfig,
    trials: usize,
) -> DesignResult<(McRate, McRate)> {
    // Roll-off truth, then a constant ratio (the ratio at the mean rate).
    let roll: Vec<f64> = p.ratio.clone();
    let mean_rate = p.rates_hz.iter().sum::<f64>() / p.rates_hz.len() as f64;
    let flat = vec![design::first_order_gain(mean_rate, fcfg.cutoff_hz); p.rates_hz.len()];
    let angles: Vec<f64> = (0..p.repeats)
        .flat_map(|_| fcfg.angles_deg.iter().copied())
        .collect();
    let hits_roll = plan_rejections(sim, mount_deg, p, &angles, &roll, trials, 101)?;
    let hits_flat = plan_rejections(sim, mount_deg, p, &angles, &flat, trials, 202)?;
    Ok((
        mc_rate(hits_roll, trials, p.power),
        mc_rate(hits_flat, trials, ALPHA),
    ))
}

/// Trials in which the χ² constancy test (estimated se's) rejects.
fn plan_rejections(
    sim: &Sim<'_>,
    mount_deg: f64,
    p: &FrequencyPlan,
    angles: &[f64],
    ratio: &[f64],
    trials: usize,
    stream: u64,
) -> DesignResult<usize> {
    let x: Vec<f64> = angles.iter().map(|a| a.to_radians().cos()).collect();
    let z: Vec<f64> = angles.iter().map(|a| a.to_radians().sin().abs()).collect();
    let crit = design::chi2_critical((p.rates_hz.len() - 1) as f64, ALPHA).map_err(inp)?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(sim.seed.wrapping_add(stream));
    let mut hits = 0;
    for _ in 0..trials {
        let mut rs = Vec::new();
        let mut ws = Vec::new();
        for &r in ratio {
            let (avg, amp) = sim.draw(&mut rng, angles, r * sim.sf, 0.0);
            let (rh, se, _) = ratio_of(&fit_line(&x, &avg)?, &fit_line(&z, &amp)?, mount_deg);
            rs.push(rh);
            ws.push(se);
        }
        if ws.contains(&0.0) {
            // Degenerate (an exact fit after rounding): Q is +∞ unless all R̂ agree.
            if rs.iter().any(|r| *r != rs[0]) {
                hits += 1;
            }
            continue;
        }
        let ws: Vec<f64> = ws.iter().map(|se| 1.0 / (se * se)).collect();
        let sw: f64 = ws.iter().sum();
        let rbar = ws.iter().zip(&rs).map(|(w, r)| w * r).sum::<f64>() / sw;
        let q: f64 = ws
            .iter()
            .zip(&rs)
            .map(|(w, r)| w * (r - rbar).powi(2))
            .sum();
        if q > crit {
            hits += 1;
        }
    }
    Ok(hits)
}
