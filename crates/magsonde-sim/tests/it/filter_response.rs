//! Stage 3: the simulated steady-state gain and phase at f_spin equal the
//! discrete filter's own H(e^{jωT}) (with k-times oversampling and decimation)
//! to `tol::RESPONSE`; H itself is checked against closed forms; DC passes
//! unchanged; the documented distances from the analog response hold.

use std::f64::consts::{PI, TAU};

use crate::common::tol;
use magsonde_sim::{
    Bandwidth, DiscreteFilter, Discretization, InitialState, RecordKey, RecordLength, RecordSpec,
    RollPhase, Simulator,
};

fn all_bandwidths(fc: f64) -> Vec<Bandwidth> {
    let mut v = vec![
        Bandwidth::first_order(fc).unwrap(),
        Bandwidth::second_order(fc, 0.3).unwrap(),
        Bandwidth::second_order(fc, 1.5).unwrap(),
    ];
    v.extend((1..=8).map(|n| Bandwidth::butterworth(n, fc).unwrap()));
    v
}

fn discretizations(bw: &Bandwidth) -> Vec<Discretization> {
    let mut d = vec![
        Discretization::Exact,
        Discretization::Bilinear,
        Discretization::Analog,
    ];
    if bw.order() == 1 {
        d.push(Discretization::MatchedFirstOrder);
    }
    d
}

/// Simulates a noise-free record after a settling time long enough for the
/// slowest transient (Butterworth 8: decay rate sin(π/16)·2πfc ≈ 1.23·fc s⁻¹) to
/// fall below 1e-16 (≥ 37 time constants), and compares every kept
/// sample with `H(1)·dc + |H|·A·sin(θs + arg H)`.
#[test]
fn simulated_gain_and_phase_match_discrete_transfer_function() {
    let phi0 = 0.7;
    let angle = 238.8;
    for k in [1u32, 4] {
        for fc in [16.0, 5.0, 150.0] {
            for bw in all_bandwidths(fc) {
                for disc in discretizations(&bw) {
                    let sensor = crate::common::sensor75().with_bandwidth(bw, disc);
                    let spec = RecordSpec::new(0.46, 10.0, 1000.0, RecordLength::Samples(400))
                        .and_then(|s| s.with_oversampling(k))
                        .and_then(|s| s.with_settling_s(40.0 / (1.2 * fc)))
                        .and_then(|s| s.with_roll_phase(RollPhase::FixedRad(phi0)))
                        .unwrap();
                    let sim = Simulator::new(sensor, spec).unwrap();
                    let h = sim.spin_response();
                    let h_direct = DiscreteFilter::design(&bw, disc, 1000.0 * f64::from(k))
                        .unwrap()
                        .response(10.0);
                    assert_eq!(h, h_direct);
                    let rec = sim
                        .simulate_record(angle, &mut RecordKey::default().rng())
                        .unwrap();
                    let dc = rec.true_dc;
                    let thm = f64::to_radians(angle);
                    // Signed amplitude of sin θs (no tilt, no phase offset).
                    let a = 82.0 * 0.46 * 75f64.to_radians().sin() * thm.sin();
                    let dc_gain = sim.filter().dc_gain();
                    let mut worst = 0.0f64;
                    for (i, y) in rec.filtered.iter().enumerate() {
                        let th = phi0 + TAU * 10.0 * i as f64 / 1000.0;
                        let want = dc_gain * dc + a * h.gain * (th + h.phase_rad).sin();
                        worst = worst.max((y - want).abs());
                    }
                    assert!(
                        worst <= tol::RESPONSE * a.abs(),
                        "{bw:?} {disc:?} k = {k}: max deviation {worst:e} (|H| = {}, arg H = {})",
                        h.gain,
                        h.phase_rad
                    );
                }
            }
        }
    }
}

/// Every filter has unit DC gain, and a DC input passes unchanged from the first
/// sample when the filter starts in steady state (and from rest after settling).
#[test]
fn dc_passes_every_filter_unchanged() {
    for k in [1u32, 3] {
        for bw in all_bandwidths(16.0) {
            for disc in discretizations(&bw) {
                let f = DiscreteFilter::design(&bw, disc, 1000.0 * f64::from(k)).unwrap();
                assert!(
                    (f.dc_gain() - 1.0).abs() < tol::DC_PASS_REL,
                    "{bw:?} {disc:?}"
                );
                assert!((f.response(0.0).gain - 1.0).abs() < tol::DC_PASS_REL);
                // θm = 0: the transverse term vanishes exactly, the input is a constant.
                let sensor = crate::common::sensor75().with_bandwidth(bw, disc);
                for init in [InitialState::SteadyState, InitialState::Rest] {
                    let settle = if init == InitialState::Rest { 4.0 } else { 0.0 };
                    let spec = crate::common::spec(500)
                        .with_oversampling(k)
                        .and_then(|s| s.with_settling_s(settle))
                        .unwrap()
                        .with_initial_state(init);
                    let sim = Simulator::new(sensor.clone(), spec).unwrap();
                    let rec = sim
                        .simulate_record(0.0, &mut RecordKey::default().rng())
                        .unwrap();
                    let dc = rec.true_dc;
                    assert!((rec.ideal[0] - dc).abs() < 1e-13 * dc);
                    for y in &rec.filtered {
                        assert!(
                            (y - dc).abs() <= tol::DC_PASS_REL * dc,
                            "{bw:?} {disc:?} {init:?}: {y} vs {dc}"
                        );
                    }
                }
            }
        }
    }
}

