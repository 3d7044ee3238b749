//! Outdoor intent: GPS and Maps steps in labels.parquet, on synthetic street walks with known
//! steps, on routes that double back at their waypoints (both API forms), and each bad
//! directions.json or gps.csv.

mod common;
mod intent_routes;

use aigd::intent::frame_intents;
use aigd::intent::gps::GpsCleaning;
use aigd::session::directions::parse_directions;
use common::*;
use intent_routes::*;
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
        "route_index is 3, out of range: the response has 1 route(s)",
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

/// The route's frames at 2 fps, labelled by the library from a walk at 1.3 m/s with 3 m of GPS
/// noise per axis: (seconds from the start, step, upcoming maneuver).
fn label_walk(laid: &[Laid], directions: &str, seed: u64) -> Vec<(f64, u32, String)> {
    let route = parse_directions(Path::new("directions.json"), directions, 0).unwrap();
    assert_eq!(route.steps.len(), laid.len());
    let t0 = 1_700_000_000.0;
    let fixes = walk(laid, 1.3, 20.0, 3.0, seed, t0);
    let end = fixes.last().unwrap().t - t0;
    let times: Vec<f64> = (0..=(end * 2.0) as usize)
        .map(|k| t0 + k as f64 / 2.0)
        .collect();
    let (fr, rep) = frame_intents(&times, Some(&fixes), Some(&route), &GpsCleaning::default());
    assert!(rep.warnings.is_empty(), "{:?}", rep.warnings);
    times
        .iter()
        .zip(fr)
        .map(|(t, f)| {
            let step = f.step_index.expect("every frame of the walk has a step");
            (t - t0, step, f.maneuver.unwrap().to_string())
        })
        .collect()
}

#[test]
fn routes_that_double_back_at_waypoints_in_every_form() {
    for (spec, seeds) in [
        (three_legs_doubling_back(), 0..4u64),
        (out_and_back(), 0..20),
        (zero_length_turn(), 0..20),
    ] {
        let laid = lay(&spec);
        let mut sc = Score::default();
        for seed in seeds {
            let legacy = label_walk(&laid, &legacy_json(&laid), seed);
            let v2 = label_walk(&laid, &routes_v2_json(&laid), seed);
            let osrm = label_walk(&laid, &osrm_json(&laid), seed);
            // The same route in any form is the same route.
            assert_eq!(legacy, v2, "{}: seed {seed}", spec.name);
            assert_eq!(legacy, osrm, "{}: seed {seed} (OSRM)", spec.name);
            let frames: Vec<(f64, u32, &str)> = legacy
                .iter()
                .map(|(t, k, m)| (*t, *k, m.as_str()))
                .collect();
            sc.add(score(&laid, 1.3, &frames));
            // Standing at the destination: the last step, and the action is to arrive.
            let (_, k, m) = legacy.last().unwrap();
            assert_eq!(
                (*k as usize, m.as_str()),
                (laid.len() - 1, "arrive"),
                "{}",
                spec.name
            );
        }
        println!(
            "{}: {} legs, {} steps, {:.0} m; {} frames, {} more than 10 m from a step boundary; \
             step right {:.1}% ({}), maneuver right {:.1}% ({}); step_index went back {} times \
             (Directions API, Routes API and OSRM forms alike)",
            spec.name,
            spec.legs.len(),
            laid.len(),
            total(&laid),
            sc.frames,
            sc.far,
            sc.step_pct(),
            sc.step_ok,
            sc.maneuver_pct(),
            sc.maneuver_ok,
            sc.backward
        );
        assert!(sc.far > 1000, "{}: {}", spec.name, sc.far);
        assert!(
            sc.step_pct() >= 98.0 && sc.maneuver_pct() >= 98.0,
            "{}: {sc:?}",
            spec.name
        );
        assert_eq!(sc.backward, 0, "{}", spec.name);
    }
}

