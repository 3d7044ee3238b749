use crate::cli::RelabelArgs;
use aigd::error::{Location, Problem};
use aigd::labels::relabel::{parse_relabels, plan};
use aigd::work::relabel;
use anyhow::bail;
use serde_json::json;
use std::collections::{BTreeSet, HashMap};
use std::path::Path;

pub fn run(a: &RelabelArgs) -> anyhow::Result<()> {
    if a.file.is_none() && !a.clear {
        bail!("give --file RELABELS.csv, or --clear to remove all relabels");
    }
    let (paths, sessions) = relabel::sessions(&aigd::work::label_files(&a.work_dirs)?)?;
    let (changes, warned) = match &a.file {
        Some(file) => plan_file(a, file, &sessions)?,
        None => (HashMap::new(), Vec::new()),
    };
    let file_name = a
        .file
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let mut ids: Vec<&String> = sessions.keys().collect();
    ids.sort();
    let mut summary = Vec::new();
    for id in ids {
        let mine = changes.get(id).map(Vec::as_slice).unwrap_or(&[]);
        if !mine.is_empty() || a.clear {
            summary.push(apply(a, id, &paths[id], mine, &file_name)?);
        }
    }
    report(a, &summary, &warned)
}

type Changes = HashMap<String, Vec<aigd::labels::relabel::Change>>;
/// A warning of the relabel file: its sentence (file:line: what) and its values.
type Warned = (String, serde_json::Value);

/// The relabel file's rows checked against the sessions and planned as changes per session,
/// with its warnings (printed here); any error refuses the whole file.
fn plan_file(
    a: &RelabelArgs,
    file: &Path,
    sessions: &HashMap<String, aigd::labels::relabel::SessionInfo>,
) -> anyhow::Result<(Changes, Vec<Warned>)> {
    let text = aigd::session::read::read_text(file, aigd::session::read::MAX_TABLE)?;
    let rows = parse_relabels(&text).map_err(|ps| problems(file, &ps))?;
    let (changes, errors, warnings) = plan(&rows, sessions, a.window, a.allow_drop);
    let mut warned = Vec::new();
    for w in &warnings {
        let line = format!("{}:{}: {}", file.display(), w.line, w.what);
        eprintln!("warning: {line}");
        // The values beside the sentence, as an error's detail has them.
        let mut detail = w.what.fields();
        detail.insert("path".into(), file.display().to_string().into());
        detail.insert("line".into(), w.line.into());
        warned.push((line, serde_json::Value::Object(detail)));
    }
    if !errors.is_empty() {
        return Err(problems(file, &errors));
    }
    Ok((changes, warned))
}

/// Applies one session's changes: printed with `--dry-run`, else written with the audit.
fn apply(
    a: &RelabelArgs,
    id: &str,
    path: &Path,
    mine: &[aigd::labels::relabel::Change],
    file_name: &str,
) -> anyhow::Result<serde_json::Value> {
    let table = relabel::read_table(path)?;
    let r = relabel::apply(&table, id, mine, a.clear, file_name);
    let rows: BTreeSet<u64> = mine.iter().map(|c| c.line).collect();
    if a.dry_run {
        for e in &r.audit {
            let (from, to) = (e["from"].as_str(), e["to"].as_str());
            let (from, to) = (from.unwrap_or(""), to.unwrap_or(""));
            super::emit(&format!("{id} frame {}: {from} -> {to}", e["frame_index"]))?;
        }
    } else if !r.audit.is_empty() {
        relabel::write(path, table, &r)?;
    }
    Ok(json!({ "session_id": id, "frames_changed": r.audit.len(), "rows": rows.len() }))
}

fn report(a: &RelabelArgs, summary: &[serde_json::Value], warned: &[Warned]) -> anyhow::Result<()> {
    if a.json {
        let (texts, details): (Vec<&String>, Vec<&serde_json::Value>) =
            warned.iter().map(|(t, d)| (t, d)).unzip();
        return super::emit(
            &json!({
                "sessions": summary, "dry_run": a.dry_run, "warnings": texts,
                "warning_details": details,
            })
            .to_string(),
        );
    }
    for s in summary {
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

fn problems(file: &Path, ps: &[aigd::labels::relabel::Problem]) -> anyhow::Error {
    let each = ps
        .iter()
        .map(|p| (Location::line(file, p.line), p.what.clone()))
        .collect();
    aigd::Error::input(
        Location::file(file),
        Problem::Each(each),
        "nothing was written: correct these rows and run aigd relabel again",
    )
    .into()
}
