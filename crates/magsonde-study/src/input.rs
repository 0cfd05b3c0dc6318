//! Reading calibration data from CSV text: a reduced table (the report's columns
//! `angle_deg, average, amplitude`) or a time series as written by
//! `magsonde simulate` (`record, angle_deg, t_s, output`, optionally
//! `spin_hz`).
//!
//! Every error names the file, the line (and column) and what was expected, and the
//! option that fixes it as an [`Opt`] ([`InputError`] holds a [`Message`]; the edge spells
//! it: `--time-unit ms` in the CLI, `time_unit=ms` in Python). A UTF-8 byte-order mark and
//! CRLF line endings are accepted.
//!
//! Lab files ([`parse_with`], [`ReadConfig`]): `#` comment lines are skipped; the delimiter
//! (`,` `;` tab) is detected from the header line or given; a [`ColumnMap`] renames the
//! user's columns onto ours (`output=adc,t_s=t_ms`); times may be in s, ms or µs
//! ([`TimeUnit`]; a `t_ms` or `t_us` column without `t_s` is taken in its unit); record ids
//! may be strings; a roll reference column `roll_deg` or `roll_rad` is read into
//! [`SeriesRecord::roll_rad`]. [`parse_manifest`] reads a run sheet (`file,angle_deg,spin_hz`)
//! with one data file per record, the caller handing over each file's text.
//!
//! Files of any size are read as streams ([`read_with`], [`read_manifest`],
//! [`read_record_file`], and a time series in parts: [`read_head`],
//! [`find_record_start`], [`read_part`]): one line at a time from any `std::io::Read`, each
//! record of a time series handed on as soon as it ends, so only the record being read is in
//! memory. [`parse_with`] and [`parse_manifest`] are the same reader on text in memory.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use magsonde_est::calib::CalRecord;
use magsonde_est::reduce::{ReduceError, Series, rate};

use crate::options::{Message, Opt, Spell};

mod decimal;
mod lines;
mod stream;

pub use decimal::parse as parse_number;
pub(crate) use stream::new_record;
pub use stream::{
    Contents, ManifestRow, PartRead, SeriesHead, find_record_start, find_record_start_from,
    read_head, read_manifest, read_part, read_record_file, read_with,
};

/// A data file that cannot be read as calibration data. The message names the
/// file, the line (and column where it helps), the form that was expected and
/// the option that fixes it, as an [`Opt`] the edge spells
/// ([`InputError::spelled`]: `--time-unit ms` in the CLI, `time_unit=ms` in
/// Python); `Display` spells by [`Names`](crate::options::Names).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct InputError {
    /// The whole message, starting with `file:line:`.
    pub message: Message,
}

impl InputError {
    /// The message, with its options spelled by `s`.
    #[must_use]
    pub fn spelled(&self, s: &dyn Spell) -> String {
        self.message.spelled(s)
    }
}

impl From<Message> for InputError {
    fn from(message: Message) -> Self {
        Self { message }
    }
}

macro_rules! err {
    ($($t:tt)*) => { InputError { message: format!($($t)*).into() } };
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
    pub lines: SampleLines,
    /// Roll reference angle at each sample (radians), from a `roll_deg` or `roll_rad`
    /// column.
    pub roll_rad: Option<Vec<f64>>,
    /// The file the record came from (for messages).
    pub file: PathBuf,
}

/// The file line of each sample of a record, kept as runs of consecutive lines (a record's
/// rows are consecutive but for comment and blank lines), so a sample costs no memory for
/// its line.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SampleLines {
    /// `(sample, line)` where a sample's line is not the one after its predecessor's.
    breaks: Vec<(usize, u64)>,
    /// How many samples.
    len: usize,
    /// The line a next sample on the following line would have.
    next: u64,
}

impl SampleLines {
    /// Appends the next sample's line.
    #[inline]
    pub fn push(&mut self, line: u64) {
        if self.len == 0 || line != self.next {
            self.breaks.push((self.len, line));
        }
        self.len += 1;
        self.next = line + 1;
    }