/// A synthetic outdoor session whose gps.csv and directions.json are replaced by a walk along
/// `spec` (written by `form`), starting at the session's start; returns the session directory,
/// the layout and the walk's start time.
fn session_on_route(
    d: &Path,
    seed: u64,
    spec: &RouteSpec,
    form: fn(&[Laid]) -> String,
) -> (std::path::PathBuf, Vec<Laid>, f64) {
    let laid = lay(spec);
    let secs = (total(&laid) / 1.3 + 30.0).ceil().to_string();
    let sd = synth(d, seed, &["--duration", &secs, "--environment", "outdoor"]);
    let old = std::fs::read_to_string(sd.join("gps.csv")).unwrap();
    let t0: f64 = old
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let mut gps = String::from("time,lat,lon,accuracy_m\n");
    for (i, f) in walk(&laid, 1.3, 20.0, 3.0, seed, t0).iter().enumerate() {
        let row = format!("{:.3},{:.8},{:.8},{:.2}\n", f.t, f.lat, f.lon, f.accuracy_m);
        gps.push_str(&row);
        if i == 0 {
            // As a phyphox export does: its first Location row twice.
            gps.push_str(&row);
        }
    }
    std::fs::write(sd.join("gps.csv"), gps).unwrap();
    std::fs::write(sd.join("directions.json"), form(&laid)).unwrap();
    (sd, laid, t0)
}

