//! Property tests of mathematical invariants.

use magsonde_sim::{
    Adc, Bandwidth, DiscreteFilter, Discretization, Geometry, RecordKey, RecordSpec, RollPhase,
    Rounding, SensorModel, Simulator, Transfer,
};
use proptest::prelude::*;

fn filtered(bias: f64, sf: f64, sf_t: f64, angle: f64, phi0: f64, bw: Bandwidth) -> Vec<f64> {
    let sensor = SensorModel::ideal(
        Geometry::new(75.0).unwrap().with_tilt_deg(5.0).unwrap(),
        Transfer::with_scale_factors(bias, sf, sf_t)
            .unwrap()
            .with_bias_drift(0.3 * bias)
            .unwrap(),
    )
    .with_bandwidth(bw, Discretization::Exact);
    let spec = crate::common::spec(200)
        .with_oversampling(2)
        .and_then(|s| s.with_roll_phase(RollPhase::FixedRad(phi0)))
        .and_then(|s| s.with_warmup_samples(50))
        .unwrap();
    let sim = Simulator::new(sensor, spec).unwrap();
    sim.simulate_record(angle, &mut RecordKey::default().rng())
        .unwrap()
        .output
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Noise-free, the whole chain (including the filter and its steady-state
    /// start) is linear in (b, Sf_axial, Sf_trans): superposition and scaling.
    #[test]
    fn output_is_linear_in_bias_and_scale_factors(
        b1 in -100.0..100.0f64, b2 in -100.0..100.0f64,
        s1 in -100.0..100.0f64, s2 in -100.0..100.0f64,
        t1 in -100.0..100.0f64, t2 in -100.0..100.0f64,
        alpha in -3.0..3.0f64, angle in -360.0..360.0f64, phi0 in 0.0..std::f64::consts::TAU,
        order in 1u8..=4,
    ) {
        let bw = Bandwidth::butterworth(order, 16.0).unwrap();
        let y1 = filtered(b1, s1, t1, angle, phi0, bw);
        let y2 = filtered(b2, s2, t2, angle, phi0, bw);
        let y12 = filtered(b1 + b2, s1 + s2, t1 + t2, angle, phi0, bw);
        let ya = filtered(alpha * b1, alpha * s1, alpha * t1, angle, phi0, bw);
        let scale = 1.0 + b1.abs() + b2.abs() + s1.abs() + s2.abs() + t1.abs() + t2.abs();
        for i in 0..y1.len() {
            prop_assert!((y12[i] - y1[i] - y2[i]).abs() <= 1e-11 * scale);
            prop_assert!((ya[i] - alpha * y1[i]).abs() <= 1e-11 * scale);
        }
    }

    /// A DC-unity low-pass without resonance never amplifies: |H| ≤ 1 for the
    /// analog first-order and Butterworth responses, their bilinear images, and
    /// the ZOH/matched first-order recursions; |H| decreases with frequency
    /// for the analog prototypes.
    #[test]
    fn lowpass_gain_is_at_most_one(
        fc in 0.1..400.0f64, f in 0.0..499.0f64, order in 1u8..=8, k in 1u32..=4,
    ) {
        let fs = 1000.0 * f64::from(k);
        for bw in [Bandwidth::first_order(fc).unwrap(), Bandwidth::butterworth(order, fc).unwrap()] {
            let a = bw.analog_response(f).gain;
            prop_assert!(a <= 1.0 + 1e-12);
            prop_assert!(bw.analog_response(f * 1.1 + 0.1).gain <= a + 1e-12);
            if fc < fs / 2.0 {
                let h = DiscreteFilter::design(&bw, Discretization::Bilinear, fs).unwrap().response(f);
                prop_assert!(h.gain <= 1.0 + 1e-9);
            }
        }
        let first = Bandwidth::first_order(fc).unwrap();
        for d in [Discretization::Exact, Discretization::MatchedFirstOrder] {
            let h = DiscreteFilter::design(&first, d, fs).unwrap().response(f);
            prop_assert!(h.gain <= 1.0 + 1e-12);
        }
    }

    /// Rounding modes agree with the standard library's round/round_ties_even/
    /// floor/trunc for any finite value.
    #[test]
    fn rounding_matches_std(x in prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO, y in -1e6..1e6f64) {
        for v in [x, y, y.trunc() + 0.5, y.trunc() - 0.5] {
            prop_assert_eq!(Rounding::Nearest.apply(v), v.round());
            prop_assert_eq!(Rounding::NearestEven.apply(v), v.round_ties_even());
            prop_assert_eq!(Rounding::Floor.apply(v), v.floor());
            prop_assert_eq!(Rounding::TowardZero.apply(v), v.trunc());
        }
    }

    /// The vectorized block quantizer is the scalar one bit for bit, for
    /// every rounding mode, at random values, at exact ties k ± ½ of the
    /// code grid (both signs) and at the one-ulp neighbours of the ties.
    #[test]
    fn block_quantizer_matches_scalar(y in -300.0..300.0f64) {
        let k = y.trunc();
        let tie = k + 0.5;
        let xs = [y, -y, tie, -tie, k - 0.5, 0.5 - k, tie.next_up(), tie.next_down(), -0.5, 0.5, 0.0, -0.0];
        for r in [Rounding::Nearest, Rounding::NearestEven, Rounding::Floor, Rounding::TowardZero] {
            for adc in [
                Adc::from_lsb(1.0, r).unwrap().with_saturation(-200.0, 255.0).unwrap(),
                Adc::from_lsb(0.5, r).unwrap().with_saturation(0.0, 100.0).unwrap(),
            ] {
                let mut out = [0.0; 12];
                let n = adc.quantize_values(&xs, &mut out);
                let mut want = 0;
                for (x, o) in xs.iter().zip(&out) {
                    let q = adc.quantize(*x);
                    prop_assert_eq!(o.to_bits(), q.value.to_bits(), "{:?} x = {}", r, x);
                    want += usize::from(q.clipped);
                }
                prop_assert_eq!(n, want);
            }
        }
    }

    /// Quantization error bounds: nearest |q − x| ≤ LSB/2, floor 0 ≤ x − q < LSB,
    /// toward zero |q| ≤ |x| and |x − q| < LSB (no saturation).
    #[test]
    fn quantization_error_bounds(x in -1e4..1e4f64, lsb in 1e-3..10.0f64) {
        let q = |m| Adc::from_lsb(lsb, m).unwrap().quantize(x).value;
        let eps = 1e-9 * (x.abs() + lsb);
        prop_assert!((q(Rounding::Nearest) - x).abs() <= lsb / 2.0 + eps);
        prop_assert!((q(Rounding::NearestEven) - x).abs() <= lsb / 2.0 + eps);
        let f = q(Rounding::Floor);
        prop_assert!(x - f >= -eps && x - f < lsb + eps);
        let z = q(Rounding::TowardZero);
        prop_assert!(z.abs() <= x.abs() + eps && (x - z).abs() < lsb + eps);
    }

    /// The truth helpers are periodic in θm (360°) and the DC level is
    /// symmetric: dc(θm) = dc(−θm), amplitude(θm) = amplitude(180° − θm).
    #[test]
    fn truth_helpers_symmetry(angle in -720.0..720.0f64, mount in 0.0..180.0f64) {
        let s = SensorModel::ideal(Geometry::new(mount).unwrap(), Transfer::new(10.0, 3.0).unwrap());
        let m = 0.5;
        prop_assert!((s.ideal_dc_level(m, angle) - s.ideal_dc_level(m, angle + 360.0)).abs() < 1e-12);
        prop_assert!((s.ideal_dc_level(m, angle) - s.ideal_dc_level(m, -angle)).abs() < 1e-12);
        prop_assert!((s.ideal_amplitude(m, angle) - s.ideal_amplitude(m, 180.0 - angle)).abs() < 1e-12);
        prop_assert!(s.ideal_amplitude(m, angle) >= 0.0);
    }

    /// Record length in cycles: n = round(cycles·fs/f).
    #[test]
    fn cycles_to_samples(cycles in 0.05..50.0f64, fs in 50.0..5000.0f64, f in 0.5..40.0f64) {
        let n = (cycles * fs / f).round();
        let s = RecordSpec::new(1.0, f, fs, magsonde_sim::RecordLength::Cycles(cycles));
        if n >= 1.0 {
            prop_assert_eq!(s.unwrap().kept_samples() as f64, n);
        } else {
            prop_assert!(s.is_err());
        }
    }
}
