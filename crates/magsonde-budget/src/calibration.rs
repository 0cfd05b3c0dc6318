//! The magsonde calibration as a measurement model: the outputs of an
//! inclined-sensor calibration (ARL-MR-524 Eq 4/5, `magsonde_est::calib`)
//! as functions of every input a calibration laboratory's budget lists.
//!
//! # Model
//!
//! For records i with angle setting θm,i + δθᵢ, average Aᵢ + δaᵢ and
//! amplitude Bᵢ + δbᵢ, the two lines are refitted by ordinary least squares
//! on the records the outlier policy kept (K_A, K_B):
//!
//! ```text
//! average line    Aᵢ = c_a + s_a cos θᵢ              i ∈ K_A
//! amplitude line  Bᵢ = c_b + s_b |sin θᵢ|            i ∈ K_B
//! through origin  q  = Σ Bᵢ |sin θᵢ| / Σ sin² θᵢ     i ∈ K_B   (the joint fit's q·|M|)
//!
//! b       = c_a + δ_A,b
//! Sf_avg  = (s_a + δ_A,sa) / (|M| cos θ₂)
//! Sf_amp  = (s_b + δ_A,sb) / (|M| sin θ₂)
//! θ₂,fit  = atan2(q, s_a) + δ_A,θ                     (the joint (b, Sf, θ₂) fit)
//! R       = (s_b + δ_A,sb) |cos θ₂| / (|s_a + δ_A,sa| sin θ₂)
//! Y       = Y · Πⱼ (1 + δ_rel,j) + Σⱼ δ_add,j         (user contributions to Y)
//! ```
//!
//! The joint fit's blocks do not share a parameter (b and p = s_a/|M| come
//! from the averages, q from the amplitudes), so its estimates are these
//! separate fits whatever its weights; θ₂,fit does not depend on |M|.
//!
//! | input | symbol | distribution | sensitivity (analytic) |
//! |---|---|---|---|
//! | field magnitude | \|M\| | declared | ∂Sf/∂\|M\| = −Sf/\|M\| |
//! | nominal mount angle | θ₂ | declared | ∂Sf_avg/∂θ₂ = Sf_avg tan θ₂, ∂Sf_amp/∂θ₂ = −Sf_amp cot θ₂, ∂R/∂θ₂ = −R/(sin θ₂ cos θ₂) (per radian) |
//! | angle setting of record i | δθᵢ | declared, one per record | through the refit: ∂s/∂xᵢ = ((yᵢ − ȳ) − 2s(xᵢ − x̄))/Sxx, ∂c/∂xᵢ = −x̄ ∂s/∂xᵢ − s/n, ∂q/∂xᵢ = (yᵢ − 2q xᵢ)/Σx², with ∂cos θᵢ/∂θᵢ = −sin θᵢ, ∂\|sin θᵢ\|/∂θᵢ = sgn(sin θᵢ) cos θᵢ |
//! | ADC resolution | δaᵢ, δbᵢ | rectangular ± q/2 on each reading | ∂s/∂yᵢ = (xᵢ − x̄)/Sxx, ∂c/∂yᵢ = 1/n − x̄(xᵢ − x̄)/Sxx, ∂q/∂yᵢ = xᵢ/Σx² |
//! | Type A of the fits | δ_A | Student t, ν = n − p | 1 on the fitted quantity, then the chain above |
//! | user contributions | δ_add, δ_rel | declared | 1, or Y for a relative one |
//!
//! A record's regressor |sin θᵢ| has a kink at θᵢ = 0° or 180°: its
//! sensitivity there is 0 (as a central difference also gives), and the
//! first-order GUM misses the angle errors of those records, which the
//! Monte Carlo method does not.
//!
//! The Type A inputs follow JCGM 101 §6.4.9: each fitted quantity's
//! standard error is the scale of a t distribution with the fit's residual
//! degrees of freedom. They are independent of one another here; each output
//! depends on one of them only.

use magsonde_est::calib::{CalLine, CalRecord, Calibration, JointMountFit, SensorGeometry};
use magsonde_est::response::first_order_gain_at;
use serde::Serialize;

