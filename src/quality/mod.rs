//! Curation: how far a recording meets the paper's assumptions (issue 12), as a verdict with
//! reasons. The figures: the placement (`placement.rs`), the magnetometer's health
//! (`sensors::magnetometer`), the heading's fit to the GPS course (`course.rs`), the label
//! figures (`labels.rs`) and the time coverage. `aigd ingest` writes them to each work dir's
//! qa.json (schemas/qa.schema.json); docs/quality.md gives the thresholds and their reasons.

pub mod course;
pub mod labels;
pub mod placement;

use crate::heading::HeadingMethod;
use crate::intent::gps::clean;
use crate::labels::Frame;
use crate::pipeline::{LabelOptions, LabelReport};
use crate::sensors::magnetometer::MagHealth;
use crate::session::Session;
use course::{CourseFit, CourseParams};
use labels::LabelFigures;
use placement::{Placement, PlacementLimits, PlacementReport};
use serde::Serialize;
use std::fmt;

/// The verdict on a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Good,
    Review,
    Reject,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Good => "good",
            Verdict::Review => "review",
            Verdict::Reject => "reject",
        })
    }
}

/// The verdict and reasons of a session work dir's qa.json, when it has one.
pub fn read_verdict(
    work_dir: &std::path::Path,
) -> crate::error::Result<Option<(Verdict, Vec<String>)>> {
    let path = work_dir.join(crate::ingest::QA_FILE);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(crate::error::Error::io(&path, e)),
    };
    #[derive(serde::Deserialize)]
    struct Qa {
        verdict: Verdict,
        #[serde(default)]
        reasons: Vec<String>,
    }
    let q: Qa = serde_json::from_slice(&bytes).map_err(|e| {
        crate::error::Error::input(
            crate::error::Location::at(&path, e.line() as u64, e.column() as u64),
            format!("not a qa.json: {e}"),
            "rebuild the work dir with aigd ingest --force",
        )
    })?;
    Ok(Some((q.verdict, q.reasons)))
}

/// Thresholds of the verdict. Defaults are documented, with their reasons, in docs/quality.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QaLimits {
    pub placement: PlacementLimits,
    pub course: CourseParams,
    /// GPS-course RMS above this needs a look, degrees.
    pub course_review_deg: f64,
    /// GPS-course RMS above this rejects: the GPS or the heading belongs to another walk.
    pub course_reject_deg: f64,
    /// A share of turn frames above this needs a look (the paper's corpus has 20%).
    pub turn_share_review: f64,
    /// A share of turn frames above this rejects (a swinging phone marked 38 of 40 frames).
    pub turn_share_reject: f64,
    /// A share of one-frame turn runs above this needs a look (flicker).
    pub one_frame_review: f64,
    /// With video, a share of labelled frames with a video frame below this needs a look.
    pub video_coverage_review: f64,
}

impl Default for QaLimits {
    fn default() -> Self {
        QaLimits {
            placement: PlacementLimits::default(),
            course: CourseParams::default(),
            course_review_deg: 30.0,
            course_reject_deg: 50.0,
            turn_share_review: 0.4,
            turn_share_reject: 0.6,
            one_frame_review: 0.5,
            video_coverage_review: 0.5,
        }
    }
}

/// Sensor time coverage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeFigures {
    pub segments: usize,
    /// Gaps longer than 1 s.
    pub gaps: usize,
    /// Grid frames dropped because their window left the sensor coverage.
    pub dropped_outside_coverage: usize,
}

/// What qa.json holds for one session.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QaReport {
    pub session_id: String,
    pub verdict: Verdict,
    /// Short sentences with figures, one per reason the verdict is not `good`.
    pub reasons: Vec<String>,
    pub placement: PlacementReport,
    pub magnetometer: MagHealth,
    pub heading_source: HeadingMethod,
    /// RMS of heading − GPS course on straight stretches, degrees; null without GPS or without
    /// enough straight stretches.
    pub gps_course_rmse_deg: Option<f64>,
    pub gps_course: Option<CourseFit>,
    pub turn_runs_per_min: f64,
    pub labels: LabelFigures,
    pub time: TimeFigures,
    /// With video: the share of labelled frames that have a video frame.
    pub video_coverage: Option<f64>,
    /// The video–sensor offset estimate, once it is measured (issue 13); null until then.
    pub video_offset_s: Option<f64>,
}

