//! Streaming (blocked) Householder QR for tall, skinny least-squares problems, and a
//! resynchronised phasor recurrence for `cos ωn`, `sin ωn`.
//!
//! # Why hand-written
//!
//! nalgebra's QR needs the whole `n × p` design matrix in memory (an `n·p` heap allocation per
//! fit). The sine fits have `p ≤ 4` columns that are cheap to regenerate, and a Monte Carlo calls
//! them millions of times, so this module keeps only the `p × p` triangle `R`, the rotated
//! right-hand side `Qᵀy` and a 32-row stack buffer. Each full buffer is annihilated against `R`
//! with `p` Householder reflections (the "triangular-on-top-of-rectangular" block update of
//! LAPACK `xTPQRT`; Golub & Van Loan, *Matrix Computations*, 4th ed., §5.2 and §6.5.3). Only
//! orthogonal transformations touch the data, so the backward stability is that of Householder
//! QR; the normal equations `XᵀX` are never formed.
//!
//! For a block `B` (rows `x_b`, right-hand side `y_b`) and column `j`, the reflection acts on the
//! vector `[R_jj; B_·j]`:
//!
//! ```text
//! ν = ‖[R_jj; B_·j]‖,  α = −sign(R_jj)·ν,  v = [R_jj − α; B_·j],  τ = 2 / vᵀv,
//! [R_j·; B] ← [R_j·; B] − τ v (vᵀ [R_j·; B])     (columns j+1.. and the right-hand side)
//! R_jj ← α
//! ```
//!
//! After the `p` reflections the right-hand-side entries left in the block are components of the
//! least-squares residual orthogonal to the column space; their squares are summed into `ssr`.
//!
//! References: G. H. Golub & C. F. Van Loan, *Matrix Computations*, 4th ed. (2013), §5.2.2,
//! §5.3.3; A. J. Miller, "Algorithm AS 274: Least squares routines to supplement those of
//! Gentleman", *Appl. Statist.* 41 (1992) — the streaming idea with Givens rotations.

/// Rows buffered before a block Householder update.
const BLOCK: usize = 32;

/// Samples between exact `sin_cos` resynchronisations of the phasor recurrence.
const RESYNC: usize = 32;

/// Streaming QR state for a least-squares problem with `P` columns.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StreamQr<const P: usize> {
    /// Upper triangle `R` (row-major, entries below the diagonal are zero).
    r: [[f64; P]; P],
    /// First `P` entries of `Qᵀy`.
    qty: [f64; P],
    /// Sum of squares of the residual components (`‖y‖² − ‖Qᵀy‖²` computed stably).
    ssr_rot: f64,
    /// Directly accumulated `Σ y²` of all pushed rows.
    yy: f64,
    /// Buffered rows, column-major.
    bx: [[f64; BLOCK]; P],
    by: [f64; BLOCK],
    len: usize,
    rows: usize,
}

impl<const P: usize> StreamQr<P> {
    /// An empty accumulator.
    pub(crate) fn new() -> Self {
        Self {
            r: [[0.0; P]; P],
            qty: [0.0; P],
            ssr_rot: 0.0,
            yy: 0.0,
            bx: [[0.0; BLOCK]; P],
            by: [0.0; BLOCK],
            len: 0,
            rows: 0,
        }
    }

    /// Appends one row `x` with right-hand side `y`.
    #[inline]
    pub(crate) fn push(&mut self, x: [f64; P], y: f64) {
        let k = self.len;
        for (col, &v) in self.bx.iter_mut().zip(x.iter()) {
            col[k] = v;
        }
        self.by[k] = y;
        self.yy += y * y;
        self.len += 1;
        self.rows += 1;
        if self.len == BLOCK {
            self.flush();
        }
    }

