//! Reading the data files of a calibration as streams through the [`Store`]: each file is
//! read once, in pieces, its records checked and reduced as they end
//! ([`magsonde_study::record::ReadRecord`]), so a recording of any size is read in the
//! memory of the records being reduced. The files of a run sheet or of a multi-file call
//! are read in parallel on the job's threads; the results are taken in the files' order,
//! so the outcome (and the first error) does not depend on the number of threads.
//!
//! Each file's digest (its length and FNV-1a hash, [`FileDigest`]) is taken while it is
//! read; a file given twice, by its path or as a copy, is refused.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::io::{self, Read};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use magsonde_mc::checkpoint::Fnv1a64;
use magsonde_study::input::{
    self as table, Contents, InputError, ManifestRow, ReadConfig, SeriesRecord,
};
use magsonde_study::record::{ReadData, ReadRecord, ReadSpec};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::monitor::Monitor;
use crate::store::Store;

mod parts;

pub use parts::MIN_SPLIT_BYTES;

/// A file read: its name as given, its length and the FNV-1a hash of its bytes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FileDigest {
    /// The path as given.
    pub file: String,
    /// `fnv1a64:` and 16 hex digits (empty when the file was not hashed: no other file
    /// has its length and no inputs hash was asked for).
    pub hash: String,
    /// Its length in bytes.
    pub bytes: usize,
}

/// How the files of a calibration are read.
pub(crate) struct Reading<'a> {
    /// The store.
    pub(crate) store: &'a dyn Store,
    /// Progress goes here.
    pub(crate) monitor: &'a dyn Monitor,
    /// How to read lab files.
    pub(crate) cfg: &'a ReadConfig,
    /// How each record is checked and reduced.
    pub(crate) spec: ReadSpec,
    /// Whether every file's hash is needed (report.html's inputs hash); otherwise only
    /// files of equal length are hashed, to tell copies.
    pub(crate) hash_all: bool,
    /// A time series this long or longer is read in parts on several threads.
    pub(crate) min_split_bytes: u64,
}

/// Bytes read so far, of a total, for the monitor.
struct Counter<'a> {
    done: AtomicU64,
    total: u64,
    monitor: &'a dyn Monitor,
}

/// A source that hashes and counts what passes through it.
struct Tee<'a, 'c> {
    inner: Box<dyn Read + 'a>,
    hash: Option<Fnv1a64>,
    bytes: usize,
    counter: &'a Counter<'c>,
}

impl Read for Tee<'_, '_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        if let Some(h) = self.hash.as_mut() {
            h.update(&buf[..n]);
        }
        self.bytes += n;
        let c = self.counter;
        let done = c.done.fetch_add(n as u64, Ordering::Relaxed) + n as u64;
        c.monitor.read_progress(done, c.total);
        Ok(n)
    }
}

/// Records read and reduced, kept for their buffers: the next file or part read on any
/// thread reuses one (about one per thread is ever held), so that memory is not asked of
/// the system, and faulted in, again for every file.
#[derive(Default)]
struct Spares(Mutex<Vec<SeriesRecord>>);

impl Spares {
    /// A record to read into, if one is kept.
    fn take(&self) -> Option<SeriesRecord> {
        self.0.lock().ok().and_then(|mut v| v.pop())
    }

    /// Keeps `r` for its buffers.
    fn keep(&self, r: SeriesRecord) {
        if let Ok(mut v) = self.0.lock() {
            v.push(r);
        }
    }
}

/// One file's outcome: its digest (if it was opened) and what reading it gave: the file
/// could not be opened (the outer error) or its content is bad (the inner, naming the
/// file's line).
struct FileRead<T> {
    digest: Option<FileDigest>,
    result: Result<std::result::Result<T, InputError>>,
}

