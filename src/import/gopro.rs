//! GoPro recordings: the GPMF telemetry track of the camera's MP4 files (see [`super::gpmf`])
//! becomes sensors.csv and gps.csv, and the video track the session's video, on the same clock.
//!
//! - **Times.** Each stream's samples are spread between its `STMP` timestamps (µs) of
//!   consecutive payloads, which run on the MP4 media timeline (measured on the real GoPro MAX
//!   clip: 80.6–84.5 ms after each payload's MP4 time, a steady sensor latency). Without `STMP`
//!   (HERO5/6) they are spread over each payload's MP4 duration. A chapter whose `STMP` does not
//!   start near its own media time 0 (a continuing clock) has its start on that clock
//!   subtracted: its `STMP` offset less the first chapter's latency, rounded to whole frames. Chapter k's times are offset by the video durations
//!   of chapters 1..k−1.
//! - **Axes.** `ORIN` gives each channel's camera axis (X, Y, Z; lower case negated); cameras
//!   without it (HERO5–7, Fusion) use their documented data order. The canonical device frame
//!   of sensors.csv is a phone's, with the lens as its back camera: x = −X (right), y = Z (up),
//!   z = Y (towards the walker), so the optical axis is `-z`, the session's `forward_axis`.
//! - **GPS.** `GPS5` (lat, lon, alt, 2D speed, 3D speed) of payloads with a 3D fix (`GPSF` 3);
//!   `accuracy_m` = DOP × 5 m, DOP being `GPSP` / 100.
//! - **Start.** The median over fixed payloads of `GPSU` (UTC) minus the GPS stream's payload
//!   time; else `--start-time`; else the MP4 creation time (the camera's clock, often local time).
//!
//! The derivations and the measurements behind them are in docs/import.md.

use super::gpmf::{self, Stream};
use super::mp4::{self, Track};
use crate::error::{Error, Location, Problem, Result};
use crate::session::{gps, Sensors};
use crate::warning::Warning;
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

/// Nominal ranging error of a consumer GPS receiver (UERE), m: `accuracy_m` = DOP × this.
pub const UERE_M: f64 = 5.0;

/// Where the start time came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StartSource {
    /// GPS UTC time (`GPSU`) of payloads with a fix.
    Gpsu,
    /// `--start-time`.
    Flag,
    /// The MP4 `mvhd` creation time: the camera's clock, often local time.
    CreationTime,
}

/// How the axis order of the IMU channels was established.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AxesFrom {
    /// The stream's `ORIN`.
    Orin,
    /// The camera model's documented data order (no `ORIN`).
    Model,
}

/// One input file of the session.
#[derive(Debug, Clone, Serialize)]
pub struct Chapter {
    pub path: PathBuf,
    /// Duration of its video track (s).
    pub video_duration_s: f64,
    /// Where its media time 0 falls on the session's media timeline (s).
    pub offset_s: f64,
    /// GPMF payloads read.
    pub payloads: usize,
}

/// A GoPro recording, read.
#[derive(Debug)]
pub struct GoproImport {
    /// Canonical sensors, Unix times, on the gyroscope's time base.
    pub sensors: Sensors,
    /// gps.csv's rows: the fixes with a 3D fix, in time order.
    pub gps: Vec<gps::Row>,
    /// GPS5 samples left out: payloads without a 3D fix, zero or out-of-range positions.
    pub gps_dropped: usize,
    /// Unix time of the session's media time 0 (the first chapter's first video frame).
    pub start_time: f64,
    pub start_source: StartSource,
    pub camera: String,
    pub axes_from: AxesFrom,
    pub chapters: Vec<Chapter>,
    pub warnings: Vec<Warning>,
}

fn bad(path: &Path, problem: Problem, fix: &str) -> Error {
    Error::input(Location::file(path), problem, fix)
}

