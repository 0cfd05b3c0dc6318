//! The report of `magsonde_study::design`: the text table `magsonde design`
//! prints, and its figures.

use magsonde_plot::{
    Curve, CurveStyle, DotPlot, DotPoint, DotSeries, FigureConfig, Format, Quantity, SweepPlot,
    SweepPoint, SweepSeries,
};
use magsonde_study::design::{
    ALPHA, DesignReport, DesignRow, EngineSe, McRate, McSe, PlanReport, RecordNoise, TARGET_POWER,
};
use magsonde_study::options::Flags;

use crate::figures::Rendered;
use crate::{ReportError, Result};

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.prec$}"))
}

fn mc_cell(m: Option<&McSe>) -> String {
    m.map_or("-".into(), |m| {
        format!(
            "{:.4}±{:.4}{}",
            m.mc,
            m.mc_error,
            if m.holds { "" } else { " FAILS" }
        )
    })
}

fn format_record_noise(n: &RecordNoise) -> String {
    let mut s = format!(
        "Record noise from {} ({} + {}): per-sample sigma {}, ADC step {}, noise gains {:.4} (DC) / \
         {:.4} (spin), {} samples per record\n",
        n.scenario,
        n.reductions.0,
        n.reductions.1,
        n.sample.sigma,
        n.sample.lsb,
        n.sample.noise_gain_dc,
        n.sample.noise_gain_spin,
        n.samples_per_record
    );
    s.push_str(&format!(
        "  sigma of the average:   theory {}, pilot {:.4} (pooled over 0..180 deg, {} records/angle) -> used {:.4} ({})\n",
        opt(n.theory.average, 4),
        n.pilot_sigma_average,
        n.pilot_records,
        n.sigma_average,
        n.source.0
    ));
    s.push_str(&format!(
        "  sigma of the amplitude: theory {}, pilot {:.4} -> used {:.4} ({})\n",
        opt(n.theory.amplitude, 4),
        n.pilot_sigma_amplitude,
        n.sigma_amplitude,
        n.source.1
    ));
    s.push_str("  pilot by angle (deg: sd avg, sd amp, noise bias of amp):");
    for p in &n.pilot_grid {
        s.push_str(&format!(
            " {}: {:.3}, {:.3}, {:+.3};",
            p.angle_deg, p.sd_average, p.sd_amplitude, p.noise_bias_amplitude
        ));
    }
    s.push_str("\n\n");
    s
}

fn engine_cell(e: Option<&EngineSe>) -> String {
    e.map_or("-".into(), |e| {
        format!(
            "{:.4}±{:.4} z={:+.1}/{:+.1}{}",
            e.mc,
            e.mc_error,
            e.z,
            e.z_pilot,
            match (e.holds, e.holds_pilot) {
                (true, true) => "",
                (false, true) => " FAILS(theory)",
                (true, false) => " FAILS(pilot)",
                (false, false) => " FAILS",
            }
        )
    })
}

fn bias_cell(e: Option<&EngineSe>) -> String {
    e.map_or("-".into(), |e| {
        format!(
            "{:+.3}±{:.3} ({:+.3}) z={:+.1}",
            e.bias, e.bias_error, e.predicted_bias.value, e.z_bias
        )
    })
}

fn format_engine(r: &DesignReport) -> String {
    let mut s = String::from(
        "\nEngine check (time series through magsonde_mc::engine; sd of the estimates ± MC error; \
         z against the design theory / against the pilot prediction; FAILS: |z| > 3)\n",
    );
    s.push_str(&format!(
        "{:<30} {:>6} {:>32} {:>32} {:>32}\n",
        "design", "trials", "se(b)", "se(Sf_avg)", "se(Sf_amp)"
    ));
    for d in &r.designs {
        if let Some(e) = &d.engine {
            s.push_str(&format!(
                "{:<30} {:>6} {:>32} {:>32} {:>32}\n",
                d.name,
                e.trials,
                engine_cell(Some(&e.se_bias)),
                engine_cell(e.se_sf_avg.as_ref()),
                engine_cell(Some(&e.se_sf_amp)),
            ));
        }
    }
    s.push_str(&format!(
        "{:<30} {:>6} {:>33} {:>33} {:>33} {:>19} {:>19}\n",
        "bias: MC ± err (pilot pred.)",
        "failed",
        "b",
        "Sf_avg",
        "Sf_amp",
        "P(rej|Eq4)",
        "P(rej|Eq5)"
    ));
    for d in &r.designs {
        if let Some(e) = &d.engine {
            let rate = |x: Option<&McRate>| {
                x.map_or("-".into(), |x| {
                    format!("{:.3}±{:.3} ({:.3})", x.mc, x.mc_error, x.predicted)
                })
            };
            s.push_str(&format!(
                "{:<30} {:>6} {:>33} {:>33} {:>33} {:>19} {:>19}\n",
                d.name,
                e.failed,
                bias_cell(Some(&e.se_bias)),
                bias_cell(e.se_sf_avg.as_ref()),
                bias_cell(Some(&e.se_sf_amp)),
                rate(e.ratio_test_eq4.as_ref()),
                rate(e.ratio_test_eq5.as_ref()),
            ));
        }
    }
    s.push_str(
        "  bias: MC mean - sensor truth (predicted from the pilot's mean record errors), z of the difference; \
         P(rej|.): rejection rate of the ratio test R = 1 at 5 % (predicted: noncentral t with the pilot's \
         se, bias and lack-of-fit inflation)\n",
    );
    s
}

