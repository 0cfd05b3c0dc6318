//! Stage 1–2 and sampling: the noise-free, unfiltered, unquantized output equals
//! the closed form of the report's Eq. 5 (with the documented geometry) at every
//! sample, to `tol::EXACT_REL` of the signal scale.

use std::f64::consts::TAU;

use crate::common::tol;
use magsonde_sim::{
    Geometry, RecordKey, RecordLength, RecordSpec, RollPhase, SensorModel, Simulator, Transfer,
};

struct Case {
    name: &'static str,
    mount: f64,
    true_mount: f64,
    tilt: f64,
    phase_deg: f64,
    bias: f64,
    sf_a: f64,
    sf_t: f64,
    drift: f64,
    field: f64,
    spin: f64,
    fdot: f64,
    fs: f64,
    k: u32,
    phi0: f64,
}

const BASE: Case = Case {
    name: "",
    mount: 75.0,
    true_mount: 75.0,
    tilt: 0.0,
    phase_deg: 0.0,
    bias: 88.77,
    sf_a: 82.0,
    sf_t: 82.0,
    drift: 0.0,
    field: 0.46,
    spin: 10.0,
    fdot: 0.0,
    fs: 1000.0,
    k: 1,
    phi0: 0.3,
};

/// Independent closed form: the tilt expressed as an effective mount angle and a
/// phase (module docs of `geometry`): θ2eff = acos(cos δ cos θ2),
/// χ = atan2(sin δ, cos δ sin θ2).
fn closed_form(c: &Case, angle_deg: f64, t: f64) -> f64 {
    let th2 = c.true_mount.to_radians();
    let d = c.tilt.to_radians();
    let th2eff = (d.cos() * th2.cos()).acos();
    let chi = d.sin().atan2(d.cos() * th2.sin());
    let thm = angle_deg.to_radians();
    let ths = c.phi0 + TAU * (c.spin * t + 0.5 * c.fdot * t * t);
    c.bias
        + c.drift * t
        + c.sf_a * c.field * th2eff.cos() * thm.cos()
        + c.sf_t * c.field * th2eff.sin() * thm.sin() * (ths + c.phase_deg.to_radians() + chi).sin()
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "sensor 2, 75°",
            ..BASE
        },
        Case {
            name: "sensor 1, 90°",
            mount: 90.0,
            true_mount: 90.0,
            bias: 83.5,
            sf_a: 25.7,
            sf_t: 25.7,
            ..BASE
        },
        Case {
            name: "Eq. 5 split scale factors",
            sf_a: 82.0,
            sf_t: 69.5,
            ..BASE
        },
        Case {
            name: "negative scale factor",
            sf_a: -80.9,
            sf_t: -65.8,
            bias: 74.22,
            ..BASE
        },
        Case {
            name: "misaligned",
            true_mount: 71.0,
            ..BASE
        },
        Case {
            name: "tilted",
            tilt: 12.0,
            ..BASE
        },
        Case {
            name: "tilted 90° sensor",
            mount: 90.0,
            true_mount: 90.0,
            tilt: -8.0,
            ..BASE
        },
        Case {
            name: "phase offset",
            phase_deg: 33.0,
            ..BASE
        },
        Case {
            name: "drift",
            drift: 0.7,
            ..BASE
        },
        Case {
            name: "oversampled k = 5",
            k: 5,
            ..BASE
        },
        Case {
            name: "spin-rate change",
            fdot: 3.0,
            ..BASE
        },
        Case {
            name: "fast spin, low fs",
            spin: 97.0,
            fs: 400.0,
            ..BASE
        },
    ]
}

#[test]
fn unfiltered_output_equals_eq5_at_every_sample() {
    let angles = [0.0, 14.6, 90.0, 180.0, 238.8, 343.7, -45.0, 721.0];
    for c in cases() {
        let geom = Geometry::new(c.mount)
            .and_then(|g| g.with_true_mount_deg(c.true_mount))
            .and_then(|g| g.with_tilt_deg(c.tilt))
            .and_then(|g| g.with_phase_offset_deg(c.phase_deg))
            .unwrap();
        let tr = Transfer::with_scale_factors(c.bias, c.sf_a, c.sf_t)
            .and_then(|t| t.with_bias_drift(c.drift))
            .unwrap();
        let spec = RecordSpec::new(c.field, c.spin, c.fs, RecordLength::Samples(3000))
            .and_then(|s| s.with_oversampling(c.k))
            .and_then(|s| s.with_spin_rate_change(c.fdot))
            .and_then(|s| s.with_roll_phase(RollPhase::FixedRad(c.phi0)))
            .and_then(|s| s.with_warmup_samples(17))
            .unwrap();
        let sim = Simulator::new(SensorModel::ideal(geom, tr), spec).unwrap();
        let scale = c.bias.abs() + c.sf_a.abs().max(c.sf_t.abs()) * c.field;
        for &a in &angles {
            let mut rng = RecordKey::new(1, 0, 0, 0).rng();
            let rec = sim.simulate_record(a, &mut rng).unwrap();
            assert_eq!(rec.output.len(), 3000);
            for i in 0..rec.output.len() {
                let t = i as f64 / c.fs;
                assert!((rec.t_s[i] - t).abs() <= 1e-15 * t.max(1.0));
                let want = closed_form(&c, a, t);
                for (stage, v) in [
                    ("ideal", rec.ideal[i]),
                    ("filtered", rec.filtered[i]),
                    ("noisy", rec.noisy[i]),
                    ("output", rec.output[i]),
                ] {
                    assert!(
                        (v - want).abs() <= tol::EXACT_REL * scale,
                        "{}: θm = {a}, n = {i}, {stage} = {v}, closed form {want}",
                        c.name
                    );
                }
                let roll = (c.phi0 + TAU * (c.spin * t + 0.5 * c.fdot * t * t)).rem_euclid(TAU);
                let droll = (rec.roll_rad[i] - roll).abs();
                assert!(
                    droll.min(TAU - droll) < 1e-12,
                    "{}: roll at n = {i}",
                    c.name
                );
            }
        }
    }
}

