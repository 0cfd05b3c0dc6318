//! The readable report of `magsonde calibrate`.

use std::fmt::Write as _;

use magsonde_est::calib::{CalLine, CalRecord, Calibration, Estimate, RatioTest, SensorGeometry};
use magsonde_est::ols::LinearFit;
use magsonde_est::outliers::{AfterFit, PolicyOutcome};
use magsonde_study::calibration::{OneRateCalibration, PreparedData, ReducedRecord};
use magsonde_study::options::{Flags, Opt, Spell};

use crate::doc::{Block, Document, Table};
use crate::format::{capitalize, cell, opt_cell, p_relation, p_value};
use crate::outliers::{downweight_reason, removal_reason, stop_reason};

const RULE: &str = "==============================================================================";
const THIN: &str = "------------------------------------------------------------------------------";

/// The readable report of a one-rate calibration ([`text_report`] and, with
/// a frequency analysis, its one-rate section).
#[must_use]
pub fn one_rate_report(
    name: &str,
    file: &str,
    prepared: &PreparedData,
    result: &OneRateCalibration,
) -> String {
    let mut text = text_report(
        name,
        file,
        &prepared.records,
        prepared.reductions.as_deref(),
        &result.calibration,
    );
    if let Some(f) = &result.frequency {
        text.push_str(&crate::recorded::one_rate_section(f));
    }
    text
}

/// The warning for robust fits of `lines` that stopped at the iteration
/// limit `max_iter` (`None` when there are none), for the terminal: its option
/// spelled by [`Flags`].
#[must_use]
pub fn robust_unconverged_warning(file: &str, lines: &[&str], max_iter: usize) -> Option<String> {
    (!lines.is_empty()).then(|| {
        format!(
            "warning: {file}: robust IRLS of the {} line(s) did not converge in {max_iter} iterations; \
             the estimates are its last iterate (converged: false): raise {} or use \
             another outlier policy",
            lines.join(", "),
            Flags.option(Opt::MaxIter)
        )
    })
}

/// The readable report of one calibration: the reductions of a time
/// series, a statsmodels-like table per fitted line, the flagged
/// observations, the outlier audit, the scale factors with their
/// uncertainty and the ratio test.
pub fn text_report(
    name: &str,
    file: &str,
    records: &[CalRecord],
    reductions: Option<&[ReducedRecord]>,
    cal: &Calibration,
) -> String {
    let mut s = String::new();
    let geometry = crate::format::geometry(&cal.config.geometry);
    let _ = writeln!(s, "magsonde calibrate — {name}");
    let _ = writeln!(
        s,
        "input: {file} ({} records); {geometry}; |M| = {}; confidence level {}",
        records.len(),
        cal.config.field,
        cal.config.fit.conf_level
    );
    if let Some(red) = reductions {
        render_reductions(&mut s, red);
    }
    if let Some(line) = &cal.average_line {
        render_line(&mut s, line);
    } else {
        render_mean_bias(&mut s, cal);
    }
    render_line(&mut s, &cal.amplitude_line);
    render_scale_factors(&mut s, cal);
    if let Some(r) = &cal.ratio {
        render_ratio(&mut s, r, cal.config.fit.conf_level);
    }
    render_joint_fits(&mut s, cal);
    s
}

/// The table of the time series' reductions, one row per record.
fn render_reductions(s: &mut String, red: &[ReducedRecord]) {
    let _ = writeln!(s, "\nReductions of the time series");
    let _ = writeln!(
        s,
        "{:>6} {:>9} {:>8} {:>7} {:>12} {:>10} {:>12} {:>10}",
        "record", "angle", "spin_hz", "n", "average", "se", "amplitude", "se"
    );
    for r in red {
        let _ = writeln!(
            s,
            "{:>6} {:>9.3} {:>8} {:>7} {:>12} {:>10} {:>12} {:>10}",
            r.record,
            r.angle_deg,
            r.spin_hz,
            r.samples,
            cell(r.reduction.average.value),
            opt_cell(r.reduction.average.std_error),
            cell(r.reduction.amplitude.value),
            opt_cell(r.reduction.amplitude.std_error)
        );
    }
}

