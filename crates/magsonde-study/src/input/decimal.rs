//! Decimal numbers of a data file, parsed to `f64` exactly as `str::parse::<f64>` parses
//! them, faster for the plain decimals a logger writes.
//!
//! A cell `[+-]digits[.digits]` whose digits, read as one integer, give `m ≤ 2⁵³` (at
//! most 19 digits) with `k ≤ 22` fraction digits is `m / 10ᵏ`: both are exact doubles,
//! so the one IEEE division is the correctly rounded value of the decimal, which is what
//! `str::parse` returns (it is correctly rounded too, and takes this same path first:
//! Clinger's fast path). Every other cell (exponents, more digits, `inf`, `nan`, text)
//! goes to `str::parse` itself, so the accepted syntax and every value are the standard
//! library's. Hand-written because a crate's parser has its own syntax (what it accepts
//! and rejects), which would change what a data file may hold.
//!
//! # References
//! - W. D. Clinger (1990), "How to read floating point numbers accurately", *PLDI '90*,
//!   92–101.

/// Powers of ten that are exact doubles.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The largest integer every smaller one of which is an exact double.
const EXACT: u64 = 1 << 53;

/// `cell` as `str::parse::<f64>` reads it (module docs).
///
/// # Errors
/// Where `str::parse` fails.
#[inline]
pub fn parse(cell: &str) -> Result<f64, std::num::ParseFloatError> {
    fast(cell.as_bytes()).map_or_else(|| cell.parse(), Ok)
}

/// The value of a plain decimal whose digits make an integer `m ≤ 2⁵³`; `None` for
/// anything else.
#[inline]
fn fast(b: &[u8]) -> Option<f64> {
    let (negative, digits) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    let mut m: u64 = 0;
    let mut n = 0usize;
    let mut frac: Option<usize> = None;
    for (i, &c) in digits.iter().enumerate() {
        match c {
            b'0'..=b'9' => {
                // 19 digits cannot overflow a u64.
                if n == 19 {
                    return None;
                }
                m = m * 10 + u64::from(c - b'0');
                n += 1;
            }
            b'.' if frac.is_none() && i > 0 => frac = Some(i),
            _ => return None,
        }
    }
    let k = match frac {
        // A point must have digits on both sides.
        Some(i) if i + 1 == digits.len() => return None,
        Some(i) => digits.len() - i - 1,
        None => 0,
    };
    if n == 0 || m > EXACT || k >= POW10.len() {
        return None;
    }
    // m ≤ 2⁵³ converts exactly.
    #[allow(clippy::cast_precision_loss)]
    let v = m as f64 / POW10[k];
    Some(if negative { -v } else { v })
}
