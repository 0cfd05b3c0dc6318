//! Decimal numbers of a data file, parsed to `f64` exactly as `str::parse::<f64>` parses
//! them, faster for the plain decimals a logger writes.
//!
//! A cell `[+-]digits[.digits]` whose digits (but the zeros after `0.`), read as one
//! integer, give `m ≤ 2⁵³` with `k ≤ 22` fraction digits is `m / 10ᵏ`: both are exact
//! doubles, so the one IEEE division is the correctly rounded value of the decimal, which
//! is what `str::parse` returns (it is correctly rounded too, and takes this same path
//! first: Clinger's fast path). A larger `m` of at most 19 digits (the 17 digits of a
//! double printed in full) is divided in doubles and the result moved to the neighbour an
//! exact 128-bit comparison with the midpoints picks (to nearest, ties to even), which is
//! again the correctly rounded value. Every other cell (exponents, more digits, `inf`,
//! `nan`, text) goes to `str::parse` itself, so the accepted syntax and every value are
//! the standard library's. Digits are read a 64-bit word of eight bytes at a time (SWAR,
//! as in Lemire's fast_float). Hand-written because a crate's parser has its own syntax
//! (what it accepts and rejects), which would change what a data file may hold, and
//! because [`plain`] reads a number in place in a line, where the caller checks what
//! ends it.
//!
//! # References
//! - W. D. Clinger (1990), "How to read floating point numbers accurately", *PLDI '90*,
//!   92–101.
//! - D. Lemire (2021), "Number parsing at a gigabyte per second", *Software: Practice and
//!   Experience* 51(8), 1700–1727 (eight digits in one 64-bit word).

/// Powers of ten that are exact doubles.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The largest integer every smaller one of which is an exact double.
const EXACT: u64 = 1 << 53;

/// The most digits read into a `u64` (19 cannot overflow it).
const MAX_DIGITS: usize = 19;

/// `cell` as `str::parse::<f64>` reads it (module docs).
///
/// # Errors
/// Where `str::parse` fails.
#[inline]
pub fn parse(cell: &str) -> Result<f64, std::num::ParseFloatError> {
    match scan(cell.as_bytes()) {
        Some(s) if s.len == cell.len() => s.value().map_or_else(|| cell.parse(), Ok),
        _ => cell.parse(),
    }
}

/// The plain decimal `[+-]digits[.digits]` at the start of `b`, up to the first byte that
/// does not continue it: its value (what [`parse`] gives those bytes, and finite) and its
/// length. `None` where no plain decimal starts `b` (white space, exponents, text, an
/// empty cell). The caller checks what follows it (a delimiter, a line end) and reads any
/// other cell the general way.
#[inline(always)]
pub(crate) fn plain(b: &[u8]) -> Option<(f64, usize)> {
    let scanned = scan(b)?;
    let len = scanned.len;
    match scanned.value() {
        // `m / 10ᵏ` with `m < 2⁶⁴` is finite.
        Some(v) => Some((v, len)),
        // More digits than the fast path takes: the standard library's value of this
        // plain decimal (ASCII, so UTF-8).
        None => {
            let v = std::str::from_utf8(&b[..len]).ok()?.parse::<f64>().ok()?;
            v.is_finite().then_some((v, len))
        }
    }
}

/// A plain decimal read from the start of a cell.
struct Scanned {
    negative: bool,
    /// The digits as one integer (meaningful when `digits ≤ MAX_DIGITS`).
    m: u64,
    /// How many digits, leaving out the zeros before the first other digit (those after
    /// `0.` too), where all the digits are more than [`MAX_DIGITS`]; else all of them.
    digits: usize,
    /// How many of them follow the point.
    fraction: usize,
    /// The bytes read.
    len: usize,
}

