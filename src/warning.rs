//! Warnings as values: what the user should know that did not stop the work, one variant per
//! kind with its values as fields. `Display` is the sentence printed on stderr (and given as
//! `warnings` in `--json`); `Serialize` gives `{"kind": …, fields…}` (`warning_details` in
//! `--json`, schemas/warning.schema.json), so that a pipeline matches a kind, never a sentence.

use serde::{Serialize, Serializer};
use std::fmt;

/// One warning. Times are Unix seconds; durations seconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Warning {
    /// `--heading auto` fell back to the gyroscope: the magnetometer failed its checks.
    MagnetometerUnusable { reasons: Vec<String> },
    /// An indoor session's gps.csv and directions.json are not used.
    IndoorGpsIgnored,
    /// `--trim walk` found no walking (no steps at a gait cadence): every frame is kept, and
    /// `aigd qa` rejects the session.
    NoWalk { recording_s: f64 },
    /// Rows of gps.csv that repeat the previous row exactly, dropped.
    GpsRepeatedRows { rows: usize },
    /// directions.json without gps.csv: no step can be chosen.
    RouteWithoutGps,
    /// A Maps maneuver aigd does not know, mapped to "other".
    UnknownManeuver { maneuver: String },
    /// No GPS fix comes near the route, so intent is null.
    GpsOffRoute { max_distance_m: f64 },
    /// The export has no magnetometer file (`files`, the names looked for): the heading will
    /// come from the gyroscope.
    NoMagnetometer { files: Vec<String> },
    /// GoPro telemetry's MAGN stream with other than 3 values per sample, left out.
    MagnetometerLeftOut { values_per_sample: usize },
    /// `--start-time` replaces the start time from the GPS.
    StartTimeReplaced { flag: f64, gps: f64 },
    /// No GPS fix: the start time is the MP4's creation time, the camera's clock.
    StartFromCreationTime { creation_time: f64 },
    /// Gyroscope samples outside the other streams' span, left out.
    GyroSamplesLeftOut { count: usize },
    /// phyphox without meta/time.csv and without `--start-time`: times start at `placeholder`.
    NoStartTime { placeholder: f64 },
    /// phyphox pauses: each stretch is timed by its own START.
    Pauses { count: usize, paused_s: f64 },
    /// A location file without the columns needed: GPS is not imported. `expected` lists what
    /// is needed, `found` the header (phyphox) or `missing` what is not there (Sensor Logger).
    GpsNotImported {
        file: String,
        expected: Vec<String>,
        found: Vec<String>,
        missing: Vec<String>,
    },
    /// Sensor Logger acceleration in g, converted to m/s².
    AccelerationInG { at_rest: f64 },
    /// Metadata.csv says one sign convention and the magnetic dip reads like the other.
    SignsAgainstDip {
        metadata: String,
        dip: String,
        /// Metadata.csv's reason, as the summary gives it.
        why: String,
    },
    /// A camera video whose name is not `<epoch ms>.mp4`, left out.
    VideoNameNotEpoch { file: String },
    /// A second camera video, left out.
    SecondVideo { file: String },
    /// A camera video without its timed-metadata track: video.start_time is the file name's.
    NoTimedMetadata { file: String, file_name_time: f64 },
    /// A joined GoPro chapter whose video and telemetry start apart.
    ChapterOffset {
        file: String,
        video_s: f64,
        telemetry_s: f64,
    },
    /// `aigd split`: a session without frames.parquet, left out.
    NoFrames { session_id: String },
    /// `aigd split`: a session excluded by its curation verdict.
    Excluded {
        session_id: String,
        verdict: String,
        reasons: Vec<String>,
    },
    /// `aigd split`: a split left empty in an environment with too few groups.
    EmptySplit {
        environment: String,
        split: String,
        groups: usize,
    },
}

impl Warning {
    /// The kind, as `--json` names it.
    pub fn kind(&self) -> String {
        match serde_json::to_value(self) {
            Ok(serde_json::Value::Object(o)) => o
                .get("kind")
                .and_then(|k| k.as_str())
                .unwrap_or_default()
                .to_string(),
            _ => String::new(),
        }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Exhaustive here, so that a new kind cannot lack a sentence; each group
        // formats its own kinds.
        match self {
            Warning::MagnetometerUnusable { .. }
            | Warning::IndoorGpsIgnored
            | Warning::NoWalk { .. }
            | Warning::GpsRepeatedRows { .. }
            | Warning::RouteWithoutGps
            | Warning::UnknownManeuver { .. }
            | Warning::GpsOffRoute { .. } => self.labelling(f),
            Warning::NoMagnetometer { .. }
            | Warning::MagnetometerLeftOut { .. }
            | Warning::StartTimeReplaced { .. }
            | Warning::StartFromCreationTime { .. }
            | Warning::GyroSamplesLeftOut { .. }
            | Warning::NoStartTime { .. }
            | Warning::Pauses { .. }
            | Warning::AccelerationInG { .. }
            | Warning::SignsAgainstDip { .. } => self.import_clock(f),
            Warning::GpsNotImported { .. }
            | Warning::VideoNameNotEpoch { .. }
            | Warning::SecondVideo { .. }
            | Warning::NoTimedMetadata { .. }
            | Warning::ChapterOffset { .. } => self.import_files(f),
            Warning::NoFrames { .. } | Warning::Excluded { .. } | Warning::EmptySplit { .. } => {
                self.split(f)
            }
        }
    }
}

