//! Reading calibration data from CSV text: a reduced table (the report's columns
//! `angle_deg, average, amplitude`) or a time series as written by
//! `magsonde simulate` (`record, angle_deg, t_s, output`, optionally
//! `spin_hz`).
//!
//! Every error names the file, the line (and column) and what was expected. A
//! UTF-8 byte-order mark and CRLF line endings are accepted.
//!
//! Lab files ([`parse_with`], [`ReadConfig`]): `#` comment lines are skipped; the delimiter
//! (`,` `;` tab) is detected from the header line or given; a [`ColumnMap`] renames the
//! user's columns onto ours (`output=adc,t_s=t_ms`); times may be in s, ms or µs
//! ([`TimeUnit`]; a `t_ms` or `t_us` column without `t_s` is taken in its unit); record ids
//! may be strings; a roll reference column `roll_deg` or `roll_rad` is read into
//! [`SeriesRecord::roll_rad`]. [`parse_manifest`] reads a run sheet (`file,angle_deg,spin_hz`)
//! with one data file per record, the caller handing over each file's text.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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
    /// The record number in the file (for string ids: 0, 1, 2, … in file order).
    pub record: u64,
    /// The record id as written (a number or a string, or the data file of a manifest).
    pub id: String,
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
    /// File line of every sample (for messages).
    pub lines: Vec<u64>,
    /// Roll reference angle at each sample (radians), from a `roll_deg` or `roll_rad`
    /// column.
    pub roll_rad: Option<Vec<f64>>,
    /// The file the record came from (for messages).
    pub file: PathBuf,
}

/// What a CSV file holds.
#[derive(Debug, Clone, PartialEq)]
pub enum Data {
    /// A reduced table, one row per record.
    Table(Vec<CalRecord>),
    /// A time series, grouped by record in file order.
    Series(Vec<SeriesRecord>),
}

/// The unit of the time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeUnit {
    /// Seconds.
    #[default]
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds.
    Us,
}

impl TimeUnit {
    /// Seconds per unit.
    pub fn seconds(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
        }
    }
}

impl std::str::FromStr for TimeUnit {
    type Err = InputError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "s" => Ok(TimeUnit::S),
            "ms" => Ok(TimeUnit::Ms),
            "us" | "µs" => Ok(TimeUnit::Us),
            _ => Err(err!("time unit `{s}`: expected one of s, ms, us")),
        }
    }
}

/// The columns magsonde knows, for [`ColumnMap`].
pub const KNOWN_COLUMNS: [&str; 11] = [
    "record",
    "angle_deg",
    "t_s",
    "output",
    "spin_hz",
    "roll_deg",
    "roll_rad",
    "average",
    "amplitude",
    "file",
    "angle_rad",
];

/// Renames of the user's columns onto ours: `output=adc,t_s=t_ms` (ours = theirs).
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize)]
pub struct ColumnMap(pub Vec<(String, String)>);

impl std::str::FromStr for ColumnMap {
    type Err = InputError;

    /// Parses `OURS=THEIRS[,OURS=THEIRS…]`; each OURS must be a known column.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut v = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let Some((ours, theirs)) = part.split_once('=') else {
                bail!("column mapping `{part}`: expected OURS=THEIRS such as output=adc");
            };
            let (ours, theirs) = (ours.trim(), theirs.trim());
            if !KNOWN_COLUMNS.contains(&ours) {
                bail!(
                    "column mapping `{part}`: `{ours}` is not a column magsonde reads; expected one of {}",
                    KNOWN_COLUMNS.join(", ")
                );
            }
            if theirs.is_empty() {
                bail!("column mapping `{part}`: the file's column name is empty");
            }
            v.push((ours.to_owned(), theirs.to_owned()));
        }
        Ok(ColumnMap(v))
    }
}

/// How to read a lab file. The default reads magsonde's own files.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct ReadConfig {
    /// Field delimiter; `None`: detected from the header line (`,` `;` tab).
    pub delimiter: Option<u8>,
    /// Column renames.
    pub columns: ColumnMap,
    /// Unit of the time column; `None`: seconds, or the unit of a `t_ms`/`t_us` column.
    pub time_unit: Option<TimeUnit>,
}

