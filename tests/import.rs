//! `aigd import phyphox`: the real hallway walk, units, start times, zips, and zip attacks.

mod common;
use common::*;
use std::path::{Path, PathBuf};

fn hallway() -> PathBuf {
    realdata("phyphox-hallway-loop")
}

fn import(export: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut a = vec![
        "import",
        "phyphox",
        export.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--scene",
        "hallway loop",
        "--environment",
        "indoor",
    ];
    a.extend_from_slice(extra);
    run(&a)
}

fn zip(args: &[&str]) {
    let o = std::process::Command::new("python3")
        .arg(root().join("tests/tools/make_zip.py"))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

/// sensors.csv as rows of numbers.
fn sensors(dir: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(dir.join("sensors.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

#[test]
fn hallway_walk_imports_and_labels_as_the_foundation_expects() {
    needs_realdata!("phyphox-hallway-loop");
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("hallway");
    let o = import(&hallway(), &out, &["--start-time", "1700000000", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["session_id"], "phyphox-hallway-loop");
    assert_eq!(r["start_source"], "flag");
    assert_eq!(r["gaps"], 0);
    let rate = r["rate_hz"].as_f64().unwrap();
    assert!((95.0..105.0).contains(&rate), "{rate} Hz");
    let meta = validate_session_json(&out.join("session.json"));
    assert!(meta.status.success(), "{}", stderr(&meta));
    let rows = sensors(&out);
    assert_eq!(rows.len() as u64, r["rows"].as_u64().unwrap());
    assert!((rows[0][0] - 1_700_000_000.0).abs() < 1.0);
    // Labels: the foundation's figures for this walk (docs/labels.md): four LEFT runs.
    let l = t.path().join("labels");
    ok(&["label", out.to_str().unwrap(), "-o", l.to_str().unwrap()]);
    let (labels, _) = read_labels(&l.join("labels.parquet"));
    let s: String = labels.iter().map(|r| r.letter()).collect();
    assert_eq!(s.len(), 209);
    assert!(!s.contains('R'), "{s}");
    let runs = s.split('F').filter(|r| !r.is_empty()).count();
    assert_eq!(runs, 4, "{s}");
    assert_eq!(s.matches('L').count(), 23, "{s}");
}

#[test]
fn start_time_comes_from_meta_time_csv_else_the_flag_else_a_placeholder() {
    needs_realdata!("phyphox-hallway-loop");
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("s");
    // Neither: a placeholder start, with a warning (tests/real_exports.rs checks the rest).
    let o = import(&hallway(), &out, &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("--start-time UNIX_S"), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["start_source"], "placeholder");
    std::fs::remove_dir_all(&out).unwrap();
    // A zip with meta/time.csv: its START event sets the start, and the flag is not needed.
    let z = t.path().join("walk.zip");
    zip(&[
        "folder",
        z.to_str().unwrap(),
        hallway().to_str().unwrap(),
        "export",
    ]);
    zip(&[
        "add", z.to_str().unwrap(), "export/meta/time.csv",
        "\"event\",\"experiment time\",\"system time\",\"system time text\"\n\"START\",0.000000000E0,1.700000000250E9,\"x\"\n",
    ]);
    let o = import(&z, &out, &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["start_source"], "meta_time_csv");
    assert_eq!(r["session_id"], "walk");
    // The same rows as the folder with the same start from the flag.
    let f = t.path().join("folder");
    assert!(import(&hallway(), &f, &["--start-time", "1700000000.25"])
        .status
        .success());
    assert_eq!(
        std::fs::read(out.join("sensors.csv")).unwrap(),
        std::fs::read(f.join("sensors.csv")).unwrap()
    );
    // The start as RFC 3339 gives the same rows; a time that is none is a usage error.
    let r = t.path().join("rfc3339");
    assert!(
        import(&hallway(), &r, &["--start-time", "2023-11-14T22:13:20.25Z"])
            .status
            .success()
    );
    assert_eq!(
        std::fs::read(r.join("sensors.csv")).unwrap(),
        std::fs::read(f.join("sensors.csv")).unwrap()
    );
    let o = import(
        &hallway(),
        &t.path().join("ms"),
        &["--start-time", "1700000000250"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("looks like milliseconds or nanoseconds"),
        "{}",
        stderr(&o)
    );
    // Never overwritten without --force.
    let o = import(&z, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("already exists"), "{}", stderr(&o));
    assert!(import(&z, &out, &["--force"]).status.success());
}

/// Rewrites the hallway export's first 3000 rows in other units (ms, g, deg/s, nT).
fn other_units(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    let conv = |name: &str, unit: &str, f: f64, head: [&str; 4]| {
        let text = std::fs::read_to_string(hallway().join(name)).unwrap();
        let mut out = format!(
            "\"{}\",\"{}\",\"{}\",\"{}\"\n",
            head[0], head[1], head[2], head[3]
        )
        .replace("UNIT", unit);
        for l in text.lines().skip(1).take(3000) {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            out.push_str(&format!(
                "{:.9E},{:.9E},{:.9E},{:.9E}\n",
                v[0] * 1000.0,
                v[1] * f,
                v[2] * f,
                v[3] * f
            ));
        }
        std::fs::write(dir.join(name), out).unwrap();
    };
    conv(
        "Accelerometer.csv",
        "g",
        1.0 / 9.80665,
        [
            "Time (ms)",
            "Acceleration x (UNIT)",
            "Acceleration y (UNIT)",
            "Acceleration z (UNIT)",
        ],
    );
    conv(
        "Gyroscope.csv",
        "deg/s",
        180.0 / std::f64::consts::PI,
        [
            "Time (ms)",
            "Gyroscope x (UNIT)",
            "Gyroscope y (UNIT)",
            "Gyroscope z (UNIT)",
        ],
    );
    conv(
        "Magnetometer.csv",
        "nT",
        1000.0,
        [
            "Time (ms)",
            "Magnetic field x (UNIT)",
            "Magnetic field y (UNIT)",
            "Magnetic field z (UNIT)",
        ],
    );
}

#[test]
fn units_are_read_from_the_headers() {
    needs_realdata!("phyphox-hallway-loop");
    let t = tempfile::tempdir().unwrap();
    let other = t.path().join("other");
    other_units(&other);
    let si = t.path().join("si");
    std::fs::create_dir_all(&si).unwrap();
    for n in ["Accelerometer.csv", "Gyroscope.csv", "Magnetometer.csv"] {
        let text = std::fs::read_to_string(hallway().join(n)).unwrap();
        let head: Vec<&str> = text.lines().take(3001).collect();
        std::fs::write(si.join(n), head.join("\n") + "\n").unwrap();
    }
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    assert!(import(&other, &a, &["--start-time", "1700000000"])
        .status
        .success());
    assert!(import(&si, &b, &["--start-time", "1700000000"])
        .status
        .success());
    let (ra, rb) = (sensors(&a), sensors(&b));
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(&rb) {
        for (p, q) in x.iter().zip(y) {
            assert!((p - q).abs() < 2e-5 * q.abs().max(1.0), "{x:?} vs {y:?}");
        }
    }
    // An unknown unit is refused, with where it is.
    let acc = other.join("Accelerometer.csv");
    let text = std::fs::read_to_string(&acc)
        .unwrap()
        .replacen("(g)", "(furlong/s^2)", 1);
    std::fs::write(&acc, text).unwrap();
    let o = import(&other, &t.path().join("c"), &["--start-time", "1700000000"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("Accelerometer.csv:1:2: the unit of column")
            && e.contains("is \"furlong/s^2\"")
            && e.contains("m/s^2, m/s², g"),
        "{e}"
    );
    assert!(!t.path().join("c").exists());
}

#[test]
fn a_missing_sensor_is_named() {
    needs_realdata!("phyphox-hallway-loop");
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("partial");
    std::fs::create_dir_all(&d).unwrap();
    for n in ["Accelerometer.csv", "Magnetometer.csv"] {
        std::fs::copy(hallway().join(n), d.join(n)).unwrap();
    }
    let o = import(&d, &t.path().join("s"), &["--start-time", "1700000000"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("Gyroscope.csv: missing"), "{e}");
    assert!(!t.path().join("s").exists());
    // The magnetometer is optional: the hallway walk without it imports and labels, with the
    // gyro heading, to the same four LEFT runs.
    std::fs::remove_file(d.join("Magnetometer.csv")).unwrap();
    std::fs::copy(hallway().join("Gyroscope.csv"), d.join("Gyroscope.csv")).unwrap();
    let o = import(&d, &t.path().join("s"), &["--start-time", "1700000000"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("no Magnetometer.csv"), "{}", stderr(&o));
    let l = t.path().join("l");
    let out = ok(&[
        "label",
        t.path().join("s").to_str().unwrap(),
        "-o",
        l.to_str().unwrap(),
    ]);
    assert!(out.contains("heading gyro (magnetometer absent)"), "{out}");
    let (labels, _) = read_labels(&l.join("labels.parquet"));
    let s: String = labels.iter().map(|r| r.letter()).collect();
    assert_eq!(s.split('F').filter(|r| !r.is_empty()).count(), 4, "{s}");
    assert!(!s.contains('R'), "{s}");
}

#[test]
fn outdoor_location_becomes_gps_csv() {
    needs_realdata!("phyphox-hallway-loop");
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("s");
    let o = run(&[
        "import",
        "phyphox",
        hallway().to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--scene",
        "x",
        "--environment",
        "outdoor",
        "--start-time",
        "1700000000",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let gps = std::fs::read_to_string(out.join("gps.csv")).unwrap();
    assert!(gps.starts_with("time,lat,lon,accuracy_m,altitude_m\n"));
    assert_eq!(
        gps.lines().count() as u64 - 1,
        r["gps_fixes"].as_u64().unwrap()
    );
    assert!(r["gps_fixes"].as_u64().unwrap() > 0);
    let first: Vec<f64> = gps
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(
        (first[1] - 43.565153).abs() < 1e-5 && (first[2] - 1.392584).abs() < 1e-5,
        "{first:?}"
    );
}

#[test]
fn zip_attacks_are_refused_and_nothing_is_written() {
    for (kind, needle, extra) in [
        (
            "dotdot",
            "is a path with `..`, expected a relative path",
            &[][..],
        ),
        (
            "absolute",
            "is an absolute path, expected a relative path",
            &[][..],
        ),
        (
            "symlink",
            "is a symbolic link, expected a regular file",
            &[][..],
        ),
        (
            "many",
            "expected at most 20 (a zip bomb?)",
            &["--max-entries", "20"][..],
        ),
        (
            "bomb",
            "unpacked size is more than 1048576 bytes",
            &["--max-unzipped-mb", "1"][..],
        ),
        // Headers that claim 100 bytes: caught while inflating, or by the zip checks.
        ("liar", "Accelerometer.csv", &["--max-unzipped-mb", "1"][..]),
    ] {
        let t = tempfile::tempdir().unwrap();
        let z = t.path().join("evil.zip");
        zip(&["evil", z.to_str().unwrap(), kind]);
        let out = t.path().join("out").join("session");
        let mut args = vec!["--start-time", "1700000000"];
        args.extend_from_slice(extra);
        let o = import(&z, &out, &args);
        assert_eq!(o.status.code(), Some(1), "{kind}");
        assert!(stderr(&o).contains(needle), "{kind}: {}", stderr(&o));
        let names: Vec<String> = std::fs::read_dir(t.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["evil.zip"], "{kind} wrote something");
        assert!(!Path::new("/tmp/aigd-evil.csv").exists());
    }
}

// ---- Sensor Logger ----

fn sensorlogger(export: &Path, out: &Path, env: &str, extra: &[&str]) -> std::process::Output {
    let mut a = vec![
        "import",
        "sensorlogger",
        export.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--scene",
        "street",
        "--environment",
        env,
    ];
    a.extend_from_slice(extra);
    run(&a)
}

fn make_sl(session: &Path, out: &Path, platform: &str, opts: &[&str]) {
    let o = std::process::Command::new("python3")
        .arg(root().join("tests/tools/make_sensorlogger.py"))
        .args([session.to_str().unwrap(), out.to_str().unwrap(), platform])
        .args(opts)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

fn labels_of(session: &Path, out: &Path) -> String {
    ok(&[
        "label",
        session.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let (rows, _) = read_labels(&out.join("labels.parquet"));
    rows.iter().map(|r| r.letter()).collect()
}

/// An outdoor synthetic walk with video and GPS, the session the exports are made from.
fn street(dir: &Path) -> PathBuf {
    synth(
        dir,
        5,
        &[
            "--duration",
            "90",
            "--video",
            "--environment",
            "outdoor",
            "--scene",
            "street",
        ],
    )
}

#[test]
fn sensor_logger_exports_import_to_the_session_they_were_made_from() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"));
    let want = sensors(&orig);
    let want_labels = labels_of(&orig, &t.path().join("l0"));
    for (name, platform, opts, signs) in [
        (
            "ios",
            "ios",
            &["--standardised", "no", "--camera"][..],
            "ios",
        ),
        ("android", "android", &["--camera"][..], "android"),
        (
            "standardised",
            "ios",
            &["--standardised", "yes", "--camera"][..],
            "android",
        ),
    ] {
        let e = t.path().join(name);
        make_sl(&orig, &e, platform, opts);
        // As a folder and as the app's zip.
        let z = t.path().join(format!("{name}.zip"));
        zip(&["folder", z.to_str().unwrap(), e.to_str().unwrap()]);
        for (k, src) in [("dir", &e), ("zip", &z)] {
            let out = t.path().join(format!("{name}-{k}"));
            let o = sensorlogger(src, &out, "outdoor", &["--json"]);
            assert!(o.status.success(), "{name} {k}: {}", stderr(&o));
            let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
            assert_eq!(r["signs"]["signs"], signs, "{name}");
            assert!(
                r["signs"]["reason"]
                    .as_str()
                    .unwrap()
                    .contains("dip agrees"),
                "{r}"
            );
            assert_eq!(r["steps"], true);
            let got = sensors(&out);
            assert_eq!(got.len(), want.len(), "{name} {k}");
            for (a, b) in got.iter().zip(&want) {
                for (p, q) in a.iter().zip(b) {
                    assert!(
                        (p - q).abs() <= 1e-6 * q.abs().max(1.0),
                        "{name} {k}: {a:?} vs {b:?}"
                    );
                }
            }
            assert!(out.join("gps.csv").is_file());
            let v = validate_session_json(&out.join("session.json"));
            assert!(v.status.success(), "{}", stderr(&v));
            if k == "zip" {
                assert_eq!(
                    labels_of(&out, &t.path().join(format!("l-{name}"))),
                    want_labels,
                    "{name}"
                );
            }
        }
    }
}

#[test]
fn sensor_logger_sensors_on_their_own_clocks_are_merged_at_the_gyro_rate() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"));
    let e = t.path().join("e");
    make_sl(&orig, &e, "android", &["--mag-every", "3"]);
    let out = t.path().join("o");
    let o = sensorlogger(&e, &out, "outdoor", &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let mag = r["sources"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["file"] == "Magnetometer.csv")
        .unwrap();
    let gyr = r["sources"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["file"] == "Gyroscope.csv")
        .unwrap();
    assert!((gyr["rate_hz"].as_f64().unwrap() - 10.0).abs() < 0.1);
    assert!(
        (mag["rate_hz"].as_f64().unwrap() - 10.0 / 3.0).abs() < 0.1,
        "{mag}"
    );
    assert!((r["rate_hz"].as_f64().unwrap() - 10.0).abs() < 0.1);
    let a = labels_of(&orig, &t.path().join("la"));
    let b = labels_of(&out, &t.path().join("lb"));
    let same = a.chars().zip(b.chars()).filter(|(x, y)| x == y).count();
    assert!(
        same * 100 >= a.len() * 97,
        "{same} of {} frames agree",
        a.len()
    );
}

#[test]
fn sensor_logger_camera_video_falls_back_to_the_file_name_with_a_warning() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"));
    let e = t.path().join("e");
    make_sl(&orig, &e, "ios", &["--camera"]);
    let out = t.path().join("o");
    let o = sensorlogger(&e, &out, "outdoor", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let w = stderr(&o);
    assert!(
        w.contains("timed-metadata track") && w.contains("several hundred ms later"),
        "{w}"
    );
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("session.json")).unwrap()).unwrap();
    let o_m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(orig.join("session.json")).unwrap()).unwrap();
    assert!(
        (m["video"]["start_time"].as_f64().unwrap() - o_m["video"]["start_time"].as_f64().unwrap())
            .abs()
            < 1e-3
    );
    assert_eq!(
        std::fs::read(out.join("clip.mp4")).unwrap(),
        std::fs::read(orig.join("clip.mp4")).unwrap()
    );
    assert_same_frames(&orig, &out, t.path());
}

#[test]
fn sensor_logger_signs_that_cannot_be_decided_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"));
    // iOS, Metadata.csv silent on standardisation, and no Location.csv: cannot be decided.
    let e = t.path().join("e");
    make_sl(&orig, &e, "ios", &["--standardised", "absent"]);
    std::fs::remove_file(e.join("Location.csv")).unwrap();
    let out = t.path().join("o");
    let o = sensorlogger(&e, &out, "indoor", &[]);
    assert_eq!(o.status.code(), Some(1));
    let msg = stderr(&o);
    assert!(
        msg.contains("sign convention is unknown") && msg.contains("--signs android"),
        "{msg}"
    );
    assert!(!out.exists());
    // --signs decides, and session.json records it.
    assert!(sensorlogger(&e, &out, "indoor", &["--signs", "ios"])
        .status
        .success());
    assert_eq!(sensors(&out).len(), sensors(&orig).len());
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("session.json")).unwrap()).unwrap();
    assert_eq!(
        meta["import"],
        serde_json::json!({"app": "sensorlogger", "axes": "ios", "axes_source": "flag"})
    );
    // With Location.csv back, the dip decides the same export.
    let f = t.path().join("f");
    make_sl(&orig, &f, "ios", &["--standardised", "absent"]);
    let o = sensorlogger(&f, &t.path().join("o2"), "outdoor", &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["import"]["axes"], "ios");
    assert_eq!(r["import"]["axes_source"], "dip");
    // Without gravity the iOS acceleration cannot be completed.
    std::fs::remove_file(f.join("Gravity.csv")).unwrap();
    let o = sensorlogger(&f, &t.path().join("o3"), "outdoor", &["--signs", "ios"]);
    assert!(
        stderr(&o)
            .contains("Gravity.csv: missing: Accelerometer.csv holds acceleration without gravity"),
        "{}",
        stderr(&o)
    );
}

/// The camera MP4 with Sensor Logger's timed-metadata track, its name 650 ms before the first
/// frame (the app names it at the session start): the track gives the real start.
#[test]
fn sensor_logger_camera_video_is_timed_by_its_metadata_track() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"));
    let e = t.path().join("e");
    make_sl(
        &orig,
        &e,
        "android",
        &["--camera", "--timed-metadata", "650"],
    );
    let mp4 = std::fs::read_dir(e.join("Camera"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    // ExifTool, with the command VIDEO_SYNCHRONIZATION.md gives, reads the fixture's track as
    // the app's: sample time, epoch ns.
    let x = std::process::Command::new("exiftool")
        .args([
            "-q",
            "-q",
            "-ee3",
            "-n",
            "-p",
            "$SampleTime, $Mdtasensor_loggerEpoch_timestamp",
        ])
        .arg(&mp4)
        .output()
        .expect("exiftool runs; ./dev installs libimage-exiftool-perl");
    assert!(x.status.success(), "{}", stderr(&x));
    let o_m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(orig.join("session.json")).unwrap()).unwrap();
    let start = o_m["video"]["start_time"].as_f64().unwrap();
    let first = stdout(&x).lines().next().unwrap().to_string();
    let (st, ns) = first.split_once(", ").unwrap();
    assert_eq!(st.trim().parse::<f64>().unwrap(), 0.0);
    assert_eq!(
        ns.trim().parse::<i64>().unwrap(),
        (start * 1e9).round() as i64,
        "{first}"
    );

    let out = t.path().join("o");
    let o = sensorlogger(&e, &out, "outdoor", &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("timed-metadata"), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["video"]["from_track"], true);
    assert!(r["video"]["track_samples"].as_u64().unwrap() > 100);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("session.json")).unwrap()).unwrap();
    let got = m["video"]["start_time"].as_f64().unwrap();
    assert!((got - start).abs() < 1e-3, "start {got} vs {start}");
    assert!((r["video"]["file_name_time"].as_f64().unwrap() - (start - 0.65)).abs() < 1e-3);
    // The same frames and labels as the session it was made from.
    assert_same_frames(&orig, &out, t.path());
    let la = labels_of(&orig, &t.path().join("la"));
    assert_eq!(labels_of(&out, &t.path().join("lb")), la);
}

/// `--heading os`: the phone's own orientation (Orientation.csv → orientation.csv) as the
/// heading; on a calm walk it labels like the truth.
#[test]
fn heading_os_uses_the_phones_orientation() {
    let t = tempfile::tempdir().unwrap();
    let orig = synth(
        &t.path().join("s"),
        7,
        &["--duration", "120", "--no-hard-iron", "--no-disturbances"],
    );
    for platform in ["android", "ios"] {
        let e = t.path().join(platform);
        make_sl(&orig, &e, platform, &["--orientation"]);
        let out = t.path().join(format!("{platform}-session"));
        let o = sensorlogger(&e, &out, "indoor", &[]);
        assert!(o.status.success(), "{}", stderr(&o));
        let head = std::fs::read_to_string(out.join("orientation.csv")).unwrap();
        assert!(head.starts_with("time,qw,qx,qy,qz,yaw_deg\n"), "{head:.80}");
        let l = t.path().join(format!("{platform}-labels"));
        ok(&[
            "label",
            out.to_str().unwrap(),
            "-o",
            l.to_str().unwrap(),
            "--heading",
            "os",
        ]);
        let (rows, meta) = read_labels(&l.join("labels.parquet"));
        assert_eq!(meta["params"]["heading"], "os");
        let truth = read_truth(&orig.join("truth.csv"));
        let (agree, clear) = clear_agreement(&rows, &truth);
        assert!(
            agree * 100 >= clear * 95,
            "{platform}: {agree} of {clear} clear frames agree"
        );
    }
    // A session without orientation.csv says what is missing.
    let o = run(&[
        "label",
        orig.to_str().unwrap(),
        "-o",
        t.path().join("x").to_str().unwrap(),
        "--heading",
        "os",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o)
            .contains("orientation.csv: missing: --heading os needs the phone's own orientation"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_damaged_sensor_logger_csv_is_named_with_its_line() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"));
    let e = t.path().join("e");
    make_sl(&orig, &e, "android", &[]);
    let g = e.join("Gyroscope.csv");
    let good = std::fs::read(&g).unwrap();
    // Line 5 loses its last field.
    let mut lines: Vec<String> = std::fs::read_to_string(&g)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    let cut = lines[4].rfind(',').unwrap();
    lines[4].truncate(cut);
    std::fs::write(&g, lines.join("\n") + "\n").unwrap();
    let o = sensorlogger(&e, &t.path().join("o"), "outdoor", &[]);
    assert_eq!(o.status.code(), Some(1));
    let msg = stderr(&o);
    assert!(msg.contains("Gyroscope.csv:5"), "{msg}");
    assert!(!t.path().join("o").exists());
    // Without a magnetometer the export imports (tests/real_exports.rs labels it).
    std::fs::write(&g, good).unwrap();
    std::fs::remove_file(e.join("Magnetometer.csv")).unwrap();
    let o = sensorlogger(&e, &t.path().join("o"), "outdoor", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("no Magnetometer.csv"), "{}", stderr(&o));
}

/// Both sessions ingest to the same number of frames.
fn assert_same_frames(a: &Path, b: &Path, tmp: &Path) {
    let frames = |s: &Path, w: &str| -> serde_json::Value {
        let w = tmp.join(w);
        let r: serde_json::Value = serde_json::from_str(&ok(&[
            "ingest",
            s.to_str().unwrap(),
            "-o",
            w.to_str().unwrap(),
            "--json",
        ]))
        .unwrap();
        r["sessions"][0]["frames"].clone()
    };
    let (fa, fb) = (frames(a, "wa"), frames(b, "wb"));
    assert!(fa.as_u64().unwrap() > 0);
    assert_eq!(fa, fb);
}

#[test]
fn a_symlink_loop_in_an_export_folder_is_not_followed() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"));
    let e = t.path().join("e");
    make_sl(&orig, &e, "android", &["--camera"]);
    // Two links back to the folder itself: followed, the walk would list 2^40 paths.
    std::os::unix::fs::symlink(".", e.join("loop")).unwrap();
    std::os::unix::fs::symlink("..", e.join("Camera").join("up")).unwrap();
    let out = t.path().join("o");
    let o = run_within(
        120,
        &[
            "import",
            "sensorlogger",
            e.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--scene",
            "street",
            "--environment",
            "outdoor",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // The export imports as it does without the links: the video found once, in Camera/.
    assert_eq!(
        std::fs::read(out.join("clip.mp4")).unwrap(),
        std::fs::read(orig.join("clip.mp4")).unwrap()
    );
}
