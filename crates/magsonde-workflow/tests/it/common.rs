//! A scenario and a store that fails on demand.

use std::io::{self, Write};
use std::path::Path;

use magsonde_mc::files::session::WriteFn;
use magsonde_mc::scenario::Scenario;
use magsonde_workflow::store::{ReadSeek, Store, Stream};
use magsonde_workflow::{Error, MemoryStore, Result};

/// 2 sweep points × 1700 trials = 4 chunks of 500 (the last partial) each;
/// two estimators (one with the joint fit); per-trial output.
pub const TWO_POINT_SCENARIO: &str = r#"
name = "wf"
[sensor]
bias = 88.77
scale_factor_axial = 82.0
scale_factor_transverse = 69.5
mount_deg = 75.0
noise = { sigma = 0.5 }
bandwidth = { model = "first_order", cutoff_hz = 16.0 }
[experiment]
field = 0.46
angles_deg = [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0]
spin_hz = 10.0
sample_rate_hz = 160.0
cycles = 2
[monte_carlo]
trials = 1700
per_trial_output = true
[[analysis.estimator]]
name = "report"
[[analysis.estimator]]
name = "sine"
level = "sine3"
amplitude = "sine3"
joint = true
[sweep]
[[sweep.param]]
path = "experiment.spin_hz"
values = [5.0, 10.0]
"#;

/// The two-point scenario, parsed.
pub fn scenario() -> Scenario {
    Scenario::parse("wf.toml", TWO_POINT_SCENARIO).unwrap()
}

/// A [`MemoryStore`] whose atomic writes of one file name fail while
/// `fail` is set, as a run killed before that file is written.
#[derive(Debug, Clone, Default)]
pub struct Flaky {
    pub inner: MemoryStore,
    pub fail: Option<&'static str>,
}

impl Store for Flaky {
    fn ensure_dir(&self, dir: &Path) -> Result {
        self.inner.ensure_dir(dir)
    }

    fn write_atomic(
        &self,
        path: &Path,
        fill: &mut dyn FnMut(&mut dyn Write) -> io::Result<()>,
    ) -> Result {
        if self.fail.is_some_and(|name| path.ends_with(name)) {
            return Err(Error::runtime(format!("{}: disk full", path.display())));
        }
        self.inner.write_atomic(path, fill)
    }

    fn read_text(&self, path: &Path) -> Result<String> {
        self.inner.read_text(path)
    }

    fn is_file(&self, path: &Path) -> bool {
        self.inner.is_file(path)
    }

    fn is_dir(&self, path: &Path) -> bool {
        self.inner.is_dir(path)
    }

    fn remove_file(&self, path: &Path) -> io::Result<()> {
        self.inner.remove_file(path)
    }

    fn rename(&self, from: &Path, to: &Path) -> io::Result<()> {
        self.inner.rename(from, to)
    }

    fn file_len(&self, path: &Path) -> io::Result<u64> {
        self.inner.file_len(path)
    }

    fn create_stream(&self, path: &Path) -> io::Result<Box<dyn Stream>> {
        self.inner.create_stream(path)
    }

    fn resume_stream(&self, path: &Path, len: u64) -> io::Result<Box<dyn Stream>> {
        self.inner.resume_stream(path, len)
    }

    fn open_read(&self, path: &Path) -> io::Result<Box<dyn ReadSeek>> {
        self.inner.open_read(path)
    }

    fn writer(&self, path: &Path) -> WriteFn {
        self.inner.writer(path)
    }

    fn remove_temporaries(&self, dir: &Path, name: &str) {
        self.inner.remove_temporaries(dir, name);
    }
}

/// The text of a file the workflow wrote.
pub fn text(store: &MemoryStore, path: &str) -> String {
    String::from_utf8(
        store
            .get(Path::new(path))
            .unwrap_or_else(|| panic!("{path} missing")),
    )
    .unwrap()
}
