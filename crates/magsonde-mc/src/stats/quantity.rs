//! Everything reported about one estimated quantity.

use serde::{Deserialize, Serialize};

use super::{Coverage, Interval, Moments, QuantileConfig, QuantileSketch, StatsError, bits};

/// Probabilities of the reported quantiles: 2.5 %, 50 %, 97.5 %.
pub const REPORTED_PROBABILITIES: [f64; 3] = [0.025, 0.5, 0.975];

/// Streaming accumulator for one (sweep point, estimator, quantity): moments,
/// quantiles, interval coverage and failed trials.
///
/// Coverage is counted against two targets: the truth θ (the sensor's
/// parameter) and, when set with [`with_noise_free`](Self::with_noise_free),
/// the noise-free value θ₀ (the estimator on the same chain with every
/// random draw off: what it converges to as the noise vanishes; see
/// docs/montecarlo.md).
///
/// Feed each trial with [`push`](Self::push) (estimate and, if the estimator
/// gave one, its confidence interval) or [`push_failed`](Self::push_failed)
/// (the estimator returned an error). A non-finite estimate also counts as a
/// failed trial, so no NaN reaches a summary. Combine chunk results with
/// [`merge`](Self::merge) in a fixed order (see the
/// [determinism contract](crate#determinism-contract)).
///
/// Memory is bounded: a [`Moments`], a [`Coverage`] and a
/// [`QuantileSketch`] (≤ 1.25 MiB at 10⁶ trials with the default capacity).
///
/// # Serialization
///
/// serde writes the truth and the moments with their exact bit patterns and
/// the whole sketch state (see [`QuantileSketch`]), so that a checkpointed
/// or sharded accumulator, read back, merges bit-identically to the
/// original. A deserialized non-finite truth is an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawAccumulator")]
pub struct QuantityAccumulator {
    #[serde(with = "bits::option")]
    truth: Option<f64>,
    #[serde(with = "bits::option")]
    noise_free: Option<f64>,
    moments: Moments,
    quantiles: QuantileSketch,
    coverage: Coverage,
    coverage_noise_free: Coverage,
    failed: u64,
}

/// The serialized form of a [`QuantityAccumulator`], checked before use.
#[derive(Deserialize)]
struct RawAccumulator {
    #[serde(with = "bits::option")]
    truth: Option<f64>,
    #[serde(with = "bits::option")]
    noise_free: Option<f64>,
    moments: Moments,
    quantiles: QuantileSketch,
    coverage: Coverage,
    coverage_noise_free: Coverage,
    failed: u64,
}

impl TryFrom<RawAccumulator> for QuantityAccumulator {
    type Error = String;

    fn try_from(r: RawAccumulator) -> Result<Self, String> {
        if let Some(t) = r.truth.filter(|t| !t.is_finite()) {
            return Err(StatsError::NonFiniteTruth(t).to_string());
        }
        if let Some(t) = r.noise_free.filter(|t| !t.is_finite()) {
            return Err(StatsError::NonFiniteTruth(t).to_string());
        }
        if r.moments.count() != r.quantiles.count() {
            return Err(format!(
                "accumulator: {} values in the moments but {} in the quantile sketch",
                r.moments.count(),
                r.quantiles.count()
            ));
        }
        Ok(QuantityAccumulator {
            truth: r.truth,
            noise_free: r.noise_free,
            moments: r.moments,
            quantiles: r.quantiles,
            coverage: r.coverage,
            coverage_noise_free: r.coverage_noise_free,
            failed: r.failed,
        })
    }
}

