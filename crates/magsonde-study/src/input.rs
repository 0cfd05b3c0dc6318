//! Reading calibration data from CSV text: a reduced table (the report's columns
//! `angle_deg, average, amplitude`) or a time series as written by
//! `magsonde simulate` (`record, angle_deg, t_s, output`, optionally
//! `spin_hz`).
//!
//! Every error names the file, the line (and column) and what was expected. A
//! UTF-8 byte-order mark and CRLF line endings are accepted.

use std::collections::BTreeMap;
use std::path::Path;

use magsonde_est::calib::CalRecord;

/// A data file that cannot be read as calibration data. The message names the
/// file, the line (and column where it helps) and the form that was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct InputError {
    /// The whole message, starting with `file:line:`.
    pub message: String,
}

macro_rules! err {
    ($($t:tt)*) => { InputError { message: format!($($t)*) } };
}

macro_rules! bail {
    ($($t:tt)*) => { return Err(err!($($t)*)) };
}

/// The columns of a reduced table.
pub const TABLE_COLUMNS: [&str; 3] = ["angle_deg", "average", "amplitude"];
/// The columns a time series needs.
pub const SERIES_COLUMNS: [&str; 4] = ["record", "angle_deg", "t_s", "output"];

/// One record of a time series.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesRecord {
    /// The record number in the file.
    pub record: u64,
    /// Angle θm (degrees).
    pub angle_deg: f64,
    /// Spin frequency from the file, if it has a `spin_hz` column.
    pub spin_hz: Option<f64>,
    /// Sample times (s).
    pub t_s: Vec<f64>,
    /// Output samples.
    pub output: Vec<f64>,
    /// File line of the record's first sample (for messages).
    pub first_line: u64,
}

/// What a CSV file holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Data {
    /// A reduced table, one row per record.
    Table(Vec<CalRecord>),
    /// A time series, grouped by record in file order.
    Series(Vec<SeriesRecord>),
}

