//! The spin rate a record shows: from its roll reference (the slope of the unwrapped angle)
//! or from its samples (a periodogram peak), to check a stated rate against the data.
//!
//! From the samples: the mean-removed record's crossings of `±h` (hysteresis `h` = half its
//! RMS·√2, so noise between the levels is not counted) give a coarse rate `c/(2T)`, `c` the
//! number of crossings and `T = N/fs` the record's length; the periodogram peak within ±50 %
//! of it ([`dft_peak_frequency`], 8× oversampled) refines it, and the four-parameter sine
//! fit started there ([`sine_fit_4`]) refines it again. The rate counts only if the
//! three-parameter fit there has an amplitude above [`MIN_AMPLITUDE_SE`] standard errors
//! (records at θm = 0° or 180° carry no spin signal and give none).

use std::f64::consts::TAU;

use super::{FrequencyStart, Series, SineFit4Config, dft_peak_frequency, sine_fit_3, sine_fit_4};

/// The amplitude a rate measured from the samples needs, in standard errors of the fit.
pub const MIN_AMPLITUDE_SE: f64 = 5.0;

/// A spin rate measured from a record's samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredRate {
    /// The rate (Hz).
    pub spin_hz: f64,
    /// The amplitude of the three-parameter fit at it.
    pub amplitude: f64,
}

