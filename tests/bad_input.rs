//! One test per kind of bad input: exit code 1, a message naming the file, line and column
//! where they apply, the value seen and a fix, and nothing written.

mod common;

use common::*;
use std::path::{Path, PathBuf};

/// A good 20 s session to break; returns its directory and its sensors.csv text.
fn good(dir: &Path) -> (PathBuf, String) {
    let sd = synth(dir, 21, &["--duration", "20"]);
    let text = std::fs::read_to_string(sd.join("sensors.csv")).unwrap();
    (sd, text)
}

/// Runs `aigd label` and asserts failure with exit code 1, every `needles` in stderr, and no
/// output directory.
fn fails(sd: &Path, needles: &[&str]) -> String {
    fails_with(sd, &[], needles)
}

fn fails_with(sd: &Path, extra: &[&str], needles: &[&str]) -> String {
    let out = sd.parent().unwrap().join("out-should-not-exist");
    let mut args = vec!["label", sd.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = run(&args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "expected exit 1: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr lacks {n:?}:\n{err}");
    }
    assert!(err.contains("fix:"), "no fix given:\n{err}");
    assert!(!out.exists(), "output written for bad input");
    err
}

/// Replaces the cell at data row `row` (0-based) and column name `col`.
fn set_cell(text: &str, row: usize, col: &str, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let idx = lines[0].split(',').position(|c| c == col).unwrap();
    let mut f: Vec<String> = lines[row + 1].split(',').map(String::from).collect();
    f[idx] = value.to_string();
    lines[row + 1] = f.join(",");
    lines.join("\n") + "\n"
}

fn map_columns(text: &str, f: impl Fn(&str, f64) -> f64, cols: &[&str]) -> String {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut out = header.join(",") + "\n";
    for l in lines {
        let cells: Vec<String> = l
            .split(',')
            .zip(&header)
            .map(|(c, h)| {
                if cols.contains(h) {
                    format!("{:.6}", f(h, c.parse().unwrap()))
                } else {
                    c.to_string()
                }
            })
            .collect();
        out += &(cells.join(",") + "\n");
    }
    out
}

fn write_csv(sd: &Path, text: &str) {
    std::fs::write(sd.join("sensors.csv"), text).unwrap();
}

#[test]
fn missing_column() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    write_csv(&sd, &t.replacen("gz", "gyro_z", 1));
    fails(&sd, &["sensors.csv:1", "missing column \"gz\"", "gyro_z"]);
}

#[test]
fn misnamed_column_suggests_the_rename() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    write_csv(&sd, &t.replacen(",ax,", ",AX,", 1));
    fails(
        &sd,
        &["missing column \"ax\"", "rename column \"AX\" to \"ax\""],
    );
}

#[test]
fn non_numeric_cell() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    // Data row 2 is file line 4; ay is column 3.
    write_csv(&sd, &set_cell(&t, 2, "ay", "9;81"));
    fails(
        &sd,
        &[
            "sensors.csv:4:3",
            "\"9;81\" in column \"ay\" is not a number",
        ],
    );
}

#[test]
fn nan_and_inf_cells() {
    for bad in ["NaN", "inf", "-Infinity"] {
        let d = tempfile::tempdir().unwrap();
        let (sd, t) = good(d.path());
        write_csv(&sd, &set_cell(&t, 10, "mx", bad));
        fails(
            &sd,
            &[
                "sensors.csv:12:8",
                &format!("{bad:?} in column \"mx\" is not a finite number"),
            ],
        );
    }
}

#[test]
fn empty_cell() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    write_csv(&sd, &set_cell(&t, 5, "gx", ""));
    fails(&sd, &["sensors.csv:7:5", "empty cell in column \"gx\""]);
}

#[test]
fn ragged_row() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    let mut lines: Vec<&str> = t.lines().collect();
    let short = lines[8].rsplit_once(',').unwrap().0.to_string();
    lines[8] = &short;
    write_csv(&sd, &(lines.join("\n") + "\n"));
    fails(
        &sd,
        &["sensors.csv:9", "the row's field count is 10, expected 11"],
    );
}

#[test]
fn time_going_backwards() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    write_csv(&sd, &set_cell(&t, 30, "time", "1700000001.000000"));
    fails(
        &sd,
        &[
            "sensors.csv:32:1",
            "time 1700000001 does not increase after",
            "on line 31",
        ],
    );
}

