//! The run-sheet parser (`magsonde_study::input::parse_manifest`): the fuzzer's
//! bytes give the reading configuration, the run sheet and the text of every
//! data file it names (split at the first NUL byte). Never panics; an `Ok`
//! result holds only finite numbers, one record per row.
#![no_main]
use libfuzzer_sys::fuzz_target;
use magsonde_study::input;

mod common;

fuzz_target!(|data: &[u8]| {
    let Some((cfg, text)) = common::read_config(data) else {
        return;
    };
    let (sheet, file) = text.split_once('\0').unwrap_or((text, ""));
    let mut asked = 0usize;
    let result = input::parse_manifest(std::path::Path::new("runs.csv"), sheet, &cfg, &mut |_| {
        asked += 1;
        Ok(file.to_owned())
    });
    if let Ok(records) = result {
        assert_eq!(records.len(), asked);
        common::assert_finite_series(&records);
        for r in &records {
            assert!(r.spin_hz.is_some());
        }
    }
});