    /// The line of sample `k`, if there is one.
    #[must_use]
    pub fn get(&self, k: usize) -> Option<u64> {
        if k >= self.len {
            return None;
        }
        // The last run that starts at or before `k`.
        let run = self.breaks.partition_point(|&(s, _)| s <= k) - 1;
        let (s, line) = self.breaks[run];
        Some(line + (k - s) as u64)
    }

    /// How many samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no samples.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Removes every sample, keeping the memory.
    pub fn clear(&mut self) {
        self.breaks.clear();
        self.len = 0;
    }

    /// The lines in sample order.
    pub fn iter(&self) -> impl Iterator<Item = u64> + '_ {
        (0..self.len).filter_map(|k| self.get(k))
    }
}

impl FromIterator<u64> for SampleLines {
    fn from_iter<I: IntoIterator<Item = u64>>(lines: I) -> Self {
        let mut out = SampleLines::default();
        for line in lines {
            out.push(line);
        }
        out
    }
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

/// The unit of the angle column (`--angle-unit`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AngleUnit {
    /// Degrees (magsonde's unit).
    Deg,
    /// Radians: converted to degrees on reading.
    Rad,
}

impl std::str::FromStr for AngleUnit {
    type Err = InputError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "deg" => Ok(AngleUnit::Deg),
            "rad" => Ok(AngleUnit::Rad),
            _ => Err(err!("angle unit `{s}`: expected deg or rad")),
        }
    }
}

/// Angles that look like radians: at least 3 distinct values, every |angle| within 2π and
/// the largest above 0.5. Returns the largest |angle|.
pub fn radians_suspected(angles_deg: &[f64]) -> Option<f64> {
    let mut distinct = angles_deg.to_vec();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    let amax = angles_deg.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    (distinct.len() >= 3 && amax <= std::f64::consts::TAU + 1e-9 && amax > 0.5).then_some(amax)
}

/// Refuses angles that look like radians ([`radians_suspected`]) when the unit is not given.
///
/// # Errors
/// Naming the file, the largest angle and the flag to give.
pub fn check_angle_unit(
    file: &str,
    angles_deg: &[f64],
    unit: Option<AngleUnit>,
) -> Result<(), InputError> {
    if unit.is_none()
        && let Some(amax) = radians_suspected(angles_deg)
    {
        return Err(Message::from(format!(
            "{file}: every angle lies within ±2π (largest |angle| {}): the angles look like \
             radians, but magsonde reads degrees; give ",
            rounded(amax)
        ))
        .setting(Opt::AngleUnit, "rad")
        .text(" to convert them, or ")
        .setting(Opt::AngleUnit, "deg")
        .text(" if they are degrees")
        .into());
    }
    Ok(())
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
    /// Unit of the angle column; `None`: degrees, and angles that look like radians are
    /// refused by [`check_angle_unit`].
    pub angle_unit: Option<AngleUnit>,
}

/// The field delimiter of a data file (`--delimiter`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Delimiter {
    /// `,`
    #[serde(rename = ",")]
    Comma,
    /// `;`
    #[serde(rename = ";")]
    Semicolon,
    /// A tab (`tab` or a tab character).
    #[serde(rename = "tab")]
    Tab,
}

impl Delimiter {
    /// The delimiter's byte.
    #[must_use]
    pub fn byte(self) -> u8 {
        match self {
            Delimiter::Comma => b',',
            Delimiter::Semicolon => b';',
            Delimiter::Tab => b'\t',
        }
    }
}

impl std::str::FromStr for Delimiter {
    type Err = InputError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "," => Ok(Delimiter::Comma),
            ";" => Ok(Delimiter::Semicolon),
            "tab" | "\t" => Ok(Delimiter::Tab),
            _ => Err(err!("delimiter `{s}`: expected one of `,` `;` `tab`")),
        }
    }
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

