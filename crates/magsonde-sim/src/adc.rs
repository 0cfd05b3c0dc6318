//! Stage 6: the analog-to-digital converter.
//!
//! ```text
//! v    = x + offset                         (ADC offset error, output units)
//! c    = R((v − origin) / LSB)              (R = rounding mode)
//! c'   = clamp(c, c_min, c_max)             (saturation; clipped ⇔ c' ≠ c)
//! out  = origin + c' · LSB
//! ```
//!
//! The output stays in the input's units (so with `LSB = 1` and `origin = 0` it
//! is the integer code, the report's "bits").
//!
//! - [`Adc::from_bits`]: `LSB = (max − min)/2^bits`, `origin = min`, codes
//!   `0 ..= 2^bits − 1`, i.e. outputs in `[min, max − LSB]`.
//! - [`Adc::from_lsb`]: `origin = 0`, no saturation unless
//!   [`Adc::with_saturation`] sets a range (codes `⌈min/LSB⌉ ..= ⌊max/LSB⌋`).
//!
//! Rounding modes ([`Rounding`]): nearest with ties away from zero (MATLAB
//! `round`), nearest with ties to even, floor, and toward zero. Toward zero
//! (plain integer truncation, `(int)x` in C) has a dead zone of width 2 LSB
//! around zero and a bias of −½ LSB·sign(x) — a real bug in some simulators,
//! reproduced here on purpose. For a busy signal, nearest rounding gives an error
//! uniform on `[−LSB/2, LSB/2]` with variance `LSB²/12` (Widrow).
//!
//! # References
//! - B. Widrow, I. Kollár, *Quantization Noise*, Cambridge University Press, 2008.
//! - MathWorks, *magparams* (`Resolution`, `MeasurementRange`).

use serde::Serialize;

use crate::error::{SimError, finite, positive};

/// Rounding of `(v − origin)/LSB` to an integer code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub enum Rounding {
    /// Nearest, ties away from zero (`2.5 → 3`, `−2.5 → −3`; MATLAB `round`).
    #[default]
    Nearest,
    /// Nearest, ties to even (`2.5 → 2`, `3.5 → 4`; IEEE 754 default).
    NearestEven,
    /// Toward −∞ (`−2.5 → −3`).
    Floor,
    /// Toward zero / truncation (`−2.7 → −2`, `2.7 → 2`).
    TowardZero,
}

const BIG: f64 = 4_503_599_627_370_496.0; // 2^52: every |x| ≥ BIG is an integer

#[inline(always)]
fn trunc_fast(x: f64) -> f64 {
    // `as i64` is exact for |x| < 2^63; the caller guarantees |x| < 2^52.
    (x as i64) as f64
}

/// Floor that avoids a libm call on targets without SSE4.1.
#[inline(always)]
pub(crate) fn floor_fast(x: f64) -> f64 {
    if x.abs() >= BIG {
        return x;
    }
    let t = trunc_fast(x);
    // Branch-free: noisy inputs would make a branch unpredictable.
    t - f64::from(u8::from(t > x))
}

/// `1.5·2^52`: for `|x| ≤ 2^51`, `(x + MAGIC) − MAGIC` is `x` rounded to the
/// nearest integer, ties to even (IEEE 754 round-to-nearest at unit spacing).
const MAGIC: f64 = 6_755_399_441_055_744.0;

/// Codes up to this magnitude use the branch-free block path (`2^50`).
const BLOCK_CODE_LIMIT: f64 = 1_125_899_906_842_624.0;

#[inline(always)]
fn flag(c: bool) -> f64 {
    // A select (an AND with 1.0 when vectorized), not an integer conversion.
    if c { 1.0 } else { 0.0 }
}

/// Round half to even for `|x| ≤ 2^51` (NaN passes through); `+0.0` for
/// zero results, like the cast-based forms.
#[inline(always)]
fn rne_small(x: f64) -> f64 {
    (x + MAGIC) - MAGIC
}

/// Floor for `|x| ≤ 2^51`; bit for bit [`floor_fast`].
#[inline(always)]
fn floor_small(x: f64) -> f64 {
    let r = rne_small(x);
    r - flag(r > x)
}

/// Truncation for `|x| ≤ 2^51`; bit for bit `trunc_fast`.
#[inline(always)]
fn trunc_small(x: f64) -> f64 {
    let r = rne_small(x);
    r - flag(r > x && x > 0.0) + flag(r < x && x < 0.0)
}

