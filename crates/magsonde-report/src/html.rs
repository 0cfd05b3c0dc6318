//! The HTML exporter: one self-contained `report.html` per command, in the
//! way criterion writes its report.
//!
//! The body is the command's Markdown document (the same text, tables and
//! numbers as `report.md` or the terminal report), converted by
//! pulldown-cmark (CommonMark with tables). Then:
//!
//! - every image is embedded as a `data:` URI (SVG as `image/svg+xml`, PNG
//!   as `image/png`), so the file can be mailed; an image the caller cannot
//!   supply is an error, never a broken link;
//! - a navigation list, right after the title (the first level-1 heading), links every
//!   level-2 and level-3 heading;
//! - the results are embedded as JSON in
//!   `<script type="application/json" id="magsonde-results">`, so every number
//!   can be recomputed from the file ([`extract_results`] reads it back);
//! - a footer gives the magsonde version and a hash of the inputs.
//!
//! There is no JavaScript and nothing is fetched: no `src` or stylesheet
//! points outside the file, and the page's Content-Security-Policy ([`CSP`])
//! allows no script and no fetch at all, so a slip cannot run code. Raw HTML
//! in the Markdown is shown as text, and the renderers put a user's strings
//! into the Markdown through [`crate::format::markdown_text`]. Links to the
//! run's other files (summary.json …) stay relative links.

use std::fmt::Write as _;

use base64::Engine as _;
use pulldown_cmark::{CowStr, Event, HeadingLevel, Options, Parser, Tag, TagEnd};

use crate::{ReportError, Result};

/// The `id` of the embedded results' `<script>` element.
pub const RESULTS_ID: &str = "magsonde-results";

/// What a report.html is made of.
#[derive(Debug, Clone, Copy)]
pub struct HtmlReport<'a> {
    /// The page title (also the first heading when the Markdown has none).
    pub title: &'a str,
    /// The body as Markdown; image links are resolved by the caller.
    pub markdown: &'a str,
    /// The results as JSON text (it must parse; it is embedded verbatim).
    pub results_json: &'a str,
    /// A hash of the inputs, shown in the footer (e.g. `fnv1a64:…`).
    pub inputs_hash: &'a str,
}

/// The media type of a figure's bytes: SVG text or PNG.
fn media_type(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(b"\x89PNG") {
        Some("image/png")
    } else {
        let head = &bytes[..bytes.len().min(256)];
        let text = String::from_utf8_lossy(head);
        (text.contains("<svg") || text.trim_start().starts_with("<?xml")).then_some("image/svg+xml")
    }
}

/// A heading's anchor: lower-case letters and digits, other runs as `-`.
fn slug(text: &str, used: &mut Vec<String>) -> String {
    let mut s = String::new();
    for c in text.chars().flat_map(char::to_lowercase) {
        if c.is_alphanumeric() {
            s.push(c);
        } else if !s.is_empty() && !s.ends_with('-') {
            s.push('-');
        }
    }
    while s.ends_with('-') {
        s.pop();
    }
    if s.is_empty() {
        s.push_str("section");
    }
    let base = s.clone();
    let mut k = 2;
    while used.contains(&s) {
        s = format!("{base}-{k}");
        k += 1;
    }
    used.push(s.clone());
    s
}

fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    pulldown_cmark_escape::escape_html(&mut out, text).ok();
    out
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:70rem;margin:0 auto;padding:1rem 2rem;color:#222;line-height:1.45}\
nav{border:1px solid #ccc;border-radius:4px;padding:.5rem 1rem;margin:1rem 0;background:#fafafa}\
nav li.h3{margin-left:1.5rem;font-size:.92em}\
table{border-collapse:collapse;margin:.8rem 0;font-size:.9em;display:block;overflow-x:auto}\
th,td{border:1px solid #bbb;padding:.25rem .5rem;text-align:left;vertical-align:top}\
th{background:#eee}\
blockquote{border:2px solid #3a7;border-radius:6px;background:#f3faf5;margin:1rem 0;padding:.3rem 1rem}\
blockquote p{margin:.35rem 0}\
img{max-width:100%;height:auto;border:1px solid #ddd;margin:.5rem 0}\
pre{background:#f6f6f6;padding:.6rem;overflow-x:auto;font-size:.85em}\
code{font-size:.92em}\
footer{margin-top:2rem;border-top:1px solid #ccc;padding-top:.5rem;color:#555;font-size:.85em}";

/// The page's Content-Security-Policy: no script runs, nothing is fetched;
/// only the inline style and the embedded `data:` images load.
pub const CSP: &str = "default-src 'none'; img-src data:; style-src 'unsafe-inline'";

/// Render a self-contained report.html. `figure(link)` returns the bytes of
/// the image a Markdown image link points to.
///
/// # Errors
/// [`ReportError::Invalid`] when an image cannot be supplied or is neither
/// PNG nor SVG, or when `results_json` is not JSON.
pub fn render_html(
    doc: &HtmlReport<'_>,
    figure: &mut dyn FnMut(&str) -> Option<Vec<u8>>,
) -> Result<String> {
    serde_json::from_str::<serde_json::Value>(doc.results_json)
        .map_err(|e| ReportError::Invalid(format!("the results are not JSON: {e}")))?;
    let parser = Parser::new_ext(doc.markdown, Options::ENABLE_TABLES);
    let mut b = Body::default();
    for ev in parser {
        b.push(ev, figure)?;
    }
    // The navigation follows the title (the first level-1 heading), or opens the page.
    let split = b.after_title.unwrap_or(0);
    let mut rest = b.events;
    let tail = rest.split_off(split);
    let (mut head, mut body) = (String::new(), String::new());
    pulldown_cmark::html::push_html(&mut head, rest.into_iter());
    pulldown_cmark::html::push_html(&mut body, tail.into_iter());
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<meta http-equiv=\"Content-Security-Policy\" content=\"{CSP}\">\n<meta name=\"generator\" content=\"magsonde {version}\">\n<title>{title}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        version = env!("CARGO_PKG_VERSION"),
        title = escape(doc.title)
    );
    out.push_str("<main>\n");
    out.push_str(&head);
    write_nav(&mut out, &b.nav);
    out.push_str(&body);
    out.push_str("</main>\n");
    let _ = write!(
        out,
        "<footer>magsonde {} · inputs {}</footer>\n<script type=\"application/json\" id=\"{RESULTS_ID}\">{}</script>\n</body>\n</html>\n",
        env!("CARGO_PKG_VERSION"),
        escape(doc.inputs_hash),
        doc.results_json.replace("</", "<\\/")
    );
    Ok(out)
}

/// A document's Markdown as an HTML fragment for a notebook cell (Jupyter's
/// `_repr_html_`): the body of [`render_html`] alone, without the page, the
/// navigation, the results or the footer. Raw HTML in the Markdown is shown as
/// text, as there.
///
/// # Errors
/// [`ReportError::Invalid`] when the Markdown links an image (a fragment has none
/// to embed).
pub fn fragment(markdown: &str) -> Result<String> {
    let mut b = Body::default();
    for ev in Parser::new_ext(markdown, Options::ENABLE_TABLES) {
        b.push(ev, &mut |_| None)?;
    }
    let mut out = String::new();
    pulldown_cmark::html::push_html(&mut out, b.events.into_iter());
    Ok(out)
}

/// The navigation list of the level-2 and level-3 headings (nothing without any).
fn write_nav(out: &mut String, nav: &[(HeadingLevel, String, String)]) {
    if !nav.is_empty() {
        out.push_str("<nav aria-label=\"sections\">\n<strong>Sections</strong>\n<ul>\n");
        for (lvl, id, text) in nav {
            let class = if *lvl == HeadingLevel::H3 { "h3" } else { "h2" };
            let _ = writeln!(
                out,
                "<li class=\"{class}\"><a href=\"#{id}\">{}</a></li>",
                escape(text)
            );
        }
        out.push_str("</ul>\n</nav>\n");
    }
}

/// The body's Markdown events as they are rewritten: headings get anchors (and level-2
/// and level-3 ones a navigation entry: level, anchor, text), images are embedded.
#[derive(Default)]
struct Body<'a> {
    events: Vec<Event<'a>>,
    nav: Vec<(HeadingLevel, String, String)>,
    used: Vec<String>,
    /// The heading being read: where its opening tag goes, its level and text.
    heading: Option<(usize, HeadingLevel, String)>,
    /// Inside an image: its text events are the `alt` attribute.
    in_image: bool,
    /// The event index after the first level-1 heading (the title).
    after_title: Option<usize>,
}

impl<'a> Body<'a> {
    /// Takes one Markdown event.
    fn push(
        &mut self,
        ev: Event<'a>,
        figure: &mut dyn FnMut(&str) -> Option<Vec<u8>>,
    ) -> Result<()> {
        match ev {
            Event::Start(Tag::Heading { level, .. }) => {
                self.heading = Some((self.events.len(), level, String::new()));
                self.events.push(Event::Text(CowStr::Borrowed("")));
            }
            Event::End(TagEnd::Heading(level)) => self.end_heading(level),
            Event::Start(Tag::Image { dest_url, .. }) => self.start_image(&dest_url, figure)?,
            Event::End(TagEnd::Image) => {
                self.events.push(Event::Html(CowStr::Borrowed("\">")));
                self.in_image = false;
            }
            Event::Text(t) => {
                heading_text(&mut self.heading, Some(&t));
                if self.in_image {
                    self.events.push(Event::Html(CowStr::from(escape(&t))));
                } else {
                    self.events.push(Event::Text(t));
                }
            }
            Event::Code(t) => {
                heading_text(&mut self.heading, Some(&t));
                self.events.push(Event::Code(t));
            }
            // Raw HTML in the Markdown shows as text: no tag from a document
            // (or from a user's string in it) reaches the page.
            Event::Html(t) | Event::InlineHtml(t) => return self.push(Event::Text(t), figure),
            other => self.events.push(other),
        }
        Ok(())
    }

    /// Closes the heading being read: its opening tag with its anchor, its closing tag.
    fn end_heading(&mut self, level: HeadingLevel) {
        if let Some((at, lvl, text)) = self.heading.take() {
            let id = slug(&text, &mut self.used);
            self.events[at] =
                Event::Html(CowStr::from(format!("<{} id=\"{id}\">", heading_tag(lvl))));
            self.events.push(Event::Html(CowStr::from(format!(
                "</{}>\n",
                heading_tag(level)
            ))));
            if matches!(lvl, HeadingLevel::H2 | HeadingLevel::H3) {
                self.nav.push((lvl, id, text));
            } else if lvl == HeadingLevel::H1 && self.after_title.is_none() {
                self.after_title = Some(self.events.len());
            }
        }
    }

    /// Opens an image embedded as a `data:` URI; its `alt` text follows.
    fn start_image(
        &mut self,
        dest_url: &str,
        figure: &mut dyn FnMut(&str) -> Option<Vec<u8>>,
    ) -> Result<()> {
        let bytes = figure(dest_url).ok_or_else(|| {
            ReportError::Invalid(format!("figure {dest_url} is not available to embed"))
        })?;
        let media = media_type(&bytes).ok_or_else(|| {
            ReportError::Invalid(format!("figure {dest_url} is neither PNG nor SVG"))
        })?;
        let data = base64::engine::general_purpose::STANDARD.encode(&bytes);
        self.events.push(Event::Html(CowStr::from(format!(
            "<img src=\"data:{media};base64,{data}\" data-source=\"{}\" alt=\"",
            escape(dest_url)
        ))));
        self.in_image = true;
        Ok(())
    }
}

fn heading_tag(level: HeadingLevel) -> &'static str {
    match level {
        HeadingLevel::H1 => "h1",
        HeadingLevel::H2 => "h2",
        HeadingLevel::H3 => "h3",
        HeadingLevel::H4 => "h4",
        HeadingLevel::H5 => "h5",
        HeadingLevel::H6 => "h6",
    }
}

/// Collect the text of the heading being read, for its anchor and the
/// navigation list.
fn heading_text(heading: &mut Option<(usize, HeadingLevel, String)>, text: Option<&str>) {
    if let (Some((_, _, h)), Some(t)) = (heading.as_mut(), text) {
        h.push_str(t);
    }
}

/// The JSON text embedded by [`render_html`], unescaped, or `None` if the page
/// has none.
pub fn extract_results(html: &str) -> Option<String> {
    let open = format!("<script type=\"application/json\" id=\"{RESULTS_ID}\">");
    let start = html.find(&open)? + open.len();
    let end = start + html[start..].find("</script>")?;
    Some(html[start..end].replace("<\\/", "</"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_unique() {
        let mut used = Vec::new();
        assert_eq!(
            slug("1. Reproducing the report", &mut used),
            "1-reproducing-the-report"
        );
        assert_eq!(
            slug("1. Reproducing the report", &mut used),
            "1-reproducing-the-report-2"
        );
        assert_eq!(slug("…", &mut used), "section");
    }

    #[test]
    fn embeds_figures_and_results() {
        let md = "# T\n\n## A b\n\n| x | y |\n|---|---|\n| 1.25 | 2 |\n\n![fig one](f/one.svg)\n\n[data](summary.json)\n";
        let svg = b"<svg xmlns=\"http://www.w3.org/2000/svg\"></svg>".to_vec();
        let json = r#"{"a":"</script>","b":1.5}"#;
        let html = render_html(
            &HtmlReport {
                title: "T",
                markdown: md,
                results_json: json,
                inputs_hash: "fnv1a64:0",
            },
            &mut |l| (l == "f/one.svg").then(|| svg.clone()),
        )
        .unwrap();
        assert!(html.contains("<td>1.25</td>"));
        assert!(html.contains("src=\"data:image/svg+xml;base64,"));
        assert!(html.contains("alt=\"fig one\""));
        assert!(html.contains("<h2 id=\"a-b\">A b</h2>"));
        assert!(html.contains("<a href=\"#a-b\">A b</a>"));
        assert!(html.contains("<a href=\"summary.json\">data</a>"));
        assert_eq!(extract_results(&html).unwrap(), json);
        // A missing figure is an error, not a broken image.
        let err = render_html(
            &HtmlReport {
                title: "T",
                markdown: md,
                results_json: "{}",
                inputs_hash: "",
            },
            &mut |_| None,
        );
        assert!(err.is_err());
        // Results that are not JSON are refused.
        assert!(
            render_html(
                &HtmlReport {
                    title: "T",
                    markdown: "x",
                    results_json: "{",
                    inputs_hash: "",
                },
                &mut |_| None,
            )
            .is_err()
        );
    }
}