pub(crate) fn delimiter_name(d: u8) -> &'static str {
    match d {
        b';' => "semicolon-separated",
        b'\t' => "tab-separated",
        b',' => "comma-separated",
        _ => "delimited",
    }
}

/// Applies the column renames of `cfg` to the header and renames a `t_ms` or `t_us` column
/// to `t_s` (if there is no `t_s`); returns the seconds per time unit.
pub(crate) fn rename_columns(
    file: &str,
    header_line: u64,
    header: &mut [String],
    cfg: &ReadConfig,
) -> Result<f64, InputError> {
    let original = header.join(",");
    let mut time_scale = cfg.time_unit.unwrap_or_default().seconds();
    for (ours, theirs) in &cfg.columns.0 {
        match header.iter().position(|h| h == theirs) {
            Some(i) => {
                // `t_s=t_ms`: the file's column name says the unit, unless --time-unit does.
                if ours == "t_s" {
                    let unit = match theirs.as_str() {
                        "t_ms" => Some(TimeUnit::Ms),
                        "t_us" => Some(TimeUnit::Us),
                        _ => None,
                    };
                    if let Some(u) = cfg.time_unit.or(unit) {
                        time_scale = u.seconds();
                    }
                }
                header[i] = ours.clone();
            }
            None => bail!(
                "{file}:{header_line}: column mapping {ours}={theirs}: the file has no column `{theirs}` (found `{original}`)"
            ),
        }
    }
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

/// Read a CSV file's text and decide from its header what it holds.
pub fn parse(path: &Path, text: &str) -> Result<Data, InputError> {
    parse_with(path, text, &ReadConfig::default())
}

/// [`parse`] for lab files: comments, delimiter, column renames, time unit, string record
/// ids and a roll reference column (module docs): [`read_with`] on text in memory, its
/// records collected.
pub fn parse_with(path: &Path, text: &str, cfg: &ReadConfig) -> Result<Data, InputError> {
    let mut records = Vec::new();
    match read_with(path, &mut text.as_bytes(), cfg, &mut |r| {
        records.push(r.clone())
    })? {
        Contents::Table(t) => Ok(Data::Table(t)),
        Contents::Series(_) => Ok(Data::Series(records)),
    }
}

/// Rejects a header that is neither a time series nor a reduced table, naming the first
/// missing column (of a time series if the header has a `record` column).
pub(crate) fn check_data_header(
    file: &str,
    header: &[String],
    found: &str,
) -> Result<(), InputError> {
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
                 or a time series with columns `{}` (found `{found}`)",
                TABLE_COLUMNS.join(","),
                SERIES_COLUMNS.join(",")
            );
        }
    }
    Ok(())
}

/// One row of a time series: its record's id (and number, if it is one), θm, the spin rate,
/// the time (s), the output and the roll angle (rad).
pub(crate) struct SeriesRow {
    pub(crate) id: String,
    pub(crate) number: Option<u64>,
    pub(crate) angle: f64,
    pub(crate) spin: Option<f64>,
    pub(crate) t: f64,
    pub(crate) y: f64,
    pub(crate) roll: Option<f64>,
}

/// The message of a record (`shown` as messages name it) whose rows continue at `line`
/// after another record started.
#[must_use]
pub fn continues_after_another(file: &str, line: u64, shown: &str) -> InputError {
    err!(
        "{file}:{line}: record {shown} continues after another record started; expected each \
         record's samples in one block"
    )
}

