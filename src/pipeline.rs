//! From a read session to labelled frames: the stages of `aigd label`, without I/O.

use crate::error::{Error, Location, Result};
use crate::heading::{compass, fused, FusedParams, HeadingMethod, HeadingTrack};
use crate::intent::{frame_intents, gps::GpsCleaning, IntentReport};
use crate::labels::{label_grid, LabelParams, Labelled};
use crate::sensors::{resample, segments, working_rate, world::detect_forward};
use crate::session::{Axis, Session};
use nalgebra::Vector3;
use serde::Serialize;

/// Gaps longer than this split the recording into segments that are processed apart.
pub const MAX_GAP_S: f64 = 1.0;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LabelOptions {
    pub labels: LabelParams,
    pub method: HeadingMethod,
    pub fused: FusedParams,
    pub gps: GpsCleaning,
}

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
    /// Segments whose hard-iron offset was estimated and removed (fused only).
    pub hard_iron_applied: usize,
    pub ignored_columns: Vec<String>,
    /// GPS and Maps steps (outdoor sessions with gps.csv / directions.json).
    pub intent: IntentReport,
}

/// Labels a session on its frame grid: from the video's first frame when it has video,
/// else from the first sensor sample.
pub fn label_session(s: &Session, o: &LabelOptions) -> Result<(Labelled, LabelReport)> {
    let sn = &s.sensors;
    let (t_first, t_last) = (sn.t[0], sn.t[sn.t.len() - 1]);
    let min_len = 2.0 * o.labels.horizon_s;
    if t_last - t_first < min_len {
        return Err(Error::input(
            Location::file(&sn.path),
            format!(
                "the recording lasts {:.2} s, shorter than 2·H = {min_len:.2} s",
                t_last - t_first
            ),
            "record for longer; a label needs sensor data one horizon ahead",
        ));
    }
    let mean_acc = sn.acc.iter().sum::<Vector3<f64>>() / sn.acc.len() as f64;
    let (axis, detected) = match s.meta.forward_axis {
        Some(a) => (a, false),
        None => (detect_forward(&mean_acc), true),
    };
    check_forward(s, &axis, &mean_acc)?;
    let fwd = axis.vector();

    if o.method == HeadingMethod::Os && s.orientation.is_none() {
        return Err(Error::input(
            Location::file(&s.dir.join(crate::heading::os::FILE)),
            "missing: --heading os needs the phone's own orientation",
            "import the session with aigd import sensorlogger from an export with Orientation.csv, or use --heading fused",
        ));
    }
    let segs = segments(&sn.t, MAX_GAP_S);
    let fs = working_rate(&sn.t);
    let mut tracks: Vec<HeadingTrack> = Vec::with_capacity(segs.len());
    let mut hard_iron_applied = 0;
    for seg in &segs {
        if seg.len() < 2 {
            continue;
        }
        let track = match o.method {
            HeadingMethod::Compass => compass::estimate(sn, seg.clone(), &fwd),
            HeadingMethod::Os => crate::heading::os::estimate(
                s.orientation.as_deref().unwrap_or_default(),
                sn.t[seg.start],
                sn.t[seg.end - 1],
                &fwd,
            ),
            HeadingMethod::Fused => {
                let u = resample(sn, seg.clone(), fs);
                let (track, rep) = fused::estimate(&u, &fwd, &o.fused);
                hard_iron_applied += rep.hard_iron.applied as usize;
                track
            }
        };
        if track.t.len() >= 2 {
            tracks.push(track);
        }
    }
    let start = s
        .meta
        .video
        .as_ref()
        .map(|v| v.start_time)
        .unwrap_or(t_first);
    let mut labelled = label_grid(&tracks, start, t_last, &o.labels);
    if labelled.frames.is_empty() {
        let why = if start > t_last {
            format!("video.start_time {start} is after the last sensor sample at {t_last}")
        } else {
            "no frame's 1.5 s window fits in one gap-free stretch of sensor data".to_string()
        };
        return Err(Error::input(
            Location::file(&s.dir.join("session.json")),
            format!("no frame can be labelled: {why}"),
            "check video.start_time against the sensor times, both in Unix seconds",
        ));
    }
    let times: Vec<f64> = labelled.frames.iter().map(|f| f.t).collect();
    // Indoor sessions have no intent, whatever files they carry (indoor GPS is noise).
    let (intents, mut intent) = if s.meta.environment == crate::session::Environment::Outdoor {
        frame_intents(&times, s.gps.as_deref(), s.route.as_ref(), &o.gps)
    } else {
        frame_intents(&times, None, None, &o.gps)
    };
    if s.meta.environment == crate::session::Environment::Indoor
        && (s.gps.is_some() || s.route.is_some())
    {
        intent
            .warnings
            .push("indoor session: gps.csv and directions.json are ignored".into());
    }
    for (f, i) in labelled.frames.iter_mut().zip(intents) {
        f.intent = i;
    }
    let report = LabelReport {
        forward_axis: axis.to_string(),
        forward_axis_detected: detected,
        sensor_rows: sn.t.len(),
        duplicate_rows: sn.duplicate_rows,
        segments: segs.len(),
        gaps: segs.len() - 1,
        working_rate_hz: fs,
        hard_iron_applied,
        ignored_columns: sn.ignored_columns.clone(),
        intent,
    };
    Ok((labelled, report))
}

/// The forward axis must be roughly horizontal, or its heading is undefined.
fn check_forward(s: &Session, axis: &Axis, mean_acc: &Vector3<f64>) -> Result<()> {
    let up = mean_acc.normalize();
    let c = axis.vector().dot(&up).abs();
    if c > 0.94 {
        return Err(Error::input(
            Location::file(&s.dir.join("session.json")),
            format!(
                "forward_axis {axis} points within {:.0}° of vertical, so it has no heading",
                c.acos().to_degrees()
            ),
            "set forward_axis to the device axis the walker faces along (-z for a phone on the chest, +y for one held flat), or remove it to detect it",
        ));
    }
    Ok(())
}
