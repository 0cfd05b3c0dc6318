//! Calibration data from named columns in memory: what [`crate::input`] reads from a
//! CSV file, given as arrays (the Python package's dict of arrays or data frame).
//!
//! The columns are those of a file: a reduced table (`angle_deg, average, amplitude`) or a
//! time series (`record, angle_deg, t_s, output`, optionally `spin_hz` and `roll_deg` or
//! `roll_rad`). The [`ReadConfig`]'s column renames, time unit and angle unit apply as to a
//! file (its delimiter does not). Messages name the data set's label and the 1-based row
//! (`data:3: …`) where a file's name the line.
//!
//! # Example
//!
//! ```
//! use magsonde_study::columns::{Column, from_columns};
//! use magsonde_study::input::{Data, ReadConfig};
//!
//! let angle = [0.0, 90.0, 180.0];
//! let average = [99.0, 89.0, 79.0];
//! let amplitude = [0.0, 31.0, 0.0];
//! let cols = [
//!     ("angle_deg".to_owned(), Column::Numbers(&angle)),
//!     ("average".to_owned(), Column::Numbers(&average)),
//!     ("amplitude".to_owned(), Column::Numbers(&amplitude)),
//! ];
//! let Data::Table(rows) = from_columns("data", &cols, &ReadConfig::default())? else {
//!     panic!("a reduced table");
//! };
//! assert_eq!(rows[1].amplitude, 31.0);
//! # Ok::<(), magsonde_study::input::InputError>(())
//! ```

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::Path;

use magsonde_est::calib::CalRecord;

use crate::input::{
    AngleUnit, Data, InputError, ReadConfig, SERIES_COLUMNS, SeriesRecord, SeriesRow,
    check_data_header, push_sample, rename_columns,
};

macro_rules! bail {
    ($($t:tt)*) => { return Err(InputError { message: format!($($t)*).into() }) };
}

/// One column's values.
#[derive(Debug, Clone, PartialEq)]
pub enum Column<'a> {
    /// Numbers, borrowed from the caller's array.
    Numbers(&'a [f64]),
    /// Text: record ids that are names (`"run-a"`); a name that reads as a number is one.
    Labels(Vec<String>),
}

impl Column<'_> {
    fn len(&self) -> usize {
        match self {
            Column::Numbers(v) => v.len(),
            Column::Labels(v) => v.len(),
        }
    }
}

/// The columns after renames, with the seconds per time unit.
struct Table<'c, 'a> {
    label: &'c str,
    names: Vec<String>,
    cols: &'c [(String, Column<'a>)],
    rows: usize,
    time_scale: f64,
}

impl<'a> Table<'_, 'a> {
    fn col(&self, name: &str) -> Option<&Column<'a>> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| &self.cols[i].1)
    }

    /// The numbers of column `name`, every one finite.
    fn numbers(&self, name: &str) -> Result<Option<&'a [f64]>, InputError> {
        let label = self.label;
        match self.col(name) {
            None => Ok(None),
            Some(Column::Labels(_)) => {
                bail!("{label}: column `{name}` holds text; expected numbers (a float array)")
            }
            Some(Column::Numbers(v)) => {
                if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                    bail!(
                        "{label}:{}: column `{name}`: {} is not a finite number",
                        i + 1,
                        v[i]
                    );
                }
                Ok(Some(v))
            }
        }
    }

    fn required(&self, name: &str) -> Result<&'a [f64], InputError> {
        match self.numbers(name)? {
            Some(v) => Ok(v),
            None => bail!("{}: missing column `{name}`", self.label),
        }
    }
}

