//! Data files read as a stream: the header, then one row at a time, a time series handed
//! on record by record as soon as each record ends, so that only the record being read is
//! in memory. [`read_with`] reads a data file, [`read_manifest`] a run sheet and
//! [`read_record_file`] one record's file of a run sheet; [`super::parse_with`] and
//! [`super::parse_manifest`] are these on text in memory.

use std::collections::HashSet;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use magsonde_est::calib::CalRecord;

use crate::options::{Message, Opt};

use super::lines::{Cell, FastRow, Fields, Lines, RowSink, Rows, Spelled, split_quoted};
use super::{
    AngleUnit, InputError, MANIFEST_COLUMNS, ReadConfig, SERIES_COLUMNS, SampleLines, SeriesRecord,
    SeriesRow, TABLE_COLUMNS, check_data_header, detect_delimiter, push_sample, rename_columns,
};

macro_rules! err {
    ($($t:tt)*) => { InputError { message: format!($($t)*).into() } };
}

macro_rules! bail {
    ($($t:tt)*) => { return Err(err!($($t)*)) };
}

/// A file's header: its line, its names (after renames), the seconds per time unit and the
/// delimiter.
#[derive(Debug, Clone)]
struct Header {
    line: u64,
    names: Vec<String>,
    time_scale: f64,
    delimiter: u8,
}

impl Header {
    fn col(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|h| h == name)
    }
}

/// A check of a header (after renames) that is also handed the file's own header line.
type HeaderCheck<'a> = dyn Fn(&[String], &str) -> Result<(), InputError> + 'a;

/// Reads the header (the first line that is neither empty nor a `#` comment), applies the
/// renames of `cfg` and runs `check`, which names line 1 (moved to the header's line).
/// `empty` is the message of a file with nothing but white space.
fn read_header(
    lines: &mut Lines<'_>,
    cfg: &ReadConfig,
    check: &HeaderCheck<'_>,
    empty: &dyn Fn() -> String,
) -> Result<Header, InputError> {
    let file = lines.file.clone();
    let first = lines.next_line()?.map(|(l, t, _)| (l, t.to_owned()));
    let (line, text) = match first {
        Some(lt) => lt,
        None if !lines.any_text => bail!("{}", empty()),
        None => (1, String::new()),
    };
    if text.trim().is_empty() {
        // A header of white space: the file is empty if nothing but white space follows.
        while lines.next_line()?.is_some() && !lines.any_text {}
        if !lines.any_text {
            bail!("{}", empty());
        }
    }
    let delimiter = cfg.delimiter.unwrap_or_else(|| detect_delimiter(&text));
    let mut names: Vec<String> = if text.is_empty() {
        Vec::new()
    } else if text.contains('"') {
        split_quoted(&text, delimiter)
            .map_err(|e| err!("{file}:{line}: cannot read the header: {e}"))?
    } else {
        text.split(char::from(delimiter))
            .map(|f| f.trim().to_owned())
            .collect()
    };
    let original = names.join(",");
    let time_scale = rename_columns(&file, line, &mut names, cfg)?;
    check(&names, &original).map_err(|e| match e.message.strip_prefix(&format!("{file}:1:")) {
        Some(rest) if line != 1 => rest.after(format!("{file}:{line}:")).into(),
        _ => e,
    })?;
    Ok(Header {
        line,
        names,
        time_scale,
        delimiter,
    })
}

/// A number cell of column `name` (the header's column `i`): finite.
#[inline]
fn number(file: &str, line: u64, cell: &str, name: &str, i: usize) -> Result<f64, InputError> {
    match super::decimal::parse(cell) {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(not_a_number(file, line, cell, name, i, "a finite number")),
        Err(_) => Err(not_a_number(file, line, cell, name, i, "a number")),
    }
}

/// The message of a cell that is not `what` (a number, a finite number).
#[cold]
fn not_a_number(file: &str, line: u64, cell: &str, name: &str, i: usize, what: &str) -> InputError {
    err!(
        "{file}:{line}: column `{name}` (column {}): `{cell}` is not {what}",
        i + 1
    )
}

/// The roll angle column of a header: `(index, name, radians per unit)`.
fn roll_column(file: &str, h: &Header) -> Result<Option<(usize, &'static str, f64)>, InputError> {
    match (h.col("roll_deg"), h.col("roll_rad")) {
        (Some(_), Some(_)) => bail!(
            "{file}:{}: both `roll_deg` and `roll_rad` columns; expected one roll reference column",
            h.line
        ),
        (Some(i), None) => Ok(Some((i, "roll_deg", PI / 180.0))),
        (None, Some(i)) => Ok(Some((i, "roll_rad", 1.0))),
        (None, None) => Ok(None),
    }
}

