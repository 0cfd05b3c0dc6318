//! The error of a workflow: bad input or a runtime failure, with the cause's
//! message chain. An option named in the chain is typed (an [`OptionError`],
//! or the [`Message`] of an [`InputError`]
//! or a [`RecordedError`]), spelled by the caller ([`Error::spelled`]: the
//! CLI as flags, the Python package as keywords).

use std::error::Error as StdError;
use std::fmt;

use magsonde_study::input::InputError;
use magsonde_study::options::{Message, Names, OptionError, Spell};
use magsonde_study::recorded::RecordedError;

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
            what: Head::Text(what.into()),
            source: source.into(),
        })
    }

    /// Bad input: `what` caused by `source`.
    pub fn input_from(what: impl Into<String>, source: impl Into<Inner>) -> Self {
        Self::input(Context {
            what: Head::Text(what.into()),
            source: source.into(),
        })
    }

    /// A `kind` error about an option, `what`, caused by `source`.
    pub fn option_from(kind: ErrorKind, what: OptionError, source: impl Into<Inner>) -> Self {
        Self {
            kind,
            inner: Box::new(Context {
                what: Head::Option(what),
                source: source.into(),
            }),
        }
    }

    /// Bad input with a message that names options.
    pub fn input_message(what: Message) -> Self {
        Self::input(Named(what))
    }

    /// Bad input: `what`, a message that names options, caused by `source`.
    pub fn input_message_from(what: Message, source: impl Into<Inner>) -> Self {
        Self::input(Context {
            what: Head::Message(what),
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

    /// The message with its causes on one line, joined by `: ` (as
    /// `anyhow`'s `{:#}` prints the chain), every option spelled by `s`.
    /// `Display` and the chain spell options by [`Names`].
    #[must_use]
    pub fn spelled(&self, s: &dyn Spell) -> String {
        let mut text = String::new();
        let mut link: Option<&(dyn StdError + 'static)> = Some(self.inner.as_ref());
        let mut first = true;
        while let Some(e) = link {
            if !first {
                text.push_str(": ");
            }
            first = false;
            if let Some(o) = e.downcast_ref::<OptionError>() {
                text.push_str(&o.spelled(s));
            } else if let Some(i) = e.downcast_ref::<InputError>() {
                text.push_str(&i.spelled(s));
            } else if let Some(r) = e.downcast_ref::<RecordedError>() {
                text.push_str(&r.spelled(s));
            } else if let Some(c) = e.downcast_ref::<Context>() {
                text.push_str(&c.what.spelled(s));
            } else if let Some(Named(m)) = e.downcast_ref::<Named>() {
                text.push_str(&m.spelled(s));
            } else {
                text.push_str(&e.to_string());
            }
            link = e.source();
        }
        text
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

/// The head of a [`Context`]: a message, one about an option, or one that names
/// options.
#[derive(Debug)]
enum Head {
    Text(String),
    Option(OptionError),
    Message(Message),
}

impl Head {
    fn spelled(&self, s: &dyn Spell) -> String {
        match self {
            Head::Text(t) => t.clone(),
            Head::Option(o) => o.spelled(s),
            Head::Message(m) => m.spelled(s),
        }
    }
}

/// A message that names options, as an error without a cause.
#[derive(Debug)]
struct Named(Message);

impl fmt::Display for Named {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl StdError for Named {}

/// A message with the error that caused it, printed as a chain.
#[derive(Debug)]
struct Context {
    what: Head,
    source: Inner,
}

impl fmt::Display for Context {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.what.spelled(&Names))
    }
}

impl StdError for Context {
    fn source(&self) -> Option<&(dyn StdError + 'static)> {
        Some(self.source.as_ref())
    }
}

/// The result of a workflow.
pub type Result<T = (), E = Error> = std::result::Result<T, E>;
