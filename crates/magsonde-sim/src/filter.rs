//! Stage 3: bandwidth roll-off — the sensor's linear low-pass filter.
//!
//! # Analog prototypes
//!
//! With `ωc = 2π fc` (rad/s):
//!
//! ```text
//! None:           H(s) = 1
//! FirstOrder:     H(s) = ωc / (s + ωc)
//! SecondOrder:    H(s) = ωc² / (s² + 2ζ ωc s + ωc²)
//! Butterworth n:  H(s) = Π_{k=1..⌊n/2⌋} ωc² / (s² + 2ζk ωc s + ωc²) · [ωc / (s + ωc)]^(n mod 2),
//!                 ζk = sin((2k − 1)π / (2n))
//! ```
//!
//! All have unit DC gain. The cascade is realised in state space
//! (`ẋ = A x + B u`, `y = C x`), each second-order section with the balanced
//! states `x1 = y`, `x2 = ẏ/ωc`:
//! `ẋ1 = ωc x2`, `ẋ2 = −ωc x1 − 2ζωc x2 + ωc u`; a first-order section has
//! `ẋ = −ωc x + ωc u`. Sections are chained output-to-input.
//!
//! # Discretizations (internal step `T = 1/(k·fs)`)
//!
//! - [`Discretization::Exact`] — zero-order hold / step invariant:
//!   `Ad = e^{AT}`, `Bd = ∫₀ᵀ e^{Aτ} dτ B` (both from the exponential of the
//!   augmented matrix `[[A, B], [0, 0]]·T`), `Cd = C`, `Dd = 0`. Exact when the
//!   input is constant over each internal step `[t_m, t_m + T)`; the output at
//!   `t_m` depends on inputs up to `t_{m−1}`. For a first-order filter this is
//!   `y[m] = a y[m−1] + (1 − a) u[m−1]`, `a = e^{−ωc T}`.
//! - [`Discretization::Bilinear`] — Tustin with prewarping at `fc`: the prototype
//!   is built with `ωc' = (2/T) tan(ωc T/2)` and mapped by
//!   `s = (2/T)(z − 1)/(z + 1)`, in state-space form (generalised bilinear
//!   transform, α = ½): `Ad = (I − AT/2)⁻¹(I + AT/2)`, `Bd = (I − AT/2)⁻¹ B T`,
//!   `Cd = C (I − AT/2)⁻¹`, `Dd = ½ C Bd`. Requires `fc < k·fs/2`.
//! - [`Discretization::MatchedFirstOrder`] — the simple matched-pole first-order
//!   form `y[m] = a·y[m−1] + (1 − a)·u[m]`, `a = exp(−2π fc T)`; first-order
//!   filters only.
//!
//! - [`Discretization::Analog`] — no recursion. The deterministic input of a record
//!   at a constant spin rate is `u(t) = a₀ + r t + a_s sin θs(t) + a_c cos θs(t)`; an
//!   analog filter with unit DC gain maps it, in steady state, exactly to
//!   `y(t) = a₀ + r (t − τ₀) + |H| [a_s sin(θs + ∠H) + a_c cos(θs + ∠H)]`, with
//!   `H = H(j2πf)` at the spin rate and `τ₀` the group delay at DC
//!   ([`Bandwidth::dc_group_delay_s`]). The simulator evaluates `y` at each sampling
//!   instant (the jittered one, with clock jitter: an analog output read by a jittery
//!   ADC). It needs what makes the closed form exact: a constant spin rate, no
//!   random walk and no noise before the filter (the simulator refuses the rest).
//!   The record's response is then `H(j2πf)` itself: no hold delay, no warping.
//!
//! The discrete transfer function is `H(z) = Cd (zI − Ad)⁻¹ Bd + Dd`, evaluated by
//! [`DiscreteFilter::response`] at `z = e^{j2πf T}`. Because the simulator reads
//! every k-th internal output, the steady-state response of the *decimated* record
//! to a sinusoid at `f` is exactly `H(e^{j2πf/(k fs)})` — oversampling enters only
//! through `T`.
//!
//! # Distance from the analog response
//!
//! - Bilinear with prewarp: `H_d(e^{jωT}) = H_a(j Ω)` exactly, with the warped
//!   frequency `Ω = ωc · tan(ωT/2) / tan(ωc T/2)` — only the frequency axis is
//!   distorted, and `Ω = ω` at `ω = ωc`. First order at fs = 1000 Hz, f = 10 Hz,
//!   fc = 16 Hz, k = 1: `Ω/ω = 0.999486`, `|H_d| = 0.848121` vs
//!   `|H_a| = 0.847998` (+1.44·10⁻⁴ relative), phase −31.992° vs −32.005°
//!   (+0.013°).
//! - Exact (ZOH): `H_d(e^{jωT}) ≈ H_a(jω)·e^{−jωT/2}` — the hold adds a
//!   half-step delay, with a residual error of order `T²`. First order at the
//!   same rates: `|H_d| = 0.848138` (+1.64·10⁻⁴ relative), phase −33.836° vs
//!   −32.005° (−1.830°, of which −1.800° = −360°·f·T/2 is the half-step delay).
//!   With k-times oversampling `T = 1/(k fs)`: k = 4 gives +1.03·10⁻⁵ and
//!   −0.452°, k = 10 gives +1.64·10⁻⁶ and −0.180°.
//! - MatchedFirstOrder: the same magnitude as ZOH (`|H_d| = 0.848138`,
//!   +1.64·10⁻⁴) — the two differ only by the factor `z⁻¹` — and phase
//!   −30.236° (+1.770° vs analog).
//!
//! Reference values computed with Python's `cmath` from the closed forms
//! `(1−a)z⁻¹/(1−az⁻¹)`, `(1−a)/(1−az⁻¹)` (`a = e^{−ωcT}`) and
//! `ωc'/(s+ωc')` at `s = (2/T)(z−1)/(z+1)`.
//! These numbers are reproduced by the tests in `crates/magsonde-sim/tests/it/filter_response.rs`.
//!
//! # Why hand-written
//!
//! The filters are a few second-order sections in plain `f64`. The pure-Rust
//! filter-design crates found (`iir_filters`, `sci-rs`, `numeris`, `biquad`)
//! implement only bilinear (Tustin) designs — none offers the step-invariant
//! (ZOH) discretization, steady-state initialisation, or an exact `H(e^{jωT})` of
//! the simulated recursion — and several are small single-author crates with
//! sparse maintenance. A state-space realisation of order ≤ 8 is ~200 lines and
//! is verified here against closed forms.
//!
//! # References
//! - G. F. Franklin, J. D. Powell, M. Workman, *Digital Control of Dynamic
//!   Systems*, 3rd ed., 1998, §4.3 (ZOH equivalents) and §6.3 (Tustin, prewarping).
//! - SciPy `signal.cont2discrete` (methods `zoh` and `bilinear`/`gbt`), the same
//!   state-space formulas.