/// Nearest, ties away from zero, for `|x| ≤ 2^51`; bit for bit
/// [`Rounding::Nearest`]. Round half to even differs from it only at an
/// exact tie `x = k + ½` that it rounded toward zero, that is where
/// `x − rne(x) = copysign(½, x)`; there the result is `rne(x) ± 1` (exact,
/// and never zero). Elsewhere, NaN included, it is `rne(x)`.
///
/// Per value: two adds for `rne`, one subtraction, one mask for the sign,
/// two ORs (`copysign(½, x)`, `copysign(1, x)`), one compare, one AND and
/// one add: nine vector operations, five fewer than a select between
/// `x ± ½` and `rne(x)`.
#[inline(always)]
fn round_small(x: f64) -> f64 {
    let r = rne_small(x);
    let toward_zero_tie = x - r == 0.5_f64.copysign(x);
    r + flag(toward_zero_tie).copysign(x)
}

impl Rounding {
    /// Rounds `x` to an integer value (returned as `f64`). Exact for all finite
    /// `x`; NaN is returned unchanged.
    #[inline(always)]
    pub fn apply(self, x: f64) -> f64 {
        // One comparison; NaN and |x| ≥ 2^52 (already integers) pass through.
        if x.abs() < BIG {
            self.apply_bounded(x)
        } else {
            x
        }
    }

    /// [`Rounding::apply`] for `|x| < 2^52` (no range checks; branch-free).
    #[inline(always)]
    fn apply_bounded(self, x: f64) -> f64 {
        match self {
            Rounding::TowardZero => trunc_fast(x),
            Rounding::Floor => floor_fast(x),
            Rounding::Nearest => {
                let t = trunc_fast(x);
                let d = x - t; // exact, in (−1, 1)
                t + f64::from(u8::from(d >= 0.5)) - f64::from(u8::from(d <= -0.5))
            }
            Rounding::NearestEven => {
                let f = floor_fast(x);
                let d = x - f; // exact, in [0, 1)
                let odd = trunc_fast(f * 0.5) != f * 0.5;
                f + f64::from(u8::from(d > 0.5 || (d == 0.5 && odd)))
            }
        }
    }
}

/// ADC model (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Adc {
    lsb: f64,
    origin: f64,
    code_min: f64,
    code_max: f64,
    offset: f64,
    rounding: Rounding,
    bits: Option<u32>,
    /// `1/LSB` when LSB is a power of two (then `v·(1/LSB)` equals `v/LSB`
    /// exactly and the division is skipped), else 0.
    #[serde(skip)]
    inv_lsb_exact: f64,
}

fn exact_inverse(lsb: f64) -> f64 {
    let inv = 1.0 / lsb;
    // A power of two has an exact reciprocal: check by round trip on the mantissa.
    if inv.is_finite() && inv * lsb == 1.0 && (lsb.to_bits() & ((1u64 << 52) - 1)) == 0 {
        inv
    } else {
        0.0
    }
}

/// One quantized sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quantized {
    /// `origin + c'·LSB`.
    pub value: f64,
    /// Integer code `c'`.
    pub code: f64,
    /// Whether the code was saturated.
    pub clipped: bool,
}

impl Adc {
    /// `bits`-bit converter over `[min, max)`: `LSB = (max − min)/2^bits`.
    /// `bits` in `1..=32`, `min < max`, both finite.
    pub fn from_bits(bits: u32, min: f64, max: f64, rounding: Rounding) -> Result<Self, SimError> {
        if !(1..=32).contains(&bits) {
            return Err(SimError::IntegerOutOfRange {
                param: "adc_bits",
                value: u64::from(bits),
                expected: "1..=32",
            });
        }
        finite("adc_range_min", min)?;
        finite("adc_range_max", max)?;
        if max <= min {
            return Err(SimError::OutOfRange {
                param: "adc_range_max",
                value: max,
                expected: "> adc_range_min",
            });
        }
        let levels = 2f64.powi(bits as i32);
        Ok(Self {
            lsb: (max - min) / levels,
            origin: min,
            code_min: 0.0,
            code_max: levels - 1.0,
            offset: 0.0,
            rounding,
            bits: Some(bits),
            inv_lsb_exact: exact_inverse((max - min) / levels),
        })
    }

    /// Converter with step `lsb > 0`, origin 0, no saturation.
    pub fn from_lsb(lsb: f64, rounding: Rounding) -> Result<Self, SimError> {
        Ok(Self {
            lsb: positive("adc_lsb", lsb)?,
            origin: 0.0,
            code_min: f64::NEG_INFINITY,
            code_max: f64::INFINITY,
            offset: 0.0,
            rounding,
            bits: None,
            inv_lsb_exact: exact_inverse(lsb),
        })
    }

    /// Saturates outputs to `[min, max]` (codes `⌈min/LSB⌉ ..= ⌊max/LSB⌋` relative
    /// to the origin). Requires at least one code inside.
    pub fn with_saturation(mut self, min: f64, max: f64) -> Result<Self, SimError> {
        finite("adc_range_min", min)?;
        finite("adc_range_max", max)?;
        let cmin = ((min - self.origin) / self.lsb).ceil();
        let cmax = ((max - self.origin) / self.lsb).floor();
        if cmax < cmin {
            return Err(SimError::OutOfRange {
                param: "adc_range_max",
                value: max,
                expected: "at least one LSB step above adc_range_min",
            });
        }
        self.code_min = cmin;
        self.code_max = cmax;
        Ok(self)
    }

