//! The lab-file reader (`magsonde_study::input::parse_with`) with a reading
//! configuration decoded from the fuzzer's bytes (delimiter, time unit, column
//! renames) and arbitrary UTF-8 text: never panics; an `Ok` result holds only
//! finite numbers, and every sample rate it accepts is finite and positive.
#![no_main]
use libfuzzer_sys::fuzz_target;
use magsonde_study::input::{self, Data};

mod common;

fuzz_target!(|data: &[u8]| {
    let Some((cfg, text)) = common::read_config(data) else {
        return;
    };
    let path = std::path::Path::new("fuzz.csv");
    match input::parse_with(path, text, &cfg) {
        Ok(Data::Table(rows)) => {
            for r in rows {
                assert!(
                    r.angle_deg.is_finite() && r.average.is_finite() && r.amplitude.is_finite()
                );
            }
        }
        Ok(Data::Series(records)) => {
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