/// GoPro's chapter file name: two letters, 2-digit chapter, 4-digit file number (GX010042.MP4).
fn chapter_name(p: &Path) -> Option<(u32, String)> {
    let stem = p.file_stem()?.to_str()?;
    let b = stem.as_bytes();
    if b.len() != 8 || !b[..2].iter().all(u8::is_ascii_alphabetic) {
        return None;
    }
    if !b[2..].iter().all(u8::is_ascii_digit) {
        return None;
    }
    Some((stem[2..4].parse().ok()?, stem[4..].to_string()))
}

/// The files in chapter order. Files named as GoPro names chapters (GX010042.MP4,
/// GX020042.MP4, ...) are sorted by chapter and must be one recording with no chapter
/// missing; other names keep the order given.
pub fn order_chapters(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let named: Option<Vec<(u32, String)>> = paths.iter().map(|p| chapter_name(p)).collect();
    let Some(named) = named.filter(|_| paths.len() > 1) else {
        return Ok(paths.to_vec());
    };
    let mut v: Vec<(u32, String, PathBuf)> = named
        .into_iter()
        .zip(paths)
        .map(|((c, f), p)| (c, f, p.clone()))
        .collect();
    v.sort_by_key(|a| a.0);
    if let Some(w) = v.windows(2).find(|w| w[0].1 != w[1].1) {
        return Err(bad(
            &w[1].2,
            Problem::value_noted(
                "its file number",
                &w[1].1,
                "so these are chapters of different recordings",
                format!("{}, that of {}", w[0].1, w[0].2.display()),
            ),
            "import each recording (the last four digits of the name) as its own session",
        ));
    }
    for (i, (c, _, p)) in v.iter().enumerate() {
        let want = v[0].0 + i as u32;
        if *c != want {
            return Err(bad(
                p,
                Problem::value_noted(
                    "its chapter",
                    format!("{c:02}"),
                    format!("but chapter {want:02} is not among the files given"),
                    format!("chapter {want:02} before it"),
                ),
                "pass every chapter of the recording",
            ));
        }
    }
    if v[0].0 != 1 {
        return Err(bad(
            &v[0].2,
            Problem::value_noted(
                "the first chapter given",
                format!("{:02}", v[0].0),
                "so chapter 01 is missing",
                "01",
            ),
            "pass every chapter of the recording, from chapter 01",
        ));
    }
    Ok(v.into_iter().map(|x| x.2).collect())
}

/// One stream's payloads on one chapter's media timeline: (payload time, payload duration,
/// the stream).
type Payloads = Vec<(f64, f64, Stream)>;
/// A canonical sample at a session media time.
type Timed = (f64, Vector3<f64>);
/// A GPS5 sample at a session media time, with its payload's GPSF and GPSP.
type GpsSample = (f64, Vec<f64>, Option<u32>, Option<u32>);

/// Reads the chapters, in order, into one session.
pub fn import(paths: &[PathBuf], start_flag: Option<f64>) -> Result<GoproImport> {
    let mut s = Gathered::new();
    for path in paths {
        s.read_chapter(path)?;
    }
    let mut warnings = Vec::new();
    warnings.extend(s.mag_note);
    let (start_time, start_source) = choose_start(
        &mut s.gpsu,
        start_flag,
        s.creation_time,
        paths,
        &mut warnings,
    )?;
    let sensors = assemble(
        &mut s.acc,
        &mut s.gyr,
        &mut s.mag,
        start_time,
        &mut warnings,
    )?;
    let (gps, gps_dropped) = gps_rows(&s.gps, start_time);
    Ok(GoproImport {
        sensors,
        gps,
        gps_dropped,
        start_time,
        start_source,
        camera: s.camera,
        axes_from: s.axes_from,
        chapters: s.chapters,
        warnings,
    })
}