use crate::error::BudgetError;
use crate::gum::{Model, Output};
use crate::input::{Correlation, Distribution, Input};

/// The outputs of the calibration model, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputId {
    /// Bias b.
    Bias,
    /// Sf_avg.
    SfAvg,
    /// Sf_amp.
    SfAmp,
    /// θ₂ of the joint fit (degrees).
    Mount,
    /// R = Sf_amp/|Sf_avg|.
    Ratio,
    /// Sf_amp corrected to the operating spin rate (with `[rolloff]` only).
    SfAmpOperating,
}

impl OutputId {
    /// The outputs every calibration model has, in order; with `[rolloff]`,
    /// [`OutputId::SfAmpOperating`] follows.
    pub const ALL: [OutputId; 5] = [
        OutputId::Bias,
        OutputId::SfAvg,
        OutputId::SfAmp,
        OutputId::Mount,
        OutputId::Ratio,
    ];

    /// Every output a model can have.
    pub const WITH_ROLLOFF: [OutputId; 6] = [
        OutputId::Bias,
        OutputId::SfAvg,
        OutputId::SfAmp,
        OutputId::Mount,
        OutputId::Ratio,
        OutputId::SfAmpOperating,
    ];

    /// The key in budget files and JSON.
    pub fn key(self) -> &'static str {
        match self {
            OutputId::Bias => "bias",
            OutputId::SfAvg => "sf_avg",
            OutputId::SfAmp => "sf_amp",
            OutputId::Mount => "mount",
            OutputId::Ratio => "ratio",
            OutputId::SfAmpOperating => "sf_amp_operating",
        }
    }

    /// The output for a key.
    pub fn from_key(key: &str) -> Option<Self> {
        Self::WITH_ROLLOFF.into_iter().find(|o| o.key() == key)
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// A declared uncertainty: standard uncertainty, distribution, degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spec {
    /// Standard uncertainty (≥ 0).
    pub u: f64,
    /// The distribution.
    pub distribution: Distribution,
    /// Degrees of freedom (`None`: infinite).
    pub dof: Option<f64>,
}

/// How a user contribution enters its output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContributionKind {
    /// Y + δ, δ in the output's unit.
    Additive,
    /// Y (1 + δ), δ relative.
    Relative,
}

/// A named contribution to one output (temperature coefficient × range,
/// spin-rate error, field direction, …).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Contribution {
    /// Its name in the budget table.
    pub name: String,
    /// The output it enters.
    pub output: OutputId,
    /// Additive or relative.
    pub kind: ContributionKind,
    /// Its uncertainty (value 0).
    pub spec: Spec,
}

/// The declared uncertainties of a calibration's inputs.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct BudgetSpec {
    /// u(|M|) (field units); `None`: not declared (u = 0).
    pub field: Option<Spec>,
    /// u(θ₂) (degrees).
    pub mount: Option<Spec>,
    /// u(θm) of each record's angle setting (degrees).
    pub angle_setting: Option<Spec>,
    /// The ADC resolution q (output units): each reading ± q/2, rectangular.
    pub resolution: Option<f64>,
    /// Named user contributions.
    pub contributions: Vec<Contribution>,
    /// Correlations between declared inputs, by input name.
    pub correlations: Vec<(String, String, f64)>,
    /// The first-order roll-off correction of Sf_amp to an operating spin rate.
    pub rolloff: Option<Rolloff>,
}

/// A first-order roll-off correction (ARL-MR-524's amplitude line at the
/// calibration's spin rate, moved to the rate the sensor will fly at):
///
/// ```text
/// Sf_amp,op = Sf_amp · |H(f_op)| / |H(f_cal)|,   |H(f)| = 1/√(1 + (f/fc)²)
/// ∂ ln Sf_amp,op / ∂fc = (f_op² |H(f_op)|² − f_cal² |H(f_cal)|²) / fc³
/// ```
///
/// with fc (and its uncertainty) from a frequency experiment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rolloff {
    /// Spin rate of the calibration records f_cal (Hz).
    pub calibration_hz: f64,
    /// Operating spin rate f_op (Hz).
    pub operating_hz: f64,
    /// The cutoff fc (Hz).
    pub cutoff_hz: f64,
    /// fc's uncertainty.
    pub cutoff: Spec,
}

