//! A large time series read in parts on several threads.
//!
//! The rows after the header are cut into about eight parts per thread, smaller toward
//! the end of the file ([`cut_at`]), each cut moved forward to the first row of a record
//! ([`table::find_record_start_from`]), so that no record is split. The parts are read in
//! parallel ([`table::read_part`]), handed to the threads one at a time and in order (a
//! thread that finishes one takes the next: [`in_order`]), each into the buffers of a
//! record an earlier part left ([`super::Spares`]), and each as if it began on the rows'
//! first line, since the lines before it are not known yet. Each part counts its lines,
//! and is then moved to its own first line: its records' lines shifted, or, where a
//! message names a line (a read error, a record's failed check), the part read again from
//! that line, so that every message names the file's own line. Their records are then
//! taken in file order: a record id seen in an earlier part is refused as a record that
//! continues after another started, at its first line, as reading the file in one piece
//! refuses it; string ids are numbered 0, 1, 2, … over the whole file; the first error in
//! file order is the one reported. The outcome is the one-piece reading's for any number
//! of threads.

use std::collections::HashSet;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use magsonde_study::input::{self as table, InputError, PartRead, SeriesHead, SeriesRecord};
use magsonde_study::record::{ReadData, ReadRecord};
use rayon::prelude::*;

use super::{Counter, FileDigest, FileRead, Reading, Spares, Tee};

/// Files below this many bytes are read in one piece (by default).
pub const MIN_SPLIT_BYTES: u64 = 32 << 20;

/// Parts per thread (more parts than threads even out records of unequal cost).
const PARTS_PER_THREAD: usize = 8;

/// One part's records and how reading it ended.
type Part = (Vec<ReadRecord>, Result<PartRead, InputError>);

impl Reading<'_> {
    /// `path` in parts on `pool`, or `None` where one piece is better: a small file, a
    /// reduced table, a file whose header or cuts cannot be read (reading it in one
    /// piece then says why), or one that has no record start to cut at.
    pub(super) fn in_parts(
        &self,
        path: &Path,
        counter: &Counter<'_>,
        pool: &rayon::ThreadPool,
    ) -> Option<FileRead<ReadData>> {
        let len = self.store.file_len(path).ok()?;
        if len < self.min_split_bytes.max(1) {
            return None;
        }
        let head = {
            let mut src = self.store.open_read(path).ok()?;
            table::read_head(path, &mut src, self.cfg).ok()??
        };
        let mut starts = self.cuts(path, &head, len, pool)?;
        starts.push(len);
        let spares = Spares::default();
        // Every part is read as if it started on the rows' first line; `renumber` then
        // moves each to its own.
        let parts: Vec<Part> = in_order(pool, starts.len() - 1, &|k| {
            let range = (starts[k], starts[k + 1], head.data_line());
            let mut spare = spares.take();
            let part = self.part(path, &head, range, counter, &mut spare);
            if let Some(r) = spare {
                spares.keep(r);
            }
            part
        })?;
        let parts = self.renumber(path, &head, &starts, parts);
        Some(FileRead {
            digest: Some(FileDigest {
                file: path.display().to_string(),
                hash: String::new(),
                bytes: usize::try_from(len).unwrap_or(usize::MAX),
            }),
            result: Ok(merge(parts).map(ReadData::Series)),
        })
    }

    /// The offsets where the parts start: the rows' start, then each cut moved to the
    /// first record that starts after it (cuts that find none, or the same, are dropped).
    fn cuts(
        &self,
        path: &Path,
        head: &SeriesHead,
        len: u64,
        pool: &rayon::ThreadPool,
    ) -> Option<Vec<u64>> {
        let n = PARTS_PER_THREAD * pool.current_num_threads();
        let span = len.checked_sub(head.data_offset)?;
        let found: Vec<Option<Option<u64>>> = pool.install(|| {
            (1..n)
                .into_par_iter()
                .with_max_len(1)
                .map(|k| {
                    let at = head.data_offset + cut_at(span, k, n);
                    let mut f = self.store.open_read(path).ok()?;
                    table::find_record_start_from(&mut f, (at, len), head).ok()
                })
                .collect()
        });
        let mut starts = vec![head.data_offset];
        for cut in found {
            match cut? {
                Some(c) if c > *starts.last()? => starts.push(c),
                _ => {}
            }
        }
        (starts.len() > 1).then_some(starts)
    }

    /// The parts read from the rows' first line, `read`, numbered from their own: each
    /// part's first line is the one after the lines of the parts before it. A part whose
    /// messages hold line numbers (a read error, a record's failed check) is read again
    /// from its own line; the others' records are moved there. The parts after one that
    /// failed are dropped ([`merge`] stops at its error).
    fn renumber(
        &self,
        path: &Path,
        head: &SeriesHead,
        starts: &[u64],
        mut read: Vec<Part>,
    ) -> Vec<Part> {
        let none = Counter {
            done: std::sync::atomic::AtomicU64::new(0),
            total: 0,
            monitor: &crate::monitor::Silent,
        };
        let mut line = head.data_line();
        for k in 0..read.len() {
            let shift = line - head.data_line();
            if shift > 0 {
                let (records, result) = &mut read[k];
                if result.is_ok() && records.iter().all(no_line_in_messages) {
                    for r in records.iter_mut() {
                        r.first_line += shift;
                    }
                } else {
                    let range = (starts[k], starts[k + 1], line);
                    read[k] = self.part(path, head, range, &none, &mut None);
                }
            }
            match &read[k].1 {
                Ok(p) => line += p.lines,
                Err(_) => {
                    read.truncate(k + 1);
                    break;
                }
            }
        }
        read
    }

    /// The part `(start, end, first line)` of `path`, its records checked and reduced.
    fn part(
        &self,
        path: &Path,
        head: &SeriesHead,
        (start, end, line): (u64, u64, u64),
        counter: &Counter<'_>,
        spare: &mut Option<SeriesRecord>,
    ) -> Part {
        let mut records = Vec::new();
        let opened = self.store.open_read(path).and_then(|mut f| {
            f.seek(SeekFrom::Start(start))?;
            Ok(f)
        });
        let inner: Box<dyn Read> = match opened {
            Ok(f) => Box::new(f.take(end - start)),
            Err(e) => {
                let message = format!("{}: cannot read the file: {e}", path.display());
                return (
                    records,
                    Err(InputError {
                        message: message.into(),
                    }),
                );
            }
        };
        let mut tee = Tee {
            inner,
            hash: None,
            bytes: 0,
            counter,
        };
        let spec = &self.spec;
        let mut each = |r: &SeriesRecord| records.push(ReadRecord::new(r, spec));
        let read = table::read_part(path, &mut tee, (head, line), &mut each, spare);
        (records, read)
    }
}

