//! A run, resumed from its checkpoint, and merged from shards, all give the
//! same files byte for byte.

use std::path::{Path, PathBuf};

use magsonde_mc::engine::Shard;
use magsonde_plot::Format;
use magsonde_workflow::merge::{MergeConfig, merge};
use magsonde_workflow::run::{
    ResumeSettings, RunSettings, Workers, resume, run_scenario, run_shard,
};
use magsonde_workflow::{ErrorKind, MemoryStore, Silent};

use crate::common::{Flaky, scenario, text};

const OUTPUTS: [&str; 4] = [
    "summary.json",
    "summary.csv",
    "scenario.resolved.toml",
    "trials.csv",
];

fn settings(threads: usize, figures: Option<Format>) -> RunSettings {
    RunSettings {
        workers: Workers::Threads(Some(threads)),
        progress: false,
        figures,
        distributions: true,
    }
}

/// The reference: one uninterrupted run into `out` with SVG figures.
fn single_run() -> MemoryStore {
    let store = MemoryStore::new();
    run_scenario(
        &store,
        &Silent,
        &scenario(),
        Path::new("out"),
        &settings(2, Some(Format::Svg)),
    )
    .unwrap();
    store
}

#[test]
fn a_run_writes_its_outputs_and_an_html_report_with_its_figures() {
    let store = single_run();
    for name in OUTPUTS {
        assert!(store.is_file_at(&format!("out/{name}")), "{name}");
    }
    assert!(!store.is_file_at("out/checkpoint.json"));
    assert!(!store.is_file_at("out/trials.csv.partial"));
    let html = text(&store, "out/report.html");
    let figures: Vec<PathBuf> = store
        .paths()
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .collect();
    assert!(!figures.is_empty());
    assert_eq!(
        html.matches("data:image/svg+xml;base64,").count(),
        figures.len(),
        "every figure embedded from memory"
    );
}

#[test]
fn a_run_killed_before_its_summary_resumes_to_the_same_files() {
    let reference = single_run();
    let flaky = Flaky {
        fail: Some("summary.json"),
        ..Flaky::default()
    };
    let out = Path::new("out");
    let err = run_scenario(
        &flaky,
        &Silent,
        &scenario(),
        out,
        &settings(1, Some(Format::Svg)),
    )
    .unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Runtime);
    assert!(flaky.inner.is_file_at("out/checkpoint.json"));
    let resumed = Flaky {
        fail: None,
        ..flaky
    };
    let how = ResumeSettings {
        workers: Workers::Threads(Some(2)),
        progress: false,
    };
    resume(&resumed, &Silent, out, &how).unwrap();
    for name in OUTPUTS {
        assert_eq!(
            text(&resumed.inner, &format!("out/{name}")),
            text(&reference, &format!("out/{name}")),
            "{name}"
        );
    }
    assert!(!resumed.inner.is_file_at("out/checkpoint.json"));
}

#[test]
fn resume_without_a_checkpoint_is_bad_input_naming_the_file() {
    let store = single_run();
    let how = ResumeSettings {
        workers: Workers::Threads(Some(1)),
        progress: false,
    };
    let err = resume(&store, &Silent, Path::new("out"), &how).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
    assert!(
        err.to_string().starts_with("out/checkpoint.json: "),
        "{err}"
    );
}

#[test]
fn three_shards_merge_into_the_single_run() {
    let reference = single_run();
    let store = MemoryStore::new();
    let sc = scenario();
    let mut dirs = Vec::new();
    for k in [2, 0, 1] {
        let dir = PathBuf::from(format!("shard{k}"));
        let shard: Shard = format!("{k}/3").parse().unwrap();
        run_shard(&store, &Silent, &sc, shard, &dir, &settings(1, None)).unwrap();
        dirs.push(dir);
    }
    let cfg = MergeConfig {
        dirs,
        out: Some(PathBuf::from("out")),
        figures: Some(Format::Svg),
    };
    merge(&store, &cfg).unwrap();
    for name in OUTPUTS {
        assert_eq!(
            text(&store, &format!("out/{name}")),
            text(&reference, &format!("out/{name}")),
            "{name}"
        );
    }
    assert_eq!(
        text(&store, "out/figures/histograms.json"),
        text(&reference, "out/figures/histograms.json")
    );
}