/// The delimiter of `text`: the most frequent of `,` `;` tab on its first line that is
/// neither empty nor a `#` comment (`,` on a tie or when none occurs).
pub fn detect_delimiter(text: &str) -> u8 {
    let line = text
        .lines()
        .map(str::trim_start)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .unwrap_or("");
    let count = |c: char| line.matches(c).count();
    let (comma, semi, tab) = (count(','), count(';'), count('\t'));
    if semi > comma && semi >= tab {
        b';'
    } else if tab > comma && tab > semi {
        b'\t'
    } else {
        b','
    }
}

fn delimiter_name(d: u8) -> &'static str {
    match d {
        b';' => "semicolon-separated",
        b'\t' => "tab-separated",
        b',' => "comma-separated",
        _ => "delimited",
    }
}

/// A parsed CSV: header (after renames) and its line, rows with their lines, the time scale.
struct Sheet {
    header: Vec<String>,
    header_line: u64,
    rows: Vec<(u64, csv::StringRecord)>,
    time_scale: f64,
}

impl Sheet {
    fn col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }
}

/// Reads the header and rows; `check` may reject the header before any row is read.
fn read_sheet(
    file: &str,
    text: &str,
    cfg: &ReadConfig,
    check: &dyn Fn(&[String]) -> Result<(), InputError>,
) -> Result<Sheet, InputError> {
    let delimiter = cfg.delimiter.unwrap_or_else(|| detect_delimiter(text));
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .delimiter(delimiter)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    // The header is the first line that is neither blank nor a `#` comment.
    let header_line = text
        .split('\n')
        .position(|l| !(l.is_empty() || l == "\r" || l.starts_with('#')))
        .map_or(1, |i| i as u64 + 1);
    let mut header: Vec<String> = rdr
        .headers()
        .map_err(|e| err!("{file}:{header_line}: cannot read the header: {e}"))?
        .iter()
        .map(str::to_owned)
        .collect();
    let time_scale = rename_columns(file, header_line, &mut header, cfg)?;
    // The checks name line 1; the header may sit below comment lines.
    check(&header).map_err(|e| match e.message.strip_prefix(&format!("{file}:1:")) {
        Some(rest) if header_line != 1 => err!("{file}:{header_line}:{rest}"),
        _ => e,
    })?;
    let lines = LineCounter::new(text.as_bytes());
    let mut rows = Vec::new();
    for result in rdr.records() {
        let rec = result.map_err(|e| match e.position() {
            Some(p) => err!("{file}:{}: {}", lines.line_of(p), csv_kind(&e, delimiter)),
            None => err!("{file}: {e}"),
        })?;
        let line = rec.position().map_or(0, |p| lines.line_of(p));
        rows.push((line, rec));
    }
    if rows.is_empty() {
        bail!("{file}: the header has no data rows below it");
    }
    Ok(Sheet {
        header,
        header_line,
        rows,
        time_scale,
    })
}

/// Applies the column renames of `cfg` to the header and renames a `t_ms` or `t_us` column
/// to `t_s` (if there is no `t_s`); returns the seconds per time unit.
fn rename_columns(
    file: &str,
    header_line: u64,
    header: &mut [String],
    cfg: &ReadConfig,
) -> Result<f64, InputError> {
    for (ours, theirs) in &cfg.columns.0 {
        match header.iter().position(|h| h == theirs) {
            Some(i) => header[i] = ours.clone(),
            None => bail!(
                "{file}:{header_line}: column mapping {ours}={theirs}: the file has no column `{theirs}` (found `{}`)",
                header.join(",")
            ),
        }
    }
    let mut time_scale = cfg.time_unit.unwrap_or_default().seconds();
    if !header.iter().any(|h| h == "t_s") {
        for (name, unit) in [("t_ms", TimeUnit::Ms), ("t_us", TimeUnit::Us)] {
            if let Some(i) = header.iter().position(|h| h == name) {
                header[i] = "t_s".to_owned();
                time_scale = cfg.time_unit.unwrap_or(unit).seconds();
                break;
            }
        }
    }
    Ok(time_scale)
}

