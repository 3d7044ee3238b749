//! The canonical session format `aigd-session/1` (docs/session-format.md,
//! schemas/session.schema.json): types, reading and validation.

mod meta;
mod sensors_csv;

pub use meta::{read_meta, Axis, Environment, SessionMeta, VideoRef, FORMAT};
pub use sensors_csv::{read_sensors, read_sensors_with, SensorChecks, Sensors, SENSOR_COLUMNS};

use crate::error::Result;
use std::path::{Path, PathBuf};

/// A session directory, read and validated.
#[derive(Debug, Clone)]
pub struct Session {
    pub dir: PathBuf,
    pub meta: SessionMeta,
    pub sensors: Sensors,
}

/// Reads `session.json` and `sensors.csv` from `dir`, and checks that files named there exist.
pub fn read_session(dir: &Path, checks: SensorChecks) -> Result<Session> {
    let meta = read_meta(dir)?;
    let sensors = read_sensors_with(&dir.join("sensors.csv"), checks)?;
    Ok(Session {
        dir: dir.to_path_buf(),
        meta,
        sensors,
    })
}
