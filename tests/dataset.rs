//! `aigd split`, `aigd validate` and `aigd stats` end to end, with the independent readers:
//! pyarrow, DuckDB, Python `mcap` (CRCs validated) with mcap-protobuf-support, Hugging Face
//! `datasets`, and jsonschema for the manifest.

mod common;
use common::*;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Synthesises `count` sessions of `secs` with video in `scene`, seeds from `seed`.
fn sessions(dir: &Path, seed: u64, count: u32, secs: u32, scene: &str, env: &str) {
    ok(&[
        "synth",
        "-o",
        dir.to_str().unwrap(),
        "--seed",
        &seed.to_string(),
        "--count",
        &count.to_string(),
        "--duration",
        &secs.to_string(),
        "--video",
        "--scene",
        scene,
        "--environment",
        env,
    ]);
}

fn ingest(sessions_dir: &Path, work: &Path) {
    let mut args = vec!["ingest".to_string()];
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(sessions_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    dirs.sort();
    args.extend(dirs.iter().map(|d| d.to_str().unwrap().to_string()));
    args.extend(["-o".into(), work.to_str().unwrap().into()]);
    let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    ok(&a);
}

/// Six indoor scenes (two sessions each) and two outdoor scenes (two and one), 60 s each,
/// ingested once for the whole file.
fn corpus() -> &'static Path {
    static C: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let c = C.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let s = t.path().join("sessions");
        for i in 0..6u64 {
            sessions(&s, 10 + 10 * i, 2, 60, &format!("hall {i}"), "indoor");
        }
        sessions(&s, 100, 2, 60, "street A", "outdoor");
        sessions(&s, 200, 1, 60, "street B", "outdoor");
        let work = t.path().join("work");
        ingest(&s, &work);
        (t, work)
    });
    &c.1
}

fn split(work: &Path, out: &Path, extra: &[&str]) -> String {
    let mut a = vec!["split", work.to_str().unwrap(), "-o", out.to_str().unwrap()];
    a.extend_from_slice(extra);
    ok(&a)
}

fn manifest(ds: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(ds.join("manifest.json")).unwrap()).unwrap()
}

fn validate(ds: &Path) -> (bool, Value) {
    let o = run(&["validate", ds.to_str().unwrap(), "--json"]);
    let code = o.status.code();
    assert!(
        code == Some(0) || code == Some(1),
        "exit {code:?}: {}",
        stderr(&o)
    );
    let v: Value = serde_json::from_str(&stdout(&o)).expect("validate --json prints JSON");
    assert_eq!(v["ok"].as_bool(), Some(code == Some(0)));
    follows_validate_schema(&v);
    (code == Some(0), v)
}

/// Every report follows schemas/validate.schema.json: each violation has its kind's fields, and
/// its sentence is the one printed.
fn follows_validate_schema(v: &Value) {
    let f = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(f.path(), v.to_string()).unwrap();
    let schema = root().join("schemas/validate.schema.json");
    let r = reader("validate_json.py", &[&schema, f.path()]);
    assert!(r.status.success(), "{v}: {}", stderr(&r));
}

fn problems(v: &Value) -> Vec<String> {
    v["violations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| {
            format!(
                "{}: {}",
                x["file"].as_str().unwrap(),
                x["problem"].as_str().unwrap()
            )
        })
        .collect()
}

fn py(script: &str, args: &[&Path]) -> Value {
    let o = reader(script, args);
    assert!(o.status.success(), "{script} failed: {}", stderr(&o));
    serde_json::from_str(&stdout(&o)).unwrap()
}

/// Every file of a tree with its bytes, by relative path.
fn tree(root: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(root, root, &mut out);
    out
}

fn copy_tree(from: &Path, to: &Path) {
    for (rel, bytes) in tree(from) {
        let p = to.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    }
}

/// One dataset of the corpus, split once.
fn dataset() -> &'static Path {
    static D: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let d = D.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let ds = t.path().join("ds");
        split(corpus(), &ds, &["--seed", "7"]);
        (t, ds)
    });
    &d.1
}

