use crate::cli::{
    GoproArgs, ImportCommand, ImportCommon, PhyphoxArgs, SensorLoggerArgs, SessionOut, SignsArg,
};
use aigd::import::archive::{Export, Limits};
use aigd::import::gopro;
use aigd::import::phyphox;
use aigd::import::sensorlogger::{self, Signs};
use aigd::import::session::{self as new, NewSession, Target};
use aigd::session::is_safe_id;
use serde_json::json;
use std::path::Path;

pub fn run(c: &ImportCommand, verbose: bool) -> anyhow::Result<()> {
    match c {
        ImportCommand::Phyphox(a) => phyphox_run(a, verbose),
        ImportCommand::Sensorlogger(a) => sensorlogger_run(a, verbose),
        ImportCommand::Gopro(a) => gopro_run(a),
    }
}

/// Under `-v`, the files that counted as absent (empty, or a header without rows).
fn say_ignored(id: &str, ignored: &[aigd::import::archive::Ignored], verbose: bool) {
    if verbose {
        for i in ignored {
            eprintln!("{id}: ignored {}: {}", i.file, i.reason);
        }
    }
}

fn limits(c: &ImportCommon) -> Limits {
    Limits {
        max_entries: c.max_entries as usize,
        max_bytes: c.max_unzipped_mb.saturating_mul(1 << 20),
    }
}

/// The session id: `--session-id`, else the export's name with unsafe characters replaced.
fn session_id(given: Option<&String>, export: &Path) -> anyhow::Result<String> {
    if let Some(id) = given {
        anyhow::ensure!(
            is_safe_id(id),
            "--session-id {id:?} is not 1-128 characters of A-Z a-z 0-9 . _ - (not starting with '.')"
        );
        return Ok(id.clone());
    }
    let stem = export
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = [".zip", ".mp4", ".MP4"]
        .iter()
        .find_map(|x| stem.strip_suffix(x))
        .unwrap_or(&stem);
    let mut id: String = stem
        .chars()
        .map(|ch| {
            if ch.is_ascii_alphanumeric() || "._-".contains(ch) {
                ch
            } else {
                '-'
            }
        })
        .take(128)
        .collect();
    while id.starts_with('.') {
        id.remove(0);
    }
    anyhow::ensure!(
        is_safe_id(&id),
        "cannot make a session id from {stem:?}; pass --session-id"
    );
    Ok(id)
}

/// Where the session goes, after checking that the output may be written; `name` gives the
/// session id when `--session-id` does not.
fn target(o: &SessionOut, name: &Path) -> anyhow::Result<Target> {
    let t = Target {
        session_id: session_id(o.session_id.as_ref(), name)?,
        scene: o.scene.clone(),
        environment: o.environment,
    };
    check_out(&o.out_dir, o.force)?;
    Ok(t)
}

/// The target, and the opened export.
fn open_export(c: &ImportCommon, export: &Path) -> anyhow::Result<(Target, Export)> {
    let t = target(&c.out, export)?;
    Ok((t, Export::open(export, limits(c))?))
}

fn warn(id: &str, warnings: &[impl std::fmt::Display]) {
    for w in warnings {
        eprintln!("warning: {id}: {w}");
    }
}

/// The sampling rate, gaps over 1 s and duration of the imported sensors.
fn span(s: &aigd::session::Sensors) -> (f64, usize, f64) {
    let (rate, gaps) = aigd::import::sampling(&s.t);
    let span = s.t.last().unwrap_or(&0.0) - s.t.first().unwrap_or(&0.0);
    (rate, gaps, span)
}

fn magnetometer(s: &aigd::session::Sensors) -> &'static str {
    if s.mag.is_some() {
        "magnetometer"
    } else {
        "no magnetometer"
    }
}