/// The file lines of the csv reader's positions. The csv reader's line count leaves out the
/// `#` comment and blank lines between rows, and a row's byte position is where the skipped
/// lines before it start: skip them here and count the lines up to the row itself.
struct LineCounter<'a> {
    bytes: &'a [u8],
    newlines: Vec<usize>,
}

impl<'a> LineCounter<'a> {
    /// Indexes the newlines of `bytes`.
    fn new(bytes: &'a [u8]) -> Self {
        let newlines: Vec<usize> = bytes
            .iter()
            .enumerate()
            .filter(|&(_, &b)| b == b'\n')
            .map(|(i, _)| i)
            .collect();
        LineCounter { bytes, newlines }
    }

    /// The 1-based line of the row at `p`, past any blank or comment lines before it.
    fn line_of(&self, p: &csv::Position) -> u64 {
        let bytes = self.bytes;
        let mut b = usize::try_from(p.byte())
            .unwrap_or(usize::MAX)
            .min(bytes.len());
        while let Some(end) = bytes[b..].iter().position(|&c| c == b'\n') {
            let l = &bytes[b..b + end];
            if l.is_empty() || l == b"\r" || l.starts_with(b"#") {
                b += end + 1;
            } else {
                break;
            }
        }
        self.newlines.partition_point(|&i| i < b) as u64 + 1
    }
}

fn number(
    file: &str,
    sheet: &Sheet,
    line: u64,
    rec: &csv::StringRecord,
    name: &str,
) -> Result<f64, InputError> {
    let i = sheet
        .col(name)
        .ok_or_else(|| err!("{file}: missing column `{name}`"))?;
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
}

/// The roll angle column of a sheet: `(index, radians per unit)`.
fn roll_column(file: &str, sheet: &Sheet) -> Result<Option<(&'static str, f64)>, InputError> {
    match (sheet.col("roll_deg"), sheet.col("roll_rad")) {
        (Some(_), Some(_)) => bail!(
            "{file}:{}: both `roll_deg` and `roll_rad` columns; expected one roll reference column",
            sheet.header_line
        ),
        (Some(_), None) => Ok(Some(("roll_deg", std::f64::consts::PI / 180.0))),
        (None, Some(_)) => Ok(Some(("roll_rad", 1.0))),
        (None, None) => Ok(None),
    }
}

/// Read a CSV file's text and decide from its header what it holds.
pub fn parse(path: &Path, text: &str) -> Result<Data, InputError> {
    parse_with(path, text, &ReadConfig::default())
}

/// [`parse`] for lab files: comments, delimiter, column renames, time unit, string record
/// ids and a roll reference column (module docs).
pub fn parse_with(path: &Path, text: &str, cfg: &ReadConfig) -> Result<Data, InputError> {
    let file = path.display().to_string();
    let file = file.as_str();
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        bail!(
            "{file}: the file is empty; expected a header line `{}` (reduced table) or `{}` (time series)",
            TABLE_COLUMNS.join(","),
            SERIES_COLUMNS.join(",")
        );
    }
    let check = |header: &[String]| check_data_header(file, header);
    let sheet = read_sheet(file, text, cfg, &check)?;
    let is_series = SERIES_COLUMNS.iter().all(|c| sheet.col(c).is_some());
    if is_series {
        Ok(Data::Series(parse_series(path, file, &sheet)?))
    } else {
        Ok(Data::Table(parse_table(file, &sheet)?))
    }
}

/// Rejects a header that is neither a time series nor a reduced table, naming the first
/// missing column (of a time series if the header has a `record` column).
fn check_data_header(file: &str, header: &[String]) -> Result<(), InputError> {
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
    Ok(())
}

