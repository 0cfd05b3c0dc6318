//! Summarise recorded multi-rate experiments with `magsonde_study::recorded` (until the
//! `magsonde calibrate` command renders it): one CSV row per recording with the verdict,
//! the first-order cutoff and the constant model's mount angle with their 95 % intervals.
//!
//! ```sh
//! cargo run -p magsonde-study --example recorded_summary -- [--table] FILE.csv…
//! cargo run -p magsonde-study --example recorded_summary -- [--table] --manifest RUNS.csv
//! ```
//!
//! Files are time series (`record,angle_deg,spin_hz,t_s,output[,roll_deg]`) of a sensor at
//! 75° (field 0.46); a run sheet's data files are read with `output=adc`.

use std::path::{Path, PathBuf};

use magsonde_est::calib::SensorGeometry;
use magsonde_est::rate_models::{ModelName, ParamName};
use magsonde_study::input::{self, Data, ReadConfig};
use magsonde_study::recorded::{RecordedConfig, analyze_recording};

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| format!("{v:.6}"))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let table = args.iter().any(|a| a == "--table");
    args.retain(|a| a != "--table");
    let cfg = RecordedConfig::new(SensorGeometry::Inclined { mount_deg: 75.0 });
    let mut inputs: Vec<(String, Vec<input::SeriesRecord>)> = Vec::new();
    if args.first().map(String::as_str) == Some("--manifest") {
        let m = PathBuf::from(args.get(1).ok_or("--manifest needs a file")?);
        let text = std::fs::read_to_string(&m)?;
        let rc = ReadConfig {
            columns: "output=adc".parse()?,
            ..ReadConfig::default()
        };
        let recs = input::parse_manifest(&m, &text, &rc, &mut |p: &Path| {
            std::fs::read_to_string(p).map_err(|e| e.to_string())
        })?;
        inputs.push((m.display().to_string(), recs));
    } else {
        for f in &args {
            let text = std::fs::read_to_string(f)?;
            match input::parse(Path::new(f), &text)? {
                Data::Series(s) => inputs.push((f.clone(), s)),
                Data::Table(_) => return Err(format!("{f}: expected a time series").into()),
            }
        }
    }
    println!("file,verdict,model,fc_hz,fc_lo,fc_hi,mount_deg,mount_lo,mount_hi");
    for (name, recs) in inputs {
        let a = analyze_recording(&recs, &cfg)?;
        if table {
            eprintln!("{name}");
            eprintln!("  spin_hz   n   Sf_avg    Sf_amp    R        U(R)     lag_deg  U(lag)");
            for r in &a.rates {
                let row = &r.row;
                let ratio = row
                    .ratio
                    .ok_or_else(|| format!("{name}: no ratio at {} Hz", row.spin_hz))?;
                let (lag, ul) = row
                    .phase_lag_deg
                    .map_or((f64::NAN, f64::NAN), |p| (p.value, p.u));
                eprintln!(
                    "  {:7.3} {:3} {:9.3} {:9.3} {:.5} {:.5} {:8.3} {:.3}",
                    row.spin_hz,
                    row.n,
                    row.sf_avg.map_or(f64::NAN, |e| e.value),
                    row.sf_amp.value,
                    ratio.value,
                    ratio.u,
                    lag,
                    ul
                );
            }
            for w in &a.warnings {
                // magsonde-report words the typed warnings; this example shows their kind.
                match w.message.worded() {
                    Some(m) => eprintln!("  warning: {m}"),
                    None => eprintln!("  warning: {:?}", w.code),
                }
            }
        }
        let f = a.frequency.as_ref().ok_or("no frequency analysis")?;
        if table {
            eprintln!(
                "  verdict: {:?}: {:?}",
                f.verdict.explanation, f.verdict.reason
            );
            if let Some(n) = &f.next_rate {
                eprintln!(
                    "  next rate: {:.3} Hz (Δχ² {:.2})",
                    n.best_hz, n.best_delta_chi2
                );
            }
        }
        let fc = f
            .model(ModelName::FirstOrder)
            .and_then(|m| m.params.get(ParamName::CutoffHz).copied());
        let mount = f
            .model(ModelName::Constant)
            .and_then(|m| m.params.get(ParamName::MountDeg).copied());
        println!(
            "{name},{},{},{},{},{},{},{},{}",
            serde_json::to_value(f.verdict.explanation)?
                .as_str()
                .unwrap_or(""),
            f.verdict.model.map_or("", |m| m.as_str()),
            opt(fc.and_then(|p| p.estimate)),
            opt(fc.and_then(|p| p.ci[0])),
            opt(fc.and_then(|p| p.ci[1])),
            opt(mount.and_then(|p| p.estimate)),
            opt(mount.and_then(|p| p.ci[0])),
            opt(mount.and_then(|p| p.ci[1])),
        );
    }
    Ok(())
}
