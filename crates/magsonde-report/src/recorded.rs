//! The per-rate and frequency section of `magsonde calibrate` on a recorded multi-rate
//! experiment ([`magsonde_study::recorded::RecordedAnalysis`]): the per-rate magnitude and
//! phase table (ISO 16063-11 style, U with k = 2), every frequency model with its
//! parameters, χ², dof, lack-of-fit p, AICc and BIC, the test, the verdict with its reason
//! and evidence, and the rate to record next. (The warnings go to stderr.)

use std::fmt::Write as _;

use magsonde_est::rate_models::{ModelFit, Param, ParamName, RateAnalysis, Verdict};
use magsonde_study::recorded::RecordedAnalysis;

use crate::format::{num, opt_num, p_value};

const RULE: &str = "==============================================================================";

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

fn model_block(s: &mut String, m: &ModelFit) {
    let _ = writeln!(
        s,
        "{:<19} χ² = {:>10}  dof {:>2}  lack-of-fit p {:>8}  AICc {:>10}  BIC {:>10}",
        m.name.as_str(),
        num(m.chi2, 3),
        m.dof,
        m.p_lack_of_fit.map_or_else(|| "—".to_owned(), p_value),
        opt_num(m.aicc, 3),
        num(m.bic, 3)
    );
    for (name, p) in &m.params.0 {
        let prec = if *name == ParamName::LatencyS { 6 } else { 4 };
        let _ = writeln!(
            s,
            "    {:<18} {:>12}  ± {:>10}   {}",
            name.as_str(),
            opt_num(p.estimate, prec),
            opt_num(p.std_err, prec),
            ci(p, prec)
        );
    }
}

fn verdict_block(s: &mut String, title: &str, v: &Verdict) {
    let model = v.model.map_or("—", |m| m.as_str());
    let evidence = v.evidence.map_or("—", |e| e.as_str());
    let _ = writeln!(
        s,
        "{title}: {}  (model {model}; evidence {evidence})",
        v.explanation.as_str().to_uppercase()
    );
    let _ = writeln!(s, "  {}", v.reason);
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

fn frequency(s: &mut String, f: &RateAnalysis) {
    let _ = writeln!(
        s,
        "\n{RULE}\nFrequency analysis: R(f) and the phase lag against spin rate\n{RULE}"
    );
    let _ = writeln!(
        s,
        "{} rates, {}; weighted least squares with the per-rate standard errors",
        f.n_rates,
        if f.has_phase {
            "ratios and phase lags"
        } else {
            "ratios only (no roll reference)"
        }
    );
    let _ = writeln!(
        s,
        "latency τ {}: {}{}",
        f.latency.mode.as_str().replace('_', " "),
        f.latency.reason,
        verdict_latency(f)
    );
    for m in &f.models {
        model_block(s, m);
    }
    for (m, why) in &f.skipped {
        let _ = writeln!(s, "{:<19} not fitted: {why}", m.as_str());
    }
    if let Some(t) = &f.verdict.lrt {
        let _ = writeln!(
            s,
            "\nconstant vs first_order_scaled: Λ = {}, p = {} (½χ²₀ + ½χ²₁){}",
            num(t.statistic, 3),
            p_value(t.p_value),
            if t.scale != 1.0 {
                format!(", rescaled by χ²/dof = {}", num(t.scale, 3))
            } else {
                String::new()
            }
        );
    }
    let _ = writeln!(s);
    verdict_block(s, "Verdict", &f.verdict);
    if let Some(v) = &f.verdict_without_rescaling {
        verdict_block(s, "Without rescaling", v);
    }
    if let Some(v) = &f.rescaled_verdict {
        verdict_block(
            s,
            "χ²-rescaled, for reference only (the best model does not fit)",
            v,
        );
    }
    if let Some(n) = &f.next_rate {
        let _ = writeln!(
            s,
            "Next rate: record at {} Hz (predicted Δχ² {} between {} and {})",
            num(n.best_hz, 3),
            num(n.best_delta_chi2, 2),
            n.models[0].as_str(),
            n.models[1].as_str()
        );
    }
}

/// The frequency note of a time series at one spin rate: the verdict (`undecided`) and
/// the rate to record next.
pub fn one_rate_section(f: &RateAnalysis) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\nFrequency analysis (one spin rate)");
    verdict_block(&mut s, "Verdict", &f.verdict);
    if let Some(n) = &f.next_rate {
        let _ = writeln!(
            s,
            "Next rate: record at {} Hz (predicted Δχ² {} between {} and {})",
            num(n.best_hz, 3),
            num(n.best_delta_chi2, 2),
            n.models[0].as_str(),
            n.models[1].as_str()
        );
    }
    s
}

/// The text section.
pub fn text_section(name: &str, a: &RecordedAnalysis) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{RULE}\n{name}: calibration per spin rate\n{RULE}");
    let _ = writeln!(
        s,
        "{:>10} {:>4} {:>10} {:>10} {:>9} {:>8} {:>10} {:>8}",
        "spin_hz", "n", "Sf_avg", "Sf_amp", "R", "U(R)", "lag_deg", "U(lag)"
    );
    for r in &a.rates {
        let row = &r.row;
        let _ = writeln!(
            s,
            "{:>10} {:>4} {:>10} {:>10} {:>9} {:>8} {:>10} {:>8}",
            num(row.spin_hz, 4),
            row.n,
            opt_num(row.sf_avg.map(|e| e.value), 3),
            num(row.sf_amp.value, 3),
            opt_num(row.ratio.map(|r| r.value), 5),
            opt_num(row.ratio.map(|r| r.u), 5),
            opt_num(row.phase_lag_deg.map(|p| p.value), 3),
            opt_num(row.phase_lag_deg.map(|p| p.u), 3)
        );
    }
    let _ = writeln!(s, "U: expanded uncertainty, k = 2");
    if let Some(f) = &a.frequency {
        frequency(&mut s, f);
    }
    if let Some(p) = &a.pooled {
        let _ = writeln!(s, "\n{RULE}\nPooled over every rate (--pool)\n{RULE}");
        let _ = writeln!(
            s,
            "Sf_amp {}  Sf_avg {}  R {}",
            num(p.sf_amplitude.value, 3),
            opt_num(p.sf_average.map(|e| e.value), 3),
            opt_num(p.ratio.map(|r| r.ratio.value), 5)
        );
        if let Some(j) = &p.joint_mount {
            let _ = writeln!(
                s,
                "joint (b, Sf, θ2): θ2 = {} ± {}°: pooled over rates, a roll-off reads as a mount error",
                num(j.mount_deg.value, 3),
                num(j.mount_deg.std_error, 3)
            );
        }
    }
    s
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
            "cutoff_hz",
            "(one-sided 95 %)",
            "Verdict: CONSTANT",
            "implied mount angle",
            "latency τ estimated: phases at 4 rates",
        ] {
            assert!(s.contains(want), "{want}\n{s}");
        }
        assert_eq!(s.lines().filter(|l| l.contains("   12 ")).count(), 4);
    }
}