/// Input names of the fixed inputs.
pub const FIELD: &str = "field magnitude |M|";
/// The nominal mount angle's name.
pub const MOUNT: &str = "nominal mount angle θ2";
/// The angle settings' group.
pub const ANGLE_GROUP: &str = "angle setting θm (each record)";
/// The roll-off cutoff's name.
pub const CUTOFF: &str = "roll-off cutoff fc";
/// The resolution groups.
pub const RES_AVG_GROUP: &str = "ADC resolution (averages)";
/// The amplitudes' resolution group.
pub const RES_AMP_GROUP: &str = "ADC resolution (amplitudes)";

/// The calibration model (see the module docs).
#[derive(Debug, Clone)]
pub struct CalibrationModel {
    angles: Vec<f64>,
    averages: Vec<f64>,
    amplitudes: Vec<f64>,
    kept_avg: Vec<usize>,
    kept_amp: Vec<usize>,
    contributions: Vec<(OutputId, ContributionKind)>,
    rolloff: Option<Rolloff>,
    inputs: Vec<Input>,
    outputs: Vec<Output>,
    correlations: Vec<Correlation>,
}

/// A least-squares line y = c + s x on the kept points.
struct Line {
    s: f64,
    c: f64,
    xbar: f64,
    ybar: f64,
    sxx: f64,
    n: f64,
}

fn line(x: &[f64], y: &[f64], kept: &[usize]) -> Result<Line, String> {
    let n = kept.len() as f64;
    let xbar = kept.iter().map(|&i| x[i]).sum::<f64>() / n;
    let ybar = kept.iter().map(|&i| y[i]).sum::<f64>() / n;
    let sxx: f64 = kept.iter().map(|&i| (x[i] - xbar).powi(2)).sum();
    let sxy: f64 = kept.iter().map(|&i| (x[i] - xbar) * (y[i] - ybar)).sum();
    if sxx.is_nan() || sxx <= 0.0 {
        return Err("a line's regressor does not vary".into());
    }
    let s = sxy / sxx;
    Ok(Line {
        s,
        c: ybar - s * xbar,
        xbar,
        ybar,
        sxx,
        n,
    })
}

/// The refitted quantities at one input vector.
struct Core {
    xa: Vec<f64>,
    ya: Vec<f64>,
    xb: Vec<f64>,
    yb: Vec<f64>,
    rad: Vec<f64>,
    a: Line,
    b: Line,
    q: f64,
    sxx0: f64,
    /// b, Sf_avg, Sf_amp, θ₂ (deg), R before the user contributions.
    y: [f64; 5],
}

/// The fixed inputs' indices for n records.
struct Layout {
    n: usize,
}

impl Layout {
    const FIELD: usize = 0;
    const MOUNT: usize = 1;
    fn angle(&self, i: usize) -> usize {
        2 + i
    }
    fn res_avg(&self, i: usize) -> usize {
        2 + self.n + i
    }
    fn res_amp(&self, i: usize) -> usize {
        2 + 2 * self.n + i
    }
    fn type_a(&self, k: usize) -> usize {
        2 + 3 * self.n + k
    }
    fn contribution(&self, j: usize) -> usize {
        6 + 3 * self.n + j
    }
}

const DEG: f64 = 180.0 / std::f64::consts::PI;