/// What a data file held: a reduced table, or a time series whose records went to the sink.
#[derive(Debug, Clone, PartialEq)]
pub enum Contents {
    /// A reduced table, one row per record.
    Table(Vec<CalRecord>),
    /// A time series of this many records, each handed to the sink as it ended.
    Series(usize),
}

/// Read a data file from `src` (named `path` in messages): a reduced table is returned
/// whole; each record of a time series is lent to `sink` as soon as its last sample is
/// read, in file order. The checks and messages are those of [`super::parse_with`].
///
/// # Errors
/// [`InputError`] naming the file and line.
pub fn read_with(
    path: &Path,
    src: &mut dyn std::io::Read,
    cfg: &ReadConfig,
    sink: &mut dyn FnMut(&SeriesRecord),
) -> Result<Contents, InputError> {
    let file = path.display().to_string();
    let mut lines = Lines::new(file.clone(), src);
    let check = |header: &[String], found: &str| check_data_header(&file, header, found);
    let empty = || {
        format!(
            "{file}: the file is empty; expected a header line `{}` (reduced table) or `{}` (time series)",
            TABLE_COLUMNS.join(","),
            SERIES_COLUMNS.join(",")
        )
    };
    let header = read_header(&mut lines, cfg, &check, &empty)?;
    let mut rows = Rows::new(lines, header.delimiter, header.names.len());
    let is_series = SERIES_COLUMNS.iter().all(|c| header.col(c).is_some());
    let rad = cfg.angle_unit == Some(AngleUnit::Rad);
    let (read, n) = if is_series {
        let n = read_series(path, &file, &header, &mut rows, rad, sink, &mut None)?;
        (Contents::Series(n), n)
    } else {
        let mut t = read_table(&file, &header, &mut rows)?;
        if rad {
            t.iter_mut()
                .for_each(|r| r.angle_deg = r.angle_deg.to_degrees());
        }
        let n = t.len();
        (Contents::Table(t), n)
    };
    if n == 0 {
        bail!("{file}: the header has no data rows below it");
    }
    Ok(read)
}

/// The rows of a reduced table, each amplitude ≥ 0.
fn read_table(file: &str, h: &Header, rows: &mut Rows<'_>) -> Result<Vec<CalRecord>, InputError> {
    let col = |name: &str| {
        h.col(name)
            .ok_or_else(|| err!("{file}: missing column `{name}`"))
    };
    let (ia, iv, ip) = (col("angle_deg")?, col("average")?, col("amplitude")?);
    let mut out = Vec::new();
    rows.for_each(&mut |line, f| {
        let amplitude = number(file, line, &f[ip], "amplitude", ip)?;
        if amplitude < 0.0 {
            bail!(
                "{file}:{line}: column `amplitude`: {amplitude} is negative; an amplitude (max−min)/2 is never negative"
            );
        }
        out.push(CalRecord {
            angle_deg: number(file, line, &f[ia], "angle_deg", ia)?,
            average: number(file, line, &f[iv], "average", iv)?,
            amplitude,
        });
        Ok(())
    })?;
    Ok(out)
}

/// The columns of a time series, by index.
struct SeriesColumns {
    record: usize,
    angle: usize,
    spin: Option<usize>,
    t: usize,
    y: usize,
    roll: Option<(usize, &'static str, f64)>,
}

/// A cell whose number is kept while the next rows repeat it (a record's id, angle and
/// spin rate are the same on all its rows): parsed only when its text changes.
#[derive(Default)]
struct Repeated<T> {
    text: Spelled,
    value: Option<T>,
}

impl<T: Clone> Repeated<T> {
    fn get(
        &mut self,
        cell: &str,
        parse: impl FnOnce(&str) -> Result<T, InputError>,
    ) -> Result<T, InputError> {
        if let Some(v) = &self.value
            && same(self.text.as_str(), cell)
        {
            return Ok(v.clone());
        }
        let v = parse(cell)?;
        self.text.set(cell);
        self.value = Some(v.clone());
        Ok(v)
    }

    /// [`Repeated::get`] by reference.
    fn get_ref(
        &mut self,
        cell: &str,
        parse: impl FnOnce(&str) -> Result<T, InputError>,
    ) -> Result<&T, InputError> {
        if self.value.is_none() || !same(self.text.as_str(), cell) {
            let v = parse(cell)?;
            self.text.set(cell);
            self.value = Some(v);
        }
        self.value
            .as_ref()
            .ok_or_else(|| err!("a cell with no value"))
    }
}

/// `a == b` for the short cells of a row, compared in line rather than by a call.
#[inline]
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).all(|(x, y)| x == y)
}

