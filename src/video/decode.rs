//! One streaming pass over a video with ffmpeg-next: decode, pick the frame nearest each grid
//! time, turn it upright, scale it to a small grayscale square. Memory stays bounded: the loop
//! holds two decoded frames (by reference, no copies) whatever the video's length.

use super::picture::{centre_crop, orient, orientation_from_display_matrix, Gray, Orientation};
use super::sample::{Pick, Sampler};
use crate::error::{Error, Location, Result};
use ffmpeg_next as ff;
use serde::Serialize;
use std::path::Path;

/// How a frame is fitted into the square.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fit {
    /// Scale the whole frame to the square, changing its aspect: keeps the whole field of view,
    /// where side openings (the LEFT/RIGHT cues) are.
    #[default]
    Squash,
    /// Scale the short side to the square and cut the centre: keeps the aspect, loses the edges.
    Crop,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleOptions {
    pub fps: f64,
    pub size: u32,
    pub fit: Fit,
    /// A grid time gets no frame when the nearest decoded frame is further away than this.
    pub max_offset_s: f64,
    /// Also measure the image motion between successively decoded frames (for the sync
    /// estimate, `crate::sync`) into `VideoReport::motion`. Changes no frame.
    pub measure_motion: bool,
}

impl Default for SampleOptions {
    fn default() -> Self {
        SampleOptions {
            fps: 2.0,
            size: 128,
            fit: Fit::Squash,
            max_offset_s: 0.1,
            measure_motion: false,
        }
    }
}

/// What the pass found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VideoReport {
    pub codec: String,
    pub width: u32,
    pub height: u32,
    /// Clockwise degrees applied to show frames upright.
    pub rotation_cw: u16,
    pub hflip: bool,
    pub frames_decoded: u64,
    /// Presentation time of the first and last decoded frame, seconds from pts 0.
    pub first_pts_s: Option<f64>,
    pub last_pts_s: Option<f64>,
    /// Grid indices inside the video with no frame within `max_offset_s`.
    pub grid_without_frame: Vec<u32>,
    /// Grid indices that have a frame (wanted or not).
    pub grid_with_frame: Vec<u32>,
    /// With `measure_motion`: the pan between successively decoded frames.
    #[serde(skip)]
    pub motion: Vec<super::motion::MotionSample>,
}

fn bad(path: &Path, problem: String, fix: &str) -> Error {
    Error::input(Location::file(path), problem, fix)
}

/// Sets how much FFmpeg itself logs to stderr: its warnings with `verbose`, else nothing (every
/// failure comes back as an error naming the file).
pub fn set_ffmpeg_logging(verbose: bool) {
    let _ = ff::init();
    ff::util::log::set_level(if verbose {
        ff::util::log::Level::Warning
    } else {
        ff::util::log::Level::Quiet
    });
}

