//! Helpers shared by the CLI test modules.

use std::process::Command;

/// The `magsonde` binary under test.
pub fn magsonde() -> Command {
    Command::new(env!("CARGO_BIN_EXE_magsonde"))
}

/// 2 sweep points × 1700 trials = 4 chunks of 500 (the last partial) each;
/// two estimators (one with the joint fit); per-trial output.
pub const TWO_POINT_SCENARIO: &str = r#"
name = "cli"
[sensor]
bias = 88.77
scale_factor_axial = 82.0
scale_factor_transverse = 69.5
mount_deg = 75.0
noise = { sigma = 0.5 }
bandwidth = { model = "first_order", cutoff_hz = 16.0 }
[experiment]
field = 0.46
angles_deg = [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0]
spin_hz = 10.0
sample_rate_hz = 160.0
cycles = 2
[monte_carlo]
trials = 1700
per_trial_output = true
[[analysis.estimator]]
name = "report"
[[analysis.estimator]]
name = "sine"
level = "sine3"
amplitude = "sine3"
joint = true
[sweep]
[[sweep.param]]
path = "experiment.spin_hz"
values = [5.0, 10.0]
"#;
