//! The typed design scenario (`design::check::design_scenario`, built with
//! the scenario's setters) equals the scenario the raw mirror gives when the
//! same edits are written into it and validated again as a whole.

use magsonde_mc::scenario::Scenario;
use magsonde_mc::scenario::raw::{
    RawAnalysis, RawAngles, RawBandwidth, RawEstimator, RawFilterModel, RawMonteCarlo,
};
use magsonde_study::design::check::{DESIGN_ESTIMATOR, DesignEdit, FilterEdit, design_scenario};

/// An inclined sensor with every bandwidth and record setting given, an
/// adaptive rule, two estimators and a sweep.
const EDGE: &str = r#"
name = "edge"
[sensor]
bias = 88.77
scale_factor_axial = 82.0
scale_factor_transverse = 80.0
mount_deg = 75.0
true_mount_deg = 75.5
tilt_deg = 0.3
bias_drift_per_s = 0.01
bandwidth = { model = "first_order", cutoff_hz = 60.0, discretization = "matched", oversample = 4, settle_s = 0.01, initial = "rest" }
noise = { sigma = 0.7, placement = "before_filter" }
adc = { bits = 10, min = 0.0, max = 256.0 }
[experiment]
field = 0.46
angles_deg = { evenly = 7, from = 0.0, to = 180.0 }
spin_hz = 10.0
sample_rate_hz = 500.0
cycles = 5
warmup_samples = 50
roll_phase_deg = "random"
jitter_s = 1e-6
angle_offset_deg = 0.2
[monte_carlo]
trials = 1000
seed = 7011
per_trial_output = true
adaptive = { significant_digits = 2, block_size = 100, quantities = ["fit.ratio"] }
[[analysis.estimator]]
name = "fit"
level = "sine3"
amplitude = "rms"
outliers = "huber:1.345"
conf_level = 0.9
joint = true
[[analysis.estimator]]
name = "second"
[sweep]
param = [{ path = "sensor.noise.sigma", values = [0.5, 0.9] }]
"#;

/// An orthogonal sensor with a second-order filter and a record in samples.
const ORTHOGONAL: &str = r#"
[sensor]
bias = 1.0
scale_factor = 50.0
mount_deg = 90.0
bandwidth = { model = "second_order", cutoff_hz = 40.0, damping = 0.6, discretization = "bilinear", oversample = 2 }
noise = { density = 0.05 }
[experiment]
field = 0.5
angles_deg = [0.0, 90.0]
spin_hz = 5.0
sample_rate_hz = 200.0
samples = 300
roll_phase_deg = 12.0
"#;

/// The base scenarios: the three design scenarios and the two above.
fn bases() -> Vec<Scenario> {
    let mut out = Vec::new();
    for name in ["ds2-bench", "ds2-low-noise", "ds2-sine3-short"] {
        let path = format!(
            "{}/../../scenarios/design/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let text = std::fs::read_to_string(&path).unwrap();
        out.push(Scenario::parse(&path, &text).unwrap());
    }
    out.push(Scenario::parse("edge.toml", EDGE).unwrap());
    out.push(Scenario::parse("orthogonal.toml", ORTHOGONAL).unwrap());
    out
}

/// The design scenario as the raw mirror gives it: the edits written into
/// the resolved raw scenario, validated again by `Scenario::from_raw`.
fn through_raw(base: &Scenario, edit: &DesignEdit<'_>) -> Scenario {
    let mut raw = base.resolved().clone();
    raw.sweep = None;
    raw.experiment.angles_deg = Some(RawAngles::List(edit.angles_deg.to_vec()));
    raw.experiment.records_per_angle = Some(1);
    if let Some(f) = edit.spin_hz {
        raw.experiment.spin_hz = f;
    }
    raw.monte_carlo = Some(RawMonteCarlo {
        trials: Some(edit.trials),
        seed: Some(edit.seed),
        per_trial_output: Some(false),
        adaptive: None,
    });
    let first = raw.analysis.as_ref().unwrap().estimator.as_ref().unwrap()[0].clone();
    raw.analysis = Some(RawAnalysis {
        estimator: Some(vec![RawEstimator {
            name: Some(DESIGN_ESTIMATOR.into()),
            outliers: Some("none".into()),
            conf_level: Some(0.95),
            joint: Some(false),
            ..first
        }]),
    });
    let s = &mut raw.sensor;
    if let Some(r) = edit.sf_ratio {
        let sf1 = s.scale_factor_axial.unwrap();
        s.scale_factor = None;
        s.scale_factor_axial = Some(sf1);
        s.scale_factor_transverse = Some(r * sf1);
    }
    if let Some(m) = edit.true_mount_deg {
        s.true_mount_deg = Some(m);
    }
    match edit.filter {
        FilterEdit::Keep => {}
        FilterEdit::None => {
            s.bandwidth = Some(RawBandwidth::default());
        }
        FilterEdit::FirstOrder(fc) => {
            let old = s.bandwidth.clone().unwrap();
            s.bandwidth = Some(RawBandwidth {
                model: RawFilterModel::FirstOrder,
                cutoff_hz: Some(fc),
                damping: None,
                order: None,
                ..old
            });
        }
    }
    Scenario::from_raw(&format!("{} (design)", base.name), "", raw).unwrap()
}

#[test]
fn the_typed_design_scenario_is_the_one_the_raw_mirror_gives() {
    let angles = [0.0, 60.0, 120.0, 180.0, 90.0, 90.0];
    let filters = [
        FilterEdit::Keep,
        FilterEdit::None,
        FilterEdit::FirstOrder(16.0),
    ];
    for base in bases() {
        for &filter in &filters {
            for spin_hz in [None, Some(4.8), Some(32.0)] {
                for (sf_ratio, true_mount_deg) in [(None, None), (Some(0.93), Some(73.25))] {
                    let edit = DesignEdit {
                        filter,
                        spin_hz,
                        sf_ratio,
                        true_mount_deg,
                        ..DesignEdit::new(&angles, 37, 99)
                    };
                    let typed = design_scenario(&base, &edit).unwrap();
                    assert_eq!(typed, through_raw(&base, &edit), "{} {edit:?}", base.name);
                    assert_eq!(
                        typed.resolved_toml().unwrap(),
                        through_raw(&base, &edit).resolved_toml().unwrap()
                    );
                }
            }
        }
    }
}

#[test]
fn an_invalid_edit_names_the_key_as_the_raw_mirror_does() {
    let base = &bases()[0];
    let angles = [0.0, 90.0];
    for (edit, key) in [
        (
            DesignEdit {
                spin_hz: Some(-1.0),
                ..DesignEdit::new(&angles, 5, 1)
            },
            "experiment.spin_hz",
        ),
        (
            DesignEdit {
                filter: FilterEdit::FirstOrder(0.0),
                ..DesignEdit::new(&angles, 5, 1)
            },
            "sensor.bandwidth.cutoff_hz",
        ),
        (
            DesignEdit {
                true_mount_deg: Some(190.0),
                ..DesignEdit::new(&angles, 5, 1)
            },
            "sensor.true_mount_deg",
        ),
        (DesignEdit::new(&angles, 0, 1), "monte_carlo.trials"),
        (DesignEdit::new(&[], 5, 1), "experiment.angles_deg"),
    ] {
        let err = design_scenario(base, &edit).unwrap_err().to_string();
        assert!(err.contains(&format!("key `{key}`")), "{err}");
        assert!(err.starts_with("ds2-bench (design)"), "{err}");
    }
}
