//! `run`: the Monte Carlo study of a scenario, as `magsonde run`.

use std::path::Path;

use magsonde_workflow::run::{RunOverrides, RunSettings, Workers, prepare, run_scenario};
use pyo3::prelude::*;

use crate::calibrate::collect_figures;
use crate::error::{check_threads, figure_format, to_py};
use crate::monitor::PyMonitor;
use crate::results::{Doc, doc_methods, notebook};
use crate::store::Files;

/// A Monte Carlo run's summary: summary.json's document (`to_json()` is the
/// file `magsonde run` writes, byte for byte), summary.csv and the figures.
/// The document's keys are attributes: `program`, `version`, `scenario`,
/// `settings`, `points`, `rows`, …
///
/// Example::
///
///     s = magsonde.run("scenarios/bench/report-mc.toml", trials=2000, seed=1)
///     [r["mean"] for r in s.rows if r["quantity"] == "ratio"]
#[pyclass(module = "magsonde", frozen)]
#[derive(Debug)]
pub struct Summary {
    doc: Doc,
    csv: String,
}

doc_methods!(Summary, {
    /// summary.csv's text.
    fn to_csv(&self) -> String {
        self.csv.clone()
    }
});

/// Run the Monte Carlo study of a scenario (a path, a TOML string or a
/// dict), as `magsonde run SCENARIO --trials N --seed S --threads T`.
///
/// The GIL is released while it runs; Ctrl-C raises KeyboardInterrupt
/// within a second; `progress(done, total)` is called after each wave.
///
/// Example::
///
///     s = magsonde.run("scenarios/bench/report-mc.toml", trials=2000, seed=1)
///     open("summary.json", "w").write(s.to_json())
#[pyfunction]
#[pyo3(signature = (scenario, *, trials=None, seed=None, threads=None, figures=false, format="png", force=false, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    trials: Option<u64>,
    seed: Option<u64>,
    threads: Option<usize>,
    figures: bool,
    format: &str,
    force: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<Summary> {
    let (file, sc) = crate::scenario::scenario(py, scenario)?;
    check_threads(threads)?;
    let monitor = PyMonitor::new(progress);
    let overrides = RunOverrides {
        trials,
        seed,
        sharded: false,
        force,
    };
    let sc = prepare(&monitor, &file, || Ok(sc), &overrides).map_err(|e| to_py(&e))?;
    let format = figure_format(format)?;
    let settings = RunSettings {
        workers: Workers::Threads(threads),
        progress: true,
        figures: figures.then_some(format),
        distributions: true,
    };
    let files = Files::default();
    let out = Path::new("run");
    let outcome = py.detach(|| run_scenario(&files, &monitor, &sc, out, &settings));
    monitor.finish(py)?;
    let outcome = outcome.map_err(|e| to_py(&e))?;
    let text_of = |name: &str| {
        files
            .mem
            .get(&out.join(name))
            .map(|b| String::from_utf8_lossy(&b).into_owned())
            .unwrap_or_default()
    };
    let mut doc = Doc::new(
        text_of("summary.json"),
        magsonde_report::run::terminal_report(&outcome.result),
    )?;
    doc.notebook = notebook(&magsonde_report::summary::document(&outcome.result.rows()))?;
    collect_figures(&files, &outcome.figures, out, &mut doc);
    if !figures {
        doc.html = None;
    }
    Ok(Summary {
        doc,
        csv: text_of("summary.csv"),
    })
}
