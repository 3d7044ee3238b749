//! A reader of GoPro's GPMF telemetry (github.com/gopro/gpmf-parser, README): the KLV payloads
//! of an MP4 `gpmd` track.
//!
//! Each entry is a FourCC key, a type char, a struct size (bytes per sample), a repeat count
//! (samples, big-endian u16) and `size × repeat` bytes of big-endian data padded to 4 bytes.
//! Type 0 is a nested list. A payload holds `DEVC` devices, each holding `DVNM` (the camera's
//! name) and `STRM` streams; a stream holds "sticky" metadata (`STMP` µs timestamp of its first
//! sample, `TSMP` total samples, `SCAL` divisors, `ORIN` axis order, `SIUN`/`UNIT`, `TYPE`,
//! `GPSF`/`GPSU`/`GPSP`) followed by the data itself (`ACCL`, `GYRO`, `MAGN`, `GPS5`, ...).

/// The data keys read; every other stream is skipped.
pub const DATA_KEYS: [&[u8; 4]; 4] = [b"ACCL", b"GYRO", b"MAGN", b"GPS5"];
/// Deepest nesting accepted (GoPro writes 2 levels; the cap bounds recursion on bad input).
const MAX_DEPTH: usize = 8;

/// One stream of one payload: its data, unscaled, and the metadata that gives it meaning.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Stream {
    /// The data's key, such as `ACCL`.
    pub key: [u8; 4],
    /// The device name (`DVNM`), such as "GoPro Max".
    pub device: Option<String>,
    /// µs timestamp of the first sample (`STMP`), on the camera's clock.
    pub stmp_us: Option<u64>,
    /// Divisors (`SCAL`): one for every element, or one per element.
    pub scal: Vec<f64>,
    /// Input orientation (`ORIN`), such as "XzY": the camera axis of each channel, lower case
    /// for a negated one.
    pub orin: Option<String>,
    /// GPS fix (`GPSF`): 0 none, 2 2D, 3 3D.
    pub gpsf: Option<u32>,
    /// GPS UTC time of the payload (`GPSU`), "yymmddhhmmss.sss".
    pub gpsu: Option<String>,
    /// GPS dilution of precision × 100 (`GPSP`).
    pub gpsp: Option<u32>,
    /// Elements per sample.
    pub elems: usize,
    /// Samples × elements values, as stored (not yet divided by `scal`).
    pub values: Vec<f64>,
}

impl Stream {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.values.len().checked_div(self.elems).unwrap_or(0)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Sample `i`, divided by `SCAL`.
    pub fn scaled(&self, i: usize) -> Vec<f64> {
        (0..self.elems)
            .map(|j| {
                let s = match self.scal.len() {
                    0 => 1.0,
                    1 => self.scal[0],
                    _ => self.scal.get(j).copied().unwrap_or(1.0),
                };
                let v = self.values[i * self.elems + j];
                if s == 0.0 {
                    v
                } else {
                    v / s
                }
            })
            .collect()
    }
}

/// One KLV entry of a buffer.
#[derive(Debug, Clone, Copy)]
struct Klv<'a> {
    key: [u8; 4],
    kind: u8,
    size: usize,
    repeat: usize,
    data: &'a [u8],
}

/// Why a GPMF payload does not parse. `key` is the four-character key it concerns.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GpmfError {
    #[error("the {key} entry at byte {offset} claims {claimed} bytes but {remain} remain")]
    Truncated {
        key: String,
        offset: usize,
        claimed: usize,
        remain: usize,
    },
    #[error("nesting deeper than {MAX_DEPTH} levels")]
    TooDeep,
    #[error("{key} has type '{kind}' with {size}-byte samples, not a numeric array")]
    NotNumeric {
        key: String,
        kind: char,
        size: usize,
    },
    #[error("{key} has empty samples")]
    EmptySamples { key: String },
}

fn key_name(k: &[u8]) -> String {
    String::from_utf8_lossy(k).into_owned()
}

fn entries(b: &[u8]) -> Result<Vec<Klv<'_>>, GpmfError> {
    let mut out = Vec::new();
    let mut off = 0;
    while off + 8 <= b.len() {
        let key: [u8; 4] = b[off..off + 4].try_into().expect("4 bytes");
        if key == [0; 4] {
            break; // zero padding at the end of a payload
        }
        let (kind, size) = (b[off + 4], b[off + 5] as usize);
        let repeat = u16::from_be_bytes([b[off + 6], b[off + 7]]) as usize;
        let len = size * repeat;
        let padded = (len + 3) & !3;
        if off + 8 + len > b.len() {
            return Err(GpmfError::Truncated {
                key: key_name(&key),
                offset: off,
                claimed: len,
                remain: b.len() - off - 8,
            });
        }
        out.push(Klv {
            key,
            kind,
            size,
            repeat,
            data: &b[off + 8..off + 8 + len],
        });
        off += 8 + padded.min(b.len() - off - 8);
    }
    Ok(out)
}