#[test]
fn duplicate_timestamp_with_different_values_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    // Data row 20 (file line 22) gets data row 19's time and a different ax.
    let row19_time = t.lines().nth(20).unwrap().split(',').next().unwrap();
    let dup = set_cell(&set_cell(&t, 20, "time", row19_time), 20, "ax", "0.123");
    write_csv(&sd, &dup);
    fails(
        &sd,
        &["sensors.csv:22:1", "repeats line 21 with different values"],
    );
}

#[test]
fn exact_duplicate_rows_are_dropped_and_counted() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    let mut lines: Vec<&str> = t.lines().collect();
    let copy = lines[40];
    lines.insert(41, copy);
    write_csv(&sd, &(lines.join("\n") + "\n"));
    let out = d.path().join("out");
    let s: serde_json::Value = serde_json::from_str(&ok(&[
        "label",
        sd.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]))
    .unwrap();
    assert_eq!(s["report"]["duplicate_rows"], 1);
}

#[test]
fn relative_or_millisecond_time() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    write_csv(&sd, &map_columns(&t, |_, v| v - 1_700_000_000.0, &["time"]));
    fails(
        &sd,
        &["sensors.csv:", "looks relative, expected Unix seconds"],
    );
    write_csv(&sd, &map_columns(&t, |_, v| v * 1000.0, &["time"]));
    fails(&sd, &["looks like milliseconds or nanoseconds"]);
}

#[test]
fn accelerometer_in_g_units() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    write_csv(
        &sd,
        &map_columns(&t, |_, v| v / 9.80665, &["ax", "ay", "az"]),
    );
    fails(
        &sd,
        &[
            "sensors.csv",
            "looks like g units",
            "multiply ax, ay, az by 9.80665",
        ],
    );
}

#[test]
fn accelerometer_with_ios_sign() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    write_csv(&sd, &map_columns(&t, |_, v| -v, &["ax", "ay", "az"]));
    fails(
        &sd,
        &[
            "the up axis is -y",
            "iOS sign convention",
            "--allow-inverted",
        ],
    );
    // An upside-down phone is possible; the flag accepts it.
    let out = d.path().join("out");
    ok(&[
        "label",
        sd.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--allow-inverted",
    ]);
}

#[test]
fn gyroscope_in_degrees_per_second() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    write_csv(
        &sd,
        &map_columns(&t, |_, v| v.to_degrees(), &["gx", "gy", "gz"]),
    );
    fails(
        &sd,
        &["sensors.csv", "looks like deg/s, expected rad/s", "pi/180"],
    );
}

/// A magnetometer in gauss or nT is never a reason to refuse the recording: it is unusable, so
/// `--heading auto` labels with the gyroscope and says why, and an explicit magnetic estimator is
/// refused with the figures.
#[test]
fn magnetometer_out_of_range_falls_back_to_the_gyro() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    for (f, hint) in [(0.01, "gauss"), (1000.0, "nT")] {
        write_csv(&sd, &map_columns(&t, |_, v| v * f, &["mx", "my", "mz"]));
        let out = d.path().join(format!("out-{hint}"));
        let o = run(&["label", sd.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("magnetometer unusable: median |B| is")
                && e.contains("outside the 25–70 µT of Earth's field")
                && e.contains(hint),
            "{e}"
        );
        assert!(
            stdout(&o).contains("heading gyro (magnetometer unusable)"),
            "{}",
            stdout(&o)
        );
        fails_with(
            &sd,
            &["--heading", "compass"],
            &[
                "the magnetometer that --heading compass needs is unusable (",
                hint,
                "--heading gyro",
            ],
        );
    }
}

#[test]
fn recording_shorter_than_two_horizons() {
    let d = tempfile::tempdir().unwrap();
    let (sd, t) = good(d.path());
    let short: String = t.lines().take(16).map(|l| format!("{l}\n")).collect();
    write_csv(&sd, &short);
    fails(
        &sd,
        &[
            "sensors.csv",
            "length is 1.4",
            "expected at least 2·H = 2.00 s",
        ],
    );
    // With a shorter horizon it is long enough.
    let out = d.path().join("out");
    ok(&[
        "label",
        sd.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--horizon",
        "0.5",
    ]);
}

