//! The streaming reader: a file read in pieces of any size reads as its text in memory,
//! lines longer than the reader's buffer included, and the number parser agrees with the
//! standard library's on every cell.

use std::io::Read;
use std::path::Path;

use magsonde_study::input::{self, Contents, Data, ReadConfig, SeriesRecord};
use magsonde_study::options::Flags;
use proptest::prelude::*;

/// A source that hands out its bytes in pieces of the given sizes, in turn.
struct Pieces<'a> {
    bytes: &'a [u8],
    sizes: Vec<usize>,
    next: usize,
}

impl Read for Pieces<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let want = self.sizes[self.next % self.sizes.len()].max(1);
        self.next += 1;
        let n = want.min(buf.len()).min(self.bytes.len());
        buf[..n].copy_from_slice(&self.bytes[..n]);
        self.bytes = &self.bytes[n..];
        Ok(n)
    }
}

fn streamed(text: &str, sizes: Vec<usize>, cfg: &ReadConfig) -> Result<Data, String> {
    let mut src = Pieces {
        bytes: text.as_bytes(),
        sizes,
        next: 0,
    };
    let mut records: Vec<SeriesRecord> = Vec::new();
    match input::read_with(Path::new("f.csv"), &mut src, cfg, &mut |r| {
        records.push(r.clone())
    }) {
        Ok(Contents::Table(t)) => Ok(Data::Table(t)),
        Ok(Contents::Series(n)) => {
            assert_eq!(n, records.len());
            Ok(Data::Series(records))
        }
        Err(e) => Err(e.spelled(&Flags)),
    }
}

/// A lab file with what the reader must handle: a byte-order mark, CRLF, comments between
/// rows, blank lines, padded and quoted cells, string ids and a roll column.
fn lab_file() -> String {
    let mut t =
        String::from("\u{feff}# logger v2\r\nrecord;angle_deg;t_s;output;spin_hz;roll_deg\r\n");
    for (k, id) in ["run-a", "run-b", "run-c"].iter().enumerate() {
        for i in 0..40 {
            let y = 100.0 + (f64::from(i) * 0.7).sin() * 20.0;
            let cell = if i == 3 {
                format!("\"{y:.3}\"")
            } else {
                format!(" {y:.3} ")
            };
            t.push_str(&format!(
                "{id};{};{:.4};{cell};5;{:.2}\r\n",
                30 * k,
                f64::from(i) * 0.01,
                f64::from(i) * 18.0
            ));
            if i == 10 {
                t.push_str("# a note\r\n\r\n");
            }
        }
    }
    t
}

#[test]
fn a_lab_file_read_in_pieces_reads_as_its_text() {
    let text = lab_file();
    let cfg = ReadConfig::default();
    let whole = input::parse_with(Path::new("f.csv"), &text, &cfg).unwrap();
    let Data::Series(s) = &whole else {
        panic!("a time series")
    };
    assert_eq!(s.len(), 3);
    assert_eq!(s[1].id, "run-b");
    assert_eq!(s[0].output.len(), 40);
    // The quoted cell, the line numbers past the comment and the blank line.
    assert!((s[0].output[3] - (100.0 + (2.1f64).sin() * 20.0)).abs() < 1e-3);
    assert_eq!(s[0].lines[10] + 3, s[0].lines[11]);
    for sizes in [vec![1], vec![2, 7, 3], vec![4096], vec![1 << 20]] {
        assert_eq!(streamed(&text, sizes, &cfg).unwrap(), whole);
    }
}

#[test]
fn a_line_longer_than_the_buffer_is_read_whole() {
    let long = "x".repeat(3 << 20);
    let text = format!("# {long}\nangle_deg,average,amplitude\n0,99,0\n90,89,31\n180,79,0\n");
    let Data::Table(t) = streamed(&text, vec![1 << 16], &ReadConfig::default()).unwrap() else {
        panic!("a table")
    };
    assert_eq!(t.len(), 3);
    assert_eq!(t[1].amplitude, 31.0);
}

#[test]
fn an_error_names_the_same_line_read_in_pieces() {
    let mut text = lab_file();
    text = text.replacen("run-b;30;0.0500", "run-b;30;0.05x0", 1);
    let cfg = ReadConfig::default();
    let whole = input::parse_with(Path::new("f.csv"), &text, &cfg).unwrap_err();
    assert!(
        whole.spelled(&Flags).contains("`0.05x0` is not a number"),
        "{}",
        whole.spelled(&Flags)
    );
    assert_eq!(
        streamed(&text, vec![3, 5], &cfg).unwrap_err(),
        whole.spelled(&Flags)
    );
}

#[test]
fn a_file_without_line_ends_is_refused_not_read_whole() {
    let text = format!("angle_deg,average,amplitude{}", ",0".repeat(40 << 20));
    let e = streamed(&text, vec![1 << 20], &ReadConfig::default()).unwrap_err();
    assert!(e.starts_with("f.csv:1: a line longer than 64 MiB"), "{e}");
}

/// Cells a logger or a person may write, valid or not.
fn cell() -> impl Strategy<Value = String> {
    prop_oneof![
        "[+-]?[0-9]{0,20}(\\.[0-9]{0,20})?",
        "[+-]?[0-9]{1,5}\\.?[0-9]{0,5}([eE][+-]?[0-9]{1,3})?",
        "[0-9.eE+-]{0,8}",
        any::<f64>().prop_map(|v| v.to_string()),
        (any::<f64>(), 0usize..18).prop_map(|(v, p)| format!("{v:.p$}")),
        Just("inf".to_owned()),
        Just("-NaN".to_owned()),
        Just(".5".to_owned()),
        Just("5.".to_owned()),
        Just("-0".to_owned()),
    ]
}

