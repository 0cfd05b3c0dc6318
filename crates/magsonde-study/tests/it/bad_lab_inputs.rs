//! Bad-input corpus of the lab-file reader and the run sheet (`tests/data/bad/`): every new
//! input error names the file, the line and what was expected. (The warnings of the
//! recorded workflow have their cases in `recorded.rs`.) Plus a property: no text makes the
//! readers panic.

use std::path::{Path, PathBuf};

use magsonde_est::calib::SensorGeometry;
use magsonde_study::input::{self, Data, ReadConfig};
use magsonde_study::options::Flags;
use magsonde_study::recorded::{RecordedConfig, analyze_recording};
use proptest::prelude::*;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad")
}

/// Read a series file and run the workflow (which checks the sampling), or a run sheet.
fn error_of(name: &str, cfg: &ReadConfig) -> String {
    let path = dir().join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let shown = Path::new(name);
    let recs = if name.starts_with("man_") {
        input::parse_manifest(shown, &text, cfg, &mut |p: &Path| {
            std::fs::read_to_string(dir().join(p)).map_err(|e| e.kind().to_string())
        })
    } else {
        input::parse_with(shown, &text, cfg).map(|d| match d {
            Data::Series(s) => s,
            Data::Table(_) => panic!("{name}: a time series"),
        })
    };
    let recs = match recs {
        Ok(r) => r,
        Err(e) => return e.spelled(&Flags),
    };
    let rc = RecordedConfig::new(SensorGeometry::Inclined { mount_deg: 75.0 });
    match analyze_recording(&recs, &rc) {
        Ok(_) => panic!("{name}: expected an error"),
        Err(e) => e.spelled(&Flags),
    }
}

#[test]
fn every_bad_lab_file_names_file_line_and_expectation() {
    let adc = ReadConfig {
        columns: "output=adc".parse().unwrap(),
        ..ReadConfig::default()
    };
    let plain = ReadConfig::default();
    let cases: &[(&str, &ReadConfig, &[&str])] = &[
        (
            "lab_dropped_sample.csv",
            &plain,
            &[
                "lab_dropped_sample.csv:6:",
                "t_s steps by 0.0200 s",
                "a gap",
            ],
        ),
        (
            "lab_duplicated_sample.csv",
            &plain,
            &[
                "lab_duplicated_sample.csv:4:",
                "is repeated (the same as on line 3)",
            ],
        ),
        (
            "lab_two_roll_columns.csv",
            &plain,
            &[
                "lab_two_roll_columns.csv:1:",
                "both `roll_deg` and `roll_rad`",
            ],
        ),
        (
            "lab_empty_id.csv",
            &plain,
            &["lab_empty_id.csv:2:", "record id is empty"],
        ),
        (
            "lab_ragged_semicolon.csv",
            &plain,
            &[
                "lab_ragged_semicolon.csv:2:",
                "5 semicolon-separated fields",
            ],
        ),
        (
            "lab_unmapped_output.csv",
            &plain,
            &["lab_unmapped_output.csv:1:", "missing column `output`"],
        ),
        (
            "lab_unmapped_output.csv",
            &ReadConfig {
                columns: "output=volts".parse().unwrap(),
                ..ReadConfig::default()
            },
            &[
                "lab_unmapped_output.csv:1:",
                "column mapping output=volts",
                "no column `volts`",
            ],
        ),
        (
            "man_missing_spin.csv",
            &adc,
            &[
                "man_missing_spin.csv:1:",
                "missing column `spin_hz`",
                "file,angle_deg,spin_hz",
            ],
        ),
        (
            "man_listed_twice.csv",
            &adc,
            &["man_listed_twice.csv:3:", "listed twice", "line 2"],
        ),
        (
            "man_missing_file.csv",
            &adc,
            &["man_missing_file.csv:2:", "cannot read `missing.csv`"],
        ),
        (
            "man_empty_file.csv",
            &adc,
            &["man_empty_file.csv:2:", "column `file`: empty"],
        ),
        (
            "man_bad_angle.csv",
            &adc,
            &[
                "man_bad_angle.csv:2:",
                "column `angle_deg`",
                "`x` is not a number",
            ],
        ),
        (
            "man_empty.csv",
            &adc,
            &[
                "man_empty.csv:",
                "manifest is empty",
                "file,angle_deg,spin_hz",
            ],
        ),
        (
            "man_bad_sample.csv",
            &adc,
            &[
                "a_bad_sample.csv:3:",
                "column `output`",
                "`oops` is not a number",
            ],
        ),
        (
            "man_no_time.csv",
            &adc,
            &["a_no_time.csv:1:", "missing column `t_s`"],
        ),
    ];
    for (name, cfg, want) in cases {
        let msg = error_of(name, cfg);
        for w in *want {
            assert!(msg.contains(w), "{name}: `{msg}` lacks `{w}`");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn readers_never_panic(text in "[#a-z_0-9,;\t.\n -]{0,200}", delim in proptest::option::of(prop_oneof![Just(b','), Just(b';'), Just(b'\t')])) {
        let cfg = ReadConfig { delimiter: delim, ..ReadConfig::default() };
        let _ = input::parse_with(Path::new("f.csv"), &text, &cfg);
        let header = format!("record,angle_deg,spin_hz,t_s,output,roll_deg\n{text}");
        if let Ok(Data::Series(s)) = input::parse_with(Path::new("f.csv"), &header, &cfg) {
            for r in &s {
                let _ = input::sample_rate(Path::new("f.csv"), r);
            }
        }
        let _ = input::parse_manifest(Path::new("m.csv"), &format!("file,angle_deg,spin_hz\n{text}"), &cfg, &mut |_| Ok(text.clone()));
    }
}