#[test]
fn a_missing_shard_is_bad_input() {
    let store = MemoryStore::new();
    let sc = scenario();
    let shard: Shard = "0/2".parse().unwrap();
    run_shard(
        &store,
        &Silent,
        &sc,
        shard,
        Path::new("s0"),
        &settings(1, None),
    )
    .unwrap();
    let cfg = MergeConfig {
        dirs: vec![PathBuf::from("s0")],
        out: Some(PathBuf::from("out")),
        figures: None,
    };
    let err = merge(&store, &cfg).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Input);
}

/// An adaptive scenario (which cannot be sharded).
const ADAPTIVE: &str = include_str!("../../../../scenarios/coverage.toml");

#[test]
fn prepare_checks_the_overrides_before_parsing_and_the_scenario_after() {
    use magsonde_mc::scenario::Scenario;
    use magsonde_study::options::Names;
    use magsonde_workflow::run::{RunOverrides, prepare};
    let parse_never = || -> magsonde_workflow::Result<Scenario> { panic!("parsed") };
    let zero = RunOverrides {
        trials: Some(0),
        ..RunOverrides::default()
    };
    let e = prepare(&Silent, "wf.toml", parse_never, &zero).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Input);
    assert_eq!(
        e.spelled(&Names),
        "trials=0: expected a number of trials >= 1"
    );
    let o = RunOverrides {
        trials: Some(600),
        seed: Some(9),
        ..RunOverrides::default()
    };
    let sc = prepare(&Silent, "wf.toml", || Ok(scenario()), &o).unwrap();
    assert_eq!(sc.monte_carlo.seed, 9);
}

#[test]
fn an_absurd_run_names_the_options_that_go_on_as_the_caller_spells_them() {
    use magsonde_study::options::{Flags, Names};
    use magsonde_workflow::run::{RunOverrides, prepare};
    let huge = RunOverrides {
        trials: Some(100_000_000_000),
        ..RunOverrides::default()
    };
    let e = prepare(&Silent, "wf.toml", || Ok(scenario()), &huge).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Input);
    let (flags, names) = (e.spelled(&Flags), e.spelled(&Names));
    assert!(
        flags.starts_with("wf.toml: the run would simulate about "),
        "{flags}"
    );
    assert!(
        flags.ends_with(
            "expected fewer trials (`--trials N` or `monte_carlo.trials`), shorter records or \
             fewer sweep points, or pass --force to run it anyway"
        ),
        "{flags}"
    );
    assert_eq!(
        names,
        flags
            .replace("--trials N", "trials=N")
            .replace("--force", "force=True")
    );
    assert_eq!(e.to_string(), names);
    let forced = RunOverrides {
        force: true,
        ..huge
    };
    assert!(prepare(&Silent, "wf.toml", || Ok(scenario()), &forced).is_ok());
}

#[test]
fn an_adaptive_run_cannot_be_sharded() {
    use magsonde_mc::scenario::Scenario;
    use magsonde_study::options::Names;
    use magsonde_workflow::run::{RunOverrides, prepare};
    let parse = || Ok(Scenario::parse("a.toml", ADAPTIVE).unwrap());
    let sharded = RunOverrides {
        sharded: true,
        ..RunOverrides::default()
    };
    let e = prepare(&Silent, "a.toml", parse, &sharded).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Input);
    assert!(
        e.spelled(&Names)
            .starts_with("a.toml: shard: an adaptive run"),
        "{e}"
    );
    let parse = || Ok(Scenario::parse("a.toml", ADAPTIVE).unwrap());
    assert!(prepare(&Silent, "a.toml", parse, &RunOverrides::default()).is_ok());
}
