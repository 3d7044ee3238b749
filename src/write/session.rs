//! Writes canonical `aigd-session/1` directories, whole or not at all.

use crate::error::{Error, Result};
use crate::session::SessionMeta;
use crate::write::atomic::DirWriter;
use std::fmt::Write as _;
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

/// Canonical `sensors.csv` text of `s`, with `mx,my,mz` and `steps` columns when it has them.
pub fn sensors_csv_of(s: &crate::session::Sensors) -> String {
    let steps = s.steps.as_ref();
    let mag = s.mag.as_ref();
    sensors_csv(
        (0..s.t.len()).map(|i| {
            (
                s.t[i],
                s.acc[i].into(),
                s.gyr[i].into(),
                mag.map(|m| m[i].into()),
                steps.map(|v| v[i]),
            )
        }),
        mag.is_some(),
        steps.is_some(),
    )
}

/// One sensors.csv row: time, acceleration, rotation rate, field (when recorded), steps.
pub type SensorRow = (f64, [f64; 3], [f64; 3], Option<[f64; 3]>, Option<f64>);

/// Formats canonical `sensors.csv` text. Times keep microseconds, readings six decimals.
pub fn sensors_csv<I>(rows: I, with_mag: bool, with_steps: bool) -> String
where
    I: IntoIterator<Item = SensorRow>,
{
    let mut s = String::from("time,ax,ay,az,gx,gy,gz");
    if with_mag {
        s.push_str(",mx,my,mz");
    }
    if with_steps {
        s.push_str(",steps");
    }
    s.push('\n');
    for (t, a, g, m, steps) in rows {
        let _ = write!(
            s,
            "{t:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            a[0], a[1], a[2], g[0], g[1], g[2]
        );
        if let (true, Some(m)) = (with_mag, m) {
            let _ = write!(s, ",{:.6},{:.6},{:.6}", m[0], m[1], m[2]);
        }
        if let (true, Some(st)) = (with_steps, steps) {
            let _ = write!(s, ",{st}");
        }
        s.push('\n');
    }
    s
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
