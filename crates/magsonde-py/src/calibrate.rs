//! `calibrate` and `read_recording`: `magsonde calibrate` from Python.

use std::path::{Path, PathBuf};

use magsonde_est::outliers::OutlierPolicy;
use magsonde_study::calibration::{CalibrateRequest, Reductions, Sensor, parse_latency};
use magsonde_study::columns::{Column, from_columns};
use magsonde_study::input::{self as table, AngleUnit, ColumnMap, Data, Delimiter, TimeUnit};
use magsonde_study::options::{Opt, OptionError};
use magsonde_study::recorded::{ClippedAmplitudes, LevelChange, Pooling};
use magsonde_workflow::calibrate::{CalibrateJob, CalibrateOutcome, PlotsConfig};
use magsonde_workflow::certificate::BudgetJob;
use magsonde_workflow::{Error, Store};
use pyo3::prelude::*;

use crate::convert::{Held, is_table, table_columns};
use crate::error::{bad_option, figure_format, input, to_py};
use crate::figure::Figure;
use crate::monitor::PyMonitor;
use crate::recording::{Record, Recording};
use crate::results::{Doc, doc_methods, notebook};
use crate::store::Files;

/// A calibration: `magsonde calibrate --json`'s document, its report and
/// figures. The document's keys are attributes: one rate gives `input`,
/// `reductions`, `records`, `calibration` (bias, sf_average, sf_amplitude,
/// ratio, …), `frequency`, `warnings`; a multi-rate recording `rates`,
/// `frequency` (models, verdict, next_rate), `pooled`, `withheld_verdict`.
/// The keys of `calibration` and `frequency` are attributes too:
/// `cal.sf_average`, `cal.ratio`, `cal.models`, `cal.verdict`, `cal.next_rate`.
///
/// Example::
///
///     cal = magsonde.calibrate("table-2.csv", sensor="inclined",
///                              outliers_average="manual:3,4")
///     cal.calibration["sf_average"]["value"]   # 81.996…
#[pyclass(module = "magsonde", frozen)]
#[derive(Debug)]
pub struct Calibration {
    doc: Doc,
}

doc_methods!(Calibration);

/// The options of `calibrate`, as the CLI's flags.
#[derive(Debug)]
pub struct Options {
    sensor: String,
    mount_deg: f64,
    field: f64,
    reduce: Option<String>,
    outliers: String,
    outliers_average: Option<String>,
    outliers_amplitude: Option<String>,
    spin_hz: Option<f64>,
    conf_level: f64,
    rate_tolerance: f64,
    pool: bool,
    roll_offset_deg: Option<f64>,
    latency: String,
    max_iter: usize,
    accept_level_change: bool,
    keep_clipped: bool,
}

/// The lab-file options.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// `--delimiter`.
    pub delimiter: Option<String>,
    /// `--columns`.
    pub columns: Option<String>,
    /// `--time-unit`.
    pub time_unit: Option<String>,
    /// `--angle-unit`.
    pub angle_unit: Option<String>,
}

fn policy(option: Opt, text: &str) -> PyResult<OutlierPolicy> {
    text.parse::<OutlierPolicy>()
        .map_err(|e| bad_option(&OptionError::refused(option, text, e.to_string())))
}

/// `keyword=TEXT: message` for an option's text that does not parse.
fn parsed<T: std::str::FromStr>(option: Opt, text: Option<&str>) -> PyResult<Option<T>>
where
    T::Err: std::fmt::Display,
{
    text.map(|t| {
        t.parse::<T>()
            .map_err(|e| bad_option(&OptionError::refused(option, t, e.to_string())))
    })
    .transpose()
}

