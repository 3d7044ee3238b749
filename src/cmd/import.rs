use crate::cli::{GoproArgs, ImportCommand, ImportCommon, PhyphoxArgs, SensorLoggerArgs, SignsArg};
use aigd::import::archive::{Export, Limits};
use aigd::import::gopro;
use aigd::import::phyphox;
use aigd::import::sensorlogger::{self, Signs};
use aigd::session::VideoRef;
use aigd::session::{
    is_safe_id, App, Axes, AxesSource, Environment, ImportRecord, SessionMeta, FORMAT,
};
use aigd::write::session::{
    sensors_csv_of, write_session_dir, write_session_dir_with, SessionFile,
};
use serde_json::json;
use std::path::Path;

pub fn run(c: &ImportCommand) -> anyhow::Result<()> {
    match c {
        ImportCommand::Phyphox(a) => phyphox_run(a),
        ImportCommand::Sensorlogger(a) => sensorlogger_run(a),
        ImportCommand::Gopro(a) => gopro_run(a),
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

/// Adds gps.csv for outdoor sessions; indoors it is left out, with a note. True when written.
fn gps_file(
    gps: Option<&str>,
    env: Environment,
    files: &mut Vec<SessionFile>,
    notes: &mut Vec<String>,
) -> bool {
    match (gps, env) {
        (Some(g), Environment::Outdoor) => {
            files.push(SessionFile {
                name: "gps.csv".into(),
                bytes: g.as_bytes().to_vec(),
            });
            true
        }
        (Some(_), Environment::Indoor) => {
            notes.push("Location.csv not imported: indoor session".into());
            false
        }
        _ => false,
    }
}

/// The session id, after checking that the output may be written, and the opened export.
fn open_export(c: &ImportCommon, export: &Path) -> anyhow::Result<(String, Export)> {
    let id = session_id(c.out.session_id.as_ref(), export)?;
    check_out(&c.out.out_dir, c.out.force)?;
    Ok((id, Export::open(export, limits(c))?))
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

fn phyphox_run(a: &PhyphoxArgs) -> anyhow::Result<()> {
    let (id, mut export) = open_export(&a.common, &a.export)?;
    let c = &a.common.out;
    let imp = phyphox::import(&mut export, a.start_time)?;
    let s = &imp.sensors;
    let mut files = vec![SessionFile {
        name: "sensors.csv".into(),
        bytes: sensors_csv_of(s).into_bytes(),
    }];
    let mut notes = vec![format!(
        "imported from the phyphox export {} by {}; start time from {}",
        a.export.file_name().unwrap_or_default().to_string_lossy(),
        aigd::TOOL,
        match imp.start_source {
            phyphox::StartSource::MetaTimeCsv => "meta/time.csv",
            phyphox::StartSource::Flag => "--start-time",
            phyphox::StartSource::Placeholder => "nowhere (placeholder)",
        }
    )];
    if imp.pauses > 0 {
        notes.push(format!(
            "{} pause(s) of {:.1} s in all, each stretch timed by its own START",
            imp.pauses, imp.paused_s
        ));
    }
    let gps_written = gps_file(
        imp.gps_csv.as_deref(),
        c.environment,
        &mut files,
        &mut notes,
    );
    let meta = SessionMeta {
        format: FORMAT.into(),
        session_id: id.clone(),
        scene: c.scene.clone(),
        environment: c.environment,
        forward_axis: None,
        video: None,
        route_index: None,
        notes: Some(notes.join("; ")),
        // phyphox uses one axis convention on every platform.
        import: Some(ImportRecord {
            app: App::Phyphox,
            axes: Axes::Android,
            axes_source: AxesSource::App,
        }),
        start_time_known: (imp.start_source == phyphox::StartSource::Placeholder).then_some(false),
    };
    write_session_dir(&c.out_dir, c.force, &meta, &files)?;
    for w in &imp.warnings {
        eprintln!("warning: {id}: {w}");
    }
    let (rate, gaps) = aigd::import::sampling(&s.t);
    let span = s.t.last().unwrap_or(&0.0) - s.t.first().unwrap_or(&0.0);
    if c.json {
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
                "gps_fixes": imp.gps_fixes, "gps_dropped": imp.gps_dropped,
                "gps_disordered": imp.gps_disordered, "gps_written": gps_written,
                "import": meta.import, "warnings": imp.warnings,
            })
            .to_string(),
        );
    }
    super::emit(&format!(
        "{id}: {} rows at {rate:.1} Hz (gyroscope time base), {span:.1} s, {gaps} gaps over 1 s, {}, GPS {}{} -> {}",
        s.t.len(),
        if s.mag.is_some() { "magnetometer" } else { "no magnetometer" },
        if gps_written { format!("{} fixes", imp.gps_fixes) } else { "not written".into() },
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

fn sensorlogger_run(a: &SensorLoggerArgs) -> anyhow::Result<()> {
    let (id, mut export) = open_export(&a.common, &a.export)?;
    let c = &a.common.out;
    let forced = a.signs.map(|s| match s {
        SignsArg::Android => Signs::Android,
        SignsArg::Ios => Signs::Ios,
    });
    let mut imp = sensorlogger::import(&mut export, forced, &a.export)?;
    let s = &imp.sensors;
    let mut files = vec![SessionFile {
        name: "sensors.csv".into(),
        bytes: sensors_csv_of(s).into_bytes(),
    }];
    let warnings = imp.warnings.clone();
    let mut notes = vec![format!(
        "imported from the Sensor Logger export {} by {}; signs {:?} ({})",
        a.export.file_name().unwrap_or_default().to_string_lossy(),
        aigd::TOOL,
        imp.signs.signs,
        imp.signs.reason
    )];
    if s.mag.is_none() {
        notes.push("no magnetometer in the export".into());
    }
    if let Some(m) = &imp.metadata {
        notes.push(format!(
            "platform {}, app {}",
            m.platform.as_deref().unwrap_or("?"),
            m.app_version.as_deref().unwrap_or("?")
        ));
    }
    let gps_written = gps_file(
        imp.gps_csv.as_deref(),
        c.environment,
        &mut files,
        &mut notes,
    );
    if let Some(o) = &imp.orientation_csv {
        files.push(SessionFile {
            name: "orientation.csv".into(),
            bytes: o.clone().into_bytes(),
        });
    }
    let mut video = None;
    if let Some(v) = imp.video.as_mut() {
        files.push(SessionFile {
            name: "clip.mp4".into(),
            // Moved, not copied: a video can be large.
            bytes: std::mem::take(&mut v.bytes),
        });
        notes.push(if v.from_track {
            format!(
                "video.start_time from {}'s timed-metadata track ({} samples), {:.3} s after the file name's time",
                v.name,
                v.track_samples,
                v.start_time - v.file_name_time
            )
        } else {
            format!("video.start_time from the file name {} (no timed-metadata track)", v.name)
        });
        video = Some(VideoRef {
            path: "clip.mp4".into(),
            start_time: v.start_time,
            sync: None,
        });
    }
    let meta = SessionMeta {
        format: FORMAT.into(),
        session_id: id.clone(),
        scene: c.scene.clone(),
        environment: c.environment,
        forward_axis: None,
        video,
        route_index: None,
        notes: Some(notes.join("; ")),
        import: Some(ImportRecord {
            app: App::Sensorlogger,
            axes: imp.signs.signs.axes(),
            axes_source: imp.signs.source,
        }),
        start_time_known: None,
    };
    write_session_dir(&c.out_dir, c.force, &meta, &files)?;
    for w in &warnings {
        eprintln!("warning: {id}: {w}");
    }
    let (rate, gaps) = aigd::import::sampling(&s.t);
    let span = s.t.last().unwrap_or(&0.0) - s.t.first().unwrap_or(&0.0);
    if c.json {
        return super::emit(
            &json!({
                "session_id": id, "out_dir": c.out_dir, "rows": s.t.len(), "rate_hz": rate,
                "gaps": gaps, "duration_s": span, "signs": imp.signs, "sources": imp.sources,
                "metadata": imp.metadata, "gps_fixes": imp.gps_fixes, "gps_dropped": imp.gps_dropped,
                "gps_disordered": imp.gps_disordered,
                "gps_written": gps_written, "steps": s.steps.is_some(), "magnetometer": s.mag.is_some(),
                "import": meta.import,
                "orientation": imp.orientation_csv.is_some(), "video": imp.video,
                "warnings": warnings,
            })
            .to_string(),
        );
    }
    super::emit(&format!(
        "{id}: {} rows at {rate:.1} Hz (gyroscope time base), {span:.1} s, {gaps} gaps over 1 s, signs {:?} ({}), {}, GPS {}{}{} -> {}",
        s.t.len(),
        imp.signs.signs,
        imp.signs.reason,
        if s.mag.is_some() { "magnetometer" } else { "no magnetometer" },
        if gps_written { format!("{} fixes", imp.gps_fixes) } else { "not written".into() },
        dropped_note(imp.gps_dropped, imp.gps_disordered),
        if imp.video.is_some() { ", video" } else { "" },
        c.out_dir.display()
    ))
}

fn gopro_run(a: &GoproArgs) -> anyhow::Result<()> {
    let o = &a.out;
    let clips = gopro::order_chapters(&a.clips)?;
    let id = session_id(o.session_id.as_ref(), &clips[0])?;
    check_out(&o.out_dir, o.force)?;
    let imp = gopro::import(&clips, a.start_time)?;
    let s = &imp.sensors;
    let mut files = vec![SessionFile {
        name: "sensors.csv".into(),
        bytes: sensors_csv_of(s).into_bytes(),
    }];
    let names: Vec<String> = clips
        .iter()
        .map(|p| {
            p.file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let mut notes = vec![format!(
        "imported from the {} recording {} by {}; axes from {}; start time from {}",
        if imp.camera.is_empty() {
            "GoPro"
        } else {
            &imp.camera
        },
        names.join(" + "),
        aigd::TOOL,
        match imp.axes_from {
            gopro::AxesFrom::Orin => "ORIN",
            gopro::AxesFrom::Model => "the camera model's data order",
        },
        match imp.start_source {
            gopro::StartSource::Gpsu => "GPSU (GPS UTC)",
            gopro::StartSource::Flag => "--start-time",
            gopro::StartSource::CreationTime => "the MP4 creation time (camera clock)",
        }
    )];
    if clips.len() > 1 {
        notes.push(format!(
            "{} chapters joined into clip.mp4 (video stream copied, not re-encoded)",
            clips.len()
        ));
    }
    let gps_written = gps_file(
        imp.gps_csv.as_deref(),
        o.environment,
        &mut files,
        &mut notes,
    );
    let meta = SessionMeta {
        format: FORMAT.into(),
        session_id: id.clone(),
        scene: o.scene.clone(),
        environment: o.environment,
        // The lens looks along −z of the canonical frame (aigd::import::gopro).
        forward_axis: Some("-z".parse().expect("a valid axis")),
        video: Some(VideoRef {
            path: "clip.mp4".into(),
            start_time: imp.start_time,
            sync: None,
        }),
        route_index: None,
        notes: Some(notes.join("; ")),
        import: Some(ImportRecord {
            app: App::Gopro,
            axes: Axes::Android,
            axes_source: match imp.axes_from {
                gopro::AxesFrom::Orin => AxesSource::Orin,
                gopro::AxesFrom::Model => AxesSource::Model,
            },
        }),
        start_time_known: None,
    };
    let mut warnings = imp.warnings.clone();
    write_session_dir_with(&o.out_dir, o.force, &meta, &files, |dir| {
        let clip = dir.join("clip.mp4");
        if clips.len() == 1 {
            std::fs::copy(&clips[0], &clip).map_err(|e| aigd::Error::io(&clips[0], e))?;
            return Ok(());
        }
        let offsets = aigd::video::remux::concat_video(&clips, &clip)?;
        for (c, o) in imp.chapters.iter().zip(&offsets) {
            if (c.offset_s - o).abs() > 0.002 {
                warnings.push(format!(
                    "{}: the joined video starts it at {o:.4} s, its telemetry at {:.4} s",
                    c.path.display(),
                    c.offset_s
                ));
            }
        }
        Ok(())
    })?;
    for w in &warnings {
        eprintln!("warning: {id}: {w}");
    }
    let (rate, gaps) = aigd::import::sampling(&s.t);
    let span = s.t.last().unwrap_or(&0.0) - s.t.first().unwrap_or(&0.0);
    if o.json {
        return super::emit(
            &json!({
                "session_id": id, "out_dir": o.out_dir, "camera": imp.camera, "rows": s.t.len(),
                "rate_hz": rate, "gaps": gaps, "duration_s": span, "start_time": imp.start_time,
                "start_source": imp.start_source, "axes_from": imp.axes_from,
                "magnetometer": s.mag.is_some(), "gps_fixes": imp.gps_fixes,
                "gps_dropped": imp.gps_dropped, "gps_written": gps_written,
                "chapters": imp.chapters, "import": meta.import, "warnings": warnings,
            })
            .to_string(),
        );
    }
    super::emit(&format!(
        "{id}: {} ({} chapter{}), {} rows at {rate:.1} Hz, {span:.1} s, {gaps} gaps over 1 s, {}, GPS {} -> {}",
        if imp.camera.is_empty() { "GoPro" } else { &imp.camera },
        clips.len(),
        if clips.len() == 1 { "" } else { "s" },
        s.t.len(),
        if s.mag.is_some() { "magnetometer" } else { "no magnetometer" },
        if gps_written {
            format!("{} fixes ({} dropped without a 3D fix)", imp.gps_fixes, imp.gps_dropped)
        } else {
            "not written".into()
        },
        o.out_dir.display()
    ))
}
