//! Constructor rejections (data-driven: a table of bad inputs and the expected
//! error variant and parameter) and configuration warnings.

use magsonde_sim::{
    Adc, Bandwidth, Discretization, ExperimentSpec, Geometry, Noise, RecordKey, RecordLength,
    RecordSpec, RollPhase, Rounding, SensorModel, SimError, SimWarning, Simulator, Transfer,
};

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    NonFinite,
    OutOfRange,
    IntegerOutOfRange,
    Empty,
    Incompatible,
}

fn kind(e: &SimError) -> Kind {
    match e {
        SimError::NonFinite { .. } => Kind::NonFinite,
        SimError::OutOfRange { .. } => Kind::OutOfRange,
        SimError::IntegerOutOfRange { .. } => Kind::IntegerOutOfRange,
        SimError::Empty { .. } => Kind::Empty,
        SimError::Incompatible { .. } => Kind::Incompatible,
    }
}

type Case = (
    &'static str,
    Box<dyn Fn() -> Result<(), SimError>>,
    Kind,
    &'static str,
);

fn spec() -> RecordSpec {
    crate::common::spec(100)
}

fn sim_with(bw: Bandwidth, d: Discretization) -> Result<(), SimError> {
    Simulator::new(crate::common::sensor75().with_bandwidth(bw, d), spec()).map(|_| ())
}