/// Appends a row's sample to its record (`shown`: the record as named in messages), which
/// must keep one angle and one spin rate.
pub(crate) fn push_sample(
    file: &str,
    line: u64,
    shown: &dyn Fn() -> String,
    sr: &mut SeriesRecord,
    row: &SeriesRow,
) -> Result<(), InputError> {
    let angle = row.angle;
    if sr.angle_deg != angle {
        bail!(
            "{file}:{line}: record {} changes its angle_deg from {} to {angle}; expected one angle per record",
            shown(),
            sr.angle_deg
        );
    }
    if sr.spin_hz != row.spin {
        bail!(
            "{file}:{line}: record {} changes its spin_hz; expected one spin frequency per record",
            shown()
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
/// it names ([`read_manifest`], then [`read_record_file`] for each row). Paths are relative
/// to the manifest's folder; `load` is handed each joined path and returns the file's text
/// (the caller does the reading) or a message. A data file needs a time column (`t_s`, or
/// as renamed and scaled by `cfg`) and `output`, and may have a roll reference
/// (`roll_deg`/`roll_rad`). The record id is the file as written in the manifest; records
/// are numbered 0, 1, 2, … in manifest order.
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
    let rows = read_manifest(manifest, &mut text.as_bytes(), cfg)?;
    let mut out = Vec::with_capacity(rows.len());
    for (i, row) in rows.iter().enumerate() {
        let data = load(&row.path).map_err(|e| cannot_read(manifest, row, &e))?;
        out.push(read_record_file(&mut data.as_bytes(), cfg, (row, i), None)?);
    }
    Ok(out)
}

/// The message of a run sheet's data file that cannot be read (`why`).
#[must_use]
pub fn cannot_read(manifest: &Path, row: &ManifestRow, why: &str) -> InputError {
    err!(
        "{}:{}: cannot read `{}`: {why}",
        manifest.display(),
        row.line,
        row.path.display()
    )
}

pub use magsonde_est::reduce::rounded;

/// A step in a record's time column at most this many median steps long is jitter or the
/// logger's time resolution; a longer one is a gap (a dropped sample, a pause).
pub const MAX_STEP_RATIO: f64 = 1.5;
/// A step shorter than this many median steps is two samples at one instant (less than
/// half a sample period apart).
pub const MIN_STEP_RATIO: f64 = 0.5;
/// Steps within this fraction of the median step are a uniform grid.
pub const UNIFORM_TOLERANCE: f64 = 1e-6;

/// How a record was sampled ([`timing`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// The mean sample rate `(N − 1)/(t_{N−1} − t₀)` (Hz).
    pub fs: f64,
    /// Every step within [`UNIFORM_TOLERANCE`] of the median: the samples sit on a uniform
    /// grid; otherwise the reductions use the recorded instants.
    pub uniform: bool,
}

/// The sampling of a record from its time column. Steps between
/// [`MIN_STEP_RATIO`] and [`MAX_STEP_RATIO`] median steps are jitter or quantized
/// timestamps and are analysed at the recorded instants; a repeated time, time running
/// backwards, a gap (longer step) and a step shorter than that are refused at their line.
///
/// # Errors
/// Fewer than 2 samples, or one of the steps above, naming the file, line and record.
pub fn timing(file: &Path, r: &SeriesRecord) -> Result<Timing, InputError> {
    let file = file.display();
    let name = record_name(r);
    let n = r.t_s.len();
    if n < 2 {
        bail!(
            "{file}:{}: record {name} has {n} sample(s); a time series needs at least 2 samples per record",
            r.first_line
        );
    }
    if let Some(t) = surely_uniform(&r.t_s) {
        return Ok(t);
    }
    let line = |k: usize| r.lines.get(k).unwrap_or(r.first_line + k as u64);
    // The steps (in order until sorted), the first that is not positive refused.
    let mut sorted: Vec<f64> = r.t_s.windows(2).map(|w| w[1] - w[0]).collect();
    if let Some(k) = sorted.iter().position(|&s| s <= 0.0) {
        let w = &r.t_s[k..k + 2];
        if sorted[k] == 0.0 {
            bail!(
                "{file}:{}: record {name}: time {} s is repeated (the same as on line {}); \
                 expected every sample at its own time: remove the duplicated row",
                line(k + 1),
                rounded(w[1]),
                line(k)
            );
        } else {
            bail!(
                "{file}:{}: record {name}: time runs backwards, from {} s to {} s; expected \
                 increasing times: sort the rows, or give each run its own record id",
                line(k + 1),
                rounded(w[0]),
                rounded(w[1])
            );
        }
    }
    let mid = sorted.len() / 2;
    // The element a full sort would put at `mid`.
    let median = *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
    drop(sorted);
    // The same steps made again, in order: each within the ratios, and all near the median
    // for a uniform grid.
    let mut uniform = true;
    for (k, w) in r.t_s.windows(2).enumerate() {
        let step = w[1] - w[0];
        let ratio = step / median;
        if !(MIN_STEP_RATIO..=MAX_STEP_RATIO).contains(&ratio) {
            return Err(step_out_of_range(
                &line,
                (&file, &name),
                (k, step),
                (ratio, median),
            ));
        }
        uniform &= (step - median).abs() <= UNIFORM_TOLERANCE * median + 1e-12;
    }
    let fs = (n - 1) as f64 / (r.t_s[n - 1] - r.t_s[0]);
    Ok(Timing { fs, uniform })
}

/// The [`timing`] of times `t` (at least two) whose steps pass every check of it and are
/// uniform whatever their median, found in one pass without the median; `None` where
/// [`timing`] needs the median to tell.
///
/// All steps positive, with `lo` the shortest and `hi` the longest: the median `m` lies in
/// `[lo, hi]`, so every ratio `s/m` lies in `[lo/hi, hi/lo]` and every `|s − m|` is at
/// most `hi − lo`. Rounding is monotonic, so `fl(hi/lo) ≤` [`MAX_STEP_RATIO`] and
/// `fl(lo/hi) ≥` [`MIN_STEP_RATIO`] bound every `fl(s/m)` as [`timing`] computes it, and
/// `fl(hi − lo) ≤ fl(fl(τ·lo) + 10⁻¹²)` (τ = [`UNIFORM_TOLERANCE`]) makes every step
/// uniform. A step that is not a positive number (`NaN` too) leaves it to [`timing`].
fn surely_uniform(t: &[f64]) -> Option<Timing> {
    let (mut lo, mut hi, mut positive) = (f64::INFINITY, 0.0_f64, true);
    for w in t.windows(2) {
        let s = w[1] - w[0];
        positive &= s > 0.0;
        lo = if s < lo { s } else { lo };
        hi = if s > hi { s } else { hi };
    }
    let sure = positive
        && hi / lo <= MAX_STEP_RATIO
        && lo / hi >= MIN_STEP_RATIO
        && hi - lo <= UNIFORM_TOLERANCE * lo + 1e-12;
    let n = t.len();
    sure.then(|| Timing {
        fs: (n - 1) as f64 / (t[n - 1] - t[0]),
        uniform: true,
    })
}

/// The error of a record's step `k` (of `step` s) outside the ratios to the median step
/// [`timing`] accepts.
fn step_out_of_range(
    line: &dyn Fn(usize) -> u64,
    (file, name): (&dyn std::fmt::Display, &str),
    (k, step): (usize, f64),
    (ratio, median): (f64, f64),
) -> InputError {
    let what = if ratio > 1.0 {
        "a gap (a dropped sample or a pause)"
    } else {
        "two samples closer than half a sample period"
    };
    Message::from(format!(
        "{file}:{}: record {name}: t_s steps by {} s at sample {}, {} median steps \
         of {} s: {what}; expected steps within {MIN_STEP_RATIO}–{MAX_STEP_RATIO} \
         median steps (jitter is accepted): split the record at the gap, or check \
         the time column and ",
        line(k + 1),
        rounded(step),
        k + 1,
        rounded(ratio),
        rounded(median)
    ))
    .option(Opt::TimeUnit)
    .into()
}

/// The sample rate of a record from its time column ([`timing`]'s `fs`).
///
/// # Errors
/// As [`timing`].
pub fn sample_rate(file: &Path, r: &SeriesRecord) -> Result<f64, InputError> {
    timing(file, r).map(|t| t.fs)
}

/// The fewest samples per spin cycle a record may have (the sine fits need more than 2,
/// the Nyquist limit; 4 keeps the cycle resolved).
pub const MIN_SAMPLES_PER_CYCLE: f64 = 4.0;
/// A stated spin rate agrees with the data when the measured rate is within this fraction of
/// it (or within half a periodogram bin, `0.5/T`).
pub const SPIN_RATE_TOLERANCE: f64 = 0.05;

/// Where a record's stated spin rate comes from, for messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RateSource {
    /// The option ([`Opt::SpinHz`]).
    Flag,
    /// The file's `spin_hz` column, or the run sheet's.
    Column,
}