/// The bias as the mean of the averages (Eq 3, no average line): its outlier
/// audit and estimate.
fn render_mean_bias(s: &mut String, cal: &Calibration) {
    let _ = writeln!(s, "\n{RULE}\nBias (Eq 3): mean of the averages\n{RULE}");
    if let Some(b) = &cal.bias_fit {
        let _ = writeln!(s, "outlier policy: {}", b.policy_label);
        for r in &b.removed {
            let _ = writeln!(
                s,
                "removed observation {}: {}",
                r.obs,
                removal_reason(&r.reason)
            );
        }
        render_downweighted(s, b);
    }
    render_estimate(s, "bias b", &cal.bias, "");
}

/// The scale-factor table: bias, Sf_avg (when fitted) and Sf_amp (Sf for an
/// orthogonal sensor).
fn render_scale_factors(s: &mut String, cal: &Calibration) {
    let _ = writeln!(s, "\n{RULE}\nScale factors\n{RULE}");
    let level = cal.config.fit.conf_level;
    let _ = writeln!(
        s,
        "{:<34} {:>11} {:>10}   {:>23}",
        "",
        "estimate",
        "std err",
        format!("{:.0}% interval", level * 100.0)
    );
    for (label, e) in scale_factors(cal) {
        render_estimate(s, label, e, "");
    }
}

/// The scale-factor table's rows: bias, Sf_avg (when fitted) and Sf_amp (Sf for an
/// orthogonal sensor), each with its label.
fn scale_factors(cal: &Calibration) -> Vec<(&'static str, &Estimate)> {
    let mut rows = vec![("bias b", &cal.bias)];
    if let Some(e) = &cal.sf_average {
        rows.push(("Sf_avg = s_avg/(|M| cos θ2)", e));
    }
    let label = match cal.config.geometry {
        SensorGeometry::Orthogonal => "Sf = s_amp/|M|",
        SensorGeometry::Inclined { .. } => "Sf_amp = s_amp/(|M| sin θ2)",
    };
    rows.push((label, &cal.sf_amplitude));
    rows
}

/// The scale factors and the ratio R as a [`Document`] table (for a notebook's
/// view of a calibration): each estimate, its standard error and interval, as the
/// text report writes them.
#[must_use]
pub fn estimates_document(cal: &Calibration) -> Document {
    let mut rows = scale_factors(cal);
    if let Some(r) = &cal.ratio {
        rows.push((RATIO_LABEL, &r.ratio));
    }
    let level = format!("{:.0}%", cal.config.fit.conf_level * 100.0);
    Document(vec![Block::Table(Table {
        headers: vec![
            "quantity".into(),
            "estimate".into(),
            "std err".into(),
            format!("{level} low"),
            format!("{level} high"),
        ],
        rows: rows
            .into_iter()
            .map(|(label, e)| {
                let mut row = vec![label.to_owned()];
                row.extend([e.value, e.std_error, e.ci_low, e.ci_high].map(cell));
                row
            })
            .collect(),
        notes: Vec::new(),
        label_columns: 1,
    })])
}

/// The label of the ratio's estimate.
const RATIO_LABEL: &str = "R = Sf_amp/|Sf_avg|";

/// The ratio test R = Sf_amp/|Sf_avg| = 1: the delta-method estimate, the Fieller
/// interval (or its unbounded set) and the Welch t test at `level`.
fn render_ratio(s: &mut String, r: &RatioTest, level: f64) {
    let _ = writeln!(s, "\nRatio test (Eq 4 says Sf_amp = |Sf_avg|)");
    render_estimate(s, RATIO_LABEL, &r.ratio, "delta method");
    match r.fieller.bounded() {
        Some((lo, hi)) => {
            let _ = writeln!(
                s,
                "{:<34} {:>11} {:>10}   [{:>10}, {:>10}]  Fieller",
                "",
                "",
                "",
                cell(lo),
                cell(hi)
            );
        }
        None => {
            let _ = writeln!(
                s,
                "  Fieller set {} (unbounded): the average slope is not significantly non-zero",
                crate::format::fieller(&r.fieller, 4)
            );
        }
    }
    let _ = writeln!(
        s,
        "  H0: R = 1   t = {:.3} on {:.1} df (Welch–Satterthwaite), p {}{}",
        r.t_stat,
        r.ratio.df,
        p_relation(r.p_value),
        if r.p_value < 1.0 - level {
            "   → the two scale factors differ"
        } else {
            "   → no significant difference"
        }
    );
}