    /// Applies the pending block to `R`.
    pub(crate) fn flush(&mut self) {
        let m = self.len;
        if m == 0 {
            return;
        }
        for j in 0..P {
            let (head, tail) = self.bx.split_at_mut(j + 1);
            let xj = &head[j][..m];
            let s = dot(xj, xj);
            if s == 0.0 {
                continue;
            }
            let rjj = self.r[j][j];
            let nu = (rjj * rjj + s).sqrt();
            let alpha = if rjj >= 0.0 { -nu } else { nu };
            let v0 = rjj - alpha;
            let tau = 2.0 / (v0 * v0 + s);
            for (c, xc) in tail.iter_mut().enumerate() {
                let c = c + j + 1;
                let xc = &mut xc[..m];
                let g = tau * (v0 * self.r[j][c] + dot(xj, xc));
                self.r[j][c] -= g * v0;
                for (b, a) in xc.iter_mut().zip(xj.iter()) {
                    *b -= g * a;
                }
            }
            let yb = &mut self.by[..m];
            let g = tau * (v0 * self.qty[j] + dot(xj, yb));
            self.qty[j] -= g * v0;
            for (b, a) in yb.iter_mut().zip(xj.iter()) {
                *b -= g * a;
            }
            self.r[j][j] = alpha;
        }
        self.ssr_rot += dot(&self.by[..m], &self.by[..m]);
        self.len = 0;
    }

    /// Number of rows pushed so far.
    #[cfg(test)]
    pub(crate) fn rows(&self) -> usize {
        self.rows
    }

    /// `Σ y²` over all pushed rows (accumulated directly).
    pub(crate) fn sum_y2(&self) -> f64 {
        self.yy
    }

    /// `Qᵀy` (first `P` entries). Call [`StreamQr::flush`] first.
    pub(crate) fn qty(&self) -> [f64; P] {
        self.qty
    }

    /// Residual sum of squares of the least-squares problem, from the rotated residual
    /// components. Call [`StreamQr::flush`] first.
    pub(crate) fn ssr(&self) -> f64 {
        self.ssr_rot
    }

    /// Euclidean norm of column `j` of the design (= norm of column `j` of `R`).
    pub(crate) fn column_norm(&self, j: usize) -> f64 {
        (0..=j)
            .map(|i| self.r[i][j] * self.r[i][j])
            .sum::<f64>()
            .sqrt()
    }

    /// Reciprocal condition estimate `min|R_ii| / max|R_ii|` (0 for an all-zero design).
    pub(crate) fn rcond(&self) -> f64 {
        let mut lo = f64::INFINITY;
        let mut hi = 0.0_f64;
        for i in 0..P {
            let d = self.r[i][i].abs();
            lo = lo.min(d);
            hi = hi.max(d);
        }
        if hi > 0.0 { lo / hi } else { 0.0 }
    }

    /// Solves `R β = rhs` by back substitution. Call only when [`StreamQr::rcond`] is positive.
    pub(crate) fn solve(&self, rhs: &[f64; P]) -> [f64; P] {
        let mut beta = [0.0; P];
        for i in (0..P).rev() {
            let mut acc = rhs[i];
            for (k, b) in beta.iter().enumerate().skip(i + 1) {
                acc -= self.r[i][k] * b;
            }
            beta[i] = acc / self.r[i][i];
        }
        beta
    }

    /// `(XᵀX)⁻¹ = R⁻¹ R⁻ᵀ`, computed from the triangular inverse (no normal equations).
    #[allow(clippy::needless_range_loop)] // triangular index ranges read clearer as indices
    pub(crate) fn unscaled_covariance(&self) -> [[f64; P]; P] {
        // Rinv is upper triangular: solve R · Rinv = I column by column.
        let mut rinv = [[0.0; P]; P];
        for col in 0..P {
            for i in (0..=col).rev() {
                let mut acc = if i == col { 1.0 } else { 0.0 };
                for k in (i + 1)..=col {
                    acc -= self.r[i][k] * rinv[k][col];
                }
                rinv[i][col] = acc / self.r[i][i];
            }
        }
        let mut cov = [[0.0; P]; P];
        for i in 0..P {
            for j in 0..P {
                let lo = i.max(j);
                cov[i][j] = (lo..P).map(|k| rinv[i][k] * rinv[j][k]).sum();
            }
        }
        cov
    }
}

/// `Σ aᵢ bᵢ` with eight independent partial sums (breaks the floating-point add latency chain
/// so the compiler can vectorise; the blocks are 32 long).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// Where the samples of a record sit, in sample periods from its first sample: `n` on a
/// uniform grid, or `uₙ = (tₙ − t₀)·fs` at recorded instants (`fs` the mean rate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Grid<'a> {
    /// `uₙ = n`.
    Uniform,
    /// `uₙ = (tₙ − t₀)·fs`.
    At {
        /// The instants (s).
        times: &'a [f64],
        /// The mean sample rate (Hz).
        fs: f64,
    },
}

