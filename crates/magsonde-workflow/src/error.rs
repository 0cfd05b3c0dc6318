//! The error of a workflow: bad input or a runtime failure, with the cause's
//! message chain.

use std::error::Error as StdError;
use std::fmt;

/// A boxed error with its source chain.
type Inner = Box<dyn StdError + Send + Sync + 'static>;

/// Whose fault a failure is, which decides the CLI's exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad input: a file, key, value or argument. The message names the file,
    /// the line or key, and the expected form (exit code 2).
    Input,
    /// A failure while doing valid work: a disk that is full, a figure that
    /// cannot be drawn (exit code 1).
    Runtime,
}

/// An error of a workflow.
///
/// Its `Display` is the cause's message and its `source` the cause's source,
/// so a caller that prints the chain (`anyhow`'s `{:#}`) prints exactly the
/// cause's chain.
#[derive(Debug)]
pub struct Error {
    kind: ErrorKind,
    inner: Inner,
}

impl Error {
    /// Bad input, from any error or message.
    pub fn input(e: impl Into<Inner>) -> Self {
        Self {
            kind: ErrorKind::Input,
            inner: e.into(),
        }
    }

    /// A runtime failure, from any error or message.
    pub fn runtime(e: impl Into<Inner>) -> Self {
        Self {
            kind: ErrorKind::Runtime,
            inner: e.into(),
        }
    }

    /// A runtime failure: `what` ("cannot create out/x") caused by `source`.
    pub fn runtime_from(what: impl Into<String>, source: impl Into<Inner>) -> Self {
        Self::runtime(Context {
            what: what.into(),
            source: source.into(),
        })
    }

    /// Bad input: `what` caused by `source`.
    pub fn input_from(what: impl Into<String>, source: impl Into<Inner>) -> Self {
        Self::input(Context {
            what: what.into(),
            source: source.into(),
        })
    }

    /// Bad input about `path`: "`path`: `what`".
    pub fn bad_file(path: &std::path::Path, what: impl fmt::Display) -> Self {
        Self::input(format!("{}: {what}", path.display()))
    }

    /// Input or runtime.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.inner.fmt(f)
    }
}

impl StdError for Error {
    fn source(&self) -> Option<&(dyn StdError + 'static)> {
        self.inner.source()
    }
}

/// A message with the error that caused it, printed as a chain.
#[derive(Debug)]
struct Context {
    what: String,
    source: Inner,
}

impl fmt::Display for Context {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.what)
    }
}

impl StdError for Context {
    fn source(&self) -> Option<&(dyn StdError + 'static)> {
        Some(self.source.as_ref())
    }
}

/// The result of a workflow.
pub type Result<T = (), E = Error> = std::result::Result<T, E>;