/// State-space responses against closed forms (first order) and, for the
/// bilinear transform, against the analog prototype at the warped frequency
/// Ω = ωc tan(ωT/2)/tan(ωcT/2), for every order.
#[test]
fn discrete_response_matches_closed_forms() {
    let fs = 1000.0;
    let t = 1.0 / fs;
    let fc = 16.0;
    let wc = TAU * fc;
    let a = (-wc * t).exp();
    for f in [0.5, 3.0, 10.0, 16.0, 77.0, 300.0, 499.0] {
        let th = TAU * f * t;
        // z⁻¹ = e^{−jθ}
        let (zr, zi) = (th.cos(), -th.sin());
        // (1 − a)/(1 − a z⁻¹)
        let den = (1.0 - a * zr, -a * zi);
        let d2 = den.0 * den.0 + den.1 * den.1;
        let matched = ((1.0 - a) * den.0 / d2, -(1.0 - a) * den.1 / d2);
        // ZOH: matched · z⁻¹
        let zoh = (
            matched.0 * zr - matched.1 * zi,
            matched.0 * zi + matched.1 * zr,
        );
        for (disc, want) in [
            (Discretization::Exact, zoh),
            (Discretization::MatchedFirstOrder, matched),
        ] {
            let h = DiscreteFilter::design(&Bandwidth::first_order(fc).unwrap(), disc, fs)
                .unwrap()
                .response(f);
            assert!(
                (h.re - want.0).abs() < tol::TF_REL && (h.im - want.1).abs() < tol::TF_REL,
                "{disc:?} f = {f}"
            );
        }
        let omega = wc * (PI * f * t).tan() / (PI * fc * t).tan();
        for bw in all_bandwidths(fc) {
            let h = DiscreteFilter::design(&bw, Discretization::Bilinear, fs)
                .unwrap()
                .response(f);
            let ha = bw.analog_response(omega / TAU);
            let err = ((h.re - ha.re).powi(2) + (h.im - ha.im).powi(2)).sqrt();
            assert!(err < tol::TF_REL, "{bw:?} f = {f}: {err:e}");
        }
    }
}

/// Butterworth analog magnitude is 1/sqrt(1 + (f/fc)^(2n)) — checks the section
/// dampings ζk = sin((2k − 1)π/(2n)).
#[test]
fn butterworth_analog_magnitude() {
    for n in 1..=8u8 {
        let bw = Bandwidth::butterworth(n, 16.0).unwrap();
        for f in [1.0, 10.0, 16.0, 40.0, 200.0] {
            let want = 1.0 / (1.0 + (f / 16.0f64).powi(2 * i32::from(n))).sqrt();
            assert!(
                (bw.analog_response(f).gain - want).abs() < tol::TF_REL,
                "n = {n}, f = {f}"
            );
        }
        assert!((bw.analog_response(16.0).gain - 0.5f64.sqrt()).abs() < tol::TF_REL);
    }
}

/// The numbers quoted in `filter` module docs and docs/model.md (computed
/// independently with Python `cmath` from the closed forms).
#[test]
fn documented_distance_from_analog() {
    let bw = Bandwidth::first_order(16.0).unwrap();
    let analog = bw.analog_response(10.0);
    assert!((analog.gain / 0.847_998_304_005_087_9 - 1.0).abs() < 1e-12);
    assert!((analog.phase_rad.to_degrees() + 32.005_383_208_083_494).abs() < 1e-9);
    let cases = [
        (
            Discretization::Exact,
            1u32,
            0.848_137_739_716_252_1,
            -33.835_539_401_708_765,
        ),
        (
            Discretization::Bilinear,
            1,
            0.848_120_617_721_511_9,
            -31.992_157_985_161_718,
        ),
        (
            Discretization::MatchedFirstOrder,
            1,
            0.848_137_739_716_252_2,
            -30.235_539_401_708_767,
        ),
    ];
    for (disc, k, gain, phase_deg) in cases {
        let h = DiscreteFilter::design(&bw, disc, 1000.0 * f64::from(k))
            .unwrap()
            .response(10.0);
        assert!((h.gain / gain - 1.0).abs() < 1e-12, "{disc:?}");
        assert!(
            (h.phase_rad.to_degrees() - phase_deg).abs() < 1e-9,
            "{disc:?}"
        );
    }
    // Oversampled ZOH: relative gain error and phase error vs analog.
    for (k, rel, dphi) in [
        (4u32, 1.028_058_721e-5, -0.451_884_943_5),
        (10, 1.644_927_649e-6, -0.180_301_592_6),
    ] {
        let h = DiscreteFilter::design(&bw, Discretization::Exact, 1000.0 * f64::from(k))
            .unwrap()
            .response(10.0);
        assert!(
            ((h.gain / analog.gain - 1.0) / rel - 1.0).abs() < tol::DOC_REL,
            "k = {k}"
        );
        assert!(
            (((h.phase_rad - analog.phase_rad).to_degrees()) / dphi - 1.0).abs() < tol::DOC_REL,
            "k = {k}"
        );
    }
}
