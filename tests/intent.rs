//! Outdoor intent: GPS and Maps steps in labels.parquet, on synthetic street walks with known
//! steps, and each bad directions.json or gps.csv.

mod common;

use common::*;
use std::path::Path;

fn truth_rows(path: &Path) -> Vec<(u32, u32, String, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("frame_index,t,heading_deg,delta_deg,label,step_index,maneuver,dist_to_boundary_m")
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[5].parse().unwrap(),
                f[6].to_string(),
                f[7].parse().unwrap(),
            )
        })
        .collect()
}

/// The intent columns as the independent readers see them.
fn intent_columns(path: &Path) -> serde_json::Value {
    let o = reader(
        "check_table.py",
        &[path, &root().join("schemas/labels.parquet.json")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["columns"].clone()
}

#[test]
fn steps_and_maneuvers_on_synthetic_street_walks() {
    let d = tempfile::tempdir().unwrap();
    let (mut far, mut step_ok, mut man_ok, mut back) = (0, 0, 0, 0);
    for seed in 300..306u64 {
        let sd = synth(
            d.path(),
            seed,
            &["--duration", "300", "--environment", "outdoor"],
        );
        let out = d.path().join(format!("o{seed}"));
        ok(&["label", sd.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let c = intent_columns(&out.join("labels.parquet"));
        let truth = truth_rows(&sd.join("truth.csv"));
        let mut prev = 0;
        for (i, fi) in c["frame_index"].as_array().unwrap().iter().enumerate() {
            let (k, want_step, want_man, dist) = &truth[i];
            assert_eq!(fi.as_u64().unwrap() as u32, *k);
            let step = c["step_index"][i]
                .as_u64()
                .expect("every frame of the walk has a step") as u32;
            back += (step < prev) as usize;
            prev = step;
            assert!(c["gps_lat"][i].is_f64() && c["gps_accuracy_m"][i].is_f64());
            assert!(c["dist_to_step_end_m"][i].as_f64().unwrap() >= 0.0);
            if *dist > 10.0 {
                far += 1;
                step_ok += (step == *want_step) as usize;
                man_ok += (c["maneuver"][i] == *want_man.as_str()) as usize;
            }
        }
    }
    let pct = |n: usize| 100.0 * n as f64 / far as f64;
    println!(
        "street walks: {far} frames more than 10 m from a step boundary; step right {:.1}% ({step_ok}), maneuver right {:.1}% ({man_ok}); step_index went back {back} times",
        pct(step_ok),
        pct(man_ok)
    );
    assert!(far > 1000, "{far}");
    assert!(pct(step_ok) >= 98.0 && pct(man_ok) >= 98.0);
    assert_eq!(back, 0);
}

#[test]
fn intent_vector_layout_and_indoor_nulls() {
    let d = tempfile::tempdir().unwrap();
    let sd = synth(
        d.path(),
        310,
        &["--duration", "120", "--environment", "outdoor"],
    );
    let out = d.path().join("o");
    ok(&["label", sd.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let c = intent_columns(&out.join("labels.parquet"));
    let route: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sd.join("directions.json")).unwrap()).unwrap();
    let steps = &route["routes"][0]["legs"][0]["steps"];
    let classes = [
        "turn-slight-left",
        "turn-sharp-left",
        "turn-left",
        "turn-slight-right",
        "turn-sharp-right",
        "turn-right",
        "straight",
        "other",
        "arrive",
    ];
    for i in 0..c["intent"].as_array().unwrap().len() {
        let v: Vec<f64> = c["intent"][i]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(v.len(), 15);
        let hot: Vec<usize> = (0..9).filter(|&j| v[j] == 1.0).collect();
        assert_eq!(hot.len(), 1);
        assert_eq!(c["maneuver"][i], classes[hot[0]]);
        let k = c["step_index"][i].as_u64().unwrap() as usize;
        let s = &steps[k];
        for (j, want) in [
            s["start_location"]["lat"].as_f64().unwrap(),
            s["start_location"]["lng"].as_f64().unwrap(),
            s["end_location"]["lat"].as_f64().unwrap(),
            s["end_location"]["lng"].as_f64().unwrap(),
            c["gps_lat"][i].as_f64().unwrap(),
            c["gps_lon"][i].as_f64().unwrap(),
        ]
        .iter()
        .enumerate()
        {
            assert!(
                (v[9 + j] - want).abs() < 1e-4,
                "intent[{}] = {} vs {want}",
                9 + j,
                v[9 + j]
            );
        }
        // The upcoming maneuver is the next step's, or arrive on the last.
        let want = match steps.get(k + 1) {
            // Synthetic maneuvers are all among the walking classes, so they read back as is.
            Some(n) => n["maneuver"].as_str().unwrap().to_string(),
            None => "arrive".to_string(),
        };
        assert_eq!(c["maneuver"][i], want.as_str());
    }
    // aigd ingest writes the same columns.
    let work = d.path().join("work");
    ok(&["ingest", sd.to_str().unwrap(), "-o", work.to_str().unwrap()]);
    let ci = intent_columns(&work.join("synth-310/labels.parquet"));
    for col in ["step_index", "maneuver", "intent", "gps_lat"] {
        assert_eq!(ci[col], c[col], "{col}");
    }
    // Indoor sessions have null outdoor columns, even with GPS files beside them.
    let si = synth(d.path(), 311, &["--duration", "30"]);
    for f in ["gps.csv", "directions.json"] {
        std::fs::copy(sd.join(f), si.join(f)).unwrap();
    }
    let oi = d.path().join("oi");
    let o = run(&["label", si.to_str().unwrap(), "-o", oi.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(
        stderr(&o).contains("indoor session: gps.csv and directions.json are ignored"),
        "{}",
        stderr(&o)
    );
    let c = intent_columns(&oi.join("labels.parquet"));
    for col in [
        "gps_lat",
        "gps_lon",
        "gps_accuracy_m",
        "step_index",
        "maneuver",
        "dist_to_step_end_m",
        "intent",
    ] {
        assert!(
            c[col].as_array().unwrap().iter().all(|v| v.is_null()),
            "{col}"
        );
    }
}

fn outdoor(d: &Path, seed: u64) -> std::path::PathBuf {
    synth(d, seed, &["--duration", "60", "--environment", "outdoor"])
}

fn edit_directions(sd: &Path, f: impl Fn(&mut serde_json::Value)) {
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sd.join("directions.json")).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(sd.join("directions.json"), v.to_string()).unwrap();
}

fn fails_naming(sd: &Path, file: &str, needle: &str) {
    let out = sd.parent().unwrap().join("never");
    let o = run(&["label", sd.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(file) && e.contains(needle),
        "want {file} and {needle:?}:\n{e}"
    );
    assert!(!out.exists());
}

#[test]
fn bad_directions_and_gps() {
    let d = tempfile::tempdir().unwrap();
    let sd = outdoor(&d.path().join("a"), 320);
    edit_directions(&sd, |v| v["status"] = "REQUEST_DENIED".into());
    fails_naming(
        &sd,
        "directions.json",
        "status is \"REQUEST_DENIED\", expected \"OK\"",
    );

    let sd = outdoor(&d.path().join("b"), 321);
    edit_directions(&sd, |v| v["routes"] = serde_json::json!([]));
    fails_naming(&sd, "directions.json", "no routes");

    let sd = outdoor(&d.path().join("c"), 322);
    let meta = std::fs::read_to_string(sd.join("session.json"))
        .unwrap()
        .replacen('{', "{\"route_index\": 3,", 1);
    std::fs::write(sd.join("session.json"), meta).unwrap();
    fails_naming(
        &sd,
        "directions.json",
        "route_index 3 is out of range: the response has 1 route(s)",
    );

    let sd = outdoor(&d.path().join("e"), 323);
    edit_directions(&sd, |v| {
        v["routes"][0]["legs"][0]["steps"][1]["travel_mode"] = "DRIVING".into()
    });
    fails_naming(
        &sd,
        "directions.json",
        "steps[1].travel_mode is \"DRIVING\"",
    );

    let sd = outdoor(&d.path().join("f"), 324);
    std::fs::write(
        sd.join("directions.json"),
        "{\"status\": \"OK\",\n \"routes\": [\n",
    )
    .unwrap();
    fails_naming(&sd, "directions.json:3:", "not valid JSON");

    let sd = outdoor(&d.path().join("g"), 325);
    edit_directions(&sd, |v| {
        v["routes"][0]["legs"][0]["steps"][0]["polyline"]["points"] = "_p~iF~ps|".into()
    });
    fails_naming(
        &sd,
        "directions.json",
        "steps[0].polyline.points is malformed",
    );

    // An unknown maneuver is read as "other", with a warning; not an error.
    let sd = outdoor(&d.path().join("u"), 327);
    edit_directions(&sd, |v| {
        v["routes"][0]["legs"][0]["steps"][1]["maneuver"] = "teleport-left".into()
    });
    let o = run(&[
        "label",
        sd.to_str().unwrap(),
        "-o",
        d.path().join("uo").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("unknown maneuver \"teleport-left\" mapped to \"other\""),
        "{}",
        stderr(&o)
    );

    let sd = outdoor(&d.path().join("h"), 326);
    let gps = std::fs::read_to_string(sd.join("gps.csv"))
        .unwrap()
        .replacen("accuracy_m", "acc", 1);
    std::fs::write(sd.join("gps.csv"), gps).unwrap();
    fails_naming(&sd, "gps.csv:1", "missing column \"accuracy_m\"");
}

#[test]
fn gps_far_from_the_route_warns_and_leaves_intent_null() {
    let d = tempfile::tempdir().unwrap();
    let sd = outdoor(d.path(), 330);
    // Move every fix 2 km north.
    let text = std::fs::read_to_string(sd.join("gps.csv")).unwrap();
    let moved: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return format!("{l}\n");
            }
            let mut f: Vec<String> = l.split(',').map(String::from).collect();
            f[1] = format!("{:.7}", f[1].parse::<f64>().unwrap() + 0.018);
            format!("{}\n", f.join(","))
        })
        .collect();
    std::fs::write(sd.join("gps.csv"), moved).unwrap();
    let out = d.path().join("o");
    let o = run(&["label", sd.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: synth-330: GPS never comes within 50 m of the route"),
        "{}",
        stderr(&o)
    );
    let c = intent_columns(&out.join("labels.parquet"));
    assert!(c["gps_lat"].as_array().unwrap().iter().all(|v| v.is_f64()));
    for col in ["step_index", "maneuver", "intent"] {
        assert!(
            c[col].as_array().unwrap().iter().all(|v| v.is_null()),
            "{col}"
        );
    }
}