impl Scanned {
    /// `m / 10ᵏ` correctly rounded where its digits fit a `u64` and `k ≤ 22` (module
    /// docs); `None` where `str::parse` is needed.
    #[inline(always)]
    fn value(&self) -> Option<f64> {
        if self.digits > MAX_DIGITS || self.fraction >= POW10.len() {
            return None;
        }
        let v = if self.m <= EXACT {
            // m ≤ 2⁵³ converts exactly.
            #[allow(clippy::cast_precision_loss)]
            let m = self.m as f64;
            m / POW10[self.fraction]
        } else {
            quotient(self.m, self.fraction)
        };
        Some(if self.negative { -v } else { v })
    }
}

/// `m / 10ᵏ` correctly rounded (to nearest, ties to even), for `2⁵³ < m < 2⁶⁴` and
/// `k ≤ 22`: the double division's value, moved to its neighbour while an exact
/// comparison finds the decimal beyond the midpoint between them.
///
/// The division `c = fl(fl(m) / 10ᵏ)` has two roundings, so `c` is within two ulps of the
/// decimal `x = m / 10ᵏ`. With `c = C·2ᵉ`, the midpoint above `c` is `(2C+1)·2ᵉ⁻¹` and the
/// one below `(2C−1)·2ᵉ⁻¹` (`(4C−1)·2ᵉ⁻²` where `C = 2⁵²`, at a power of two). As
/// `10ᵏ = 5ᵏ·2ᵏ`, `x` against `n·2ᶠ` is `m` against `n·5ᵏ·2ᶠ⁺ᵏ`: integers of at most 117
/// bits, compared exactly in 128-bit arithmetic with one multiplication (no division).
/// The value is a normal double, between 2⁻²¹ and 2⁶⁴.
#[inline]
fn quotient(m: u64, k: usize) -> f64 {
    #[allow(clippy::cast_precision_loss)]
    let mut c = m as f64 / POW10[k];
    loop {
        let bits = c.to_bits();
        let fraction = bits & ((1 << 52) - 1);
        let mantissa = fraction | (1 << 52);
        let e = i32::try_from(bits >> 52).unwrap_or(0) - 1075;
        let odd = mantissa & 1 == 1;
        match beside(m, k, 2 * mantissa + 1, e - 1) {
            std::cmp::Ordering::Greater => {
                c = f64::from_bits(bits + 1);
                continue;
            }
            std::cmp::Ordering::Equal => return f64::from_bits(bits + u64::from(odd)),
            std::cmp::Ordering::Less => {}
        }
        let below = if fraction == 0 {
            beside(m, k, 4 * mantissa - 1, e - 2)
        } else {
            beside(m, k, 2 * mantissa - 1, e - 1)
        };
        return match below {
            std::cmp::Ordering::Less => {
                c = f64::from_bits(bits - 1);
                continue;
            }
            std::cmp::Ordering::Equal => f64::from_bits(bits - u64::from(odd)),
            std::cmp::Ordering::Greater => c,
        };
    }
}

/// `m / 10ᵏ` against `n·2ᶠ` (`n < 2⁵⁵`), exactly: `m` against `n·5ᵏ·2ᶠ⁺ᵏ`, whichever side
/// the power of two is on ([`quotient`]).
#[inline(always)]
fn beside(m: u64, k: usize, n: u64, f: i32) -> std::cmp::Ordering {
    let rhs = u128::from(n) * u128::from(POW5[k]);
    let g = f + i32::try_from(k).unwrap_or(0);
    if g >= 0 {
        u128::from(m).cmp(&(rhs << g))
    } else {
        (u128::from(m) << -g).cmp(&rhs)
    }
}

/// Powers of five up to 5²² (all below 2⁵²).
const POW5: [u64; 23] = {
    let mut p = [1u64; 23];
    let mut i = 1;
    while i < 23 {
        p[i] = p[i - 1] * 5;
        i += 1;
    }
    p
};