/// The data of named columns, as [`crate::input::parse_with`] reads a file with the same
/// columns.
///
/// # Errors
/// Columns of different lengths, no rows, a header that is neither a table nor a time
/// series, a value that is not finite or a record that is not in one block; each message
/// names `label` and the 1-based row.
pub fn from_columns(
    label: &str,
    cols: &[(String, Column<'_>)],
    cfg: &ReadConfig,
) -> Result<Data, InputError> {
    let mut names: Vec<String> = cols.iter().map(|(n, _)| n.clone()).collect();
    let original = names.join(",");
    let time_scale = rename_columns(label, 1, &mut names, cfg)?;
    check_data_header(label, &names, &original)?;
    let rows = cols.first().map_or(0, |(_, c)| c.len());
    if let Some((name, c)) = cols.iter().find(|(_, c)| c.len() != rows) {
        bail!(
            "{label}: column `{name}` has {} values but `{}` has {rows}; expected columns of one length",
            c.len(),
            cols[0].0
        );
    }
    if rows == 0 {
        bail!("{label}: the columns have no rows");
    }
    let table = Table {
        label,
        names,
        cols,
        rows,
        time_scale,
    };
    let rad = cfg.angle_unit == Some(AngleUnit::Rad);
    let to_deg = |a: f64| if rad { a.to_degrees() } else { a };
    if SERIES_COLUMNS.iter().all(|c| table.col(c).is_some()) {
        let mut s = series(&table)?;
        s.iter_mut().for_each(|r| r.angle_deg = to_deg(r.angle_deg));
        return Ok(Data::Series(s));
    }
    let (angle, average, amplitude) = (
        table.required("angle_deg")?,
        table.required("average")?,
        table.required("amplitude")?,
    );
    let mut out = Vec::with_capacity(rows);
    for i in 0..rows {
        if amplitude[i] < 0.0 {
            bail!(
                "{label}:{}: column `amplitude`: {} is negative; an amplitude (max−min)/2 is never negative",
                i + 1,
                amplitude[i]
            );
        }
        out.push(CalRecord {
            angle_deg: to_deg(angle[i]),
            average: average[i],
            amplitude: amplitude[i],
        });
    }
    Ok(Data::Table(out))
}

/// The record id of row `i`: a record number 0, 1, 2, … or a name.
fn record_id(label: &str, col: &Column<'_>, i: usize) -> Result<(String, Option<u64>), InputError> {
    let number = match col {
        Column::Numbers(v) => v[i],
        Column::Labels(v) => match v[i].trim().parse::<f64>() {
            Ok(x) => x,
            Err(_) if v[i].trim().is_empty() => bail!(
                "{label}:{}: column `record`: the record id is empty; expected a record number or name",
                i + 1
            ),
            Err(_) => return Ok((v[i].trim().to_owned(), None)),
        },
    };
    if !(number >= 0.0 && number.fract() == 0.0 && number.is_finite()) {
        bail!(
            "{label}:{}: column `record`: expected a record number 0, 1, 2, …, got {number}",
            i + 1
        );
    }
    Ok(((number as u64).to_string(), Some(number as u64)))
}

/// The rows of a time series gathered into records, as a file's.
fn series(table: &Table<'_, '_>) -> Result<Vec<SeriesRecord>, InputError> {
    let label = table.label;
    let roll = match (table.col("roll_deg"), table.col("roll_rad")) {
        (Some(_), Some(_)) => bail!(
            "{label}: both `roll_deg` and `roll_rad` columns; expected one roll reference column"
        ),
        (Some(_), None) => Some((table.required("roll_deg")?, PI / 180.0)),
        (None, Some(_)) => Some((table.required("roll_rad")?, 1.0)),
        (None, None) => None,
    };
    let Some(rcol) = table.col("record") else {
        bail!("{label}: missing column `record`");
    };
    let angle = table.required("angle_deg")?;
    let t = table.required("t_s")?;
    let y = table.required("output")?;
    let spin = table.numbers("spin_hz")?;
    let mut records: Vec<SeriesRecord> = Vec::new();
    let mut index: BTreeMap<String, usize> = BTreeMap::new();
    for i in 0..table.rows {
        let (id, number) = record_id(label, rcol, i)?;
        let row = SeriesRow {
            id,
            number,
            angle: angle[i],
            spin: spin.map(|s| s[i]),
            t: t[i] * table.time_scale,
            y: y[i],
            roll: roll.map(|(r, k)| r[i] * k),
        };
        let line = i as u64 + 1;
        let shown = row
            .number
            .map_or_else(|| format!("`{}`", row.id), |n| n.to_string());
        let slot = match index.get(&row.id) {
            Some(&k) if k + 1 != records.len() => {
                return Err(crate::input::continues_after_another(label, line, &shown));
            }
            Some(&k) => k,
            None => {
                index.insert(row.id.clone(), records.len());
                records.push(crate::input::new_record(
                    None,
                    Path::new(label),
                    (&row.id, &row),
                    (line, records.len()),
                    roll.is_some(),
                ));
                records.len() - 1
            }
        };
        push_sample(label, line, &|| shown.clone(), &mut records[slot], &row)?;
    }
    Ok(records)
}
