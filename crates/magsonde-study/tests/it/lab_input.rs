//! Lab files: comments, delimiters, column renames, time units, string ids, roll
//! references, run sheets, and the line of a non-uniform sample.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use magsonde_study::input::*;
use magsonde_study::options::Flags;

fn series(text: &str, cfg: &ReadConfig) -> Result<Vec<SeriesRecord>, InputError> {
    match parse_with(Path::new("lab.csv"), text, cfg)? {
        Data::Series(s) => Ok(s),
        Data::Table(_) => panic!("a time series"),
    }
}

fn uniform(n: usize) -> String {
    let mut s = String::new();
    for k in 0..n {
        s.push_str(&format!("0,10,5,{},{}\n", k as f64 * 0.01, 100 + k));
    }
    s
}

#[test]
fn comment_lines_are_skipped_and_lines_still_count() {
    let text = format!(
        "# logger v2\n# operator: x\nrecord,angle_deg,spin_hz,t_s,output\n{}",
        uniform(5)
    );
    let s = series(&text, &ReadConfig::default()).unwrap();
    assert_eq!(s[0].output.len(), 5);
    assert_eq!(s[0].first_line, 4);
    assert_eq!(s[0].lines.iter().collect::<Vec<_>>(), vec![4, 5, 6, 7, 8]);
}

#[test]
fn a_dropped_sample_is_reported_at_its_own_line() {
    // Sample at t = 0.03 is missing: the step 0.02 → 0.04 is on the line of t = 0.04.
    let text = "record,angle_deg,spin_hz,t_s,output\n0,0,5,0,1\n0,0,5,0.01,2\n0,0,5,0.02,3\n0,0,5,0.04,4\n0,0,5,0.05,5\n0,0,5,0.06,6\n0,0,5,0.07,7\n";
    let s = series(text, &ReadConfig::default()).unwrap();
    let e = sample_rate(Path::new("lab.csv"), &s[0]).unwrap_err();
    assert!(
        e.spelled(&Flags)
            .starts_with("lab.csv:5: record 0: t_s steps by 0.0200 s at sample 3"),
        "{}",
        e.spelled(&Flags)
    );
    // A duplicated sample, after a comment line.
    let text = "record,angle_deg,spin_hz,t_s,output\n0,0,5,0,1\n# pause\n0,0,5,0.01,2\n0,0,5,0.01,2\n0,0,5,0.02,3\n0,0,5,0.03,3\n";
    let s = series(text, &ReadConfig::default()).unwrap();
    let e = sample_rate(Path::new("lab.csv"), &s[0]).unwrap_err();
    assert!(
        e.spelled(&Flags).starts_with("lab.csv:5:"),
        "{}",
        e.spelled(&Flags)
    );
}

#[test]
fn delimiters_are_detected_or_given() {
    assert_eq!(detect_delimiter("# x,y\na;b;c\n"), b';');
    assert_eq!(detect_delimiter("a\tb\tc\n"), b'\t');
    assert_eq!(detect_delimiter("a,b,c\n"), b',');
    let semi = format!(
        "record;angle_deg;spin_hz;t_s;output\n{}",
        uniform(4).replace(',', ";")
    );
    assert_eq!(
        series(&semi, &ReadConfig::default()).unwrap()[0]
            .output
            .len(),
        4
    );
    let tab = format!(
        "record\tangle_deg\tspin_hz\tt_s\toutput\n{}",
        uniform(4).replace(',', "\t")
    );
    assert_eq!(
        series(&tab, &ReadConfig::default()).unwrap()[0]
            .output
            .len(),
        4
    );
    // Given explicitly, a wrong delimiter reads one column and names what is missing.
    let cfg = ReadConfig {
        delimiter: Some(b','),
        ..ReadConfig::default()
    };
    let e = series(&semi, &cfg).unwrap_err();
    assert!(
        e.spelled(&Flags).contains("missing column"),
        "{}",
        e.spelled(&Flags)
    );
    // A ragged row names the delimiter.
    let ragged = "record;angle_deg;spin_hz;t_s;output\n0;0;5;0\n";
    let e = series(ragged, &ReadConfig::default()).unwrap_err();
    assert!(
        e.spelled(&Flags).contains("lab.csv:2:")
            && e.spelled(&Flags).contains("semicolon-separated"),
        "{}",
        e.spelled(&Flags)
    );
}

