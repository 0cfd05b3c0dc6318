//! The properties of the fuzz targets `lab_parse` and `manifest_parse` (fuzz/), as
//! proptest tests that `cargo test` runs: the lab-file reader with any reading
//! configuration and the run-sheet parser never panic, and an `Ok` result holds only
//! finite numbers.

use std::path::Path;

use magsonde_study::input::{self, ColumnMap, Data, ReadConfig, SeriesRecord, TimeUnit};
use magsonde_study::options::Flags;
use proptest::prelude::*;

/// Cells that look like numbers, including the ones that must be refused.
fn cell() -> impl Strategy<Value = String> {
    prop_oneof![
        40 => (-1e6f64..1e6).prop_map(|v| v.to_string()),
        40 => (0u32..400).prop_map(|v| v.to_string()),
        1 => Just("nan".to_owned()),
        1 => Just("NaN".to_owned()),
        1 => Just("inf".to_owned()),
        1 => Just("-inf".to_owned()),
        1 => Just("1e309".to_owned()),
        1 => Just("-0".to_owned()),
        1 => Just(String::new()),
        1 => Just("r1".to_owned()),
        1 => "[a-z0-9.e+-]{0,6}",
    ]
}

/// Mostly valid numbers, now and then one of [`cell`]'s bad cells.
fn mostly_number() -> impl Strategy<Value = String> {
    prop_oneof![
        30 => (-1e3f64..1e3).prop_map(|v| v.to_string()),
        1 => cell(),
    ]
}

fn header() -> impl Strategy<Value = Vec<&'static str>> {
    prop_oneof![
        Just(vec![
            "record",
            "angle_deg",
            "spin_hz",
            "t_s",
            "output",
            "roll_deg"
        ]),
        Just(vec!["record", "angle_deg", "t_ms", "adc", "roll_rad"]),
        Just(vec!["record", "angle_deg", "t_us", "output"]),
        Just(vec!["angle_deg", "average", "amplitude"]),
        Just(vec!["t_ms", "adc", "roll_deg"]),
        Just(vec!["t_s", "output"]),
        Just(vec!["file", "angle_deg", "spin_hz"]),
    ]
}

fn config() -> impl Strategy<Value = ReadConfig> {
    let delim = prop_oneof![
        Just(None),
        Just(Some(b',')),
        Just(Some(b';')),
        Just(Some(b'\t'))
    ];
    let unit = prop_oneof![
        Just(None),
        Just(Some(TimeUnit::S)),
        Just(Some(TimeUnit::Ms)),
        Just(Some(TimeUnit::Us))
    ];
    let cols = prop_oneof![
        6 => Just(String::new()),
        1 => Just("output=adc".to_owned()),
        1 => Just("output=adc,t_s=t_ms".to_owned()),
        1 => Just("t_s=t_us".to_owned()),
        1 => "[a-z_=,]{0,16}",
    ];
    (delim, unit, cols).prop_map(|(delimiter, time_unit, c)| ReadConfig {
        delimiter,
        time_unit,
        columns: c.parse::<ColumnMap>().unwrap_or_default(),
        angle_unit: None,
    })
}

/// A CSV text: optional comment lines, a header, rows of cells (ragged at times).
fn sheet(delim: char) -> impl Strategy<Value = String> {
    header()
        .prop_flat_map(|h| {
            let n = h.len();
            let width = prop_oneof![9 => Just(n), 1 => 1..8usize];
            let row = width.prop_flat_map(|w| proptest::collection::vec(cell(), w));
            (
                Just(h),
                proptest::collection::vec(row, 0..30),
                any::<bool>(),
            )
        })
        .prop_map(move |(h, rows, comment)| {
            let d = delim.to_string();
            let mut s = String::new();
            if comment {
                s.push_str("# lab logger\n");
            }
            s.push_str(&h.join(&d));
            s.push('\n');
            for (i, r) in rows.iter().enumerate() {
                if comment && i % 7 == 3 {
                    s.push_str("# pause\n\n");
                }
                s.push_str(&r.join(&d));
                s.push('\n');
            }
            s
        })
}