/// What the chapters read so far hold, on the session's media timeline.
struct Gathered {
    chapters: Vec<Chapter>,
    acc: Vec<Timed>,
    gyr: Vec<Timed>,
    mag: Vec<Timed>,
    gps: Vec<GpsSample>,
    /// `GPSU` minus the session media time, per payload with a 3D fix.
    gpsu: Vec<f64>,
    /// The first device name a stream gives.
    camera: String,
    /// How the last chapter's accelerometer axes were established.
    axes_from: AxesFrom,
    /// The first chapter's MP4 creation time that is set.
    creation_time: Option<f64>,
    /// The first chapter's `STMP` latency (0 when its clock runs on from elsewhere).
    latency: Option<f64>,
    /// Where the next chapter's media time 0 falls on the session's timeline (s).
    offset: f64,
    /// Why the magnetometer is left out, if it is.
    mag_note: Option<Warning>,
}

/// One chapter's GPMF streams, by key, and where they go on the session's timeline.
struct ChapterStreams<'a> {
    path: &'a Path,
    per: BTreeMap<[u8; 4], Payloads>,
    /// The chapter's offset on the session's media timeline (s).
    offset: f64,
    /// The chapter's clock shift ([`Gathered::clock_shift`]).
    shift: f64,
}

impl Gathered {
    /// Nothing read yet.
    fn new() -> Self {
        Gathered {
            chapters: Vec::new(),
            acc: Vec::new(),
            gyr: Vec::new(),
            mag: Vec::new(),
            gps: Vec::new(),
            gpsu: Vec::new(),
            camera: String::new(),
            axes_from: AxesFrom::Orin,
            creation_time: None,
            latency: None,
            offset: 0.0,
            mag_note: None,
        }
    }

    /// Reads one chapter file and appends its samples, after those of the chapters before.
    fn read_chapter(&mut self, path: &Path) -> Result<()> {
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let mut r = BufReader::new(file);
        let movie = mp4::read_movie(&mut r, path)?;
        self.creation_time = self.creation_time.or(movie.creation_time);
        let tracks = mp4::tracks(&movie.moov, path)?;
        let (video, frame) = video_duration(&tracks).ok_or_else(|| {
            bad(
                path,
                Problem::lacks("video track"),
                "pass the camera's MP4 files",
            )
        })?;
        let meta = gpmd_track(&tracks, path)?;
        let per = read_streams(&mut r, meta, movie.file_len, path, &mut self.camera)?;
        let shift = self.clock_shift(per.get(b"GYRO"), frame);
        let ch = ChapterStreams {
            path,
            per,
            offset: self.offset,
            shift,
        };
        self.add_imu(&ch)?;
        self.add_gps(&ch);
        self.chapters.push(Chapter {
            path: path.to_path_buf(),
            video_duration_s: video,
            offset_s: self.offset,
            payloads: meta.samples.len(),
        });
        self.offset += video;
        Ok(())
    }

    /// The shift (s) taking a chapter's `STMP` clock that runs on across chapters to its own.
    fn clock_shift(&mut self, gyro: Option<&Payloads>, frame: f64) -> f64 {
        let chapter_latency = gyro.and_then(stmp_offset);
        if self.latency.is_none() {
            self.latency = Some(chapter_latency.filter(|c| c.abs() <= 1.0).unwrap_or(0.0));
        }
        // A clock that runs on across chapters: subtract the chapter's start on it, a whole
        // number of frames (chapters start on a frame).
        match chapter_latency {
            Some(c) if c.abs() > 1.0 => {
                let start = c - self.latency.unwrap_or(0.0);
                -(start / frame).round() * frame
            }
            _ => 0.0,
        }
    }

