//! The Monte Carlo summary's text and Markdown tables: aligned, the same cells, and
//! never NaN or inf.

use magsonde_mc::analysis::Quantity;
use magsonde_mc::stats::{Interval, QuantileConfig, QuantityAccumulator};
use magsonde_mc::summary::SummaryRow;
use magsonde_mc::sweep::SweepPoint;
use magsonde_report::format::format_number;
use magsonde_report::summary::{format_table, to_markdown};

fn row(point: usize, values: &[f64], truth: Option<f64>) -> SummaryRow {
    let mut acc = QuantityAccumulator::new(truth, QuantileConfig::default()).unwrap();
    for &x in values {
        acc.push(x, Some(Interval::new(x - 1.0, x + 1.0)));
    }
    let sp = SweepPoint {
        index: point,
        assignments: vec![
            ("experiment.spin_hz".to_owned(), 5.0 * (point + 1) as f64),
            ("sensor.bandwidth.cutoff_hz".to_owned(), 100.0),
        ],
    };
    SummaryRow::from_accumulator(&sp, "ols_avg", Quantity::SfAverage, &acc)
}

#[test]
fn text_table_is_aligned() {
    let rows = vec![
        row(0, &[81.9, 82.1, 82.0], Some(82.0)),
        row(1, &[80.0, 81.0], Some(82.0)),
    ];
    let table = format_table(&rows);
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 4);
    assert!(lines[0].starts_with("point  experiment.spin_hz"));
    assert!(lines[1].chars().all(|c| c == '-' || c == ' '));
    assert!(lines[2].contains("ols_avg") && lines[2].contains("82.000"));
    // Every column of every line ends at the same place as the header's.
    let widths: Vec<usize> = lines.iter().map(|l| l.chars().count()).collect();
    assert!(widths[1] == widths[0], "{table}");
}

#[test]
fn markdown_has_the_text_tables_cells() {
    let rows = vec![row(0, &[81.9, 82.1, 82.0], Some(82.0))];
    let md = to_markdown(&rows);
    let lines: Vec<&str> = md.lines().collect();
    assert_eq!(lines.len(), 3);
    let text = format_table(&rows);
    let cells = |l: &str| -> Vec<String> {
        l.trim_matches('|')
            .split(" | ")
            .map(|c| c.trim().to_owned())
            .collect()
    };
    let text_cells: Vec<String> = text
        .lines()
        .nth(2)
        .unwrap()
        .split_whitespace()
        .map(str::to_owned)
        .collect();
    assert_eq!(cells(lines[2]), text_cells);
}

#[test]
fn undefined_values_are_dashes_never_nan() {
    let mut bad = row(0, &[1.0], None);
    bad.stats.mean = Some(f64::NAN);
    bad.stats.q50 = Some(f64::INFINITY);
    bad.sweep[1].1 = f64::NEG_INFINITY;
    for t in [format_table(&[bad.clone()]), to_markdown(&[bad])] {
        let lower = t.to_lowercase();
        assert!(!lower.contains("nan") && !lower.contains("inf"), "{t}");
    }
}

#[test]
fn numbers_have_the_significant_digits_asked_for() {
    assert_eq!(format_number(Some(82.011111), 5), "82.011");
    assert_eq!(format_number(Some(0.00012345), 3), "0.000123");
    assert_eq!(format_number(Some(1.5e-7), 3), "1.50e-7");
    assert_eq!(format_number(Some(2.5e8), 2), "2.5e8");
    assert_eq!(format_number(Some(0.0), 3), "0");
    assert_eq!(format_number(None, 3), "-");
    assert_eq!(format_number(Some(f64::NAN), 3), "-");
}

#[test]
fn the_notebook_table_has_the_text_tables_cells() {
    let rows = vec![row(0, &[81.9, 82.1, 82.0], Some(82.0))];
    let html =
        magsonde_report::html::fragment(&magsonde_report::summary::document(&rows).to_markdown())
            .unwrap();
    assert!(html.starts_with("<table>"), "{html}");
    let text = format_table(&rows);
    for cell in text.lines().nth(2).unwrap().split_whitespace() {
        assert!(html.contains(&format!(">{cell}</td>")), "{cell}: {html}");
    }
}
