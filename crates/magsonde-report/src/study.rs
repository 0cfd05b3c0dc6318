//! The discrepancy study's report (`report.md`), rendered from
//! `magsonde_study::discrepancy`'s results, and its phase-lag figure and table.
//!
//! Sections:
//! 1. **Reproducing the report**: the four tables calibrated with the
//!    report's outlier choices and with the iterative Bonferroni policy, and the
//!    printed-vs-computed differences.
//! 2. **Inverse fits**: for data sets 2 and 4, what each candidate explanation
//!    would need (its parameter, with a 95 % interval) to produce the observed
//!    ratio, and which explanations one spin rate cannot tell apart.
//! 3. **Hypothesis Monte Carlo**: per scenario, the ratio over its sweep with
//!    Monte Carlo standard errors.
//! 4. **The frequency experiment**: the fitted cut-off from the simulated
//!    roll-off sweep, the signatures of roll-off, mount error and sampling, and
//!    the phase lag of a first-order sensor against atan(f/fc).
//!
//! No value is ever NaN: an undefined number prints as "—" ([`crate::format`]).

use std::f64::consts::PI;
use std::fmt::Write as _;

use magsonde_est::calib::{Calibration, Estimate, SensorGeometry};
use magsonde_est::freq::first_order_phase_lag_rad;
use magsonde_est::inverse::{InverseFit, Plausibility};
use magsonde_mc::analysis::Quantity as McQuantity;
use magsonde_mc::summary::SummaryRow;
use magsonde_mc::sweep::SweepPoint as McSweepPoint;
use magsonde_plot::{
    Curve, CurveStyle, FigureConfig, Format, Quantity, SweepPlot, SweepPoint, SweepSeries,
};
use magsonde_sim::Discretization;
use magsonde_study::discrepancy::{
    ASSUMED_SAMPLES_PER_RECORD, CalCase, FIELD, Hypothesis, HypothesisRun, InverseCase, LagPoint,
    MOUNT_DEG, PHASE_LAG_TOL_RAD, QUICK_TRIALS, Reproduction, TrialPolicy, cutoff_fits,
    first_order_cutoff, signature,
};
use magsonde_study::options::{Flags, Opt, Spell};

use crate::figures::Rendered;
use crate::format::{
    capitalize, estimate as est, fieller, line_eq, num as f, opt_num as fo, p_value as pv,
    short as fmt_num, std_err as se,
};
use crate::json::CalibrationJson;

/// A hypothesis run with the links of its outputs, relative to the report.
#[derive(Debug, Clone, Copy)]
pub struct RunLinks<'a> {
    /// The run.
    pub run: &'a HypothesisRun,
    /// The run's output folder, e.g. `hypotheses/b-mount-error`.
    pub dir: &'a str,
    /// Its figures, in drawing order, e.g. `hypotheses/b-mount-error/figures/sweep-ratio.png`.
    pub figures: &'a [String],
}

/// The phase-lag experiment with the links of its figure and table.
#[derive(Debug, Clone, Copy)]
pub struct PhaseLagLinks<'a> {
    /// One point per spin frequency.
    pub lags: &'a [LagPoint],
    /// The figure, e.g. `frequency/phase-lag.png`.
    pub figure: &'a str,
    /// The table, e.g. `frequency/phase-lag.csv`.
    pub table: &'a str,
}

/// Everything report.md is rendered from.
#[derive(Debug, Clone, Copy)]
pub struct StudyDocument<'a> {
    /// `--full` was given (named in the first paragraph).
    pub full: bool,
    /// The trial counts of the hypothesis runs.
    pub trials: TrialPolicy,
    /// Section 1.
    pub reproduction: &'a Reproduction,
    /// Per case of `reproduction.report`, the links of its calibration figures.
    pub case_figures: &'a [Vec<String>],
    /// Section 2.
    pub inverse: &'a [InverseCase],
    /// Section 3 and the runs of section 4.
    pub runs: &'a [RunLinks<'a>],
    /// Section 4's phase-lag experiment (present with `frequency-rolloff`).
    pub phase_lag: Option<PhaseLagLinks<'a>>,
}

/// The study's results as JSON, embedded in report.html: the calibrations,
/// the inverse fits, every hypothesis run's summary rows and the phase lag.
///
/// # Errors
/// A value that cannot be serialized.
pub fn results_json<'a>(doc: &StudyDocument<'a>) -> crate::Result<String> {
    #[derive(serde::Serialize)]
    struct Run<'a> {
        hypothesis: &'static str,
        description: &'a str,
        trials: u64,
        rows: Vec<&'a SummaryRow>,
    }
    /// A [`CalCase`] with its calibration's reasons as sentences.
    #[derive(serde::Serialize)]
    struct Case<'a> {
        label: &'a str,
        choice: &'a str,
        cal: CalibrationJson<'a>,
    }
    let cases = |cs: &'a [CalCase]| -> Vec<Case<'a>> {
        cs.iter()
            .map(|c| Case {
                label: &c.label,
                choice: &c.choice,
                cal: CalibrationJson::new(&c.cal),
            })
            .collect()
    };
    #[derive(serde::Serialize)]
    struct Json<'a> {
        program: &'static str,
        version: &'static str,
        report: Vec<Case<'a>>,
        bonferroni: Vec<Case<'a>>,
        inverse: &'a [InverseCase],
        hypotheses: Vec<Run<'a>>,
        phase_lag: Option<&'a [LagPoint]>,
    }
    let json = Json {
        program: "magsonde",
        version: env!("CARGO_PKG_VERSION"),
        report: cases(&doc.reproduction.report),
        bonferroni: cases(&doc.reproduction.bonferroni),
        inverse: doc.inverse,
        hypotheses: doc
            .runs
            .iter()
            .map(|r| Run {
                hypothesis: r.run.hypothesis.stem(),
                description: &r.run.scenario.description,
                trials: r.run.scenario.monte_carlo.trials,
                rows: r.run.result.points.iter().flat_map(|p| &p.rows).collect(),
            })
            .collect(),
        phase_lag: doc.phase_lag.map(|l| l.lags),
    };
    serde_json::to_string(&json).map_err(|e| crate::ReportError::Invalid(e.to_string()))
}

