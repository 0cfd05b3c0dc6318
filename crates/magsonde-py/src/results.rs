//! The results of the workflows: each keeps its JSON document (the CLI's,
//! byte for byte), its readable report and its figures. The document's
//! top-level keys are attributes (`cal.calibration`, `summary.points`).

use magsonde_report::doc::{Block, Document, Table};

use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;

use crate::convert::json_to_py;
use crate::figure::Figure;

/// What every result holds.
#[derive(Debug, Clone)]
pub struct Doc {
    /// The JSON document, as the CLI writes it.
    pub json: String,
    /// The same, parsed (for attributes).
    pub value: serde_json::Value,
    /// The notebook's view (`_repr_html_`): an HTML fragment report renders.
    pub notebook: String,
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
    /// A result of `json` with `text` (its notebook view still to be set).
    pub fn new(json: String, text: String) -> PyResult<Self> {
        let value = serde_json::from_str(&json)
            .map_err(|e| crate::error::RuntimeFailure::new_err(e.to_string()))?;
        Ok(Doc {
            json,
            value,
            notebook: String::new(),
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

/// `doc` as a notebook shows it: report's HTML fragment of its Markdown.
pub fn notebook(doc: &Document) -> PyResult<String> {
    magsonde_report::html::fragment(&doc.to_markdown())
        .map_err(|e| crate::error::RuntimeFailure::new_err(e.to_string()))
}

/// The common methods of a result class around a [`Doc`] field `doc`.
macro_rules! doc_methods {
    ($ty:ident $(, { $($extra:tt)* })?) => {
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
                self.doc.notebook.clone()
            }
        }
    };
}
pub(crate) use doc_methods;

/// A notebook's table of a document's top-level keys under `title`: each key with
/// its value, or with its size for a list or an object.
pub fn keys_document(title: &str, v: &serde_json::Value) -> Document {
    let rows: Vec<Vec<String>> = v
        .as_object()
        .into_iter()
        .flatten()
        .map(|(k, x)| {
            let kind = match x {
                serde_json::Value::Array(a) => format!("{} items", a.len()),
                serde_json::Value::Object(o) => format!("{} keys", o.len()),
                other => other.to_string(),
            };
            vec![k.clone(), kind]
        })
        .collect();
    Document(vec![
        Block::Para(title.to_owned()),
        Block::Table(Table {
            headers: vec!["key".into(), "value".into()],
            rows,
            notes: Vec::new(),
            label_columns: 2,
        }),
    ])
}