/// Read a CSV file's text and decide from its header what it holds.
pub fn parse(path: &Path, text: &str) -> Result<Data, InputError> {
    let file = path.display();
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        bail!(
            "{file}: the file is empty; expected a header line `{}` (reduced table) or `{}` (time series)",
            TABLE_COLUMNS.join(","),
            SERIES_COLUMNS.join(",")
        );
    }
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| err!("{file}:1: cannot read the header: {e}"))?
        .iter()
        .map(str::to_owned)
        .collect();
    let col = |name: &str| header.iter().position(|h| h == name);
    let is_series = SERIES_COLUMNS.iter().all(|c| col(c).is_some());
    if !is_series {
        // A header with a `record` column is meant as a time series: name the
        // series column that is missing.
        let wanted: &[&str] = if col("record").is_some() {
            &SERIES_COLUMNS
        } else {
            &TABLE_COLUMNS
        };
        if let Some(missing) = wanted.iter().find(|c| col(c).is_none()) {
            bail!(
                "{file}:1: missing column `{missing}`; expected a reduced table with columns `{}` \
                 or a time series with columns `{}` (found `{}`)",
                TABLE_COLUMNS.join(","),
                SERIES_COLUMNS.join(","),
                header.join(",")
            );
        }
    }
    let mut rows = Vec::new();
    for result in rdr.records() {
        let rec = result.map_err(|e| match e.position() {
            Some(p) => err!("{file}:{}: {}", p.line(), csv_kind(&e)),
            None => err!("{file}: {e}"),
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        rows.push((line, rec));
    }
    if rows.is_empty() {
        bail!("{file}: the header has no data rows below it");
    }
    let num = |line: u64, rec: &csv::StringRecord, name: &str| -> Result<f64, InputError> {
        let i = col(name).expect("column checked");
        let cell = rec.get(i).unwrap_or("");
        let v: f64 = cell.parse().map_err(|_| {
            err!(
                "{file}:{line}: column `{name}` (column {}): `{cell}` is not a number",
                i + 1
            )
        })?;
        if !v.is_finite() {
            bail!(
                "{file}:{line}: column `{name}` (column {}): `{cell}` is not a finite number",
                i + 1
            );
        }
        Ok(v)
    };
    if is_series {
        let mut records: Vec<SeriesRecord> = Vec::new();
        let mut index: BTreeMap<u64, usize> = BTreeMap::new();
        for (line, rec) in &rows {
            let r = num(*line, rec, "record")?;
            if r < 0.0 || r.fract() != 0.0 {
                bail!(
                    "{file}:{line}: column `record`: expected a record number 0, 1, 2, …, got {r}"
                );
            }
            let r = r as u64;
            let angle = num(*line, rec, "angle_deg")?;
            let spin = match col("spin_hz") {
                Some(_) => Some(num(*line, rec, "spin_hz")?),
                None => None,
            };
            let t = num(*line, rec, "t_s")?;
            let y = num(*line, rec, "output")?;
            let slot = match index.get(&r) {
                Some(&k) => {
                    if k + 1 != records.len() {
                        bail!(
                            "{file}:{line}: record {r} continues after another record started; expected each record's samples in one block"
                        );
                    }
                    k
                }
                None => {
                    index.insert(r, records.len());
                    records.push(SeriesRecord {
                        record: r,
                        angle_deg: angle,
                        spin_hz: spin,
                        t_s: Vec::new(),
                        output: Vec::new(),
                        first_line: *line,
                    });
                    records.len() - 1
                }
            };
            let sr = &mut records[slot];
            if sr.angle_deg != angle {
                bail!(
                    "{file}:{line}: record {r} changes its angle_deg from {} to {angle}; expected one angle per record",
                    sr.angle_deg
                );
            }
            if sr.spin_hz != spin {
                bail!(
                    "{file}:{line}: record {r} changes its spin_hz; expected one spin frequency per record"
                );
            }
            sr.t_s.push(t);
            sr.output.push(y);
        }
        Ok(Data::Series(records))
    } else {
        let mut out = Vec::with_capacity(rows.len());
        for (line, rec) in &rows {
            let amplitude = num(*line, rec, "amplitude")?;
            if amplitude < 0.0 {
                bail!(
                    "{file}:{line}: column `amplitude`: {amplitude} is negative; an amplitude (max−min)/2 is never negative"
                );
            }
            out.push(CalRecord {
                angle_deg: num(*line, rec, "angle_deg")?,
                average: num(*line, rec, "average")?,
                amplitude,
            });
        }
        Ok(Data::Table(out))
    }
}

fn csv_kind(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!(
            "this row has {len} fields but the header has {expected_len}; expected every row to have {expected_len} comma-separated fields"
        ),
        csv::ErrorKind::Utf8 { .. } => "the row is not valid UTF-8 text".to_owned(),
        _ => e.to_string(),
    }
}

/// The sample rate of a record from its time column: 1/Δt, which must be
/// uniform (to 1e-6 relative) and positive.
pub fn sample_rate(file: &Path, r: &SeriesRecord) -> Result<f64, InputError> {
    let file = file.display();
    if r.t_s.len() < 2 {
        bail!(
            "{file}:{}: record {} has {} sample(s); a time series needs at least 2 samples per record",
            r.first_line,
            r.record,
            r.t_s.len()
        );
    }
    let n = r.t_s.len();
    let dt = (r.t_s[n - 1] - r.t_s[0]) / (n - 1) as f64;
    if dt.is_nan() || dt <= 0.0 {
        bail!(
            "{file}:{}: record {}: t_s does not increase",
            r.first_line,
            r.record
        );
    }
    for (k, w) in r.t_s.windows(2).enumerate() {
        let step = w[1] - w[0];
        if (step - dt).abs() > 1e-6 * dt + 1e-12 {
            bail!(
                "{file}:{}: record {}: t_s is not uniformly sampled (step {step} s at sample {}, mean step {dt} s); \
                 expected samples at a constant rate",
                r.first_line + k as u64 + 1,
                r.record,
                k + 1
            );
        }
    }
    Ok(1.0 / dt)
}
