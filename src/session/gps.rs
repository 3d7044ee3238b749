//! `gps.csv` of the canonical session format (docs/session-format.md): one fix per row.

use crate::error::{Error, Expected, Location, Problem, Result};
use crate::session::csv_error;
use crate::session::table::Table;
use std::path::Path;

pub const FILE: &str = "gps.csv";

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Unix seconds.
    pub t: f64,
    pub lat: f64,
    pub lon: f64,
    pub accuracy_m: f64,
}

/// gps.csv as read: the fixes, and how many rows exactly repeated the row before them.
#[derive(Debug, Clone, PartialEq)]
pub struct GpsFile {
    pub fixes: Vec<Fix>,
    /// Rows equal to the previous row in every column (a phyphox export repeats its first
    /// Location row), dropped.
    pub repeated_rows: usize,
}

/// Reads gps.csv: `time`, `lat`, `lon`, `accuracy_m` (other columns, such as `altitude_m`,
/// `speed_mps` and `course_deg`, are allowed and not used). Rows that exactly repeat the row
/// before are dropped (`read_gps_file` counts them).
pub fn read_gps(path: &Path) -> Result<Vec<Fix>> {
    read_gps_file(path).map(|g| g.fixes)
}

/// `read_gps`, with the count of repeated rows that were dropped.
pub fn read_gps_file(path: &Path) -> Result<GpsFile> {
    let file = crate::session::read::open_csv(path)?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(file);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let want = ["time", "lat", "lon", "accuracy_m"];
    let mut idx = [0usize; 4];
    for (k, w) in want.iter().enumerate() {
        idx[k] = headers.iter().position(|h| h == *w).ok_or_else(|| {
            Error::input(
                Location::line(path, 1),
                Problem::missing_column(w, &headers),
                "gps.csv needs time,lat,lon,accuracy_m (see docs/session-format.md)",
            )
        })?;
    }
    let mut out: Vec<Fix> = Vec::new();
    let mut repeated_rows = 0;
    let mut prev: Option<(csv::StringRecord, u64)> = None;
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let mut v = [0f64; 4];
        for k in 0..4 {
            let cell = rec.get(idx[k]).unwrap_or("");
            v[k] = cell
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    Error::cell(
                        Location::at(path, line, idx[k] as u64 + 1),
                        want[k],
                        cell,
                        Expected::FiniteNumber,
                        "drop the row or fix the value",
                    )
                })?;
        }
        let fix = Fix {
            t: v[0],
            lat: v[1],
            lon: v[2],
            accuracy_m: v[3],
        };
        if !(-90.0..=90.0).contains(&fix.lat) || !(-180.0..=180.0).contains(&fix.lon) {
            return Err(Error::input(
                Location::at(path, line, idx[1] as u64 + 1),
                Problem::value(
                    "(lat, lon)",
                    format!("({}, {})", fix.lat, fix.lon),
                    "a latitude in -90..90 and a longitude in -180..180 degrees",
                ),
                "write lat and lon in decimal degrees (WGS 84)",
            ));
        }
        if let (Some(last), Some((prev_rec, prev_line))) = (out.last(), &prev) {
            if fix.t == last.t {
                if same_row(&rec, prev_rec) {
                    repeated_rows += 1;
                    continue;
                }
                return Err(Error::input(
                    Location::at(path, line, idx[0] as u64 + 1),
                    Problem::RepeatedTime {
                        seen: fix.t.to_string(),
                        previous_line: *prev_line,
                    },
                    "each time may appear once (a row that exactly repeats the one before is dropped)",
                ));
            }
            if fix.t < last.t {
                return Err(Error::input(
                    Location::at(path, line, idx[0] as u64 + 1),
                    Problem::out_of_order(fix.t, last.t, None),
                    "sort the fixes by time",
                ));
            }
        }
        out.push(fix);
        prev = Some((rec, line));
    }
    Ok(GpsFile {
        fixes: out,
        repeated_rows,
    })
}

/// Every cell equal, as text or as the same number ("1.50" and "1.5").
fn same_row(a: &csv::StringRecord, b: &csv::StringRecord) -> bool {
    a.len() == b.len()
        && a.iter().zip(b.iter()).all(|(x, y)| {
            x == y || matches!((x.parse::<f64>(), y.parse::<f64>()), (Ok(p), Ok(q)) if p == q)
        })
}

/// One gps.csv row as an importer writes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Unix seconds.
    pub t: f64,
    pub lat: f64,
    pub lon: f64,
    pub accuracy_m: f64,
    /// Metres; 0 when the export gives none.
    pub altitude_m: f64,
    /// The receiver's ground speed, when the export gives one (GoPro GPS5).
    pub speed_mps: Option<f64>,
}

/// gps.csv text of `rows`: `time,lat,lon,accuracy_m,altitude_m`, and `speed_mps` when the
/// first row has a speed. Times keep microseconds, positions eight decimals (about 1 mm),
/// accuracy and altitude centimetres, speed millimetres per second.
pub fn write_csv(rows: &[Row]) -> String {
    let speed = rows.first().is_some_and(|r| r.speed_mps.is_some());
    let mut header = vec!["time", "lat", "lon", "accuracy_m", "altitude_m"];
    if speed {
        header.push("speed_mps");
    }
    let mut out = Table::new(&header);
    for r in rows {
        out.cell(format_args!("{:.6}", r.t))
            .cell(format_args!("{:.8}", r.lat))
            .cell(format_args!("{:.8}", r.lon))
            .cell(format_args!("{:.2}", r.accuracy_m))
            .cell(format_args!("{:.2}", r.altitude_m));
        if speed {
            out.cell(format_args!("{:.3}", r.speed_mps.unwrap_or(f64::NAN)));
        }
        out.end_row();
    }
    out.into_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_text(text: &str) -> Result<GpsFile> {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("gps.csv");
        std::fs::write(&p, text).unwrap();
        read_gps_file(&p)
    }

    #[test]
    fn a_row_that_repeats_the_one_before_is_dropped_and_counted() {
        // As a phyphox export writes its first Location row twice.
        let g = read_text(
            "time,lat,lon,accuracy_m,altitude_m\n\
             100.5,40.0,-80.0,5.00,260.1\n\
             100.5,40.0,-80.0,5.0,260.10\n\
             101.5,40.00001,-80.0,5.0,260.1\n\
             101.5,40.00001,-80.0,5.0,260.1\n",
        )
        .unwrap();
        assert_eq!(g.repeated_rows, 2);
        let t: Vec<f64> = g.fixes.iter().map(|f| f.t).collect();
        assert_eq!(t, vec![100.5, 101.5]);
    }

    #[test]
    fn the_same_time_with_other_values_is_refused() {
        for (text, want) in [
            (
                "time,lat,lon,accuracy_m\n100.5,40.0,-80.0,5\n100.5,40.0001,-80.0,5\n",
                "gps.csv:3:1: time 100.5 repeats line 2 with different values",
            ),
            (
                // Another column differs: not an exact repeat either.
                "time,lat,lon,accuracy_m,altitude_m\n100.5,40.0,-80.0,5,260\n100.5,40.0,-80.0,5,261\n",
                "gps.csv:3:1: time 100.5 repeats line 2 with different values",
            ),
            (
                "time,lat,lon,accuracy_m\n100.5,40.0,-80.0,5\n99.5,40.0,-80.0,5\n",
                "gps.csv:3:1: time 99.5 does not increase after 100.5",
            ),
        ] {
            let e = read_text(text).unwrap_err().to_string();
            assert!(e.contains(want), "want {want:?} in {e}");
        }
    }
}