/// The text table `magsonde design` prints.
pub fn format_report(r: &DesignReport) -> String {
    let mut s = format_header(r);
    s.push_str(&format_designs(r));
    if r.designs.iter().any(|d| d.engine.is_some()) {
        s.push_str(&format_engine(r));
    }
    if r.designs.iter().any(|d| d.mc.is_some()) {
        s.push_str(&format_mc(r));
    }
    if let Some(f) = &r.frequency {
        s.push_str(&format_frequency_plan(f));
        s.push_str(&format_frequency_checks(f));
    }
    s
}

/// The configuration line and, with a scenario, the record noise.
fn format_header(r: &DesignReport) -> String {
    let mut s = String::new();
    let c = &r.config;
    s.push_str(&format!(
        "magsonde design: {}, |M| = {}, sigma = {}{}, LSB = {} (sigma_eff = {:.4}), N = {}, \
         curvature delta = {}, Sf2/Sf1 = {}\n\n",
        crate::format::geometry(&c.geometry),
        c.field,
        c.sigma,
        c.amplitude_sigma
            .map_or(String::new(), |a| format!(" (amplitude {a:.4})")),
        c.lsb,
        c.variance().sqrt(),
        r.records,
        r.curvature,
        r.truth.2
    ));
    if let Some(n) = &r.record_noise {
        s.push_str(&format_record_noise(n));
    }
    s
}

/// The table of the designs' predicted standard errors and powers.
fn format_designs(r: &DesignReport) -> String {
    let mut s = format!(
        "{:<30} {:>3} {:>8} {:>8} {:>8} {:>8} {:>9} {:>7} {:>7} {:>7} {:>8}\n",
        "design",
        "n",
        "se(b)",
        "se(Sfav)",
        "se(Sfam)",
        "logdetM",
        "A [bit²]",
        "P(curv)",
        "P(amp²)",
        "P(Eq5)",
        "normal"
    );
    for d in &r.designs {
        let p = &d.prediction;
        s.push_str(&format!(
            "{:<30} {:>3} {:>8.4} {:>8} {:>8.4} {:>8.3} {:>9.4} {:>7} {:>7} {:>7} {:>8}\n",
            d.name,
            p.n,
            p.se_bias,
            opt(p.se_sf_avg, 4),
            p.se_sf_amp,
            p.log_det,
            p.a_value,
            opt(d.curvature_power_average, 3),
            opt(d.curvature_power_amplitude, 3),
            opt(d.eq4_vs_eq5_power, 3),
            opt(d.eq4_vs_eq5_power_normal, 3),
        ));
    }
    s
}

/// The record-level Monte Carlo check of the designs.
fn format_mc(r: &DesignReport) -> String {
    let mut s =
        String::from("\nMonte Carlo check (sd of the estimates ± MC error; FAILS: |z| > 3)\n");
    s.push_str(&format!(
        "{:<30} {:>6} {:>17} {:>17} {:>17} {:>13} {:>13}\n",
        "design", "trials", "se(b)", "se(Sf_avg)", "se(Sf_amp)", "P(curv) MC", "P(Eq5) MC"
    ));
    for d in &r.designs {
        if let Some(m) = &d.mc {
            let rate = |x: Option<&McRate>| {
                x.map_or("-".into(), |x| format!("{:.3}±{:.3}", x.mc, x.mc_error))
            };
            s.push_str(&format!(
                "{:<30} {:>6} {:>17} {:>17} {:>17} {:>13} {:>13}\n",
                d.name,
                m.trials,
                mc_cell(Some(&m.se_bias)),
                mc_cell(m.se_sf_avg.as_ref()),
                mc_cell(Some(&m.se_sf_amp)),
                rate(m.curvature_average.as_ref()),
                rate(m.eq4_vs_eq5.as_ref()),
            ));
        }
    }
    s
}