/// The file name's stem of a link (`a/b/c.png` → `c`).
fn link_stem(link: &str) -> &str {
    let name = link.rsplit('/').next().unwrap_or(link);
    name.rsplit_once('.').map_or(name, |(s, _)| s)
}

/// report.md of the study.
pub fn markdown(doc: &StudyDocument<'_>) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Why do the two scale factors of ARL-MR-524 disagree?\n\nWritten by `magsonde study{}` (magsonde {}). ARL-MR-524 calibrated each MAGSONDE magnetometer twice — from the average output over a spin cycle against cos θm and from the peak-to-peak/2 amplitude against |sin θm| — and for the same sensor found Sf ≈ 82.0 against 69.5 (data set 2) and −80.9 against 65.8 (data set 4). It guessed that the sensor's bandwidth is too low for the spin rate and asked for a frequency experiment. This report reproduces the report's numbers, asks what each candidate explanation would need to produce the observed ratio, simulates each one, and simulates the frequency experiment.",
        if doc.full { " --full" } else { "" },
        env!("CARGO_PKG_VERSION")
    );
    write_answer(&mut md, doc);
    let _ = writeln!(
        md,
        "\n## 1. Reproducing the report\n\nThe four tables (`scenarios/data/arl-mr-524-table-{{1..4}}.csv`), |M| = 0.46, θ2 = 75° for the inclined sensors, calibrated by `magsonde_est::calib::calibrate` with the report's outlier choices. Intervals are 95 % t intervals; the ratio test treats the two lines as independent (Welch–Satterthwaite degrees of freedom; docs/estimation.md)."
    );
    let rep = doc.reproduction;
    for (case, figs) in rep.report.iter().zip(doc.case_figures) {
        write_cal_table(&mut md, case);
        let name = format!("{} {}", case.label, case.choice);
        let prefix = format!("{}-", crate::figures::sanitize_name(&name));
        let _ = write!(md, "\nFigures:");
        for (k, link) in figs.iter().enumerate() {
            let stem = link_stem(link);
            let short = stem.strip_prefix(&prefix).unwrap_or(stem);
            let _ = write!(md, "{} [{short}]({link})", if k == 0 { "" } else { " ·" });
        }
        let _ = writeln!(md);
        for link in figs.iter().filter(|l| link_stem(l).ends_with("-fit")) {
            let _ = writeln!(md, "\n![line of best fit]({link})");
        }
    }
    write_printed_vs_computed(&mut md, rep);
    write_bonferroni_table(&mut md, rep);
    let _ = writeln!(
        md,
        "\nUnder either outlier policy the amplitude-based scale factor is well below the average-based one and the ratio test rejects R = 1: the disagreement is not an artefact of which observations were removed."
    );
    write_inverse(&mut md, doc.inverse);
    let _ = writeln!(
        md,
        "\n## 3. Hypothesis Monte Carlo\n\nEach scenario of `scenarios/discrepancy/` run through the Monte Carlo engine ({}), its sweep as the file says. The ratio is Sf_amp/|Sf_avg| per estimator; ± is the Monte Carlo standard error of the mean (sd/√n).",
        match doc.trials {
            TrialPolicy::Fixed(t) => format!(
                "{t} trials per sweep point (`{}`)",
                Flags.option(Opt::Trials)
            ),
            TrialPolicy::Full => format!(
                "the scenarios' own trial counts (`{}`)",
                Flags.switch(Opt::Full)
            ),
            TrialPolicy::Quick => format!(
                "quick study: at most {QUICK_TRIALS} trials per sweep point; `{}` runs the \
                 scenarios' own counts",
                Flags.switch(Opt::Full)
            ),
        }
    );
    if doc.runs.is_empty() {
        let _ = writeln!(md, "\nNo discrepancy scenario is embedded in this build.");
    }
    for r in doc.runs {
        write_hypothesis(&mut md, r);
    }
    write_frequency(&mut md, doc);
    md
}

