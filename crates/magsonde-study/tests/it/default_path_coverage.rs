//! The recorded-experiment workflow with its **default options** on recordings from an
//! independent generator (this file: closed forms, its own random numbers, written as CSV
//! text and read back by the lab-file reader; nothing from magsonde-sim), one case per
//! situation that real rigs produce (issue 21's acceptance list):
//!
//! | case | sensor | truth checked | expected verdict |
//! |---|---|---|---|
//! | (a) | first order, fc = 15 Hz, read-out delay 2 ms | fc | rolloff |
//! | (b) | second-order Butterworth, fc = 25 Hz | fc | rolloff |
//! | (c) | first order 16 Hz and a mount error (73° for a nominal 75°) | fc, mount | rolloff |
//! | (d) | mount error only, 77° for a nominal 75° (R = 1.162 > 1) | mount | constant |
//! | (e) | first order 16 Hz, unknown encoder offset 137° | fc | rolloff |
//! | (f) | first order 16 Hz, sampling instants jittered by 20 µs at 1 kHz | fc | rolloff |
//!
//! The generator writes the analog steady state of a single-axis sensor on a body spinning
//! at `f` (each record's rate spread by 0.2 %), with white noise and rounding to ADC counts:
//!
//! ```text
//! y(t) = b + Sf|M| cos θ₂′ cos θm + Sf|M| sin θ₂′ sin θm · c|H(f)| · sin(θs(t − τ) + ∠H(f))
//! θs(t) = 2π f t + ψ,   roll_deg = deg(θs(t) + encoder offset) mod 360
//! ```
//!
//! For each case, over [`SEEDS`] recordings, the verdict must be right in at least 90 % and
//! each true value inside the chosen model's 95 % interval in at least 90 % (the figures
//! are printed with `--nocapture`; `COVERAGE_DEBUG=1` also prints every recording's
//! verdict, `COVERAGE_SEEDS=N` runs N recordings).

use std::f64::consts::TAU;
use std::path::Path;

use magsonde_est::calib::SensorGeometry;
use magsonde_est::rate_models::{Explanation, ParamName, RateAnalysis};
use magsonde_study::input::{self, Data};
use magsonde_study::recorded::{RecordedConfig, analyze_recording};

/// Recordings per case (at 95 % true coverage the binomial SD of the observed share is
/// 1.5 %, so ≥ 90 % holds by chance with near certainty; at 40 seeds it would not).
const SEEDS: u64 = 200;
/// The fewest recordings (of [`SEEDS`]) with the right verdict, and with each truth inside
/// its interval: 90 %.
const MIN_OK: usize = 180;
/// Nominal mount angle θ₂ (degrees).
const NOMINAL_MOUNT_DEG: f64 = 75.0;

/// The analog sensor of one case.
#[derive(Debug, Clone, Copy)]
enum Filter {
    /// No roll-off.
    None,
    /// First order at fc (Hz).
    First(f64),
    /// Second-order Butterworth at fc (Hz).
    Butterworth2(f64),
}

impl Filter {
    /// `H(j2πf)` as (gain, phase in radians, ≤ 0).
    fn response(self, f: f64) -> (f64, f64) {
        match self {
            Filter::None => (1.0, 0.0),
            Filter::First(fc) => {
                let x = f / fc;
                (1.0 / (1.0 + x * x).sqrt(), -x.atan())
            }
            Filter::Butterworth2(fc) => {
                let x = f / fc;
                let z = std::f64::consts::FRAC_1_SQRT_2;
                let (re, im) = (1.0 - x * x, 2.0 * z * x);
                (1.0 / re.hypot(im), -im.atan2(re))
            }
        }
    }
}

/// One generated situation.
#[derive(Debug, Clone, Copy)]
struct Case {
    name: &'static str,
    filter: Filter,
    /// True mount angle θ₂′ (degrees).
    mount_deg: f64,
    /// Read-out delay τ (s).
    delay_s: f64,
    /// Encoder offset of the roll reference (degrees).
    encoder_offset_deg: f64,
    /// Sample rate (Hz).
    fs: f64,
    /// SD of the sampling instants (s); the file holds the true (jittered) instants.
    time_jitter_s: f64,
    /// The verdict that is right.
    expected: Explanation,
}

const BASE: Case = Case {
    name: "",
    filter: Filter::First(16.0),
    mount_deg: NOMINAL_MOUNT_DEG,
    delay_s: 0.0,
    encoder_offset_deg: 7.0,
    fs: 200.0,
    time_jitter_s: 0.0,
    expected: Explanation::Rolloff,
};

/// SplitMix64 with Box–Muller normals: the generator's own random numbers.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
    }
}

