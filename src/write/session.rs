//! Writes canonical `aigd-session/1` directories, whole or not at all.

use crate::error::{Error, Result};
use crate::session::SessionMeta;
use crate::write::atomic::DirWriter;
use std::path::Path;

/// A file to place in the session directory.
pub struct SessionFile {
    pub name: String,
    pub bytes: Vec<u8>,
}

/// Creates `dir` holding `session.json` and `files`, whole or not at all (see
/// [`DirWriter`]). An existing `dir` needs `force`.
pub fn write_session_dir(
    dir: &Path,
    force: bool,
    meta: &SessionMeta,
    files: &[SessionFile],
) -> Result<()> {
    write_session_dir_with(dir, force, meta, files, |_| Ok(()))
}

/// [`write_session_dir`], with `fill` writing further files (too large to hold in memory, such
/// as a video) into the temporary directory it is given before the whole is renamed into place.
/// When `fill` fails nothing is left behind.
pub fn write_session_dir_with<F>(
    dir: &Path,
    force: bool,
    meta: &SessionMeta,
    files: &[SessionFile],
    fill: F,
) -> Result<()>
where
    F: FnOnce(&Path) -> Result<()>,
{
    let w = DirWriter::create(dir, force)?;
    let mut json = serde_json::to_string_pretty(meta).expect("session metadata serialises");
    json.push('\n');
    put(&w.path().join("session.json"), json.as_bytes())?;
    for f in files {
        put(&w.path().join(&f.name), &f.bytes)?;
    }
    fill(w.path())?;
    w.commit()
}

fn put(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}

/// Rewrites `dir`'s session.json from `meta`, atomically (the rest of the directory is left as
/// it is).
pub fn write_meta(dir: &Path, meta: &SessionMeta) -> Result<()> {
    let mut json = serde_json::to_string_pretty(meta).expect("session metadata serialises");
    json.push('\n');
    let path = dir.join("session.json");
    super::atomic::write_atomic(&path, true, |w| {
        std::io::Write::write_all(w, json.as_bytes()).map_err(|e| Error::io(&path, e))
    })
}
