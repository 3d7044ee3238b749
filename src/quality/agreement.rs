//! The heading estimators against each other on straight stretches (issue 12, "Heading
//! health"). Where a walker goes straight, every absolute estimator should say the same heading
//! up to a constant (the mounting angle, a declination the phone applies): the fused heading,
//! the paper's plain compass, and the phone's own orientation where the export has it. Their
//! RMS disagreement there, after the constant is removed, says how far each can be trusted.
//!
//! The gyro heading is left out: it has no zero of its own, and its drift is the gyro bias,
//! reported separately (`bias.rs`).

use crate::angle::wrap180;
use crate::heading::{HeadingMethod, HeadingTrack};
use crate::labels::Frame;
use crate::pipeline::{heading_tracks, LabelOptions};
use crate::sensors::magnetometer::MagStatus;
use crate::sensors::{segments, MAX_GAP_S};
use crate::session::Session;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Which frames count as straight. Defaults are documented in docs/quality.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgreementParams {
    /// A frame is on a straight stretch when the heading used for its label turns by at most
    /// `max_turn_deg` over ± this many seconds around it.
    pub half_window_s: f64,
    pub max_turn_deg: f64,
    /// Pairs with fewer straight frames than this give no figure (20 frames = 10 s at 2 fps).
    pub min_frames: usize,
}

impl Default for AgreementParams {
    fn default() -> Self {
        AgreementParams {
            half_window_s: 2.0,
            max_turn_deg: 10.0,
            min_frames: 20,
        }
    }
}

/// The disagreement of two estimators.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Agreement {
    pub a: HeadingMethod,
    pub b: HeadingMethod,
    /// RMS of a − b − offset over the straight frames, degrees.
    pub rmse_deg: f64,
    /// Circular mean of a − b, degrees, (−180, 180].
    pub offset_deg: f64,
    /// Straight frames where both estimators have a heading.
    pub frames: usize,
}

/// The absolute estimators this session can run: fused and compass when it has a magnetometer
/// (usable or not: an unusable one shows here as a large disagreement), os when it has the
/// phone's orientation.
pub fn estimators(s: &Session, mag: MagStatus) -> Vec<HeadingMethod> {
    let mut v = Vec::new();
    if mag != MagStatus::Absent && s.sensors.mag.is_some() {
        v.push(HeadingMethod::Fused);
        v.push(HeadingMethod::Compass);
    }
    if s.orientation.is_some() {
        v.push(HeadingMethod::Os);
    }
    v
}

/// Pairwise agreement of `methods` on the straight frames of `frames` (the labelled frames, in
/// time order, with the heading their labels used), forward axis `fwd`.
pub fn measure(
    s: &Session,
    frames: &[Frame],
    fwd: &Vector3<f64>,
    methods: &[HeadingMethod],
    o: &LabelOptions,
    p: &AgreementParams,
) -> Vec<Agreement> {
    let straight = straight_frames(frames, o.labels.fps, p);
    let segs = segments(&s.sensors.t, MAX_GAP_S);
    let tracks: Vec<Vec<HeadingTrack>> = methods
        .iter()
        .map(|m| heading_tracks(s, *m, fwd, &segs, o).0)
        .collect();
    let at = |k: usize, t: f64| -> Option<f64> {
        tracks[k]
            .iter()
            .find(|tr| tr.covers(t, t))
            .map(|tr| tr.at(t))
    };
    let mut out = Vec::new();
    for i in 0..methods.len() {
        for j in i + 1..methods.len() {
            let diffs: Vec<f64> = straight
                .iter()
                .filter_map(|&t| Some(wrap180(at(i, t)? - at(j, t)?)))
                .collect();
            if diffs.len() < p.min_frames.max(1) {
                continue;
            }
            let offset = super::course::circular_mean(&diffs);
            let ms = diffs
                .iter()
                .map(|d| wrap180(d - offset).powi(2))
                .sum::<f64>()
                / diffs.len() as f64;
            out.push(Agreement {
                a: methods[i],
                b: methods[j],
                rmse_deg: ms.sqrt(),
                offset_deg: offset,
                frames: diffs.len(),
            });
        }
    }
    out
}

/// The times of the frames whose heading spans at most `max_turn_deg` over ± `half_window_s`,
/// counting only frames of the same run of consecutive frame indices (a gap ends a stretch).
pub fn straight_frames(frames: &[Frame], fps: f64, p: &AgreementParams) -> Vec<f64> {
    let half = (p.half_window_s * fps).round() as usize;
    let mut out = Vec::new();
    let mut start = 0;
    for end in 1..=frames.len() {
        if end < frames.len() && frames[end].frame_index == frames[end - 1].frame_index + 1 {
            continue;
        }
        let run = &frames[start..end];
        // Unwrapped heading along the run.
        let mut un = Vec::with_capacity(run.len());
        for (k, f) in run.iter().enumerate() {
            let v = if k == 0 {
                f.heading_deg
            } else {
                un[k - 1] + wrap180(f.heading_deg - run[k - 1].heading_deg)
            };
            un.push(v);
        }
        for k in half..run.len().saturating_sub(half) {
            let w = &un[k - half..=k + half];
            let (lo, hi) = w
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
            if hi - lo <= p.max_turn_deg {
                out.push(run[k].t);
            }
        }
        start = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::labels::Turn;

    fn frame(k: u32, heading: f64) -> Frame {
        Frame {
            frame_index: k,
            t: k as f64 * 0.5,
            heading_deg: heading,
            delta_deg: 0.0,
            turn: Turn::Front,
            intent: Default::default(),
        }
    }

    #[test]
    fn straight_frames_leave_out_turns_and_the_edges_of_runs() {
        // 40 frames north, a 90° turn over 4 frames, 40 frames east; then a hole and 6 frames.
        let mut f: Vec<Frame> = (0..40).map(|k| frame(k, 359.0 + (k % 2) as f64)).collect();
        f.extend((40..44).map(|k| frame(k, (k - 39) as f64 * 22.5)));
        f.extend((44..84).map(|k| frame(k, 90.0)));
        f.extend((100..106).map(|k| frame(k, 90.0)));
        let s = straight_frames(&f, 2.0, &AgreementParams::default());
        // ±4 frames: the first and last 4 of each run, and 4 either side of the turn, go.
        let want: Vec<f64> = (4..36).chain(47..80).map(|k| k as f64 * 0.5).collect();
        assert_eq!(s, want);
    }
}