    /// Appends the chapter's IMU samples; Err when it lacks accelerometer or gyroscope ones.
    fn add_imu(&mut self, ch: &ChapterStreams) -> Result<()> {
        let ((a, from), (g, _)) = (
            ch.imu(b"ACCL", &self.camera)?,
            ch.imu(b"GYRO", &self.camera)?,
        );
        self.axes_from = from;
        if a.is_empty() || g.is_empty() {
            return Err(bad(
                ch.path,
                Problem::value(
                    "its telemetry's count of accelerometer and gyroscope samples",
                    format!("{} and {}", a.len(), g.len()),
                    "some of each",
                ),
                "turn on the camera's telemetry (GPS and sensors) and record again",
            ));
        }
        self.acc.extend(a);
        self.gyr.extend(g);
        if let Some(p) = ch.per.get(b"MAGN") {
            if p.iter().all(|x| x.2.elems == 3) {
                self.mag.extend(ch.imu(b"MAGN", &self.camera)?.0);
            } else {
                self.mag_note = Some(Warning::MagnetometerLeftOut {
                    values_per_sample: p[0].2.elems,
                });
            }
        }
        Ok(())
    }

    /// Appends the chapter's GPS5 samples, and the `GPSU` offsets of its payloads with a 3D fix.
    fn add_gps(&mut self, ch: &ChapterStreams) {
        let Some(p) = ch.per.get(b"GPS5") else {
            return;
        };
        let (offset, shift) = (ch.offset, ch.shift);
        for (t0, _, st) in p {
            if let (Some(u), Some(3)) = (st.gpsu.as_deref().and_then(gpsu_unix), st.gpsf) {
                let t = st.stmp_us.map_or(*t0, |us| us as f64 / 1e6 + shift);
                self.gpsu.push(u - (offset + t));
            }
        }
        for (t, v, i) in timed(p) {
            let st = &p[i].2;
            self.gps.push((offset + shift + t, v, st.gpsf, st.gpsp));
        }
    }
}

impl ChapterStreams<'_> {
    /// One IMU stream's canonical samples at session media times, and where its axes came from.
    fn imu(&self, key: &[u8; 4], camera: &str) -> Result<(Vec<Timed>, AxesFrom)> {
        let Some(p) = self.per.get(key) else {
            return Ok((Vec::new(), AxesFrom::Orin));
        };
        let (map, from) = axis_map(p, camera, self.path, key)?;
        let v = timed(p)
            .into_iter()
            .map(|(t, v, _)| (self.offset + self.shift + t, canonical(&v, map)))
            .collect();
        Ok((v, from))
    }
}

/// The file's GPMF telemetry track; Err naming the tracks it has when there is none.
fn gpmd_track<'t>(tracks: &'t [Track], path: &Path) -> Result<&'t Track> {
    tracks.iter().find(|t| &t.format == b"gpmd").ok_or_else(|| {
        bad(
            path,
            Problem::Lacks {
                what: "GPMF telemetry track (a 'gpmd' sample entry)".into(),
                have: tracks
                    .iter()
                    .map(|t| {
                        format!(
                            "{}/{}",
                            String::from_utf8_lossy(&t.handler),
                            String::from_utf8_lossy(&t.format)
                        )
                    })
                    .collect(),
            },
            "pass the file as the camera wrote it: editors and GoPro Quik exports drop the telemetry",
        )
    })
}

/// The GPMF track's streams by key, in payload order; fills an empty `camera` from them.
fn read_streams(
    r: &mut BufReader<File>,
    meta: &Track,
    file_len: u64,
    path: &Path,
    camera: &mut String,
) -> Result<BTreeMap<[u8; 4], Payloads>> {
    let mut per: BTreeMap<[u8; 4], Payloads> = Default::default();
    for s in &meta.samples {
        let bytes = mp4::read_sample(r, s, file_len, path)?;
        let streams = gpmf::parse_payload(&bytes).map_err(|e| {
            bad(
                path,
                Problem::unreadable(
                    format!("a well-formed GPMF payload at media time {:.3} s", s.time_s),
                    e,
                ),
                "pass the camera's original file; a damaged card may need GoPro's repair tool",
            )
        })?;
        for st in streams {
            if camera.is_empty() {
                *camera = st.device.clone().unwrap_or_default();
            }
            per.entry(st.key)
                .or_default()
                .push((s.time_s, s.duration_s, st));
        }
    }
    Ok(per)
}

