//! Importers, one file per foreign format; `archive.rs` opens exports (folders or zips) safely.
pub mod archive;
pub mod attitude;
pub mod gopro;
pub mod gpmf;
pub mod mp4;
pub mod phyphox;
pub mod sensorlogger;
pub mod session;
pub mod timed_meta;

/// The median sampling rate (Hz) of strictly increasing times `t`, and the number of gaps
/// longer than 1 s.
pub fn sampling(t: &[f64]) -> (f64, usize) {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let gaps = d.iter().filter(|&&x| x > 1.0).count();
    d.sort_by(f64::total_cmp);
    (d.get(d.len() / 2).map_or(f64::NAN, |m| 1.0 / m), gaps)
}