impl CalibrationModel {
    /// The model of an inclined-sensor calibration `cal` of `records` with the
    /// declared uncertainties `spec`.
    ///
    /// # Errors
    /// [`BudgetError::InvalidConfig`] for an orthogonal sensor, a calibration
    /// without the joint fit, a robust outlier policy (its weights are not
    /// 0 or 1, so a refit by least squares is not the same estimator), or a
    /// correlation naming an unknown input.
    pub fn new(
        records: &[CalRecord],
        cal: &Calibration,
        spec: &BudgetSpec,
    ) -> Result<Self, BudgetError> {
        let (mount_deg, avg, joint) = covered(cal)?;
        let amp = &cal.amplitude_line;
        let mut inputs = fixed_inputs(records.len(), cal.config.field, mount_deg, spec);
        for (name, unit, e) in [
            ("Type A: bias (average-line fit)", "out", &avg.intercept),
            ("Type A: average slope s_avg", "out", &avg.slope),
            ("Type A: amplitude slope s_amp", "out", &amp.slope),
            ("Type A: joint-fit θ2", "deg", &joint.mount_deg),
        ] {
            inputs.push(Input::type_a(name, unit, 0.0, e.std_error, e.df));
        }
        let mut contributions = Vec::new();
        for c in &spec.contributions {
            let unit = match c.kind {
                ContributionKind::Additive => output_unit(c.output),
                ContributionKind::Relative => "1",
            };
            inputs.push(spec_input(&c.name, unit, 0.0, Some(c.spec)));
            contributions.push((c.output, c.kind));
        }
        if let Some(r) = &spec.rolloff {
            inputs.push(spec_input(CUTOFF, "Hz", r.cutoff_hz, Some(r.cutoff)));
        }
        let correlations = resolve_correlations(&inputs, &spec.correlations)?;
        Ok(CalibrationModel {
            angles: records.iter().map(|r| r.angle_deg).collect(),
            averages: records.iter().map(|r| r.average).collect(),
            amplitudes: records.iter().map(|r| r.amplitude).collect(),
            kept_avg: avg.kept.clone(),
            kept_amp: amp.kept.clone(),
            contributions,
            rolloff: spec.rolloff,
            inputs,
            outputs: outputs(spec.rolloff.is_some()),
            correlations,
        })
    }

    fn core(&self, x: &[f64]) -> Result<Core, String> {
        let lay = Layout {
            n: self.angles.len(),
        };
        let (field, mount) = (x[Layout::FIELD], x[Layout::MOUNT].to_radians());
        let rad: Vec<f64> = (0..lay.n)
            .map(|i| (self.angles[i] + x[lay.angle(i)]).to_radians())
            .collect();
        let xa: Vec<f64> = rad.iter().map(|t| t.cos()).collect();
        let xb: Vec<f64> = rad.iter().map(|t| t.sin().abs()).collect();
        let ya: Vec<f64> = (0..lay.n)
            .map(|i| self.averages[i] + x[lay.res_avg(i)])
            .collect();
        let yb: Vec<f64> = (0..lay.n)
            .map(|i| self.amplitudes[i] + x[lay.res_amp(i)])
            .collect();
        let a = line(&xa, &ya, &self.kept_avg)?;
        let b = line(&xb, &yb, &self.kept_amp)?;
        let sxx0: f64 = self.kept_amp.iter().map(|&i| xb[i] * xb[i]).sum();
        let q = self.kept_amp.iter().map(|&i| xb[i] * yb[i]).sum::<f64>() / sxx0;
        let sa = a.s + x[lay.type_a(1)];
        let sb = b.s + x[lay.type_a(2)];
        if sa == 0.0 || field <= 0.0 {
            return Err("the average slope or the field is zero".into());
        }
        let y = [
            a.c + x[lay.type_a(0)],
            sa / (field * mount.cos()),
            sb / (field * mount.sin()),
            q.atan2(a.s) * DEG + x[lay.type_a(3)],
            sb * mount.cos().abs() / (sa.abs() * mount.sin()),
        ];
        Ok(Core {
            xa,
            ya,
            xb,
            yb,
            rad,
            a,
            b,
            q,
            sxx0,
            y,
        })
    }

    /// Fill the user contributions' sensitivities of output k (value `y`
    /// with its relative contributions applied) into `row`.
    fn contribution_sensitivities(&self, x: &[f64], k: OutputId, y: f64, row: &mut [f64]) {
        let lay = Layout {
            n: self.angles.len(),
        };
        for (j, (out, kind)) in self.contributions.iter().enumerate() {
            if *out != k {
                continue;
            }
            let idx = lay.contribution(j);
            row[idx] = match kind {
                ContributionKind::Additive => 1.0,
                ContributionKind::Relative => y / (1.0 + x[idx]),
            };
        }
    }

