//! `magsonde design`: the experiment design computed
//! (`magsonde_study::design`), and with an output directory its
//! design.json, figures and report.html.
//!
//! The inputs hash of report.html is the FNV-1a hash of the request
//! serialized as JSON (a scenario as its label and resolved TOML): the same
//! request gives the same hash wherever the report is written.

use std::path::{Path, PathBuf};

use magsonde_mc::checkpoint::scenario_hash;
use magsonde_plot::Format;
use magsonde_report::design::{design_figures, format_report};
use magsonde_report::html::HtmlReport;
use magsonde_report::run::text_document;
use magsonde_study::design::{self, DesignError, DesignReport, DesignRequest};

use crate::error::{Error, Result};
use crate::figures::{Album, link};
use crate::store::Store;

/// A design to compute and where its files go.
#[derive(Debug, Clone)]
pub struct DesignJob {
    /// The request.
    pub request: DesignRequest,
    /// Write design.json, the figures and report.html here.
    pub out: Option<PathBuf>,
    /// The figures' format.
    pub format: Format,
}

/// What a design produced.
#[derive(Debug, Clone)]
pub struct DesignOutcome {
    /// The design.
    pub report: DesignReport,
    /// Its readable table.
    pub text: String,
}

/// Compute the design of `job` and write its files.
///
/// # Errors
/// Bad input for a request that cannot be right (the message names the
/// option); runtime errors for a failed computation, drawing or storage.
pub fn design(store: &dyn Store, job: &DesignJob) -> Result<DesignOutcome> {
    let report = design::compute(&job.request).map_err(|e| match e {
        DesignError::Option(o) => Error::input(o),
        DesignError::Input(m) => Error::input(m),
        DesignError::Runtime(m) => Error::runtime(m),
    })?;
    let text = format_report(&report);
    if let Some(dir) = &job.out {
        write_files(store, job, dir, &report, &text)?;
    }
    Ok(DesignOutcome { report, text })
}

fn write_files(
    store: &dyn Store,
    job: &DesignJob,
    dir: &Path,
    report: &DesignReport,
    text: &str,
) -> Result {
    store.ensure_dir(dir)?;
    store.write_atomic(&dir.join("design.json"), &mut |w| {
        serde_json::to_writer_pretty(&mut *w, report)?;
        writeln!(w)
    })?;
    let mut album = Album::new();
    let figures = album.render_into(store, dir, || design_figures(report, job.format))?;
    let links: Vec<String> = figures.iter().map(|p| link(dir, p)).collect();
    let json = serde_json::to_string(report).map_err(Error::runtime)?;
    let inputs = serde_json::to_string(&job.request).map_err(Error::runtime)?;
    album.write_html_report(
        store,
        dir,
        &HtmlReport {
            title: "magsonde design",
            markdown: &text_document("magsonde design", text, &links),
            results_json: &json,
            inputs_hash: &scenario_hash(&inputs),
        },
    )?;
    Ok(())
}