/// The start time and its source: median `GPSU`, else `--start-time`, else MP4 creation time.
fn choose_start(
    gpsu: &mut [f64],
    start_flag: Option<f64>,
    creation_time: Option<f64>,
    paths: &[PathBuf],
    warnings: &mut Vec<Warning>,
) -> Result<(f64, StartSource)> {
    Ok(if let Some(t) = median(gpsu) {
        if let Some(f) = start_flag {
            warnings.push(Warning::StartTimeReplaced { flag: f, gps: t });
            (f, StartSource::Flag)
        } else {
            (t, StartSource::Gpsu)
        }
    } else if let Some(f) = start_flag {
        (f, StartSource::Flag)
    } else if let Some(c) = creation_time {
        warnings.push(Warning::StartFromCreationTime { creation_time: c });
        (c, StartSource::CreationTime)
    } else {
        return Err(bad(
            &paths[0],
            Problem::lacks("GPS fix and no MP4 creation time, so the start time is unknown"),
            "pass --start-time TIME",
        ));
    })
}

/// The video track's duration and its first frame's duration (s).
fn video_duration(tracks: &[Track]) -> Option<(f64, f64)> {
    let v = tracks.iter().find(|t| &t.handler == b"vide")?;
    let last = v.samples.last()?;
    let frame = v.samples[0].duration_s;
    (frame > 0.0).then_some((last.time_s + last.duration_s, frame))
}

/// The median of `STMP` − payload time (s) over the payloads that have `STMP`.
fn stmp_offset(p: &Payloads) -> Option<f64> {
    let mut d: Vec<f64> = p
        .iter()
        .filter_map(|(t, _, s)| s.stmp_us.map(|u| u as f64 / 1e6 - t))
        .collect();
    median(&mut d)
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// The samples of one stream's payloads with their media times and payload index: spread
/// evenly from each payload's first-sample time (`STMP`, else the payload's MP4 time) to the
/// next payload's.
fn timed(p: &Payloads) -> Vec<(f64, Vec<f64>, usize)> {
    let starts: Vec<f64> = p
        .iter()
        .map(|(t, _, s)| s.stmp_us.map_or(*t, |u| u as f64 / 1e6))
        .collect();
    let mut out = Vec::new();
    let mut rate = None;
    for (i, (_, dur, s)) in p.iter().enumerate() {
        let n = s.len();
        if n == 0 {
            continue;
        }
        let span = match starts.get(i + 1) {
            Some(next) if *next > starts[i] => next - starts[i],
            _ => rate.map_or(*dur, |r: f64| n as f64 * r),
        };
        let step = span / n as f64;
        if starts.get(i + 1).is_some() {
            rate = Some(step);
        }
        for j in 0..n {
            out.push((starts[i] + j as f64 * step, s.scaled(j), i));
        }
    }
    out
}

/// The documented data order of cameras that write no `ORIN` (gpmf-parser README).
fn model_order(camera: &str) -> Option<&'static str> {
    let c = camera.to_ascii_uppercase();
    if c.contains("HERO5") || c == "CAMERA" {
        Some("ZXY")
    } else if c.contains("HERO6") || c.contains("HERO7") {
        Some("YxZ")
    } else if c.contains("FUSION") {
        Some("yXZ")
    } else {
        None
    }
}