#[test]
fn split_validates_and_independent_readers_agree() {
    let ds = dataset();
    let m = manifest(ds);
    let (good, rep) = validate(ds);
    assert!(good, "{:?}", problems(&rep));
    assert!(rep["checked"]["mcap_files"].as_u64().unwrap() == 15);
    let human = ok(&["validate", ds.to_str().unwrap()]);
    assert!(human.starts_with("ok: "), "{human}");
    // The manifest against its JSON Schema.
    let o = reader(
        "validate_json.py",
        &[
            &root().join("schemas/manifest.schema.json"),
            &ds.join("manifest.json"),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // Column contracts, read by pyarrow, DuckDB and polars.
    for sp in ["train", "val", "test"] {
        for (file, schema) in [
            ("examples.parquet", "schemas/examples.parquet.json"),
            ("frames.parquet", "schemas/frames.parquet.json"),
        ] {
            let o = reader(
                "check_table.py",
                &[&ds.join(sp).join(file), &root().join(schema)],
            );
            assert!(o.status.success(), "{sp}/{file}: {}", stderr(&o));
        }
    }
    let r = py("check_dataset.py", &[ds]);
    let mut total = 0;
    for sp in ["train", "val", "test"] {
        let (got, want) = (&r["splits"][sp], &m["splits"][sp]);
        assert_eq!(got["examples"], want["examples"], "{sp}");
        assert_eq!(got["frames"], want["frames"], "{sp}");
        for c in ["left", "right", "front", "multi"] {
            assert_eq!(got[c], want["classes"][c], "{sp} {c}");
        }
        total += want["examples"].as_u64().unwrap();
        assert!(want["examples"].as_u64().unwrap() > 0, "{sp} is empty");
    }
    assert_eq!(r["total_examples"].as_u64(), Some(total));
    assert_eq!(r["unresolved_context"].as_u64(), Some(0));
    // No scene in two splits, as DuckDB sees all splits at once.
    let scenes = r["scenes"].as_object().unwrap();
    assert_eq!(scenes.len(), 8);
    for (scene, by) in scenes {
        assert_eq!(by.as_object().unwrap().len(), 1, "scene {scene} in {by}");
    }
    // Every MCAP message decoded; counts agree with the Parquet side.
    for s in m["sessions"].as_array().unwrap() {
        let f = &r["mcap"][s["mcap"].as_str().unwrap()];
        assert_eq!(f["topics"]["/camera/gray"], s["frames"], "{s}");
        assert_eq!(f["topics"]["/labels"], s["examples"], "{s}");
        assert_eq!(f["bad_images"].as_u64(), Some(0));
        assert_eq!(f["metadata"]["session"]["session_id"], s["session_id"]);
        assert_eq!(f["metadata"]["session"]["split"], s["split"]);
        assert_eq!(f["metadata"]["scene"]["scene"], s["scene"]);
        let outdoor = s["environment"] == "outdoor";
        let gps = f["topics"]["/gps"].as_u64().unwrap_or(0);
        let intent = f["topics"]["/intent"].as_u64().unwrap_or(0);
        assert_eq!(outdoor, gps > 0, "{s}: {gps} GPS messages");
        assert_eq!(outdoor, intent > 0, "{s}: {intent} intent messages");
    }
    // Examples: context is the 10 previous frames; outdoor ones carry intent for all of them.
    let ex = read_examples(&ds.join("train/examples.parquet"));
    let fi = ex["frame_index"].as_array().unwrap();
    for (i, ctx) in ex["context"].as_array().unwrap().iter().enumerate() {
        let k = fi[i].as_u64().unwrap();
        let want: Vec<u64> = (k - 10..k).collect();
        let got: Vec<u64> = ctx
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .collect();
        assert_eq!(got, want, "row {i}");
        let env = ex["environment"][i].as_str().unwrap();
        let ci = &ex["context_intent"][i];
        if env == "indoor" {
            assert!(ci.is_null() && ex["intent"][i].is_null());
        } else {
            assert_eq!(ci.as_array().map(|a| a.len()), Some(10));
        }
    }
}

fn read_examples(p: &Path) -> Value {
    py(
        "check_table.py",
        &[p, &root().join("schemas/examples.parquet.json")],
    )["columns"]
        .clone()
}

#[test]
fn hugging_face_datasets_loads_the_splits_by_name() {
    let ds = dataset();
    let m = manifest(ds);
    let cache = tempfile::tempdir().unwrap();
    let r = py("check_hf.py", &[ds, cache.path()]);
    for sp in ["train", "val", "test"] {
        assert_eq!(r["examples"][sp], m["splits"][sp]["examples"]);
        assert_eq!(r["frames"][sp], m["splits"][sp]["frames"]);
    }
    assert_eq!(r["image"], serde_json::json!(["L", 128, 128]));
    assert_eq!(r["context_len"], 10);
    // The UTC timestamp column is declared as a timestamp, not read as a number.
    assert_eq!(r["features"]["timestamp"], "Value('timestamp[ns, tz=UTC]')");
}

#[test]
fn same_seed_same_bytes_and_ratios_are_the_best_achievable() {
    let t = tempfile::tempdir().unwrap();
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    split(corpus(), &a, &["--seed", "7", "--jobs", "1"]);
    split(corpus(), &b, &["--seed", "7", "--jobs", "2"]);
    let (ta, tb) = (tree(&a), tree(&b));
    assert_eq!(ta.keys().collect::<Vec<_>>(), tb.keys().collect::<Vec<_>>());
    for (k, v) in &ta {
        assert!(v == &tb[k], "{k} differs between two runs");
    }
    assert_eq!(ta.len(), 15 + 6 + 2);
    let m = manifest(&a);
    for (env, r) in m["ratios"].as_object().unwrap() {
        assert_eq!(r["method"], "exhaustive");
        assert_eq!(r["best_is_exact"], true);
        let (got, best) = (
            r["achieved_max_dev_pp"].as_f64().unwrap(),
            r["best_max_dev_pp"].as_f64().unwrap(),
        );
        assert!(got <= best + 1e-9, "{env}: {got} vs best {best}");
    }
    // Six equal indoor scenes: 4 / 1 / 1 is the closest to 60:20:20.
    let ind = &m["ratios"]["indoor"]["achieved"];
    let shares: Vec<f64> = ind
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (shares[0] - 4.0 / 6.0).abs() < 1e-9 && (shares[1] - 1.0 / 6.0).abs() < 1e-9,
        "{shares:?}"
    );
}

#[test]
fn pins_from_assign_are_kept_and_bad_pins_are_listed() {
    let t = tempfile::tempdir().unwrap();
    let pins = t.path().join("pins.csv");
    std::fs::write(
        &pins,
        "scene,split\nhall 0,test\nhall 1,test\nstreet A,val\n",
    )
    .unwrap();
    let ds = t.path().join("ds");
    split(corpus(), &ds, &["--assign", pins.to_str().unwrap()]);
    let m = manifest(&ds);
    assert_eq!(m["params"]["pins"], 3);
    for sc in m["scenes"].as_array().unwrap() {
        let want = match sc["scene"].as_str().unwrap() {
            "hall 0" | "hall 1" => Some("test"),
            "street A" => Some("val"),
            _ => None,
        };
        if let Some(w) = want {
            assert_eq!(sc["splits"], serde_json::json!([w]), "{sc}");
            assert_eq!(sc["pinned"], true);
        } else {
            assert_eq!(sc["pinned"], false);
        }
    }
    assert!(validate(&ds).0);

    std::fs::write(
        &pins,
        "scene,split\nhall 0,testing\nno such hall,val\nhall 2,train\nhall 2,val\n",
    )
    .unwrap();
    let bad = t.path().join("bad");
    let o = run(&[
        "split",
        corpus().to_str().unwrap(),
        "-o",
        bad.to_str().unwrap(),
        "--assign",
        pins.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("pins.csv:2:2")
            && e.contains("split is \"testing\", expected one of train, val, test"),
        "{e}"
    );
    assert!(
        e.contains("pins.csv:3:1")
            && e.contains("scene is \"no such hall\", expected a scene of the inputs"),
        "{e}"
    );
    assert!(
        e.contains("pins.csv:5")
            && e.contains("split of scene \"hall 2\" is val, but an earlier line pins it to train"),
        "{e}"
    );
    assert!(!bad.exists());
    std::fs::write(&pins, "session_id,split\nsynth-10,test\n").unwrap();
    let o = run(&[
        "split",
        corpus().to_str().unwrap(),
        "-o",
        bad.to_str().unwrap(),
        "--assign",
        pins.to_str().unwrap(),
    ]);
    assert!(
        stderr(&o).contains("expected \"scene,split\""),
        "{}",
        stderr(&o)
    );
}

#[test]
fn group_session_lets_a_scene_span_splits_and_is_recorded() {
    let t = tempfile::tempdir().unwrap();
    let pins = t.path().join("park.csv");
    // The paper's park: some of its videos train, the rest test.
    std::fs::write(&pins, "session_id,split\nsynth-10,train\nsynth-11,test\n").unwrap();
    let ds = t.path().join("ds");
    split(
        corpus(),
        &ds,
        &["--group", "session", "--assign", pins.to_str().unwrap()],
    );
    let m = manifest(&ds);
    assert_eq!(m["params"]["group"], "session");
    let hall0 = m["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["scene"] == "hall 0")
        .unwrap();
    assert_eq!(hall0["splits"], serde_json::json!(["train", "test"]));
    let (good, rep) = validate(&ds);
    assert!(good, "{:?}", problems(&rep));
}

#[test]
fn pad_keeps_the_first_frames_with_the_first_frame_repeated() {
    let t = tempfile::tempdir().unwrap();
    let ds = t.path().join("ds");
    split(corpus(), &ds, &["--pad"]);
    let m = manifest(&ds);
    assert_eq!(m["params"]["pad"], true);
    assert_eq!(m["dropped"]["no_context"], 0);
    let plain = manifest(dataset());
    let n = |m: &Value| -> u64 {
        ["train", "val", "test"]
            .iter()
            .map(|s| m["splits"][s]["examples"].as_u64().unwrap())
            .sum()
    };
    assert_eq!(
        n(&m),
        n(&plain) + plain["dropped"]["no_context"].as_u64().unwrap()
    );
    assert_eq!(plain["dropped"]["no_context"].as_u64().unwrap(), 10 * 15);
    assert!(validate(&ds).0);
    let ex = read_examples(&ds.join("train/examples.parquet"));
    let first = ex["frame_index"][0].as_u64().unwrap();
    assert_eq!(ex["context"][0], serde_json::json!(vec![first; 10]));
}

#[test]
fn existing_dataset_is_kept_without_force() {
    let t = tempfile::tempdir().unwrap();
    let ds = t.path().join("ds");
    split(corpus(), &ds, &[]);
    let before = tree(&ds);
    let o = run(&[
        "split",
        corpus().to_str().unwrap(),
        "-o",
        ds.to_str().unwrap(),
        "--seed",
        "3",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("already exists; pass --force"),
        "{}",
        stderr(&o)
    );
    assert!(tree(&ds) == before);
    split(corpus(), &ds, &["--force", "--seed", "3"]);
    assert_eq!(manifest(&ds)["params"]["seed"], 3);
    // Nothing left beside it.
    let names: Vec<String> = std::fs::read_dir(t.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["ds"]);
}

fn corrupted(name: &str) -> (tempfile::TempDir, PathBuf) {
    let t = tempfile::tempdir().unwrap();
    let ds = t.path().join(name);
    copy_tree(dataset(), &ds);
    assert!(validate(&ds).0);
    (t, ds)
}

fn corrupt(args: &[&str]) {
    let o = std::process::Command::new("python3")
        .arg(root().join("tests/readers/corrupt.py"))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
}

fn assert_caught(ds: &Path, needle: &str) {
    let (good, rep) = validate(ds);
    let p = problems(&rep);
    assert!(!good, "not caught: {needle}");
    assert!(
        p.iter().any(|x| x.contains(needle)),
        "{needle:?} not in {p:#?}"
    );
    let o = run(&["validate", ds.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains(needle));
}

#[test]
fn validate_catches_a_flipped_byte() {
    let (_t, ds) = corrupted("flip");
    let p = ds.join("train/frames.parquet");
    let mut b = std::fs::read(&p).unwrap();
    let i = b.len() / 2;
    b[i] ^= 0x40;
    std::fs::write(&p, b).unwrap();
    assert_caught(&ds, "train/frames.parquet: sha256 is");
}

/// A violation is a kind with its values beside the sentence, and the schema holds each kind
/// to its fields: a checksum violation without its manifest value is refused.
#[test]
fn validate_gives_each_violation_as_a_kind_with_its_values() {
    let (_t, ds) = corrupted("kinds");
    let p = ds.join("train/frames.parquet");
    let mut b = std::fs::read(&p).unwrap();
    let i = b.len() / 2;
    b[i] ^= 0x40;
    std::fs::write(&p, b).unwrap();
    std::fs::write(ds.join("val/stray.txt"), "x").unwrap();
    let (good, rep) = validate(&ds);
    assert!(!good);
    let m = manifest(&ds);
    let listed = m["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["path"] == "train/frames.parquet")
        .unwrap()
        .clone();
    let vs = rep["violations"].as_array().unwrap();
    let sum = vs
        .iter()
        .find(|v| v["kind"] == "checksum")
        .unwrap_or_else(|| panic!("no checksum violation in {vs:#?}"));
    assert_eq!(sum["file"], "train/frames.parquet");
    assert_eq!(sum["manifest"], listed["sha256"]);
    assert_eq!(sum["sha256"].as_str().unwrap().len(), 64);
    assert_eq!(
        sum["problem"],
        format!(
            "sha256 is {}; manifest.json says {}",
            sum["sha256"].as_str().unwrap(),
            listed["sha256"].as_str().unwrap()
        )
    );
    let stray = vs.iter().find(|v| v["kind"] == "not_listed").unwrap();
    assert_eq!(stray["file"], "val/stray.txt");
    assert_eq!(stray["problem"], "is not listed in manifest.json");
    // The schema refuses a kind without its fields, and an unknown kind.
    for bad in [
        serde_json::json!({"file": "a", "problem": "p", "kind": "checksum", "sha256": "x"}),
        serde_json::json!({"file": "a", "problem": "p", "kind": "no_such_kind"}),
    ] {
        let mut r = rep.clone();
        r["violations"] = serde_json::json!([bad]);
        let f = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(f.path(), r.to_string()).unwrap();
        let schema = root().join("schemas/validate.schema.json");
        let o = reader("validate_json.py", &[&schema, f.path()]);
        assert!(!o.status.success(), "the schema took {bad}");
    }
}

#[test]
fn validate_catches_a_deleted_frame_row_even_with_fixed_checksums() {
    let (_t, ds) = corrupted("drop");
    let d = ds.to_str().unwrap();
    corrupt(&["drop-frame-row", d, "train", "40"]);
    corrupt(&["fix-manifest", d]);
    assert_caught(&ds, "is not in train/frames.parquet");
    assert_caught(&ds, "/camera/gray has");
}

/// validate reads a split one row group at a time: row numbers count from the file's start, not
/// the group's, and the totals checked against the manifest are summed over every group.
#[test]
fn validate_reads_row_groups_and_numbers_rows_from_the_start_of_the_file() {
    let (_t, ds) = corrupted("groups");
    let d = ds.to_str().unwrap();
    corrupt(&["regroup", d, "train", "examples.parquet", "7"]);
    corrupt(&["regroup", d, "val", "frames.parquet", "5"]);
    corrupt(&["fix-manifest", d]);
    let (good, rep) = validate(&ds);
    assert!(good, "{:#?}", problems(&rep));
    let n = manifest(&ds)["splits"]["train"]["frames"].as_u64().unwrap();
    assert!(n > 40, "{n} train frames");
    corrupt(&["duplicate-frame-row", d, "train", "3", "16"]);
    corrupt(&["fix-manifest", d]);
    assert_caught(&ds, "appears twice");
    let (_, rep) = validate(&ds);
    let twice: Vec<&Value> = rep["violations"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|v| v["problem"].as_str().unwrap().contains("appears twice"))
        .collect();
    assert_eq!(twice.len(), 1, "{twice:#?}");
    assert_eq!(twice[0]["file"].as_str(), Some("train/frames.parquet"));
    assert_eq!(twice[0]["row"].as_u64(), Some(n + 1));
    assert_caught(
        &ds,
        &format!(
            "train/frames.parquet: has {} frames; manifest.json says {n}",
            n + 1
        ),
    );
}

#[test]
fn validate_catches_a_scene_copied_into_a_second_split() {
    let (_t, ds) = corrupted("leak");
    let m = manifest(&ds);
    let val_scene = m["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["splits"][0] == "val" && s["environment"] == "indoor")
        .unwrap()["scene"]
        .as_str()
        .unwrap()
        .to_string();
    let d = ds.to_str().unwrap();
    corrupt(&["copy-scene", d, "val", "train", &val_scene]);
    corrupt(&["fix-manifest", d]);
    assert_caught(&ds, &format!("scene {val_scene:?} is in train and val"));
    let (_, rep) = validate(&ds);
    let leak = rep["violations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| {
            v["problem"]
                .as_str()
                .unwrap()
                .contains("is in train and val")
        })
        .unwrap();
    assert_eq!(leak["scene"].as_str(), Some(val_scene.as_str()));
}

#[test]
fn validate_catches_an_edited_manifest_count() {
    let (_t, ds) = corrupted("count");
    let mut m = manifest(&ds);
    let n = m["splits"]["test"]["examples"].as_u64().unwrap();
    m["splits"]["test"]["examples"] = (n + 1).into();
    m["splits"]["val"]["classes"]["left"] = 999.into();
    std::fs::write(
        ds.join("manifest.json"),
        serde_json::to_string_pretty(&m).unwrap(),
    )
    .unwrap();
    assert_caught(
        &ds,
        &format!(
            "test/examples.parquet: has {n} examples; manifest.json says {}",
            n + 1
        ),
    );
    assert_caught(&ds, "val/examples.parquet: class counts are");
}

#[test]
fn validate_catches_mcap_damage_by_crc() {
    let (_t, ds) = corrupted("mcap");
    let m = manifest(&ds);
    let rel = m["sessions"][0]["mcap"].as_str().unwrap().to_string();
    let p = ds.join(&rel);
    let mut b = std::fs::read(&p).unwrap();
    let i = b.len() / 3;
    b[i] ^= 0x01;
    std::fs::write(&p, b).unwrap();
    corrupt(&["fix-manifest", ds.to_str().unwrap()]);
    let (good, rep) = validate(&ds);
    assert!(!good);
    let p = problems(&rep);
    assert!(
        p.iter()
            .any(|x| x.starts_with(&rel) && (x.contains("CRC") || x.contains("crc"))),
        "{p:#?}"
    );
    // An extra, unlisted file is reported too.
    std::fs::write(ds.join("train/notes.txt"), "hi").unwrap();
    assert_caught(&ds, "train/notes.txt: is not listed in manifest.json");
}

#[test]
fn stats_reports_the_distribution_and_draws_it() {
    let ds = dataset();
    let m = manifest(ds);
    let t = tempfile::tempdir().unwrap();
    let png = t.path().join("dist.png");
    let out = ok(&[
        "stats",
        ds.to_str().unwrap(),
        "--json",
        "--plot",
        png.to_str().unwrap(),
    ]);
    let s: Value = serde_json::from_str(&out).unwrap();
    let mut per_split: BTreeMap<String, u64> = BTreeMap::new();
    for r in s["rows"].as_array().unwrap() {
        *per_split
            .entry(r["split"].as_str().unwrap().into())
            .or_default() += r["examples"].as_u64().unwrap();
        let env = r["environment"].as_str().unwrap();
        let want = &m["splits"][r["split"].as_str().unwrap()]["by_environment"][env];
        assert_eq!(r["classes"], want["classes"], "{r}");
        let hours = r["examples"].as_f64().unwrap() * 0.5 / 3600.0;
        assert!((r["hours"].as_f64().unwrap() - hours).abs() < 1e-9);
    }
    for sp in ["train", "val", "test"] {
        assert_eq!(per_split[sp], m["splits"][sp]["examples"].as_u64().unwrap());
    }
    // The synthetic walks turn every 20-30 s: several events per session.
    let ev = s["total"]["turn_events"].as_u64().unwrap();
    let sessions = s["total"]["sessions"].as_u64().unwrap();
    assert!(ev >= sessions, "{ev} turn events in {sessions} sessions");
    let img = image::open(&png).unwrap().into_luma8();
    let shades: BTreeSet<u8> = img.pixels().map(|p| p.0[0]).collect();
    assert!(
        img.width() > 300 && shades.len() >= 4,
        "{} shades",
        shades.len()
    );
    let table = ok(&["stats", ds.to_str().unwrap()]);
    assert!(
        table.lines().count() >= 6 && table.contains("turn events"),
        "{table}"
    );
    let o = run(&[
        "stats",
        ds.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "overwrote the plot without --force"
    );
}

#[test]
fn sessions_without_video_are_left_out_and_counted() {
    let t = tempfile::tempdir().unwrap();
    let s = t.path().join("s");
    sessions(&s, 10, 1, 40, "hall", "indoor");
    ok(&[
        "synth",
        "-o",
        s.to_str().unwrap(),
        "--seed",
        "20",
        "--duration",
        "40",
        "--scene",
        "other",
    ]);
    let work = t.path().join("work");
    ingest(&s, &work);
    let ds = t.path().join("ds");
    let o = run(&["split", work.to_str().unwrap(), "-o", ds.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("synth-20: no frames.parquet"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        manifest(&ds)["dropped"]["sessions_without_video"],
        serde_json::json!(["synth-20"])
    );
    assert!(validate(&ds).0);
}

#[test]
fn sessions_made_with_other_parameters_are_refused() {
    let t = tempfile::tempdir().unwrap();
    let s = t.path().join("s");
    sessions(&s, 10, 1, 40, "hall", "indoor");
    sessions(&s, 20, 1, 40, "other", "indoor");
    let work = t.path().join("work");
    let (a, b) = (s.join("synth-10"), s.join("synth-20"));
    ok(&["ingest", a.to_str().unwrap(), "-o", work.to_str().unwrap()]);
    ok(&[
        "ingest",
        b.to_str().unwrap(),
        "-o",
        work.to_str().unwrap(),
        "--threshold",
        "8",
    ]);
    let ds = t.path().join("ds");
    let o = run(&["split", work.to_str().unwrap(), "-o", ds.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("synth-20")
            && e.contains("threshold_deg = 8")
            && e.contains("threshold_deg = 5"),
        "{e}"
    );
    assert!(!ds.exists());
}

/// Issue 6's round trip: the worklist, a relabel file, relabel, split; the multi-labels reach
/// examples.parquet, the manifest and stats.
#[test]
fn relabels_reach_the_dataset() {
    let t = tempfile::tempdir().unwrap();
    let s = t.path().join("s");
    for i in 0..3u64 {
        sessions(&s, 10 + 10 * i, 1, 90, &format!("hall {i}"), "indoor");
    }
    let work = t.path().join("work");
    ingest(&s, &work);
    let turns: Value =
        serde_json::from_str(&ok(&["turns", work.to_str().unwrap(), "--json"])).unwrap();
    let turns = turns.as_array().unwrap();
    assert!(turns.len() >= 3);
    let mut csv = String::from("session_id,turn_id,labels,annotator\n");
    for tu in turns {
        csv.push_str(&format!(
            "{},{},LEFT|RIGHT,ana\n",
            tu["session_id"].as_str().unwrap(),
            tu["turn_id"].as_str().unwrap()
        ));
    }
    let file = t.path().join("relabels.csv");
    std::fs::write(&file, csv).unwrap();
    ok(&[
        "relabel",
        work.to_str().unwrap(),
        "--file",
        file.to_str().unwrap(),
    ]);
    let ds = t.path().join("ds");
    split(&work, &ds, &[]);
    let (good, rep) = validate(&ds);
    assert!(good, "{:?}", problems(&rep));
    let m = manifest(&ds);
    let mut relabeled = 0;
    let mut multi = 0;
    let r = py("check_dataset.py", &[&ds]);
    for sp in ["train", "val", "test"] {
        assert_eq!(r["splits"][sp]["relabeled"], m["splits"][sp]["relabeled"]);
        assert_eq!(
            r["splits"][sp]["multi"],
            m["splits"][sp]["classes"]["multi"]
        );
        relabeled += m["splits"][sp]["relabeled"].as_u64().unwrap();
        multi += m["splits"][sp]["classes"]["multi"].as_u64().unwrap();
        let ex = read_examples(&ds.join(sp).join("examples.parquet"));
        let n = ex["left"].as_array().unwrap().len();
        for i in 0..n {
            if ex["label_source"][i] == "relabel" {
                assert_eq!(
                    (ex["left"][i].as_bool(), ex["right"][i].as_bool()),
                    (Some(true), Some(true))
                );
                assert_eq!(ex["front"][i], false);
            }
        }
    }
    assert!(
        relabeled > 0 && multi > 0,
        "relabeled {relabeled} multi {multi}"
    );
    let s: Value = serde_json::from_str(&ok(&["stats", ds.to_str().unwrap(), "--json"])).unwrap();
    let total_multi: u64 = ["train", "val", "test"]
        .iter()
        .map(|sp| m["splits"][sp]["classes"]["multi"].as_u64().unwrap())
        .sum();
    let total_rel: u64 = ["train", "val", "test"]
        .iter()
        .map(|sp| m["splits"][sp]["relabeled"].as_u64().unwrap())
        .sum();
    assert_eq!(s["total"]["classes"]["multi"].as_u64(), Some(total_multi));
    assert_eq!(s["total"]["relabeled"].as_u64(), Some(total_rel));
    assert!(total_multi > 0);
}

/// The acceptance run: one hour of synthetic sessions with video across ten scenes.
#[test]
fn one_hour_across_ten_scenes() {
    let t = tempfile::tempdir().unwrap();
    let s = t.path().join("s");
    // Seven indoor and three outdoor scenes of unequal sizes: 12 sessions × 300 s = 1 h.
    let plan: [(u64, u32, &str, &str); 10] = [
        (10, 2, "atrium", "indoor"),
        (20, 1, "library", "indoor"),
        (30, 1, "lab corridor", "indoor"),
        (40, 1, "dorm", "indoor"),
        (50, 1, "cafeteria", "indoor"),
        (60, 1, "gym", "indoor"),
        (70, 1, "garage", "indoor"),
        (100, 2, "main street", "outdoor"),
        (200, 1, "park", "outdoor"),
        (300, 1, "campus loop", "outdoor"),
    ];
    for (seed, n, scene, env) in plan {
        sessions(&s, seed, n, 300, scene, env);
    }
    let work = t.path().join("work");
    ingest(&s, &work);
    let ds = t.path().join("ds");
    let out = split(&work, &ds, &[]);
    let (good, rep) = validate(&ds);
    assert!(good, "{:?}", problems(&rep));
    let m = manifest(&ds);
    let total: u64 = m["sessions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["examples"].as_u64().unwrap())
        .sum();
    assert!(total as f64 * 0.5 > 3500.0, "{total} examples");
    for (env, r) in m["ratios"].as_object().unwrap() {
        let (got, best) = (
            r["achieved_max_dev_pp"].as_f64().unwrap(),
            r["best_max_dev_pp"].as_f64().unwrap(),
        );
        assert!(
            got - best <= 1.0,
            "{env}: achieved ±{got} pp, best ±{best} pp"
        );
        println!(
            "{env}: achieved {} (±{got:.2} pp), best ±{best:.2} pp",
            r["achieved"]
        );
    }
    println!("{out}");
}

/// Rerun (rerun-sdk's CLI) checks and converts every MCAP file: it knows the Foxglove schemas.
#[test]
fn rerun_reads_every_mcap_file() {
    let ds = dataset();
    let m = manifest(ds);
    // Rerun writes its first-run analytics notice and config under XDG_CONFIG_HOME.
    let home = tempfile::tempdir().unwrap();
    let rerun = |args: &[&str]| {
        let o = std::process::Command::new("rerun")
            .args(args)
            .env("XDG_CONFIG_HOME", home.path())
            .stdin(std::process::Stdio::null())
            .output()
            .expect("rerun runs; ./dev installs rerun-sdk");
        assert!(o.status.success(), "rerun {args:?}: {}", stderr(&o));
        // Drop terminal colours.
        let text = format!("{}{}", stdout(&o), stderr(&o));
        let mut plain = String::new();
        let mut esc = false;
        for c in text.chars() {
            match (esc, c) {
                (false, '\u{1b}') => esc = true,
                (true, 'm') => esc = false,
                (true, _) => {}
                (false, c) => plain.push(c),
            }
        }
        plain
    };
    for s in m["sessions"].as_array().unwrap() {
        let p = ds.join(s["mcap"].as_str().unwrap());
        let check = rerun(&["mcap", "check", "--full", p.to_str().unwrap()]);
        let outdoor = s["environment"] == "outdoor";
        let topics: &[&str] = if outdoor {
            &["/camera/gray", "/gps", "/labels", "/intent"]
        } else {
            &["/camera/gray", "/labels"]
        };
        for topic in topics {
            let line = check
                .lines()
                .find(|l| l.split_whitespace().nth(3) == Some(*topic))
                .unwrap_or_else(|| panic!("{topic} missing from rerun's check:\n{check}"));
            assert!(line.trim_start().starts_with("ok"), "{line}");
        }
    }
    let first = ds.join(m["sessions"][0]["mcap"].as_str().unwrap());
    let rrd = home.path().join("first.rrd");
    let conv = rerun(&[
        "mcap",
        "convert",
        first.to_str().unwrap(),
        "-o",
        rrd.to_str().unwrap(),
    ]);
    assert!(
        conv.contains("/camera/gray") && conv.contains("/labels"),
        "{conv}"
    );
    assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000);
}

/// More than 15 groups in an environment: the heuristic search, with its lower bound.
#[test]
fn many_sessions_use_the_heuristic_within_a_point_of_its_bound() {
    let t = tempfile::tempdir().unwrap();
    let s = t.path().join("s");
    // 18 indoor sessions of unequal length, grouped by session.
    for i in 0..18u64 {
        sessions(&s, 10 + i, 1, 20 + 2 * i as u32, "hall", "indoor");
    }
    let work = t.path().join("work");
    ingest(&s, &work);
    let ds = t.path().join("ds");
    split(&work, &ds, &["--group", "session"]);
    let (good, rep) = validate(&ds);
    assert!(good, "{:?}", problems(&rep));
    let r = &manifest(&ds)["ratios"]["indoor"];
    assert_eq!(r["groups"], 18);
    assert_eq!(r["method"], "heuristic");
    assert_eq!(r["best_is_exact"], false);
    assert!(r["best"].is_null());
    let (got, bound) = (
        r["achieved_max_dev_pp"].as_f64().unwrap(),
        r["best_max_dev_pp"].as_f64().unwrap(),
    );
    assert!(
        bound <= got && got - bound <= 1.0,
        "achieved ±{got} pp, bound ±{bound} pp"
    );
}

#[test]
fn validate_terminates_on_a_symlink_loop_and_reports_the_links() {
    let (_t, ds) = corrupted("loop");
    // Two links back up the tree: followed, the walk would list 2^40 paths.
    std::os::unix::fs::symlink(".", ds.join("train/self")).unwrap();
    std::os::unix::fs::symlink("..", ds.join("train/mcap/up")).unwrap();
    let o = run_within(120, &["validate", ds.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let rep: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let mut p = problems(&rep);
    p.sort();
    assert_eq!(
        p,
        [
            "train/mcap/up: is not listed in manifest.json",
            "train/self: is not listed in manifest.json"
        ]
    );
}

#[test]
fn library_warnings_are_printed_once_by_the_command_and_given_in_json() {
    let t = tempfile::tempdir().unwrap();
    let s = t.path().join("sessions");
    sessions(&s, 910, 1, 30, "hall", "indoor");
    // An outdoor walk without video, called indoor: its GPS and directions are ignored.
    let moved = synth(
        &t.path().join("other"),
        911,
        &[
            "--duration",
            "30",
            "--environment",
            "outdoor",
            "--scene",
            "hall",
        ],
    );
    let meta = moved.join("session.json");
    let text = std::fs::read_to_string(&meta).unwrap();
    assert!(text.contains("\"outdoor\""));
    std::fs::write(&meta, text.replace("\"outdoor\"", "\"indoor\"")).unwrap();
    let ignored = "indoor session: gps.csv and directions.json are ignored";
    let line = format!("warning: synth-911: {ignored}");
    let o = run(&[
        "label",
        moved.to_str().unwrap(),
        "-o",
        t.path().join("labelled").to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o).matches(&line).count(), 1, "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["warnings"], serde_json::json!([ignored]));
    let work = t.path().join("work");
    let o = run(&[
        "ingest",
        s.join("synth-910").to_str().unwrap(),
        moved.to_str().unwrap(),
        "-o",
        work.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o).matches(&line).count(), 1, "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["sessions"][0]["warnings"], serde_json::json!([]));
    assert_eq!(v["sessions"][1]["warnings"], serde_json::json!([ignored]));

    let o = run(&[
        "split",
        work.to_str().unwrap(),
        "-o",
        t.path().join("ds").to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let warnings: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert_eq!(
        warnings,
        [
            "synth-911: no frames.parquet (no video); left out of the dataset",
            "indoor: val has no examples (1 groups cannot fill three splits)",
            "indoor: test has no examples (1 groups cannot fill three splits)",
        ]
    );
    for w in warnings {
        let line = format!("warning: {w}\n");
        assert_eq!(stderr(&o).matches(&line).count(), 1, "{}", stderr(&o));
    }
}
