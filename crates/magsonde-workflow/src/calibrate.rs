//! `magsonde calibrate`: data files in, a calibration out, as a readable
//! report, its JSON document and (with figures) report.html.
//!
//! One file with one spin rate is calibrated as ARL-MR-524 did
//! (`magsonde_study::calibration`); several files, a run sheet, or a time
//! series with records at several spin rates are a recorded multi-rate
//! experiment (`magsonde_study::recorded`): each rate calibrated on its own,
//! then the frequency analysis and its verdict.
//!
//! The inputs hash of report.html is the FNV-1a hash of a canonical JSON
//! serialization of the inputs ([`InputsDigest`]): the request's options,
//! the data-set name, and each data file's name and the hash of its bytes.
//! No output path is in it, so the same data and options give the same hash
//! wherever the report is written.

use std::path::{Path, PathBuf};

use magsonde_est::calib::CalibrationConfig;
use magsonde_mc::checkpoint::scenario_hash;
use magsonde_plot::Format;
use magsonde_report::calibration::{
    amplitude_axis_name, one_rate_mount_warning, one_rate_report, robust_unconverged_warning,
};
use magsonde_report::doc::{Block, Document};
use magsonde_report::figures::{CalFigureConfig, calibration_figures};
use magsonde_report::html::HtmlReport;
use magsonde_report::json::{CalibrateJson, RecordedAnalysisJson, RecordedInputJson, RecordedJson};
use magsonde_report::recorded_figures::{RecordedFigureConfig, recorded_figures};
use magsonde_report::run::report_document;
use magsonde_study::calibration::{
    CalibrateRequest, Failure, PreparedData, Workflow, calibrate_one_rate, prepare_one_rate,
};
use magsonde_study::input::{self as table, Data};
use magsonde_study::options::{Message, Opt, OptionError};
use magsonde_study::record::{ReadData, ReadRecord, ReadSpec};
use magsonde_study::recorded::{
    ClippedAmplitudes, RecordedError, WarningCode, analyze_read, leave_out_clipped,
};
use serde::Serialize;

use crate::VERSION;
use crate::certificate::{self, BudgetJob, Subject};
use crate::error::{Error, Result};
use crate::figures::{Album, link};
use crate::monitor::Monitor;
pub use crate::read::FileDigest;
use crate::read::Reading;
use crate::run::thread_pool;
use crate::store::Store;

/// Where the figures of a calibration go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotsConfig {
    /// The figures' directory (report.html is written there too).
    pub dir: PathBuf,
    /// Their format.
    pub format: Format,
}

/// A calibration to run: the options and the data.
#[derive(Debug, Clone)]
pub struct CalibrateJob {
    /// The options, as typed values.
    pub request: CalibrateRequest,
    /// Data files (reduced tables or time series).
    pub data: Vec<PathBuf>,
    /// A run sheet (`file,angle_deg,spin_hz`) instead of data files.
    pub manifest: Option<PathBuf>,
    /// The data set's name in titles; default: the file's stem (or label).
    pub name: Option<String>,
    /// Draw the figures and report.html.
    pub plots: Option<PlotsConfig>,
    /// An uncertainty budget (and certificate) for a one-rate calibration.
    pub budget: Option<BudgetJob>,
    /// Threads reading the files of a run sheet or of several files, or the parts of a
    /// large one (`None`: all cores).
    pub threads: Option<usize>,
    /// A time series of at least this many bytes is read in parts when there are several
    /// threads ([`crate::read::MIN_SPLIT_BYTES`] by default).
    pub min_split_bytes: u64,
}

/// What a calibration produced.
#[derive(Debug, Clone)]
pub struct CalibrateOutcome {
    /// The readable report.
    pub text: String,
    /// The JSON document (pretty-printed), as `--json` prints it.
    pub json: String,
    /// The figure files written.
    pub figures: Vec<PathBuf>,
    /// A notebook's view (rendered by `report::html::fragment`): the scale factors and
    /// R of one rate, the whole report of several.
    pub notebook: Document,
}

/// The inputs of a calibration, serialized canonically for report.html's
/// inputs hash.
#[derive(Debug, Serialize)]
pub struct InputsDigest<'a> {
    /// The options.
    pub request: &'a CalibrateRequest,
    /// The data set's name as given.
    pub name: Option<&'a str>,
    /// Each file read, in reading order.
    pub files: &'a [FileDigest],
}

/// What the calibration read: the store it writes through and the files' digests.
struct Reader<'a> {
    store: &'a dyn Store,
    files: Vec<FileDigest>,
}