/// Decodes `path` once. For every grid index k (time k / fps from pts 0) that has a frame
/// within `max_offset_s` and for which `want(k)` holds, calls `sink(k, picture)` in order.
pub fn sample_video(
    path: &Path,
    o: &SampleOptions,
    want: impl Fn(u32) -> bool,
    mut sink: impl FnMut(u32, Gray) -> Result<()>,
) -> Result<VideoReport> {
    ff::init().map_err(|e| bad(path, format!("ffmpeg failed to initialise: {e}"), ""))?;
    if !path.is_file() {
        return Err(bad(
            path,
            "video file does not exist".into(),
            "fix video.path in session.json",
        ));
    }
    let mut ictx = ff::format::input(path).map_err(|e| {
        bad(
            path,
            format!("not a readable video container ({e})"),
            "check that the file is a complete MP4/MOV/MKV video",
        )
    })?;
    let stream = ictx.streams().best(ff::media::Type::Video).ok_or_else(|| {
        bad(
            path,
            "the file has no video stream".into(),
            "name a video file in session.json",
        )
    })?;
    let index = stream.index();
    let tb = stream.time_base();
    let tb_s = tb.numerator() as f64 / tb.denominator() as f64;
    let orientation = stream
        .side_data()
        .find(|sd| sd.kind() == ff::codec::packet::side_data::Type::DisplayMatrix)
        .and_then(|sd| {
            let d = sd.data();
            (d.len() >= 36).then(|| {
                let mut m = [0i32; 9];
                for (i, v) in m.iter_mut().enumerate() {
                    *v = i32::from_ne_bytes(d[4 * i..4 * i + 4].try_into().unwrap());
                }
                orientation_from_display_matrix(&m)
            })
        })
        .unwrap_or_default();
    let duration_s = (stream.duration() > 0).then(|| stream.duration() as f64 * tb_s);
    let params = stream.parameters();
    let codec_id = params.id();
    if ff::codec::decoder::find(codec_id).is_none() {
        return Err(bad(
            path,
            format!("unsupported video codec {codec_id:?}: this FFmpeg has no decoder for it"),
            "re-encode the video to H.264 or HEVC",
        ));
    }
    let mut ctx = ff::codec::context::Context::from_parameters(params)
        .map_err(|e| bad(path, format!("cannot read the codec parameters: {e}"), ""))?;
    ctx.set_threading(ff::codec::threading::Config {
        kind: ff::codec::threading::Type::Frame,
        count: 0,
        ..Default::default()
    });
    let mut dec = ctx.decoder().video().map_err(|e| {
        bad(
            path,
            format!("cannot open the {codec_id:?} decoder: {e}"),
            "re-encode the video to H.264",
        )
    })?;

    let mut report = VideoReport {
        codec: format!("{codec_id:?}").to_lowercase(),
        width: dec.width(),
        height: dec.height(),
        rotation_cw: orientation.clockwise,
        hflip: orientation.hflip,
        frames_decoded: 0,
        first_pts_s: None,
        last_pts_s: None,
        grid_without_frame: Vec::new(),
        grid_with_frame: Vec::new(),
        motion: Vec::new(),
    };
    let mut meter = o
        .measure_motion
        .then(|| super::motion::MotionMeter::new(orientation));
    let mut sampler = Sampler::new(o.fps, o.max_offset_s);
    let mut scaler = Scaler::new(o, orientation);
    let mut prev = ff::frame::Video::empty();
    let mut cur = ff::frame::Video::empty();
    let mut prev_t: Option<f64> = None;
    let mut picks = Vec::new();

    let corrupt = |e: ff::Error| {
        bad(
            path,
            format!("corrupt or truncated video data ({e})"),
            "re-export or re-copy the video; the file is damaged",
        )
    };
    let mut handle = |dec: &mut ff::decoder::Video,
                      prev: &mut ff::frame::Video,
                      cur: &mut ff::frame::Video,
                      prev_t: &mut Option<f64>,
                      report: &mut VideoReport|
     -> Result<()> {
        loop {
            match dec.receive_frame(cur) {
                Ok(()) => {}
                Err(ff::Error::Eof) => return Ok(()),
                Err(ff::Error::Other { errno }) if errno == ff::error::EAGAIN => return Ok(()),
                Err(e) => return Err(corrupt(e)),
            }
            let Some(ts) = cur.timestamp().or(cur.pts()) else {
                continue;
            };
            let t = ts as f64 * tb_s;
            if prev_t.is_some_and(|p| t <= p) {
                continue;
            }
            // Every decoded frame passes here once, in presentation order: per-frame observers
            // (the motion meter) go here.
            if let Some(m) = meter.as_mut() {
                m.push(t, cur);
            }
            report.frames_decoded += 1;
            report.first_pts_s.get_or_insert(t);
            report.last_pts_s = Some(t);
            picks.clear();
            sampler.on_frame(*prev_t, t, &mut picks);
            for &(k, pick) in &picks {
                report.grid_with_frame.push(k);
                if want(k) {
                    let f = if pick == Pick::Prev { &*prev } else { &*cur };
                    sink(k, scaler.convert(f, path)?)?;
                }
            }
            std::mem::swap(prev, cur);
            *prev_t = Some(t);
        }
    };

    loop {
        // A fresh packet each time: av_read_frame does not release the previous packet's data,
        // so reusing one would leak every packet of the file.
        let mut packet = ff::Packet::empty();
        match packet.read(&mut ictx) {
            Ok(()) => {}
            Err(ff::Error::Eof) => break,
            Err(e) => return Err(corrupt(e)),
        }
        if packet.stream() != index {
            continue;
        }
        dec.send_packet(&packet).map_err(corrupt)?;
        handle(&mut dec, &mut prev, &mut cur, &mut prev_t, &mut report)?;
    }
    dec.send_eof().map_err(corrupt)?;
    handle(&mut dec, &mut prev, &mut cur, &mut prev_t, &mut report)?;
    picks.clear();
    sampler.on_end(prev_t, &mut picks);
    for &(k, _) in &picks {
        report.grid_with_frame.push(k);
        if want(k) {
            sink(k, scaler.convert(&prev, path)?)?;
        }
    }
    report.grid_without_frame = std::mem::take(&mut sampler.missing);
    if let Some(m) = meter {
        report.motion = m.samples;
    }

    if report.frames_decoded == 0 {
        return Err(bad(
            path,
            "no frame could be decoded".into(),
            "the video is empty or damaged",
        ));
    }
    if let (Some(d), Some(last)) = (duration_s, report.last_pts_s) {
        // The container promises `d` seconds; decoding that stops well short means lost data.
        if last + 1.0 < d {
            return Err(bad(
                path,
                format!(
                    "truncated video: frames stop at {last:.2} s but the container says {d:.2} s"
                ),
                "re-copy the complete file",
            ));
        }
    }
    Ok(report)
}