// Dense matrix code reads clearest with index loops over rows and columns.
#![allow(clippy::needless_range_loop)]

use serde::Serialize;

use crate::error::{SimError, SimWarning, finite, positive};
use crate::linalg::{C64, MAXN, Mat, expm, identity, solve, solve_c};

/// Maximum filter order.
pub const MAX_ORDER: usize = 8;

/// The analog low-pass roll-off of the sensor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub enum Bandwidth {
    /// Infinite bandwidth (no filter).
    #[default]
    None,
    /// `ωc/(s + ωc)`.
    FirstOrder {
        /// Cut-off (−3 dB) frequency, Hz.
        fc_hz: f64,
    },
    /// `ωc²/(s² + 2ζωc s + ωc²)`.
    SecondOrder {
        /// Natural frequency, Hz.
        fc_hz: f64,
        /// Damping ratio ζ (> 0).
        damping: f64,
    },
    /// Butterworth low-pass of order 1–8 (−3 dB at `fc`).
    Butterworth {
        /// Order, 1..=8.
        order: u8,
        /// Cut-off (−3 dB) frequency, Hz.
        fc_hz: f64,
    },
}

impl Bandwidth {
    /// First-order low-pass; `fc_hz > 0`.
    pub fn first_order(fc_hz: f64) -> Result<Self, SimError> {
        let b = Bandwidth::FirstOrder { fc_hz };
        b.validate()?;
        Ok(b)
    }

    /// Second-order low-pass; `fc_hz > 0`, `damping > 0`.
    pub fn second_order(fc_hz: f64, damping: f64) -> Result<Self, SimError> {
        let b = Bandwidth::SecondOrder { fc_hz, damping };
        b.validate()?;
        Ok(b)
    }

