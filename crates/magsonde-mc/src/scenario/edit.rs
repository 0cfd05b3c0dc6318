//! Typed edits of a validated scenario.
//!
//! A derived scenario (for example the scenario of one experiment design)
//! starts from a validated [`Scenario`] and sets its typed fields through
//! these setters instead of editing the raw mirror. Each setter validates the
//! new value with the simulator's constructors, as [`Scenario::from_raw`]
//! does (an invalid value is a [`ScenarioError`] naming the key a file would
//! use), recomputes what depends on it (the record's sample counts, the
//! warnings), and writes it into the resolved mirror as well, so that
//! [`Scenario::resolved`] still repeats the scenario exactly.

use magsonde_est::reduce::Quantity as RQ;
use magsonde_sim::filter::{Bandwidth, Discretization, InitialState};
use magsonde_sim::spec::RecordSpec;

use super::raw::{
    RawAnalysis, RawAngles, RawBandwidth, RawDiscretization, RawEstimator, RawFilterModel,
    RawInitial, RawSensorKind,
};
use super::{
    Analysis, Ctx, Scenario, ScenarioError, build_transfer, check_adaptive_quantities,
    check_angles, check_conf_level, check_estimator_name, check_inclined_mount, check_produces,
    check_records_per_angle, empty_estimators,
};
use crate::analysis::{Estimator, Model};

impl Scenario {
    /// A copy to edit with the setters: no sweep, and its errors name `label`
    /// (without the file's text, so without line numbers).
    pub fn derived(&self, label: &str) -> Scenario {
        let mut s = self.clone();
        s.file = label.to_owned();
        s.text = String::new();
        s.sweep = None;
        s.resolved.sweep = None;
        s
    }

