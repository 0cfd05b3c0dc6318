//! The report of `magsonde calibrate` on a recorded multi-rate experiment
//! ([`magsonde_study::recorded::RecordedAnalysis`]), as a [`Document`] rendered to text
//! and to Markdown (report.html) from one source:
//!
//! 1. the verdict first, in a box: the explanation with its model and evidence, the
//!    one-sentence answer, the cutoff or mount angle with its interval, the reason, the
//!    rate to record next and every warning;
//! 2. the per-rate magnitude and phase table (ISO 16063-11 style, U with k = 2) with units
//!    in its headers;
//! 3. the frequency models: one table of χ², dof, lack-of-fit p, AICc and BIC, one of
//!    every parameter with its unit, standard error and 95 % interval, and the test;
//! 4. the pooled calibration (with `--pool`).
//!
//! The per-rate table's notes name the records left out of the amplitude line for samples
//! at the ADC rails; a verdict withheld for a suspicious input reads `undecided` with the
//! reason (the JSON keeps the withheld one).
//!
//! Units: "out" is the data's output unit (ADC bits for a MAGSONDE), "field" the unit
//! of `--field` (gauss in ARL-MR-524).

use magsonde_est::rate_models::{
    Explanation, ModelFit, ModelName, Param, ParamName, RateAnalysis, Verdict,
};
use magsonde_study::options::{Flags, Opt, Spell};
use magsonde_study::recorded::RecordedAnalysis;

use crate::doc::{Block, Document, Table};
use crate::format::{num, opt_num, p_relation, p_value, short};
use crate::verdict;

/// The scale factors' unit in table headers.
const SF_UNIT: &str = "out/field";

fn ci(p: &Param, prec: usize) -> String {
    let interval = interval(p, prec);
    match p.at_bound {
        Some(b) => format!("{interval}  at bound ({})", b.as_str()),
        None => interval,
    }
}

fn interval(p: &Param, prec: usize) -> String {
    match p.ci {
        [Some(lo), None] => format!("> {} (one-sided 95 %)", num(lo, prec)),
        [Some(lo), Some(hi)] => format!("[{}, {}]", num(lo, prec), num(hi, prec)),
        _ => {
            if p.fixed {
                "fixed".to_owned()
            } else {
                "—".to_owned()
            }
        }
    }
}

/// A parameter's name with its unit, as the model table shows it.
fn param_label(name: ParamName) -> String {
    let unit = match name {
        ParamName::Ratio | ParamName::Scale | ParamName::Damping => "",
        ParamName::MountDeg | ParamName::PhaseOffsetDeg => " (°)",
        ParamName::CutoffHz => " (Hz)",
        ParamName::LatencyS => " (s)",
    };
    format!("{}{unit}", name.as_str())
}

fn precision(name: ParamName) -> usize {
    if name == ParamName::LatencyS { 6 } else { 4 }
}

/// The verdict's title line: `Verdict: ROLLOFF (model first_order; evidence both)`.
fn verdict_title(title: &str, v: &Verdict) -> String {
    let model = v.model.map_or("—", |m| m.as_str());
    let evidence = v.evidence.map_or("—", |e| e.as_str());
    format!(
        "{title}: {} (model {model}; evidence {evidence})",
        v.explanation.as_str().to_uppercase()
    )
}

/// The verdict model's key number with its interval: the cutoff of a roll-off model, the
/// implied mount angle of the constant; none for `misfit` and `undecided`.
fn key_number(f: &RateAnalysis) -> Option<String> {
    // A misfit (or undecided) verdict claims no number.
    if !matches!(
        f.verdict.explanation,
        Explanation::Rolloff | Explanation::Constant
    ) {
        return None;
    }
    let m = f.verdict.model.and_then(|m| f.model(m))?;
    let (name, label) = if m.params.get(ParamName::CutoffHz).is_some() {
        (ParamName::CutoffHz, "cutoff fc")
    } else {
        (ParamName::MountDeg, "implied mount angle θ2′")
    };
    let p = m.params.get(name)?;
    let unit = if name == ParamName::CutoffHz {
        " Hz"
    } else {
        "°"
    };
    let value = match (p.estimate, p.ci) {
        (_, [Some(lo), None]) => format!("> {}{unit} (one-sided 95 %)", num(lo, 4)),
        (Some(e), [Some(lo), Some(hi)]) => format!(
            "{}{unit}, 95 % interval [{}, {}]{unit}",
            num(e, 4),
            num(lo, 4),
            num(hi, 4)
        ),
        (Some(e), _) => format!("{}{unit}", num(e, 4)),
        (None, _) => return None,
    };
    Some(format!("{label} = {value} (model {})", m.name.as_str()))
}

