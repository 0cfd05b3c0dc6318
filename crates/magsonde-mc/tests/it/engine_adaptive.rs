//! Adaptive stopping (JCGM 101 §7.9) reaches the requested tolerance. The
//! per-trial estimates are collected through the observer and the stopping
//! criterion is recomputed here from them, independently of `adaptive.rs`.

use magsonde_mc::analysis::Quantity;
use magsonde_mc::engine::{EngineConfig, Observer, TrialRow, run};
use magsonde_mc::scenario::Scenario;
use magsonde_mc::stats::quantile_type7;

struct Collect(Vec<f64>);

impl Observer for Collect {
    fn wants_trial_rows(&self) -> bool {
        true
    }
    fn trial_rows(&mut self, rows: &[TrialRow]) -> Result<(), String> {
        for r in rows.iter().filter(|r| r.quantity.name() == "sf_average") {
            self.0.push(r.estimate.ok_or("failed trial")?.value);
        }
        Ok(())
    }
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

/// max over the four block statistics of 2 s_z = 2 sd(z⁽¹⁾…z⁽ʰ⁾)/√h.
fn two_s(values: &[f64], m: usize) -> f64 {
    let blocks: Vec<&[f64]> = values.chunks(m).collect();
    let h = blocks.len() as f64;
    let mut stats = [vec![], vec![], vec![], vec![]];
    for b in &blocks {
        let (mean, sd) = mean_sd(b);
        let mut s = b.to_vec();
        s.sort_by(f64::total_cmp);
        stats[0].push(mean);
        stats[1].push(sd);
        stats[2].push(quantile_type7(&s, 0.025).unwrap().unwrap());
        stats[3].push(quantile_type7(&s, 0.975).unwrap().unwrap());
    }
    stats
        .iter()
        .map(|z| 2.0 * mean_sd(z).1 / h.sqrt())
        .fold(0.0, f64::max)
}

#[test]
fn adaptive_run_stops_when_the_tolerance_is_reached() {
    let delta = 0.01;
    let m = 1000;
    let text = format!(
        r#"
[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0
noise = {{ sigma = 0.5 }}
[experiment]
field = 0.46
angles_deg = [0.0, 45.0, 90.0, 135.0, 180.0]
spin_hz = 10.0
sample_rate_hz = 160.0
cycles = 2
[monte_carlo.adaptive]
tolerance = {delta}
block_size = {m}
max_trials = 100000
quantities = ["report.sf_average"]
"#
    );
    let sc = Scenario::parse("adaptive.toml", &text).unwrap();
    let mut obs = Collect(Vec::new());
    let r = run(&sc.points().unwrap(), &EngineConfig::default(), &mut obs).unwrap();
    let p = &r.points[0];
    let a = p.adaptive.expect("adaptive outcome");
    assert!(
        a.stabilized,
        "stopped by max_trials after {} blocks",
        a.blocks
    );
    assert_eq!(p.trials, (a.blocks * m) as u64);
    assert_eq!(obs.0.len() as u64, p.trials);
    // Reached: 2 s_z ≤ δ for all four statistics after h blocks ...
    let reached = two_s(&obs.0, m);
    assert!(reached <= delta, "2 s_z = {reached} > δ = {delta}");
    // ... and not one block earlier (the rule stops at the first such h ≥ 2).
    if a.blocks > 2 {
        let before = two_s(&obs.0[..(a.blocks - 1) * m], m);
        assert!(
            before > delta,
            "already reached after {} blocks",
            a.blocks - 1
        );
    }
    // The summary is over all h·M trials.
    let row = p
        .rows
        .iter()
        .find(|x| x.quantity == Quantity::SfAverage)
        .unwrap();
    assert_eq!(row.n, p.trials);
    println!(
        "blocks {}, trials {}, 2 s_z = {reached}",
        a.blocks, p.trials
    );
}