    /// Butterworth low-pass; `order` in `1..=8`, `fc_hz > 0`.
    pub fn butterworth(order: u8, fc_hz: f64) -> Result<Self, SimError> {
        let b = Bandwidth::Butterworth { order, fc_hz };
        b.validate()?;
        Ok(b)
    }

    /// Checks the parameters (the enum's fields are public, so values built by
    /// hand are re-validated by [`DiscreteFilter::design`]).
    pub fn validate(&self) -> Result<(), SimError> {
        match *self {
            Bandwidth::None => Ok(()),
            Bandwidth::FirstOrder { fc_hz } => positive("fc_hz", fc_hz).map(|_| ()),
            Bandwidth::SecondOrder { fc_hz, damping } => {
                positive("fc_hz", fc_hz)?;
                positive("damping", damping)?;
                Ok(())
            }
            Bandwidth::Butterworth { order, fc_hz } => {
                if !(1..=MAX_ORDER as u8).contains(&order) {
                    return Err(SimError::IntegerOutOfRange {
                        param: "butterworth_order",
                        value: u64::from(order),
                        expected: "1..=8",
                    });
                }
                positive("fc_hz", fc_hz).map(|_| ())
            }
        }
    }

    /// Filter order (number of states); 0 for [`Bandwidth::None`].
    pub fn order(&self) -> usize {
        match *self {
            Bandwidth::None => 0,
            Bandwidth::FirstOrder { .. } => 1,
            Bandwidth::SecondOrder { .. } => 2,
            Bandwidth::Butterworth { order, .. } => usize::from(order),
        }
    }

    /// Cut-off frequency in Hz, `None` for no filter.
    pub fn cutoff_hz(&self) -> Option<f64> {
        match *self {
            Bandwidth::None => None,
            Bandwidth::FirstOrder { fc_hz }
            | Bandwidth::SecondOrder { fc_hz, .. }
            | Bandwidth::Butterworth { fc_hz, .. } => Some(fc_hz),
        }
    }

    /// Second-order/first-order sections with angular cut-off `w` (rad/s).
    fn sections(&self, w: f64) -> Vec<Section> {
        match *self {
            Bandwidth::None => Vec::new(),
            Bandwidth::FirstOrder { .. } => vec![Section::First(w)],
            Bandwidth::SecondOrder { damping, .. } => vec![Section::Second(w, damping)],
            Bandwidth::Butterworth { order, .. } => {
                let n = usize::from(order);
                let mut v: Vec<Section> = (1..=n / 2)
                    .map(|k| {
                        let zeta =
                            ((2 * k - 1) as f64 * std::f64::consts::PI / (2 * n) as f64).sin();
                        Section::Second(w, zeta)
                    })
                    .collect();
                if n % 2 == 1 {
                    v.push(Section::First(w));
                }
                v
            }
        }
    }

    /// Analog response `H(j2πf)`, evaluated as the product of the section
    /// transfer functions (independently of the state-space realisation).
    pub fn analog_response(&self, freq_hz: f64) -> FrequencyResponse {
        let Some(fc) = self.cutoff_hz() else {
            return FrequencyResponse::from_c64(C64::ONE);
        };
        let w = 2.0 * std::f64::consts::PI * fc;
        let s = C64::new(0.0, 2.0 * std::f64::consts::PI * freq_hz);
        FrequencyResponse::from_c64(sections_response(&self.sections(w), s))
    }
}

impl Bandwidth {
    /// Group delay at DC, `τ₀ = −d arg H(jω)/dω` at `ω = 0` (seconds): the sum over the
    /// sections of `1/ωc` (first order) and `2ζ/ωc` (second order). A ramp `r·t` leaves an
    /// analog filter with unit DC gain, in steady state, as `r·(t − τ₀)`.
    pub fn dc_group_delay_s(&self) -> f64 {
        let Some(fc) = self.cutoff_hz() else {
            return 0.0;
        };
        let w = 2.0 * std::f64::consts::PI * fc;
        self.sections(w)
            .iter()
            .map(|sec| match *sec {
                Section::First(w) => 1.0 / w,
                Section::Second(w, z) => 2.0 * z / w,
            })
            .sum()
    }
}

#[derive(Debug, Clone, Copy)]
enum Section {
    First(f64),
    Second(f64, f64),
}

fn sections_response(secs: &[Section], s: C64) -> C64 {
    secs.iter().fold(C64::ONE, |acc, sec| {
        let h = match *sec {
            Section::First(w) => C64::new(w, 0.0).div(s.add(C64::new(w, 0.0))),
            Section::Second(w, z) => {
                let den = s.mul(s).add(s.scale(2.0 * z * w)).add(C64::new(w * w, 0.0));
                C64::new(w * w, 0.0).div(den)
            }
        };
        acc.mul(h)
    })
}

