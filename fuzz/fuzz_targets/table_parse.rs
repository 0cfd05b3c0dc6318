//! The CSV reader (`magsonde_study::input::parse`) on arbitrary UTF-8: never
//! panics; every accepted number is finite.
#![no_main]
use libfuzzer_sys::fuzz_target;
use magsonde_study::input;

mod common;

fuzz_target!(|text: &str| {
    let path = std::path::Path::new("fuzz.csv");
    match input::parse(path, text) {
        Ok(input::Data::Table(rows)) => {
            for r in rows {
                assert!(
                    r.angle_deg.is_finite() && r.average.is_finite() && r.amplitude.is_finite()
                );
            }
        }
        Ok(input::Data::Series(records)) => {
            common::assert_finite_series(&records);
            for r in &records {
                if let Ok(fs) = input::sample_rate(path, r) {
                    assert!(fs.is_finite() && fs > 0.0, "sample rate {fs}");
                }
            }
        }
        Err(_) => {}
    }
});
