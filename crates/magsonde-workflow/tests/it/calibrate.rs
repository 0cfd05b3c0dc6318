//! Calibrations from files in a store: the report's data set 2, the inputs
//! hash of report.html, and a simulated recording calibrated end to end.

use std::path::{Path, PathBuf};

use magsonde_est::outliers::OutlierPolicy;
use magsonde_est::rate_models::Latency;
use magsonde_mc::scenario::Scenario;
use magsonde_plot::Format;
use magsonde_study::calibration::{CalibrateRequest, Sensor};
use magsonde_study::recorded::{ClippedAmplitudes, LevelChange, Pooling};
use magsonde_workflow::calibrate::{CalibrateJob, PlotsConfig, calibrate};
use magsonde_workflow::simulate::{SimulateJob, simulate};
use magsonde_workflow::{ErrorKind, MemoryStore, Silent};

use crate::common::text;

const DS2: &str = include_str!("../../../../scenarios/data/arl-mr-524-table-2.csv");

pub fn request() -> CalibrateRequest {
    CalibrateRequest {
        sensor: Sensor::Inclined,
        mount_deg: 75.0,
        field: 0.46,
        outliers: OutlierPolicy::None,
        outliers_average: Some("manual:3,4".parse().unwrap()),
        outliers_amplitude: None,
        reduce: None,
        spin_hz: None,
        conf_level: 0.95,
        rate_tolerance: 0.01,
        pooling: Pooling::PerRate,
        roll_offset_deg: None,
        latency: Latency::Fixed { seconds: 0.0 },
        max_iter: 50,
        delimiter: None,
        columns: None,
        time_unit: None,
        angle_unit: None,
        level_change: LevelChange::Withhold,
        clipped_amplitudes: ClippedAmplitudes::LeaveOut,
    }
}

fn job(data: &str, plots: Option<&str>) -> CalibrateJob {
    CalibrateJob {
        request: request(),
        data: vec![PathBuf::from(data)],
        manifest: None,
        name: None,
        plots: plots.map(|dir| PlotsConfig {
            dir: PathBuf::from(dir),
            format: Format::Svg,
        }),
        budget: None,
        threads: None,
        min_split_bytes: magsonde_workflow::read::MIN_SPLIT_BYTES,
    }
}

/// The `inputs fnv1a64:…` of a report.html.
fn inputs_hash(html: &str) -> String {
    let at = html.find("inputs fnv1a64:").unwrap();
    html[at..at + 31].to_owned()
}

#[test]
fn data_set_2_gives_the_report_s_scale_factors() {
    let store = MemoryStore::new();
    store.insert("ds2.csv", DS2);
    let out = calibrate(&store, &Silent, &job("ds2.csv", None)).unwrap();
    let json: serde_json::Value = serde_json::from_str(&out.json).unwrap();
    let cal = &json["calibration"];
    // ARL-MR-524 Table 2: Sf = 82.0 (average line) and 69.5 (amplitude line).
    let value = |key: &str| cal[key]["value"].as_f64().unwrap();
    assert!((value("sf_average") - 82.00).abs() < 0.005);
    assert!((value("sf_amplitude") - 69.48).abs() < 0.005);
    assert!((cal["ratio"]["ratio"]["value"].as_f64().unwrap() - 0.8474).abs() < 5e-5);
}

#[test]
fn the_inputs_hash_follows_the_data_and_not_the_output_folder() {
    let store = MemoryStore::new();
    store.insert("ds2.csv", DS2);
    calibrate(&store, &Silent, &job("ds2.csv", Some("a"))).unwrap();
    calibrate(&store, &Silent, &job("ds2.csv", Some("b/c"))).unwrap();
    let a = inputs_hash(&text(&store, "a/report.html"));
    assert_eq!(a, inputs_hash(&text(&store, "b/c/report.html")));
    store.insert("ds2.csv", DS2.replacen("79", "78", 1));
    calibrate(&store, &Silent, &job("ds2.csv", Some("d"))).unwrap();
    assert_ne!(a, inputs_hash(&text(&store, "d/report.html")));
}

