//! magsonde-report: results of magsonde's workflows rendered as documents.
#![deny(missing_docs)]
