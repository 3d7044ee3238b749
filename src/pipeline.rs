//! From a read session to labelled frames: the stages of `aigd label`, without I/O.

use crate::error::{Error, Location, Problem, Result};
use crate::heading::{compass, fused, gyro, FusedParams, HeadingMethod, HeadingTrack};
use crate::intent::{frame_intents, gps::GpsCleaning, IntentReport};
use crate::labels::{label_grid, Frame, LabelParams, Labelled};
use crate::sensors::gait::{walking_span, GaitParams, WalkSpan};
use crate::sensors::magnetometer::{self, MagHealth, MagLimits, MagStatus};
use crate::sensors::{resample, segments, working_rate, world::detect_forward, MAX_GAP_S};
use crate::session::{Axis, Session};
use crate::warning::Warning;
use nalgebra::Vector3;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LabelOptions {
    pub labels: LabelParams,
    pub method: HeadingMethod,
    pub fused: FusedParams,
    pub gps: GpsCleaning,
    pub mag: MagLimits,
    pub trim: TrimParams,
}

/// Whether frames of the phone's handling at the recording's ends are dropped (`--trim`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Trim {
    /// Keep the frames of the walk: from the first step to the last, widened by the margin.
    #[default]
    Walk,
    /// Keep every frame.
    None,
}

impl std::str::FromStr for Trim {
    type Err = crate::error::UnknownName;
    fn from_str(s: &str) -> std::result::Result<Trim, Self::Err> {
        match s {
            "walk" => Ok(Trim::Walk),
            "none" => Ok(Trim::None),
            _ => Err(crate::error::UnknownName {
                what: "trim",
                seen: s.to_string(),
                allowed: &["walk", "none"],
            }),
        }
    }
}

/// `--trim` and its margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrimParams {
    pub mode: Trim,
    /// Seconds kept beyond the first and the last step: the first walking window is found
    /// about half a window (1.25 s) into the walk, so a second keeps the walk's first steps.
    pub margin_s: f64,
}

impl Default for TrimParams {
    fn default() -> Self {
        TrimParams {
            mode: Trim::Walk,
            margin_s: 1.0,
        }
    }
}

/// A window of W seconds needs at least this many samples to resolve a heading change.
pub const MIN_SAMPLES_PER_WINDOW: f64 = 4.0;

/// What labelling found besides the frames, for summaries and the Parquet metadata.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LabelReport {
    pub forward_axis: String,
    pub forward_axis_detected: bool,
    pub sensor_rows: usize,
    pub duplicate_rows: usize,
    pub segments: usize,
    /// Gaps longer than 1 s.
    pub gaps: usize,
    pub working_rate_hz: f64,
    /// The median sampling rate of sensors.csv, Hz.
    pub native_rate_hz: f64,
    /// The estimator actually used (fused, gyro, compass or os): `--heading auto` resolves per
    /// session.
    pub heading_source: HeadingMethod,
    /// The magnetometer's verdict and figures.
    pub magnetometer: MagHealth,
    /// Things the user should know that did not stop labelling (their sentences in files).
    #[serde(serialize_with = "crate::warning::as_sentences")]
    pub warnings: Vec<Warning>,
    /// Segments whose hard-iron offset was estimated and removed (fused only).
    pub hard_iron_applied: usize,
    pub ignored_columns: Vec<String>,
    /// GPS and Maps steps (outdoor sessions with gps.csv / directions.json).
    pub intent: IntentReport,
    /// The walk found with `--trim walk` (null with `--trim none`, or when no walk is found).
    pub walk_span: Option<WalkSpan>,
    /// Seconds of the recording before the first frame kept and after the last one, for the
    /// handling (0 with `--trim none` or without a walk).
    pub trimmed_start_s: f64,
    pub trimmed_end_s: f64,
    /// Frames of the handling dropped (`--trim walk`).
    pub dropped_handling: usize,
}

