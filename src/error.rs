//! Error type of the binary, mapping errors to exit codes; the libraries'
//! options spelled as this command's flags.

use std::fmt;

use magsonde_study::options::Flags;

/// An error of the command line tool.
///
/// `Input` errors are the user's: a bad file, key, value or argument. They exit
/// with code 2. `Runtime` errors are failures while doing valid work (a fit that
/// did not converge, a disk that is full). They exit with code 1.
#[derive(Debug)]
pub enum CliError {
    /// Bad input. The message names the file, line or key, and the expected form.
    Input(anyhow::Error),
    /// A failure while running valid input.
    Runtime(anyhow::Error),
    /// Standard output was closed (`| head`): the command ends quietly, exit code 0.
    Closed,
}

impl CliError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input(_) => 2,
            CliError::Runtime(_) => 1,
            CliError::Closed => 0,
        }
    }

    /// Wrap any error as bad input.
    pub fn input(e: impl Into<anyhow::Error>) -> Self {
        CliError::Input(e.into())
    }

    /// Wrap any error as a runtime failure.
    pub fn runtime(e: impl Into<anyhow::Error>) -> Self {
        CliError::Runtime(e.into())
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let inner = match self {
            CliError::Input(e) | CliError::Runtime(e) => e,
            CliError::Closed => return f.write_str("standard output was closed"),
        };
        // `{:#}` prints the whole anyhow context chain on one line.
        write!(f, "{inner:#}")
    }
}

/// A workflow's error, its options spelled as flags.
impl From<magsonde_workflow::Error> for CliError {
    fn from(e: magsonde_workflow::Error) -> Self {
        let message = anyhow::Error::msg(e.spelled(&Flags));
        match e.kind() {
            magsonde_workflow::ErrorKind::Input => CliError::Input(message),
            magsonde_workflow::ErrorKind::Runtime => CliError::Runtime(message),
        }
    }
}

/// Result alias of the binary.
pub type CliResult<T = ()> = Result<T, CliError>;