fn cases() -> Vec<Case> {
    use Kind::*;
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    vec![
        (
            "fc = 0",
            Box::new(|| Bandwidth::first_order(0.0).map(|_| ())),
            OutOfRange,
            "fc_hz",
        ),
        (
            "fc < 0",
            Box::new(|| Bandwidth::first_order(-1.0).map(|_| ())),
            OutOfRange,
            "fc_hz",
        ),
        (
            "fc NaN",
            Box::new(move || Bandwidth::first_order(nan).map(|_| ())),
            NonFinite,
            "fc_hz",
        ),
        (
            "fc inf",
            Box::new(move || Bandwidth::butterworth(2, inf).map(|_| ())),
            NonFinite,
            "fc_hz",
        ),
        (
            "damping 0",
            Box::new(|| Bandwidth::second_order(10.0, 0.0).map(|_| ())),
            OutOfRange,
            "damping",
        ),
        (
            "damping < 0",
            Box::new(|| Bandwidth::second_order(10.0, -0.5).map(|_| ())),
            OutOfRange,
            "damping",
        ),
        (
            "damping NaN",
            Box::new(move || Bandwidth::second_order(10.0, nan).map(|_| ())),
            NonFinite,
            "damping",
        ),
        (
            "butterworth 0",
            Box::new(|| Bandwidth::butterworth(0, 10.0).map(|_| ())),
            IntegerOutOfRange,
            "butterworth_order",
        ),
        (
            "butterworth 9",
            Box::new(|| Bandwidth::butterworth(9, 10.0).map(|_| ())),
            IntegerOutOfRange,
            "butterworth_order",
        ),
        (
            "hand-built bad bandwidth",
            Box::new(|| sim_with(Bandwidth::FirstOrder { fc_hz: -3.0 }, Discretization::Exact)),
            OutOfRange,
            "fc_hz",
        ),
        (
            "matched with 2nd order",
            Box::new(|| {
                sim_with(
                    Bandwidth::second_order(10.0, 0.7).unwrap(),
                    Discretization::MatchedFirstOrder,
                )
            }),
            Incompatible,
            "discretization",
        ),
        (
            "bilinear above Nyquist",
            Box::new(|| {
                sim_with(
                    Bandwidth::first_order(600.0).unwrap(),
                    Discretization::Bilinear,
                )
            }),
            Incompatible,
            "fc_hz",
        ),
        (
            "fs = 0",
            Box::new(|| RecordSpec::new(0.46, 10.0, 0.0, RecordLength::Samples(10)).map(|_| ())),
            OutOfRange,
            "fs_hz",
        ),
        (
            "fs < 0",
            Box::new(|| RecordSpec::new(0.46, 10.0, -1.0, RecordLength::Samples(10)).map(|_| ())),
            OutOfRange,
            "fs_hz",
        ),
        (
            "fs NaN",
            Box::new(move || {
                RecordSpec::new(0.46, 10.0, nan, RecordLength::Samples(10)).map(|_| ())
            }),
            NonFinite,
            "fs_hz",
        ),
        (
            "spin 0",
            Box::new(|| RecordSpec::new(0.46, 0.0, 1000.0, RecordLength::Samples(10)).map(|_| ())),
            OutOfRange,
            "spin_hz",
        ),
        (
            "field < 0",
            Box::new(|| RecordSpec::new(-0.1, 10.0, 1000.0, RecordLength::Samples(10)).map(|_| ())),
            OutOfRange,
            "field_magnitude",
        ),
        (
            "field inf",
            Box::new(move || {
                RecordSpec::new(inf, 10.0, 1000.0, RecordLength::Samples(10)).map(|_| ())
            }),
            NonFinite,
            "field_magnitude",
        ),
        (
            "0 samples",
            Box::new(|| RecordSpec::new(0.46, 10.0, 1000.0, RecordLength::Samples(0)).map(|_| ())),
            IntegerOutOfRange,
            "record_samples",
        ),
        (
            "0 cycles",
            Box::new(|| RecordSpec::new(0.46, 10.0, 1000.0, RecordLength::Cycles(0.0)).map(|_| ())),
            OutOfRange,
            "record_cycles",
        ),
        (
            "tiny cycles",
            Box::new(|| {
                RecordSpec::new(0.46, 10.0, 1000.0, RecordLength::Cycles(1e-4)).map(|_| ())
            }),
            OutOfRange,
            "record_cycles",
        ),
        (
            "NaN cycles",
            Box::new(move || {
                RecordSpec::new(0.46, 10.0, 1000.0, RecordLength::Cycles(nan)).map(|_| ())
            }),
            NonFinite,
            "record_cycles",
        ),
        (
            "k = 0",
            Box::new(|| spec().with_oversampling(0).map(|_| ())),
            IntegerOutOfRange,
            "oversampling",
        ),
        (
            "k too big",
            Box::new(|| spec().with_oversampling(5000).map(|_| ())),
            IntegerOutOfRange,
            "oversampling",
        ),
        (
            "too long",
            Box::new(|| spec().with_warmup_samples(1 << 40).map(|_| ())),
            IntegerOutOfRange,
            "record_length",
        ),
        (
            "settling NaN",
            Box::new(move || spec().with_settling_s(nan).map(|_| ())),
            NonFinite,
            "settling_s",
        ),
        (
            "settling < 0",
            Box::new(|| spec().with_settling_s(-1.0).map(|_| ())),
            OutOfRange,
            "settling_s",
        ),
        (
            "jitter < 0",
            Box::new(|| spec().with_jitter_s(-1e-6).map(|_| ())),
            OutOfRange,
            "jitter_s",
        ),
        (
            "fdot inf",
            Box::new(move || spec().with_spin_rate_change(inf).map(|_| ())),
            NonFinite,
            "spin_rate_change_hz_per_s",
        ),
        (
            "roll NaN",
            Box::new(move || spec().with_roll_phase(RollPhase::FixedRad(nan)).map(|_| ())),
            NonFinite,
            "roll_phase_rad",
        ),
        (
            "bits 0",
            Box::new(|| Adc::from_bits(0, 0.0, 256.0, Rounding::Nearest).map(|_| ())),
            IntegerOutOfRange,
            "adc_bits",
        ),
        (
            "bits 33",
            Box::new(|| Adc::from_bits(33, 0.0, 256.0, Rounding::Nearest).map(|_| ())),
            IntegerOutOfRange,
            "adc_bits",
        ),
        (
            "range empty",
            Box::new(|| Adc::from_bits(8, 5.0, 5.0, Rounding::Nearest).map(|_| ())),
            OutOfRange,
            "adc_range_max",
        ),
        (
            "range NaN",
            Box::new(move || Adc::from_bits(8, nan, 5.0, Rounding::Nearest).map(|_| ())),
            NonFinite,
            "adc_range_min",
        ),
        (
            "lsb 0",
            Box::new(|| Adc::from_lsb(0.0, Rounding::Floor).map(|_| ())),
            OutOfRange,
            "adc_lsb",
        ),
        (
            "lsb NaN",
            Box::new(move || Adc::from_lsb(nan, Rounding::Floor).map(|_| ())),
            NonFinite,
            "adc_lsb",
        ),
        (
            "saturation without a code",
            Box::new(|| {
                Adc::from_lsb(1.0, Rounding::Floor)
                    .unwrap()
                    .with_saturation(0.2, 0.8)
                    .map(|_| ())
            }),
            OutOfRange,
            "adc_range_max",
        ),
        (
            "offset inf",
            Box::new(move || {
                Adc::from_lsb(1.0, Rounding::Floor)
                    .unwrap()
                    .with_offset(inf)
                    .map(|_| ())
            }),
            NonFinite,
            "adc_offset",
        ),
        (
            "mount > 180",
            Box::new(|| Geometry::new(181.0).map(|_| ())),
            OutOfRange,
            "mount_angle_deg",
        ),
        (
            "mount < 0",
            Box::new(|| Geometry::new(-1.0).map(|_| ())),
            OutOfRange,
            "mount_angle_deg",
        ),
        (
            "mount NaN",
            Box::new(move || Geometry::new(nan).map(|_| ())),
            NonFinite,
            "mount_angle_deg",
        ),
        (
            "true mount",
            Box::new(|| {
                Geometry::new(75.0)
                    .unwrap()
                    .with_true_mount_deg(190.0)
                    .map(|_| ())
            }),
            OutOfRange,
            "true_mount_angle_deg",
        ),
        (
            "tilt > 90",
            Box::new(|| Geometry::new(75.0).unwrap().with_tilt_deg(91.0).map(|_| ())),
            OutOfRange,
            "tilt_deg",
        ),
        (
            "phase inf",
            Box::new(move || {
                Geometry::new(75.0)
                    .unwrap()
                    .with_phase_offset_deg(inf)
                    .map(|_| ())
            }),
            NonFinite,
            "phase_offset_deg",
        ),
        (
            "bias NaN",
            Box::new(move || Transfer::new(nan, 1.0).map(|_| ())),
            NonFinite,
            "bias",
        ),
        (
            "sf inf",
            Box::new(move || Transfer::with_scale_factors(0.0, 1.0, inf).map(|_| ())),
            NonFinite,
            "sf_transverse",
        ),
        (
            "drift NaN",
            Box::new(move || {
                Transfer::new(0.0, 1.0)
                    .unwrap()
                    .with_bias_drift(nan)
                    .map(|_| ())
            }),
            NonFinite,
            "bias_drift_per_s",
        ),
        (
            "sigma < 0",
            Box::new(|| Noise::white_sigma(-0.1).map(|_| ())),
            OutOfRange,
            "noise_sigma",
        ),
        (
            "density NaN",
            Box::new(move || Noise::white_density(nan).map(|_| ())),
            NonFinite,
            "noise_density",
        ),
        (
            "random walk < 0",
            Box::new(|| Noise::none().with_bias_random_walk(-1.0).map(|_| ())),
            OutOfRange,
            "bias_random_walk",
        ),
        (
            "empty angles",
            Box::new(|| ExperimentSpec::new(spec(), vec![]).map(|_| ())),
            Empty,
            "angles_deg",
        ),
        (
            "NaN angle in list",
            Box::new(move || ExperimentSpec::new(spec(), vec![0.0, nan]).map(|_| ())),
            NonFinite,
            "angles_deg",
        ),
        (
            "NaN angle in stream",
            Box::new(move || {
                let sim = Simulator::new(crate::common::sensor75(), spec())?;
                sim.simulate_record(nan, &mut RecordKey::default().rng())
                    .map(|_| ())
            }),
            NonFinite,
            "angle_deg",
        ),
        (
            "NaN frequency",
            Box::new(move || {
                Simulator::new(crate::common::sensor75(), spec())?
                    .filter_response(nan)
                    .map(|_| ())
            }),
            NonFinite,
            "freq_hz",
        ),
    ]
}

