//! `Discretization::Analog`: the record is the analog filter's output at the sampling
//! instants. Checked against a different code path, the zero-order-hold state-space
//! recursion at a high oversampling factor k, whose distance from the analog response is
//! the hold's half-step delay `T/2 = 1/(2 k fs)` plus O(T²) (the filter module's docs):
//! after removing that delay, the two records agree to O(T²); a linear bias drift leaves
//! the analog filter delayed by the DC group delay. The closed form's preconditions are
//! refused with an error naming the discretization.

use magsonde_sim::{
    Bandwidth, Discretization, Noise, NoisePlacement, RecordKey, RecordLength, RecordSpec,
    RollPhase, SimError, Simulator, Transfer,
};

/// fs = 200 Hz, as the recorded scenarios; 10 Hz spin; random-looking fixed roll phase.
fn spec(spin_hz: f64, k: u32) -> RecordSpec {
    RecordSpec::new(0.46, spin_hz, 200.0, RecordLength::Samples(300))
        .and_then(|s| s.with_oversampling(k))
        .and_then(|s| s.with_settling_s(3.0))
        .and_then(|s| s.with_roll_phase(RollPhase::FixedRad(1.1)))
        .unwrap()
}

fn filtered(bw: Bandwidth, disc: Discretization, spec: RecordSpec, drift: f64) -> Vec<f64> {
    let mut sensor = crate::common::sensor75().with_bandwidth(bw, disc);
    sensor.transfer = Transfer::new(88.77, 82.0)
        .and_then(|t| t.with_bias_drift(drift))
        .unwrap();
    let sim = Simulator::new(sensor, spec).unwrap();
    sim.simulate_record(60.0, &mut RecordKey::default().rng())
        .unwrap()
        .filtered
}

/// The analog record is the ZOH record at k = 400 advanced by the hold's half step,
/// `y_analog(t) ≈ y_zoh(t + T/2)`: the level, amplitude and phase of a least-squares sine
/// fit to each record agree once the phase of the half step is added.
#[test]
fn analog_output_is_the_limit_of_the_oversampled_hold() {
    let bws = [
        Bandwidth::first_order(16.0).unwrap(),
        Bandwidth::second_order(16.0, 0.3).unwrap(),
        Bandwidth::butterworth(3, 12.0).unwrap(),
    ];
    for bw in bws {
        for spin in [2.0, 10.0, 20.0] {
            let a = filtered(bw, Discretization::Analog, spec(spin, 1), 0.0);
            let k = 400u32;
            let z = filtered(bw, Discretization::Exact, spec(spin, k), 0.0);
            let (dc_a, amp_a, ph_a) = sine_fit(&a, spin, 200.0);
            let (dc_z, amp_z, ph_z) = sine_fit(&z, spin, 200.0);
            // The hold's half step at the internal rate, as a phase at the spin rate.
            let half_step = std::f64::consts::PI * spin / (200.0 * f64::from(k));
            assert!(
                (dc_a - dc_z).abs() < 1e-9,
                "{bw:?} {spin} Hz: dc {dc_a} vs {dc_z}"
            );
            assert!(
                (amp_a / amp_z - 1.0).abs() < 1e-5,
                "{bw:?} {spin} Hz: amplitude {amp_a} vs {amp_z}"
            );
            let dph = wrap(ph_a - (ph_z + half_step));
            assert!(
                dph.abs() < 1e-5,
                "{bw:?} {spin} Hz: phase differs by {dph} rad"
            );
        }
    }
}

