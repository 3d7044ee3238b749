//! phyphox CSV exports: `Accelerometer.csv`, `Gyroscope.csv`, `Magnetometer.csv` and optionally
//! `Location.csv`, each with quoted headers that carry units, such as `"Time (s)","X (µT)"` or
//! `"Time (s)","Gyroscope x (rad/s)"`, and time relative to the start. The absolute start comes
//! from `meta/time.csv` (its START event) or from the caller.
//!
//! Units are read from the headers and converted to the canonical ones; a unit aigd does not
//! know is refused. The three sensors are merged onto the gyroscope's time base by linear
//! interpolation, over the span all three cover. See docs/import.md.

use super::archive::Export;
use crate::error::{Error, Expected, Location, Problem, Result};
use crate::sensors::filter::interp;
use crate::session::csv_error;
use crate::session::{gps, Sensors};
use crate::warning::Warning;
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

/// How a phyphox CSV is written: the app's export settings choose comma, tab or semicolon
/// separators, and a decimal point or a decimal comma (only with tab or semicolon).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dialect {
    pub delimiter: u8,
    pub decimal_comma: bool,
}

impl Dialect {
    /// Sniffs the dialect from the header line and the first data line.
    pub fn sniff(bytes: &[u8]) -> Dialect {
        let text = String::from_utf8_lossy(&bytes[..bytes.len().min(4096)]);
        let mut lines = text.lines();
        let header = lines.next().unwrap_or("");
        let count = |c: char| header.matches(c).count();
        let delimiter = if count(';') > count(',') && count(';') >= count('\t') {
            b';'
        } else if count('\t') > count(',') {
            b'\t'
        } else {
            b','
        };
        let decimal_comma = delimiter != b',' && lines.next().is_some_and(|l| l.contains(','));
        Dialect {
            delimiter,
            decimal_comma,
        }
    }

    /// A cell as a number, reading a decimal comma where the dialect has one.
    pub fn number(&self, cell: &str) -> std::result::Result<f64, std::num::ParseFloatError> {
        if self.decimal_comma {
            cell.replace(',', ".").parse()
        } else {
            cell.parse()
        }
    }
}

/// A CSV reader for a phyphox file in its sniffed dialect.
fn reader(bytes: &[u8]) -> (csv::Reader<&[u8]>, Dialect) {
    let d = Dialect::sniff(bytes);
    let rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .delimiter(d.delimiter)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    (rdr, d)
}

/// One sensor file: relative times (s) and three axes in canonical units.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub t: Vec<f64>,
    pub v: Vec<Vector3<f64>>,
    /// Rows dropped because a value was NaN or empty (phyphox writes these while a sensor
    /// settles, and custom experiments write them between samples).
    pub nan_rows: usize,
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
    let (mut rdr, dialect) = reader(bytes);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let csv = TrackCsv::new(&headers, path, dialect, q)?;
    let mut tr = Track {
        t: Vec::new(),
        v: Vec::new(),
        nan_rows: 0,
    };
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let (t, v) = csv.sample(&rec, line)?;
        if t.is_nan() || v.iter().any(|x| x.is_nan()) {
            tr.nan_rows += 1;
            continue;
        }
        if let Some(&last) = tr.t.last() {
            if t <= last {
                return Err(Error::input(
                    Location::at(path, line, csv.time_col as u64 + 1),
                    Problem::out_of_order(t, last, None),
                    "the export must be in time order",
                ));
            }
        }
        tr.t.push(t);
        tr.v.push(Vector3::new(v[0], v[1], v[2]));
    }
    if tr.t.len() < 2 {
        return Err(Error::input(
            Location::file(path),
            Problem::TooFew {
                what: format!("samples ({} NaN rows dropped)", tr.nan_rows),
                count: tr.t.len() as u64,
                needed: 2,
            },
            "",
        ));
    }
    Ok(tr)
}

/// A phyphox sensor CSV's layout: where its time and axis columns are, and their units.
struct TrackCsv<'a> {
    path: &'a Path,
    headers: &'a csv::StringRecord,
    dialect: Dialect,
    time_col: usize,
    /// The x, y and z columns.
    axes: Vec<usize>,
    /// The time column's factor to seconds.
    tf: f64,
    /// Each axis column's factor to the canonical unit of the quantity.
    f: Vec<f64>,
}

