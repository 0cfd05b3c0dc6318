//! The results of the workflows: each keeps its JSON document (the CLI's,
//! byte for byte), its readable report and its figures. The document's
//! top-level keys are attributes (`cal.calibration`, `summary.points`).

use std::fmt::Write as _;

use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;

use crate::convert::json_to_py;
use crate::figure::Figure;

/// What every result holds.
#[derive(Debug, Clone)]
pub struct Doc {
    /// The JSON document, as the CLI writes it.
    pub json: String,
    /// The same, parsed (for attributes and the HTML table).
    pub value: serde_json::Value,
    /// The readable report.
    pub text: String,
    /// The figures drawn.
    pub figures: Vec<Figure>,
    /// report.html, when figures were drawn.
    pub html: Option<String>,
    /// Objects of the document whose keys are attributes too, searched in
    /// order after the top level (`cal.verdict` for `cal.frequency.verdict`).
    pub nested: &'static [&'static str],
}

impl Doc {
    /// A result of `json` with `text`.
    pub fn new(json: String, text: String) -> PyResult<Self> {
        let value = serde_json::from_str(&json)
            .map_err(|e| crate::error::RuntimeFailure::new_err(e.to_string()))?;
        Ok(Doc {
            json,
            value,
            text,
            figures: Vec::new(),
            html: None,
            nested: &[],
        })
    }

    pub fn attr<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let found = self.value.get(name).or_else(|| {
            self.nested
                .iter()
                .find_map(|n| self.value.get(*n).and_then(|o| o.get(name)))
        });
        match found {
            Some(v) => json_to_py(py, &v.to_string()),
            None => Err(PyAttributeError::new_err(format!(
                "no attribute `{name}`; the document's keys are {}",
                self.keys().join(", ")
            ))),
        }
    }

    pub fn keys(&self) -> Vec<String> {
        self.value
            .as_object()
            .map(|o| o.keys().cloned().collect())
            .unwrap_or_default()
    }
}

/// An HTML-escaped text.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A number of the document as the notebook tables show it: report's number format
/// ([`magsonde_report::format::num`]) to 6 decimals; empty where there is none.
pub fn num(v: Option<&serde_json::Value>) -> String {
    v.and_then(serde_json::Value::as_f64)
        .map_or_else(String::new, |x| magsonde_report::format::num(x, 6))
}

/// An HTML table of `rows` (cells already escaped).
pub fn html_table(caption: &str, header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = format!("<table><caption>{}</caption><thead><tr>", esc(caption));
    for h in header {
        let _ = write!(s, "<th>{}</th>", esc(h));
    }
    s.push_str("</tr></thead><tbody>");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{c}</td>");
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table>");
    s
}

/// A row of an estimate `{value, std_error, ci_low, ci_high}`.
pub fn estimate_row(name: &str, e: Option<&serde_json::Value>) -> Vec<String> {
    let f = |k: &str| num(e.and_then(|e| e.get(k)));
    vec![
        esc(name),
        f("value"),
        f("std_error"),
        f("ci_low"),
        f("ci_high"),
    ]
}

/// The common methods of a result class around a [`Doc`] field `doc`.
macro_rules! doc_methods {
    ($ty:ident, $html:path $(, { $($extra:tt)* })?) => {
        #[pymethods]
        impl $ty {
            $($($extra)*)?

            /// The JSON document, exactly as the CLI writes it.
            fn to_json(&self) -> String {
                self.doc.json.clone()
            }

            /// The JSON document as Python dicts and lists.
            fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                crate::convert::json_to_py(py, &self.doc.json)
            }

            /// The document's top-level keys (each is an attribute).
            fn keys(&self) -> Vec<String> {
                self.doc.keys()
            }

            /// The readable report (what the CLI prints).
            #[getter]
            fn text(&self) -> String {
                self.doc.text.clone()
            }

            /// The figures drawn (with `plots=True` / `figures=True`).
            #[getter]
            fn figures(&self) -> Vec<crate::figure::Figure> {
                self.doc.figures.clone()
            }

            /// report.html, when figures were drawn.
            #[getter]
            fn report_html(&self) -> Option<String> {
                self.doc.html.clone()
            }

            fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
                self.doc.attr(py, name)
            }

            fn __dir__(&self) -> Vec<String> {
                let mut v = self.doc.keys();
                v.extend(
                    ["to_json", "to_dict", "keys", "text", "figures", "report_html"]
                        .iter()
                        .map(|s| s.to_string()),
                );
                v
            }

            fn __str__(&self) -> String {
                self.doc.text.clone()
            }

            fn _repr_html_(&self) -> String {
                $html(&self.doc.value)
            }
        }
    };
}
pub(crate) use doc_methods;

/// A notebook's table of a document's top-level keys: each key with its value, or
/// with its size for a list or an object.
pub fn keys_html(title: &str, v: &serde_json::Value) -> String {
    let rows: Vec<Vec<String>> = v
        .as_object()
        .into_iter()
        .flatten()
        .map(|(k, x)| {
            let kind = match x {
                serde_json::Value::Array(a) => format!("{} items", a.len()),
                serde_json::Value::Object(o) => format!("{} keys", o.len()),
                other => esc(&other.to_string()),
            };
            vec![esc(k), kind]
        })
        .collect();
    html_table(title, &["key", "value"], &rows)
}
