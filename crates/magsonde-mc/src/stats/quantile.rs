//! Quantiles: exact Hyndman–Fan type 7 and a bounded-memory deterministic
//! compactor sketch.

use serde::{Deserialize, Serialize};

use super::{StatsError, bits};

/// Default capacity k of a [`QuantileSketch`] level: 2¹⁵ = 32 768 values.
///
/// Up to this many values the sketch stores every value and its quantiles
/// are exact. At 10⁶ values it holds 5 levels (≤ 1.25 MiB) and its worst-case
/// rank error is 98 ranks (ε ≈ 1.0·10⁻⁴); see [`QuantileSketch`].
pub const DEFAULT_CAPACITY: usize = 1 << 15;

/// Linear interpolation `a + t (b − a)` exactly as numpy's `_lerp`
/// (numpy ≥ 1.22, `numpy/lib/_function_base_impl.py`): for t ≥ ½ it
/// evaluates `b − (1 − t)(b − a)`, so that t = 1 returns `b` exactly.
fn lerp(a: f64, b: f64, t: f64) -> f64 {
    let diff = b - a;
    if t >= 0.5 {
        b - diff * (1.0 - t)
    } else {
        a + diff * t
    }
}

/// Check a probability p ∈ [0, 1].
fn check_p(p: f64) -> Result<(), StatsError> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(StatsError::InvalidProbability(p))
    }
}

/// Exact sample quantile of *sorted* finite data, Hyndman & Fan (1996) type 7.
///
/// ```text
/// h = (n − 1) p,   j = ⌊h⌋,   γ = h − j
/// Q(p) = x₍ⱼ₎ + γ (x₍ⱼ₊₁₎ − x₍ⱼ₎)          (0-based order statistics;
///                                          x₍ⱼ₊₁₎ := x₍ₙ₋₁₎ if j = n − 1)
/// ```
///
/// Legend: `x₍ⱼ₎` the j-th smallest value (0-based), `n` the number of
/// values, `p` the probability. This is the default of R's `quantile` and
/// numpy's `quantile(method="linear")`; the interpolation is evaluated as in
/// numpy, so results agree with numpy bit for bit.
///
/// Returns `Ok(None)` for empty data and an error for p ∉ [0, 1]. The slice
/// must be sorted ascending (not checked).
///
/// # References
///
/// - R. J. Hyndman, Y. Fan, "Sample quantiles in statistical packages",
///   *The American Statistician* 50(4), 361–365, 1996.
pub fn quantile_type7(sorted: &[f64], p: f64) -> Result<Option<f64>, StatsError> {
    check_p(p)?;
    let n = sorted.len();
    if n == 0 {
        return Ok(None);
    }
    let h = (n - 1) as f64 * p;
    let j = (h.floor() as usize).min(n - 1);
    let gamma = h - j as f64;
    let next = (j + 1).min(n - 1);
    Ok(Some(lerp(sorted[j], sorted[next], gamma)))
}

/// Configuration of a [`QuantileSketch`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct QuantileConfig {
    /// Level capacity k: values stored per level before a compaction.
    /// Must be even and ≥ 2. Default [`DEFAULT_CAPACITY`].
    pub capacity: usize,
}

impl Default for QuantileConfig {
    fn default() -> Self {
        QuantileConfig {
            capacity: DEFAULT_CAPACITY,
        }
    }
}

impl QuantileConfig {
    /// Check the capacity.
    pub fn validate(&self) -> Result<(), StatsError> {
        if self.capacity < 2 || !self.capacity.is_multiple_of(2) {
            Err(StatsError::InvalidCapacity(self.capacity))
        } else {
            Ok(())
        }
    }
}

