//! Writes `aigd qa --html DIR`: index.html and one PNG per session, as a directory that appears
//! whole or not at all.

use super::atomic::DirWriter;
use crate::error::{Error, Result};
use crate::quality::report::{page, plot_png, Series};
use crate::quality::QaReport;
use std::path::Path;

/// Writes the report of `sessions` into `dir`; an existing `dir` is replaced only with `force`.
pub fn write(dir: &Path, sessions: &[(QaReport, Series)], force: bool) -> Result<()> {
    let out = DirWriter::create(dir, force)?;
    let mut rows = Vec::with_capacity(sessions.len());
    for (r, s) in sessions {
        let png = format!("{}.png", r.session_id);
        let p = out.path().join(&png);
        std::fs::write(&p, plot_png(r, s)).map_err(|e| Error::io(&p, e))?;
        rows.push((r.clone(), png));
    }
    let p = out.path().join("index.html");
    std::fs::write(&p, page(&rows)).map_err(|e| Error::io(&p, e))?;
    out.commit()
}