impl<'a> TrackCsv<'a> {
    /// Finds the time and axis columns in `headers` and reads their units (`q` for the axes).
    fn new(
        headers: &'a csv::StringRecord,
        path: &'a Path,
        dialect: Dialect,
        q: Quantity,
    ) -> Result<Self> {
        let time_col = time_column(headers, path)?;
        let axes = axis_columns(headers, path)?;
        let tf = unit_factor(headers, time_col, Quantity::Time, path)?;
        let f: Vec<f64> = axes
            .iter()
            .map(|&c| unit_factor(headers, c, q, path))
            .collect::<Result<_>>()?;
        Ok(TrackCsv {
            path,
            headers,
            dialect,
            time_col,
            axes,
            tf,
            f,
        })
    }

    /// One row's time (s) and axis values in canonical units; NaN where a cell is empty.
    fn sample(&self, rec: &csv::StringRecord, line: u64) -> Result<(f64, [f64; 3])> {
        let num = |col: usize| self.number(rec, line, col);
        let t = num(self.time_col)? * self.tf;
        let (axes, f) = (&self.axes, &self.f);
        let v = [
            num(axes[0])? * f[0],
            num(axes[1])? * f[1],
            num(axes[2])? * f[2],
        ];
        Ok((t, v))
    }

    /// Cell `col` of the row at `line` as a number, NaN when empty; Err when it is not one.
    fn number(&self, rec: &csv::StringRecord, line: u64, col: usize) -> Result<f64> {
        let cell = rec.get(col).unwrap_or("");
        match self.dialect.number(cell) {
            Ok(v) if !v.is_infinite() => Ok(v),
            Err(_) if cell.is_empty() => Ok(f64::NAN),
            _ => Err(Error::cell(
                Location::at(self.path, line, col as u64 + 1),
                self.headers.get(col).unwrap_or(""),
                cell,
                Expected::Number,
                "phyphox writes numbers like 1.2E-3; the file may be damaged",
            )),
        }
    }
}

/// The index of the column named "time" (with or without a unit).
fn time_column(headers: &csv::StringRecord, path: &Path) -> Result<usize> {
    headers
        .iter()
        .position(|h| {
            split_header(h)
                .map_or(h.trim(), |(n, _)| n)
                .eq_ignore_ascii_case("time")
        })
        .ok_or_else(|| {
            Error::input(
                Location::line(path, 1),
                Problem::missing_column("Time (s)", headers),
                "",
            )
        })
}

/// The x, y and z columns, each the first whose name ends in that axis.
fn axis_columns(headers: &csv::StringRecord, path: &Path) -> Result<Vec<usize>> {
    let mut axes = [None; 3];
    for (i, h) in headers.iter().enumerate() {
        // A header without a unit still names its axis, so the unit error can say what is wrong.
        let name = split_header(h).map_or(h.trim(), |(n, _)| n);
        if let Some(a) = axis_of(name) {
            axes[a].get_or_insert(i);
        }
    }
    axes.iter()
        .enumerate()
        .map(|(a, c)| {
            c.ok_or_else(|| {
                Error::input(
                    Location::line(path, 1),
                    Problem::Lacks {
                        what: format!("{} axis column", ["x", "y", "z"][a]),
                        have: headers.iter().map(String::from).collect(),
                    },
                    "",
                )
            })
        })
        .collect()
}

/// Column `col`'s factor to `q`'s canonical unit; Err if its header has no unit or an unknown one.
fn unit_factor(headers: &csv::StringRecord, col: usize, q: Quantity, path: &Path) -> Result<f64> {
    let h = headers.get(col).unwrap_or("");
    let (_, unit) = split_header(h).ok_or_else(|| {
        Error::input(
            Location::at(path, 1, col as u64 + 1),
            Problem::value_noted(
                "the header",
                format!("{h:?}"),
                "which carries no unit in parentheses, as a custom phyphox experiment writes it",
                "a unit like \"X (m/s^2)\", as the CSV export of phyphox's built-in sensor experiments (which aigd reads) writes it",
            ),
            "record with the built-in \"Acceleration (with g)\", \"Gyroscope (rotation rate)\" and \"Magnetometer\" experiments (or a multi-sensor experiment writing Accelerometer.csv, Gyroscope.csv and Magnetometer.csv with units), and export as CSV",
        )
    })?;
    q.factor(unit).ok_or_else(|| {
        Error::input(
            Location::at(path, 1, col as u64 + 1),
            Problem::value(
                format!("the unit of column {h:?}"),
                format!("{unit:?}"),
                format!("one aigd knows: one of {}", q.known()),
            ),
            "",
        )
    })
}

