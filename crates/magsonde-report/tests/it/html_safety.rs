//! A report built from a user's strings runs nothing and shows them as text:
//! raw HTML in the Markdown becomes text, `markdown_text` escapes every
//! Markdown construct, and the page carries a Content-Security-Policy that
//! allows no script.

use magsonde_report::format::markdown_text;
use magsonde_report::html::{CSP, HtmlReport, render_html};
use magsonde_report::run::text_document;

const HOSTILE: &str = "<script>alert(1)</script> <img src=x onerror=alert(2)>";

fn render(markdown: &str) -> String {
    let doc = HtmlReport {
        title: "t <b>",
        markdown,
        results_json: "{}",
        inputs_hash: "fnv1a64:0",
    };
    render_html(&doc, &mut |_| None).unwrap()
}

/// The page's body: between `<main>` and `</main>`.
fn main_of(html: &str) -> &str {
    let a = html.find("<main>").unwrap();
    let b = html.find("</main>").unwrap();
    &html[a..b]
}

#[test]
fn raw_html_in_the_markdown_is_shown_as_text() {
    let html = render(&format!(
        "# Run {HOSTILE}\n\n{HOSTILE}\n\n<div onclick=x>block</div>\n"
    ));
    let body = main_of(&html);
    assert!(!body.contains("<script"), "{body}");
    assert!(!body.contains("<img"), "{body}");
    assert!(!body.contains("<div"), "{body}");
    assert!(
        body.contains("&lt;script&gt;alert(1)&lt;/script&gt;"),
        "{body}"
    );
    assert!(html.contains("<title>t &lt;b&gt;</title>"));
}

#[test]
fn the_page_allows_no_script() {
    let html = render("text\n");
    assert!(html.contains(&format!(
        "<meta http-equiv=\"Content-Security-Policy\" content=\"{CSP}\">"
    )));
    assert!(CSP.starts_with("default-src 'none';"));
    assert!(!CSP.contains("script-src"));
    // The one script element is the results' JSON, which no browser runs.
    assert_eq!(html.matches("<script").count(), 1);
    assert!(html.contains("<script type=\"application/json\""));
}

#[test]
fn markdown_text_shows_every_string_as_written() {
    for s in [
        HOSTILE,
        "![x](y) [a](javascript:alert(1)) *em* _u_ `code` # h | t | ~~s~~ 1. <b>&amp;",
        "plain name-with.dots (1)",
    ] {
        let html = render(&format!("{}\n", markdown_text(s)));
        let body = main_of(&html);
        assert!(!body.contains("<img") && !body.contains("<a ") && !body.contains("<em>"));
        assert!(!body.contains("<code>") && !body.contains("<del>") && !body.contains("<h1"));
        let shown = body
            .trim_start_matches("<main>\n<p>")
            .trim_end_matches("</p>\n")
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\"")
            .replace("&amp;", "&");
        assert_eq!(shown, s);
    }
}

#[test]
fn a_hostile_title_of_a_text_document_is_text() {
    let md = text_document(&format!("magsonde calibrate — {HOSTILE}"), "report\n", &[]);
    let body_html = render(&md);
    let body = main_of(&body_html);
    assert!(
        !body.contains("<script") && !body.contains("<img"),
        "{body}"
    );
    assert!(
        body.contains("&lt;img src=x onerror=alert(2)&gt;"),
        "{body}"
    );
}

#[test]
fn a_notebook_fragment_is_the_body_alone_and_shows_raw_html_as_text() {
    let html =
        magsonde_report::html::fragment(&format!("## Run\n\n{HOSTILE}\n\n| a |\n|---|\n| 1 |\n"))
            .unwrap();
    assert!(
        !html.contains("<script") && !html.contains("<img"),
        "{html}"
    );
    assert!(
        html.contains("&lt;script&gt;") && html.contains("<td>1</td>"),
        "{html}"
    );
    assert!(
        !html.contains("<html") && !html.contains("<footer"),
        "{html}"
    );
    assert!(magsonde_report::html::fragment("![f](fig.png)").is_err());
}
