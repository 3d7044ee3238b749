//! Sensor Logger exports (iOS and Android), documented in the app's repository
//! (awesome-sensor-logger: UNITS.md, CROSSPLATFORM.md, COORDINATES.md): one CSV per sensor with
//! `time` (Unix epoch, ns) and `seconds_elapsed`, axes written `z,y,x` and read here by name.
//!
//! - Acceleration with gravity is `TotalAcceleration.csv` (Android) or `Accelerometer.csv`
//!   (without gravity) plus `Gravity.csv`.
//! - iOS and Android differ by a sign on every acceleration and gravity axis unless
//!   "Standardise Units & Frames" was on (then everything follows Android). The convention is
//!   decided from Metadata.csv and checked against the data (the magnetic dip, where the
//!   hemisphere is known from Location.csv); an export that cannot be decided is refused.
//! - Every sensor is merged onto the gyroscope's time base by linear interpolation.
//!
//! See docs/import.md.

use super::archive::Export;
use super::attitude::Evidence;
use crate::error::{Error, Expected, Location, Problem, Result};
use crate::sensors::filter::interp;
use crate::sensors::magnetometer::{self, MagLimits};
use crate::session::{csv_error, gps, orientation, Axes, AxesSource, Sensors};
use crate::warning::Warning;
use nalgebra::Vector3;
use serde::Serialize;
use std::collections::HashMap;
use std::path::Path;

/// One Sensor Logger CSV: times (Unix s) and named numeric columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub t: Vec<f64>,
    pub cols: HashMap<String, Vec<f64>>,
    /// Rows dropped because they repeated the previous row's time (or, with
    /// [`Order::DropDisordered`], went back in time).
    pub dropped: usize,
}

/// What to do with rows whose time does not increase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    /// A repeated time is dropped; a time going back is an error (sensor streams).
    Strict,
    /// Both are dropped and counted (Location.csv: the OS re-delivers old fixes).
    DropDisordered,
}

impl Table {
    fn col(&self, name: &str, path: &Path) -> Result<&[f64]> {
        self.cols.get(name).map(|v| v.as_slice()).ok_or_else(|| {
            let mut have: Vec<&String> = self.cols.keys().collect();
            have.sort();
            Error::input(
                Location::line(path, 1),
                Problem::missing_column(
                    name,
                    std::iter::once("time").chain(have.iter().map(|h| h.as_str())),
                ),
                "export from Sensor Logger as CSV",
            )
        })
    }
    fn xyz(&self, path: &Path) -> Result<Vec<Vector3<f64>>> {
        let (x, y, z) = (
            self.col("x", path)?,
            self.col("y", path)?,
            self.col("z", path)?,
        );
        Ok((0..self.t.len())
            .map(|i| Vector3::new(x[i], y[i], z[i]))
            .collect())
    }
}

/// Parses a Sensor Logger CSV. `numeric` names the columns to read as numbers; others are
/// ignored. `time` must be integer nanoseconds since the epoch and increasing; rows whose time
/// does not increase are handled by `order`.
pub fn parse_table(bytes: &[u8], path: &Path, numeric: &[&str], order: Order) -> Result<Table> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let tc = headers.iter().position(|h| h == "time").ok_or_else(|| {
        Error::input(
            Location::line(path, 1),
            Problem::missing_column("time", &headers),
            "Sensor Logger CSVs start with time (ns since the epoch) and seconds_elapsed",
        )
    })?;
    let wanted: Vec<(usize, &str)> = numeric
        .iter()
        .filter_map(|n| headers.iter().position(|h| h == *n).map(|i| (i, *n)))
        .collect();
    let mut t = Vec::new();
    let mut dropped = 0;
    let mut cols: HashMap<String, Vec<f64>> = wanted
        .iter()
        .map(|(_, n)| (n.to_string(), Vec::new()))
        .collect();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let cell = rec.get(tc).unwrap_or("");
        let ns: i64 = cell.parse().map_err(|_| {
            Error::input(
                Location::at(path, line, tc as u64 + 1),
                Problem::value(
                    "time",
                    format!("{cell:?}"),
                    "an integer count of nanoseconds",
                ),
                "",
            )
        })?;
        // To the microsecond, which f64 Unix seconds keep.
        let Some(ts) = crate::time::from_ns(ns) else {
            return Err(Error::input(
                Location::at(path, line, tc as u64 + 1),
                Problem::value(
                    "time",
                    ns,
                    "nanoseconds since the Unix epoch between 1973 and 5138",
                ),
                "",
            ));
        };
        if let Some(&last) = t.last() {
            if ts < last && order == Order::Strict {
                return Err(Error::input(
                    Location::at(path, line, tc as u64 + 1),
                    Problem::out_of_order(format!("{ts:.6}"), format!("{last:.6}"), None),
                    "the export must be in time order",
                ));
            }
            if ts <= last {
                dropped += 1;
                continue;
            }
        }
        for (i, n) in &wanted {
            let c = rec.get(*i).unwrap_or("");
            let v: f64 = c
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    Error::cell(
                        Location::at(path, line, *i as u64 + 1),
                        n,
                        c,
                        Expected::FiniteNumber,
                        "",
                    )
                })?;
            cols.get_mut(*n).expect("column listed").push(v);
        }
        t.push(ts);
    }
    Ok(Table { t, cols, dropped })
}

