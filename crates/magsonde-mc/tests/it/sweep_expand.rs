//! Sweep tables: parsing, validation, expansion order and ranges.

use crate::stats_common::{close, tol};
use magsonde_mc::sweep::{
    MAX_SWEEP_POINTS, RawSweep, Sweep, SweepError, SweepMode, linear_range, log_range,
};

fn parse(text: &str) -> Result<Sweep, SweepError> {
    #[derive(serde::Deserialize)]
    struct Doc {
        sweep: RawSweep,
    }
    let doc: Doc = toml::from_str(text).expect("test TOML must parse");
    Sweep::from_raw(&doc.sweep)
}

fn values(point: &magsonde_mc::sweep::SweepPoint) -> Vec<f64> {
    point.assignments.iter().map(|(_, v)| *v).collect()
}

#[test]
fn product_order_first_parameter_slowest() {
    let s = parse(
        r#"
        [sweep]
        [[sweep.param]]
        path = "experiment.spin_hz"
        values = [5, 10.0]
        [[sweep.param]]
        path = "sensor.bandwidth.cutoff_hz"
        values = [100.0, 200.0, 300.0]
        "#,
    )
    .unwrap();
    assert_eq!(s.mode(), SweepMode::Product);
    assert_eq!(s.len(), 6);
    let pts = s.points();
    let got: Vec<Vec<f64>> = pts.iter().map(values).collect();
    let want = [
        [5.0, 100.0],
        [5.0, 200.0],
        [5.0, 300.0],
        [10.0, 100.0],
        [10.0, 200.0],
        [10.0, 300.0],
    ];
    assert_eq!(got, want.map(|r| r.to_vec()));
    for (i, p) in pts.iter().enumerate() {
        assert_eq!(p.index, i);
        assert_eq!(p.assignments[0].0, "experiment.spin_hz");
        assert_eq!(p.assignments[1].0, "sensor.bandwidth.cutoff_hz");
        assert_eq!(s.point(i), *p);
    }
}

#[test]
fn three_way_product_count() {
    let s = parse(
        r#"
        [[sweep.param]]
        path = "a.x"
        values = [1.0, 2.0]
        [[sweep.param]]
        path = "a.y"
        from = 0.0
        to = 1.0
        steps = 3
        [[sweep.param]]
        path = "a.z"
        values = [7.0, 8.0, 9.0, 10.0]
        "#,
    )
    .unwrap();
    assert_eq!(s.len(), 24);
    let last = s.points().pop().unwrap();
    assert_eq!(values(&last), vec![2.0, 1.0, 10.0]);
    assert_eq!(values(&s.point(5)), vec![1.0, 0.5, 8.0]);
}

#[test]
fn zip_pairs_values_and_checks_lengths() {
    let s = parse(
        r#"
        [sweep]
        mode = "zip"
        [[sweep.param]]
        path = "experiment.spin_hz"
        values = [5.0, 10.0, 20.0]
        [[sweep.param]]
        path = "experiment.sample_rate_hz"
        from = 500.0
        to = 2000.0
        steps = 3
        scale = "log"
        "#,
    )
    .unwrap();
    assert_eq!(s.mode(), SweepMode::Zip);
    let got: Vec<Vec<f64>> = s.points().iter().map(values).collect();
    assert_eq!(
        got,
        vec![vec![5.0, 500.0], vec![10.0, 1000.0], vec![20.0, 2000.0]]
    );
    let err = parse(
        r#"
        [sweep]
        mode = "zip"
        [[sweep.param]]
        path = "a.x"
        values = [1.0, 2.0, 3.0]
        [[sweep.param]]
        path = "a.y"
        values = [1.0, 2.0]
        "#,
    )
    .unwrap_err();
    assert_eq!(
        err,
        SweepError::ZipLengthMismatch {
            param: 1,
            expected: 3,
            found: 2
        }
    );
    assert_eq!(err.key().as_deref(), Some("sweep.param.1"));
}

