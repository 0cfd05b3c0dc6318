//! Scenario parsing: valid files resolve with their defaults, and every bad
//! input is an error that names the file, the line and the key.

use magsonde_mc::scenario::{Scenario, ScenarioErrorKind};

const BASE: &str = r#"name = "t"

[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0

[sensor.bandwidth]
model = "first_order"
cutoff_hz = 16.0

[sensor.noise]
sigma = 0.5

[sensor.adc]
bits = 8
min = 0.0
max = 256.0

[experiment]
field = 0.46
angles_deg = [180.0, 0.0, 90.0]
spin_hz = 10.0
sample_rate_hz = 1000.0
cycles = 10
"#;

/// Replace the first occurrence of `from` in BASE by `to` (the case must change it).
fn edit(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "test bug: {from:?} not in BASE");
    BASE.replacen(from, to, 1)
}

#[test]
fn base_scenario_resolves_with_defaults() {
    let sc = Scenario::parse("base.toml", BASE).unwrap();
    assert_eq!(sc.name, "t");
    assert_eq!(sc.experiment.angles_deg, vec![180.0, 0.0, 90.0]);
    assert_eq!(sc.experiment.records_per_angle, 1);
    assert_eq!(sc.experiment.record.kept_samples(), 1000);
    assert_eq!(sc.monte_carlo.trials, magsonde_mc::scenario::DEFAULT_TRIALS);
    let r = sc.resolved();
    assert_eq!(r.sensor.scale_factor_axial, Some(82.0));
    assert_eq!(r.sensor.true_mount_deg, Some(75.0));
    assert_eq!(r.experiment.warmup_samples, Some(0));
    // The resolved scenario parses back to the same validated scenario.
    let text = sc.resolved_toml().unwrap();
    let again = Scenario::parse("resolved.toml", &text).unwrap();
    assert_eq!(again.sensor, sc.sensor);
    assert_eq!(again.experiment, sc.experiment);
    assert_eq!(again.monte_carlo, sc.monte_carlo);
}

#[test]
fn angle_generators() {
    let cases: &[(&str, Vec<f64>)] = &[
        (
            "angles_deg = { evenly = 5, from = 0.0, to = 180.0 }",
            vec![0.0, 45.0, 90.0, 135.0, 180.0],
        ),
        (
            "angles_deg = { set = \"arl-mr-524-table-3\" }",
            vec![180.0, 0.0, 345.9, 14.6, 238.8, 256.6, 190.1, 196.8, 214.1],
        ),
        ("angles_deg = { evenly = 1, from = 30.0 }", vec![30.0]),
    ];
    for (line, want) in cases {
        let text = edit("angles_deg = [180.0, 0.0, 90.0]", line);
        let sc = Scenario::parse("gen.toml", &text).unwrap_or_else(|e| panic!("{line}: {e}"));
        assert_eq!(&sc.experiment.angles_deg, want, "{line}");
    }
}

#[test]
fn records_per_angle_repeats_each_angle() {
    let text = edit("cycles = 10", "cycles = 10\nrecords_per_angle = 2");
    let sc = Scenario::parse("rpa.toml", &text).unwrap();
    assert_eq!(
        sc.experiment.record_angles(),
        vec![180.0, 180.0, 0.0, 0.0, 90.0, 90.0]
    );
}

#[test]
fn fs_below_nyquist_is_a_warning_not_an_error() {
    let text = edit("sample_rate_hz = 1000.0", "sample_rate_hz = 15.0");
    let sc = Scenario::parse("nyq.toml", &text).unwrap();
    assert!(
        sc.warnings.iter().any(|w| w.contains("below twice")),
        "{:?}",
        sc.warnings
    );
}

struct Bad {
    name: &'static str,
    text: String,
    kind: ScenarioErrorKind,
    key: Option<&'static str>,
    line: Option<usize>,
    message_has: &'static str,
}