/// The sign convention of acceleration and gravity in an export.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Signs {
    /// Android's (and "Standardise Units & Frames"): the up axis reads +9.81 at rest.
    Android,
    /// iOS without standardisation: every acceleration and gravity axis negated.
    Ios,
}

/// What Metadata.csv says.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Metadata {
    pub platform: Option<String>,
    pub app_version: Option<String>,
    pub standardised: Option<bool>,
    pub sample_rate_ms: Option<String>,
    pub recording_epoch_time: Option<String>,
    /// `recording time` as the 2021 layout writes it (`2021-00-12_21-15-35`, the month from 0).
    pub recording_time: Option<String>,
}

pub fn parse_metadata(bytes: &[u8], path: &Path) -> Result<Metadata> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let Some(rec) = rdr.records().next() else {
        return Ok(Metadata::default());
    };
    let rec = rec.map_err(|e| csv_error(path, e))?;
    let get = |pred: &dyn Fn(&str) -> bool| {
        headers
            .iter()
            .position(|h| pred(&h.to_ascii_lowercase()))
            .and_then(|i| rec.get(i))
            .filter(|v| !v.is_empty())
            .map(str::to_string)
    };
    let standardised = get(&|h| h.contains("standardis") || h.contains("standardiz"))
        .map(|v| matches!(v.to_ascii_lowercase().as_str(), "true" | "1" | "yes" | "on"));
    Ok(Metadata {
        platform: get(&|h| h == "platform").map(|p| p.to_ascii_lowercase()),
        app_version: get(&|h| h == "appversion"),
        standardised,
        sample_rate_ms: get(&|h| h == "sampleratems"),
        recording_epoch_time: get(&|h| h == "recording epoch time"),
        recording_time: get(&|h| h == "recording time"),
    })
}

/// How the sign convention was decided, for the report and session.json's `import` record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SignDecision {
    pub signs: Signs,
    pub source: AxesSource,
    pub reason: String,
    /// The attitude rule's figures, when it decided.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evidence: Option<Evidence>,
}

impl Signs {
    pub fn axes(self) -> Axes {
        match self {
            Signs::Android => Axes::Android,
            Signs::Ios => Axes::Ios,
        }
    }
}

/// The dip test: in the northern hemisphere the field points down, so it has a negative
/// component along "up". Returns the convention the data implies, when it can tell: `up_dot`
/// is the median of m·g/|g| with g as exported; `lat` the median latitude.
fn dip_evidence(up_dot: f64, lat: Option<f64>) -> Option<Signs> {
    let lat = lat?;
    if lat.abs() < 25.0 || up_dot.abs() < 5.0 {
        return None; // near the magnetic equator, or a too weak vertical field
    }
    let north = lat > 0.0;
    // Android: g points up, so m·g < 0 in the north.
    Some(if (up_dot < 0.0) == north {
        Signs::Android
    } else {
        Signs::Ios
    })
}

/// What Metadata.csv says about the convention, when it says anything.
fn signs_from_metadata(meta: Option<&Metadata>) -> Option<(Signs, &'static str)> {
    let m = meta?;
    match (m.platform.as_deref(), m.standardised) {
        (Some("android"), _) => Some((Signs::Android, "Metadata.csv: platform android")),
        (Some("ios"), Some(true)) => {
            Some((Signs::Android, "Metadata.csv: platform ios, standardised"))
        }
        (Some("ios"), Some(false)) => {
            Some((Signs::Ios, "Metadata.csv: platform ios, not standardised"))
        }
        _ => None,
    }
}

/// An iOS export's app version when it is older than 1.29, the version that added "Standardise
/// Units & Frames" (awesome-sensor-logger CROSSPLATFORM.md): such an export has iOS signs.
fn predates_standardisation(m: &Metadata) -> Option<&str> {
    if m.platform.as_deref() != Some("ios") || m.standardised.is_some() {
        return None;
    }
    let v = m.app_version.as_deref()?;
    let mut parts = v.split('.').map(|p| p.trim().parse::<u32>().ok());
    let (major, minor) = (parts.next()??, parts.next().flatten().unwrap_or(0));
    ((major, minor) < (1, 29)).then_some(v)
}

/// The release of Sensor Logger 1.29, the version that added "Standardise Units & Frames", as
/// (year, month, day): no release date is published, so this is the day the app's own
/// documentation first announced it ("New in Version 1.29", tszheichoi/awesome-sensor-logger
/// CROSSPLATFORM.md, commit f9da284, 2024-02-24), the latest the release can be. A recording
/// made before it, by an app that writes neither appVersion nor the standardisation column
/// (both of which 1.29 and later write), has iOS signs (docs/import.md).
pub const RELEASE_1_29: (i32, u32, u32) = (2024, 2, 24);