/// Bounded-memory, deterministic, mergeable quantile estimator; exact while
/// the count is at most its capacity.
///
/// # Method
///
/// A deterministic compactor hierarchy (Manku, Rajagopalan & Lindsay 1998;
/// the deterministic form of the KLL sketch). Level h stores values that each
/// stand for w = 2ʰ input values. New values enter level 0. When a value
/// arrives at a level that already holds k values, that level is first
/// *compacted*: sorted, and every other value (odd positions and even
/// positions alternately, a fixed per-level toggle) moves to level h + 1 with
/// twice the weight; the rest are dropped. The total
/// weight stays exactly n.
///
/// *Exact path.* Until the first compaction (n ≤ k) every value is kept with
/// weight 1 and [`quantile`](Self::quantile) is the exact type-7 quantile of
/// the data ([`quantile_type7`], numpy's default `linear` method).
///
/// *Sketch path.* The estimate of the j-th order statistic x̂₍ⱼ₎ is the stored
/// value at which the cumulative weight (sorted by value) first exceeds j;
/// the quantile is type-7 interpolation between x̂₍ⱼ₎ and x̂₍ⱼ₊₁₎.
///
/// # Accuracy (a guarantee, not an estimate)
///
/// A compaction of values of weight w changes the estimated count of values
/// ≤ y by at most w, for every y. The sketch adds up E = Σ w over all its
/// compactions ([`rank_error`](Self::rank_error)), so |R̂(y) − R(y)| ≤ E for
/// every y, where R(y) = #{xᵢ ≤ y}. Consequently the returned quantile lies
/// between the true order statistics x₍ⱼ₋E₎ and x₍ⱼ₊₁₊E₎ (clamped to
/// [0, n − 1]), with j = ⌊(n − 1)p⌋: it is within E ranks of the exact type-7
/// quantile. E grows like (n/k)·log₂(n/k); with the default k = 2¹⁵:
///
/// | n | levels | memory | E | ε = E/n |
/// |---|---|---|---|---|
/// | ≤ 32 768 | 1 | ≤ 256 KiB | 0 | 0 (exact) |
/// | 10⁵ | 3 | ≤ 768 KiB | 5 | 5·10⁻⁵ |
/// | 10⁶ | 5 | ≤ 1.25 MiB | 98 | 9.8·10⁻⁵ |
/// | 10⁷ | 9 | ≤ 2.25 MiB | 2069 | 2.1·10⁻⁴ |
///
/// For the 2.5 % quantile of a normal distribution at 10⁶ trials that is at
/// most 9.8·10⁻⁵/φ(1.96) ≈ 0.0017 σ, below the Monte Carlo standard error of
/// the sample quantile itself (≈ 0.0027 σ).
///
/// # Memory
///
/// At most k values per level and ⌈log₂(n/k)⌉ + 1 levels: 8·k·(levels) bytes
/// ([`memory_bytes`](Self::memory_bytes)); 1.25 MiB at n = 10⁶ with the
/// default k, so a dozen quantities stay far below 64 MiB.
///
/// # Why not P² or t-digest
///
/// P² (Jain & Chlamtac 1985) has no error bound and cannot be merged, and
/// t-digest has no worst-case rank guarantee; the compactor has a proven,
/// reported bound and merges. It is hand-written because no maintained
/// pure-Rust crate offers a deterministic (non-randomized) mergeable sketch.
///
/// # Determinism and merging
///
/// The state depends only on the sequence of pushes and merges. A merge
/// inserts the other sketch's values level by level, in their stored order,
/// as if pushed at that level. If the other sketch never compacted (its count
/// ≤ k, e.g. a chunk of at most k trials), merging it is *identical* to
/// pushing its values one by one, so chunked processing with chunks of ≤ k
/// trials merged in chunk order gives bit-identical quantiles to a single
/// sequential pass.
///
/// Non-finite values are not stored; they are counted in
/// [`rejected`](Self::rejected).
///
/// # Serialization
///
/// serde writes the whole state — capacity, every level's values in stored
/// order (as IEEE-754 bit patterns, see [`bits`](super::bits)), the
/// per-level compaction toggles, n, the rank-error bound and the rejected
/// count — so a deserialized sketch merges and answers exactly like the
/// original. Deserialization checks the state's invariants (valid capacity,
/// one toggle per level, at most k finite values per level, Σ weights = n)
/// and fails otherwise.
///
/// # References
///
/// - G. S. Manku, S. Rajagopalan, B. G. Lindsay, "Approximate medians and
///   other quantiles in one pass and with limited memory", *SIGMOD* 1998.
/// - Z. Karnin, K. Lang, E. Liberty, "Optimal quantile approximation in
///   streams", *FOCS* 2016.
/// - R. J. Hyndman, Y. Fan, "Sample quantiles in statistical packages",
///   *The American Statistician* 50(4), 361–365, 1996.
/// - R. Jain, I. Chlamtac, "The P² algorithm for dynamic calculation of
///   quantiles and histograms without storing observations", *CACM* 28(10),
///   1076–1085, 1985.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawSketch")]
pub struct QuantileSketch {
    capacity: usize,
    #[serde(with = "bits::vec_vec")]
    levels: Vec<Vec<f64>>,
    parity: Vec<bool>,
    n: u64,
    rank_error: u64,
    rejected: u64,
}

