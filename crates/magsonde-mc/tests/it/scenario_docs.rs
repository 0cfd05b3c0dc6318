//! docs/scenarios.md documents exactly the keys the raw scenario structs have.

use std::collections::BTreeSet;

use magsonde_mc::scenario::raw::{
    RawAdaptive, RawAdc, RawAnalysis, RawAngleGenerator, RawAngles, RawBandwidth, RawEstimator,
    RawMonteCarlo, RawNoise, RawScenario,
};
use magsonde_mc::sweep::{RawSweep, RawSweepParam};

/// Every dotted key of a JSON value. Arrays of tables (`[[analysis.estimator]]`)
/// contribute their elements' keys under the array's path, other arrays are
/// leaves.
fn keys(prefix: &str, v: &serde_json::Value, out: &mut BTreeSet<String>) {
    if let serde_json::Value::Array(items) = v {
        for item in items.iter().filter(|i| i.is_object()) {
            keys(prefix, item, out);
        }
    }
    if let serde_json::Value::Object(map) = v {
        for (k, child) in map {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            out.insert(path.clone());
            keys(&path, child, out);
        }
    }
}

/// The keys of a raw scenario in which every optional table is present, so
/// that the serialization lists every field (serde_json keeps `None` as null).
fn code_keys() -> BTreeSet<String> {
    let mut raw = RawScenario::default();
    raw.sensor.bandwidth = Some(RawBandwidth::default());
    raw.sensor.noise = Some(RawNoise::default());
    raw.sensor.adc = Some(RawAdc::default());
    raw.experiment.angles_deg = Some(RawAngles::Generator(RawAngleGenerator::default()));
    raw.monte_carlo = Some(RawMonteCarlo {
        adaptive: Some(RawAdaptive::default()),
        ..RawMonteCarlo::default()
    });
    raw.analysis = Some(RawAnalysis {
        estimator: Some(vec![RawEstimator::default()]),
    });
    raw.sweep = Some(RawSweep {
        param: vec![RawSweepParam::default()],
        ..RawSweep::default()
    });
    let mut out = BTreeSet::new();
    keys("", &serde_json::to_value(&raw).unwrap(), &mut out);
    // Table names themselves are headings, not keys of the tables.
    for table in [
        "sensor",
        "experiment",
        "monte_carlo",
        "sensor.bandwidth",
        "sensor.noise",
        "sensor.adc",
        "monte_carlo.adaptive",
        "analysis",
        "analysis.estimator",
        "sweep",
        "sweep.param",
    ] {
        out.remove(table);
    }
    out
}

/// The keys in the first column of the tables of docs/scenarios.md.
fn doc_keys() -> BTreeSet<String> {
    let doc = include_str!("../../../../docs/scenarios.md");
    doc.lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once('`').map(|(k, _)| k.to_owned()))
        .collect()
}

#[test]
fn every_key_is_documented_and_every_documented_key_exists() {
    let code = code_keys();
    let doc = doc_keys();
    let undocumented: Vec<_> = code.difference(&doc).collect();
    let unknown: Vec<_> = doc.difference(&code).collect();
    assert!(
        undocumented.is_empty(),
        "keys missing from docs/scenarios.md: {undocumented:?}"
    );
    assert!(
        unknown.is_empty(),
        "docs/scenarios.md documents keys the code does not have: {unknown:?}"
    );
}
