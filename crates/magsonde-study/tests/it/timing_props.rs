//! `input::timing` against the rule it states, computed here the plain way: every step
//! positive, every step within [`MIN_STEP_RATIO`]–[`MAX_STEP_RATIO`] of the median step
//! (the middle one of the sorted steps), uniform when every step is within
//! [`UNIFORM_TOLERANCE`] of the median. `timing` skips the median where the shortest and
//! longest steps settle the outcome; this checks that it never changes the outcome, near
//! each threshold too.

use std::path::{Path, PathBuf};

use magsonde_study::input::{
    MAX_STEP_RATIO, MIN_STEP_RATIO, SampleLines, SeriesRecord, Timing, UNIFORM_TOLERANCE, timing,
};
use proptest::prelude::*;

/// The rule, with a full sort for the median.
fn by_rule(t: &[f64]) -> Option<Timing> {
    let steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.iter().any(|s| s.is_nan() || *s <= 0.0) {
        return None;
    }
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let m = sorted[sorted.len() / 2];
    let mut uniform = true;
    for s in steps {
        if !(MIN_STEP_RATIO..=MAX_STEP_RATIO).contains(&(s / m)) {
            return None;
        }
        uniform &= (s - m).abs() <= UNIFORM_TOLERANCE * m + 1e-12;
    }
    let n = t.len();
    Some(Timing {
        fs: (n - 1) as f64 / (t[n - 1] - t[0]),
        uniform,
    })
}

fn record(t: Vec<f64>) -> SeriesRecord {
    SeriesRecord {
        record: 0,
        id: "0".to_owned(),
        angle_deg: 0.0,
        spin_hz: None,
        output: vec![0.0; t.len()],
        t_s: t,
        first_line: 2,
        lines: SampleLines::default(),
        roll_rad: None,
        file: PathBuf::from("t.csv"),
    }
}

/// Times from a start and steps of `base` scaled by `1 + jitter` (the jitter's scale drawn
/// across the uniform tolerance and the ratio limits), now and then one step replaced by
/// a zero, a negative, a gap or an exact ratio limit.
fn times() -> impl Strategy<Value = Vec<f64>> {
    let scale = prop_oneof![
        Just(0.0),
        Just(1e-15),
        Just(1e-12),
        Just(1e-7),
        Just(1e-6),
        Just(2e-6),
        Just(1e-3),
        Just(0.4),
        Just(0.5),
        Just(0.6),
    ];
    let odd = prop_oneof![
        6 => Just(None),
        1 => Just(Some(0.0)),
        1 => Just(Some(-1.0)),
        1 => Just(Some(MAX_STEP_RATIO)),
        1 => Just(Some(MIN_STEP_RATIO)),
        1 => Just(Some(1.5 + 1e-15)),
        1 => Just(Some(3.0)),
        1 => Just(Some(1.0 + UNIFORM_TOLERANCE)),
    ];
    (
        -10.0f64..10.0,
        prop_oneof![
            Just(1e-4),
            Just(0.01),
            Just(1.0),
            1e-6f64..10.0,
            Just(1e-13),
            1e-14f64..1e-11
        ],
        scale,
        prop::collection::vec(-1.0f64..1.0, 1..200),
        odd,
        any::<prop::sample::Index>(),
    )
        .prop_map(|(t0, base, scale, jitter, odd, at)| {
            let mut steps: Vec<f64> = jitter.iter().map(|j| base * (1.0 + scale * j)).collect();
            if let Some(r) = odd {
                let k = at.index(steps.len());
                steps[k] = base * r;
            }
            let mut t = vec![t0];
            for s in steps {
                t.push(t[t.len() - 1] + s);
            }
            t
        })
}

/// Times whose steps take two values, `lo` and `hi = lo + (τ·lo + 10⁻¹²)·(1 + δ)`, at the
/// uniform tolerance's edge (`δ` near 0), in any order and proportion; now and then a time
/// that is not finite.
fn edge_times() -> impl Strategy<Value = Vec<f64>> {
    (
        prop_oneof![Just(1e-4), 1e-9f64..1e-7, 1e-5f64..1.0],
        prop_oneof![-1e-5f64..1e-5, -0.2f64..0.2],
        prop::collection::vec(any::<bool>(), 1..60),
        prop_oneof![8 => Just(None), 1 => Just(Some(f64::INFINITY)), 1 => Just(Some(f64::NAN))],
        any::<prop::sample::Index>(),
    )
        .prop_map(|(lo, delta, high, odd, at)| {
            let hi = lo + (UNIFORM_TOLERANCE * lo + 1e-12) * (1.0 + delta);
            let mut t = vec![0.0];
            for h in high {
                t.push(t[t.len() - 1] + if h { hi } else { lo });
            }
            if let Some(v) = odd {
                let k = at.index(t.len());
                t[k] = v;
            }
            t
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    #[test]
    fn timing_follows_its_rule(t in times()) {
        let got = timing(Path::new("t.csv"), &record(t.clone())).ok();
        prop_assert_eq!(got, by_rule(&t), "{:?}", t);
    }

    #[test]
    fn timing_follows_its_rule_at_the_uniform_edge(t in edge_times()) {
        let got = timing(Path::new("t.csv"), &record(t.clone())).ok();
        prop_assert_eq!(got, by_rule(&t), "{:?}", t);
    }
}