/// Truth helpers: ideal DC and amplitude are the closed forms, and agree with the
/// mean and (max − min)/2 of a noise-free unfiltered record over whole cycles.
#[test]
fn truth_helpers_match_closed_form_and_record() {
    for c in cases()
        .into_iter()
        .filter(|c| c.drift == 0.0 && c.fdot == 0.0 && c.spin == 10.0)
    {
        let geom = Geometry::new(c.mount)
            .and_then(|g| g.with_true_mount_deg(c.true_mount))
            .and_then(|g| g.with_tilt_deg(c.tilt))
            .and_then(|g| g.with_phase_offset_deg(c.phase_deg))
            .unwrap();
        let tr = Transfer::with_scale_factors(c.bias, c.sf_a, c.sf_t).unwrap();
        let spec = RecordSpec::new(c.field, c.spin, c.fs, RecordLength::Cycles(3.0))
            .and_then(|s| s.with_roll_phase(RollPhase::FixedRad(c.phi0)))
            .unwrap();
        let sim = Simulator::new(SensorModel::ideal(geom, tr), spec).unwrap();
        assert_eq!(sim.kept_samples(), 300);
        let th2 = c.true_mount.to_radians();
        let d = c.tilt.to_radians();
        for a in [0.0, 17.4, 90.0, 196.8, 256.6] {
            let thm = f64::to_radians(a);
            let dc = c.bias + c.sf_a * c.field * d.cos() * th2.cos() * thm.cos();
            let rho = (d.cos().powi(2) * th2.sin().powi(2) + d.sin().powi(2)).sqrt();
            let amp = (c.sf_t * c.field * rho * thm.sin()).abs();
            let scale = c.bias.abs() + c.sf_a.abs() * c.field;
            assert!(
                (sim.ideal_dc_level(a) - dc).abs() <= tol::EXACT_REL * scale,
                "{}",
                c.name
            );
            assert!(
                (sim.ideal_amplitude(a) - amp).abs() <= tol::EXACT_REL * scale,
                "{}",
                c.name
            );
            let rec = sim
                .simulate_record(a, &mut RecordKey::default().rng())
                .unwrap();
            let mean = rec.output.iter().sum::<f64>() / rec.output.len() as f64;
            assert!(
                (mean - dc).abs() <= 1e-10 * scale,
                "{}: mean {mean} vs {dc}",
                c.name
            );
            let max = rec.output.iter().cloned().fold(f64::MIN, f64::max);
            let min = rec.output.iter().cloned().fold(f64::MAX, f64::min);
            // 100 samples per cycle: the sampled extremes are within 1 − cos(π/100) of the true ones.
            let half_pp = (max - min) / 2.0;
            assert!(half_pp <= amp * (1.0 + 1e-12) && half_pp >= amp * (TAU / 200.0).cos() - 1e-12);
        }
    }
}

/// Random roll phase: uniform on [0, 2π), the first draw of the record's stream.
#[test]
fn random_roll_phase_is_first_uniform_draw() {
    use rand::Rng;
    let spec = crate::common::spec(10)
        .with_roll_phase(RollPhase::Random)
        .unwrap();
    let sim = Simulator::new(crate::common::sensor75(), spec).unwrap();
    let mut phases = Vec::new();
    for r in 0..200 {
        let key = RecordKey::new(9, 0, 0, r);
        let rec = sim.simulate_record(30.0, &mut key.rng()).unwrap();
        let u: f64 = key.rng().random();
        assert_eq!(rec.roll_phase_rad, u * TAU);
        assert!((0.0..TAU).contains(&rec.roll_phase_rad));
        assert!((rec.roll_rad[0] - rec.roll_phase_rad).abs() < 1e-12);
        phases.push(rec.roll_phase_rad);
    }
    // Mean of U(0, 2π) is π with standard error 2π/sqrt(12·200).
    let m = phases.iter().sum::<f64>() / 200.0;
    assert!((m - std::f64::consts::PI).abs() < tol::Z_SE * TAU / (12.0f64 * 200.0).sqrt());
}

/// Warm-up and settling are simulated and discarded: the kept record starts at
/// t = 0 and is the same as a record without pre-roll (no filter, no noise).
#[test]
fn preroll_is_discarded() {
    let a = Simulator::new(crate::common::sensor75(), crate::common::spec(100)).unwrap();
    let b = Simulator::new(
        crate::common::sensor75(),
        crate::common::spec(100)
            .with_warmup_samples(500)
            .unwrap()
            .with_settling_s(0.2505)
            .unwrap(),
    )
    .unwrap();
    assert_eq!(b.discarded_samples(), 500 + 251);
    let ra = a
        .simulate_record(40.0, &mut RecordKey::default().rng())
        .unwrap();
    let rb = b
        .simulate_record(40.0, &mut RecordKey::default().rng())
        .unwrap();
    assert_eq!(ra.t_s, rb.t_s);
    for (x, y) in ra.output.iter().zip(&rb.output) {
        assert!((x - y).abs() < 1e-12 * 100.0);
    }
}