/// The rows of a reduced table, each amplitude ≥ 0.
fn parse_table(file: &str, sheet: &Sheet) -> Result<Vec<CalRecord>, InputError> {
    let num = |line: u64, rec: &csv::StringRecord, name: &str| number(file, sheet, line, rec, name);
    let mut out = Vec::with_capacity(sheet.rows.len());
    for (line, rec) in &sheet.rows {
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
    Ok(out)
}

/// One row of a time series: its record's id (and number, if it is one), θm, the spin rate,
/// the time (s), the output and the roll angle (rad).
struct SeriesRow {
    id: String,
    number: Option<u64>,
    angle: f64,
    spin: Option<f64>,
    t: f64,
    y: f64,
    roll: Option<f64>,
}

/// The rows of a time series gathered into records, each record's samples in one block
/// with one angle and one spin rate.
fn parse_series(path: &Path, file: &str, sheet: &Sheet) -> Result<Vec<SeriesRecord>, InputError> {
    let roll = roll_column(file, sheet)?;
    let Some(rcol) = sheet.col("record") else {
        bail!("{file}: missing column `record`");
    };
    let mut records: Vec<SeriesRecord> = Vec::new();
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    for (line, rec) in &sheet.rows {
        let row = series_row(file, sheet, (*line, rec), rcol, roll)?;
        let shown = row
            .number
            .map_or_else(|| format!("`{}`", row.id), |n| n.to_string());
        let slot = match index.get(&row.id) {
            Some(&k) => {
                if k + 1 != records.len() {
                    bail!(
                        "{file}:{line}: record {shown} continues after another record started; expected each record's samples in one block"
                    );
                }
                k
            }
            None => {
                index.insert(row.id.clone(), records.len());
                records.push(SeriesRecord {
                    record: row.number.unwrap_or(records.len() as u64),
                    id: row.id.clone(),
                    angle_deg: row.angle,
                    spin_hz: row.spin,
                    t_s: Vec::new(),
                    output: Vec::new(),
                    first_line: *line,
                    lines: Vec::new(),
                    roll_rad: roll.map(|_| Vec::new()),
                    file: path.to_path_buf(),
                });
                records.len() - 1
            }
        };
        push_sample(file, *line, &shown, &mut records[slot], &row)?;
    }
    Ok(records)
}

/// Reads one row of a time series (`row`: its line and cells; `rcol`: the record column;
/// `roll`: the roll column and its radians per unit). A record number must be 0, 1, 2, …;
/// anything else is a string id.
fn series_row(
    file: &str,
    sheet: &Sheet,
    row: (u64, &csv::StringRecord),
    rcol: usize,
    roll: Option<(&'static str, f64)>,
) -> Result<SeriesRow, InputError> {
    let (line, rec) = row;
    let num = |name: &str| number(file, sheet, line, rec, name);
    let cell = rec.get(rcol).unwrap_or("");
    // A number must be a record number 0, 1, 2, …; anything else is a string id.
    let (id, number) = match cell.parse::<f64>() {
        Ok(_) => {
            let r = num("record")?;
            if r < 0.0 || r.fract() != 0.0 {
                bail!(
                    "{file}:{line}: column `record`: expected a record number 0, 1, 2, …, got {r}"
                );
            }
            ((r as u64).to_string(), Some(r as u64))
        }
        Err(_) if cell.is_empty() => bail!(
            "{file}:{line}: column `record` (column {}): the record id is empty; expected a record number or name",
            rcol + 1
        ),
        Err(_) => (cell.to_owned(), None),
    };
    let angle = num("angle_deg")?;
    let spin = match sheet.col("spin_hz") {
        Some(_) => Some(num("spin_hz")?),
        None => None,
    };
    let t = num("t_s")? * sheet.time_scale;
    let y = num("output")?;
    let roll = match roll {
        Some((name, k)) => Some(num(name)? * k),
        None => None,
    };
    Ok(SeriesRow {
        id,
        number,
        angle,
        spin,
        t,
        y,
        roll,
    })
}

/// Appends a row's sample to its record (`shown`: the record as named in messages), which
/// must keep one angle and one spin rate.
fn push_sample(
    file: &str,
    line: u64,
    shown: &str,
    sr: &mut SeriesRecord,
    row: &SeriesRow,
) -> Result<(), InputError> {
    let angle = row.angle;
    if sr.angle_deg != angle {
        bail!(
            "{file}:{line}: record {shown} changes its angle_deg from {} to {angle}; expected one angle per record",
            sr.angle_deg
        );
    }
    if sr.spin_hz != row.spin {
        bail!(
            "{file}:{line}: record {shown} changes its spin_hz; expected one spin frequency per record"
        );
    }
    sr.t_s.push(row.t);
    sr.output.push(row.y);
    sr.lines.push(line);
    if let (Some(v), Some(r)) = (row.roll, sr.roll_rad.as_mut()) {
        r.push(v);
    }
    Ok(())
}

/// The columns of a run sheet ([`parse_manifest`]).
pub const MANIFEST_COLUMNS: [&str; 3] = ["file", "angle_deg", "spin_hz"];

/// Read a run sheet (`file,angle_deg,spin_hz`, one data file per record) and the data files
/// it names. Paths are relative to the manifest's folder; `load` is handed each joined path
/// and returns the file's text (the caller does the reading) or a message. A data file needs
/// a time column (`t_s`, or as renamed and scaled by `cfg`) and `output`, and may have a
/// roll reference (`roll_deg`/`roll_rad`). The record id is the file as written in the
/// manifest; records are numbered 0, 1, 2, … in manifest order.
///
/// # Errors
/// [`InputError`] naming the manifest's line for a bad row or an unreadable file, and the
/// data file's line for a bad sample.
pub fn parse_manifest(
    manifest: &Path,
    text: &str,
    cfg: &ReadConfig,
    load: &mut dyn FnMut(&Path) -> Result<String, String>,
) -> Result<Vec<SeriesRecord>, InputError> {
    let mfile = manifest.display().to_string();
    let mfile = mfile.as_str();
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        bail!(
            "{mfile}: the manifest is empty; expected a header line `{}`",
            MANIFEST_COLUMNS.join(",")
        );
    }
    let check = |header: &[String]| -> Result<(), InputError> {
        if let Some(missing) = MANIFEST_COLUMNS
            .iter()
            .find(|c| !header.iter().any(|h| h == *c))
        {
            bail!(
                "{mfile}:1: missing column `{missing}`; expected a run sheet with columns `{}` (found `{}`)",
                MANIFEST_COLUMNS.join(","),
                header.join(",")
            );
        }
        Ok(())
    };
    // The manifest's own columns are never renamed; its delimiter is detected unless given.
    let mcfg = ReadConfig {
        delimiter: cfg.delimiter,
        ..ReadConfig::default()
    };
    let sheet = read_sheet(mfile, text, &mcfg, &check)?;
    let dir = manifest.parent().unwrap_or(Path::new(""));
    let Some(fcol) = sheet.col("file") else {
        bail!("{mfile}: missing column `file`");
    };
    // The whole sheet is checked before any data file is asked for.
    let mut rows = Vec::with_capacity(sheet.rows.len());
    let mut seen: BTreeMap<String, u64> = BTreeMap::new();
    for (line, rec) in &sheet.rows {
        let name = rec.get(fcol).unwrap_or("").to_owned();
        if name.is_empty() {
            bail!("{mfile}:{line}: column `file`: empty; expected the data file of this record");
        }
        if let Some(first) = seen.insert(name.clone(), *line) {
            bail!(
                "{mfile}:{line}: file `{name}` is listed twice (first on line {first}); expected one row per record"
            );
        }
        let angle = number(mfile, &sheet, *line, rec, "angle_deg")?;
        let spin = number(mfile, &sheet, *line, rec, "spin_hz")?;
        rows.push((*line, name, angle, spin));
    }
    let mut out = Vec::with_capacity(rows.len());
    for (line, name, angle, spin) in rows {
        let path = dir.join(&name);
        let data = load(&path)
            .map_err(|e| err!("{mfile}:{line}: cannot read `{}`: {e}", path.display()))?;
        let mut r = parse_data_file(&path, &data, cfg)?;
        r.record = out.len() as u64;
        r.id = name;
        r.angle_deg = angle;
        r.spin_hz = Some(spin);
        out.push(r);
    }
    Ok(out)
}

/// One record's data file of a manifest: time, output and optionally a roll reference.
fn parse_data_file(path: &Path, text: &str, cfg: &ReadConfig) -> Result<SeriesRecord, InputError> {
    let file = path.display().to_string();
    let file = file.as_str();
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        bail!(
            "{file}: the file is empty; expected a header line `t_s,output` (and optionally `roll_deg`)"
        );
    }
    let check = |header: &[String]| -> Result<(), InputError> {
        for c in ["t_s", "output"] {
            if !header.iter().any(|h| h == c) {
                bail!(
                    "{file}:1: missing column `{c}`; expected a record file with columns `t_s,output` \
                     (or `t_ms`, `t_us`; optionally `roll_deg` or `roll_rad`) (found `{}`)",
                    header.join(",")
                );
            }
        }
        Ok(())
    };
    let sheet = read_sheet(file, text, cfg, &check)?;
    let roll = roll_column(file, &sheet)?;
    let mut r = SeriesRecord {
        record: 0,
        id: String::new(),
        angle_deg: 0.0,
        spin_hz: None,
        t_s: Vec::with_capacity(sheet.rows.len()),
        output: Vec::with_capacity(sheet.rows.len()),
        first_line: sheet.rows[0].0,
        lines: Vec::with_capacity(sheet.rows.len()),
        roll_rad: roll.map(|_| Vec::with_capacity(sheet.rows.len())),
        file: path.to_path_buf(),
    };
    for (line, rec) in &sheet.rows {
        r.t_s
            .push(number(file, &sheet, *line, rec, "t_s")? * sheet.time_scale);
        r.output.push(number(file, &sheet, *line, rec, "output")?);
        r.lines.push(*line);
        if let (Some((name, k)), Some(v)) = (roll, r.roll_rad.as_mut()) {
            v.push(number(file, &sheet, *line, rec, name)? * k);
        }
    }
    Ok(r)
}

