//! The streaming reader: a file read in pieces of any size reads as its text in memory,
//! lines longer than the reader's buffer included, and the number parser agrees with the
//! standard library's on every cell.

use std::io::Read;
use std::path::Path;

use magsonde_study::input::{self, Contents, Data, ReadConfig, SeriesRecord};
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
        Err(e) => Err(e.message),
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
        whole.message.contains("`0.05x0` is not a number"),
        "{}",
        whole.message
    );
    assert_eq!(
        streamed(&text, vec![3, 5], &cfg).unwrap_err(),
        whole.message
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