/// The frequency plan: the hypotheses, the chosen rates and repeats (or that none
/// reaches the power) and the record noise at each rate.
fn format_frequency_plan(f: &PlanReport) -> String {
    let mut s = format!(
        "\nFrequency plan: roll-off fc = {:.3} Hz vs constant ratio (mount error); \
         chi-square constancy test, alpha = {ALPHA}, power >= {TARGET_POWER}; \
         angle set at each rate: {}\n",
        f.cutoff_hz, f.angle_set
    );
    let [lo, hi] = f.rate_range;
    s.push_str(&format!(
        "  at least {lo} rates: {}\n",
        f.min_rates_reason.spelled(&Flags)
    ));
    match &f.plan {
        None => s.push_str(&format!(
            "  no plan with {lo}-{hi} rates in the rate range and <= 20 repeats reaches the power\n"
        )),
        Some(p) => {
            let rates: Vec<String> = p.rates_hz.iter().map(|x| format!("{x:.2}")).collect();
            s.push_str(&format!(
                "  rates (Hz): {}; {} repeat(s) of the set per rate; {} records; \
                 lambda = {:.2}; predicted power {:.4}\n",
                rates.join(", "),
                p.repeats,
                p.total_records,
                p.noncentrality,
                p.power
            ));
        }
    }
    for rn in &f.rate_noise {
        s.push_str(&format!(
            "  record sigma at {:.3} Hz ({} samples): average {:.4}, amplitude {:.4}\n",
            rn.rate_hz, rn.samples, rn.sigma_average, rn.sigma_amplitude
        ));
    }
    s
}