/// Refuses an existing output without `--force`, before any reading.
fn check_out(out: &Path, force: bool) -> anyhow::Result<()> {
    if out.exists() && !force {
        return Err(aigd::Error::Exists {
            path: out.to_path_buf(),
        }
        .into());
    }
    Ok(())
}

fn phyphox_run(a: &PhyphoxArgs, verbose: bool) -> anyhow::Result<()> {
    let (t, mut export) = open_export(&a.common, &a.export)?;
    let c = &a.common.out;
    let imp = phyphox::import(&mut export, a.start_time)?;
    let s = new::phyphox(&imp, &t, &a.export);
    s.write(&c.out_dir, c.force)?;
    warn(&t.session_id, &imp.warnings);
    say_ignored(&t.session_id, &imp.ignored, verbose);
    phyphox_report(c, &imp, &s)
}

fn phyphox_report(c: &SessionOut, imp: &phyphox::Imported, new: &NewSession) -> anyhow::Result<()> {
    let (id, s) = (&new.meta.session_id, &imp.sensors);
    let (rate, gaps, span) = span(s);
    let gps_fixes = imp.gps.len();
    if c.json {
        let (texts, details) = aigd::warning::json_pair(&imp.warnings);
        let nan_rows: serde_json::Map<String, serde_json::Value> = imp
            .nan_rows
            .iter()
            .map(|(f, n)| (f.clone(), json!(n)))
            .collect();
        return super::emit(
            &json!({
                "session_id": id, "out_dir": c.out_dir, "rows": s.t.len(), "rate_hz": rate,
                "gaps": gaps, "duration_s": span, "start_time": imp.start_time,
                "start_source": imp.start_source, "start_time_known": imp.start_source != phyphox::StartSource::Placeholder,
                "pauses": imp.pauses, "paused_s": imp.paused_s,
                "magnetometer": s.mag.is_some(), "nan_rows": nan_rows,
                "gps_fixes": gps_fixes, "gps_dropped": imp.gps_dropped,
                "gps_disordered": imp.gps_disordered, "gps_written": new.gps_written,
                "ignored": imp.ignored,
                "import": new.meta.import, "warnings": texts, "warning_details": details,
            })
            .to_string(),
        );
    }
    super::emit(&format!(
        "{id}: {} rows at {rate:.1} Hz (gyroscope time base), {span:.1} s, {gaps} gaps over 1 s, {}, GPS {}{} -> {}",
        s.t.len(),
        magnetometer(s),
        if new.gps_written { format!("{gps_fixes} fixes") } else { "not written".into() },
        dropped_note(imp.gps_dropped, imp.gps_disordered),
        c.out_dir.display()
    ))
}

/// " (3 without accuracy, 1 repeated or out of order dropped)", or nothing.
fn dropped_note(dropped: usize, disordered: usize) -> String {
    let mut parts = Vec::new();
    if dropped > 0 {
        parts.push(format!("{dropped} without accuracy"));
    }
    if disordered > 0 {
        parts.push(format!("{disordered} repeated or out of order"));
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!(" ({} dropped)", parts.join(", "))
    }
}

fn sensorlogger_run(a: &SensorLoggerArgs, verbose: bool) -> anyhow::Result<()> {
    let (t, mut export) = open_export(&a.common, &a.export)?;
    let c = &a.common.out;
    let forced = a.signs.map(|s| match s {
        SignsArg::Android => Signs::Android,
        SignsArg::Ios => Signs::Ios,
    });
    let mut imp = sensorlogger::import(&mut export, forced, &a.export)?;
    let s = new::sensorlogger(&mut imp, &t, &a.export);
    s.write(&c.out_dir, c.force)?;
    warn(&t.session_id, &imp.warnings);
    say_ignored(&t.session_id, &imp.ignored, verbose);
    sensorlogger_report(c, &imp, &s)
}

