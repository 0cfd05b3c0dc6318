//! Structure checks of a report.html, shared by the CLI tests: well formed,
//! self-contained (every image a data URI, nothing fetched, no script but
//! the embedded results), every Markdown figure embedded, the Markdown's
//! table cells present, and the embedded JSON parseable.

#![allow(dead_code)]

use serde_json::Value;

/// Elements without an end tag.
const VOID: [&str; 6] = ["meta", "img", "br", "hr", "input", "link"];

/// Every start tag is closed in order (void elements excepted); the
/// contents of `<script>` and `<style>` are skipped. Returns the tag names
/// seen.
pub fn check_well_formed(html: &str) -> Vec<String> {
    assert!(html.starts_with("<!DOCTYPE html>\n"), "no doctype");
    assert!(
        html.trim_end().ends_with("</html>"),
        "does not end with </html>"
    );
    let mut stack: Vec<String> = Vec::new();
    let mut seen = Vec::new();
    let mut rest = html;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        if rest.starts_with('!') {
            let end = rest.find('>').expect("unterminated <!");
            rest = &rest[end + 1..];
            continue;
        }
        let end = rest.find('>').expect("unterminated tag");
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        let closing = tag.starts_with('/');
        let name: String = tag
            .trim_start_matches('/')
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect::<String>()
            .to_ascii_lowercase();
        assert!(!name.is_empty(), "empty tag name near `<{tag}>`");
        if closing {
            let open = stack
                .pop()
                .unwrap_or_else(|| panic!("</{name}> closes nothing"));
            assert_eq!(open, name, "</{name}> closes <{open}>");
        } else if !VOID.contains(&name.as_str()) && !tag.ends_with('/') {
            if name == "script" || name == "style" {
                let close = format!("</{name}>");
                let e = rest
                    .find(&close)
                    .unwrap_or_else(|| panic!("unclosed <{name}>"));
                rest = &rest[e + close.len()..];
            } else {
                stack.push(name.clone());
            }
        }
        seen.push(name);
    }
    assert!(stack.is_empty(), "unclosed elements: {stack:?}");
    seen
}

/// Nothing is fetched: every `src` is a data URI, no stylesheet link, no
/// script except the embedded results.
pub fn check_self_contained(html: &str) {
    for (i, _) in html.match_indices(" src=\"") {
        let v = &html[i + 6..];
        assert!(
            v.starts_with("data:image/"),
            "src not embedded: {}",
            &v[..v.len().min(80)]
        );
    }
    assert!(!html.contains("<link"), "a <link> element");
    assert!(!html.contains("@import"), "a CSS import");
    assert!(!html.contains("url("), "a CSS url()");
    let scripts = html.matches("<script").count();
    let json = html
        .matches("<script type=\"application/json\" id=\"magsonde-results\">")
        .count();
    assert_eq!(
        (scripts, json),
        (1, 1),
        "only the embedded results may be a script"
    );
    for attr in ["href=\"http", "src=\"http", "href=\"//"] {
        assert!(!html.contains(attr), "external reference `{attr}`");
    }
}

/// Every image link of `md` is embedded once, with its source named.
pub fn check_figures_embedded(html: &str, md: &str) -> usize {
    let mut n = 0;
    let mut rest = md;
    while let Some(i) = rest.find("![") {
        rest = &rest[i + 2..];
        let open = rest.find("](").expect("image link");
        let close = rest[open..].find(')').expect("image link end") + open;
        let link = &rest[open + 2..close];
        let tag = format!("data-source=\"{link}\"");
        assert!(html.contains(&tag), "figure {link} not embedded");
        n += 1;
    }
    assert_eq!(
        html.matches(" src=\"data:image/").count(),
        n,
        "images in html vs md"
    );
    n
}

/// Every cell of every Markdown table appears in the HTML (as text, after
/// the HTML escapes of `&`, `<`, `>`).
pub fn check_table_cells(html: &str, md: &str) -> usize {
    let mut n = 0;
    for line in md
        .lines()
        .filter(|l| l.starts_with('|') && !l.starts_with("|---"))
    {
        for cell in line.trim_matches('|').split(" | ") {
            let cell = cell.trim().replace("\\|", "|");
            if cell.is_empty() || cell.contains('`') || cell.contains("**") || cell.contains('[') {
                continue;
            }
            let esc = cell
                .replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;");
            assert!(
                html.contains(&esc),
                "table cell `{cell}` missing from report.html"
            );
            n += 1;
        }
    }
    n
}

/// The embedded results, parsed.
pub fn embedded_json(html: &str) -> Value {
    let open = "<script type=\"application/json\" id=\"magsonde-results\">";
    let start = html.find(open).expect("embedded results") + open.len();
    let end = start + html[start..].find("</script>").expect("end of results");
    serde_json::from_str(&html[start..end].replace("<\\/", "</")).expect("results parse")
}

/// All of the above; returns the embedded JSON.
pub fn check_report(html: &str, md: &str) -> Value {
    check_well_formed(html);
    check_self_contained(html);
    check_figures_embedded(html, md);
    let cells = check_table_cells(html, md);
    if md.contains("|---") {
        assert!(cells > 0, "no table cell checked");
    }
    assert!(html.contains("<nav"), "no navigation");
    assert!(html.contains("<footer>magsonde "), "no footer");
    assert!(html.contains("inputs fnv1a64:"), "no input hash");
    embedded_json(html)
}