/// Labels a session on its frame grid: from the video's first frame when it has video,
/// else from the first sensor sample.
pub fn label_session(s: &Session, o: &LabelOptions) -> Result<(Labelled, LabelReport)> {
    let sn = &s.sensors;
    let (t_first, t_last) = check_length(s, o)?;
    let mean_acc = sn.acc.iter().sum::<Vector3<f64>>() / sn.acc.len() as f64;
    let (axis, detected) = match s.meta.forward_axis {
        Some(a) => (a, false),
        None => (detect_forward(&mean_acc), true),
    };
    check_forward(s, &axis, &mean_acc)?;
    let fwd = axis.vector();
    let native_rate_hz = check_rate(s, o)?;
    let latitude = s.gps.as_deref().and_then(median_latitude);
    let mag = magnetometer::assess(sn, latitude, &o.mag);
    let (method, warnings) = resolve_method(s, o.method, &mag)?;

    if method == HeadingMethod::Os && s.orientation.is_none() {
        return Err(Error::input(
            Location::file(&s.dir.join(crate::session::orientation::FILE)),
            Problem::Missing {
                needed_for: "--heading os needs the phone's own orientation".into(),
                have: Vec::new(),
            },
            "import the session with aigd import sensorlogger from an export with Orientation.csv, or use --heading fused",
        ));
    }
    let segs = segments(&sn.t, MAX_GAP_S);
    let (mut tracks, hard_iron_applied) = heading_tracks(s, method, &fwd, &segs, o);
    if method == HeadingMethod::Os && tracks.iter().all(|t| t.t.is_empty()) {
        // Not session.json's video start, which the empty grid below would blame.
        return Err(Error::input(
            Location::file(&s.dir.join(crate::session::orientation::FILE)),
            Problem::lacks("row that gives a heading: none lies within the sensors' times, or the forward axis is within 11.5° of vertical in each"),
            "check its time column (Unix seconds, as in sensors.csv) and its quaternions (qw, qx, qy, qz), or use --heading fused",
        ));
    }
    let start = s
        .meta
        .video
        .as_ref()
        .map(|v| v.start_time)
        .unwrap_or(t_first);
    if method == HeadingMethod::Gyro {
        zero_at_first_frame(&mut tracks, start, o.labels.fps);
    }
    check_grid_fits(s, start, t_last, o)?;
    let mut labelled = label_grid(&tracks, start, t_last, &o.labels);
    if labelled.frames.is_empty() {
        return Err(no_frame_labelled(s, start, t_last, o));
    }
    let (walk_span, trimmed) = trim_to_walk(s, &mut labelled, o);
    let mut warnings = warnings;
    if o.trim.mode == Trim::Walk && walk_span.is_none() {
        warnings.push(Warning::NoWalk {
            recording_s: t_last - t_first,
        });
    }
    let intent = add_intent(s, &mut labelled.frames, o);
    let report = LabelReport {
        forward_axis: axis.to_string(),
        forward_axis_detected: detected,
        sensor_rows: sn.t.len(),
        duplicate_rows: sn.duplicate_rows,
        segments: segs.len(),
        gaps: segs.len() - 1,
        working_rate_hz: working_rate(&sn.t),
        native_rate_hz,
        heading_source: method,
        magnetometer: mag,
        warnings,
        hard_iron_applied,
        ignored_columns: sn.ignored_columns.clone(),
        intent,
        walk_span,
        trimmed_start_s: trimmed.0,
        trimmed_end_s: trimmed.1,
        dropped_handling: labelled.dropped_handling,
    };
    Ok((labelled, report))
}

/// With `--trim walk`, drops the frames of the handling: a frame is kept when it is no earlier
/// than the first step less the margin and its label's horizon ends no later than the last
/// step plus the margin (a frame's label looks one horizon ahead, into what the phone does
/// next). Returns the walk and the seconds trimmed at each end; counts the frames dropped in
/// `labelled.dropped_handling`. Without a walk, every frame is kept.
fn trim_to_walk(
    s: &Session,
    labelled: &mut Labelled,
    o: &LabelOptions,
) -> (Option<WalkSpan>, (f64, f64)) {
    if o.trim.mode == Trim::None {
        return (None, (0.0, 0.0));
    }
    let sn = &s.sensors;
    let span = walking_span(&sn.t, &sn.acc, sn.steps.as_deref(), &GaitParams::default());
    let Some(w) = span else {
        return (None, (0.0, 0.0));
    };
    let (from, to) = (
        w.first_step - o.trim.margin_s,
        w.last_step + o.trim.margin_s,
    );
    let before = labelled.frames.len();
    let h = o.labels.horizon_s;
    labelled.frames.retain(|f| f.t >= from && f.t + h <= to);
    labelled.dropped_handling = before - labelled.frames.len();
    let (t0, t1) = (sn.t[0], sn.t[sn.t.len() - 1]);
    (span, ((from - t0).max(0.0), (t1 - to).max(0.0)))
}

