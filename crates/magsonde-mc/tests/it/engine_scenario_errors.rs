//! Errors in the `[analysis]`, `[monte_carlo.adaptive]` and `[sweep]` tables
//! name the file, the line and the key.

use magsonde_mc::scenario::Scenario;

const BASE: &str = "[sensor]\nbias = 1.0\nscale_factor = 2.0\nmount_deg = 75.0\n\
[experiment]\nfield = 0.5\nangles_deg = [0.0, 90.0, 180.0]\nspin_hz = 10.0\n\
sample_rate_hz = 160.0\ncycles = 2\n";

#[test]
fn new_tables_report_file_line_and_key() {
    // (extra text, expected line, expected key)
    let cases: &[(&str, usize, &str)] = &[
        (
            "[[analysis.estimator]]\nlevel = \"p2p\"\n",
            12,
            "analysis.estimator.0.level",
        ),
        (
            "[[analysis.estimator]]\namplitude = \"mean\"\n",
            12,
            "analysis.estimator.0.amplitude",
        ),
        (
            "[[analysis.estimator]]\noutliers = \"median\"\n",
            12,
            "analysis.estimator.0.outliers",
        ),
        (
            "[[analysis.estimator]]\nconf_level = 1.5\n",
            12,
            "analysis.estimator.0.conf_level",
        ),
        (
            "[[analysis.estimator]]\nname = \"a\"\n[[analysis.estimator]]\nname = \"a\"\n",
            14,
            "analysis.estimator.1.name",
        ),
        (
            "[[analysis.estimator]]\nsmooth = 1\n",
            12,
            "analysis.estimator.0.smooth",
        ),
        (
            "[monte_carlo.adaptive]\nsignificant_digits = 0\n",
            12,
            "monte_carlo.adaptive.significant_digits",
        ),
        (
            "[monte_carlo.adaptive]\ntolerance = -1.0\n",
            12,
            "monte_carlo.adaptive.tolerance",
        ),
        (
            "[monte_carlo.adaptive]\ntolerance = 0.1\nblock_size = 100\nmax_trials = 150\n",
            14,
            "monte_carlo.adaptive.max_trials",
        ),
        (
            "[monte_carlo.adaptive]\ntolerance = 0.1\nquantities = [\"report.nope\"]\n",
            13,
            "monte_carlo.adaptive.quantities.0",
        ),
        (
            "[[sweep.param]]\npath = \"experiment.spin_hz\"\nvalues = []\n",
            13,
            "sweep.param.0.values",
        ),
        (
            "[[sweep.param]]\npath = \"experiment.spin_hz\"\nfrom = 1.0\nto = 2.0\nsteps = 0\n",
            15,
            "sweep.param.0.steps",
        ),
    ];
    for (extra, line, key) in cases {
        let text = format!("{BASE}{extra}");
        let err = Scenario::parse("s.toml", &text).expect_err(extra);
        assert_eq!(err.file, "s.toml");
        assert_eq!(err.key.as_deref(), Some(*key), "{extra}: {err}");
        assert_eq!(err.line, Some(*line), "{extra}: {err}");
    }
    // A swept value the typed validation rejects names the sweep parameter.
    let text =
        format!("{BASE}[[sweep.param]]\npath = \"sensor.noise.sigma\"\nvalues = [0.1, -0.1]\n");
    let sc = Scenario::parse("s.toml", &text).unwrap();
    let err = sc.points().expect_err("negative sigma");
    assert_eq!(err.key.as_deref(), Some("sweep.param.0.values"), "{err}");
    assert_eq!(err.line, Some(13));
    assert!(
        err.message
            .contains("sweep point 1 sets `sensor.noise.sigma` = -0.1"),
        "{err}"
    );
    // A misspelt swept path is an unknown key at that point.
    let text = format!("{BASE}[[sweep.param]]\npath = \"experiment.spin_hzz\"\nvalues = [1.0]\n");
    let err = Scenario::parse("s.toml", &text)
        .unwrap()
        .points()
        .expect_err("typo");
    assert_eq!(err.key.as_deref(), Some("sweep.param.0.values"), "{err}");
    assert!(err.message.contains("spin_hzz"), "{err}");
}