#[test]
fn constructors_reject_bad_inputs() {
    for (name, f, want_kind, want_param) in cases() {
        match f() {
            Ok(()) => panic!("{name}: accepted"),
            Err(e) => {
                assert_eq!(kind(&e), want_kind, "{name}: {e}");
                assert_eq!(e.param(), want_param, "{name}: {e}");
                let msg = e.to_string();
                assert!(
                    msg.contains(want_param),
                    "{name}: message {msg:?} must name the parameter"
                );
            }
        }
    }
}

#[test]
fn good_inputs_are_accepted_at_the_range_ends() {
    assert!(Geometry::new(0.0).is_ok() && Geometry::new(180.0).is_ok());
    assert!(Adc::from_bits(1, 0.0, 1.0, Rounding::Nearest).is_ok());
    assert!(Adc::from_bits(32, 0.0, 1.0, Rounding::Nearest).is_ok());
    assert!(Bandwidth::butterworth(1, 1.0).is_ok() && Bandwidth::butterworth(8, 1.0).is_ok());
    assert!(RecordSpec::new(0.0, 10.0, 1000.0, RecordLength::Cycles(0.5)).is_ok());
    assert!(spec().with_oversampling(1).is_ok() && spec().with_oversampling(4096).is_ok());
    assert!(Noise::white_sigma(0.0).is_ok());
}

