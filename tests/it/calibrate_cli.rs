//! `magsonde calibrate` end to end: the report's tables, a simulated time
//! series, and bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn magsonde(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_magsonde"))
        .args(args)
        .output()
        .expect("run magsonde")
}

fn repo(path: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(path)
        .display()
        .to_string()
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = magsonde(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The report's choices for each data set, and what the CLI must print for
/// them (printed precision; see crates/magsonde-est/tests/it/report_arl_mr_524.rs
/// for the numbers the report prints differently and why).
#[test]
fn reproduces_the_report_through_the_cli() {
    struct Case {
        table: u32,
        args: &'static [&'static str],
        avg: Option<(&'static str, &'static str, &'static str)>,
        amp: (&'static str, &'static str, &'static str),
        bias: &'static str,
    }
    let cases = [
        Case {
            table: 1,
            args: &[
                "--sensor",
                "orthogonal",
                "--outliers-amplitude",
                "manual:3,5",
            ],
            avg: None,
            amp: ("11.33", "0.08", "24.63"),
            bias: "83.50",
        },
        Case {
            table: 2,
            args: &["--sensor", "inclined", "--outliers-average", "manual:3,4"],
            avg: Some(("9.76", "88.77", "82.00")),
            amp: ("30.87", "0.14", "69.48"),
            bias: "88.77",
        },
        Case {
            table: 3,
            args: &["--sensor", "orthogonal"],
            avg: None,
            amp: ("9.95", "0.19", "21.63"),
            bias: "124.67",
        },
        Case {
            table: 4,
            args: &["--sensor", "inclined", "--outliers-average", "manual:1,3"],
            avg: Some(("-9.63", "74.22", "-80.87")),
            amp: ("29.25", "0.06", "65.83"),
            bias: "74.22",
        },
    ];
    for c in cases {
        let data = repo(&format!("scenarios/data/arl-mr-524-table-{}.csv", c.table));
        let mut args = vec!["calibrate", data.as_str(), "--json"];
        args.extend_from_slice(c.args);
        let v = json(&args);
        let cal = &v["calibration"];
        let p = |x: &serde_json::Value| format!("{:.2}", f(x));
        assert_eq!(p(&cal["bias"]["value"]), c.bias, "table {}", c.table);
        let amp = &cal["amplitude_line"];
        assert_eq!(p(&amp["slope"]["value"]), c.amp.0, "table {}", c.table);
        assert_eq!(p(&amp["intercept"]["value"]), c.amp.1, "table {}", c.table);
        assert_eq!(
            p(&cal["sf_amplitude"]["value"]),
            c.amp.2,
            "table {}",
            c.table
        );
        match c.avg {
            Some((slope, intercept, sf)) => {
                let avg = &cal["average_line"];
                assert_eq!(p(&avg["slope"]["value"]), slope, "table {}", c.table);
                assert_eq!(
                    p(&avg["intercept"]["value"]),
                    intercept,
                    "table {}",
                    c.table
                );
                assert_eq!(p(&cal["sf_average"]["value"]), sf, "table {}", c.table);
            }
            None => assert!(cal["average_line"].is_null()),
        }
        assert_eq!(v["input"]["kind"], "reduced_table");
    }
}

#[test]
fn readable_report_has_tables_audit_and_ratio_test() {
    let data = repo("scenarios/data/arl-mr-524-table-2.csv");
    let out = magsonde(&[
        "calibrate",
        &data,
        "--sensor",
        "inclined",
        "--outliers",
        "bonferroni",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for want in [
        "Average line: average ~ const + cos(theta_m)",
        "Amplitude line: amplitude ~ const + |sin(theta_m)|",
        "R-squared:",
        "P>|t|",
        "removed observation 4",
        "removed observation 3",
        "Sf_avg = s_avg/(|M| cos θ2)",
        "Ratio test",
        "Fieller",
        "the two scale factors differ",
        "Joint fit of (b, Sf, θ2)",
    ] {
        assert!(text.contains(want), "missing {want:?} in:\n{text}");
    }
}

/// `magsonde simulate SCENARIO --out DIR`, which must succeed.
fn simulate_into(scenario: &Path, out_dir: &Path) {
    let out = magsonde(&[
        "simulate",
        scenario.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A simulated time series with first-order roll-off and little noise: the
/// sine-fit calibration's amplitude/average ratio is the filter's gain at the
/// spin frequency (from meta.json), within the estimate's own uncertainty.
#[test]
fn time_series_ratio_matches_the_filter_gain() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(
        dir.path(),
        "rolloff.toml",
        r#"
[sensor]
bias = 88.77
scale_factor = 82.0
mount_deg = 75.0
[sensor.bandwidth]
model = "first_order"
cutoff_hz = 16.0
[sensor.noise]
sigma = 0.05
[experiment]
field = 0.46
angles_deg = { set = "arl-mr-524-table-2" }
spin_hz = 10.0
sample_rate_hz = 1000.0
cycles = 10
warmup_samples = 500
roll_phase_deg = "random"
"#,
    );
    let sim_out = dir.path().join("sim");
    simulate_into(&scenario, &sim_out);
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sim_out.join("meta.json")).unwrap()).unwrap();
    let gain = f(&meta["filter_gain_at_spin"]);
    let records = sim_out.join("records.csv");
    let v = json(&[
        "calibrate",
        records.to_str().unwrap(),
        "--sensor",
        "inclined",
        "--reduce",
        "sine3",
        "--json",
    ]);
    assert_eq!(v["input"]["kind"], "time_series");
    assert_eq!(v["reductions"].as_array().unwrap().len(), 12);
    let r = &v["calibration"]["ratio"]["ratio"];
    let (ratio, se) = (f(&r["value"]), f(&r["std_error"]));
    assert!(
        (ratio - gain).abs() < 4.0 * se,
        "ratio {ratio} ± {se} vs gain {gain}"
    );
    let sf_avg = &v["calibration"]["sf_average"];
    assert!((f(&sf_avg["value"]) - 82.0).abs() < 4.0 * f(&sf_avg["std_error"]));
}

#[test]
fn bad_input_exits_2_naming_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: Vec<(&str, PathBuf, Vec<&str>, &str)> = vec![
        (
            "empty file",
            write(d, "empty.csv", ""),
            vec!["--sensor", "inclined"],
            "empty.csv: the file is empty",
        ),
        (
            "missing column",
            write(d, "nocol.csv", "angle_deg,average\n0,1\n"),
            vec!["--sensor", "inclined"],
            "nocol.csv:1: missing column `amplitude`",
        ),
        (
            "non-numeric cell",
            write(
                d,
                "text.csv",
                "angle_deg,average,amplitude\n0,1,0\n90,x,2\n",
            ),
            vec!["--sensor", "inclined"],
            "text.csv:3: column `average` (column 2): `x` is not a number",
        ),
        (
            "ragged row",
            write(
                d,
                "ragged.csv",
                "angle_deg,average,amplitude\n0,1,0\n90,1\n",
            ),
            vec!["--sensor", "inclined"],
            "ragged.csv:3: this row has 2 fields but the header has 3",
        ),
        (
            "nan cell",
            write(d, "nan.csv", "angle_deg,average,amplitude\n0,NaN,0\n"),
            vec!["--sensor", "inclined"],
            "nan.csv:2: column `average` (column 2): `NaN` is not a finite number",
        ),
        (
            "all angles identical",
            write(
                d,
                "same.csv",
                "angle_deg,average,amplitude\n30,1,1\n30,1.1,1.2\n30,0.9,1.1\n30,1,1\n",
            ),
            vec!["--sensor", "inclined"],
            "rank-deficient",
        ),
        (
            "too few records",
            write(d, "two.csv", "angle_deg,average,amplitude\n0,1,0\n90,2,3\n"),
            vec!["--sensor", "inclined"],
            "too few",
        ),
        (
            "manual observation out of range",
            repo("scenarios/data/arl-mr-524-table-2.csv").into(),
            vec!["--sensor", "inclined", "--outliers", "manual:13"],
            "13",
        ),
        (
            "bad policy",
            repo("scenarios/data/arl-mr-524-table-2.csv").into(),
            vec!["--sensor", "inclined", "--outliers", "sometimes"],
            "--outliers",
        ),
        (
            "bad reduction",
            write(
                d,
                "ts.csv",
                "record,angle_deg,t_s,output\n0,0,0,1\n0,0,0.1,2\n",
            ),
            vec!["--sensor", "inclined", "--reduce", "max", "--spin-hz", "1"],
            "invalid value 'max' for '--reduce",
        ),
        (
            "time series without spin",
            write(
                d,
                "ts2.csv",
                "record,angle_deg,t_s,output\n0,0,0,1\n0,0,0.1,2\n",
            ),
            vec!["--sensor", "inclined"],
            "--spin-hz",
        ),
    ];
    for (name, path, extra, want) in cases {
        let mut args = vec!["calibrate", path.to_str().unwrap()];
        args.extend(extra);
        let out = magsonde(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(stderr.contains(want), "{name}: want {want:?} in {stderr}");
    }
}

#[test]
fn bom_and_crlf_are_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo("scenarios/data/arl-mr-524-table-2.csv")).unwrap();
    let crlf = format!("\u{feff}{}", text.replace('\n', "\r\n"));
    let p = write(dir.path(), "bom.csv", &crlf);
    let v = json(&[
        "calibrate",
        p.to_str().unwrap(),
        "--sensor",
        "inclined",
        "--outliers-average",
        "manual:3,4",
        "--json",
    ]);
    assert_eq!(
        format!("{:.2}", f(&v["calibration"]["sf_average"]["value"])),
        "82.00"
    );
}

#[test]
fn plots_writes_figures_1_to_3_for_each_line() {
    let dir = tempfile::tempdir().unwrap();
    let data = repo("scenarios/data/arl-mr-524-table-2.csv");
    for (format, ext) in [("png", "png"), ("svg", "svg")] {
        let plots = dir.path().join(format);
        let v = json(&[
            "calibrate",
            &data,
            "--sensor",
            "inclined",
            "--outliers-average",
            "manual:3,4",
            "--json",
            "--plots",
            plots.to_str().unwrap(),
            "--format",
            format,
        ]);
        let figures = v["figures"].as_array().unwrap();
        assert_eq!(figures.len(), 12, "{format}: {figures:?}");
        for role in ["average", "amplitude"] {
            for kind in [
                "fit",
                "residuals-x",
                "residuals-obs",
                "qq",
                "cooks",
                "leverage",
            ] {
                let p = plots.join(format!("arl-mr-524-table-2-{role}-{kind}.{ext}"));
                let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                if ext == "png" {
                    let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
                    assert_eq!(img.dimensions(), (1200, 800), "{}", p.display());
                    // Drawn content in the plot area: non-white pixels in the centre.
                    let drawn = (300..900)
                        .flat_map(|x| (200..600).map(move |y| (x, y)))
                        .filter(|&(x, y)| img.get_pixel(x, y).0 != [255, 255, 255])
                        .count();
                    assert!(drawn > 1000, "{}: blank ({drawn})", p.display());
                } else {
                    assert!(String::from_utf8(bytes).unwrap().contains("<svg"));
                }
            }
        }
        // report.html: the text report, the 12 figures and the --json output.
        let html = std::fs::read_to_string(plots.join("report.html")).unwrap();
        crate::html_check::check_well_formed(&html);
        crate::html_check::check_self_contained(&html);
        assert_eq!(html.matches(" src=\"data:image/").count(), 12, "{format}");
        let mut embedded = crate::html_check::embedded_json(&html);
        let mut printed = v.clone();
        // The figure paths are the same files; compare the numbers.
        embedded["figures"] = serde_json::Value::Null;
        printed["figures"] = serde_json::Value::Null;
        assert_eq!(
            embedded, printed,
            "{format}: embedded results differ from --json"
        );
        let text = magsonde(&[
            "calibrate",
            &data,
            "--sensor",
            "inclined",
            "--outliers-average",
            "manual:3,4",
        ]);
        for line in String::from_utf8(text.stdout)
            .unwrap()
            .lines()
            .filter(|l| l.contains("Sf"))
        {
            let esc = line
                .replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;");
            assert!(html.contains(&esc), "report.html lacks `{line}`");
        }
    }
}

/// The commands of `magsonde calibrate --help`'s examples and of docs/guide.md's calibrate
/// examples whose files ship with the repository, each as its arguments after `magsonde`
/// (a `*` in a file name expanded, `--plots DIR` and `--certificate DIR` pointed at `out`).
fn example_commands(out: &Path) -> Vec<(String, Vec<String>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let help = super::common::magsonde()
        .args(["calibrate", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8(help.stdout).unwrap();
    let mut commands: Vec<String> = help
        .lines()
        .map(str::trim)
        .filter_map(|l| l.strip_prefix("magsonde "))
        .map(str::to_owned)
        .collect();
    assert!(
        commands.len() >= 4,
        "the help has {} examples",
        commands.len()
    );
    let guide = std::fs::read_to_string(root.join("docs/guide.md")).unwrap();
    let mut joined = String::new();
    for line in guide.lines() {
        joined.push_str(line.trim_end_matches('\\').trim_end());
        if line.ends_with('\\') {
            joined.push(' ');
        } else {
            if let Some(rest) = joined.trim().strip_prefix("cargo run --release -- ")
                && rest.starts_with("calibrate ")
            {
                commands.push(rest.to_owned());
            }
            joined.clear();
        }
    }
    let mut runs = Vec::new();
    for c in commands {
        let mut args = Vec::new();
        let mut words = c.split_whitespace();
        while let Some(w) = words.next() {
            if w == "--plots" || w == "--certificate" {
                words.next();
                args.push(w.to_owned());
                args.push(out.join(format!("ex{}", runs.len())).display().to_string());
            } else if let Some((dir, pat)) = w.rsplit_once('/')
                && let Some((pre, post)) = pat.split_once('*')
            {
                let mut names: Vec<String> = std::fs::read_dir(root.join(dir))
                    .map(|d| {
                        d.filter_map(|e| e.ok())
                            .map(|e| e.file_name().to_string_lossy().into_owned())
                            .filter(|n| n.starts_with(pre) && n.ends_with(post))
                            .collect()
                    })
                    .unwrap_or_default();
                names.sort();
                args.extend(names.into_iter().map(|n| format!("{dir}/{n}")));
            } else {
                args.push(w.to_owned());
            }
        }
        // Only the examples whose input files ship with the repository.
        let ships = args
            .iter()
            .filter(|a| a.ends_with(".csv"))
            .all(|a| root.join(a).exists());
        if ships {
            runs.push((c, args));
        }
    }
    runs
}

#[test]
fn every_calibrate_example_of_the_help_and_the_guide_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = example_commands(tmp.path());
    assert!(runs.len() >= 8, "{} examples", runs.len());
    let mut failures = Vec::new();
    for (text, args) in &runs {
        let out = super::common::magsonde()
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        if out.status.code() != Some(0) {
            failures.push(format!(
                "`{text}`: exit {:?}: {}",
                out.status.code(),
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The shipped recorded example (`scenarios/recorded/rolloff-*hz.csv`: an analog 16 Hz
/// first-order sensor at 2, 5, 10 and 20 Hz) with the default flags: the latency is
/// estimated, none is found, and the verdict is first_order with 16 Hz inside its
/// interval.
#[test]
fn shipped_example_reads_first_order_by_default() {
    let files: Vec<String> = [2, 5, 10, 20]
        .iter()
        .map(|f| repo(&format!("scenarios/recorded/rolloff-{f}hz.csv")))
        .collect();
    let mut args: Vec<&str> = vec!["calibrate", "--sensor", "inclined", "--json"];
    args.extend(files.iter().map(String::as_str));
    let v = json(&args);
    let fr = &v["frequency"];
    assert_eq!(fr["latency"]["mode"], "estimated", "{}", fr["latency"]);
    assert_eq!(fr["verdict"]["explanation"], "rolloff");
    assert_eq!(fr["verdict"]["model"], "first_order");
    let models = fr["models"].as_array().unwrap();
    let fo = models.iter().find(|m| m["name"] == "first_order").unwrap();
    let fc = &fo["params"]["cutoff_hz"];
    assert!(f(&fc["ci"][0]) < 16.0 && 16.0 < f(&fc["ci"][1]), "{fc}");
    let tau = &fo["params"]["latency_s"];
    assert!(f(&tau["ci"][0]) < 0.0 && 0.0 < f(&tau["ci"][1]), "{tau}");
}

/// The same experiment simulated with the zero-order-hold recursion instead of the analog
/// output (`discretization = "exact"`): the hold lags by about half a sample, 2.5 ms at
/// 200 samples/s. With the default flags the latency is fitted and the verdict is
/// first_order with 16 Hz inside its interval; with the latency fixed at 0 no model fits
/// and the verdict is misfit, with the rescaled verdict kept for reference.
#[test]
fn a_delayed_recording_reads_first_order_by_default_and_misfit_with_no_latency() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = std::fs::read_to_string(repo("scenarios/recorded/rolloff.toml")).unwrap();
    let mut files = Vec::new();
    for rate in [2, 5, 10, 20] {
        let text = scenario
            .replace("discretization = \"analog\"", "discretization = \"exact\"")
            .replace("spin_hz = 10.0", &format!("spin_hz = {rate}.0"));
        assert!(text.contains("\"exact\"") && text.contains(&format!("spin_hz = {rate}.0")));
        let toml = write(dir.path(), &format!("rolloff-{rate}.toml"), &text);
        let out_dir = dir.path().join(format!("rec-{rate}"));
        simulate_into(&toml, &out_dir);
        files.push(out_dir.join("records.csv").to_str().unwrap().to_owned());
    }
    let mut args: Vec<&str> = vec!["calibrate", "--sensor", "inclined", "--json"];
    args.extend(files.iter().map(String::as_str));
    let v = json(&args);
    let fr = &v["frequency"];
    assert_eq!(fr["latency"]["mode"], "estimated", "{}", fr["latency"]);
    assert_eq!(fr["verdict"]["explanation"], "rolloff");
    assert_eq!(fr["verdict"]["model"], "first_order");
    let models = fr["models"].as_array().unwrap();
    let model = |name: &str| models.iter().find(|m| m["name"] == name).unwrap();
    let fc = &model("first_order")["params"]["cutoff_hz"];
    assert!(f(&fc["ci"][0]) < 16.0 && 16.0 < f(&fc["ci"][1]), "{fc}");
    assert!(fc["at_bound"].is_null());
    let tau = f(&model("first_order")["params"]["latency_s"]["estimate"]);
    assert!((0.002..0.003).contains(&tau), "τ = {tau}");
    // second_order's damping is at the top of its range: marked, and not the verdict.
    assert_eq!(
        model("second_order")["params"]["damping"]["at_bound"],
        "upper"
    );
    assert!(fr["rescaled_verdict"].is_null() && fr["verdict"]["misfit"].is_null());

    let mut fixed = args.clone();
    fixed.extend(["--latency", "0"]);
    let v = json(&fixed);
    let fr = &v["frequency"];
    assert_eq!(fr["latency"]["mode"], "fixed");
    assert_eq!(fr["verdict"]["explanation"], "misfit");
    let m = &fr["verdict"]["misfit"];
    assert!(f(&m["p_lack_of_fit"]) < 1e-3, "{m}");
    assert!(
        fr["verdict"]["reason"]
            .as_str()
            .unwrap()
            .contains("--latency free")
    );
    assert_eq!(fr["rescaled_verdict"]["rescaled"], true);
    assert_eq!(fr["rescaled_verdict"]["explanation"], "rolloff");
    // The text says it too.
    let mut text_args: Vec<&str> = vec!["calibrate", "--sensor", "inclined", "--latency", "0"];
    text_args.extend(files.iter().map(String::as_str));
    let out = magsonde(&text_args);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "latency τ fixed: the given τ = 0 s",
        "Verdict: MISFIT (model second_order",
        "χ²-rescaled, for reference only",
    ] {
        assert!(text.contains(want), "missing {want:?} in:\n{text}");
    }
}

/// `--budget` with a bad file exits 2 naming its line and key; with
/// `--certificate` the certificate's three files are written.
#[test]
fn a_budget_file_is_checked_and_a_certificate_written() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[angle_setting]\nu = 0.1\ndistribution = \"gaussian\"\n",
    )
    .unwrap();
    let data = repo("scenarios/data/arl-mr-524-table-2.csv");
    let out = magsonde(&[
        "calibrate",
        &data,
        "--sensor",
        "inclined",
        "--budget",
        bad.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("bad.toml:3: key `angle_setting.distribution`"),
        "{stderr}"
    );
    let budget = dir.path().join("b.toml");
    let example = std::fs::read_to_string(repo("scenarios/budget/example.toml")).unwrap();
    std::fs::write(
        &budget,
        example.replace("max_trials = 2000000", "max_trials = 20000"),
    )
    .unwrap();
    let cert = dir.path().join("cert");
    let out = magsonde(&[
        "calibrate",
        &data,
        "--sensor",
        "inclined",
        "--outliers-average",
        "manual:3,4",
        "--budget",
        budget.to_str().unwrap(),
        "--certificate",
        cert.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["certificate.html", "certificate.md", "certificate.json"] {
        assert!(cert.join(f).is_file(), "{f}");
    }
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("Validation by the Monte Carlo method"),
        "{text}"
    );
}

/// A reader that closes the pipe before the report is written (`| head -0`) ends the
/// command quietly: exit code 0, nothing on stderr, no panic.
#[test]
fn a_closed_stdout_ends_the_command_quietly() {
    for json in [true, false] {
        let table = repo("scenarios/data/arl-mr-524-table-2.csv");
        let mut args = vec!["calibrate", table.as_str(), "--sensor", "inclined"];
        if json {
            args.push("--json");
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_magsonde"))
            .args(&args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("run magsonde");
        drop(child.stdout.take());
        let out = child.wait_with_output().expect("wait for magsonde");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {stderr}");
        assert!(stderr.is_empty(), "{args:?}: {stderr}");
    }
}
