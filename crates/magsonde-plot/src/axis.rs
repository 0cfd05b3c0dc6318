//! Axis ranges, tick positions and tick-label formatting.
//!
//! [`Axis`] is a plotters coordinate (it implements [`Ranged`]) that is either linear
//! or base-10 logarithmic, so every figure supports both scales with one code path.
//! Ticks are "nice" numbers: multiples of 1, 2, 2.5 or 5 × 10ᵏ on a linear axis,
//! decades (and 2 and 5 times decades when the range is short) on a log axis.

use std::ops::Range;

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};

use crate::error::{AxisName, PlotError, Result};

/// Collects the finite values that must be visible on one axis.
#[derive(Debug, Clone)]
pub(crate) struct Extent {
    axis: AxisName,
    log: bool,
    min: f64,
    max: f64,
    first_bad: Option<(String, f64)>,
}

impl Extent {
    pub(crate) fn new(axis: AxisName, log: bool) -> Self {
        Self {
            axis,
            log,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            first_bad: None,
        }
    }

    /// Adds one value (non-finite values are ignored: callers skip those points).
    pub(crate) fn add(&mut self, what: &str, v: f64) {
        if !v.is_finite() {
            return;
        }
        if self.log && v <= 0.0 {
            if self.first_bad.is_none() {
                self.first_bad = Some((what.to_string(), v));
            }
            return;
        }
        self.min = self.min.min(v);
        self.max = self.max.max(v);
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.min > self.max
    }

    /// Validates and builds the axis with `pad` relative padding on each side and
    /// about `target_ticks` major ticks.
    pub(crate) fn build(&self, pad: f64, target_ticks: usize, integer: bool) -> Result<Axis> {
        if let Some((what, value)) = &self.first_bad {
            return Err(PlotError::NonPositiveOnLogAxis {
                axis: self.axis,
                what: what.clone(),
                value: *value,
            });
        }
        if self.is_empty() {
            return Err(PlotError::NoFiniteData {
                what: format!("{} axis", self.axis),
                skipped: 0,
            });
        }
        let (lo, hi) = if self.log {
            let (a, b) = (self.min.log10(), self.max.log10());
            let (a, b) = if b - a < 1e-9 {
                (a - 0.3, b + 0.3)
            } else {
                (a, b)
            };
            let p = (b - a) * pad;
            (10f64.powf(a - p), 10f64.powf(b + p))
        } else {
            let (a, b) = (self.min, self.max);
            let (a, b) = if b - a <= 1e-12 * a.abs().max(b.abs()).max(1e-300) {
                let h = if a == 0.0 { 1.0 } else { 0.1 * a.abs() };
                (a - h, b + h)
            } else {
                (a, b)
            };
            let p = (b - a) * pad;
            (a - p, b + p)
        };
        Ok(Axis::new(lo, hi, self.log, target_ticks, integer))
    }
}

/// A linear or logarithmic axis with precomputed ticks (a plotters coordinate).
#[derive(Debug, Clone)]
pub struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
    target: usize,
    integer: bool,
    major: Vec<f64>,
    minor: Vec<f64>,
    /// Decimal places for linear tick labels.
    decimals: usize,
    /// Scientific notation for linear tick labels.
    scientific: bool,
    /// A categorical axis: category k sits at k, labelled `categories[k]`.
    categories: Option<Vec<String>>,
}

impl Axis {
    pub(crate) fn new(lo: f64, hi: f64, log: bool, target: usize, integer: bool) -> Self {
        let mut axis = Self {
            lo,
            hi,
            log,
            target: target.max(2),
            integer,
            major: Vec::new(),
            minor: Vec::new(),
            decimals: 0,
            scientific: false,
            categories: None,
        };
        axis.compute_ticks();
        axis
    }

    /// A categorical axis of `names`: category k at position k, a tick and its
    /// name at each, and half a slot of room beyond the first and the last.
    pub(crate) fn categorical(names: Vec<String>) -> Self {
        let n = names.len();
        Self {
            lo: -0.6,
            hi: n as f64 - 0.4,
            log: false,
            target: n.max(2),
            integer: true,
            major: (0..n).map(|k| k as f64).collect(),
            minor: Vec::new(),
            decimals: 0,
            scientific: false,
            categories: Some(names),
        }
    }

    /// The visible range.
    pub(crate) fn bounds(&self) -> (f64, f64) {
        (self.lo, self.hi)
    }

    /// Major tick positions.
    pub(crate) fn ticks(&self) -> &[f64] {
        &self.major
    }