#[test]
fn linear_and_log_ranges() {
    // Interior points against the closed forms a + i (b − a)/(N − 1) and
    // a (b/a)^{i/(N−1)}; endpoints exact.
    let lin = linear_range(0.1, 0.7, 7);
    assert_eq!((lin[0], lin[6]), (0.1, 0.7));
    for (i, v) in lin.iter().enumerate() {
        assert!(close(*v, 0.1 + i as f64 * 0.1, tol::ARITH_REL), "{i}: {v}");
    }
    // numpy 2.4.6 np.geomspace(a, b, N).tolist():
    let numpy: [(f64, f64, usize, &[f64]); 4] = [
        (
            3.0,
            3000.0,
            4,
            &[3.0, 29.999999999999996, 300.0000000000001, 3000.0],
        ),
        (
            10.0,
            1000.0,
            5,
            &[10.0, 31.622776601683793, 100.0, 316.2277660168379, 1000.0],
        ),
        (
            1.0,
            1e6,
            7,
            &[1.0, 10.0, 100.0, 1000.0, 10000.0, 100000.0, 1000000.0],
        ),
        (500.0, 2000.0, 3, &[500.0, 1000.0, 2000.0]),
    ];
    for (a, b, n, want) in numpy {
        let got = log_range(a, b, n);
        assert_eq!((got[0], got[n - 1]), (a, b));
        for (v, w) in got.iter().zip(want) {
            assert!(close(*v, *w, tol::ARITH_REL), "{v} vs {w}");
        }
    }
    // Decades come out round.
    assert_eq!(log_range(10.0, 1000.0, 3), vec![10.0, 100.0, 1000.0]);
    let odd = log_range(0.7, 13.3, 9);
    assert_eq!((odd[0], odd[8]), (0.7, 13.3));
    for (i, v) in odd.iter().enumerate() {
        let want = 0.7 * (13.3f64 / 0.7).powf(i as f64 / 8.0);
        assert!(close(*v, want, tol::ARITH_REL));
    }
    let down = linear_range(10.0, -10.0, 5);
    assert_eq!(down, vec![10.0, 5.0, 0.0, -5.0, -10.0]);
    assert_eq!(linear_range(2.0, 2.0, 1), vec![2.0]);
    assert_eq!(log_range(2.0, 2.0, 1), vec![2.0]);
    let s = parse("[[sweep.param]]\npath = \"a.b\"\nfrom = 4.0\nto = 4.0\nsteps = 1\n").unwrap();
    assert_eq!(s.points()[0].assignments, vec![("a.b".to_owned(), 4.0)]);
}

