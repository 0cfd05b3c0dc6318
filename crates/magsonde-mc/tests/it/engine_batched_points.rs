//! Small sweep points run together (the waves of consecutive points share
//! one parallel batch, `engine::run_fixed`): the results are those of every
//! point run on its own, for 1 and 2 threads, and the observer sees one
//! progress call and one checkpoint per wave of each point, with the rows
//! in (point, trial) order, exactly as when the points run one by one; and
//! the chunk pipeline gives the same run wherever its consumer runs.

use magsonde_mc::engine::{
    EngineConfig, NoObserver, Observer, Progress, ResumeState, TrialRow, run_in_pool,
};
use magsonde_mc::scenario::Scenario;

const SCENARIO: &str = r#"
[sensor]
bias = 88.77
scale_factor_axial = 82.0
scale_factor_transverse = 69.5
mount_deg = 75.0
noise = { sigma = 0.5 }
[experiment]
field = 0.46
angles_deg = [0.0, 45.0, 90.0, 135.0, 180.0]
spin_hz = 10.0
sample_rate_hz = 160.0
cycles = 2
[monte_carlo]
trials = 25
[[analysis.estimator]]
name = "report"
[sweep]
[[sweep.param]]
path = "experiment.spin_hz"
values = [3.0, 5.0, 7.0, 10.0, 13.0, 17.0, 20.0]
"#;

/// 25 trials in chunks of 10: 3 chunks (10, 10, 5) per point, one wave
/// each, so batches of up to 7 chunks hold the waves of two points (and
/// the last batch one).
fn cfg() -> EngineConfig {
    EngineConfig {
        chunk_size: 10,
        wave_chunks: 7,
        ..EngineConfig::default()
    }
}

#[derive(Default)]
struct Recorder {
    rows: Vec<(usize, u64)>,
    progress: Vec<(usize, u64)>,
    checkpoints: Vec<String>,
}

impl Observer for Recorder {
    fn progress(&mut self, p: &Progress) {
        self.progress.push((p.point, p.trials_done));
    }
    fn wants_trial_rows(&self) -> bool {
        true
    }
    fn trial_rows(&mut self, rows: &[TrialRow]) -> Result<(), String> {
        self.rows
            .extend(rows.iter().map(|r| (r.sweep_point, r.trial)));
        Ok(())
    }
    fn checkpoint(&mut self, state: &ResumeState) -> Result<(), String> {
        self.checkpoints
            .push(serde_json::to_string(state).map_err(|e| e.to_string())?);
        Ok(())
    }
}

fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
}

#[test]
fn batched_points_equal_points_run_alone() {
    let pts = Scenario::parse("batched.toml", SCENARIO)
        .unwrap()
        .points()
        .unwrap();
    let (p1, p2) = (pool(1), pool(2));
    let mut rec1 = Recorder::default();
    let one = run_in_pool(&p1, &pts, &cfg(), &mut rec1).unwrap();
    let mut rec2 = Recorder::default();
    let two = run_in_pool(&p2, &pts, &cfg(), &mut rec2).unwrap();
    assert_eq!(format!("{one:?}"), format!("{two:?}"));
    assert_eq!(rec1.rows, rec2.rows);
    assert_eq!(rec1.checkpoints, rec2.checkpoints);
    for (k, point) in pts.iter().enumerate() {
        let alone = run_in_pool(&p2, std::slice::from_ref(point), &cfg(), &mut NoObserver).unwrap();
        assert_eq!(
            format!("{:?}", alone.points[0]),
            format!("{:?}", one.points[k]),
            "point {k}"
        );
    }
    // One wave per point, each with its progress and checkpoint (after
    // which the point is finished); rows in (point, trial) order.
    assert_eq!(rec1.progress.len(), pts.len());
    assert_eq!(rec1.checkpoints.len(), pts.len());
    for (w, &(point, done)) in rec1.progress.iter().enumerate() {
        assert_eq!((point, done), (w, 25 * (w as u64 + 1)));
        let state: ResumeState = serde_json::from_str(&rec1.checkpoints[w]).unwrap();
        assert_eq!(state.finished.len(), w + 1);
        assert!(state.current.is_none());
    }
    assert_eq!(rec1.rows.len(), 25 * pts.len() * 4);
    let mut sorted = rec1.rows.clone();
    sorted.sort();
    assert_eq!(sorted, rec1.rows, "rows in (point, trial) order");
}

/// The chunk pipeline (`engine::ordered`) with its consumer on a worker of
/// the pool, as when `study` runs its scenarios as tasks of one pool: four
/// runs at once on two threads, each waiting for its chunks while running
/// the others', neither deadlock nor differ from a run whose consumer is
/// not a worker. The narrowest window (`wave_chunks: 1` on one thread:
/// two chunks ahead) gives the same bits and rows too.
#[test]
fn consumers_on_pool_workers_and_any_window_give_the_same_run() {
    let pts = Scenario::parse("batched.toml", SCENARIO)
        .unwrap()
        .points()
        .unwrap();
    let p2 = pool(2);
    let mut outside = Recorder::default();
    let reference = run_in_pool(&p2, &pts, &cfg(), &mut outside).unwrap();
    let runs: Vec<(String, Recorder)> = p2.install(|| {
        use rayon::prelude::*;
        (0..4)
            .into_par_iter()
            .map(|_| {
                let mut rec = Recorder::default();
                let r = run_in_pool(&p2, &pts, &cfg(), &mut rec).unwrap();
                (format!("{r:?}"), rec)
            })
            .collect()
    });
    for (r, rec) in &runs {
        assert_eq!(r, &format!("{reference:?}"));
        assert_eq!(rec.rows, outside.rows);
        assert_eq!(rec.checkpoints, outside.checkpoints);
        assert_eq!(rec.progress, outside.progress);
    }
    let narrow = EngineConfig {
        wave_chunks: 1,
        ..cfg()
    };
    let mut rec = Recorder::default();
    let r = run_in_pool(&pool(1), &pts, &narrow, &mut rec).unwrap();
    assert_eq!(format!("{r:?}"), format!("{reference:?}"));
    assert_eq!(rec.rows, outside.rows);
}
