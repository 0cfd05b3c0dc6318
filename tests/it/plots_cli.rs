//! `magsonde simulate --plots`: the record figures exist, decode at 1200×800
//! and have drawn content; `--format svg` writes SVG; bad flags are usage errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Records of scenarios/example.toml (the report's twelve Table 2 angles).
const EXAMPLE_RECORDS: usize = 12;

fn repo(path: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(path)
        .display()
        .to_string()
}

fn simulate(out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magsonde"))
        .args(["simulate", &repo("scenarios/example.toml"), "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("run magsonde")
}

fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn expected(ext: &str) -> Vec<String> {
    (0..EXAMPLE_RECORDS)
        .map(|i| format!("record-{i:03}.{ext}"))
        .collect()
}

/// Pixels in the central half of the image (inside the plot area) that are not
/// the white background or the light grid.
fn central_ink(img: &image::RgbImage) -> usize {
    let (w, h) = img.dimensions();
    (h / 4..3 * h / 4)
        .flat_map(|y| (w / 4..3 * w / 4).map(move |x| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0.iter().any(|&c| c < 200))
        .count()
}

/// Pixels that are clearly coloured (not grey): the traces, not text or grid.
fn coloured(img: &image::RgbImage) -> usize {
    img.pixels()
        .filter(|p| {
            let [r, g, b] = p.0;
            let (hi, lo) = (r.max(g).max(b), r.min(g).min(b));
            hi - lo > 60
        })
        .count()
}

/// The contents of the `<text>` elements of an SVG document, trimmed.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|chunk| {
            let body = &chunk[chunk.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_string())
        })
        .collect()
}

/// The value of the legend entry `"{label} = {value} bits"` and half a unit
/// of its last printed digit.
fn legend_value(texts: &[String], label: &str) -> (f64, f64) {
    let prefix = format!("{label} = ");
    let text = texts
        .iter()
        .find_map(|t| t.strip_prefix(&prefix))
        .unwrap_or_else(|| panic!("no legend entry {label:?} in {texts:?}"));
    let number = text.trim_end_matches(" bits").replace('\u{2212}', "-");
    let decimals = number.split('.').nth(1).map_or(0, str::len);
    let value: f64 = number
        .parse()
        .unwrap_or_else(|_| panic!("legend {label}: {number:?}"));
    (value, 0.5 * 10f64.powi(-(decimals as i32)))
}

#[test]
fn png_record_figures() {
    let dir = tempfile::tempdir().unwrap();
    let plots: PathBuf = dir.path().join("plots");
    let out = simulate(
        &dir.path().join("data"),
        &["--plots", plots.to_str().unwrap()],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.path().join("data/records.csv").exists());
    assert_eq!(listing(&plots), expected("png"));
    for name in expected("png") {
        let path = plots.join(&name);
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (1200, 800), "{name}");
        let ink = central_ink(&img);
        assert!(
            ink > 2000,
            "{name}: only {ink} drawn pixels in the plot area"
        );
        let col = coloured(&img);
        assert!(
            col > 2000,
            "{name}: only {col} coloured pixels (no traces?)"
        );
    }
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("wrote 12 record figures"), "{stderr}");
}

#[test]
fn svg_record_figures() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("svg");
    let out = simulate(
        &dir.path().join("data"),
        &["--plots", plots.to_str().unwrap(), "--format", "svg"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(listing(&plots), expected("svg"));
    for name in expected("svg") {
        let s = std::fs::read_to_string(plots.join(&name)).unwrap();
        assert!(s.contains("<svg"), "{name}");
        assert!(s.contains("Sensor output over time"), "{name}: no title");
        assert!(s.contains("scenario example"), "{name}: no data set");
    }
    // The figures show the written data: the reductions in each legend are those
    // of the record's `output` column in records.csv (10 whole spin cycles, so the
    // whole-cycle mean is the plain mean), to the legend's printed precision.
    let csv_path = dir.path().join("data/records.csv");
    let mut rdr = csv::Reader::from_path(csv_path).unwrap();
    let mut outputs = vec![Vec::new(); EXAMPLE_RECORDS];
    for row in rdr.deserialize::<std::collections::HashMap<String, f64>>() {
        let row = row.unwrap();
        outputs[row["record"] as usize].push(row["output"]);
    }
    for (i, out) in outputs.iter().enumerate() {
        let texts =
            svg_texts(&std::fs::read_to_string(plots.join(format!("record-{i:03}.svg"))).unwrap());
        let max = out.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = out.iter().copied().fold(f64::INFINITY, f64::min);
        let mean = out.iter().sum::<f64>() / out.len() as f64;
        for (label, want) in [("max", max), ("min", min), ("mean", mean)] {
            let (got, half_ulp) = legend_value(&texts, label);
            assert!(
                (got - want).abs() <= half_ulp + 1e-12,
                "record {i}: legend {label} = {got}, records.csv gives {want}"
            );
        }
    }
    // The record number and angle in the subtitle follow records.csv: record 0
    // is at 180°, record 1 at 0° (Table 2).
    let s0 = std::fs::read_to_string(plots.join("record-000.svg")).unwrap();
    assert!(s0.contains("record 0, θm = 180°"), "record 0 subtitle");
    let s1 = std::fs::read_to_string(plots.join("record-001.svg")).unwrap();
    assert!(s1.contains("record 1, θm = 0°"), "record 1 subtitle");
}

#[test]
fn figures_are_deterministic() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    for d in [&a, &b] {
        let plots = d.path().join("p");
        let out = simulate(
            &d.path().join("data"),
            &["--plots", plots.to_str().unwrap(), "--format", "svg"],
        );
        assert!(out.status.success());
    }
    for name in expected("svg") {
        let x = std::fs::read(a.path().join("p").join(&name)).unwrap();
        let y = std::fs::read(b.path().join("p").join(&name)).unwrap();
        assert!(x == y, "{name} differs between identical runs");
    }
}

#[test]
fn bad_plot_flags_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    for extra in [
        &["--format", "svg"][..],                  // --format needs --plots
        &["--plots", "p", "--format", "jpeg"][..], // unknown format
        &["--plots"][..],                          // missing directory
    ] {
        let out = simulate(dir.path(), extra);
        assert_eq!(out.status.code(), Some(2), "{extra:?}");
        assert!(!out.stderr.is_empty(), "{extra:?}");
    }
}

#[test]
fn unwritable_plot_dir_is_a_runtime_error() {
    let dir = tempfile::tempdir().unwrap();
    // A regular file where the plot directory should be.
    let blocker = dir.path().join("plots");
    std::fs::write(&blocker, b"not a directory").unwrap();
    let out = simulate(
        &dir.path().join("data"),
        &["--plots", blocker.to_str().unwrap()],
    );
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("plots"), "{stderr}");
}
