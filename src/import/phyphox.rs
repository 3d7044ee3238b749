//! phyphox CSV exports: `Accelerometer.csv`, `Gyroscope.csv`, `Magnetometer.csv` and optionally
//! `Location.csv`, each with quoted headers that carry units, such as `"Time (s)","X (µT)"` or
//! `"Time (s)","Gyroscope x (rad/s)"`, and time relative to the start. The absolute start comes
//! from `meta/time.csv` (its START event) or from the caller.
//!
//! Units are read from the headers and converted to the canonical ones; a unit aigd does not
//! know is refused. The three sensors are merged onto the gyroscope's time base by linear
//! interpolation, over the span all three cover. See docs/import.md.

use super::archive::Export;
use crate::error::{Error, Location, Result};
use crate::sensors::filter::interp;
use crate::session::csv_error;
use crate::session::Sensors;
use nalgebra::Vector3;
use std::path::Path;

/// What a column measures, for its unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Time,
    Acceleration,
    AngularRate,
    MagneticField,
}

impl Quantity {
    /// (unit as written, factor to the canonical unit)
    fn units(self) -> &'static [(&'static str, f64)] {
        match self {
            Quantity::Time => &[("s", 1.0), ("ms", 1e-3)],
            Quantity::Acceleration => &[("m/s^2", 1.0), ("m/s²", 1.0), ("g", 9.80665)],
            Quantity::AngularRate => &[
                ("rad/s", 1.0),
                ("deg/s", std::f64::consts::PI / 180.0),
                ("°/s", std::f64::consts::PI / 180.0),
            ],
            Quantity::MagneticField => &[
                ("µT", 1.0),
                ("μT", 1.0),
                ("uT", 1.0),
                ("nT", 1e-3),
                ("mT", 1e3),
                ("G", 100.0),
            ],
        }
    }
    pub fn factor(self, unit: &str) -> Option<f64> {
        self.units()
            .iter()
            .find(|(u, _)| *u == unit)
            .map(|(_, f)| *f)
    }
    fn known(self) -> String {
        self.units()
            .iter()
            .map(|(u, _)| *u)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// `"X (m/s^2)"` → ("X", "m/s^2"); a header without a unit in parentheses → None.
pub fn split_header(h: &str) -> Option<(&str, &str)> {
    let h = h.trim();
    let open = h.rfind('(')?;
    let unit = h[open + 1..].strip_suffix(')')?.trim();
    Some((h[..open].trim(), unit))
}

/// One sensor file: relative times (s) and three axes in canonical units.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub t: Vec<f64>,
    pub v: Vec<Vector3<f64>>,
}

fn axis_of(name: &str) -> Option<usize> {
    let n = name.to_ascii_lowercase();
    let last = n.rsplit(' ').next().unwrap_or("");
    match last {
        "x" => Some(0),
        "y" => Some(1),
        "z" => Some(2),
        _ => None,
    }
}