/// `[+-]digits[.digits]` from the start of `b`, up to the first byte that does not
/// continue it. `None` when no such number starts `b` (a point needs digits on both sides).
#[inline(always)]
fn scan(b: &[u8]) -> Option<Scanned> {
    let (negative, start) = match b.first()? {
        b'-' => (true, 1),
        b'+' => (false, 1),
        _ => (false, 0),
    };
    let mut m = 0u64;
    let mut i = read_digits(b, start, &mut m);
    if i == start {
        return None;
    }
    let mut fraction = 0;
    if b.get(i) == Some(&b'.') {
        let point = i + 1;
        i = read_digits(b, point, &mut m);
        fraction = i - point;
        if fraction == 0 {
            return None;
        }
    }
    // Every digit, less the point.
    let mut digits = i - start - usize::from(fraction > 0);
    if digits > MAX_DIGITS {
        // Zeros before the first other digit are not significant: `0.00030000000000000003`
        // has the 17 digits of `30000000000000003`. The digits after them are at most
        // MAX_DIGITS only when `m`, which they alone make, never wrapped.
        let zeros = b[start..i]
            .iter()
            .take_while(|&&c| c == b'0' || c == b'.')
            .count();
        digits -= zeros - usize::from(b[start..start + zeros].contains(&b'.'));
    }
    Some(Scanned {
        negative,
        m,
        digits,
        fraction,
        len: i,
    })
}

/// Reads the digits of `b` from `i` on into `m` (`m·10ⁿ + digits`, wrapping: exact while
/// the digits that are not leading zeros are at most [`MAX_DIGITS`]), a 64-bit word of
/// eight bytes at a time where eight bytes are left. Returns the index after them.
#[inline(always)]
fn read_digits(b: &[u8], mut i: usize, m: &mut u64) -> usize {
    while let Some(word) = b.get(i..i + 8).and_then(|w| w.try_into().ok()) {
        let word = u64::from_le_bytes(word);
        let n = digit_run(word);
        if n == 8 {
            *m = m
                .wrapping_mul(100_000_000)
                .wrapping_add(leading_digits(word, 8));
            i += 8;
            continue;
        }
        if n > 0 {
            *m = m
                .wrapping_mul(POW10_INT[n])
                .wrapping_add(leading_digits(word, n));
        }
        return i + n;
    }
    while let Some(&c) = b.get(i) {
        if !c.is_ascii_digit() {
            break;
        }
        *m = m.wrapping_mul(10).wrapping_add(u64::from(c - b'0'));
        i += 1;
    }
    i
}

/// Powers of ten up to 10⁸ as integers.
const POW10_INT: [u64; 9] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
];

/// How many of the eight bytes of `word` (the first is its lowest byte) are ASCII digits
/// before the first that is not.
#[inline(always)]
fn digit_run(word: u64) -> usize {
    const LOW7: u64 = 0x7F7F_7F7F_7F7F_7F7F;
    const HIGH: u64 = 0x8080_8080_8080_8080;
    // A digit byte becomes 0..=9; every other byte a value ≥ 10, whose high bit is set
    // in `v | ((v & 0x7F) + 0x76)` (no sum carries into the next byte).
    let v = word ^ 0x3030_3030_3030_3030;
    let not_digit = (v | ((v & LOW7) + 0x7676_7676_7676_7676)) & HIGH;
    (not_digit.trailing_zeros() / 8) as usize
}

/// The value of the first `n` (1 to 8) bytes of `word`, which are ASCII digits.
#[inline(always)]
fn leading_digits(word: u64, n: usize) -> u64 {
    // The digits' values, moved to the top bytes; the bytes below them become leading
    // zeros. A byte after the digits may borrow in the subtraction, but only from bytes
    // above it, which the shift drops.
    let v = word.wrapping_sub(0x3030_3030_3030_3030) << (8 * (8 - n));
    // Pairs, then fours, then all eight (the first digit is the lowest byte).
    let v = v * 10 + (v >> 8);
    let mask = 0x0000_00FF_0000_00FF;
    (v & mask)
        .wrapping_mul(100 + (1_000_000 << 32))
        .wrapping_add(((v >> 16) & mask).wrapping_mul(1 + (10_000 << 32)))
        >> 32
}