fn csv_kind(e: &csv::Error, delimiter: u8) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!(
            "this row has {len} fields but the header has {expected_len}; expected every row to have {expected_len} {} fields",
            delimiter_name(delimiter)
        ),
        csv::ErrorKind::Utf8 { .. } => "the row is not valid UTF-8 text".to_owned(),
        _ => e.to_string(),
    }
}

/// The sample rate of a record from its time column: 1/Δt, which must be
/// uniform (to 1e-6 relative) and positive.
///
/// Each step is compared with the median step, so a duplicated or dropped sample is
/// reported at its own line (the mean step, which the message also gives, is shifted by
/// it).
pub fn sample_rate(file: &Path, r: &SeriesRecord) -> Result<f64, InputError> {
    let file = file.display();
    let name = record_name(r);
    if r.t_s.len() < 2 {
        bail!(
            "{file}:{}: record {name} has {} sample(s); a time series needs at least 2 samples per record",
            r.first_line,
            r.t_s.len()
        );
    }
    let n = r.t_s.len();
    let dt = (r.t_s[n - 1] - r.t_s[0]) / (n - 1) as f64;
    if dt.is_nan() || dt <= 0.0 {
        bail!(
            "{file}:{}: record {name}: t_s does not increase",
            r.first_line
        );
    }
    let mut steps: Vec<f64> = r.t_s.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let reference = steps[steps.len() / 2];
    for (k, w) in r.t_s.windows(2).enumerate() {
        let step = w[1] - w[0];
        if (step - reference).abs() > 1e-6 * reference.abs() + 1e-12 {
            let line = r
                .lines
                .get(k + 1)
                .copied()
                .unwrap_or(r.first_line + k as u64 + 1);
            bail!(
                "{file}:{line}: record {name}: t_s is not uniformly sampled (step {step} s at sample {}, mean step {dt} s); \
                 expected samples at a constant rate",
                k + 1
            );
        }
    }
    Ok(1.0 / dt)
}

/// How messages name a record: its number, or its string id in backticks.
pub fn record_name(r: &SeriesRecord) -> String {
    if r.id.is_empty() || r.id == r.record.to_string() {
        r.record.to_string()
    } else {
        format!("`{}`", r.id)
    }
}