/// The latest date that Metadata.csv's `recording time` can mean, as (year, month, day). The
/// 2021 layout writes `YYYY-MM-DD_hh-mm-ss` with the month counted from 0 (`2021-00-12` is 12
/// January), so a month of 0 is read from 0, 12 from 1, and one in between as the later of
/// the two readings.
pub fn recording_date(text: &str) -> Option<(i32, u32, u32)> {
    let date = text.trim().split(['_', ' ', 'T']).next()?;
    let mut p = date.split('-').map(|x| x.trim().parse::<i64>().ok());
    let (y, m, d) = (p.next()??, p.next()??, p.next()??);
    if !(1970..=9999).contains(&y) || !(0..=12).contains(&m) || !(1..=31).contains(&d) {
        return None;
    }
    let month = if m == 12 { 12 } else { m + 1 };
    Some((y as i32, month as u32, d as u32))
}

/// An iOS export without appVersion and without the standardisation column, recorded before
/// 1.29 was released: the recording time, as written.
fn predates_by_recording_time(m: &Metadata) -> Option<&str> {
    if m.platform.as_deref() != Some("ios") || m.standardised.is_some() || m.app_version.is_some() {
        return None;
    }
    let text = m.recording_time.as_deref()?;
    (recording_date(text)? < RELEASE_1_29).then_some(text)
}

/// Decides the convention once: `--signs` first; then an explicit Metadata.csv, which is
/// trusted (a magnetic dip that contradicts it is a magnetometer problem, returned as a
/// warning, since `aigd label` judges the magnetometer); a silent export is decided by the dip
/// (`evidence`, from a plausible field at a known latitude), then by an app version or a
/// recording time older than 1.29, then by the attitude (`attitude`, from Orientation.csv), and
/// refused when none can tell.
pub fn decide_signs(
    meta: Option<&Metadata>,
    forced: Option<Signs>,
    evidence: Option<Signs>,
    attitude: Option<&Evidence>,
    export: &Path,
) -> Result<(SignDecision, Option<Warning>)> {
    let decided = |signs, source, reason: String| SignDecision {
        signs,
        source,
        reason,
        evidence: None,
    };
    if let Some(s) = forced {
        return Ok((decided(s, AxesSource::Flag, "--signs".into()), None));
    }
    if let Some((s, why)) = signs_from_metadata(meta) {
        let (reason, warning) = match evidence {
            Some(e) if e != s => (
                why.to_string(),
                Some(Warning::SignsAgainstDip {
                    metadata: format!("{s:?}"),
                    dip: format!("{e:?}"),
                    why: why.to_string(),
                }),
            ),
            Some(_) => (format!("{why}; the magnetic dip agrees"), None),
            None => (why.to_string(), None),
        };
        return Ok((decided(s, AxesSource::Metadata, reason), warning));
    }
    if let Some(e) = evidence {
        let why = "the magnetic dip at the recorded latitude (Metadata.csv does not say)";
        return Ok((decided(e, AxesSource::Dip, why.into()), None));
    }
    if let Some(v) = meta.and_then(predates_standardisation) {
        let why = format!("Metadata.csv: platform ios, app {v}, older than 1.29, which added \"Standardise Units & Frames\"");
        return Ok((decided(Signs::Ios, AxesSource::Metadata, why), None));
    }
    if let Some(t) = meta.and_then(predates_by_recording_time) {
        let (y, m, d) = RELEASE_1_29;
        let why = format!("Metadata.csv: platform ios, recorded {t}, before 1.29 (released {y}-{m:02}-{d:02}) added \"Standardise Units & Frames\"");
        return Ok((decided(Signs::Ios, AxesSource::Metadata, why), None));
    }
    if let Some(e) = attitude {
        if let Some(android) = e.decides_android() {
            let (signs, name) = if android {
                (Signs::Android, "Android")
            } else {
                (Signs::Ios, "iOS")
            };
            let mut d = decided(
                signs,
                AxesSource::Orientation,
                format!(
                    "Orientation.csv: the attitude agrees with {name} signs only (turning {:.0} s: {:.0}% android, {:.0}% ios)",
                    e.turning_s,
                    100.0 * e.agreement.android,
                    100.0 * e.agreement.ios
                ),
            );
            d.evidence = Some(*e);
            return Ok((d, None));
        }
    }
    Err(undecided(meta, attitude, export))
}