/// The answer to ARL-MR-524's question in one sentence.
fn answer(f: &RateAnalysis) -> String {
    let v = &f.verdict;
    let model = v.model.map_or("a low-pass", |m| m.as_str());
    // R's interval under the constant model holds 1: no disagreement to explain.
    let ratio_is_one = f
        .model(ModelName::Constant)
        .and_then(|m| m.params.get(ParamName::Ratio))
        .is_some_and(|p| matches!(p.ci, [Some(lo), Some(hi)] if lo <= 1.0 && 1.0 <= hi));
    match v.explanation {
        Explanation::Constant if ratio_is_one => "Answer: no roll-off, and no disagreement: R \
             does not change with spin rate and is consistent with 1, so the two scale \
             factors agree."
            .to_owned(),
        Explanation::Rolloff => format!(
            "Answer: a roll-off. The scale factors disagree because the sensor's bandwidth is \
             too low for the spin rate: R (and the phase lag) change with spin rate as a \
             {model} low-pass does."
        ),
        Explanation::Constant => "Answer: no roll-off. R does not change with spin rate: a \
             mount-angle error (or Eq 5's two scale factors), not the bandwidth."
            .to_owned(),
        Explanation::Undecided => "Answer: not yet. These data cannot tell a roll-off from a \
             mount error; the reason and the next rate to record follow."
            .to_owned(),
        Explanation::Misfit => "Answer: none. No model fits these data, so neither a \
             roll-off nor a mount error is reported; the reason says which part fails and \
             what to try."
            .to_owned(),
    }
}

/// The estimated τ of the verdict's model: `; first_order: τ = 2.712 ms [2.660, 2.763]`.
fn verdict_latency(f: &RateAnalysis) -> String {
    let tau = f
        .verdict
        .model
        .and_then(|m| f.model(m))
        .and_then(|m| Some((m.name, m.params.get(ParamName::LatencyS)?)))
        .filter(|(_, p)| !p.fixed);
    let ms = |v: Option<f64>| opt_num(v.map(|v| v * 1e3), 3);
    match tau {
        Some((name, p)) => format!(
            "; {}: τ = {} ms [{}, {}]",
            name.as_str(),
            ms(p.estimate),
            ms(p.ci[0]),
            ms(p.ci[1])
        ),
        None => String::new(),
    }
}

/// The latency line: how τ was treated and why, and the verdict model's τ.
fn latency_line(f: &RateAnalysis) -> String {
    format!(
        "latency τ {}: {}{}",
        f.latency.mode.as_str().replace('_', " "),
        verdict::latency_reason(&f.latency.reason),
        verdict_latency(f)
    )
}

/// The boxed verdict: its title, the answer, the key number, the reason, the latency,
/// the unscaled or the rescaled verdict, the next rate and the warnings.
fn verdict_box(f: &RateAnalysis, warnings: &[String]) -> Block {
    let mut lines = vec![answer(f)];
    lines.extend(key_number(f));
    lines.push(verdict::reason(&f.verdict.reason));
    lines.push(latency_line(f));
    let other = [
        ("Without rescaling", &f.verdict_without_rescaling),
        (
            "χ²-rescaled, for reference only (the best model does not fit)",
            &f.rescaled_verdict,
        ),
    ];
    for (title, v) in other {
        if let Some(v) = v {
            lines.push(format!(
                "{} — {}",
                verdict_title(title, v),
                verdict::reason(&v.reason)
            ));
        }
    }
    lines.extend(next_rate(f));
    lines.extend(warnings.iter().map(|w| format!("warning: {w}")));
    Block::Callout {
        title: verdict_title("Verdict", &f.verdict),
        lines,
    }
}

