//! Streaming form of the sample-order-free reductions: the record is pushed in
//! pieces as it is generated and never stored.

use super::{
    CycleWindow, Quantity, RecordReduction, ReduceError, ReducedValue, Reduction, ReductionConfig,
};

/// [`reduce_record`](super::reduce_record) of a record that is pushed in
/// pieces, for the reductions that need no second pass over the samples:
/// level `mean` (when the whole-cycle window is a whole number of samples,
/// so it has no fractional end weight), `mean_all` or `midrange`, amplitude
/// `p2p`, without standard errors (`std_errors = false`; `midrange` and
/// `p2p` have none anyway).
///
/// The arithmetic is that of the buffered reductions, operation for
/// operation: `mean` keeps the same eight partial sums of `yₙ − y₀` over
/// the window and adds the remainder in order; `mean_all` adds the samples
/// in order from the same initial value as [`Iterator::sum`]; the extremes are
/// exact. So [`StreamingReducer::finish`] returns bit for bit what
/// `reduce_record(&Series::new(samples, fs)?, cfg)` returns (the same value or
/// the same error), except that when the record's extreme is a zero of both
/// signs the sign of that zero may differ.
///
/// Memory is O(1) and [`StreamingReducer::reset`] makes it ready for the next
/// record without allocating.
///
/// # Example
/// ```
/// use magsonde_est::reduce::{reduce_record, ReductionConfig, Series, StreamingReducer};
/// let fs = 100.0;
/// let y: Vec<f64> = (0..200)
///     .map(|n| 84.0 + 11.0 * (std::f64::consts::TAU * 5.0 * n as f64 / fs + 0.3).sin())
///     .collect();
/// let mut cfg = ReductionConfig::new(5.0);
/// cfg.std_errors = false;
/// let mut r = StreamingReducer::new(y.len(), fs, &cfg).expect("mean + p2p streams");
/// for piece in y.chunks(37) {
///     r.push(piece);
/// }
/// assert_eq!(r.finish()?, reduce_record(&Series::new(&y, fs)?, &cfg)?);
/// # Ok::<(), magsonde_est::reduce::ReduceError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct StreamingReducer {
    n_samples: usize,
    fs: f64,
    level: Reduction,
    amplitude: Reduction,
    /// The whole-cycle window (level `mean` only), or its error.
    window: Option<Result<CycleWindow, ReduceError>>,
    /// Samples in the window `[0, full)`; its first `lanes_end` go to the lanes.
    full: usize,
    lanes_end: usize,
    // state
    seen: usize,
    y0: f64,
    lanes: [f64; 8],
    rest: [f64; 8],
    seq: f64,
    lo: [f64; 8],
    hi: [f64; 8],
    first_bad: Option<(usize, f64)>,
}

impl StreamingReducer {
    /// A reducer for records of `n_samples` samples at `fs` Hz reduced with
    /// `cfg`, or `None` when `cfg` needs the whole record (see the type docs).
    pub fn new(n_samples: usize, fs: f64, cfg: &ReductionConfig) -> Option<Self> {
        let level_ok = match cfg.level {
            Reduction::Mean | Reduction::MeanAll => !cfg.std_errors,
            Reduction::Midrange => true,
            // A reduction that is no level fails in `finish` as in reduce_record.
            Reduction::PeakToPeak | Reduction::Rms => true,
            Reduction::Sine3 | Reduction::Sine4 => false,
        };
        let amp_ok = matches!(
            cfg.amplitude,
            Reduction::PeakToPeak | Reduction::Mean | Reduction::MeanAll | Reduction::Midrange
        );
        if !(level_ok && amp_ok) {
            return None;
        }
        let (window, full) = if cfg.level == Reduction::Mean {
            match CycleWindow::new(n_samples, fs, cfg.spin_hz) {
                Ok(w) if w.fractional_weight() > 0.0 => return None,
                Ok(w) => (Some(Ok(w)), w.end()),
                Err(e) => (Some(Err(e)), 0),
            }
        } else {
            (None, 0)
        };
        Some(StreamingReducer {
            n_samples,
            fs,
            level: cfg.level,
            amplitude: cfg.amplitude,
            window,
            full,
            lanes_end: full / 8 * 8,
            seen: 0,
            y0: 0.0,
            lanes: [0.0; 8],
            rest: [0.0; 8],
            seq: std::iter::empty::<f64>().sum(),
            lo: [0.0; 8],
            hi: [0.0; 8],
            first_bad: None,
        })
    }

    /// Forgets the pushed samples (ready for the next record).
    pub fn reset(&mut self) {
        self.seen = 0;
        self.lanes = [0.0; 8];
        self.rest = [0.0; 8];
        self.seq = std::iter::empty::<f64>().sum();
        self.first_bad = None;
    }

    /// Samples pushed since the last reset.
    pub fn len(&self) -> usize {
        self.seen
    }

    /// Whether no sample was pushed since the last reset.
    pub fn is_empty(&self) -> bool {
        self.seen == 0
    }