/// The library's request, from the options.
fn request(o: &Options, r: &ReadOptions) -> PyResult<CalibrateRequest> {
    let sensor = match o.sensor.as_str() {
        "inclined" => Sensor::Inclined,
        "orthogonal" => Sensor::Orthogonal,
        s => {
            return Err(bad_option(&OptionError::invalid(
                Opt::Sensor,
                s,
                "`inclined` or `orthogonal`",
            )));
        }
    };
    let opt = |o: Opt, v: &Option<String>| v.as_deref().map(|t| policy(o, t)).transpose();
    Ok(CalibrateRequest {
        sensor,
        mount_deg: o.mount_deg,
        field: o.field,
        outliers: policy(Opt::Outliers, &o.outliers)?,
        outliers_average: opt(Opt::OutliersAverage, &o.outliers_average)?,
        outliers_amplitude: opt(Opt::OutliersAmplitude, &o.outliers_amplitude)?,
        reduce: parsed::<Reductions>(Opt::Reduce, o.reduce.as_deref())?,
        spin_hz: o.spin_hz,
        conf_level: o.conf_level,
        rate_tolerance: o.rate_tolerance,
        pooling: if o.pool {
            Pooling::AlsoPooled
        } else {
            Pooling::PerRate
        },
        roll_offset_deg: o.roll_offset_deg,
        latency: parse_latency(&o.latency).map_err(input)?,
        max_iter: o.max_iter,
        delimiter: parsed::<Delimiter>(Opt::Delimiter, r.delimiter.as_deref())?,
        columns: parsed::<ColumnMap>(Opt::Columns, r.columns.as_deref())?,
        time_unit: parsed::<TimeUnit>(Opt::TimeUnit, r.time_unit.as_deref())?,
        angle_unit: parsed::<AngleUnit>(Opt::AngleUnit, r.angle_unit.as_deref())?,
        level_change: if o.accept_level_change {
            LevelChange::Accept
        } else {
            LevelChange::Withhold
        },
        clipped_amplitudes: if o.keep_clipped {
            ClippedAmplitudes::Keep
        } else {
            ClippedAmplitudes::LeaveOut
        },
    })
}

/// What `data` is.
enum Input<'py> {
    Files(Vec<PathBuf>),
    Manifest(PathBuf),
    Memory(String, MemoryData<'py>),
}

enum MemoryData<'py> {
    Columns(Vec<(String, Held<'py>)>),
    Recording(Recording),
}

fn paths(obj: &Bound<'_, PyAny>) -> Option<Vec<PathBuf>> {
    if let Ok(p) = obj.extract::<PathBuf>() {
        return Some(vec![p]);
    }
    if obj.cast::<pyo3::types::PyList>().is_ok() || obj.cast::<pyo3::types::PyTuple>().is_ok() {
        return obj.extract::<Vec<PathBuf>>().ok();
    }
    None
}

fn classify<'py>(
    data: Option<&Bound<'py, PyAny>>,
    manifest: Option<PathBuf>,
    name: Option<&str>,
) -> PyResult<Input<'py>> {
    let label = name.unwrap_or("data").to_owned();
    match (data, manifest) {
        (Some(_), Some(m)) => Err(bad_option(&OptionError::refused(
            Opt::Manifest,
            m.display(),
            "give either a run sheet or data, not both",
        ))),
        (None, Some(m)) => Ok(Input::Manifest(m)),
        (None, None) => Err(input(
            "expected data (a file, files, a table of columns or a Recording) or manifest=RUNS.csv",
        )),
        (Some(d), None) => {
            if let Ok(rec) = d.cast::<Recording>() {
                let rec = rec.get().clone();
                let label = name.map_or_else(|| rec.label.clone(), str::to_owned);
                return Ok(Input::Memory(label, MemoryData::Recording(rec)));
            }
            if let Some(p) = paths(d) {
                return Ok(Input::Files(p));
            }
            if is_table(d) {
                return Ok(Input::Memory(label, MemoryData::Columns(table_columns(d)?)));
            }
            Err(input(format!(
                "data of type {}: expected a file path, a list of paths, a mapping of column \
                 names to arrays (a dict, a pandas or polars DataFrame) or a Recording",
                d.get_type().name()?
            )))
        }
    }
}

/// The figures and report.html of an outcome, from the store.
pub fn collect_figures(files: &Files, paths: &[PathBuf], dir: &Path, doc: &mut Doc) {
    doc.figures = paths
        .iter()
        .filter_map(|p| files.mem.get(p).map(|b| Figure::new(p, b)))
        .collect();
    doc.html = files
        .mem
        .get(&dir.join("report.html"))
        .map(|b| String::from_utf8_lossy(&b).into_owned());
}