    /// Adds an offset error (output units) before quantization.
    pub fn with_offset(mut self, offset: f64) -> Result<Self, SimError> {
        self.offset = finite("adc_offset", offset)?;
        Ok(self)
    }

    /// Changes the rounding mode.
    pub fn with_rounding(mut self, rounding: Rounding) -> Self {
        self.rounding = rounding;
        self
    }

    /// Step size.
    pub fn lsb(&self) -> f64 {
        self.lsb
    }

    /// Value of code 0.
    pub fn origin(&self) -> f64 {
        self.origin
    }

    /// Offset error.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// Rounding mode.
    pub fn rounding(&self) -> Rounding {
        self.rounding
    }

    /// Bit count if built with [`Adc::from_bits`].
    pub fn bits(&self) -> Option<u32> {
        self.bits
    }

    /// Lowest and highest code (may be infinite).
    pub fn code_range(&self) -> (f64, f64) {
        (self.code_min, self.code_max)
    }

    /// Quantizes a block: `out[i]`, `clipped[i]` are [`Adc::quantize`]`(x[i])`'s
    /// `value` and `clipped` (bit for bit, NaN and infinities included);
    /// returns the number clipped.
    ///
    /// With a saturating range of at most ±2^50 codes the input is first
    /// clamped to one code beyond the range (which changes neither the
    /// output nor the clipped flag: rounding is monotone and fixes integers),
    /// so `|r| ≤ 2^51` and rounding is done with the `1.5·2^52` addition
    /// trick, branch-free; the rounding mode and the LSB form are matched once
    /// per block, and the compiler vectorizes each of the loops. Other
    /// converters quantize sample by sample.
    pub fn quantize_block(&self, x: &[f64], out: &mut [f64], clipped: &mut [bool]) -> usize {
        let small =
            self.code_min.abs() <= BLOCK_CODE_LIMIT && self.code_max.abs() <= BLOCK_CODE_LIMIT;
        if !small {
            let mut n = 0;
            for ((&xi, o), cl) in x.iter().zip(out.iter_mut()).zip(clipped.iter_mut()) {
                let q = self.quantize(xi);
                *o = q.value;
                *cl = q.clipped;
                n += usize::from(q.clipped);
            }
            return n;
        }
        let exact = self.inv_lsb_exact != 0.0;
        match (self.rounding, exact) {
            (Rounding::Nearest, true) => self.q_loop::<0, true>(x, out, clipped),
            (Rounding::Nearest, false) => self.q_loop::<0, false>(x, out, clipped),
            (Rounding::NearestEven, true) => self.q_loop::<1, true>(x, out, clipped),
            (Rounding::NearestEven, false) => self.q_loop::<1, false>(x, out, clipped),
            (Rounding::Floor, true) => self.q_loop::<2, true>(x, out, clipped),
            (Rounding::Floor, false) => self.q_loop::<2, false>(x, out, clipped),
            (Rounding::TowardZero, true) => self.q_loop::<3, true>(x, out, clipped),
            (Rounding::TowardZero, false) => self.q_loop::<3, false>(x, out, clipped),
        }
    }

    /// [`Adc::quantize_block`] without the clipped flags: `out[i]` is
    /// [`Adc::quantize`]`(x[i]).value` bit for bit; returns the number
    /// clipped. One branch-free pass.
    pub fn quantize_values(&self, x: &[f64], out: &mut [f64]) -> usize {
        self.quantize_values_inline(x, out)
    }

