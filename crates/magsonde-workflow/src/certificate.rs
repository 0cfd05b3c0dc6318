//! `magsonde calibrate --budget FILE [--certificate DIR]`: the uncertainty
//! budget of a one-rate calibration (`magsonde_budget`: the GUM, the
//! Monte Carlo method and the JCGM 101 §8 validation) and the calibration
//! certificate: `DIR/certificate.html` (figures embedded),
//! `DIR/certificate.md`, `DIR/certificate.json` (every number of the budget
//! tables) and the figures.

use std::path::{Path, PathBuf};

use magsonde_budget::BudgetError;
use magsonde_budget::evaluation::evaluate;
use magsonde_budget::file;
use magsonde_est::calib::{CalRecord, Calibration};
use magsonde_plot::Format;
use magsonde_report::certificate::{CertificateInput, CertificateJson, document, missing};
use magsonde_report::figures::{CalFigureConfig, calibration_figures};
use magsonde_report::html::HtmlReport;
use magsonde_report::run::report_document;
use magsonde_study::options::{Opt, OptionError};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;

use crate::VERSION;
use crate::error::{Error, ErrorKind, Result};
use crate::figures::{Album, link};
use crate::monitor::Monitor;
use crate::store::{Store, write_text};

/// The budget file and, optionally, where the certificate goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BudgetJob {
    /// The budget TOML.
    pub file: PathBuf,
    /// The certificate's folder.
    pub certificate: Option<PathBuf>,
}

/// What the budget is about: the calibrated data and how.
pub(crate) struct Subject<'a> {
    /// The data set's name.
    pub name: &'a str,
    /// The data file as given.
    pub file: &'a str,
    /// The records calibrated.
    pub records: &'a [CalRecord],
    /// The calibration.
    pub calibration: &'a Calibration,
    /// The method in words.
    pub method: String,
}

/// A budget failure: bad input unless the model failed at a draw.
fn budget_error(path: &Path, e: BudgetError) -> Error {
    let what = OptionError::refused(
        Opt::Budget,
        path.display(),
        "cannot evaluate the uncertainty budget",
    );
    match e {
        BudgetError::Model(_) | BudgetError::Draws { .. } => {
            Error::option_from(ErrorKind::Runtime, what, e)
        }
        BudgetError::NotInclined => {
            let asks = OptionError::Asks {
                what: e.to_string(),
                option: Opt::Sensor,
                value: "inclined",
            };
            Error::option_from(ErrorKind::Input, what, asks)
        }
        _ => Error::option_from(ErrorKind::Input, what, e),
    }
}

/// Evaluate the budget and write the certificate; returns the budget's
/// text (appended to the report).
pub(crate) fn run(
    store: &dyn Store,
    monitor: &dyn Monitor,
    job: &BudgetJob,
    subject: &Subject<'_>,
) -> Result<String> {
    let budget_file = job.file.display().to_string();
    let text = store.read_text(&job.file)?;
    let parsed = file::parse(&budget_file, &text).map_err(Error::input)?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(parsed.monte_carlo.seed);
    let budget = evaluate(subject.records, subject.calibration, &parsed, &mut rng)
        .map_err(|e| budget_error(&job.file, e))?;
    let input = CertificateInput {
        name: subject.name,
        file: subject.file,
        budget_file: &budget_file,
        method: &subject.method,
        info: parsed.certificate.as_ref(),
        budget: &budget,
    };
    let doc = document(&input);
    if let Some(dir) = &job.certificate {
        let gaps = missing(input.info);
        if !gaps.is_empty() {
            monitor.warning(
                &format!(
                    "{budget_file}: the certificate lacks required items ({}); it names them and \
                 fills in none",
                    gaps.join(", ")
                )
                .into(),
            );
        }
        let hash = magsonde_mc::checkpoint::scenario_hash(&format!("{}\n{text}", subject.file));
        write_certificate(store, dir, (&input, subject.calibration), &doc, &hash)?;
    }
    let mut text = magsonde_report::doc::Document(vec![magsonde_report::doc::Block::Heading(
        2,
        format!("Uncertainty budget ({budget_file})"),
    )]);
    text.0.extend(doc.0);
    Ok(format!("\n{}", text.to_text()))
}

fn write_certificate(
    store: &dyn Store,
    dir: &Path,
    (input, cal): (&CertificateInput<'_>, &Calibration),
    doc: &magsonde_report::doc::Document,
    inputs_hash: &str,
) -> Result<()> {
    let mut album = Album::new();
    let fig_cfg = CalFigureConfig {
        format: Format::Svg,
        ..CalFigureConfig::default()
    };
    let figures = album.render_into(store, dir, || {
        calibration_figures(cal, input.name, &fig_cfg)
    })?;
    let links: Vec<String> = figures.iter().map(|p| link(dir, p)).collect();
    let title = input
        .info
        .and_then(|i| i.title.clone())
        .unwrap_or_else(|| format!("Calibration certificate — {}", input.name));
    let markdown = report_document(&title, doc, &links);
    let json = CertificateJson {
        program: "magsonde",
        version: VERSION,
        file: input.file,
        budget_file: input.budget_file,
        name: input.name,
        method: input.method,
        certificate: input.info,
        missing: missing(input.info),
        budget: input.budget,
        figures: links.clone(),
    };
    let json_text = serde_json::to_string_pretty(&json).map_err(Error::runtime)?;
    write_text(store, &dir.join("certificate.md"), &markdown)?;
    write_text(store, &dir.join("certificate.json"), &json_text)?;
    let compact = serde_json::to_string(&json).map_err(Error::runtime)?;
    album.write_html(
        store,
        dir,
        "certificate.html",
        &HtmlReport {
            title: &title,
            markdown: &markdown,
            results_json: &compact,
            inputs_hash,
        },
    )?;
    Ok(())
}

/// The calibration method of `cal` in words, for the certificate.
pub(crate) fn method(cal: &Calibration) -> String {
    let c = &cal.config;
    format!(
        "{}, |M| = {}; average line vs cos θm and amplitude line vs |sin θm| by ordinary least \
         squares (outlier policies: average {}, amplitude {}); Sf_avg = s_avg/(|M| cos θ2), \
         Sf_amp = s_amp/(|M| sin θ2), the joint (b, Sf, θ2) fit and R = Sf_amp/|Sf_avg| \
         (magsonde_est::calib)",
        magsonde_report::format::geometry(&c.geometry),
        magsonde_report::format::short(c.field),
        c.average_outliers,
        c.amplitude_outliers,
    )
}
