//! `aigd turns`: the annotators' worklist matches the planned turns of synthetic walks.

mod common;

use aigd::synth::{generate, SynthParams};
use common::*;

#[test]
fn worklist_has_one_event_per_planned_turn() {
    let d = tempfile::tempdir().unwrap();
    let work = d.path().join("work");
    let mut planned = 0;
    let mut matched = 0;
    for seed in [400u64, 401] {
        let sd = synth(d.path(), seed, &["--duration", "120"]);
        ok(&["ingest", sd.to_str().unwrap(), "-o", work.to_str().unwrap()]);
        let turns = generate(&SynthParams {
            seed,
            duration_s: 120.0,
            ..SynthParams::default()
        })
        .turns;
        planned += turns.len();
        let events: serde_json::Value = serde_json::from_str(&ok(&[
            "turns",
            work.join(format!("synth-{seed}")).to_str().unwrap(),
            "--json",
        ]))
        .unwrap();
        let events = events.as_array().unwrap();
        assert_eq!(events.len(), turns.len(), "seed {seed}: {events:?}");
        for (e, t) in events.iter().zip(&turns) {
            let dir = if t.angle > 0.0 { "RIGHT" } else { "LEFT" };
            assert_eq!(e["direction"], dir);
            let angle = e["angle_deg"].as_f64().unwrap();
            assert!(
                (angle - t.angle).abs() < 20.0,
                "planned {} got {angle}",
                t.angle
            );
            // The event covers the turn shifted one horizon earlier (labels look 1 s ahead).
            let start = e["t_start"].as_f64().unwrap() - 1_700_000_000.0;
            assert!(
                (start - (t.t0 - 1.0)).abs() < 1.0,
                "turn at {} starts at {start}",
                t.t0
            );
            matched += 1;
        }
    }
    assert_eq!(matched, planned);
    assert!(planned > 10);
}