proptest! {
    #[test]
    fn the_number_parser_is_the_standard_library_s(c in cell()) {
        match (input::parse_number(&c), c.parse::<f64>()) {
            (Ok(a), Ok(b)) => prop_assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{c}: {a} vs {b}"),
            (Err(_), Err(_)) => {}
            (a, b) => prop_assert!(false, "{c}: {a:?} vs {b:?}"),
        }
    }
}

/// The decimal of `m` with `k` digits after the point (padded with zeros in front).
fn with_point(m: u64, k: usize) -> String {
    let digits = format!("{m:0>width$}", width = k + 1);
    let (whole, fraction) = digits.split_at(digits.len() - k);
    if k == 0 {
        whole.to_owned()
    } else {
        format!("{whole}.{fraction}")
    }
}

/// A cell of a time series row: mostly what a logger writes, sometimes not.
fn series_cell(plain: &'static [&'static str]) -> impl Strategy<Value = String> {
    prop_oneof![
        8 => proptest::sample::select(plain).prop_map(str::to_owned),
        2 => (any::<u64>(), 0usize..23).prop_map(|(m, k)| with_point(m, k)),
        1 => proptest::sample::select(&["1e-3", "", "nan", "inf", "x", "-0", ".5", "5.", "+2"][..])
            .prop_map(str::to_owned),
    ]
}

/// A record of a time series: its id, angle and rate cells (which its rows repeat, now and
/// then in another spelling or wrongly) and its rows' time, output and roll cells.
fn block() -> impl Strategy<Value = Vec<[String; 6]>> {
    let repeated = (
        series_cell(&["0", "1", "2", "r"]),
        series_cell(&["30", "30.0", "60"]),
        series_cell(&["2", "2.0", "5"]),
    );
    let sample = (
        series_cell(&[
            "0.001",
            "0.0020000000000000001",
            "12",
            "0.30000000000000004",
        ]),
        series_cell(&["98", "99.5", "-3"]),
        series_cell(&["285.16949702575306", "1.5", "359.99"]),
        // Now and then a row that spells the record's cells otherwise.
        proptest::option::weighted(0.1, (0usize..3, series_cell(&["1", "30", "2"]))),
    );
    (repeated, proptest::collection::vec(sample, 1..15)).prop_map(|((id, angle, spin), rows)| {
        rows.into_iter()
            .map(|(t, y, roll, other)| {
                let mut r = [id.clone(), angle.clone(), t, y, spin.clone(), roll];
                if let Some((i, cell)) = other {
                    r[[0, 1, 4][i]] = cell;
                }
                r
            })
            .collect()
    })
}

/// A time series of up to four records.
fn series_text() -> impl Strategy<Value = String> {
    proptest::collection::vec(block(), 1..5).prop_map(|blocks| {
        let mut t = String::from("record,angle_deg,t_s,output,spin_hz,roll_deg\n");
        for row in blocks.concat() {
            t.push_str(&row.join(","));
            t.push('\n');
        }
        t
    })
}

proptest! {
    #[test]
    fn a_decimal_of_up_to_19_digits_is_the_standard_library_s(m in (1u64 << 53)..10_000_000_000_000_000_000, k in 0usize..23) {
        let c = with_point(m, k);
        let ours = input::parse_number(&c).map(f64::to_bits);
        prop_assert_eq!(ours, c.parse::<f64>().map(f64::to_bits), "{}", c);
    }

    /// Rows read in one pass over their bytes (plain cells) read as the same rows with
    /// every cell padded with spaces, which only the general path reads: the same records,
    /// or the same error.
    #[test]
    fn a_row_read_in_one_pass_reads_as_its_trimmed_fields(text in series_text()) {
        let padded: String = text
            .lines()
            .map(|l| format!(" {} \n", l.replace(',', " , ")))
            .collect();
        let cfg = ReadConfig::default();
        prop_assert_eq!(streamed(&text, vec![1 << 16], &cfg), streamed(&padded, vec![1 << 16], &cfg));
    }
}

/// A run sheet's record file: `t_s,output,roll_deg` rows, mostly plain.
fn record_file_text() -> impl Strategy<Value = String> {
    let row = (
        series_cell(&["0.001", "0.0020000000000000001", "12"]),
        series_cell(&["98", "99.5", "-3"]),
        series_cell(&["285.16949702575306", "1.5"]),
    );
    proptest::collection::vec(row, 1..30).prop_map(|rows| {
        let mut t = String::from("t_s,output,roll_deg\n");
        for (a, b, c) in rows {
            t.push_str(&format!("{a},{b},{c}\n"));
        }
        t
    })
}

fn record_file(text: &str) -> Result<SeriesRecord, String> {
    let row = input::ManifestRow {
        line: 2,
        name: "r.csv".into(),
        path: "r.csv".into(),
        angle_deg: 30.0,
        spin_hz: 2.0,
    };
    input::read_record_file(&mut text.as_bytes(), &ReadConfig::default(), &row, 0)
        .map_err(|e| e.spelled(&Flags))
}

proptest! {
    /// A run sheet's record file reads alike on both paths, as a time series does.
    #[test]
    fn a_record_file_row_read_in_one_pass_reads_as_its_trimmed_fields(text in record_file_text()) {
        let padded: String = text
            .lines()
            .map(|l| format!(" {} \n", l.replace(',', " , ")))
            .collect();
        prop_assert_eq!(record_file(&text), record_file(&padded));
    }
}