    /// The sensitivities of Sf_amp,op = Sf_amp · ratio(fc) · Π(1 + δ) + Σ δ.
    fn operating_row(
        &self,
        r: &Rolloff,
        x: &[f64],
        sf_amp_row: &[f64],
    ) -> Result<Vec<f64>, String> {
        let fc_idx = x.len() - 1;
        let (ratio, dln) = rolloff_ratio(r, x[fc_idx])?;
        let sf_amp = self.evaluate(x)?[OutputId::SfAmp.index()];
        let (f, _) = self.user_terms(x, OutputId::SfAmpOperating);
        let mut row: Vec<f64> = sf_amp_row.iter().map(|c| c * ratio * f).collect();
        row[fc_idx] = sf_amp * ratio * f * dln;
        self.contribution_sensitivities(x, OutputId::SfAmpOperating, sf_amp * ratio * f, &mut row);
        Ok(row)
    }

    /// The user contributions' factor Π(1 + δ) and sum Σ δ for output k.
    fn user_terms(&self, x: &[f64], k: OutputId) -> (f64, f64) {
        let lay = Layout {
            n: self.angles.len(),
        };
        let mut factor = 1.0;
        let mut sum = 0.0;
        for (j, (out, kind)) in self.contributions.iter().enumerate() {
            if *out == k {
                match kind {
                    ContributionKind::Additive => sum += x[lay.contribution(j)],
                    ContributionKind::Relative => factor *= 1.0 + x[lay.contribution(j)],
                }
            }
        }
        (factor, sum)
    }
}

/// The mount angle, average line and joint fit of a calibration the model covers.
fn covered(cal: &Calibration) -> Result<(f64, &CalLine, &JointMountFit), BudgetError> {
    let cfg_err = |m: &str| BudgetError::InvalidConfig(m.to_owned());
    let SensorGeometry::Inclined { mount_deg } = cal.config.geometry else {
        return Err(BudgetError::NotInclined);
    };
    let (Some(avg), Some(joint), Some(_)) = (&cal.average_line, &cal.joint_mount, &cal.sf_average)
    else {
        return Err(cfg_err(
            "the calibration has no joint (b, Sf, θ2) fit; an uncertainty budget needs it",
        ));
    };
    for l in [avg, &cal.amplitude_line] {
        if l.outcome.weights.iter().any(|w| *w != 0.0 && *w != 1.0) {
            return Err(cfg_err(
                "an uncertainty budget refits the lines by least squares: use the outlier \
                 policy none, manual or bonferroni (a robust policy downweights records)",
            ));
        }
    }
    Ok((mount_deg, avg, joint))
}

/// A Type B input from a declared spec (u = 0 when not declared).
fn spec_input(name: &str, unit: &str, value: f64, s: Option<Spec>) -> Input {
    let s = s.unwrap_or(Spec {
        u: 0.0,
        distribution: Distribution::Normal,
        dof: None,
    });
    let mut i = Input::type_b(name, unit, value, s.u, s.distribution);
    i.dof = s.dof;
    i
}

/// |M|, θ₂, then each record's angle setting and the resolution of its two readings.
fn fixed_inputs(n: usize, field: f64, mount_deg: f64, spec: &BudgetSpec) -> Vec<Input> {
    let mut inputs = vec![
        spec_input(FIELD, "field", field, spec.field),
        spec_input(MOUNT, "deg", mount_deg, spec.mount),
    ];
    for i in 0..n {
        let name = format!("angle setting of record {}", i + 1);
        inputs.push(spec_input(&name, "deg", 0.0, spec.angle_setting).in_group(ANGLE_GROUP));
    }
    let res = spec.resolution.map(|q| Spec {
        u: q / 2.0 / 3f64.sqrt(),
        distribution: Distribution::Rectangular,
        dof: None,
    });
    for (group, what) in [(RES_AVG_GROUP, "average"), (RES_AMP_GROUP, "amplitude")] {
        for i in 0..n {
            let name = format!("resolution of the {what} of record {}", i + 1);
            inputs.push(spec_input(&name, "out", 0.0, res).in_group(group));
        }
    }
    inputs
}

