//! The options of the workflows as typed names ([`Opt`]), and the errors
//! that name them ([`OptionError`]).
//!
//! A library names an option by its [`Opt`], never by a spelling: the edge
//! that took the option spells it through its [`Spell`]. The `magsonde`
//! binary spells `Opt::SpinHz` as its flag, `--spin-hz 0` ([`Flags`]); the
//! Python package as its keyword argument, `spin_hz=0` ([`Names`], which is
//! also what `Display` uses). An error that names an option is an
//! [`OptionError`], or carries its text as a [`Message`]: text and options,
//! spelled at the edge ([`crate::input::InputError`], the recorded-data
//! errors, warnings). The documents a workflow writes spell options by
//! [`Flags`] whichever edge ran it.
//!
//! ```
//! use magsonde_study::options::{Flags, Names, Opt, OptionError};
//!
//! let e = OptionError::invalid(Opt::SpinHz, -1.0, "a spin frequency > 0");
//! assert_eq!(e.spelled(&Flags), "--spin-hz -1: expected a spin frequency > 0");
//! assert_eq!(e.spelled(&Names), "spin_hz=-1: expected a spin frequency > 0");
//! assert_eq!(e.to_string(), e.spelled(&Names));
//! ```

use std::fmt;

/// An option of a workflow, by its name ([`Opt::name`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Opt {
    /// Field magnitude |M|.
    Field,
    /// Confidence level of every interval.
    ConfLevel,
    /// Nominal mount angle θ2.
    MountDeg,
    /// Spin frequency (Hz).
    SpinHz,
    /// Relative tolerance of one spin rate.
    RateTolerance,
    /// Iteration limit of robust IRLS.
    MaxIter,
    /// Encoder offset of the roll reference (degrees).
    RollOffsetDeg,
    /// Sensor geometry.
    Sensor,
    /// Outlier policy of both lines.
    Outliers,
    /// Outlier policy of the average line.
    OutliersAverage,
    /// Outlier policy of the amplitude line.
    OutliersAmplitude,
    /// Reductions of a time series.
    Reduce,
    /// Field delimiter of the data files.
    Delimiter,
    /// Column renames.
    Columns,
    /// Unit of the time column.
    TimeUnit,
    /// Unit of the angle column.
    AngleUnit,
    /// Run sheet of a recorded experiment.
    Manifest,
    /// Uncertainty budget file.
    Budget,
    /// Figure format.
    Format,
    /// Monte Carlo trials.
    Trials,
    /// Worker threads.
    Threads,
    /// One shard of a run.
    Shard,
    /// True axial scale factor of a design.
    ScaleFactor,
    /// True bias of a design.
    Bias,
    /// Curvature to detect in a design.
    Curvature,
    /// Ratio Sf₂/Sf₁ of a design.
    SfRatio,
    /// Records per calibration of a design.
    Records,
    /// Monte Carlo trials of a design's checks.
    VerifyTrials,
    /// Pilot records per angle of a design's scenario.
    PilotRecords,
    /// A design's Monte Carlo check.
    Verify,
    /// A scenario file.
    Scenario,
    /// Cutoff of the roll-off hypothesis (Hz).
    CutoffHz,
    /// Size of the benchmark's recording (MB).
    Mb,
    /// Rounds of a benchmark.
    Repeat,
    /// Trials of a benchmark's hand loop.
    LoopTrials,
    /// Keep the amplitudes of records with samples at the ADC rails (a switch).
    KeepClipped,
    /// Accept a level change between the files of a recording (a switch).
    AcceptLevelChange,
    /// The read-out delay of the frequency analysis.
    Latency,
    /// Sample rate of a benchmark's recording (Hz).
    SampleRateHz,
    /// Pool every rate into one calibration as well (a switch).
    Pool,
    /// The study's full trial counts (a switch).
    Full,
    /// Run a work over the limits anyway (a switch).
    Force,
}