/// The record id of a cell: a record number 0, 1, 2, … (and its number), or a string id.
fn record_id(
    file: &str,
    line: u64,
    cell: &str,
    rcol: usize,
) -> Result<(String, Option<u64>), InputError> {
    match cell.parse::<f64>() {
        Ok(_) => {
            let r = number(file, line, cell, "record", rcol)?;
            if r < 0.0 || r.fract() != 0.0 {
                bail!(
                    "{file}:{line}: column `record`: expected a record number 0, 1, 2, …, got {r}"
                );
            }
            Ok(((r as u64).to_string(), Some(r as u64)))
        }
        Err(_) if cell.is_empty() => bail!(
            "{file}:{line}: column `record` (column {}): the record id is empty; expected a record number or name",
            rcol + 1
        ),
        Err(_) => Ok((cell.to_owned(), None)),
    }
}

/// The rows of a time series gathered into records, each record's samples in one block
/// with one angle and one spin rate; each record goes to `sink` when the next one starts
/// (and the last at the end). The first record is read into the buffers of `spare` where
/// it holds one, and the last is left there. Returns the number of records.
fn read_series(
    path: &Path,
    file: &str,
    h: &Header,
    rows: &mut Rows<'_>,
    rad: bool,
    sink: &mut dyn FnMut(&SeriesRecord),
    spare: &mut Option<SeriesRecord>,
) -> Result<usize, InputError> {
    let must = |name: &str| {
        h.col(name)
            .ok_or_else(|| err!("{file}: missing column `{name}`"))
    };
    let c = SeriesColumns {
        record: must("record")?,
        angle: must("angle_deg")?,
        spin: h.col("spin_hz"),
        t: must("t_s")?,
        y: must("output")?,
        roll: roll_column(file, h)?,
    };
    let mut s = SeriesState {
        fast: series_plan(&c, h),
        c,
        path,
        file,
        time_scale: h.time_scale,
        seen: HashSet::new(),
        current: None,
        spare: spare.take(),
        id_cell: Repeated::default(),
        angle_cell: Repeated::default(),
        spin_cell: Repeated::default(),
        count: 0,
    };
    let mut finish = |r: &mut SeriesRecord| {
        if rad {
            r.angle_deg = r.angle_deg.to_degrees();
        }
        sink(r);
    };
    rows.read(&mut SeriesSink {
        s: &mut s,
        done: &mut finish,
    })?;
    if let Some(mut done) = s.current.take() {
        finish(&mut done);
        *spare = Some(done);
    }
    Ok(s.count)
}

/// The rows of a time series read into [`SeriesState`], each record that ends going to
/// `done`.
struct SeriesSink<'s, 'a> {
    s: &'s mut SeriesState<'a>,
    done: &'s mut dyn FnMut(&mut SeriesRecord),
}

impl RowSink for SeriesSink<'_, '_> {
    #[inline]
    fn fast(&mut self, line: u64, text: &[u8], ends: bool) -> (usize, u64) {
        self.s.fast_rows(line, text, ends)
    }

    fn fields(&mut self, line: u64, f: &Fields<'_>) -> Result<(), InputError> {
        self.s.row(line, f, self.done)
    }
}

/// The [`FastRow`] plan of a time series: the record, angle and rate cells repeat the row
/// before (`prev` = [id, angle, rate]); time, output and roll are numbers (`out` = [t, y,
/// roll]).
fn series_plan(c: &SeriesColumns, h: &Header) -> FastRow {
    let mut used = vec![
        (c.record, Cell::Same(0)),
        (c.angle, Cell::Same(1)),
        (c.t, Cell::Number(0)),
        (c.y, Cell::Number(1)),
    ];
    used.extend(c.spin.map(|i| (i, Cell::Same(2))));
    used.extend(c.roll.map(|(i, _, _)| (i, Cell::Number(2))));
    FastRow::new(h.names.len(), h.delimiter, &used)
}

/// The state of [`read_series`] between rows.
struct SeriesState<'a> {
    c: SeriesColumns,
    fast: FastRow,
    path: &'a Path,
    file: &'a str,
    time_scale: f64,
    seen: HashSet<String>,
    current: Option<SeriesRecord>,
    /// A record whose buffers the first record reuses (one of an earlier read).
    spare: Option<SeriesRecord>,
    id_cell: Repeated<(String, Option<u64>)>,
    angle_cell: Repeated<f64>,
    spin_cell: Repeated<f64>,
    count: usize,
}