/// A failed calibration as a bad-input or runtime error.
fn failed(f: Failure, label: &str, e: impl std::error::Error + Send + Sync + 'static) -> Error {
    let what = format!("{label}: cannot calibrate{}", f.hint);
    if f.runtime {
        Error::runtime_from(what, e)
    } else {
        Error::input_from(what, e)
    }
}

/// Run a calibration: read the data, choose the workflow, calibrate, draw.
///
/// # Errors
/// Bad input for options, files and data that cannot be calibrated (the
/// message names the file and what to do); runtime errors for fits that did
/// not converge, drawing and storage failures.
pub fn calibrate(
    store: &dyn Store,
    monitor: &dyn Monitor,
    job: &CalibrateJob,
) -> Result<CalibrateOutcome> {
    let req = &job.request;
    req.validate().map_err(Error::input)?;
    let read_cfg = req.read_config();
    let reading = Reading {
        store,
        monitor,
        cfg: &read_cfg,
        spec: ReadSpec::of(&req.recorded_config()),
        hash_all: job.plots.is_some(),
        min_split_bytes: job.min_split_bytes,
    };
    let pool = thread_pool(job.threads)?;
    if let Some(m) = &job.manifest {
        if !job.data.is_empty() {
            return Err(Error::input(OptionError::refused(
                Opt::Manifest,
                m.display(),
                "give either a run sheet or data files, not both",
            )));
        }
        let (files, records) = reading.manifest(m, &pool)?;
        let label = m.display().to_string();
        check_angles(&label, &series_angles(&records), &read_cfg)?;
        return recorded(&Reader { store, files }, monitor, job, records, &label);
    }
    if job.data.is_empty() {
        return Err(Error::input(OptionError::Missing {
            what: "a data file",
            option: Opt::Manifest,
            form: "RUNS.csv",
        }));
    }
    let several = job.data.len() > 1;
    let series_only = |p: &Path, d: &ReadData| match d {
        ReadData::Table(_) if several => Err(Error::input(format!(
            "{}: a reduced table; several files must all be time series",
            p.display()
        ))),
        _ => Ok(()),
    };
    let (files, data) = reading.data_files(&job.data, &pool, &series_only)?;
    let reader = Reader { store, files };
    if let ([path], [_]) = (job.data.as_slice(), data.as_slice()) {
        let data = data
            .into_iter()
            .next()
            .ok_or_else(|| Error::input("no data"))?;
        return calibrate_read(&reader, monitor, job, path, data, &read_cfg);
    }
    let mut records = Vec::new();
    for d in data {
        if let ReadData::Series(s) = d {
            records.extend(s);
        }
    }
    let label = job
        .data
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(" ");
    check_angles(&label, &series_angles(&records), &read_cfg)?;
    recorded(&reader, monitor, job, records, &label)
}

/// Calibrate data already in memory (the Python package's arrays), as
/// [`calibrate`] calibrates one file: `label` stands for the file's name in
/// messages and in the JSON document's `input.file`; `job.data` and
/// `job.manifest` are not read. Figures and report.html go through `store`.
///
/// # Errors
/// As [`calibrate`].
pub fn calibrate_data(
    store: &dyn Store,
    monitor: &dyn Monitor,
    job: &CalibrateJob,
    label: &str,
    data: Data,
) -> Result<CalibrateOutcome> {
    let req = &job.request;
    req.validate().map_err(Error::input)?;
    let read_cfg = req.read_config();
    let reader = Reader {
        store,
        files: Vec::new(),
    };
    let data = ReadData::of(&data, &ReadSpec::of(&req.recorded_config()));
    calibrate_read(&reader, monitor, job, Path::new(label), data, &read_cfg)
}

/// The data of one file (or of memory): the angle check, then the one-rate
/// or the recorded workflow.
fn calibrate_read(
    reader: &Reader<'_>,
    monitor: &dyn Monitor,
    job: &CalibrateJob,
    path: &Path,
    data: ReadData,
    read_cfg: &table::ReadConfig,
) -> Result<CalibrateOutcome> {
    let file = path.display().to_string();
    check_angles(&file, &data.angles(), read_cfg)?;
    if job.request.workflow(&file, &data).map_err(Error::input)? == Workflow::Recorded
        && let ReadData::Series(series) = data
    {
        return recorded(reader, monitor, job, series, &file);
    }
    one_rate(reader, monitor, job, path, &data)
}

/// The angle of every record.
fn series_angles(records: &[ReadRecord]) -> Vec<f64> {
    records.iter().map(|r| r.angle_deg).collect()
}

