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
    assert_eq!(s[0].lines.get(10).map(|l| l + 3), s[0].lines.get(11));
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

/// A line between rows that only the general path reads, and whether it may be padded
/// (its meaning is the same): a comment, blank lines, a quoted cell, or one of `rows`
/// (rows a field too many or too few, or with a `"` or a `\r` after a number).
fn other_line(rows: &'static [&'static str]) -> impl Strategy<Value = (String, bool)> {
    let kept = proptest::sample::select(
        &[
            "# a note",
            "",
            "   ",
            "#0,30,0.1,98,2,1.5",
            "\"0\",30,0.5,98,2,1.5",
        ][..],
    )
    .prop_map(|l| (l.to_owned(), false));
    let padded = proptest::sample::select(rows).prop_map(|l| (l.to_owned(), true));
    prop_oneof![kept, padded]
}

/// Rows of a time series that only the general path reads.
const SERIES_OTHER: &[&str] = &[
    "0,30,0.5,98,2,1.5,9",
    "0,30,0.5,98,2",
    "0,30,0.5,98,2,1.5\"",
    "0,30,0.5,98,2,1.5\rx",
];

/// Rows of a record file that only the general path reads.
const RECORD_OTHER: &[&str] = &[
    "x,0.5,98,1.5,9",
    "x,0.5,98",
    "x,0.5,98,1.5\"",
    "x,0.5,98,1.5\rx",
];

/// The lines of a text, as written and with every row's cells but the first's start
/// padded with spaces (which only the general path reads; other lines as written), each ended by `\n` or `\r\n`,
/// the last one now and then by the end of the file.
fn both_ways(lines: Vec<(String, bool)>, crlf: &[bool], last_ended: bool) -> (String, String) {
    let (mut plain, mut padded) = (String::new(), String::new());
    let n = lines.len();
    for (k, (line, row)) in lines.into_iter().enumerate() {
        let end = if k + 1 == n && !last_ended {
            ""
        } else if crlf[k % crlf.len()] {
            "\r\n"
        } else {
            "\n"
        };
        plain.push_str(&format!("{line}{end}"));
        if row {
            padded.push_str(&format!("{} {end}", line.replace(',', " , ")));
        } else {
            padded.push_str(&format!("{line}{end}"));
        }
    }
    (plain, padded)
}