/// Calibrate a sensor: `magsonde calibrate` on files, a run sheet, a table
/// of columns or a Recording.
///
/// `data` is a file, a list of files (a multi-rate recording), a mapping of
/// column names to arrays (a dict, a pandas or polars DataFrame: a reduced
/// table angle_deg, average, amplitude or a time series record, angle_deg,
/// t_s, output[, spin_hz][, roll_deg|roll_rad]) or a Recording; or give
/// `manifest` (a run sheet). Options are the CLI's flags; `budget` is an
/// uncertainty budget file (`--budget`, docs/uncertainty.md).
///
/// Example::
///
///     cal = magsonde.calibrate("scenarios/data/arl-mr-524-table-2.csv",
///                              sensor="inclined", outliers_average="manual:3,4")
///     cal.calibration["sf_average"]["value"]   # 81.996...
#[pyfunction]
#[pyo3(signature = (
    data=None, *, sensor, mount_deg=75.0, field=0.46, reduce=None, outliers="none",
    outliers_average=None, outliers_amplitude=None, spin_hz=None, conf_level=0.95,
    rate_tolerance=0.01, pool=false, roll_offset_deg=None, latency="auto", max_iter=50,
    accept_level_change=false, keep_clipped=false, manifest=None, columns=None,
    time_unit=None, angle_unit=None, delimiter=None, name=None, plots=false, format="png",
    budget=None, threads=None
))]
#[allow(clippy::too_many_arguments)]
pub fn calibrate(
    py: Python<'_>,
    data: Option<&Bound<'_, PyAny>>,
    sensor: String,
    mount_deg: f64,
    field: f64,
    reduce: Option<String>,
    outliers: &str,
    outliers_average: Option<String>,
    outliers_amplitude: Option<String>,
    spin_hz: Option<f64>,
    conf_level: f64,
    rate_tolerance: f64,
    pool: bool,
    roll_offset_deg: Option<f64>,
    latency: &str,
    max_iter: usize,
    accept_level_change: bool,
    keep_clipped: bool,
    manifest: Option<PathBuf>,
    columns: Option<String>,
    time_unit: Option<String>,
    angle_unit: Option<String>,
    delimiter: Option<String>,
    name: Option<String>,
    plots: bool,
    format: &str,
    budget: Option<PathBuf>,
    threads: Option<usize>,
) -> PyResult<Calibration> {
    let opts = Options {
        sensor,
        mount_deg,
        field,
        reduce,
        outliers: outliers.to_owned(),
        outliers_average,
        outliers_amplitude,
        spin_hz,
        conf_level,
        rate_tolerance,
        pool,
        roll_offset_deg,
        latency: latency.to_owned(),
        max_iter,
        accept_level_change,
        keep_clipped,
    };
    let read = ReadOptions {
        delimiter,
        columns,
        time_unit,
        angle_unit,
    };
    let what = classify(data, manifest, name.as_deref())?;
    let fig_dir = PathBuf::from("figures");
    let job = CalibrateJob {
        request: request(&opts, &read)?,
        data: Vec::new(),
        manifest: None,
        name,
        plots: plots
            .then(|| -> PyResult<PlotsConfig> {
                Ok(PlotsConfig {
                    dir: fig_dir.clone(),
                    format: figure_format(format)?,
                })
            })
            .transpose()?,
        budget: budget.map(|file| BudgetJob {
            file,
            certificate: None,
        }),
        threads,
        min_split_bytes: magsonde_workflow::read::MIN_SPLIT_BYTES,
    };
    let files = Files::default();
    let monitor = PyMonitor::new(None);
    let outcome = run_job(py, &files, &monitor, job, what)?;
    monitor.finish(py)?;
    let mut doc = Doc::new(outcome.json + "\n", outcome.text)?;
    doc.notebook = notebook(&outcome.notebook)?;
    doc.nested = &["calibration", "frequency"];
    collect_figures(&files, &outcome.figures, &fig_dir, &mut doc);
    Ok(Calibration { doc })
}