/// Refuses angles that look like radians unless `--angle-unit` is given.
fn check_angles(label: &str, angles: &[f64], cfg: &table::ReadConfig) -> Result<()> {
    table::check_angle_unit(label, angles, cfg.angle_unit).map_err(Error::input)
}

/// Whether a warning is the radians check that `--angle-unit` has answered.
fn answered(cfg: &table::ReadConfig, code: WarningCode) -> bool {
    cfg.angle_unit.is_some() && code == WarningCode::AnglesLookLikeRadians
}

/// An error's message with its causes, as one line.
pub(crate) fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// One data set at one spin rate.
fn one_rate(
    reader: &Reader<'_>,
    monitor: &dyn Monitor,
    job: &CalibrateJob,
    path: &Path,
    data: &ReadData,
) -> Result<CalibrateOutcome> {
    let req = &job.request;
    let file = path.display().to_string();
    let name = job.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map_or_else(|| "data".to_owned(), |s| s.to_string_lossy().into_owned())
    });
    let cfg = req.calibration_config();
    let prepared =
        prepare_one_rate(path, data, req.reductions(), req.spin_hz, &cfg).map_err(Error::input)?;
    let read_cfg = req.read_config();
    for w in prepared
        .warnings
        .iter()
        .filter(|w| !answered(&read_cfg, w.code))
    {
        let message = magsonde_report::warning::worded(w);
        if message.to_string().starts_with(&file) {
            monitor.warning(&message);
        } else {
            monitor.warning(&message.after(format!("{file}: ")));
        }
    }
    let cfg = clipped_left_out(monitor, &file, &prepared, &cfg, req.clipped_amplitudes);
    let result = calibrate_one_rate(&prepared, &cfg, &req.robust_options())
        .map_err(|e| failed(Failure::of(&e), &file, e))?;
    let cal = &result.calibration;
    if let Some(w) = robust_unconverged_warning(&file, &cal.robust_unconverged(), req.max_iter) {
        monitor.note(&w);
    }
    if let (Some(_), Some(j)) = (&result.frequency, &cal.joint_mount) {
        monitor.warning(&one_rate_mount_warning(j).into());
    }
    let mut album = Album::new();
    let figures = match &job.plots {
        Some(plots) => {
            let fig_cfg = CalFigureConfig {
                format: plots.format,
                amplitude_name: amplitude_axis_name(prepared.methods.map(|m| m.1)),
                ..CalFigureConfig::default()
            };
            album.render_into(reader.store, &plots.dir, || {
                calibration_figures(cal, &name, &fig_cfg)
            })?
        }
        None => Vec::new(),
    };
    let out = CalibrateJson::new(
        VERSION,
        file,
        &name,
        &prepared,
        &result,
        figures.iter().map(|p| p.display().to_string()).collect(),
    );
    let mut text = one_rate_report(&name, &out.input.file, &prepared, &result);
    if let Some(b) = &job.budget {
        let subject = Subject {
            name: &name,
            file: &out.input.file,
            records: &prepared.records,
            calibration: cal,
            method: certificate::method(cal),
        };
        text.push_str(&certificate::run(reader.store, monitor, b, &subject)?);
    }
    let body = Document(vec![
        Block::Heading(2, "Report".to_owned()),
        Block::Pre(text.clone()),
    ]);
    let notebook = magsonde_report::calibration::estimates_document(cal);
    let docs = (text, &body, &notebook);
    finish(reader, job, &name, docs, (figures, &album), &out)
}

/// The one-rate configuration with the amplitudes of clipped records left out (unless
/// `--keep-clipped`), and the warnings that say which, or why they stay.
fn clipped_left_out(
    monitor: &dyn Monitor,
    file: &str,
    prepared: &PreparedData,
    cfg: &CalibrationConfig,
    clipped: ClippedAmplitudes,
) -> CalibrationConfig {
    let (cfg, left) = leave_out_clipped(&prepared.records, &prepared.clipped, cfg, clipped);
    if !left.is_empty() {
        let obs: Vec<String> = left.iter().map(|i| (i + 1).to_string()).collect();
        let text = format!(
            "{file}: observation(s) {} have samples at the ADC rails and are left out of the \
             amplitude line (manual:{} in the outlier audit); ",
            obs.join(", "),
            obs.join(",")
        );
        monitor.warning(
            &Message::from(text)
                .switch(Opt::KeepClipped)
                .text(" keeps them"),
        );
    }
    if left.is_empty() && clipped == ClippedAmplitudes::LeaveOut && prepared.clipped.contains(&true)
    {
        monitor.warning(
            &format!(
                "{file}: the records with samples at the ADC rails stay in the amplitude line: \
                 too few records would remain without them; record them with more headroom"
            )
            .into(),
        );
    }
    cfg
}