fn next_rate(f: &RateAnalysis) -> Option<String> {
    f.next_rate.as_ref().map(|n| {
        format!(
            "Next rate: record at {} Hz (predicted Δχ² {} between {} and {})",
            num(n.best_hz, 3),
            num(n.best_delta_chi2, 2),
            n.models[0].as_str(),
            n.models[1].as_str()
        )
    })
}

/// The per-rate magnitude and phase table.
fn rate_table(a: &RecordedAnalysis) -> Table {
    let headers = [
        "f\n(Hz)".to_owned(),
        "records".to_owned(),
        format!("Sf_avg\n({SF_UNIT})"),
        format!("Sf_amp\n({SF_UNIT})"),
        "R".to_owned(),
        "U(R)".to_owned(),
        "lag\n(°)".to_owned(),
        "U(lag)\n(°)".to_owned(),
    ];
    let rows = a
        .rates
        .iter()
        .map(|r| {
            let row = &r.row;
            vec![
                // The rate as written in the data (the records' mean when they differ).
                short(row.spin_hz),
                row.n.to_string(),
                opt_num(row.sf_avg.map(|e| e.value), 3),
                num(row.sf_amp.value, 3),
                opt_num(row.ratio.map(|r| r.value), 5),
                opt_num(row.ratio.map(|r| r.u), 5),
                opt_num(row.phase_lag_deg.map(|p| p.value), 3),
                opt_num(row.phase_lag_deg.map(|p| p.u), 3),
            ]
        })
        .collect();
    let mut notes = vec![format!(
        "R = Sf_amp/|Sf_avg|; lag: the output behind the roll reference; U: expanded \
         uncertainty, k = 2; out: the data's output unit (ADC bits for a MAGSONDE); \
         field: the unit of {} (gauss in ARL-MR-524).",
        Flags.option(Opt::Field)
    )];
    notes.extend(clipped_notes(a));
    Table {
        headers: headers.into(),
        rows,
        notes,
        label_columns: 0,
    }
}

/// The models' fit statistics.
fn model_table(f: &RateAnalysis) -> Table {
    let mut rows: Vec<Vec<String>> = f
        .models
        .iter()
        .map(|m| {
            vec![
                // A fit with a parameter at a bound is marked where its statistics stand.
                if m.at_bound() {
                    format!("{} (at bound)", m.name.as_str())
                } else {
                    m.name.as_str().to_owned()
                },
                num(m.chi2, 3),
                m.dof.to_string(),
                m.p_lack_of_fit.map_or_else(|| "—".to_owned(), p_value),
                opt_num(m.aicc, 3),
                num(m.bic, 3),
            ]
        })
        .collect();
    for (m, why) in &f.skipped {
        rows.push(vec![
            m.as_str().to_owned(),
            format!("not fitted: {}", verdict::skip_reason(why)),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
        ]);
    }
    Table {
        headers: ["model", "χ²", "dof", "lack-of-fit p", "AICc", "BIC"]
            .map(str::to_owned)
            .into(),
        rows,
        notes: vec![format!(
            "{} rates, {}; weighted least squares with the per-rate standard errors",
            f.n_rates,
            if f.has_phase {
                "ratios and phase lags"
            } else {
                "ratios only (no roll reference)"
            }
        )],
        label_columns: 1,
    }
}

/// Every model's parameters.
fn param_table(models: &[ModelFit]) -> Table {
    let rows = models
        .iter()
        .flat_map(|m| {
            m.params.0.iter().map(move |(name, p)| {
                let prec = precision(*name);
                vec![
                    m.name.as_str().to_owned(),
                    param_label(*name),
                    opt_num(p.estimate, prec),
                    opt_num(p.std_err, prec),
                    ci(p, prec),
                ]
            })
        })
        .collect();
    Table {
        headers: [
            "model",
            "parameter",
            "estimate",
            "std. error",
            "95 % interval",
        ]
        .map(str::to_owned)
        .into(),
        rows,
        notes: Vec::new(),
        label_columns: 2,
    }
}