impl Warning {
    /// The labelling's and intent's warnings.
    fn labelling(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Warning::*;
        match self {
            MagnetometerUnusable { reasons } => write!(
                f,
                "magnetometer unusable: {}; heading from the gyroscope alone (relative, not north-referenced)",
                reasons.join("; ")
            ),
            IndoorGpsIgnored => f.write_str("indoor session: gps.csv and directions.json are ignored"),
            NoWalk { recording_s } => write!(
                f,
                "no walking found in {recording_s:.1} s (no steps at 1.2–2.5 Hz with a plausible amplitude): every frame is kept, and aigd qa rejects the session"
            ),
            GpsRepeatedRows { rows } => write!(
                f,
                "gps.csv: {rows} row(s) repeating the previous row exactly were dropped"
            ),
            RouteWithoutGps => f.write_str("directions.json without gps.csv: no step can be chosen"),
            UnknownManeuver { maneuver } => {
                write!(f, "unknown maneuver {maneuver:?} mapped to \"other\"")
            }
            GpsOffRoute { max_distance_m } => write!(
                f,
                "GPS never comes within {max_distance_m} m of the route: intent left null"
            ),
            _ => unreachable!("{self:?} is formatted by another group"),
        }
    }

    /// The importers' warnings about the sensors and the clock.
    fn import_clock(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Warning::*;
        match self {
            NoMagnetometer { files } => write!(
                f,
                "no {}: aigd label will use the gyro heading (relative, not north-referenced)",
                files.join(" or ")
            ),
            MagnetometerLeftOut { values_per_sample } => write!(
                f,
                "MAGN has {values_per_sample} values per sample, not 3: the magnetometer is left out (the heading comes from the gyroscope)"
            ),
            StartTimeReplaced { flag, gps } => write!(
                f,
                "--start-time {} replaces the GPS time {} (differing by {:.3} s)",
                crate::time::show(*flag),
                crate::time::rfc3339(*gps),
                flag - gps
            ),
            StartFromCreationTime { creation_time } => write!(
                f,
                "no GPS fix: the start time is the MP4 creation time {}, the camera's clock (often local time); pass --start-time for the true one",
                crate::time::rfc3339(*creation_time)
            ),
            GyroSamplesLeftOut { count } => write!(
                f,
                "{count} gyroscope samples outside the accelerometer's or magnetometer's span were left out"
            ),
            NoStartTime { placeholder } => write!(
                f,
                "no meta/time.csv and no --start-time: the recording's absolute start is unknown, so times start at the placeholder {placeholder} (2001-09-09 UTC) and session.json says start_time_known: false; pass --start-time UNIX_S to set it"
            ),
            Pauses { count, paused_s } => write!(
                f,
                "meta/time.csv: {count} pause(s), {paused_s:.1} s in all; each stretch is timed by its own START, and aigd label splits at the gaps"
            ),
            AccelerationInG { at_rest } => write!(
                f,
                "acceleration reads {at_rest:.2} at rest: taken as g and converted to m/s²"
            ),
            SignsAgainstDip { dip, why, .. } => write!(
                f,
                "{why}, but the magnetic dip at the recorded latitude reads like {dip} signs: Metadata.csv is trusted and the magnetometer is suspect (aigd label checks it and falls back to the gyroscope when it is unusable)"
            ),
            _ => unreachable!("{self:?} is formatted by another group"),
        }
    }

    /// The importers' warnings about files left out.
    fn import_files(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Warning::*;
        match self {
            GpsNotImported {
                file,
                expected,
                found,
                missing,
            } => {
                if missing.is_empty() {
                    write!(
                        f,
                        "{file}: expected {} columns, found {found:?}: GPS is not imported (the recording is)",
                        and_list(expected)
                    )
                } else {
                    write!(
                        f,
                        "{file} has no {missing:?} column: GPS is not imported (the recording is)"
                    )
                }
            }
            VideoNameNotEpoch { file } => {
                write!(f, "{file}: the name is not <epoch ms>.mp4; the video is left out")
            }
            SecondVideo { file } => {
                write!(f, "{file}: a second camera video; only the first is imported")
            }
            NoTimedMetadata {
                file,
                file_name_time,
            } => write!(
                f,
                "{file}: no timed-metadata track, so video.start_time is the file name's time {file_name_time:.3} ({}), which Sensor Logger sets at the session start; the video really starts several hundred ms later (about 0.7 s on slow phones): correct video.start_time by hand if you know the offset",
                crate::time::rfc3339(*file_name_time)
            ),
            ChapterOffset {
                file,
                video_s,
                telemetry_s,
            } => write!(
                f,
                "{file}: the joined video starts it at {video_s:.4} s, its telemetry at {telemetry_s:.4} s"
            ),
            _ => unreachable!("{self:?} is formatted by another group"),
        }
    }

