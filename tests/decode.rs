//! `aigd ingest --decode needed` (the default) against `--decode all`, the reference: the same
//! frames, byte for byte, on the codecs and stream structures phones and cameras write, while
//! sending fewer packets to the decoder. Clips are made with the ffmpeg CLI, small and short.

mod common;

use common::*;
use polars::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const T0: f64 = 1_700_000_000.0;

fn ffmpeg(args: &[&str]) {
    let o = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-y"])
        .args(args)
        .output()
        .expect("ffmpeg is installed by ./dev");
    assert!(o.status.success(), "ffmpeg {args:?}: {}", stderr(&o));
}

/// A moving test picture with a little per-frame noise (so that P and B frames carry real
/// residuals), 320×240, `secs` long at `rate`, encoded with `codec_args`, as `path`.
fn encode(path: &Path, rate: &str, secs: &str, filter: &str, codec_args: &[&str]) {
    let src = format!("testsrc2=size=320x240:rate={rate},noise=alls=6:allf=t{filter}");
    let mut args = vec!["-f", "lavfi", "-i", &src, "-t", secs];
    args.extend_from_slice(codec_args);
    args.push(path.to_str().unwrap());
    ffmpeg(&args);
}

/// A synthetic session of `secs` + 2 s of sensors whose video is `clip` (moved in), starting
/// 0.5 s after the sensors.
fn session_with(dir: &Path, seed: u64, secs: f64, clip: &Path) -> PathBuf {
    let sd = synth(dir, seed, &["--duration", &(secs + 2.0).to_string()]);
    std::fs::rename(clip, sd.join("clip.mp4")).unwrap();
    set_video(&sd, &format!("s{seed}"));
    sd
}

fn set_video(sd: &Path, id: &str) {
    let json = format!(
        r#"{{"format": "aigd-session/1", "session_id": "{id}", "scene": "test hall", "environment": "indoor",
             "video": {{"path": "clip.mp4", "start_time": {}}}}}"#,
        T0 + 0.5
    );
    std::fs::write(sd.join("session.json"), json).unwrap();
}

/// frames.parquet rows: (frame_index, PNG bytes).
fn frames(path: &Path) -> Vec<(u32, Vec<u8>)> {
    let df = ParquetReader::new(std::fs::File::open(path).unwrap())
        .finish()
        .unwrap();
    let fi = df.column("frame_index").unwrap().u32().unwrap().clone();
    let img = df.column("image").unwrap().as_materialized_series().clone();
    let bytes = img.struct_().unwrap().field_by_name("bytes").unwrap();
    let bytes = bytes.binary().unwrap();
    (0..df.height())
        .map(|i| (fi.get(i).unwrap(), bytes.get(i).unwrap().to_vec()))
        .collect()
}

fn record(work: &Path, id: &str) -> Value {
    serde_json::from_slice(&std::fs::read(work.join(id).join("ingest.json")).unwrap()).unwrap()
}

