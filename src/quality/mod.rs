//! Curation: how far a recording meets the paper's assumptions (issue 12), as a verdict with
//! reasons. The figures: the placement (`placement.rs`), the magnetometer's health
//! (`sensors::magnetometer`), the heading's fit to the GPS course (`course.rs`), the label
//! figures (`labels.rs`) and the time coverage. `aigd ingest` writes them to each work dir's
//! qa.json (schemas/qa.schema.json); docs/quality.md gives the thresholds and their reasons.

pub mod agreement;
pub mod bias;
pub mod course;
pub mod labels;
pub mod placement;
pub mod report;

use crate::heading::HeadingMethod;
use crate::intent::gps::clean;
use crate::labels::Frame;
use crate::pipeline::{LabelOptions, LabelReport};
use crate::sensors::magnetometer::MagHealth;
use crate::session::Session;
use agreement::{Agreement, AgreementParams};
use bias::{BiasParams, GyroBias};
use course::{CourseFit, CourseParams};
use labels::LabelFigures;
use placement::{Placement, PlacementLimits, PlacementReport};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The verdict on a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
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

/// Thresholds of the verdict: `aigd ingest` and `aigd qa` take each as a `--qa-*` flag. They
/// are recorded in qa.json, and `aigd qa` re-judges stored figures with other ones. Defaults
/// are documented, with the measurements behind them, in docs/quality.md.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QaLimits {
    pub placement: PlacementLimits,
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
    /// A measured video–sensor offset larger than this needs a look (and `aigd sync --apply`),
    /// s: a quarter of a second is half a frame at 2 fps.
    pub video_offset_review_s: f64,
    /// The heading used disagreeing with an estimator on another sensor (the phone's own
    /// orientation against the magnetometer) by more than this RMS on straight stretches needs
    /// a look, degrees.
    pub agreement_review_deg: f64,
    /// A gyro bias above this (absolute, deg/s) needs a look when the heading uses the gyro.
    pub gyro_bias_review_deg_s: f64,
    /// The 90th percentile of the fixes' distances to the route above this needs a look, m.
    pub route_fit_review_m: f64,
}

impl Default for QaLimits {
    fn default() -> Self {
        QaLimits {
            placement: PlacementLimits::default(),
            course_review_deg: 30.0,
            course_reject_deg: 50.0,
            turn_share_review: 0.4,
            turn_share_reject: 0.6,
            one_frame_review: 0.5,
            video_coverage_review: 0.5,
            video_offset_review_s: 0.25,
            agreement_review_deg: 25.0,
            gyro_bias_review_deg_s: 2.0,
            route_fit_review_m: 50.0,
        }
    }
}

/// Sensor time coverage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TimeFigures {
    pub segments: usize,
    /// Gaps longer than 1 s.
    pub gaps: usize,
    /// Grid frames dropped because their window left the sensor coverage.
    pub dropped_outside_coverage: usize,
}

/// The walk within the recording (`--trim walk`): whether one was found, and what the
/// handling at each end cost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WalkFigures {
    /// Whether steps at a gait cadence were found; without them every frame was kept.
    pub found: bool,
    /// Seconds trimmed before the first frame kept and after the last one.
    pub trimmed_start_s: f64,
    pub trimmed_end_s: f64,
    /// Frames of the handling dropped.
    pub dropped_handling: usize,
}

/// What qa.json holds for one session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// The absolute heading estimators against each other on straight stretches.
    pub heading_agreement: Vec<Agreement>,
    /// The gyro bias about gravity; null without the evidence for one.
    pub gyro_bias: Option<GyroBias>,
    pub turn_runs_per_min: f64,
    pub labels: LabelFigures,
    pub time: TimeFigures,
    /// With `--trim walk`: the walk and the handling trimmed; null with `--trim none`.
    pub walk: Option<WalkFigures>,
    /// Outdoors with directions.json: how closely its route follows the cleaned GPS fixes.
    pub route_fit: Option<crate::intent::select::RouteFit>,
    /// With video: the share of labelled frames that have a video frame.
    pub video_coverage: Option<f64>,
    /// The video–sensor offset estimate (`aigd sync`): the correction to add to
    /// `video.start_time`, s; null without video or when the data cannot carry one.
    pub video_offset_s: Option<f64>,
    /// The whole estimate, with its confidence and, when null, the reason; null without video.
    pub video_sync: Option<crate::sync::SyncEstimate>,
    /// The thresholds the verdict was judged by.
    pub limits: QaLimits,
}

/// What the video pass found, for a session with video.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoFigures {
    /// Labelled frames with a video frame.
    pub with_frame: usize,
    /// Labelled frames.
    pub labelled: usize,
    /// The video–sensor offset estimate of the same pass.
    pub sync: Option<crate::sync::SyncEstimate>,
}

