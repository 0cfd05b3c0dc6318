//! Scenario files and the parallel Monte Carlo engine for MAGSONDE
//! calibration studies.
//!
//! # Modules
//!
//! - [`scenario`]: parsing and validation of scenario TOML files.
//! - [`stats`]: streaming, mergeable accumulators — mean and variance
//!   (Welford 1962; Chan, Golub & LeVeque 1983), type-7 quantiles (Hyndman &
//!   Fan 1996) exact up to a budget and then from a deterministic compactor
//!   sketch with a guaranteed rank-error bound, interval coverage.
//! - [`adaptive`]: the adaptive stopping rule of GUM Supplement 1
//!   (JCGM 101:2008 §7.9) as a state machine.
//! - [`sweep`]: the `[sweep]` table (list or range of values for any numeric
//!   key, combined as a product or zipped) and applying a sweep point to a
//!   scenario document.
//! - [`summary`]: result rows and their CSV, JSON and text-table exporters
//!   from one column list.
//! - [`analysis`]: the `[[analysis.estimator]]` entries and the quantities
//!   each yields.
//! - [`engine`]: the rayon engine (chunks merged in chunk order), with
//!   checkpoint/resume and shard/merge.
//! - [`checkpoint`]: the identity (version, scenario hash, seed, chunk size)
//!   of a run's checkpoint or shard.
//! - [`bench`](mod@bench): the reference hand-written loop of the report-mc benchmark.
//!
//! # Reported statistics
//!
//! For each sweep point, estimator and quantity, over the n trials with a
//! finite estimate xᵢ and the truth θ:
//!
//! ```text
//! mean x̄ = (1/n) Σ xᵢ              sd s = √(Σ (xᵢ − x̄)²/(n − 1))     bias = x̄ − θ
//! RMSE  = √(bias² + ((n − 1)/n) s²)  mc_se_mean = s/√n
//! q025, q50, q975 = type-7 quantiles          coverage ĉ = k/m, se = √(ĉ(1 − ĉ)/m)
//! ```
//!
//! (k of the m trials with a valid interval contain θ). Failed trials (an
//! error, or a non-finite estimate) are counted in `n_failed` and never
//! produce NaN.
//!
//! # Determinism contract
//!
//! Each trial's randomness is derived from (seed, sweep point, trial), so
//! the inputs of the accumulators do not depend on the thread count; the
//! accumulators then guarantee bit-identical results if they are fed in a
//! fixed order:
//!
//! 1. cut the trials of a sweep point into chunks of a **fixed** size
//!    (independent of the thread count), trial order within a chunk;
//! 2. accumulate each chunk into fresh accumulators (in parallel);
//! 3. [`merge`](stats::QuantityAccumulator::merge) the chunk results into the
//!    totals **in chunk order** (e.g. collect rayon's indexed results, then
//!    fold sequentially).
//!
//! Every update is a fixed sequence of IEEE-754 operations, so the result is
//! a function of the chunk size and the data only. [`stats::Coverage`] and the
//! failure counts are integers and fully order-independent; with chunks of at
//! most the quantile capacity (default 2¹⁵ trials) the quantiles are even
//! identical to one sequential pass; the mean and variance of a merge agree
//! with one sequential pass to rounding (≈ 1e-15 relative) but not bit for
//! bit, hence the fixed chunk size.
//!
//! # Example
//!
//! ```
//! use magsonde_mc::analysis::Quantity;
//! use magsonde_mc::stats::{Interval, QuantileConfig, QuantityAccumulator};
//! use magsonde_mc::summary::{SummaryRow, to_csv};
//! use magsonde_mc::sweep::SweepPoint;
//!
//! // Ten trials of a scale-factor estimator whose truth is 82.0, processed
//! // as two chunks merged in chunk order.
//! let estimates = [81.9, 82.1, 82.0, 81.8, 82.3, 82.2, 81.7, 82.0, 82.1, f64::NAN];
//! let mut chunks = Vec::new();
//! for chunk in estimates.chunks(5) {
//!     let mut acc = QuantityAccumulator::new(Some(82.0), QuantileConfig::default())?;
//!     for &x in chunk {
//!         acc.push(x, Some(Interval::new(x - 0.25, x + 0.25)));
//!     }
//!     chunks.push(acc);
//! }
//! let mut total = chunks[0].clone();
//! total.merge(&chunks[1])?;
//!
//! let s = total.summary();
//! assert_eq!((s.n, s.n_failed), (9, 1)); // the NaN is a failed trial
//! assert!((s.mean.unwrap() - 82.011_111_111_111_11).abs() < 1e-12);
//! assert_eq!(s.q50, Some(82.0));
//! assert_eq!(s.coverage, Some(7.0 / 9.0)); // 81.7 and 82.3 miss by more than 0.25
//!
//! let row = SummaryRow::from_accumulator(&SweepPoint::unswept(), "ols", Quantity::SfAmplitude, &total);
//! let csv = to_csv(&[row])?;
//! assert!(csv.starts_with("sweep_point,estimator,quantity,truth,noise_free,n,n_failed,mean,sd,"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # References
//!
//! - B. P. Welford, "Note on a method for calculating corrected sums of
//!   squares and products", *Technometrics* 4(3), 419–420, 1962.
//! - T. F. Chan, G. H. Golub, R. J. LeVeque, "Algorithms for computing the
//!   sample variance: analysis and recommendations", *The American
//!   Statistician* 37(3), 242–247, 1983.
//! - R. J. Hyndman, Y. Fan, "Sample quantiles in statistical packages",
//!   *The American Statistician* 50(4), 361–365, 1996.
//! - G. S. Manku, S. Rajagopalan, B. G. Lindsay, "Approximate medians and
//!   other quantiles in one pass and with limited memory", *SIGMOD* 1998.
//! - JCGM 101:2008, *Evaluation of measurement data — Supplement 1 to the
//!   GUM — Propagation of distributions using a Monte Carlo method*, §7.9.
#![deny(missing_docs)]

pub mod adaptive;
pub mod analysis;
pub mod bench;
pub mod budget;
pub mod checkpoint;
pub mod engine;
pub mod files;
pub mod scenario;
pub mod stats;
pub mod summary;
pub mod sweep;
