//! Real exports as the apps write them (issue 11): every usable export imports and labels with
//! default flags; the others are refused with one line naming the cause and the fix. The
//! exports are written from canonical sessions by tests/tools/make_phyphox.py and
//! make_sensorlogger.py in the apps' real layouts, one option per cause; the real Sensor Logger
//! mall walk comes from ../shared/realdata.

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::Output;

fn tool(script: &str, args: &[&str]) {
    let o = std::process::Command::new("python3")
        .arg(root().join("tests/tools").join(script))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{script} {args:?}: {}", stderr(&o));
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `aigd import APP EXPORT -o OUT --scene … --environment ENV EXTRA…`
fn import(app: &str, export: &Path, out: &Path, env: &str, extra: &[&str]) -> Output {
    let mut a = vec![
        "import",
        app,
        s(export),
        "-o",
        s(out),
        "--scene",
        "walk",
        "--environment",
        env,
    ];
    a.extend_from_slice(extra);
    run(&a)
}

/// `import` with `--json`, asserted to succeed; its summary.
fn import_json(
    app: &str,
    export: &Path,
    out: &Path,
    env: &str,
    extra: &[&str],
) -> serde_json::Value {
    let mut a = extra.to_vec();
    a.push("--json");
    let o = import(app, export, out, env, &a);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(&stdout(&o)).unwrap()
}

/// `aigd label SESSION -o OUT --json EXTRA…`, asserted to succeed; its summary.
fn label_summary(session: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut a = vec!["label", s(session), "-o", s(out), "--json"];
    a.extend_from_slice(extra);
    let o = run(&a);
    assert!(
        o.status.success(),
        "label {}: {}",
        session.display(),
        stderr(&o)
    );
    serde_json::from_str(&stdout(&o)).unwrap()
}

/// As [`label_summary`], with the labels read back by the independent readers.
fn label(session: &Path, out: &Path, extra: &[&str]) -> (serde_json::Value, Vec<LabelRow>) {
    let v = label_summary(session, out, extra);
    let (rows, _) = read_labels(&out.join("labels.parquet"));
    (v, rows)
}

fn letters(rows: &[LabelRow]) -> String {
    rows.iter().map(|r| r.letter()).collect()
}

/// What a refusal prints: exit 1, one error line (and its fix), nothing written.
fn refused(o: &Output, out: &Path) -> String {
    assert_eq!(o.status.code(), Some(1), "{}", stderr(o));
    let e = stderr(o);
    let lines: Vec<&str> = e.trim().lines().collect();
    assert!(lines[0].starts_with("error: "), "{e}");
    assert!(
        lines[1..].iter().all(|l| l.starts_with("  fix: ")),
        "more than one error: {e}"
    );
    assert!(lines.len() <= 2, "{e}");
    assert!(!out.exists(), "{} was written", out.display());
    e
}

/// Clear frames labelled as the truth says, in percent of the clear frames that were labelled.
fn agreement(rows: &[LabelRow], truth: &Path) -> f64 {
    let have: std::collections::HashSet<u32> = rows.iter().map(|r| r.frame_index).collect();
    let truth: Vec<TruthRow> = read_truth(truth)
        .into_iter()
        .filter(|t| have.contains(&t.frame_index))
        .collect();
    let (a, n) = clear_agreement(rows, &truth);
    assert!(n > 50, "too few clear frames: {n}");
    100.0 * a as f64 / n as f64
}

/// An outdoor street walk with GPS and video, 100 Hz, with turns.
fn street(dir: &Path, seed: u64) -> PathBuf {
    synth(
        dir,
        seed,
        &[
            "--duration",
            "90",
            "--rate",
            "100",
            "--environment",
            "outdoor",
            "--scene",
            "street",
        ],
    )
}

fn env_of(session: &Path) -> String {
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(session.join("session.json")).unwrap()).unwrap();
    v["environment"].as_str().unwrap().to_string()
}