impl SeriesState<'_> {
    /// Reads the rows that continue the current record with the same id, angle and rate
    /// texts as the row before, and plain numbers ([`FastRow`]), from the start of `text`
    /// up to the first other row; returns the bytes and rows it took ([`RowSink::fast`]).
    /// Such a row passes every check of [`SeriesState::row`] (the row before did, with the
    /// same cells), so its sample is pushed as that would push it.
    #[inline]
    fn fast_rows(&mut self, line: u64, text: &[u8], ends: bool) -> (usize, u64) {
        let Some(r) = self.current.as_mut() else {
            return (0, 0);
        };
        if self.id_cell.value.is_none()
            || self.angle_cell.value.is_none()
            || (self.c.spin.is_some() && self.spin_cell.value.is_none())
        {
            return (0, 0);
        }
        let prev = [
            &self.id_cell.text,
            &self.angle_cell.text,
            &self.spin_cell.text,
        ];
        let roll = self.c.roll.map(|(_, _, k)| k);
        let (mut at, mut rows) = (0, 0);
        let mut v = [0.0; 3];
        while at < text.len()
            && let Some(taken) = self.fast.read(&text[at..], ends, &prev, &mut v)
        {
            r.t_s.push(v[0] * self.time_scale);
            r.output.push(v[1]);
            r.lines.push(line + rows);
            if let (Some(k), Some(rr)) = (roll, r.roll_rad.as_mut()) {
                rr.push(v[2] * k);
            }
            at += taken;
            rows += 1;
        }
        (at, rows)
    }

    /// Reads a row's fields: a sample of the current record, or the first of the next
    /// (the record that ended goes to `done`).
    fn row(
        &mut self,
        line: u64,
        f: &Fields<'_>,
        done: &mut dyn FnMut(&mut SeriesRecord),
    ) -> Result<(), InputError> {
        let (c, file) = (&self.c, self.file);
        // The same id text as the row before: the same record.
        let same_cell =
            self.id_cell.value.is_some() && same(self.id_cell.text.as_str(), &f[c.record]);
        let (id, rec_no) = self
            .id_cell
            .get_ref(&f[c.record], |s| record_id(file, line, s, c.record))?;
        let rec_no = *rec_no;
        let row = SeriesRow {
            angle: self
                .angle_cell
                .get(&f[c.angle], |s| number(file, line, s, "angle_deg", c.angle))?,
            spin: match c.spin {
                Some(i) => Some(
                    self.spin_cell
                        .get(&f[i], |s| number(file, line, s, "spin_hz", i))?,
                ),
                None => None,
            },
            t: number(file, line, &f[c.t], "t_s", c.t)? * self.time_scale,
            y: number(file, line, &f[c.y], "output", c.y)?,
            roll: match c.roll {
                Some((i, name, k)) => Some(number(file, line, &f[i], name, i)? * k),
                None => None,
            },
            id: String::new(),
            number: rec_no,
        };
        let shown = || rec_no.map_or_else(|| format!("`{id}`"), |n| n.to_string());
        if !same_cell && self.current.as_ref().is_none_or(|r| r.id != *id) {
            if self.seen.contains(id) {
                return Err(super::continues_after_another(file, line, &shown()));
            }
            self.seen.insert(id.clone());
            // The record that ended is handed on, and its buffers hold the next one.
            let spare = match self.current.take() {
                Some(mut ended) => {
                    done(&mut ended);
                    Some(ended)
                }
                None => self.spare.take(),
            };
            let start = (id.as_str(), &row);
            let next = new_record(
                spare,
                self.path,
                start,
                (line, self.count),
                c.roll.is_some(),
            );
            self.current = Some(next);
            self.count += 1;
        }
        let Some(r) = self.current.as_mut() else {
            bail!("{file}:{line}: no record");
        };
        push_sample(file, line, &shown, r, &row)
    }
}

/// A new record `id` starting with `row` at `line` (the `index`-th of the file), with a
/// roll reference if `roll`: in the buffers of `spare` (emptied) where one is given.
pub(crate) fn new_record(
    spare: Option<SeriesRecord>,
    path: &Path,
    (id, row): (&str, &SeriesRow),
    (line, index): (u64, usize),
    roll: bool,
) -> SeriesRecord {
    let mut r = blank(spare, path, roll);
    r.record = row.number.unwrap_or(index as u64);
    id.clone_into(&mut r.id);
    r.angle_deg = row.angle;
    r.spin_hz = row.spin;
    r.first_line = line;
    r
}

