//! Shared helpers of the fuzz targets.

/// Decode little-endian f64s from the fuzzer's bytes (8 bytes each).
#[allow(dead_code)]
pub fn floats(data: &[u8]) -> Vec<f64> {
    data.chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect()
}

/// Whether a `Debug` rendering holds a NaN or an infinity.
#[allow(dead_code)]
pub fn nonfinite(debug: &str) -> bool {
    debug
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .any(|t| t == "NaN" || t == "inf")
}

/// A lab-file reading configuration from the first two bytes (delimiter: none,
/// `,` `;` tab; time unit: none, s, ms, us) and a column-rename spec up to the
/// first newline of the UTF-8 rest (ignored when it does not parse); returns it
/// with the text after that newline.
#[allow(dead_code)]
pub fn read_config(data: &[u8]) -> Option<(magsonde_study::input::ReadConfig, &str)> {
    use magsonde_study::input::{ReadConfig, TimeUnit};
    let (&d, rest) = data.split_first()?;
    let (&u, rest) = rest.split_first()?;
    let rest = std::str::from_utf8(rest).ok()?;
    let (spec, text) = rest.split_once('\n').unwrap_or(("", rest));
    let cfg = ReadConfig {
        delimiter: [None, Some(b','), Some(b';'), Some(b'\t')][usize::from(d % 4)],
        time_unit: [
            None,
            Some(TimeUnit::S),
            Some(TimeUnit::Ms),
            Some(TimeUnit::Us),
        ][usize::from(u % 4)],
        columns: spec.parse().unwrap_or_default(),
        angle_unit: None,
    };
    Some((cfg, text))
}

/// Every number of time-series records is finite.
#[allow(dead_code)]
pub fn assert_finite_series(records: &[magsonde_study::input::SeriesRecord]) {
    for r in records {
        assert!(r.angle_deg.is_finite(), "angle {}", r.angle_deg);
        assert!(r.spin_hz.is_none_or(f64::is_finite), "spin {:?}", r.spin_hz);
        assert!(r.t_s.iter().chain(&r.output).all(|v| v.is_finite()));
        assert_eq!(r.t_s.len(), r.output.len());
        if let Some(roll) = &r.roll_rad {
            assert!(roll.iter().all(|v| v.is_finite()));
            assert_eq!(roll.len(), r.output.len());
        }
    }
}
