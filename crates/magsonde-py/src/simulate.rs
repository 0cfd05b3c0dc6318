//! `simulate`: a scenario's records with every stage of the signal chain,
//! as `magsonde simulate` writes them to records.csv and meta.json.

use std::path::PathBuf;

use magsonde_study::input::SeriesRecord;
use magsonde_workflow::simulate::{SimulateJob, simulate_records};
use pyo3::prelude::*;

use crate::error::to_py;
use crate::monitor::PyMonitor;
use crate::recording::{Record, Recording, Stages};

/// Simulate a scenario's records (a path, a TOML string or a dict): the
/// samples records.csv holds for `seed` and Monte Carlo trial `trial`, with
/// every stage of the signal chain and meta.json as `meta`. A simulation
/// over the work or records.csv limits of `magsonde simulate` is refused
/// (ValueError) unless `force=True`.
///
/// Example::
///
///     rec = magsonde.simulate("scenarios/example.toml", seed=1)
///     rec.records[0].filtered
#[pyfunction]
#[pyo3(signature = (scenario, *, seed=None, trial=0, force=false))]
pub fn simulate(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    seed: Option<u64>,
    trial: u64,
    force: bool,
) -> PyResult<Recording> {
    let (file, sc) = crate::scenario::scenario(py, scenario)?;
    let job = SimulateJob {
        scenario: sc,
        file: file.clone(),
        out: PathBuf::from("simulate"),
        seed,
        trial,
        plots: None,
        force,
    };
    let monitor = PyMonitor::new(None);
    let done = py.detach(|| simulate_records(&monitor, &job));
    monitor.finish(py)?;
    let done = done.map_err(|e| to_py(&e))?;
    let csv = PathBuf::from("records.csv");
    let mut line = 2u64;
    let records = done
        .records
        .into_iter()
        .enumerate()
        .map(|(i, (angle, r))| {
            let n = r.output.len() as u64;
            let series = SeriesRecord {
                record: i as u64,
                id: i.to_string(),
                angle_deg: angle,
                spin_hz: Some(r.spin_hz),
                t_s: r.t_s,
                output: r.output,
                first_line: line,
                lines: (line..line + n).collect(),
                roll_rad: Some(r.roll_rad),
                file: csv.clone(),
            };
            line += n;
            Record {
                series,
                stages: Some(Stages {
                    ideal: r.ideal,
                    filtered: r.filtered,
                    noisy: r.noisy,
                    clipped: r.clipped,
                    true_angle_deg: r.angle_deg,
                }),
            }
        })
        .collect();
    Ok(Recording {
        label: file,
        records,
        meta: Some(done.meta),
    })
}