/// Summary statistics of a [`QuantityAccumulator`]. Every float is finite or
/// `None` when undefined.
///
/// ```text
/// x̄      = (1/n) Σ xᵢ                        mean
/// s      = √( Σ (xᵢ − x̄)² / (n − 1) )          sd (n ≥ 2)
/// bias   = x̄ − θ
/// RMSE   = √( (1/n) Σ (xᵢ − θ)² ) = √( bias² + ((n − 1)/n) s² )
/// se(x̄)  = s / √n                              Monte Carlo standard error of the mean
/// q_p    = type-7 sample quantile at p ∈ {0.025, 0.5, 0.975}
/// ```
///
/// Legend: `xᵢ` the finite estimates, `n` their number, `θ` the truth.
/// Against the noise-free value θ₀ (when known): `bias_vs_noise_free` =
/// x̄ − θ₀ and `coverage_vs_noise_free` = the fraction of valid intervals
/// containing θ₀ (over the same `coverage_n` intervals).
///
/// serde writes every float as its IEEE-754 bit pattern
/// ([`bits`](super::bits)), so a checkpointed summary reads back exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuantitySummary {
    /// Truth θ, if known.
    #[serde(with = "bits::option")]
    pub truth: Option<f64>,
    /// Noise-free value θ₀: the estimate on the noise-free record, if known.
    #[serde(with = "bits::option")]
    pub noise_free: Option<f64>,
    /// n: trials with a finite estimate.
    pub n: u64,
    /// Trials that failed or gave a non-finite estimate.
    pub n_failed: u64,
    /// Mean x̄.
    #[serde(with = "bits::option")]
    pub mean: Option<f64>,
    /// Sample standard deviation s (n ≥ 2).
    #[serde(with = "bits::option")]
    pub sd: Option<f64>,
    /// x̄ − θ.
    #[serde(with = "bits::option")]
    pub bias: Option<f64>,
    /// x̄ − θ₀.
    #[serde(with = "bits::option")]
    pub bias_vs_noise_free: Option<f64>,
    /// Root-mean-square error against θ.
    #[serde(with = "bits::option")]
    pub rmse: Option<f64>,
    /// s / √n.
    #[serde(with = "bits::option")]
    pub mc_se_mean: Option<f64>,
    /// 2.5 % quantile.
    #[serde(with = "bits::option")]
    pub q025: Option<f64>,
    /// Median.
    #[serde(with = "bits::option")]
    pub q50: Option<f64>,
    /// 97.5 % quantile.
    #[serde(with = "bits::option")]
    pub q975: Option<f64>,
    /// Guaranteed rank-error bound of the quantiles as a fraction of n
    /// (0 when exact); see [`QuantileSketch`].
    #[serde(with = "bits::option")]
    pub quantile_rank_error: Option<f64>,
    /// Fraction of valid intervals containing θ.
    #[serde(with = "bits::option")]
    pub coverage: Option<f64>,
    /// Number of trials with a valid interval.
    pub coverage_n: u64,
    /// Binomial standard error of the coverage.
    #[serde(with = "bits::option")]
    pub coverage_se: Option<f64>,
    /// Fraction of valid intervals containing θ₀.
    #[serde(with = "bits::option")]
    pub coverage_vs_noise_free: Option<f64>,
}

fn finite(x: Option<f64>) -> Option<f64> {
    x.filter(|v| v.is_finite())
}

impl QuantityAccumulator {
    /// An empty accumulator for a quantity whose true value is `truth`
    /// (`None` if unknown: bias, RMSE and coverage are then undefined).
    /// Fails for a non-finite truth or an invalid quantile capacity.
    pub fn new(truth: Option<f64>, config: QuantileConfig) -> Result<Self, StatsError> {
        if let Some(t) = truth
            && !t.is_finite()
        {
            return Err(StatsError::NonFiniteTruth(t));
        }
        Ok(QuantityAccumulator {
            truth,
            noise_free: None,
            moments: Moments::new(),
            quantiles: QuantileSketch::new(config)?,
            coverage: Coverage::new(),
            coverage_noise_free: Coverage::new(),
            failed: 0,
        })
    }

    /// The same empty accumulator with the noise-free value θ₀ (`None`:
    /// unknown, so bias and coverage against it are undefined). Fails for a
    /// non-finite value; call it before any [`push`](Self::push).
    pub fn with_noise_free(mut self, noise_free: Option<f64>) -> Result<Self, StatsError> {
        if let Some(t) = noise_free
            && !t.is_finite()
        {
            return Err(StatsError::NonFiniteTruth(t));
        }
        self.noise_free = noise_free;
        Ok(self)
    }

    /// The noise-free value θ₀.
    pub fn noise_free(&self) -> Option<f64> {
        self.noise_free
    }

