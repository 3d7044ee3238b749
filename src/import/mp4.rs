//! A small reader of the ISO-BMFF (MP4/QuickTime) boxes that importers need: the `moov` box,
//! each track's handler, timescale, first sample entry and sample table (stts, stsc, stsz,
//! stco/co64), over a file that is read only where needed (the `moov` box and the samples
//! asked for), so a 4 GB camera chapter is never held in memory.
//!
//! Edit lists are not applied: the tracks read here (telemetry) carry none in the files seen.

use crate::error::{Error, Location, Problem, Result};
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// Big-endian u32 at `at`, if `b` holds it.
pub fn be32(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at.checked_add(4)?)
        .map(|x| u32::from_be_bytes([x[0], x[1], x[2], x[3]]))
}

/// Big-endian u64 at `at`, if `b` holds it.
pub fn be64(b: &[u8], at: usize) -> Option<u64> {
    b.get(at..at.checked_add(8)?)
        .map(|x| u64::from_be_bytes(x.try_into().expect("8 bytes")))
}

/// One box: its type and the byte range of its payload within the buffer it was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Box4 {
    pub kind: [u8; 4],
    pub start: usize,
    pub end: usize,
}

/// The child boxes of `b[start..end]`. Stops at the first box that does not fit.
pub fn children(b: &[u8], start: usize, end: usize) -> Vec<Box4> {
    let mut out = Vec::new();
    let end = end.min(b.len());
    let mut off = start;
    while off + 8 <= end {
        let Some(size32) = be32(b, off) else { break };
        let kind: [u8; 4] = b[off + 4..off + 8].try_into().expect("4 bytes");
        let (size, hdr) = match size32 {
            1 => match be64(b, off + 8) {
                Some(s) => (usize::try_from(s).unwrap_or(usize::MAX), 16),
                None => break,
            },
            0 => (end - off, 8),
            s => (s as usize, 8),
        };
        if size < hdr || size > end - off {
            break;
        }
        out.push(Box4 {
            kind,
            start: off + hdr,
            end: off + size,
        });
        off += size;
    }
    out
}

/// The first box of type `kind` among `v`.
pub fn find(v: &[Box4], kind: &[u8; 4]) -> Option<Box4> {
    v.iter().find(|c| &c.kind == kind).copied()
}

/// One sample of a track: where its bytes are in the file, and its media time (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub offset: u64,
    pub size: u32,
    pub time_s: f64,
    pub duration_s: f64,
}

/// A track of the `moov` box.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The handler type: `vide`, `soun`, `meta`, `tmcd`, ...
    pub handler: [u8; 4],
    /// The first sample entry's format: `avc1`, `gpmd`, `mebx`, ...
    pub format: [u8; 4],
    /// The first sample entry's payload (after its 8-byte header).
    pub entry: Vec<u8>,
    pub timescale: u32,
    pub samples: Vec<Sample>,
}

/// A file's `moov` box (payload bytes), its movie timescale and creation time (Unix s; the
/// 1904 epoch of QuickTime converted), found by walking the top-level boxes with seeks.
#[derive(Debug, Clone)]
pub struct Movie {
    pub moov: Vec<u8>,
    /// Duration of the movie (s), from `mvhd`.
    pub duration_s: f64,
    /// `mvhd` creation time as Unix seconds, when set.
    pub creation_time: Option<f64>,
    /// The file's length in bytes.
    pub file_len: u64,
}

/// Seconds from 1904-01-01 (QuickTime's epoch) to 1970-01-01.
const QT_EPOCH: f64 = 2_082_844_800.0;
/// The largest `moov` read into memory (a 4 GB chapter's is a few MB).
const MAX_MOOV: u64 = 256 << 20;

fn bad(path: &Path, problem: Problem) -> Error {
    Error::input(
        Location::file(path),
        problem,
        "pass the camera's original MP4 file, copied whole",
    )
}

