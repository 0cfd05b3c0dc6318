//! Time the reader alone on a time series: every record read, checked and handed on as
//! `calibrate` reads it, but not reduced or fitted. This is the part of `calibrate`'s work
//! that pandas' `read_csv` also does (docs/performance.md compares the two).
//!
//! ```sh
//! cargo run --release -p magsonde-study --example read_only -- FILE.csv [ROUNDS]
//! ```
//!
//! Prints the file's size, its records and samples, and the best wall time of `ROUNDS`
//! reads (3 by default) with its MB/s (10⁶ bytes per second).

use std::path::Path;
use std::time::Instant;

use magsonde_study::input::{self, ReadConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(file) = args.first() else {
        return Err("usage: read_only FILE.csv [ROUNDS]".into());
    };
    let rounds: usize = match args.get(1) {
        Some(r) => r.parse().map_err(|e| format!("ROUNDS `{r}`: {e}"))?,
        None => 3,
    };
    let path = Path::new(file);
    let bytes = std::fs::metadata(path)?.len();
    let mut best = f64::INFINITY;
    let (mut records, mut samples) = (0usize, 0usize);
    for _ in 0..rounds.max(1) {
        let mut src = std::fs::File::open(path)?;
        (records, samples) = (0, 0);
        let start = Instant::now();
        input::read_with(path, &mut src, &ReadConfig::default(), &mut |r| {
            records += 1;
            samples += r.output.len();
        })?;
        best = best.min(start.elapsed().as_secs_f64());
    }
    #[allow(clippy::cast_precision_loss)]
    let mb = bytes as f64 / 1e6;
    println!(
        "{file}: {mb:.1} MB, {records} records, {samples} samples; read in {best:.3} s \
         (best of {rounds}): {:.1} MB/s",
        mb / best
    );
    Ok(())
}
