//! The file system behind the workflows' [`Store`]. Every output file is
//! written atomically: to a temporary file in the same directory, flushed
//! and synced, then renamed over the target, so that an interrupted run
//! never leaves a half-written file behind.

use std::fs;
use std::io::{self, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use magsonde_mc::files::session::WriteFn;
use magsonde_workflow::store::{ReadSeek, Store, Stream};
use magsonde_workflow::{Error, Result};

/// The file system, as the workflows' store.
#[derive(Debug, Clone, Copy, Default)]
pub struct Disk;

/// The temporary path used while writing `path`.
fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_owned());
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Write a file atomically. `fill` writes the content into a buffered
/// writer; on any error the temporary file is removed and the target is left
/// untouched.
pub fn write_atomic(path: &Path, fill: &mut dyn FnMut(&mut dyn Write) -> io::Result<()>) -> Result {
    let tmp = temp_path(path);
    let result = write_then_rename(&tmp, path, fill);
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

fn write_then_rename(
    tmp: &Path,
    path: &Path,
    fill: &mut dyn FnMut(&mut dyn Write) -> io::Result<()>,
) -> Result {
    let file = fs::File::create(tmp)
        .map_err(|e| Error::runtime_from(format!("cannot create {}", tmp.display()), e))?;
    let mut w = io::BufWriter::new(file);
    fill(&mut w).map_err(Error::runtime)?;
    let file = w
        .into_inner()
        .map_err(|e| Error::runtime(format!("cannot flush {}: {}", tmp.display(), e.error())))?;
    file.sync_all()
        .map_err(|e| Error::runtime_from(format!("cannot sync {}", tmp.display()), e))?;
    fs::rename(tmp, path).map_err(|e| {
        Error::runtime_from(
            format!("cannot rename {} to {}", tmp.display(), path.display()),
            e,
        )
    })
}

/// A file appended to while a run goes.
struct FileStream(io::BufWriter<fs::File>);

impl Write for FileStream {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.0.flush()
    }
}

impl Stream for FileStream {
    fn sync(&mut self) -> io::Result<()> {
        self.0.flush()?;
        self.0.get_ref().sync_data()
    }
}

impl Store for Disk {
    /// Creates `dir` (and parents) if needed.
    fn ensure_dir(&self, dir: &Path) -> Result {
        fs::create_dir_all(dir).map_err(|e| {
            Error::runtime_from(
                format!("cannot create output directory {}", dir.display()),
                e,
            )
        })
    }

    fn write_atomic(
        &self,
        path: &Path,
        fill: &mut dyn FnMut(&mut dyn Write) -> io::Result<()>,
    ) -> Result {
        write_atomic(path, fill)
    }

    /// A whole text file, as bad input if it cannot be read. Text that is
    /// not UTF-8 is reported with the line and column of the first bad byte.
    fn read_text(&self, path: &Path) -> Result<String> {
        let bytes = fs::read(path)
            .map_err(|e| Error::input_from(format!("cannot read {}", path.display()), e))?;
        magsonde_workflow::store::utf8_text(path, bytes)
    }

    fn is_file(&self, path: &Path) -> bool {
        path.is_file()
    }

    fn is_dir(&self, path: &Path) -> bool {
        path.is_dir()
    }

    fn remove_file(&self, path: &Path) -> io::Result<()> {
        match fs::remove_file(path) {
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
            other => other,
        }
    }

    fn rename(&self, from: &Path, to: &Path) -> io::Result<()> {
        fs::rename(from, to)
    }

    fn file_len(&self, path: &Path) -> io::Result<u64> {
        Ok(fs::metadata(path)?.len())
    }

    fn create_stream(&self, path: &Path) -> io::Result<Box<dyn Stream>> {
        let f = fs::File::create(path)?;
        Ok(Box::new(FileStream(io::BufWriter::new(f))))
    }

    fn resume_stream(&self, path: &Path, len: u64) -> io::Result<Box<dyn Stream>> {
        let mut f = fs::OpenOptions::new().write(true).open(path)?;
        f.set_len(len)?;
        f.seek(io::SeekFrom::Start(len))?;
        Ok(Box::new(FileStream(io::BufWriter::new(f))))
    }

    fn open_read(&self, path: &Path) -> io::Result<Box<dyn ReadSeek>> {
        Ok(Box::new(fs::File::open(path)?))
    }

    fn writer(&self, path: &Path) -> WriteFn {
        let path = path.to_path_buf();
        Arc::new(move |bytes: &[u8]| {
            write_atomic(&path, &mut |w| w.write_all(bytes)).map_err(|e| e.to_string())
        })
    }

    /// Removes `dir/.{name}.tmp-<pid>` files (see [`write_atomic`]).
    fn remove_temporaries(&self, dir: &Path, name: &str) {
        let prefix = format!(".{name}.tmp-");
        if let Ok(entries) = fs::read_dir(dir) {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    let _ = fs::remove_file(e.path());
                }
            }
        }
    }
}