/// How the analog prototype is turned into a recursion at the internal rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub enum Discretization {
    /// Zero-order-hold (step-invariant) state-space discretization.
    #[default]
    Exact,
    /// Bilinear (Tustin) with prewarping at `fc`.
    Bilinear,
    /// `y[m] = a y[m−1] + (1 − a) u[m]`, `a = exp(−2π fc T)` — first order only.
    MatchedFirstOrder,
    /// No recursion: the analog filter's exact steady-state output at the sampling
    /// instants, for the deterministic input of a record at a constant spin rate
    /// (the module docs' *Analog output*). What an analog sensor read by an ADC
    /// outputs.
    Analog,
}

/// Initial filter state of a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub enum InitialState {
    /// The state a constant input equal to the record's DC level would give
    /// (`x₀ = (I − Ad)⁻¹ Bd · dc`): the DC part starts settled, the spin
    /// sinusoid still has a start-up transient.
    #[default]
    SteadyState,
    /// All states zero (sensor switched on at the start of the simulation).
    Rest,
}

/// A complex frequency response value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrequencyResponse {
    /// `|H|`.
    pub gain: f64,
    /// `arg H` in radians, in `(−π, π]`.
    pub phase_rad: f64,
    /// `Re H`.
    pub re: f64,
    /// `Im H`.
    pub im: f64,
}

impl FrequencyResponse {
    fn from_c64(h: C64) -> Self {
        Self {
            gain: h.abs(),
            phase_rad: h.im.atan2(h.re),
            re: h.re,
            im: h.im,
        }
    }
}

/// A filter discretized at a given internal rate: `x[m+1] = Ad x[m] + Bd u[m]`,
/// `y[m] = Cd x[m] + Dd u[m]` (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiscreteFilter {
    bandwidth: Bandwidth,
    discretization: Discretization,
    fs_internal_hz: f64,
    order: usize,
    ad: [[f64; MAX_ORDER]; MAX_ORDER],
    bd: [f64; MAX_ORDER],
    cd: [f64; MAX_ORDER],
    dd: f64,
    /// Steady state for a unit DC input, `(I − Ad)⁻¹ Bd`.
    x_unit: [f64; MAX_ORDER],
    #[serde(skip)]
    warnings: Vec<SimWarning>,
}

impl DiscreteFilter {
    /// Discretizes `bandwidth` at `fs_internal_hz` (= k·fs).
    ///
    /// Errors: invalid bandwidth parameters; `fs_internal_hz` not finite or ≤ 0;
    /// `Bilinear` with `fc ≥ fs_internal/2`; `MatchedFirstOrder` with a filter of
    /// order other than 1. Warns (see [`DiscreteFilter::warnings`]) when
    /// `fc ≥ fs_internal/2` for the other discretizations.
    pub fn design(
        bandwidth: &Bandwidth,
        discretization: Discretization,
        fs_internal_hz: f64,
    ) -> Result<Self, SimError> {
        bandwidth.validate()?;
        positive("fs_internal_hz", fs_internal_hz)?;
        let n = bandwidth.order();
        let mut f = DiscreteFilter {
            bandwidth: *bandwidth,
            discretization,
            fs_internal_hz,
            order: n,
            ad: [[0.0; MAX_ORDER]; MAX_ORDER],
            bd: [0.0; MAX_ORDER],
            cd: [0.0; MAX_ORDER],
            dd: 1.0,
            x_unit: [0.0; MAX_ORDER],
            warnings: Vec::new(),
        };
        let Some(fc) = bandwidth.cutoff_hz() else {
            return Ok(f);
        };
        if discretization == Discretization::Analog {
            // Applied in closed form by the simulator: no states to run.
            f.order = 0;
            return Ok(f);
        }
        let t = 1.0 / fs_internal_hz;
        let nyq = fs_internal_hz / 2.0;
        let w = 2.0 * std::f64::consts::PI * fc;
        if fc >= nyq {
            if discretization == Discretization::Bilinear {
                return Err(SimError::Incompatible {
                    param: "fc_hz",
                    reason: format!(
                        "bilinear prewarping needs fc < k·fs/2 = {nyq} Hz, got fc = {fc} Hz; raise the oversampling factor or use the Exact discretization"
                    ),
                });
            }
            f.warnings.push(SimWarning::CutoffAboveNyquist {
                fc_hz: fc,
                nyquist_hz: nyq,
            });
        }
        match discretization {
            Discretization::MatchedFirstOrder => f.discretize_matched(w, t)?,
            Discretization::Exact => f.discretize_exact(w, t),
            Discretization::Bilinear => f.discretize_bilinear(w, t)?,
            // Returned above: nothing to discretize.
            Discretization::Analog => {}
        }
        f.set_unit_dc_state()?;
        Ok(f)
    }

