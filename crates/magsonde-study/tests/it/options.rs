//! The option errors spelled as flags and as keyword arguments: every form
//! of message, and the checks of the calibration and design requests.

use magsonde_study::input::{self, AngleUnit};
use magsonde_study::options::{Instead, Message, Names, Opt, OptionError, Spell};
use magsonde_study::recorded::RecordedError;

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

#[test]
fn the_library_flags_follow_the_cli_rule() {
    use magsonde_study::options::Flags as LibraryFlags;
    for o in [
        Opt::SpinHz,
        Opt::KeepClipped,
        Opt::AcceptLevelChange,
        Opt::Latency,
        Opt::Mb,
    ] {
        assert_eq!(LibraryFlags.option(o), Flags.option(o));
        assert_eq!(LibraryFlags.setting(o, "x"), Flags.setting(o, "x"));
        assert_eq!(LibraryFlags.switch(o), Flags.option(o));
    }
    assert_eq!(Names.switch(Opt::KeepClipped), "keep_clipped=True");
}

#[test]
fn a_message_spells_its_options_by_the_caller() {
    let m = Message::from("a: give ")
        .setting(Opt::TimeUnit, "ms")
        .text(", check ")
        .option(Opt::SpinHz)
        .text(" or ")
        .switch(Opt::AcceptLevelChange);
    assert_eq!(
        m.spelled(&Flags),
        "a: give --time-unit ms, check --spin-hz or --accept-level-change"
    );
    assert_eq!(
        m.to_string(),
        "a: give time_unit=ms, check spin_hz or accept_level_change=True"
    );
    let moved = m.strip_prefix("a:").unwrap().after("b:4:");
    assert_eq!(
        moved.spelled(&Flags),
        "b:4: give --time-unit ms, check --spin-hz or --accept-level-change"
    );
    assert!(m.strip_prefix("b:").is_none());
    assert_eq!(
        serde_json::to_string(&m).unwrap(),
        "\"a: give --time-unit ms, check --spin-hz or --accept-level-change\""
    );
}

#[test]
fn a_data_error_names_the_option_that_fixes_it() {
    let e = input::check_angle_unit("f.csv", &[0.0, 0.5, 1.0, 1.5], None).unwrap_err();
    let tail = |rad: &str, deg: &str| {
        format!(
            "f.csv: every angle lies within ±2π (largest |angle| 1.50): the angles look like \
             radians, but magsonde reads degrees; give {rad} to convert them, or {deg} if they \
             are degrees"
        )
    };
    assert_eq!(
        e.spelled(&Flags),
        tail("--angle-unit rad", "--angle-unit deg")
    );
    assert_eq!(e.spelled(&Names), tail("angle_unit=rad", "angle_unit=deg"));
    assert_eq!(e.to_string(), e.spelled(&Names));
    assert!(input::check_angle_unit("f.csv", &[0.0, 0.5, 1.0], Some(AngleUnit::Deg)).is_ok());
    let e = RecordedError::NoSpinRate {
        file: "r.csv".into(),
        line: 2,
        record: "0".into(),
    };
    let head = "r.csv:2: record 0 has no spin rate; give the spin frequency";
    assert_eq!(
        e.spelled(&Flags),
        format!("{head} (--spin-hz HZ) or a spin_hz column")
    );
    assert_eq!(
        e.to_string(),
        format!("{head} (spin_hz=HZ) or a spin_hz column")
    );
}
