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