    /// Matched z-transform of a first-order low-pass with `ω = 2π fc`, step `t`:
    /// `a = e^{−ωt}`, `Ad = a`, `Bd = 1 − a`, `Cd = a`, `Dd = 1 − a`.
    ///
    /// # Errors
    /// [`SimError::Incompatible`] for a filter of another order.
    fn discretize_matched(&mut self, w: f64, t: f64) -> Result<(), SimError> {
        let n = self.order;
        if n != 1 {
            return Err(SimError::Incompatible {
                param: "discretization",
                reason: format!(
                    "MatchedFirstOrder applies to first-order filters only, the bandwidth has order {n}"
                ),
            });
        }
        let a = (-w * t).exp();
        self.ad[0][0] = a;
        self.bd[0] = 1.0 - a;
        self.cd[0] = a;
        self.dd = 1.0 - a;
        Ok(())
    }

    /// Zero-order-hold (exact) discretization of the analog state space at
    /// `ω = 2π fc`, step `t`: `exp([A B; 0 0]·t) = [Ad Bd; 0 I]`, `Cd = C`, `Dd = 0`.
    fn discretize_exact(&mut self, w: f64, t: f64) {
        let n = self.order;
        let (a, b, c) = analog_state_space(&self.bandwidth.sections(w), n);
        let mut m: Mat = [[0.0; MAXN]; MAXN];
        for i in 0..n {
            for j in 0..n {
                m[i][j] = a[i][j] * t;
            }
            m[i][n] = b[i] * t;
        }
        let e = expm(&m, n + 1);
        for i in 0..n {
            for j in 0..n {
                self.ad[i][j] = e[i][j];
            }
            self.bd[i] = e[i][n];
            self.cd[i] = c[i];
        }
        self.dd = 0.0;
    }

    /// Bilinear (Tustin) discretization with prewarping `ω_p = (2/t)·tan(ωt/2)`:
    /// `Ad = (I − At/2)⁻¹(I + At/2)`, `Bd = (I − At/2)⁻¹Bt`,
    /// `Cd = (I − At/2)⁻ᵀC`, `Dd = ½·C·Bd`.
    ///
    /// # Errors
    /// A singular `I − At/2`.
    fn discretize_bilinear(&mut self, w: f64, t: f64) -> Result<(), SimError> {
        let n = self.order;
        let wp = 2.0 / t * (w * t / 2.0).tan();
        let (a, b, c) = analog_state_space(&self.bandwidth.sections(wp), n);
        let mut ima = identity(n);
        let mut ipa = identity(n);
        for i in 0..n {
            for j in 0..n {
                ima[i][j] -= 0.5 * t * a[i][j];
                ipa[i][j] += 0.5 * t * a[i][j];
            }
        }
        for j in 0..n {
            let mut col = [0.0; MAXN];
            for (i, v) in col.iter_mut().enumerate().take(n) {
                *v = ipa[i][j];
            }
            let x = solve(ima, col, n).ok_or_else(singular)?;
            for i in 0..n {
                self.ad[i][j] = x[i];
            }
        }
        let mut bt = [0.0; MAXN];
        for i in 0..n {
            bt[i] = b[i] * t;
        }
        let bd = solve(ima, bt, n).ok_or_else(singular)?;
        let mut imat = [[0.0; MAXN]; MAXN];
        for i in 0..n {
            for j in 0..n {
                imat[i][j] = ima[j][i];
            }
        }
        let cd = solve(imat, c, n).ok_or_else(singular)?;
        let mut dd = 0.0;
        for i in 0..n {
            self.bd[i] = bd[i];
            self.cd[i] = cd[i];
            dd += 0.5 * c[i] * bd[i];
        }
        self.dd = dd;
        Ok(())
    }