/// One note per rate with records at the ADC rails: those left out of the amplitude line,
/// and those kept in it.
fn clipped_notes(a: &RecordedAnalysis) -> Vec<String> {
    let mut notes = Vec::new();
    for r in &a.rates {
        for (list, what) in [
            (
                &r.clipped_left_out,
                "left out of the amplitude line (samples at the ADC rails)",
            ),
            (
                &r.clipped_kept,
                "at the ADC rails but kept in the amplitude line",
            ),
        ] {
            if !list.is_empty() {
                let names: Vec<String> = list.iter().map(|(f, id)| format!("{f} {id}")).collect();
                notes.push(format!(
                    "{} Hz: record(s) {what}: {}",
                    short(r.spin_hz),
                    names.join(", ")
                ));
            }
        }
    }
    notes
}

/// The boundary test's line.
fn test_line(f: &RateAnalysis) -> Option<Block> {
    let t = f.verdict.lrt.as_ref()?;
    Some(Block::Para(format!(
        "constant vs first_order_scaled: Λ = {}, p {} (½χ²₀ + ½χ²₁){}",
        num(t.statistic, 3),
        p_relation(t.p_value),
        if t.scale != 1.0 {
            format!(", rescaled by χ²/dof = {}", num(t.scale, 3))
        } else {
            String::new()
        }
    )))
}

/// The frequency note of a time series at one spin rate: the verdict (`undecided`) and
/// the rate to record next.
pub fn one_rate_section(f: &RateAnalysis) -> String {
    let mut lines = vec![verdict::reason(&f.verdict.reason)];
    lines.extend(next_rate(f));
    let doc = Document(vec![Block::Callout {
        title: verdict_title("Verdict", &f.verdict),
        lines,
    }]);
    format!("\nFrequency analysis (one spin rate)\n{}", doc.to_text())
}

/// The report of a recorded multi-rate experiment (module docs), for the data set `name`.
pub fn document(name: &str, a: &RecordedAnalysis) -> Document {
    let warnings: Vec<String> = a.warnings.iter().map(crate::warning::message).collect();
    let mut blocks = vec![Block::Heading(
        2,
        format!("{name}: calibration per spin rate"),
    )];
    if let Some(f) = &a.frequency {
        blocks.push(verdict_box(f, &warnings));
    } else if !warnings.is_empty() {
        blocks.push(Block::Callout {
            title: "Warnings".to_owned(),
            lines: warnings,
        });
    }
    blocks.push(Block::Table(rate_table(a)));
    if let Some(f) = &a.frequency {
        blocks.push(Block::Heading(
            2,
            "Frequency analysis: R(f) and the phase lag against spin rate".to_owned(),
        ));
        blocks.push(Block::Table(model_table(f)));
        blocks.push(Block::Table(param_table(&f.models)));
        blocks.extend(test_line(f));
    }

    if let Some(p) = &a.pooled {
        blocks.push(Block::Heading(
            2,
            format!("Pooled over every rate ({})", Flags.switch(Opt::Pool)),
        ));
        let mut text = format!(
            "Sf_amp {}  Sf_avg {}  R {}",
            num(p.sf_amplitude.value, 3),
            opt_num(p.sf_average.map(|e| e.value), 3),
            opt_num(p.ratio.map(|r| r.ratio.value), 5)
        );
        if let Some(j) = &p.joint_mount {
            text.push_str(&format!(
                "; joint (b, Sf, θ2): θ2 = {} ± {}°: pooled over rates, a roll-off reads as a \
                 mount error",
                num(j.mount_deg.value, 3),
                num(j.mount_deg.std_error, 3)
            ));
        }
        blocks.push(Block::Para(text));
    }
    Document(blocks)
}

/// The text report ([`document`] as plain text).
pub fn text_section(name: &str, a: &RecordedAnalysis) -> String {
    document(name, a).to_text()
}

