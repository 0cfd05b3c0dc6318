//! A small report document, rendered two ways from one source: aligned plain text for
//! the terminal and Markdown (with pipe tables) for report.md and report.html.
//!
//! A [`Document`] is a list of [`Block`]s: headings, paragraphs, tables with units in
//! their headers, and a boxed callout (the verdict first, with its warnings). Every
//! string is the caller's text; the Markdown renderer escapes it
//! ([`crate::format::markdown_text`]), so a user's file name or column name never
//! becomes markup.
//!
//! ```
//! use magsonde_report::doc::{Block, Document, Table};
//! let doc = Document(vec![
//!     Block::Callout { title: "Verdict: ROLLOFF".into(), lines: vec!["fc = 16.0 Hz".into()] },
//!     Block::Table(Table {
//!         headers: vec!["f (Hz)".into(), "R".into()],
//!         rows: vec![vec!["2.0000".into(), "0.99120".into()]],
//!         notes: vec![],
//!         label_columns: 0,
//!     }),
//! ]);
//! assert!(doc.to_text().contains("│ Verdict: ROLLOFF"));
//! assert!(doc.to_markdown().contains("| f \\(Hz\\) | R |"));
//! ```

use std::fmt::Write as _;

use crate::format::markdown_text;

/// Width of the text rendering (rules, the callout box and wrapped lines).
pub const WIDTH: usize = 78;

/// A table: a header per column (with its unit), rows of cells, and notes below it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// One header per column with its unit, such as `Sf_avg\n(out/field)`: in text a
    /// line break puts the unit under the name, in Markdown it becomes a space.
    pub headers: Vec<String>,
    /// Rows of cells, as many as headers.
    pub rows: Vec<Vec<String>>,
    /// Lines printed under the table (symbols, units, the coverage factor).
    pub notes: Vec<String>,
    /// How many leading columns hold labels (left-aligned); the rest hold numbers
    /// (right-aligned).
    pub label_columns: usize,
}

/// One block of a [`Document`].
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A section heading (level 1 is the title).
    Heading(u8, String),
    /// A paragraph (wrapped at [`WIDTH`] in text).
    Para(String),
    /// A table.
    Table(Table),
    /// A boxed message: a title line and its lines (the verdict and its warnings).
    Callout {
        /// The first line, in bold in Markdown.
        title: String,
        /// The lines under it.
        lines: Vec<String>,
    },
    /// Preformatted text, kept as it is.
    Pre(String),
}

/// A report document.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Document(pub Vec<Block>);

impl Document {
    /// Plain text: headings between rules, aligned columns, the callout in a box.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        for (i, b) in self.0.iter().enumerate() {
            if i > 0 {
                s.push('\n');
            }
            match b {
                Block::Heading(_, t) => {
                    let rule = "=".repeat(WIDTH);
                    let _ = writeln!(s, "{rule}\n{t}\n{rule}");
                }
                Block::Para(t) => wrap_into(&mut s, t, "", WIDTH),
                Block::Table(t) => table_text(&mut s, t),
                Block::Callout { title, lines } => callout_text(&mut s, title, lines),
                Block::Pre(t) => {
                    s.push_str(t);
                    if !t.ends_with('\n') {
                        s.push('\n');
                    }
                }
            }
        }
        s
    }

    /// Markdown: `#` headings, pipe tables, the callout as a block quote, text escaped.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        for b in &self.0 {
            match b {
                Block::Heading(level, t) => {
                    let hashes = "#".repeat(usize::from((*level).clamp(1, 6)));
                    let _ = writeln!(s, "{hashes} {}\n", markdown_text(t));
                }
                Block::Para(t) => {
                    let _ = writeln!(s, "{}\n", markdown_text(t));
                }
                Block::Table(t) => table_markdown(&mut s, t),
                Block::Callout { title, lines } => {
                    let _ = writeln!(s, "> **{}**", markdown_text(title));
                    for l in lines {
                        let _ = writeln!(s, ">\n> {}", markdown_text(l));
                    }
                    s.push('\n');
                }
                Block::Pre(t) => {
                    let fence = fence_for(t);
                    let _ = writeln!(s, "{fence}text\n{}\n{fence}\n", t.trim_end_matches('\n'));
                }
            }
        }
        s
    }
}

/// A code fence longer than any run of backticks in `t`, so `t` cannot end it.
fn fence_for(t: &str) -> String {
    let longest = t.split(|c| c != '`').map(str::len).max().unwrap_or(0);
    "`".repeat(longest.max(2) + 1)
}

/// Words of `t` wrapped at `width`, each line after `indent`.
fn wrap_into(s: &mut String, t: &str, indent: &str, width: usize) {
    for line in wrap(t, width.saturating_sub(indent.chars().count()).max(20)) {
        let _ = writeln!(s, "{indent}{line}");
    }
}