impl Opt {
    /// The option's name in snake_case (`spin_hz`): the Python keyword
    /// argument, the CLI's flag with `_` for `-`, and for most options the
    /// field of the request that holds it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Field => "field",
            Self::ConfLevel => "conf_level",
            Self::MountDeg => "mount_deg",
            Self::SpinHz => "spin_hz",
            Self::RateTolerance => "rate_tolerance",
            Self::MaxIter => "max_iter",
            Self::RollOffsetDeg => "roll_offset_deg",
            Self::Sensor => "sensor",
            Self::Outliers => "outliers",
            Self::OutliersAverage => "outliers_average",
            Self::OutliersAmplitude => "outliers_amplitude",
            Self::Reduce => "reduce",
            Self::Delimiter => "delimiter",
            Self::Columns => "columns",
            Self::TimeUnit => "time_unit",
            Self::AngleUnit => "angle_unit",
            Self::Manifest => "manifest",
            Self::Budget => "budget",
            Self::Format => "format",
            Self::Trials => "trials",
            Self::Threads => "threads",
            Self::Shard => "shard",
            Self::ScaleFactor => "scale_factor",
            Self::Bias => "bias",
            Self::Curvature => "curvature",
            Self::SfRatio => "sf_ratio",
            Self::Records => "records",
            Self::VerifyTrials => "verify_trials",
            Self::PilotRecords => "pilot_records",
            Self::Verify => "verify",
            Self::Scenario => "scenario",
            Self::CutoffHz => "cutoff_hz",
            Self::Mb => "mb",
            Self::Repeat => "repeat",
            Self::LoopTrials => "loop_trials",
            Self::KeepClipped => "keep_clipped",
            Self::AcceptLevelChange => "accept_level_change",
            Self::Latency => "latency",
            Self::SampleRateHz => "sample_rate_hz",
            Self::Pool => "pool",
            Self::Full => "full",
            Self::Force => "force",
        }
    }
}

/// How an edge spells its options in a message.
pub trait Spell {
    /// The option alone (`--spin-hz`, `spin_hz`).
    fn option(&self, o: Opt) -> String;
    /// The option with a value (`--spin-hz 0`, `spin_hz=0`).
    fn setting(&self, o: Opt, value: &str) -> String;
    /// A switch turned on (`--keep-clipped`, `keep_clipped=True`); by default
    /// the option alone.
    fn switch(&self, o: Opt) -> String {
        self.option(o)
    }
}

/// The options by their names ([`Opt::name`]), with a value as `name=value`:
/// the fields of the Rust requests and the Python package's keyword
/// arguments.
#[derive(Debug, Clone, Copy, Default)]
pub struct Names;

impl Spell for Names {
    fn option(&self, o: Opt) -> String {
        o.name().to_owned()
    }

    fn setting(&self, o: Opt, value: &str) -> String {
        format!("{}={value}", o.name())
    }

    fn switch(&self, o: Opt) -> String {
        format!("{}=True", o.name())
    }
}

/// The options as the `magsonde` command's flags: `--spin-hz`, `--spin-hz 0`,
/// `--keep-clipped` (clap's long name of the field that holds the option).
/// The CLI spells its messages so; and the documents a workflow writes
/// (`calibrate --json`, the text report, report.html) spell the options they
/// name so whichever edge ran the work, so that a document is the same from
/// the CLI and from Python.
#[derive(Debug, Clone, Copy, Default)]
pub struct Flags;

impl Spell for Flags {
    fn option(&self, o: Opt) -> String {
        format!("--{}", o.name().replace('_', "-"))
    }

    fn setting(&self, o: Opt, value: &str) -> String {
        format!("{} {value}", self.option(o))
    }
}

/// A piece of a [`Message`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Part {
    /// Text as it is.
    Text(String),
    /// An option alone (`--spin-hz`).
    Option(Opt),
    /// An option with a value or the form of one (`--time-unit ms`, `--spin-hz HZ`).
    Setting(Opt, String),
    /// A switch turned on (`--keep-clipped`).
    Switch(Opt),
}

/// A message that names options: text and [`Opt`]s, spelled by the edge
/// that shows it ([`Message::spelled`]); `Display` spells by [`Names`]. In a
/// document (serialized) it is its sentence spelled by [`Flags`], as the
/// documents spell options.
///
/// ```
/// use magsonde_study::options::{Message, Names, Opt};
/// let m = Message::from("t.csv: check ")
///     .option(Opt::SpinHz)
///     .text(" and ")
///     .setting(Opt::TimeUnit, "ms")
///     .text(", or ")
///     .switch(Opt::KeepClipped);
/// assert_eq!(m.to_string(), "t.csv: check spin_hz and time_unit=ms, or keep_clipped=True");
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Message(Vec<Part>);

impl Message {
    /// The text `t` after the message.
    #[must_use]
    pub fn text(mut self, t: impl AsRef<str>) -> Self {
        let t = t.as_ref();
        match self.0.last_mut() {
            Some(Part::Text(s)) => s.push_str(t),
            _ if t.is_empty() => {}
            _ => self.0.push(Part::Text(t.to_owned())),
        }
        self
    }