    /// The unit-DC steady state `x_unit` from `(I − Ad) x = Bd`.
    ///
    /// # Errors
    /// A singular `I − Ad`.
    fn set_unit_dc_state(&mut self) -> Result<(), SimError> {
        let n = self.order;
        let mut ima = identity(n);
        let mut rhs = [0.0; MAXN];
        for i in 0..n {
            for j in 0..n {
                ima[i][j] -= self.ad[i][j];
            }
            rhs[i] = self.bd[i];
        }
        let xu = solve(ima, rhs, n).ok_or_else(singular)?;
        self.x_unit[..n].copy_from_slice(&xu[..n]);
        Ok(())
    }

    /// The analog bandwidth this filter discretizes.
    pub fn bandwidth(&self) -> &Bandwidth {
        &self.bandwidth
    }

    /// The discretization method.
    pub fn discretization(&self) -> Discretization {
        self.discretization
    }

    /// Internal rate `k·fs` (Hz).
    pub fn fs_internal_hz(&self) -> f64 {
        self.fs_internal_hz
    }

    /// Number of states of the recursion (0 for [`Discretization::Analog`], whose
    /// response is applied in closed form).
    pub fn order(&self) -> usize {
        self.order
    }

    /// Warnings raised by the design (cut-off above the internal Nyquist rate).
    pub fn warnings(&self) -> &[SimWarning] {
        &self.warnings
    }

    /// The realisation `(Ad, Bd, Cd, Dd)` as row-major vectors of size `order`.
    pub fn state_space(&self) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>, f64) {
        let n = self.order;
        (
            (0..n).map(|i| self.ad[i][..n].to_vec()).collect(),
            self.bd[..n].to_vec(),
            self.cd[..n].to_vec(),
            self.dd,
        )
    }

    /// Discrete response `H(e^{j2πf/fs_internal})` of the recursion — the exact
    /// steady-state gain and phase of the simulated (and decimated) output
    /// relative to the input sampled on the internal grid. For
    /// [`Discretization::Analog`] the analog response `H(j2πf)`, which is then
    /// the record's.
    pub fn response(&self, freq_hz: f64) -> FrequencyResponse {
        if self.discretization == Discretization::Analog {
            return self.analog_response(freq_hz);
        }
        let n = self.order;
        if n == 0 {
            return FrequencyResponse::from_c64(C64::ONE);
        }
        let z = C64::cis(2.0 * std::f64::consts::PI * freq_hz / self.fs_internal_hz);
        let mut m = [[C64::ZERO; MAXN]; MAXN];
        let mut b = [C64::ZERO; MAXN];
        for i in 0..n {
            for j in 0..n {
                m[i][j] = C64::new(-self.ad[i][j], 0.0);
            }
            m[i][i] = m[i][i].add(z);
            b[i] = C64::new(self.bd[i], 0.0);
        }
        let h = match solve_c(m, b, n) {
            Some(v) => (0..n).fold(C64::new(self.dd, 0.0), |acc, i| {
                acc.add(v[i].scale(self.cd[i]))
            }),
            // z is a pole on the unit circle: only possible for marginally stable
            // filters, which the validated bandwidths exclude.
            None => C64::new(f64::INFINITY, 0.0),
        };
        FrequencyResponse::from_c64(h)
    }

    /// Analog response `H(j2πf)` of the prototype (not prewarped).
    pub fn analog_response(&self, freq_hz: f64) -> FrequencyResponse {
        self.bandwidth.analog_response(freq_hz)
    }

    /// DC gain `H(1) = Cd (I − Ad)⁻¹ Bd + Dd` (1 up to rounding for every filter).
    pub fn dc_gain(&self) -> f64 {
        let n = self.order;
        self.dd + (0..n).map(|i| self.cd[i] * self.x_unit[i]).sum::<f64>()
    }

    /// A fresh runner in state `init` for an input whose DC level is `dc`.
    pub fn runner(&self, init: InitialState, dc: f64) -> FilterRunner {
        let mut r = match self.order {
            0 => FilterRunner::Pass(Pass),
            1 => FilterRunner::S1(Ss::from_filter(self)),
            2 => FilterRunner::S2(Ss::from_filter(self)),
            3 => FilterRunner::S3(Ss::from_filter(self)),
            4 => FilterRunner::S4(Ss::from_filter(self)),
            5 => FilterRunner::S5(Ss::from_filter(self)),
            6 => FilterRunner::S6(Ss::from_filter(self)),
            7 => FilterRunner::S7(Ss::from_filter(self)),
            _ => FilterRunner::S8(Ss::from_filter(self)),
        };
        if init == InitialState::SteadyState {
            r.set_steady(self, dc);
        }
        r
    }

    /// Filters a whole slice (stage function for tests and offline use).
    pub fn filter_slice(&self, input: &[f64], init: InitialState, dc: f64) -> Vec<f64> {
        let mut r = self.runner(init, dc);
        input.iter().map(|&u| r.step(u)).collect()
    }

    pub(crate) fn x_unit(&self) -> &[f64; MAX_ORDER] {
        &self.x_unit
    }
}