/// A time series of up to four records, as written and padded ([`both_ways`]), with
/// other lines between its rows now and then.
fn series_text() -> impl Strategy<Value = (String, String)> {
    let blocks = proptest::collection::vec(block(), 1..5);
    let others = proptest::collection::vec(
        proptest::option::weighted(0.05, other_line(SERIES_OTHER)),
        1..40,
    );
    let ends = (
        proptest::collection::vec(any::<bool>(), 1..4),
        any::<bool>(),
    );
    (blocks, others, ends).prop_map(|(blocks, others, (crlf, last_ended))| {
        let mut lines = vec![(
            "record,angle_deg,t_s,output,spin_hz,roll_deg".to_owned(),
            false,
        )];
        for (k, row) in blocks.concat().into_iter().enumerate() {
            lines.push((row.join(","), true));
            if let Some(other) = &others[k % others.len()] {
                lines.push(other.clone());
            }
        }
        both_ways(lines, &crlf, last_ended)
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
    fn a_row_read_in_one_pass_reads_as_its_trimmed_fields(
        (text, padded) in series_text(),
        sizes in proptest::collection::vec(1usize..200, 1..4),
    ) {
        let cfg = ReadConfig::default();
        prop_assert_eq!(streamed(&text, sizes, &cfg), streamed(&padded, vec![1 << 16], &cfg));
    }
}

/// A run sheet's record file: `note,t_s,output,roll_deg` rows, mostly plain, as written and
/// padded ([`both_ways`]); the `note` column is not read, and a row whose note starts with
/// `#` is a comment.
fn record_file_text() -> impl Strategy<Value = (String, String)> {
    let row = (
        series_cell(&["0.001", "0.0020000000000000001", "12"]),
        series_cell(&["98", "99.5", "-3"]),
        series_cell(&["285.16949702575306", "1.5"]),
        proptest::sample::select(&["", "ok", "a b", "#", "# x"][..]),
        proptest::option::weighted(0.05, other_line(RECORD_OTHER)),
    );
    let ends = (
        proptest::collection::vec(any::<bool>(), 1..4),
        any::<bool>(),
    );
    (proptest::collection::vec(row, 1..30), ends).prop_map(|(rows, (crlf, last_ended))| {
        let mut lines = vec![("note,t_s,output,roll_deg".to_owned(), false)];
        for (a, b, c, note, other) in rows {
            lines.push((format!("{note},{a},{b},{c}"), true));
            lines.extend(other);
        }
        both_ways(lines, &crlf, last_ended)
    })
}

fn record_file(text: &str) -> Result<SeriesRecord, String> {
    record_file_into(text, "r.csv", None)
}

/// [`record_file`] of file `name`, read into the buffers of `spare`.
fn record_file_into(
    text: &str,
    name: &str,
    spare: Option<SeriesRecord>,
) -> Result<SeriesRecord, String> {
    let row = input::ManifestRow {
        line: 2,
        name: name.into(),
        path: name.into(),
        angle_deg: 30.0,
        spin_hz: 2.0,
    };
    input::read_record_file(
        &mut text.as_bytes(),
        &ReadConfig::default(),
        (&row, 0),
        spare,
    )
    .map_err(|e| e.spelled(&Flags))
}

#[test]
fn a_record_file_read_into_an_earlier_record_reads_as_if_read_alone() {
    let files = [
        "t_s,output,roll_deg\n0,1,0\n0.1,2,36\n0.2,3,72\n0.3,4,108\n0.4,5,144\n",
        "# no roll\n\nt_ms,output\n0,7\n100,8\n",
        "output,t_s,roll_rad\r\n1,0.0,0.5\r\n2,0.5,1.0\r\n3,1.0,1.5\r\n",
    ];
    for (i, a) in files.iter().enumerate() {
        for (j, b) in files.iter().enumerate() {
            let (a_name, b_name) = (format!("{i}.csv"), format!("{j}.csv"));
            let earlier = record_file_into(a, &a_name, None).unwrap();
            let alone = record_file_into(b, &b_name, None).unwrap();
            let reused = record_file_into(b, &b_name, Some(earlier));
            assert_eq!(reused, Ok(alone), "{a:?} then {b:?}");
        }
    }
}

proptest! {
    /// A run sheet's record file reads alike on both paths, as a time series does.
    #[test]
    fn a_record_file_row_read_in_one_pass_reads_as_its_trimmed_fields(
        (text, padded) in record_file_text(),
    ) {
        prop_assert_eq!(record_file(&text), record_file(&padded));
    }
}

/// Decimals exactly halfway between two doubles, `(2C+1)·2ˢ·5ᵏ / 10ᵏ` (ties, both ways to
/// even; at a power of two too) and one unit beside them, with 17–19 digits: the standard
/// library's value, bit for bit.
#[test]
fn a_decimal_halfway_between_two_doubles_is_the_standard_library_s() {
    let mut checked = 0;
    for k in 0..=4u32 {
        for c in [
            1u64 << 52,
            (1 << 52) + 1,
            (1 << 52) + 2,
            (1 << 53) - 1,
            6_004_799_503_160_661,
        ] {
            for s in 0..8 {
                let Some(m) = (2 * c + 1)
                    .checked_mul(5u64.pow(k))
                    .and_then(|m| m.checked_mul(1 << s))
                else {
                    continue;
                };
                for m in [m - 1, m, m + 1] {
                    let cell = with_point(m, k as usize);
                    let ours = input::parse_number(&cell).map(f64::to_bits);
                    assert_eq!(ours, cell.parse::<f64>().map(f64::to_bits), "{cell}");
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 200, "{checked}");
}

/// Decimals of 17–19 digits at and around the midpoints between two doubles (above each
/// double and, at a power of two, below it), for every count of fraction digits up to 22,
/// and with the integers two units either side: the standard library's value, bit for bit.
/// These are the decimals whose rounding the product with a truncated power of five could
/// get wrong.
#[test]
fn a_decimal_near_a_midpoint_is_the_standard_library_s() {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut checked = 0;
    for k in 0..=22usize {
        let ten_k = 10u128.pow(u32::try_from(k).unwrap());
        for _ in 0..600 {
            let m0 = (1u64 << 53) + next() % (10_000_000_000_000_000_000 - (1 << 53));
            let d: f64 = with_point(m0, k).parse().unwrap();
            let bits = d.to_bits();
            let c = u128::from((bits & ((1 << 52) - 1)) | (1 << 52));
            let e = i32::try_from(bits >> 52).unwrap() - 1075;
            // Midpoints as n·2ᶠ: above d, and below it.
            let below = if c == 1 << 52 {
                (4 * c - 1, e - 2)
            } else {
                (2 * c - 1, e - 1)
            };
            for (n, f) in [(2 * c + 1, e - 1), below] {
                // n·2ᶠ·10ᵏ, rounded down to an integer (n < 2⁵⁵ and 10ᵏ < 2⁷⁴).
                let scaled = n * ten_k;
                let m = if f >= 0 {
                    scaled
                        .checked_shl(f.unsigned_abs())
                        .filter(|v| v >> f >= scaled)
                } else {
                    Some(scaled >> f.unsigned_abs())
                };
                let Some(m) = m.and_then(|m| u64::try_from(m).ok()) else {
                    continue;
                };
                for m in m.saturating_sub(2)..=m.saturating_add(2) {
                    let cell = with_point(m, k);
                    let ours = input::parse_number(&cell).map(f64::to_bits);
                    assert_eq!(ours, cell.parse::<f64>().map(f64::to_bits), "{cell}");
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 100_000, "{checked}");
}

proptest! {
    /// A record's sample lines, kept as runs, give back every line pushed, in order.
    #[test]
    fn sample_lines_give_back_every_line(gaps in proptest::collection::vec(0u64..3, 0..60)) {
        let mut line = 2;
        let pushed: Vec<u64> = gaps.iter().map(|g| { line += 1 + g; line }).collect();
        let kept: input::SampleLines = pushed.iter().copied().collect();
        prop_assert_eq!(kept.len(), pushed.len());
        prop_assert_eq!(kept.iter().collect::<Vec<_>>(), pushed.clone());
        prop_assert_eq!(kept.get(pushed.len()), None);
        let mut again = kept.clone();
        again.clear();
        prop_assert!(again.is_empty());
        pushed.iter().for_each(|&l| again.push(l));
        prop_assert_eq!(again, kept);
    }
}

/// The offset `find_record_start` gives of `rows` after the header `head`, read from the
/// start of `rows` (whose first line it skips as if cut).
fn record_start(head: &str, rows: &str) -> Option<u64> {
    let text = format!("{head}\n");
    let h = input::read_head(
        Path::new("f.csv"),
        &mut text.as_bytes(),
        &ReadConfig::default(),
    )
    .unwrap()
    .unwrap();
    input::find_record_start(&mut rows.as_bytes(), &h).unwrap()
}

#[test]
fn a_record_starts_where_the_id_changes_however_the_cell_is_written() {
    let head = "t_s,record,angle_deg,output";
    // The cut line, then record 1 written four ways, then record 2.
    let rows = "1,0,5\n0.0,1,0,5\n0.1, 1 ,0,5\n0.2,1.0,0,5\n0.3,1,0,5\n0.0,2,0,5\n0.1,2,0,5\n";
    let at = record_start(head, rows).unwrap();
    assert_eq!(
        &rows[usize::try_from(at).unwrap()..],
        "0.0,2,0,5\n0.1,2,0,5\n"
    );
    // An id in the last column, and no second record: none.
    assert_eq!(
        record_start("t_s,angle_deg,output,record", "5,a\n0.0,0,5,a\n0.1,0,5,a\n"),
        None
    );
    // A quoted row is not split plainly: none, as before the fast comparison.
    for quoted in ["0.1,\"1\",0,5", "0.1,1,\"0\",5"] {
        let rows = format!("x\n0.0,1,0,5\n{quoted}\n0.2,2,0,5\n");
        assert_eq!(record_start(head, &rows), None, "{rows}");
    }
}

/// Rows `t_s,record,angle_deg,output` of records `ids` in turn, `rows` rows each, the
/// record cell spelled `k`, ` k ` or `k.0` from `spell`; now and then a comment or blank
/// line (from `notes`) and CRLF (from `crlf`).
fn searched_rows(records: &[(u64, usize)], spell: &[u8], notes: &[u8], crlf: bool) -> String {
    let end = if crlf { "\r\n" } else { "\n" };
    let mut out = String::new();
    let mut k = 0;
    for &(id, rows) in records {
        for r in 0..rows {
            let cell = match spell[k % spell.len()] % 3 {
                0 => id.to_string(),
                1 => format!(" {id} "),
                _ => format!("{id}.0"),
            };
            out.push_str(&format!("{r}.5,{cell},0,{}{end}", r % 7));
            match notes[k % notes.len()] {
                0 => out.push_str(&format!("# note{end}")),
                1 => out.push_str(end),
                _ => {}
            }
            k += 1;
        }
    }
    out
}

/// The record id of the first data row from `at` on in `rows` (a cut may fall on a
/// comment or blank line before it) and of the data row before it.
fn ids_around(rows: &str, at: usize) -> (Option<u64>, Option<u64>) {
    let id = |line: &str| -> Option<u64> {
        let line = line.trim_end_matches('\r');
        if line.is_empty() || line.starts_with('#') {
            return None;
        }
        line.split(',')
            .nth(1)?
            .trim()
            .parse::<f64>()
            .ok()
            .map(|v| v as u64)
    };
    let here = rows[at..].lines().find_map(id);
    let before = rows[..at].lines().rev().find_map(id);
    (here, before)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Where records lie in blocks, the search finds the record start the plain scan
    /// finds from the same offset; in any order, a row whose record differs from the row
    /// before it.
    #[test]
    fn a_record_start_searched_for_is_the_one_scanned_for(
        lens in prop::collection::vec(prop_oneof![1usize..20, 500usize..6000], 1..12),
        repeat in any::<bool>(),
        spell in prop::collection::vec(any::<u8>(), 1..40),
        notes in prop::collection::vec(prop_oneof![30 => Just(9u8), 1 => Just(0u8), 1 => Just(1u8)], 1..200),
        crlf in any::<bool>(),
        at in any::<prop::sample::Index>(),
    ) {
        let mut records: Vec<(u64, usize)> =
            lens.iter().enumerate().map(|(i, &n)| (i as u64, n)).collect();
        if repeat && records.len() > 2 {
            // Record 0 again after others: not in blocks.
            records.push((0, lens[0]));
        }
        let rows = searched_rows(&records, &spell, &notes, crlf);
        let head = "t_s,record,angle_deg,output\n";
        let h = input::read_head(Path::new("f.csv"), &mut head.as_bytes(), &ReadConfig::default())
            .unwrap()
            .unwrap();
        let at = at.index(rows.len());
        let scanned = input::find_record_start(&mut &rows.as_bytes()[at..], &h)
            .unwrap()
            .map(|r| at as u64 + r);
        let mut src = std::io::Cursor::new(rows.as_bytes());
        let searched =
            input::find_record_start_from(&mut src, (at as u64, rows.len() as u64), &h).unwrap();
        if !(repeat && records.len() > 3) {
            prop_assert_eq!(searched, scanned);
        } else if let Some(s) = searched {
            let s = usize::try_from(s).unwrap();
            prop_assert!(s > at && rows.as_bytes()[s - 1] == b'\n');
            let (here, before) = ids_around(&rows, s);
            prop_assert!(here.is_some() && here != before, "{:?} {:?} at {}", here, before, s);
            prop_assert!(scanned.is_some_and(|c| c <= s as u64));
        }
    }
}