    /// Option `o` after the message.
    #[must_use]
    pub fn option(mut self, o: Opt) -> Self {
        self.0.push(Part::Option(o));
        self
    }

    /// Option `o` with `value` (or its form) after the message.
    #[must_use]
    pub fn setting(mut self, o: Opt, value: impl fmt::Display) -> Self {
        self.0.push(Part::Setting(o, value.to_string()));
        self
    }

    /// Switch `o`, turned on, after the message.
    #[must_use]
    pub fn switch(mut self, o: Opt) -> Self {
        self.0.push(Part::Switch(o));
        self
    }

    /// The message `m` after this one.
    #[must_use]
    pub fn then(mut self, m: Message) -> Self {
        for p in m.0 {
            self = match p {
                Part::Text(t) => self.text(t),
                p => {
                    self.0.push(p);
                    self
                }
            };
        }
        self
    }

    /// The text `p` before the message.
    #[must_use]
    pub fn after(self, p: impl AsRef<str>) -> Self {
        Message::from(p.as_ref()).then(self)
    }

    /// The message without the leading text `p`, if it starts with it.
    #[must_use]
    pub fn strip_prefix(&self, p: &str) -> Option<Message> {
        let Some(Part::Text(t)) = self.0.first() else {
            return None;
        };
        let rest = t.strip_prefix(p)?;
        let mut parts = self.0.clone();
        parts[0] = Part::Text(rest.to_owned());
        parts.retain(|p| !matches!(p, Part::Text(t) if t.is_empty()));
        Some(Message(parts))
    }

    /// The pieces of the message.
    #[must_use]
    pub fn parts(&self) -> &[Part] {
        &self.0
    }

    /// The message, with the options spelled by `s`.
    #[must_use]
    pub fn spelled(&self, s: &dyn Spell) -> String {
        let mut out = String::new();
        for p in &self.0 {
            match p {
                Part::Text(t) => out.push_str(t),
                Part::Option(o) => out.push_str(&s.option(*o)),
                Part::Setting(o, v) => out.push_str(&s.setting(*o, v)),
                Part::Switch(o) => out.push_str(&s.switch(*o)),
            }
        }
        out
    }
}

impl From<String> for Message {
    fn from(t: String) -> Self {
        Message::default().text(t)
    }
}

impl From<&str> for Message {
    fn from(t: &str) -> Self {
        Message::default().text(t)
    }
}

impl serde::Serialize for Message {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.spelled(&Flags))
    }
}

impl fmt::Display for Message {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.spelled(&Names))
    }
}

/// Another option and value that does what was asked
/// ("; use --sensor orthogonal for θ2 = 90°").
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Instead {
    /// The other option.
    pub option: Opt,
    /// Its value.
    pub value: &'static str,
    /// What it is for.
    pub when: &'static str,
}