fn singular() -> SimError {
    SimError::Incompatible {
        param: "bandwidth",
        reason: "the discretized filter is numerically singular (cut-off far outside the internal sample rate); adjust fc or the oversampling factor".into(),
    }
}

/// Analog cascade `(A, B, C)` (module docs).
fn analog_state_space(secs: &[Section], n: usize) -> (Mat, [f64; MAXN], [f64; MAXN]) {
    let mut a: Mat = [[0.0; MAXN]; MAXN];
    let mut b = [0.0; MAXN];
    let mut c = [0.0; MAXN];
    let mut prev: Option<usize> = None;
    let mut idx = 0;
    for sec in secs {
        match *sec {
            Section::First(w) => {
                a[idx][idx] = -w;
                match prev {
                    None => b[idx] = w,
                    Some(p) => a[idx][p] += w,
                }
                prev = Some(idx);
                idx += 1;
            }
            Section::Second(w, z) => {
                a[idx][idx + 1] = w;
                a[idx + 1][idx] = -w;
                a[idx + 1][idx + 1] = -2.0 * z * w;
                match prev {
                    None => b[idx + 1] = w,
                    Some(p) => a[idx + 1][p] += w,
                }
                prev = Some(idx);
                idx += 2;
            }
        }
    }
    debug_assert_eq!(idx, n);
    if let Some(p) = prev {
        c[p] = 1.0;
    }
    (a, b, c)
}

/// One filter step; implemented by the monomorphized runners.
pub(crate) trait Step {
    fn step(&mut self, u: f64) -> f64;
}

/// Pass-through (no filter).
#[derive(Debug, Clone, Copy)]
pub struct Pass;

impl Step for Pass {
    #[inline(always)]
    fn step(&mut self, u: f64) -> f64 {
        u
    }
}

/// State-space runner of fixed order `N` (monomorphized inner loop).
#[derive(Debug, Clone, Copy)]
pub struct Ss<const N: usize> {
    a: [[f64; N]; N],
    b: [f64; N],
    c: [f64; N],
    d: f64,
    x: [f64; N],
}

impl<const N: usize> Ss<N> {
    fn from_filter(f: &DiscreteFilter) -> Self {
        let mut s = Ss {
            a: [[0.0; N]; N],
            b: [0.0; N],
            c: [0.0; N],
            d: f.dd,
            x: [0.0; N],
        };
        for i in 0..N {
            s.a[i].copy_from_slice(&f.ad[i][..N]);
            s.b[i] = f.bd[i];
            s.c[i] = f.cd[i];
        }
        s
    }

    fn set_x(&mut self, x_unit: &[f64; MAX_ORDER], dc: f64) {
        for i in 0..N {
            self.x[i] = x_unit[i] * dc;
        }
    }
}

impl<const N: usize> Step for Ss<N> {
    #[inline(always)]
    fn step(&mut self, u: f64) -> f64 {
        let mut y = self.d * u;
        for i in 0..N {
            y += self.c[i] * self.x[i];
        }
        let mut xn = [0.0; N];
        for (i, xi) in xn.iter_mut().enumerate() {
            let mut s = self.b[i] * u;
            for j in 0..N {
                s += self.a[i][j] * self.x[j];
            }
            *xi = s;
        }
        self.x = xn;
        y
    }
}

/// One filter step of `L` records in lock-step: the same coefficients, one
/// state per record (lane). Implemented by [`Pass`] and [`SsLanes`].
pub(crate) trait LaneStep<const L: usize> {
    fn step_lanes(&mut self, u: &[f64; L]) -> [f64; L];
}

impl<const L: usize> LaneStep<L> for Pass {
    #[inline(always)]
    fn step_lanes(&mut self, u: &[f64; L]) -> [f64; L] {
        *u
    }
}

