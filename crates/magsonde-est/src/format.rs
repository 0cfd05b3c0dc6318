//! The one p-value rule of every output: report's tables and sentences
//! (`magsonde_report::format` re-exports it, and words est's typed verdicts with it), and
//! the text still written below report: est's outlier reasons (`outliers::Removal::reason`,
//! `outliers::Downweight::reason`) and study's warnings. Four decimals from 10⁻⁴ up, two
//! significant digits below, `< 1e-300` for a tail that underflows to 0, `—` when the
//! p-value is undefined.

/// A p-value as a table cell: `0.0123`, `1.4e-7`, `< 1e-300` (underflow), `—` (undefined).
///
/// ```
/// use magsonde_est::format::p_value;
/// assert_eq!(p_value(0.5), "0.5000");
/// assert_eq!(p_value(1.4e-7), "1.4e-7");
/// assert_eq!(p_value(0.0), "< 1e-300");
/// assert_eq!(p_value(f64::NAN), "—");
/// ```
#[must_use]
pub fn p_value(p: f64) -> String {
    if !p.is_finite() {
        "—".to_owned()
    } else if p <= 0.0 {
        "< 1e-300".to_owned()
    } else if p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

/// A p-value after "p" in a sentence: `= 0.0123`, `= 1.4e-7`, `< 1e-300`, `= —`.
///
/// ```
/// use magsonde_est::format::p_relation;
/// assert_eq!(format!("p {}", p_relation(0.0123)), "p = 0.0123");
/// assert_eq!(format!("p {}", p_relation(0.0)), "p < 1e-300");
/// ```
#[must_use]
pub fn p_relation(p: f64) -> String {
    let v = p_value(p);
    if v.starts_with('<') {
        v
    } else {
        format!("= {v}")
    }
}