/// Parses one phyphox sensor CSV (`path` is for messages).
pub fn parse_track(bytes: &[u8], path: &Path, q: Quantity) -> Result<Track> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let unit_of = |col: usize, q: Quantity| -> Result<f64> {
        let h = headers.get(col).unwrap_or("");
        let (_, unit) = split_header(h).ok_or_else(|| {
            Error::input(
                Location::at(path, 1, col as u64 + 1),
                format!("header {h:?} carries no unit in parentheses"),
                "export from phyphox as CSV; its headers look like \"X (m/s^2)\"",
            )
        })?;
        q.factor(unit).ok_or_else(|| {
            Error::input(
                Location::at(path, 1, col as u64 + 1),
                format!(
                    "unit {unit:?} of column {h:?} is not one aigd knows; expected one of {}",
                    q.known()
                ),
                "",
            )
        })
    };
    let time_col = headers
        .iter()
        .position(|h| split_header(h).is_some_and(|(n, _)| n.eq_ignore_ascii_case("time")))
        .ok_or_else(|| {
            Error::input(
                Location::line(path, 1),
                format!(
                    "no \"Time (s)\" column among {:?}",
                    headers.iter().collect::<Vec<_>>()
                ),
                "",
            )
        })?;
    let mut axes = [None; 3];
    for (i, h) in headers.iter().enumerate() {
        if let Some((name, _)) = split_header(h) {
            if let Some(a) = axis_of(name) {
                axes[a].get_or_insert(i);
            }
        }
    }
    let axes: Vec<usize> = axes
        .iter()
        .enumerate()
        .map(|(a, c)| {
            c.ok_or_else(|| {
                Error::input(
                    Location::line(path, 1),
                    format!(
                        "no {} axis column among {:?}",
                        ["x", "y", "z"][a],
                        headers.iter().collect::<Vec<_>>()
                    ),
                    "",
                )
            })
        })
        .collect::<Result<_>>()?;
    let tf = unit_of(time_col, Quantity::Time)?;
    let f: Vec<f64> = axes.iter().map(|&c| unit_of(c, q)).collect::<Result<_>>()?;
    let mut tr = Track {
        t: Vec::new(),
        v: Vec::new(),
    };
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let num = |col: usize| -> Result<f64> {
            let cell = rec.get(col).unwrap_or("");
            cell.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::input(
                        Location::at(path, line, col as u64 + 1),
                        format!("{cell:?} is not a finite number"),
                        "phyphox writes numbers like 1.2E-3; the file may be damaged",
                    )
                })
        };
        let t = num(time_col)? * tf;
        if let Some(&last) = tr.t.last() {
            if t <= last {
                return Err(Error::input(
                    Location::at(path, line, time_col as u64 + 1),
                    format!("time {t} does not increase after {last}"),
                    "the export must be in time order",
                ));
            }
        }
        tr.t.push(t);
        tr.v.push(Vector3::new(
            num(axes[0])? * f[0],
            num(axes[1])? * f[1],
            num(axes[2])? * f[2],
        ));
    }
    if tr.t.len() < 2 {
        return Err(Error::input(
            Location::file(path),
            format!("{} samples; at least 2 are needed", tr.t.len()),
            "",
        ));
    }
    Ok(tr)
}

/// Reads one sensor file of a phyphox export folder.
pub fn read_track(path: &Path, q: Quantity) -> Result<Track> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_track(&bytes, path, q)
}

/// The absolute start from `meta/time.csv`: the START event's system time minus its
/// experiment time.
pub fn parse_start_time(bytes: &[u8], path: &Path) -> Result<f64> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let col = |n: &str| {
        headers
            .iter()
            .position(|h| h.eq_ignore_ascii_case(n))
            .ok_or_else(|| {
                Error::input(
                    Location::line(path, 1),
                    format!(
                        "no {n:?} column among {:?}",
                        headers.iter().collect::<Vec<_>>()
                    ),
                    "",
                )
            })
    };
    let (ev, exp, sys) = (col("event")?, col("experiment time")?, col("system time")?);
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, e))?;
        if rec.get(ev).is_some_and(|e| e.eq_ignore_ascii_case("START")) {
            let line = rec.position().map(|p| p.line()).unwrap_or(0);
            let num = |c: usize| {
                rec.get(c)
                    .and_then(|x| x.parse::<f64>().ok())
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        Error::input(
                            Location::at(path, line, c as u64 + 1),
                            format!("{:?} is not a number", rec.get(c).unwrap_or("")),
                            "",
                        )
                    })
            };
            let start = num(sys)? - num(exp)?;
            if !(1e8..1e11).contains(&start) {
                return Err(Error::input(
                    Location::at(path, line, sys as u64 + 1),
                    format!("system time {start} is not Unix seconds"),
                    "pass --start-time",
                ));
            }
            return Ok(start);
        }
    }
    Err(Error::input(
        Location::file(path),
        "no START event".to_string(),
        "pass --start-time",
    ))
}