#[test]
fn a_missing_file_is_bad_input_naming_it() {
    let store = MemoryStore::new();
    let err = calibrate(&store, &Silent, &job("nowhere.csv", None)).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    assert!(err.to_string().contains("nowhere.csv"), "{err}");
}

#[test]
fn a_simulated_recording_calibrates_to_its_truth() {
    let store = MemoryStore::new();
    let toml = include_str!("../../../../scenarios/example.toml");
    let job_sim = SimulateJob {
        scenario: Scenario::parse("example.toml", toml).unwrap(),
        file: "example.toml".into(),
        out: PathBuf::from("sim"),
        seed: None,
        trial: 0,
        plots: None,
        force: false,
    };
    simulate(&store, &Silent, &job_sim).unwrap();
    assert!(store.is_file_at("sim/meta.json"));
    let mut cal = job("sim/records.csv", None);
    cal.request.outliers_average = None;
    cal.request.reduce = Some("sine3".parse().unwrap());
    let out = calibrate(&store, &Silent, &cal).unwrap();
    assert!(out.text.contains("sim/records.csv"), "{}", out.text);
    assert!(store.get(Path::new("sim/records.csv")).is_some());
}

fn recording_job(files: &[&str]) -> CalibrateJob {
    let mut j = job(files[0], None);
    j.data = files.iter().map(PathBuf::from).collect();
    j.request.outliers_average = None;
    j
}

#[test]
fn the_same_file_twice_is_bad_input_naming_both() {
    let store = MemoryStore::new();
    let rec = include_str!("../../../../scenarios/recorded/rolloff-10hz.csv");
    store.insert("a.csv", rec);
    store.insert("copy/a.csv", rec);
    let err = calibrate(&store, &Silent, &recording_job(&["a.csv", "a.csv"])).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    assert!(err.to_string().starts_with("a.csv is given twice"), "{err}");
    let err = calibrate(&store, &Silent, &recording_job(&["a.csv", "copy/a.csv"])).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    let msg = err.to_string();
    assert!(
        msg.starts_with("copy/a.csv: the same content as a.csv"),
        "{msg}"
    );
    assert!(msg.contains("remove one of them"), "{msg}");
}

const BUDGET: &str = include_str!("../../../../scenarios/budget/example.toml");