    /// The truth θ.
    pub fn truth(&self) -> Option<f64> {
        self.truth
    }

    /// Record one trial: the estimate and the estimator's confidence
    /// interval, if any. A non-finite estimate counts as a failed trial (its
    /// interval is ignored).
    pub fn push(&mut self, estimate: f64, interval: Option<Interval>) {
        if !estimate.is_finite() {
            self.failed += 1;
            return;
        }
        self.moments.push(estimate);
        self.quantiles.push(estimate);
        if let (Some(iv), Some(t)) = (interval, self.truth) {
            self.coverage.push(iv, t);
        }
        if let (Some(iv), Some(t)) = (interval, self.noise_free) {
            self.coverage_noise_free.push(iv, t);
        }
    }

    /// Record a trial whose estimator failed.
    pub fn push_failed(&mut self) {
        self.failed += 1;
    }

    /// Fold another accumulator (for the same quantity) into this one.
    /// Fails if the truths differ.
    pub fn merge(&mut self, other: &QuantityAccumulator) -> Result<(), StatsError> {
        let same = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (None, None) => true,
            (Some(a), Some(b)) => a.to_bits() == b.to_bits(),
            _ => false,
        };
        if !same(self.truth, other.truth) {
            return Err(StatsError::TruthMismatch {
                left: self.truth,
                right: other.truth,
            });
        }
        if !same(self.noise_free, other.noise_free) {
            return Err(StatsError::NoiseFreeMismatch {
                left: self.noise_free,
                right: other.noise_free,
            });
        }
        self.moments.merge(&other.moments);
        self.quantiles.merge(&other.quantiles);
        self.coverage.merge(&other.coverage);
        self.coverage_noise_free.merge(&other.coverage_noise_free);
        self.failed += other.failed;
        Ok(())
    }

    /// Trials with a finite estimate.
    pub fn count(&self) -> u64 {
        self.moments.count()
    }

    /// Failed trials (error or non-finite estimate).
    pub fn failed(&self) -> u64 {
        self.failed
    }

    /// All trials recorded, `count() + failed()`.
    pub fn trials(&self) -> u64 {
        self.count() + self.failed
    }

    /// Mean and variance.
    pub fn moments(&self) -> &Moments {
        &self.moments
    }

    /// Quantile sketch.
    pub fn quantiles(&self) -> &QuantileSketch {
        &self.quantiles
    }

    /// Coverage counter (against the truth).
    pub fn coverage(&self) -> &Coverage {
        &self.coverage
    }

    /// Coverage counter against the noise-free value.
    pub fn coverage_noise_free(&self) -> &Coverage {
        &self.coverage_noise_free
    }

    /// The p-quantile of the estimates (see [`QuantileSketch::quantile`]).
    pub fn quantile(&self, p: f64) -> Result<Option<f64>, StatsError> {
        self.quantiles.quantile(p)
    }

    /// All summary statistics; undefined values are `None`, never NaN.
    pub fn summary(&self) -> QuantitySummary {
        let m = &self.moments;
        let n = m.count();
        let mean = m.mean();
        let sd = m.sd();
        let bias = finite(mean.zip(self.truth).map(|(x, t)| x - t));
        let rmse = finite(
            bias.zip(m.population_variance())
                .map(|(b, v)| (b * b + v).sqrt()),
        );
        let q = self
            .quantiles
            .quantiles(&REPORTED_PROBABILITIES)
            .unwrap_or_else(|_| vec![None; 3]);
        QuantitySummary {
            truth: self.truth,
            noise_free: self.noise_free,
            n,
            n_failed: self.failed,
            mean,
            sd,
            bias,
            bias_vs_noise_free: finite(mean.zip(self.noise_free).map(|(x, t)| x - t)),
            rmse,
            mc_se_mean: finite(m.sem()),
            q025: finite(q[0]),
            q50: finite(q[1]),
            q975: finite(q[2]),
            quantile_rank_error: (n > 0).then(|| self.quantiles.rank_error_fraction()),
            coverage: self.coverage.fraction(),
            coverage_n: self.coverage.trials(),
            coverage_se: self.coverage.standard_error(),
            coverage_vs_noise_free: self.coverage_noise_free.fraction(),
        }
    }
}