/// The channel map of a stream (from its `ORIN`, else from the camera model).
fn axis_map(
    p: &Payloads,
    camera: &str,
    path: &Path,
    key: &[u8; 4],
) -> Result<([(usize, f64); 3], AxesFrom)> {
    let s = &p[0].2;
    let name = String::from_utf8_lossy(key);
    if s.elems != 3 {
        return Err(bad(
            path,
            Problem::value(format!("{name}'s values per sample"), s.elems, "3"),
            "",
        ));
    }
    if let Some(o) = &s.orin {
        return gpmf::orin_map(o)
            .map(|m| (m, AxesFrom::Orin))
            .ok_or_else(|| {
                bad(
                    path,
                    Problem::value(
                        format!("{name}'s ORIN"),
                        format!("{o:?}"),
                        "each of X, Y and Z once",
                    ),
                    "",
                )
            });
    }
    let order = model_order(camera).ok_or_else(|| {
        bad(
            path,
            Problem::value_noted(
                "the camera",
                format!("{camera:?}"),
                format!("whose data order is not known, and {name} has no ORIN"),
                "a known camera (HERO5–7, Fusion) or an ORIN",
            ),
            "report the camera model; HERO5–7 and Fusion are known",
        )
    })?;
    Ok((
        gpmf::orin_map(order).expect("known orders are valid"),
        AxesFrom::Model,
    ))
}

/// A camera-frame sample in the canonical frame: x = −X, y = Z, z = Y.
fn canonical(v: &[f64], map: [(usize, f64); 3]) -> Vector3<f64> {
    let mut cam = [0.0; 3];
    for (i, (axis, sign)) in map.iter().enumerate() {
        cam[*axis] = sign * v[i];
    }
    Vector3::new(-cam[0], cam[2], cam[1])
}

/// Linear interpolation of `v` (sorted by time) at `t`; `None` outside its span.
fn interp(v: &[Timed], t: f64) -> Option<Vector3<f64>> {
    let i = v.partition_point(|x| x.0 < t);
    if i == 0 {
        return (v.first()?.0 == t).then(|| v[0].1);
    }
    let (a, b) = (v[i - 1], *v.get(i)?);
    let w = if b.0 > a.0 {
        (t - a.0) / (b.0 - a.0)
    } else {
        0.0
    };
    Some(a.1 + (b.1 - a.1) * w)
}

/// Sensors on the gyroscope's time base: acceleration (and field) interpolated at its times;
/// gyroscope samples outside the other streams' spans are left out.
fn assemble(
    acc: &mut Vec<Timed>,
    gyr: &mut Vec<Timed>,
    mag: &mut Vec<Timed>,
    start: f64,
    warnings: &mut Vec<Warning>,
) -> Result<Sensors> {
    for v in [&mut *acc, &mut *gyr, &mut *mag] {
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v.dedup_by(|b, a| b.0 <= a.0);
    }
    let mut s = Sensors {
        path: PathBuf::from("sensors.csv"),
        t: Vec::new(),
        acc: Vec::new(),
        gyr: Vec::new(),
        mag: (!mag.is_empty()).then(Vec::new),
        steps: None,
        ignored_columns: Vec::new(),
        duplicate_rows: 0,
    };
    let mut outside = 0;
    for &(t, g) in gyr.iter() {
        let a = interp(acc, t);
        let m = if mag.is_empty() {
            Some(Vector3::zeros())
        } else {
            interp(mag, t)
        };
        let (Some(a), Some(m)) = (a, m) else {
            outside += 1;
            continue;
        };
        s.t.push(start + t);
        s.acc.push(a);
        s.gyr.push(g);
        if let Some(v) = s.mag.as_mut() {
            v.push(m);
        }
    }
    if outside > 0 {
        warnings.push(Warning::GyroSamplesLeftOut { count: outside });
    }
    Ok(s)
}

/// gps.csv's rows: the fixes with a 3D fix, and the number dropped.
fn gps_rows(gps: &[GpsSample], start: f64) -> (Vec<gps::Row>, usize) {
    let mut out = Vec::new();
    let mut dropped = 0;
    let mut last = f64::NEG_INFINITY;
    for (t, v, fix, dop) in gps {
        let ok = v.len() >= 4
            && *fix == Some(3)
            && dop.is_some_and(|d| d > 0 && d < 9999)
            && (-90.0..=90.0).contains(&v[0])
            && (-180.0..=180.0).contains(&v[1])
            && !(v[0] == 0.0 && v[1] == 0.0)
            && *t > last;
        if !ok {
            dropped += 1;
            continue;
        }
        last = *t;
        out.push(gps::Row {
            t: start + t,
            lat: v[0],
            lon: v[1],
            accuracy_m: dop.expect("checked") as f64 / 100.0 * UERE_M,
            altitude_m: v[2],
            speed_mps: Some(v[3]),
        });
    }
    (out, dropped)
}

