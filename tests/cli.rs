//! The `aigd label` and `aigd synth` contract: outputs, summaries, exit codes, --force,
//! determinism, and reading by independent tools.

mod common;

use common::*;
use std::path::Path;

fn label_json(session: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "label",
        session.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    serde_json::from_str(ok(&args).trim()).unwrap()
}

#[test]
fn label_writes_parquet_that_independent_readers_agree_on() {
    let dir = tempfile::tempdir().unwrap();
    let sd = synth(dir.path(), 5, &["--duration", "60"]);
    let out = dir.path().join("out");
    let summary = label_json(&sd, &out, &[]);
    let (rows, meta) = read_labels(&out.join("labels.parquet"));

    assert_eq!(summary["frames"].as_u64().unwrap() as usize, rows.len());
    let count = |c: char| rows.iter().filter(|r| r.letter() == c).count() as u64;
    assert_eq!(summary["left"].as_u64().unwrap(), count('L'));
    assert_eq!(summary["right"].as_u64().unwrap(), count('R'));
    assert_eq!(summary["front"].as_u64().unwrap(), count('F'));
    assert!(count('L') > 0 && count('R') > 0);
    assert_eq!(count('?'), 0, "every automatic label is one-hot");
    // The grid starts at the first sample and is 2 fps.
    let truth = read_truth(&sd.join("truth.csv"));
    for (r, tr) in rows.iter().zip(&truth) {
        assert_eq!(r.frame_index, tr.frame_index);
    }
    for w in rows.windows(2) {
        assert!((w[1].t - w[0].t - 0.5).abs() < 1e-6);
        assert_eq!(w[1].frame_index, w[0].frame_index + 1);
    }
    assert!(rows.iter().all(|r| (0.0..360.0).contains(&r.heading_deg)));
    assert!(rows
        .iter()
        .all(|r| r.delta_deg > -180.0 && r.delta_deg <= 180.0));
    // The file records the tool and every parameter.
    assert_eq!(meta["tool"], aigd::TOOL);
    assert_eq!(meta["session_id"], "synth-5");
    for k in [
        "horizon_s",
        "window_s",
        "threshold_deg",
        "fps",
        "heading",
        "smooth_hz",
    ] {
        assert!(meta["params"].get(k).is_some(), "params lack {k}: {meta}");
    }
    assert_eq!(meta["report"]["forward_axis"], "-z");
}

#[test]
fn label_output_is_byte_identical_across_runs() {
    let dir = tempfile::tempdir().unwrap();
    let sd = synth(dir.path(), 6, &["--duration", "40"]);
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    ok(&["label", sd.to_str().unwrap(), "-o", a.to_str().unwrap()]);
    ok(&["label", sd.to_str().unwrap(), "-o", b.to_str().unwrap()]);
    let fa = std::fs::read(a.join("labels.parquet")).unwrap();
    let fb = std::fs::read(b.join("labels.parquet")).unwrap();
    assert!(!fa.is_empty());
    assert!(
        fa == fb,
        "labels.parquet differs between two identical runs"
    );
}

#[test]
fn synth_is_deterministic_per_seed() {
    let dir = tempfile::tempdir().unwrap();
    let a = synth(&dir.path().join("a"), 9, &["--duration", "20"]);
    let b = synth(&dir.path().join("b"), 9, &["--duration", "20"]);
    let c = synth(&dir.path().join("c"), 10, &["--duration", "20"]);
    let read = |p: &Path| std::fs::read(p.join("sensors.csv")).unwrap();
    assert_eq!(read(&a), read(&b));
    assert_ne!(read(&a), read(&c));
}