/// A record of `path` without samples (a roll reference if `roll`), in the buffers of
/// `spare` where one is given: records read one after another reuse their memory.
fn blank(spare: Option<SeriesRecord>, path: &Path, roll: bool) -> SeriesRecord {
    let Some(mut r) = spare else {
        return SeriesRecord {
            record: 0,
            id: String::new(),
            angle_deg: 0.0,
            spin_hz: None,
            t_s: Vec::new(),
            output: Vec::new(),
            first_line: 0,
            lines: SampleLines::default(),
            roll_rad: roll.then(Vec::new),
            file: path.to_path_buf(),
        };
    };
    r.t_s.clear();
    r.output.clear();
    r.lines.clear();
    let old = r.roll_rad.take();
    r.roll_rad = roll.then(|| {
        let mut v = old.unwrap_or_default();
        v.clear();
        v
    });
    path.clone_into(&mut r.file);
    r
}

/// One row of a run sheet: its line, the data file as written and as joined to the sheet's
/// folder, θm (degrees) and the spin rate.
#[derive(Debug, Clone, PartialEq)]
pub struct ManifestRow {
    /// The run sheet's line.
    pub line: u64,
    /// The data file as written (the record's id).
    pub name: String,
    /// The data file, relative to the run sheet's folder.
    pub path: PathBuf,
    /// θm (degrees; converted from radians under `--angle-unit rad`).
    pub angle_deg: f64,
    /// Spin rate (Hz).
    pub spin_hz: f64,
}

/// Read a run sheet (`file,angle_deg,spin_hz`, one data file per record) from `src`; every
/// row is checked before any data file is read. Paths are relative to the sheet's folder.
///
/// # Errors
/// [`InputError`] naming the sheet's line.
pub fn read_manifest(
    manifest: &Path,
    src: &mut dyn std::io::Read,
    cfg: &ReadConfig,
) -> Result<Vec<ManifestRow>, InputError> {
    let mfile = manifest.display().to_string();
    let mut lines = Lines::new(mfile.clone(), src);
    let check = |header: &[String], found: &str| -> Result<(), InputError> {
        if let Some(missing) = MANIFEST_COLUMNS
            .iter()
            .find(|c| !header.iter().any(|h| h == *c))
        {
            bail!(
                "{mfile}:1: missing column `{missing}`; expected a run sheet with columns `{}` (found `{found}`)",
                MANIFEST_COLUMNS.join(",")
            );
        }
        Ok(())
    };
    let empty = || {
        format!(
            "{mfile}: the manifest is empty; expected a header line `{}`",
            MANIFEST_COLUMNS.join(",")
        )
    };
    // The manifest's own columns are never renamed; its delimiter is detected unless given.
    let mcfg = ReadConfig {
        delimiter: cfg.delimiter,
        ..ReadConfig::default()
    };
    let h = read_header(&mut lines, &mcfg, &check, &empty)?;
    let col = |name: &str| {
        h.col(name)
            .ok_or_else(|| err!("{mfile}: missing column `{name}`"))
    };
    let (fcol, acol, scol) = (col("file")?, col("angle_deg")?, col("spin_hz")?);
    let dir = manifest.parent().unwrap_or(Path::new(""));
    let rad = cfg.angle_unit == Some(AngleUnit::Rad);
    let mut out: Vec<ManifestRow> = Vec::new();
    let mut first_line: std::collections::HashMap<String, u64> = std::collections::HashMap::new();
    let mut rows = Rows::new(lines, h.delimiter, h.names.len());
    rows.for_each(&mut |line, f| {
        let name = f[fcol].to_owned();
        if name.is_empty() {
            bail!("{mfile}:{line}: column `file`: empty; expected the data file of this record");
        }
        if let Some(first) = first_line.get(&name) {
            bail!(
                "{mfile}:{line}: file `{name}` is listed twice (first on line {first}); expected one row per record"
            );
        }
        first_line.insert(name.clone(), line);
        let angle = number(&mfile, line, &f[acol], "angle_deg", acol)?;
        let spin_hz = number(&mfile, line, &f[scol], "spin_hz", scol)?;
        out.push(ManifestRow {
            line,
            path: dir.join(&name),
            name,
            angle_deg: if rad { angle.to_degrees() } else { angle },
            spin_hz,
        });
        Ok(())
    })?;
    if out.is_empty() {
        bail!("{mfile}: the header has no data rows below it");
    }
    Ok(out)
}

