//! qa.json, the curation report of a session work dir (schemas/qa.schema.json): read, written
//! and rendered here; measured and judged by `quality`.

use super::QA_FILE;
use crate::error::{Error, Location, Problem, Result};
use crate::quality::{QaReport, Verdict};
use crate::write::atomic::write_atomic;
use std::path::Path;

/// The qa.json of a session work dir, when it has one.
pub fn read_report(work_dir: &Path) -> Result<Option<QaReport>> {
    let path = work_dir.join(QA_FILE);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(Error::io(&path, e)),
    };
    serde_json::from_slice(&bytes).map(Some).map_err(|e| {
        Error::input(
            Location::at(&path, e.line() as u64, e.column() as u64),
            Problem::unreadable("a qa.json of this aigd version", e),
            "rebuild the work dir with aigd ingest --force",
        )
    })
}

/// The verdict and reasons of a session work dir's qa.json, when it has one.
pub fn read_verdict(work_dir: &Path) -> Result<Option<(Verdict, Vec<String>)>> {
    Ok(read_report(work_dir)?.map(|r| (r.verdict, r.reasons)))
}

/// qa.json's text: the report and the tool that made it, pretty-printed, newline-terminated.
pub fn to_json(r: &QaReport) -> String {
    let mut v = serde_json::to_value(r).expect("qa serialises");
    v["tool"] = serde_json::json!(crate::TOOL);
    let mut text = serde_json::to_string_pretty(&v).expect("qa serialises");
    text.push('\n');
    text
}

/// Writes `r` to `work_dir`'s qa.json atomically, replacing the old one.
pub fn write_report(work_dir: &Path, r: &QaReport) -> Result<()> {
    let path = work_dir.join(QA_FILE);
    write_atomic(&path, true, |w| {
        std::io::Write::write_all(w, to_json(r).as_bytes()).map_err(|e| Error::io(&path, e))
    })
}