/// The refusal of an export whose convention nothing decides, naming what was missing.
fn undecided(meta: Option<&Metadata>, attitude: Option<&Evidence>, export: &Path) -> Error {
    let platform = meta.and_then(|m| m.platform.clone());
    let said = match platform.as_deref() {
        Some("ios") => "an iOS export whose Metadata.csv does not say whether \"Standardise Units & Frames\" was on".to_string(),
        Some(p) => format!("Metadata.csv names platform {p:?}, neither ios nor android"),
        None => "no Metadata.csv says the platform".to_string(),
    };
    let attitude = match attitude {
        None => "there is no Orientation.csv for the attitude".to_string(),
        Some(e) if e.turning_s < super::attitude::TURNING_AT_LEAST_S => format!(
            "the walk turns {:.1} s, too little for Orientation.csv's attitude to tell",
            e.turning_s
        ),
        Some(e) => format!(
            "Orientation.csv's attitude agrees with neither convention alone (turning {:.0} s: {:.0}% android, {:.0}% ios; gravity {:.0}% android, {:.0}% ios)",
            e.turning_s,
            100.0 * e.agreement.android,
            100.0 * e.agreement.ios,
            100.0 * e.gravity.android,
            100.0 * e.gravity.ios
        ),
    };
    Error::input(
        Location::file(export),
        Problem::value_noted(
            "the sign convention",
            "unknown",
            format!("as {said}, the magnetic dip needs a plausible magnetometer and a Location.csv at least 25° from the equator, and {attitude}"),
            "android or ios",
        ),
        "pass --signs android (Android, or iOS with \"Standardise Units & Frames\" on) or --signs ios",
    )
}

/// Per-sensor facts for the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorReport {
    pub file: String,
    pub rows: usize,
    pub rate_hz: f64,
    pub gaps: usize,
}

fn report(file: &str, t: &[f64]) -> SensorReport {
    let (rate_hz, gaps) = super::sampling(t);
    SensorReport {
        file: file.into(),
        rows: t.len(),
        rate_hz,
        gaps,
    }
}

/// The camera video of an export.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Video {
    /// Its name in the export.
    pub name: String,
    #[serde(skip)]
    pub bytes: Vec<u8>,
    /// Unix seconds of its first frame (pts 0): from the timed-metadata track when it has one,
    /// else the file name's time.
    pub start_time: f64,
    /// The file name's time (the session start), Unix seconds.
    pub file_name_time: f64,
    /// True when `start_time` came from the timed-metadata track.
    pub from_track: bool,
    /// Samples in the track.
    pub track_samples: usize,
}

/// An export read whole.
#[derive(Debug, Clone)]
pub struct Imported {
    pub sensors: Sensors,
    pub signs: SignDecision,
    pub metadata: Option<Metadata>,
    pub sources: Vec<SensorReport>,
    /// gps.csv's rows: Location.csv's usable fixes.
    pub gps: Vec<gps::Row>,
    pub gps_dropped: usize,
    /// Location rows dropped for repeating or going back in time.
    pub gps_disordered: usize,
    /// orientation.csv's rows from Orientation.csv.
    pub orientation: Option<Vec<orientation::Row>>,
    /// `Camera/<epoch ms>.mp4`.
    pub video: Option<Video>,
    pub warnings: Vec<Warning>,
    /// Files that counted as absent: empty, or a header without rows.
    pub ignored: Vec<super::archive::Ignored>,
}

fn read_table(export: &mut Export, name: &str, cols: &[&str]) -> Result<Option<Table>> {
    read_table_with(export, name, cols, Order::Strict)
}

fn read_table_with(
    export: &mut Export,
    name: &str,
    cols: &[&str],
    order: Order,
) -> Result<Option<Table>> {
    // An empty or header-only file counts as absent (Sensor Logger writes a 0-byte file for a
    // stream switched on that the phone lacks); the export remembers it.
    match export.read_rows(name)? {
        None => Ok(None),
        Some(b) => parse_table(&b, &export.location(name), cols, order).map(Some),
    }
}

fn need(t: Option<Table>, export: &Export, name: &str, what: &str) -> Result<Table> {
    t.ok_or_else(|| missing(export, name, what))
}

/// The error when the chain of streams for `what` ends with nothing. Files of the chain that
/// were there but empty are named first, as empty.
fn missing(export: &Export, name: &str, what: &str) -> Error {
    let empty: Vec<&super::archive::Ignored> = export
        .ignored()
        .iter()
        .filter(|i| i.file == name || what.contains(&i.file))
        .collect();
    let (at, needed_for) = match empty.first() {
        None => (name, what.to_string()),
        Some(first) => (
            first.file.as_str(),
            format!(
                "{what}, but {}",
                empty
                    .iter()
                    .map(|i| format!("{} is {}", i.file, i.reason))
                    .collect::<Vec<_>>()
                    .join(" and ")
            ),
        ),
    };
    Error::input(
        Location::file(&export.location(at)),
        Problem::Missing {
            needed_for,
            have: export.names(),
        },
        "enable the sensor in Sensor Logger and record again",
    )
}

