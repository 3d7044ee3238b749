//! Writes `aigd qa --html DIR`: index.html and one PNG per session, as a directory that appears
//! whole or not at all.

use crate::error::{Error, Result};
use crate::quality::report::{page, plot_png, Series};
use crate::quality::QaReport;
use std::path::Path;

/// Writes the report of `sessions` into `dir`; an existing `dir` is replaced only with `force`.
pub fn write(dir: &Path, sessions: &[(QaReport, Series)], force: bool) -> Result<()> {
    super::atomic::check_new(dir, force)?;
    let name = dir.file_name().unwrap_or_default().to_string_lossy();
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| -> Result<()> {
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        }
        std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        let mut rows = Vec::with_capacity(sessions.len());
        for (r, s) in sessions {
            let png = format!("{}.png", r.session_id);
            let p = tmp.join(&png);
            std::fs::write(&p, plot_png(r, s)).map_err(|e| Error::io(&p, e))?;
            rows.push((r.clone(), png));
        }
        let p = tmp.join("index.html");
        std::fs::write(&p, page(&rows)).map_err(|e| Error::io(&p, e))?;
        super::atomic::check_new(dir, force)?;
        crate::ingest::replace_dir(&tmp, dir)
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}