/// The joint fits, when made: Eq 4 with one Sf for both lines, and (b, Sf, θ2).
fn render_joint_fits(s: &mut String, cal: &Calibration) {
    if let Some(c) = &cal.common_scale {
        let _ = writeln!(
            s,
            "\nEq 4 joint fit, one Sf for both lines (blocks weighted by 1/s²)"
        );
        render_estimate(s, "bias b", &c.bias, "");
        render_estimate(s, "amplitude intercept c", &c.amplitude_intercept, "");
        render_estimate(s, "Sf", &c.scale_factor, "");
    }
    if let Some(j) = &cal.joint_mount {
        let _ = writeln!(
            s,
            "\nJoint fit of (b, Sf, θ2): amplitude line through the origin"
        );
        render_estimate(s, "bias b", &j.bias, "");
        render_estimate(s, "Sf", &j.scale_factor, "");
        render_estimate(s, "θ2 (degrees)", &j.mount_deg, "");
    }
}

fn render_estimate(s: &mut String, label: &str, e: &Estimate, note: &str) {
    let _ = writeln!(
        s,
        "{:<34} {:>11} {:>10}   [{:>10}, {:>10}]  {note}",
        label,
        cell(e.value),
        cell(e.std_error),
        cell(e.ci_low),
        cell(e.ci_high)
    );
}

fn render_line(s: &mut String, line: &CalLine) {
    let role = line.role.name();
    let out = &line.outcome;
    let _ = writeln!(
        s,
        "\n{RULE}\n{} line: {role} ~ const + {}    outlier policy: {}\n{RULE}",
        capitalize(role),
        line.x_name,
        out.policy_label
    );
    if !out.removed.is_empty() || !out.steps.is_empty() {
        let _ = writeln!(s, "Fit with all observations:");
        render_linear_table(s, &out.before, line.x_name);
        for r in &out.removed {
            let _ = writeln!(
                s,
                "removed observation {}: {}",
                r.obs,
                removal_reason(&r.reason)
            );
        }
        if let Some(stop) = &out.stop {
            let _ = writeln!(s, "stopped: {}", stop_reason(*stop));
        }
        let _ = writeln!(s, "{THIN}\nFinal fit:");
    }
    match &out.after {
        AfterFit::Linear(f) => {
            render_linear_table(s, f, line.x_name);
            render_observations(s, line, f);
        }
        AfterFit::Robust(f) => {
            let _ = writeln!(
                s,
                "Robust fit ({}), scale {} (MAD), {} iterations, converged: {}",
                f.norm,
                cell(f.scale),
                f.iterations,
                f.converged
            );
            let labels = ["const", line.x_name];
            coef_table(
                s,
                &labels,
                &f.params,
                &f.bse,
                &f.tvalues,
                &f.pvalues,
                &f.conf_int,
                f.conf_level,
                "z",
            );
            render_downweighted(s, out);
        }
    }
}

fn render_downweighted(s: &mut String, out: &PolicyOutcome) {
    for d in &out.downweighted {
        let _ = writeln!(
            s,
            "downweighted observation {}: weight {:.3} ({})",
            d.obs,
            d.weight,
            downweight_reason(d)
        );
    }
}

/// The coefficient table: coef, std err, t (or z), two-sided p and the
/// interval at `level`.
#[allow(clippy::too_many_arguments)]
fn coef_table(
    s: &mut String,
    labels: &[&str],
    params: &[f64],
    bse: &[f64],
    stat: &[f64],
    pvalues: &[f64],
    ci: &[(f64, f64)],
    level: f64,
    stat_name: &str,
) {
    let _ = writeln!(
        s,
        "{:<16} {:>11} {:>10} {:>9} {:>9} {:>10} {:>10}",
        "",
        "coef",
        "std err",
        stat_name,
        format!("P>|{stat_name}|"),
        format!("[{:.3}", (1.0 - level) / 2.0),
        format!("{:.3}]", 1.0 - (1.0 - level) / 2.0)
    );
    for (j, label) in labels.iter().enumerate() {
        let _ = writeln!(
            s,
            "{:<16} {:>11} {:>10} {:>9.3} {:>9} {:>10} {:>10}",
            label,
            cell(params[j]),
            cell(bse[j]),
            stat[j],
            p_value(pvalues[j]),
            cell(ci[j].0),
            cell(ci[j].1)
        );
    }
}