/// Reads the `moov` box of the MP4 at `path`.
pub fn read_movie<R: Read + Seek>(r: &mut R, path: &Path) -> Result<Movie> {
    let file_len = r.seek(SeekFrom::End(0)).map_err(|e| Error::io(path, e))?;
    let mut off = 0u64;
    let mut seen = Vec::new();
    while off + 8 <= file_len {
        r.seek(SeekFrom::Start(off))
            .map_err(|e| Error::io(path, e))?;
        let mut h = [0u8; 16];
        let n = read_up_to(r, &mut h, path)?;
        if n < 8 {
            break;
        }
        let size32 = u32::from_be_bytes([h[0], h[1], h[2], h[3]]) as u64;
        let kind: [u8; 4] = h[4..8].try_into().expect("4 bytes");
        let (size, hdr) = match size32 {
            1 if n >= 16 => (u64::from_be_bytes(h[8..16].try_into().expect("8")), 16),
            1 => break,
            0 => (file_len - off, 8),
            s => (s, 8),
        };
        if size < hdr || size > file_len - off {
            return Err(bad(
                path,
                Problem::value_noted(
                    format!(
                        "the size of the {} box at byte {off}",
                        String::from_utf8_lossy(&kind)
                    ),
                    format!("{size} bytes"),
                    "so the file is truncated",
                    format!(
                        "at most the {} bytes the file has from there",
                        file_len - off
                    ),
                ),
            ));
        }
        seen.push(String::from_utf8_lossy(&kind).into_owned());
        if &kind == b"moov" {
            let len = size - hdr;
            if len > MAX_MOOV {
                return Err(bad(
                    path,
                    Problem::value(
                        "its moov box's size",
                        format!("{len} bytes"),
                        format!("at most the {MAX_MOOV} bytes read"),
                    ),
                ));
            }
            let mut moov = vec![0u8; len as usize];
            r.seek(SeekFrom::Start(off + hdr))
                .map_err(|e| Error::io(path, e))?;
            r.read_exact(&mut moov).map_err(|e| Error::io(path, e))?;
            let top = children(&moov, 0, moov.len());
            let (mut duration_s, mut creation_time) = (f64::NAN, None);
            if let Some(m) = find(&top, b"mvhd") {
                let v1 = moov.get(m.start) == Some(&1);
                let (ct, ts, dur) = if v1 {
                    (
                        be64(&moov, m.start + 4),
                        be32(&moov, m.start + 20),
                        be64(&moov, m.start + 24),
                    )
                } else {
                    (
                        be32(&moov, m.start + 4).map(u64::from),
                        be32(&moov, m.start + 12),
                        be32(&moov, m.start + 16).map(u64::from),
                    )
                };
                if let (Some(ts), Some(dur)) = (ts, dur) {
                    if ts > 0 {
                        duration_s = dur as f64 / ts as f64;
                    }
                }
                creation_time = ct.filter(|&c| c > 0).map(|c| c as f64 - QT_EPOCH);
            }
            return Ok(Movie {
                moov,
                duration_s,
                creation_time,
                file_len,
            });
        }
        off += size;
    }
    Err(bad(
        path,
        if seen.is_empty() {
            Problem::lacks("MP4 boxes: it is not an MP4 file")
        } else {
            Problem::Lacks {
                what: "moov box: the recording was cut off before the camera finished the file"
                    .into(),
                have: seen,
            }
        },
    ))
}

fn read_up_to<R: Read>(r: &mut R, buf: &mut [u8], path: &Path) -> Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(Error::io(path, e)),
        }
    }
    Ok(n)
}

/// The tracks of a `moov` payload. A track whose tables are malformed is an error naming it.
pub fn tracks(moov: &[u8], path: &Path) -> Result<Vec<Track>> {
    let mut out = Vec::new();
    for (i, t) in children(moov, 0, moov.len())
        .into_iter()
        .filter(|c| &c.kind == b"trak")
        .enumerate()
    {
        if let Some(track) = parse_track(moov, t) {
            out.push(track);
        } else {
            return Err(bad(
                path,
                Problem::value(
                    format!("track {}'s sample table", i + 1),
                    "malformed or missing",
                    "stts, stsz, stsc and stco or co64 boxes",
                ),
            ));
        }
    }
    Ok(out)
}

