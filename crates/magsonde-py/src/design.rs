//! `design`: the experiment design, as `magsonde design`.

use magsonde_study::design::{DesignRequest, ScenarioInput, SensorKind, VerifyMode};
use magsonde_study::options::{Opt, OptionError};
use magsonde_workflow::design::{DesignJob, design as run_design};
use pyo3::prelude::*;

use crate::calibrate::collect_figures;
use crate::error::{bad_option, figure_format, to_py};
use crate::results::{Doc, doc_methods, keys_document, notebook};
use crate::store::Files;

/// An experiment design: `magsonde design --json`'s document (the optimal
/// angle sets, predicted standard errors and powers, the frequency plan and
/// the Monte Carlo checks) and its table.
///
/// Example::
///
///     d = magsonde.design(sensor="inclined", records=12, verify_trials=0)
///     print(d)
#[pyclass(module = "magsonde", frozen)]
#[derive(Debug)]
pub struct Design {
    doc: Doc,
}

doc_methods!(Design);

/// Compute an experiment design, as `magsonde design` with the same options.
///
/// Example::
///
///     d = magsonde.design(sensor="inclined", records=12, verify_trials=0)
///     print(d)
#[pyfunction]
#[pyo3(signature = (
    *, scenario=None, verify=None, pilot_records=1000, sensor="inclined", mount_deg=75.0,
    field=0.46, records=None, sigma=0.5, lsb=1.0, scale_factor=82.0, bias=88.77,
    sf_ratio=0.97, interior=3, curvature=2.0, cutoff_hz=None, mount_error_deg=None,
    rate_lo=0.3, rate_hi=2.0, spin_hz=None, verify_trials=None, seed=524, grid_step=1.0,
    figures=false, format="png"
))]
#[allow(clippy::too_many_arguments)]
pub fn design(
    py: Python<'_>,
    scenario: Option<&Bound<'_, PyAny>>,
    verify: Option<&str>,
    pilot_records: usize,
    sensor: &str,
    mount_deg: f64,
    field: f64,
    records: Option<usize>,
    sigma: f64,
    lsb: f64,
    scale_factor: f64,
    bias: f64,
    sf_ratio: f64,
    interior: usize,
    curvature: f64,
    cutoff_hz: Option<f64>,
    mount_error_deg: Option<f64>,
    rate_lo: f64,
    rate_hi: f64,
    spin_hz: Option<f64>,
    verify_trials: Option<usize>,
    seed: u64,
    grid_step: f64,
    figures: bool,
    format: &str,
) -> PyResult<Design> {
    let scenario = match scenario {
        Some(s) => {
            let (label, scenario) = crate::scenario::scenario(py, s)?;
            Some(ScenarioInput { label, scenario })
        }
        None => None,
    };
    let request = DesignRequest {
        scenario,
        verify: verify.map(verify_mode).transpose()?,
        pilot_records,
        sensor: sensor_kind(sensor)?,
        mount_deg,
        field,
        records,
        sigma,
        lsb,
        scale_factor,
        bias,
        sf_ratio,
        interior,
        curvature,
        cutoff_hz,
        mount_error_deg,
        rate_lo,
        rate_hi,
        spin_hz,
        verify_trials,
        seed,
        grid_step,
    };
    let job = DesignJob {
        request,
        out: figures.then(|| std::path::PathBuf::from("design")),
        format: figure_format(format)?,
    };
    let files = Files::default();
    let outcome = py
        .detach(|| run_design(&files, &job))
        .map_err(|e| to_py(&e))?;
    let mut json = serde_json::to_string_pretty(&outcome.report)
        .map_err(|e| crate::error::RuntimeFailure::new_err(e.to_string()))?;
    json.push('\n');
    let mut doc = Doc::new(json, outcome.text)?;
    doc.notebook = notebook(&keys_document(
        "magsonde design (print() shows the table)",
        &doc.value,
    ))?;
    if figures {
        let dir = std::path::PathBuf::from("design");
        let paths: Vec<std::path::PathBuf> = files
            .mem
            .paths()
            .into_iter()
            .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("png" | "svg")))
            .collect();
        collect_figures(&files, &paths, &dir, &mut doc);
    }
    Ok(Design { doc })
}

/// `verify=` as its mode.
fn verify_mode(v: &str) -> PyResult<VerifyMode> {
    match v {
        "record" => Ok(VerifyMode::Record),
        "engine" => Ok(VerifyMode::Engine),
        v => Err(bad_option(&OptionError::invalid(
            Opt::Verify,
            v,
            "record or engine",
        ))),
    }
}

/// `sensor=` as its geometry.
fn sensor_kind(s: &str) -> PyResult<SensorKind> {
    match s {
        "inclined" => Ok(SensorKind::Inclined),
        "orthogonal" => Ok(SensorKind::Orthogonal),
        s => Err(bad_option(&OptionError::invalid(
            Opt::Sensor,
            s,
            "inclined or orthogonal",
        ))),
    }
}