fn render_linear_table(s: &mut String, f: &LinearFit, x_name: &str) {
    let _ = writeln!(
        s,
        "No. Observations: {:>8}     R-squared:          {:>10.4}",
        f.nobs, f.r_squared
    );
    let _ = writeln!(
        s,
        "Df Residuals:     {:>8}     Adj. R-squared:     {:>10.4}",
        f.df_resid, f.r_squared_adj
    );
    let _ = writeln!(
        s,
        "Df Model:         {:>8}     F-statistic:        {:>10}",
        f.df_model,
        opt_cell(f.f_value)
    );
    let _ = writeln!(
        s,
        "Resid. std err:   {:>8}     Prob (F-statistic): {:>10}",
        cell(f.resid_std_err),
        f.f_pvalue.map_or_else(|| "—".to_owned(), p_value)
    );
    let _ = writeln!(
        s,
        "Log-Likelihood:   {:>8.3}     AIC: {:>9.3}   BIC: {:>9.3}",
        f.llf, f.aic, f.bic
    );
    let _ = writeln!(
        s,
        "Cond. No.:        {:>8}     Rank: {}",
        cell(f.condition_number),
        f.rank
    );
    let _ = writeln!(s, "{THIN}");
    let labels: Vec<&str> = f
        .names
        .iter()
        .map(|n| if n == "const" { "const" } else { x_name })
        .collect();
    coef_table(
        s,
        &labels,
        &f.params,
        &f.bse,
        &f.tvalues,
        &f.pvalues,
        &f.conf_int,
        f.conf_level,
        "t",
    );
    for w in &f.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    let _ = writeln!(s, "{THIN}");
}

fn render_observations(s: &mut String, line: &CalLine, f: &LinearFit) {
    let n = f.nobs as f64;
    let p = f.k_params as f64;
    let _ = writeln!(
        s,
        "Observations (*: |ext. studentized| > 2, leverage > 2p/n = {:.3}, Cook's D > 4/n = {:.3}, or Bonferroni p < 0.05)",
        2.0 * p / n,
        4.0 / n
    );
    let _ = writeln!(
        s,
        "{:>4} {:>9} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9}",
        "obs", "x", "y", "fitted", "resid", "student", "leverage", "cooks_d", "bonf_p"
    );
    let infl = &f.influence;
    for (k, &i) in line.kept.iter().enumerate() {
        let t = infl.resid_studentized_external[k];
        let h = infl.leverage[k];
        let d = infl.cooks_distance[k];
        let b = infl.outlier_bonf_p[k];
        let flag = t.is_some_and(|t| t.abs() > 2.0)
            || h > 2.0 * p / n
            || d.is_some_and(|d| d > 4.0 / n)
            || b.is_some_and(|b| b < 0.05);
        let _ = writeln!(
            s,
            "{:>4} {:>9.4} {:>10} {:>10} {:>10} {:>9} {:>9.4} {:>9} {:>9}{}",
            i + 1,
            line.x[i],
            cell(line.y[i]),
            cell(f.fitted[k]),
            cell(f.resid[k]),
            t.map_or_else(|| "—".to_owned(), |t| format!("{t:.3}")),
            h,
            d.map_or_else(|| "—".to_owned(), |d| format!("{d:.4}")),
            b.map_or_else(|| "—".to_owned(), p_value),
            if flag { " *" } else { "" }
        );
    }
    let removed: Vec<usize> = line.outcome.removed.iter().map(|r| r.obs).collect();
    for &o in &removed {
        let i = o - 1;
        let _ = writeln!(
            s,
            "{:>4} {:>9.4} {:>10}   (removed)",
            o,
            line.x[i],
            cell(line.y[i])
        );
    }
}

/// The warning of a one-rate time series with a joint (b, Sf, θ₂) fit: one
/// spin rate cannot tell a roll-off (or Eq 5) from a mount error.
pub fn one_rate_mount_warning(j: &magsonde_est::calib::JointMountFit) -> String {
    format!(
        "the joint (b, Sf, θ2) fit gives θ2 = {:.3}° ± {:.3}°, but at one spin rate a \
         roll-off (or Eq 5) reads the same as a mount error: record other spin rates to tell \
         them apart",
        j.mount_deg.value, j.mount_deg.std_error
    )
}

/// The axis name of the amplitude line for the amplitude reduction
/// (`None`: a reduced table, the report's (max − min)/2).
pub fn amplitude_axis_name(amplitude: Option<magsonde_est::reduce::Reduction>) -> String {
    use magsonde_est::reduce::Reduction;
    match amplitude {
        None | Some(Reduction::PeakToPeak) => "Amplitude (max \u{2212} min)/2".to_owned(),
        Some(Reduction::Rms) => "Amplitude \u{221a}2\u{b7}RMS".to_owned(),
        Some(r) => format!("Amplitude ({r} fit)"),
    }
}
