//! Workflow errors as Python exceptions: bad input is `magsonde.InputError`
//! (a `ValueError`), a runtime failure `magsonde.RuntimeFailure` (a
//! `RuntimeError`); the message is the one the CLI prints after `error: `,
//! with every option spelled as its keyword argument (`spin_hz=0` where the
//! CLI says `--spin-hz 0`).

use magsonde_plot::Format;
use magsonde_study::options::{Names, Opt, OptionError};
use pyo3::PyErr;
use pyo3::PyResult;
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyUserWarning, PyValueError};

create_exception!(
    magsonde,
    InputError,
    PyValueError,
    "Bad input: a file, column, option or value. The message is the CLI's, options named \
     as keyword arguments: it names the file, line or key, the expected form and the \
     keyword argument that fixes it."
);
create_exception!(
    magsonde,
    RuntimeFailure,
    PyRuntimeError,
    "A failure while doing valid work: a fit that did not converge, a figure that could not \
     be drawn."
);
create_exception!(
    magsonde,
    MagsondeWarning,
    PyUserWarning,
    "A warning of a workflow: something to know that does not stop the work."
);

/// An error's message with its causes, as one line (the CLI's `{:#}`).
pub fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// A workflow error as `InputError` or `RuntimeFailure`, its options
/// spelled as keyword arguments.
pub fn to_py(e: &magsonde_workflow::Error) -> PyErr {
    let text = e.spelled(&Names);
    match e.kind() {
        magsonde_workflow::ErrorKind::Input => InputError::new_err(text),
        magsonde_workflow::ErrorKind::Runtime => RuntimeFailure::new_err(text),
    }
}

/// Bad input with `text`.
pub fn input(text: impl Into<String>) -> PyErr {
    InputError::new_err(text.into())
}

/// A keyword argument the work cannot take, as `InputError`.
pub fn bad_option(e: &OptionError) -> PyErr {
    input(e.spelled(&Names))
}

/// The `format=` argument: `png` or `svg`.
pub fn figure_format(format: &str) -> PyResult<Format> {
    match format {
        "png" => Ok(Format::Png),
        "svg" => Ok(Format::Svg),
        f => Err(bad_option(&OptionError::invalid(
            Opt::Format,
            f,
            "png or svg",
        ))),
    }
}

/// The `threads=` argument: none (all cores) or at least 1.
pub fn check_threads(threads: Option<usize>) -> PyResult<()> {
    if threads == Some(0) {
        return Err(bad_option(&OptionError::invalid(
            Opt::Threads,
            0,
            "a number of threads >= 1",
        )));
    }
    Ok(())
}