/// Merges three tracks onto the gyroscope's times inside the span all three cover.
pub fn merge(acc: &Track, gyr: &Track, mag: &Track, start_time: f64) -> Sensors {
    let lo = acc.t[0].max(mag.t[0]);
    let hi = acc.t[acc.t.len() - 1].min(mag.t[mag.t.len() - 1]);
    let mut s = Sensors::default();
    let keep: Vec<usize> = (0..gyr.t.len())
        .filter(|&i| gyr.t[i] >= lo && gyr.t[i] <= hi)
        .collect();
    let times: Vec<f64> = keep.iter().map(|&i| gyr.t[i]).collect();
    let comp = |tr: &Track, k: usize| -> Vec<f64> {
        let ys: Vec<f64> = tr.v.iter().map(|v| v[k]).collect();
        times.iter().map(|&t| interp(&tr.t, &ys, t)).collect()
    };
    let (ax, ay, az) = (comp(acc, 0), comp(acc, 1), comp(acc, 2));
    let (mx, my, mz) = (comp(mag, 0), comp(mag, 1), comp(mag, 2));
    for (i, &t) in times.iter().enumerate() {
        s.t.push(start_time + t);
        s.acc.push(Vector3::new(ax[i], ay[i], az[i]));
        s.gyr.push(gyr.v[keep[i]]);
        s.mag.push(Vector3::new(mx[i], my[i], mz[i]));
    }
    s
}

/// Where the start time came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StartSource {
    MetaTimeCsv,
    Flag,
}

/// A phyphox export read whole.
#[derive(Debug, Clone)]
pub struct Imported {
    pub sensors: Sensors,
    pub start_time: f64,
    pub start_source: StartSource,
    /// Canonical gps.csv text from Location.csv, when it has usable fixes.
    pub gps_csv: Option<String>,
    pub gps_fixes: usize,
    pub gps_dropped: usize,
}

fn required(export: &mut Export, name: &str) -> Result<Vec<u8>> {
    export.read(name)?.ok_or_else(|| {
        Error::input(
            Location::file(&export.location(name)),
            format!("missing; a phyphox export needs Accelerometer.csv, Gyroscope.csv and Magnetometer.csv (found {:?})", export.names()),
            "record with phyphox's sensor experiments (acceleration with g, gyroscope, magnetometer) and export as CSV",
        )
    })
}

/// Reads an export (folder or zip). `start_flag` is `--start-time`; `meta/time.csv` wins when
/// present.
pub fn import(export: &mut Export, start_flag: Option<f64>) -> Result<Imported> {
    let (start_time, start_source) = match export.read("meta/time.csv")? {
        Some(b) => (parse_start_time(&b, &export.location("meta/time.csv"))?, StartSource::MetaTimeCsv),
        None => match start_flag {
            Some(t) => (t, StartSource::Flag),
            None => {
                return Err(Error::input(
                    Location::file(&export.location("meta/time.csv")),
                    "missing, so the recording's absolute start time is unknown (phyphox times are relative)".to_string(),
                    "pass --start-time UNIX_SECONDS, or export with phyphox's metadata",
                ))
            }
        },
    };
    let mut track = |name: &str, q: Quantity| -> Result<Track> {
        let b = required(export, name)?;
        parse_track(&b, &export.location(name), q)
    };
    let acc = track("Accelerometer.csv", Quantity::Acceleration)?;
    let gyr = track("Gyroscope.csv", Quantity::AngularRate)?;
    let mag = track("Magnetometer.csv", Quantity::MagneticField)?;
    let sensors = merge(&acc, &gyr, &mag, start_time);
    if sensors.t.len() < 2 {
        return Err(Error::input(
            Location::file(&export.location("Gyroscope.csv")),
            "the accelerometer, gyroscope and magnetometer do not overlap in time".to_string(),
            "",
        ));
    }
    let (gps_csv, gps_fixes, gps_dropped) = match export.read("Location.csv")? {
        None => (None, 0, 0),
        Some(b) => location_to_gps(&b, &export.location("Location.csv"), start_time)?,
    };
    Ok(Imported {
        sensors,
        start_time,
        start_source,
        gps_csv,
        gps_fixes,
        gps_dropped,
    })
}

