//! The text table of `magsonde bench` (docs/performance.md).

use magsonde_mc::bench::results::{BenchReport, Figure};

/// The readable report: the ns per simulated sample and trials/s of every
/// timed item, the verdicts, the mean ratios and the peak memory.
pub fn text(r: &BenchReport) -> String {
    let mut s = String::new();
    line(
        &mut s,
        format!(
            "magsonde bench: {}, {} simulated samples per trial, best of {}",
            r.workload, r.samples_per_trial, r.repeat
        ),
    );
    if let Some(l) = &r.load_average_before {
        line(
            &mut s,
            format!(
                "load average before: {l}; after: {}",
                r.load_average_after.as_deref().unwrap_or("?")
            ),
        );
    }
    line(&mut s, String::new());
    timings(&mut s, r);
    line(&mut s, String::new());
    verdicts(&mut s, r);
    s
}

/// Appends `t` and a newline.
fn line(s: &mut String, t: String) {
    s.push_str(&t);
    s.push('\n');
}

/// The timed items: name, figure and trials/s (for the loops and the engine).
fn timed_items(r: &BenchReport) -> [(String, &Figure, Option<f64>); 9] {
    [
        (
            "reference hand loop, lock-step".to_owned(),
            &r.reference_loop,
            Some(r.reference_loop_trials_per_s),
        ),
        (
            "reference hand loop, serial".to_owned(),
            &r.reference_serial_loop,
            Some(r.reference_serial_loop_trials_per_s),
        ),
        (
            "generator, block kernel".to_owned(),
            &r.generator_block_kernel,
            None,
        ),
        (
            format!("generator, lock-step group, {}", r.kernel_path),
            &r.generator_lockstep_group,
            None,
        ),
        (
            "generator, lock-step group, portable".to_owned(),
            &r.generator_lockstep_group_portable,
            None,
        ),
        (
            "generator, general kernel".to_owned(),
            &r.generator_general_kernel,
            None,
        ),
        (
            format!("engine, 1 thread, {}", r.kernel_path),
            &r.engine_1_thread,
            Some(r.engine_1_thread_trials_per_s),
        ),
        (
            "engine, 1 thread, portable".to_owned(),
            &r.engine_1_thread_portable,
            Some(r.engine_1_thread_portable_trials_per_s),
        ),
        (
            format!("engine, {} threads", r.threads),
            &r.engine_n_threads,
            Some(r.engine_n_threads_trials_per_s),
        ),
    ]
}

/// The table of wall and CPU ns per simulated sample and trials/s, with its
/// footnote.
fn timings(s: &mut String, r: &BenchReport) {
    line(
        s,
        format!(
            "{:<38} {:>10} {:>10} {:>12}",
            "ns per simulated sample", "wall", "CPU", "trials/s"
        ),
    );
    let cpu = |f: &Figure| {
        f.cpu_ns_per_sample
            .map_or_else(|| "-".to_owned(), |v| format!("{v:.3}"))
    };
    for (name, f, tps) in timed_items(r) {
        line(
            s,
            format!(
                "{name:<38} {:>10.3} {:>10} {:>12}",
                f.wall_ns_per_sample,
                cpu(f),
                tps.map_or_else(String::new, |v| format!("{v:.0}"))
            ),
        );
    }
    line(
        s,
        format!(
            "(hand loop and generator: {} trials; engine: {} trials; the general kernel and the portable \
             kernel give the same output; the hand loops are portable code; CPU of the {}-thread engine is \
             the sum over threads)",
            r.loop_trials, r.engine_trials, r.threads
        ),
    );
}

/// The verdicts, the mean ratios and the peak memory.
fn verdicts(s: &mut String, r: &BenchReport) {
    for c in &r.checks {
        line(
            s,
            format!(
                "{:<56} {:>6.3}  (target >= {:.2})  {}",
                c.what,
                c.value,
                c.target,
                if c.pass { "PASS" } else { "FAIL" }
            ),
        );
    }
    line(
        s,
        format!(
            "mean ratio Sf_p2p/Sf_avg: engine {}, loop {:.5}",
            r.ratio_mean_engine
                .map_or_else(|| "-".to_owned(), |v| format!("{v:.5}")),
            r.ratio_mean_loop
        ),
    );
    if let Some(m) = r.peak_rss_mib {
        line(s, format!("peak resident memory (VmHWM): {m:.1} MiB"));
    }
}