    /// The same axis with its upper end moved so that the old range occupies the
    /// fraction `1 − frac` of the new one (head room for a legend).
    pub(crate) fn with_headroom(&self, frac: f64) -> Axis {
        let frac = frac.clamp(0.0, 0.6);
        if self.categories.is_some() {
            let mut axis = self.clone();
            axis.hi = self.lo + (self.hi - self.lo) / (1.0 - frac);
            axis
        } else if self.log {
            let (a, b) = (self.lo.log10(), self.hi.log10());
            let nb = a + (b - a) / (1.0 - frac);
            Axis::new(self.lo, 10f64.powf(nb), true, self.target, self.integer)
        } else {
            let nh = self.lo + (self.hi - self.lo) / (1.0 - frac);
            Axis::new(self.lo, nh, false, self.target, self.integer)
        }
    }

    /// Fraction 0..1 of the way along the axis (not clamped).
    pub(crate) fn fraction(&self, v: f64) -> f64 {
        if self.log {
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    /// Lower end used as the base of bars and stems (0 on a linear axis if visible).
    pub(crate) fn baseline(&self) -> f64 {
        if self.log || self.lo > 0.0 {
            self.lo
        } else if self.hi < 0.0 {
            self.hi
        } else {
            0.0
        }
    }

    fn compute_ticks(&mut self) {
        if self.log {
            self.compute_log_ticks();
            if self.major.len() >= 2 {
                return;
            }
        }
        let (step, nice) = nice_step(self.hi - self.lo, self.target, self.integer);
        self.major = multiples(self.lo, self.hi, step);
        let sub = if nice == 2.0 || nice == 20.0 {
            4.0
        } else {
            5.0
        };
        self.minor = if self.integer && step / sub < 1.0 {
            Vec::new()
        } else {
            multiples(self.lo, self.hi, step / sub)
        };
        let exp = step.log10().floor() as i32;
        let mut decimals = if exp < 0 { (-exp) as usize } else { 0 };
        if nice == 2.5 && exp <= 0 {
            decimals += 1;
        }
        let mag = self.lo.abs().max(self.hi.abs());
        self.scientific = !(1e-3..1e6).contains(&mag);
        self.decimals = decimals;
        if self.scientific {
            // Digits of the mantissa needed to resolve the step.
            let top = mag.log10().floor() as i32;
            self.decimals = (top - exp + usize::from(nice == 2.5) as i32).clamp(0, 6) as usize;
        }
    }

    fn compute_log_ticks(&mut self) {
        let (a, b) = (self.lo.log10(), self.hi.log10());
        let (k0, k1) = (a.floor() as i32, b.ceil() as i32);
        let in_range = |v: f64| v >= self.lo * (1.0 - 1e-9) && v <= self.hi * (1.0 + 1e-9);
        let decades: Vec<i32> = (k0..=k1).collect();
        let n_dec = decades.iter().filter(|&&k| in_range(10f64.powi(k))).count();
        let mults: &[f64] = if b - a > 2.6 {
            &[1.0]
        } else {
            &[1.0, 2.0, 5.0]
        };
        let every = n_dec.div_ceil(self.target).max(1) as i32;
        let mut major = Vec::new();
        let mut minor = Vec::new();
        for &k in &decades {
            let p = 10f64.powi(k);
            for &m in mults {
                if (m != 1.0 || k.rem_euclid(every) == 0) && in_range(m * p) {
                    major.push(m * p);
                }
            }
            if b - a <= 8.0 {
                for m in 1..10 {
                    let v = f64::from(m) * p;
                    if in_range(v) {
                        minor.push(v);
                    }
                }
            }
        }
        self.major = major;
        self.minor = minor;
    }

    /// Formats a tick value for this axis.
    pub(crate) fn format(&self, v: f64) -> String {
        if let Some(names) = &self.categories {
            let k = v.round();
            return if k >= 0.0 && (k - v).abs() < 1e-9 {
                names.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            };
        }
        if self.log && self.major.len() >= 2 {
            return minus(format_general(v));
        }
        if v == 0.0 || v.abs() < 1e-12 * (self.hi - self.lo).abs() {
            return "0".into();
        }
        let s = if self.scientific {
            format!("{:.*e}", self.decimals, v)
        } else {
            format!("{:.*}", self.decimals, v)
        };
        minus(s)
    }
}

/// Replaces ASCII hyphen-minus signs by the typographic minus U+2212.
pub(crate) fn minus(s: String) -> String {
    s.replace('-', "\u{2212}")
}

/// Shortest representation with up to 6 significant digits; scientific outside
/// 1e-3..1e6.
pub(crate) fn format_general(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        let s = format!("{:e}", round_sig(v, 6));
        return s;
    }
    format!("{}", round_sig(v, 6))
}

/// Rounds to `sig` significant digits.
pub(crate) fn round_sig(v: f64, sig: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    let f = 10f64.powi(sig - 1 - e);
    (v * f).round() / f
}

/// Formats with `sig` significant digits in fixed notation when reasonable, with a
/// typographic minus (used for equations, legend values and annotations).
pub fn format_sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    let s = if (1e-4..1e7).contains(&a) {
        let e = a.log10().floor() as i32;
        let decimals = (sig as i32 - 1 - e).max(0) as usize;
        format!("{:.*}", decimals, v)
    } else {
        format!("{:.*e}", sig.saturating_sub(1), v)
    };
    minus(s)
}