#[test]
fn existing_output_needs_force() {
    let dir = tempfile::tempdir().unwrap();
    let sd = synth(dir.path(), 7, &["--duration", "20"]);
    let out = dir.path().join("out");
    ok(&["label", sd.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let path = out.join("labels.parquet");
    std::fs::write(&path, b"keep me").unwrap();
    let o = run(&["label", sd.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("already exists; pass --force"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(&path).unwrap(), b"keep me");
    ok(&[
        "label",
        sd.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--force",
    ]);
    assert_ne!(std::fs::read(&path).unwrap(), b"keep me");
    // No temporary files are left beside the output.
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("labels.parquet")]);
    // synth refuses too.
    let o = run(&[
        "synth",
        "-o",
        dir.path().to_str().unwrap(),
        "--seed",
        "7",
        "--duration",
        "20",
    ]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn usage_errors_exit_2() {
    for args in [
        &["label"][..],
        &["label", "x"][..],
        &["label", "x", "-o", "y", "--threshold", "-1"][..],
        &["label", "x", "-o", "y", "--heading", "magic"][..],
        &["label", "x", "-o", "y", "--window", "0"][..],
        &["synth", "-o", "y", "--rate", "500"][..],
        &["frobnicate"][..],
    ] {
        let o = run(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    assert_eq!(run(&["--help"]).status.code(), Some(0));
}

#[test]
fn flags_change_the_rule() {
    let dir = tempfile::tempdir().unwrap();
    let sd = synth(dir.path(), 8, &["--duration", "60"]);
    let base = label_json(&sd, &dir.path().join("a"), &[]);
    let wide = label_json(&sd, &dir.path().join("b"), &["--threshold", "90"]);
    assert!(base["left"].as_u64().unwrap() + base["right"].as_u64().unwrap() > 0);
    assert_eq!(
        wide["left"].as_u64().unwrap() + wide["right"].as_u64().unwrap(),
        0
    );
    let fps4 = label_json(&sd, &dir.path().join("c"), &["--fps", "4"]);
    let n2 = base["frames"].as_u64().unwrap() as f64;
    let n4 = fps4["frames"].as_u64().unwrap() as f64;
    assert!((n4 / n2 - 2.0).abs() < 0.05, "{n2} vs {n4}");
    let h0 = label_json(&sd, &dir.path().join("d"), &["--horizon", "0.5"]);
    assert_eq!(h0["params"]["horizon_s"], 0.5);
    assert!(h0["frames"].as_u64().unwrap() > base["frames"].as_u64().unwrap());
}

#[test]
fn extra_columns_are_ignored_and_reported_and_order_is_free() {
    let dir = tempfile::tempdir().unwrap();
    let sd = synth(dir.path(), 12, &["--duration", "30"]);
    let text = std::fs::read_to_string(sd.join("sensors.csv")).unwrap();
    // Reverse the column order and add a column nobody reads.
    let shuffled: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.reverse();
            let extra = if i == 0 { "battery" } else { "0.5" };
            format!("{},{extra}\n", f.join(","))
        })
        .collect();
    let other = session(
        &dir.path().join("shuffled"),
        &std::fs::read_to_string(sd.join("session.json")).unwrap(),
        &shuffled,
    );
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    ok(&["label", sd.to_str().unwrap(), "-o", a.to_str().unwrap()]);
    let o = run(&[
        "label",
        other.to_str().unwrap(),
        "-o",
        b.to_str().unwrap(),
        "-v",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("ignored columns in sensors.csv: battery"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        read_labels(&a.join("labels.parquet")).0,
        read_labels(&b.join("labels.parquet")).0
    );
}

#[test]
fn video_start_sets_the_grid_and_uncovered_frames_are_dropped() {
    let dir = tempfile::tempdir().unwrap();
    let sd = synth(dir.path(), 14, &["--duration", "30"]);
    std::fs::write(sd.join("clip.mp4"), b"").unwrap();
    // The video starts 2.25 s before the sensors.
    let json = r#"{"format": "aigd-session/1", "session_id": "v1", "scene": "s", "environment": "indoor",
                   "video": {"path": "clip.mp4", "start_time": 1699999997.75}}"#;
    std::fs::write(sd.join("session.json"), json).unwrap();
    let out = dir.path().join("out");
    let s = label_json(&sd, &out, &[]);
    let (rows, _) = read_labels(&out.join("labels.parquet"));
    // Frame k is at 1699999997.75 + k/2; the first with t ≥ 1.7e9 is k = 5 (t = 1700000000.25).
    assert_eq!(rows[0].frame_index, 5);
    assert!((rows[0].t - 1_700_000_000.25).abs() < 1e-6);
    assert!(s["dropped_outside_coverage"].as_u64().unwrap() >= 5);

    // The same start as an RFC 3339 string labels the same frames.
    let json = json.replace("1699999997.75", "\"2023-11-14T23:13:17.75+01:00\"");
    std::fs::write(sd.join("session.json"), &json).unwrap();
    let out2 = dir.path().join("out2");
    label_json(&sd, &out2, &[]);
    assert_eq!(read_labels(&out2.join("labels.parquet")).0, rows);
    assert!(validate_session_json(&sd.join("session.json"))
        .status
        .success());
    // A string that is not a time is refused, naming the file and the value.
    let bad = json.replace("2023-11-14T23:13:17.75+01:00", "14/11/2023 23:13");
    std::fs::write(sd.join("session.json"), bad).unwrap();
    let out3 = dir.path().join("out3");
    let o = run(&["label", sd.to_str().unwrap(), "-o", out3.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("session.json")
            && e.contains("\"14/11/2023 23:13\" is neither Unix seconds nor an RFC 3339 time"),
        "{e}"
    );
}

#[test]
fn a_gap_over_one_second_splits_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let sd = synth(dir.path(), 15, &["--duration", "40"]);
    let text = std::fs::read_to_string(sd.join("sensors.csv")).unwrap();
    // Remove 3 s of rows from 1700000015 to 1700000018.
    let cut: String = text
        .lines()
        .filter(|l| match l.split(',').next().unwrap().parse::<f64>() {
            Ok(t) => !(1_700_000_015.0..1_700_000_018.0).contains(&t),
            Err(_) => true,
        })
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(sd.join("sensors.csv"), cut).unwrap();
    let out = dir.path().join("out");
    let s = label_json(&sd, &out, &[]);
    assert_eq!(s["report"]["gaps"], 1);
    let (rows, _) = read_labels(&out.join("labels.parquet"));
    // No kept frame's window [t, t+1] touches the gap.
    for r in &rows {
        assert!(
            r.t + 1.0 < 1_700_000_015.0 || r.t >= 1_700_000_018.0 - 0.2,
            "frame at {}",
            r.t
        );
    }
    assert!(s["dropped_outside_coverage"].as_u64().unwrap() >= 6);
}

#[test]
fn rates_from_8_to_200_hz_label_and_5_hz_with_a_longer_window() {
    let dir = tempfile::tempdir().unwrap();
    // At least 4 samples per window W: 8 Hz at the default W = 0.5 s, 4 Hz at W = 1 s.
    for (rate, extra) in [
        ("8", &[][..]),
        ("200", &[][..]),
        ("5", &["--window", "1"][..]),
    ] {
        let sd = synth(
            &dir.path().join(rate),
            16,
            &["--duration", "40", "--rate", rate],
        );
        let s = label_json(&sd, &dir.path().join(format!("out{rate}")), extra);
        assert!(s["frames"].as_u64().unwrap() > 70, "{rate}: {s}");
        assert!(s["turn_runs"].as_u64().unwrap() > 0, "{rate}: {s}");
    }
}

#[test]
fn synthetic_session_json_matches_the_schema() {
    let dir = tempfile::tempdir().unwrap();
    let sd = synth(dir.path(), 17, &["--duration", "10"]);
    let o = validate_session_json(&sd.join("session.json"));
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn text_summary_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let sd = synth(dir.path(), 18, &["--duration", "20"]);
    let out = ok(&[
        "label",
        sd.to_str().unwrap(),
        "-o",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(out.lines().count(), 1, "{out}");
    assert!(
        out.starts_with("synth-18: ") && out.contains(" frames (LEFT "),
        "{out}"
    );
}

/// A temporary directory as a run killed half-way leaves it beside its output: the part written,
/// and the owner file its writer held locked.
fn abandoned_temp_dir(parent: &Path, name: &str) -> std::path::PathBuf {
    let d = parent.join(name);
    std::fs::create_dir_all(d.join("out")).unwrap();
    std::fs::write(d.join("out").join("sensors.csv"), b"time,ax\n1,").unwrap();
    std::fs::write(
        d.join("owner"),
        format!("pid 4194303\nhost {}\n", hostname()),
    )
    .unwrap();
    d
}

/// This host's name, as the writer records it in `owner`: only a process of the owner's host
/// judges whether its writer is gone.
fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap()
        .trim()
        .to_string()
}

#[test]
fn a_killed_runs_temporary_dir_is_removed_by_the_next_run_unless_its_owner_lives() {
    let dir = tempfile::tempdir().unwrap();
    let stale = abandoned_temp_dir(dir.path(), ".synth-7.tmp-k1LLed.aigd");
    let live = abandoned_temp_dir(dir.path(), ".synth-7.tmp-L1ving.aigd");
    // Another host's, unlocked: left to that host (a shared file system).
    let other = abandoned_temp_dir(dir.path(), ".synth-7.tmp-elsewhere-9-0th3r.aigd");
    std::fs::write(other.join("owner"), "pid 4194303\nhost not-this-one\n").unwrap();
    // The live writer: a shell that locks `owner` on descriptor 9 and becomes `sleep`.
    let mut holder = std::process::Command::new("sh")
        .args(["-c", "exec 9<\"$0\" && flock -x 9 && exec sleep 60"])
        .arg(live.join("owner"))
        .spawn()
        .expect("sh and flock(1) from util-linux");
    let probe = std::fs::File::open(live.join("owner")).unwrap();
    while probe.try_lock().is_ok() {
        probe.unlock().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let sd = synth(dir.path(), 7, &["--duration", "20"]);
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            ".synth-7.tmp-L1ving.aigd",
            ".synth-7.tmp-elsewhere-9-0th3r.aigd",
            "synth-7"
        ]
    );
    assert!(!stale.exists());
    assert!(live.join("out").join("sensors.csv").is_file());
    // The new session is whole: it reads and labels.
    let v = label_json(&sd, &dir.path().join("out"), &[]);
    assert!(v["frames"].as_u64().unwrap() > 0, "{v}");
    // Once its owner is gone, the next run removes it too.
    holder.kill().unwrap();
    holder.wait().unwrap();
    synth(dir.path(), 7, &["--duration", "20", "--force"]);
    assert!(!live.exists());
}

/// Issue 16, item 2: every input of a work dir counts for its freshness. Editing, adding or
/// removing gps.csv, directions.json or orientation.csv makes a rerun of ingest refuse the work
/// dir as out of date, where it used to say "skipped" and keep stale intent.
#[test]
fn editing_gps_directions_or_orientation_makes_the_work_dir_out_of_date() {
    let t = tempfile::tempdir().unwrap();
    let s = synth(
        &t.path().join("s"),
        140,
        &["--duration", "60", "--environment", "outdoor"],
    );
    assert!(s.join("gps.csv").is_file() && s.join("directions.json").is_file());
    let work = t.path().join("work");
    let ingest = |extra: &[&str]| {
        let mut a = vec![
            "ingest",
            s.to_str().unwrap(),
            "-o",
            work.to_str().unwrap(),
            "--json",
        ];
        a.extend_from_slice(extra);
        run(&a)
    };
    let status = |o: &std::process::Output| -> String {
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["sessions"][0]["status"]
            .as_str()
            .unwrap_or("error")
            .to_string()
    };
    assert_eq!(status(&ingest(&[])), "done");
    assert_eq!(status(&ingest(&[])), "skipped");
    let stale = |what: &str| {
        let o = ingest(&[]);
        assert_eq!(o.status.code(), Some(1), "{what}: {}", stdout(&o));
        let e = stderr(&o);
        assert!(e.contains("out of date"), "{what}: {e}");
        e
    };
    // Edited later than the work dir.
    for f in ["gps.csv", "directions.json"] {
        std::thread::sleep(std::time::Duration::from_millis(20));
        let text = std::fs::read(s.join(f)).unwrap();
        std::fs::write(s.join(f), text).unwrap();
        let e = stale(f);
        assert!(e.contains("its inputs changed"), "{f}: {e}");
        assert_eq!(status(&ingest(&["--force"])), "done");
    }
    // Removed, or added, since.
    let dirs = std::fs::read(s.join("directions.json")).unwrap();
    std::fs::remove_file(s.join("directions.json")).unwrap();
    let e = stale("directions.json removed");
    assert!(
        e.contains("its inputs were session.json, sensors.csv, gps.csv, directions.json and are now session.json, sensors.csv, gps.csv"),
        "{e}"
    );
    std::fs::write(s.join("directions.json"), dirs).unwrap();
    assert_eq!(status(&ingest(&["--force"])), "done");
    std::fs::write(s.join("orientation.csv"), "time,qx,qy,qz,qw\n").unwrap();
    let e = stale("orientation.csv added");
    assert!(e.contains("orientation.csv"), "{e}");
}

/// The library's errors show their source (the OS error) in their own message; the binary
/// printed it twice ("... (os error 2): No such file ... (os error 2)") by appending the cause
/// chain as well.
#[test]
fn a_missing_session_names_the_file_and_its_cause_once() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nowhere");
    let o = run(&[
        "label",
        missing.to_str().unwrap(),
        "-o",
        dir.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("nowhere/session.json"), "{e}");
    assert_eq!(e.matches("os error 2").count(), 1, "{e}");
}

/// Validates `v` against schemas/`schema`; panics with the validator's message when it fails.
fn follows(schema: &str, v: &serde_json::Value) -> bool {
    let f = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(f.path(), v.to_string()).unwrap();
    let s = root().join("schemas").join(schema);
    reader("validate_json.py", &[&s, f.path()]).status.success()
}

/// Checks a --json report's `warning_details` against warning.schema.json and its `warnings`:
/// the same warnings, in order, as values and as the sentences printed on stderr.
fn details_match(report: &serde_json::Value, err: &str) -> Vec<String> {
    let texts = report["warnings"].as_array().unwrap();
    let details = report["warning_details"].as_array().unwrap();
    assert_eq!(texts.len(), details.len(), "{report}");
    for (t, d) in texts.iter().zip(details) {
        assert!(follows("warning.schema.json", d), "{d}");
        assert!(
            err.contains(t.as_str().unwrap()),
            "{t} not on stderr: {err}"
        );
    }
    details
        .iter()
        .map(|d| d["kind"].as_str().unwrap().to_string())
        .collect()
}

/// Warnings are values in --json (issue 24): a kind and its fields beside the sentence, which
/// stays what stderr prints; the schema holds each kind to its fields.
#[test]
fn warnings_are_kinds_with_values_beside_their_sentences() {
    let d = tempfile::tempdir().unwrap();
    // An outdoor walk marked indoor: its gps.csv and directions.json are ignored.
    let s = synth(
        d.path(),
        13,
        &["--environment", "outdoor", "--duration", "30"],
    );
    let meta = s.join("session.json");
    let m = std::fs::read_to_string(&meta).unwrap();
    std::fs::write(&meta, m.replace("\"outdoor\"", "\"indoor\"")).unwrap();
    let out = d.path().join("l");
    let o = run(&[
        "label",
        s.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(details_match(&v, &stderr(&o)), ["indoor_gps_ignored"]);
    // split: a session without video is left out, and one outdoor group cannot fill val and
    // test.
    let v1 = synth(
        d.path(),
        21,
        &["--environment", "outdoor", "--video", "--duration", "30"],
    );
    let work = d.path().join("work");
    ok(&[
        "ingest",
        s.to_str().unwrap(),
        v1.to_str().unwrap(),
        "-o",
        work.to_str().unwrap(),
    ]);
    let ds = d.path().join("ds");
    let o = run(&[
        "split",
        work.to_str().unwrap(),
        "-o",
        ds.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let kinds = details_match(&v, &stderr(&o));
    assert_eq!(kinds, ["no_frames", "empty_split", "empty_split"], "{v}");
    assert_eq!(v["warning_details"][0]["session_id"], "synth-13");
    assert_eq!(v["warning_details"][1]["environment"], "outdoor");
    assert_eq!(v["warning_details"][1]["groups"], 1);
    // The schema refuses a kind without its fields, and a field it does not know.
    assert!(!follows(
        "warning.schema.json",
        &serde_json::json!({"kind": "no_frames"})
    ));
    assert!(!follows(
        "warning.schema.json",
        &serde_json::json!({"kind": "no_frames", "session_id": "a", "extra": 1})
    ));
    assert!(follows(
        "warning.schema.json",
        &serde_json::json!({"kind": "no_frames", "session_id": "a"})
    ));
}

/// An out-of-date work dir's error carries why as a value (`reason` and its fields), and
/// follows error.schema.json, which holds each kind and reason to its fields.
#[test]
fn an_out_of_date_work_dir_says_why_as_values() {
    let d = tempfile::tempdir().unwrap();
    let s = synth(d.path(), 14, &["--duration", "20"]);
    let work = d.path().join("work");
    ok(&["ingest", s.to_str().unwrap(), "-o", work.to_str().unwrap()]);
    let o = run(&[
        "ingest",
        s.to_str().unwrap(),
        "-o",
        work.to_str().unwrap(),
        "--threshold",
        "7",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let detail = &v["sessions"][0]["detail"];
    assert_eq!(detail["problem"], "out_of_date", "{v}");
    assert_eq!(detail["reason"], "other_params", "{v}");
    assert_eq!(
        detail["why"],
        "it was made with other parameters or another aigd version"
    );
    assert!(follows("error.schema.json", detail), "{detail}");
    let mut bad = detail.clone();
    bad.as_object_mut().unwrap().remove("reason");
    assert!(!follows("error.schema.json", &bad), "took {bad}");
    let mut bad = detail.clone();
    bad["reason"] = "other_correction".into();
    assert!(
        !follows("error.schema.json", &bad),
        "took {bad} without made_with"
    );
}

/// A new user's first mistakes (issue 24): an app's export or a work dir given where a session
/// is wanted, and a work dir given to validate, are named, with the command to run instead.
#[test]
fn an_export_or_a_work_dir_in_the_wrong_place_names_the_command_to_run() {
    let d = tempfile::tempdir().unwrap();
    let sl = d.path().join("sensorlogger-export");
    std::fs::create_dir_all(&sl).unwrap();
    std::fs::write(sl.join("Gyroscope.csv"), "time,seconds_elapsed,z,y,x\n").unwrap();
    std::fs::write(
        sl.join("Metadata.csv"),
        "version,device name,recording time,platform\n",
    )
    .unwrap();
    let out = d.path().join("out");
    let o = run(&["label", sl.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("is a Sensor Logger export, not an aigd session"),
        "{e}"
    );
    assert!(
        e.contains("fix: import it first: aigd import sensorlogger"),
        "{e}"
    );
    let s = synth(d.path(), 14, &["--duration", "20"]);
    let work = d.path().join("work");
    ok(&["ingest", s.to_str().unwrap(), "-o", work.to_str().unwrap()]);
    let o = run(&[
        "ingest",
        work.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let detail = &v["sessions"][0]["detail"];
    assert_eq!(detail["problem"], "missing", "{v}");
    assert!(
        detail["needed_for"]
            .as_str()
            .unwrap()
            .ends_with("is a work dir of 1 session, not an aigd session"),
        "{v}"
    );
    assert!(
        detail["fix"].as_str().unwrap().contains("aigd split"),
        "{v}"
    );
    assert!(!out.exists(), "nothing is written");
    let o = run(&["validate", work.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("manifest.json: missing:"), "{e}");
    assert!(
        e.contains("is a work dir of 1 session, not a dataset"),
        "{e}"
    );
    assert!(e.contains(&format!("aigd split {}", work.display())), "{e}");
}

/// `aigd split`'s summary lines up its columns whatever the width of the split's name.
#[test]
fn the_split_summary_lines_up_its_columns() {
    let work = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/sessions");
    let d = tempfile::tempdir().unwrap();
    let w = d.path().join("work");
    let mut args = vec!["ingest", "-o", w.to_str().unwrap()];
    let sessions: Vec<String> = std::fs::read_dir(&work)
        .unwrap()
        .map(|e| e.unwrap().path().to_string_lossy().into_owned())
        .collect();
    args.extend(sessions.iter().map(String::as_str));
    ok(&args);
    let out = ok(&[
        "split",
        w.to_str().unwrap(),
        "-o",
        d.path().join("ds").to_str().unwrap(),
    ]);
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| ["train ", "val ", "test "].iter().any(|p| l.starts_with(p)))
        .collect();
    assert_eq!(rows.len(), 3, "{out}");
    for word in [" examples", " frames", " sessions", "LEFT"] {
        let at: Vec<Option<usize>> = rows.iter().map(|r| r.find(word)).collect();
        assert!(
            at.iter().all(|a| a.is_some() && *a == at[0]),
            "{word:?} at {at:?}:\n{out}"
        );
    }
}