    /// `aigd split`'s warnings.
    fn split(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Warning::*;
        match self {
            NoFrames { session_id } => write!(
                f,
                "{session_id}: no frames.parquet (no video); left out of the dataset"
            ),
            Excluded {
                session_id,
                verdict,
                reasons,
            } => write!(
                f,
                "{session_id}: verdict {verdict} ({}); left out of the dataset",
                reasons.join("; ")
            ),
            EmptySplit {
                environment,
                split,
                groups,
            } => write!(
                f,
                "{environment}: {split} has no examples ({groups} groups cannot fill three splits)"
            ),
            _ => unreachable!("{self:?} is formatted by another group"),
        }
    }
}

/// "a, b, c and d".
fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// Serialises warnings as their sentences: the `warnings` that files and `--json` have always
/// held (`#[serde(serialize_with = "crate::warning::as_sentences")]`).
pub fn as_sentences<S: Serializer>(w: &[Warning], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(w.iter().map(|w| w.to_string()))
}

/// Serialises warnings flattened into their parent as two fields: `warnings` (the sentences)
/// and `warning_details` (the values): `#[serde(flatten, serialize_with = "…with_details")]`.
pub fn with_details<S: Serializer>(w: &[Warning], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let sentences: Vec<String> = w.iter().map(|w| w.to_string()).collect();
    let mut m = s.serialize_map(Some(2))?;
    m.serialize_entry("warnings", &sentences)?;
    m.serialize_entry("warning_details", w)?;
    m.end()
}

/// `warnings` (the sentences) and `warning_details` (the values), for a `--json` object.
pub fn json_pair(w: &[Warning]) -> (serde_json::Value, serde_json::Value) {
    (
        w.iter().map(|w| w.to_string()).collect(),
        serde_json::to_value(w).unwrap_or_default(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sentence_is_todays_and_the_fields_are_values() {
        let w = Warning::GpsRepeatedRows { rows: 3 };
        assert_eq!(
            w.to_string(),
            "gps.csv: 3 row(s) repeating the previous row exactly were dropped"
        );
        assert_eq!(
            serde_json::to_value(&w).unwrap(),
            serde_json::json!({"kind": "gps_repeated_rows", "rows": 3})
        );
        assert_eq!(w.kind(), "gps_repeated_rows");
        let g = Warning::GpsNotImported {
            file: "Location.csv".into(),
            expected: vec!["Time".into(), "Latitude".into(), "Longitude".into()],
            found: vec!["Time".into()],
            missing: vec![],
        };
        assert_eq!(
            g.to_string(),
            "Location.csv: expected Time, Latitude and Longitude columns, found [\"Time\"]: GPS is not imported (the recording is)"
        );
        let (texts, details) = json_pair(&[w, g]);
        assert_eq!(texts[1], serde_json::json!(g_text()));
        assert_eq!(details[1]["kind"], "gps_not_imported");
        assert_eq!(details[1]["found"], serde_json::json!(["Time"]));
    }

    fn g_text() -> &'static str {
        "Location.csv: expected Time, Latitude and Longitude columns, found [\"Time\"]: GPS is not imported (the recording is)"
    }

    #[test]
    fn with_details_flattens_both_fields() {
        #[derive(Serialize)]
        struct R {
            id: u8,
            #[serde(flatten, serialize_with = "with_details")]
            warnings: Vec<Warning>,
        }
        let r = R {
            id: 1,
            warnings: vec![Warning::RouteWithoutGps],
        };
        assert_eq!(
            serde_json::to_string(&r).unwrap(),
            r#"{"id":1,"warnings":["directions.json without gps.csv: no step can be chosen"],"warning_details":[{"kind":"route_without_gps"}]}"#
        );
    }

    #[test]
    fn sentences_serialise_as_strings() {
        #[derive(Serialize)]
        struct R {
            #[serde(serialize_with = "as_sentences")]
            warnings: Vec<Warning>,
        }
        let r = R {
            warnings: vec![Warning::IndoorGpsIgnored],
        };
        assert_eq!(
            serde_json::to_string(&r).unwrap(),
            r#"{"warnings":["indoor session: gps.csv and directions.json are ignored"]}"#
        );
    }
}