/// Assesses a labelled session.
/// `video` is (labelled frames with a video frame, labelled frames) for a session with video.
pub fn assess(
    s: &Session,
    frames: &[Frame],
    dropped: usize,
    rep: &LabelReport,
    o: &LabelOptions,
    video: Option<(usize, usize)>,
    lim: &QaLimits,
) -> QaReport {
    let placement = placement::classify(&s.sensors, &lim.placement);
    let course = s.gps.as_deref().and_then(|fixes| {
        let fixes = clean(fixes, &o.gps).fixes;
        let f: Vec<(f64, f64)> = frames.iter().map(|f| (f.t, f.heading_deg)).collect();
        let drift = rep.heading_source == HeadingMethod::Gyro;
        course::fit(&f, &fixes, &lim.course, drift)
    });
    let figures = labels::figures(frames, o.labels.fps);
    let mut reasons: Vec<(Verdict, String)> = Vec::new();
    match placement.placement {
        Placement::Pocket | Placement::Swing => reasons.push((
            Verdict::Review,
            format!(
                "placement {}: the attitude swings {:.0}° at the stride rate, so the camera does not face the walking direction",
                placement.placement, placement.swing_deg
            ),
        )),
        Placement::Unknown => reasons.push((
            Verdict::Review,
            format!(
                "placement unknown: gravity {:.0}° from the screen normal with a {:.0}° swing",
                placement.up_from_screen_normal_deg, placement.swing_deg
            ),
        )),
        Placement::Chest | Placement::Hand => {}
    }
    if let Some(c) = &course {
        let v = if c.rmse_deg > lim.course_reject_deg {
            Some(Verdict::Reject)
        } else if c.rmse_deg > lim.course_review_deg {
            Some(Verdict::Review)
        } else {
            None
        };
        if let Some(v) = v {
            reasons.push((
                v,
                format!(
                    "the heading differs from the GPS course by {:.0}° RMS over {} straight stretches (offset {:.0}° removed)",
                    c.rmse_deg, c.windows, c.offset_deg
                ),
            ));
        }
    }
    let share = figures.turn_frame_share;
    if share > lim.turn_share_review {
        let v = if share > lim.turn_share_reject {
            Verdict::Reject
        } else {
            Verdict::Review
        };
        reasons.push((
            v,
            format!(
                "{:.0}% of frames are turns (the paper's corpus has 20%)",
                100.0 * share
            ),
        ));
    }
    if figures.one_frame_run_share > lim.one_frame_review {
        reasons.push((
            Verdict::Review,
            format!(
                "{:.0}% of turn runs are one frame long: the heading flickers",
                100.0 * figures.one_frame_run_share
            ),
        ));
    }
    let video_coverage = video.map(|(with, all)| {
        if all == 0 {
            0.0
        } else {
            with as f64 / all as f64
        }
    });
    if let Some(c) = video_coverage.filter(|c| *c < lim.video_coverage_review) {
        reasons.push((
            Verdict::Review,
            format!(
                "only {:.0}% of the labelled frames have a video frame: check video.start_time",
                100.0 * c
            ),
        ));
    }
    let verdict = reasons
        .iter()
        .map(|(v, _)| *v)
        .max()
        .unwrap_or(Verdict::Good);
    QaReport {
        session_id: s.meta.session_id.clone(),
        verdict,
        reasons: reasons.into_iter().map(|(_, r)| r).collect(),
        placement,
        magnetometer: rep.magnetometer.clone(),
        heading_source: rep.heading_source,
        gps_course_rmse_deg: course.map(|c| c.rmse_deg),
        gps_course: course,
        turn_runs_per_min: figures.turn_runs_per_min,
        labels: figures,
        time: TimeFigures {
            segments: rep.segments,
            gaps: rep.gaps,
            dropped_outside_coverage: dropped,
        },
        video_coverage,
        video_offset_s: None,
    }
}