#[test]
fn warnings_are_returned_not_errors() {
    // Report-like configuration: no warnings.
    let sim = Simulator::new(
        crate::common::sensor75()
            .with_bandwidth(Bandwidth::first_order(16.0).unwrap(), Discretization::Exact),
        spec(),
    )
    .unwrap();
    assert!(sim.warnings().is_empty());
    // fs below 2·f_spin.
    let s = RecordSpec::new(0.46, 10.0, 15.0, RecordLength::Samples(100)).unwrap();
    assert!(
        matches!(s.warnings()[..], [SimWarning::BelowNyquist { fs_hz, spin_hz }] if fs_hz == 15.0 && spin_hz == 10.0)
    );
    let sim = Simulator::new(crate::common::sensor75(), s).unwrap();
    assert_eq!(sim.warnings().len(), 1);
    // Spin reversal inside the record.
    let s = spec().with_spin_rate_change(-200.0).unwrap();
    assert!(s.warnings().iter().any(
        |w| matches!(w, SimWarning::SpinReverses { time_s } if (time_s - 0.05).abs() < 1e-12)
    ));
    // Cut-off above the internal Nyquist frequency (ZOH accepts it).
    let sim = Simulator::new(
        crate::common::sensor75().with_bandwidth(
            Bandwidth::first_order(600.0).unwrap(),
            Discretization::Exact,
        ),
        spec(),
    )
    .unwrap();
    assert!(matches!(
        sim.warnings()[..],
        [SimWarning::CutoffAboveNyquist { .. }]
    ));
    // ExperimentSpec forwards the record's warnings.
    let e = ExperimentSpec::new(
        RecordSpec::new(0.46, 10.0, 15.0, RecordLength::Samples(10)).unwrap(),
        vec![0.0],
    )
    .unwrap();
    assert_eq!(e.warnings().len(), 1);
    assert!(!e.warnings()[0].to_string().is_empty());
}

/// Validated types serialize (the binary dumps them to meta.json).
#[test]
fn validated_types_serialize() {
    fn is_serialize<T: serde::Serialize>(_: &T) {}
    let sensor = SensorModel::ideal(
        Geometry::new(75.0).unwrap(),
        Transfer::new(1.0, 2.0).unwrap(),
    );
    is_serialize(&sensor);
    is_serialize(&spec());
    is_serialize(&ExperimentSpec::new(spec(), vec![1.0]).unwrap());
    is_serialize(&RecordKey::default());
    is_serialize(Simulator::new(sensor, spec()).unwrap().filter());
}
