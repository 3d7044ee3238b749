//! `sensors.csv`: time-stamped accelerometer, gyroscope and magnetometer rows.

use super::table::Table;
use crate::error::{Error, Expected, Location, Problem, Result};
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// Required columns, in the order the schema lists them. Column order in the file is free.
pub const SENSOR_COLUMNS: [&str; 7] = ["time", "ax", "ay", "az", "gx", "gy", "gz"];
/// The magnetometer columns: all three or none.
pub const MAG_COLUMNS: [&str; 3] = ["mx", "my", "mz"];
const STEPS: &str = "steps";

/// Validated sensor rows, strictly increasing in time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sensors {
    pub path: PathBuf,
    /// Unix seconds.
    pub t: Vec<f64>,
    /// m/s², gravity included; the up axis reads +9.81 at rest.
    pub acc: Vec<Vector3<f64>>,
    /// rad/s.
    pub gyr: Vec<Vector3<f64>>,
    /// µT, raw; `None` when the recording has no magnetometer.
    pub mag: Option<Vec<Vector3<f64>>>,
    /// Cumulative pedometer count, when the file has a `steps` column.
    pub steps: Option<Vec<f64>>,
    /// Header names that were not used.
    pub ignored_columns: Vec<String>,
    /// Rows dropped because they repeated the previous row exactly.
    pub duplicate_rows: usize,
}

/// What to accept that normally is a sign of a wrongly converted file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SensorChecks {
    /// Accept a recording whose up axis is −y or −z (phone upside down or face down).
    pub allow_inverted: bool,
}

/// Reads `path` with the default checks.
pub fn read_sensors(path: &Path) -> Result<Sensors> {
    read_sensors_with(path, SensorChecks::default())
}

/// Reads and validates `sensors.csv`. Errors name the line and column and say how to fix it.
pub fn read_sensors_with(path: &Path, checks: SensorChecks) -> Result<Sensors> {
    let file = super::read::open_csv(path)?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(file);
    let headers = rdr.headers().map_err(|e| csv_error(path, e))?.clone();
    let names: Vec<&str> = headers.iter().collect();

    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(Error::input(
                Location::at(path, 1, i as u64 + 1),
                Problem::DuplicateColumn {
                    column: n.to_string(),
                },
                "keep one column of each name",
            ));
        }
    }
    let mut idx = [0usize; 7];
    for (k, want) in SENSOR_COLUMNS.iter().enumerate() {
        idx[k] = match names.iter().position(|n| n == want) {
            Some(i) => i,
            None => return Err(missing_column(path, want, &names)),
        };
    }
    let mag_idx = mag_columns(path, &names)?;
    let steps_idx = names.iter().position(|n| *n == STEPS);
    let ignored_columns = names
        .iter()
        .filter(|n| !SENSOR_COLUMNS.contains(n) && !MAG_COLUMNS.contains(n) && **n != STEPS)
        .map(|s| s.to_string())
        .collect();

    let mut s = Sensors {
        path: path.to_path_buf(),
        ignored_columns,
        ..Default::default()
    };
    let mut steps = steps_idx.map(|_| Vec::new());
    let mut mags = mag_idx.map(|_| Vec::new());
    let mut prev_line = 0u64;
    let mut rec = csv::StringRecord::new();
    loop {
        match rdr.read_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(csv_error(path, e)),
        }
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let mut v = [0f64; 7];
        for (k, &i) in idx.iter().enumerate() {
            v[k] = number(path, line, i, SENSOR_COLUMNS[k], &rec)?;
        }
        let mag = match mag_idx {
            Some(m) => Some(Vector3::new(
                number(path, line, m[0], "mx", &rec)?,
                number(path, line, m[1], "my", &rec)?,
                number(path, line, m[2], "mz", &rec)?,
            )),
            None => None,
        };
        let st = match steps_idx {
            Some(i) => Some(number(path, line, i, STEPS, &rec)?),
            None => None,
        };
        let t = v[0];
        let acc = Vector3::new(v[1], v[2], v[3]);
        let gyr = Vector3::new(v[4], v[5], v[6]);
        if let Some(&last) = s.t.last() {
            if t < last {
                return Err(Error::input(
                    Location::at(path, line, idx[0] as u64 + 1),
                    Problem::out_of_order(t, last, Some(prev_line)),
                    "sort the rows by time; rows from several loggers must be merged in time order",
                ));
            }
            if t == last {
                let n = s.t.len() - 1;
                let same = s.acc[n] == acc
                    && s.gyr[n] == gyr
                    && mags.as_ref().map(|v: &Vec<Vector3<f64>>| v[n]) == mag
                    && steps.as_ref().map(|v: &Vec<f64>| v[n]) == st;
                if same {
                    s.duplicate_rows += 1;
                    continue;
                }
                return Err(Error::input(
                    Location::at(path, line, idx[0] as u64 + 1),
                    Problem::RepeatedTime {
                        seen: t.to_string(),
                        previous_line: prev_line,
                    },
                    "each time may appear once; merge sensors onto one time base (exact repeats of a row are dropped)",
                ));
            }
        }
        s.t.push(t);
        s.acc.push(acc);
        s.gyr.push(gyr);
        if let (Some(v), Some(m)) = (mags.as_mut(), mag) {
            v.push(m);
        }
        if let (Some(v), Some(x)) = (steps.as_mut(), st) {
            v.push(x);
        }
        prev_line = line;
    }
    s.steps = steps;
    s.mag = mags;
    check_whole(&s, checks)?;
    Ok(s)
}

