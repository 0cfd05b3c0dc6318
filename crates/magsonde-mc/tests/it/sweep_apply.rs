//! Applying sweep points to a scenario document.

use magsonde_mc::sweep::{INTEGER_PATHS, SweepError, SweepPoint, apply_point};

const SCENARIO: &str = r#"
name = "spin study"
[sensor]
bias = 88.77
mount_deg = 75.0
[sensor.bandwidth]
model = "first_order"
cutoff_hz = 100.0
[experiment]
field = 0.46
spin_hz = 10
sample_rate_hz = 1000.0
angles_deg = [0.0, 14.6, 17.4]
roll_phase_deg = "random"
"#;

fn doc() -> toml::Value {
    toml::Value::Table(toml::from_str(SCENARIO).unwrap())
}

fn point(assignments: &[(&str, f64)]) -> SweepPoint {
    SweepPoint {
        index: 3,
        assignments: assignments
            .iter()
            .map(|(p, v)| ((*p).to_owned(), *v))
            .collect(),
    }
}

fn get<'a>(doc: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    path.split('.').try_fold(doc, |v, seg| match v {
        toml::Value::Table(t) => t.get(seg),
        toml::Value::Array(a) => seg.parse::<usize>().ok().and_then(|i| a.get(i)),
        _ => None,
    })
}

#[test]
fn sets_floats_integers_new_keys_and_array_elements() {
    let mut d = doc();
    let p = point(&[
        ("experiment.spin_hz", 12.5),
        ("sensor.bandwidth.cutoff_hz", 40.0),
        ("experiment.samples", 4096.0),
        ("sensor.noise.sigma", 0.25),
        ("experiment.angles_deg.1", 20.0),
        ("experiment.roll_phase_deg", 45.0),
    ]);
    apply_point(&mut d, &p, INTEGER_PATHS).unwrap();
    // An integer in the file swept to a fraction becomes a float.
    assert_eq!(
        get(&d, "experiment.spin_hz"),
        Some(&toml::Value::Float(12.5))
    );
    assert_eq!(
        get(&d, "sensor.bandwidth.cutoff_hz"),
        Some(&toml::Value::Float(40.0))
    );
    // Integer keys are written as TOML integers, and may be new.
    assert_eq!(
        get(&d, "experiment.samples"),
        Some(&toml::Value::Integer(4096))
    );
    // A missing intermediate table is created.
    assert_eq!(
        get(&d, "sensor.noise.sigma"),
        Some(&toml::Value::Float(0.25))
    );
    assert_eq!(
        get(&d, "experiment.angles_deg.1"),
        Some(&toml::Value::Float(20.0))
    );
    assert_eq!(
        get(&d, "experiment.roll_phase_deg"),
        Some(&toml::Value::Float(45.0))
    );
    // Everything else is untouched.
    assert_eq!(
        get(&d, "experiment.angles_deg.2"),
        Some(&toml::Value::Float(17.4))
    );
    assert_eq!(get(&d, "sensor.bias"), Some(&toml::Value::Float(88.77)));
    assert_eq!(
        get(&d, "name"),
        Some(&toml::Value::String("spin study".into()))
    );
    // The result is a valid TOML document again.
    let text = toml::to_string(&d).unwrap();
    let back: toml::Table = toml::from_str(&text).unwrap();
    assert_eq!(toml::Value::Table(back), d);
}

#[test]
fn integer_paths_need_integral_values() {
    let mut d = doc();
    let err = apply_point(
        &mut d,
        &point(&[("sensor.bandwidth.order", 2.5)]),
        INTEGER_PATHS,
    )
    .unwrap_err();
    assert_eq!(
        err,
        SweepError::NotIntegral {
            path: "sensor.bandwidth.order".into(),
            value: 2.5
        }
    );
    assert_eq!(err.key().as_deref(), Some("sensor.bandwidth.order"));
    assert!(
        apply_point(
            &mut d,
            &point(&[("monte_carlo.trials", 1e19)]),
            INTEGER_PATHS
        )
        .is_err()
    );
    apply_point(
        &mut d,
        &point(&[("sensor.bandwidth.order", 4.0)]),
        INTEGER_PATHS,
    )
    .unwrap();
    assert_eq!(
        get(&d, "sensor.bandwidth.order"),
        Some(&toml::Value::Integer(4))
    );
    // With no integer paths the same value is a float.
    apply_point(&mut d, &point(&[("sensor.bandwidth.order", 4.0)]), &[]).unwrap();
    assert_eq!(
        get(&d, "sensor.bandwidth.order"),
        Some(&toml::Value::Float(4.0))
    );
}

#[test]
fn structural_errors() {
    let cases: [(&str, SweepError); 5] = [
        (
            "experiment.spin_hz.x",
            SweepError::NotATable {
                path: "experiment.spin_hz.x".into(),
                at: "experiment.spin_hz".into(),
            },
        ),
        (
            "sensor.bandwidth",
            SweepError::NotAScalar {
                path: "sensor.bandwidth".into(),
            },
        ),
        (
            "experiment.angles_deg",
            SweepError::NotAScalar {
                path: "experiment.angles_deg".into(),
            },
        ),
        (
            "experiment.angles_deg.7",
            SweepError::NoSuchIndex {
                path: "experiment.angles_deg.7".into(),
                at: "experiment.angles_deg".into(),
                index: 7,
            },
        ),
        (
            "experiment.angles_deg.first",
            SweepError::NotATable {
                path: "experiment.angles_deg.first".into(),
                at: "experiment.angles_deg".into(),
            },
        ),
    ];
    for (path, want) in cases {
        let mut d = doc();
        let before = d.clone();
        assert_eq!(
            apply_point(&mut d, &point(&[(path, 1.0)]), INTEGER_PATHS),
            Err(want)
        );
        assert_eq!(
            d, before,
            "{path}: a failed assignment must not modify the document"
        );
    }
    let mut not_table = toml::Value::Float(1.0);
    assert_eq!(
        apply_point(&mut not_table, &point(&[("a.b", 1.0)]), &[]),
        Err(SweepError::DocumentNotTable)
    );
}

#[test]
fn unswept_point_changes_nothing() {
    let mut d = doc();
    apply_point(&mut d, &SweepPoint::unswept(), INTEGER_PATHS).unwrap();
    assert_eq!(d, doc());
}