    /// The error context of this scenario's messages.
    fn cx(&self) -> Ctx<'_> {
        Ctx {
            file: &self.file,
            text: &self.text,
        }
    }

    /// Sets the axial and transverse scale factors Sf₁, Sf₂ (Eq 5); the bias
    /// and its drift are kept.
    ///
    /// # Errors
    /// For a non-finite scale factor.
    pub fn set_scale_factors(&mut self, axial: f64, transverse: f64) -> Result<(), ScenarioError> {
        let t = &self.sensor.transfer;
        let transfer = build_transfer(
            &self.cx(),
            t.bias(),
            (axial, transverse),
            t.bias_drift_per_s(),
        )?;
        self.sensor.transfer = transfer;
        let s = &mut self.resolved.sensor;
        s.scale_factor = None;
        s.scale_factor_axial = Some(axial);
        s.scale_factor_transverse = Some(transverse);
        Ok(())
    }

    /// Sets the true (physical) mount angle θ₂ (degrees); the nominal one the
    /// calibration assumes is kept.
    ///
    /// # Errors
    /// For an angle outside [0°, 180°].
    pub fn set_true_mount_deg(&mut self, deg: f64) -> Result<(), ScenarioError> {
        let geometry = self.sensor.geometry.clone().with_true_mount_deg(deg);
        let geometry = self.cx().at("sensor.true_mount_deg", geometry)?;
        self.sensor.geometry = geometry;
        self.resolved.sensor.true_mount_deg = Some(deg);
        Ok(())
    }

    /// Sets a first-order roll-off at `cutoff_hz`, discretized as the
    /// scenario's filter is (its discretization, oversampling, settling and
    /// initial state are kept).
    ///
    /// # Errors
    /// For a cutoff that is not finite and > 0.
    pub fn set_first_order_filter(&mut self, cutoff_hz: f64) -> Result<(), ScenarioError> {
        let bandwidth = self.cx().at(
            "sensor.bandwidth.cutoff_hz",
            Bandwidth::first_order(cutoff_hz),
        )?;
        self.sensor.bandwidth = bandwidth;
        let bw = self
            .resolved
            .sensor
            .bandwidth
            .get_or_insert_with(Default::default);
        bw.model = RawFilterModel::FirstOrder;
        bw.cutoff_hz = Some(cutoff_hz);
        bw.damping = None;
        bw.order = None;
        Ok(())
    }

    /// Removes the roll-off: the `[sensor.bandwidth]` table's defaults (no
    /// filter, exact discretization, no oversampling, no settling time, a
    /// steady-state start).
    ///
    /// # Errors
    /// Only if the record rejects the defaults, which a validated record
    /// never does.
    pub fn remove_filter(&mut self) -> Result<(), ScenarioError> {
        let cx = self.cx();
        let rec = self.experiment.record.clone();
        let rec = cx.at("sensor.bandwidth.oversample", rec.with_oversampling(1))?;
        let rec = cx.at("sensor.bandwidth.settle_s", rec.with_settling_s(0.0))?;
        let rec = rec.with_initial_state(InitialState::SteadyState);
        self.sensor.bandwidth = Bandwidth::None;
        self.sensor.discretization = Discretization::Exact;
        self.set_record(rec);
        self.resolved.sensor.bandwidth = Some(RawBandwidth {
            model: RawFilterModel::None,
            discretization: Some(RawDiscretization::Exact),
            oversample: Some(1),
            initial: Some(RawInitial::SteadyState),
            settle_s: Some(0.0),
            ..Default::default()
        });
        Ok(())
    }

    /// Sets the angles θm (degrees) and the records at each.
    ///
    /// # Errors
    /// For an empty list, a non-finite angle or no records per angle.
    pub fn set_angles(
        &mut self,
        angles_deg: &[f64],
        records_per_angle: u32,
    ) -> Result<(), ScenarioError> {
        let cx = self.cx();
        check_angles(&cx, angles_deg)?;
        check_records_per_angle(&cx, records_per_angle)?;
        self.experiment.angles_deg = angles_deg.to_vec();
        self.experiment.records_per_angle = records_per_angle;
        let e = &mut self.resolved.experiment;
        e.angles_deg = Some(RawAngles::List(angles_deg.to_vec()));
        e.records_per_angle = Some(records_per_angle);
        Ok(())
    }

    /// Sets the spin rate (Hz); a record given in cycles gets its sample
    /// count at the new rate.
    ///
    /// # Errors
    /// For a rate that is not finite and > 0, or a record that becomes
    /// shorter than one sample or too long.
    pub fn set_spin_hz(&mut self, spin_hz: f64) -> Result<(), ScenarioError> {
        let rec = self
            .experiment
            .record
            .clone()
            .with_spin_hz(spin_hz)
            .map_err(|err| self.cx().err(super::record_key(&err), err.to_string()))?;
        self.set_record(rec);
        self.resolved.experiment.spin_hz = spin_hz;
        Ok(())
    }

    /// The record specification, with the warnings that follow from it.
    fn set_record(&mut self, record: RecordSpec) {
        self.warnings = record.warnings().iter().map(ToString::to_string).collect();
        self.experiment.record = record;
    }

    /// A fixed run: `trials` trials from `seed`, no per-trial output and no
    /// adaptive stopping.
    ///
    /// # Errors
    /// For no trials.
    pub fn set_fixed_run(&mut self, trials: u64, seed: u64) -> Result<(), ScenarioError> {
        self.override_monte_carlo(Some(trials), Some(seed))?;
        self.monte_carlo.per_trial_output = false;
        self.monte_carlo.adaptive = None;
        let mc = self
            .resolved
            .monte_carlo
            .get_or_insert_with(Default::default);
        mc.per_trial_output = Some(false);
        mc.adaptive = None;
        Ok(())
    }

    /// Sets the estimators: each with a valid, unique name, a reduction that
    /// produces a level and one that produces an amplitude, a usable mount
    /// angle for an inclined model and a confidence level in (0, 1); the
    /// quantities the adaptive rule watches must remain. The outlier policy
    /// is taken as given.
    ///
    /// # Errors
    /// For an empty list or an estimator that breaks one of these rules.
    pub fn set_estimators(&mut self, estimators: Vec<Estimator>) -> Result<(), ScenarioError> {
        let cx = self.cx();
        if estimators.is_empty() {
            return Err(empty_estimators(&cx));
        }
        for (i, e) in estimators.iter().enumerate() {
            check_estimator(&cx, (i, e), &estimators[..i])?;
        }
        let analysis = Analysis { estimators };
        check_adaptive_quantities(&cx, &self.monte_carlo, &analysis)?;
        let raw = analysis.estimators.iter().map(raw_estimator).collect();
        self.analysis = analysis;
        self.resolved.analysis = Some(RawAnalysis {
            estimator: Some(raw),
        });
        Ok(())
    }
}

/// Estimator `i` (after the `earlier` ones) against the rules of
/// [`Scenario::set_estimators`].
fn check_estimator(
    cx: &Ctx<'_>,
    (i, e): (usize, &Estimator),
    earlier: &[Estimator],
) -> Result<(), ScenarioError> {
    let k = |f: &str| format!("analysis.estimator.{i}.{f}");
    check_estimator_name(cx, &k("name"), &e.name, earlier)?;
    if let Model::Inclined { mount_deg } = e.model {
        check_inclined_mount(cx, &k("mount_deg"), mount_deg)?;
    }
    check_produces(cx, &k("level"), (e.level.name(), e.level), RQ::Level)?;
    check_produces(
        cx,
        &k("amplitude"),
        (e.amplitude.name(), e.amplitude),
        RQ::Amplitude,
    )?;
    check_conf_level(cx, &k("conf_level"), e.conf_level)
}

/// The resolved mirror of an estimator (every key given).
fn raw_estimator(e: &Estimator) -> RawEstimator {
    let (sensor, mount_deg) = match e.model {
        Model::Orthogonal => (RawSensorKind::Orthogonal, None),
        Model::Inclined { mount_deg } => (RawSensorKind::Inclined, Some(mount_deg)),
    };
    RawEstimator {
        name: Some(e.name.clone()),
        sensor: Some(sensor),
        mount_deg,
        level: Some(e.level.name().to_owned()),
        amplitude: Some(e.amplitude.name().to_owned()),
        outliers: Some(e.outliers.to_string()),
        conf_level: Some(e.conf_level),
        joint: Some(e.joint),
    }
}