/// A csv crate error as an input error at its line, with a fix where one is known. Shared by
/// every CSV reader.
pub(crate) fn csv_error(path: &Path, e: csv::Error) -> Error {
    let loc = match e.position() {
        Some(p) => Location::line(path, p.line()),
        None => Location::file(path),
    };
    match e.kind() {
        csv::ErrorKind::Io(_) => Error::input(loc, Problem::unreadable("readable", e), ""),
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => Error::value(
            loc,
            "the row's field count",
            len,
            format!("{expected_len}, like the header"),
            "every row needs one value per header column",
        ),
        csv::ErrorKind::Utf8 { .. } => Error::input(
            loc,
            Problem::unreadable("valid UTF-8", e),
            "save the file as UTF-8 CSV",
        ),
        _ => Error::input(loc, Problem::unreadable("valid CSV", e), ""),
    }
}

/// The indices of mx, my, mz: all three, or none (no magnetometer).
fn mag_columns(path: &Path, names: &[&str]) -> Result<Option<[usize; 3]>> {
    let found: Vec<Option<usize>> = MAG_COLUMNS
        .iter()
        .map(|w| names.iter().position(|n| n == w))
        .collect();
    match found.as_slice() {
        [Some(x), Some(y), Some(z)] => Ok(Some([*x, *y, *z])),
        [None, None, None] => Ok(None),
        _ => {
            let want = MAG_COLUMNS
                .iter()
                .zip(&found)
                .find(|(_, f)| f.is_none())
                .map(|(w, _)| *w)
                .unwrap_or("mx");
            let mut e = missing_column(path, want, names);
            if let Error::Input { fix, .. } = &mut e {
                fix.push_str("; the magnetometer columns mx,my,mz come together, or not at all");
            }
            Err(e)
        }
    }
}

fn missing_column(path: &Path, want: &str, names: &[&str]) -> Error {
    let close = names.iter().find(|n| {
        let n = n.to_ascii_lowercase();
        n == want
            || n.trim_matches('"') == want
            || n.starts_with(&format!("{want} "))
            || n.starts_with(&format!("{want}("))
    });
    let fix = match close {
        Some(c) => format!("rename column {c:?} to {want:?} (names are exact and lower-case, units are fixed by the format)"),
        None => format!(
            "the header must name {} (and optionally mx,my,mz and steps); see docs/session-format.md",
            SENSOR_COLUMNS.join(",")
        ),
    };
    Error::input(
        Location::line(path, 1),
        Problem::missing_column(want, names),
        fix,
    )
}

fn number(path: &Path, line: u64, i: usize, name: &str, rec: &csv::StringRecord) -> Result<f64> {
    let cell = rec.get(i).unwrap_or("");
    let loc = Location::at(path, line, i as u64 + 1);
    if cell.is_empty() {
        return Err(Error::cell(
            loc,
            name,
            cell,
            Expected::Number,
            "fill the gap or drop the row; aigd does not guess missing samples",
        ));
    }
    match cell.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(Error::cell(
            loc,
            name,
            cell,
            Expected::FiniteNumber,
            "drop rows with NaN or infinite readings before import",
        )),
        Err(_) => Err(Error::cell(
            loc,
            name,
            cell,
            Expected::Number,
            "write plain decimal numbers with '.' as the decimal point",
        )),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    crate::num::median_in_place(&mut v)
}