#[cfg(test)]
mod tests {
    use super::*;
    use magsonde_est::calib::SensorGeometry;
    use magsonde_study::input::{self, Data};
    use magsonde_study::recorded::{RecordedConfig, analyze_recording};
    use std::path::Path;

    #[test]
    fn renders_the_table_models_and_verdict() {
        // Written by tests/reference/recording.py --model mount --true-mount-deg 72 --seed 2.
        let text = include_str!("../../magsonde-study/tests/data/rec_mount.csv");
        let Data::Series(recs) = input::parse(Path::new("rec_mount.csv"), text).unwrap() else {
            panic!("a time series");
        };
        let cfg = RecordedConfig::new(SensorGeometry::Inclined { mount_deg: 75.0 });
        let a = analyze_recording(&recs, &cfg).unwrap();
        let s = text_section("rec_mount", &a);
        for want in [
            "rec_mount: calibration per spin rate",
            "U(R)",
            "first_order_scaled",
            "cutoff_hz (Hz)",
            "(one-sided 95 %)",
            "Verdict: CONSTANT",
            "implied mount angle",
            "latency τ estimated: phases at 4 rates",
        ] {
            assert!(s.contains(want), "{want}\n{s}");
        }
        assert_eq!(
            s.lines().filter(|l| l.contains("       12  ")).count(),
            4,
            "{s}"
        );
        // The verdict comes before the tables.
        assert!(s.find("Verdict: CONSTANT") < s.find("(out/field)"), "{s}");
        // A model with a parameter at a bound is marked in the model table, and only then.
        for m in &a.frequency.as_ref().unwrap().models {
            let marked = format!("{} (at bound)", m.name.as_str());
            assert_eq!(s.contains(&marked), m.at_bound(), "{marked}\n{s}");
        }
    }

    /// A misfit claims no cutoff: 15 Hz first order with a 2 ms delay, read with τ fixed
    /// at 0 at eight rates, has no model that fits.
    #[test]
    fn a_misfit_box_claims_no_number() {
        use magsonde_est::rate_models::{Latency, RateModelConfig, RatePoint, analyze};
        let points: Vec<RatePoint> = [1.0, 2.0, 4.0, 6.0, 9.0, 13.0, 18.0, 25.0]
            .iter()
            .map(|&f: &f64| {
                let x = f / 15.0;
                let lag = x.atan() + std::f64::consts::TAU * f * 0.002 + 0.1;
                RatePoint::with_phase(f, 1.0 / (1.0 + x * x).sqrt(), 0.001, lag, 0.0005)
            })
            .collect();
        let cfg = RateModelConfig {
            latency: Latency::Fixed { seconds: 0.0 },
            ..RateModelConfig::default()
        };
        let a = analyze(&points, &cfg).unwrap();
        assert_eq!(
            a.verdict.explanation,
            Explanation::Misfit,
            "{:?}",
            a.verdict.reason
        );
        assert_eq!(key_number(&a), None);
        let Block::Callout { lines, .. } = verdict_box(&a, &[]) else {
            panic!("a callout");
        };
        assert!(
            lines.iter().all(|l| !l.starts_with("cutoff fc")),
            "{lines:?}"
        );
        assert!(lines[0].starts_with("Answer: none."), "{lines:?}");
    }

    /// The answer follows the constant's R: consistent with 1 is no disagreement at all,
    /// away from 1 a mount error (or Eq 5).
    #[test]
    fn a_constant_answer_says_whether_the_scale_factors_agree() {
        use magsonde_est::rate_models::{RateModelConfig, RatePoint, analyze};
        let answer_for = |r: f64| {
            let points: Vec<RatePoint> = [2.0, 5.0, 10.0, 20.0]
                .iter()
                .map(|&f| RatePoint::gain(f, r, 0.004))
                .collect();
            let a = analyze(&points, &RateModelConfig::default()).unwrap();
            assert_eq!(
                a.verdict.explanation,
                Explanation::Constant,
                "{:?}",
                a.verdict.reason
            );
            answer(&a)
        };
        assert!(answer_for(1.0).contains("consistent with 1"));
        let mount = answer_for(0.9);
        assert!(mount.contains("mount-angle error"), "{mount}");
    }
}