fn run_job(
    py: Python<'_>,
    files: &Files,
    monitor: &PyMonitor,
    mut job: CalibrateJob,
    what: Input<'_>,
) -> PyResult<CalibrateOutcome> {
    use magsonde_workflow::calibrate::{calibrate, calibrate_data};
    let result = match what {
        Input::Files(p) => {
            job.data = p;
            py.detach(|| calibrate(files, monitor, &job))
        }
        Input::Manifest(m) => {
            job.manifest = Some(m);
            py.detach(|| calibrate(files, monitor, &job))
        }
        Input::Memory(label, MemoryData::Recording(rec)) => {
            let data = Data::Series(rec.series());
            py.detach(|| calibrate_data(files, monitor, &job, &label, data))
        }
        Input::Memory(label, MemoryData::Columns(held)) => {
            let cols: Vec<(String, Column<'_>)> = held
                .iter()
                .map(|(n, h)| h.column().map(|c| (n.clone(), c)))
                .collect::<PyResult<_>>()?;
            py.detach(|| -> Result<CalibrateOutcome, Error> {
                let cfg = job.request.read_config();
                let data = from_columns(&label, &cols, &cfg).map_err(Error::input)?;
                calibrate_data(files, monitor, &job, &label, data)
            })
        }
    };
    result.map_err(|e| to_py(&e))
}

/// Read a recording: one or more lab files (time series), or a run sheet
/// (`file,angle_deg,spin_hz`), as `magsonde calibrate` reads them.
///
/// Example::
///
///     rec = magsonde.read_recording(["rolloff-2hz.csv", "rolloff-5hz.csv"])
///     rec.records[0].output
#[pyfunction]
#[pyo3(signature = (paths=None, *, manifest=None, columns=None, time_unit=None, angle_unit=None, delimiter=None))]
pub fn read_recording(
    py: Python<'_>,
    paths: Option<&Bound<'_, PyAny>>,
    manifest: Option<PathBuf>,
    columns: Option<String>,
    time_unit: Option<String>,
    angle_unit: Option<String>,
    delimiter: Option<String>,
) -> PyResult<Recording> {
    let read = ReadOptions {
        delimiter,
        columns,
        time_unit,
        angle_unit,
    };
    let opts = Options {
        sensor: "inclined".to_owned(),
        mount_deg: 75.0,
        field: 0.46,
        reduce: None,
        outliers: "none".to_owned(),
        outliers_average: None,
        outliers_amplitude: None,
        spin_hz: None,
        conf_level: 0.95,
        rate_tolerance: 0.01,
        pool: false,
        roll_offset_deg: None,
        latency: "auto".to_owned(),
        max_iter: 50,
        accept_level_change: false,
        keep_clipped: false,
    };
    let cfg = request(&opts, &read)?.read_config();
    let files_list = match (paths, &manifest) {
        (Some(p), None) => {
            self::paths(p).ok_or_else(|| input("paths: expected a file path or a list of paths"))?
        }
        (None, Some(_)) => Vec::new(),
        (Some(_), Some(m)) => {
            return Err(bad_option(&OptionError::refused(
                Opt::Manifest,
                m.display(),
                "give either a run sheet or data files, not both",
            )));
        }
        (None, None) => return Err(input("expected data files or manifest=RUNS.csv")),
    };
    let files = Files::default();
    let (label, series) = py
        .detach(|| read_series(&files, &files_list, manifest.as_deref(), &cfg))
        .map_err(|e| to_py(&e))?;
    Ok(Recording {
        label,
        records: series
            .into_iter()
            .map(|s| Record {
                series: s,
                stages: None,
            })
            .collect(),
        meta: None,
    })
}

/// The records of `paths` or of the run sheet `manifest`.
fn read_series(
    files: &Files,
    paths: &[PathBuf],
    manifest: Option<&Path>,
    cfg: &table::ReadConfig,
) -> Result<(String, Vec<table::SeriesRecord>), Error> {
    if let Some(m) = manifest {
        let text = files.read_text(m)?;
        let records = table::parse_manifest(m, &text, cfg, &mut |p: &Path| {
            files.read_text(p).map_err(|e| crate::error::chain(&e))
        })
        .map_err(Error::input)?;
        return Ok((m.display().to_string(), records));
    }
    let mut records = Vec::new();
    for p in paths {
        let text = files.read_text(p)?;
        match table::parse_with(p, &text, cfg).map_err(Error::input)? {
            Data::Series(s) => records.extend(s),
            Data::Table(_) => {
                return Err(Error::input(format!(
                    "{}: a reduced table, not a recording; calibrate it with magsonde.calibrate",
                    p.display()
                )));
            }
        }
    }
    let label = paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(" ");
    Ok((label, records))
}
