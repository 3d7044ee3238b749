//! Issue 17, bounded resources on hostile input: each is refused (or handled) within the
//! documented memory cap, run under `ulimit -v` with a time limit (docs/reliability.md).

mod common;
use common::*;
use std::path::Path;
use std::process::Command;

/// The address-space cap these run under, KiB: 2 GiB, so a reader that held a 2 GB line, a
/// 6 GB zip or a deep JSON tree whole would fail the test.
const CAP_KIB: u64 = 2 << 20;

fn capped(args: &[&str]) -> (String, Option<i32>) {
    let a: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    let (o, timed_out) = run_capped(&a, 120, CAP_KIB);
    assert!(!timed_out, "{args:?} ran past 120 s");
    (stderr(&o), o.status.code())
}

/// A copy of fixture synth-13 (GPS and directions), without its truth.
fn street(dir: &Path) -> std::path::PathBuf {
    let src = root().join("fixtures/sessions/synth-13");
    let s = dir.join("street");
    std::fs::create_dir_all(&s).unwrap();
    for f in [
        "session.json",
        "sensors.csv",
        "gps.csv",
        "directions.json",
        "clip.mp4",
    ] {
        std::fs::copy(src.join(f), s.join(f)).unwrap();
    }
    s
}

#[test]
fn a_two_gigabyte_sensors_csv_line_is_refused_without_reading_it_whole() {
    let t = tempfile::tempdir().unwrap();
    let s = street(t.path());
    // A header, then 2 GB without a newline: a sparse file, as `truncate -s 2G` makes.
    let f = std::fs::OpenOptions::new()
        .write(true)
        .truncate(true)
        .open(s.join("sensors.csv"))
        .unwrap();
    use std::io::Write as _;
    (&f).write_all(b"time,ax,ay,az,gx,gy,gz\n1.0,").unwrap();
    f.set_len(2 << 30).unwrap();
    let out = t.path().join("out");
    let (err, code) = capped(&["label", s.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("sensors.csv") && err.contains("a line longer than 1048576 bytes"),
        "{err}"
    );
    assert!(!out.join("labels.parquet").exists());
}

#[test]
fn a_directions_json_nested_100000_deep_is_refused() {
    let t = tempfile::tempdir().unwrap();
    let s = street(t.path());
    let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    std::fs::write(s.join("directions.json"), deep).unwrap();
    let out = t.path().join("out");
    let (err, code) = capped(&["label", s.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("directions.json"), "{err}");
    // serde_json's nesting limit (128) refuses it before any recursion can overflow the stack.
    assert!(err.contains("recursion limit"), "{err}");
}

#[test]
fn a_relabel_file_with_a_million_rows_is_handled_within_the_cap() {
    let t = tempfile::tempdir().unwrap();
    let work = t.path().join("work");
    let src = root().join("fixtures/sessions/synth-11");
    ok(&[
        "ingest",
        src.to_str().unwrap(),
        "-o",
        work.to_str().unwrap(),
    ]);
    let before = std::fs::read(work.join("synth-11/labels.parquet")).unwrap();
    let mut text = String::from("session_id,turn_id,t_start,t_end,labels,annotator,note\n");
    for i in 0..1_000_000 {
        text.push_str(&format!("synth-11,synth-11-f{i},,,LEFT|FRONT|RIGHT,ann,\n"));
    }
    let f = t.path().join("million.csv");
    std::fs::write(&f, text).unwrap();
    let (err, code) = capped(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        f.to_str().unwrap(),
    ]);
    // Almost every turn id is unknown: refused, listing problems, and nothing written.
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("million.csv"),
        "{}",
        &err[..err.len().min(2000)]
    );
    assert_eq!(
        std::fs::read(work.join("synth-11/labels.parquet")).unwrap(),
        before
    );
}

#[test]
fn an_mp4_whose_box_sizes_lie_is_refused_or_read_as_the_honest_one() {
    let t = tempfile::tempdir().unwrap();
    // A Sensor Logger-style session video: ingest decodes it. Its moov box claims 4 GB.
    let s = street(t.path());
    let mut clip = std::fs::read(s.join("clip.mp4")).unwrap();
    let moov = clip.windows(4).position(|w| w == b"moov").unwrap() - 4;
    clip[moov..moov + 4].copy_from_slice(&u32::MAX.to_be_bytes());
    std::fs::write(s.join("clip.mp4"), &clip).unwrap();
    let work = t.path().join("work");
    let (err, code) = capped(&["ingest", s.to_str().unwrap(), "-o", work.to_str().unwrap()]);
    // FFmpeg reads the boxes that are there (the moov box is last): handled, every frame
    // decoded, or refused naming the file.
    match code {
        Some(0) => {
            // The same work dir as from the honest file.
            let honest = t.path().join("honest");
            let src = root().join("fixtures/sessions/synth-13");
            ok(&[
                "ingest",
                src.to_str().unwrap(),
                "-o",
                honest.to_str().unwrap(),
            ]);
            for f in ["labels.parquet", "qa.json"] {
                assert_eq!(
                    std::fs::read(work.join("synth-13").join(f)).unwrap(),
                    std::fs::read(honest.join("synth-13").join(f)).unwrap(),
                    "{f}"
                );
            }
        }
        _ => {
            assert_eq!(code, Some(1), "{err}");
            assert!(err.contains("clip.mp4"), "{err}");
        }
    }
    // The GoPro reader: the same lie in a camera file.
    if have_realdata(
        "an_mp4_whose_box_sizes_lie_is_refused_or_read_as_the_honest_one",
        &["gopro-max-walk"],
    ) {
        let mut g = std::fs::read(realdata("gopro-max-walk").join("max-heromode.mp4")).unwrap();
        let at = g.windows(4).rposition(|w| w == b"moov").unwrap() - 4;
        g[at..at + 4].copy_from_slice(&u32::MAX.to_be_bytes());
        let c = t.path().join("GH010001.MP4");
        std::fs::write(&c, &g).unwrap();
        let out = t.path().join("gopro");
        let (err, code) = capped(&[
            "import",
            "gopro",
            c.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--scene",
            "s",
            "--environment",
            "outdoor",
        ]);
        assert_eq!(code, Some(1), "{err}");
        assert!(
            err.contains("GH010001.MP4") && err.contains("truncated"),
            "{err}"
        );
        assert!(!out.exists());
    }
}

#[test]
fn a_zip_whose_entries_overlap_is_refused_by_the_size_cap() {
    let t = tempfile::tempdir().unwrap();
    let zip = t.path().join("overlap.zip");
    let st = Command::new("python3")
        .arg(root().join("tests/tools/make_zip.py"))
        .args(["evil"])
        .arg(&zip)
        .arg("overlap")
        .status()
        .unwrap();
    assert!(st.success());
    assert!(std::fs::metadata(&zip).unwrap().len() < 100_000);
    let out = t.path().join("s");
    let (err, code) = capped(&[
        "import",
        "phyphox",
        zip.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--scene",
        "s",
        "--environment",
        "indoor",
        "--start-time",
        "1700000000",
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("overlap.zip"), "{err}");
    assert!(!out.exists());
    println!("overlapping zip: {err}");
}