#[test]
fn worklist_csv_for_a_whole_work_dir() {
    let d = tempfile::tempdir().unwrap();
    let work = d.path().join("work");
    let a = synth(d.path(), 410, &["--duration", "60"]);
    let b = synth(d.path(), 411, &["--duration", "60"]);
    ok(&[
        "ingest",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "-o",
        work.to_str().unwrap(),
    ]);
    let csv = d.path().join("turns.csv");
    ok(&["turns", work.to_str().unwrap(), "-o", csv.to_str().unwrap()]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("session_id,turn_id,t_start,t_end,direction,angle_deg,first_frame,last_frame")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.iter().any(|r| r[0] == "synth-410") && rows.iter().any(|r| r[0] == "synth-411"));
    for r in &rows {
        assert_eq!(
            r[1],
            format!("{}-f{}", r[0], r[6]),
            "turn_id is stable: session and first frame"
        );
        assert!(r[3].parse::<f64>().unwrap() > r[2].parse::<f64>().unwrap());
    }
    // The same labels give the same worklist; an existing file needs --force.
    let o = run(&["turns", work.to_str().unwrap(), "-o", csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    ok(&[
        "turns",
        work.to_str().unwrap(),
        "-o",
        csv.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), text);
    // Printed, it is the same CSV.
    assert_eq!(ok(&["turns", work.to_str().unwrap()]), text);
    // A directory without labels is an error.
    let o = run(&["turns", d.path().join("empty-nothing").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
}

/// `aigd stats` counts turn events by the rule of `aigd turns` (one function): on a dataset
/// that keeps every frame (`--pad`; the fixtures with video, since a dataset holds only
/// frames), the totals agree.
#[test]
fn stats_counts_the_turn_events_that_aigd_turns_lists() {
    let t = tempfile::tempdir().unwrap();
    let work = t.path().join("work");
    let mut a = vec!["ingest".to_string()];
    for i in ["synth-12", "synth-13", "synth-14", "synth-15"] {
        a.push(
            root()
                .join("fixtures/sessions")
                .join(i)
                .to_str()
                .unwrap()
                .to_string(),
        );
    }
    a.extend(["-o".into(), work.to_str().unwrap().to_string()]);
    let refs: Vec<&str> = a.iter().map(String::as_str).collect();
    ok(&refs);
    let dirs: Vec<String> = std::fs::read_dir(&work)
        .unwrap()
        .map(|e| e.unwrap().path().to_str().unwrap().to_string())
        .collect();
    let mut turns = vec!["turns"];
    turns.extend(dirs.iter().map(String::as_str));
    let listed = ok(&turns).lines().count() - 1;
    let ds = t.path().join("ds");
    let mut split = vec!["split"];
    split.extend(dirs.iter().map(String::as_str));
    split.extend(["-o", ds.to_str().unwrap(), "--pad"]);
    ok(&split);
    let s: serde_json::Value =
        serde_json::from_str(&ok(&["stats", ds.to_str().unwrap(), "--json"])).unwrap();
    let counted = s["total"]["turn_events"].as_u64().unwrap() as usize;
    assert!(listed > 5, "{listed} events");
    assert_eq!(counted, listed, "stats {counted}, turns {listed}");
}

/// Issue 25: five seconds of handling at each end of a walk (`aigd synth --handling 5`: the
/// phone turned and tilted by hand, without steps) give no turn event with `--trim walk`, the
/// default, and the walk's own frames keep their times and labels: those of the same walk
/// without handling. With `--trim none` the handling's turns are there, which is what the
/// trimming is for.
#[test]
fn the_handling_at_a_walks_ends_is_trimmed_and_the_walk_keeps_its_labels() {
    let d = tempfile::tempdir().unwrap();
    let plain = synth(&d.path().join("plain"), 31, &["--duration", "60"]);
    let handled = synth(
        &d.path().join("handled"),
        31,
        &["--duration", "60", "--handling", "5"],
    );
    let first_t = |s: &std::path::Path| -> f64 { first_cell(&s.join("sensors.csv")) };
    let (walk_start, handled_start) = (first_t(&plain), first_t(&handled));
    assert!(
        (walk_start - handled_start - 5.0).abs() < 0.2,
        "{walk_start} {handled_start}"
    );
    let walk_end = walk_start + 60.0;
    let label = |s: &std::path::Path, name: &str, extra: &[&str]| {
        let out = d.path().join(name);
        let mut a = vec![
            "label",
            s.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--json",
        ];
        a.extend_from_slice(extra);
        let v: serde_json::Value = serde_json::from_str(&ok(&a)).unwrap();
        (v, read_labels(&out.join("labels.parquet")).0, out)
    };
    let (pv, plain_rows, _) = label(&plain, "lp", &[]);
    let (hv, handled_rows, hout) = label(&handled, "lh", &[]);
    assert_eq!(pv["dropped_handling"], 0, "{pv}");
    assert!(hv["dropped_handling"].as_u64().unwrap() >= 12, "{hv}");
    assert_eq!(hv["params"]["trim"], "walk");
    let span = &hv["report"]["walk_span"];
    let (a, b) = (
        span["first_step"].as_f64().unwrap() - walk_start,
        span["last_step"].as_f64().unwrap() - walk_end,
    );
    assert!(
        a.abs() <= 1.0 && b.abs() <= 1.0,
        "walk found {a:+.2} s, {b:+.2} s off: {span}"
    );
    // The walk's frames: the same times and labels.
    let key = |r: &LabelRow| (r.t * 1e3).round() as i64;
    let got: std::collections::HashMap<i64, &LabelRow> =
        handled_rows.iter().map(|r| (key(r), r)).collect();
    for r in &plain_rows {
        let h = got
            .get(&key(r))
            .unwrap_or_else(|| panic!("frame at {} dropped", r.t));
        assert_eq!(
            (h.left, h.right, h.front),
            (r.left, r.right, r.front),
            "at {}",
            r.t
        );
    }
    // No turn event in the handling: every one lies within the walk.
    let events = |dir: &std::path::Path| -> Vec<serde_json::Value> {
        let v: serde_json::Value =
            serde_json::from_str(&ok(&["turns", dir.to_str().unwrap(), "--json"])).unwrap();
        v.as_array().unwrap().clone()
    };
    let outside = |evs: &[serde_json::Value]| {
        evs.iter()
            .filter(|e| {
                let (s, t) = (e["t_start"].as_f64().unwrap(), e["t_end"].as_f64().unwrap());
                t < walk_start || s > walk_end
            })
            .count()
    };
    assert_eq!(outside(&events(&hout)), 0);
    let (_, _, none) = label(&handled, "ln", &["--trim", "none"]);
    assert!(
        outside(&events(&none)) > 0,
        "the handling turns the phone by hand"
    );
}

/// A recording without walking keeps every frame, says so, and `aigd qa` rejects it, with the
/// seconds trimmed in its report.
#[test]
fn a_recording_without_steps_is_kept_whole_and_rejected_by_qa() {
    let d = tempfile::tempdir().unwrap();
    // A bounce at 0.5 Hz is no gait.
    let s = synth(d.path(), 32, &["--duration", "40", "--step-hz", "0.5"]);
    let work = d.path().join("work");
    let o = run(&[
        "ingest",
        s.to_str().unwrap(),
        "-o",
        work.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let r = &v["sessions"][0];
    assert_eq!(r["dropped_handling"], 0, "{r}");
    assert_eq!(r["warning_details"][0]["kind"], "no_walk", "{r}");
    let rec: serde_json::Value =
        serde_json::from_slice(&std::fs::read(work.join("synth-32/ingest.json")).unwrap()).unwrap();
    assert!(rec["label_report"]["walk_span"].is_null(), "{rec}");
    let qa: serde_json::Value =
        serde_json::from_str(&ok(&["qa", work.to_str().unwrap(), "--json"])).unwrap();
    let q = &qa["sessions"][0];
    assert_eq!(q["verdict"], "reject", "{q}");
    assert!(
        q["reasons"]
            .as_array()
            .unwrap()
            .iter()
            .any(|x| x.as_str().unwrap().starts_with("no walking found")),
        "{q}"
    );
    assert_eq!(q["walk"]["found"], false, "{q}");
    // The handled walk: qa reports the seconds trimmed at each end.
    let h = synth(
        &d.path().join("h"),
        33,
        &["--duration", "40", "--handling", "5"],
    );
    let w2 = d.path().join("w2");
    ok(&["ingest", h.to_str().unwrap(), "-o", w2.to_str().unwrap()]);
    let qa: serde_json::Value =
        serde_json::from_str(&ok(&["qa", w2.to_str().unwrap(), "--json"])).unwrap();
    let w = &qa["sessions"][0]["walk"];
    for end in ["trimmed_start_s", "trimmed_end_s"] {
        let x = w[end].as_f64().unwrap();
        assert!((2.0..5.0).contains(&x), "{end} {x}: {w}");
    }
    let text = ok(&["qa", w2.to_str().unwrap()]);
    assert!(
        text.contains(&format!(
            "{:.1}+{:.1}",
            w["trimmed_start_s"].as_f64().unwrap(),
            w["trimmed_end_s"].as_f64().unwrap()
        )),
        "{text}"
    );
}
