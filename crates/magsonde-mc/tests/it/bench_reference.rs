//! The hand-written reference loop of `magsonde bench` computes the same
//! thing as the engine: over a few hundred trials (different streams: the
//! engine's seed vs another seed of the loop) the means and spreads of
//! Sf_avg, Sf_p2p and their ratio agree within the Monte Carlo standard
//! error, and the ratio sits just below the filter's |H(f_spin)| (the
//! engine's own closed-form checks are in engine_truth.rs).

use magsonde_mc::bench::ReferenceWorkload;
use magsonde_mc::engine::{EngineConfig, NoObserver, run};
use magsonde_mc::scenario::Scenario;

mod tol {
    /// Allowed |difference of means| in combined MC standard errors.
    pub const SE: f64 = 4.5;
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s2 = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, s2.sqrt())
}

#[test]
fn reference_loop_agrees_with_the_engine() {
    let trials = 400u64;
    let text = include_str!("../../../../scenarios/bench/report-mc.toml")
        .replace("trials = 200000", &format!("trials = {trials}"));
    let sc = Scenario::parse("report-mc.toml", &text).unwrap();
    let res = run(
        &sc.points().unwrap(),
        &EngineConfig::default(),
        &mut NoObserver,
    )
    .unwrap();
    let rows = &res.points[0].rows;
    let get = |q: &str| rows.iter().find(|r| r.quantity.name() == q).unwrap();

    let w = ReferenceWorkload::report_mc();
    let t: Vec<_> = (0..trials).map(|i| w.trial(12_345, i)).collect();
    let cols: [(&str, Vec<f64>); 3] = [
        ("sf_average", t.iter().map(|x| x.sf_average).collect()),
        ("sf_amplitude", t.iter().map(|x| x.sf_amplitude).collect()),
        ("ratio", t.iter().map(|x| x.ratio).collect()),
    ];
    for (q, v) in cols {
        let (m, sd) = mean_sd(&v);
        let e = get(q);
        assert_eq!(e.n, trials);
        let (em, esd) = (e.mean.unwrap(), e.sd.unwrap());
        let se = ((sd * sd + esd * esd) / trials as f64).sqrt();
        assert!(
            (m - em).abs() <= tol::SE * se,
            "{q}: loop {m} ± {sd}, engine {em} ± {esd}, se {se}"
        );
        // Same spread too (within 25 %: 400 trials give sd to about ±7 %).
        assert!((sd / esd - 1.0).abs() < 0.25, "{q}: sd {sd} vs {esd}");
    }
    // The ratio is the filter's discrete gain |H| = 0.848 less a little: the
    // noise bias of (max − min)/2 is largest for the smallest amplitudes
    // (more samples near the crest compete), so it tilts the amplitude line
    // down rather than shifting it.
    let gain = res.points[0].filter.spin_gain;
    let ratio = get("ratio").mean.unwrap();
    assert!(
        ratio < gain && ratio > gain - 0.05,
        "ratio {ratio}, gain {gain}"
    );
}

/// The lock-step loop runs the same model on the same streams as the serial
/// loop, with the same expressions per record: it gives the same trials
/// (exactly, here; the doc comment allows the last bits of the phasor).
#[test]
fn lockstep_loop_equals_the_serial_loop() {
    let w = ReferenceWorkload::report_mc();
    for trial in 0..20 {
        let (a, b) = (w.trial(7, trial), w.trial_lockstep(7, trial));
        for (x, y) in [
            (a.sf_average, b.sf_average),
            (a.sf_amplitude, b.sf_amplitude),
            (a.ratio, b.ratio),
        ] {
            assert!(
                (x - y).abs() <= 1e-12 * x.abs(),
                "trial {trial}: {x} vs {y}"
            );
        }
    }
    // A record count that is not a multiple of the lanes takes the
    // remainder one record at a time.
    let mut w13 = ReferenceWorkload::report_mc();
    w13.angles_deg.push(100.0);
    let (a, b) = (w13.trial(7, 3), w13.trial_lockstep(7, 3));
    assert!((a.ratio - b.ratio).abs() <= 1e-12 * a.ratio.abs());
}

/// The engine on the portable kernel and on the default one (AVX2 where
/// the processor has it, `magsonde_sim::cpu`) gives the same run, bit for
/// bit, on the benchmark workload (quantized 8-bit records, four lanes per
/// kernel call) and on a scenario with a second-order filter and a
/// bipolar ADC with ties on its grid.
#[test]
fn engine_results_do_not_depend_on_the_kernel_path() {
    use magsonde_sim::CpuPath;
    let report = include_str!("../../../../scenarios/bench/report-mc.toml")
        .replace("trials = 200000", "trials = 300");
    let second_order = r#"
[sensor]
bias = 0.0
scale_factor_axial = 8.0
scale_factor_transverse = 8.0
mount_deg = 60.0
bandwidth = { model = "second_order", cutoff_hz = 25.0, damping = 0.6 }
noise = { sigma = 0.3 }
adc = { lsb = 0.5, min = -10.0, max = 10.0 }
[experiment]
field = 1.0
angles_deg = [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0, 210.0, 240.0]
spin_hz = 12.0
sample_rate_hz = 400.0
cycles = 3
[monte_carlo]
trials = 200
[[analysis.estimator]]
name = "report"
"#;
    for (name, text) in [
        ("report-mc.toml", report.as_str()),
        ("second-order.toml", second_order),
    ] {
        let points = Scenario::parse(name, text).unwrap().points().unwrap();
        let run_on = |cpu| {
            let cfg = EngineConfig {
                cpu,
                ..EngineConfig::default()
            };
            format!("{:?}", run(&points, &cfg, &mut NoObserver).unwrap())
        };
        assert_eq!(run_on(CpuPath::Auto), run_on(CpuPath::Portable), "{name}");
    }
}