impl Reading<'_> {
    /// Open `path` and run `read` on it through a [`Tee`]; the digest is of the bytes read
    /// (the whole file when `read` succeeds).
    fn through<T>(
        &self,
        path: &Path,
        hash: bool,
        counter: &Counter<'_>,
        read: &dyn Fn(&mut dyn Read) -> std::result::Result<T, InputError>,
    ) -> FileRead<T> {
        let inner = match self.store.open_read(path) {
            Ok(f) => f,
            Err(e) => {
                return FileRead {
                    digest: None,
                    result: Err(Error::input_from(
                        format!("cannot read {}", path.display()),
                        e,
                    )),
                };
            }
        };
        let mut tee = Tee {
            inner,
            hash: hash.then(Fnv1a64::new),
            bytes: 0,
            counter,
        };
        let result = Ok(read(&mut tee));
        let digest = FileDigest {
            file: path.display().to_string(),
            hash: tee.hash.map_or_else(String::new, |h| h.finish()),
            bytes: tee.bytes,
        };
        FileRead {
            digest: Some(digest),
            result,
        }
    }

    /// A data file (a reduced table or a time series), its records checked and reduced;
    /// a large time series in parts on `pool` ([`Reading::in_parts`]).
    fn data_file(
        &self,
        path: &Path,
        hash: bool,
        counter: &Counter<'_>,
        pool: &rayon::ThreadPool,
    ) -> FileRead<ReadData> {
        if !hash
            && pool.current_num_threads() > 1
            && let Some(read) = self.in_parts(path, counter, pool)
        {
            return read;
        }
        let (cfg, spec) = (self.cfg, &self.spec);
        self.through(path, hash, counter, &|src| {
            let mut records = Vec::new();
            let contents = table::read_with(path, src, cfg, &mut |r| {
                records.push(ReadRecord::new(r, spec));
            })?;
            Ok(match contents {
                Contents::Table(t) => ReadData::Table(t),
                Contents::Series(_) => ReadData::Series(records),
            })
        })
    }

    /// The lengths of `paths` (0 for a file that cannot be asked), and which of them
    /// share a length with another file: those are hashed to tell copies.
    fn lengths(&self, paths: &[&Path]) -> (Vec<u64>, Vec<bool>) {
        let lens: Vec<u64> = paths
            .iter()
            .map(|p| self.store.file_len(p).unwrap_or(0))
            .collect();
        let hash = lens
            .iter()
            .map(|l| self.hash_all || lens.iter().filter(|m| *m == l).count() > 1)
            .collect();
        (lens, hash)
    }

    /// Read the data files `paths` in parallel on `pool` (each one given once); `check`
    /// may refuse a file's data, in the files' order.
    ///
    /// # Errors
    /// The first file, in the order given, that is given twice, is a copy of one before
    /// it, cannot be read, or that `check` refuses.
    pub(crate) fn data_files(
        &self,
        paths: &[PathBuf],
        pool: &rayon::ThreadPool,
        check: &dyn Fn(&Path, &ReadData) -> Result<()>,
    ) -> Result<(Vec<FileDigest>, Vec<ReadData>)> {
        let refs: Vec<&Path> = paths.iter().map(PathBuf::as_path).collect();
        let (lens, hash) = self.lengths(&refs);
        let counter = Counter {
            done: AtomicU64::new(0),
            total: lens.iter().sum(),
            monitor: self.monitor,
        };
        let twice = given_twice(&refs);
        let reads: Vec<Option<FileRead<ReadData>>> = pool.install(|| {
            (0..paths.len())
                .into_par_iter()
                .with_max_len(1)
                .map(|i| {
                    (twice[i].is_none()).then(|| self.data_file(&paths[i], hash[i], &counter, pool))
                })
                .collect()
        });
        self.monitor.read_done();
        let mut digests: Vec<FileDigest> = Vec::new();
        let mut out = Vec::with_capacity(paths.len());
        for (i, read) in reads.into_iter().enumerate() {
            let data = accept(&refs, i, &twice, read, &mut digests)?.map_err(Error::input)?;
            check(refs[i], &data)?;
            out.push(data);
        }
        Ok((digests, out))
    }

    /// Read a run sheet, then the data file of each of its rows in parallel on `pool`.
    ///
    /// # Errors
    /// The sheet's own errors; then the first row, in the sheet's order, whose data file
    /// is given twice, is a copy of a file before it, or cannot be read.
    pub(crate) fn manifest(
        &self,
        manifest: &Path,
        pool: &rayon::ThreadPool,
    ) -> Result<(Vec<FileDigest>, Vec<ReadRecord>)> {
        let none = Counter {
            done: AtomicU64::new(0),
            total: 0,
            monitor: &crate::monitor::Silent,
        };
        let sheet = self.through(manifest, true, &none, &|src| {
            table::read_manifest(manifest, src, self.cfg)
        });
        let mut digests = sheet.digest.into_iter().collect::<Vec<_>>();
        let rows = sheet.result?.map_err(Error::input)?;
        let mut refs: Vec<&Path> = vec![manifest];
        refs.extend(rows.iter().map(|r| r.path.as_path()));
        let (lens, hash) = self.lengths(&refs);
        let counter = Counter {
            done: AtomicU64::new(0),
            total: lens[1..].iter().sum(),
            monitor: self.monitor,
        };
        let twice = given_twice(&refs);
        let spares = Spares::default();
        let reads: Vec<Option<FileRead<ReadRecord>>> = pool.install(|| {
            (0..rows.len())
                .into_par_iter()
                .with_max_len(1)
                .map(|i| {
                    twice[i + 1]
                        .is_none()
                        .then(|| self.record_file((&rows[i], i), hash[i + 1], &counter, &spares))
                })
                .collect()
        });
        self.monitor.read_done();
        let mut out = Vec::with_capacity(rows.len());
        for (i, read) in reads.into_iter().enumerate() {
            let record = accept(&refs, i + 1, &twice, read, &mut digests).map_err(|e| {
                Error::input(table::cannot_read(
                    manifest,
                    &rows[i],
                    &crate::calibrate::chain(&e),
                ))
            })?;
            out.push(record.map_err(Error::input)?);
        }
        Ok((digests, out))
    }

    /// The data file of run-sheet row `row` (the `index`-th record), checked and reduced.
    fn record_file(
        &self,
        (row, index): (&ManifestRow, usize),
        hash: bool,
        counter: &Counter<'_>,
        spares: &Spares,
    ) -> FileRead<ReadRecord> {
        self.through(&row.path, hash, counter, &|src| {
            let r = table::read_record_file(src, self.cfg, (row, index), spares.take())?;
            let read = ReadRecord::new(&r, &self.spec);
            spares.keep(r);
            Ok(read)
        })
    }
}

