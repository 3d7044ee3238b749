use crate::cli::QaArgs;
use aigd::ingest::QA_FILE;
use anyhow::Context;
use serde_json::{json, Value};
use std::fmt::Write as _;

pub fn run(a: &QaArgs) -> anyhow::Result<()> {
    let mut sessions = Vec::new();
    for labels in super::turns::label_files(&a.work_dirs)? {
        let dir = labels.parent().unwrap_or(std::path::Path::new("."));
        let path = dir.join(QA_FILE);
        let text = std::fs::read(&path).with_context(|| {
            format!(
                "{}: missing or unreadable; it is written by aigd ingest from this version on: rerun aigd ingest --force",
                path.display()
            )
        })?;
        let v: Value = serde_json::from_slice(&text)
            .with_context(|| format!("{}: not valid JSON", path.display()))?;
        sessions.push(v);
    }
    if a.json {
        return super::emit(&json!({ "sessions": sessions }).to_string());
    }
    let mut out = String::from(
        "session_id            verdict  placement  magnetometer  heading  gps_course_rmse  turn_runs/min  reasons\n",
    );
    for s in &sessions {
        let rmse = s["gps_course_rmse_deg"]
            .as_f64()
            .map_or("-".to_string(), |r| format!("{r:.1}°"));
        let reasons: Vec<&str> = s["reasons"]
            .as_array()
            .map(|r| r.iter().filter_map(Value::as_str).collect())
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "{:<21} {:<8} {:<10} {:<13} {:<8} {:>15} {:>14}  {}",
            s["session_id"].as_str().unwrap_or("?"),
            s["verdict"].as_str().unwrap_or("?"),
            s["placement"]["placement"].as_str().unwrap_or("?"),
            s["magnetometer"]["status"].as_str().unwrap_or("?"),
            s["heading_source"].as_str().unwrap_or("?"),
            rmse,
            format!("{:.1}", s["turn_runs_per_min"].as_f64().unwrap_or(f64::NAN)),
            if reasons.is_empty() {
                "-".to_string()
            } else {
                reasons.join("; ")
            }
        );
    }
    super::emit(out.trim_end())
}
