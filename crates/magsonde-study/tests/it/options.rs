//! The option errors spelled as flags and as keyword arguments: every form
//! of message, and the checks of the calibration and design requests.

use magsonde_study::options::{Instead, Names, Opt, OptionError, Spell};

/// The CLI's rule, written again here: `--` and the name with dashes.
struct Flags;

impl Spell for Flags {
    fn option(&self, o: Opt) -> String {
        format!("--{}", o.name().replace('_', "-"))
    }

    fn setting(&self, o: Opt, value: &str) -> String {
        format!("{} {value}", self.option(o))
    }
}

fn both(e: &OptionError) -> (String, String) {
    assert_eq!(e.to_string(), e.spelled(&Names));
    (e.spelled(&Flags), e.spelled(&Names))
}

#[test]
fn every_form_is_spelled_by_the_caller() {
    let cases: Vec<(OptionError, &str, &str)> = vec![
        (
            OptionError::Invalid {
                option: Opt::MountDeg,
                value: "90".into(),
                expected: "an angle",
                instead: Some(Instead {
                    option: Opt::Sensor,
                    value: "orthogonal",
                    when: "θ2 = 90°",
                }),
            },
            "--mount-deg 90: expected an angle; use --sensor orthogonal for θ2 = 90°",
            "mount_deg=90: expected an angle; use sensor=orthogonal for θ2 = 90°",
        ),
        (
            OptionError::is(Opt::Records, 2, "a calibration needs at least 3"),
            "--records is 2; a calibration needs at least 3",
            "records is 2; a calibration needs at least 3",
        ),
        (
            OptionError::Above {
                option: Opt::VerifyTrials,
                limit: 7,
            },
            "--verify-trials is above 7",
            "verify_trials is above 7",
        ),
        (
            OptionError::AtLeast {
                options: &[Opt::Trials, Opt::LoopTrials, Opt::Repeat],
                min: 1,
            },
            "--trials, --loop-trials and --repeat must be at least 1",
            "trials, loop_trials and repeat must be at least 1",
        ),
        (
            OptionError::AtLeast {
                options: &[Opt::Repeat],
                min: 1,
            },
            "--repeat must be at least 1",
            "repeat must be at least 1",
        ),
        (
            OptionError::refused(Opt::Manifest, "r.csv", "not both"),
            "--manifest r.csv: not both",
            "manifest=r.csv: not both",
        ),
        (
            OptionError::Needs {
                option: Opt::Verify,
                value: "engine",
                needs: Opt::Scenario,
                form: "FILE",
                why: "a model",
            },
            "--verify engine needs --scenario FILE (a model)",
            "verify=engine needs scenario=FILE (a model)",
        ),
        (
            OptionError::Missing {
                what: "a data file",
                option: Opt::Manifest,
                form: "RUNS.csv",
            },
            "expected a data file or --manifest RUNS.csv",
            "expected a data file or manifest=RUNS.csv",
        ),
        (
            OptionError::Give {
                what: "2 records".into(),
                option: Opt::Records,
                form: "at least 3",
            },
            "2 records; give --records (at least 3)",
            "2 records; give records (at least 3)",
        ),
        (
            OptionError::Unfit {
                file: "a.toml".into(),
                option: Opt::Shard,
                why: "adaptive",
            },
            "a.toml: --shard: adaptive",
            "a.toml: shard: adaptive",
        ),
        (
            OptionError::Asks {
                what: "needs it".into(),
                option: Opt::Sensor,
                value: "inclined",
            },
            "needs it (--sensor inclined)",
            "needs it (sensor=inclined)",
        ),
        (
            OptionError::GivenTwice {
                file: "a.csv".into(),
                line: 2,
                option: Opt::SpinHz,
                given: "12".into(),
                column: "spin_hz",
                column_value: "10 Hz".into(),
            },
            "a.csv:2: --spin-hz 12 is given but the file has a spin_hz column (10 Hz); \
             drop --spin-hz, or the column, to say which is right",
            "a.csv:2: spin_hz=12 is given but the file has a spin_hz column (10 Hz); \
             drop spin_hz, or the column, to say which is right",
        ),
    ];
    for (e, flag, keyword) in cases {
        assert_eq!(both(&e), (flag.to_owned(), keyword.to_owned()));
    }
}

#[test]
fn every_name_is_a_lowercase_identifier() {
    for o in [Opt::Field, Opt::RollOffsetDeg, Opt::CutoffHz, Opt::Mb] {
        let n = o.name();
        assert!(n.chars().all(|c| c.is_ascii_lowercase() || c == '_'), "{n}");
    }
    assert_eq!(Flags.option(Opt::RollOffsetDeg), "--roll-offset-deg");
}
