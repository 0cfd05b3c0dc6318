//! The `[analysis]` table: which estimators run on every simulated experiment,
//! the quantities each one yields, and their truths.
//!
//! An [`Estimator`] is a reduction pair (level and amplitude of each record), a
//! calibration model (orthogonal Eq 3 or inclined Eq 4/5 of ARL-MR-524) and an
//! outlier policy. All estimators of a scenario see the same simulated records
//! in every trial, so their differences are not Monte Carlo noise.
//!
//! # Quantities and their truths
//!
//! | quantity | estimate | truth θ |
//! |---|---|---|
//! | `bias` | b̂ (intercept of the average line; mean of the averages for an orthogonal sensor) | `sensor.bias` b |
//! | `sf_average` | Sf_avg = s_avg/(\|M\| cos θ₂) (inclined only) | Sf₁ = `scale_factor_axial` |
//! | `sf_amplitude` | Sf_amp = s_amp/(\|M\| sin θ₂) | Sf₂ = `scale_factor_transverse` |
//! | `ratio` | R = Sf_amp/\|Sf_avg\| (inclined only) | Sf₂/\|Sf₁\| |
//! | `common_sf` | Eq 4 common Sf (`joint = true`) | Sf₁ if Sf₁ = Sf₂, else none |
//! | `joint_sf` | Sf of the joint (b, Sf, θ₂) fit (`joint = true`) | Sf₁ if Sf₁ = Sf₂, else none |
//! | `joint_mount_deg` | θ₂ of the joint fit (`joint = true`) | `true_mount_deg` if Sf₁ = Sf₂, else none |
//!
//! The truth is always the *sensor's parameter*, what a calibration is meant to
//! find — not what the estimator converges to. The two differ by design where
//! the physics intervenes: under a roll-off the amplitude of the spin-frequency
//! sinusoid is multiplied by the filter gain |H(f_spin)|, so Sf_amp converges to
//! |H| Sf₂ and R to |H| Sf₂/|Sf₁| (the DC gain of the filters is 1); with noise,
//! (max − min)/2 is biased upwards (see `docs/montecarlo.md`). The bias column
//! of the summary is then exactly the effect under study, and the engine also
//! reports |H(f_spin)| for every sweep point so that the two can be compared.
//! With a misaligned sensor (`true_mount_deg` ≠ `mount_deg`), a tilt or a bias
//! drift, the estimates are biased against these truths for the same reason.
//!
//! Every quantity also carries the estimator's own confidence interval at
//! `conf_level`, and the summary reports its coverage of θ.
//!
//! # References
//!
//! - A. A. Thompson (2002), *A Procedure for Calibrating Magnetic Sensors*,
//!   ARL-MR-524 (Eq 3–5, §4).

use magsonde_est::calib::{self, CalRecord, Calibration, CalibrationConfig, SensorGeometry};
use magsonde_est::ols::{ExactFit, FitConfig};
use magsonde_est::outliers::OutlierPolicy;
use magsonde_est::reduce::{Reduction, ReductionConfig};
use magsonde_sim::spec::SensorModel;
use serde::{Deserialize, Serialize};

use crate::stats::Interval;

/// A quantity an estimator yields. It serializes (and parses back) as its
/// [`name`](Quantity::name); an unknown name does not parse.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Bias b.
    Bias,
    /// Average-based scale factor (inclined only).
    SfAverage,
    /// Amplitude-based scale factor.
    SfAmplitude,
    /// Sf_amp / |Sf_avg| (inclined only).
    Ratio,
    /// Eq 4 common scale factor (inclined, `joint = true`).
    CommonSf,
    /// Scale factor of the joint (b, Sf, θ₂) fit (inclined, `joint = true`).
    JointSf,
    /// Mount angle of the joint fit, degrees (inclined, `joint = true`).
    JointMountDeg,
}

impl Quantity {
    /// Every quantity, in output order.
    pub const ALL: [Quantity; 7] = [
        Quantity::Bias,
        Quantity::SfAverage,
        Quantity::SfAmplitude,
        Quantity::Ratio,
        Quantity::CommonSf,
        Quantity::JointSf,
        Quantity::JointMountDeg,
    ];

    /// The name used in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Bias => "bias",
            Quantity::SfAverage => "sf_average",
            Quantity::SfAmplitude => "sf_amplitude",
            Quantity::Ratio => "ratio",
            Quantity::CommonSf => "common_sf",
            Quantity::JointSf => "joint_sf",
            Quantity::JointMountDeg => "joint_mount_deg",
        }
    }

    /// The quantity whose [`name`](Quantity::name) is `name`, if any (for
    /// parsing names read from a file or a scenario).
    pub fn from_name(name: &str) -> Option<Quantity> {
        Quantity::ALL.into_iter().find(|q| q.name() == name)
    }

    /// The truth θ of this quantity for a sensor (see the [module docs](self));
    /// `None` where the quantity has no true value (a common Sf of a sensor
    /// with Sf₁ ≠ Sf₂).
    pub fn truth(self, sensor: &SensorModel) -> Option<f64> {
        let tr = &sensor.transfer;
        let (sf1, sf2) = (tr.sf_axial(), tr.sf_transverse());
        let common = (sf1 == sf2).then_some(sf1);
        match self {
            Quantity::Bias => Some(tr.bias()),
            Quantity::SfAverage => Some(sf1),
            Quantity::SfAmplitude => Some(sf2),
            Quantity::Ratio => (sf1 != 0.0).then(|| sf2 / sf1.abs()),
            Quantity::CommonSf | Quantity::JointSf => common,
            Quantity::JointMountDeg => common.map(|_| sensor.geometry.mount_true_deg()),
        }
    }
}