/// A record's samples as a [`Series`]: on the uniform grid, or at the recorded instants.
///
/// # Errors
/// The series' validation error.
pub fn series_of<'a>(r: &'a SeriesRecord, timing: &Timing) -> Result<Series<'a>, ReduceError> {
    if timing.uniform {
        Series::with_t0(&r.output, timing.fs, r.t_s[0])
    } else {
        Series::with_times(&r.output, &r.t_s)
    }
}

/// Checks a record's stated spin rate against its data: the rate measured from the roll
/// reference (the slope of the unwrapped angle) or, without one, from the samples
/// ([`rate::rate_from_samples`]) must agree within [`SPIN_RATE_TOLERANCE`] (or half a
/// periodogram bin, `0.5/T`); from the samples, a mismatch counts only when the sine fit at
/// the stated rate has less than half the amplitude of the fit at the measured one.
///
/// # Errors
/// A mismatch, naming the file, the record's line, the stated and measured rates and the
/// option that fixes it (`--time-unit` when the ratio is near a power of 1000).
pub fn check_rate(
    r: &SeriesRecord,
    series: &Series<'_>,
    spin_hz: f64,
    source: RateSource,
) -> Result<(), InputError> {
    let file = r.file.display();
    let name = record_name(r);
    let length = r.output.len() as f64 / series.fs();
    let (measured, from) = match &r.roll_rad {
        Some(roll) => (rate::rate_from_roll(&r.t_s, roll), "its roll reference"),
        None => (
            rate::rate_from_samples(series)
                .filter(|m| rate::amplitude_at(series, spin_hz) < 0.5 * m.amplitude)
                .map(|m| m.spin_hz),
            "its samples",
        ),
    };
    if let Some(f) = measured
        && (f - spin_hz).abs() > (SPIN_RATE_TOLERANCE * spin_hz).max(0.5 / length)
    {
        let stated = match source {
            RateSource::Flag => Message::default()
                .setting(Opt::SpinHz, spin_hz)
                .text(" is given"),
            RateSource::Column => Message::from(format!("spin_hz is {spin_hz} Hz")),
        };
        // Degrees read as radians (or the reverse) alias the unwrapping: test the rescaled
        // reference itself.
        let roll_unit = r.roll_rad.as_ref().is_some_and(|roll| {
            [PI / 180.0, 180.0 / PI].iter().any(|k| {
                let scaled: Vec<f64> = roll.iter().map(|v| v * k).collect();
                rate::rate_from_roll(&r.t_s, &scaled)
                    .is_some_and(|g| (g - spin_hz).abs() <= SPIN_RATE_TOLERANCE * spin_hz)
            })
        });
        let fix = if roll_unit {
            Some(
                Message::from(
                    "the roll reference turns at the stated rate once degrees and radians are \
                     swapped: is the column `roll_deg` or `roll_rad`? rename it with ",
                )
                .option(Opt::Columns)
                .text(" (such as roll_deg=roll_rad)"),
            )
        } else {
            unit_hint(f / spin_hz)
        };
        let fix = fix.unwrap_or_else(|| match source {
            RateSource::Flag => Message::from("drop ")
                .option(Opt::SpinHz)
                .text(" and give a spin_hz column, or a run sheet (")
                .option(Opt::Manifest)
                .text(") with each record's rate"),
            RateSource::Column => Message::from("correct the record's spin_hz"),
        });
        let found = format!(
            " but record {name} of {file} spins at {} Hz (from {from}); expected a rate \
             within {}% of the data's: ",
            rounded(f),
            SPIN_RATE_TOLERANCE * 100.0
        );
        return Err(stated
            .after(format!("{file}:{}: ", r.first_line))
            .text(found)
            .then(fix)
            .into());
    }
    Ok(())
}

