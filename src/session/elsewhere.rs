//! What a directory given as a session is, when it has no session.json: an app's export, a
//! camera's clips, a work dir or a folder of sessions. Recognised by the names in it (and
//! phyphox's CSV header), so that the error can say which `aigd` command takes it.

use std::path::Path;

/// What a directory holds instead of a session.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found {
    /// What it is ("a Sensor Logger export", "a work dir of 3 sessions").
    pub what: String,
    /// The command to run on it.
    pub fix: String,
    /// A work dir (of one session or several): what `aigd validate` is given by mistake.
    pub work_dir: bool,
}

fn found(what: impl Into<String>, fix: impl Into<String>) -> Option<Found> {
    Some(Found {
        what: what.into(),
        fix: fix.into(),
        work_dir: false,
    })
}

/// What `dir` holds instead of a session, and the command to run on it; None when it is none
/// of those this knows (or cannot be listed).
pub fn what_it_is(dir: &Path) -> Option<Found> {
    let shown = dir.display();
    if dir.is_file() {
        let ext = ext_of(dir);
        return match ext.as_str() {
            "zip" => found(
                "an export archive",
                format!("import it first: aigd import sensorlogger {shown} -o SESSION_DIR --scene NAME --environment indoor|outdoor (or aigd import phyphox), then give SESSION_DIR"),
            ),
            "mp4" => found(
                "a video file",
                format!("a GoPro clip is imported with aigd import gopro {shown} -o SESSION_DIR --scene NAME --environment indoor|outdoor, then give SESSION_DIR"),
            ),
            _ => None,
        };
    }
    let names = names_in(dir)?;
    let has = |n: &str| names.iter().any(|x| x.eq_ignore_ascii_case(n));
    let import = |app: &str| {
        format!("import it first: aigd import {app} {shown} -o SESSION_DIR --scene NAME --environment indoor|outdoor, then give SESSION_DIR")
    };
    if has("Accelerometer.csv") && (has("meta") || phyphox_header(&dir.join("Accelerometer.csv"))) {
        return found("a phyphox export", import("phyphox"));
    }
    let sensor_logger = ["Metadata.csv", "Gyroscope.csv", "TotalAcceleration.csv"];
    if sensor_logger.iter().any(|n| has(n)) {
        return found("a Sensor Logger export", import("sensorlogger"));
    }
    if names.iter().any(|n| is_gopro_chapter(n)) {
        return found(
            "GoPro clips",
            format!("import the recording first: aigd import gopro {shown}/<chapters>.MP4 -o SESSION_DIR --scene NAME --environment indoor|outdoor, then give SESSION_DIR"),
        );
    }
    if has("labels.parquet") || has("ingest.json") {
        return Some(Found {
            work_dir: true,
            ..found(
                "a session's work dir (aigd ingest's output)",
                "give the session directory it was ingested from; to make a dataset, run aigd split on the work dir above it",
            )?
        });
    }
    let subs_with = |file: &str| {
        names
            .iter()
            .filter(|n| dir.join(n).join(file).is_file())
            .count()
    };
    let labelled = subs_with("labels.parquet");
    if labelled > 0 {
        return Some(Found {
            work_dir: true,
            ..found(
                format!("a work dir of {}", count(labelled)),
                format!("aigd split {shown} -o DATASET_DIR makes a dataset of it; aigd ingest and aigd label take session directories"),
            )?
        });
    }
    let sessions = subs_with("session.json");
    if sessions > 0 {
        return found(
            format!("a folder of {}", count(sessions)),
            format!("give the sessions themselves: {shown}/*"),
        );
    }
    None
}

/// "1 session", "3 sessions".
fn count(n: usize) -> String {
    format!("{n} session{}", if n == 1 { "" } else { "s" })
}

/// The lower-cased extension of `p`.
fn ext_of(p: &Path) -> String {
    p.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// The entry names of `dir`, sorted; None when it cannot be listed.
fn names_in(dir: &Path) -> Option<Vec<String>> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    Some(names)
}

/// A GoPro chapter's name: GX, GH, GL or GP, six digits, .MP4.
fn is_gopro_chapter(name: &str) -> bool {
    let b = name.as_bytes();
    b.len() == 12
        && matches!(
            &name[..2].to_ascii_uppercase()[..],
            "GX" | "GH" | "GL" | "GP"
        )
        && b[2..8].iter().all(u8::is_ascii_digit)
        && name[8..].eq_ignore_ascii_case(".mp4")
}

/// Whether the CSV at `path` starts with phyphox's header (`"Time (s)"`).
fn phyphox_header(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 64];
    let n = std::fs::File::open(path)
        .and_then(|mut f| f.read(&mut head))
        .unwrap_or(0);
    String::from_utf8_lossy(&head[..n])
        .trim_start_matches('\u{feff}')
        .trim_start_matches('"')
        .starts_with("Time (s)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_of_folder_is_named() {
        let d = tempfile::tempdir().unwrap();
        let mk = |name: &str, files: &[(&str, &str)]| {
            let p = d.path().join(name);
            std::fs::create_dir_all(&p).unwrap();
            for (f, text) in files {
                let fp = p.join(f);
                std::fs::create_dir_all(fp.parent().unwrap()).unwrap();
                std::fs::write(fp, text).unwrap();
            }
            p
        };
        let what = |p: &Path| what_it_is(p).map(|f| f.what);
        let phy = mk(
            "phy",
            &[("Accelerometer.csv", "\"Time (s)\",\"X (m/s^2)\"\n")],
        );
        assert_eq!(what(&phy).as_deref(), Some("a phyphox export"));
        let sl = mk(
            "sl",
            &[("Accelerometer.csv", "time,seconds_elapsed,z,y,x\n")],
        );
        assert_eq!(what(&sl), None, "an Accelerometer.csv alone says nothing");
        let sl = mk("sl2", &[("Gyroscope.csv", "time,seconds_elapsed,z,y,x\n")]);
        assert_eq!(what(&sl).as_deref(), Some("a Sensor Logger export"));
        let fix = what_it_is(&sl).unwrap().fix;
        assert!(fix.contains("aigd import sensorlogger"), "{fix}");
        let gp = mk("gp", &[("GX010042.MP4", "")]);
        assert_eq!(what(&gp).as_deref(), Some("GoPro clips"));
        let w = mk("w", &[("a/labels.parquet", ""), ("b/labels.parquet", "")]);
        assert_eq!(what(&w).as_deref(), Some("a work dir of 2 sessions"));
        let w = what_it_is(&w).unwrap();
        assert!(w.work_dir && w.fix.contains("aigd split"), "{w:?}");
        assert!(!what_it_is(&sl).unwrap().work_dir);
        let one = mk("w/a", &[]);
        assert!(what(&one).unwrap().starts_with("a session's work dir"));
        let f = mk("f", &[("s1/session.json", "{}")]);
        assert_eq!(what(&f).as_deref(), Some("a folder of 1 session"));
        assert_eq!(what(&mk("empty", &[])), None);
        let zip = d.path().join("export.zip");
        std::fs::write(&zip, "PK").unwrap();
        assert_eq!(what(&zip).as_deref(), Some("an export archive"));
    }
}
