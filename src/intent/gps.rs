//! `gps.csv`: fixes, cleaned of poor accuracy and impossible jumps, interpolated to frame times
//! with the geo crate (haversine great-circle interpolation).

use crate::error::{Error, Location, Result};
use crate::session::csv_error;
use geo::{Distance, Haversine, InterpolatePoint, Point};
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Unix seconds.
    pub t: f64,
    pub lat: f64,
    pub lon: f64,
    pub accuracy_m: f64,
}

impl Fix {
    fn point(&self) -> Point<f64> {
        Point::new(self.lon, self.lat)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsCleaning {
    /// Fixes with a worse horizontal accuracy are dropped.
    pub max_accuracy_m: f64,
    /// Fixes that imply a faster walk from the last kept fix are dropped.
    pub max_speed_mps: f64,
    /// After this long without a kept fix, the next fix is accepted whatever the jump.
    pub reanchor_s: f64,
    /// A frame further than this from the nearest kept fix has no position.
    pub max_gap_s: f64,
}

impl Default for GpsCleaning {
    fn default() -> Self {
        GpsCleaning {
            max_accuracy_m: 25.0,
            max_speed_mps: 3.0,
            reanchor_s: 30.0,
            max_gap_s: 5.0,
        }
    }
}

/// Kept fixes and what was dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct GpsTrack {
    pub fixes: Vec<Fix>,
    pub dropped_accuracy: usize,
    pub dropped_jumps: usize,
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
                format!(
                    "missing column {w:?}; the header has {}",
                    headers.iter().collect::<Vec<_>>().join(",")
                ),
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
                    Error::input(
                        Location::at(path, line, idx[k] as u64 + 1),
                        format!("{cell:?} in column {:?} is not a finite number", want[k]),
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
                format!(
                    "({}, {}) is not a latitude and longitude in degrees",
                    fix.lat, fix.lon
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
                    format!(
                        "time {} repeats line {prev_line} with different values",
                        fix.t
                    ),
                    "each time may appear once (a row that exactly repeats the one before is dropped)",
                ));
            }
            if fix.t < last.t {
                return Err(Error::input(
                    Location::at(path, line, idx[0] as u64 + 1),
                    format!("time {} does not increase after {}", fix.t, last.t),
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

/// Drops fixes with poor accuracy, then fixes that imply walking faster than `max_speed_mps`
/// from the last kept fix (unless that one is more than `reanchor_s` old). The distance is
/// first reduced by both fixes' accuracy radii: 5 m noise at 1 Hz alone moves fixes 7 m or
/// more apart, which is not a jump.
pub fn clean(fixes: &[Fix], c: &GpsCleaning) -> GpsTrack {
    let mut t = GpsTrack {
        fixes: Vec::new(),
        dropped_accuracy: 0,
        dropped_jumps: 0,
    };
    for f in fixes {
        if f.accuracy_m.is_nan() || f.accuracy_m < 0.0 || f.accuracy_m > c.max_accuracy_m {
            t.dropped_accuracy += 1;
            continue;
        }
        if let Some(last) = t.fixes.last() {
            let dt = f.t - last.t;
            let d = Haversine.distance(last.point(), f.point()) - last.accuracy_m - f.accuracy_m;
            let speed = d.max(0.0) / dt;
            if speed > c.max_speed_mps && dt < c.reanchor_s {
                t.dropped_jumps += 1;
                continue;
            }
        }
        t.fixes.push(*f);
    }
    t
}

/// Position and accuracy at `t`: great-circle interpolation between the kept fixes around it;
/// `None` when the nearest kept fix is more than `max_gap_s` away.
pub fn position_at(track: &GpsTrack, t: f64, max_gap_s: f64) -> Option<(f64, f64, f64)> {
    let f = &track.fixes;
    if f.is_empty() {
        return None;
    }
    let j = f.partition_point(|x| x.t <= t);
    let near = |x: &Fix| (x.t - t).abs() <= max_gap_s;
    match (j.checked_sub(1).map(|i| &f[i]), f.get(j)) {
        (Some(a), Some(b)) => {
            if !near(a) && !near(b) {
                return None;
            }
            let r = (t - a.t) / (b.t - a.t);
            let p = Haversine.point_at_ratio_between(a.point(), b.point(), r);
            Some((
                p.y(),
                p.x(),
                a.accuracy_m + r * (b.accuracy_m - a.accuracy_m),
            ))
        }
        (Some(a), None) if near(a) => Some((a.lat, a.lon, a.accuracy_m)),
        (None, Some(b)) if near(b) => Some((b.lat, b.lon, b.accuracy_m)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fix(t: f64, north_m: f64, acc: f64) -> Fix {
        // 1e-5 degrees of latitude is 1.11 m.
        Fix {
            t,
            lat: 40.0 + north_m / 111_195.0,
            lon: -80.0,
            accuracy_m: acc,
        }
    }

    #[test]
    fn drops_poor_accuracy_and_jumps() {
        let fixes = [
            fix(0.0, 0.0, 5.0),
            fix(1.0, 1.2, 40.0), // poor accuracy
            fix(2.0, 2.4, 5.0),
            fix(3.0, 50.0, 5.0), // 47 m in 1 s
            fix(4.0, 4.8, 5.0),
            fix(60.0, 500.0, 5.0), // a jump, but after 56 s without a fix: accepted
        ];
        let t = clean(&fixes, &GpsCleaning::default());
        assert_eq!(t.dropped_accuracy, 1);
        assert_eq!(t.dropped_jumps, 1);
        let kept: Vec<f64> = t.fixes.iter().map(|f| f.t).collect();
        assert_eq!(kept, vec![0.0, 2.0, 4.0, 60.0]);
    }

    #[test]
    fn interpolates_and_leaves_gaps_null() {
        let t = clean(
            &[fix(0.0, 0.0, 4.0), fix(2.0, 2.0, 6.0), fix(20.0, 20.0, 4.0)],
            &GpsCleaning::default(),
        );
        let (lat, lon, acc) = position_at(&t, 1.0, 5.0).unwrap();
        assert!((Haversine.distance(Point::new(lon, lat), fix(1.0, 1.0, 0.0).point())) < 0.01);
        assert!((acc - 5.0).abs() < 1e-9);
        assert!(position_at(&t, 11.0, 5.0).is_none(), "9 s from both fixes");
        assert!(position_at(&t, 6.5, 5.0).is_some(), "4.5 s after a fix");
        assert!(position_at(&t, -4.0, 5.0).is_some());
        assert!(position_at(&t, -6.0, 5.0).is_none());
        assert!(position_at(&t, 26.0, 5.0).is_none());
    }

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