/// Assesses a labelled session: measures its figures, then judges them by `lim`.
pub fn assess(
    s: &Session,
    frames: &[Frame],
    dropped: usize,
    rep: &LabelReport,
    o: &LabelOptions,
    video: Option<VideoFigures>,
    lim: &QaLimits,
) -> QaReport {
    let placement = placement::classify(&s.sensors, &lim.placement);
    let course = s.gps.as_deref().and_then(|fixes| {
        let fixes = clean(fixes, &o.gps).fixes;
        let f: Vec<(f64, f64)> = frames.iter().map(|f| (f.t, f.heading_deg)).collect();
        let drift = rep.heading_source == HeadingMethod::Gyro;
        course::fit(&f, &fixes, &CourseParams::default(), drift)
    });
    let fwd = rep
        .forward_axis
        .parse::<crate::session::Axis>()
        .map(|a| a.vector())
        .ok();
    let methods = agreement::estimators(s, rep.magnetometer.status);
    let heading_agreement = fwd.map_or_else(Vec::new, |fwd| {
        agreement::measure(s, frames, &fwd, &methods, o, &AgreementParams::default())
    });
    let gyro_bias = gyro_bias(s, fwd, rep, o, course.as_ref());
    let figures = labels::figures(frames, o.labels.fps);
    let video_coverage = video.as_ref().map(|v| {
        if v.labelled == 0 {
            0.0
        } else {
            v.with_frame as f64 / v.labelled as f64
        }
    });
    let video_sync = video.and_then(|v| v.sync);
    let mut r = QaReport {
        session_id: s.meta.session_id.clone(),
        verdict: Verdict::Good,
        reasons: Vec::new(),
        placement,
        magnetometer: rep.magnetometer.clone(),
        heading_source: rep.heading_source,
        gps_course_rmse_deg: course.map(|c| c.rmse_deg),
        gps_course: course,
        heading_agreement,
        gyro_bias,
        turn_runs_per_min: figures.turn_runs_per_min,
        labels: figures,
        time: TimeFigures {
            segments: rep.segments,
            gaps: rep.gaps,
            dropped_outside_coverage: dropped,
        },
        route_fit: rep.intent.route_fit,
        walk: (o.trim.mode == crate::pipeline::Trim::Walk).then(|| WalkFigures {
            found: rep.walk_span.is_some(),
            trimmed_start_s: rep.trimmed_start_s,
            trimmed_end_s: rep.trimmed_end_s,
            dropped_handling: rep.dropped_handling,
        }),
        video_coverage,
        video_offset_s: video_sync.as_ref().and_then(|e| e.offset_s),
        video_sync,
        limits: *lim,
    };
    judge(&mut r, lim);
    r
}

/// The gyro bias from the most direct evidence the session has: still stretches, else the
/// compass, else (gyro-only outdoors) the drift against the GPS course.
fn gyro_bias(
    s: &Session,
    fwd: Option<nalgebra::Vector3<f64>>,
    rep: &LabelReport,
    o: &LabelOptions,
    course: Option<&CourseFit>,
) -> Option<GyroBias> {
    let p = BiasParams::default();
    if let Some(b) = bias::stationary(&s.sensors, &o.fused, &p) {
        return Some(b);
    }
    if let (true, Some(fwd)) = (rep.magnetometer.usable(), fwd) {
        if let Some(b) = bias::against_compass(&s.sensors, &fwd, &o.fused, &p) {
            return Some(b);
        }
    }
    let c = course?;
    Some(GyroBias {
        deg_per_s: c.drift_deg_per_s?,
        method: bias::BiasMethod::GpsCourse,
        evidence_s: c.span_s,
    })
}

/// Sets the verdict, the reasons and the placement class of `r` from its figures by `lim`.
/// Pure: `aigd qa` re-judges stored reports with other limits.
pub fn judge(r: &mut QaReport, lim: &QaLimits) {
    let mut reasons = placement_reasons(&mut r.placement, lim);
    if r.walk.is_some_and(|w| !w.found) {
        reasons.push((
            Verdict::Reject,
            "no walking found (no steps at a gait cadence of 1.2–2.5 Hz with a plausible amplitude): the phone was not carried on a walk".to_string(),
        ));
    }
    reasons.extend(heading_reasons(r, lim));
    reasons.extend(label_reasons(r, lim));
    reasons.extend(route_reasons(r, lim));
    reasons.extend(video_reasons(r, lim));
    r.verdict = reasons
        .iter()
        .map(|(v, _)| *v)
        .max()
        .unwrap_or(Verdict::Good);
    r.reasons = reasons.into_iter().map(|(_, s)| s).collect();
    r.limits = *lim;
}

/// A reason with the verdict it calls for.
type Reason = (Verdict, String);