/// Reads one sensor file of a phyphox export folder.
pub fn read_track(path: &Path, q: Quantity) -> Result<Track> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_track(&bytes, path, q)
}

/// The clock of a recording from `meta/time.csv`: each START event's experiment time and
/// system time (Unix s). Experiment time stops while the recording is paused and system time
/// does not, so each stretch between a START and the next PAUSE is mapped by its own START.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    /// (experiment time, Unix time) of each START, in order.
    pub starts: Vec<(f64, f64)>,
}

impl Timeline {
    /// One START at experiment time 0: a recording that was never paused.
    pub fn single(start: f64) -> Timeline {
        Timeline {
            starts: vec![(0.0, start)],
        }
    }
    /// Unix time of the first START's experiment time 0.
    pub fn start_time(&self) -> f64 {
        self.starts[0].1 - self.starts[0].0
    }
    pub fn pauses(&self) -> usize {
        self.starts.len() - 1
    }
    /// Seconds the recording was paused, in all.
    pub fn paused_s(&self) -> f64 {
        let (e, s) = self.starts[self.starts.len() - 1];
        (s - e) - self.start_time()
    }
    /// Unix time of experiment time `te`, by the last START at or before it.
    pub fn at(&self, te: f64) -> f64 {
        let k = self.starts.partition_point(|(e, _)| *e <= te).max(1) - 1;
        let (e, s) = self.starts[k];
        s + (te - e)
    }
}

/// Reads `meta/time.csv`: `event`, `experiment time`, `system time` columns; START and PAUSE
/// events (others are ignored).
pub fn parse_time_csv(bytes: &[u8], path: &Path) -> Result<Timeline> {
    let (mut rdr, dialect) = reader(bytes);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let col = |n: &str| {
        headers
            .iter()
            .position(|h| h.eq_ignore_ascii_case(n))
            .ok_or_else(|| {
                Error::input(
                    Location::line(path, 1),
                    Problem::missing_column(n, &headers),
                    "",
                )
            })
    };
    let (ev, exp, sys) = (col("event")?, col("experiment time")?, col("system time")?);
    let mut starts: Vec<(f64, f64)> = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let event = rec.get(ev).unwrap_or("");
        if !event.eq_ignore_ascii_case("START") {
            continue;
        }
        let num = |c: usize| {
            rec.get(c)
                .and_then(|x| dialect.number(x).ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    Error::cell(
                        Location::at(path, line, c as u64 + 1),
                        headers.get(c).unwrap_or(""),
                        rec.get(c).unwrap_or(""),
                        Expected::FiniteNumber,
                        "",
                    )
                })
        };
        let (e, t) = (num(exp)?, num(sys)?);
        if !crate::time::plausible(t - e) {
            return Err(Error::input(
                Location::at(path, line, sys as u64 + 1),
                Problem::value("the system time", t, "Unix seconds between 1973 and 5138"),
                "pass --start-time",
            ));
        }
        if let Some(&(pe, pt)) = starts.last() {
            if e < pe || t - e < pt - pe - 1e-3 {
                return Err(Error::input(
                    Location::at(path, line, exp as u64 + 1),
                    Problem::value_noted(
                        "the START event",
                        format!("at experiment time {e}, system time {t}"),
                        format!("before the previous START ({pe}, {pt})"),
                        "events in time order",
                    ),
                    "the events must be in time order",
                ));
            }
        }
        starts.push((e, t));
    }
    if starts.is_empty() {
        return Err(Error::input(
            Location::file(path),
            Problem::lacks("START event"),
            "pass --start-time",
        ));
    }
    Ok(Timeline { starts })
}