#[test]
fn columns_are_renamed_and_times_scaled() {
    let text = "run,theta,spin_hz,t_ms,adc\nA,10,5,0,1\nA,10,5,10,2\nA,10,5,20,3\nB,20,5,0,4\nB,20,5,10,5\n";
    let cfg = ReadConfig {
        columns: "record=run,angle_deg=theta,output=adc".parse().unwrap(),
        ..ReadConfig::default()
    };
    let s = series(text, &cfg).unwrap();
    assert_eq!(s.len(), 2);
    assert_eq!((s[0].id.as_str(), s[1].id.as_str()), ("A", "B"));
    assert_eq!((s[0].record, s[1].record), (0, 1));
    assert_eq!(s[0].t_s, vec![0.0, 0.01, 0.02]);
    assert!((sample_rate(Path::new("lab.csv"), &s[0]).unwrap() - 100.0).abs() < 1e-9);
    // --time-unit us with a t_s column renamed from `time`.
    let text = "record,angle_deg,spin_hz,time,output\n0,0,5,0,1\n0,0,5,1000,2\n";
    let cfg = ReadConfig {
        columns: "t_s=time".parse().unwrap(),
        time_unit: Some("us".parse().unwrap()),
        ..ReadConfig::default()
    };
    assert_eq!(series(text, &cfg).unwrap()[0].t_s, vec![0.0, 1e-3]);
    // Errors: an unknown target, a missing source, a bad unit, an empty id.
    let e = "outptu=adc".parse::<ColumnMap>().unwrap_err();
    assert!(
        e.spelled(&Flags).contains("`outptu` is not a column"),
        "{}",
        e.spelled(&Flags)
    );
    let cfg = ReadConfig {
        columns: "output=volts".parse().unwrap(),
        ..ReadConfig::default()
    };
    let e = series("record,angle_deg,t_s,adc\n0,0,0,1\n", &cfg).unwrap_err();
    assert!(
        e.spelled(&Flags)
            .starts_with("lab.csv:1: column mapping output=volts: the file has no column `volts`"),
        "{}",
        e.spelled(&Flags)
    );
    assert!("hours".parse::<TimeUnit>().is_err());
    let e = series(
        "record,angle_deg,t_s,output\n,0,0,1\n",
        &ReadConfig::default(),
    )
    .unwrap_err();
    assert!(
        e.spelled(&Flags).contains("lab.csv:2:")
            && e.spelled(&Flags).contains("record id is empty"),
        "{}",
        e.spelled(&Flags)
    );
}