/// The serialized form of a [`QuantileSketch`], checked before use.
#[derive(Deserialize)]
struct RawSketch {
    capacity: usize,
    #[serde(with = "bits::vec_vec")]
    levels: Vec<Vec<f64>>,
    parity: Vec<bool>,
    n: u64,
    rank_error: u64,
    rejected: u64,
}

impl TryFrom<RawSketch> for QuantileSketch {
    type Error = String;

    fn try_from(r: RawSketch) -> Result<Self, String> {
        QuantileConfig {
            capacity: r.capacity,
        }
        .validate()
        .map_err(|e| e.to_string())?;
        if r.levels.len() != r.parity.len() {
            return Err(format!(
                "quantile sketch: {} levels but {} compaction toggles",
                r.levels.len(),
                r.parity.len()
            ));
        }
        let mut weight: u64 = 0;
        for (h, level) in r.levels.iter().enumerate() {
            if level.len() > r.capacity {
                return Err(format!(
                    "quantile sketch: level {h} holds {} values, more than the capacity {}",
                    level.len(),
                    r.capacity
                ));
            }
            if level.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "quantile sketch: level {h} holds a non-finite value"
                ));
            }
            let w = u32::try_from(h)
                .ok()
                .and_then(|h| 1u64.checked_shl(h))
                .and_then(|w| w.checked_mul(level.len() as u64))
                .ok_or_else(|| format!("quantile sketch: level {h} is out of range"))?;
            weight = weight
                .checked_add(w)
                .ok_or("quantile sketch: total weight overflows")?;
        }
        if weight != r.n {
            return Err(format!(
                "quantile sketch: stored weight {weight} differs from the count {}",
                r.n
            ));
        }
        Ok(QuantileSketch {
            capacity: r.capacity,
            levels: r.levels,
            parity: r.parity,
            n: r.n,
            rank_error: r.rank_error,
            rejected: r.rejected,
        })
    }
}

impl Default for QuantileSketch {
    fn default() -> Self {
        QuantileSketch {
            capacity: DEFAULT_CAPACITY,
            levels: Vec::new(),
            parity: Vec::new(),
            n: 0,
            rank_error: 0,
            rejected: 0,
        }
    }
}

impl QuantileSketch {
    /// An empty sketch; fails if the capacity is odd or < 2.
    pub fn new(config: QuantileConfig) -> Result<Self, StatsError> {
        config.validate()?;
        Ok(QuantileSketch {
            capacity: config.capacity,
            ..QuantileSketch::default()
        })
    }

    /// Level capacity k.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Number of finite values added.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// Number of non-finite values seen and left out.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// True while every value is stored (no compaction yet): quantiles are
    /// exact.
    pub fn is_exact(&self) -> bool {
        self.rank_error == 0
    }

    /// The guaranteed rank-error bound E (0 on the exact path).
    pub fn rank_error(&self) -> u64 {
        self.rank_error
    }