/// Ingests `sd` with `--decode all` and with the default, and checks that labels.parquet and
/// frames.parquet are byte-identical, frame by frame and as files. Returns the default's
/// ingest.json `video.decode` record.
fn same_frames(dir: &Path, sd: &Path, extra: &[&str], min_frames: usize) -> Value {
    let id = sd.file_name().unwrap().to_str().unwrap().to_string();
    let meta: Value =
        serde_json::from_slice(&std::fs::read(sd.join("session.json")).unwrap()).unwrap();
    let id = meta["session_id"].as_str().unwrap_or(&id).to_string();
    let (all, needed) = (dir.join("work-all"), dir.join("work-needed"));
    for (work, mode) in [(&all, "all"), (&needed, "needed")] {
        let mut args = vec![
            "ingest",
            sd.to_str().unwrap(),
            "-o",
            work.to_str().unwrap(),
            "--decode",
            mode,
        ];
        args.extend_from_slice(extra);
        ok(&args);
    }
    let (a, n) = (
        frames(&all.join(&id).join("frames.parquet")),
        frames(&needed.join(&id).join("frames.parquet")),
    );
    assert!(a.len() >= min_frames, "only {} frames", a.len());
    let ka: Vec<u32> = a.iter().map(|f| f.0).collect();
    let kn: Vec<u32> = n.iter().map(|f| f.0).collect();
    assert_eq!(ka, kn, "the same grid frames");
    for ((k, pa), (_, pn)) in a.iter().zip(&n) {
        assert!(
            pa == pn,
            "grid frame {k}: the PNG differs between --decode all and needed"
        );
    }
    for f in ["frames.parquet", "labels.parquet"] {
        let (x, y) = (
            std::fs::read(all.join(&id).join(f)).unwrap(),
            std::fs::read(needed.join(&id).join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs between --decode all and needed");
    }
    let ra = record(&all, &id);
    let rn = record(&needed, &id);
    // The mode is recorded outside params, and params are equal: split accepts both.
    assert_eq!(ra["params"], rn["params"]);
    assert_eq!(ra["video"]["decode"]["mode"], "all");
    assert_eq!(rn["video"]["decode"]["mode"], "needed");
    let (fa, fnd) = (
        ra["video"]["frames_decoded"].as_u64().unwrap(),
        rn["video"]["frames_decoded"].as_u64().unwrap(),
    );
    assert!(fnd <= fa, "needed decoded {fnd} frames, all {fa}");
    for k in [
        "first_pts_s",
        "last_pts_s",
        "grid_without_frame",
        "rotation_cw",
    ] {
        assert_eq!(ra["video"][k], rn["video"][k], "{k}");
    }
    let mut d = rn["video"]["decode"].clone();
    d["frames_decoded"] = rn["video"]["frames_decoded"].clone();
    d["frames_all"] = fa.into();
    println!("{id}: {d}");
    d
}

/// Asserts the default decoded without falling back and sent at most `share` of the packets.
fn assert_skipped(d: &Value, share: f64) {
    assert!(d["fallback"].is_null(), "fell back: {d}");
    let (sent, all) = (
        d["packets_sent"].as_f64().unwrap(),
        d["packets"].as_f64().unwrap(),
    );
    assert!(sent <= share * all, "sent {sent} of {all} packets: {d}");
}

#[test]
fn h264_ip_with_a_one_second_gop() {
    let d = tempfile::tempdir().unwrap();
    let clip = d.path().join("c.mp4");
    encode(
        &clip,
        "30",
        "6",
        "",
        &[
            "-c:v",
            "libx264",
            "-g",
            "30",
            "-bf",
            "0",
            "-sc_threshold",
            "0",
        ],
    );
    let sd = session_with(d.path(), 51, 6.0, &clip);
    let dec = same_frames(d.path(), &sd, &[], 10);
    // Each GOP to its frame at +0.5 s: about 16 of 30 packets.
    assert_skipped(&dec, 0.65);
}

#[test]
fn h264_with_b_frames_and_a_two_second_gop() {
    let d = tempfile::tempdir().unwrap();
    let clip = d.path().join("c.mp4");
    encode(
        &clip,
        "30",
        "6",
        "",
        &["-c:v", "libx264", "-g", "60", "-sc_threshold", "0"],
    );
    let sd = session_with(d.path(), 52, 6.0, &clip);
    let dec = same_frames(d.path(), &sd, &[], 10);
    assert_skipped(&dec, 0.9);
    // And without the sync measurement, the same.
    let d2 = tempfile::tempdir().unwrap();
    let sd2 = d2.path().join("s");
    copy_session(&sd, &sd2);
    same_frames(d2.path(), &sd2, &["--no-sync"], 10);
}

fn copy_session(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

#[test]
fn x264_open_gop() {
    let d = tempfile::tempdir().unwrap();
    let clip = d.path().join("c.mp4");
    encode(
        &clip,
        "30",
        "6",
        "",
        &[
            "-c:v",
            "libx264",
            "-g",
            "30",
            "-sc_threshold",
            "0",
            "-x264-params",
            "open-gop=1",
        ],
    );
    let sd = session_with(d.path(), 53, 6.0, &clip);
    let dec = same_frames(d.path(), &sd, &[], 10);
    // Non-IDR keyframes with leading B frames: decoded from the start (no entry point but the
    // first IDR), non-reference B frames left out.
    assert!(dec["fallback"].is_null(), "{dec}");
    assert!(
        dec["packets_sent"].as_u64() < dec["packets"].as_u64(),
        "{dec}"
    );
}

fn hevc(bits10: bool, seed: u64) {
    let d = tempfile::tempdir().unwrap();
    let clip = d.path().join("c.mp4");
    let pix = if bits10 { "yuv420p10le" } else { "yuv420p" };
    encode(
        &clip,
        "30",
        "6",
        "",
        &[
            "-c:v",
            "libx265",
            "-preset",
            "fast",
            "-pix_fmt",
            pix,
            "-x265-params",
            "keyint=30:min-keyint=30:scenecut=0:bframes=3:log-level=error",
        ],
    );
    let sd = session_with(d.path(), seed, 6.0, &clip);
    let dec = same_frames(d.path(), &sd, &[], 10);
    assert_skipped(&dec, 0.8);
}

#[test]
fn hevc_8_bit_with_b_frames_and_open_gops() {
    hevc(false, 54);
}

#[test]
fn hevc_10_bit_with_b_frames_and_open_gops() {
    hevc(true, 55);
}

#[test]
fn variable_frame_rate_h264_with_b_frames() {
    let d = tempfile::tempdir().unwrap();
    let clip = d.path().join("c.mp4");
    // Every 5th frame dropped and a 0.4 s hole at 2 s, timestamps kept.
    encode(
        &clip,
        "30",
        "6",
        ",select='not(eq(mod(n\\,5)\\,2))*not(between(t\\,1.8\\,2.2))'",
        &[
            "-fps_mode",
            "vfr",
            "-c:v",
            "libx264",
            "-g",
            "30",
            "-sc_threshold",
            "0",
        ],
    );
    let sd = session_with(d.path(), 56, 6.0, &clip);
    let dec = same_frames(d.path(), &sd, &[], 9);
    assert_skipped(&dec, 0.9);
    let rec = record(&d.path().join("work-needed"), "s56");
    assert!(
        rec["video"]["grid_without_frame"].as_u64().unwrap() >= 1,
        "the hole leaves a grid time without a frame: {rec}"
    );
}

#[test]
fn rotated_clip_with_an_edit_list() {
    let d = tempfile::tempdir().unwrap();
    let plain = d.path().join("p.mp4");
    encode(
        &plain,
        "30",
        "7",
        "",
        &["-c:v", "libx264", "-g", "30", "-sc_threshold", "0"],
    );
    // Cutting at 1.3 s without re-encoding starts at the keyframe before and writes an edit
    // list: the packets before 1.3 s are decoded but discarded. The display matrix turns it.
    let clip = d.path().join("c.mp4");
    ffmpeg(&[
        "-ss",
        "1.3",
        "-i",
        plain.to_str().unwrap(),
        "-c",
        "copy",
        "-metadata:s:v:0",
        "rotate=90",
        clip.to_str().unwrap(),
    ]);
    let sd = session_with(d.path(), 57, 6.0, &clip);
    let dec = same_frames(d.path(), &sd, &[], 9);
    assert_skipped(&dec, 0.9);
    let rec = record(&d.path().join("work-needed"), "s57");
    assert_eq!(rec["video"]["rotation_cw"], 270, "{rec}");
    // The discarded packets give no frame, by a full decode either.
    assert!(
        dec["frames_all"].as_u64() < dec["packets"].as_u64(),
        "{dec}"
    );
}

#[test]
fn the_29_97_fps_fixture() {
    let d = tempfile::tempdir().unwrap();
    let sd = d.path().join("synth-14");
    copy_session(&root().join("fixtures/sessions/synth-14"), &sd);
    let dec = same_frames(d.path(), &sd, &[], 20);
    // MPEG-4 Part 2, a keyframe every 30 frames (1.001 s), no B frames: the grid drifts
    // against the GOPs, and some grid times fall at a GOP's end.
    assert_skipped(&dec, 0.75);
}

#[test]
fn the_real_gopro_clip() {
    needs_realdata!("gopro-max-walk");
    let d = tempfile::tempdir().unwrap();
    let sd = synth(d.path(), 58, &["--duration", "13"]);
    let clip = realdata("gopro-max-walk").join("max-heromode.mp4");
    std::os::unix::fs::symlink(&clip, sd.join("clip.mp4")).unwrap();
    set_video(&sd, "gopro");
    let dec = same_frames(d.path(), &sd, &[], 22);
    assert_skipped(&dec, 0.5);
}

#[test]
fn a_file_without_presentation_times_is_decoded_in_full() {
    // AVI stores decoding times only: the packets cannot be planned from, so every frame is
    // decoded (the fallback per file), and says why.
    let d = tempfile::tempdir().unwrap();
    let clip = d.path().join("c.avi");
    encode(
        &clip,
        "30",
        "5",
        "",
        &["-c:v", "libx264", "-g", "30", "-bf", "0"],
    );
    let sd = session_with(d.path(), 59, 5.0, &clip);
    let dec = same_frames(d.path(), &sd, &[], 8);
    let why = dec["fallback"].as_str().unwrap_or_default();
    assert!(why.contains("no presentation time"), "{dec}");
    assert_eq!(dec["packets_sent"], dec["packets"], "{dec}");
}

#[test]
fn another_codec_is_decoded_from_the_start_through_the_last_needed_frame() {
    // Motion JPEG: no entry point but packet 0 is assumed, and the tail is left out.
    let d = tempfile::tempdir().unwrap();
    let clip = d.path().join("c.mov");
    encode(&clip, "30", "5", "", &["-c:v", "mjpeg"]);
    let sd = session_with(d.path(), 60, 3.5, &clip);
    let dec = same_frames(d.path(), &sd, &[], 6);
    assert!(dec["fallback"].is_null(), "{dec}");
    assert!(
        dec["packets_sent"].as_u64() < dec["packets"].as_u64(),
        "{dec}"
    );
}