/// The spin rate the samples show (module docs); `None` when they have no significant
/// spin-frequency component.
pub fn rate_from_samples(series: &Series<'_>) -> Option<MeasuredRate> {
    let y = series.samples();
    let n = y.len();
    if n < 8 {
        return None;
    }
    let mean = y.iter().sum::<f64>() / n as f64;
    let rms = (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    let h = 0.5 * rms * std::f64::consts::SQRT_2;
    if h <= 0.0 {
        return None;
    }
    let (mut state, mut crossings) = (0i8, 0usize);
    for v in y {
        let s = if v - mean > h {
            1
        } else if v - mean < -h {
            -1
        } else {
            0
        };
        if s != 0 && s != state {
            if state != 0 {
                crossings += 1;
            }
            state = s;
        }
    }
    let length = n as f64 / series.fs();
    let coarse = (crossings.max(1) as f64) / (2.0 * length);
    let coarse = coarse.min(0.45 * series.fs());
    let f = dft_peak_frequency(series, coarse, 0.5, 8).ok()?;
    // The four-parameter fit from the peak refines it (keep the peak if it fails).
    let nominal = SineFit4Config {
        start: FrequencyStart::Nominal,
        ..SineFit4Config::default()
    };
    let f = sine_fit_4(series, f, &nominal).map_or(f, |s| s.frequency_hz);
    let fit = sine_fit_3(series, f).ok()?;
    let se = fit.se_amplitude?;
    (fit.amplitude > MIN_AMPLITUDE_SE * se).then_some(MeasuredRate {
        spin_hz: f,
        amplitude: fit.amplitude,
    })
}

/// The amplitude of the three-parameter fit at `spin_hz`, or 0 where the fit is impossible
/// (at or above fs/2, too few samples) or meaningless (the record holds less than one cycle
/// at `spin_hz`, where the sinusoid is confounded with the offset).
pub fn amplitude_at(series: &Series<'_>, spin_hz: f64) -> f64 {
    if (series.len() as f64 / series.fs()) * spin_hz < 1.0 {
        return 0.0;
    }
    sine_fit_3(series, spin_hz).map_or(0.0, |f| f.amplitude)
}

/// The spin rate of a roll reference: `|slope|/2π` of the least-squares line through the
/// unwrapped angles (radians) against the times; `None` for fewer than 2 samples or no
/// time span.
pub fn rate_from_roll(times: &[f64], roll_rad: &[f64]) -> Option<f64> {
    let n = times.len().min(roll_rad.len());
    if n < 2 {
        return None;
    }
    // Written in place (no `push`, whose possible reallocation would keep the running sum
    // in memory rather than in a register).
    let mut unwrapped = vec![0.0; n];
    let mut acc = roll_rad[0];
    unwrapped[0] = acc;
    for (u, w) in unwrapped[1..].iter_mut().zip(roll_rad[..n].windows(2)) {
        let d = w[1] - w[0];
        acc += d - TAU * turns(d);
        *u = acc;
    }
    let tm = times[..n].iter().sum::<f64>() / n as f64;
    let rm = unwrapped.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (t, r) in times.iter().zip(&unwrapped) {
        sxy += (t - tm) * (r - rm);
        sxx += (t - tm) * (t - tm);
    }
    (sxx > 0.0).then(|| (sxy / sxx).abs() / TAU)
}

/// `(d / 2π).round()` bit for bit, without the division where it cannot change the
/// result: `fl(d · fl(1/2π))` and `fl(d / 2π)` are each within about 2⁻⁵² of `d/2π`
/// (relative), so where the product is farther than 10⁻⁹ (relative, and at least that in
/// absolute terms) from every half-integer, the two round alike, and the sign of a zero
/// is `d`'s in both; nearer a half-integer (or not finite), the division is made.
#[inline]
fn turns(d: f64) -> f64 {
    const INV_TAU: f64 = 1.0 / TAU;
    let q = d * INV_TAU;
    // Most steps are well under half a turn: a zero of `d`'s sign.
    if q.abs() < 0.499_999 {
        return 0f64.copysign(q);
    }
    let r = round(q);
    if ((q - r).abs() - 0.5).abs() > 1e-9 * q.abs().max(1.0) {
        r
    } else {
        round(d / TAU)
    }
}

/// `x.round()` (half away from zero, the sign of a zero kept), bit for bit, without the
/// call to the library `round` that `f64::round` is on x86-64 without SSE4.1 ([`turns`]
/// of a step of half a turn or more, in [`rate_from_roll`]). Below 2⁵², `x − trunc(x)`
/// is exact, and the integer conversion truncates; from 2⁵² on, every double is an
/// integer.
#[inline]
fn round(x: f64) -> f64 {
    let a = x.abs();
    // Also NaN: no comparison holds.
    if a >= 4_503_599_627_370_496.0 || a.is_nan() {
        return x;
    }
    #[allow(clippy::cast_possible_truncation, clippy::cast_precision_loss)]
    let t = a as i64 as f64;
    let r = if a - t >= 0.5 { t + 1.0 } else { t };
    r.copysign(x)
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    /// Halves, their neighbours, zeros, huge values and the non-finite.
    fn edge() -> impl Strategy<Value = f64> {
        prop_oneof![
            any::<f64>(),
            (-1e6f64..1e6).prop_map(|x| x.round() + 0.5),
            (-1e6f64..1e6).prop_map(|x| f64::from_bits((x.round() + 0.5).to_bits() - 1)),
            Just(0.499_999_999_999_999_94),
            Just(-0.0),
            Just(4_503_599_627_370_495.5),
            Just(f64::INFINITY),
            Just(f64::NAN),
        ]
    }

    /// Steps of an angle (radians): any, and those whose turns are nearly a half-integer.
    fn step() -> impl Strategy<Value = f64> {
        use std::f64::consts::TAU;
        prop_oneof![
            any::<f64>(),
            -20.0f64..20.0,
            (-30i32..30, -8i64..8).prop_map(|(n, ulps)| {
                let d = (f64::from(n) + 0.5) * TAU;
                f64::from_bits(d.to_bits().wrapping_add_signed(ulps))
            }),
            Just(-0.0),
            Just(0.0),
        ]
    }

    proptest! {
        #[test]
        fn turns_is_the_rounded_quotient_bit_for_bit(d in step()) {
            let (ours, std) = (super::turns(d), (d / std::f64::consts::TAU).round());
            prop_assert!(ours.to_bits() == std.to_bits() || (ours.is_nan() && std.is_nan()), "{d}: {ours} vs {std}");
        }

        #[test]
        fn round_is_the_standard_library_s_bit_for_bit(x in edge()) {
            let (ours, std) = (super::round(x), x.round());
            prop_assert!(ours.to_bits() == std.to_bits() || (ours.is_nan() && std.is_nan()), "{x}: {ours} vs {std}");
        }
    }
}