/// Read the data file of a run sheet's row (the `index`-th record) from `src`: time, output
/// and optionally a roll reference; the record's id, angle and rate are the sheet's. The
/// record is read into the buffers of `spare` (a record read before: its contents are
/// replaced) where one is given.
///
/// # Errors
/// [`InputError`] naming the data file and line.
pub fn read_record_file(
    src: &mut dyn std::io::Read,
    cfg: &ReadConfig,
    (row, index): (&ManifestRow, usize),
    spare: Option<SeriesRecord>,
) -> Result<SeriesRecord, InputError> {
    let path = &row.path;
    let file = path.display().to_string();
    let mut lines = Lines::new(file.clone(), src);
    let check = |header: &[String], found: &str| -> Result<(), InputError> {
        for c in ["t_s", "output"] {
            if !header.iter().any(|h| h == c) {
                return Err(Message::from(format!(
                    "{file}:1: missing column `{c}`; expected a record file with columns `t_s,output` \
                     (or `t_ms`, `t_us`; optionally `roll_deg` or `roll_rad`) (found `{found}`): \
                     rename your columns with "
                ))
                .option(Opt::Columns)
                .text(", such as output=adc")
                .into());
            }
        }
        Ok(())
    };
    let empty = || {
        format!(
            "{file}: the file is empty; expected a header line `t_s,output` (and optionally `roll_deg`)"
        )
    };
    let h = read_header(&mut lines, cfg, &check, &empty)?;
    let roll = roll_column(&file, &h)?;
    let must = |name: &str| {
        h.col(name)
            .ok_or_else(|| err!("{file}: missing column `{name}`"))
    };
    let (tc, yc) = (must("t_s")?, must("output")?);
    let mut r = blank(spare, path, roll.is_some());
    r.record = index as u64;
    row.name.clone_into(&mut r.id);
    r.angle_deg = row.angle_deg;
    r.spin_hz = Some(row.spin_hz);
    r.first_line = 0;
    let mut rows = Rows::new(lines, h.delimiter, h.names.len());
    read_samples(&file, &h, &mut rows, (tc, yc, roll), &mut r)?;
    if r.lines.is_empty() {
        bail!("{file}: the header has no data rows below it");
    }
    Ok(r)
}

