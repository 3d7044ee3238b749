//! `aigd import gopro` (issue 13): the real GoPro MAX clip in shared/realdata, its chapters cut
//! with `ffmpeg -c copy` (which keeps the gpmd track), and bad input.

mod common;
use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const CLIP: &str = "gopro-max-walk";

fn clip() -> PathBuf {
    realdata(CLIP).join("max-heromode.mp4")
}

fn import(clips: &[&Path], out: &Path, extra: &[&str]) -> Value {
    let mut a = vec!["import", "gopro"];
    a.extend(clips.iter().map(|p| p.to_str().unwrap()));
    a.extend_from_slice(&[
        "-o",
        out.to_str().unwrap(),
        "--scene",
        "campus",
        "--environment",
        "outdoor",
        "--json",
    ]);
    a.extend_from_slice(extra);
    serde_json::from_str(&ok(&a)).unwrap()
}

/// sensors.csv rows: time and the nine values.
fn sensor_rows(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("sensors.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

fn mean(rows: &[Vec<f64>], col: usize) -> f64 {
    rows.iter().map(|r| r[col]).sum::<f64>() / rows.len() as f64
}

#[test]
fn the_real_gopro_max_clip_imports_labels_and_ingests() {
    needs_realdata!(CLIP);
    let t = tempfile::tempdir().unwrap();
    let s = t.path().join("max");
    let r = import(&[&clip()], &s, &[]);
    assert_eq!(r["camera"], "GoPro Max");
    assert_eq!(r["start_source"], "gpsu");
    assert_eq!(r["axes_from"], "orin");
    assert_eq!(r["import"]["app"], "gopro");
    // An independent reader of the GPMF track: 2082 ACCL samples in input orientation XzY.
    let o = reader("gpmf_streams.py", &[&clip()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let g: Value = serde_json::from_slice(&o.stdout).unwrap();
    let accl = &g["streams"]["ACCL"];
    assert_eq!(accl["orin"], "XzY");
    let (head, rows) = sensor_rows(&s);
    assert_eq!(head, ["time", "ax", "ay", "az", "gx", "gy", "gz"]);
    let n = accl["samples"].as_u64().unwrap() as usize;
    assert!(
        rows.len() <= n && rows.len() + 200 >= n,
        "{} of {n}",
        rows.len()
    );
    assert!((r["rate_hz"].as_f64().unwrap() - 197.8).abs() < 2.0, "{r}");
    // Canonical x = −X, y = Z, z = Y, with the channels X, −Z, Y.
    let m: Vec<f64> = (0..3).map(|j| accl["mean"][j].as_f64().unwrap()).collect();
    let want = [-m[0], -m[1], m[2]];
    for (j, w) in want.iter().enumerate() {
        assert!(
            (mean(&rows, 1 + j) - w).abs() < 0.05,
            "axis {j}: {} vs {w}",
            mean(&rows, 1 + j)
        );
    }
    assert!(mean(&rows, 2) > 9.0, "the camera's up axis is y");
    // The MAX's MAGN has four values per sample: left out, and said so.
    assert_eq!(r["magnetometer"], false);
    assert!(
        r["warnings"].to_string().contains("MAGN has 4 values"),
        "{r}"
    );
    // Times: GPS UTC 2019-11-18 23:45, 10.5 s, no gaps.
    let t0 = rows[0][0];
    assert!((t0 - 1_574_120_715.0).abs() < 3.0, "{t0}");
    assert_eq!(r["gaps"], 0);
    assert!(
        (r["duration_s"].as_f64().unwrap() - 10.4).abs() < 0.2,
        "{r}"
    );
    // GPS: every payload has a 3D fix; accuracy = DOP × 5 m from GPSP 154 (DOP 1.54).
    let gps = std::fs::read_to_string(s.join("gps.csv")).unwrap();
    let fixes = g["streams"]["GPS5"]["samples"].as_u64().unwrap() as usize;
    assert_eq!(r["gps_fixes"].as_u64().unwrap() as usize, fixes);
    assert_eq!(gps.lines().count(), fixes + 1);
    assert!(gps.lines().nth(1).unwrap().contains(",7.70,"), "{gps}");
    // session.json: the lens is the forward axis, the video is the clip, schema-valid.
    let meta: Value =
        serde_json::from_slice(&std::fs::read(s.join("session.json")).unwrap()).unwrap();
    assert_eq!(meta["forward_axis"], "-z");
    assert_eq!(meta["import"]["axes_source"], "orin");
    assert_eq!(
        std::fs::read(s.join("clip.mp4")).unwrap(),
        std::fs::read(clip()).unwrap()
    );
    let v = validate_session_json(&s.join("session.json"));
    assert!(v.status.success(), "{}", stderr(&v));
    // It labels and ingests.
    let lab = t.path().join("labels");
    let l: Value = serde_json::from_str(&ok(&[
        "label",
        s.to_str().unwrap(),
        "-o",
        lab.to_str().unwrap(),
        "--json",
    ]))
    .unwrap();
    assert_eq!(l["report"]["forward_axis"], "-z", "{l}");
    assert_eq!(l["report"]["forward_axis_detected"], false, "{l}");
    let work = t.path().join("work");
    ok(&["ingest", s.to_str().unwrap(), "-o", work.to_str().unwrap()]);
    let (labels, _) = read_labels(&work.join("max-heromode/labels.parquet"));
    assert!(labels.len() >= 14, "{} frames", labels.len());
    let qa: Value =
        serde_json::from_slice(&std::fs::read(work.join("max-heromode/qa.json")).unwrap()).unwrap();
    println!("qa: {qa}");
}

fn sync_of(dir: &Path) -> Value {
    let v: Value = serde_json::from_str(&ok(&["sync", "--json", dir.to_str().unwrap()])).unwrap();
    v["sessions"][0].clone()
}

#[test]
fn the_gopro_sync_estimate_is_zero_or_null_and_follows_a_shift_of_the_sensors() {
    needs_realdata!(CLIP);
    let t = tempfile::tempdir().unwrap();
    let s = t.path().join("max");
    import(&[&clip()], &s, &[]);
    let a = sync_of(&s);
    println!("GoPro MAX sync: {a}");
    // The correlation is signed: the gyroscope's yaw about gravity and the image's pan agree in
    // sign only if the axis mapping kept the gyroscope's handedness.
    assert!(a["peak_correlation"].as_f64().unwrap() > 0.5, "{a}");
    // The same session with every sensors.csv time 0.5 s later.
    let later = t.path().join("later");
    std::fs::create_dir_all(&later).unwrap();
    for f in ["session.json", "clip.mp4", "gps.csv"] {
        std::fs::copy(s.join(f), later.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(s.join("sensors.csv")).unwrap();
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        if i == 0 {
            out.push_str(line);
        } else {
            let (time, rest) = line.split_once(',').unwrap();
            let t: f64 = time.parse().unwrap();
            out.push_str(&format!("{:.6},{rest}", t + 0.5));
        }
        out.push('\n');
    }
    std::fs::write(later.join("sensors.csv"), out).unwrap();
    let b = sync_of(&later);
    println!("sensors +0.5 s: {b}");
    match (a["offset_s"].as_f64(), b["offset_s"].as_f64()) {
        (Some(x), Some(y)) => {
            assert!(x.abs() <= 0.1, "{a}");
            assert!((y - x - 0.5).abs() <= 0.07, "{a} then {b}");
        }
        (None, None) => {
            assert!(a["reason"].as_str().is_some_and(|r| !r.is_empty()), "{a}");
            assert!(b["reason"].as_str().is_some_and(|r| !r.is_empty()), "{b}");
        }
        _ => panic!("one estimate but not the other: {a} / {b}"),
    }
}

/// Cuts `clip` with ffmpeg `-c copy` at `at` seconds into GoPro-named chapters in `dir`,
/// keeping the video and the gpmd track (ffmpeg 5.1 writes it to MP4 as it found it).
fn chapters(dir: &Path, at: &str) -> (PathBuf, PathBuf) {
    std::fs::create_dir_all(dir).unwrap();
    let (a, b) = (dir.join("GH010042.MP4"), dir.join("GH020042.MP4"));
    for (out, range) in [(&a, ["-t", at]), (&b, ["-ss", at])] {
        let mut c = Command::new("ffmpeg");
        c.args(["-v", "error", "-y"]);
        if range[0] == "-ss" {
            c.args(range);
        }
        c.arg("-i").arg(clip());
        if range[0] == "-t" {
            c.args(range);
        }
        // Data streams: 0 is the timecode track, 1 the gpmd telemetry.
        let st = c
            .args(["-map", "0:v", "-map", "0:d:1", "-c", "copy"])
            .arg(out)
            .status()
            .unwrap();
        assert!(st.success(), "ffmpeg failed for {}", out.display());
    }
    (a, b)
}

#[test]
fn chapters_given_together_become_one_session() {
    needs_realdata!(CLIP);
    let t = tempfile::tempdir().unwrap();
    let (c1, c2) = chapters(&t.path().join("card"), "5.005");
    let whole = t.path().join("whole");
    import(&[&clip()], &whole, &[]);
    let joined = t.path().join("joined");
    // Given out of order: sorted by chapter number.
    let r = import(&[&c2, &c1], &joined, &["--session-id", "walk"]);
    let ch = r["chapters"].as_array().unwrap();
    assert_eq!(ch.len(), 2);
    assert!(ch[0]["path"].as_str().unwrap().ends_with("GH010042.MP4"));
    let off = ch[1]["offset_s"].as_f64().unwrap();
    assert!((off - 5.005).abs() < 0.002, "{r}");
    assert_eq!(r["gaps"], 0, "{r}");
    // The joined telemetry matches the whole clip's, sample for sample, at the same times.
    let (_, w) = sensor_rows(&whole);
    let (_, j) = sensor_rows(&joined);
    println!("whole {} rows, joined {} rows", w.len(), j.len());
    assert!(
        j.len() + 400 >= w.len() && j.len() <= w.len() + 5,
        "{} vs {}",
        j.len(),
        w.len()
    );
    let mut matched = 0;
    for row in &j {
        let i = w.partition_point(|x| x[0] < row[0] - 0.0005);
        if let Some(x) = w.get(i).filter(|x| (x[0] - row[0]).abs() <= 0.0005) {
            assert_eq!(&x[1..], &row[1..], "at {}", row[0]);
            matched += 1;
        }
    }
    assert!(
        matched as f64 >= 0.95 * j.len() as f64,
        "{matched} of {}",
        j.len()
    );
    // One video: its frames are the chapters' frames.
    let frames = |p: &Path| -> u64 {
        let o = Command::new("ffprobe")
            .args(["-v", "error", "-count_packets", "-select_streams", "v:0"])
            .args(["-show_entries", "stream=nb_read_packets", "-of", "csv=p=0"])
            .arg(p)
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).trim().parse().unwrap()
    };
    assert_eq!(frames(&joined.join("clip.mp4")), frames(&c1) + frames(&c2));
    let lab = t.path().join("labels");
    ok(&[
        "label",
        joined.to_str().unwrap(),
        "-o",
        lab.to_str().unwrap(),
    ]);
}

/// The entries of `dir` (names), sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn refused(clips: &[&Path], out: &Path) -> String {
    let mut a = vec!["import", "gopro"];
    a.extend(clips.iter().map(|p| p.to_str().unwrap()));
    a.extend_from_slice(&[
        "-o",
        out.to_str().unwrap(),
        "--scene",
        "s",
        "--environment",
        "outdoor",
    ]);
    let o = run(&a);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(!out.exists(), "{} was written", out.display());
    stderr(&o)
}

#[test]
fn bad_gopro_input_is_refused_and_nothing_is_written() {
    needs_realdata!(CLIP);
    let t = tempfile::tempdir().unwrap();
    let out_parent = t.path().join("sessions");
    std::fs::create_dir_all(&out_parent).unwrap();
    let out = out_parent.join("s");
    // A video without telemetry: the chapter's video stream alone.
    let plain = t.path().join("plain.mp4");
    let st = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-i"])
        .arg(clip())
        .args(["-map", "0:v", "-c", "copy"])
        .arg(&plain)
        .status()
        .unwrap();
    assert!(st.success());
    let e = refused(&[&plain], &out);
    assert!(
        e.contains("plain.mp4") && e.contains("no GPMF telemetry track"),
        "{e}"
    );
    // A truncated file: the camera's moov box comes last, so a cut file has none.
    let bytes = std::fs::read(clip()).unwrap();
    let cut = t.path().join("GH010007.MP4");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = refused(&[&cut], &out);
    assert!(e.contains("GH010007.MP4") && e.contains("truncated"), "{e}");
    // A missing chapter, and chapters of two recordings.
    let (c1, c2) = chapters(&t.path().join("card"), "5.005");
    let c3 = t.path().join("card/GH030042.MP4");
    std::fs::copy(&c2, &c3).unwrap();
    let e = refused(&[&c1, &c3], &out);
    assert!(e.contains("chapter 02 is not among the files given"), "{e}");
    let other = t.path().join("card/GH020043.MP4");
    std::fs::copy(&c2, &other).unwrap();
    let e = refused(&[&c1, &other], &out);
    assert!(e.contains("different recordings"), "{e}");
    // Not an MP4 at all.
    let junk = t.path().join("notes.mp4");
    std::fs::write(&junk, "not a video\n").unwrap();
    let e = refused(&[&junk], &out);
    assert!(e.contains("notes.mp4"), "{e}");
    // Nothing left behind beside the output.
    assert!(
        entries(&out_parent).is_empty(),
        "{:?}",
        entries(&out_parent)
    );
    // An existing output needs --force.
    std::fs::create_dir_all(&out).unwrap();
    let o = run(&[
        "import",
        "gopro",
        clip().to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--scene",
        "s",
        "--environment",
        "indoor",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
}

#[test]
fn indoors_the_gps_is_left_out() {
    needs_realdata!(CLIP);
    let t = tempfile::tempdir().unwrap();
    let s = t.path().join("in");
    let o = run(&[
        "import",
        "gopro",
        clip().to_str().unwrap(),
        "-o",
        s.to_str().unwrap(),
        "--scene",
        "mall",
        "--environment",
        "indoor",
        "--start-time",
        "1574120700",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!s.join("gps.csv").exists());
    assert!(
        stderr(&o).contains(
            "--start-time 1574120700 (2019-11-18T23:45:00.000Z) replaces the GPS time 2019-11-"
        ),
        "{}",
        stderr(&o)
    );
    let m: Value = serde_json::from_slice(&std::fs::read(s.join("session.json")).unwrap()).unwrap();
    assert_eq!(m["video"]["start_time"], 1574120700.0);
}