    /// The rank-error bound as a fraction of the count, ε = E / n
    /// (0 on the exact path and for an empty sketch).
    pub fn rank_error_fraction(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.rank_error as f64 / self.n as f64
        }
    }

    /// Bytes held by the stored values (allocated capacity).
    pub fn memory_bytes(&self) -> usize {
        self.levels
            .iter()
            .map(|l| l.capacity() * size_of::<f64>())
            .sum()
    }

    /// Number of levels in use.
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// While the sketch is exact (no compaction yet): every value, in the
    /// order it was pushed or merged in. `None` once a compaction dropped
    /// values.
    ///
    /// A chunk of at most k trials never compacts, so its sketch holds the
    /// chunk's finite estimates in trial order (`magsonde merge` rebuilds the
    /// histogram data of a sharded run from them).
    pub fn exact_values(&self) -> Option<&[f64]> {
        if !self.is_exact() {
            return None;
        }
        match self.levels.as_slice() {
            [] => Some(&[]),
            [level0] => Some(level0),
            _ => None,
        }
    }

    /// Add one value; non-finite values are counted and skipped.
    pub fn push(&mut self, x: f64) {
        if !x.is_finite() {
            self.rejected += 1;
            return;
        }
        self.n += 1;
        self.insert(0, x);
    }

    /// Fold another sketch into this one (deterministic; see the type docs).
    pub fn merge(&mut self, other: &QuantileSketch) {
        self.n += other.n;
        self.rejected += other.rejected;
        self.rank_error = self.rank_error.saturating_add(other.rank_error);
        for (level, values) in other.levels.iter().enumerate() {
            for &x in values {
                self.insert(level, x);
            }
        }
    }

    /// Put `x` into `level`, compacting the level first if it is full, so
    /// that a level never holds more than k values and nothing is compacted
    /// while the count is ≤ k.
    fn insert(&mut self, level: usize, x: f64) {
        while level >= self.levels.len() {
            self.levels.push(Vec::new());
            self.parity.push(false);
        }
        if self.levels[level].len() >= self.capacity {
            self.compact(level);
        }
        self.levels[level].push(x);
    }

    fn compact(&mut self, level: usize) {
        let mut buf = std::mem::take(&mut self.levels[level]);
        buf.sort_unstable_by(f64::total_cmp);
        let offset = usize::from(self.parity[level]);
        self.parity[level] = !self.parity[level];
        let weight = 1u64.checked_shl(level as u32).unwrap_or(u64::MAX);
        self.rank_error = self.rank_error.saturating_add(weight);
        for &x in buf.iter().skip(offset).step_by(2) {
            self.insert(level + 1, x);
        }
        buf.clear();
        self.levels[level] = buf;
    }

    /// Stored (value, weight) pairs sorted by value.
    fn weighted_sorted(&self) -> Vec<(f64, u64)> {
        let mut items: Vec<(f64, u64)> = Vec::with_capacity(self.levels.iter().map(Vec::len).sum());
        for (level, values) in self.levels.iter().enumerate() {
            let w = 1u64.checked_shl(level as u32).unwrap_or(u64::MAX);
            items.extend(values.iter().map(|&x| (x, w)));
        }
        items.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        items
    }

    /// The p-quantile (type 7; exact on the exact path, within
    /// [`rank_error`](Self::rank_error) ranks otherwise). `Ok(None)` when
    /// empty; an error for p ∉ [0, 1].
    pub fn quantile(&self, p: f64) -> Result<Option<f64>, StatsError> {
        Ok(self.quantiles(&[p])?.pop().flatten())
    }

    /// Several quantiles at once (one sort). Same rules as
    /// [`quantile`](Self::quantile).
    pub fn quantiles(&self, ps: &[f64]) -> Result<Vec<Option<f64>>, StatsError> {
        for &p in ps {
            check_p(p)?;
        }
        if self.n == 0 {
            return Ok(vec![None; ps.len()]);
        }
        let items = self.weighted_sorted();
        // Cumulative weights: item i covers 0-based ranks [cum[i-1], cum[i]).
        let mut cum = Vec::with_capacity(items.len());
        let mut total = 0u64;
        for &(_, w) in &items {
            total = total.saturating_add(w);
            cum.push(total);
        }
        let order_stat = |j: u64| -> f64 {
            let i = cum.partition_point(|&c| c <= j).min(items.len() - 1);
            items[i].0
        };
        let n = self.n;
        Ok(ps
            .iter()
            .map(|&p| {
                let h = (n - 1) as f64 * p;
                let j = (h.floor() as u64).min(n - 1);
                let gamma = h - j as f64;
                let next = (j + 1).min(n - 1);
                Some(lerp(order_stat(j), order_stat(next), gamma))
            })
            .collect())
    }
}
