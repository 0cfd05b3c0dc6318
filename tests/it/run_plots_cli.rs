//! Figures of `magsonde run` and `magsonde plot`: every expected file, PNGs that
//! decode at 1200×800 with content in the plot area, SVG, `--no-plots`, and
//! byte-identical redraws from the saved results.

use crate::common::magsonde;
use std::path::{Path, PathBuf};
use std::process::Output;

/// 5 significant digits, as `magsonde_mc::summary::format_number`.
fn magsonde_mc_format(v: f64) -> String {
    let e = v.abs().log10().floor() as i32;
    if v == 0.0 {
        "0".to_owned()
    } else if (-4..6).contains(&e) {
        let d = (4 - e).max(0) as usize;
        format!("{v:.d$}")
    } else {
        format!("{v:.4e}")
    }
}

/// 3-point log sweep (2, 6.3, 20 Hz) of the spin frequency under a 16 Hz first-order roll-off,
/// small noise, two estimators; 2 cycles per record at 160 Hz, 200 trials.
const SCENARIO: &str = r#"
name = "plots-cli"
[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0
noise = { sigma = 0.2 }
bandwidth = { model = "first_order", cutoff_hz = 16.0 }
[experiment]
field = 0.46
angles_deg = [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0]
spin_hz = 10.0
sample_rate_hz = 160.0
cycles = 2
warmup_samples = 100
[monte_carlo]
trials = 200
per_trial_output = PER_TRIAL
[[analysis.estimator]]
name = "report"
[[analysis.estimator]]
name = "sine3"
level = "sine3"
amplitude = "sine3"
[sweep]
[[sweep.param]]
path = "experiment.spin_hz"
from = 2.0
to = 20.0
steps = 3
scale = "log"
"#;

fn write_scenario(dir: &Path, per_trial: bool) -> PathBuf {
    let file = dir.join("plots.toml");
    let text = SCENARIO.replace("PER_TRIAL", if per_trial { "true" } else { "false" });
    std::fs::write(&file, text).unwrap();
    file
}

fn run(file: &Path, out: &Path, extra: &[&str]) -> Output {
    let o = magsonde()
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .output()
        .expect("run magsonde");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

fn plot(args: &[&std::ffi::OsStr]) -> Output {
    magsonde()
        .arg("plot")
        .args(args)
        .output()
        .expect("run magsonde plot")
}

/// The figures expected for the scenario above, sorted.
fn expected(ext: &str) -> Vec<String> {
    let mut v = Vec::new();
    for est in ["report", "sine3"] {
        for p in 0..3 {
            v.push(format!("dist-sf-{est}-p{p:03}.{ext}"));
            v.push(format!("dist-ratio-{est}-p{p:03}.{ext}"));
        }
    }
    for q in ["ratio", "sf-average", "sf-amplitude"] {
        v.push(format!("sweep-{q}.{ext}"));
    }
    v.sort();
    v
}

/// Figure files in `dir` (everything but histograms.json), sorted.
fn figures(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "histograms.json")
        .collect();
    v.sort();
    v
}

/// Coloured (not white, grey or black: the data are drawn in the palette's
/// colours, the frame, grid and text are not) pixels inside the plot area,
/// here 10–95 % of the width and 12–88 % of the height.
fn plot_area_ink(img: &image::RgbImage) -> usize {
    let (w, h) = img.dimensions();
    let mut ink = 0;
    for y in h * 12 / 100..h * 88 / 100 {
        for x in w / 10..w * 95 / 100 {
            let p = img.get_pixel(x, y).0;
            let (lo, hi) = (p.iter().min().unwrap(), p.iter().max().unwrap());
            if hi - lo > 40 {
                ink += 1;
            }
        }
    }
    ink
}

#[test]
fn run_writes_every_figure_and_plot_redraws_them_identically() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_scenario(dir.path(), false);
    let out = dir.path().join("out");
    run(&file, &out, &[]);
    let figs = out.join("figures");
    assert_eq!(figures(&figs), expected("png"));
    assert!(figs.join("histograms.json").is_file());
    assert!(!out.join("trials.csv").exists());
    for name in expected("png") {
        let img = image::open(figs.join(&name)).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (1200, 800), "{name}");
        let ink = plot_area_ink(&img);
        assert!(ink > 2000, "{name} looks blank ({ink} ink pixels)");
    }
    // report.html embeds every figure of the run and summary.json.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    crate::html_check::check_well_formed(&html);
    crate::html_check::check_self_contained(&html);
    for name in expected("png") {
        assert!(
            html.contains(&format!("data-source=\"figures/{name}\"")),
            "{name} not embedded"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(crate::html_check::embedded_json(&html), summary);
    let rows = summary["rows"].as_array().unwrap();
    for r in rows {
        let cell = |k: &str| r[k].as_f64();
        if let Some(mean) = cell("mean") {
            // The table shows 5 significant digits (mc::summary::format_number).
            let shown = magsonde_mc_format(mean);
            assert!(
                html.contains(&format!("<td>{shown}</td>")),
                "mean {shown} not in the table"
            );
        }
    }
    // Redraw into another folder without trials.csv: byte-identical files.
    let again = dir.path().join("again");
    let o = plot(&[out.as_os_str(), "--out".as_ref(), again.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(figures(&again), expected("png"));
    for name in expected("png") {
        let (a, b) = (
            std::fs::read(figs.join(&name)).unwrap(),
            std::fs::read(again.join(&name)).unwrap(),
        );
        assert!(a == b, "{name} differs between run and plot");
    }
    // A log y axis is accepted for the sweeps (all values are positive) and
    // changes them; the distributions are unchanged.
    let logy = dir.path().join("logy");
    let o = plot(&[
        out.as_os_str(),
        "--out".as_ref(),
        logy.as_os_str(),
        "--log-y".as_ref(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_ne!(
        std::fs::read(logy.join("sweep-ratio.png")).unwrap(),
        std::fs::read(figs.join("sweep-ratio.png")).unwrap()
    );
    assert_eq!(
        std::fs::read(logy.join("dist-ratio-sine3-p001.png")).unwrap(),
        std::fs::read(figs.join("dist-ratio-sine3-p001.png")).unwrap()
    );
}

#[test]
fn histograms_are_rebuilt_from_trials_csv() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_scenario(dir.path(), true);
    let out = dir.path().join("out");
    run(&file, &out, &[]);
    let figs = out.join("figures");
    std::fs::remove_file(figs.join("histograms.json")).unwrap();
    let again = dir.path().join("again");
    let o = plot(&[out.as_os_str(), "--out".as_ref(), again.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("trials.csv"));
    for name in expected("png") {
        assert!(
            std::fs::read(figs.join(&name)).unwrap() == std::fs::read(again.join(&name)).unwrap(),
            "{name} differs when rebuilt from trials.csv"
        );
    }
    // Without trials.csv either, only the sweep figures are drawn, and stderr says so.
    std::fs::remove_file(out.join("trials.csv")).unwrap();
    let sweeps = dir.path().join("sweeps");
    let o = plot(&[out.as_os_str(), "--out".as_ref(), sweeps.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot be redrawn"));
    assert_eq!(
        figures(&sweeps),
        [
            "sweep-ratio.png",
            "sweep-sf-amplitude.png",
            "sweep-sf-average.png"
        ]
    );
}

#[test]
fn svg_format_and_no_plots() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_scenario(dir.path(), false);
    let svg = dir.path().join("svg");
    run(&file, &svg, &["--format", "svg"]);
    assert_eq!(figures(&svg.join("figures")), expected("svg"));
    for name in expected("svg") {
        let text = std::fs::read_to_string(svg.join("figures").join(&name)).unwrap();
        assert!(text.contains("<svg"), "{name}");
        assert!(
            text.contains("plots-cli"),
            "{name} does not name the scenario"
        );
    }
    let none = dir.path().join("none");
    run(&file, &none, &["--no-plots"]);
    assert!(none.join("summary.json").is_file());
    assert!(!none.join("figures").exists());
}

#[test]
fn bad_run_directories_exit_2_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    // No summary.json at all.
    let o = plot(&[dir.path().as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("summary.json"), "{err}");
    // Garbled summary.json.
    std::fs::write(dir.path().join("summary.json"), "{ not json").unwrap();
    let o = plot(&[dir.path().as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("summary.json") && err.contains("expected"),
        "{err}"
    );
    // A real run with a garbled histograms.json.
    let file = write_scenario(dir.path(), false);
    let out = dir.path().join("out");
    run(&file, &out, &["--format", "svg"]);
    std::fs::write(out.join("figures/histograms.json"), "[1, 2]").unwrap();
    let o = plot(&[out.as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("histograms.json"), "{err}");
    // Not a directory.
    let o = plot(&[dir.path().join("nope").as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
}