#[test]
fn session_json_that_fails_the_schema() {
    let cases: &[(&str, &[&str])] = &[
        (
            r#"{"format": "aigd-session/2", "session_id": "a", "scene": "s", "environment": "indoor"}"#,
            &["format is \"aigd-session/2\", expected \"aigd-session/1\""],
        ),
        (
            r#"{"format": "aigd-session/1", "session_id": "a", "environment": "indoor"}"#,
            &["missing field `scene`"],
        ),
        (
            r#"{"format": "aigd-session/1", "session_id": "a", "scene": "s", "environment": "inside"}"#,
            &[
                "session.json:1:",
                "unknown variant `inside`, expected `indoor` or `outdoor`",
            ],
        ),
        (
            r#"{"format": "aigd-session/1", "session_id": "a", "scene": "s", "environment": "indoor", "forward_axsi": "-z"}"#,
            &["unknown field `forward_axsi`"],
        ),
        (
            r#"{"format": "aigd-session/1", "session_id": "a", "scene": "s", "environment": "indoor", "forward_axis": "z"}"#,
            &["axis \"z\" is not one of +x, -x, +y, -y, +z, -z"],
        ),
        (
            r#"{"format": "aigd-session/1", "session_id": "a/../b", "scene": "s", "environment": "indoor"}"#,
            &["session_id is \"a/../b\""],
        ),
        (
            r#"{"format": "aigd-session/1", "session_id": "a", "scene": "s", "environment": "indoor", "video": {"path": "none.mp4", "start_time": 1700000000}}"#,
            &["none.mp4, which does not exist"],
        ),
        (
            r#"{"format": "aigd-session/1", "session_id": "a", "scene": "s", "environment": "indoor", "video": {"path": "sensors.csv", "start_time": 1700000000000}}"#,
            &["video.start_time is 1700000000000, expected Unix seconds"],
        ),
        (
            "{\"format\": \"aigd-session/1\",\n \"session_id\": \"a\" \"scene\": 1}",
            &["session.json:2:"],
        ),
        (
            r#"{"format": "aigd-session/1", "session_id": "a", "scene": "s", "environment": "indoor", "forward_axis": "+y"}"#,
            &["forward_axis is +y, within", "of vertical"],
        ),
    ];
    for (json, needles) in cases {
        let d = tempfile::tempdir().unwrap();
        let (sd, _) = good(d.path());
        std::fs::write(sd.join("session.json"), json).unwrap();
        let mut n = vec!["session.json"];
        n.extend_from_slice(needles);
        fails(&sd, &n);
        // The JSON Schema rejects it too, except for what only the data can tell.
        let schema_sees_it = !json.contains("none.mp4") && !json.contains("\"+y\"");
        let o = validate_session_json(&sd.join("session.json"));
        assert_eq!(
            !o.status.success(),
            schema_sees_it,
            "schema verdict on {json}: {}",
            stderr(&o)
        );
    }
}