/// The study's answer, before the reproduction: which explanations remain (plausible
/// in every inclined data set), which are ruled out and why (the first data set's
/// grading), and which experiment settles it.
fn write_answer(s: &mut String, doc: &StudyDocument<'_>) {
    let _ = writeln!(s, "\n## The answer\n");
    let Some(first) = doc.inverse.first() else {
        let _ = writeln!(
            s,
            "No inclined data set was inverted, so no explanation is graded."
        );
        return;
    };
    let remain: Vec<&InverseFit> = first
        .fits
        .iter()
        .filter(|f| {
            doc.inverse.iter().all(|c| {
                c.fits.iter().any(|g| {
                    g.hypothesis == f.hypothesis && g.plausibility == Plausibility::Plausible
                })
            })
        })
        .collect();
    let names = |fits: &[&InverseFit]| {
        fits.iter()
            .map(|f| format!("{} (`{}`)", f.title, f.hypothesis))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        s,
        "**Remain** (plausible in every inclined data set, and indistinguishable at one spin rate): {}.\n",
        if remain.is_empty() {
            "none".to_owned()
        } else {
            names(&remain)
        }
    );
    let _ = writeln!(
        s,
        "**Ruled out** (data set {}, section 2):\n",
        first.data_set
    );
    for f in first
        .fits
        .iter()
        .filter(|f| f.plausibility != Plausibility::Plausible)
    {
        let why = f.explanation.split(". ").next().unwrap_or(&f.explanation);
        let _ = writeln!(
            s,
            "- {} (`{}`): {}: {}",
            f.title,
            f.hypothesis,
            f.plausibility,
            why.replace('\n', " ").trim_end_matches('.')
        );
    }
    let _ = writeln!(
        s,
        "\n**What settles it:** the frequency experiment (section 4). A roll-off makes R fall with the spin rate and delays the output behind the roll reference by its phase, a mount error (or Eq 5) keeps R constant in f and adds no lag. `magsonde design` plans the rates; `magsonde calibrate` on the multi-rate recording gives the verdict (docs/guide.md §3). Only a measurement of the mount angle then separates a mount error from Eq 5."
    );
}