/// The samples of a record file's rows (time, output and roll reference columns) appended
/// to `r`.
fn read_samples(
    file: &str,
    h: &Header,
    rows: &mut Rows<'_>,
    (tc, yc, roll): (usize, usize, Option<(usize, &'static str, f64)>),
    r: &mut SeriesRecord,
) -> Result<(), InputError> {
    let mut used = vec![(tc, Cell::Number(0)), (yc, Cell::Number(1))];
    used.extend(roll.map(|(i, _, _)| (i, Cell::Number(2))));
    rows.read(&mut SampleSink {
        file,
        fast: FastRow::new(h.names.len(), h.delimiter, &used),
        cols: (tc, yc, roll),
        time_scale: h.time_scale,
        r,
    })
}

/// The rows of a record file read into its record.
struct SampleSink<'a> {
    file: &'a str,
    fast: FastRow,
    /// Time, output and roll columns.
    cols: (usize, usize, Option<(usize, &'static str, f64)>),
    time_scale: f64,
    r: &'a mut SeriesRecord,
}

impl SampleSink<'_> {
    /// Appends the sample of `line`: time, output and roll reference `v`.
    #[inline]
    fn push(&mut self, line: u64, v: [f64; 3]) {
        let r = &mut *self.r;
        if r.lines.is_empty() {
            r.first_line = line;
        }
        r.t_s.push(v[0] * self.time_scale);
        r.output.push(v[1]);
        r.lines.push(line);
        if let (Some((_, _, k)), Some(rr)) = (self.cols.2, r.roll_rad.as_mut()) {
            rr.push(v[2] * k);
        }
    }
}

impl RowSink for SampleSink<'_> {
    #[inline]
    fn fast(&mut self, line: u64, text: &[u8], ends: bool) -> (usize, u64) {
        let (mut at, mut rows) = (0, 0);
        let mut v = [0.0; 3];
        while at < text.len()
            && let Some(taken) = self.fast.read(&text[at..], ends, &[], &mut v)
        {
            self.push(line + rows, v);
            at += taken;
            rows += 1;
        }
        (at, rows)
    }

    fn fields(&mut self, line: u64, f: &Fields<'_>) -> Result<(), InputError> {
        let (file, (tc, yc, roll)) = (self.file, self.cols);
        let mut v = [0.0; 3];
        v[0] = number(file, line, &f[tc], "t_s", tc)?;
        v[1] = number(file, line, &f[yc], "output", yc)?;
        if let Some((i, name, _)) = roll {
            v[2] = number(file, line, &f[i], name, i)?;
        }
        self.push(line, v);
        Ok(())
    }
}

/// The header of a time series read on its own, for reading the file in parts
/// ([`find_record_start`], [`read_part`]).
#[derive(Debug, Clone)]
pub struct SeriesHead {
    header: Header,
    rad: bool,
    /// The offset of the first byte after the header line.
    pub data_offset: u64,
}

impl SeriesHead {
    /// The file line at [`SeriesHead::data_offset`].
    #[must_use]
    pub fn data_line(&self) -> u64 {
        self.header.line + 1
    }
}

/// Read the header of a data file; `None` for a reduced table (read it whole with
/// [`read_with`]).
///
/// # Errors
/// As [`read_with`] for the header.
pub fn read_head(
    path: &Path,
    src: &mut dyn std::io::Read,
    cfg: &ReadConfig,
) -> Result<Option<SeriesHead>, InputError> {
    let file = path.display().to_string();
    let mut lines = Lines::new(file.clone(), src);
    let check = |header: &[String], found: &str| check_data_header(&file, header, found);
    let empty = || format!("{file}: the file is empty");
    let header = read_header(&mut lines, cfg, &check, &empty)?;
    let is_series = SERIES_COLUMNS.iter().all(|c| header.col(c).is_some());
    Ok(is_series.then(|| SeriesHead {
        header,
        rad: cfg.angle_unit == Some(AngleUnit::Rad),
        data_offset: lines.offset(),
    }))
}

/// The offset, relative to where `src` starts (somewhere inside a time series' rows), of
/// the first record that starts after the first whole line: the first row whose record id
/// differs from the row's before it. `None` if there is none, or a row cannot be split
/// plainly (a quoted field).
///
/// # Errors
/// A read error or text that is not UTF-8.
pub fn find_record_start(
    src: &mut dyn std::io::Read,
    head: &SeriesHead,
) -> Result<Option<u64>, InputError> {
    let h = &head.header;
    let Some(rcol) = h.col("record") else {
        return Ok(None);
    };
    let mut lines = Lines::new(String::new(), src);
    // The first line may be cut: skip it.
    if lines.next_line()?.is_none() {
        return Ok(None);
    }
    let mut spans = Vec::new();
    let mut first: Option<String> = None;
    // The first row's record cell as written: a row with the same text has the same id.
    let mut first_cell: Option<String> = None;
    loop {
        let at = lines.offset();
        let Some((_, text, quote_free)) = lines.next_line()? else {
            return Ok(None);
        };
        if quote_free
            && let Some(c) = &first_cell
            && raw_cell(text, h.delimiter, rcol) == Some(c.as_str())
        {
            continue;
        }
        spans.clear();
        if !super::lines::split_spans(text, h.delimiter, quote_free, &mut spans) {
            return Ok(None);
        }
        let Some(&(a, b)) = spans.get(rcol) else {
            return Ok(None);
        };
        // The id as reading gives it ("1" and "1.0" are one record).
        let Ok((id, _)) = record_id("", 0, &text[a..b], rcol) else {
            return Ok(None);
        };
        match &first {
            None => {
                first = Some(id);
                first_cell = raw_cell(text, h.delimiter, rcol).map(str::to_owned);
            }
            Some(f) if *f != id => return Ok(Some(at)),
            Some(_) => {}
        }
    }
}

/// Bytes a probe of [`find_record_start_from`] reads, and the span below which it scans.
const PROBE: usize = 16 << 10;

/// A record start in `src` after offset `at` (`end` its length), found without reading
/// every row where records lie in blocks: the record of the first whole row after `at`,
/// `A`, is followed forward in doubling steps to a row of another record; the span
/// between is halved while it is longer than a probe, keeping a row of `A` at its start
/// and another record's row at its end; and [`find_record_start`] scans the rest row by
/// row from the last row of `A` found. So the row found starts a record (the row before
/// it is of another), and where records lie in blocks it is the one the plain scan finds
/// from `at`. A probe that meets a row it cannot read plainly (a quote, a line longer than
/// a probe) ends the search there, and the scan goes on from the last row of `A`. Returns
/// the offset from the start of `src`.
///
/// # Errors
/// A read error or text that is not UTF-8.
pub fn find_record_start_from<R: std::io::Read + std::io::Seek + ?Sized>(
    src: &mut R,
    (at, end): (u64, u64),
    head: &SeriesHead,
) -> Result<Option<u64>, InputError> {
    let mut buf = vec![0u8; PROBE];
    let Some(rcol) = head.header.col("record") else {
        return Ok(None);
    };
    let mut probe = |x: u64| probe_row(src, x, &mut buf, head.header.delimiter, rcol);
    let mut lo = at;
    if let Some((_, a)) = probe(at)? {
        // Doubling steps from the last row of `A` to another record's row.
        let (mut step, mut hi) = (PROBE as u64, None);
        while hi.is_none() && lo + step < end {
            match probe(lo + step)? {
                Some((_, id)) if id == a => lo += step,
                Some(_) => hi = Some(lo + step),
                None => break,
            }
            step *= 2;
        }
        // Halving the span between.
        while let Some(h) = hi
            && h - lo > PROBE as u64
        {
            let mid = lo + (h - lo) / 2;
            match probe(mid)? {
                Some((_, id)) if id == a => lo = mid,
                Some(_) => hi = Some(mid),
                None => break,
            }
        }
    }
    src.seek(std::io::SeekFrom::Start(lo))
        .map_err(read_failed)?;
    let found = find_record_start(&mut std::io::Read::take(&mut *src, end - lo), head)?;
    Ok(found.map(|rel| lo + rel))
}

/// The first whole row after offset `x` of `src` (the line after the one `x` falls in,
/// past comment and blank lines), read from `buf.len()` bytes at `x`: its offset and
/// record id. `None` where there is no such row in those bytes or it cannot be read
/// plainly (a quote, text that is not UTF-8, a cell that is not a record id).
fn probe_row<R: std::io::Read + std::io::Seek + ?Sized>(
    src: &mut R,
    x: u64,
    buf: &mut [u8],
    delimiter: u8,
    rcol: usize,
) -> Result<Option<(u64, String)>, InputError> {
    src.seek(std::io::SeekFrom::Start(x)).map_err(read_failed)?;
    let mut got = 0;
    while got < buf.len() {
        match src.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(read_failed(e)),
        }
    }
    let bytes = &buf[..got];
    let Some(mut from) = memchr::memchr(b'\n', bytes).map(|i| i + 1) else {
        return Ok(None);
    };
    while let Some(len) = memchr::memchr(b'\n', &bytes[from..]) {
        let line = &bytes[from..from + len];
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        if line.is_empty() || line[0] == b'#' {
            from += len + 1;
            continue;
        }
        let Ok(text) = std::str::from_utf8(line) else {
            return Ok(None);
        };
        let mut spans = Vec::new();
        if !super::lines::split_spans(text, delimiter, false, &mut spans) {
            return Ok(None);
        }
        return Ok(spans
            .get(rcol)
            .and_then(|&(a, b)| record_id("", 0, &text[a..b], rcol).ok())
            .map(|(id, _)| (x + from as u64, id)));
    }
    Ok(None)
}

