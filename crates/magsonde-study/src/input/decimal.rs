//! Decimal numbers of a data file, parsed to `f64` exactly as `str::parse::<f64>` parses
//! them, faster for the plain decimals a logger writes.
//!
//! A cell `[+-]digits[.digits]` whose digits (but the zeros after `0.`), read as one
//! integer, give `m ≤ 2⁵³` with `k ≤ 22` fraction digits is `m / 10ᵏ`: both are exact
//! doubles, so the one IEEE division is the correctly rounded value of the decimal, which
//! is what `str::parse` returns (it is correctly rounded too, and takes this same path
//! first: Clinger's fast path). A larger `m` of at most 19 digits (the 17 digits of a
//! double printed in full) is multiplied by a 128-bit `5⁻ᵏ` and rounded (to nearest, ties
//! to even) as Eisel and Lemire's method does ([`quotient`]), which is again the correctly
//! rounded value. Every other cell (exponents, more digits, `inf`, `nan`, text) goes to
//! `str::parse` itself, so the accepted syntax and every value are the standard library's.
//! Digits are read a 64-bit word of eight bytes at a time (SWAR, as in Lemire's
//! fast_float). Hand-written because a crate's parser has its own syntax (what it accepts
//! and rejects), which would change what a data file may hold, and because [`plain`]
//! reads a number in place in a line, where the caller checks what ends it.
//!
//! # References
//! - W. D. Clinger (1990), "How to read floating point numbers accurately", *PLDI '90*,
//!   92–101.
//! - D. Lemire (2021), "Number parsing at a gigabyte per second", *Software: Practice and
//!   Experience* 51(8), 1700–1727 (eight digits in one 64-bit word; the product with a
//!   128-bit power of five).
//! - N. Mushtak and D. Lemire (2023), "Fast number parsing without fallback", *Software:
//!   Practice and Experience* (the product is always enough).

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
/// `k ≤ 22`, by Eisel and Lemire's method: one 64 × 64-bit product, rarely two, and no
/// division.
///
/// With `w = m·2ˡ` shifted so that its top bit is set (`l` leading zeros) and the 128-bit
/// `cₖ ≈ 2^(zₖ+127) / 5ᵏ` of [`FIVE_INV`], `m / 10ᵏ ≈ w·cₖ·2^(−l−k−zₖ−127)`. The high 64 bits
/// of `w·cₖ` hold the 54 leading bits of the value (53 and the rounding bit); the low 64
/// bits of `w` times the low half of `cₖ` are added only where the bits below those 54
/// are all ones, so that a carry could reach them. Ties are possible only for `k ≤ 4`
/// (a tie is `(2C+1)·2ʲ·5ᵏ` with `2C+1 ≥ 2⁵³`, so `5ᵏ < 2¹¹`), and there an exact product
/// (the low bits at most 1) on an odd rounding bit rounds to even. Mushtak and Lemire
/// (2023) prove the product is always enough; the tests check the values against
/// `str::parse`, at and beside the midpoints too. The value is a normal double, between
/// 2⁻²¹ and 2⁶⁴.
#[inline(always)]
fn quotient(m: u64, k: usize) -> f64 {
    let lz = m.leading_zeros();
    let w = u128::from(m << lz);
    let c = FIVE_INV[k];
    let mut p = w * (c >> 64);
    // The bits below the 54 kept are all ones: the low half's product may carry into them.
    if (p >> 64) as u64 & 0x1FF == 0x1FF {
        p += (w * (c & u128::from(u64::MAX))) >> 64;
    }
    let (high, low) = ((p >> 64) as u64, p as u64);
    let upper = (high >> 63) as u32;
    let shift = upper + 9;
    let mut mantissa = high >> shift;
    // Exactly halfway (nothing below the rounding bit): round to even, not up.
    if low <= 1 && k <= 4 && mantissa & 3 == 1 && mantissa << shift == high {
        mantissa &= !1;
    }
    mantissa = (mantissa + (mantissa & 1)) >> 1;
    let (k, z) = (k as i64, i64::from(FIVE_BITS[k]));
    let mut e = i64::from(upper) + 11 - i64::from(lz) - k - z;
    if mantissa >= 1 << 53 {
        // Rounded up to the next power of two.
        mantissa = 1 << 52;
        e += 1;
    }
    let biased = u64::try_from(e + 52 + 1023).unwrap_or(0);
    f64::from_bits((biased << 52) | (mantissa & ((1 << 52) - 1)))
}

/// `zₖ`, the bits of `5ᵏ`: the least `z` with `2ᶻ ≥ 5ᵏ`, for `k ≤ 22`.
const FIVE_BITS: [u32; 23] = {
    let mut z = [0u32; 23];
    let mut k = 0;
    while k < 23 {
        let p = 5u64.pow(k as u32);
        // 2^bits ≥ p: the bits of p − 1 (none for p = 1).
        z[k] = 64 - (p - 1).leading_zeros();
        k += 1;
    }
    z
};

/// `5⁻ᵏ` to 128 bits, its top bit set, for `k ≤ 22` ([`FIVE_BITS`]): `2¹²⁷` (exact) for
/// `k = 0`, else `⌊2^(zₖ+127) / 5ᵏ⌋ + 1` (rounded up, as in Lemire's fast_float tables), by
/// long division at compile time.
const FIVE_INV: [u128; 23] = {
    let mut c = [1u128 << 127; 23];
    let mut k = 1;
    while k < 23 {
        let d = 5u64.pow(k as u32);
        // 2⁰ divided by d > 1: quotient 0, remainder 1; then a bit at a time.
        let (mut q, mut rem) = (0u128, 1u64);
        let mut bit = 0;
        while bit < FIVE_BITS[k] + 127 {
            rem <<= 1;
            q <<= 1;
            if rem >= d {
                rem -= d;
                q |= 1;
            }
            bit += 1;
        }
        c[k] = q + 1;
        k += 1;
    }
    c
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
