//! The sentences of the frequency analysis: the one place that words the typed reasons
//! `magsonde_est::rate_models` returns (the verdict's [`VerdictReason`], the latency's
//! [`LatencyReason`], a misfit's [`MisfitHint`]s, a skipped model's [`SkipReason`]).
//! The text report, report.html and the `calibrate --json` document
//! ([`crate::json`]) all take their sentences from here.
//!
//! Numbers go through [`crate::format`]: [`num`] for fixed decimals (a statistic Λ and a
//! Δχ² to 3 and 2, R to 4, a mount angle to 3, a cutoff to 4 in Hz), [`p_relation`] for
//! every p-value after "p".

use magsonde_est::rate_models::{
    FailingParts, LatencyReason, Misfit, MisfitHint, Param, RolloffChoice, SkipReason,
    VerdictReason,
};

use magsonde_study::options::{Flags, Message, Opt};

use crate::format::{num, p_relation};

/// The one sentence with the numbers that says why the verdict is what it is.
///
/// ```
/// use magsonde_est::rate_models::VerdictReason;
/// use magsonde_report::verdict::reason;
/// let why = VerdictReason::Withheld { because: "bias changes between rates".into() };
/// assert_eq!(reason(&why), "verdict withheld: bias changes between rates");
/// ```
#[must_use]
pub fn reason(r: &VerdictReason) -> String {
    match r {
        VerdictReason::Misfit(m) => misfit(m),
        VerdictReason::NoEligibleRolloff { lrt } => format!(
            "the constant is rejected against first_order_scaled (Λ = {}, p {}), but every \
             roll-off model has a parameter at the bound of its range, so none is reported",
            num(lrt.statistic, 3),
            p_relation(lrt.p_value)
        ),
        VerdictReason::OneRate => "data at one spin rate: a roll-off and a mount error (or Eq \
                                   5) multiply the amplitude slope by one constant and read \
                                   the same there; record at least two more spin rates"
            .into(),
        VerdictReason::TooFewObservations => {
            "too few observations to fit both constant and first_order_scaled".into()
        }
        VerdictReason::Rolloff {
            lrt,
            choice,
            cutoff,
            has_phase,
        } => format!(
            "the ratio{} changes with spin rate: the constant is rejected against \
             first_order_scaled (Λ = {}, p {}, ½χ²₀ + ½χ²₁); roll-off model {}; {}",
            if *has_phase { " or the phase" } else { "" },
            num(lrt.statistic, 3),
            p_relation(lrt.p_value),
            choice_text(choice),
            cutoff_text(cutoff.as_ref())
        ),
        VerdictReason::ConstantBeatsRolloff {
            lrt,
            delta_chi2,
            q2,
            ratio,
            mount_deg,
            cutoff,
        } => {
            let or_na = |v: Option<f64>, d: usize| v.map_or("n/a".to_owned(), |v| num(v, d));
            format!(
                "the ratio does not change with spin rate (constant vs first_order_scaled: \
                 Λ = {}, p {}) and a roll-off alone fits worse than a constant \
                 (Δχ² = {} > {}); R = {}, implied mount angle {}°; {}",
                num(lrt.statistic, 3),
                p_relation(lrt.p_value),
                num(*delta_chi2, 2),
                num(*q2, 2),
                or_na(*ratio, 4),
                or_na(*mount_deg, 3),
                cutoff_text(cutoff.as_ref())
            )
        }
        VerdictReason::RatioIsOne { ratio, cutoff, .. } => format!(
            "R = {} is consistent with 1 at every rate: neither a roll-off nor a mount error \
             is resolved; {} (95 %)",
            num(*ratio, 4),
            cutoff_text(cutoff.as_ref())
        ),
        VerdictReason::NotResolved {
            lrt,
            constant_fits,
            cutoff,
        } => format!(
            "no roll-off is detected (Λ = {}, p {}), but a roll-off alone cannot be excluded \
             either{}; {}",
            num(lrt.statistic, 3),
            p_relation(lrt.p_value),
            if *constant_fits {
                ""
            } else {
                ", and the constant does not fit"
            },
            cutoff_text(cutoff.as_ref())
        ),
        VerdictReason::Withheld { because } => format!("verdict withheld: {because}"),
    }
}

/// The cutoff as the verdict states it: `fc = 15.9871 Hz [15.8, 16.2]`, `fc > 220.0712 Hz`
/// (a one-sided bound) or `fc unresolved`.
fn cutoff_text(p: Option<&Param>) -> String {
    match p.map(|p| (p.estimate, p.ci)) {
        Some((_, [Some(lo), None])) => format!("fc > {} Hz", num(lo, 4)),
        Some((Some(e), [Some(lo), Some(hi)])) => {
            format!("fc = {} Hz [{}, {}]", num(e, 4), num(lo, 4), num(hi, 4))
        }
        _ => "fc unresolved".into(),
    }
}

