//! Test-pattern video: every frame shows its own frame number as a 4×4 grid of bright (1) and
//! dark (0) cells, least significant bit top-left, row by row. A faint left-to-right ramp in
//! every cell makes the picture asymmetric, so a wrong rotation shows.
//!
//! Encoded in-process with ffmpeg-next (MPEG-4 Part 2, which every FFmpeg build has) into MP4.

use crate::error::{Error, Result};
use ffmpeg_next as ff;
use std::path::Path;

/// Bits in the frame-number code.
pub const CODE_BITS: u32 = 16;

#[derive(Debug, Clone, PartialEq)]
pub struct TestVideo {
    pub width: u32,
    pub height: u32,
    /// Frame rate as a fraction, e.g. 30000/1001.
    pub rate: (i32, i32),
    pub duration_s: f64,
    /// Drop every n-th frame (n ≥ 2) to make the frame rate variable.
    pub drop_every: Option<u32>,
    pub bit_rate: usize,
    /// Instead of the frame-number code, a panorama seen through the camera's heading.
    pub pan: Option<Pan>,
}

/// A panning scene: frame n shows the panorama from `heading_deg[n]`, so that the picture moves
/// left by `px_per_deg` pixels per degree the camera turns right.
#[derive(Debug, Clone, PartialEq)]
pub struct Pan {
    pub heading_deg: Vec<f64>,
    pub px_per_deg: f64,
}

/// The luma of the panorama at world column `u` (pixels) and row `y` of `h`: vertical bars of
/// several incommensurate widths, brighter in the middle band, so that every shift is
/// distinct.
pub fn panorama(u: f64, y: u32, h: u32) -> u8 {
    let tau = std::f64::consts::TAU;
    let v = 40.0 * (u / 23.3 * tau).sin()
        + 30.0 * (u / 57.1 * tau + 1.0).sin()
        + 25.0 * (u / 131.7 * tau + 2.0).sin();
    let band = if (h / 4..3 * h / 4).contains(&y) {
        1.0
    } else {
        0.4
    };
    (128.0 + band * v).round().clamp(0.0, 255.0) as u8
}

impl Default for TestVideo {
    fn default() -> Self {
        TestVideo {
            width: 320,
            height: 240,
            rate: (30000, 1001),
            duration_s: 10.0,
            drop_every: None,
            bit_rate: 1_500_000,
            pan: None,
        }
    }
}

/// The luma value of pixel (x, y) of frame `n`.
pub fn pattern(n: u32, x: u32, y: u32, w: u32, h: u32) -> u8 {
    let (cx, cy) = (x * 4 / w, y * 4 / h);
    let bit = (n >> (cy * 4 + cx)) & 1;
    let ramp = (x % (w / 4)) * 40 / (w / 4);
    if bit == 1 {
        (200 + ramp) as u8
    } else {
        (20 + ramp) as u8
    }
}

/// Reads the frame number back from a grayscale picture of any size (the mean of each cell's
/// centre quarter against mid-grey).
pub fn read_code(data: &[u8], w: usize, h: usize) -> u32 {
    let mut n = 0;
    for cell in 0..CODE_BITS as usize {
        let (cx, cy) = (cell % 4, cell / 4);
        let (x0, x1) = (cx * w / 4 + w / 16, (cx + 1) * w / 4 - w / 16);
        let (y0, y1) = (cy * h / 4 + h / 16, (cy + 1) * h / 4 - h / 16);
        let mut sum = 0u64;
        for y in y0..y1 {
            for x in x0..x1 {
                sum += data[y * w + x] as u64;
            }
        }
        if sum / ((x1 - x0) * (y1 - y0)) as u64 > 127 {
            n |= 1 << cell;
        }
    }
    n
}