/// The declared correlations by index; `field` and `mount_angle` name |M| and θ₂.
fn resolve_correlations(
    inputs: &[Input],
    declared: &[(String, String, f64)],
) -> Result<Vec<Correlation>, BudgetError> {
    let find = |name: &str| {
        let name = match name {
            "field" => FIELD,
            "mount_angle" => MOUNT,
            n => n,
        };
        inputs.iter().position(|i| i.name == name).ok_or_else(|| {
            BudgetError::Correlation(format!(
                "`{name}` is not an input; expected field, mount_angle or a contribution's name"
            ))
        })
    };
    declared
        .iter()
        .map(|(a, b, r)| {
            Ok(Correlation {
                i: find(a)?,
                j: find(b)?,
                r: *r,
            })
        })
        .collect()
}

/// |H(f_op)|/|H(f_cal)| and its d ln/dfc for the cutoff `fc` (first order).
fn rolloff_ratio(r: &Rolloff, fc: f64) -> Result<(f64, f64), String> {
    if fc.is_nan() || fc <= 0.0 {
        return Err(format!("the roll-off cutoff is {fc} Hz; expected > 0"));
    }
    let (g_op, g_cal) = (
        first_order_gain_at(r.operating_hz, fc),
        first_order_gain_at(r.calibration_hz, fc),
    );
    let dln = (r.operating_hz.powi(2) * g_op * g_op - r.calibration_hz.powi(2) * g_cal * g_cal)
        / fc.powi(3);
    Ok((g_op / g_cal, dln))
}

fn output_unit(o: OutputId) -> &'static str {
    match o {
        OutputId::Bias => "out",
        OutputId::SfAvg | OutputId::SfAmp | OutputId::SfAmpOperating => "out/field",
        OutputId::Mount => "deg",
        OutputId::Ratio => "1",
    }
}

fn outputs(rolloff: bool) -> Vec<Output> {
    let names = [
        "b",
        "Sf_avg",
        "Sf_amp",
        "θ2 (joint fit)",
        "R",
        "Sf_amp at f_op",
    ];
    let n = if rolloff { 6 } else { 5 };
    OutputId::WITH_ROLLOFF[..n]
        .iter()
        .zip(names)
        .map(|(o, s)| Output {
            name: o.key().to_owned(),
            symbol: s.to_owned(),
            unit: output_unit(*o).to_owned(),
        })
        .collect()
}

impl Model for CalibrationModel {
    fn inputs(&self) -> &[Input] {
        &self.inputs
    }

    fn outputs(&self) -> &[Output] {
        &self.outputs
    }

    fn correlations(&self) -> &[Correlation] {
        &self.correlations
    }

    fn evaluate(&self, x: &[f64]) -> Result<Vec<f64>, String> {
        let core = self.core(x)?;
        let mut y: Vec<f64> = OutputId::ALL
            .iter()
            .map(|&k| {
                let (f, s) = self.user_terms(x, k);
                core.y[k.index()] * f + s
            })
            .collect();
        if let Some(r) = &self.rolloff {
            let (ratio, _) = rolloff_ratio(r, x[x.len() - 1])?;
            let (f, s) = self.user_terms(x, OutputId::SfAmpOperating);
            y.push(y[OutputId::SfAmp.index()] * ratio * f + s);
        }
        Ok(y)
    }

    fn sensitivities(&self, x: &[f64]) -> Result<Vec<Vec<f64>>, String> {
        let core = self.core(x)?;
        let mut rows = core_gradients(self, &core, x);
        for k in OutputId::ALL {
            let (f, _) = self.user_terms(x, k);
            let row = &mut rows[k.index()];
            row.iter_mut().for_each(|c| *c *= f);
            self.contribution_sensitivities(x, k, core.y[k.index()] * f, row);
        }
        if let Some(r) = &self.rolloff {
            rows.push(self.operating_row(r, x, &rows[OutputId::SfAmp.index()])?);
        }
        Ok(rows)
    }
}