/// A read or seek error of [`find_record_start_from`].
fn read_failed(e: std::io::Error) -> InputError {
    InputError {
        message: format!("cannot read the file: {e}").into(),
    }
}

/// Cell `col` of a line split at `delimiter`, untrimmed; `None` if it has fewer cells.
fn raw_cell(text: &str, delimiter: u8, col: usize) -> Option<&str> {
    let mut from = 0;
    for _ in 0..col {
        from += memchr::memchr(delimiter, &text.as_bytes()[from..])? + 1;
    }
    let to = memchr::memchr(delimiter, &text.as_bytes()[from..]).map_or(text.len(), |i| from + i);
    text.get(from..to)
}

/// What one part of a time series held: its records went to the sink.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PartRead {
    /// Records in the part.
    pub records: usize,
    /// Lines in the part (its line ends: the part before another ends with one).
    pub lines: u64,
}

/// Read a part of a time series' rows from `src` (which starts at a record's first row,
/// on line `first_line` of the file, and ends after a record's last): its records go to
/// `sink` as they end, as [`read_with`] hands them, numbered from 0 within the part.
/// The first record is read into the buffers of `spare` where it holds a record (of an
/// earlier part: its contents are replaced), and the last record is left there, so that
/// parts read one after another reuse their memory.
///
/// # Errors
/// [`InputError`] naming the file and line, as [`read_with`].
pub fn read_part(
    path: &Path,
    src: &mut dyn std::io::Read,
    (head, first_line): (&SeriesHead, u64),
    sink: &mut dyn FnMut(&SeriesRecord),
    spare: &mut Option<SeriesRecord>,
) -> Result<PartRead, InputError> {
    let file = path.display().to_string();
    let lines = Lines::starting_at(file.clone(), src, first_line);
    let h = &head.header;
    let mut rows = Rows::new(lines, h.delimiter, h.names.len());
    let records = read_series(path, &file, h, &mut rows, head.rad, sink, spare)?;
    Ok(PartRead {
        records,
        lines: rows.line() + 1 - first_line,
    })
}