fn resample(src: &Table, v: &[Vector3<f64>], at: &[f64]) -> Vec<Vector3<f64>> {
    let comp = |k: usize| -> Vec<f64> {
        let ys: Vec<f64> = v.iter().map(|x| x[k]).collect();
        at.iter().map(|&t| interp(&src.t, &ys, t)).collect()
    };
    let (x, y, z) = (comp(0), comp(1), comp(2));
    (0..at.len())
        .map(|i| Vector3::new(x[i], y[i], z[i]))
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

pub fn import(export: &mut Export, forced: Option<Signs>, export_path: &Path) -> Result<Imported> {
    let metadata = match export.read("Metadata.csv")? {
        Some(b) => Some(parse_metadata(&b, &export.location("Metadata.csv"))?),
        None => None,
    };
    let streams = read_motion(export)?;
    let mut warnings = Vec::new();
    let mut m = align(export, &streams, export_path, &mut warnings)?;
    // Location first: its latitude feeds the dip test.
    let loc = read_table_with(
        export,
        "Location.csv",
        &["latitude", "longitude", "horizontalAccuracy", "altitude"],
        Order::DropDisordered,
    )?;
    let gps_disordered = loc.as_ref().map_or(0, |l| l.dropped);
    let lat = loc
        .as_ref()
        .and_then(|l| l.cols.get("latitude"))
        .filter(|v| !v.is_empty())
        .map(|v| median(v.clone()));
    if m.mag.is_none() {
        warnings.push(Warning::NoMagnetometer {
            files: vec![
                "Magnetometer.csv".into(),
                "MagnetometerUncalibrated.csv".into(),
            ],
        });
    }
    // Orientation.csv is read before the decision: its attitude can decide it.
    let orientation = read_table(export, "Orientation.csv", &["qw", "qx", "qy", "qz", "yaw"])?;
    let attitude = match &orientation {
        Some(o) => attitude_of(&m, o, &export.location("Orientation.csv"))?,
        None => None,
    };
    let (signs, sign_warning) = decide_signs(
        metadata.as_ref(),
        forced,
        dip_of(&m, lat),
        attitude.as_ref(),
        export_path,
    )?;
    warnings.extend(sign_warning);
    if signs.signs == Signs::Ios {
        for a in &mut m.acc {
            *a = -*a;
        }
    }
    let steps = steps_at(export, &m.times)?;
    let sensors = Sensors {
        path: export.location(streams.gyr_name),
        t: m.times,
        acc: m.acc,
        gyr: m.gyr,
        mag: m.mag,
        steps,
        ..Default::default()
    };
    let (gps, gps_dropped) = gps_rows(export, loc, &mut warnings)?;
    Ok(Imported {
        orientation: orientation
            .map(|o| orientation_rows(&o, &export.location("Orientation.csv"), signs.signs))
            .transpose()?,
        video: camera_video(export, &mut warnings)?,
        sensors,
        signs,
        metadata,
        sources: m.sources,
        gps,
        gps_dropped,
        gps_disordered,
        warnings,
        ignored: export.ignored().to_vec(),
    })
}

/// The motion streams of an export, as read: gyroscope, magnetometer when recorded, and the
/// parts whose sum is the acceleration with gravity.
struct Streams {
    gyr_name: &'static str,
    gyr: Table,
    mag: Option<(&'static str, Table)>,
    acc_parts: Vec<Table>,
    acc_names: Vec<&'static str>,
}

fn read_motion(export: &mut Export) -> Result<Streams> {
    let xyz = ["x", "y", "z"];
    // The calibrated streams, else the uncalibrated ones (some exports hold only those).
    let (gyr_name, gyr) = match read_table(export, "Gyroscope.csv", &xyz)? {
        Some(t) => ("Gyroscope.csv", t),
        None => (
            "GyroscopeUncalibrated.csv",
            need(
                read_table(export, "GyroscopeUncalibrated.csv", &xyz)?,
                export,
                "Gyroscope.csv",
                "the gyroscope (Gyroscope.csv or GyroscopeUncalibrated.csv) is required",
            )?,
        ),
    };
    // The magnetometer is optional: without it, aigd label uses the gyro heading.
    let mut mag = None;
    for name in ["Magnetometer.csv", "MagnetometerUncalibrated.csv"] {
        if let Some(t) = read_table(export, name, &xyz)? {
            mag = Some((name, t));
            break;
        }
    }
    let total_t = read_table(export, "TotalAcceleration.csv", &xyz)?;
    let user_t = read_table(export, "Accelerometer.csv", &xyz)?;
    let raw_t = read_table(export, "AccelerometerUncalibrated.csv", &xyz)?;
    // Acceleration with gravity: TotalAcceleration (Android), else Accelerometer (without
    // gravity) + Gravity, else AccelerometerUncalibrated (with gravity; g on iOS).
    let (acc_parts, acc_names): (Vec<Table>, Vec<&'static str>) = match (total_t, user_t, raw_t) {
        (Some(t), _, _) => (vec![t], vec!["TotalAcceleration.csv"]),
        (None, Some(user), raw) => match (read_table(export, "Gravity.csv", &xyz)?, raw) {
            (Some(grav), _) => (vec![user, grav], vec!["Accelerometer.csv", "Gravity.csv"]),
            // Gravity off: the uncalibrated accelerometer still holds it.
            (None, Some(raw)) => (vec![raw], vec!["AccelerometerUncalibrated.csv"]),
            (None, None) => return Err(missing(
                export,
                "Gravity.csv",
                "Accelerometer.csv holds acceleration without gravity, so Gravity.csv (or AccelerometerUncalibrated.csv) is required",
            )),
        },
        (None, None, Some(raw)) => (vec![raw], vec!["AccelerometerUncalibrated.csv"]),
        (None, None, None) => {
            return Err(missing(
                export,
                "Accelerometer.csv",
                "acceleration needs TotalAcceleration.csv, Accelerometer.csv with Gravity.csv, or AccelerometerUncalibrated.csv",
            ))
        }
    };
    Ok(Streams {
        gyr_name,
        gyr,
        mag,
        acc_parts,
        acc_names,
    })
}

/// The streams on the gyroscope's times, over the span every sensor covers.
struct Aligned {
    times: Vec<f64>,
    gyr: Vec<Vector3<f64>>,
    mag: Option<Vec<Vector3<f64>>>,
    /// With gravity, m/s².
    acc: Vec<Vector3<f64>>,
    /// The gravity part alone (or the whole acceleration when it is one stream).
    gravity: Vec<Vector3<f64>>,
    sources: Vec<SensorReport>,
}

fn align(
    export: &Export,
    st: &Streams,
    export_path: &Path,
    warnings: &mut Vec<Warning>,
) -> Result<Aligned> {
    let mut tables: Vec<(&str, &Table)> = vec![(st.gyr_name, &st.gyr)];
    if let Some((n, t)) = &st.mag {
        tables.push((n, t));
    }
    for (n, t) in st.acc_names.iter().zip(&st.acc_parts) {
        tables.push((n, t));
    }
    for (n, t) in &tables {
        if t.t.len() < 2 {
            return Err(Error::input(
                Location::file(&export.location(n)),
                Problem::TooFew {
                    what: "rows".into(),
                    count: t.t.len() as u64,
                    needed: 2,
                },
                "",
            ));
        }
    }
    let sources: Vec<SensorReport> = tables.iter().map(|(n, t)| report(n, &t.t)).collect();
    let lo = tables.iter().map(|(_, t)| t.t[0]).fold(f64::MIN, f64::max);
    let hi = tables
        .iter()
        .map(|(_, t)| t.t[t.t.len() - 1])
        .fold(f64::MAX, f64::min);
    let keep: Vec<usize> = (0..st.gyr.t.len())
        .filter(|&i| st.gyr.t[i] >= lo && st.gyr.t[i] <= hi)
        .collect();
    if keep.len() < 2 {
        return Err(Error::input(
            Location::file(export_path),
            Problem::value_noted(
                "the time the sensors share",
                format!("{lo} .. {hi}"),
                "which is empty",
                "an overlap in time",
            ),
            "",
        ));
    }
    let times: Vec<f64> = keep.iter().map(|&i| st.gyr.t[i]).collect();
    let gyr_all = st.gyr.xyz(&export.location(st.gyr_name))?;
    let mag = match &st.mag {
        Some((name, t)) => Some(resample(t, &t.xyz(&export.location(name))?, &times)),
        None => None,
    };
    let mut acc = vec![Vector3::zeros(); times.len()];
    let mut gravity = Vec::new();
    for (i, (part, name)) in st.acc_parts.iter().zip(&st.acc_names).enumerate() {
        let v = resample(part, &part.xyz(&export.location(name))?, &times);
        for (a, b) in acc.iter_mut().zip(&v) {
            *a += b;
        }
        if st.acc_parts.len() == 1 || i == 1 {
            gravity = v;
        }
    }
    // Units: the calibrated acceleration is m/s² on both platforms; catch g all the same.
    let g_med = median(acc.iter().map(|a| a.norm()).collect());
    if (0.5..2.0).contains(&g_med) {
        for a in acc.iter_mut().chain(gravity.iter_mut()) {
            *a *= 9.80665;
        }
        warnings.push(Warning::AccelerationInG { at_rest: g_med });
    }
    Ok(Aligned {
        times,
        gyr: keep.iter().map(|&i| gyr_all[i]).collect(),
        mag,
        acc,
        gravity,
        sources,
    })
}

/// What the field's dip says about the sign convention, when the field is plausibly Earth's
/// (a silent export can be decided only then).
fn dip_of(m: &Aligned, lat: Option<f64>) -> Option<Signs> {
    let mag = m.mag.as_ref()?;
    let probe = Sensors {
        t: m.times.clone(),
        acc: m.acc.clone(),
        gyr: m.gyr.clone(),
        mag: Some(mag.clone()),
        ..Default::default()
    };
    if !magnetometer::assess(&probe, None, &MagLimits::default()).usable() {
        return None;
    }
    let up_dot = median(
        m.gravity
            .iter()
            .zip(mag)
            .filter(|(g, _)| g.norm() > 1.0)
            .map(|(g, f)| f.dot(&(g / g.norm())))
            .collect(),
    );
    dip_evidence(up_dot, lat)
}

/// Pedometer.csv's cumulative steps at `times`, each held from one reading to the next.
fn steps_at(export: &mut Export, times: &[f64]) -> Result<Option<Vec<f64>>> {
    let ped = read_table(export, "Pedometer.csv", &["steps"])?;
    Ok(ped.as_ref().and_then(|p| {
        let s = p.cols.get("steps")?;
        (!s.is_empty()).then(|| {
            times
                .iter()
                .map(|&t| {
                    let k = p.t.partition_point(|&x| x <= t);
                    s[k.saturating_sub(1)]
                })
                .collect()
        })
    }))
}

/// gps.csv's rows from Location.csv: the fixes with a positive accuracy and a position on the
/// globe, and the number dropped. Without the needed columns, a warning and no GPS.
fn gps_rows(
    export: &Export,
    loc: Option<Table>,
    warnings: &mut Vec<Warning>,
) -> Result<(Vec<gps::Row>, usize)> {
    let (mut rows, mut dropped) = (Vec::new(), 0);
    let Some(l) = loc else {
        return Ok((rows, dropped));
    };
    let missing: Vec<&str> = ["latitude", "longitude", "horizontalAccuracy"]
        .into_iter()
        .filter(|c| !l.cols.contains_key(*c))
        .collect();
    if !missing.is_empty() {
        warnings.push(Warning::GpsNotImported {
            file: "Location.csv".into(),
            expected: ["latitude", "longitude", "horizontalAccuracy"]
                .map(String::from)
                .to_vec(),
            found: {
                let mut c: Vec<String> = l.cols.keys().cloned().collect();
                c.sort();
                c
            },
            missing: missing.iter().map(|m| m.to_string()).collect(),
        });
        return Ok((rows, dropped));
    }
    let lp = export.location("Location.csv");
    let (la, lo, acc_m) = (
        l.col("latitude", &lp)?,
        l.col("longitude", &lp)?,
        l.col("horizontalAccuracy", &lp)?,
    );
    let alt = l.cols.get("altitude");
    for i in 0..l.t.len() {
        if acc_m[i] > 0.0 && (-90.0..=90.0).contains(&la[i]) && (-180.0..=180.0).contains(&lo[i]) {
            rows.push(gps::Row {
                t: l.t[i],
                lat: la[i],
                lon: lo[i],
                accuracy_m: acc_m[i],
                altitude_m: alt.map_or(0.0, |v| v[i]),
                speed_mps: None,
            });
        } else {
            dropped += 1;
        }
    }
    Ok((rows, dropped))
}

/// The OS's own orientation from Orientation.csv, for comparison: yaw as degrees clockwise
/// from north.
fn orientation_rows(o: &Table, op: &Path, signs: Signs) -> Result<Vec<orientation::Row>> {
    let q = quaternions(o, op)?;
    let yaw = o.col("yaw", op)?;
    let sign = if signs == Signs::Ios { -1.0 } else { 1.0 };
    Ok((0..o.t.len())
        .map(|i| orientation::Row {
            t: o.t[i],
            q: q[i],
            yaw_deg: sign * yaw[i].to_degrees(),
        })
        .collect())
}

/// Orientation.csv's quaternions as (qw, qx, qy, qz), read by name.
fn quaternions(o: &Table, op: &Path) -> Result<Vec<[f64; 4]>> {
    let (qw, qx, qy, qz) = (
        o.col("qw", op)?,
        o.col("qx", op)?,
        o.col("qy", op)?,
        o.col("qz", op)?,
    );
    Ok((0..o.t.len())
        .map(|i| [qw[i], qx[i], qy[i], qz[i]])
        .collect())
}

/// What Orientation.csv's attitude says of the sign convention, from the streams as exported
/// (the quaternion, never the `yaw` column: Sensor Logger defines yaw and pitch oppositely on
/// the two platforms).
fn attitude_of(m: &Aligned, o: &Table, op: &Path) -> Result<Option<Evidence>> {
    let q = quaternions(o, op)?;
    Ok(super::attitude::evidence(
        &m.times, &m.acc, &m.gyr, &o.t, &q,
    ))
}

/// The camera video, `Camera/<epoch ms>.mp4`: the first one, timed by its timed-metadata track
/// when it has one, else by its name.
fn camera_video(export: &mut Export, warnings: &mut Vec<Warning>) -> Result<Option<Video>> {
    let mut video = None;
    for n in export.names() {
        let Some(stem) = n
            .strip_prefix("Camera/")
            .and_then(|r| r.strip_suffix(".mp4"))
        else {
            continue;
        };
        let Some(file_name_time) = stem.parse::<u64>().ok().and_then(crate::time::from_ms) else {
            warnings.push(Warning::VideoNameNotEpoch { file: n.clone() });
            continue;
        };
        if video.is_some() {
            warnings.push(Warning::SecondVideo { file: n.clone() });
            continue;
        }
        let bytes = export.read(&n)?.unwrap_or_default();
        let track = super::timed_meta::read_epoch_track(&bytes);
        let from_track = track.as_ref().and_then(|t| t.start_time());
        match from_track {
            Some(t0) if (t0 - file_name_time).abs() > 30.0 => {
                return Err(Error::input(
                    Location::file(&export.location(&n)),
                    Problem::value_noted(
                        "the first frame's time in the timed-metadata track",
                        crate::time::show(t0),
                        format!("{:.1} s from the file name's time", t0 - file_name_time),
                        format!(
                            "within 30 s of the file name's time {}",
                            crate::time::rfc3339(file_name_time)
                        ),
                    ),
                    "check the file name and the phone's clock",
                ));
            }
            Some(_) => {}
            None => warnings.push(Warning::NoTimedMetadata {
                file: n.clone(),
                file_name_time,
            }),
        }
        video = Some(Video {
            name: n.clone(),
            bytes,
            start_time: from_track.unwrap_or(file_name_time),
            file_name_time,
            from_track: from_track.is_some(),
            track_samples: track.map_or(0, |t| t.epoch_ns.len()),
        });
    }
    Ok(video)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_read_by_name_in_any_order() {
        let csv = "time,seconds_elapsed,z,y,x\n1700000000000000000,0,3,2,1\n1700000000010000000,0.01,6,5,4\n";
        let t = parse_table(
            csv.as_bytes(),
            Path::new("G.csv"),
            &["x", "y", "z"],
            Order::Strict,
        )
        .unwrap();
        assert_eq!(t.t, vec![1_700_000_000.0, 1_700_000_000.01]);
        let v = t.xyz(Path::new("G.csv")).unwrap();
        assert_eq!(v[0], Vector3::new(1.0, 2.0, 3.0));
        let bad = "time,seconds_elapsed,z,y,x\n1700000000,0,3,2,1\n";
        let e = parse_table(bad.as_bytes(), Path::new("G.csv"), &["x"], Order::Strict)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(
                "G.csv:2:1: time is 1700000000, expected nanoseconds since the Unix epoch"
            ),
            "{e}"
        );
    }

    #[test]
    fn signs_trust_metadata_and_only_silent_exports_go_by_the_dip() {
        let m = |p: &str, s: Option<bool>| Metadata {
            platform: Some(p.into()),
            standardised: s,
            ..Default::default()
        };
        let p = Path::new("x.zip");
        let d = |meta: Option<&Metadata>, f, e| decide_signs(meta, f, e, None, p);
        let android = m("android", None);
        let (s, w) = d(Some(&android), None, None).unwrap();
        assert_eq!(
            (s.signs, s.source, w),
            (Signs::Android, AxesSource::Metadata, None)
        );
        assert_eq!(
            d(Some(&m("ios", Some(false))), None, None).unwrap().0.signs,
            Signs::Ios
        );
        assert_eq!(
            d(Some(&m("ios", Some(true))), None, None).unwrap().0.signs,
            Signs::Android
        );
        // An iOS export from before the setting existed has iOS signs.
        let old_ios = Metadata {
            app_version: Some("1.10.4".into()),
            ..m("ios", None)
        };
        let (s, _) = d(Some(&old_ios), None, None).unwrap();
        assert_eq!((s.signs, s.source), (Signs::Ios, AxesSource::Metadata));
        assert!(s.reason.contains("older than 1.29"), "{}", s.reason);
        let new_ios = Metadata {
            app_version: Some("1.54".into()),
            ..m("ios", None)
        };
        assert!(d(Some(&new_ios), None, None).is_err());
        // A silent iOS export: the dip decides, or nothing does.
        let e = d(Some(&m("ios", None)), None, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unknown") && e.contains("--signs android"),
            "{e}"
        );
        let (s, _) = d(Some(&m("ios", None)), None, Some(Signs::Ios)).unwrap();
        assert_eq!((s.signs, s.source), (Signs::Ios, AxesSource::Dip));
        // An explicit Metadata.csv contradicted by the dip: trusted, with a warning.
        let (s, w) = d(Some(&android), None, Some(Signs::Ios)).unwrap();
        assert_eq!(s.signs, Signs::Android);
        let w = w.unwrap();
        assert_eq!(w.kind(), "signs_against_dip");
        assert!(w.to_string().contains("magnetometer is suspect"), "{w}");
        let (s, _) = d(None, Some(Signs::Ios), None).unwrap();
        assert_eq!((s.signs, s.source), (Signs::Ios, AxesSource::Flag));
        let e = d(None, None, None).unwrap_err().to_string();
        assert!(e.contains("no Metadata.csv"), "{e}");
    }

    #[test]
    fn dip_tells_the_convention_in_each_hemisphere() {
        // North: field down; Android g points up, so m·g < 0.
        assert_eq!(dip_evidence(-30.0, Some(48.0)), Some(Signs::Android));
        assert_eq!(dip_evidence(30.0, Some(48.0)), Some(Signs::Ios));
        assert_eq!(dip_evidence(30.0, Some(-35.0)), Some(Signs::Android));
        assert_eq!(dip_evidence(-30.0, Some(10.0)), None);
        assert_eq!(dip_evidence(-30.0, None), None);
    }
}