    /// [`Adc::quantize_values`], inlined into its caller (the lock-step
    /// kernel's AVX2 copy, [`crate::cpu`]).
    #[inline(always)]
    pub(crate) fn quantize_values_inline(&self, x: &[f64], out: &mut [f64]) -> usize {
        if !self.block_path() {
            let mut n = 0;
            for (&xi, o) in x.iter().zip(out.iter_mut()) {
                let q = self.quantize(xi);
                *o = q.value;
                n += usize::from(q.clipped);
            }
            return n;
        }
        // Without offset and origin the shift `+ offset − origin` is skipped:
        // it only turns a −0 input into +0, which rounds to the same code.
        let shift = self.offset != 0.0 || self.origin != 0.0;
        let exact = self.inv_lsb_exact != 0.0;
        let mode = match self.rounding {
            Rounding::Nearest => 0,
            Rounding::NearestEven => 1,
            Rounding::Floor => 2,
            Rounding::TowardZero => 3,
        };
        match (mode, exact, shift) {
            (0, true, true) => self.v_loop::<0, true, true>(x, out),
            (0, true, false) => self.v_loop::<0, true, false>(x, out),
            (0, false, true) => self.v_loop::<0, false, true>(x, out),
            (0, false, false) => self.v_loop::<0, false, false>(x, out),
            (1, true, true) => self.v_loop::<1, true, true>(x, out),
            (1, true, false) => self.v_loop::<1, true, false>(x, out),
            (1, false, true) => self.v_loop::<1, false, true>(x, out),
            (1, false, false) => self.v_loop::<1, false, false>(x, out),
            (2, true, true) => self.v_loop::<2, true, true>(x, out),
            (2, true, false) => self.v_loop::<2, true, false>(x, out),
            (2, false, true) => self.v_loop::<2, false, true>(x, out),
            (2, false, false) => self.v_loop::<2, false, false>(x, out),
            (_, true, true) => self.v_loop::<3, true, true>(x, out),
            (_, true, false) => self.v_loop::<3, true, false>(x, out),
            (_, false, true) => self.v_loop::<3, false, true>(x, out),
            (_, false, false) => self.v_loop::<3, false, false>(x, out),
        }
    }

    fn block_path(&self) -> bool {
        self.code_min.abs() <= BLOCK_CODE_LIMIT && self.code_max.abs() <= BLOCK_CODE_LIMIT
    }

    /// The unclamped code of one sample on the block path (`MODE`: 0
    /// nearest, 1 nearest-even, 2 floor, 3 toward zero).
    #[inline(always)]
    fn code_small<const MODE: u8, const EXACT_INV: bool, const SHIFT: bool>(&self, xi: f64) -> f64 {
        let v = if SHIFT {
            xi + self.offset - self.origin
        } else {
            xi
        };
        let r = if EXACT_INV {
            v * self.inv_lsb_exact
        } else {
            v / self.lsb
        };
        // Two selects (NaN passes through both unchanged).
        let (lo1, hi1) = (self.code_min - 1.0, self.code_max + 1.0);
        let r = if r < lo1 { lo1 } else { r };
        let r = if r > hi1 { hi1 } else { r };
        match MODE {
            0 => round_small(r),
            1 => rne_small(r),
            2 => floor_small(r),
            _ => trunc_small(r),
        }
    }

    #[inline(always)]
    fn v_loop<const MODE: u8, const EXACT_INV: bool, const SHIFT: bool>(
        &self,
        x: &[f64],
        out: &mut [f64],
    ) -> usize {
        let (origin, lsb, cmin, cmax) = (self.origin, self.lsb, self.code_min, self.code_max);
        let mut n = 0usize;
        for (&xi, o) in x.iter().zip(out.iter_mut()) {
            let c = self.code_small::<MODE, EXACT_INV, SHIFT>(xi);
            let lo_clamped = if c < cmin { cmin } else { c };
            let cc = if lo_clamped > cmax { cmax } else { lo_clamped };
            *o = origin + cc * lsb;
            n += usize::from(cc != c);
        }
        n
    }

    #[inline(always)]
    fn q_loop<const MODE: u8, const EXACT_INV: bool>(
        &self,
        x: &[f64],
        out: &mut [f64],
        clipped: &mut [bool],
    ) -> usize {
        let (origin, lsb, cmin, cmax) = (self.origin, self.lsb, self.code_min, self.code_max);
        // Pass 1, f64 only (vectorized): the unclamped code c into `out`.
        for (&xi, o) in x.iter().zip(out.iter_mut()) {
            *o = self.code_small::<MODE, EXACT_INV, true>(xi);
        }
        // Pass 2: saturation, flags and the output value.
        let mut n = 0usize;
        for (o, cl) in out.iter_mut().zip(clipped.iter_mut()) {
            let c = *o;
            let lo_clamped = if c < cmin { cmin } else { c };
            let cc = if lo_clamped > cmax { cmax } else { lo_clamped };
            *o = origin + cc * lsb;
            *cl = cc != c;
            n += usize::from(cc != c);
        }
        n
    }

    /// Quantizes one value.
    #[inline(always)]
    pub fn quantize(&self, x: f64) -> Quantized {
        let v = x + self.offset - self.origin;
        let r = if self.inv_lsb_exact != 0.0 {
            v * self.inv_lsb_exact
        } else {
            v / self.lsb
        };
        let c = self.rounding.apply(r);
        // Plain comparisons (not f64::max/min, whose NaN handling costs extra
        // instructions; c is never NaN here).
        let lo_clamped = if c < self.code_min { self.code_min } else { c };
        let cc = if lo_clamped > self.code_max {
            self.code_max
        } else {
            lo_clamped
        };
        Quantized {
            value: self.origin + cc * self.lsb,
            code: cc,
            clipped: cc != c,
        }
    }
}