/// The rule that chose the roll-off model, as applied.
fn choice_text(c: &RolloffChoice) -> String {
    let name = c.model.as_str();
    let mut s = if c.within == 1 {
        format!("{name}, the least AICc and the only roll-off model within ΔAICc ≤ 2")
    } else if c.model == c.least {
        format!(
            "{name}, the least AICc and the fewest parameters (k = {}) of the {} roll-off \
             models within ΔAICc ≤ 2",
            c.k, c.within
        )
    } else {
        format!(
            "{name}, the fewest parameters (k = {}) of the {} roll-off models within \
             ΔAICc ≤ 2 of the least ({})",
            c.k,
            c.within,
            c.least.as_str()
        )
    };
    if !c.excluded.is_empty() {
        let names: Vec<&str> = c.excluded.iter().map(|m| m.as_str()).collect();
        s.push_str(&format!(
            " ({} left out: a parameter at its bound)",
            names.join(", ")
        ));
    }
    s
}

/// The misfit sentence: the model, its p, the failing part, the worst residuals and the
/// hints.
fn misfit(m: &Misfit) -> String {
    let part = match m.failing {
        FailingParts::Gain => "the ratios fail",
        FailingParts::Phase => "the phase lags fail",
        FailingParts::Each => "the ratios and the phase lags each fail",
        FailingParts::Together => "neither part fails alone, together they do",
    };
    let worst: Vec<String> = m
        .worst
        .iter()
        .map(|r| format!("{} at {} Hz: {:+.1}", r.part, num(r.spin_hz, 4), r.z))
        .collect();
    let mut parts = format!("χ²_gain = {} over {} ratios", num(m.chi2_gain, 1), m.n_gain);
    if m.n_phase > 0 {
        parts.push_str(&format!(
            ", χ²_phase = {} over {} lags",
            num(m.chi2_phase, 1),
            m.n_phase
        ));
    }
    let hints: Vec<String> = m.hints.iter().map(|h| hint(*h)).collect();
    format!(
        "no model fits: the best, {} (least AICc), has lack-of-fit p {} < {}; {part} \
         ({parts}); largest standardized residuals: {}; try {}",
        m.model.as_str(),
        p_relation(m.p_lack_of_fit),
        m.threshold,
        worst.join(", "),
        hints.join("; ")
    )
}

/// What to try, with the `magsonde calibrate` option that tries it, spelled as the
/// documents spell options ([`Flags`]).
///
/// ```
/// use magsonde_est::rate_models::MisfitHint;
/// use magsonde_report::verdict::hint;
/// assert_eq!(hint(MisfitHint::TimeUnit), "the time unit, which scales every spin rate (--time-unit)");
/// ```
#[must_use]
pub fn hint(h: MisfitHint) -> String {
    let m = match h {
        MisfitHint::ReadoutDelay => {
            Message::from("a read-out delay (ADC group delay, buffering): ")
                .setting(Opt::Latency, "free")
        }
        MisfitHint::SecondOrder => {
            Message::from("a second-order sensor (see the second_order fit)")
        }
        MisfitHint::RollReference => {
            Message::from("the roll reference: its sign and its encoder offset (")
                .option(Opt::RollOffsetDeg)
                .text(")")
        }
        MisfitHint::TimeUnit => Message::from("the time unit, which scales every spin rate (")
            .option(Opt::TimeUnit)
            .text(")"),
    };
    m.spelled(&Flags)
}

/// How the latency τ entered the analysis, and why: the rule and the numbers it was
/// applied to.
///
/// ```
/// use magsonde_est::rate_models::LatencyReason;
/// use magsonde_report::verdict::latency_reason;
/// assert_eq!(latency_reason(&LatencyReason::Given { seconds: 0.002 }), "the given τ = 0.002 s");
/// ```
#[must_use]
pub fn latency_reason(r: &LatencyReason) -> String {
    match *r {
        LatencyReason::Given { seconds } => format!("the given τ = {seconds} s"),
        LatencyReason::AsAsked { phase_rates } => {
            format!("a free parameter, as asked (phases at {phase_rates} rates)")
        }
        LatencyReason::NoPhases => {
            "no phase lags (no roll reference): τ does not enter the ratios".into()
        }
        LatencyReason::Identifiable {
            phase_rates,
            need,
            known_offset,
        } => format!(
            "phases at {phase_rates} rates (τ is fitted by default from phases at ≥ {need} \
             rates{})",
            if known_offset {
                " with a known encoder offset"
            } else {
                ""
            }
        ),
        LatencyReason::TooFewPhaseRates { phase_rates, need } => format!(
            "phases at {phase_rates} rate(s), fewer than the {need} needed to fit τ beside \
             the encoder offset and the cutoff; a read-out delay would read as roll-off phase"
        ),
    }
}

/// Why a model was not fitted.
///
/// ```
/// use magsonde_est::rate_models::SkipReason;
/// use magsonde_report::verdict::skip_reason;
/// let r = SkipReason::TooFewObservations { k: 3, n: 2 };
/// assert_eq!(skip_reason(&r), "3 free parameters but only 2 observations");
/// ```
#[must_use]
pub fn skip_reason(r: &SkipReason) -> String {
    match *r {
        SkipReason::TooFewObservations { k, n } => {
            format!("{k} free parameters but only {n} observations")
        }
    }
}