/// One `trak` box of `b` read, or `None` when its tables are malformed or missing (readers
/// that look for one track skip the others' problems; [`tracks`] refuses them).
pub fn parse_track(b: &[u8], t: Box4) -> Option<Track> {
    let trak = children(b, t.start, t.end);
    let mdia = find(&trak, b"mdia")?;
    let mdia = children(b, mdia.start, mdia.end);
    let (hdlr, mdhd, minf) = (
        find(&mdia, b"hdlr")?,
        find(&mdia, b"mdhd")?,
        find(&mdia, b"minf")?,
    );
    let handler: [u8; 4] = b.get(hdlr.start + 8..hdlr.start + 12)?.try_into().ok()?;
    let timescale = if b.get(mdhd.start) == Some(&1) {
        be32(b, mdhd.start + 20)?
    } else {
        be32(b, mdhd.start + 12)?
    };
    let stbl = find(&children(b, minf.start, minf.end), b"stbl")?;
    let stbl = children(b, stbl.start, stbl.end);
    let stsd = find(&stbl, b"stsd")?;
    let entry = children(b, stsd.start + 8, stsd.end).into_iter().next()?;
    let mut tr = Track {
        handler,
        format: entry.kind,
        entry: b[entry.start..entry.end].to_vec(),
        timescale,
        samples: Vec::new(),
    };
    if timescale == 0 {
        return Some(tr);
    }
    // Sample times.
    let stts = find(&stbl, b"stts")?;
    let mut times = Vec::new();
    let mut tick: u64 = 0;
    for i in 0..be32(b, stts.start + 4)? as usize {
        let (n, d) = (
            be32(b, stts.start + 8 + 8 * i)?,
            be32(b, stts.start + 12 + 8 * i)?,
        );
        if times.len() + n as usize > b.len() {
            return None; // more samples than bytes: corrupt
        }
        for _ in 0..n {
            times.push((tick, d));
            tick += d as u64;
        }
    }
    // Sizes.
    let stsz = find(&stbl, b"stsz")?;
    let fixed = be32(b, stsz.start + 4)?;
    let count = be32(b, stsz.start + 8)? as usize;
    // More samples than bytes is corrupt, as in stts; a fixed size has no table to bound the
    // count (found by AFL, issue 17: 2.3·10⁹ samples of 6879 bytes made a 9 GB table).
    if count > b.len() || (fixed == 0 && count > b.len() / 4) {
        return None;
    }
    let sizes: Vec<u32> = (0..count)
        .map(|i| {
            if fixed != 0 {
                Some(fixed)
            } else {
                be32(b, stsz.start + 12 + 4 * i)
            }
        })
        .collect::<Option<_>>()?;
    // Chunk offsets, and samples per chunk.
    let chunks: Vec<u64> = if let Some(c) = find(&stbl, b"stco") {
        (0..be32(b, c.start + 4)? as usize)
            .map(|i| be32(b, c.start + 8 + 4 * i).map(u64::from))
            .collect::<Option<_>>()?
    } else {
        let c = find(&stbl, b"co64")?;
        (0..be32(b, c.start + 4)? as usize)
            .map(|i| be64(b, c.start + 8 + 8 * i))
            .collect::<Option<_>>()?
    };
    let stsc = find(&stbl, b"stsc")?;
    let runs: Vec<(u32, u32)> = (0..be32(b, stsc.start + 4)? as usize)
        .map(|i| {
            Some((
                be32(b, stsc.start + 8 + 12 * i)?,
                be32(b, stsc.start + 12 + 12 * i)?,
            ))
        })
        .collect::<Option<_>>()?;
    let mut sample = 0usize;
    let ts = timescale as f64;
    for (c, &chunk_off) in chunks.iter().enumerate() {
        let chunk_no = c as u32 + 1;
        // The last run starting at or before this chunk (stsc is sorted by first chunk): a
        // binary search, so that many chunks and many runs stay cheap.
        let per = match runs.partition_point(|r| r.0 <= chunk_no) {
            0 => 1,
            i => runs[i - 1].1,
        };
        let mut off = chunk_off;
        for _ in 0..per {
            if sample >= count {
                break;
            }
            let (tick, d) = times.get(sample).copied().unwrap_or((tick, 0));
            tr.samples.push(Sample {
                offset: off,
                size: sizes[sample],
                time_s: tick as f64 / ts,
                duration_s: d as f64 / ts,
            });
            off += sizes[sample] as u64;
            sample += 1;
        }
    }
    Some(tr)
}

/// Reads one sample's bytes; a sample past the end of the file is an error naming it.
pub fn read_sample<R: Read + Seek>(
    r: &mut R,
    s: &Sample,
    file_len: u64,
    path: &Path,
) -> Result<Vec<u8>> {
    if s.offset.saturating_add(s.size as u64) > file_len {
        return Err(bad(
            path,
            Problem::value_noted(
                format!("the sample at media time {:.3} s", s.time_s),
                format!("at bytes {}..{}", s.offset, s.offset + s.size as u64),
                "past the file's end: the file is truncated",
                format!("within the file's {file_len} bytes"),
            ),
        ));
    }
    let mut buf = vec![0u8; s.size as usize];
    r.seek(SeekFrom::Start(s.offset))
        .map_err(|e| Error::io(path, e))?;
    r.read_exact(&mut buf).map_err(|e| Error::io(path, e))?;
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxed(kind: &[u8; 4], payload: &[u8]) -> Vec<u8> {
        let mut v = ((payload.len() + 8) as u32).to_be_bytes().to_vec();
        v.extend_from_slice(kind);
        v.extend_from_slice(payload);
        v
    }

    #[test]
    fn children_stop_at_a_box_that_does_not_fit() {
        let mut b = boxed(b"free", &[0; 4]);
        b.extend(boxed(b"moov", &[1, 2, 3]));
        b.extend_from_slice(&[0, 0, 0, 99, b'x', b'x', b'x', b'x']);
        let c = children(&b, 0, b.len());
        assert_eq!(c.len(), 2);
        assert_eq!(&c[1].kind, b"moov");
        assert_eq!(&b[c[1].start..c[1].end], &[1, 2, 3]);
    }

    #[test]
    fn a_file_without_moov_is_refused_as_cut_off() {
        let b = boxed(b"ftyp", b"isom");
        let mut f = b.clone();
        f.extend(boxed(b"mdat", &[0; 32]));
        let e = read_movie(&mut std::io::Cursor::new(f), Path::new("x.mp4")).unwrap_err();
        assert!(
            e.to_string().contains("has no moov box")
                && e.to_string().contains("(it has ftyp, mdat)"),
            "{e}"
        );
        let mut t = b;
        t.extend_from_slice(&[0, 0, 1, 0, b'm', b'd', b'a', b't', 0, 0]);
        let e = read_movie(&mut std::io::Cursor::new(t), Path::new("x.mp4")).unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
    }
}