#[test]
fn validation_errors_name_the_key() {
    let p = |body: &str| format!("[[sweep.param]]\n{body}\n");
    let cases: Vec<(String, SweepError, &str)> = vec![
        (
            "[sweep]\nmode = \"zip\"\n".to_owned(),
            SweepError::NoParams,
            "sweep",
        ),
        (
            p("path = \"\"\nvalues = [1.0]"),
            SweepError::BadPath {
                param: 0,
                path: String::new(),
            },
            "sweep.param.0.path",
        ),
        (
            p("path = \"a..b\"\nvalues = [1.0]"),
            SweepError::BadPath {
                param: 0,
                path: "a..b".into(),
            },
            "sweep.param.0.path",
        ),
        (
            p("path = \"a.b.\"\nvalues = [1.0]"),
            SweepError::BadPath {
                param: 0,
                path: "a.b.".into(),
            },
            "sweep.param.0.path",
        ),
        (
            p("path = \"sweep.mode\"\nvalues = [1.0]"),
            SweepError::SweepsSweep {
                param: 0,
                path: "sweep.mode".into(),
            },
            "sweep.param.0.path",
        ),
        (
            p("path = \"a.b\""),
            SweepError::NoValues { param: 0 },
            "sweep.param.0",
        ),
        (
            p("path = \"a.b\"\nvalues = []"),
            SweepError::EmptyValues { param: 0 },
            "sweep.param.0.values",
        ),
        (
            p("path = \"a.b\"\nvalues = [1.0, nan]"),
            SweepError::NonFinite {
                param: 0,
                key: "values.1".into(),
                value: f64::NAN,
            },
            "sweep.param.0.values.1",
        ),
        (
            p("path = \"a.b\"\nvalues = [1.0]\nsteps = 3"),
            SweepError::ValuesAndRange {
                param: 0,
                key: "steps",
            },
            "sweep.param.0.steps",
        ),
        (
            p("path = \"a.b\"\nfrom = 1.0\nsteps = 3"),
            SweepError::IncompleteRange {
                param: 0,
                key: "to",
            },
            "sweep.param.0",
        ),
        (
            p("path = \"a.b\"\nfrom = 1.0\nto = 2.0"),
            SweepError::IncompleteRange {
                param: 0,
                key: "steps",
            },
            "sweep.param.0",
        ),
        (
            p("path = \"a.b\"\nfrom = 1.0\nto = inf\nsteps = 2"),
            SweepError::NonFinite {
                param: 0,
                key: "to".into(),
                value: f64::INFINITY,
            },
            "sweep.param.0.to",
        ),
        (
            p("path = \"a.b\"\nfrom = 1.0\nto = 2.0\nsteps = 0"),
            SweepError::ZeroSteps { param: 0 },
            "sweep.param.0.steps",
        ),
        (
            p("path = \"a.b\"\nfrom = 1.0\nto = 2.0\nsteps = 1"),
            SweepError::SinglePointRange {
                param: 0,
                from: 1.0,
                to: 2.0,
            },
            "sweep.param.0.steps",
        ),
        (
            p("path = \"a.b\"\nfrom = 0.0\nto = 2.0\nsteps = 3\nscale = \"log\""),
            SweepError::LogNonPositive {
                param: 0,
                from: 0.0,
                to: 2.0,
            },
            "sweep.param.0.from",
        ),
        (
            p("path = \"a.b\"\nfrom = -1.0\nto = -2.0\nsteps = 3\nscale = \"log\""),
            SweepError::LogNonPositive {
                param: 0,
                from: -1.0,
                to: -2.0,
            },
            "sweep.param.0.from",
        ),
        (
            format!(
                "{}{}",
                p("path = \"a.b\"\nvalues = [1.0]"),
                p("path = \"a.b\"\nvalues = [2.0]")
            ),
            SweepError::DuplicatePath {
                param: 1,
                first: 0,
                path: "a.b".into(),
            },
            "sweep.param.1.path",
        ),
        (
            p("path = \"a.b\"\nfrom = 1.0\nto = 2.0\nsteps = 1000000"),
            SweepError::TooManyPoints {
                count: 1_000_000,
                max: MAX_SWEEP_POINTS,
            },
            "sweep",
        ),
        (
            format!(
                "{}{}",
                p("path = \"a.b\"\nfrom = 1.0\nto = 2.0\nsteps = 1000"),
                p("path = \"a.c\"\nfrom = 1.0\nto = 2.0\nsteps = 1000")
            ),
            SweepError::TooManyPoints {
                count: 1_000_000,
                max: MAX_SWEEP_POINTS,
            },
            "sweep",
        ),
    ];
    for (text, want, key) in cases {
        let got = parse(&text).unwrap_err();
        // NaN != NaN: compare the messages, which carry every field.
        assert_eq!(got.to_string(), want.to_string(), "{text}");
        assert_eq!(got.key().as_deref(), Some(key), "{text}");
    }
}

#[test]
fn unknown_keys_and_bad_names_are_rejected_by_serde() {
    for text in [
        "[sweep]\nmodee = \"zip\"\n",
        "[sweep]\nmode = \"cartesian\"\n",
        "[[sweep.param]]\npath = \"a.b\"\nvalue = [1.0]\n",
        "[[sweep.param]]\npath = \"a.b\"\nfrom = 1.0\nto = 2.0\nsteps = 3\nscale = \"ln\"\n",
        "[[sweep.param]]\npath = \"a.b\"\nfrom = 1.0\nto = 2.0\nsteps = -3\n",
    ] {
        assert!(toml::from_str::<toml::Table>(text).is_ok());
        let table: toml::Table = toml::from_str(text).unwrap();
        let raw: Result<RawSweep, _> = table["sweep"].clone().try_into();
        assert!(raw.is_err(), "{text}");
    }
}