    /// Appends the next samples of the record.
    ///
    /// Always inlined: the simulator's AVX2 kernel hands every block to the
    /// engine's reducers, and only an inlined `push` is compiled for AVX2
    /// with it (`magsonde_sim::cpu`). The arithmetic is per lane and in a
    /// fixed order, so the result is the same bits on every path.
    #[inline(always)]
    pub fn push(&mut self, samples: &[f64]) {
        let Some(&first) = samples.first() else {
            return;
        };
        if self.seen == 0 {
            self.y0 = first;
            self.lo = [first; 8];
            self.hi = [first; 8];
        }
        if self.level == Reduction::MeanAll {
            for &v in samples {
                self.seq += v;
            }
        }
        let y0 = self.y0;
        let mut i = self.seen;
        let mut rest = samples;
        // Peel to an index that is a multiple of 8, then whole groups of 8
        // (the lanes stay in registers), then the tail.
        while let Some((&v, tail)) = rest.split_first() {
            if i.is_multiple_of(8) && tail.len() >= 7 {
                break;
            }
            self.one(i, v, y0);
            i += 1;
            rest = tail;
        }
        let groups = rest.chunks_exact(8);
        let tail = groups.remainder();
        let (mut lo, mut hi, mut lanes) = (self.lo, self.hi, self.lanes);
        // Finiteness without a search per sample: when every sample enters
        // the lanes or the remainder (a mean over the whole record), those
        // sums are the check (a non-finite sample makes them non-finite for
        // good); otherwise v·0, which is ±0 for a finite v and NaN else.
        let summed = self.full == self.n_samples;
        let mut check = [0.0f64; 8];
        for c in groups {
            for k in 0..8 {
                lo[k] = if c[k] < lo[k] { c[k] } else { lo[k] };
                hi[k] = if c[k] > hi[k] { c[k] } else { hi[k] };
            }
            if !summed {
                for k in 0..8 {
                    check[k] += c[k] * 0.0;
                }
            }
            if i + 8 <= self.lanes_end {
                for k in 0..8 {
                    lanes[k] += c[k] - y0;
                }
            } else if i < self.full {
                for (k, &v) in c.iter().enumerate() {
                    if i + k < self.full {
                        self.rest[i + k - self.lanes_end] = v - y0;
                    }
                }
            }
            i += 8;
        }
        (self.lo, self.hi, self.lanes) = (lo, hi, lanes);
        // Before the tail: the first non-finite sample is the earliest.
        let suspect = if summed {
            let used = self.full - self.lanes_end;
            !(lanes
                .iter()
                .chain(&self.rest[..used])
                .all(|v| v.is_finite()))
        } else {
            check.iter().any(|c| *c != 0.0)
        };
        if self.first_bad.is_none()
            && suspect
            && let Some(j) = samples.iter().position(|v| !v.is_finite())
        {
            self.first_bad = Some((self.seen + j, samples[j]));
        }
        for &v in tail {
            self.one(i, v, y0);
            i += 1;
        }
        self.seen = i;
    }

    #[inline]
    fn one(&mut self, i: usize, v: f64, y0: f64) {
        if self.first_bad.is_none() && !v.is_finite() {
            self.first_bad = Some((i, v));
        }
        let k = i % 8;
        self.lo[k] = if v < self.lo[k] { v } else { self.lo[k] };
        self.hi[k] = if v > self.hi[k] { v } else { self.hi[k] };
        if i < self.lanes_end {
            self.lanes[k] += v - y0;
        } else if i < self.full {
            self.rest[i - self.lanes_end] = v - y0;
        }
    }

    /// The reduction of the pushed record: what
    /// `reduce_record(&Series::new(samples, fs)?, cfg)` returns (see the type
    /// docs), including its errors; [`ReduceError::LengthMismatch`] when the
    /// number of pushed samples is not the `n_samples` given to
    /// [`StreamingReducer::new`].
    pub fn finish(&self) -> Result<RecordReduction, ReduceError> {
        if !(self.fs.is_finite() && self.fs > 0.0) {
            return Err(ReduceError::InvalidSampleRate { fs: self.fs });
        }
        if self.seen == 0 {
            return Err(ReduceError::Empty);
        }
        if let Some((index, value)) = self.first_bad {
            return Err(ReduceError::NonFinite { index, value });
        }
        if self.seen != self.n_samples {
            return Err(ReduceError::LengthMismatch {
                expected: self.n_samples,
                got: self.seen,
            });
        }
        if !self.level.produces(Quantity::Level) {
            return Err(ReduceError::NotALevel {
                reduction: self.level,
            });
        }
        if !self.amplitude.produces(Quantity::Amplitude) {
            return Err(ReduceError::NotAnAmplitude {
                reduction: self.amplitude,
            });
        }
        let fold = |a: [f64; 8], pick: fn(f64, f64) -> f64| a.into_iter().fold(a[0], pick);
        let (lo, hi) = (fold(self.lo, f64::min), fold(self.hi, f64::max));
        let level = match self.level {
            Reduction::Mean => {
                let w = match &self.window {
                    Some(Ok(w)) => w,
                    Some(Err(e)) => {
                        return Err(match e.clone() {
                            ReduceError::TooFewSamples { needed, got, .. } => {
                                ReduceError::TooFewSamples {
                                    reduction: Reduction::Mean,
                                    needed,
                                    got,
                                }
                            }
                            other => other,
                        });
                    }
                    None => unreachable!("a mean reducer has a window"),
                };
                let mut s1: f64 = self.lanes.iter().sum();
                for &d in &self.rest[..self.full - self.lanes_end] {
                    s1 += d;
                }
                self.y0 + s1 / w.sum_weights()
            }
            Reduction::MeanAll => self.seq / self.seen as f64,
            _ => 0.5 * lo + 0.5 * hi,
        };
        let average = ReducedValue {
            value: level,
            std_error: None,
            reduction: self.level,
            quantity: Quantity::Level,
        };
        let amplitude = ReducedValue {
            value: 0.5 * (hi - lo),
            std_error: None,
            reduction: self.amplitude,
            quantity: Quantity::Amplitude,
        };
        for v in [&average, &amplitude] {
            if !v.value.is_finite() {
                return Err(ReduceError::Overflow {
                    reduction: v.reduction,
                });
            }
        }
        Ok(RecordReduction {
            average,
            amplitude,
            sine: None,
        })
    }
}