fn bad_cases() -> Vec<Bad> {
    use ScenarioErrorKind::{Invalid, Syntax};
    vec![
        Bad {
            name: "empty file",
            text: String::new(),
            kind: Syntax,
            key: None,
            line: None,
            message_has: "empty",
        },
        Bad {
            name: "unknown key",
            text: edit("mount_deg = 75.0", "mount_deg = 75.0\nmount_dge = 1.0"),
            kind: Syntax,
            key: Some("sensor.mount_dge"),
            line: Some(7),
            message_has: "unknown field",
        },
        Bad {
            name: "wrong type",
            text: edit("spin_hz = 10.0", "spin_hz = \"fast\""),
            kind: Syntax,
            key: Some("experiment.spin_hz"),
            line: Some(23),
            message_has: "",
        },
        Bad {
            name: "unknown filter model",
            text: edit("model = \"first_order\"", "model = \"third_order\""),
            kind: Syntax,
            key: Some("sensor.bandwidth.model"),
            line: Some(9),
            message_has: "unknown variant",
        },
        Bad {
            name: "missing table",
            text: BASE.split("[experiment]").next().unwrap().to_owned(),
            kind: Syntax,
            key: None,
            line: None,
            message_has: "experiment",
        },
        Bad {
            name: "negative cutoff",
            text: edit("cutoff_hz = 16.0", "cutoff_hz = -16.0"),
            kind: Invalid,
            key: Some("sensor.bandwidth.cutoff_hz"),
            line: Some(10),
            message_has: "> 0",
        },
        Bad {
            name: "zero cutoff",
            text: edit("cutoff_hz = 16.0", "cutoff_hz = 0.0"),
            kind: Invalid,
            key: Some("sensor.bandwidth.cutoff_hz"),
            line: Some(10),
            message_has: "> 0",
        },
        Bad {
            name: "nan bias",
            text: edit("bias = 88.77", "bias = nan"),
            kind: Invalid,
            key: Some("sensor.bias"),
            line: Some(4),
            message_has: "finite",
        },
        Bad {
            name: "inf scale factor",
            text: edit("scale_factor = 82.0", "scale_factor = inf"),
            kind: Invalid,
            key: Some("sensor.scale_factor"),
            line: Some(5),
            message_has: "finite",
        },
        Bad {
            name: "zero sample rate",
            text: edit("sample_rate_hz = 1000.0", "sample_rate_hz = 0.0"),
            kind: Invalid,
            key: Some("experiment.sample_rate_hz"),
            line: Some(24),
            message_has: "> 0",
        },
        Bad {
            name: "negative spin",
            text: edit("spin_hz = 10.0", "spin_hz = -10.0"),
            kind: Invalid,
            key: Some("experiment.spin_hz"),
            line: Some(23),
            message_has: "> 0",
        },
        Bad {
            name: "zero adc bits",
            text: edit("bits = 8", "bits = 0"),
            kind: Invalid,
            key: Some("sensor.adc.bits"),
            line: Some(16),
            message_has: "1..=32",
        },
        Bad {
            name: "33 adc bits",
            text: edit("bits = 8", "bits = 33"),
            kind: Invalid,
            key: Some("sensor.adc.bits"),
            line: Some(16),
            message_has: "1..=32",
        },
        Bad {
            name: "empty angle list",
            text: edit("angles_deg = [180.0, 0.0, 90.0]", "angles_deg = []"),
            kind: Invalid,
            key: Some("experiment.angles_deg"),
            line: Some(22),
            message_has: "empty",
        },
        Bad {
            name: "nan angle",
            text: edit(
                "angles_deg = [180.0, 0.0, 90.0]",
                "angles_deg = [180.0, nan]",
            ),
            kind: Invalid,
            key: Some("experiment.angles_deg.1"),
            line: Some(22),
            message_has: "finite",
        },
        Bad {
            name: "unknown angle set",
            text: edit(
                "angles_deg = [180.0, 0.0, 90.0]",
                "angles_deg = { set = \"table-9\" }",
            ),
            kind: Invalid,
            key: Some("experiment.angles_deg.set"),
            line: Some(22),
            message_has: "arl-mr-524-table-1",
        },
        Bad {
            name: "both record lengths",
            text: edit("cycles = 10", "cycles = 10\nsamples = 100"),
            kind: Invalid,
            key: Some("experiment"),
            line: Some(20),
            message_has: "not both",
        },
        Bad {
            name: "no record length",
            text: edit("cycles = 10", ""),
            kind: Invalid,
            key: Some("experiment"),
            line: Some(20),
            message_has: "cycles",
        },
        Bad {
            name: "butterworth order 9",
            text: edit(
                "model = \"first_order\"",
                "model = \"butterworth\"\norder = 9",
            ),
            kind: Invalid,
            key: Some("sensor.bandwidth.order"),
            line: Some(10),
            message_has: "1..=8",
        },
        Bad {
            name: "matched with second order",
            text: edit(
                "model = \"first_order\"",
                "model = \"second_order\"\ndiscretization = \"matched\"",
            ),
            kind: Invalid,
            key: Some("sensor.bandwidth.discretization"),
            line: Some(10),
            message_has: "first-order",
        },
        Bad {
            name: "zero damping",
            text: edit(
                "model = \"first_order\"",
                "model = \"second_order\"\ndamping = 0.0",
            ),
            kind: Invalid,
            key: Some("sensor.bandwidth.damping"),
            line: Some(10),
            message_has: "",
        },
        Bad {
            name: "sigma and density",
            text: edit("sigma = 0.5", "sigma = 0.5\ndensity = 0.1"),
            kind: Invalid,
            key: Some("sensor.noise"),
            line: None,
            message_has: "not both",
        },
        Bad {
            name: "negative sigma",
            text: edit("sigma = 0.5", "sigma = -0.5"),
            kind: Invalid,
            key: Some("sensor.noise.sigma"),
            line: Some(13),
            message_has: "",
        },
        Bad {
            name: "zero trials",
            text: format!("{BASE}\n[monte_carlo]\ntrials = 0\n"),
            kind: Invalid,
            key: Some("monte_carlo.trials"),
            line: Some(28),
            message_has: "at least 1",
        },
        Bad {
            name: "mount angle out of range",
            text: edit("mount_deg = 75.0", "mount_deg = 275.0"),
            kind: Invalid,
            key: Some("sensor.mount_deg"),
            line: Some(6),
            message_has: "[0, 180]",
        },
        Bad {
            name: "bad roll phase word",
            text: edit("cycles = 10", "cycles = 10\nroll_phase_deg = \"spin\""),
            kind: Invalid,
            key: Some("experiment.roll_phase_deg"),
            line: Some(26),
            message_has: "random",
        },
        Bad {
            name: "invalid toml",
            text: edit("bias = 88.77", "bias = = 88.77"),
            kind: Syntax,
            key: None,
            line: Some(4),
            message_has: "",
        },
    ]
}

#[test]
fn bad_inputs_name_file_line_and_key() {
    for case in bad_cases() {
        let err = match Scenario::parse("bad.toml", &case.text) {
            Ok(_) => panic!("{}: accepted", case.name),
            Err(e) => e,
        };
        assert_eq!(err.kind, case.kind, "{}: {err}", case.name);
        assert_eq!(err.file, "bad.toml", "{}", case.name);
        if let Some(key) = case.key {
            assert_eq!(err.key.as_deref(), Some(key), "{}: {err}", case.name);
        }
        if let Some(line) = case.line {
            assert_eq!(err.line, Some(line), "{}: {err}", case.name);
        }
        assert!(
            err.message.contains(case.message_has),
            "{}: {err}",
            case.name
        );
        let shown = err.to_string();
        assert!(shown.starts_with("bad.toml"), "{}: {shown}", case.name);
    }
}
