//! The work-dir format (docs/video.md, "The work directory"): the files of a session's work
//! dir, and the parameter records that say what made them, written once and read back typed.

use crate::pipeline::LabelOptions;
use serde::{Deserialize, Serialize};

pub mod frames;
pub mod labels;
pub mod qa;
pub mod relabel;

pub const LABELS_FILE: &str = "labels.parquet";
pub const FRAMES_FILE: &str = "frames.parquet";
/// Records the tool, parameters and counts; also how reruns know what made a work dir.
pub const INGEST_FILE: &str = "ingest.json";
/// The curation verdict and its figures (schemas/qa.schema.json, docs/quality.md).
pub const QA_FILE: &str = "qa.json";

/// The 'aigd' metadata of a labels.parquet: the tool, the session, the parameters that made it
/// (`LabelRecord` for `aigd label`, `Params` for `aigd ingest`) and the labelling report.
pub fn label_metadata(
    meta: &crate::session::SessionMeta,
    params: &impl Serialize,
    report: &crate::pipeline::LabelReport,
) -> String {
    serde_json::json!({
        "tool": crate::TOOL, "session_id": meta.session_id, "scene": meta.scene,
        "environment": meta.environment, "params": params, "report": report,
    })
    .to_string()
}

/// The labels.parquet files under `dirs`: a directory holding one, or a work dir whose
/// subdirectories hold one each (sorted by name), in the order given.
pub fn label_files(dirs: &[std::path::PathBuf]) -> crate::error::Result<Vec<std::path::PathBuf>> {
    use crate::error::{Error, Location};
    let mut out = Vec::new();
    for d in dirs {
        let own = d.join(LABELS_FILE);
        if own.is_file() {
            out.push(own);
            continue;
        }
        let mut subs: Vec<std::path::PathBuf> = std::fs::read_dir(d)
            .map_err(|e| Error::io(d, e))?
            .filter_map(|e| e.ok().map(|e| e.path().join(LABELS_FILE)))
            .filter(|p| p.is_file())
            .collect();
        if subs.is_empty() {
            return Err(Error::input(
                Location::file(d),
                crate::error::Problem::lacks("labels.parquet in it or in its subdirectories"),
                "run aigd ingest first",
            ));
        }
        subs.sort();
        out.extend(subs);
    }
    Ok(out)
}

/// The part of ingest.json (schemas/ingest.schema.json) that a rerun reads back: for the
/// freshness check and the report of a skipped session. Typed and without defaults: a record
/// that lacks one of these fields is not up to date.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct IngestRecord {
    pub tool: String,
    pub session_id: String,
    /// Compared as written ([`Params`] as JSON), so that a field added later makes old work
    /// dirs out of date rather than equal.
    pub params: serde_json::Value,
    pub frames: usize,
    pub dropped_outside_coverage: usize,
    pub dropped_handling: usize,
    pub dropped_no_video: usize,
    pub dropped_no_sensors: usize,
    pub video_start_correction_s: f64,
    pub inputs: Vec<String>,
    /// The video–sensor offset measured (null without video or with `--no-sync`).
    pub sync: Option<crate::sync::SyncEstimate>,
}

impl IngestRecord {
    /// The record in `work_dir`; one that is missing, or not one this aigd reads, is refused
    /// with the line and column where reading stopped.
    pub fn read(work_dir: &std::path::Path) -> crate::error::Result<IngestRecord> {
        let path = work_dir.join(INGEST_FILE);
        let bytes = std::fs::read(&path).map_err(|e| crate::error::Error::io(&path, e))?;
        serde_json::from_slice(&bytes).map_err(|e| {
            crate::error::Error::input(
                crate::error::Location::at(&path, e.line() as u64, e.column() as u64),
                crate::error::Problem::unreadable("an ingest.json of this aigd version", e),
                "rebuild the work dir with aigd ingest --force",
            )
        })
    }

    /// The parameters, typed.
    pub fn params(&self, work_dir: &std::path::Path) -> crate::error::Result<Params> {
        serde_json::from_value(self.params.clone()).map_err(|e| {
            crate::error::Error::input(
                crate::error::Location::file(&work_dir.join(INGEST_FILE)),
                crate::error::Problem::unreadable("params this aigd records", e),
                "rebuild the work dir with aigd ingest --force",
            )
        })
    }
}

/// The parameters recorded in ingest.json and compared on reruns: everything that changes a
/// label or a frame byte, and nothing per-session or resolved (the heading actually used) and
/// nothing that changes only the verdict (the `--qa-*` thresholds, recorded in qa.json).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// The labelling part, as `aigd label` records it (flattened: one flat JSON object).
    #[serde(flatten)]
    pub label: LabelRecord,
    pub allow_inverted: bool,
    pub image_size: u32,
    pub fit: crate::video::Fit,
    pub max_frame_offset_s: f64,
}

/// The labelling parameters recorded in a labels.parquet's metadata (`params`), by `aigd label`
/// and (with more beside them) by `aigd ingest`: what the worklist, relabelling and review need
/// to rebuild the turn events.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LabelRecord {
    pub horizon_s: f64,
    pub window_s: f64,
    pub threshold_deg: f64,
    pub fps: f64,
    pub heading: crate::heading::HeadingMethod,
    pub smooth_hz: f64,
    pub gravity_hz: f64,
    pub mag_median_s: usize,
    pub mag_mean_s: usize,
    pub gps_max_accuracy_m: f64,
    pub gps_max_speed_mps: f64,
    pub gps_max_gap_s: f64,
    /// `--trim`: whether the handling's frames at the ends are dropped, and the margin kept.
    pub trim: crate::pipeline::Trim,
    pub trim_margin_s: f64,
}

impl LabelRecord {
    pub fn of(o: &LabelOptions) -> LabelRecord {
        LabelRecord {
            horizon_s: o.labels.horizon_s,
            window_s: o.labels.window_s,
            threshold_deg: o.labels.threshold_deg,
            fps: o.labels.fps,
            heading: o.method,
            smooth_hz: o.fused.smooth_hz,
            gravity_hz: o.fused.gravity_hz,
            mag_median_s: o.fused.mag_median_s,
            mag_mean_s: o.fused.mag_mean_s,
            gps_max_accuracy_m: o.gps.max_accuracy_m,
            gps_max_speed_mps: o.gps.max_speed_mps,
            gps_max_gap_s: o.gps.max_gap_s,
            trim: o.trim.mode,
            trim_margin_s: o.trim.margin_s,
        }
    }

    /// The record in the `aigd` metadata of labels.parquet at `path`: no defaults, a file
    /// without one is refused.
    pub fn from_metadata(
        path: &std::path::Path,
        meta: &serde_json::Value,
    ) -> crate::error::Result<LabelRecord> {
        serde_json::from_value(meta["params"].clone()).map_err(|e| {
            crate::error::Error::input(
                crate::error::Location::file(path),
                crate::error::Problem::unreadable("metadata with complete labelling parameters", e),
                "rebuild it with aigd label or aigd ingest",
            )
        })
    }
}
