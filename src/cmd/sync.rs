use crate::cli::SyncArgs;
use aigd::heading::FusedParams;
use aigd::session::{read_meta, read_session, SensorChecks, SessionMeta, VideoSync};
use aigd::sync::{estimate, yaw_rates, SyncEstimate, SyncParams};
use aigd::video::{sample_video, DecodeMode, SampleOptions};
use serde_json::{json, Value};
use std::path::Path;

pub fn run(a: &SyncArgs) -> anyhow::Result<bool> {
    let p = SyncParams {
        max_lag_s: a.max_lag_s,
        fov_deg: a.fov_deg,
        ..SyncParams::default()
    };
    let mut rows = Vec::new();
    let mut failed = 0;
    for dir in &a.sessions {
        match measure(dir, &p).and_then(|(meta, e)| {
            let applied = if a.apply {
                apply(dir, meta.clone(), &e)?
            } else {
                None
            };
            Ok(row(&meta, &e, applied))
        }) {
            Ok(r) => rows.push(r),
            Err(e) => {
                failed += 1;
                eprintln!("error: {e}");
                rows.push(json!({ "session_dir": dir, "error": e.to_string(), "detail": super::error_json(&e) }));
            }
        }
    }
    if a.json {
        super::emit(&json!({ "sessions": rows, "failed": failed }).to_string())?;
    } else {
        for r in rows.iter().filter(|r| r.get("error").is_none()) {
            super::emit(&line(r))?;
        }
    }
    Ok(failed == 0)
}

/// Decodes the session's video once for its image motion and estimates the offset.
pub fn measure(dir: &Path, p: &SyncParams) -> anyhow::Result<(SessionMeta, SyncEstimate)> {
    let meta = read_meta(dir)?;
    let Some(v) = meta.video.clone() else {
        anyhow::bail!(
            "{}: the session has no video to sync",
            dir.join("session.json").display()
        );
    };
    let checks = SensorChecks {
        allow_inverted: meta.import.is_some(),
    };
    let session = read_session(dir, checks)?;
    // Every frame: the motion is all this pass is for, and no grid frame is wanted.
    let o = SampleOptions {
        measure_motion: true,
        decode: DecodeMode::All,
        ..SampleOptions::default()
    };
    let vr = sample_video(&dir.join(&v.path), &o, |_| false, |_, _| Ok(()))?;
    let rates = yaw_rates(&session.sensors, &FusedParams::default());
    Ok((meta, estimate(&vr.motion, v.start_time, &rates, p)))
}

/// Writes the corrected start into session.json, unless there is no estimate or it is within a
/// quarter of a 30 fps frame (so a second --apply changes nothing). The correction applied.
fn apply(dir: &Path, mut meta: SessionMeta, e: &SyncEstimate) -> anyhow::Result<Option<f64>> {
    let (Some(offset), Some(v)) = (e.offset_s, meta.video.as_mut()) else {
        return Ok(None);
    };
    if offset.abs() < 1.0 / 120.0 {
        return Ok(None);
    }
    v.sync = Some(VideoSync {
        start_time_before: v.start_time,
        offset_s: offset,
        confidence: e.confidence.unwrap_or(0.0),
        turns_used: e.turns_used,
        peak_correlation: e.peak_correlation.unwrap_or(0.0),
        tool: aigd::TOOL.to_string(),
    });
    let (before, after) = (v.start_time, v.start_time + offset);
    v.start_time = after;
    aigd::write::session::write_meta(dir, &meta)?;
    eprintln!(
        "{}: video.start_time {before:.3} -> {after:.3} (the old value and the estimate are under video.sync)",
        dir.join("session.json").display(),
    );
    Ok(Some(offset))
}

fn row(meta: &SessionMeta, e: &SyncEstimate, applied: Option<f64>) -> Value {
    let mut v = serde_json::to_value(e).expect("estimate serialises");
    v["session_id"] = json!(meta.session_id);
    v["applied_s"] = json!(applied);
    v
}

fn line(r: &Value) -> String {
    let f = |k: &str, d: usize| {
        r[k].as_f64()
            .map_or("-".to_string(), |x| format!("{x:.d$}"))
    };
    format!(
        "{}: offset {} s, confidence {}, {} turns{}{}",
        r["session_id"].as_str().unwrap_or("?"),
        f("offset_s", 3),
        f("confidence", 2),
        r["turns_used"],
        r["reason"]
            .as_str()
            .map_or(String::new(), |s| format!(" ({s})")),
        r["applied_s"]
            .as_f64()
            .map_or(String::new(), |x| format!(", applied {x:+.3} s")),
    )
}
