//! Curation figures (issue 12, first part): the placement classifier on the real recordings
//! (the synthetic placements are unit tests in src/quality/placement.rs), and the heading's fit
//! to the GPS course on street walks, including one whose GPS belongs to another walk.

mod common;
use aigd::heading::HeadingMethod;
use aigd::import::archive::Export;
use aigd::import::{phyphox, sensorlogger};
use aigd::intent::gps::{clean, GpsCleaning};
use aigd::pipeline::{label_session, LabelOptions};
use aigd::quality::course::{fit, CourseFit, CourseParams};
use aigd::quality::placement::{classify, Placement, PlacementLimits};
use aigd::session::{read_session, SensorChecks};
use common::*;
use std::path::Path;

#[test]
fn the_real_hand_held_walks_are_classified_hand() {
    needs_realdata!("phyphox-hallway-loop", "sensorlogger-ronin-mall");
    let lim = PlacementLimits::default();
    // phyphox hallway walk: "held in the hand while walking" (its SOURCE.txt), screen up.
    let h = phyphox::read_export(&realdata("phyphox-hallway-loop"), 1.7e9).unwrap();
    let r = classify(&h, &lim);
    println!("phyphox hallway: {r:?}");
    assert_eq!(r.placement, Placement::Hand, "{r:?}");
    assert!(
        r.swing_deg.unwrap() < 5.0 && r.up_from_screen_normal_deg < 20.0,
        "{r:?}"
    );
    // Sensor Logger mall walk: held in front, tilted about 30° toward the face.
    let mall = realdata("sensorlogger-ronin-mall");
    let mut e = Export::dir(&mall);
    let m = sensorlogger::import(&mut e, Some(sensorlogger::Signs::Android), &mall).unwrap();
    let r = classify(&m.sensors, &lim);
    println!("Sensor Logger mall: {r:?}");
    assert_eq!(r.placement, Placement::Hand, "{r:?}");
    // The iOS export in tests/data is a phone waved about, not carried: no placement.
    let ios = root().join("tests/data/sensorlogger-ios-uncalibrated");
    let mut e = Export::dir(&ios);
    let m = sensorlogger::import(&mut e, Some(sensorlogger::Signs::Ios), &ios).unwrap();
    let r = classify(&m.sensors, &lim);
    println!("iOS uncalibrated: {r:?}");
    assert_eq!(r.placement, Placement::Unknown, "{r:?}");
    assert!(r.swing_deg.unwrap() > 42.0, "{r:?}");
}

/// The fit of a session's heading (by `method`) to its GPS course.
fn course_fit(dir: &Path, method: HeadingMethod) -> Option<CourseFit> {
    let s = read_session(dir, SensorChecks::default()).unwrap();
    let o = LabelOptions {
        method,
        ..LabelOptions::default()
    };
    let (l, _) = label_session(&s, &o).unwrap();
    let frames: Vec<(f64, f64)> = l.frames.iter().map(|f| (f.t, f.heading_deg)).collect();
    let fixes = clean(s.gps.as_deref().unwrap(), &GpsCleaning::default()).fixes;
    fit(
        &frames,
        &fixes,
        &CourseParams::default(),
        method == HeadingMethod::Gyro,
    )
}

#[test]
fn a_street_walks_heading_follows_its_gps_course_and_another_walks_does_not() {
    let t = tempfile::tempdir().unwrap();
    let street = [
        "--duration",
        "400",
        "--rate",
        "50",
        "--environment",
        "outdoor",
    ];
    let a = synth(&t.path().join("a"), 61, &street);
    let b = synth(&t.path().join("b"), 62, &street);
    for m in [HeadingMethod::Fused, HeadingMethod::Gyro] {
        let f = course_fit(&a, m).expect("enough straight windows");
        println!("street walk, {m}: {f:?}");
        // 5 m of independent GPS noise per fix at 1 m/s: about 18° expected from the course alone.
        assert!(f.rmse_deg < 25.0 && f.windows >= 5, "{m}: {f:?}");
    }
    // The same sensors with the other walk's GPS.
    std::fs::copy(b.join("gps.csv"), a.join("gps.csv")).unwrap();
    let f = course_fit(&a, HeadingMethod::Fused);
    println!("street walk with another walk's GPS: {f:?}");
    assert!(f.is_none_or(|f| f.rmse_deg > 30.0), "{f:?}");
}