/// `L` state-space runners of order `N` with the same coefficients, the
/// states in structure-of-arrays form (`x[i][r]`: state `i` of lane `r`).
///
/// `LaneStep::step_lanes` does, per lane, exactly the operations of
/// `Ss::step` in the same order (`y = d·u`, then `y += c_i x_i` for
/// `i = 0, 1, …`; `x'_i = b_i u`, then `x'_i += a_ij x_j` for `j = 0, 1, …`),
/// so every lane is bit for bit the single runner; only the loops are
/// turned inside out, the lane loop innermost, so the `L` independent
/// recursions are vector operations and their latencies overlap.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SsLanes<const N: usize, const L: usize> {
    a: [[f64; N]; N],
    b: [f64; N],
    c: [f64; N],
    d: f64,
    x: [[f64; L]; N],
}

impl<const N: usize, const L: usize> SsLanes<N, L> {
    /// The lanes of `runner(init, dcs[r])` for `r < L` (see
    /// [`DiscreteFilter::runner`]).
    pub(crate) fn new(f: &DiscreteFilter, init: InitialState, dcs: &[f64; L]) -> Self {
        let s = Ss::<N>::from_filter(f);
        let mut x = [[0.0; L]; N];
        for (r, &dc) in dcs.iter().enumerate() {
            let mut sr = s;
            if init == InitialState::SteadyState {
                sr.set_x(f.x_unit(), dc);
            }
            for i in 0..N {
                x[i][r] = sr.x[i];
            }
        }
        SsLanes {
            a: s.a,
            b: s.b,
            c: s.c,
            d: s.d,
            x,
        }
    }
}

impl<const N: usize, const L: usize> LaneStep<L> for SsLanes<N, L> {
    #[inline(always)]
    fn step_lanes(&mut self, u: &[f64; L]) -> [f64; L] {
        let mut y = [0.0; L];
        for r in 0..L {
            y[r] = self.d * u[r];
        }
        for i in 0..N {
            for r in 0..L {
                y[r] += self.c[i] * self.x[i][r];
            }
        }
        let mut xn = [[0.0; L]; N];
        for (i, xi) in xn.iter_mut().enumerate() {
            for r in 0..L {
                xi[r] = self.b[i] * u[r];
            }
            for j in 0..N {
                for r in 0..L {
                    xi[r] += self.a[i][j] * self.x[j][r];
                }
            }
        }
        self.x = xn;
        y
    }
}

/// A running filter (state + coefficients), created by [`DiscreteFilter::runner`].
#[derive(Debug, Clone)]
#[allow(missing_docs)]
pub enum FilterRunner {
    Pass(Pass),
    S1(Ss<1>),
    S2(Ss<2>),
    S3(Ss<3>),
    S4(Ss<4>),
    S5(Ss<5>),
    S6(Ss<6>),
    S7(Ss<7>),
    S8(Ss<8>),
}

impl FilterRunner {
    /// Advances one internal step with input `u`, returning the output.
    pub fn step(&mut self, u: f64) -> f64 {
        match self {
            FilterRunner::Pass(p) => p.step(u),
            FilterRunner::S1(s) => s.step(u),
            FilterRunner::S2(s) => s.step(u),
            FilterRunner::S3(s) => s.step(u),
            FilterRunner::S4(s) => s.step(u),
            FilterRunner::S5(s) => s.step(u),
            FilterRunner::S6(s) => s.step(u),
            FilterRunner::S7(s) => s.step(u),
            FilterRunner::S8(s) => s.step(u),
        }
    }

    /// Puts the state at the steady state of a constant input `dc`.
    pub fn set_steady(&mut self, f: &DiscreteFilter, dc: f64) {
        let xu = f.x_unit();
        match self {
            FilterRunner::Pass(_) => {}
            FilterRunner::S1(s) => s.set_x(xu, dc),
            FilterRunner::S2(s) => s.set_x(xu, dc),
            FilterRunner::S3(s) => s.set_x(xu, dc),
            FilterRunner::S4(s) => s.set_x(xu, dc),
            FilterRunner::S5(s) => s.set_x(xu, dc),
            FilterRunner::S6(s) => s.set_x(xu, dc),
            FilterRunner::S7(s) => s.set_x(xu, dc),
            FilterRunner::S8(s) => s.set_x(xu, dc),
        }
    }
}

/// Checks a frequency argument (used by the public response helpers).
pub(crate) fn check_freq(freq_hz: f64) -> Result<f64, SimError> {
    finite("freq_hz", freq_hz)
}