/// Element byte size of a numeric type char.
fn elem_size(kind: u8) -> Option<usize> {
    Some(match kind {
        b'b' | b'B' => 1,
        b's' | b'S' => 2,
        b'l' | b'L' | b'f' => 4,
        b'd' | b'j' | b'J' => 8,
        _ => return None,
    })
}

/// The values of a numeric entry, as f64.
fn numbers(e: &Klv<'_>) -> Option<Vec<f64>> {
    let n = elem_size(e.kind)?;
    if !e.size.is_multiple_of(n) {
        return None;
    }
    Some(
        e.data
            .chunks_exact(n)
            .map(|c| match e.kind {
                b'b' => c[0] as i8 as f64,
                b'B' => c[0] as f64,
                b's' => i16::from_be_bytes([c[0], c[1]]) as f64,
                b'S' => u16::from_be_bytes([c[0], c[1]]) as f64,
                b'l' => i32::from_be_bytes(c.try_into().expect("4")) as f64,
                b'L' => u32::from_be_bytes(c.try_into().expect("4")) as f64,
                b'f' => f32::from_be_bytes(c.try_into().expect("4")) as f64,
                b'd' => f64::from_be_bytes(c.try_into().expect("8")),
                b'j' => i64::from_be_bytes(c.try_into().expect("8")) as f64,
                _ => u64::from_be_bytes(c.try_into().expect("8")) as f64,
            })
            .collect(),
    )
}

fn text(e: &Klv<'_>) -> String {
    String::from_utf8_lossy(e.data)
        .trim_end_matches('\0')
        .trim()
        .to_string()
}

/// The streams with a key in [`DATA_KEYS`] of one payload. `Err` says what is malformed.
pub fn parse_payload(b: &[u8]) -> Result<Vec<Stream>, GpmfError> {
    let mut out = Vec::new();
    walk(b, None, 0, &mut out)?;
    Ok(out)
}

fn walk(
    b: &[u8],
    device: Option<&str>,
    depth: usize,
    out: &mut Vec<Stream>,
) -> Result<(), GpmfError> {
    if depth > MAX_DEPTH {
        return Err(GpmfError::TooDeep);
    }
    let list = entries(b)?;
    let mut dev = device.map(str::to_string);
    for e in &list {
        if &e.key == b"DVNM" && e.kind == b'c' {
            dev = Some(text(e));
        }
    }
    for e in &list {
        if e.kind != 0 {
            continue;
        }
        if &e.key == b"STRM" {
            if let Some(s) = stream(e.data, dev.as_deref())? {
                out.push(s);
            }
        } else {
            walk(e.data, dev.as_deref(), depth + 1, out)?;
        }
    }
    Ok(())
}

fn stream(b: &[u8], device: Option<&str>) -> Result<Option<Stream>, GpmfError> {
    let mut s = Stream {
        device: device.map(str::to_string),
        ..Stream::default()
    };
    let mut found = false;
    for e in entries(b)? {
        let key = &e.key;
        match key {
            b"STMP" => s.stmp_us = numbers(&e).and_then(|v| v.first().map(|&x| x as u64)),
            b"SCAL" => s.scal = numbers(&e).unwrap_or_default(),
            b"ORIN" if e.kind == b'c' => s.orin = Some(text(&e)),
            b"GPSF" => s.gpsf = numbers(&e).and_then(|v| v.first().map(|&x| x as u32)),
            b"GPSU" if e.kind == b'U' || e.kind == b'c' => s.gpsu = Some(text(&e)),
            b"GPSP" => s.gpsp = numbers(&e).and_then(|v| v.first().map(|&x| x as u32)),
            k if DATA_KEYS.contains(&k) => {
                let values = numbers(&e).ok_or_else(|| GpmfError::NotNumeric {
                    key: key_name(k),
                    kind: e.kind as char,
                    size: e.size,
                })?;
                s.key = *k;
                s.elems = e.size / elem_size(e.kind).expect("numeric");
                if s.elems == 0 && e.repeat > 0 {
                    return Err(GpmfError::EmptySamples { key: key_name(k) });
                }
                s.values = values;
                found = true;
            }
            _ => {}
        }
    }
    Ok(found.then_some(s))
}