/// `GPSU` ("yymmddhhmmss.sss", UTC) as Unix seconds.
pub fn gpsu_unix(s: &str) -> Option<f64> {
    let t = chrono::NaiveDateTime::parse_from_str(s.trim(), "%y%m%d%H%M%S%.f").ok()?;
    let t = t.and_utc();
    let unix = t.timestamp() as f64 + t.timestamp_subsec_micros() as f64 / 1e6;
    // A receiver without a fix may report its epoch (2000, 1980): not a time.
    (unix > 1_262_304_000.0).then_some(unix) // after 2010-01-01
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpsu_is_utc() {
        assert_eq!(gpsu_unix("191118234514.000"), Some(1_574_120_714.0));
        assert_eq!(gpsu_unix("191118234514.250"), Some(1_574_120_714.25));
        assert_eq!(gpsu_unix("000101000000.000"), None);
        assert_eq!(gpsu_unix("garbage"), None);
    }

    #[test]
    fn chapters_sort_and_must_be_complete() {
        let p = |s: &str| PathBuf::from(s);
        let got = order_chapters(&[p("d/GX020042.MP4"), p("d/GX010042.MP4")]).unwrap();
        assert_eq!(got, vec![p("d/GX010042.MP4"), p("d/GX020042.MP4")]);
        let e = order_chapters(&[p("GX010042.MP4"), p("GX030042.MP4")]).unwrap_err();
        assert!(e.to_string().contains("chapter 02 is not among"), "{e}");
        let e = order_chapters(&[p("GX020042.MP4"), p("GX030042.MP4")]).unwrap_err();
        assert!(e.to_string().contains("chapter 01 is missing"), "{e}");
        let e = order_chapters(&[p("GX010042.MP4"), p("GX020043.MP4")]).unwrap_err();
        assert!(e.to_string().contains("different recordings"), "{e}");
        // Other names keep the order given.
        let got = order_chapters(&[p("b.mp4"), p("a.mp4")]).unwrap();
        assert_eq!(got, vec![p("b.mp4"), p("a.mp4")]);
    }

    #[test]
    fn the_canonical_frame_of_the_gopro_max() {
        // ORIN "XzY": channels are X, −Z, Y. The MAX upright reads about (−0.06, −9.70, 1.31).
        let m = gpmf::orin_map("XzY").unwrap();
        let v = canonical(&[-0.06, -9.70, 1.31], m);
        assert!((v - Vector3::new(0.06, 9.70, 1.31)).norm() < 1e-12, "{v}");
        // HERO5's Z, X, Y order gives the same frame from the same camera vector.
        let cam = [0.5, 1.31, 9.70]; // X, Y, Z
        let h5 = canonical(&[cam[2], cam[0], cam[1]], gpmf::orin_map("ZXY").unwrap());
        assert!((h5 - Vector3::new(-0.5, 9.70, 1.31)).norm() < 1e-12, "{h5}");
    }

    #[test]
    fn samples_are_spread_between_timestamps() {
        let s = |stmp: u64, n: usize| Stream {
            key: *b"GYRO",
            stmp_us: Some(stmp),
            elems: 1,
            values: vec![0.0; n],
            ..Stream::default()
        };
        let p: Payloads = vec![(0.0, 1.0, s(80_000, 4)), (1.0, 1.0, s(1_080_000, 2))];
        let t: Vec<f64> = timed(&p).into_iter().map(|x| x.0).collect();
        let want = [0.08, 0.33, 0.58, 0.83, 1.08, 1.33];
        assert!(
            t.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-9),
            "{t:?}"
        );
    }
}
