//! `orientation.csv` of the canonical session format (docs/session-format.md): the phone's own
//! device-to-world rotation per sample, as a quaternion.

use crate::error::{Error, Expected, Location, Problem, Result};
use crate::session::csv_error;
use crate::session::table::Table;
use nalgebra::{Quaternion, UnitQuaternion};
use std::path::Path;

pub const FILE: &str = "orientation.csv";

/// One orientation sample: Unix seconds and the device-to-world rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub q: UnitQuaternion<f64>,
}

/// Reads orientation.csv: `time`, `qw`, `qx`, `qy`, `qz` (other columns ignored).
pub fn read_orientation(path: &Path) -> Result<Vec<Sample>> {
    let file = crate::session::read::open_csv(path)?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(file);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let col = |n: &str| {
        headers.iter().position(|h| h == n).ok_or_else(|| {
            Error::input(
                Location::line(path, 1),
                Problem::missing_column(n, &headers),
                "orientation.csv needs time,qw,qx,qy,qz",
            )
        })
    };
    const NAMES: [&str; 5] = ["time", "qw", "qx", "qy", "qz"];
    let cols = [
        col(NAMES[0])?,
        col(NAMES[1])?,
        col(NAMES[2])?,
        col(NAMES[3])?,
        col(NAMES[4])?,
    ];
    let mut out: Vec<Sample> = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let mut v = [0.0; 5];
        for (k, &c) in cols.iter().enumerate() {
            let cell = rec.get(c).unwrap_or("");
            v[k] = cell
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    Error::cell(
                        Location::at(path, line, c as u64 + 1),
                        NAMES[k],
                        cell,
                        Expected::FiniteNumber,
                        "",
                    )
                })?;
        }
        let q = Quaternion::new(v[1], v[2], v[3], v[4]);
        if q.norm() < 0.5 {
            return Err(Error::input(
                Location::at(path, line, cols[1] as u64 + 1),
                Problem::value(
                    "quaternion (qw, qx, qy, qz)",
                    format!("({}, {}, {}, {})", v[1], v[2], v[3], v[4]),
                    "a rotation (norm about 1)",
                ),
                "",
            ));
        }
        match out.last() {
            // A repeated time: the first row stands.
            Some(s) if v[0] == s.t => continue,
            Some(s) if v[0] < s.t => {
                return Err(Error::input(
                    Location::at(path, line, cols[0] as u64 + 1),
                    Problem::out_of_order(v[0], s.t, None),
                    "orientation.csv rows must be in time order",
                ))
            }
            _ => {}
        }
        out.push(Sample {
            t: v[0],
            q: UnitQuaternion::from_quaternion(q),
        });
    }
    Ok(out)
}

/// One orientation.csv row as an importer writes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Unix seconds.
    pub t: f64,
    /// The device-to-world rotation, w, x, y, z.
    pub q: [f64; 4],
    /// The app's yaw, degrees clockwise from north.
    pub yaw_deg: f64,
}

/// orientation.csv text of `rows`: `time,qw,qx,qy,qz,yaw_deg`. Times keep microseconds,
/// quaternion components eight decimals, yaw four.
pub fn write_csv(rows: &[Row]) -> String {
    let mut out = Table::new(&["time", "qw", "qx", "qy", "qz", "yaw_deg"]);
    for r in rows {
        out.cell(format_args!("{:.6}", r.t));
        for v in r.q {
            out.cell(format_args!("{v:.8}"));
        }
        out.cell(format_args!("{:.4}", r.yaw_deg)).end_row();
    }
    out.into_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by tests/fuzz.rs (orientation.csv, 100 cases, seed 17, case 21): a time mutated
    /// to 1.7e11 made every later row look repeated and be skipped, and label then blamed
    /// session.json's video start for the empty heading.
    #[test]
    fn a_time_out_of_order_is_refused_at_its_line() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("orientation.csv");
        std::fs::write(
            &p,
            "time,qw,qx,qy,qz\n10.0,1,0,0,0\n10.0,1,0,0,0\n170000000000.5,1,0,0,0\n10.2,1,0,0,0\n",
        )
        .unwrap();
        let e = read_orientation(&p).unwrap_err().to_string();
        assert!(
            e.contains("orientation.csv:5:1: time 10.2 does not increase after 170000000000.5"),
            "{e}"
        );
    }
}
