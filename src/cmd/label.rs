use crate::cli::{LabelArgs, LabelParamArgs};
use aigd::heading::FusedParams;
use aigd::intent::gps::GpsCleaning;
use aigd::labels::{turn_runs, LabelParams, Turn};
use aigd::pipeline::{label_session, LabelOptions};
use aigd::session::{read_session, SensorChecks};
use aigd::write::{atomic::check_new, parquet};
use serde_json::json;

impl LabelParamArgs {
    pub fn options(&self) -> LabelOptions {
        LabelOptions {
            labels: LabelParams {
                horizon_s: self.horizon_s,
                window_s: self.window_s,
                threshold_deg: self.threshold_deg,
                fps: self.fps,
            },
            method: self.heading,
            fused: FusedParams {
                smooth_hz: self.smooth_hz,
                ..FusedParams::default()
            },
            mag: Default::default(),
            gps: GpsCleaning {
                max_accuracy_m: self.gps_max_accuracy_m,
                ..GpsCleaning::default()
            },
            trim: aigd::pipeline::TrimParams {
                mode: self.trim,
                margin_s: self.trim_margin_s,
            },
        }
    }

    pub fn checks(&self) -> SensorChecks {
        SensorChecks {
            allow_inverted: self.allow_inverted,
        }
    }
}

/// The details `--verbose` prints about the sensors.
fn details(id: &str, report: &aigd::pipeline::LabelReport) {
    if !report.ignored_columns.is_empty() {
        let cols = report.ignored_columns.join(", ");
        eprintln!("{id}: ignored columns in sensors.csv: {cols}");
    }
    eprintln!(
        "{id}: {} sensor rows ({} exact duplicates dropped), {} gap(s) over 1 s, forward axis {}{}, working rate {} Hz",
        report.sensor_rows,
        report.duplicate_rows,
        report.gaps,
        report.forward_axis,
        if report.forward_axis_detected { " (detected)" } else { "" },
        report.working_rate_hz
    );
}

pub fn run(a: &LabelArgs, verbose: bool) -> anyhow::Result<()> {
    let out = a.out_dir.join(aigd::work::LABELS_FILE);
    check_new(&out, a.force)?;
    let session = read_session(&a.session_dir, a.params.checks())?;
    let opts = a.params.options();
    let (labelled, report) = label_session(&session, &opts)?;
    let id = &session.meta.session_id;
    let warnings: Vec<aigd::warning::Warning> = report
        .warnings
        .iter()
        .chain(&report.intent.warnings)
        .cloned()
        .collect();
    for w in &warnings {
        eprintln!("warning: {id}: {w}");
    }
    if verbose {
        details(id, &report);
    }
    let params = aigd::work::LabelRecord::of(&opts);
    let meta = aigd::work::label_metadata(&session.meta, &params, &report);
    let mut df =
        aigd::work::labels::labels_frame(id, &report.heading_source.to_string(), &labelled.frames)?;
    parquet::write_parquet(&out, a.force, &mut df, &meta)?;
    let c = TurnCounts::of(&labelled.frames);
    let frames = labelled.frames.len();
    if a.json {
        let (warnings, warning_details) = aigd::warning::json_pair(&warnings);
        let summary = json!({
            "session_id": id, "output": out, "frames": frames, "left": c.left, "right": c.right,
            "front": c.front, "turn_runs": c.runs, "heading_source": report.heading_source,
            "dropped_outside_coverage": labelled.dropped, "dropped_handling": labelled.dropped_handling,
            "params": params, "report": report,
            "warnings": warnings, "warning_details": warning_details,
        });
        return super::emit(&summary.to_string());
    }
    super::emit(&format!(
        "{id}: {frames} frames (LEFT {}, RIGHT {}, FRONT {}; {} turn runs), {} dropped outside sensor coverage, heading {} (magnetometer {}) -> {}",
        c.left, c.right, c.front, c.runs,
        labelled.dropped,
        report.heading_source,
        report.magnetometer.status,
        out.display()
    ))
}

/// Frames per class and turn runs.
struct TurnCounts {
    left: usize,
    right: usize,
    front: usize,
    runs: usize,
}

impl TurnCounts {
    fn of(frames: &[aigd::labels::Frame]) -> TurnCounts {
        let count = |d: Turn| frames.iter().filter(|f| f.turn == d).count();
        let turns: Vec<Turn> = frames.iter().map(|f| f.turn).collect();
        TurnCounts {
            left: count(Turn::Left),
            right: count(Turn::Right),
            front: count(Turn::Front),
            runs: turn_runs(&turns).len(),
        }
    }
}
