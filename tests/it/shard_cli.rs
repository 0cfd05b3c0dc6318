//! `magsonde run --shard K/N` and `magsonde merge`: for N = 1, 2, 3 the
//! merged outputs are byte-identical to one plain `magsonde run` (the
//! reference), and shard sets that do not form one complete run are refused
//! with exit 2 naming the directory.

use crate::common::magsonde;
use std::path::{Path, PathBuf};
use std::process::Output;

use crate::common::TWO_POINT_SCENARIO as SCENARIO;

fn ok(args: &[&str]) -> Output {
    let o = magsonde().args(args).output().expect("run magsonde");
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn fails(args: &[&str]) -> String {
    let o = magsonde().args(args).output().expect("run magsonde");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Run the N shards of `file` into `base/N-K`; returns the directories.
fn shards(file: &Path, base: &Path, n: u64, extra: &[&str]) -> Vec<PathBuf> {
    (0..n)
        .map(|k| {
            let dir = base.join(format!("{n}-{k}"));
            let spec = format!("{k}/{n}");
            let mut args = vec![
                "run",
                s(file),
                "--shard",
                &spec,
                "--out",
                s(&dir),
                "--quiet",
            ];
            args.extend_from_slice(extra);
            let o = ok(&args);
            let out = String::from_utf8_lossy(&o.stdout);
            assert!(out.contains(&format!("shard {spec}")), "{out}");
            assert!(dir.join("shard.json").is_file());
            assert!(
                !dir.join("summary.json").exists(),
                "a shard writes no summary"
            );
            dir
        })
        .collect()
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn merged_shards_are_byte_identical_to_one_run() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("shards.toml");
    std::fs::write(&file, SCENARIO).unwrap();
    let single = tmp.path().join("single");
    let o = ok(&[
        "run",
        s(&file),
        "--out",
        s(&single),
        "--quiet",
        "--format",
        "svg",
    ]);
    let table = String::from_utf8_lossy(&o.stdout).replace(s(&single), "OUT");
    for n in [1, 2, 3] {
        let dirs = shards(&file, tmp.path(), n, &[]);
        let merged = tmp.path().join(format!("merged-{n}"));
        let mut args = vec!["merge", "--out", s(&merged), "--format", "svg"];
        args.extend(dirs.iter().rev().map(|d| s(d))); // any order
        let o = ok(&args);
        assert_eq!(
            String::from_utf8_lossy(&o.stdout).replace(s(&merged), "OUT"),
            table,
            "N = {n}: the printed table"
        );
        for f in [
            "summary.json",
            "summary.csv",
            "trials.csv",
            "scenario.resolved.toml",
        ] {
            let (a, b) = (
                std::fs::read(single.join(f)).unwrap(),
                std::fs::read(merged.join(f)).unwrap(),
            );
            assert!(a == b, "N = {n}: {f} differs from the single run");
        }
        let figs = files(&single.join("figures"));
        assert_eq!(figs, files(&merged.join("figures")), "N = {n}");
        assert!(figs.contains(&"histograms.json".to_owned()));
        for f in &figs {
            let (a, b) = (
                std::fs::read(single.join("figures").join(f)).unwrap(),
                std::fs::read(merged.join("figures").join(f)).unwrap(),
            );
            assert!(a == b, "N = {n}: figures/{f} differs from the single run");
        }
    }
}

#[test]
fn shard_sets_that_are_not_one_run_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("small.toml");
    let small = SCENARIO.replace("trials = 1700", "trials = 1200");
    std::fs::write(&file, &small).unwrap();
    let other = tmp.path().join("other.toml");
    std::fs::write(&other, small.replace("bias = 88.77", "bias = 88.5")).unwrap();
    let base = tmp.path().join("a");
    let two = shards(&file, &base, 2, &["--no-plots"]);
    let three = shards(&file, &base, 3, &[]);
    let seeded = shards(&file, &tmp.path().join("seeded"), 2, &["--seed", "7"]);
    let foreign = shards(&other, &tmp.path().join("b"), 2, &[]);
    let out = tmp.path().join("out");
    let merge = |dirs: &[&PathBuf]| {
        let mut args = vec!["merge", "--out", s(&out), "--no-plots"];
        args.extend(dirs.iter().map(|d| s(d)));
        fails(&args)
    };
    let e = merge(&[&two[0]]);
    assert!(e.contains("missing shard 1/2"), "{e}");
    let e = merge(&[&three[0], &three[2]]);
    assert!(
        e.contains("missing shard 1/3") && e.contains(s(&three[2])),
        "{e}"
    );
    let e = merge(&[&two[0], &two[0]]);
    assert!(
        e.contains("shard 0/2 again") && e.contains(s(&two[0])),
        "{e}"
    );
    let e = merge(&[&two[0], &three[1]]);
    assert!(
        e.contains(&format!("{}/shard.json", s(&three[1]))) && e.contains("one of 2 shards"),
        "{e}"
    );
    let e = merge(&[&two[0], &foreign[1]]);
    assert!(
        e.contains(&format!("{}/shard.json", s(&foreign[1])))
            && e.contains("another run")
            && e.contains("scenario"),
        "{e}"
    );
    let e = merge(&[&two[0], &seeded[1]]);
    assert!(
        e.contains("another run") && e.contains("seed: ") && e.contains(" vs 7)"),
        "{e}"
    );
    // No shard.json at all.
    let e = merge(&[&two[0], &tmp.path().to_path_buf()]);
    assert!(e.contains("shard.json: missing"), "{e}");
    // A garbled shard.json.
    let broken = tmp.path().join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    std::fs::write(broken.join("shard.json"), "[1, 2").unwrap();
    let e = merge(&[&two[0], &broken]);
    assert!(
        e.contains("broken/shard.json") && e.contains("not a shard"),
        "{e}"
    );
    // Another program version.
    let old = tmp.path().join("old");
    std::fs::create_dir_all(&old).unwrap();
    let text = std::fs::read_to_string(two[1].join("shard.json")).unwrap();
    let v = format!("\"version\":\"{}\"", env!("CARGO_PKG_VERSION"));
    std::fs::write(
        old.join("shard.json"),
        text.replacen(&v, "\"version\":\"0.0.1\"", 1),
    )
    .unwrap();
    let e = merge(&[&two[0], &old]);
    assert!(
        e.contains("old/shard.json") && e.contains("written by magsonde 0.0.1"),
        "{e}"
    );
    // The complete set merges.
    ok(&[
        "merge",
        "--out",
        s(&out),
        "--no-plots",
        s(&two[0]),
        s(&two[1]),
    ]);
    assert!(out.join("summary.json").is_file());
    assert!(!out.join("figures").exists());
}

#[test]
fn adaptive_runs_cannot_be_sharded() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("adaptive.toml");
    std::fs::write(
        &file,
        SCENARIO.replace(
            "trials = 1700\nper_trial_output = true\n",
            "[monte_carlo.adaptive]\ntolerance = 0.01\nblock_size = 500\nmax_trials = 2000\n",
        ),
    )
    .unwrap();
    let e = fails(&[
        "run",
        s(&file),
        "--shard",
        "0/2",
        "--out",
        s(&tmp.path().join("o")),
    ]);
    assert!(
        e.contains("adaptive.toml") && e.contains("cannot be sharded"),
        "{e}"
    );
}
