//! The monitor of a call from Python: it keeps the warnings (issued as
//! Python warnings once the work is done), calls the progress callback, and
//! polls for Ctrl-C while the GIL is released.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

use magsonde_mc::engine::Progress;
use magsonde_study::options::{Message, Names};
use magsonde_workflow::Monitor;
use pyo3::prelude::*;
use pyo3::types::PyAnyMethods;

use crate::error::MagsondeWarning;

/// How often, at most, the signals are checked and the callback called.
const POLL: Duration = Duration::from_millis(100);

/// A workflow's monitor for Python.
#[derive(Debug, Default)]
pub struct PyMonitor {
    callback: Option<Py<PyAny>>,
    warnings: Mutex<Vec<String>>,
    stop: AtomicBool,
    error: Mutex<Option<PyErr>>,
    last: Mutex<Option<Instant>>,
}

impl PyMonitor {
    /// A monitor that calls `callback(done, total)` with the trials done.
    pub fn new(callback: Option<Py<PyAny>>) -> Self {
        Self {
            callback,
            ..Self::default()
        }
    }

    /// Check for Ctrl-C (and call the callback), taking the GIL for a moment.
    fn poll(&self, progress: Option<&Progress>) {
        let mut last = self.last.lock().unwrap_or_else(PoisonError::into_inner);
        let now = Instant::now();
        let done = progress.is_some_and(|p| p.trials_done >= p.trials_total);
        if last.is_some_and(|t| now - t < POLL) && !done {
            return;
        }
        *last = Some(now);
        drop(last);
        let result = Python::attach(|py| -> PyResult<()> {
            py.check_signals()?;
            if let (Some(cb), Some(p)) = (&self.callback, progress) {
                cb.bind(py).call1((p.trials_done, p.trials_total))?;
            }
            Ok(())
        });
        if let Err(e) = result {
            let mut slot = self.error.lock().unwrap_or_else(PoisonError::into_inner);
            slot.get_or_insert(e);
            self.stop.store(true, Ordering::SeqCst);
        }
    }

    /// After the work, with the GIL: the interrupt or the callback's error if
    /// there was one, else the warnings issued as `MagsondeWarning`.
    pub fn finish(&self, py: Python<'_>) -> PyResult<()> {
        if let Some(e) = self
            .error
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
        {
            return Err(e);
        }
        let warnings =
            std::mem::take(&mut *self.warnings.lock().unwrap_or_else(PoisonError::into_inner));
        let category = py.get_type::<MagsondeWarning>();
        for w in warnings {
            PyErr::warn(
                py,
                &category,
                &std::ffi::CString::new(w.replace('\0', " "))?,
                1,
            )?;
        }
        Ok(())
    }
}

impl Monitor for PyMonitor {
    fn progress(&self, progress: &Progress) {
        self.poll(Some(progress));
    }

    fn warning(&self, message: &Message) {
        self.warnings
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push(message.spelled(&Names));
    }

    fn cancelled(&self) -> bool {
        self.poll(None);
        self.stop.load(Ordering::SeqCst)
    }
}