#[test]
fn a_routes_api_route_that_doubles_back_through_aigd_label() {
    let d = tempfile::tempdir().unwrap();
    let (sd, laid, t0) = session_on_route(d.path(), 340, &out_and_back(), routes_v2_json);
    let out = d.path().join("o");
    let o = run(&["label", sd.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c = intent_columns(&out.join("labels.parquet"));
    let mut frames = Vec::new();
    for i in 0..c["t"].as_array().unwrap().len() {
        if let Some(k) = c["step_index"][i].as_u64() {
            let t = c["t"][i].as_f64().unwrap() - t0;
            frames.push((t, k as u32, c["maneuver"][i].as_str().unwrap()));
        }
    }
    let sc = score(&laid, 1.3, &frames);
    println!(
        "out and back through aigd label (Routes API form): {} frames with a step, {} more than \
         10 m from a boundary; step right {:.1}%, maneuver right {:.1}%; back {} times",
        sc.frames,
        sc.far,
        sc.step_pct(),
        sc.maneuver_pct(),
        sc.backward
    );
    assert!(sc.far > 500, "{sc:?}");
    assert!(sc.step_pct() >= 98.0 && sc.maneuver_pct() >= 98.0, "{sc:?}");
    assert_eq!(sc.backward, 0);
    let (_, k, m) = frames.last().unwrap();
    assert_eq!((*k as usize, *m), (laid.len() - 1, "arrive"));
}

#[test]
fn bad_routes_api_directions_and_repeated_gps_times() {
    let d = tempfile::tempdir().unwrap();
    let edit = |sd: &Path, f: &dyn Fn(&mut serde_json::Value)| {
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(sd.join("directions.json")).unwrap()).unwrap();
        f(&mut v);
        std::fs::write(sd.join("directions.json"), v.to_string()).unwrap();
    };
    let (sd, _, _) = session_on_route(&d.path().join("a"), 341, &out_and_back(), routes_v2_json);
    edit(&sd, &|v| {
        v["routes"][0]["legs"][1]["steps"][2]["travelMode"] = "DRIVE".into()
    });
    fails_naming(
        &sd,
        "directions.json",
        "routes[0].legs[1].steps[2].travelMode is \"DRIVE\", expected \"WALK\"",
    );

    let (sd, _, _) = session_on_route(&d.path().join("b"), 342, &out_and_back(), routes_v2_json);
    edit(&sd, &|v| {
        v["routes"][0]["legs"][0]["steps"][1]["staticDuration"] = 73.into()
    });
    fails_naming(
        &sd,
        "directions.json",
        "routes[0].legs[0].steps[1].staticDuration is 73, expected seconds such as \"73s\"",
    );

    let (sd, _, _) = session_on_route(&d.path().join("c"), 343, &out_and_back(), routes_v2_json);
    std::fs::write(sd.join("directions.json"), "{}").unwrap();
    fails_naming(&sd, "directions.json", "directions.json: has no routes");

    // The same time with other values is refused, naming the line.
    let (sd, _, _) = session_on_route(&d.path().join("e"), 344, &out_and_back(), legacy_json);
    let text = std::fs::read_to_string(sd.join("gps.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut f: Vec<String> = lines[4].split(',').map(String::from).collect();
    f[0] = lines[3].split(',').next().unwrap().to_string();
    lines[4] = f.join(",");
    std::fs::write(sd.join("gps.csv"), lines.join("\n") + "\n").unwrap();
    fails_naming(&sd, "gps.csv:5:1", "repeats line 4 with different values");
}

/// Issue 26: how well a directions.json's route fits the walk is measured at ingest (for any
/// directions.json, hand-made ones too) and stored in qa.json; a route moved 200 m north and
/// 200 m east gets a review reason, the walk's own route none.
#[test]
fn a_route_that_leaves_the_walk_is_measured_and_needs_review() {
    use aigd::session::polyline::{decode, encode, LatLon};
    let d = tempfile::tempdir().unwrap();
    let on = synth(
        &d.path().join("on"),
        350,
        &["--duration", "120", "--environment", "outdoor"],
    );
    let off = synth(
        &d.path().join("off"),
        350,
        &["--duration", "120", "--environment", "outdoor"],
    );
    // 200 m north and 200 m east, so that streets of either direction leave the walk.
    let dlat = 200.0 / 111_195.0;
    let lat0: f64 = {
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(off.join("directions.json")).unwrap()).unwrap();
        v["routes"][0]["legs"][0]["steps"][0]["start_location"]["lat"]
            .as_f64()
            .unwrap()
    };
    let dlon = dlat / lat0.to_radians().cos();
    edit_directions(&off, |v| {
        for leg in v["routes"][0]["legs"].as_array_mut().unwrap() {
            for s in leg["steps"].as_array_mut().unwrap() {
                for k in ["start_location", "end_location"] {
                    let (lat, lon) = (s[k]["lat"].as_f64().unwrap(), s[k]["lng"].as_f64().unwrap());
                    s[k]["lat"] = serde_json::json!(lat + dlat);
                    s[k]["lng"] = serde_json::json!(lon + dlon);
                }
                let pts: Vec<LatLon> = decode(s["polyline"]["points"].as_str().unwrap())
                    .unwrap()
                    .into_iter()
                    .map(|p| LatLon {
                        lat: p.lat + dlat,
                        lon: p.lon + dlon,
                    })
                    .collect();
                s["polyline"]["points"] = serde_json::json!(encode(&pts));
            }
        }
    });
    let fit = |sd: &Path, name: &str| -> serde_json::Value {
        let work = d.path().join(name);
        ok(&["ingest", sd.to_str().unwrap(), "-o", work.to_str().unwrap()]);
        let qa: serde_json::Value =
            serde_json::from_str(&ok(&["qa", work.to_str().unwrap(), "--json"])).unwrap();
        let rec: serde_json::Value =
            serde_json::from_slice(&std::fs::read(work.join("synth-350/ingest.json")).unwrap())
                .unwrap();
        assert_eq!(
            rec["label_report"]["intent"]["route_fit"], qa["sessions"][0]["route_fit"],
            "ingest.json and qa.json give the same fit"
        );
        qa["sessions"][0].clone()
    };
    let good = fit(&on, "w-on");
    let bad = fit(&off, "w-off");
    let (g, b) = (&good["route_fit"], &bad["route_fit"]);
    println!("route fit: the walk's own route {g}; moved 200 m north and 200 m east {b}");
    assert!(g["p90_m"].as_f64().unwrap() < 20.0, "{g}");
    assert!(g["within_25m"].as_f64().unwrap() > 0.95, "{g}");
    assert!(b["median_m"].as_f64().unwrap() > 150.0, "{b}");
    assert!(b["within_25m"].as_f64().unwrap() < 0.05, "{b}");
    let reasons = |q: &serde_json::Value| -> Vec<String> {
        q["reasons"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_str().unwrap().to_string())
            .collect()
    };
    assert!(
        !reasons(&good)
            .iter()
            .any(|r| r.contains("route in directions.json")),
        "{good}"
    );
    assert!(
        reasons(&bad)
            .iter()
            .any(|r| r.starts_with("the route in directions.json is")),
        "{bad}"
    );
    assert_ne!(bad["verdict"], "good");
    // The limit is a flag like the others: raised, the shifted route passes.
    let o = run(&[
        "qa",
        d.path().join("w-off").to_str().unwrap(),
        "--json",
        "--qa-route-fit-review",
        "500",
    ]);
    let q: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(!reasons(&q["sessions"][0])
        .iter()
        .any(|r| r.contains("route in directions.json")));
}