/// The engine and Monte Carlo checks of the frequency plan's power and size.
fn format_frequency_checks(f: &PlanReport) -> String {
    let mut s = String::new();
    if let Some(e) = &f.engine {
        let v = |x: &[f64]| {
            x.iter()
                .map(|r| format!("{r:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        s.push_str(&format!(
            "  Engine check ({} trials per hypothesis): (i) roll-off fc = {:.3} Hz: power {:.3} ± {:.3} \
             (predicted {:.3}); (ii) mount error {:+.3}° (same ratio at {} Hz): size {:.3} ± {:.3} \
             (nominal {ALPHA})\n",
            e.trials,
            f.cutoff_hz,
            e.power.mc,
            e.power.mc_error,
            e.power.predicted,
            e.mount_error_deg,
            e.reference_hz,
            e.size.mc,
            e.size.mc_error
        ));
        s.push_str(&format!(
            "    mean R at the rates: roll-off {} (theory {}); mount {} (theory {:.4})\n",
            v(&e.ratio_mean_rolloff),
            v(&e.ratio_theory_rolloff),
            v(&e.ratio_mean_mount),
            e.ratio_theory_mount
        ));
    }
    if let (Some(pw), Some(sz)) = (&f.mc_power, &f.mc_size) {
        s.push_str(&format!(
            "  Monte Carlo: power {:.3} ± {:.3} (predicted {:.3}); size {:.3} ± {:.3} (nominal {ALPHA})\n",
            pw.mc, pw.mc_error, pw.predicted, sz.mc, sz.mc_error
        ));
    }
    s
}

/// One scale factor's values in a design row: (design-theory se, pilot se,
/// Monte Carlo (sd, MC error)).
type SeValues = (f64, Option<f64>, Option<(f64, f64)>);

/// Picks the [`SeValues`] of one scale factor from a design row.
type SePick = fn(&DesignRow) -> Option<SeValues>;

/// The design figures: `design_se` (predicted and Monte Carlo standard
/// errors of Sf_amp and Sf_avg per design) and, for an inclined sensor with
/// a plan, `frequency_power` (power against repeats).
///
/// # Errors
/// A figure that cannot be drawn.
pub fn design_figures(r: &DesignReport, format: Format) -> Result<Vec<Rendered>> {
    let mut out = Vec::new();
    let fc = FigureConfig::with_format(format);
    // Predicted (design theory and, with a scenario, the pilot) and Monte
    // Carlo se of Sf_amp and Sf_avg, one row per design (a dot plot: the
    // designs have no order, so no line joins them).
    let engine = r.designs.iter().any(|d| d.engine.is_some());
    let mc_name = if engine {
        "Engine Monte Carlo"
    } else {
        "Record-level Monte Carlo"
    };
    let mut series = Vec::new();
    for (label, f) in se_picks() {
        let vals: Vec<(usize, SeValues)> = r
            .designs
            .iter()
            .enumerate()
            .filter_map(|(i, d)| f(d).map(|v| (i, v)))
            .collect();
        series.extend(se_series(label, &vals, mc_name));
    }
    let plot = DotPlot {
        dataset: format!("{} candidate designs", r.designs.len()),
        quantity: Quantity::new("Standard error of the scale factor", "bits per field unit"),
        category_name: "Design".into(),
        categories: r.designs.iter().map(|d| d.name.clone()).collect(),
        series,
    };
    out.push(save("design_se", plot.render(&fc))?);
    if let Some(f) = &r.frequency {
        out.push(save("frequency_power", power_plot(f).render(&fc))?);
    }
    Ok(out)
}

/// The [`SeValues`] pickers of Sf_amp and Sf_avg (the engine's Monte Carlo values
/// before the record-level ones).
fn se_picks() -> [(&'static str, SePick); 2] {
    [
        ("Sf_amp", |d| {
            let mc = d
                .engine
                .as_ref()
                .map(|e| (e.se_sf_amp.mc, e.se_sf_amp.mc_error))
                .or(d
                    .mc
                    .as_ref()
                    .map(|m| (m.se_sf_amp.mc, m.se_sf_amp.mc_error)));
            Some((
                d.prediction.se_sf_amp,
                d.record_model.map(|m| m.se_sf_amp.value),
                mc,
            ))
        }),
        ("Sf_avg", |d| {
            let mc = d
                .engine
                .as_ref()
                .and_then(|e| e.se_sf_avg.map(|x| (x.mc, x.mc_error)))
                .or(d
                    .mc
                    .as_ref()
                    .and_then(|m| m.se_sf_avg.map(|x| (x.mc, x.mc_error))));
            d.prediction.se_sf_avg.map(|p| {
                (
                    p,
                    d.record_model.and_then(|m| m.se_sf_avg.map(|x| x.value)),
                    mc,
                )
            })
        }),
    ]
}

/// The design-theory, pilot and Monte Carlo dot series of one scale factor
/// (`vals`: design index and values), leaving out empty ones.
fn se_series(label: &str, vals: &[(usize, SeValues)], mc_name: &str) -> Vec<DotSeries> {
    let dots = |pts: Vec<DotPoint>, name: String| {
        (!pts.is_empty()).then_some(DotSeries {
            label: name,
            points: pts,
        })
    };
    let theory = vals
        .iter()
        .map(|&(k, v)| DotPoint {
            category: k,
            value: v.0,
            error: 0.0,
        })
        .collect();
    let pilot = vals
        .iter()
        .filter_map(|&(k, v)| {
            v.1.map(|p| DotPoint {
                category: k,
                value: p,
                error: 0.0,
            })
        })
        .collect();
    let mc = vals
        .iter()
        .filter_map(|&(k, v)| {
            v.2.map(|(mc, err)| DotPoint {
                category: k,
                value: mc,
                error: err,
            })
        })
        .collect();
    [
        dots(theory, format!("Design theory se({label})")),
        dots(pilot, format!("Pilot (per-angle record sd) se({label})")),
        dots(mc, format!("{mc_name} sd of {label} (± MC error)")),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// The frequency plan's predicted power against repeats, with the Monte Carlo power
/// of the plan and the target power.
fn power_plot(f: &PlanReport) -> SweepPlot {
    let curve: Vec<(f64, f64)> = f.power_curve.iter().map(|&(n, p)| (n as f64, p)).collect();
    let mut series = vec![SweepSeries {
        label: "Predicted power".into(),
        points: curve
            .iter()
            .map(|&(x, y)| SweepPoint {
                x,
                mean: y,
                mean_error: 0.0,
                band: None,
            })
            .collect(),
    }];
    let mc = f.mc_power.as_ref().or(f.engine.as_ref().map(|e| &e.power));
    if let (Some(p), Some(m)) = (&f.plan, mc) {
        series.push(SweepSeries {
            label: "Monte Carlo power (± MC error)".into(),
            points: vec![SweepPoint {
                x: p.repeats as f64,
                mean: m.mc,
                mean_error: m.mc_error,
                band: None,
            }],
        });
    }
    SweepPlot {
        dataset: format!("roll-off fc = {:.2} Hz vs constant ratio", f.cutoff_hz),
        x: Quantity::dimensionless("Repeats of the angle set per spin rate"),
        y: Quantity::dimensionless("Power of the constancy test"),
        series,
        analytic: vec![Curve {
            label: format!("Target power {TARGET_POWER}"),
            points: vec![(1.0, TARGET_POWER), (curve.len() as f64, TARGET_POWER)],
        }],
        references: vec![],
        error_note: None,
        curve_style: CurveStyle::Dashed,
    }
}

fn save(
    stem: &str,
    fig: std::result::Result<magsonde_plot::Figure, magsonde_plot::PlotError>,
) -> Result<Rendered> {
    let figure = fig.map_err(|source| ReportError::Figure {
        what: stem.replace('_', " "),
        stem: stem.to_owned(),
        source,
    })?;
    Ok(Rendered {
        stem: stem.to_owned(),
        figure,
    })
}
