//! The video–sensor sync estimate (issue 13): `aigd sync` on synthetic panning videos whose
//! session.json says a wrong start, `--apply`, and what ingest and the verdict make of it.

mod common;
use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A 40 s synthetic walk at 50 Hz with a panning video (the picture moves with the camera's
/// heading, sway included), whose video really starts 0.3 s after the sensors.
fn panning(dir: &Path, seed: u64, duration: &str) -> PathBuf {
    synth(
        dir,
        seed,
        &[
            "--duration",
            duration,
            "--rate",
            "50",
            "--video",
            "--video-pan",
            "--video-offset",
            "0.3",
        ],
    )
}

/// A copy of session `src` named `id` whose session.json puts the video start `err` seconds
/// late (the sensors and video files are shared by hard links).
fn misstated(src: &Path, dir: &Path, id: &str, err: f64) -> PathBuf {
    let out = dir.join(id);
    std::fs::create_dir_all(&out).unwrap();
    for f in ["sensors.csv", "clip.mp4", "truth.csv"] {
        std::fs::hard_link(src.join(f), out.join(f)).unwrap();
    }
    let mut m: Value =
        serde_json::from_slice(&std::fs::read(src.join("session.json")).unwrap()).unwrap();
    m["session_id"] = id.into();
    m["video"]["start_time"] = (m["video"]["start_time"].as_f64().unwrap() + err).into();
    std::fs::write(out.join("session.json"), m.to_string()).unwrap();
    out
}

fn sync_json(dirs: &[&Path], extra: &[&str]) -> Vec<Value> {
    let mut a = vec!["sync", "--json"];
    a.extend(dirs.iter().map(|d| d.to_str().unwrap()));
    a.extend_from_slice(extra);
    let v: Value = serde_json::from_str(&ok(&a)).unwrap();
    v["sessions"].as_array().unwrap().clone()
}

#[test]
fn aigd_sync_recovers_offsets_from_minus_one_and_a_half_to_one_and_a_half_seconds() {
    let t = tempfile::tempdir().unwrap();
    let src = panning(&t.path().join("src"), 120, "40");
    let errs = [-1.5, -1.0, -0.5, -0.25, 0.0, 0.1, 0.25, 0.5, 1.0, 1.5];
    let dirs: Vec<PathBuf> = errs
        .iter()
        .enumerate()
        .map(|(i, e)| misstated(&src, t.path(), &format!("err-{i}"), *e))
        .collect();
    let refs: Vec<&Path> = dirs.iter().map(|d| d.as_path()).collect();
    let got = sync_json(&refs, &[]);
    println!("| true offset (s) | estimate (s) | confidence | peak correlation | turns |");
    for (e, s) in errs.iter().zip(&got) {
        let off = s["offset_s"]
            .as_f64()
            .unwrap_or_else(|| panic!("no estimate: {s}"));
        println!(
            "| {:+.2} | {:+.4} | {:.2} | {:.3} | {} |",
            -e, off, s["confidence"], s["peak_correlation"], s["turns_used"]
        );
        // The correction undoes the error, within one 30 fps frame.
        assert!((off + e).abs() <= 1.0 / 30.0, "{e}: {s}");
        assert!(s["turns_used"].as_u64().unwrap() >= 2, "{s}");
        assert!(s["confidence"].as_f64().unwrap() > 0.1, "{s}");
        assert!(s["reason"].is_null(), "{s}");
    }
    // The field of view does not move the estimate; the fitted one comes out near the truth.
    let wide = sync_json(&[&dirs[2]], &["--fov", "120"]);
    assert!(
        (wide[0]["offset_s"].as_f64().unwrap() - got[2]["offset_s"].as_f64().unwrap()).abs() < 1e-9
    );
    let fov = got[4]["fov_deg_estimate"].as_f64().unwrap();
    assert!((fov - 65.0).abs() < 5.0, "{fov}");
    // Lags beyond --max-lag are not searched: a 1.5 s error with ±1 s finds no true peak.
    let short = sync_json(&[&dirs[0]], &["--max-lag", "1"]);
    let o = short[0]["offset_s"].as_f64();
    assert!(o.is_none_or(|o| (o - 1.5).abs() > 0.1), "{}", short[0]);
}

#[test]
fn a_straight_walk_gets_no_offset_and_a_reason() {
    let t = tempfile::tempdir().unwrap();
    // 8 s: too short for the synthetic walker to turn (turns start after 4–8 s and need 3 s).
    let s = panning(&t.path().join("src"), 121, "8");
    let truth = std::fs::read_to_string(s.join("truth.csv")).unwrap();
    assert!(
        !truth.contains("LEFT") && !truth.contains("RIGHT"),
        "it turns"
    );
    let got = sync_json(&[&s], &[]);
    assert!(got[0]["offset_s"].is_null(), "{}", got[0]);
    assert!(
        got[0]["reason"]
            .as_str()
            .unwrap()
            .contains("turn(s) inside the video"),
        "{}",
        got[0]
    );
    // Without video there is nothing to sync: exit 1, naming the file.
    let no_video = synth(&t.path().join("nv"), 122, &["--duration", "20"]);
    let o = run(&["sync", no_video.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("has no video"), "{}", stderr(&o));
}

/// Turn letters per frame of a labels.parquet.
fn letters(path: &Path) -> Vec<(u32, f64, char)> {
    read_labels(path)
        .0
        .iter()
        .map(|r| (r.frame_index, r.t, r.letter()))
        .collect()
}

fn agreement(a: &[(u32, f64, char)], b: &[(u32, f64, char)]) -> f64 {
    let same = a
        .iter()
        .filter(|x| b.iter().any(|y| y.0 == x.0 && y.2 == x.2))
        .count();
    same as f64 / a.len() as f64
}

#[test]
fn apply_corrects_the_start_once_and_ingest_then_labels_the_true_frames() {
    let t = tempfile::tempdir().unwrap();
    let src = panning(&t.path().join("src"), 123, "40");
    let wrong = misstated(&src, t.path(), "wrong", 0.7);
    let fixed = misstated(&src, t.path(), "fixed", 0.7);
    let work = t.path().join("work");
    let w = work.to_str().unwrap();
    // Ingest records the estimate outside params, and the verdict asks for a look.
    ok(&[
        "ingest",
        src.to_str().unwrap(),
        wrong.to_str().unwrap(),
        "-o",
        w,
    ]);
    let rec: Value =
        serde_json::from_slice(&std::fs::read(work.join("wrong/ingest.json")).unwrap()).unwrap();
    let est = rec["sync"]["offset_s"].as_f64().unwrap();
    assert!((est + 0.7).abs() <= 1.0 / 30.0, "{}", rec["sync"]);
    assert!(rec["params"].get("sync").is_none());
    let qa: Value =
        serde_json::from_slice(&std::fs::read(work.join("wrong/qa.json")).unwrap()).unwrap();
    assert_eq!(qa["video_offset_s"].as_f64(), Some(est));
    assert_eq!(qa["verdict"], "review", "{qa}");
    assert!(
        qa["reasons"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r.as_str().unwrap().contains("off the sensors")),
        "{qa}"
    );
    let good: Value =
        serde_json::from_slice(&std::fs::read(work.join("synth-123/qa.json")).unwrap()).unwrap();
    assert_eq!(good["verdict"], "good", "{good}");
    assert!(good["video_offset_s"].as_f64().unwrap().abs() <= 1.0 / 30.0);

    // --apply writes the corrected start and keeps the old one with the estimate.
    let before = std::fs::read(fixed.join("session.json")).unwrap();
    let o = run(&["sync", fixed.to_str().unwrap(), "--apply"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("under video.sync"), "{}", stderr(&o));
    let m: Value =
        serde_json::from_slice(&std::fs::read(fixed.join("session.json")).unwrap()).unwrap();
    let old: Value = serde_json::from_slice(&before).unwrap();
    let truth: Value =
        serde_json::from_slice(&std::fs::read(src.join("session.json")).unwrap()).unwrap();
    let start = m["video"]["start_time"].as_f64().unwrap();
    assert!((start - truth["video"]["start_time"].as_f64().unwrap()).abs() <= 1.0 / 30.0);
    assert_eq!(
        m["video"]["sync"]["start_time_before"],
        old["video"]["start_time"]
    );
    assert!((m["video"]["sync"]["offset_s"].as_f64().unwrap() + 0.7).abs() <= 1.0 / 30.0);
    let v = validate_session_json(&fixed.join("session.json"));
    assert!(v.status.success(), "{}", stderr(&v));
    // A second --apply changes nothing.
    let once = std::fs::read(fixed.join("session.json")).unwrap();
    let again = sync_json(&[&fixed], &["--apply"]);
    assert!(again[0]["applied_s"].is_null(), "{}", again[0]);
    assert!(again[0]["offset_s"].as_f64().unwrap().abs() < 1.0 / 120.0);
    assert_eq!(std::fs::read(fixed.join("session.json")).unwrap(), once);

    // The corrected session labels its frames as the truly aligned one does.
    ok(&["ingest", fixed.to_str().unwrap(), "-o", w]);
    let (tru, fix, wro) = (
        letters(&work.join("synth-123/labels.parquet")),
        letters(&work.join("fixed/labels.parquet")),
        letters(&work.join("wrong/labels.parquet")),
    );
    let (a_fix, a_wrong) = (agreement(&fix, &tru), agreement(&wro, &tru));
    println!(
        "labels agreeing with the true alignment: corrected {a_fix:.3}, 0.7 s off {a_wrong:.3}"
    );
    assert!(a_fix >= 0.98, "{a_fix}");
    assert!(a_wrong < a_fix, "{a_wrong} vs {a_fix}");
    for (x, y) in fix.iter().zip(&tru) {
        assert_eq!(x.0, y.0);
        assert!((x.1 - y.1).abs() <= 1.0 / 30.0, "{x:?} {y:?}");
    }
    let q: Value =
        serde_json::from_slice(&std::fs::read(work.join("fixed/qa.json")).unwrap()).unwrap();
    assert_eq!(q["verdict"], "good", "{q}");
}

#[test]
fn a_known_correction_is_given_to_ingest_for_one_session() {
    let t = tempfile::tempdir().unwrap();
    let src = panning(&t.path().join("src"), 124, "30");
    let wrong = misstated(&src, t.path(), "wrong", 0.5);
    let work = t.path().join("work");
    let w = work.to_str().unwrap();
    ok(&["ingest", src.to_str().unwrap(), "-o", w]);
    let o = run(&[
        "ingest",
        wrong.to_str().unwrap(),
        "-o",
        w,
        "--video-start-correction",
        "-0.5",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rec: Value =
        serde_json::from_slice(&std::fs::read(work.join("wrong/ingest.json")).unwrap()).unwrap();
    assert_eq!(rec["video_start_correction_s"], -0.5);
    assert!(rec["params"].get("video_start_correction_s").is_none());
    // The same labels as the truly aligned session, frame for frame.
    let (a, b) = (
        letters(&work.join("synth-124/labels.parquet")),
        letters(&work.join("wrong/labels.parquet")),
    );
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.0, x.2), (y.0, y.2));
        assert!((x.1 - y.1).abs() < 1e-6);
    }
    // The same correction again is up to date; another one is not; two sessions are refused.
    ok(&[
        "ingest",
        wrong.to_str().unwrap(),
        "-o",
        w,
        "--video-start-correction",
        "-0.5",
    ]);
    let o = run(&["ingest", wrong.to_str().unwrap(), "-o", w]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("made with --video-start-correction -0.5, not 0"),
        "{}",
        stderr(&o)
    );
    let o = run(&[
        "ingest",
        src.to_str().unwrap(),
        wrong.to_str().unwrap(),
        "-o",
        t.path().join("w2").to_str().unwrap(),
        "--video-start-correction",
        "0.1",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("give exactly one session"),
        "{}",
        stderr(&o)
    );
    assert!(!t.path().join("w2").exists());
}