/// ∂(s, c)/∂x and ∂(s, c)/∂y of a least-squares line at point i (0 if not kept).
fn line_grads(l: &Line, x: &[f64], y: &[f64], kept: &[usize], i: usize) -> [f64; 4] {
    if !kept.contains(&i) {
        return [0.0; 4];
    }
    let dx = x[i] - l.xbar;
    let ds_dx = ((y[i] - l.ybar) - 2.0 * l.s * dx) / l.sxx;
    let dc_dx = -l.xbar * ds_dx - l.s / l.n;
    let ds_dy = dx / l.sxx;
    let dc_dy = 1.0 / l.n - l.xbar * dx / l.sxx;
    [ds_dx, dc_dx, ds_dy, dc_dy]
}

/// The analytic gradients of the five outputs before the user contributions.
fn core_gradients(m: &CalibrationModel, core: &Core, x: &[f64]) -> Vec<Vec<f64>> {
    let lay = Layout { n: m.angles.len() };
    let mut g = vec![vec![0.0; x.len()]; 5];
    let (field, mount) = (x[Layout::FIELD], x[Layout::MOUNT].to_radians());
    let (sa, sb) = (core.a.s + x[lay.type_a(1)], core.b.s + x[lay.type_a(2)]);
    let [_, sf_avg, sf_amp, _, r] = core.y;
    let (ca, cb) = (1.0 / (field * mount.cos()), 1.0 / (field * mount.sin()));
    // θ₂ (deg) = atan2(q, s_a): its partials in q and s_a.
    let d2 = core.a.s * core.a.s + core.q * core.q;
    let (dth_dq, dth_dsa) = (core.a.s / d2 * DEG, -core.q / d2 * DEG);
    let (dr_dsa, dr_dsb) = (-r / sa, r / sb);
    g[1][Layout::FIELD] = -sf_avg / field;
    g[2][Layout::FIELD] = -sf_amp / field;
    g[1][Layout::MOUNT] = sf_avg * mount.tan() / DEG;
    g[2][Layout::MOUNT] = -sf_amp / mount.tan() / DEG;
    g[4][Layout::MOUNT] = -r / (mount.sin() * mount.cos()) / DEG;
    for i in 0..lay.n {
        let [dsa_dx, dca_dx, dsa_dy, dca_dy] =
            line_grads(&core.a, &core.xa, &core.ya, &m.kept_avg, i);
        let [dsb_dx, _, dsb_dy, _] = line_grads(&core.b, &core.xb, &core.yb, &m.kept_amp, i);
        let (dq_dx, dq_dy) = if m.kept_amp.contains(&i) {
            (
                (core.yb[i] - 2.0 * core.q * core.xb[i]) / core.sxx0,
                core.xb[i] / core.sxx0,
            )
        } else {
            (0.0, 0.0)
        };
        let t = core.rad[i];
        let dxa = -t.sin() / DEG;
        // |sin θ| has a kink at 0° and 180° (sin θ is a rounding error
        // there): the symmetric derivative 0, as a central difference gives.
        let sign = if t.sin().abs() < 1e-12 {
            0.0
        } else {
            t.sin().signum()
        };
        let dxb = sign * t.cos() / DEG;
        // Angle setting: both lines move.
        let (dsa, dca, dsb, dq) = (dsa_dx * dxa, dca_dx * dxa, dsb_dx * dxb, dq_dx * dxb);
        let col = lay.angle(i);
        g[0][col] = dca;
        g[1][col] = dsa * ca;
        g[2][col] = dsb * cb;
        g[3][col] = dth_dq * dq + dth_dsa * dsa;
        g[4][col] = dr_dsa * dsa + dr_dsb * dsb;
        let col = lay.res_avg(i);
        g[0][col] = dca_dy;
        g[1][col] = dsa_dy * ca;
        g[3][col] = dth_dsa * dsa_dy;
        g[4][col] = dr_dsa * dsa_dy;
        let col = lay.res_amp(i);
        g[2][col] = dsb_dy * cb;
        g[3][col] = dth_dq * dq_dy;
        g[4][col] = dr_dsb * dsb_dy;
    }
    g[0][lay.type_a(0)] = 1.0;
    g[1][lay.type_a(1)] = ca;
    g[4][lay.type_a(1)] = dr_dsa;
    g[2][lay.type_a(2)] = cb;
    g[4][lay.type_a(2)] = dr_dsb;
    g[3][lay.type_a(3)] = 1.0;
    g
}