/// Writes the video and returns (frame number, presentation time in seconds) of every frame.
pub fn write_test_video(path: &Path, v: &TestVideo) -> Result<Vec<(u32, f64)>> {
    let err = |what: &'static str, e: ff::Error| Error::write_doing(path, what, e);
    ff::init().map_err(|e| err("ffmpeg init", e))?;
    let mut octx = ff::format::output(path).map_err(|e| err("open output", e))?;
    let codec = ff::encoder::find(ff::codec::Id::MPEG4)
        .ok_or_else(|| Error::write(path, "FFmpeg has no MPEG-4 encoder"))?;
    let global_header = octx
        .format()
        .flags()
        .contains(ff::format::Flags::GLOBAL_HEADER);
    // Timestamps count 1/30000 s ticks for NTSC rates, else 1/1000 s.
    let tb = ff::Rational::new(1, v.rate.0.max(1000));
    let mut enc = ff::codec::context::Context::new_with_codec(codec)
        .encoder()
        .video()
        .map_err(|e| err("encoder", e))?;
    enc.set_width(v.width);
    enc.set_height(v.height);
    enc.set_format(ff::format::Pixel::YUV420P);
    enc.set_time_base(tb);
    enc.set_frame_rate(Some(ff::Rational::new(v.rate.0, v.rate.1)));
    enc.set_bit_rate(v.bit_rate);
    enc.set_gop(30);
    if global_header {
        enc.set_flags(ff::codec::Flags::GLOBAL_HEADER);
    }
    let mut enc = enc.open_as(codec).map_err(|e| err("open encoder", e))?;
    let stream_tb = {
        let mut ost = octx.add_stream(codec).map_err(|e| err("add stream", e))?;
        ost.set_parameters(&enc);
        ost.set_time_base(tb);
        ost.index()
    };
    octx.write_header().map_err(|e| err("write header", e))?;
    let ost_tb = octx.stream(stream_tb).unwrap().time_base();

    let mut frame = ff::frame::Video::new(ff::format::Pixel::YUV420P, v.width, v.height);
    let mut written = Vec::new();
    let mut packet = ff::Packet::empty();
    let ticks_per_frame = tb.denominator() as f64 * v.rate.1 as f64 / v.rate.0 as f64;
    let mut drain =
        |enc: &mut ff::encoder::Video, octx: &mut ff::format::context::Output| -> Result<()> {
            while enc.receive_packet(&mut packet).is_ok() {
                packet.set_stream(stream_tb);
                // Without a duration the muxer's edit list would cut the last frame.
                packet.set_duration(ticks_per_frame.round() as i64);
                packet.rescale_ts(tb, ost_tb);
                packet
                    .write_interleaved(octx)
                    .map_err(|e| err("write packet", e))?;
            }
            Ok(())
        };
    let n_frames = (v.duration_s * v.rate.0 as f64 / v.rate.1 as f64).round() as u32;
    for n in 0..n_frames {
        if v.drop_every.is_some_and(|d| n % d == d - 1) {
            continue;
        }
        let (w, h) = (v.width, v.height);
        let stride = frame.stride(0);
        let y = frame.data_mut(0);
        let view = v.pan.as_ref().map(|p| {
            let h = p.heading_deg.get(n as usize).copied().unwrap_or(0.0);
            (h * p.px_per_deg, p)
        });
        for row in 0..h {
            for col in 0..w {
                y[row as usize * stride + col as usize] = match view {
                    Some((u0, _)) => panorama(col as f64 + u0, row, h),
                    None => pattern(n, col, row, w, h),
                };
            }
        }
        for plane in 1..3 {
            frame.data_mut(plane).fill(128);
        }
        let pts = (n as f64 * ticks_per_frame).round() as i64;
        frame.set_pts(Some(pts));
        enc.send_frame(&frame).map_err(|e| err("encode", e))?;
        drain(&mut enc, &mut octx)?;
        written.push((
            n,
            pts as f64 * tb.numerator() as f64 / tb.denominator() as f64,
        ));
    }
    enc.send_eof().map_err(|e| err("encode", e))?;
    drain(&mut enc, &mut octx)?;
    octx.write_trailer().map_err(|e| err("write trailer", e))?;
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn code_round_trips_at_any_size() {
        for n in [0u32, 1, 2, 1000, 65535, 0b1010_0101_1100_0011] {
            for (w, h) in [(320u32, 240u32), (128, 128), (64, 48)] {
                let data: Vec<u8> = (0..h)
                    .flat_map(|y| (0..w).map(move |x| pattern(n, x, y, w, h)))
                    .collect();
                assert_eq!(read_code(&data, w as usize, h as usize), n);
            }
        }
    }
}