/// The sensors' first and last times, when the recording is long enough for a label (twice
/// the horizon).
fn check_length(s: &Session, o: &LabelOptions) -> Result<(f64, f64)> {
    let sn = &s.sensors;
    let (t_first, t_last) = (sn.t[0], sn.t[sn.t.len() - 1]);
    let min_len = 2.0 * o.labels.horizon_s;
    if t_last - t_first < min_len {
        return Err(Error::input(
            Location::file(&sn.path),
            Problem::value(
                "the recording's length",
                format!("{:.2} s", t_last - t_first),
                format!("at least 2·H = {min_len:.2} s"),
            ),
            "record for longer; a label needs sensor data one horizon ahead",
        ));
    }
    Ok((t_first, t_last))
}

/// Makes a gyro heading relative: 0 at the first frame time of each gap-free stretch.
fn zero_at_first_frame(tracks: &mut [HeadingTrack], start: f64, fps: f64) {
    for tr in tracks {
        let k = ((tr.start() - start) * fps).ceil().max(0.0);
        let zero = tr.at(start + k / fps);
        tr.psi.iter_mut().for_each(|p| *p -= zero);
    }
}

/// Refuses a grid from `start` to `t_last` with more frames than a frame index (a u32 in
/// labels.parquet) holds.
fn check_grid_fits(s: &Session, start: f64, t_last: f64, o: &LabelOptions) -> Result<()> {
    if (t_last - start) * o.labels.fps < u32::MAX as f64 {
        return Ok(());
    }
    Err(Error::input(
        Location::file(&s.dir.join("session.json")),
        Problem::value_noted(
            "video.start_time",
            start,
            format!(
                "{:.0} s before the last sensor sample at {t_last}: more frames at {} fps than a frame index holds",
                t_last - start,
                o.labels.fps
            ),
            "a time near the sensor times",
        ),
        "check video.start_time against the sensor times, both in Unix seconds",
    ))
}

/// The error when no frame of the grid could be labelled, with the reason.
fn no_frame_labelled(s: &Session, start: f64, t_last: f64, o: &LabelOptions) -> Error {
    let why = if start > t_last {
        format!("video.start_time {start} is after the last sensor sample at {t_last}")
    } else {
        let p = &o.labels;
        let (from, to) = p.span();
        format!(
            "no frame's heading from t{from:+.2} s to t{to:+.2} s (H = {} s, W = {} s) fits in one gap-free stretch of sensor data",
            p.horizon_s, p.window_s
        )
    };
    Error::input(
        Location::file(&s.dir.join("session.json")),
        Problem::lacks(format!("frame that can be labelled: {why}")),
        "check video.start_time against the sensor times, both in Unix seconds",
    )
}

/// Sets each frame's GPS and Maps step (outdoors only: indoor GPS is noise) and returns the
/// intent report, with its warnings.
fn add_intent(s: &Session, frames: &mut [Frame], o: &LabelOptions) -> IntentReport {
    let times: Vec<f64> = frames.iter().map(|f| f.t).collect();
    let (intents, mut intent) = if s.meta.environment == crate::session::Environment::Outdoor {
        frame_intents(&times, s.gps.as_deref(), s.route.as_ref(), &o.gps)
    } else {
        frame_intents(&times, None, None, &o.gps)
    };
    if s.meta.environment == crate::session::Environment::Indoor
        && (s.gps.is_some() || s.route.is_some())
    {
        intent.warnings.push(Warning::IndoorGpsIgnored);
    }
    if s.gps_repeated_rows > 0 {
        intent.warnings.push(Warning::GpsRepeatedRows {
            rows: s.gps_repeated_rows,
        });
    }
    for (f, i) in frames.iter_mut().zip(intents) {
        f.intent = i;
    }
    intent
}