#[test]
fn roll_reference_is_read_in_radians() {
    let text = "record,angle_deg,spin_hz,t_s,output,roll_deg\n0,0,5,0,1,90\n0,0,5,0.01,2,108\n";
    let s = series(text, &ReadConfig::default()).unwrap();
    let r = s[0].roll_rad.as_ref().unwrap();
    assert!((r[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    let both = "record,angle_deg,t_s,output,roll_deg,roll_rad\n0,0,0,1,90,1\n";
    let e = series(both, &ReadConfig::default()).unwrap_err();
    assert!(
        e.spelled(&Flags).contains("both `roll_deg` and `roll_rad`"),
        "{}",
        e.spelled(&Flags)
    );
}

fn manifest(sheet: &str, files: &[(&str, &str)]) -> Result<Vec<SeriesRecord>, InputError> {
    let map: BTreeMap<PathBuf, String> = files
        .iter()
        .map(|(n, t)| (Path::new("lab").join(n), t.to_string()))
        .collect();
    let cfg = ReadConfig {
        columns: "output=adc".parse().unwrap(),
        ..ReadConfig::default()
    };
    parse_manifest(Path::new("lab/runs.csv"), sheet, &cfg, &mut |p| {
        map.get(p).cloned().ok_or_else(|| "no such file".to_owned())
    })
}

#[test]
fn run_sheets_read_one_file_per_record() {
    let a = "# rec a\nt_ms;adc;roll_deg\n0;1;0\n10;2;18\n20;3;36\n";
    let s = manifest(
        "file,angle_deg,spin_hz\na.csv,30,5\nb.csv,60,5.01\n",
        &[("a.csv", a), ("b.csv", a)],
    )
    .unwrap();
    assert_eq!(s.len(), 2);
    assert_eq!(
        (s[1].id.as_str(), s[1].record, s[1].angle_deg, s[1].spin_hz),
        ("b.csv", 1, 60.0, Some(5.01))
    );
    assert_eq!(s[0].t_s, vec![0.0, 0.01, 0.02]);
    assert_eq!(s[0].first_line, 3);
    assert_eq!(s[0].file, Path::new("lab").join("a.csv"));
    // Errors name the manifest's line, or the data file's.
    let e = manifest(
        "file,angle_deg,spin_hz\na.csv,30,5\nc.csv,60,5\n",
        &[("a.csv", a)],
    )
    .unwrap_err();
    assert!(
        e.spelled(&Flags)
            .starts_with("lab/runs.csv:3: cannot read `lab/c.csv`: no such file"),
        "{}",
        e.spelled(&Flags)
    );
    let e = manifest("file,angle_deg\na.csv,30\n", &[("a.csv", a)]).unwrap_err();
    assert!(
        e.spelled(&Flags)
            .starts_with("lab/runs.csv:1: missing column `spin_hz`"),
        "{}",
        e.spelled(&Flags)
    );
    let e = manifest(
        "file,angle_deg,spin_hz\na.csv,30,5\na.csv,60,5\n",
        &[("a.csv", a)],
    )
    .unwrap_err();
    assert!(
        e.spelled(&Flags).contains("listed twice"),
        "{}",
        e.spelled(&Flags)
    );
    let e = manifest("file,angle_deg,spin_hz\na.csv,x,5\n", &[("a.csv", a)]).unwrap_err();
    assert!(
        e.spelled(&Flags)
            .starts_with("lab/runs.csv:2: column `angle_deg`"),
        "{}",
        e.spelled(&Flags)
    );
    let bad = "t_ms;adc\n0;1\n10;oops\n";
    let e = manifest("file,angle_deg,spin_hz\na.csv,30,5\n", &[("a.csv", bad)]).unwrap_err();
    assert!(
        e.spelled(&Flags)
            .starts_with("lab/a.csv:3: column `output`"),
        "{}",
        e.spelled(&Flags)
    );
    let e = manifest(
        "file,angle_deg,spin_hz\na.csv,30,5\n",
        &[("a.csv", "time;adc\n0;1\n")],
    )
    .unwrap_err();
    assert!(
        e.spelled(&Flags)
            .contains("lab/a.csv:1: missing column `t_s`"),
        "{}",
        e.spelled(&Flags)
    );
    assert!(
        manifest("", &[])
            .unwrap_err()
            .spelled(&Flags)
            .contains("manifest is empty")
    );
}

#[test]
fn default_reading_keeps_the_existing_messages() {
    // The forms tests/it/bad_inputs.rs checks through the CLI.
    let e = parse(
        Path::new("t.csv"),
        "record,angle_deg,t_s,output\n0.5,0,0,1\n",
    )
    .unwrap_err();
    assert_eq!(
        e.spelled(&Flags),
        "t.csv:2: column `record`: expected a record number 0, 1, 2, …, got 0.5"
    );
    let e = parse(Path::new("t.csv"), "angle_deg,average\n0,1\n").unwrap_err();
    assert!(
        e.spelled(&Flags)
            .starts_with("t.csv:1: missing column `amplitude`; expected a reduced table")
    );
    let e = parse(Path::new("t.csv"), "angle_deg,average,amplitude\n0,1\n").unwrap_err();
    assert_eq!(
        e.spelled(&Flags),
        "t.csv:2: this row has 2 fields but the header has 3; expected every row to have 3 comma-separated fields"
    );
}

#[test]
fn comment_lines_between_rows_still_count() {
    let text = "record,angle_deg,spin_hz,t_s,output\n0,0,5,0,1\n# pause\n0,0,5,0.01,2\n\n# resumed\n0,0,5,0.02,3\n";
    let s = series(text, &ReadConfig::default()).unwrap();
    assert_eq!(s[0].lines.iter().collect::<Vec<_>>(), vec![2, 4, 7]);
}

#[test]
fn header_errors_name_the_header_line_below_comments() {
    let text = "# logger v2\n# operator: x\n\nrecord,angle_deg,spin_hz,t_s,volts\n0,0,5,0,1\n";
    let e = series(text, &ReadConfig::default()).unwrap_err();
    assert!(
        e.spelled(&Flags).contains(":4: missing column `output`"),
        "{}",
        e.spelled(&Flags)
    );
    let cfg = ReadConfig {
        columns: "output=adc".parse().unwrap(),
        ..ReadConfig::default()
    };
    let e = series(text, &cfg).unwrap_err();
    assert!(
        e.spelled(&Flags).contains(":4: column mapping output=adc"),
        "{}",
        e.spelled(&Flags)
    );
}

#[test]
fn message_numbers_are_rounded_to_three_digits() {
    use magsonde_study::input::rounded;
    assert_eq!(rounded(0.0010199999999999999), "0.00102");
    assert_eq!(rounded(2.0), "2.00");
    assert_eq!(rounded(1000.4), "1000");
    assert_eq!(rounded(-12.345), "-12.3");
    assert_eq!(rounded(3.55e-7), "3.55e-7");
    assert_eq!(rounded(0.0), "0");
    assert_eq!(rounded(0.009999999), "0.0100");
    assert_eq!(rounded(99.96), "100");
}

/// A one-record time series `84 + 20 sin(2π f t)` sampled at `fs` for `n` samples, with a
/// spin_hz column saying `stated`.
fn one_record(f: f64, stated: f64, fs: f64, n: usize) -> String {
    let mut text = String::from("record,angle_deg,spin_hz,t_s,output\n");
    for k in 0..n {
        let t = k as f64 / fs;
        let y =
            84.0 + 20.0 * (std::f64::consts::TAU * f * t).sin() + 0.1 * ((k * 7919) % 13) as f64;
        text.push_str(&format!("0,45,{stated},{t},{y}\n"));
    }
    text
}

#[test]
fn a_stated_rate_is_checked_against_the_samples() {
    use magsonde_est::reduce::Series;
    use magsonde_study::input::{RateSource, check_length, check_rate, timing};
    let check = |f: f64, stated: f64| {
        let s = series(&one_record(f, stated, 200.0, 300), &ReadConfig::default()).unwrap();
        let t = timing(Path::new("lab.csv"), &s[0]).unwrap();
        let ser = Series::with_t0(&s[0].output, t.fs, 0.0).unwrap();
        check_rate(&s[0], &ser, stated, RateSource::Column)
    };
    // Within 5 %: accepted; 2 vs 10 Hz and 10 vs 10.6 Hz: refused, naming both rates.
    assert!(check(10.0, 10.0).is_ok());
    assert!(check(10.0, 10.3).is_ok());
    let e = check(2.0, 10.0).unwrap_err().spelled(&Flags);
    assert!(
        e.contains("spin_hz is 10 Hz but record 0 of lab.csv spins at 2.00 Hz"),
        "{e}"
    );
    assert!(e.contains("correct the record's spin_hz"), "{e}");
    let e = check(10.0, 10.6).unwrap_err().spelled(&Flags);
    assert!(e.contains("spins at 10.0 Hz (from its samples)"), "{e}");
    // Shorter than a cycle, too few samples per cycle.
    let s = series(&one_record(10.0, 10.0, 200.0, 15), &ReadConfig::default()).unwrap();
    let e = check_length(&s[0], 200.0, 10.0)
        .unwrap_err()
        .spelled(&Flags);
    assert!(e.contains("less") || e.contains("of a spin cycle"), "{e}");
    assert!(check_length(&s[0], 200.0, 20.0).is_ok());
    let e = check_length(&s[0], 30.0, 10.0).unwrap_err().spelled(&Flags);
    assert!(e.contains("3.00 samples per spin cycle"), "{e}");
}