/// `f(0)`, …, `f(n − 1)` on `pool`'s threads, each taking the next `k` not yet taken when
/// it is free, so that they are started in order (rayon's own split would hand a thread
/// the second half of the range at once, and the parts, which shrink toward the end,
/// would finish out of step). `None` if a result is missing, which only a panic in `f`
/// could cause (and rayon passes the panic on).
fn in_order<T: Send>(
    pool: &rayon::ThreadPool,
    n: usize,
    f: &(dyn Fn(usize) -> T + Sync),
) -> Option<Vec<T>> {
    let next = AtomicUsize::new(0);
    let done: Vec<Mutex<Option<T>>> = (0..n).map(|_| Mutex::new(None)).collect();
    pool.broadcast(|_| {
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            let Some(slot) = done.get(k) else { break };
            let out = f(k);
            if let Ok(mut s) = slot.lock() {
                *s = Some(out);
            }
        }
    });
    done.into_iter()
        .map(|m| m.into_inner().ok().flatten())
        .collect()
}

/// Where cut `k` of `n` falls in rows of `span` bytes: at `span·(1 − ((n − k)/n)²)`, so
/// that the parts shrink toward the end of the file (the first is about `2/n` of it, the
/// last `1/n²`) and the threads, which take them in order, finish close together.
fn cut_at(span: u64, k: usize, n: usize) -> u64 {
    let left = (n - k) as u128;
    let n = n as u128;
    let rest = u128::from(span) * left * left / (n * n);
    span - u64::try_from(rest).unwrap_or(span)
}

/// Whether no message of `r` names a line (its checks passed, or it had none).
fn no_line_in_messages(r: &ReadRecord) -> bool {
    r.checks
        .as_ref()
        .is_none_or(|c| c.rate.is_ok() && c.length.is_ok())
}

/// The parts' records in file order, as one piece gives them (module docs).
fn merge(parts: Vec<Part>) -> Result<Vec<ReadRecord>, InputError> {
    let mut seen: HashSet<String> = HashSet::new();
    let mut out: Vec<ReadRecord> = Vec::new();
    for (records, read) in parts {
        for mut r in records {
            if r.id.parse::<f64>().is_err() {
                r.record = out.len() as u64;
            }
            if !seen.insert(r.id.clone()) {
                let file = r.file.display().to_string();
                return Err(table::continues_after_another(
                    &file,
                    r.first_line,
                    &r.name(),
                ));
            }
            out.push(r);
        }
        read?;
    }
    Ok(out)
}
