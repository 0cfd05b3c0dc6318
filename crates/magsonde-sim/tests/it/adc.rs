//! Stage 6: rounding modes on hand-made values, saturation and its count,
//! quantization-noise variance LSB²/12.

use crate::common::{mean_var, tol};
use magsonde_sim::{Adc, Noise, RecordKey, Rounding, Simulator, Transfer};

/// Hand-made table (x, nearest, nearest-even, floor, toward-zero).
const TABLE: &[(f64, f64, f64, f64, f64)] = &[
    (0.0, 0.0, 0.0, 0.0, 0.0),
    (0.4, 0.0, 0.0, 0.0, 0.0),
    (0.5, 1.0, 0.0, 0.0, 0.0),
    (0.6, 1.0, 1.0, 0.0, 0.0),
    (1.5, 2.0, 2.0, 1.0, 1.0),
    (2.5, 3.0, 2.0, 2.0, 2.0),
    (2.7, 3.0, 3.0, 2.0, 2.0),
    (-0.4, 0.0, 0.0, -1.0, 0.0),
    (-0.5, -1.0, 0.0, -1.0, 0.0),
    (-1.5, -2.0, -2.0, -2.0, -1.0),
    (-2.5, -3.0, -2.0, -3.0, -2.0),
    (-2.7, -3.0, -3.0, -3.0, -2.0),
    (-3.0, -3.0, -3.0, -3.0, -3.0),
    (0.499_999_999_999_999_94, 0.0, 0.0, 0.0, 0.0),
    (-0.499_999_999_999_999_94, 0.0, 0.0, -1.0, 0.0),
    (
        4_503_599_627_370_495.5,
        4_503_599_627_370_496.0,
        4_503_599_627_370_496.0,
        4_503_599_627_370_495.0,
        4_503_599_627_370_495.0,
    ),
    (1e300, 1e300, 1e300, 1e300, 1e300),
];

#[test]
fn rounding_modes_on_hand_made_values() {
    for &(x, near, even, floor, tz) in TABLE {
        for (mode, want) in [
            (Rounding::Nearest, near),
            (Rounding::NearestEven, even),
            (Rounding::Floor, floor),
            (Rounding::TowardZero, tz),
        ] {
            assert_eq!(mode.apply(x), want, "{mode:?}({x})");
            // Through an ADC with LSB 1 and no saturation.
            let q = Adc::from_lsb(1.0, mode).unwrap().quantize(x);
            assert_eq!(q.value, want, "ADC {mode:?}({x})");
            assert!(!q.clipped);
        }
    }
}

#[test]
fn lsb_offset_and_bits() {
    // LSB 0.25, offset 0.1: 1.0 → (1.1)/0.25 = 4.4 → code 4 → 1.0.
    let adc = Adc::from_lsb(0.25, Rounding::Nearest)
        .unwrap()
        .with_offset(0.1)
        .unwrap();
    assert_eq!(adc.quantize(1.0).value, 1.0);
    assert_eq!(adc.quantize(1.05).value, 1.25); // 1.15/0.25 = 4.6 → 5
    // 8 bits over [0, 256): LSB 1, codes 0..=255.
    let adc = Adc::from_bits(8, 0.0, 256.0, Rounding::Nearest).unwrap();
    assert_eq!(adc.lsb(), 1.0);
    assert_eq!(adc.code_range(), (0.0, 255.0));
    // 12 bits over [-5, 5): LSB 10/4096, origin -5.
    let adc = Adc::from_bits(12, -5.0, 5.0, Rounding::Floor).unwrap();
    assert_eq!(adc.lsb(), 10.0 / 4096.0);
    let q = adc.quantize(0.0);
    assert_eq!(q.code, 2048.0);
    assert_eq!(q.value, 0.0);
    let q = adc.quantize(-0.001);
    assert_eq!(q.code, 2047.0);
}

