use crate::cli::RelabelArgs;
use aigd::labels::relabel::{parse_relabels, plan, set_name, LabelSet, SessionInfo};
use aigd::labels::turns::turn_events;
use aigd::write::atomic::{commit_files, stage_file};
use aigd::write::parquet::{read_labels, stage_parquet, METADATA_KEY};
use anyhow::{bail, Context};
use polars::prelude::*;
use serde_json::json;
use std::collections::HashMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};

pub const AUDIT_FILE: &str = "relabel_audit.jsonl";

fn bools(df: &DataFrame, name: &str) -> anyhow::Result<Vec<bool>> {
    let s = df
        .column(name)
        .map_err(|_| anyhow::anyhow!("no column {name}"))?
        .as_materialized_series()
        .clone();
    let ca = s.bool()?;
    Ok((0..ca.len()).map(|i| ca.get(i).unwrap_or(false)).collect())
}

pub fn run(a: &RelabelArgs) -> anyhow::Result<()> {
    if a.file.is_none() && !a.clear {
        bail!("give --file RELABELS.csv, or --clear to remove all relabels");
    }
    // Every session's automatic labels and turn events.
    let mut paths: HashMap<String, PathBuf> = HashMap::new();
    let mut sessions: HashMap<String, SessionInfo> = HashMap::new();
    for f in super::turns::label_files(&a.work_dirs)? {
        let (id, frames, meta) = read_labels(&f)?;
        let rec = aigd::work::LabelRecord::from_metadata(&f, &meta)?;
        let (fps, w) = (rec.fps, rec.window_s);
        let events = turn_events(&id, &frames, fps, w);
        paths.insert(id.clone(), f);
        sessions.insert(
            id,
            SessionInfo {
                frames,
                events,
                fps,
            },
        );
    }
    let mut changes = HashMap::new();
    let mut warned = Vec::new();
    let file_name = a
        .file
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    if let Some(file) = &a.file {
        let text = aigd::session::read::read_text(file, aigd::session::read::MAX_TABLE)?;
        let rows = parse_relabels(&text).map_err(|ps| problems(file, &ps))?;
        let (c, errors, warnings) = plan(&rows, &sessions, a.window, a.allow_drop);
        for w in &warnings {
            let line = format!("{}:{}: {}", file.display(), w.line, w.message);
            eprintln!("warning: {line}");
            warned.push(line);
        }
        if !errors.is_empty() {
            return Err(problems(file, &errors));
        }
        changes = c;
    }
    let mut ids: Vec<&String> = sessions.keys().collect();
    ids.sort();
    let mut summary = Vec::new();
    for id in ids {
        let path = &paths[id];
        let mine = changes.get(id).map(Vec::as_slice).unwrap_or(&[]);
        if mine.is_empty() && !a.clear {
            continue;
        }
        // A relabel killed while renaming its files is finished first, so that labels.parquet
        // and its audit are read as they were written: together.
        aigd::write::atomic::recover(path.parent().unwrap_or(Path::new(".")));
        let file = std::fs::File::open(path).with_context(|| path.display().to_string())?;
        let mut reader = ParquetReader::new(file);
        let meta = reader
            .get_metadata()?
            .key_value_metadata()
            .clone()
            .and_then(|kv| {
                kv.into_iter()
                    .find(|k| k.key == METADATA_KEY)
                    .and_then(|k| k.value)
            })
            .unwrap_or_default();
        let mut df = reader.finish()?;
        let fi = df.column("frame_index")?.as_materialized_series().clone();
        let fi = fi.u32()?;
        let index: Vec<u32> = (0..fi.len()).map(|i| fi.get(i).unwrap_or(0)).collect();
        let cur: Vec<LabelSet> = {
            let (l, r, f) = (
                bools(&df, "left")?,
                bools(&df, "right")?,
                bools(&df, "front")?,
            );
            (0..df.height()).map(|i| [l[i], r[i], f[i]]).collect()
        };
        let auto: Vec<LabelSet> = {
            let (l, r, f) = (
                bools(&df, "auto_left")?,
                bools(&df, "auto_right")?,
                bools(&df, "auto_front")?,
            );
            (0..df.height()).map(|i| [l[i], r[i], f[i]]).collect()
        };
        let src = df.column("label_source")?.as_materialized_series().clone();
        let src = src.str()?;
        let mut source: Vec<String> = (0..src.len())
            .map(|i| src.get(i).unwrap_or("auto").to_string())
            .collect();
        let mut new = if a.clear { auto.clone() } else { cur.clone() };
        if a.clear {
            source.iter_mut().for_each(|s| *s = "auto".into());
        }
        let pos: HashMap<u32, usize> = index.iter().enumerate().map(|(i, k)| (*k, i)).collect();
        let mut audit = Vec::new();
        for c in mine {
            let i = pos[&c.frame_index];
            new[i] = c.to;
            source[i] = "relabel".into();
        }
        for i in 0..new.len() {
            if new[i] != cur[i] {
                let line = mine.iter().find(|c| c.frame_index == index[i]);
                audit.push(json!({
                    "session_id": id,
                    "file": if line.is_some() { json!(file_name) } else { json!(null) },
                    "line": line.map(|c| c.line),
                    "frame_index": index[i],
                    "from": set_name(&cur[i]),
                    "to": set_name(&new[i]),
                    "annotator": line.and_then(|c| c.annotator.clone()),
                    "clear": line.is_none(),
                }));
            }
        }
        summary.push(json!({ "session_id": id, "frames_changed": audit.len(), "rows": mine.iter().map(|c| c.line).collect::<std::collections::BTreeSet<_>>().len() }));
        if a.dry_run {
            for e in &audit {
                super::emit(&format!(
                    "{id} frame {}: {} -> {}",
                    e["frame_index"],
                    e["from"].as_str().unwrap_or(""),
                    e["to"].as_str().unwrap_or("")
                ))?;
            }
            continue;
        }
        if audit.is_empty() {
            continue;
        }
        for (k, name) in ["left", "right", "front"].iter().enumerate() {
            df.with_column(Column::new(
                (*name).into(),
                new.iter().map(|s| s[k]).collect::<Vec<bool>>(),
            ))?;
        }
        df.with_column(Column::new("label_source".into(), source))?;
        let audit_path = path.parent().unwrap_or(Path::new(".")).join(AUDIT_FILE);
        let mut text = match std::fs::read_to_string(&audit_path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => return Err(aigd::Error::io(&audit_path, e).into()),
        };
        for e in &audit {
            text.push_str(&e.to_string());
            text.push('\n');
        }
        // The labels and their audit land together or not at all.
        let labels = stage_parquet(path, &mut df, &meta)?;
        let audit = stage_file(&audit_path, |w| {
            w.write_all(text.as_bytes())
                .map_err(|e| aigd::Error::io(&audit_path, e))
        })?;
        commit_files(vec![labels, audit], true)?;
    }
    if a.json {
        super::emit(
            &json!({ "sessions": summary, "dry_run": a.dry_run, "warnings": warned }).to_string(),
        )
    } else {
        for s in &summary {
            super::emit(&format!(
                "{}: {} frames {} from {} rows",
                s["session_id"].as_str().unwrap_or(""),
                s["frames_changed"],
                if a.dry_run { "would change" } else { "changed" },
                s["rows"]
            ))?;
        }
        Ok(())
    }
}

fn problems(file: &Path, ps: &[aigd::labels::relabel::Problem]) -> anyhow::Error {
    let lines: Vec<String> = ps
        .iter()
        .map(|p| format!("{}:{}: {}", file.display(), p.line, p.message))
        .collect();
    anyhow::anyhow!(
        "{} problem(s) in the relabel file; nothing was written:\n{}",
        ps.len(),
        lines.join("\n")
    )
}