/// An option the request cannot take, or that does not fit the data: the
/// option, the value as given and the expected form, as data. The messages
/// spell the options with a [`Spell`] ([`OptionError::spelled`]);
/// `Display` spells them by [`Names`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", self.spelled(&Names))]
pub enum OptionError {
    /// `--field 0: expected …[; use … for …]`: a value out of the option's range.
    Invalid {
        /// The option.
        option: Opt,
        /// Its value as given.
        value: String,
        /// The expected form.
        expected: &'static str,
        /// Another option that does what was meant.
        instead: Option<Instead>,
    },
    /// `--records is 2; a calibration needs at least 3`.
    Is {
        /// The option.
        option: Opt,
        /// Its value as given.
        value: String,
        /// What the value should be.
        then: &'static str,
    },
    /// `--trials, --loop-trials and --repeat must be at least 1`.
    AtLeast {
        /// The options, first to last (at least one).
        options: &'static [Opt],
        /// The smallest value allowed.
        min: u64,
    },
    /// `--verify-trials is above 1000000`.
    Above {
        /// The option.
        option: Opt,
        /// The largest value allowed.
        limit: u64,
    },
    /// `--manifest runs.csv: give either a run sheet or data files, not both`:
    /// an option refused with its value for a reason of the request or the data.
    Refused {
        /// The option.
        option: Opt,
        /// Its value as given.
        value: String,
        /// Why.
        why: String,
    },
    /// `--verify engine needs --scenario FILE (the time-series model to simulate)`.
    Needs {
        /// The option.
        option: Opt,
        /// Its value.
        value: &'static str,
        /// The option it needs.
        needs: Opt,
        /// The form of that option's value.
        form: &'static str,
        /// What it is for.
        why: &'static str,
    },
    /// `expected a data file or --manifest RUNS.csv`.
    Missing {
        /// What is missing.
        what: &'static str,
        /// The option that gives it instead.
        option: Opt,
        /// The form of that option's value.
        form: &'static str,
    },
    /// `the scenario has 2 records; give --records (at least 3)`.
    Give {
        /// What the data lack.
        what: String,
        /// The option that fixes it.
        option: Opt,
        /// Its expected form.
        form: &'static str,
    },
    /// `FILE: --shard: an adaptive run … cannot be sharded …`: an option the
    /// file's content cannot take.
    Unfit {
        /// The file.
        file: String,
        /// The option.
        option: Opt,
        /// Why, and the expected form.
        why: &'static str,
    },
    /// `… calibration (--sensor inclined)`: a fact and the setting it asks for.
    Asks {
        /// The fact.
        what: String,
        /// The option.
        option: Opt,
        /// Its value.
        value: &'static str,
    },
    /// `FILE:LINE: --spin-hz 10 is given but the file has a spin_hz column
    /// (9.5 Hz); drop --spin-hz, or the column, to say which is right`.
    GivenTwice {
        /// The data file.
        file: String,
        /// The line of the column's first value.
        line: u64,
        /// The option.
        option: Opt,
        /// Its value as given.
        given: String,
        /// The column that says the same.
        column: &'static str,
        /// The column's value with its unit.
        column_value: String,
    },
}

impl OptionError {
    /// [`OptionError::Invalid`] without another option to suggest.
    pub fn invalid(option: Opt, value: impl fmt::Display, expected: &'static str) -> Self {
        Self::Invalid {
            option,
            value: value.to_string(),
            expected,
            instead: None,
        }
    }

    /// [`OptionError::Is`].
    pub fn is(option: Opt, value: impl fmt::Display, then: &'static str) -> Self {
        Self::Is {
            option,
            value: value.to_string(),
            then,
        }
    }

    /// [`OptionError::Refused`].
    pub fn refused(option: Opt, value: impl fmt::Display, why: impl Into<String>) -> Self {
        Self::Refused {
            option,
            value: value.to_string(),
            why: why.into(),
        }
    }

    /// The message, with the options spelled by `s`.
    #[must_use]
    pub fn spelled(&self, s: &dyn Spell) -> String {
        match self {
            Self::Invalid {
                option,
                value,
                expected,
                instead,
            } => {
                let mut m = format!("{}: expected {expected}", s.setting(*option, value));
                if let Some(i) = instead {
                    m += &format!("; use {} for {}", s.setting(i.option, i.value), i.when);
                }
                m
            }
            Self::Is {
                option,
                value,
                then,
            } => format!("{} is {value}; {then}", s.option(*option)),
            Self::Above { option, limit } => format!("{} is above {limit}", s.option(*option)),
            Self::AtLeast { options, min } => {
                let names: Vec<String> = options.iter().map(|o| s.option(*o)).collect();
                let list = match names.split_last() {
                    Some((last, rest)) if !rest.is_empty() => {
                        format!("{} and {last}", rest.join(", "))
                    }
                    _ => names.concat(),
                };
                format!("{list} must be at least {min}")
            }
            Self::Refused { option, value, why } => format!("{}: {why}", s.setting(*option, value)),
            Self::Needs {
                option,
                value,
                needs,
                form,
                why,
            } => format!(
                "{} needs {} ({why})",
                s.setting(*option, value),
                s.setting(*needs, form)
            ),
            Self::Missing { what, option, form } => {
                format!("expected {what} or {}", s.setting(*option, form))
            }
            Self::Give { what, option, form } => {
                format!("{what}; give {} ({form})", s.option(*option))
            }
            Self::Unfit { file, option, why } => format!("{file}: {}: {why}", s.option(*option)),
            Self::Asks {
                what,
                option,
                value,
            } => format!("{what} ({})", s.setting(*option, value)),
            Self::GivenTwice {
                file,
                line,
                option,
                given,
                column,
                column_value,
            } => format!(
                "{file}:{line}: {} is given but the file has a {column} column ({column_value}); \
                 drop {}, or the column, to say which is right",
                s.setting(*option, given),
                s.option(*option)
            ),
        }
    }
}
