//! phyphox CSV exports: `Accelerometer.csv`, `Gyroscope.csv`, `Magnetometer.csv`, each with
//! quoted headers that carry units, e.g. `"Time (s)","X (µT)"`, and time relative to the start.
//!
//! The three sensors are merged onto the gyroscope's time base by linear interpolation.

use crate::error::{Error, Location, Result};
use crate::sensors::filter::interp;
use crate::session::csv_error;
use crate::session::Sensors;
use nalgebra::Vector3;
use std::path::Path;

/// One sensor file: relative times and three axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub t: Vec<f64>,
    pub v: Vec<Vector3<f64>>,
}

/// Reads one phyphox sensor file and checks that its unit is `unit`.
pub fn read_track(path: &Path, unit: &str) -> Result<Track> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(file);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let want = [
        "Time (s)".to_string(),
        format!("X ({unit})"),
        format!("Y ({unit})"),
        format!("Z ({unit})"),
    ];
    for (i, w) in want.iter().enumerate() {
        let got = headers.get(i).unwrap_or("");
        if got != w {
            return Err(Error::input(
                Location::at(path, 1, i as u64 + 1),
                format!("header {got:?}, expected {w:?}"),
                "export from phyphox as CSV with the default column names and SI units",
            ));
        }
    }
    let mut tr = Track {
        t: Vec::new(),
        v: Vec::new(),
    };
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let mut x = [0.0; 4];
        for (i, slot) in x.iter_mut().enumerate() {
            let cell = rec.get(i).unwrap_or("");
            *slot = cell
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::input(
                        Location::at(path, line, i as u64 + 1),
                        format!("{cell:?} is not a finite number"),
                        "phyphox writes numbers like 1.2E-3; the file may be damaged",
                    )
                })?;
        }
        if let Some(&last) = tr.t.last() {
            if x[0] <= last {
                return Err(Error::input(
                    Location::at(path, line, 1),
                    format!("time {} does not increase after {last}", x[0]),
                    "the export must be in time order",
                ));
            }
        }
        tr.t.push(x[0]);
        tr.v.push(Vector3::new(x[1], x[2], x[3]));
    }
    if tr.t.len() < 2 {
        return Err(Error::input(
            Location::file(path),
            "fewer than 2 samples",
            "",
        ));
    }
    Ok(tr)
}

/// Reads an unzipped phyphox export and merges it onto the gyroscope's times, restricted to the
/// span all three sensors cover. `start_time` (Unix seconds) is added to the relative times.
pub fn read_export(dir: &Path, start_time: f64) -> Result<Sensors> {
    let acc = read_track(&dir.join("Accelerometer.csv"), "m/s^2")?;
    let gyr = read_track(&dir.join("Gyroscope.csv"), "rad/s")?;
    let mag = read_track(&dir.join("Magnetometer.csv"), "µT")?;
    let lo = acc.t[0].max(mag.t[0]);
    let hi = acc.t[acc.t.len() - 1].min(mag.t[mag.t.len() - 1]);
    let mut s = Sensors {
        path: dir.join("sensors.csv"),
        ..Default::default()
    };
    // Interpolate per component once, on the gyro times inside the common span.
    let keep: Vec<usize> = (0..gyr.t.len())
        .filter(|&i| gyr.t[i] >= lo && gyr.t[i] <= hi)
        .collect();
    let times: Vec<f64> = keep.iter().map(|&i| gyr.t[i]).collect();
    let comp = |tr: &Track, k: usize| -> Vec<f64> {
        let ys: Vec<f64> = tr.v.iter().map(|v| v[k]).collect();
        times.iter().map(|&t| interp(&tr.t, &ys, t)).collect()
    };
    let (ax, ay, az) = (comp(&acc, 0), comp(&acc, 1), comp(&acc, 2));
    let (mx, my, mz) = (comp(&mag, 0), comp(&mag, 1), comp(&mag, 2));
    for (i, &t) in times.iter().enumerate() {
        s.t.push(start_time + t);
        s.acc.push(Vector3::new(ax[i], ay[i], az[i]));
        s.gyr.push(gyr.v[keep[i]]);
        s.mag.push(Vector3::new(mx[i], my[i], mz[i]));
    }
    Ok(s)
}