impl Grid<'_> {
    /// The position `uₙ` of sample `n`.
    #[inline]
    pub(crate) fn position(&self, n: usize) -> f64 {
        match self {
            Grid::Uniform => n as f64,
            Grid::At { times, fs } => (times[n] - times[0]) * fs,
        }
    }
}

/// Calls `f(n, cos θₙ, sin θₙ)` for `n = 0..len`, `θₙ = ω·(uₙ − center)` with `uₙ` the
/// sample's position on `grid`.
///
/// On a uniform grid it uses the rotation recurrence `(c, s) ← (c cos ω − s sin ω, s cos ω +
/// c sin ω)`, restarted from an exact `sin_cos` every 32 samples so the accumulated error stays
/// at a few ulps; at recorded instants every phase is an exact `sin_cos`.
#[inline]
pub(crate) fn for_each_phase(
    len: usize,
    omega: f64,
    center: f64,
    grid: Grid<'_>,
    mut f: impl FnMut(usize, f64, f64),
) {
    if let Grid::At { .. } = grid {
        for n in 0..len {
            let (s, c) = (omega * (grid.position(n) - center)).sin_cos();
            f(n, c, s);
        }
        return;
    }
    let (sd, cd) = omega.sin_cos();
    let mut start = 0;
    while start < len {
        let (mut s, mut c) = (omega * (start as f64 - center)).sin_cos();
        let end = (start + RESYNC).min(len);
        for n in start..end {
            f(n, c, s);
            let c2 = c * cd - s * sd;
            s = s * cd + c * sd;
            c = c2;
        }
        start = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The streaming QR agrees with nalgebra's dense QR on a small random-ish problem.
    #[test]
    fn matches_dense_qr() {
        let n = 101;
        let mut qr = StreamQr::<3>::new();
        let mut x = nalgebra::DMatrix::<f64>::zeros(n, 3);
        let mut y = nalgebra::DVector::<f64>::zeros(n);
        for i in 0..n {
            let t = i as f64;
            let row = [1.0, (0.3 * t).cos(), (0.7 * t).sin() + 0.01 * t];
            let yi = 2.0 - row[1] + 0.5 * row[2] + 0.1 * (1.7 * t).sin();
            for (j, v) in row.iter().enumerate() {
                x[(i, j)] = *v;
            }
            y[i] = yi;
            qr.push(row, yi);
        }
        qr.flush();
        let beta = qr.solve(&qr.qty());
        let dense = x
            .clone()
            .svd(true, true)
            .solve(&y, 1e-14)
            .expect("svd solve");
        for j in 0..3 {
            assert!(
                (beta[j] - dense[j]).abs() < 1e-12,
                "{j}: {} vs {}",
                beta[j],
                dense[j]
            );
        }
        let resid = &y - &x * &dense;
        let ssr = resid.norm_squared();
        assert!((qr.ssr() - ssr).abs() < 1e-12 * ssr.max(1.0));
        assert_eq!(qr.rows(), n);
        // (XᵀX)⁻¹ from R agrees with the SVD pseudo-inverse.
        let pinv = (x.transpose() * &x).try_inverse().expect("invertible");
        let cov = qr.unscaled_covariance();
        for i in 0..3 {
            for j in 0..3 {
                assert!((cov[i][j] - pinv[(i, j)]).abs() < 1e-10 * pinv[(i, i)].abs());
            }
            assert!((qr.column_norm(i) - x.column(i).norm()).abs() < 1e-12 * x.column(i).norm());
        }
    }

    #[test]
    fn phasor_matches_direct() {
        let omega = 0.123_456_789;
        let center = 37.5;
        let mut worst = 0.0_f64;
        for_each_phase(1000, omega, center, Grid::Uniform, |n, c, s| {
            let (s0, c0) = (omega * (n as f64 - center)).sin_cos();
            worst = worst.max((c - c0).abs()).max((s - s0).abs());
        });
        // The direct evaluation itself carries the argument rounding ε·|ωn| ≈ 1.4e-14 at n = 1000.
        assert!(worst < 4e-14, "worst {worst}");
    }
}