fn removed_list(cal: &Calibration) -> (String, String) {
    let list = |mut v: Vec<usize>| {
        v.sort_unstable();
        if v.is_empty() {
            "none".to_owned()
        } else {
            v.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let avg = match (&cal.average_line, &cal.bias_fit) {
        (Some(l), _) => l.outcome.removed.iter().map(|r| r.obs).collect(),
        (None, Some(b)) => b.removed.iter().map(|r| r.obs).collect(),
        (None, None) => Vec::new(),
    };
    let amp = cal
        .amplitude_line
        .outcome
        .removed
        .iter()
        .map(|r| r.obs)
        .collect();
    (list(avg), list(amp))
}
fn write_cal_table(s: &mut String, case: &CalCase) {
    let cal = &case.cal;
    let _ = writeln!(s, "\n#### {} — {}\n", capitalize(&case.label), case.choice);
    let _ = writeln!(s, "| quantity | estimate ± std err [95 % CI] |");
    let _ = writeln!(s, "|---|---|");
    if let Some(l) = &cal.average_line {
        let _ = writeln!(
            s,
            "| average line (n = {}) | {} ; slope {} , intercept {} |",
            l.kept.len(),
            line_eq(l.slope.value, l.intercept.value, 2),
            est(&l.slope, 4),
            est(&l.intercept, 4)
        );
    }
    let l = &cal.amplitude_line;
    let _ = writeln!(
        s,
        "| amplitude line (n = {}) | {} ; slope {} , intercept {} |",
        l.kept.len(),
        line_eq(l.slope.value, l.intercept.value, 2),
        est(&l.slope, 4),
        est(&l.intercept, 4)
    );
    let _ = writeln!(s, "| bias b (bits) | {} |", est(&cal.bias, 2));
    if let Some(e) = &cal.sf_average {
        let _ = writeln!(s, "| Sf_avg = s_avg/(\\|M\\| cos θ2) | {} |", est(e, 2));
    }
    let amp_label = match cal.config.geometry {
        SensorGeometry::Orthogonal => "Sf = s_amp/\\|M\\|",
        SensorGeometry::Inclined { .. } => "Sf_amp = s_amp/(\\|M\\| sin θ2)",
    };
    let _ = writeln!(s, "| {amp_label} | {} |", est(&cal.sf_amplitude, 2));
    if let Some(r) = &cal.ratio {
        let _ = writeln!(
            s,
            "| R = Sf_amp/\\|Sf_avg\\| (delta method) | {} |",
            est(&r.ratio, 4)
        );
        let _ = writeln!(
            s,
            "| R, Fieller 95 % interval | {} |",
            match r.fieller.bounded() {
                Some(_) => fieller(&r.fieller, 4),
                None => format!(
                    "{} (unbounded: average slope not significant)",
                    fieller(&r.fieller, 4)
                ),
            }
        );
        let _ = writeln!(
            s,
            "| H0: R = 1 | t = {} on {} df, p {} |",
            f(r.t_stat, 3),
            f(r.ratio.df, 1),
            crate::format::p_relation(r.p_value)
        );
    }
    if let Some(j) = &cal.joint_mount {
        let _ = writeln!(
            s,
            "| joint fit (b, Sf, θ2) | b = {}, Sf = {}, θ2 = {}° |",
            est(&j.bias, 2),
            est(&j.scale_factor, 2),
            est(&j.mount_deg, 2)
        );
        if j.mount_deg.value > 90.0 {
            let _ = writeln!(
                s,
                "| θ2 > 90°: reversed polarity | the same sensor read as Sf < 0 at θ2 = 180° − {} = {}° |",
                f(j.mount_deg.value, 2),
                f(180.0 - j.mount_deg.value, 2)
            );
        }
    }
}

/// The printed-vs-computed table: the report's printed numbers (constants
/// quoted from ARL-MR-524 §4) against the values computed here.
fn write_printed_vs_computed(s: &mut String, rep: &Reproduction) {
    let [step1, ds1, ds2, ds3, ds4] = [0, 1, 2, 3, 4].map(|i| &rep.report[i].cal);
    let sin2 = MOUNT_DEG.to_radians().sin();
    let _ = writeln!(
        s,
        "\n### Printed against computed\n\n| data set | quantity | printed in ARL-MR-524 | computed | why they differ |\n|---|---|---|---|---|"
    );
    let (s1, _) = amplitude_line(step1);
    let _ = writeln!(
        s,
        "| 1 | Sf without obs 3 | 25.96 | {} | the report divided the rounded slope: {}/0.46 = {} (unrounded slope {}) |",
        f(step1.sf_amplitude.value, 2),
        f(round2(s1), 2),
        f(round2(s1) / FIELD, 3),
        f(s1, 4)
    );
    let (s1b, c1b) = amplitude_line(ds1);
    let _ = writeln!(
        s,
        "| 1 | line without obs 3 and 5 | y = 11.33 + 0.08x | {} | coefficients swapped in print; Sf {} uses the slope |",
        line_eq(s1b, c1b, 2),
        f(ds1.sf_amplitude.value, 2)
    );
    write_average_row(s, 2, "y = 9.76x + 88.77, Sf 81.98", ds2);
    write_peak_row(s, 2, "y = 30.87x + 0.14, Sf 69.48", ds2, "same");
    let (s3, c3) = amplitude_line(ds3);
    let _ = writeln!(
        s,
        "| 3 | bias; line; Sf | 124.67; y = 9.95x + 0.19; Sf 22.39 | {}; {}; Sf {} | 22.39 = {}/(0.46 sin 75°) = {}: the inclined sensor's sin θ2 applied to an orthogonal sensor (Eq 3 gives slope/0.46) |",
        f(ds3.bias.value, 2),
        line_eq(s3, c3, 2),
        f(ds3.sf_amplitude.value, 2),
        f(s3, 4),
        f(s3 / (FIELD * sin2), 2)
    );
    write_average_row(s, 4, "y = -9.63x + 74.22, Sf -80.89", ds4);
    write_peak_row(
        s,
        4,
        "y = 29.25x + 0.06, Sf 65.83",
        ds4,
        "same (all nine records)",
    );
}

/// A printed number rounded to two decimals as the report did: round(100·x)/100.
fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

/// The average line's (slope, intercept), if the calibration has one.
fn average_line(c: &Calibration) -> Option<(f64, f64)> {
    c.average_line
        .as_ref()
        .map(|l| (l.slope.value, l.intercept.value))
}

/// The amplitude line's (slope, intercept).
fn amplitude_line(c: &Calibration) -> (f64, f64) {
    (
        c.amplitude_line.slope.value,
        c.amplitude_line.intercept.value,
    )
}

/// The printed-vs-computed row of data set `set`'s average line and Sf_avg (`printed`: the
/// report's line and Sf), whose Sf_avg the report computed from the rounded slope:
/// round2(slope)/(|M| cos θ2). Nothing without an average line.
fn write_average_row(s: &mut String, set: u8, printed: &str, c: &Calibration) {
    let cos2 = MOUNT_DEG.to_radians().cos();
    let sfa = c.sf_average.as_ref().map_or(f64::NAN, |e| e.value);
    if let Some((sa, ca)) = average_line(c) {
        let _ = writeln!(
            s,
            "| {set} | average line, Sf_avg | {printed} | {}, Sf_avg {} | rounded slope: {}/(0.46 cos 75°) = {} |",
            line_eq(sa, ca, 2),
            f(sfa, 2),
            f(round2(sa), 2),
            f(round2(sa) / (FIELD * cos2), 3)
        );
    }
}

/// The printed-vs-computed row of data set `set`'s peak-to-peak line and Sf_amp
/// (`printed`: the report's line and Sf; `why`: why they differ).
fn write_peak_row(s: &mut String, set: u8, printed: &str, c: &Calibration, why: &str) {
    let (sp, cp) = amplitude_line(c);
    let _ = writeln!(
        s,
        "| {set} | peak-to-peak line, Sf_amp | {printed} | {}, Sf_amp {} | {why} |",
        line_eq(sp, cp, 2),
        f(c.sf_amplitude.value, 2)
    );
}

fn write_bonferroni_table(s: &mut String, rep: &Reproduction) {
    let _ = writeln!(
        s,
        "\n### The same tables under the iterative Bonferroni outlier test (α = 0.05)\n\n| data set | removed (average/bias) | removed (amplitude) | Sf_avg [95 % CI] | Sf_amp [95 % CI] | R [Fieller 95 % CI] | p (R = 1) |\n|---|---|---|---|---|---|---|"
    );
    for c in &rep.bonferroni {
        let (a, b) = removed_list(&c.cal);
        let ci = |e: &Estimate| {
            format!(
                "{} [{}, {}]",
                f(e.value, 2),
                f(e.ci_low, 2),
                f(e.ci_high, 2)
            )
        };
        let (r, p) = match &c.cal.ratio {
            Some(r) => (
                format!("{} {}", f(r.ratio.value, 4), fieller(&r.fieller, 4)),
                pv(r.p_value),
            ),
            None => ("—".to_owned(), "—".to_owned()),
        };
        let _ = writeln!(
            s,
            "| {} | {a} | {b} | {} | {} | {r} | {p} |",
            c.label.trim_start_matches("data set "),
            c.cal.sf_average.as_ref().map_or_else(|| "—".to_owned(), ci),
            ci(&c.cal.sf_amplitude)
        );
    }
}

fn write_inverse(s: &mut String, cases: &[InverseCase]) {
    let _ = writeln!(
        s,
        "\n## 2. What each explanation would need: inverse fits on the report's own data\n\nFor the inclined sensors (data sets 2 and 4, calibrated as the report did) `magsonde_est::inverse::invert_all` solves, for each candidate explanation, the value of its parameter that turns a sensor with Sf_amp = |Sf_avg| into the observed ratio R, and maps the ratio's 95 % Fieller interval through the same inverse. Context: LSB = 1 bit, one record per table row, the regressor angles of the records each line used, and an assumed {ASSUMED_SAMPLES_PER_RECORD} samples per record for the noise-bias map (the report gives no sample rate)."
    );
    for case in cases {
        let obs = &case.observation;
        let _ = writeln!(
            s,
            "\n### Data set {} — R = {} (Fieller 95 % CI [{}, {}])\n\n| explanation | parameter | value | 95 % CI | plausible? | why |\n|---|---|---|---|---|---|",
            case.data_set,
            f(obs.ratio, 4),
            f(obs.ci_low, 4),
            f(obs.ci_high, 4)
        );
        for fit in &case.fits {
            let unit = if fit.unit.is_empty() {
                String::new()
            } else {
                format!(" ({})", fit.unit)
            };
            let _ = writeln!(
                s,
                "| {} (`{}`) | {}{unit} | {} | {} | {} | {} |",
                fit.title,
                fit.hypothesis,
                fit.parameter.replace('|', "\\|"),
                fo(fit.value, 4),
                fit.ci.map_or_else(
                    || "—".to_owned(),
                    |(a, b)| format!("[{}, {}]", f(a, 4), f(b, 4))
                ),
                fit.plausibility,
                fit.explanation.replace('|', "\\|").replace('\n', " ")
            );
        }
        let same = &case.indistinguishable;
        let _ = writeln!(
            s,
            "\nPlausible explanations that this single-frequency data set cannot tell apart: {}.",
            if same.is_empty() {
                "none".to_owned()
            } else {
                same.iter()
                    .map(|h| format!("`{h}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
    }
    let _ = writeln!(
        s,
        "\n**What one spin rate cannot tell apart, and why.** A first- or second-order roll-off (|H(f_spin)| < 1), a mount angle different from the nominal 75° (the amplitude line scales with sin θ2,true/sin 75° and the average line with cos θ2,true/cos 75°), and Eq 5's two scale factors (Sf₂ ≠ Sf₁) each multiply the amplitude slope by one constant at one spin rate and leave both lines straight, with the same intercepts and the same scatter: the report's data, all taken at one spin rate, are fitted equally well by each of them, and their inverse values above are all physically reasonable. (The joint fit of (b, Sf, θ2) in section 1 is the mount-error reading of the same two slopes.) The same holds for too few samples per cycle if the sample clock were locked to the spin with the crest between samples (`c-sampling-locked-phase`: a constant factor cos(π·f_spin/fs) without extra scatter). Only the frequency experiment separates them — a roll-off makes R fall with the spin rate and delays the sinusoid by atan(f/fc), crest sampling makes it depend on fs/f_spin, a mount error or Eq 5 keeps R constant in f (section 4) — and only a measurement of the mount angle separates a mount error from Eq 5. Explanations graded implausible or impossible above contradict something else in the tables (the amplitude scatter, the zero amplitudes at θm = 0° and 180°, or the size of the effect a bounded error can make)."
    );
}

fn sweep_label(p: &McSweepPoint) -> String {
    if p.assignments.is_empty() {
        "(no sweep)".to_owned()
    } else {
        p.assignments
            .iter()
            .map(|(k, v)| format!("{} = {}", k.rsplit('.').next().unwrap_or(k), fmt_num(*v)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Mean ± Monte Carlo standard error of a summary row.
fn mean_se(r: Option<&SummaryRow>, prec: usize) -> String {
    match r {
        Some(r) => match r.mean {
            Some(m) => format!(
                "{} ± {}",
                f(m, prec),
                r.mc_se_mean.map_or_else(|| "—".to_owned(), |e| se(e, prec))
            ),
            None => "—".to_owned(),
        },
        None => "—".to_owned(),
    }
}

/// The headline of a hypothesis: per estimator, the ratio's range over the sweep.
fn headline(run: &HypothesisRun) -> Vec<String> {
    let mut out = Vec::new();
    for e in &run.scenario.analysis.estimators {
        let vals: Vec<(usize, f64, f64)> = run
            .result
            .points
            .iter()
            .filter_map(|p| {
                let r = run.row(p.point.index, &e.name, McQuantity::Ratio)?;
                Some((p.point.index, r.mean?, r.mc_se_mean.unwrap_or(f64::NAN)))
            })
            .collect();
        let Some(lo) = vals.iter().min_by(|a, b| a.1.total_cmp(&b.1)) else {
            continue;
        };
        let hi = vals.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or(lo);
        let at = |i: usize| sweep_label(&run.result.points[i].point);
        out.push(format!(
            "`{}` ({} + {}): ratio Sf_amp/|Sf_avg| from {} ± {} ({}) to {} ± {} ({})",
            e.name,
            e.level,
            e.amplitude,
            f(lo.1, 4),
            se(lo.2, 4),
            at(lo.0),
            f(hi.1, 4),
            se(hi.2, 4),
            at(hi.0)
        ));
    }
    out
}

fn write_hypothesis(s: &mut String, links: &RunLinks<'_>) {
    let run = links.run;
    let _ = writeln!(
        s,
        "\n### `{}` — {}\n",
        run.hypothesis.stem(),
        run.scenario.description
    );
    let _ = writeln!(
        s,
        "Outputs: [summary.json]({0}/summary.json), [summary.csv]({0}/summary.csv), [scenario.resolved.toml]({0}/scenario.resolved.toml); {1} trials per sweep point.\n",
        links.dir, run.scenario.monte_carlo.trials
    );
    for h in headline(run) {
        let _ = writeln!(s, "- {h}");
    }
    let ests = &run.scenario.analysis.estimators;
    let _ = write!(s, "\n| point | sweep | \\|H(f_spin)\\| |");
    for e in ests {
        let _ = write!(s, " `{}` ratio ± MC s.e. |", e.name);
    }
    let _ = write!(s, "\n|---|---|---|");
    for _ in ests {
        let _ = write!(s, "---|");
    }
    let _ = writeln!(s);
    for p in &run.result.points {
        let _ = write!(
            s,
            "| {} | {} | {} |",
            p.point.index,
            sweep_label(&p.point),
            f(p.filter.spin_gain, 4)
        );
        for e in ests {
            let _ = write!(
                s,
                " {} |",
                mean_se(run.row(p.point.index, &e.name, McQuantity::Ratio), 4)
            );
        }
        let _ = writeln!(s);
    }
    let sweeps: Vec<&String> = links
        .figures
        .iter()
        .filter(|l| link_stem(l).starts_with("sweep-"))
        .collect();
    if !sweeps.is_empty() {
        let _ = writeln!(s);
        for link in sweeps {
            let _ = writeln!(s, "![{}]({link})", link_stem(link));
        }
    }
}

/// Section 4: the cutoff fit, the signatures and the phase lag.
fn write_frequency(s: &mut String, doc: &StudyDocument<'_>) {
    let _ = writeln!(
        s,
        "\n## 4. The frequency experiment\n\nThe experiment the report asks for, simulated: the same calibration repeated at several spin rates, for a sensor with a 16 Hz first-order roll-off (`frequency-rolloff`), for one with a 2.5° mount error and infinite bandwidth (`frequency-mount`), and for one sampled at a fixed rate (`frequency-sampling`)."
    );
    let find = |h: Hypothesis| doc.runs.iter().find(|r| r.run.hypothesis == h);
    if let Some(links) = find(Hypothesis::FrequencyRolloff) {
        write_cutoff_fit(s, links.run);
    }
    let _ = writeln!(s, "\n### Signatures: how R depends on the spin rate");
    for (h, what) in [
        (
            Hypothesis::FrequencyRolloff,
            "roll-off (expected: R falls with f as |H(f)|)",
        ),
        (
            Hypothesis::FrequencyMount,
            "mount error (expected: R constant in f)",
        ),
        (
            Hypothesis::FrequencySampling,
            "sampling (expected: R depends on fs/f_spin)",
        ),
    ] {
        if let Some(links) = find(h) {
            write_signature(s, links, what);
        }
    }
    match (find(Hypothesis::FrequencyRolloff), doc.phase_lag) {
        (Some(links), Some(lag)) => write_phase_lag(s, links.run, &lag),
        _ => {
            let _ = writeln!(
                s,
                "\nThe scenario `frequency-rolloff` is not embedded in this build: no frequency experiment."
            );
        }
    }
}

fn write_phase_lag(s: &mut String, run: &HypothesisRun, lag: &PhaseLagLinks<'_>) {
    let lags = lag.lags;
    let max_disc = lags
        .iter()
        .map(|l| (l.measured - l.discrete).abs())
        .fold(0.0, f64::max);
    let max_analog = lags
        .iter()
        .map(|l| (l.measured - l.analog).abs())
        .fold(0.0, f64::max);
    let max_check = lags.iter().map(|l| l.ideal_check).fold(0.0, f64::max);
    let fs = run.scenario.experiment.record.fs_internal_hz();
    let _ = writeln!(
        s,
        "\n### Phase lag of a first-order sensor\n\nOne noise-free record per spin frequency of `frequency-rolloff` (its sensor without noise and ADC), fitted with the IEEE 1057 three-parameter sine fit; the lag is the ideal signal's phase minus the fitted phase. The analytic ideal phase agrees with a sine fit of the simulator's ideal stage to {max_check:.1e} rad.\n\n| f_spin (Hz) | measured lag (°) | analog atan(f/fc) (°) | discrete filter (°) |\n|---|---|---|---|"
    );
    for l in lags {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            fmt_num(l.spin_hz),
            f(l.measured.to_degrees(), 3),
            f(l.analog.to_degrees(), 3),
            f(l.discrete.to_degrees(), 3)
        );
    }
    let verdict = if max_disc <= PHASE_LAG_TOL_RAD {
        "within"
    } else {
        "**exceeds**"
    };
    let why = match run.scenario.sensor.discretization {
        Discretization::Exact => format!(
            "the zero-order-hold discretization's own phase: the hold adds the half-step delay π·f/fs_internal, {}° at the highest frequency with fs_internal = {} Hz",
            f(
                lags.last()
                    .map_or(f64::NAN, |l| (PI * l.spin_hz / fs).to_degrees()),
                3
            ),
            fmt_num(fs)
        ),
        _ => "the discretization's own phase".to_owned(),
    };
    let _ = writeln!(
        s,
        "\nMax |measured − discrete filter phase| = {max_disc:.2e} rad, {verdict} the tolerance {PHASE_LAG_TOL_RAD:.0e} rad: **phase-lag max deviation {max_disc:.2e} rad**. Max |measured − analog atan(f/fc)| = {}°: {why}, not a measurement error. A measured phase lag that follows atan(f/fc) is a roll-off's second, independent signature; a mount error or Eq 5 adds no lag.\n\n![phase lag]({})\n\nTable: [phase-lag.csv]({})",
        f(max_analog.to_degrees(), 3),
        lag.figure,
        lag.table
    );
}

/// The fitted cutoff of each estimator of the roll-off sweep (the sine3
/// estimator first: it is the headline).
fn write_cutoff_fit(s: &mut String, run: &HypothesisRun) {
    let (truth, rows) = cutoff_fits(run);
    let _ = writeln!(
        s,
        "\n### Fitting the cutoff\n\nFrom `frequency-rolloff`: each estimator's mean Sf_amp at each spin rate, fitted with `magsonde_est::freq::fit_cutoff` to A(f) = a₀/√(1 + (f/fc)²) by weighted least squares (weights 1/MC s.e.²; unweighted where a standard error is zero). The interval is the fit's 95 % t interval (n − 2 df), which reflects the Monte Carlo error only.\n\n| estimator | points | fc ± s.e. (Hz) | 95 % CI (Hz) | a₀ ± s.e. | true fc (Hz) | covered? | fc − true |\n|---|---|---|---|---|---|---|---|"
    );
    let mut headline = None;
    for row in &rows {
        let name = row.estimator.as_str();
        match &row.fit {
            Ok(fit) => {
                let covers = row.covers;
                let _ = writeln!(
                    s,
                    "| `{name}` | {} | {} ± {} | [{}, {}] | {} ± {} | {} | {} | {} |",
                    row.points,
                    f(fit.fc_hz, 3),
                    se(fit.se_fc_hz, 3),
                    f(fit.ci_fc_hz.0, 3),
                    f(fit.ci_fc_hz.1, 3),
                    f(fit.a0, 3),
                    se(fit.se_a0, 3),
                    truth.map_or_else(|| "—".to_owned(), fmt_num),
                    match covers {
                        Some(true) => "yes",
                        Some(false) => "no",
                        None => "—",
                    },
                    truth.map_or_else(
                        || "—".to_owned(),
                        |t| format!(
                            "{} ({} %)",
                            f(fit.fc_hz - t, 3),
                            f(100.0 * (fit.fc_hz - t) / t, 2)
                        )
                    )
                );
                if headline.is_none() {
                    headline = Some((name, fit, covers));
                }
            }
            Err(e) => {
                let _ = writeln!(
                    s,
                    "| `{name}` | {} | fit failed: {e} | — | — | — | — | — |",
                    row.points
                );
            }
        }
    }
    if let Some((name, fit, covers)) = headline {
        let _ = writeln!(
            s,
            "\n**Fitted cutoff ({name}): fc = {} ± {} Hz, 95 % CI [{}, {}] Hz, against the scenario's true cutoff {} Hz.** {}",
            f(fit.fc_hz, 3),
            se(fit.se_fc_hz, 3),
            f(fit.ci_fc_hz.0, 3),
            f(fit.ci_fc_hz.1, 3),
            truth.map_or_else(|| "—".to_owned(), fmt_num),
            match covers {
                Some(true) => "The interval covers it.",
                Some(false) =>
                    "The interval misses it: besides the Monte Carlo error, the estimator's amplitude carries small systematic errors that change with the spin rate (ADC quantization, fewer samples per cycle at high f — compare the Monte Carlo ratio of `frequency-mount` below, which has no roll-off), and the simulated filter is the discretized one. The frequency experiment recovers the cutoff to the relative error in the last column.",
                None => "",
            }
        );
    }
}

/// One signature table: R per spin rate for each estimator, and how it changes.
fn write_signature(s: &mut String, links: &RunLinks<'_>, what: &str) {
    let run = links.run;
    let ests = &run.scenario.analysis.estimators;
    let _ = writeln!(
        s,
        "\n#### `{}` — {what}\n\n{}\n",
        run.hypothesis.stem(),
        run.scenario.description
    );
    let _ = write!(s, "| f_spin (Hz) | fs/f_spin | \\|H(f_spin)\\| |");
    for e in ests {
        let _ = write!(s, " `{}` R ± MC s.e. |", e.name);
    }
    let _ = write!(s, "\n|---|---|---|");
    for _ in ests {
        let _ = write!(s, "---|");
    }
    let _ = writeln!(s);
    for p in &run.result.points {
        let fsp = p.params.spin_hz;
        let _ = write!(
            s,
            "| {} | {} | {} |",
            fmt_num(fsp),
            f(p.params.sample_rate_hz / fsp, 2),
            f(p.filter.spin_gain, 4)
        );
        for e in ests {
            let _ = write!(
                s,
                " {} |",
                mean_se(run.row(p.point.index, &e.name, McQuantity::Ratio), 4)
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s);
    for sig in signature(run) {
        let (first, last) = (sig.first, sig.last);
        let _ = writeln!(
            s,
            "- `{}`: R {}: {} ± {} at {} Hz, {} ± {} at {} Hz (change {}, {} %, {} combined s.e.); range over the sweep [{}, {}], largest MC s.e. {}.",
            sig.estimator,
            sig.verdict,
            f(first.1, 4),
            se(first.2, 4),
            fmt_num(first.0),
            f(last.1, 4),
            se(last.2, 4),
            fmt_num(last.0),
            f(sig.change, 4),
            f(100.0 * sig.relative, 2),
            if sig.z.is_finite() {
                format!("{:.1}", sig.z.abs())
            } else {
                "—".to_owned()
            },
            f(sig.range.0, 4),
            f(sig.range.1, 4),
            se(sig.max_se, 4)
        );
    }
    if let Some(link) = links
        .figures
        .iter()
        .find(|l| link_stem(l).starts_with("sweep-ratio"))
    {
        let _ = writeln!(
            s,
            "\n![R against f_spin, {}]({link})",
            run.hypothesis.stem()
        );
    }
}

/// `phase-lag.csv`: spin_hz and the measured, analog and discrete lags (°),
/// every number a [`csv_number`](magsonde_mc::files::csv_number).
pub fn phase_lag_csv(lags: &[LagPoint]) -> String {
    use magsonde_mc::files::csv_number;
    let mut csv = String::from("spin_hz,measured_lag_deg,analog_lag_deg,discrete_lag_deg\n");
    for l in lags {
        let cells = [
            l.spin_hz,
            l.measured.to_degrees(),
            l.analog.to_degrees(),
            l.discrete.to_degrees(),
        ]
        .map(|v| csv_number(Some(v)));
        let _ = writeln!(csv, "{}", cells.join(","));
    }
    csv
}

/// The phase-lag figure (`phase-lag`): measured and discrete-filter lag
/// against the spin rate on a log axis, with the analog atan(f/fc) of a
/// first-order sensor of cutoff `fc`.
///
/// # Errors
/// A figure that cannot be drawn.
pub fn phase_lag_figure(
    lags: &[LagPoint],
    fc: Option<f64>,
    format: Format,
) -> crate::Result<Rendered> {
    let series = vec![SweepSeries {
        label: "measured lag (sine3 fit, noise-free record)".into(),
        points: lags
            .iter()
            .map(|l| SweepPoint {
                x: l.spin_hz,
                mean: l.measured.to_degrees(),
                mean_error: 0.0,
                band: None,
            })
            .collect(),
    }];
    let mut analytic = vec![Curve {
        label: "discrete filter −arg H_d(f) (Simulator::spin_response)".into(),
        points: lags
            .iter()
            .map(|l| (l.spin_hz, l.discrete.to_degrees()))
            .collect(),
    }];
    if let (Some(fc), Some(lo), Some(hi)) = (
        fc,
        lags.first().map(|l| l.spin_hz),
        lags.last().map(|l| l.spin_hz),
    ) {
        let n = 200;
        let (a, b) = (lo.ln(), hi.ln());
        analytic.insert(
            0,
            Curve {
                label: format!("analog atan(f/fc), fc = {} Hz", fmt_num(fc)),
                points: (0..=n)
                    .map(|i| {
                        let x = (a + (b - a) * i as f64 / n as f64).exp();
                        (x, first_order_phase_lag_rad(x, fc).to_degrees())
                    })
                    .collect(),
            },
        );
    }
    let plot = SweepPlot {
        dataset: "frequency experiment: phase lag of the spin sinusoid".into(),
        x: Quantity::new("Spin frequency f_spin", "Hz"),
        y: Quantity::new("Phase lag", "degrees"),
        series,
        analytic,
        references: Vec::new(),
        error_note: None,
        curve_style: CurveStyle::Dashed,
    };
    let cfg = FigureConfig {
        log_x: true,
        ..FigureConfig::with_format(format)
    };
    let figure = plot
        .render(&cfg)
        .map_err(|source| crate::ReportError::Figure {
            what: "phase-lag figure".into(),
            stem: "phase-lag".into(),
            source,
        })?;
    Ok(Rendered {
        stem: "phase-lag".into(),
        figure,
    })
}

/// The cutoff of the scenario's first-order roll-off, for the figure.
pub fn lag_figure_cutoff(run: &HypothesisRun) -> Option<f64> {
    first_order_cutoff(&run.scenario.sensor.bandwidth)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn link_stems() {
        assert_eq!(link_stem("a/b/sweep-ratio.png"), "sweep-ratio");
        assert_eq!(link_stem("fit"), "fit");
    }
}