/// Merges the tracks onto the gyroscope's times inside the span all of them cover, mapping
/// experiment time to Unix time by `clock`.
pub fn merge(acc: &Track, gyr: &Track, mag: Option<&Track>, clock: &Timeline) -> Sensors {
    let mut lo = acc.t[0];
    let mut hi = acc.t[acc.t.len() - 1];
    if let Some(m) = mag {
        lo = lo.max(m.t[0]);
        hi = hi.min(m.t[m.t.len() - 1]);
    }
    let mut s = Sensors::default();
    let keep: Vec<usize> = (0..gyr.t.len())
        .filter(|&i| gyr.t[i] >= lo && gyr.t[i] <= hi)
        .collect();
    let times: Vec<f64> = keep.iter().map(|&i| gyr.t[i]).collect();
    s.acc = on_times(acc, &times);
    s.mag = mag.map(|m| on_times(m, &times));
    for (i, &t) in times.iter().enumerate() {
        s.t.push(clock.at(t));
        s.gyr.push(gyr.v[keep[i]]);
    }
    s
}

/// A track linearly interpolated at `times`.
fn on_times(tr: &Track, times: &[f64]) -> Vec<Vector3<f64>> {
    let comp = |k: usize| -> Vec<f64> {
        let ys: Vec<f64> = tr.v.iter().map(|v| v[k]).collect();
        times.iter().map(|&t| interp(&tr.t, &ys, t)).collect()
    };
    let (x, y, z) = (comp(0), comp(1), comp(2));
    (0..times.len())
        .map(|i| Vector3::new(x[i], y[i], z[i]))
        .collect()
}

/// Where the start time came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StartSource {
    MetaTimeCsv,
    Flag,
    /// Neither: sensors.csv starts at [`crate::session::PLACEHOLDER_START`].
    Placeholder,
}

/// A phyphox export read whole.
#[derive(Debug, Clone)]
pub struct Imported {
    pub sensors: Sensors,
    pub start_time: f64,
    pub start_source: StartSource,
    /// Pauses in meta/time.csv, and the seconds they lasted in all.
    pub pauses: usize,
    pub paused_s: f64,
    /// NaN rows dropped, per sensor file.
    pub nan_rows: Vec<(String, usize)>,
    /// gps.csv's rows from Location.csv: its usable fixes.
    pub gps: Vec<gps::Row>,
    /// Fixes dropped for lacking a positive accuracy or a valid position.
    pub gps_dropped: usize,
    /// Fixes dropped for repeating or going back in time.
    pub gps_disordered: usize,
    pub warnings: Vec<Warning>,
    /// Files that counted as absent: empty, or a header without rows.
    pub ignored: Vec<super::archive::Ignored>,
}

fn required(export: &mut Export, name: &str) -> Result<Vec<u8>> {
    export.read_rows(name)?.ok_or_else(|| {
        if let Some(reason) = export.ignored_as(name) {
            return Error::input(
                Location::file(&export.location(name)),
                Problem::Missing {
                    needed_for: format!("a phyphox export needs Accelerometer.csv and Gyroscope.csv, but {name} is {reason}"),
                    have: export.names(),
                },
                "record again with the sensor on, and export as CSV",
            );
        }
        let names = export.names();
        let others: Vec<&String> = names
            .iter()
            .filter(|n| n.ends_with(".csv") && !n.starts_with("meta/"))
            .collect();
        let known = ["Accelerometer.csv", "Gyroscope.csv", "Magnetometer.csv", "Location.csv"];
        let problem = if others.iter().all(|n| known.contains(&n.as_str())) {
            Problem::Missing {
                needed_for: "a phyphox export needs Accelerometer.csv and Gyroscope.csv".into(),
                have: names,
            }
        } else {
            Problem::Missing {
                needed_for: "a phyphox export needs Accelerometer.csv and Gyroscope.csv, and this looks like a custom phyphox experiment (or a single-sensor one, which writes \"Raw Data.csv\"); aigd reads the CSV export of phyphox's sensor experiments, with Accelerometer.csv (acceleration with g), Gyroscope.csv and optionally Magnetometer.csv, headers with units".into(),
                have: others.into_iter().cloned().collect(),
            }
        };
        Error::input(
            Location::file(&export.location(name)),
            problem,
            "record with phyphox's built-in \"Acceleration (with g)\" and \"Gyroscope (rotation rate)\" sensors (and \"Magnetometer\" for a north-referenced heading) and export as CSV",
        )
    })
}

