//! The Monte Carlo summary as a fixed-width text table (summary.txt and the terminal),
//! as a Markdown table (report.md and report.html) and as a [`Document`] table (a
//! notebook's view): the same cells from `table_cells`, numbers by [`format_number`]
//! with 5 significant digits.

use std::fmt::Write as _;

use magsonde_mc::summary::SummaryRow;

use crate::doc::{Block, Document, Table};
use crate::format::format_number;

/// The cells of the human-readable tables ([`format_table`], [`to_markdown`]):
/// the header, the rows, and the indices of the left-aligned text columns.
fn table_cells(rows: &[SummaryRow]) -> (Vec<String>, Vec<Vec<String>>, [usize; 2]) {
    const SIG: usize = 5;
    let paths: Vec<String> = rows
        .first()
        .map(|r| r.sweep.iter().map(|(p, _)| p.clone()).collect())
        .unwrap_or_default();
    let mut header: Vec<String> = vec!["point".into()];
    header.extend(paths.iter().cloned());
    // estimator and quantity are left-aligned, everything else right-aligned.
    let text_columns = [header.len(), header.len() + 1];
    header.extend(
        [
            "estimator",
            "quantity",
            "truth",
            "noise_free",
            "n",
            "failed",
            "mean",
            "sd",
            "bias",
            "bias_nf",
            "rmse",
            "q2.5%",
            "q50%",
            "q97.5%",
            "coverage",
            "coverage_nf",
        ]
        .map(String::from),
    );
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut cells = vec![r.sweep_point.to_string()];
            for p in &paths {
                let v = r.sweep.iter().find(|(q, _)| q == p).map(|(_, v)| *v);
                cells.push(format_number(v, SIG));
            }
            cells.push(r.estimator.clone());
            cells.push(r.quantity.name().to_owned());
            cells.push(format_number(r.truth, SIG));
            cells.push(format_number(r.noise_free, SIG));
            cells.push(r.n.to_string());
            cells.push(r.n_failed.to_string());
            for v in [
                r.mean,
                r.sd,
                r.bias,
                r.bias_vs_noise_free,
                r.rmse,
                r.q025,
                r.q50,
                r.q975,
                r.coverage,
                r.coverage_vs_noise_free,
            ] {
                cells.push(format_number(v, SIG));
            }
            cells
        })
        .collect();
    (header, body, text_columns)
}

/// A fixed-width text table of the rows for the terminal: sweep values,
/// estimator, quantity, truth, noise-free value, n, failed, mean, sd, bias
/// (against the truth and the noise-free value), RMSE, the 2.5 %, 50 % and
/// 97.5 % quantiles and the coverage (of the truth and of the noise-free
/// value), with 5 significant digits.
pub fn format_table(rows: &[SummaryRow]) -> String {
    let (header, body, text_columns) = table_cells(rows);
    let widths: Vec<usize> = (0..header.len())
        .map(|c| {
            body.iter()
                .map(|r| r[c].chars().count())
                .chain([header[c].chars().count()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    let write_line = |cells: &[String], out: &mut String| {
        let parts: Vec<String> = cells
            .iter()
            .enumerate()
            .map(|(c, s)| {
                if text_columns.contains(&c) {
                    format!("{s:<w$}", w = widths[c])
                } else {
                    format!("{s:>w$}", w = widths[c])
                }
            })
            .collect();
        let _ = writeln!(out, "{}", parts.join("  ").trim_end());
    };
    write_line(&header, &mut out);
    let rule: Vec<String> = widths.iter().map(|&w| "-".repeat(w)).collect();
    write_line(&rule, &mut out);
    for r in &body {
        write_line(r, &mut out);
    }
    out
}

/// The same table as [`format_table`] as a [`Document`] table (for a notebook's
/// view of a run): the same cells.
#[must_use]
pub fn document(rows: &[SummaryRow]) -> Document {
    let (headers, rows, _) = table_cells(rows);
    Document(vec![Block::Table(Table {
        headers,
        rows,
        notes: Vec::new(),
        label_columns: 0,
    })])
}

/// The same table as [`format_table`] in Markdown (GitHub tables), for
/// report.md and report.html: the same cells, `|` escaped.
pub fn to_markdown(rows: &[SummaryRow]) -> String {
    let (header, body, _) = table_cells(rows);
    let line = |cells: &[String]| {
        let c: Vec<String> = cells.iter().map(|s| s.replace('|', "\\|")).collect();
        format!("| {} |\n", c.join(" | "))
    };
    let mut out = line(&header);
    out.push_str(&format!("|{}\n", "---|".repeat(header.len())));
    for r in &body {
        out.push_str(&line(r));
    }
    out
}
