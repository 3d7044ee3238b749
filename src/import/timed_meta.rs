//! The timed-metadata track Sensor Logger writes into its camera MP4s
//! (awesome-sensor-logger VIDEO_SYNCHRONIZATION.md): a QuickTime `meta` handler track whose
//! `mebx` sample entry declares the key mdta `sensor_logger.epoch_timestamp`, and one sample per
//! camera buffer holding that buffer's epoch time in ns. ExifTool shows it as
//! `$Mdtasensor_loggerEpoch_timestamp`.
//!
//! A small reader of the ISO-BMFF boxes involved, over the file's bytes: moov → trak → mdia
//! (mdhd timescale, hdlr `meta`) → minf → stbl (stsd `mebx` keys, stts, stsc, stsz, stco/co64).
//! Edit lists are not applied (the app writes none).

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

fn be32(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at + 4)
        .map(|x| u32::from_be_bytes([x[0], x[1], x[2], x[3]]))
}

fn be64(b: &[u8], at: usize) -> Option<u64> {
    b.get(at..at + 8)
        .map(|x| u64::from_be_bytes(x.try_into().expect("8 bytes")))
}

/// The child boxes of `b[start..end]`: (type, payload range).
fn children(b: &[u8], start: usize, end: usize) -> Vec<([u8; 4], usize, usize)> {
    let mut out = Vec::new();
    let mut off = start;
    while off + 8 <= end {
        let Some(size32) = be32(b, off) else { break };
        let kind: [u8; 4] = b[off + 4..off + 8].try_into().expect("4 bytes");
        let (size, hdr) = match size32 {
            1 => match be64(b, off + 8) {
                Some(s) => (s as usize, 16),
                None => break,
            },
            0 => (end - off, 8),
            s => (s as usize, 8),
        };
        if size < hdr || off + size > end {
            break;
        }
        out.push((kind, off + hdr, off + size));
        off += size;
    }
    out
}

fn find<'a>(
    v: &'a [([u8; 4], usize, usize)],
    kind: &[u8; 4],
) -> Option<&'a ([u8; 4], usize, usize)> {
    v.iter().find(|c| &c.0 == kind)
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

/// Reads the epoch track of an MP4 held in `b`, if it has one.
pub fn read_epoch_track(b: &[u8]) -> Option<EpochTrack> {
    let top = children(b, 0, b.len());
    let (_, ms, me) = *find(&top, b"moov")?;
    for (_, ts, te) in children(b, ms, me).into_iter().filter(|c| &c.0 == b"trak") {
        let trak = children(b, ts, te);
        let Some(&(_, ds, de)) = find(&trak, b"mdia") else {
            continue;
        };
        let mdia = children(b, ds, de);
        let (Some(&(_, hs, _)), Some(&(_, mhs, _)), Some(&(_, is, ie))) = (
            find(&mdia, b"hdlr"),
            find(&mdia, b"mdhd"),
            find(&mdia, b"minf"),
        ) else {
            continue;
        };
        if b.get(hs + 8..hs + 12) != Some(b"meta") {
            continue;
        }
        let timescale = if b.get(mhs) == Some(&1) {
            be32(b, mhs + 20)?
        } else {
            be32(b, mhs + 12)?
        };
        let Some(&(_, ss, se)) = find(&children(b, is, ie), b"stbl") else {
            continue;
        };
        let stbl = children(b, ss, se);
        let (_, sds, sde) = *find(&stbl, b"stsd")?;
        // stsd: version/flags, entry count, then sample entries.
        let entries = children(b, sds + 8, sde);
        let Some(&(_, xs, xe)) = find(&entries, b"mebx") else {
            continue;
        };
        // mebx: 6 reserved bytes and a data-reference index, then boxes.
        let Some(&(_, ks, ke)) = find(&children(b, xs + 8, xe), b"keys") else {
            continue;
        };
        let mut key: Option<(u32, u32)> = None; // (local id, data type)
        for (id, s, e) in children(b, ks, ke) {
            let parts = children(b, s, e);
            let (Some(&(_, kds, kde)), dt) = (find(&parts, b"keyd"), find(&parts, b"dtyp")) else {
                continue;
            };
            let name = b
                .get(kds + 4..kde)
                .and_then(|n| std::str::from_utf8(n).ok());
            if b.get(kds..kds + 4) == Some(b"mdta") && name == Some(EPOCH_KEY) {
                let t = dt.and_then(|&(_, s, _)| be32(b, s + 4)).unwrap_or(74);
                key = Some((u32::from_be_bytes(id), t));
            }
        }
        let (key_id, dtype) = key?;
        // Sample times.
        let (_, tts, _) = *find(&stbl, b"stts")?;
        let mut times = Vec::new();
        let mut tick: u64 = 0;
        for i in 0..be32(b, tts + 4)? as usize {
            let (n, d) = (be32(b, tts + 8 + 8 * i)?, be32(b, tts + 12 + 8 * i)?);
            for _ in 0..n {
                times.push(tick as f64 / timescale as f64);
                tick += d as u64;
            }
        }
        // Sizes and offsets.
        let (_, szs, _) = *find(&stbl, b"stsz")?;
        let fixed = be32(b, szs + 4)?;
        let count = be32(b, szs + 8)? as usize;
        let sizes: Vec<usize> = (0..count)
            .map(|i| {
                if fixed != 0 {
                    Some(fixed as usize)
                } else {
                    be32(b, szs + 12 + 4 * i).map(|x| x as usize)
                }
            })
            .collect::<Option<_>>()?;
        let chunks: Vec<u64> = if let Some(&(_, cs, _)) = find(&stbl, b"stco") {
            (0..be32(b, cs + 4)? as usize)
                .map(|i| be32(b, cs + 8 + 4 * i).map(u64::from))
                .collect::<Option<_>>()?
        } else {
            let (_, cs, _) = *find(&stbl, b"co64")?;
            (0..be32(b, cs + 4)? as usize)
                .map(|i| be64(b, cs + 8 + 8 * i))
                .collect::<Option<_>>()?
        };
        let (_, scs, _) = *find(&stbl, b"stsc")?;
        let runs: Vec<(u32, u32)> = (0..be32(b, scs + 4)? as usize)
            .map(|i| Some((be32(b, scs + 8 + 12 * i)?, be32(b, scs + 12 + 12 * i)?)))
            .collect::<Option<_>>()?;
        let mut offsets = Vec::with_capacity(count);
        let mut sample = 0usize;
        for (c, &chunk_off) in chunks.iter().enumerate() {
            let chunk_no = c as u32 + 1;
            let per = runs
                .iter()
                .rev()
                .find(|r| r.0 <= chunk_no)
                .map_or(1, |r| r.1);
            let mut off = chunk_off as usize;
            for _ in 0..per {
                if sample >= count {
                    break;
                }
                offsets.push(off);
                off += sizes[sample];
                sample += 1;
            }
        }
        let mut out = EpochTrack {
            sample_time_s: Vec::new(),
            epoch_ns: Vec::new(),
        };
        for (i, (&off, &size)) in offsets.iter().zip(&sizes).enumerate() {
            let Some(t) = times.get(i) else { break };
            for (id, vs, ve) in children(b, off, (off + size).min(b.len())) {
                if u32::from_be_bytes(id) == key_id {
                    if let Some(v) = value(dtype, &b[vs..ve]) {
                        out.sample_time_s.push(*t);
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