/// A synthetic session under `dir` named `id`.
fn named(dir: &Path, seed: u64, id: &str, extra: &[&str]) -> std::path::PathBuf {
    let s = synth(dir, seed, extra);
    let to = dir.join(id);
    std::fs::rename(&s, &to).unwrap();
    let meta = std::fs::read_to_string(to.join("session.json"))
        .unwrap()
        .replace(&format!("\"synth-{seed}\""), &format!("\"{id}\""));
    std::fs::write(to.join("session.json"), meta).unwrap();
    to
}

#[test]
fn ingest_writes_a_verdict_per_session_and_aigd_qa_reports_them() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("s");
    let walk = ["--duration", "90", "--rate", "50"];
    let mount = |m: &'static str| [&walk[..], &["--mount", m][..]].concat();
    let mut sessions = vec![
        named(&d, 80, "chest", &mount("chest")),
        named(&d, 81, "hand", &mount("hand")),
        named(
            &d,
            82,
            "pocket",
            &[&mount("pocket")[..], &["--video"]].concat(),
        ),
        named(&d, 83, "swing", &mount("swing")),
    ];
    let street = [
        "--duration",
        "400",
        "--rate",
        "50",
        "--environment",
        "outdoor",
    ];
    let own = named(
        &d,
        84,
        "street",
        &[&street[..], &["--video", "--scene", "street"]].concat(),
    );
    let other = named(&d, 85, "other-street", &street);
    // The street walk's sensors and video with the other walk's GPS.
    let wrong = d.join("wrong-gps");
    std::fs::create_dir(&wrong).unwrap();
    for f in ["sensors.csv", "directions.json", "session.json", "clip.mp4"] {
        std::fs::copy(own.join(f), wrong.join(f)).unwrap();
    }
    std::fs::copy(other.join("gps.csv"), wrong.join("gps.csv")).unwrap();
    let meta = std::fs::read_to_string(wrong.join("session.json"))
        .unwrap()
        .replace(
            "\"session_id\": \"street\"",
            "\"session_id\": \"wrong-gps\"",
        )
        .replace(
            "\"scene\": \"street\"",
            "\"scene\": \"street, GPS of another walk\"",
        );
    std::fs::write(wrong.join("session.json"), meta).unwrap();
    // The street walk whose video was given a start 300 s early: a quarter of the walk has video.
    let late = d.join("late-video");
    std::fs::create_dir(&late).unwrap();
    for f in ["sensors.csv", "gps.csv", "directions.json", "clip.mp4"] {
        std::fs::copy(own.join(f), late.join(f)).unwrap();
    }
    let mut m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(own.join("session.json")).unwrap()).unwrap();
    m["session_id"] = "late-video".into();
    m["scene"] = "street, early video".into();
    m["video"]["start_time"] = (m["video"]["start_time"].as_f64().unwrap() - 300.0).into();
    std::fs::write(late.join("session.json"), m.to_string()).unwrap();
    sessions.extend([own, wrong, late]);
    for f in std::fs::read_dir(root().join("fixtures/sessions")).unwrap() {
        sessions.push(f.unwrap().path());
    }
    let work = t.path().join("work");
    let mut a: Vec<&str> = vec!["ingest"];
    a.extend(sessions.iter().map(|p| p.to_str().unwrap()));
    a.extend(["-o", work.to_str().unwrap()]);
    ok(&a);
    let r: serde_json::Value =
        serde_json::from_str(&ok(&["qa", work.to_str().unwrap(), "--json"])).unwrap();
    let all = r["sessions"].as_array().unwrap();
    assert_eq!(all.len(), sessions.len());
    let by_id = |id: &str| {
        all.iter()
            .find(|s| s["session_id"] == id)
            .unwrap_or_else(|| panic!("{id} missing"))
            .clone()
    };
    for s in all {
        let id = s["session_id"].as_str().unwrap();
        let v = reader(
            "validate_json.py",
            &[
                &root().join("schemas/qa.schema.json"),
                &work.join(id).join("qa.json"),
            ],
        );
        assert!(v.status.success(), "{id}: {}", stderr(&v));
        println!(
            "{id}: {} {} ({}) gps {:?} {}",
            s["verdict"],
            s["placement"]["placement"],
            s["placement"]["swing_deg"],
            s["gps_course_rmse_deg"],
            s["reasons"]
        );
    }
    for (id, verdict, placement) in [
        ("chest", "good", "chest"),
        ("hand", "good", "hand"),
        ("pocket", "review", "pocket"),
        ("swing", "review", "swing"),
        ("street", "good", "chest"),
        ("wrong-gps", "reject", "chest"),
        ("late-video", "review", "chest"),
    ] {
        let s = by_id(id);
        assert_eq!(
            (s["verdict"].as_str(), s["placement"]["placement"].as_str()),
            (Some(verdict), Some(placement)),
            "{s}"
        );
    }
    assert!(by_id("wrong-gps")["reasons"][0]
        .as_str()
        .unwrap()
        .contains("GPS course"));
    assert!(by_id("street")["gps_course_rmse_deg"].as_f64().unwrap() < 25.0);
    assert!(by_id("street")["video_coverage"].as_f64().unwrap() > 0.95);
    assert!(by_id("chest")["video_coverage"].is_null());
    let late = by_id("late-video");
    assert!(late["video_coverage"].as_f64().unwrap() < 0.3, "{late}");
    assert!(
        late["reasons"][0]
            .as_str()
            .unwrap()
            .contains("have a video frame"),
        "{late}"
    );
    // The bundled fixtures stay good.
    for k in 11..=15 {
        assert_eq!(by_id(&format!("synth-{k}"))["verdict"], "good");
    }
    // The table: a header and a row per session.
    let table = ok(&["qa", work.to_str().unwrap()]);
    assert_eq!(table.lines().count(), sessions.len() + 1, "{table}");
    assert!(
        table
            .lines()
            .any(|l| l.starts_with("wrong-gps") && l.contains("reject")),
        "{table}"
    );
    html_report_renders_offline(&work, all, t.path());

    // The dataset respects the verdicts: a rejected session is left out by default and listed.
    let ids = |m: &serde_json::Value, k: &str| -> Vec<String> {
        m[k].as_array()
            .unwrap()
            .iter()
            .map(|s| s["session_id"].as_str().unwrap().to_string())
            .collect()
    };
    let ds = t.path().join("ds");
    let m = split(&work, &ds, &[]);
    assert_eq!(m["params"]["exclude_verdict"], "reject");
    assert_eq!(ids(&m, "excluded"), ["wrong-gps"]);
    assert!(m["excluded"][0]["reasons"][0]
        .as_str()
        .unwrap()
        .contains("GPS course"));
    assert!(ids(&m, "sessions").contains(&"pocket".to_string()));
    assert!(!ids(&m, "sessions").contains(&"wrong-gps".to_string()));
    let card = std::fs::read_to_string(ds.join("README.md")).unwrap();
    assert!(card.contains("| wrong-gps | reject |"), "{card}");
    let st: serde_json::Value =
        serde_json::from_str(&ok(&["stats", ds.to_str().unwrap(), "--json"])).unwrap();
    assert_eq!(st["verdicts"]["excluded"], 1, "{st}");
    assert_eq!(st["verdicts"]["review"], 2, "{st}");
    // --exclude-verdict review also leaves out the pocket walk; none keeps everything.
    let m = split(
        &work,
        &t.path().join("ds-review"),
        &["--exclude-verdict", "review"],
    );
    // (swing has no video, but its verdict is listed all the same.)
    assert_eq!(
        ids(&m, "excluded"),
        ["late-video", "pocket", "swing", "wrong-gps"]
    );
    let m = split(
        &work,
        &t.path().join("ds-none"),
        &["--exclude-verdict", "none"],
    );
    assert!(m["excluded"].as_array().unwrap().is_empty());
    assert!(ids(&m, "sessions").contains(&"wrong-gps".to_string()));
    // validate catches a manifest whose exclusions disagree with its rule.
    let mp = ds.join("manifest.json");
    let text = std::fs::read_to_string(&mp).unwrap();
    let bad = text.replacen("\"verdict\": \"reject\"", "\"verdict\": \"good\"", 1);
    assert_ne!(bad, text);
    std::fs::write(&mp, bad).unwrap();
    let o = run(&["validate", ds.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let said = format!("{}{}", stdout(&o), stderr(&o));
    assert!(
        said.contains("wrong-gps is excluded with verdict good, below exclude_verdict reject"),
        "{said}"
    );
    // A work dir without qa.json is refused unless --exclude-verdict none.
    std::fs::remove_file(work.join("chest").join("qa.json")).unwrap();
    let o = run(&[
        "split",
        work.to_str().unwrap(),
        "-o",
        t.path().join("ds2").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("qa.json: missing") && e.contains("--exclude-verdict none"),
        "{e}"
    );
    // …and a rerun of ingest names what is missing.
    let o = run(&[
        "ingest",
        sessions[0].to_str().unwrap(),
        "-o",
        work.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("out of date: qa.json missing"),
        "{}",
        stderr(&o)
    );
}

/// The manifest of `aigd split WORK -o OUT EXTRA…`, asserted to succeed and validate.
fn split(work: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut a = vec!["split", work.to_str().unwrap(), "-o", out.to_str().unwrap()];
    a.extend_from_slice(extra);
    let o = run(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    ok(&["validate", out.to_str().unwrap()]);
    let v = reader(
        "validate_json.py",
        &[
            &root().join("schemas/manifest.schema.json"),
            &out.join("manifest.json"),
        ],
    );
    assert!(v.status.success(), "{}", stderr(&v));
    serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap()
}

/// `aigd qa --html` on the work dir: the page, opened in headless Chromium, shows a row per
/// session in the order and with the verdict and reasons of `aigd qa --json`, every plot loads,
/// and the page asks the network for nothing. An existing report is replaced only with --force.
fn html_report_renders_offline(work: &Path, qa: &[serde_json::Value], tmp: &Path) {
    let html = tmp.join("qa-html");
    ok(&[
        "qa",
        work.to_str().unwrap(),
        "--html",
        html.to_str().unwrap(),
    ]);
    let shot = tmp.join("qa-page.png");
    let o = reader("qa_page.py", &[&html.join("index.html"), &shot]);
    assert!(
        o.status.success(),
        "the browser run failed (./dev installs chromium-driver and selenium): {}",
        stderr(&o)
    );
    let seen: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = seen["rows"].as_array().unwrap();
    assert_eq!(rows.len(), qa.len(), "{seen}");
    for (row, s) in rows.iter().zip(qa) {
        assert_eq!(row["session_id"], s["session_id"], "{row}");
        assert_eq!(row["verdict"], s["verdict"], "{row}");
        assert_eq!(row["reasons"], s["reasons"], "{row}");
        // The reasons column has the width to be read: at least 24em (384 px), and a reason
        // wraps onto a line per several words, never a word per line.
        assert!(row["reasons_px"].as_f64().unwrap() >= 380.0, "{row}");
        for (text, lines) in row["reasons"]
            .as_array()
            .unwrap()
            .iter()
            .zip(row["reason_lines"].as_array().unwrap())
        {
            let words = text.as_str().unwrap().split_whitespace().count() as u64;
            assert!(
                lines.as_u64().unwrap() * 4 <= words.max(4),
                "{text}: {lines} lines"
            );
        }
        assert_eq!(row["img_complete"], true, "{row}");
        assert_eq!(
            (row["img_width"].as_u64(), row["img_height"].as_u64()),
            (Some(480), Some(160)),
            "{row}"
        );
    }
    let count = |v: &str| qa.iter().filter(|s| s["verdict"] == v).count();
    let summary = format!(
        "{} sessions: {} good, {} review, {} reject.",
        qa.len(),
        count("good"),
        count("review"),
        count("reject")
    );
    assert!(
        seen["summary"].as_str().unwrap().starts_with(&summary),
        "{seen}"
    );
    assert_eq!(seen["requests"], serde_json::json!([]), "{seen}");
    assert_eq!(seen["console_errors"], serde_json::json!([]), "{seen}");
    eprintln!("qa report screenshot: {}", shot.display());
    // The outdoor plot differs from an indoor one: it has the red course dots.
    let png = image::open(html.join("street.png")).unwrap().to_rgb8();
    let red = png.pixels().filter(|p| p.0 == [220, 40, 40]).count();
    assert!(red > 50, "{red} course pixels");
    let png = image::open(html.join("chest.png")).unwrap().to_rgb8();
    assert_eq!(png.pixels().filter(|p| p.0 == [220, 40, 40]).count(), 0);
    // Never replaced without --force.
    let before = std::fs::read(html.join("index.html")).unwrap();
    let o = run(&[
        "qa",
        work.to_str().unwrap(),
        "--html",
        html.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(std::fs::read(html.join("index.html")).unwrap(), before);
    ok(&[
        "qa",
        work.to_str().unwrap(),
        "--html",
        html.to_str().unwrap(),
        "--force",
    ]);
    let left: Vec<_> = std::fs::read_dir(tmp)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

/// Ingests `session` into `work` with `extra` flags; the one session's --json report.
fn ingest_one(session: &Path, work: &Path, extra: &[&str]) -> serde_json::Value {
    let mut a = vec![
        "ingest",
        session.to_str().unwrap(),
        "-o",
        work.to_str().unwrap(),
        "--json",
    ];
    a.extend_from_slice(extra);
    let v: serde_json::Value = serde_json::from_str(&ok(&a)).unwrap();
    v["sessions"][0].clone()
}

fn qa_json(work_session: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(work_session.join("qa.json")).unwrap()).unwrap()
}

#[test]
fn thresholds_are_flags_aigd_qa_rejudges_and_writes_only_with_force() {
    let t = tempfile::tempdir().unwrap();
    let fixture = root().join("fixtures/sessions/synth-11");
    let work = t.path().join("work");
    let w = work.join("synth-11");
    let w_s = work.to_str().unwrap();
    assert_eq!(ingest_one(&fixture, &work, &[])["status"], "done");
    let qa = qa_json(&w);
    assert_eq!(qa["verdict"], "good");
    // The documented defaults are the ones recorded.
    assert_eq!(qa["limits"]["turn_share_review"], 0.4);
    assert_eq!(qa["limits"]["placement"]["pocket_max_deg"], 42.0);
    let share = qa["labels"]["turn_frame_share"].as_f64().unwrap();
    assert!(share > 0.1, "{share}");
    let before = std::fs::read(w.join("qa.json")).unwrap();

    // Other thresholds re-judge the stored figures; qa.json is left alone without --force.
    let o = run(&["qa", w_s, "--qa-turn-share-review", "0.1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["sessions"][0]["verdict"], "review", "{r}");
    assert!(r["sessions"][0]["reasons"][0]
        .as_str()
        .unwrap()
        .contains("of frames are turns"));
    assert!(
        stderr(&o).contains("pass --force to write them"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(w.join("qa.json")).unwrap(), before);
    ok(&["qa", w_s, "--qa-turn-share-review", "0.1", "--force"]);
    assert_eq!(qa_json(&w)["verdict"], "review");
    assert_eq!(qa_json(&w)["limits"]["turn_share_review"], 0.1);
    // The split sees the new verdict.
    let o = run(&[
        "split",
        w_s,
        "-o",
        t.path().join("ds").to_str().unwrap(),
        "--exclude-verdict",
        "review",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("synth-11: verdict review (23% of frames are turns"),
        "{}",
        stderr(&o)
    );

    // An ingest rerun with its own thresholds re-judges without rebuilding anything.
    let labels = std::fs::read(w.join("labels.parquet")).unwrap();
    assert_eq!(ingest_one(&fixture, &work, &[])["status"], "rejudged");
    assert_eq!(std::fs::read(w.join("qa.json")).unwrap(), before);
    assert_eq!(ingest_one(&fixture, &work, &[])["status"], "skipped");
    let r = ingest_one(&fixture, &work, &["--qa-turn-share-review", "0.1"]);
    assert_eq!(r["status"], "rejudged");
    assert_eq!(qa_json(&w)["verdict"], "review");
    assert_eq!(std::fs::read(w.join("labels.parquet")).unwrap(), labels);

    // --sessions measures the figures again from the sensors, and finds the same ones.
    let judged = std::fs::read(w.join("qa.json")).unwrap();
    let o = run(&[
        "qa",
        w_s,
        "--sessions",
        fixture.to_str().unwrap(),
        "--qa-turn-share-review",
        "0.1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("differ"), "{}", stderr(&o));
    assert_eq!(std::fs::read(w.join("qa.json")).unwrap(), judged);
    // A session with no work dir, or one changed since its ingest, is refused, and nothing is
    // written.
    let other = root().join("fixtures/sessions/synth-12");
    let o = run(&["qa", w_s, "--sessions", other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("no work dir for session_id \"synth-12\""),
        "{}",
        stderr(&o)
    );
    let copy = t.path().join("copy");
    std::fs::create_dir(&copy).unwrap();
    for f in ["session.json", "sensors.csv"] {
        std::fs::copy(fixture.join(f), copy.join(f)).unwrap();
    }
    let work2 = t.path().join("work2");
    ingest_one(&copy, &work2, &[]);
    std::thread::sleep(std::time::Duration::from_millis(20));
    let text = std::fs::read_to_string(copy.join("sensors.csv")).unwrap();
    std::fs::write(copy.join("sensors.csv"), text).unwrap();
    let q2 = std::fs::read(work2.join("synth-11/qa.json")).unwrap();
    let o = run(&[
        "qa",
        work2.to_str().unwrap(),
        "--sessions",
        copy.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("out of date: its inputs changed"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(work2.join("synth-11/qa.json")).unwrap(), q2);
}

/// A synthetic walk without a hard-iron offset, so that a calibrated OS fusion and the fused
/// heading agree, exported by Sensor Logger with its Orientation.csv, and imported.
fn with_orientation(dir: &Path, id: &str, yaw_error_deg: f64) -> std::path::PathBuf {
    let src = synth(
        &dir.join(format!("src-{id}")),
        90,
        &["--duration", "120", "--rate", "10", "--no-hard-iron"],
    );
    let export = dir.join(format!("export-{id}"));
    let e = reader(
        "../tools/make_sensorlogger.py",
        &[
            &src,
            &export,
            Path::new("android"),
            Path::new("--orientation"),
            Path::new("--orientation-yaw-error"),
            Path::new(&yaw_error_deg.to_string()),
        ],
    );
    assert!(e.status.success(), "{}", stderr(&e));
    let out = dir.join(id);
    ok(&[
        "import",
        "sensorlogger",
        export.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--session-id",
        id,
        "--scene",
        "corridor",
        "--environment",
        "indoor",
    ]);
    out
}

#[test]
fn the_phones_own_orientation_checks_the_fused_heading_on_straight_stretches() {
    let t = tempfile::tempdir().unwrap();
    let work = t.path().join("work");
    let calm = with_orientation(t.path(), "calm", 0.0);
    // An OS fusion whose heading wanders ±60° over 40 s: 42° RMS.
    let misled = with_orientation(t.path(), "misled", 60.0);
    for s in [&calm, &misled] {
        ingest_one(s, &work, &[]);
    }
    let pair = |qa: &serde_json::Value, a: &str, b: &str| -> f64 {
        qa["heading_agreement"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["a"] == a && x["b"] == b)
            .unwrap_or_else(|| panic!("no {a} vs {b} in {qa}"))["rmse_deg"]
            .as_f64()
            .unwrap()
    };
    let c = qa_json(&work.join("calm"));
    println!("calm: {}", c["heading_agreement"]);
    assert_eq!(c["verdict"], "good", "{c}");
    assert!(pair(&c, "fused", "os") < 15.0, "{c}");
    assert!(pair(&c, "fused", "compass") < 15.0, "{c}");
    let m = qa_json(&work.join("misled"));
    println!("misled: {}", m["heading_agreement"]);
    assert!(pair(&m, "fused", "os") > 35.0, "{m}");
    // The fused heading and the compass share the magnetometer: unchanged.
    assert_eq!(pair(&m, "fused", "compass"), pair(&c, "fused", "compass"));
    assert_eq!(m["verdict"], "review", "{m}");
    assert!(
        m["reasons"][0]
            .as_str()
            .unwrap()
            .starts_with("the fused and os headings differ by"),
        "{m}"
    );
}

/// Adds `rad_s` of rotation rate about the mean gravity direction to every gyroscope row of
/// `dir`'s sensors.csv: a gyro bias about the vertical.
fn add_gyro_bias(dir: &Path, rad_s: f64) {
    let path = dir.join("sensors.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (a, g) = (
        [col("ax"), col("ay"), col("az")],
        [col("gx"), col("gy"), col("gz")],
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let mut up = [0.0; 3];
    for r in &rows {
        for k in 0..3 {
            up[k] += r[a[k]].parse::<f64>().unwrap();
        }
    }
    let n = (up[0] * up[0] + up[1] * up[1] + up[2] * up[2]).sqrt();
    let mut out = header.join(",") + "\n";
    for mut r in rows {
        for k in 0..3 {
            let v: f64 = r[g[k]].parse().unwrap();
            r[g[k]] = format!("{:.6}", v + rad_s * up[k] / n);
        }
        out += &(r.join(",") + "\n");
    }
    std::fs::write(&path, out).unwrap();
}

#[test]
fn a_gyro_bias_added_to_the_sensors_moves_the_estimate_by_as_much() {
    let t = tempfile::tempdir().unwrap();
    let src = synth(
        &t.path().join("src"),
        91,
        &["--duration", "120", "--rate", "10", "--no-hard-iron"],
    );
    let biased = t.path().join("biased");
    std::fs::create_dir(&biased).unwrap();
    for f in ["session.json", "sensors.csv"] {
        std::fs::copy(src.join(f), biased.join(f)).unwrap();
    }
    let meta = std::fs::read_to_string(biased.join("session.json"))
        .unwrap()
        .replace("\"synth-91\"", "\"biased\"");
    std::fs::write(biased.join("session.json"), meta).unwrap();
    // 0.06 rad/s counter-clockwise about up: the heading drifts left at 3.44°/s.
    add_gyro_bias(&biased, 0.06);
    let work = t.path().join("work");
    ingest_one(&src, &work, &[]);
    ingest_one(&biased, &work, &[]);
    let (a, b) = (
        qa_json(&work.join("synth-91")),
        qa_json(&work.join("biased")),
    );
    println!("bias: {} then {}", a["gyro_bias"], b["gyro_bias"]);
    assert_eq!(a["gyro_bias"]["method"], "compass", "{a}");
    assert_eq!(b["gyro_bias"]["method"], "compass", "{b}");
    let moved = b["gyro_bias"]["deg_per_s"].as_f64().unwrap()
        - a["gyro_bias"]["deg_per_s"].as_f64().unwrap();
    assert!(
        (moved + 0.06f64.to_degrees()).abs() < 0.1,
        "moved by {moved}"
    );
    // Without the added bias, the estimate is the drift of the gyro heading from the true one.
    let gyro = t.path().join("gyro");
    ok(&[
        "label",
        src.to_str().unwrap(),
        "-o",
        gyro.to_str().unwrap(),
        "--heading",
        "gyro",
    ]);
    let (rows, _) = read_labels(&gyro.join("labels.parquet"));
    let truth = read_truth(&src.join("truth.csv"));
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| {
            let tr = truth.iter().find(|x| x.frame_index == r.frame_index)?;
            Some((r.t, r.heading_deg - tr.heading_deg))
        })
        .collect();
    let mut un = vec![pts[0].1];
    for w in pts.windows(2) {
        let step = (w[1].1 - w[0].1 + 540.0).rem_euclid(360.0) - 180.0;
        un.push(un[un.len() - 1] + step);
    }
    let n = pts.len() as f64;
    let tm = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let um = un.iter().sum::<f64>() / n;
    let slope = pts
        .iter()
        .zip(&un)
        .map(|(p, u)| (p.0 - tm) * (u - um))
        .sum::<f64>()
        / pts.iter().map(|p| (p.0 - tm).powi(2)).sum::<f64>();
    let est = a["gyro_bias"]["deg_per_s"].as_f64().unwrap();
    println!("gyro heading drift from the truth {slope:.3}°/s, estimate {est:.3}°/s");
    assert!((est - slope).abs() < 0.1, "{est} vs {slope}");
    assert_eq!(a["verdict"], "good", "{a}");
    assert_eq!(b["verdict"], "review", "{b}");
    assert!(
        b["reasons"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r.as_str().unwrap().starts_with("the gyro drifts")),
        "{b}"
    );
}