/// The nice step (1, 2, 2.5, 5 × 10ᵏ) whose tick count over `span` is closest to
/// `target` (ties go to the larger step), and its mantissa.
fn nice_step(span: f64, target: usize, integer: bool) -> (f64, f64) {
    let raw = span / target as f64;
    let raw = if raw.is_finite() && raw > 0.0 {
        raw
    } else {
        1.0
    };
    let e = raw.log10().floor();
    let mut best = (f64::INFINITY, 1.0, 1.0);
    for de in [-1.0, 0.0, 1.0] {
        let mag = 10f64.powf(e + de);
        for nice in [1.0, 2.0, 2.5, 5.0] {
            let step = nice * mag;
            if integer && (step < 1.0 || nice == 2.5) {
                continue;
            }
            let count = span / step;
            // Prefer slightly fewer ticks over slightly more.
            let cost = if count > target as f64 {
                (count - target as f64) * 1.5
            } else {
                target as f64 - count
            };
            if cost < best.0 - 1e-9 || ((cost - best.0).abs() <= 1e-9 && step > best.1) {
                best = (cost, step, nice);
            }
        }
    }
    if !best.0.is_finite() {
        return (1.0, 1.0);
    }
    (best.1, best.2)
}

fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if step.is_nan()
        || step <= 0.0
        || !((hi - lo) / step).is_finite()
        || (hi - lo) / step > 10_000.0
    {
        return Vec::new();
    }
    let k0 = (lo / step - 1e-9).ceil() as i64;
    let k1 = (hi / step + 1e-9).floor() as i64;
    (k0..=k1)
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < step * 1e-9 { 0.0 } else { v }
        })
        .collect()
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let t = self.fraction(*value);
        let t = if t.is_finite() {
            t.clamp(-10.0, 11.0)
        } else {
            -10.0
        };
        let px = f64::from(limit.0) + t * f64::from(limit.1 - limit.0);
        px.round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() && hint.max_num_points() > self.major.len() {
            self.minor.clone()
        } else {
            self.major.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Axis {
    fn format_ext(&self, value: &f64) -> String {
        self.format(*value)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_ticks_are_nice_and_formatted() {
        let cases: &[(f64, f64, usize, &[&str])] = &[
            (-1.1, 1.1, 5, &["−1.0", "−0.5", "0", "0.5", "1.0"]),
            (0.0, 10.0, 5, &["0", "2", "4", "6", "8", "10"]),
            (77.0, 106.0, 6, &["80", "85", "90", "95", "100", "105"]),
            (0.0, 1.0, 4, &["0", "0.25", "0.50", "0.75", "1.00"]),
        ];
        for &(lo, hi, n, want) in cases {
            let a = Axis::new(lo, hi, false, n, false);
            let got: Vec<String> = a.ticks().iter().map(|&v| a.format(v)).collect();
            assert_eq!(got, want, "range {lo}..{hi}");
        }
    }

    #[test]
    fn log_ticks_are_decades_or_125() {
        let a = Axis::new(0.01, 1000.0, true, 8, false);
        let got: Vec<String> = a.ticks().iter().map(|&v| a.format(v)).collect();
        assert_eq!(got, ["0.01", "0.1", "1", "10", "100", "1000"]);
        let b = Axis::new(1.5, 30.0, true, 8, false);
        let got: Vec<String> = b.ticks().iter().map(|&v| b.format(v)).collect();
        assert_eq!(got, ["2", "5", "10", "20"]);
    }

    #[test]
    fn integer_axis_has_integer_ticks() {
        let a = Axis::new(0.5, 4.5, false, 10, true);
        assert_eq!(a.ticks(), [1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn sig_formatting() {
        assert_eq!(format_sig(9.7612, 4), "9.761");
        assert_eq!(format_sig(88.7749, 4), "88.77");
        assert_eq!(format_sig(-0.0123, 2), "−0.012");
        assert_eq!(format_sig(1.5e-7, 3), "1.50e−7");
    }
}