/// Location.csv → canonical gps.csv (time, lat, lon, accuracy_m, altitude_m). Fixes without a
/// positive horizontal accuracy are dropped and counted.
fn location_to_gps(
    bytes: &[u8],
    path: &Path,
    start: f64,
) -> Result<(Option<String>, usize, usize)> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let find = |want: &str| {
        headers
            .iter()
            .position(|h| split_header(h).is_some_and(|(n, _)| n.eq_ignore_ascii_case(want)))
    };
    let cols = (
        find("Time"),
        find("Latitude"),
        find("Longitude"),
        find("Horizontal Accuracy"),
        find("Height"),
    );
    let (Some(tc), Some(la), Some(lo), Some(ac)) = (cols.0, cols.1, cols.2, cols.3) else {
        return Err(Error::input(
            Location::line(path, 1),
            format!(
                "expected Time, Latitude, Longitude and Horizontal Accuracy columns, found {:?}",
                headers.iter().collect::<Vec<_>>()
            ),
            "",
        ));
    };
    let mut out = String::from("time,lat,lon,accuracy_m,altitude_m\n");
    let (mut n, mut dropped) = (0, 0);
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, e))?;
        let v = |c: usize| {
            rec.get(c)
                .and_then(|x| x.parse::<f64>().ok())
                .filter(|v| v.is_finite())
        };
        match (v(tc), v(la), v(lo), v(ac)) {
            (Some(t), Some(lat), Some(lon), Some(acc))
                if acc > 0.0
                    && (-90.0..=90.0).contains(&lat)
                    && (-180.0..=180.0).contains(&lon) =>
            {
                let alt = cols.4.and_then(v).unwrap_or(0.0);
                out.push_str(&format!(
                    "{:.6},{lat:.8},{lon:.8},{acc:.2},{alt:.2}\n",
                    start + t
                ));
                n += 1;
            }
            _ => dropped += 1,
        }
    }
    Ok(((n > 0).then_some(out), n, dropped))
}

/// Reads an unzipped phyphox export folder with a known start time (Unix seconds).
pub fn read_export(dir: &Path, start_time: f64) -> Result<Sensors> {
    let mut e = Export::Dir(dir.to_path_buf());
    import(&mut e, Some(start_time)).map(|i| i.sensors)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_split_into_name_and_unit() {
        assert_eq!(
            split_header("\"X (m/s^2)\"".trim_matches('"')),
            Some(("X", "m/s^2"))
        );
        assert_eq!(
            split_header("Gyroscope x (rad/s)"),
            Some(("Gyroscope x", "rad/s"))
        );
        assert_eq!(split_header("Time"), None);
    }

    #[test]
    fn units_convert_and_unknown_ones_are_refused() {
        let csv = "\"Time (ms)\",\"Gyroscope x (deg/s)\",\"Gyroscope y (deg/s)\",\"Gyroscope z (deg/s)\"\n0,180,0,0\n10,0,90,0\n";
        let t = parse_track(csv.as_bytes(), Path::new("G.csv"), Quantity::AngularRate).unwrap();
        assert_eq!(t.t, vec![0.0, 0.01]);
        assert!((t.v[0].x - std::f64::consts::PI).abs() < 1e-12);
        assert!((t.v[1].y - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let bad = "\"Time (s)\",\"X (furlong/s)\",\"Y (furlong/s)\",\"Z (furlong/s)\"\n0,1,2,3\n1,1,2,3\n";
        let e = parse_track(bad.as_bytes(), Path::new("A.csv"), Quantity::Acceleration)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("A.csv:1:2: unit \"furlong/s\""), "{e}");
        assert!(e.contains("m/s^2, m/s², g"), "{e}");
    }

    #[test]
    fn start_time_from_the_start_event() {
        let csv = "\"event\",\"experiment time\",\"system time\",\"system time text\"\n\"START\",0.000000000E0,1.586340434587E9,\"2020-04-08 12:07:14.587 UTC+02:00\"\n\"PAUSE\",3.0E1,1.586340464587E9,\"x\"\n";
        let t = parse_start_time(csv.as_bytes(), Path::new("meta/time.csv")).unwrap();
        assert!((t - 1_586_340_434.587).abs() < 1e-6);
    }
}