/// The recording of `case` for `seed` as the CSV text a logger would write.
fn csv(case: &Case, seed: u64) -> String {
    let mut rng = Rng(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0x5EED);
    let (bias, sf, field, sigma, cycles) = (128.0, 180.0, 0.46, 0.5, 3.0);
    let th2 = case.mount_deg.to_radians();
    let mut out = String::from("record,angle_deg,spin_hz,t_s,output,roll_deg\n");
    let mut record = 0;
    for f0 in [2.0, 5.0, 10.0, 20.0] {
        for k in 0..12 {
            let angle = 30.0 * f64::from(k);
            let f: f64 = f0 * (1.0 + 0.002 * (2.0 * rng.uniform() - 1.0));
            let f = (f * 1e6).round() / 1e6;
            let n = (cycles * case.fs / f).round() as usize;
            let psi = TAU * rng.uniform();
            let (g, ph) = case.filter.response(f);
            let tm = angle.to_radians();
            for i in 0..n {
                let t = i as f64 / case.fs + case.time_jitter_s * rng.normal();
                let ths = TAU * f * t + psi;
                let y = bias
                    + sf * field * th2.cos() * tm.cos()
                    + sf * field
                        * th2.sin()
                        * tm.sin()
                        * g
                        * (ths - TAU * f * case.delay_s + ph).sin()
                    + sigma * rng.normal();
                let adc = y.round().clamp(0.0, 255.0);
                let roll = (ths + case.encoder_offset_deg.to_radians())
                    .to_degrees()
                    .rem_euclid(360.0);
                out.push_str(&format!("{record},{angle},{f},{t:.9},{adc},{roll:.6}\n"));
            }
            record += 1;
        }
    }
    out
}

/// The default analysis of one recording.
fn analyze(case: &Case, seed: u64) -> RateAnalysis {
    let text = csv(case, seed);
    let name = format!("{}-{seed}.csv", case.name);
    let Data::Series(records) = input::parse(Path::new(&name), &text).unwrap() else {
        panic!("{name}: not read as a time series");
    };
    let cfg = RecordedConfig::new(SensorGeometry::Inclined {
        mount_deg: NOMINAL_MOUNT_DEG,
    });
    let a = analyze_recording(&records, &cfg).unwrap_or_else(|e| panic!("{name}: {e}"));
    a.frequency.unwrap()
}

/// Whether `truth` lies inside the chosen model's interval of `param`.
fn covers(a: &RateAnalysis, param: ParamName, truth: f64) -> bool {
    let Some(p) = a
        .verdict
        .model
        .and_then(|m| a.model(m))
        .and_then(|m| m.params.get(param))
    else {
        return false;
    };
    match p.ci {
        [Some(lo), Some(hi)] => lo <= truth && truth <= hi,
        [Some(lo), None] => lo <= truth,
        _ => false,
    }
}

/// Runs `case` over [`SEEDS`] recordings (or `COVERAGE_SEEDS`); the truth is
/// `(param, value)` pairs, each counted on its own: inside the interval of the verdict's
/// model (none for `undecided` or `misfit`, which then counts as not covered).
fn check(case: Case, truths: &[(ParamName, f64)]) {
    let seeds: u64 = std::env::var("COVERAGE_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(SEEDS);
    let mut right = 0;
    let mut inside = vec![0usize; truths.len()];
    for seed in 0..seeds {
        let a = analyze(&case, 7000 + seed);
        if std::env::var_os("COVERAGE_DEBUG").is_some() {
            eprintln!(
                "{} {seed}: {:?} {:?}: {:?}",
                case.name, a.verdict.explanation, a.verdict.model, a.verdict.reason
            );
        }
        right += usize::from(a.verdict.explanation == case.expected);
        for (n, &(p, v)) in inside.iter_mut().zip(truths) {
            *n += usize::from(covers(&a, p, v));
        }
    }
    let min = usize::try_from(seeds).unwrap_or(usize::MAX) * MIN_OK / SEEDS as usize;
    let covered: Vec<String> = truths
        .iter()
        .zip(&inside)
        .map(|((p, v), n)| format!("{p} = {v} inside in {n}/{seeds}"))
        .collect();
    println!(
        "{}: verdict {:?} in {right}/{seeds}; {}",
        case.name,
        case.expected,
        covered.join(", ")
    );
    assert!(
        right >= min,
        "{}: right verdict in {right}/{seeds}",
        case.name
    );
    for (c, n) in covered.iter().zip(&inside) {
        assert!(*n >= min, "{}: {c}", case.name);
    }
}

#[test]
fn a_first_order_sensor_with_a_read_out_delay() {
    let case = Case {
        name: "a-delay",
        filter: Filter::First(15.0),
        delay_s: 0.002,
        ..BASE
    };
    check(case, &[(ParamName::CutoffHz, 15.0)]);
}

#[test]
fn b_a_second_order_butterworth_sensor() {
    let case = Case {
        name: "b-butterworth",
        filter: Filter::Butterworth2(25.0),
        ..BASE
    };
    check(case, &[(ParamName::CutoffHz, 25.0)]);
}

#[test]
fn c_a_roll_off_and_a_mount_error_together() {
    let case = Case {
        name: "c-rolloff-and-mount",
        mount_deg: 73.0,
        ..BASE
    };
    check(
        case,
        &[(ParamName::CutoffHz, 16.0), (ParamName::MountDeg, 73.0)],
    );
}

#[test]
fn d_a_mount_error_that_gives_a_ratio_above_one() {
    let case = Case {
        name: "d-mount-above-one",
        filter: Filter::None,
        mount_deg: 77.0,
        expected: Explanation::Constant,
        ..BASE
    };
    check(case, &[(ParamName::MountDeg, 77.0)]);
}

#[test]
fn e_an_unknown_encoder_offset() {
    let case = Case {
        name: "e-encoder-offset",
        encoder_offset_deg: 137.0,
        ..BASE
    };
    check(case, &[(ParamName::CutoffHz, 16.0)]);
}

#[test]
fn f_sampling_instants_with_jitter() {
    let case = Case {
        name: "f-jitter",
        fs: 1000.0,
        time_jitter_s: 20e-6,
        ..BASE
    };
    check(case, &[(ParamName::CutoffHz, 16.0)]);
}
