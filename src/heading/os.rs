//! The phone's own fused orientation as a comparison heading (`--heading os`): orientation.csv
//! (written by `aigd import sensorlogger` from the app's Orientation.csv) holds a quaternion per
//! sample that rotates device coordinates into a world frame with z up (Android's rotation
//! vector; iOS's reference frame is also right-handed with z up). The heading is that of the
//! session's forward axis in the world frame, atan2(x, y), clockwise; its zero is the OS's
//! reference (magnetic north on Android, true north on iOS), which the turn labels, built on
//! heading changes, do not depend on.

use super::HeadingTrack;
use crate::angle::unwrap;
use crate::error::{Error, Location, Result};
use crate::session::csv_error;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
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
                format!("no {n:?} column; orientation.csv needs time,qw,qx,qy,qz"),
                "",
            )
        })
    };
    let cols = [col("time")?, col("qw")?, col("qx")?, col("qy")?, col("qz")?];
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
                    Error::input(
                        Location::at(path, line, c as u64 + 1),
                        format!("{cell:?} is not a finite number"),
                        "",
                    )
                })?;
        }
        let q = Quaternion::new(v[1], v[2], v[3], v[4]);
        if q.norm() < 0.5 {
            return Err(Error::input(
                Location::at(path, line, cols[1] as u64 + 1),
                format!(
                    "quaternion ({}, {}, {}, {}) is not a rotation",
                    v[1], v[2], v[3], v[4]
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
                    format!("time {} is before the previous row's {}", v[0], s.t),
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

/// Heading of `forward` (device frame) over [t0, t1], degrees clockwise, unwrapped.
pub fn estimate(samples: &[Sample], t0: f64, t1: f64, forward: &Vector3<f64>) -> HeadingTrack {
    let mut t = Vec::new();
    let mut psi = Vec::new();
    for s in samples.iter().filter(|s| s.t >= t0 && s.t <= t1) {
        let w = s.q * forward;
        if w.x.hypot(w.y) < 0.2 {
            continue; // forward axis near vertical: no heading
        }
        t.push(s.t);
        psi.push(w.x.atan2(w.y).to_degrees());
    }
    HeadingTrack {
        t,
        psi: unwrap(&psi),
    }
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
            e.contains(
                "orientation.csv:5:1: time 10.2 is before the previous row's 170000000000.5"
            ),
            "{e}"
        );
    }

    #[test]
    fn heading_of_the_forward_axis_turns_clockwise() {
        // Device upright, camera (−z) ahead; a yaw of −90° about world z (clockwise seen from
        // above) turns the walker from north to east.
        let upright =
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        let fwd = Vector3::new(0.0, 0.0, -1.0);
        let samples: Vec<Sample> = (0..=90)
            .map(|k| Sample {
                t: k as f64,
                q: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -(k as f64).to_radians())
                    * upright,
            })
            .collect();
        let tr = estimate(&samples, 0.0, 90.0, &fwd);
        assert_eq!(tr.t.len(), 91);
        let d = tr.psi[90] - tr.psi[0];
        assert!((d - 90.0).abs() < 1e-9, "{d}");
    }
}