/// A recorded multi-rate experiment: each rate calibrated, the frequency
/// models fitted, the per-rate table and the verdict.
fn recorded(
    reader: &Reader<'_>,
    monitor: &dyn Monitor,
    job: &CalibrateJob,
    records: Vec<ReadRecord>,
    label: &str,
) -> Result<CalibrateOutcome> {
    if let Some(b) = &job.budget {
        return Err(Error::input(OptionError::refused(
            Opt::Budget,
            b.file.display(),
            format!(
                "an uncertainty budget is evaluated for a one-rate calibration; \
                 {label} is a multi-rate recording (give one rate's file)"
            ),
        )));
    }
    let cfg = job.request.recorded_config();
    let analysis = analyze_read(&records, &cfg).map_err(|e| match e {
        // Bad input names its own file and line.
        RecordedError::Input(ie) => Error::input(ie),
        e => failed(Failure::of_recorded(&e), label, e),
    })?;
    drop(records);
    let read_cfg = job.request.read_config();
    for w in analysis
        .warnings
        .iter()
        .filter(|w| !answered(&read_cfg, w.code))
    {
        monitor.warning(&magsonde_report::warning::worded(w));
    }
    let mut album = Album::new();
    let figures = match &job.plots {
        Some(plots) => {
            let fig_cfg = RecordedFigureConfig {
                format: plots.format,
                ..RecordedFigureConfig::default()
            };
            let stem = figure_stem(job);
            album.render_into(reader.store, &plots.dir, || {
                recorded_figures(&analysis, &stem, &fig_cfg)
            })?
        }
        None => Vec::new(),
    };
    let out = RecordedJson {
        program: "magsonde",
        version: VERSION,
        input: RecordedInputJson {
            file: label,
            kind: "time_series",
            level_reduction: cfg.level,
            amplitude_reduction: cfg.amplitude,
            rate_tolerance: job.request.rate_tolerance,
        },
        analysis: RecordedAnalysisJson::new(&analysis),
        figures: figures.iter().map(|p| p.display().to_string()).collect(),
    };
    let name = job.name.clone().unwrap_or_else(|| label.to_owned());
    let body = magsonde_report::recorded::document(&name, &analysis);
    finish(
        reader,
        job,
        &name,
        (body.to_text(), &body, &body),
        (figures, &album),
        &out,
    )
}

/// The figures' file stem of a recording: the name, else the one data
/// file's or the run sheet's stem.
fn figure_stem(job: &CalibrateJob) -> String {
    let stem_of = |p: &Path| {
        p.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "recording".to_owned())
    };
    match (&job.name, &job.manifest, job.data.as_slice()) {
        (Some(n), _, _) => n.clone(),
        (None, Some(m), _) => stem_of(m),
        (None, None, [one]) => stem_of(one),
        _ => "recording".to_owned(),
    }
}

/// Write report.html (with figures) and hand back the report and the JSON. The report
/// is its terminal text, the document report.html shows and the notebook's.
fn finish(
    reader: &Reader<'_>,
    job: &CalibrateJob,
    name: &str,
    (text, body, notebook): (String, &Document, &Document),
    (figures, album): (Vec<PathBuf>, &Album),
    out: &impl Serialize,
) -> Result<CalibrateOutcome> {
    if let Some(plots) = &job.plots {
        let json = serde_json::to_string(out).map_err(Error::runtime)?;
        let title = format!("magsonde calibrate — {name}");
        let links: Vec<String> = figures.iter().map(|p| link(&plots.dir, p)).collect();
        let digest = InputsDigest {
            request: &job.request,
            name: job.name.as_deref(),
            files: &reader.files,
        };
        let inputs = serde_json::to_string(&digest).map_err(Error::runtime)?;
        album.write_html_report(
            reader.store,
            &plots.dir,
            &HtmlReport {
                title: &title,
                markdown: &report_document(&title, body, &links),
                results_json: &json,
                inputs_hash: &scenario_hash(&inputs),
            },
        )?;
    }
    let json = serde_json::to_string_pretty(out).map_err(Error::runtime)?;
    Ok(CalibrateOutcome {
        text,
        json,
        figures,
        notebook: notebook.clone(),
    })
}
