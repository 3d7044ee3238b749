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
        r.swing_deg < 5.0 && r.up_from_screen_normal_deg < 20.0,
        "{r:?}"
    );
    // Sensor Logger mall walk: held in front, tilted about 30° toward the face.
    let mall = realdata("sensorlogger-ronin-mall");
    let mut e = Export::Dir(mall.clone());
    let m = sensorlogger::import(&mut e, Some(sensorlogger::Signs::Android), &mall).unwrap();
    let r = classify(&m.sensors, &lim);
    println!("Sensor Logger mall: {r:?}");
    assert_eq!(r.placement, Placement::Hand, "{r:?}");
    // The iOS export in tests/data is a phone waved about, not carried: no placement.
    let ios = root().join("tests/data/sensorlogger-ios-uncalibrated");
    let mut e = Export::Dir(ios.clone());
    let m = sensorlogger::import(&mut e, Some(sensorlogger::Signs::Ios), &ios).unwrap();
    let r = classify(&m.sensors, &lim);
    println!("iOS uncalibrated: {r:?}");
    assert_eq!(r.placement, Placement::Unknown, "{r:?}");
    assert!(r.swing_deg > 42.0, "{r:?}");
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
