//! The sentences of the calibration's warnings ([`magsonde_study::recorded::Warning`]):
//! a warning that study keeps typed with its numbers is worded here, with [`num`] (a slope
//! and a rate to 4 decimals, θ₂ to 3, degrees from radians to 2) and the one p-value rule
//! of [`crate::format`]; the others keep the sentence study wrote. The
//! terminal, the text report and the `calibrate --json` document ([`crate::json`]) all
//! take a warning's sentence from here: [`worded`] with the options it names typed (the
//! monitor of a workflow spells them as its edge does: flags in the CLI, keywords in
//! Python), [`message`] spelled as the documents spell them (flags).

use magsonde_study::options::{Flags, Message, Opt};
use magsonde_study::recorded::{Warning, WarningText};

use crate::format::{num, p_relation};

/// The sentence of a warning, its options spelled as the documents spell them
/// ([`Flags`]).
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
    worded(w).spelled(&Flags)
}

/// The sentence of a warning, with the options it names.
#[must_use]
pub fn worded(w: &Warning) -> Message {
    match &w.message {
        WarningText::Worded(m) => m.clone(),
        WarningText::OrthogonalSlope {
            subject,
            slope,
            p_value,
        } => Message::from(format!(
            "{subject}: the averages depend on cos θm (slope {}, p {}), which an orthogonal \
             sensor's do not: is the sensor inclined (",
            num(*slope, 4),
            p_relation(*p_value)
        ))
        .setting(Opt::Sensor, "inclined")
        .text(" ")
        .setting(Opt::MountDeg, "…")
        .text(")?"),
        WarningText::AnglesLookLikeRadians { largest } => format!(
            "every angle_deg lies within ±2π (largest |angle| {largest}): are the angles in \
             radians? magsonde reads degrees"
        )
        .into(),
        WarningText::MountLooksLikeRadians { mount_deg } => format!(
            "the mount angle is {mount_deg}°, below 2°: is it in radians ({mount_deg} rad = \
             {}°)? magsonde reads degrees",
            num(mount_deg.to_degrees(), 2)
        )
        .into(),
        WarningText::OneRateJointFit {
            mount_deg,
            std_error,
        } => format!(
            "the joint (b, Sf, θ2) fit gives θ2 = {}° ± {}°, but at one spin rate a roll-off \
             (or Eq 5) reads the same as a mount error: record other spin rates to tell them \
             apart",
            num(*mount_deg, 3),
            num(*std_error, 3)
        )
        .into(),
        WarningText::RobustNotConverged {
            spin_hz,
            lines,
            max_iter,
        } => Message::from(format!(
            "rate {} Hz: robust IRLS of the {} line(s) did not converge in {max_iter} \
             iterations; the estimates are its last iterate (converged: false): raise the \
             iteration limit (",
            num(*spin_hz, 4),
            lines.join(", ")
        ))
        .option(Opt::MaxIter)
        .text(") or use another outlier policy"),
        WarningText::NoPhase { spin_hz } => format!(
            "rate {} Hz: no record has a significant amplitude and a roll reference, so this \
             rate has no phase lag",
            num(*spin_hz, 4)
        )
        .into(),
        WarningText::RateLeftOut { spin_hz, n } => format!(
            "rate {} Hz: the ratio has no standard error ({n} records); left out of the \
             frequency analysis",
            num(*spin_hz, 4)
        )
        .into(),
    }
}