/// A time series that is mostly well formed: records in blocks with one angle and rate
/// each; the time, output and roll cells are drawn from [`cell`], so that some files are
/// accepted and some refused.
fn series_text(delim: char) -> impl Strategy<Value = String> {
    let record = (
        prop_oneof![
            Just("0".to_owned()),
            Just("1".to_owned()),
            Just("r7".to_owned())
        ],
        -400.0f64..400.0,
        prop_oneof![
            Just("10".to_owned()),
            Just("2.5".to_owned()),
            mostly_number()
        ],
        proptest::collection::vec((mostly_number(), mostly_number(), mostly_number()), 0..12),
    );
    (proptest::collection::vec(record, 1..4), any::<bool>()).prop_map(move |(recs, ms)| {
        let d = delim.to_string();
        let t = if ms { "t_ms" } else { "t_s" };
        let mut s = ["record", "angle_deg", "spin_hz", t, "output", "roll_deg"].join(&d);
        s.push('\n');
        for (k, (id, angle, spin, rows)) in recs.iter().enumerate() {
            for (t, y, roll) in rows {
                let id = format!("{id}{k}");
                s.push_str(
                    &[
                        id,
                        angle.to_string(),
                        spin.clone(),
                        t.clone(),
                        y.clone(),
                        roll.clone(),
                    ]
                    .join(&d),
                );
                s.push('\n');
            }
        }
        s
    })
}

/// A run sheet that is mostly well formed: `file,angle_deg,spin_hz` and rows of a file
/// name and two cells.
fn run_sheet(delim: char) -> impl Strategy<Value = String> {
    proptest::collection::vec((0u8..6, mostly_number(), mostly_number()), 0..6).prop_map(
        move |rows| {
            let d = delim.to_string();
            let mut s = ["file", "angle_deg", "spin_hz"].join(&d);
            s.push('\n');
            for (f, a, r) in rows {
                s.push_str(&[format!("r{f}.csv"), a, r].join(&d));
                s.push('\n');
            }
            s
        },
    )
}

fn assert_finite(records: &[SeriesRecord]) {
    for r in records {
        assert!(r.angle_deg.is_finite());
        assert!(r.spin_hz.is_none_or(f64::is_finite));
        assert!(r.t_s.iter().chain(&r.output).all(|v| v.is_finite()));
        assert_eq!(r.t_s.len(), r.output.len());
        assert_eq!(r.lines.len(), r.output.len());
        if let Some(roll) = &r.roll_rad {
            assert!(roll.iter().all(|v| v.is_finite()));
            assert_eq!(roll.len(), r.output.len());
        }
    }
}

fn delimiter() -> impl Strategy<Value = char> {
    prop_oneof![Just(','), Just(';'), Just('\t')]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn lab_reader_ok_has_only_finite_numbers(
        (text, cfg) in delimiter().prop_flat_map(|d| (prop_oneof![1 => sheet(d), 3 => series_text(d)], config()))
    ) {
        let path = Path::new("lab.csv");
        match input::parse_with(path, &text, &cfg) {
            Ok(Data::Table(rows)) => {
                for r in rows {
                    prop_assert!(r.angle_deg.is_finite() && r.average.is_finite() && r.amplitude.is_finite());
                    prop_assert!(r.amplitude >= 0.0);
                }
            }
            Ok(Data::Series(records)) => {
                assert_finite(&records);
                for r in &records {
                    if let Ok(fs) = input::sample_rate(path, r) {
                        prop_assert!(fs.is_finite() && fs > 0.0, "sample rate {}", fs);
                    }
                }
            }
            Err(e) => prop_assert!(e.spelled(&Flags).starts_with("lab.csv"), "{}", e.spelled(&Flags)),
        }
    }

    #[test]
    fn run_sheet_ok_has_only_finite_numbers(
        (sheet_text, file_text, cfg) in delimiter().prop_flat_map(|d| (prop_oneof![1 => sheet(d), 3 => run_sheet(d)], prop_oneof![1 => sheet(d), 3 => series_text(d)], config()))
    ) {
        let mut asked = 0usize;
        let result = input::parse_manifest(Path::new("lab/runs.csv"), &sheet_text, &cfg, &mut |p: &Path| {
            asked += 1;
            assert!(p.starts_with("lab"), "{}", p.display());
            if asked % 5 == 4 { Err("unreadable".to_owned()) } else { Ok(file_text.clone()) }
        });
        match result {
            Ok(records) => {
                prop_assert_eq!(records.len(), asked);
                assert_finite(&records);
                for r in &records {
                    prop_assert!(r.spin_hz.is_some());
                }
            }
            Err(e) => prop_assert!(e.spelled(&Flags).starts_with("lab/"), "{}", e.spelled(&Flags)),
        }
    }

    #[test]
    fn lab_reader_never_panics_on_any_text(
        text in "\\PC{0,300}",
        cfg in config(),
    ) {
        let _ = input::parse_with(Path::new("any.csv"), &text, &cfg);
        let _ = input::parse_manifest(Path::new("runs.csv"), &text, &cfg, &mut |_| Ok(text.clone()));
    }
}