/// Reads an export (folder or zip). `start_flag` is `--start-time`; `meta/time.csv` wins when
/// present. With neither, the times start at [`crate::session::PLACEHOLDER_START`] and
/// `start_source` says so: the importer takes no video, so nothing needs the absolute time.
pub fn import(export: &mut Export, start_flag: Option<f64>) -> Result<Imported> {
    let mut warnings = Vec::new();
    let (clock, start_source) = match export.read_rows("meta/time.csv")? {
        Some(b) => (
            parse_time_csv(&b, &export.location("meta/time.csv"))?,
            StartSource::MetaTimeCsv,
        ),
        None => match start_flag {
            Some(t) => (Timeline::single(t), StartSource::Flag),
            None => {
                warnings.push(Warning::NoStartTime {
                    placeholder: crate::session::PLACEHOLDER_START,
                });
                (
                    Timeline::single(crate::session::PLACEHOLDER_START),
                    StartSource::Placeholder,
                )
            }
        },
    };
    if clock.pauses() > 0 {
        warnings.push(Warning::Pauses {
            count: clock.pauses(),
            paused_s: clock.paused_s(),
        });
    }
    let mut nan_rows = Vec::new();
    let mut track = |export: &mut Export, name: &str, q: Quantity| -> Result<Track> {
        let b = required(export, name)?;
        let t = parse_track(&b, &export.location(name), q)?;
        nan_rows.push((name.to_string(), t.nan_rows));
        Ok(t)
    };
    let acc = track(export, "Accelerometer.csv", Quantity::Acceleration)?;
    let gyr = track(export, "Gyroscope.csv", Quantity::AngularRate)?;
    let mag = if export.read_rows("Magnetometer.csv")?.is_some() {
        Some(track(export, "Magnetometer.csv", Quantity::MagneticField)?)
    } else {
        warnings.push(Warning::NoMagnetometer {
            files: vec!["Magnetometer.csv".into()],
        });
        None
    };
    let sensors = merge(&acc, &gyr, mag.as_ref(), &clock);
    if sensors.t.len() < 2 {
        return Err(Error::input(
            Location::file(&export.location("Gyroscope.csv")),
            Problem::lacks("time when the accelerometer, gyroscope and magnetometer all record"),
            "",
        ));
    }
    let gps = match export.read_rows("Location.csv")? {
        None => Gps::default(),
        Some(b) => location_to_gps(&b, &export.location("Location.csv"), &clock)?,
    };
    warnings.extend(gps.warning.clone());
    Ok(Imported {
        sensors,
        start_time: clock.start_time(),
        start_source,
        pauses: clock.pauses(),
        paused_s: clock.paused_s(),
        nan_rows,
        gps: gps.rows,
        gps_dropped: gps.dropped,
        gps_disordered: gps.disordered,
        warnings,
        ignored: export.ignored().to_vec(),
    })
}

/// gps.csv's rows made from Location.csv, and what was dropped.
#[derive(Debug, Default)]
struct Gps {
    rows: Vec<gps::Row>,
    dropped: usize,
    disordered: usize,
    warning: Option<Warning>,
}

/// Location.csv → canonical gps.csv (time, lat, lon, accuracy_m, altitude_m). Fixes without
/// a positive horizontal accuracy or a valid position are dropped and counted; so are fixes
/// that repeat or go back in time (phyphox repeats the first fix).
fn location_to_gps(bytes: &[u8], path: &Path, clock: &Timeline) -> Result<Gps> {
    let (mut rdr, dialect) = reader(bytes);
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
        // GPS is optional: a Location.csv we cannot read costs the GPS, not the recording.
        return Ok(Gps {
            warning: Some(Warning::GpsNotImported {
                file: path.display().to_string(),
                expected: ["Time", "Latitude", "Longitude", "Horizontal Accuracy"]
                    .map(String::from)
                    .to_vec(),
                found: headers.iter().map(String::from).collect(),
                missing: Vec::new(),
            }),
            ..Gps::default()
        });
    };
    let mut g = Gps::default();
    let mut last_t = f64::NEG_INFINITY;
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, e))?;
        let v = |c: usize| {
            rec.get(c)
                .and_then(|x| dialect.number(x).ok())
                .filter(|v| v.is_finite())
        };
        match (v(tc), v(la), v(lo), v(ac)) {
            (Some(t), _, _, _) if t <= last_t => g.disordered += 1,
            (Some(t), Some(lat), Some(lon), Some(acc))
                if acc > 0.0
                    && (-90.0..=90.0).contains(&lat)
                    && (-180.0..=180.0).contains(&lon) =>
            {
                g.rows.push(gps::Row {
                    t: clock.at(t),
                    lat,
                    lon,
                    accuracy_m: acc,
                    altitude_m: cols.4.and_then(v).unwrap_or(0.0),
                    speed_mps: None,
                });
                last_t = t;
            }
            _ => g.dropped += 1,
        }
    }
    Ok(g)
}