/// Whole-file checks: enough rows, absolute time, units and sign convention. The sampling
/// rate is checked against the label window by the labeller, and the magnetometer's health by
/// `sensors::magnetometer`: neither is a property of the file alone.
fn check_whole(s: &Sensors, checks: SensorChecks) -> Result<()> {
    let path = &s.path;
    let loc = || Location::file(path);
    if s.t.len() < 2 {
        return Err(Error::input(
            loc(),
            Problem::TooFew {
                what: "data rows".into(),
                count: s.t.len() as u64,
                needed: 2,
            },
            "",
        ));
    }
    let t0 = s.t[0];
    if t0 < crate::time::PLAUSIBLE_S.start {
        return Err(Error::input(
            loc(),
            Problem::value_noted(
                "the first time",
                t0,
                "which looks relative",
                "Unix seconds (about 1.7e9)",
            ),
            "add the recording's start time in Unix seconds to every time value",
        ));
    }
    if t0 >= crate::time::PLAUSIBLE_S.end {
        return Err(Error::input(
            loc(),
            Problem::value_noted(
                "the first time",
                t0,
                "which looks like milliseconds or nanoseconds",
                "Unix seconds",
            ),
            "divide time by 1e3 (ms) or 1e9 (ns)",
        ));
    }
    let amag = median(s.acc.iter().map(|a| a.norm()).collect());
    if (0.5..2.0).contains(&amag) {
        return Err(Error::input(
            loc(),
            Problem::value_noted(
                "median |a|",
                format!("{amag:.3}"),
                "which looks like g units",
                "m/s² (about 9.81)",
            ),
            "multiply ax, ay, az by 9.80665",
        ));
    }
    if !(7.0..13.0).contains(&amag) {
        return Err(Error::input(
            loc(),
            Problem::value(
                "median |a|",
                format!("{amag:.3} m/s²"),
                "about 9.81 with gravity included",
            ),
            "use the accelerometer with gravity (total acceleration), in m/s²",
        ));
    }
    let mean: Vector3<f64> = s.acc.iter().sum::<Vector3<f64>>() / s.acc.len() as f64;
    let up = mean.iamax();
    if !checks.allow_inverted && up != 0 && mean[up] < 0.0 && mean[up].abs() > 0.7 * amag {
        let axis = ["x", "y", "z"][up];
        return Err(Error::input(
            loc(),
            Problem::value_noted(
                format!("mean a{axis}"),
                format!("{:.2} m/s²", mean[up]),
                format!("so the up axis is -{axis}"),
                "+9.81 on the axis that points up at rest",
            ),
            "this is the iOS sign convention: negate ax, ay, az; if the phone really was upside down or face down, pass --allow-inverted",
        ));
    }
    // Walking turns the phone at well under 1 rad/s most of the time; a median of several
    // "rad/s" is a file in deg/s.
    let gmag = median(s.gyr.iter().map(|g| g.norm()).collect());
    if gmag > 4.0 {
        return Err(Error::input(
            loc(),
            Problem::value_noted(
                "median |gyro|",
                format!("{gmag:.1}"),
                "which looks like deg/s",
                "rad/s",
            ),
            "multiply gx, gy, gz by pi/180 (0.0174533)",
        ));
    }
    Ok(())
}

/// Canonical `sensors.csv` text of `s`, with `mx,my,mz` and `steps` columns when it has them.
pub fn sensors_csv_of(s: &Sensors) -> String {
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
    let mut header = SENSOR_COLUMNS.to_vec();
    if with_mag {
        header.extend(MAG_COLUMNS);
    }
    if with_steps {
        header.push(STEPS);
    }
    let mut out = Table::new(&header);
    for (t, a, g, m, steps) in rows {
        out.cell(format_args!("{t:.6}"));
        for v in a.iter().chain(&g) {
            out.cell(format_args!("{v:.6}"));
        }
        if let (true, Some(m)) = (with_mag, m) {
            for v in m {
                out.cell(format_args!("{v:.6}"));
            }
        }
        if let (true, Some(st)) = (with_steps, steps) {
            out.cell(st);
        }
        out.end_row();
    }
    out.into_string()
}
