//! The timed-metadata track Sensor Logger writes into its camera MP4s
//! (awesome-sensor-logger VIDEO_SYNCHRONIZATION.md): a QuickTime `meta` handler track whose
//! `mebx` sample entry declares the key mdta `sensor_logger.epoch_timestamp`, and one sample per
//! camera buffer holding that buffer's epoch time in ns. ExifTool shows it as
//! `$Mdtasensor_loggerEpoch_timestamp`.
//!
//! The track is found with [`super::mp4`]: handler `meta`, sample entry `mebx`, whose keys
//! name the epoch key. Edit lists are not applied (the app writes none).

use super::mp4::{be32, children, find, parse_track, read_movie};
use std::path::Path;

/// The key whose samples carry the epoch time.
pub const EPOCH_KEY: &str = "sensor_logger.epoch_timestamp";

/// Sample times on the media timeline (s) and their epoch times (ns).
#[derive(Debug, Clone, PartialEq)]
pub struct EpochTrack {
    pub sample_time_s: Vec<f64>,
    pub epoch_ns: Vec<i64>,
}

impl EpochTrack {
    /// The Unix time of media time 0: the median of epoch − sample time, robust to extra samples
    /// at the ends (buffers the encoder dropped).
    pub fn start_time(&self) -> Option<f64> {
        let mut d: Vec<f64> = self
            .sample_time_s
            .iter()
            .zip(&self.epoch_ns)
            .map(|(t, e)| *e as f64 / 1e9 - t)
            .collect();
        if d.is_empty() {
            return None;
        }
        d.sort_by(f64::total_cmp);
        Some(d[d.len() / 2])
    }
}

/// Decodes a value of QuickTime well-known type `t`.
fn value(t: u32, v: &[u8]) -> Option<i64> {
    match t {
        74 | 78 if v.len() == 8 => Some(i64::from_be_bytes(v.try_into().ok()?)),
        21 | 22 if (1..=8).contains(&v.len()) => {
            let mut x: i64 = if t == 21 && v[0] & 0x80 != 0 { -1 } else { 0 };
            for &byte in v {
                x = (x << 8) | byte as i64;
            }
            Some(x)
        }
        24 if v.len() == 8 => Some(f64::from_be_bytes(v.try_into().ok()?).round() as i64),
        1 => std::str::from_utf8(v).ok()?.trim().parse().ok(),
        _ => None,
    }
}

/// The local id and data type of the epoch key among a `mebx` sample entry's keys.
fn epoch_key(entry: &[u8]) -> Option<(u32, u32)> {
    // mebx: 6 reserved bytes and a data-reference index, then boxes.
    let keys = find(&children(entry, 8, entry.len()), b"keys")?;
    for k in children(entry, keys.start, keys.end) {
        let parts = children(entry, k.start, k.end);
        let (Some(kd), dt) = (find(&parts, b"keyd"), find(&parts, b"dtyp")) else {
            continue;
        };
        let name = entry
            .get(kd.start + 4..kd.end)
            .and_then(|n| std::str::from_utf8(n).ok());
        if entry.get(kd.start..kd.start + 4) == Some(b"mdta") && name == Some(EPOCH_KEY) {
            let t = dt.and_then(|d| be32(entry, d.start + 4)).unwrap_or(74);
            return Some((u32::from_be_bytes(k.kind), t));
        }
    }
    None
}

/// Reads the epoch track of an MP4 held in `b`, if it has one.
pub fn read_epoch_track(b: &[u8]) -> Option<EpochTrack> {
    let movie = read_movie(&mut std::io::Cursor::new(b), Path::new("")).ok()?;
    // A malformed track other than the timed-metadata one does not hide it.
    let traks = children(&movie.moov, 0, movie.moov.len());
    for t in traks.into_iter().filter(|c| &c.kind == b"trak") {
        let Some(track) = parse_track(&movie.moov, t) else {
            continue;
        };
        if &track.handler != b"meta" || &track.format != b"mebx" {
            continue;
        }
        let Some((key_id, dtype)) = epoch_key(&track.entry) else {
            continue;
        };
        let mut out = EpochTrack {
            sample_time_s: Vec::new(),
            epoch_ns: Vec::new(),
        };
        for s in &track.samples {
            let off = usize::try_from(s.offset).ok()?;
            let end = off.saturating_add(s.size as usize).min(b.len());
            for item in children(b, off, end) {
                if u32::from_be_bytes(item.kind) == key_id {
                    if let Some(v) = value(dtype, &b[item.start..item.end]) {
                        out.sample_time_s.push(s.time_s);
                        out.epoch_ns.push(v);
                    }
                }
            }
        }
        return (!out.epoch_ns.is_empty()).then_some(out);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_of_the_well_known_types() {
        assert_eq!(
            value(74, &1_700_000_000_123_456_789i64.to_be_bytes()),
            Some(1_700_000_000_123_456_789)
        );
        assert_eq!(value(22, &[0x01, 0x00]), Some(256));
        assert_eq!(value(21, &[0xFF]), Some(-1));
        assert_eq!(
            value(1, b"1700000000000000000"),
            Some(1_700_000_000_000_000_000)
        );
        assert_eq!(value(23, &[0; 4]), None);
    }

    #[test]
    fn start_time_is_the_median_offset() {
        let t = EpochTrack {
            sample_time_s: vec![0.0, 0.5, 1.0, 1.5],
            epoch_ns: vec![
                10_000_000_000,
                10_500_000_000,
                11_000_000_000,
                99_000_000_000,
            ],
        };
        assert_eq!(t.start_time(), Some(10.0));
    }

    #[test]
    fn no_moov_no_track() {
        assert_eq!(read_epoch_track(b"not an mp4 at all"), None);
    }
}