#[test]
fn every_importer_output_of_every_fixture_labels_and_ingests_unchanged() {
    let t = tempfile::tempdir().unwrap();
    let mut fixtures: Vec<PathBuf> = std::fs::read_dir(root().join("fixtures/sessions"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    fixtures.sort();
    assert!(fixtures.len() >= 5);
    let variants: [(&str, &str, &[&str]); 8] = [
        ("phyphox", "make_phyphox.py", &[]),
        (
            "phyphox",
            "make_phyphox.py",
            &["--no-magnetometer", "--nan-rows", "2"],
        ),
        (
            "phyphox",
            "make_phyphox.py",
            &["--pause", "8", "3", "--upside-down"],
        ),
        ("sensorlogger", "android", &["--camera"]),
        ("sensorlogger", "ios", &["--standardised", "no"]),
        (
            "sensorlogger",
            "ios",
            &["--standardised", "yes", "--mag-every", "3"],
        ),
        (
            "sensorlogger",
            "android",
            &["--no-magnetometer", "--only-total", "--legacy"],
        ),
        ("sensorlogger", "android", &["--mag-scale", "0.3"]),
    ];
    let work = t.path().join("work");
    let mut sessions = Vec::new();
    let mut sources = std::collections::BTreeMap::new();
    for f in &fixtures {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let env = env_of(f);
        for (k, (app, how, opts)) in variants.iter().enumerate() {
            let e = t.path().join(format!("{name}-{k}-export"));
            let mut args = vec![s(f), s(&e)];
            let script = if *app == "phyphox" {
                "make_phyphox.py"
            } else {
                args.push(how);
                "make_sensorlogger.py"
            };
            let has_video = f.join("clip.mp4").is_file();
            args.extend(opts.iter().filter(|o| has_video || **o != "--camera"));
            tool(script, &args);
            let out = t.path().join(format!("{name}-{k}"));
            let id = format!("{name}-{k}");
            let o = import(app, &e, &out, &env, &["--session-id", &id]);
            assert!(o.status.success(), "{name} {app} {opts:?}: {}", stderr(&o));
            let v = validate_session_json(&out.join("session.json"));
            assert!(v.status.success(), "{name} {opts:?}: {}", stderr(&v));
            let sum = label_summary(&out, &t.path().join(format!("{id}-labels")), &[]);
            assert!(
                sum["frames"].as_u64().unwrap() > 20,
                "{name} {opts:?}: {sum}"
            );
            *sources
                .entry(sum["heading_source"].as_str().unwrap().to_string())
                .or_insert(0) += 1;
            sessions.push(out);
        }
    }
    // The same sessions ingest, all in one run, with default flags.
    let mut a = vec!["ingest".to_string()];
    a.extend(sessions.iter().map(|p| s(p).to_string()));
    a.extend(["-o".into(), s(&work).into(), "--json".into()]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = run(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["failed"], 0);
    assert_eq!(r["sessions"].as_array().unwrap().len(), sessions.len());
    for sd in &sessions {
        let id = sd.file_name().unwrap().to_string_lossy();
        let rec: serde_json::Value =
            serde_json::from_slice(&std::fs::read(work.join(&*id).join("ingest.json")).unwrap())
                .unwrap();
        assert_eq!(rec["params"]["heading"], "auto", "{id}");
        assert!(
            ["fused", "gyro"].contains(&rec["heading_source"].as_str().unwrap()),
            "{rec}"
        );
    }
    // Both estimators were exercised: the exports without a usable magnetometer went gyro.
    println!(
        "heading sources over {} imports: {sources:?}",
        sessions.len()
    );
    assert_eq!(
        sources.get("gyro"),
        Some(&(3 * fixtures.len())),
        "{sources:?}"
    );
    assert_eq!(
        sources.get("fused"),
        Some(&(5 * fixtures.len())),
        "{sources:?}"
    );
}

#[test]
fn the_real_sensor_logger_mall_walk_imports_with_signs_and_labels_with_the_gyro() {
    needs_realdata!("sensorlogger-ronin-mall");
    let t = tempfile::tempdir().unwrap();
    let mall = realdata("sensorlogger-ronin-mall");
    let out = t.path().join("mall");
    let o = import(
        "sensorlogger",
        &mall,
        &out,
        "indoor",
        &["--signs", "android", "--json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["magnetometer"], false);
    assert_eq!(r["import"]["axes_source"], "flag");
    assert!(stderr(&o).contains("no Magnetometer.csv"), "{}", stderr(&o));
    let (g, gyro) = label(&out, &t.path().join("gyro"), &[]);
    assert_eq!(g["heading_source"], "gyro");
    assert_eq!(g["report"]["magnetometer"]["status"], "absent");
    let (_, os) = label(&out, &t.path().join("os"), &["--heading", "os"]);
    let (a, b) = (letters(&gyro), letters(&os));
    assert_eq!(a.len(), b.len());
    let same = a.chars().zip(b.chars()).filter(|(x, y)| x == y).count();
    let turns = |s: &str| s.chars().filter(|c| *c != 'F').count();
    let swapped = a
        .chars()
        .zip(b.chars())
        .filter(|p| matches!(p, ('L', 'R') | ('R', 'L')))
        .count();
    println!(
        "ronin mall, {} frames: gyro and os labels agree on {same} ({:.1}%); turn frames gyro {} os {}; LEFT/RIGHT swaps {swapped}",
        a.len(),
        100.0 * same as f64 / a.len() as f64,
        turns(&a),
        turns(&b)
    );
    assert!(a.len() > 400, "{}", a.len());
    assert!(turns(&a) > 40, "a figure-eight walk in a mall turns: {a}");
    // Two estimators that share no code but the labelling: they agree on most frames, and
    // where they differ it is by a frame at a turn's edge, not by direction.
    assert!(same as f64 >= 0.85 * a.len() as f64, "gyro {a}\nos   {b}");
    assert!(swapped * 10 < turns(&a), "gyro {a}\nos   {b}");
    // An explicit magnetic estimator is refused, with the reason.
    for m in ["fused", "compass"] {
        let o = run(&["label", s(&out), "-o", s(&t.path().join(m)), "--heading", m]);
        let e = refused(&o, &t.path().join(m));
        assert!(
            e.contains(&format!(
                "the magnetometer that --heading {m} needs is absent"
            )),
            "{e}"
        );
    }
}

/// Copies the real mall walk into `dir`, then empties or removes files as `edit` says.
fn mall_copy(dir: &Path, edit: &[(&str, Option<&str>)]) -> PathBuf {
    let mall = realdata("sensorlogger-ronin-mall");
    std::fs::create_dir_all(dir).unwrap();
    for e in std::fs::read_dir(&mall).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    for (name, text) in edit {
        match text {
            Some(t) => std::fs::write(dir.join(name), t).unwrap(),
            None => std::fs::remove_file(dir.join(name)).unwrap(),
        }
    }
    dir.to_path_buf()
}

/// Issue 25: the mall walk says nothing of its platform and has no magnetometer, but its
/// Orientation.csv does: the attitude agrees with Android's signs only, so it imports with
/// default flags and labels as with --signs android. Without Orientation.csv it stays refused,
/// naming what was missing; empty and header-only files count as absent; an empty gyroscope
/// is refused naming the file.
#[test]
fn the_mall_walk_gets_its_signs_from_its_attitude_and_empty_files_count_as_absent() {
    needs_realdata!("sensorlogger-ronin-mall");
    let t = tempfile::tempdir().unwrap();
    let mall = realdata("sensorlogger-ronin-mall");
    let out = t.path().join("auto");
    let r = import_json("sensorlogger", &mall, &out, "indoor", &[]);
    assert_eq!(r["import"]["axes_source"], "orientation", "{r}");
    assert_eq!(r["signs"]["signs"], "android", "{r}");
    let ev = &r["signs"]["evidence"];
    let (android, ios) = (
        ev["agreement"]["android"].as_f64().unwrap(),
        ev["agreement"]["ios"].as_f64().unwrap(),
    );
    println!(
        "mall attitude evidence: turning {:.1} s, agreement android {android:.4} ios {ios:.4}, gravity android {} ios {}",
        ev["turning_s"], ev["gravity"]["android"], ev["gravity"]["ios"]
    );
    assert!(android >= 0.8 && ios <= 0.3, "{ev}");
    assert!(ev["turning_s"].as_f64().unwrap() > 60.0, "{ev}");
    let v = validate_session_json(&out.join("session.json"));
    assert!(v.status.success(), "{}", stderr(&v));
    let flagged = t.path().join("flag");
    let o = import(
        "sensorlogger",
        &mall,
        &flagged,
        "indoor",
        &["--signs", "android"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["sensors.csv", "orientation.csv"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(flagged.join(f)).unwrap(),
            "{f}"
        );
    }
    let (_, a) = label(&out, &t.path().join("la"), &[]);
    let (_, b) = label(&flagged, &t.path().join("lb"), &[]);
    assert_eq!(a, b);
    // Without Orientation.csv nothing tells, and the refusal says what was missing.
    let bare = mall_copy(&t.path().join("bare"), &[("Orientation.csv", None)]);
    let e = refused(
        &import("sensorlogger", &bare, &t.path().join("o1"), "indoor", &[]),
        &t.path().join("o1"),
    );
    assert!(e.contains("sign convention is unknown"), "{e}");
    assert!(e.contains("no Metadata.csv says the platform"), "{e}");
    assert!(
        e.contains("there is no Orientation.csv for the attitude"),
        "{e}"
    );
    assert!(e.contains("pass --signs android"), "{e}");
    // Empty and header-only files are as if absent, and listed.
    let empty = mall_copy(
        &t.path().join("empty"),
        &[
            ("AccelerometerUncalibrated.csv", Some("")),
            ("Pedometer.csv", Some("")),
            ("Magnetometer.csv", Some("time,seconds_elapsed,z,y,x\n")),
        ],
    );
    let r = import_json("sensorlogger", &empty, &t.path().join("o2"), "indoor", &[]);
    assert_eq!(
        r["ignored"],
        serde_json::json!([
            {"file": "Magnetometer.csv", "reason": "a header and no rows"},
            {"file": "AccelerometerUncalibrated.csv", "reason": "empty (0 bytes)"},
            {"file": "Pedometer.csv", "reason": "empty (0 bytes)"}
        ]),
        "{r}"
    );
    assert_eq!(
        std::fs::read(t.path().join("o2/sensors.csv")).unwrap(),
        std::fs::read(out.join("sensors.csv")).unwrap()
    );
    let o = run(&[
        "-v",
        "import",
        "sensorlogger",
        s(&empty),
        "-o",
        s(&t.path().join("o3")),
        "--scene",
        "walk",
        "--environment",
        "indoor",
    ]);
    assert!(
        stderr(&o).contains("ignored Pedometer.csv: empty (0 bytes)"),
        "{}",
        stderr(&o)
    );
    // An empty gyroscope ends the chain: refused, naming the file as empty.
    let no_gyro = mall_copy(&t.path().join("nogyro"), &[("Gyroscope.csv", Some(""))]);
    let e = refused(
        &import(
            "sensorlogger",
            &no_gyro,
            &t.path().join("o4"),
            "indoor",
            &[],
        ),
        &t.path().join("o4"),
    );
    assert!(e.contains("nogyro/Gyroscope.csv: missing:"), "{e}");
    assert!(e.contains("Gyroscope.csv is empty (0 bytes)"), "{e}");
    assert!(!e.contains("missing column"), "{e}");
}

#[test]
fn a_sensor_logger_export_without_magnetometer_labels_with_the_gyro() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"), 21);
    let e = t.path().join("e");
    tool(
        "make_sensorlogger.py",
        &[
            s(&orig),
            s(&e),
            "android",
            "--no-magnetometer",
            "--only-total",
        ],
    );
    let out = t.path().join("o");
    let o = import("sensorlogger", &e, &out, "outdoor", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let head = std::fs::read_to_string(out.join("sensors.csv")).unwrap();
    assert!(
        head.starts_with("time,ax,ay,az,gx,gy,gz,steps\n"),
        "{}",
        &head[..60]
    );
    let (sum, rows) = label(&out, &t.path().join("l"), &[]);
    assert_eq!(sum["heading_source"], "gyro");
    // A relative heading: 0 at the first frame.
    let h0 = rows[0].heading_deg;
    assert!(!(1e-6..360.0 - 1e-6).contains(&h0), "{h0}");
    let pct = agreement(&rows, &orig.join("truth.csv"));
    println!("Sensor Logger without magnetometer: {pct:.1}% of clear frames right (gyro)");
    assert!(pct >= 95.0, "{pct}");
    // An iOS export without the standardisation flag and without a magnetometer cannot be
    // decided by the dip.
    let f = t.path().join("f");
    tool(
        "make_sensorlogger.py",
        &[
            s(&orig),
            s(&f),
            "ios",
            "--standardised",
            "absent",
            "--no-magnetometer",
        ],
    );
    let e = refused(
        &import("sensorlogger", &f, &t.path().join("o2"), "outdoor", &[]),
        &t.path().join("o2"),
    );
    assert!(
        e.contains("iOS export whose Metadata.csv does not say"),
        "{e}"
    );
}

#[test]
fn the_2021_sensor_logger_layout_imports_like_the_current_one() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"), 22);
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    tool("make_sensorlogger.py", &[s(&orig), s(&a), "android"]);
    tool(
        "make_sensorlogger.py",
        &[s(&orig), s(&b), "android", "--legacy"],
    );
    let head = std::fs::read_to_string(b.join("Gyroscope.csv")).unwrap();
    assert_eq!(head.lines().next(), Some("time,z,y,x"));
    let (oa, ob) = (t.path().join("oa"), t.path().join("ob"));
    assert!(import("sensorlogger", &a, &oa, "outdoor", &[])
        .status
        .success());
    let o = import("sensorlogger", &b, &ob, "outdoor", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(oa.join("sensors.csv")).unwrap(),
        std::fs::read(ob.join("sensors.csv")).unwrap()
    );
}

/// Issue 25: an iOS export without Metadata.csv and without a magnetometer (acceleration and
/// gravity negated, the attitude quaternion as the OS gives it) gets iOS signs from its
/// attitude; the same export with another walk's Orientation.csv, moved onto its clock, is
/// refused for lack of agreement; the 2021 layout's Metadata.csv gets iOS signs from its
/// recording time.
#[test]
fn an_export_that_says_nothing_gets_its_signs_from_its_attitude_or_its_recording_time() {
    let t = tempfile::tempdir().unwrap();
    let walk = street(&t.path().join("s"), 23);
    let ios = t.path().join("ios");
    let opts = ["--no-metadata", "--orientation", "--no-magnetometer"];
    let mut args = vec![s(&walk), s(&ios), "ios"];
    args.extend(opts);
    tool("make_sensorlogger.py", &args);
    let r = import_json("sensorlogger", &ios, &t.path().join("a"), "outdoor", &[]);
    assert_eq!(r["signs"]["signs"], "ios", "{r}");
    assert_eq!(r["import"]["axes_source"], "orientation", "{r}");
    let ev = &r["signs"]["evidence"];
    println!("synthetic iOS attitude evidence: {ev}");
    assert!(ev["agreement"]["ios"].as_f64().unwrap() >= 0.8, "{ev}");
    // The same walk as Android writes it, with --signs: the same sensors.csv.
    let android = t.path().join("android");
    tool(
        "make_sensorlogger.py",
        &[s(&walk), s(&android), "android", "--no-magnetometer"],
    );
    let b = t.path().join("b");
    assert!(import(
        "sensorlogger",
        &android,
        &b,
        "outdoor",
        &["--signs", "android"]
    )
    .status
    .success());
    let (sa, sb) = (
        std::fs::read_to_string(t.path().join("a/sensors.csv")).unwrap(),
        std::fs::read_to_string(b.join("sensors.csv")).unwrap(),
    );
    assert_eq!(sa.lines().count(), sb.lines().count());
    // Another walk's attitude, moved onto this export's clock, agrees with neither.
    let other = street(&t.path().join("s2"), 24);
    let ox = t.path().join("other");
    let mut args = vec![s(&other), s(&ox), "ios"];
    args.extend(opts);
    tool("make_sensorlogger.py", &args);
    let shift = first_cell::<i64>(&ios.join("Gyroscope.csv"))
        - first_cell::<i64>(&ox.join("Gyroscope.csv"));
    let text = std::fs::read_to_string(ox.join("Orientation.csv")).unwrap();
    let mut moved = String::new();
    for (k, line) in text.lines().enumerate() {
        if k == 0 {
            moved.push_str(line);
        } else {
            let (ns, rest) = line.split_once(',').unwrap();
            moved.push_str(&format!("{},{rest}", ns.parse::<i64>().unwrap() + shift));
        }
        moved.push('\n');
    }
    let swapped = t.path().join("swapped");
    std::fs::create_dir_all(&swapped).unwrap();
    for e in std::fs::read_dir(&ios).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, swapped.join(p.file_name().unwrap())).unwrap();
    }
    std::fs::write(swapped.join("Orientation.csv"), moved).unwrap();
    let out = t.path().join("c");
    let e = refused(
        &import("sensorlogger", &swapped, &out, "outdoor", &[]),
        &out,
    );
    assert!(e.contains("agrees with neither convention alone"), "{e}");
    // The 2021 layout: no appVersion, no standardisation column, a month of 00.
    let old = t.path().join("old");
    tool(
        "make_sensorlogger.py",
        &[
            s(&walk),
            s(&old),
            "ios",
            "--no-magnetometer",
            "--metadata-2021",
            "2021-00-12_21-15-35",
        ],
    );
    let r = import_json("sensorlogger", &old, &t.path().join("d"), "outdoor", &[]);
    assert_eq!(r["signs"]["signs"], "ios", "{r}");
    assert_eq!(r["import"]["axes_source"], "metadata", "{r}");
    assert!(
        r["signs"]["reason"]
            .as_str()
            .unwrap()
            .contains("recorded 2021-00-12_21-15-35"),
        "{r}"
    );
    assert_eq!(
        std::fs::read(t.path().join("d/sensors.csv")).unwrap(),
        std::fs::read(t.path().join("a/sensors.csv")).unwrap()
    );
}

#[test]
fn a_miscalibrated_magnetometer_falls_back_to_the_gyro_and_is_never_refused() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"), 23);
    // An Android export whose calibrated field reads about 15 µT.
    let e = t.path().join("e");
    tool(
        "make_sensorlogger.py",
        &[s(&orig), s(&e), "android", "--mag-scale", "0.3"],
    );
    let out = t.path().join("o");
    let r = import_json("sensorlogger", &e, &out, "outdoor", &[]);
    assert_eq!(r["import"]["axes"], "android");
    assert_eq!(r["import"]["axes_source"], "metadata");
    let l = t.path().join("l");
    let o = run(&["label", s(&out), "-o", s(&l)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let w = stderr(&o);
    assert!(
        w.contains("magnetometer unusable: median |B| is 1") && w.contains("outside the 25–70 µT"),
        "{w}"
    );
    assert!(
        stdout(&o).contains("heading gyro (magnetometer unusable)"),
        "{}",
        stdout(&o)
    );
    let (rows, meta) = read_labels(&l.join("labels.parquet"));
    assert_eq!(meta["report"]["heading_source"], "gyro");
    assert_eq!(meta["params"]["heading"], "auto");
    let pct = agreement(&rows, &orig.join("truth.csv"));
    println!("15 µT magnetometer: {pct:.1}% of clear frames right (gyro)");
    assert!(pct >= 95.0, "{pct}");
    let o = run(&[
        "label",
        s(&out),
        "-o",
        s(&t.path().join("f")),
        "--heading",
        "fused",
    ]);
    let e = refused(&o, &t.path().join("f"));
    assert!(
        e.contains("the magnetometer that --heading fused needs is unusable (median |B| is"),
        "{e}"
    );
    // A field with the wrong sign: the dip contradicts Metadata.csv. Metadata.csv is trusted,
    // the import warns, and the labeller finds the field pointing up at a northern latitude.
    let f = t.path().join("f-export");
    tool(
        "make_sensorlogger.py",
        &[s(&orig), s(&f), "android", "--mag-scale", "-1"],
    );
    let out2 = t.path().join("o2");
    let o = import("sensorlogger", &f, &out2, "outdoor", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the magnetometer is suspect"),
        "{}",
        stderr(&o)
    );
    let o = run(&["label", s(&out2), "-o", s(&t.path().join("l2"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("the field points up"), "{}", stderr(&o));
    assert!(stdout(&o).contains("heading gyro"), "{}", stdout(&o));
}

#[test]
fn phyphox_pauses_keep_their_real_gap_and_repeated_fixes_are_dropped() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"), 24);
    let e = t.path().join("e");
    tool(
        "make_phyphox.py",
        &[
            s(&orig),
            s(&e),
            "--pause",
            "30",
            "20",
            "--repeat-location",
            "--nan-rows",
            "3",
        ],
    );
    let out = t.path().join("o");
    let r = import_json("phyphox", &e, &out, "outdoor", &[]);
    assert_eq!(r["pauses"], 1, "{r}");
    assert!((r["paused_s"].as_f64().unwrap() - 20.0).abs() < 1e-3, "{r}");
    assert_eq!(r["gps_disordered"], 2, "{r}");
    assert_eq!(r["nan_rows"]["Gyroscope.csv"], 3, "{r}");
    assert_eq!(r["gaps"], 1, "{r}");
    assert_eq!(r["import"]["axes_source"], "app");
    // Every imported sample keeps the time it was recorded at.
    let times = |p: &Path| -> Vec<f64> {
        std::fs::read_to_string(p.join("sensors.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect()
    };
    let (got, want) = (times(&out), times(&orig));
    let t0 = want[0];
    let kept: Vec<f64> = want
        .iter()
        .copied()
        .filter(|t| !(t0 + 30.0..t0 + 50.0).contains(t))
        .collect();
    assert_eq!(got.len(), kept.len());
    for (g, w) in got.iter().zip(&kept) {
        assert!((g - w).abs() < 2e-5, "{g} vs {w}");
    }
    // No label window straddles the pause, and the rest label as the truth says.
    let (_, rows) = label(&out, &t.path().join("l"), &[]);
    for r in &rows {
        assert!(
            r.t + 1.0 < t0 + 30.0 || r.t + 0.5 > t0 + 50.0,
            "frame {} at +{:.1} s has a window in the pause",
            r.frame_index,
            r.t - t0
        );
    }
    let pct = agreement(&rows, &orig.join("truth.csv"));
    println!(
        "phyphox with a 20 s pause: {pct:.1}% of clear frames right, {} frames",
        rows.len()
    );
    assert!(pct >= 95.0, "{pct}");
}

#[test]
fn phyphox_without_meta_imports_at_a_placeholder_start_that_no_video_can_use() {
    let t = tempfile::tempdir().unwrap();
    let src = root().join("fixtures/sessions/synth-11");
    let e = t.path().join("e");
    tool("make_phyphox.py", &[s(&src), s(&e), "--no-meta"]);
    let out = t.path().join("o");
    let o = import("phyphox", &e, &out, "indoor", &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("no meta/time.csv and no --start-time"),
        "{}",
        stderr(&o)
    );
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["start_source"], "placeholder");
    assert_eq!(r["start_time"], 1.0e9);
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("session.json")).unwrap()).unwrap();
    assert_eq!(meta["start_time_known"], false);
    let (_, rows) = label(&out, &t.path().join("l"), &[]);
    assert!((rows[0].t - 1.0e9).abs() < 1.0, "{}", rows[0].t);
    // The same labels as at the real start.
    let (_, real) = label(&src, &t.path().join("real"), &[]);
    assert_eq!(letters(&rows), letters(&real));
    // A video added by hand cannot be aligned to a placeholder.
    std::fs::copy(
        root().join("fixtures/sessions/synth-12/clip.mp4"),
        out.join("clip.mp4"),
    )
    .unwrap();
    let mut m = meta.clone();
    m["video"] = serde_json::json!({"path": "clip.mp4", "start_time": 1.0e9});
    std::fs::write(out.join("session.json"), m.to_string()).unwrap();
    let o = run(&["label", s(&out), "-o", s(&t.path().join("v"))]);
    let e = refused(&o, &t.path().join("v"));
    assert!(
        e.contains("start_time_known is false") && e.contains("--start-time"),
        "{e}"
    );
}

#[test]
fn an_upside_down_phone_labels_like_an_upright_one() {
    let t = tempfile::tempdir().unwrap();
    let src = root().join("fixtures/sessions/synth-11");
    let (up, down) = (t.path().join("up"), t.path().join("down"));
    tool("make_phyphox.py", &[s(&src), s(&up)]);
    tool("make_phyphox.py", &[s(&src), s(&down), "--upside-down"]);
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    assert!(import("phyphox", &up, &a, "indoor", &[]).status.success());
    let o = import("phyphox", &down, &b, "indoor", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, ra) = label(&a, &t.path().join("la"), &[]);
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(b.join("session.json")).unwrap()).unwrap();
    assert_eq!(meta["import"]["app"], "phyphox");
    assert_eq!(meta["import"]["axes"], "android");
    let (sb, rb) = label(&b, &t.path().join("lb"), &[]);
    assert_eq!(sb["report"]["forward_axis"], "-z");
    assert_eq!(letters(&ra), letters(&rb));
    assert!(letters(&ra).contains('L') && letters(&ra).contains('R'));
    // The same rows in a session without an import record are still questioned.
    let bare = t.path().join("bare");
    std::fs::create_dir(&bare).unwrap();
    std::fs::copy(b.join("sensors.csv"), bare.join("sensors.csv")).unwrap();
    std::fs::write(bare.join("session.json"), SESSION_JSON).unwrap();
    let o = run(&["label", s(&bare), "-o", s(&t.path().join("lc"))]);
    let e = refused(&o, &t.path().join("lc"));
    assert!(e.contains("the up axis is -y"), "{e}");
}

#[test]
fn custom_phyphox_experiments_and_slow_recordings_are_refused_with_the_reason() {
    let t = tempfile::tempdir().unwrap();
    let src = root().join("fixtures/sessions/synth-12");
    let e = t.path().join("e");
    tool("make_phyphox.py", &[s(&src), s(&e), "--custom"]);
    let out = t.path().join("o");
    let msg = refused(&import("phyphox", &e, &out, "indoor", &[]), &out);
    assert!(
        msg.contains("Accelerometer.csv: missing: a phyphox export needs Accelerometer.csv")
            && msg.contains("(the export has ")
            && msg.contains("custom phyphox experiment"),
        "{msg}"
    );
    // Renamed to the expected file, the headers without units are named instead.
    std::fs::rename(e.join("Acceleration.csv"), e.join("Accelerometer.csv")).unwrap();
    let msg = refused(&import("phyphox", &e, &out, "indoor", &[]), &out);
    assert!(
        msg.contains("Accelerometer.csv:1:") && msg.contains("carries no unit"),
        "{msg}"
    );
    // 5 Hz: two or three samples per 0.5 s window.
    let slow = synth(
        &t.path().join("slow"),
        31,
        &["--rate", "5", "--duration", "40"],
    );
    let o = run(&["label", s(&slow), "-o", s(&t.path().join("l"))]);
    let msg = refused(&o, &t.path().join("l"));
    assert!(
        msg.contains("at a median sampling rate of 5.0")
            && msg.contains("record at 8 Hz or faster"),
        "{msg}"
    );
    // …which a longer window resolves.
    assert!(run(&[
        "label",
        s(&slow),
        "-o",
        s(&t.path().join("l")),
        "--window",
        "1"
    ])
    .status
    .success());
}

#[test]
fn a_500_hz_gyroscope_beside_100_hz_sensors_imports_and_labels() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"), 25);
    let e = t.path().join("e");
    tool(
        "make_sensorlogger.py",
        &[s(&orig), s(&e), "android", "--gyro-upsample", "5"],
    );
    let out = t.path().join("o");
    let r = import_json("sensorlogger", &e, &out, "outdoor", &[]);
    let rate = r["rate_hz"].as_f64().unwrap();
    assert!((480.0..520.0).contains(&rate), "{rate}");
    let (sum, rows) = label(&out, &t.path().join("l"), &[]);
    assert_eq!(sum["heading_source"], "fused");
    let pct = agreement(&rows, &orig.join("truth.csv"));
    println!("500 Hz gyroscope: {pct:.1}% of clear frames right");
    assert!(pct >= 95.0, "{pct}");
}

/// An iOS export with the gravity sensor off: the uncalibrated accelerometer (in g, with
/// gravity) stands in for Accelerometer.csv + Gravity.csv.
#[test]
fn an_ios_export_without_gravity_uses_the_uncalibrated_accelerometer() {
    let t = tempfile::tempdir().unwrap();
    let orig = street(&t.path().join("s"), 26);
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    tool(
        "make_sensorlogger.py",
        &[s(&orig), s(&a), "ios", "--standardised", "no"],
    );
    tool(
        "make_sensorlogger.py",
        &[
            s(&orig),
            s(&b),
            "ios",
            "--standardised",
            "no",
            "--no-gravity",
            "--raw-accelerometer",
        ],
    );
    assert!(!b.join("Gravity.csv").exists());
    let (oa, ob) = (t.path().join("oa"), t.path().join("ob"));
    assert!(import("sensorlogger", &a, &oa, "outdoor", &[])
        .status
        .success());
    let r = import_json("sensorlogger", &b, &ob, "outdoor", &[]);
    assert_eq!(
        r["sources"][2]["file"], "AccelerometerUncalibrated.csv",
        "{r}"
    );
    let rows = |p: &Path| -> Vec<Vec<f64>> {
        std::fs::read_to_string(p.join("sensors.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect()
    };
    let (ra, rb) = (rows(&oa), rows(&ob));
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(&rb) {
        for (p, q) in x.iter().zip(y) {
            assert!((p - q).abs() <= 2e-5 * q.abs().max(1.0), "{x:?} vs {y:?}");
        }
    }
}

/// A real iOS export holding only the uncalibrated streams, with no Metadata.csv
/// (tests/data/sensorlogger-ios-uncalibrated, MIT; see its SOURCE.txt).
#[test]
fn a_real_ios_export_with_only_uncalibrated_streams_imports_with_signs() {
    let t = tempfile::tempdir().unwrap();
    let e = root().join("tests/data/sensorlogger-ios-uncalibrated");
    let out = t.path().join("o");
    let msg = refused(
        &import("sensorlogger", &e, &out, "indoor", &["--session-id", "sx"]),
        &out,
    );
    assert!(
        msg.contains("no Metadata.csv says the platform") && msg.contains("--signs ios"),
        "{msg}"
    );
    let o = import(
        "sensorlogger",
        &e,
        &out,
        "indoor",
        &["--session-id", "sx", "--signs", "ios", "--json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("taken as g and converted"),
        "{}",
        stderr(&o)
    );
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let files: Vec<&str> = r["sources"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["file"].as_str().unwrap())
        .collect();
    assert_eq!(
        files,
        [
            "GyroscopeUncalibrated.csv",
            "MagnetometerUncalibrated.csv",
            "AccelerometerUncalibrated.csv"
        ]
    );
    // iOS signs negated, g converted: the up axis reads about +9.8 (the phone lay face up).
    let rows: Vec<Vec<f64>> = std::fs::read_to_string(out.join("sensors.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .take(50)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let az = rows.iter().map(|r| r[3]).sum::<f64>() / rows.len() as f64;
    assert!((8.5..10.5).contains(&az), "{az}");
    // The raw field (about 600 µT with the phone's own offset) is unusable, so the gyro labels.
    let (sum, _) = label(&out, &t.path().join("l"), &[]);
    assert_eq!(sum["heading_source"], "gyro");
    let m = &sum["report"]["magnetometer"];
    assert_eq!(m["status"], "unusable");
    assert!(m["median_ut"].as_f64().unwrap() > 500.0, "{m}");
}

/// A Location.csv without the columns aigd needs costs the GPS, not the recording.
#[test]
fn an_unreadable_location_csv_costs_only_the_gps() {
    let t = tempfile::tempdir().unwrap();
    let src = root().join("fixtures/sessions/synth-13");
    let (p, l) = (t.path().join("p"), t.path().join("l"));
    tool("make_phyphox.py", &[s(&src), s(&p)]);
    tool("make_sensorlogger.py", &[s(&src), s(&l), "android"]);
    // Keep only the first three columns of each Location.csv (time and position, no accuracy).
    for f in [p.join("Location.csv"), l.join("Location.csv")] {
        let text = std::fs::read_to_string(&f).unwrap();
        let cut: String = text
            .lines()
            .map(|r| r.split(',').take(3).collect::<Vec<_>>().join(",") + "\n")
            .collect();
        std::fs::write(&f, cut).unwrap();
    }
    for (app, e) in [("phyphox", &p), ("sensorlogger", &l)] {
        let out = t.path().join(format!("{app}-out"));
        let o = import(app, e, &out, "outdoor", &[]);
        assert!(o.status.success(), "{app}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("GPS is not imported (the recording is)"),
            "{app}: {}",
            stderr(&o)
        );
        assert!(!out.join("gps.csv").exists());
        label_summary(&out, &t.path().join(format!("{app}-labels")), &[]);
    }
}

/// Issue 25, phyphox: an empty or header-only CSV counts as absent as in Sensor Logger; an
/// empty gyroscope is refused naming the file as empty.
#[test]
fn phyphox_empty_files_count_as_absent() {
    needs_realdata!("phyphox-hallway-loop");
    let t = tempfile::tempdir().unwrap();
    let src = realdata("phyphox-hallway-loop");
    let copy = |name: &str, edit: &[(&str, &str)]| {
        let d = t.path().join(name);
        std::fs::create_dir_all(&d).unwrap();
        for e in std::fs::read_dir(&src).unwrap() {
            let p = e.unwrap().path();
            std::fs::copy(&p, d.join(p.file_name().unwrap())).unwrap();
        }
        for (f, text) in edit {
            std::fs::write(d.join(f), text).unwrap();
        }
        d
    };
    let header = std::fs::read_to_string(src.join("Magnetometer.csv")).unwrap();
    let header = format!("{}\n", header.lines().next().unwrap());
    let e = copy(
        "nomag",
        &[("Magnetometer.csv", &header), ("Location.csv", "")],
    );
    let start = ["--start-time", "1700000000"];
    let mut extra = start.to_vec();
    extra.push("--json");
    let o = import("phyphox", &e, &t.path().join("a"), "indoor", &extra);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(
        r["ignored"],
        serde_json::json!([
            {"file": "Magnetometer.csv", "reason": "a header and no rows"},
            {"file": "Location.csv", "reason": "empty (0 bytes)"}
        ]),
        "{r}"
    );
    assert_eq!(r["magnetometer"], false, "{r}");
    assert_eq!(r["gps_fixes"], 0, "{r}");
    assert_eq!(r["warning_details"][0]["kind"], "no_magnetometer", "{r}");
    let e = copy("nogyro", &[("Gyroscope.csv", "")]);
    let out = t.path().join("b");
    let err = refused(&import("phyphox", &e, &out, "indoor", &start), &out);
    assert!(err.contains("nogyro/Gyroscope.csv: missing:"), "{err}");
    assert!(err.contains("Gyroscope.csv is empty (0 bytes)"), "{err}");
}