/// The heading tracks of `method` (a concrete estimator, not `Auto`) over the gap-free segments
/// `segs` of the session's sensors, forward axis `fwd`; also the number of segments whose
/// hard-iron offset was removed (fused only). `--heading os` needs `s.orientation`.
pub fn heading_tracks(
    s: &Session,
    method: HeadingMethod,
    fwd: &Vector3<f64>,
    segs: &[std::ops::Range<usize>],
    o: &LabelOptions,
) -> (Vec<HeadingTrack>, usize) {
    let sn = &s.sensors;
    let fs = working_rate(&sn.t);
    let mut tracks: Vec<HeadingTrack> = Vec::with_capacity(segs.len());
    let mut hard_iron_applied = 0;
    for seg in segs {
        if seg.len() < 2 {
            continue;
        }
        let track = match method {
            HeadingMethod::Gyro => gyro::estimate(&resample(sn, seg.clone(), fs), &o.fused),
            HeadingMethod::Compass => compass::estimate(sn, seg.clone(), fwd),
            HeadingMethod::Os => crate::heading::os::estimate(
                s.orientation.as_deref().unwrap_or_default(),
                sn.t[seg.start],
                sn.t[seg.end - 1],
                fwd,
            )
            .smoothed(fs, o.fused.smooth_hz),
            HeadingMethod::Fused | HeadingMethod::Auto => {
                let u = resample(sn, seg.clone(), fs);
                let (track, rep) = fused::estimate(&u, fwd, &o.fused);
                hard_iron_applied += rep.hard_iron.applied as usize;
                track
            }
        };
        if track.t.len() >= 2 {
            tracks.push(track);
        }
    }
    (tracks, hard_iron_applied)
}

/// The median sampling rate, refused when a window of W seconds holds fewer than
/// [`MIN_SAMPLES_PER_WINDOW`] samples.
fn check_rate(s: &Session, o: &LabelOptions) -> Result<f64> {
    let mut dts: Vec<f64> = s.sensors.t.windows(2).map(|w| w[1] - w[0]).collect();
    let rate = 1.0 / crate::sensors::filter::median_in_place(&mut dts);
    let w = o.labels.window_s;
    if rate * w < MIN_SAMPLES_PER_WINDOW {
        return Err(Error::input(
            Location::file(&s.sensors.path),
            Problem::value_noted(
                format!("the samples per W = {w} s window"),
                format!("{:.1}", rate * w),
                format!("at a median sampling rate of {rate:.2} Hz"),
                format!("at least {MIN_SAMPLES_PER_WINDOW}, to resolve a heading change over it"),
            ),
            format!(
                "record at {:.0} Hz or faster, or pass a longer --window",
                (MIN_SAMPLES_PER_WINDOW / w).ceil()
            ),
        ));
    }
    Ok(rate)
}

fn median_latitude(fixes: &[crate::session::gps::Fix]) -> Option<f64> {
    let mut v: Vec<f64> = fixes.iter().map(|f| f.lat).collect();
    (!v.is_empty()).then(|| crate::sensors::filter::median_in_place(&mut v))
}

/// The estimator for this session: `auto` is fused with a usable magnetometer and gyro
/// otherwise (with a warning when a magnetometer was there but unusable); an explicit fused or
/// compass without a usable magnetometer is refused.
fn resolve_method(
    s: &Session,
    asked: HeadingMethod,
    mag: &MagHealth,
) -> Result<(HeadingMethod, Vec<Warning>)> {
    let mut warnings = Vec::new();
    if mag.usable() {
        let m = if asked == HeadingMethod::Auto {
            HeadingMethod::Fused
        } else {
            asked
        };
        return Ok((m, warnings));
    }
    if asked.needs_magnetometer() {
        return Err(Error::input(
            Location::file(&s.sensors.path),
            Problem::value(
                format!("the magnetometer that --heading {asked} needs"),
                mag.summary(),
                "usable",
            ),
            "use --heading auto (gyro without a usable magnetometer) or --heading gyro",
        ));
    }
    if asked == HeadingMethod::Auto {
        if mag.status == MagStatus::Unusable {
            warnings.push(Warning::MagnetometerUnusable {
                reasons: mag.reasons.clone(),
            });
        }
        return Ok((HeadingMethod::Gyro, warnings));
    }
    Ok((asked, warnings))
}

/// The forward axis must be roughly horizontal, or its heading is undefined.
fn check_forward(s: &Session, axis: &Axis, mean_acc: &Vector3<f64>) -> Result<()> {
    let up = mean_acc.normalize();
    let c = axis.vector().dot(&up).abs();
    if c > 0.94 {
        return Err(Error::input(
            Location::file(&s.dir.join("session.json")),
            Problem::value_noted(
                "forward_axis",
                axis,
                format!(
                    "within {:.0}° of vertical, so it has no heading",
                    c.acos().to_degrees()
                ),
                "an axis the walker faces along, roughly horizontal",
            ),
            "set forward_axis to the device axis the walker faces along (-z for a phone on the chest, +y for one held flat), or remove it to detect it",
        ));
    }
    Ok(())
}
