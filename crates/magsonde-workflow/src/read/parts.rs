//! A large time series read in parts on several threads.
//!
//! The rows after the header are cut into about eight parts per thread, each cut moved
//! forward to the first row of a record ([`table::find_record_start`]), so that no record
//! is split. The lines before each part are counted, so that every message names the
//! file's own line, and the parts are read in parallel ([`table::read_part`]), handed to
//! the threads one at a time (a thread that finishes one takes the next), each into the
//! buffers of a record an earlier part left ([`super::Spares`]). Their
//! records are then taken in file order: a record id seen in an earlier part is refused as
//! a record that continues after another started, at its first line, as reading the file
//! in one piece refuses it; string ids are numbered 0, 1, 2, … over the whole file; the
//! first error in file order is the one reported. The outcome is the one-piece reading's
//! for any number of threads.

use std::collections::HashSet;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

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
        let starts = self.cuts(path, &head, len, pool)?;
        let lines = self.first_lines(path, &head, &starts, pool)?;
        let spares = Spares::default();
        let parts: Vec<Part> = pool.install(|| {
            (0..starts.len())
                .into_par_iter()
                .with_max_len(1)
                .map(|k| {
                    let end = starts.get(k + 1).copied().unwrap_or(len);
                    let mut spare = spares.take();
                    let part =
                        self.part(path, &head, (starts[k], end, lines[k]), counter, &mut spare);
                    if let Some(r) = spare {
                        spares.keep(r);
                    }
                    part
                })
                .collect()
        });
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
        let step = len.checked_sub(head.data_offset)? / n as u64;
        let found: Vec<Option<Option<u64>>> = pool.install(|| {
            (1..n)
                .into_par_iter()
                .with_max_len(1)
                .map(|k| {
                    let at = head.data_offset + k as u64 * step;
                    let mut f = self.store.open_read(path).ok()?;
                    f.seek(SeekFrom::Start(at)).ok()?;
                    let found = table::find_record_start(&mut f.take(len - at), head).ok()?;
                    Some(found.map(|rel| at + rel))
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

    /// The file line at each part's start: the newlines before it counted, part by part.
    fn first_lines(
        &self,
        path: &Path,
        head: &SeriesHead,
        starts: &[u64],
        pool: &rayon::ThreadPool,
    ) -> Option<Vec<u64>> {
        let counts: Vec<Option<u64>> = pool.install(|| {
            (0..starts.len() - 1)
                .into_par_iter()
                .with_max_len(1)
                .map(|k| {
                    let mut f = self.store.open_read(path).ok()?;
                    f.seek(SeekFrom::Start(starts[k])).ok()?;
                    table::count_lines(&mut f.take(starts[k + 1] - starts[k])).ok()
                })
                .collect()
        });
        let mut lines = vec![head.data_line()];
        for c in counts {
            let last = *lines.last()?;
            lines.push(last + c?);
        }
        Some(lines)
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