/// Reads an unzipped phyphox export folder with a known start time (Unix seconds).
pub fn read_export(dir: &Path, start_time: f64) -> Result<Sensors> {
    let mut e = Export::dir(dir);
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
        assert!(
            e.starts_with("A.csv:1:2: the unit of column \"X (furlong/s)\" is \"furlong/s\""),
            "{e}"
        );
        assert!(e.contains("m/s^2, m/s², g"), "{e}");
    }

    #[test]
    fn each_stretch_is_timed_by_its_own_start() {
        // Recorded 30 s, paused 26.6 s, recorded on: experiment time runs on from 30.
        let csv = "\"event\",\"experiment time\",\"system time\",\"system time text\"\n\"START\",0.000000000E0,1.586340434587E9,\"2020-04-08 12:07:14.587 UTC+02:00\"\n\"PAUSE\",3.0E1,1.586340464587E9,\"x\"\n\"START\",3.0E1,1.586340491187E9,\"y\"\n";
        let c = parse_time_csv(csv.as_bytes(), Path::new("meta/time.csv")).unwrap();
        assert!((c.start_time() - 1_586_340_434.587).abs() < 1e-6);
        assert_eq!(c.pauses(), 1);
        assert!((c.paused_s() - 26.6).abs() < 1e-6, "{}", c.paused_s());
        assert!((c.at(10.0) - 1_586_340_444.587).abs() < 1e-6);
        assert!((c.at(29.99) - 1_586_340_464.577).abs() < 1e-6);
        assert!((c.at(31.0) - 1_586_340_492.187).abs() < 1e-6);
        // A START before the previous one is refused with its line.
        let bad = "event,experiment time,system time\nSTART,10,1586340434\nSTART,5,1586340400\n";
        let e = parse_time_csv(bad.as_bytes(), Path::new("t.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("t.csv:3:2: the START event is at experiment time 5, system time 1586340400, before the previous START (10, 1586340434)"),
            "{e}"
        );
    }

    #[test]
    fn semicolons_and_decimal_commas_are_read() {
        let csv =
            "\"Time (s)\";\"X (rad/s)\";\"Y (rad/s)\";\"Z (rad/s)\"\n0,0;1,5;2;3E-1\n0,01;1;2;3\n";
        assert_eq!(
            Dialect::sniff(csv.as_bytes()),
            Dialect {
                delimiter: b';',
                decimal_comma: true
            }
        );
        let t = parse_track(csv.as_bytes(), Path::new("G.csv"), Quantity::AngularRate).unwrap();
        assert_eq!(t.t, vec![0.0, 0.01]);
        assert_eq!(t.v[0], Vector3::new(1.5, 2.0, 0.3));
        let tab = "Time (s)\tX (rad/s)\tY (rad/s)\tZ (rad/s)\n0.5\t1\t2\t3\n0.6\t1\t2\t3\n";
        let t = parse_track(tab.as_bytes(), Path::new("G.csv"), Quantity::AngularRate).unwrap();
        assert_eq!(t.t, vec![0.5, 0.6]);
    }

    #[test]
    fn nan_rows_are_dropped_and_counted() {
        let csv = "\"Time (s)\",\"X (rad/s)\",\"Y (rad/s)\",\"Z (rad/s)\"\n0,1,2,3\n0.01,NaN,NaN,NaN\n0.02,,,\n0.03,1,2,3\n";
        let t = parse_track(csv.as_bytes(), Path::new("G.csv"), Quantity::AngularRate).unwrap();
        assert_eq!((t.t.len(), t.nan_rows), (2, 2));
        let csv = "\"Acceleration x\",\"Acceleration y\",\"Acceleration z\",\"Time (s)\"\n";
        let e = parse_track(csv.as_bytes(), Path::new("A.csv"), Quantity::Acceleration)
            .unwrap_err()
            .to_string();
        assert!(e.contains("custom phyphox experiment"), "{e}");
    }
}
