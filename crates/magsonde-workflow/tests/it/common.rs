//! A scenario and a store that fails on demand.

use std::io::{self, Write};
use std::path::Path;

use magsonde_mc::files::session::WriteFn;
use magsonde_mc::scenario::Scenario;
use magsonde_workflow::store::{ReadSeek, Store, Stream};
use magsonde_workflow::{Error, MemoryStore, Result};

/// The CLI tests' two-point scenario: 2 sweep points × 1700 trials = 4 chunks
/// of 500 (the last partial) each; two estimators (one with the joint fit);
/// per-trial output.
pub const TWO_POINT_SCENARIO: &str = include_str!("../../../../tests/it/two_point.toml");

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