/// The channel map of an `ORIN` string: for each input channel, the camera axis (0 = X, 1 = Y,
/// 2 = Z) and its sign. `None` unless it names each of X, Y and Z once.
pub fn orin_map(orin: &str) -> Option<[(usize, f64); 3]> {
    let c: Vec<char> = orin.chars().collect();
    if c.len() != 3 {
        return None;
    }
    let mut out = [(0, 1.0); 3];
    let mut seen = [false; 3];
    for (i, ch) in c.iter().enumerate() {
        let axis = match ch.to_ascii_uppercase() {
            'X' => 0,
            'Y' => 1,
            'Z' => 2,
            _ => return None,
        };
        if seen[axis] {
            return None;
        }
        seen[axis] = true;
        out[i] = (axis, if ch.is_ascii_lowercase() { -1.0 } else { 1.0 });
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn klv(key: &[u8; 4], kind: u8, size: u8, repeat: u16, data: &[u8]) -> Vec<u8> {
        let mut v = key.to_vec();
        v.push(kind);
        v.push(size);
        v.extend_from_slice(&repeat.to_be_bytes());
        v.extend_from_slice(data);
        while !v.len().is_multiple_of(4) {
            v.push(0);
        }
        v
    }

    #[test]
    fn a_payload_of_one_device_and_two_streams() {
        let mut accl = Vec::new();
        for x in [100i16, -200, 300, 1, 2, 3] {
            accl.extend_from_slice(&x.to_be_bytes());
        }
        let mut strm = klv(b"STMP", b'J', 8, 1, &80577u64.to_be_bytes());
        strm.extend(klv(b"ORIN", b'c', 3, 1, b"XzY"));
        strm.extend(klv(b"SCAL", b's', 2, 1, &100i16.to_be_bytes()));
        strm.extend(klv(b"ACCL", b's', 6, 2, &accl));
        let mut gps = klv(b"GPSF", b'L', 4, 1, &3u32.to_be_bytes());
        gps.extend(klv(b"GPSU", b'U', 16, 1, b"191118234514.000"));
        gps.extend(klv(b"SCAL", b'l', 4, 1, &10i32.to_be_bytes()));
        gps.extend(klv(b"GPS5", b'l', 20, 1, &[0u8; 20]));
        let mut devc = klv(b"DVNM", b'c', 1, 9, b"GoPro Max");
        devc.extend(klv(b"STRM", 0, 1, strm.len() as u16, &strm));
        devc.extend(klv(b"STRM", 0, 1, gps.len() as u16, &gps));
        let payload = klv(b"DEVC", 0, 1, devc.len() as u16, &devc);
        let s = parse_payload(&payload).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(&s[0].key, b"ACCL");
        assert_eq!(s[0].device.as_deref(), Some("GoPro Max"));
        assert_eq!((s[0].elems, s[0].len(), s[0].stmp_us), (3, 2, Some(80577)));
        assert_eq!(s[0].scaled(0), vec![1.0, -2.0, 3.0]);
        assert_eq!(s[0].orin.as_deref(), Some("XzY"));
        assert_eq!(
            (s[1].gpsf, s[1].gpsu.as_deref()),
            (Some(3), Some("191118234514.000"))
        );
        // Cut inside the ACCL entry: an error, not a panic or a short read.
        let e = parse_payload(&payload[..payload.len() - 40]).unwrap_err();
        assert!(matches!(e, GpmfError::Truncated { .. }), "{e}");
        assert!(e.to_string().contains("claims"), "{e}");
    }

    #[test]
    fn orin_strings() {
        assert_eq!(orin_map("XzY"), Some([(0, 1.0), (2, -1.0), (1, 1.0)]));
        assert_eq!(orin_map("ZXY"), Some([(2, 1.0), (0, 1.0), (1, 1.0)]));
        assert_eq!(orin_map("XXY"), None);
        assert_eq!(orin_map("XY"), None);
    }

    #[test]
    fn deep_nesting_is_refused() {
        let mut p = klv(b"ACCL", b's', 2, 1, &[0, 1]);
        for _ in 0..12 {
            p = klv(b"DEVC", 0, 1, p.len() as u16, &p);
        }
        assert_eq!(parse_payload(&p).unwrap_err(), GpmfError::TooDeep);
    }
}