/// For each path, the earlier index it repeats, if any.
fn given_twice(paths: &[&Path]) -> Vec<Option<usize>> {
    let mut first: HashMap<&Path, usize> = HashMap::with_capacity(paths.len());
    (0..paths.len())
        .map(|i| match first.entry(paths[i]) {
            Entry::Occupied(e) => Some(*e.get()),
            Entry::Vacant(e) => {
                e.insert(i);
                None
            }
        })
        .collect()
}

/// Takes file `i`'s outcome in order: refused if it repeats an earlier path, cannot be
/// opened, or is a copy of an earlier file (the same length and hash), else what reading it
/// gave; its digest joins `digests`.
fn accept<T>(
    paths: &[&Path],
    i: usize,
    twice: &[Option<usize>],
    read: Option<FileRead<T>>,
    digests: &mut Vec<FileDigest>,
) -> Result<std::result::Result<T, InputError>> {
    let file = paths[i].display().to_string();
    let (Some(read), None) = (read, twice[i]) else {
        let first = twice[i].map_or_else(|| file.clone(), |j| paths[j].display().to_string());
        return Err(Error::input(format!(
            "{file} is given twice; each recording must be given once: remove the second `{first}`"
        )));
    };
    let value = read.result?;
    if value.is_err() {
        return Ok(value);
    }
    let Some(digest) = read.digest else {
        return Err(Error::input(format!("cannot read {file}")));
    };
    if !digest.hash.is_empty()
        && let Some(first) = digests
            .iter()
            .filter(|d| d.bytes == digest.bytes)
            .find(|d| d.hash == digest.hash)
    {
        return Err(Error::input(format!(
            "{}: the same content as {} (a copy: {} bytes, hash {}); each recording must be \
             given once: remove one of them",
            digest.file, first.file, digest.bytes, digest.hash
        )));
    }
    digests.push(digest);
    Ok(value)
}