#[test]
fn missing_session_dir_or_sensors() {
    let d = tempfile::tempdir().unwrap();
    let o = run(&[
        "label",
        d.path().join("nope").to_str().unwrap(),
        "-o",
        d.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nope/session.json"), "{}", stderr(&o));
    let (sd, _) = good(d.path());
    std::fs::remove_file(sd.join("sensors.csv")).unwrap();
    let o = run(&[
        "label",
        sd.to_str().unwrap(),
        "-o",
        d.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("sensors.csv: No such file"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn no_frame_fits_error_names_the_h_and_w_given_not_a_fixed_window() {
    let d = tempfile::tempdir().unwrap();
    let (sd, text) = good(d.path());
    // Stretches of 2.5 s between gaps of 1.5 s: none holds a frame's 3 s of heading.
    let mut lines = text.lines();
    let mut kept = vec![lines.next().unwrap().to_string()];
    let rows: Vec<&str> = lines.collect();
    let t0: f64 = rows[0].split(',').next().unwrap().parse().unwrap();
    for l in rows {
        let t: f64 = l.split(',').next().unwrap().parse().unwrap();
        if (t - t0).rem_euclid(4.0) < 2.5 {
            kept.push(l.to_string());
        }
    }
    std::fs::write(sd.join("sensors.csv"), kept.join("\n") + "\n").unwrap();
    let err = fails_with(
        &sd,
        &["--horizon", "3", "--window", "2"],
        &[
            "session.json",
            "has no frame that can be labelled",
            "from t+0.00 s to t+3.00 s (H = 3 s, W = 2 s)",
        ],
    );
    assert!(!err.contains("1.5 s"), "{err}");
}

/// `aigd ingest --json` gives each failed session's error as values, beside the message: the
/// file, line and column, the kind of problem, what was seen and what was expected, and the
/// fix; every one follows schemas/error.schema.json.
#[test]
fn ingest_json_gives_each_error_as_values_that_follow_their_schema() {
    let d = tempfile::tempdir().unwrap();
    let mk = |name: &str, seed: u64| {
        let sd = synth(&d.path().join(name), seed, &["--duration", "20"]);
        let t = std::fs::read_to_string(sd.join("sensors.csv")).unwrap();
        (sd, t)
    };
    let (backwards, t) = mk("backwards", 31);
    write_csv(&backwards, &set_cell(&t, 30, "time", "1700000001.000000"));
    let (cell, t) = mk("cell", 32);
    write_csv(&cell, &set_cell(&t, 5, "ay", "9;81"));
    let (format, _) = mk("format", 33);
    let meta = format.join("session.json");
    let m = std::fs::read_to_string(&meta).unwrap();
    std::fs::write(&meta, m.replace("aigd-session/1", "aigd-session/2")).unwrap();
    let (column, t) = mk("column", 34);
    write_csv(&column, &t.replacen("gz", "gyro_z", 1));
    let work = d.path().join("work");
    let dirs = [&backwards, &cell, &format, &column];
    let mut args = vec!["ingest", "--json", "-o", work.to_str().unwrap()];
    args.extend(dirs.iter().map(|p| p.to_str().unwrap()));
    let o = run(&args);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["failed"], 4);
    let detail = |k: usize| {
        let s = &v["sessions"][k];
        assert_eq!(s["status"], "error", "{s}");
        // The message is the error as printed, and the fields are what it says.
        assert_eq!(s["detail"]["message"], s["error"], "{s}");
        s["detail"].clone()
    };
    let b = detail(0);
    assert_eq!(b["problem"], "out_of_order", "{b}");
    assert!(
        b["path"]
            .as_str()
            .unwrap()
            .ends_with("synth-31/sensors.csv"),
        "{b}"
    );
    assert_eq!(
        (b["line"].as_u64(), b["column"].as_u64()),
        (Some(32), Some(1)),
        "{b}"
    );
    assert_eq!(b["seen"], "1700000001", "{b}");
    assert_eq!(b["previous_line"], 31, "{b}");
    assert!(
        b["fix"].as_str().unwrap().contains("sort the rows by time"),
        "{b}"
    );
    let c = detail(1);
    assert_eq!(c["problem"], "cell", "{c}");
    assert_eq!(
        (c["line"].as_u64(), c["column"].as_u64()),
        (Some(7), Some(3)),
        "{c}"
    );
    assert_eq!(c["seen"], "9;81", "{c}");
    assert_eq!(c["expected"], "a number", "{c}");
    let f = detail(2);
    assert_eq!(f["problem"], "value", "{f}");
    assert!(f["path"].as_str().unwrap().ends_with("session.json"), "{f}");
    assert_eq!(f["what"], "format", "{f}");
    assert_eq!(f["seen"], "\"aigd-session/2\"", "{f}");
    assert_eq!(f["expected"], "\"aigd-session/1\"", "{f}");
    let m = detail(3);
    assert_eq!(m["problem"], "missing_column", "{m}");
    assert_eq!(m["column_name"], "gz", "{m}");
    assert!(
        m["header"]
            .as_array()
            .unwrap()
            .iter()
            .any(|h| h == "gyro_z"),
        "{m}"
    );
    assert_eq!(
        (m["line"].as_u64(), m["column"].as_u64()),
        (Some(1), None),
        "{m}"
    );
    // Each follows the schema, and the schema can refuse: an unknown field fails it.
    let schema = root().join("schemas/error.schema.json");
    for (k, dt) in [b, c, f, m].iter().enumerate() {
        let p = d.path().join(format!("detail-{k}.json"));
        std::fs::write(&p, dt.to_string()).unwrap();
        let r = reader("validate_json.py", &[&schema, &p]);
        assert!(r.status.success(), "{dt}: {}", stderr(&r));
    }
    let p = d.path().join("detail-bad.json");
    std::fs::write(&p, r#"{"message": "x", "seen_value": 3}"#).unwrap();
    assert!(!reader("validate_json.py", &[&schema, &p]).status.success());
}