fn sensorlogger_report(
    c: &SessionOut,
    imp: &sensorlogger::Imported,
    new: &NewSession,
) -> anyhow::Result<()> {
    let (id, s) = (&new.meta.session_id, &imp.sensors);
    let (rate, gaps, span) = span(s);
    let gps_fixes = imp.gps.len();
    if c.json {
        let (texts, details) = aigd::warning::json_pair(&imp.warnings);
        return super::emit(
            &json!({
                "session_id": id, "out_dir": c.out_dir, "rows": s.t.len(), "rate_hz": rate,
                "gaps": gaps, "duration_s": span, "signs": imp.signs, "sources": imp.sources,
                "ignored": imp.ignored,
                "metadata": imp.metadata, "gps_fixes": gps_fixes, "gps_dropped": imp.gps_dropped,
                "gps_disordered": imp.gps_disordered,
                "gps_written": new.gps_written, "steps": s.steps.is_some(), "magnetometer": s.mag.is_some(),
                "import": new.meta.import,
                "orientation": imp.orientation.is_some(), "video": imp.video,
                "warnings": texts, "warning_details": details,
            })
            .to_string(),
        );
    }
    super::emit(&format!(
        "{id}: {} rows at {rate:.1} Hz (gyroscope time base), {span:.1} s, {gaps} gaps over 1 s, signs {:?} ({}), {}, GPS {}{}{} -> {}",
        s.t.len(),
        imp.signs.signs,
        imp.signs.reason,
        magnetometer(s),
        if new.gps_written { format!("{gps_fixes} fixes") } else { "not written".into() },
        dropped_note(imp.gps_dropped, imp.gps_disordered),
        if imp.video.is_some() { ", video" } else { "" },
        c.out_dir.display()
    ))
}

fn gopro_run(a: &GoproArgs) -> anyhow::Result<()> {
    let o = &a.out;
    let clips = gopro::order_chapters(&a.clips)?;
    let t = target(o, &clips[0])?;
    let imp = gopro::import(&clips, a.start_time)?;
    let s = new::gopro(&imp, &t, &clips);
    let mut warnings = imp.warnings.clone();
    warnings.extend(new::write_gopro(
        &s,
        &o.out_dir,
        o.force,
        &clips,
        &imp.chapters,
    )?);
    warn(&t.session_id, &warnings);
    gopro_report(o, &imp, &s, clips.len(), &warnings)
}

fn gopro_report(
    o: &SessionOut,
    imp: &gopro::GoproImport,
    new: &NewSession,
    chapters: usize,
    warnings: &[aigd::warning::Warning],
) -> anyhow::Result<()> {
    let (id, s) = (&new.meta.session_id, &imp.sensors);
    let (rate, gaps, span) = span(s);
    let gps_fixes = imp.gps.len();
    if o.json {
        let (texts, details) = aigd::warning::json_pair(warnings);
        return super::emit(
            &json!({
                "session_id": id, "out_dir": o.out_dir, "camera": imp.camera, "rows": s.t.len(),
                "rate_hz": rate, "gaps": gaps, "duration_s": span, "start_time": imp.start_time,
                "start_source": imp.start_source, "axes_from": imp.axes_from,
                "magnetometer": s.mag.is_some(), "gps_fixes": gps_fixes,
                "gps_dropped": imp.gps_dropped, "gps_written": new.gps_written,
                "chapters": imp.chapters, "import": new.meta.import, "warnings": texts,
                "warning_details": details,
            })
            .to_string(),
        );
    }
    super::emit(&format!(
        "{id}: {} ({chapters} chapter{}), {} rows at {rate:.1} Hz, {span:.1} s, {gaps} gaps over 1 s, {}, GPS {} -> {}",
        new::camera(imp),
        if chapters == 1 { "" } else { "s" },
        s.t.len(),
        magnetometer(s),
        if new.gps_written {
            format!("{gps_fixes} fixes ({} dropped without a 3D fix)", imp.gps_dropped)
        } else {
            "not written".into()
        },
        o.out_dir.display()
    ))
}
