//! `aigd relabel`: the annotators' multi-label round trip, idempotence, --clear, and every
//! validation error.

mod common;

use common::*;
use std::path::{Path, PathBuf};

/// A work dir with one synthetic session and its worklist rows (turn_id, direction, t_start).
fn setup(d: &Path, seed: u64) -> (PathBuf, Vec<(String, String, f64)>) {
    let sd = synth(d, seed, &["--duration", "90"]);
    let work = d.join("work");
    ok(&["ingest", sd.to_str().unwrap(), "-o", work.to_str().unwrap()]);
    let events: serde_json::Value =
        serde_json::from_str(&ok(&["turns", work.to_str().unwrap(), "--json"])).unwrap();
    let rows = events
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                e["turn_id"].as_str().unwrap().to_string(),
                e["direction"].as_str().unwrap().to_string(),
                e["t_start"].as_f64().unwrap(),
            )
        })
        .collect::<Vec<_>>();
    assert!(rows.len() >= 4);
    (work, rows)
}

fn labels_of(work: &Path, seed: u64) -> serde_json::Value {
    let o = reader(
        "check_table.py",
        &[
            &work.join(format!("synth-{seed}/labels.parquet")),
            &root().join("schemas/labels.parquet.json"),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["columns"].clone()
}

#[test]
fn round_trip_idempotence_and_clear() {
    let d = tempfile::tempdir().unwrap();
    let (work, ev) = setup(d.path(), 600);
    let other = |dir: &str| if dir == "LEFT" { "RIGHT" } else { "LEFT" };
    let file = d.path().join("relabels.csv");
    let text = format!(
        "session_id,turn_id,t_start,t_end,labels,annotator,note\n\
         synth-600,{},,,{}|{},ann,T junction\n\
         synth-600,{},,,LEFT|FRONT|RIGHT,ann,crossing\n",
        ev[0].0,
        ev[0].1,
        other(&ev[0].1),
        ev[1].0
    );
    std::fs::write(&file, text).unwrap();
    let out = ok(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
        "--json",
    ]);
    let s: serde_json::Value = serde_json::from_str(&out).unwrap();
    let changed = s["sessions"][0]["frames_changed"].as_u64().unwrap();
    assert!(changed >= 4, "{s}");

    let c = labels_of(&work, 600);
    let n = c["frame_index"].as_array().unwrap().len();
    let mut multi = 0;
    for i in 0..n {
        let t = c["t"][i].as_f64().unwrap();
        let on = |k: &str| c[k][i].as_bool().unwrap();
        let in_first = t >= ev[0].2 && t < ev[0].2 + 2.0 - 1e-6;
        let in_second = t >= ev[1].2 && t < ev[1].2 + 2.0 - 1e-6;
        if c["label_source"][i] == "relabel" {
            assert!(in_first || in_second, "relabel outside the rows at {t}");
            multi += 1;
            assert!(on("left") && on("right"));
            assert_eq!(on("front"), in_second);
        } else {
            for k in ["left", "right", "front"] {
                assert_eq!(
                    on(k),
                    on(&format!("auto_{k}")),
                    "untouched frames keep their labels"
                );
            }
        }
        // Automatic labels are kept one-hot.
        assert_eq!(
            ["auto_left", "auto_right", "auto_front"]
                .iter()
                .filter(|k| on(k))
                .count(),
            1
        );
    }
    assert_eq!(multi as u64, changed);
    let audit = std::fs::read_to_string(work.join("synth-600/relabel_audit.jsonl")).unwrap();
    assert_eq!(audit.lines().count() as u64, changed);
    assert!(audit
        .lines()
        .all(|l| l.contains("\"annotator\":\"ann\"") && l.contains("relabels.csv")));

    // Idempotent: the same file again changes nothing.
    let after = std::fs::read(work.join("synth-600/labels.parquet")).unwrap();
    let out = ok(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.contains("\"frames_changed\":0"), "{out}");
    assert!(std::fs::read(work.join("synth-600/labels.parquet")).unwrap() == after);
    // The turn ids still resolve after relabelling (they come from the automatic labels).
    assert!(ok(&["turns", work.to_str().unwrap()]).contains(&ev[0].0));
    // An up-to-date ingest still skips the session, keeping the relabels.
    let sd = d.path().join("synth-600");
    let o = ok(&[
        "ingest",
        sd.to_str().unwrap(),
        "-o",
        work.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.contains("\"status\":\"skipped\""), "{o}");
    // --dry-run of --clear lists the frames and writes nothing; --clear restores the labels.
    let o = ok(&["relabel", work.to_str().unwrap(), "--clear", "--dry-run"]);
    assert_eq!(
        o.lines().filter(|l| l.contains(" -> ")).count() as u64,
        changed
    );
    ok(&["relabel", work.to_str().unwrap(), "--clear"]);
    let c = labels_of(&work, 600);
    assert!(c["label_source"]
        .as_array()
        .unwrap()
        .iter()
        .all(|v| v == "auto"));
}

/// Runs `aigd relabel` expecting exit code 1; returns stderr.
fn relabel_fails(work: &Path, file: &Path) -> String {
    let o = run(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    stderr(&o)
}

/// Asserts that every (line, message) problem of bad.csv is reported.
fn assert_lines(err: &str, want: &[(u32, &str)]) {
    for (line, needle) in want {
        assert!(
            err.contains(&format!("bad.csv:{line}: ")) && err.contains(needle),
            "line {line} {needle:?}:\n{err}"
        );
    }
}

#[test]
fn every_validation_problem_is_listed_and_nothing_is_written() {
    let d = tempfile::tempdir().unwrap();
    let (work, ev) = setup(d.path(), 610);
    let labels = work.join("synth-610/labels.parquet");
    let before = std::fs::read(&labels).unwrap();
    let t0 = ev[2].2;
    let drop = if ev[2].1 == "LEFT" { "RIGHT" } else { "LEFT" };
    let text = format!(
        "session_id,turn_id,t_start,t_end,labels,annotator,note\n\
         nobody,{a},,,LEFT|RIGHT,,\n\
         synth-610,synth-610-f9999,,,LEFT|RIGHT,,\n\
         synth-610,,{t1},{t0},LEFT|RIGHT,,\n\
         synth-610,,1600000000,1600000001,LEFT,,\n\
         synth-610,{a},,,LEFT|UP,,\n\
         synth-610,{a},,,,,\n\
         synth-610,{c},,,{drop},,\n\
         synth-610,{b},,,LEFT|RIGHT,,\n\
         synth-610,,{b0},{b1},LEFT|FRONT|RIGHT,,\n\
         synth-610,{b},,,LEFT|RIGHT,,\n",
        a = ev[0].0,
        b = ev[1].0,
        c = ev[2].0,
        t0 = t0,
        t1 = t0 + 1.0,
        b0 = ev[1].2,
        b1 = ev[1].2 + 1.0,
    );
    let file = d.path().join("bad.csv");
    std::fs::write(&file, &text).unwrap();
    let err = relabel_fails(&work, &file);
    // Row problems are found first, all of them, with their lines.
    assert_lines(
        &err,
        &[
            (4, "t_end"),
            (6, "label is \"UP\", expected LEFT, RIGHT or FRONT"),
            (7, "the label set is empty"),
        ],
    );
    assert!(std::fs::read(&labels).unwrap() == before);

    // With the malformed rows removed, the checks against the sessions run.
    let kept: Vec<&str> = text
        .lines()
        .enumerate()
        .filter(|(i, _)| ![3usize, 5, 6].contains(i))
        .map(|(_, l)| l)
        .collect();
    std::fs::write(&file, kept.join("\n") + "\n").unwrap();
    let err = relabel_fails(&work, &file);
    assert_lines(
        &err,
        &[
            (2, "session_id is \"nobody\", which no work dir given holds"),
            (
                3,
                "turn_id is \"synth-610-f9999\", which session \"synth-610\" does not have",
            ),
            (4, "is outside session"),
            (5, "drops the walker's actual direction"),
            (7, "overlaps line 6"),
        ],
    );
    assert!(
        err.contains("warning: ") && err.contains("bad.csv:8: the row is an exact duplicate"),
        "{err}"
    );
    assert!(std::fs::read(&labels).unwrap() == before, "nothing written");
    assert!(!work.join("synth-610/relabel_audit.jsonl").exists());
}

#[test]
fn json_lines_and_allow_drop() {
    let d = tempfile::tempdir().unwrap();
    let (work, ev) = setup(d.path(), 620);
    let other = if ev[0].1 == "LEFT" { "RIGHT" } else { "LEFT" };
    let file = d.path().join("r.jsonl");
    std::fs::write(
        &file,
        format!(
            "{{\"session_id\": \"synth-620\", \"turn_id\": \"{}\", \"labels\": [\"{other}\"]}}\n",
            ev[0].0
        ),
    )
    .unwrap();
    let o = run(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "dropping the actual direction needs --allow-drop"
    );
    let o = run(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
        "--allow-drop",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: ")
            && stderr(&o).contains("drops the walker's actual direction")
    );
    let c = labels_of(&work, 620);
    let relabelled = c["label_source"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| *v == "relabel")
        .count();
    assert!(relabelled >= 2);
}

/// A relabel file marking the first two turns of `ev` as LEFT|RIGHT.
fn two_turns(d: &Path, seed: u64, ev: &[(String, String, f64)]) -> PathBuf {
    let file = d.join("relabels.csv");
    std::fs::write(
        &file,
        format!(
            "session_id,turn_id,t_start,t_end,labels,annotator,note\n\
             synth-{seed},{},,,LEFT|RIGHT,ann,\n\
             synth-{seed},{},,,LEFT|RIGHT,ann,\n",
            ev[0].0, ev[1].0
        ),
    )
    .unwrap();
    file
}

#[test]
fn relabel_audit_is_written_after_the_parquet_rewrite() {
    let d = tempfile::tempdir().unwrap();
    let (work, ev) = setup(d.path(), 630);
    let file = two_turns(d.path(), 630, &ev);
    let labels = work.join("synth-630/labels.parquet");
    let audit = work.join("synth-630/relabel_audit.jsonl");
    let before = std::fs::read(&labels).unwrap();
    // A file-size limit (in KiB, with SIGXFSZ ignored so that writes fail with EFBIG) that lets
    // the few audit lines through but not the rewritten labels.parquet.
    let limit_kib = before.len() / 2048;
    let o = std::process::Command::new("bash")
        .args([
            "-c",
            "trap '' XFSZ; ulimit -f \"$1\"; shift; exec \"$0\" \"$@\"",
            env!("CARGO_BIN_EXE_aigd"),
            &limit_kib.to_string(),
            "relabel",
            work.to_str().unwrap(),
            "--file",
            file.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("labels.parquet"), "{}", stderr(&o));
    // Neither changed: an audit listing changes that labels.parquet lacks would lie.
    assert!(std::fs::read(&labels).unwrap() == before);
    assert!(!audit.exists(), "the audit was written without the labels");
    let names: Vec<String> = std::fs::read_dir(work.join("synth-630"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.iter().any(|n| n.starts_with('.')), "{names:?}");
    // Without the limit both land, and agree.
    let out = ok(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
        "--json",
    ]);
    let s: serde_json::Value = serde_json::from_str(&out).unwrap();
    let changed = s["sessions"][0]["frames_changed"].as_u64().unwrap();
    let text = std::fs::read_to_string(&audit).unwrap();
    assert_eq!(text.lines().count() as u64, changed);
    assert!(
        text.len() < limit_kib * 1024,
        "the limit stopped the audit too"
    );
    let c = labels_of(&work, 630);
    let relabelled = c["label_source"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| *v == "relabel")
        .count();
    assert_eq!(relabelled as u64, changed);
}

#[test]
fn relabel_changes_nothing_when_its_audit_cannot_be_written() {
    let d = tempfile::tempdir().unwrap();
    let (work, ev) = setup(d.path(), 640);
    let file = two_turns(d.path(), 640, &ev);
    let labels = work.join("synth-640/labels.parquet");
    let before = std::fs::read(&labels).unwrap();
    // A directory where the audit goes: it can be neither read nor replaced.
    let audit = work.join("synth-640/relabel_audit.jsonl");
    std::fs::create_dir_all(audit.join("x")).unwrap();
    let err = relabel_fails(&work, &file);
    assert!(err.contains("relabel_audit.jsonl"), "{err}");
    assert!(std::fs::read(&labels).unwrap() == before);
}

#[test]
fn relabel_json_gives_the_warnings_it_prints() {
    let d = tempfile::tempdir().unwrap();
    let (work, ev) = setup(d.path(), 650);
    let file = d.path().join("dup.csv");
    let row = format!("synth-650,{},,,LEFT|RIGHT,ann,", ev[0].0);
    std::fs::write(
        &file,
        format!("session_id,turn_id,t_start,t_end,labels,annotator,note\n{row}\n{row}\n"),
    )
    .unwrap();
    let o = run(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let w = v["warnings"].as_array().unwrap();
    assert_eq!(w.len(), 1, "{v}");
    let w = w[0].as_str().unwrap();
    assert!(
        w.contains("dup.csv:3: the row is an exact duplicate"),
        "{w}"
    );
    assert_eq!(stderr(&o).matches(w).count(), 1, "{}", stderr(&o));
}
