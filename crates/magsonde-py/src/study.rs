//! `study`: the ARL-MR-524 discrepancy study, as `magsonde study`.

use std::path::{Path, PathBuf};

use magsonde_study::discrepancy::TrialPolicy;
use magsonde_workflow::study::{StudyConfig, run as run_study};
use pyo3::prelude::*;

use crate::calibrate::collect_figures;
use crate::error::{check_threads, figure_format, to_py};
use crate::monitor::PyMonitor;
use crate::results::{Doc, doc_methods, keys_document, notebook};
use crate::store::Files;

/// The discrepancy study: its results (`to_json()` is the document report.html
/// embeds), report.md as `text`, report.html and every figure.
///
/// Example::
///
///     s = magsonde.study(trials=200)
///     open("report.html", "w").write(s.report_html)
#[pyclass(module = "magsonde", frozen)]
#[derive(Debug)]
pub struct Study {
    doc: Doc,
}

doc_methods!(Study);

/// Run the discrepancy study, as `magsonde study`: the report's four
/// calibrations reproduced, the inverse fits, every hypothesis scenario and the
/// phase-lag experiment. `trials` overrides every scenario's trial count;
/// `full=True` runs each with its own (default: the quick study). The GIL is
/// released while it runs; Ctrl-C raises KeyboardInterrupt within a second.
///
/// Example::
///
///     s = magsonde.study(trials=200)
///     print(s.text[:400])
#[pyfunction]
#[pyo3(signature = (*, trials=None, full=false, threads=None, format="png", progress=None))]
pub fn study(
    py: Python<'_>,
    trials: Option<u64>,
    full: bool,
    threads: Option<usize>,
    format: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<Study> {
    check_threads(threads)?;
    let format = figure_format(format)?;
    let cfg = StudyConfig {
        trials: match (trials, full) {
            (Some(t), _) => TrialPolicy::Fixed(t),
            (None, true) => TrialPolicy::Full,
            (None, false) => TrialPolicy::Quick,
        },
        out: PathBuf::from("study"),
        format,
        threads,
    };
    let files = Files::default();
    let monitor = PyMonitor::new(progress);
    let outcome = py.detach(|| run_study(&files, &monitor, &cfg));
    monitor.finish(py)?;
    let outcome = outcome.map_err(|e| to_py(&e))?;
    let text = files
        .mem
        .get(&outcome.report)
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .unwrap_or_default();
    let mut doc = Doc::new(outcome.results_json, text)?;
    doc.notebook = notebook(&keys_document(
        "magsonde study (report_html is the whole report)",
        &doc.value,
    ))?;
    let figures: Vec<PathBuf> = files
        .mem
        .paths()
        .into_iter()
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("png" | "svg")))
        .collect();
    collect_figures(&files, &figures, Path::new("study"), &mut doc);
    Ok(Study { doc })
}