#[test]
fn a_budget_writes_a_certificate_whose_json_carries_every_budget_number() {
    use magsonde_workflow::certificate::BudgetJob;
    let store = MemoryStore::new();
    store.insert("ds2.csv", DS2);
    // Fewer trials than the example's limit: the test checks the files, not the digits.
    store.insert(
        "b.toml",
        BUDGET.replace("max_trials = 2000000", "max_trials = 40000"),
    );
    let mut j = job("ds2.csv", None);
    j.budget = Some(BudgetJob {
        file: PathBuf::from("b.toml"),
        certificate: Some(PathBuf::from("cert")),
    });
    let out = calibrate(&store, &Silent, &j).unwrap();
    assert!(
        out.text.contains("Uncertainty budget (b.toml)"),
        "{}",
        out.text
    );
    for f in [
        "cert/certificate.html",
        "cert/certificate.md",
        "cert/certificate.json",
    ] {
        assert!(store.is_file_at(f), "{f}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&text(&store, "cert/certificate.json")).unwrap();
    let outputs = json["budget"]["gum"]["outputs"].as_array().unwrap();
    assert_eq!(outputs.len(), 5);
    let sf = &outputs[1];
    assert!((sf["value"].as_f64().unwrap() - 82.00).abs() < 0.005);
    let rows = sf["rows"].as_array().unwrap();
    let sum: f64 = rows
        .iter()
        .map(|r| r["contribution"].as_f64().unwrap().powi(2))
        .sum();
    assert!((sum.sqrt() - sf["combined"].as_f64().unwrap()).abs() < 1e-12);
    for key in [
        "std_uncertainty",
        "sensitivity",
        "contribution",
        "share",
        "value",
    ] {
        assert!(rows.iter().all(|r| r[key].is_number()), "{key}");
    }
    assert_eq!(json["budget"]["validation"].as_array().unwrap().len(), 5);
    assert!(json["missing"].as_array().unwrap().is_empty());
    let html = text(&store, "cert/certificate.html");
    assert!(html.contains("data:image/svg+xml;base64,"));
    assert!(html.contains("Statement of conformity"));
}

#[test]
fn a_bad_budget_file_is_bad_input_naming_its_line_and_key() {
    use magsonde_workflow::certificate::BudgetJob;
    let store = MemoryStore::new();
    store.insert("ds2.csv", DS2);
    store.insert(
        "b.toml",
        "[field]\nu = 0.002\n\n[mount_angle]\nhalf_width = 0.5\n",
    );
    let mut j = job("ds2.csv", None);
    j.budget = Some(BudgetJob {
        file: PathBuf::from("b.toml"),
        certificate: None,
    });
    let err = calibrate(&store, &Silent, &j).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    assert!(
        err.to_string()
            .contains("b.toml:5: key `mount_angle.half_width`"),
        "{err}"
    );
}

/// The four shipped recordings, in a store.
fn recordings() -> (MemoryStore, Vec<&'static str>) {
    let store = MemoryStore::new();
    let files = [
        (
            "rolloff-2hz.csv",
            include_str!("../../../../scenarios/recorded/rolloff-2hz.csv"),
        ),
        (
            "rolloff-5hz.csv",
            include_str!("../../../../scenarios/recorded/rolloff-5hz.csv"),
        ),
        (
            "rolloff-10hz.csv",
            include_str!("../../../../scenarios/recorded/rolloff-10hz.csv"),
        ),
        (
            "rolloff-20hz.csv",
            include_str!("../../../../scenarios/recorded/rolloff-20hz.csv"),
        ),
    ];
    for (name, text) in files {
        store.insert(name, text);
    }
    (store, files.iter().map(|f| f.0).collect())
}

#[test]
fn several_files_read_alike_on_one_and_two_threads() {
    let (store, names) = recordings();
    let mut one = recording_job(&names);
    one.threads = Some(1);
    let mut two = one.clone();
    two.threads = Some(2);
    let a = calibrate(&store, &Silent, &one).unwrap();
    let b = calibrate(&store, &Silent, &two).unwrap();
    assert_eq!(a.json, b.json);
    assert_eq!(a.text, b.text);
    assert!(a.json.contains("\"spin_hz\": 20"), "the four rates");
}

#[test]
fn the_first_bad_file_in_order_is_named_whatever_the_threads() {
    let (store, mut names) = recordings();
    // The second and the fourth file are bad; the second is named.
    store.insert("bad-1.csv", "record,angle_deg,t_s,output\n0,0,0,x\n");
    store.insert("bad-2.csv", "record,angle_deg,t_s\n0,0,0\n");
    names[1] = "bad-1.csv";
    names[3] = "bad-2.csv";
    for threads in [1, 2] {
        let mut job = recording_job(&names);
        job.threads = Some(threads);
        let err = calibrate(&store, &Silent, &job).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::Input);
        let msg = err.to_string();
        assert!(msg.starts_with("bad-1.csv:2: column `output`"), "{msg}");
    }
}

/// The four shipped recordings as one file of string record ids (`f2-0`, `f2-1`, …).
fn one_recording() -> String {
    let mut out = String::new();
    for (i, name) in ["2", "5", "10", "20"].iter().enumerate() {
        let text = match i {
            0 => include_str!("../../../../scenarios/recorded/rolloff-2hz.csv"),
            1 => include_str!("../../../../scenarios/recorded/rolloff-5hz.csv"),
            2 => include_str!("../../../../scenarios/recorded/rolloff-10hz.csv"),
            _ => include_str!("../../../../scenarios/recorded/rolloff-20hz.csv"),
        };
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        if i == 0 {
            out.push_str(header);
            out.push('\n');
        }
        for l in lines {
            out.push_str(&format!("f{name}-{l}\n"));
        }
    }
    out
}

/// Calibrate `text` as one file on `threads`, cut into parts wherever it can be.
fn in_parts(text: &str, threads: usize) -> Result<String, String> {
    let store = MemoryStore::new();
    store.insert("all.csv", text);
    let mut job = recording_job(&["all.csv"]);
    job.threads = Some(threads);
    job.min_split_bytes = 1;
    calibrate(&store, &Silent, &job)
        .map(|o| o.json)
        .map_err(|e| e.to_string())
}

#[test]
fn a_file_read_in_parts_calibrates_as_in_one_piece() {
    let text = one_recording();
    let one = in_parts(&text, 1).unwrap();
    assert_eq!(in_parts(&text, 2).unwrap(), one);
    assert_eq!(in_parts(&text, 3).unwrap(), one);
    // String ids are numbered over the whole file.
    assert!(one.contains("\"id\": \"f20-11\""), "{one}");
    assert!(one.contains("\"record\": 47"), "{one}");
}

#[test]
fn a_file_read_in_parts_names_the_first_error_in_file_order() {
    let text = one_recording();
    // A record repeated at the end, after others: refused at its first line.
    let first: Vec<&str> = text.lines().skip(1).take(3).collect();
    let repeated = format!("{text}{}\n", first.join("\n"));
    let one = in_parts(&repeated, 1).unwrap_err();
    assert!(
        one.contains("record `f2-0` continues after another record started"),
        "{one}"
    );
    assert_eq!(in_parts(&repeated, 2).unwrap_err(), one);
    // Two bad cells, early and late: the early one is named.
    let n = text.lines().count();
    let bad: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 5 || i == n - 5 {
                // The t_s cell (the fourth) made text.
                let mut cells: Vec<String> = l.split(',').map(str::to_owned).collect();
                cells[3].push('x');
                format!("{}\n", cells.join(","))
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let one = in_parts(&bad, 1).unwrap_err();
    assert!(one.contains("all.csv:6:"), "{one}");
    assert_eq!(in_parts(&bad, 2).unwrap_err(), one);
}

#[test]
fn a_file_read_in_parts_names_the_lines_of_late_records() {
    let text = one_recording();
    let rows: Vec<&str> = text.lines().collect();
    let n = rows.len();
    // Comment and blank lines in early records, and (`drop`) a sample missing from a late
    // one (a gap, refused at its line): every part after them starts later in the file.
    let noted = |drop: Option<usize>| {
        let mut out = String::new();
        for (i, l) in rows.iter().enumerate() {
            if Some(i) == drop {
                continue;
            }
            out.push_str(l);
            out.push('\n');
            if i == 10 || i == n / 3 {
                out.push_str("# a note\n\n");
            }
        }
        out
    };
    let edited = noted(Some(n - 40));
    let one = in_parts(&edited, 1);
    let line = n - 40 + 4 + 1;
    let shown = format!("{one:?}");
    assert!(shown.contains(&format!("all.csv:{line}:")), "{shown}");
    assert_eq!(in_parts(&edited, 2), one);
    assert_eq!(in_parts(&edited, 3), one);
    // Without the gap the lines are only in the records; the JSON is the same too.
    let clean = noted(None);
    let one = in_parts(&clean, 1).unwrap();
    assert_eq!(in_parts(&clean, 2).unwrap(), one);
    assert_eq!(in_parts(&clean, 3).unwrap(), one);
    // The whole first record again at the end (every check of it passes): refused at its
    // first line, which only its record carries.
    let first: Vec<&str> = rows[1..]
        .iter()
        .copied()
        .take_while(|l| l.starts_with("f2-0,"))
        .collect();
    let again = format!("{clean}{}\n", first.join("\n"));
    let one = in_parts(&again, 1).unwrap_err();
    let line = clean.lines().count() + 1;
    assert!(one.contains(&format!("all.csv:{line}:")), "{one}");
    assert_eq!(in_parts(&again, 2).unwrap_err(), one);
    assert_eq!(in_parts(&again, 3).unwrap_err(), one);
}

/// The options as the CLI spells them, written here from the CLI's rule.
struct Flags;

impl magsonde_study::options::Spell for Flags {
    fn option(&self, o: magsonde_study::options::Opt) -> String {
        format!("--{}", o.name().replace('_', "-"))
    }

    fn setting(&self, o: magsonde_study::options::Opt, value: &str) -> String {
        format!("{} {value}", self.option(o))
    }
}

#[test]
fn an_option_out_of_range_is_spelled_by_the_caller() {
    use magsonde_study::options::Names;
    let store = MemoryStore::new();
    store.insert("ds2.csv", DS2);
    let mut j = job("ds2.csv", None);
    j.request.field = 0.0;
    let err = calibrate(&store, &Silent, &j).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    let tail = ": expected the field magnitude |M| as a finite number > 0";
    assert_eq!(err.spelled(&Flags), format!("--field 0{tail}"));
    assert_eq!(err.spelled(&Names), format!("field=0{tail}"));
    assert_eq!(err.to_string(), err.spelled(&Names));
}

/// A time series of 3 records of 4 samples at 10 Hz.
const SHORT_SERIES: &str = "record,angle_deg,t_s,output\n\
    0,0,0.0,1\n0,0,0.1,2\n0,0,0.2,1\n0,0,0.3,2\n\
    1,30,0.0,1\n1,30,0.1,2\n1,30,0.2,1\n1,30,0.3,2\n\
    2,60,0.0,1\n2,60,0.1,2\n2,60,0.2,1\n2,60,0.3,2\n";

#[test]
fn a_data_error_names_the_option_that_fixes_it_as_the_caller_spells_it() {
    use magsonde_study::options::Names;
    let store = MemoryStore::new();
    store.insert("ts.csv", SHORT_SERIES);
    let mut j = job("ts.csv", None);
    j.request.outliers_average = None;
    let err = calibrate(&store, &Silent, &j).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    let head = "ts.csv: the time series has no spin_hz column; give the spin frequency with ";
    assert_eq!(err.spelled(&Flags), format!("{head}--spin-hz HZ"));
    assert_eq!(err.spelled(&Names), format!("{head}spin_hz=HZ"));
    j.request.spin_hz = Some(0.5);
    let err = calibrate(&store, &Silent, &j).unwrap_err();
    let head = "ts.csv:2: record 0 holds 0.400 s (4 samples at 10.0 Hz), 0.200 of a spin cycle \
                at 0.500 Hz; expected at least one whole cycle: record longer, or check ";
    assert_eq!(
        err.spelled(&Flags),
        format!("{head}--spin-hz and --time-unit")
    );
    assert_eq!(err.spelled(&Names), format!("{head}spin_hz and time_unit"));
    assert_eq!(err.to_string(), err.spelled(&Names));
}

#[test]
fn a_budget_of_the_orthogonal_sensor_names_both_options_in_the_chain() {
    use magsonde_study::options::Names;
    use magsonde_workflow::certificate::BudgetJob;
    let store = MemoryStore::new();
    store.insert("ds2.csv", DS2);
    store.insert("b.toml", BUDGET);
    let mut j = job("ds2.csv", None);
    j.request.sensor = Sensor::Orthogonal;
    j.budget = Some(BudgetJob {
        file: PathBuf::from("b.toml"),
        certificate: None,
    });
    let err = calibrate(&store, &Silent, &j).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    let mid = ": cannot evaluate the uncertainty budget: \
               an uncertainty budget needs the inclined sensor's calibration";
    assert_eq!(
        err.spelled(&Flags),
        format!("--budget b.toml{mid} (--sensor inclined)")
    );
    assert_eq!(
        err.spelled(&Names),
        format!("budget=b.toml{mid} (sensor=inclined)")
    );
}