/// Saturation on a hand-made signal: 8 bits over [0, 256), nearest rounding.
#[test]
fn clipping_on_hand_made_values() {
    let adc = Adc::from_bits(8, 0.0, 256.0, Rounding::Nearest).unwrap();
    let xs = [-3.0, -0.5, -0.4, 0.0, 100.2, 254.5, 255.49, 255.5, 300.0];
    let want = [
        (0.0, true),
        (0.0, true), // rounds to -1
        (0.0, false),
        (0.0, false),
        (100.0, false),
        (255.0, false),
        (255.0, false),
        (255.0, true), // rounds to 256
        (255.0, true),
    ];
    let mut count = 0;
    for (x, (v, c)) in xs.iter().zip(want) {
        let q = adc.quantize(*x);
        assert_eq!((q.value, q.clipped), (v, c), "x = {x}");
        count += usize::from(q.clipped);
    }
    assert_eq!(count, 4);
    // With an explicit saturation range on an LSB converter.
    let adc = Adc::from_lsb(0.5, Rounding::Nearest)
        .unwrap()
        .with_saturation(-1.0, 1.2)
        .unwrap();
    assert_eq!(adc.code_range(), (-2.0, 2.0));
    assert_eq!(adc.quantize(1.3).value, 1.0);
    assert!(adc.quantize(1.3).clipped);
}

/// Clip count of a simulated record equals the count computed from the ideal
/// signal: b = 8, amplitude ≈ 10 through a 4-bit converter over [0, 16).
#[test]
fn record_clip_count_matches_hand_count() {
    let sensor = crate::common::sensor75();
    let sensor = magsonde_sim::SensorModel {
        transfer: Transfer::new(8.0, 10.0 / (0.46 * 75f64.to_radians().sin())).unwrap(),
        ..sensor
    }
    .with_adc(Some(
        Adc::from_bits(4, 0.0, 16.0, Rounding::Nearest).unwrap(),
    ));
    let sim = Simulator::new(sensor, crate::common::spec(1000)).unwrap();
    let rec = sim
        .simulate_record(90.0, &mut RecordKey::default().rng())
        .unwrap();
    let hand = rec
        .ideal
        .iter()
        .filter(|&&x| {
            let c = Rounding::Nearest.apply(x);
            !(0.0..=15.0).contains(&c)
        })
        .count();
    assert!(hand > 100, "the test signal must clip");
    assert_eq!(rec.clipped_count, hand);
    assert_eq!(rec.clipped.iter().filter(|&&c| c).count(), hand);
    assert!(rec.output.iter().all(|&y| (0.0..=15.0).contains(&y)));
}

/// For a busy signal (sinusoid plus Gaussian noise of 1 LSB) the nearest-rounding
/// error is uniform on [−LSB/2, LSB/2]: variance LSB²/12, fourth moment LSB⁴/80,
/// so Var(s²) ≈ (LSB⁴/80 − LSB⁴/144)/n = LSB⁴/(180 n). Toward zero has mean
/// error −LSB/2 for positive inputs (standard error LSB/sqrt(12 n)).
#[test]
fn quantization_error_variance_is_lsb2_over_12() {
    let n = 200_000;
    let lsb = 0.1;
    for mode in [
        Rounding::Nearest,
        Rounding::NearestEven,
        Rounding::Floor,
        Rounding::TowardZero,
    ] {
        let sensor = crate::common::sensor75()
            .with_noise(Noise::white_sigma(lsb).unwrap())
            .with_adc(Some(Adc::from_lsb(lsb, mode).unwrap()));
        let sim = Simulator::new(sensor, crate::common::spec(n)).unwrap();
        let rec = sim
            .simulate_record(238.8, &mut RecordKey::new(11, 0, 0, 0).rng())
            .unwrap();
        assert!(rec.noisy.iter().all(|&x| x > 0.0));
        let e: Vec<f64> = rec
            .output
            .iter()
            .zip(&rec.noisy)
            .map(|(q, x)| q - x)
            .collect();
        let (m, v) = mean_var(&e);
        let v_want = lsb * lsb / 12.0;
        let se = lsb * lsb / (180.0 * n as f64).sqrt();
        assert!(
            (v - v_want).abs() <= tol::Z_SE * se,
            "{mode:?}: var {v} vs {v_want}"
        );
        let m_want = match mode {
            Rounding::Nearest | Rounding::NearestEven => 0.0,
            Rounding::Floor | Rounding::TowardZero => -lsb / 2.0,
        };
        let se_m = lsb / (12.0 * n as f64).sqrt();
        assert!(
            (m - m_want).abs() <= tol::Z_SE * se_m,
            "{mode:?}: mean {m} vs {m_want}"
        );
    }
}
