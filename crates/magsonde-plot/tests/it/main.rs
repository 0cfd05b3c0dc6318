//! The integration tests of magsonde-plot in one binary (one link step), a module
//! per former test file.

#[path = "../common/mod.rs"]
mod common;
mod errors;
mod figures;
mod font;