/// A bias drift r (units/s) leaves the analog filter as r·(t − τ₀): the analog record
/// at θm = 60° minus the same record without drift is r·(t_n − τ₀) at every sample.
#[test]
fn a_drift_is_delayed_by_the_dc_group_delay() {
    let drift = 0.7;
    for bw in [
        Bandwidth::first_order(16.0).unwrap(),
        Bandwidth::second_order(9.0, 0.4).unwrap(),
        Bandwidth::butterworth(4, 20.0).unwrap(),
    ] {
        let tau0 = bw.dc_group_delay_s();
        let with = filtered(bw, Discretization::Analog, spec(10.0, 1), drift);
        let without = filtered(bw, Discretization::Analog, spec(10.0, 1), 0.0);
        // The record's time origin is its first kept sample; the drift runs from the start
        // of the simulation, settling included (3 s).
        for (i, (y1, y0)) in with.iter().zip(&without).enumerate() {
            let t = i as f64 / 200.0;
            let d = y1 - y0;
            let want = drift * (t - tau0);
            assert!(
                (d - want).abs() < 1e-9,
                "{bw:?} sample {i}: drift part {d}, expected {want} (τ₀ = {tau0})"
            );
        }
    }
}

/// The closed form needs a constant spin rate, no random walk and no noise before the
/// filter; each is refused with an error that names the discretization.
#[test]
fn analog_refuses_what_its_closed_form_cannot_follow() {
    let bw = Bandwidth::first_order(16.0).unwrap();
    let base = crate::common::sensor75().with_bandwidth(bw, Discretization::Analog);
    let spin_change = spec(10.0, 1).with_spin_rate_change(0.5).unwrap();
    let walk = base.clone().with_noise(
        Noise::white_sigma(0.0)
            .unwrap()
            .with_bias_random_walk(0.1)
            .unwrap(),
    );
    let before = base.clone().with_noise(
        Noise::white_sigma(0.3)
            .unwrap()
            .with_placement(NoisePlacement::BeforeFilter),
    );
    let cases = [
        (base.clone(), spin_change, "a changing spin rate"),
        (walk, spec(10.0, 1), "a bias random walk"),
        (before, spec(10.0, 1), "noise before the filter"),
    ];
    for (sensor, spec, what) in cases {
        match Simulator::new(sensor, spec) {
            Err(SimError::Incompatible { param, reason }) => {
                assert_eq!(param, "discretization");
                assert!(reason.contains(what), "{reason}");
            }
            other => panic!("expected a refusal for {what}, got {other:?}"),
        }
    }
    // After-filter noise, jitter and an ADC are fine.
    let ok = base.with_noise(Noise::white_sigma(0.3).unwrap());
    let jitter = spec(10.0, 1).with_jitter_s(20e-6).unwrap();
    assert!(Simulator::new(ok, jitter).is_ok());
}

/// Least-squares `(dc, amplitude, phase)` of `y ≈ dc + A sin(2π f n/fs + φ)`.
fn sine_fit(y: &[f64], f: f64, fs: f64) -> (f64, f64, f64) {
    let (mut m, mut b) = ([[0.0f64; 3]; 3], [0.0f64; 3]);
    for (i, &v) in y.iter().enumerate() {
        let th = std::f64::consts::TAU * f * i as f64 / fs;
        let x = [1.0, th.sin(), th.cos()];
        for r in 0..3 {
            b[r] += x[r] * v;
            for c in 0..3 {
                m[r][c] += x[r] * x[c];
            }
        }
    }
    let p = solve3(m, b);
    // p1 sin + p2 cos = A sin(θ + φ): A cos φ = p1, A sin φ = p2.
    (p[0], p[1].hypot(p[2]), p[2].atan2(p[1]))
}

/// Gaussian elimination with partial pivoting of a 3×3 system.
#[allow(
    clippy::needless_range_loop,
    reason = "index loops over rows and columns"
)]
fn solve3(mut m: [[f64; 3]; 3], mut b: [f64; 3]) -> [f64; 3] {
    for c in 0..3 {
        let piv = (c..3)
            .max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))
            .unwrap();
        m.swap(c, piv);
        b.swap(c, piv);
        for r in c + 1..3 {
            let f = m[r][c] / m[c][c];
            for k in c..3 {
                m[r][k] -= f * m[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let s: f64 = (r + 1..3).map(|k| m[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / m[r][r];
    }
    x
}

fn wrap(x: f64) -> f64 {
    let t = std::f64::consts::TAU;
    x - t * (x / t).round()
}