/// Classifies the placement again by `lim`; a pocket, a swing or an unknown placement needs a
/// look.
fn placement_reasons(p: &mut PlacementReport, lim: &QaLimits) -> Vec<Reason> {
    let mut reasons = Vec::new();
    p.placement = placement::class_of(
        p.up_from_screen_normal_deg,
        p.swing_deg.unwrap_or(f64::NAN),
        &lim.placement,
    );
    let swing = p
        .swing_deg
        .map_or("unmeasured".into(), |s| format!("{s:.0}°"));
    match p.placement {
        Placement::Pocket | Placement::Swing => reasons.push((
            Verdict::Review,
            format!(
                "placement {}: the attitude swings {swing} at the stride rate, so the camera does not face the walking direction",
                p.placement
            ),
        )),
        Placement::Unknown => reasons.push((
            Verdict::Review,
            format!(
                "placement unknown: gravity {:.0}° from the screen normal with a swing {swing}",
                p.up_from_screen_normal_deg
            ),
        )),
        Placement::Chest | Placement::Hand => {}
    }
    reasons
}

/// The heading against the GPS course, against an estimator on another sensor, and the gyro
/// bias when the heading uses the gyro.
fn heading_reasons(r: &QaReport, lim: &QaLimits) -> Vec<Reason> {
    let mut reasons = Vec::new();
    if let Some(c) = &r.gps_course {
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
    let used = r.heading_source;
    for a in &r.heading_agreement {
        // Only estimators on different sensors check each other: fused and compass share the
        // magnetometer, so their agreement is reported but not judged.
        let involves_used = a.a == used || a.b == used;
        let independent = (a.a == HeadingMethod::Os) != (a.b == HeadingMethod::Os);
        if involves_used && independent && a.rmse_deg > lim.agreement_review_deg {
            reasons.push((
                Verdict::Review,
                format!(
                    "the {} and {} headings differ by {:.0}° RMS over {} straight frames (offset {:.0}° removed)",
                    a.a, a.b, a.rmse_deg, a.frames, a.offset_deg
                ),
            ));
        }
    }
    let gyro_used = matches!(used, HeadingMethod::Gyro | HeadingMethod::Fused);
    if let (true, Some(b)) = (gyro_used, &r.gyro_bias) {
        if b.deg_per_s.abs() > lim.gyro_bias_review_deg_s {
            reasons.push((
                Verdict::Review,
                format!(
                    "the gyro drifts {:.2}°/s about gravity ({} estimate over {:.0} s): each 0.5 s heading change is off by {:.1}°",
                    b.deg_per_s,
                    b.method,
                    b.evidence_s,
                    0.5 * b.deg_per_s.abs()
                ),
            ));
        }
    }
    reasons
}

/// Too many turn frames, or flicker.
fn label_reasons(r: &QaReport, lim: &QaLimits) -> Vec<Reason> {
    let mut reasons = Vec::new();
    let share = r.labels.turn_frame_share;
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
    if r.labels.one_frame_run_share > lim.one_frame_review {
        reasons.push((
            Verdict::Review,
            format!(
                "{:.0}% of turn runs are one frame long: the heading flickers",
                100.0 * r.labels.one_frame_run_share
            ),
        ));
    }
    reasons
}

/// A route in directions.json that leaves the walk.
fn route_reasons(r: &QaReport, lim: &QaLimits) -> Vec<Reason> {
    let Some(f) = r.route_fit.filter(|f| f.p90_m > lim.route_fit_review_m) else {
        return Vec::new();
    };
    vec![(
        Verdict::Review,
        format!(
            "the route in directions.json is {:.0} m from the walk at the 90th percentile (median {:.0} m, {:.0}% of fixes within 25 m): its intent would mislead",
            f.p90_m,
            f.median_m,
            100.0 * f.within_25m
        ),
    )]
}

/// Too few labelled frames with video, or a measured video–sensor offset.
fn video_reasons(r: &QaReport, lim: &QaLimits) -> Vec<Reason> {
    let mut reasons = Vec::new();
    if let Some(c) = r.video_coverage.filter(|c| *c < lim.video_coverage_review) {
        reasons.push((
            Verdict::Review,
            format!(
                "only {:.0}% of the labelled frames have a video frame: check video.start_time",
                100.0 * c
            ),
        ));
    }
    if let Some(x) = r
        .video_offset_s
        .filter(|x| x.abs() > lim.video_offset_review_s)
    {
        let c = r
            .video_sync
            .as_ref()
            .and_then(|e| e.confidence)
            .unwrap_or(0.0);
        reasons.push((
            Verdict::Review,
            format!(
                "the video is {x:+.2} s off the sensors (sync estimate, confidence {c:.2}): check it and run aigd sync --apply"
            ),
        ));
    }
    reasons
}
