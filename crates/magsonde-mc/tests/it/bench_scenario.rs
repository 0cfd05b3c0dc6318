//! `scenarios/bench/report-mc.toml` is the reference workload of issue 8,
//! item by item: every resolved value, the filter recursion and its start
//! (checked against the recursion of the issue written out here), no noise
//! drawn for warm-up samples, and the constants of the hand-written
//! reference loop (`magsonde_mc::bench`).

use magsonde_est::outliers::OutlierPolicy;
use magsonde_est::reduce::{CycleWindow, Reduction};
use magsonde_mc::analysis::{Model, Quantity};
use magsonde_mc::bench::ReferenceWorkload;
use magsonde_mc::scenario::Scenario;
use magsonde_sim::{
    Bandwidth, Discretization, InitialState, Noise, NoisePlacement, RecordKey, RollPhase, Rounding,
    Simulator, WhiteNoise,
};

const TEXT: &str = include_str!("../../../../scenarios/bench/report-mc.toml");

mod tol {
    /// The simulator's recursion vs the one written here (same operations
    /// up to the phasor's few-ulp error).
    pub const RECURSION_ABS: f64 = 1e-9;
}

fn scenario() -> Scenario {
    Scenario::parse("scenarios/bench/report-mc.toml", TEXT).expect("report-mc parses")
}

#[test]
fn resolved_values_are_the_specification() {
    let sc = scenario();
    let r = ReferenceWorkload::report_mc();
    let s = &sc.sensor;
    assert_eq!(s.transfer.bias(), 88.77);
    assert_eq!(
        (s.transfer.sf_axial(), s.transfer.sf_transverse()),
        (82.0, 82.0)
    );
    assert_eq!(
        (s.geometry.mount_nominal_deg(), s.geometry.mount_true_deg()),
        (75.0, 75.0)
    );
    assert_eq!(s.geometry.tilt_deg(), 0.0);
    assert_eq!(s.transfer.bias_drift_per_s(), 0.0);
    assert_eq!(s.bandwidth, Bandwidth::FirstOrder { fc_hz: 16.0 });
    assert_eq!(s.discretization, Discretization::MatchedFirstOrder);
    assert_eq!(s.noise.white(), WhiteNoise::Sigma(0.5));
    assert_eq!(s.noise.placement(), NoisePlacement::AfterFilter);
    assert_eq!(s.noise.bias_random_walk(), 0.0);
    let adc = s.adc.as_ref().expect("an ADC");
    assert_eq!((adc.lsb(), adc.origin(), adc.offset()), (1.0, 0.0, 0.0));
    assert_eq!(adc.code_range(), (0.0, 255.0));
    assert_eq!(adc.rounding(), Rounding::Nearest);

    let e = &sc.experiment;
    let rec = &e.record;
    assert_eq!(rec.field_magnitude(), 0.46);
    assert_eq!(e.angles_deg, r.angles_deg);
    assert_eq!(e.record_angles(), r.angles_deg, "one record per angle");
    assert_eq!(
        (rec.spin_hz(), rec.spin_rate_change_hz_per_s()),
        (10.0, 0.0)
    );
    assert_eq!((rec.fs_hz(), rec.oversampling()), (1000.0, 1));
    assert_eq!((rec.warmup_samples(), rec.settling_s()), (500, 0.0));
    assert_eq!((rec.discarded_samples(), rec.kept_samples()), (500, 1000));
    assert_eq!(rec.roll_phase(), RollPhase::Random);
    assert_eq!(rec.initial_state(), InitialState::SteadyState);
    assert_eq!((rec.jitter_s(), e.angle_offset_deg), (0.0, 0.0));

    let [est] = sc.analysis.estimators.as_slice() else {
        panic!("one estimator");
    };
    assert_eq!(est.model, Model::Inclined { mount_deg: 75.0 });
    assert_eq!(
        (est.level, est.amplitude),
        (Reduction::Mean, Reduction::PeakToPeak)
    );
    assert_eq!(est.outliers, OutlierPolicy::None);
    assert!(!est.joint);
    assert!(est.quantities().contains(&Quantity::Ratio));
    // "The mean over the kept samples": the whole-cycle window of 1000
    // samples of 100 per cycle is every sample with weight 1.
    let w = CycleWindow::new(1000, 1000.0, 10.0).unwrap();
    assert_eq!(
        (w.end(), w.fractional_weight(), w.sum_weights()),
        (1000, 0.0, 1000.0)
    );
    assert_eq!(sc.monte_carlo.trials, 200_000);

    // The hand loop's constants are the scenario's.
    assert_eq!(
        (r.field, r.mount_deg, r.scale_factor, r.bias),
        (0.46, 75.0, 82.0, 88.77)
    );
    assert_eq!(
        (r.spin_hz, r.fs_hz, r.cutoff_hz, r.sigma),
        (10.0, 1000.0, 16.0, 0.5)
    );
    assert_eq!((r.warmup, r.kept, r.codes), (500, 1000, (0.0, 255.0)));
}

#[test]
fn filter_is_the_matched_recursion_started_at_the_dc_level() {
    let sc = scenario();
    let quiet = sc.sensor.clone().with_noise(Noise::none()).with_adc(None);
    let sim = Simulator::new(quiet, sc.experiment.record.clone()).unwrap();
    let a = (-std::f64::consts::TAU * 16.0 / 1000.0f64).exp();
    let k = 82.0 * 0.46;
    let th2 = 75f64.to_radians();
    for (r, &angle) in sc.experiment.angles_deg.iter().enumerate() {
        let key = RecordKey::new(1, 0, 0, r as u64);
        let mut kept = Vec::new();
        let summary = sim
            .stream(angle, &mut key.rng(), |s| kept.push(s.filtered))
            .unwrap();
        let phi0 = summary.roll_phase_rad;
        let m = angle.to_radians();
        let dc = 88.77 + k * th2.cos() * m.cos();
        let x = |n: i64| {
            dc + k
                * th2.sin()
                * m.sin()
                * (phi0 + std::f64::consts::TAU * 10.0 * n as f64 / 1000.0).sin()
        };
        let mut y = dc; // y[−W−1]: the record's DC value
        let mut expect = Vec::new();
        for n in -500..1000i64 {
            y = a * y + (1.0 - a) * x(n);
            if n >= 0 {
                expect.push(y);
            }
        }
        for (i, (g, w)) in kept.iter().zip(&expect).enumerate() {
            assert!(
                (g - w).abs() < tol::RECURSION_ABS,
                "angle {angle}, sample {i}: {g} vs {w}"
            );
        }
    }
}

#[test]
fn no_noise_is_drawn_for_warm_up_samples() {
    // The after-filter deviates of the kept samples are the same whatever
    // the warm-up length: none are drawn before the first kept sample.
    let sc = scenario();
    let deviates = |warmup: usize| {
        let spec = sc
            .experiment
            .record
            .clone()
            .with_warmup_samples(warmup)
            .unwrap();
        let sim = Simulator::new(sc.sensor.clone().with_adc(None), spec).unwrap();
        let mut z = Vec::new();
        sim.stream(238.8, &mut RecordKey::new(3, 0, 7, 2).rng(), |s| {
            z.push(s.noisy - s.filtered)
        })
        .unwrap();
        z
    };
    let (a, b) = (deviates(500), deviates(0));
    assert_eq!(a.len(), 1000);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-9, "{x} vs {y}");
    }
}
