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
        }
    }

    pub fn checks(&self) -> SensorChecks {
        SensorChecks {
            allow_inverted: self.allow_inverted,
        }
    }
}

/// The parameters that made an output, recorded in its metadata.
pub fn params_json(o: &LabelOptions) -> serde_json::Value {
    serde_json::to_value(aigd::work::LabelRecord::of(o)).expect("params serialise")
}

pub fn run(a: &LabelArgs, verbose: bool) -> anyhow::Result<()> {
    let out = a.out_dir.join("labels.parquet");
    check_new(&out, a.force)?;
    let session = read_session(&a.session_dir, a.params.checks())?;
    let opts = a.params.options();
    let (labelled, report) = label_session(&session, &opts)?;
    let id = &session.meta.session_id;
    let warnings: Vec<&String> = report
        .warnings
        .iter()
        .chain(&report.intent.warnings)
        .collect();
    for w in &warnings {
        eprintln!("warning: {id}: {w}");
    }
    if verbose {
        if !report.ignored_columns.is_empty() {
            eprintln!(
                "{id}: ignored columns in sensors.csv: {}",
                report.ignored_columns.join(", ")
            );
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
    let params = params_json(&opts);
    let meta = json!({ "tool": aigd::TOOL, "session_id": id, "scene": session.meta.scene, "environment": session.meta.environment, "params": params, "report": report });
    let source = report.heading_source.to_string();
    let mut df = parquet::labels_frame(id, &source, &labelled.frames)?;
    parquet::write_parquet(&out, a.force, &mut df, &meta.to_string())?;

    let count = |d: Turn| labelled.frames.iter().filter(|f| f.turn == d).count();
    let turns: Vec<Turn> = labelled.frames.iter().map(|f| f.turn).collect();
    let runs = turn_runs(&turns).len();
    let (l, r, f) = (count(Turn::Left), count(Turn::Right), count(Turn::Front));
    if a.json {
        let summary = json!({
            "session_id": id,
            "output": out,
            "frames": labelled.frames.len(),
            "left": l,
            "right": r,
            "front": f,
            "turn_runs": runs,
            "heading_source": report.heading_source,
            "dropped_outside_coverage": labelled.dropped,
            "params": params,
            "report": report,
            "warnings": warnings,
        });
        super::emit(&summary.to_string())
    } else {
        super::emit(&format!(
            "{id}: {} frames (LEFT {l}, RIGHT {r}, FRONT {f}; {runs} turn runs), {} dropped outside sensor coverage, heading {} (magnetometer {}) -> {}",
            labelled.frames.len(),
            labelled.dropped,
            report.heading_source,
            report.magnetometer.status,
            out.display()
        ))
    }
}