/// Greedy word wrap; a word longer than `width` stays whole on its own line.
fn wrap(t: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    for w in t.split_whitespace() {
        let need = cur.chars().count() + usize::from(!cur.is_empty()) + w.chars().count();
        if !cur.is_empty() && need > width {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(w);
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

fn callout_text(s: &mut String, title: &str, lines: &[String]) {
    let inner = WIDTH - 4;
    let bar = "─".repeat(WIDTH - 2);
    let _ = writeln!(s, "┌{bar}┐");
    let mut row = |text: &str| {
        let pad = inner.saturating_sub(text.chars().count());
        let _ = writeln!(s, "│ {text}{} │", " ".repeat(pad));
    };
    for l in wrap(title, inner) {
        row(&l);
    }
    for line in lines {
        for (i, l) in wrap(line, inner - 2).iter().enumerate() {
            row(&format!("{}{l}", if i == 0 { "• " } else { "  " }));
        }
    }
    let _ = writeln!(s, "└{bar}┘");
}

fn table_text(s: &mut String, t: &Table) {
    let n = t.headers.len();
    // A header may hold a line break: its name above its unit.
    let header_lines: Vec<Vec<&str>> = t.headers.iter().map(|h| h.lines().collect()).collect();
    let depth = header_lines.iter().map(Vec::len).max().unwrap_or(1);
    let mut widths: Vec<usize> = header_lines
        .iter()
        .map(|h| h.iter().map(|l| l.chars().count()).max().unwrap_or(0))
        .collect();
    for r in &t.rows {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: &[&str]| {
        let mut l = String::new();
        for (i, (c, w)) in cells.iter().zip(&widths).enumerate() {
            let pad = w.saturating_sub(c.chars().count());
            let gap = if i == 0 { "" } else { "  " };
            if i < t.label_columns {
                let _ = write!(l, "{gap}{c}{}", " ".repeat(pad));
            } else {
                let _ = write!(l, "{gap}{}{c}", " ".repeat(pad));
            }
        }
        l.trim_end().to_owned()
    };
    for k in 0..depth {
        let cells: Vec<&str> = header_lines
            .iter()
            .map(|h| h.get(k).copied().unwrap_or(""))
            .collect();
        let _ = writeln!(s, "{}", line(&cells));
    }
    let total: usize = widths.iter().sum::<usize>() + 2 * n.saturating_sub(1);
    let _ = writeln!(s, "{}", "-".repeat(total));
    for r in &t.rows {
        let cells: Vec<&str> = r.iter().map(String::as_str).collect();
        let _ = writeln!(s, "{}", line(&cells));
    }
    for note in &t.notes {
        wrap_into(s, note, "", WIDTH);
    }
}

fn table_markdown(s: &mut String, t: &Table) {
    let cells = |r: &[String]| {
        r.iter()
            .map(|c| markdown_text(c))
            .collect::<Vec<_>>()
            .join(" | ")
    };
    let headers: Vec<String> = t.headers.iter().map(|h| h.replace('\n', " ")).collect();
    let _ = writeln!(s, "| {} |", cells(&headers));
    let align: Vec<&str> = (0..t.headers.len())
        .map(|i| if i < t.label_columns { ":---" } else { "---:" })
        .collect();
    let _ = writeln!(s, "| {} |", align.join(" | "));
    for r in &t.rows {
        let _ = writeln!(s, "| {} |", cells(r));
    }
    s.push('\n');
    for note in &t.notes {
        let _ = writeln!(s, "{}\n", markdown_text(note));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_aligns_columns_and_boxes_the_callout() {
        let doc = Document(vec![
            Block::Heading(2, "Per rate".into()),
            Block::Table(Table {
                headers: vec!["f (Hz)".into(), "R".into()],
                rows: vec![
                    vec!["2.0000".into(), "0.99".into()],
                    vec!["20.0000".into(), "0.6346".into()],
                ],
                notes: vec!["U: k = 2".into()],
                label_columns: 0,
            }),
            Block::Callout {
                title: "Verdict: ROLLOFF".into(),
                lines: vec!["x ".repeat(60)],
            },
        ]);
        let t = doc.to_text();
        assert!(t.contains(" f (Hz)       R\n"), "{t}");
        assert!(t.contains("20.0000  0.6346\n"), "{t}");
        assert!(t.contains(" 2.0000    0.99\n"), "{t}");
        // Every box line has the same width, and a long line is wrapped inside it.
        let boxed: Vec<&str> = t.lines().filter(|l| l.starts_with('│')).collect();
        assert!(boxed.len() >= 3, "{t}");
        assert!(boxed.iter().all(|l| l.chars().count() == WIDTH), "{t}");
    }

    #[test]
    fn markdown_escapes_every_cell_and_fences_preformatted_text() {
        let doc = Document(vec![
            Block::Table(Table {
                headers: vec!["file".into()],
                rows: vec![vec!["<img src=x onerror=alert(1)>|x".into()]],
                notes: vec![],
                label_columns: 1,
            }),
            Block::Pre("a\n```\nb".into()),
        ]);
        let md = doc.to_markdown();
        assert!(
            md.contains(r"\<img src\=x onerror\=alert\(1\)\>\|x"),
            "{md}"
        );
        assert!(md.contains("````text\na\n```\nb\n````"), "{md}");
    }
}