/// Checks that a record sampled at `fs` holds at least one spin cycle at `spin_hz` and at
/// least [`MIN_SAMPLES_PER_CYCLE`] samples per cycle.
///
/// # Errors
/// Either case, naming the file, the record's line and the options to check.
pub fn check_length(r: &SeriesRecord, fs: f64, spin_hz: f64) -> Result<(), InputError> {
    let file = r.file.display();
    let name = record_name(r);
    let length = r.output.len() as f64 / fs;
    let cycles = length * spin_hz;
    if cycles < 1.0 {
        return Err(Message::from(format!(
            "{file}:{}: record {name} holds {} s ({} samples at {} Hz), {} of a spin cycle at \
             {} Hz; expected at least one whole cycle: record longer, or check ",
            r.first_line,
            rounded(length),
            r.output.len(),
            rounded(fs),
            rounded(cycles),
            rounded(spin_hz)
        ))
        .then(spin_and_time_unit())
        .into());
    }
    let per_cycle = fs / spin_hz;
    if per_cycle < MIN_SAMPLES_PER_CYCLE {
        return Err(Message::from(format!(
            "{file}:{}: record {name} has {} samples per spin cycle ({} Hz sampling, spin {} \
             Hz); expected at least {MIN_SAMPLES_PER_CYCLE}: sample faster, or check ",
            r.first_line,
            rounded(per_cycle),
            rounded(fs),
            rounded(spin_hz)
        ))
        .then(spin_and_time_unit())
        .into());
    }
    Ok(())
}