impl std::fmt::Display for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// The calibration model of an estimator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Model {
    /// Eq 3: orthogonal sensor.
    Orthogonal,
    /// Eq 4/5: inclined sensor at `mount_deg`.
    Inclined {
        /// Assumed mount angle θ₂ (degrees).
        mount_deg: f64,
    },
}

/// One validated estimator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimator {
    /// Unique name.
    pub name: String,
    /// Calibration model.
    pub model: Model,
    /// Level reduction.
    pub level: Reduction,
    /// Amplitude reduction.
    pub amplitude: Reduction,
    /// Outlier policy of both lines (serialized in its text form, e.g. `huber:1.345`).
    #[serde(serialize_with = "as_text")]
    pub outliers: OutlierPolicy,
    /// Confidence level of the intervals.
    pub conf_level: f64,
    /// Report the joint fits.
    pub joint: bool,
}

fn as_text<S: serde::Serializer>(p: &OutlierPolicy, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(p)
}

/// One quantity's estimate and interval in one trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct QuantityEstimate {
    /// Point estimate.
    pub value: f64,
    /// The estimator's confidence interval.
    pub interval: Interval,
}

impl Estimator {
    /// The quantities this estimator yields, in output order.
    pub fn quantities(&self) -> Vec<Quantity> {
        Quantity::ALL
            .into_iter()
            .filter(|q| match (self.model, q) {
                (_, Quantity::Bias | Quantity::SfAmplitude) => true,
                (Model::Orthogonal, _) => false,
                (Model::Inclined { .. }, Quantity::SfAverage | Quantity::Ratio) => true,
                (Model::Inclined { .. }, _) => self.joint,
            })
            .collect()
    }

    /// The reduction settings for records spinning at `spin_hz` (no standard
    /// errors: the calibration uses the scatter about the lines).
    pub fn reduction_config(&self, spin_hz: f64) -> ReductionConfig {
        ReductionConfig {
            level: self.level,
            amplitude: self.amplitude,
            std_errors: false,
            ..ReductionConfig::new(spin_hz)
        }
    }

    /// The calibration settings for a field of magnitude `field`. Exact fits
    /// (noise-free simulations) give zero-variance estimates
    /// ([`ExactFit::ZeroVariance`]) instead of an error.
    pub fn calibration_config(&self, field: f64) -> CalibrationConfig {
        CalibrationConfig {
            field,
            geometry: match self.model {
                Model::Orthogonal => SensorGeometry::Orthogonal,
                Model::Inclined { mount_deg } => SensorGeometry::Inclined { mount_deg },
            },
            fit: FitConfig {
                conf_level: self.conf_level,
                exact_fit: ExactFit::ZeroVariance,
                ..FitConfig::default()
            },
            average_outliers: self.outliers.clone(),
            amplitude_outliers: self.outliers.clone(),
        }
    }

    /// Calibrate reduced records.
    ///
    /// # Errors
    /// As [`calib::calibrate`].
    pub fn calibrate(
        &self,
        records: &[CalRecord],
        cfg: &CalibrationConfig,
    ) -> Result<Calibration, calib::CalibError> {
        calib::calibrate(records, cfg)
    }
}

/// The estimate of `quantity` in a calibration, `None` if the calibration does
/// not have it (e.g. a joint fit that was left out).
pub fn extract(cal: &Calibration, quantity: Quantity) -> Option<QuantityEstimate> {
    let e = match quantity {
        Quantity::Bias => Some(cal.bias),
        Quantity::SfAverage => cal.sf_average,
        Quantity::SfAmplitude => Some(cal.sf_amplitude),
        Quantity::Ratio => cal.ratio.map(|r| r.ratio),
        Quantity::CommonSf => cal.common_scale.as_ref().map(|c| c.scale_factor),
        Quantity::JointSf => cal.joint_mount.as_ref().map(|j| j.scale_factor),
        Quantity::JointMountDeg => cal.joint_mount.as_ref().map(|j| j.mount_deg),
    }?;
    Some(QuantityEstimate {
        value: e.value,
        interval: Interval::new(e.ci_low, e.ci_high),
    })
}

/// The default estimator: the report's mean + (max − min)/2, no outlier
/// removal, 95 % intervals, the model from the nominal mount angle.
pub fn report_estimator(mount_deg: f64) -> Estimator {
    Estimator {
        name: "report".into(),
        model: default_model(mount_deg),
        level: Reduction::Mean,
        amplitude: Reduction::PeakToPeak,
        outliers: OutlierPolicy::None,
        conf_level: 0.95,
        joint: false,
    }
}

/// Orthogonal for a nominal mount of exactly 90°, inclined otherwise.
pub fn default_model(mount_deg: f64) -> Model {
    if mount_deg == 90.0 {
        Model::Orthogonal
    } else {
        Model::Inclined { mount_deg }
    }
}
