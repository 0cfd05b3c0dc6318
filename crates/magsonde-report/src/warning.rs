//! The sentences of the calibration's warnings ([`magsonde_study::recorded::Warning`]):
//! a warning that study keeps typed with its numbers is worded here, with the one
//! p-value rule of [`crate::format`]; the others keep the sentence study wrote. The
//! terminal, the text report and the `calibrate --json` document ([`crate::json`]) all
//! take a warning's sentence from [`message`].

use magsonde_study::recorded::{Warning, WarningText};

use crate::format::{num, p_relation};

/// The sentence of a warning.
///
/// ```
/// use magsonde_study::recorded::{Warning, WarningCode, WarningText};
/// use magsonde_report::warning::message;
/// let w = Warning {
///     code: WarningCode::OrthogonalSlope,
///     message: WarningText::OrthogonalSlope { subject: "t.csv".into(), slope: 9.81, p_value: 1e-6 },
/// };
/// assert_eq!(
///     message(&w),
///     "t.csv: the averages depend on cos θm (slope 9.8100, p = 1.0e-6), which an orthogonal \
///      sensor's do not: is the sensor inclined (--sensor inclined --mount-deg …)?"
/// );
/// ```
#[must_use]
pub fn message(w: &Warning) -> String {
    match &w.message {
        WarningText::Worded(s) => s.clone(),
        WarningText::OrthogonalSlope {
            subject,
            slope,
            p_value,
        } => format!(
            "{subject}: the averages depend on cos θm (slope {}, p {}), which an orthogonal \
             sensor's do not: is the sensor inclined (--sensor inclined --mount-deg …)?",
            num(*slope, 4),
            p_relation(*p_value)
        ),
    }
}