/// The options to check when a record is too short or too coarse for its spin rate:
/// `--spin-hz and --time-unit`.
fn spin_and_time_unit() -> Message {
    Message::default()
        .option(Opt::SpinHz)
        .text(" and ")
        .option(Opt::TimeUnit)
}

/// The `--time-unit` a ratio of measured to stated rate near a power of 1000 points to.
fn unit_hint(ratio: f64) -> Option<Message> {
    let near = |target: f64| (ratio / target - 1.0).abs() < 0.1;
    let (hint, unit, after) = if near(1e-3) {
        (
            "the data spin 1000× slower than stated, as when a time column in ms is read as \
             seconds: give ",
            "ms",
            "",
        )
    } else if near(1e-6) {
        (
            "the data spin 10⁶× slower than stated, as when a time column in µs is read as \
             seconds: give ",
            "us",
            "",
        )
    } else if near(1e3) {
        (
            "the data spin 1000× faster than stated, as when a time column in seconds is read \
             as ms: give ",
            "s",
            " (or the unit the column is in)",
        )
    } else if near(1e6) {
        (
            "the data spin 10⁶× faster than stated, as when a time column in seconds is read \
             as µs: give ",
            "s",
            "",
        )
    } else {
        return None;
    };
    Some(Message::from(hint).setting(Opt::TimeUnit, unit).text(after))
}

/// How messages name a record: its number, or its string id in backticks.
pub fn record_name(r: &SeriesRecord) -> String {
    record_label(&r.id, r.record)
}

/// How messages name record number `record` with id `id`: its number, or its string id in
/// backticks.
#[must_use]
pub fn record_label(id: &str, record: u64) -> String {
    if id.is_empty() || id == record.to_string() {
        record.to_string()
    } else {
        format!("`{id}`")
    }
}