/// Converts decoded frames to upright grayscale squares, reusing one swscale context while the
/// input format and size stay the same.
struct Scaler {
    size: u32,
    fit: Fit,
    orientation: Orientation,
    ctx: Option<(ff::format::Pixel, u32, u32, ff::software::scaling::Context)>,
    out: ff::frame::Video,
}

impl Scaler {
    fn new(o: &SampleOptions, orientation: Orientation) -> Scaler {
        Scaler {
            size: o.size,
            fit: o.fit,
            orientation,
            ctx: None,
            out: ff::frame::Video::empty(),
        }
    }

    /// Output size before rotation and cropping.
    fn target(&self, w: u32, h: u32) -> (u32, u32) {
        match self.fit {
            Fit::Squash => (self.size, self.size),
            Fit::Crop => {
                let s = self.size as f64;
                if w >= h {
                    (
                        ((s * w as f64 / h as f64).round() as u32).max(self.size),
                        self.size,
                    )
                } else {
                    (
                        self.size,
                        ((s * h as f64 / w as f64).round() as u32).max(self.size),
                    )
                }
            }
        }
    }

    fn convert(&mut self, f: &ff::frame::Video, path: &Path) -> Result<Gray> {
        let (fmt, w, h) = (f.format(), f.width(), f.height());
        let (tw, th) = self.target(w, h);
        let stale = !matches!(&self.ctx, Some((a, b, c, _)) if *a == fmt && *b == w && *c == h);
        if stale {
            let ctx = ff::software::scaling::Context::get(
                fmt,
                w,
                h,
                ff::format::Pixel::GRAY8,
                tw,
                th,
                ff::software::scaling::Flags::AREA,
            )
            .map_err(|e| {
                bad(
                    path,
                    format!("cannot scale {fmt:?} {w}x{h} frames: {e}"),
                    "",
                )
            })?;
            self.ctx = Some((fmt, w, h, ctx));
        }
        let (_, _, _, ctx) = self.ctx.as_mut().unwrap();
        ctx.run(f, &mut self.out)
            .map_err(|e| bad(path, format!("scaling failed: {e}"), ""))?;
        let stride = self.out.stride(0);
        let data = self.out.data(0);
        let mut g = Gray::new(tw as usize, th as usize);
        for y in 0..th as usize {
            g.data[y * tw as usize..(y + 1) * tw as usize]
                .copy_from_slice(&data[y * stride..y * stride + tw as usize]);
        }
        let g = orient(&g, self.orientation);
        Ok(match self.fit {
            Fit::Squash => g,
            Fit::Crop => centre_crop(&g, self.size as usize),
        })
    }
}
