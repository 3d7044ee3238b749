//! Ingest past one machine (docs/distributed.md): `--shard K/N` and `--shard-from-env`, writers
//! sharing a work dir, shards split into the same bytes as one run, and the Ray driver on a real
//! two-node Ray cluster with a worker killed under a running task.

mod common;
use common::*;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;

const SLURM_VARS: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_STEP",
    "JOB_COMPLETION_INDEX",
];

/// aigd with `args` and exactly the job-array variables `vars` (the others removed, so that a
/// CI runner inside a job array does not change the test).
fn aigd_env(args: &[&str], vars: &[(&str, &str)]) -> Command {
    let mut c = bin();
    c.args(args);
    for v in SLURM_VARS {
        c.env_remove(v);
    }
    for (k, v) in vars {
        c.env(k, v);
    }
    c
}

fn run_env(args: &[&str], vars: &[(&str, &str)]) -> Output {
    aigd_env(args, vars).output().expect("run aigd")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The session directories under `dir`, sorted.
fn dirs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("session.json").is_file())
        .collect();
    v.sort();
    v
}

/// `aigd ingest DIRS -o WORK --json EXTRA`, asserting success; the per-session reports.
fn ingest(sessions: &[PathBuf], work: &Path, extra: &[&str], vars: &[(&str, &str)]) -> Value {
    let mut a: Vec<&str> = vec!["ingest"];
    a.extend(sessions.iter().map(|p| s(p)));
    a.extend(["-o", s(work), "--json"]);
    a.extend_from_slice(extra);
    let o = run_env(&a, vars);
    assert!(o.status.success(), "aigd {a:?} failed: {}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// session_id → status of an ingest's --json summary.
fn statuses(v: &Value) -> BTreeMap<String, String> {
    v["sessions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["session_id"].as_str().unwrap().to_string(),
                r["status"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// The documented shard of each id, computed by Python's hashlib, not by aigd.
fn python_shards(ids: &[String], n: u32) -> BTreeMap<String, u32> {
    let o = Command::new("python3")
        .args([
            "-c",
            "import hashlib,sys\nn=int(sys.argv[1])\nfor i in sys.argv[2:]: print(i, int.from_bytes(hashlib.sha256(i.encode()).digest()[:8], 'big') % n)",
            &n.to_string(),
        ])
        .args(ids)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    stdout(&o)
        .lines()
        .map(|l| {
            let (id, k) = l.split_once(' ').unwrap();
            (id.to_string(), k.parse().unwrap())
        })
        .collect()
}

fn session_id(dir: &Path) -> String {
    let v: Value =
        serde_json::from_slice(&std::fs::read(dir.join("session.json")).unwrap()).unwrap();
    v["session_id"].as_str().unwrap().to_string()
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

/// Asserts that dataset `got` holds the same files with the same bytes as `want`, and that
/// their manifests give every file the same sha256.
fn assert_same_dataset(got: &Path, want: &Path, what: &str) {
    let (g, w) = (tree(got), tree(want));
    assert_eq!(
        g.keys().collect::<Vec<_>>(),
        w.keys().collect::<Vec<_>>(),
        "{what}: other files"
    );
    for (k, bytes) in &w {
        assert!(g[k] == *bytes, "{what}: {k} differs from the one-box run");
    }
    let sums = |ds: &Path| -> BTreeMap<String, String> {
        let m: Value =
            serde_json::from_slice(&std::fs::read(ds.join("manifest.json")).unwrap()).unwrap();
        m["files"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                (
                    f["path"].as_str().unwrap().to_string(),
                    f["sha256"].as_str().unwrap().to_string(),
                )
            })
            .collect()
    };
    let (sg, sw) = (sums(got), sums(want));
    assert!(
        sw.len() > 10,
        "{what}: the manifest lists {} files",
        sw.len()
    );
    assert_eq!(sg, sw, "{what}: manifest sha256s differ");
}

/// Eight 40 s sessions with tiny test-pattern video (64×64) in four indoor scenes, an
/// `aigd ingest` of all of them in one run, and its `aigd split`: the one-box reference.
struct Corpus {
    _t: tempfile::TempDir,
    sessions: Vec<PathBuf>,
    work: PathBuf,
    dataset: PathBuf,
}

fn corpus() -> &'static Corpus {
    static C: OnceLock<Corpus> = OnceLock::new();
    C.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let sd = t.path().join("sessions");
        for (i, scene) in ["hall a", "hall b", "hall c", "hall d"].iter().enumerate() {
            ok(&[
                "synth",
                "-o",
                s(&sd),
                "--seed",
                &(40 + 2 * i).to_string(),
                "--count",
                "2",
                "--duration",
                "40",
                "--video",
                "--video-size",
                "64x64",
                "--scene",
                scene,
            ]);
        }
        let sessions = dirs(&sd);
        assert_eq!(sessions.len(), 8);
        let work = t.path().join("work");
        ingest(&sessions, &work, &[], &[]);
        let dataset = t.path().join("dataset");
        ok(&["split", s(&work), "-o", s(&dataset)]);
        Corpus {
            _t: t,
            sessions,
            work,
            dataset,
        }
    })
}

#[test]
fn bad_shards_are_refused_with_what_was_seen_and_expected() {
    let t = tempfile::tempdir().unwrap();
    let sess = synth(t.path(), 3, &["--duration", "20"]);
    let w = t.path().join("w");
    let args = |extra: &[&'static str]| {
        let mut a = vec!["ingest", s(&sess), "-o", s(&w)];
        a.extend_from_slice(extra);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let refused = |extra: &[&'static str], vars: &[(&str, &str)], code: i32, needle: &str| {
        let a = args(extra);
        let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
        let o = run_env(&a, vars);
        assert_eq!(
            o.status.code(),
            Some(code),
            "{extra:?} {vars:?}: {}",
            stderr(&o)
        );
        assert!(
            stderr(&o).contains(needle),
            "{extra:?} {vars:?}: {}",
            stderr(&o)
        );
        assert!(
            !w.exists(),
            "{extra:?}: a refused run wrote {}",
            w.display()
        );
    };
    // Usage errors: exit 2.
    refused(&["--shard", "4/4"], &[], 2, "0 to 3");
    refused(&["--shard", "1/0"], &[], 2, "at least 1 shard");
    refused(&["--shard", "one/4"], &[], 2, "K/N");
    refused(&["--shard-count", "4"], &[], 2, "--shard-from-env");
    refused(
        &["--shard", "0/2", "--shard-from-env"],
        &[],
        2,
        "cannot be used with",
    );
    // The environment: exit 1, naming the variable and its value.
    refused(&["--shard-from-env"], &[], 1, "neither SLURM_ARRAY_TASK_ID");
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "7"),
        ("SLURM_ARRAY_TASK_MIN", "3"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
    ];
    refused(&["--shard-from-env"], &slurm, 1, "shard 4 of 4");
    refused(
        &["--shard-from-env"],
        &slurm[..2],
        1,
        "SLURM_ARRAY_TASK_COUNT is not",
    );
    refused(
        &["--shard-from-env", "--shard-count", "5"],
        &[slurm[0], ("SLURM_ARRAY_TASK_MIN", "4"), slurm[2]],
        1,
        "SLURM_ARRAY_TASK_COUNT = 4",
    );
    refused(
        &["--shard-from-env"],
        &[("JOB_COMPLETION_INDEX", "2")],
        1,
        "--shard-count",
    );
    refused(
        &["--shard-from-env", "--shard-count", "2"],
        &[("JOB_COMPLETION_INDEX", "x2")],
        1,
        "JOB_COMPLETION_INDEX is \"x2\"",
    );
}

/// ingest.json, sharded or not, with and without video, GPS and the sync estimate, against
/// schemas/ingest.schema.json (which forbids unknown fields, so a field added to the record
/// without the schema fails here).
#[test]
fn ingest_json_follows_its_schema() {
    let t = tempfile::tempdir().unwrap();
    let fixtures = dirs(&root().join("fixtures/sessions"));
    assert_eq!(fixtures.len(), 5);
    let schema = root().join("schemas/ingest.schema.json");
    for (name, extra) in [
        ("plain", vec![]),
        ("sharded", vec!["--shard", "0/1", "--no-sync"]),
    ] {
        let work = t.path().join(name);
        ingest(&fixtures, &work, &extra, &[]);
        let mut seen = BTreeSet::new();
        for d in dirs_with(&work, "ingest.json") {
            let f = d.join("ingest.json");
            let v = reader("validate_json.py", &[&schema, &f]);
            assert!(v.status.success(), "{name}: {}", stderr(&v));
            let r: Value = serde_json::from_slice(&std::fs::read(&f).unwrap()).unwrap();
            seen.insert((
                r["video"].is_null(),
                r["sync"].is_null(),
                r["shard"].is_null(),
                r["environment"].as_str().unwrap().to_string(),
            ));
        }
        // The variants the schema was checked on.
        let has = |f: &dyn Fn(&Variant) -> bool| seen.iter().any(f);
        assert!(has(&|s| s.0) && has(&|s| !s.0), "{name}: {seen:?}");
        assert!(has(&|s| s.3 == "outdoor") && has(&|s| s.3 == "indoor"));
        assert_eq!(has(&|s| !s.2), name == "sharded", "{seen:?}");
        assert_eq!(has(&|s| !s.1), name == "plain", "{seen:?}");
    }
    // A record with a field the schema does not know is refused: the check can fail.
    let f = t.path().join("plain/synth-11/ingest.json");
    let mut r: Value = serde_json::from_slice(&std::fs::read(&f).unwrap()).unwrap();
    r["params"]["shard"] = Value::from("0/1");
    let bad = t.path().join("bad.json");
    std::fs::write(&bad, serde_json::to_vec(&r).unwrap()).unwrap();
    assert!(!reader("validate_json.py", &[&schema, &bad])
        .status
        .success());
}

/// An ingest.json's (no video, no sync, no shard, environment).
type Variant = (bool, bool, bool, String);

/// The directories under `dir` holding `file`, sorted.
fn dirs_with(dir: &Path, file: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join(file).is_file())
        .collect();
    v.sort();
    v
}

#[test]
fn shards_take_each_session_once_by_the_documented_hash_and_record_it_outside_params() {
    let t = tempfile::tempdir().unwrap();
    let sd = t.path().join("sessions");
    ok(&[
        "synth",
        "-o",
        s(&sd),
        "--seed",
        "1",
        "--count",
        "9",
        "--duration",
        "20",
    ]);
    let sessions = dirs(&sd);
    let ids: Vec<String> = sessions.iter().map(|d| session_id(d)).collect();
    let want = python_shards(&ids, 3);
    let work = t.path().join("work");
    let mut taken: BTreeMap<String, u32> = BTreeMap::new();
    for k in 0..3u32 {
        // Reversed argument order for one shard: the order does not matter.
        let mut order = sessions.clone();
        if k == 1 {
            order.reverse();
        }
        let shard = format!("{k}/3");
        let mut a: Vec<&str> = vec!["ingest"];
        a.extend(order.iter().map(|p| s(p)));
        a.extend(["-o", s(&work), "--json", "--shard", &shard]);
        let o = run_env(&a, &[]);
        assert!(o.status.success(), "{}", stderr(&o));
        let n = want.values().filter(|&&v| v == k).count();
        assert!(
            stderr(&o).contains(&format!("shard {k}/3 (from --shard): {n} of 9 sessions")),
            "{}",
            stderr(&o)
        );
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["shard"]["index"], k);
        for (id, st) in statuses(&v) {
            assert_eq!(st, "done");
            assert!(taken.insert(id, k).is_none(), "a session in two shards");
        }
    }
    assert_eq!(
        taken, want,
        "shards differ from sha256(session_id)[..8] mod 3"
    );
    assert!(
        taken.values().collect::<BTreeSet<_>>().len() == 3,
        "a shard was empty"
    );

    // Recorded outside params; a rerun with another shard count finds everything up to date.
    let rec = |id: &str| -> Value {
        serde_json::from_slice(&std::fs::read(work.join(id).join("ingest.json")).unwrap()).unwrap()
    };
    let r = rec(&ids[0]);
    assert_eq!(r["shard"]["count"], 3);
    assert_eq!(r["shard"]["index"], want[&ids[0]]);
    assert_eq!(r["shard"]["from"], "flag");
    assert!(r["params"].get("shard").is_none());
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "11"),
        ("SLURM_ARRAY_TASK_MIN", "10"),
        ("SLURM_ARRAY_TASK_COUNT", "2"),
    ];
    let v = ingest(&sessions, &work, &["--shard-from-env"], &slurm);
    let want2 = python_shards(&ids, 2);
    let got: BTreeSet<String> = statuses(&v).keys().cloned().collect();
    let exp: BTreeSet<String> = want2
        .iter()
        .filter(|(_, &k)| k == 1)
        .map(|(i, _)| i.clone())
        .collect();
    assert_eq!(got, exp);
    assert!(statuses(&v).values().all(|st| st == "skipped"), "{v}");
    assert_eq!(v["shard"]["from"], "slurm");
    let v = ingest(
        &sessions,
        &work,
        &["--shard-from-env", "--shard-count", "2"],
        &[("JOB_COMPLETION_INDEX", "0")],
    );
    let exp0: BTreeSet<String> = want2
        .iter()
        .filter(|(_, &k)| k == 0)
        .map(|(i, _)| i.clone())
        .collect();
    assert_eq!(statuses(&v).keys().cloned().collect::<BTreeSet<_>>(), exp0);
    assert!(statuses(&v).values().all(|st| st == "skipped"), "{v}");

    // A new session does not move the others.
    ok(&["synth", "-o", s(&sd), "--seed", "100", "--duration", "20"]);
    let more = dirs(&sd);
    let ids2: Vec<String> = more.iter().map(|d| session_id(d)).collect();
    let again = python_shards(&ids2, 3);
    for (id, k) in &want {
        assert_eq!(again[id], *k);
    }
    let v = ingest(
        &more,
        &work,
        &["--shard", &format!("{}/3", again["synth-100"])],
        &[],
    );
    let st = statuses(&v);
    assert_eq!(st["synth-100"], "done");
    assert!(
        st.iter().all(|(id, s)| id == "synth-100" || s == "skipped"),
        "{v}"
    );
}

#[test]
fn two_ingests_into_one_work_dir_at_once_take_turns_per_session() {
    let c = corpus();
    let t = tempfile::tempdir().unwrap();
    let work = t.path().join("work");
    let sessions = &c.sessions[..4];
    let spawn = || {
        let mut a: Vec<&str> = vec!["ingest"];
        a.extend(sessions.iter().map(|p| s(p)));
        a.extend(["-o", s(&work), "--json", "--jobs", "1"]);
        aigd_env(&a, &[])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    // Same order, started together: they reach each session at about the same time.
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success(), "first: {}", stderr(&a));
    assert!(b.status.success(), "second: {}", stderr(&b));
    let (sa, sb) = (
        statuses(&serde_json::from_slice(&a.stdout).unwrap()),
        statuses(&serde_json::from_slice(&b.stdout).unwrap()),
    );
    for id in sa.keys() {
        let pair = [sa[id].as_str(), sb[id].as_str()];
        assert!(
            pair == ["done", "skipped"] || pair == ["skipped", "done"],
            "{id}: {pair:?}: each session is built once"
        );
    }
    // Nothing half-written or left behind, not even a lock file, and the same bytes as one run.
    let mut names: Vec<String> = std::fs::read_dir(&work)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let ids: Vec<String> = sessions.iter().map(|d| session_id(d)).collect();
    let mut want = ids.clone();
    want.sort();
    assert_eq!(names, want);
    for id in &ids {
        assert_eq!(tree(&work.join(id)), tree(&c.work.join(id)), "{id}");
    }
}

#[test]
fn shards_ingested_apart_then_split_are_byte_identical_to_one_run() {
    let c = corpus();
    let t = tempfile::tempdir().unwrap();
    let ids: Vec<String> = c.sessions.iter().map(|d| session_id(d)).collect();
    let per = python_shards(&ids, 4);
    for k in 0..4 {
        assert!(
            per.values().any(|&v| v == k),
            "shard {k} of 4 is empty: {per:?}"
        );
    }
    // Four work dirs, one per shard, one after another.
    let mut works = Vec::new();
    for k in 0..4 {
        let w = t.path().join(format!("work{k}"));
        ingest(&c.sessions, &w, &["--shard", &format!("{k}/4")], &[]);
        works.push(w);
    }
    let apart = t.path().join("apart");
    let mut a: Vec<&str> = vec!["split"];
    a.extend(works.iter().rev().map(|p| s(p)));
    a.extend(["-o", s(&apart)]);
    ok(&a);
    assert_same_dataset(&apart, &c.dataset, "four work dirs");

    // One shared work dir, the four shards at once, as Slurm array tasks.
    let shared = t.path().join("shared");
    let children: Vec<_> = (0..4)
        .map(|k| {
            let id = (20 + k).to_string();
            let mut a: Vec<&str> = vec!["ingest"];
            a.extend(c.sessions.iter().map(|p| s(p)));
            a.extend(["-o", s(&shared), "--shard-from-env", "--jobs", "1"]);
            aigd_env(
                &a,
                &[
                    ("SLURM_ARRAY_TASK_ID", &id),
                    ("SLURM_ARRAY_TASK_MIN", "20"),
                    ("SLURM_ARRAY_TASK_COUNT", "4"),
                ],
            )
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
        })
        .collect();
    for (k, ch) in children.into_iter().enumerate() {
        let o = ch.wait_with_output().unwrap();
        assert!(o.status.success(), "task {k}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("shard {k}/4 (from SLURM_ARRAY_TASK_ID")),
            "{}",
            stderr(&o)
        );
    }
    let together = t.path().join("together");
    ok(&["split", s(&shared), "-o", s(&together)]);
    assert_same_dataset(&together, &c.dataset, "one shared work dir");
    // Dataset aside, the work dirs differ only in ingest.json's shard record.
    for id in &ids {
        let rec = |w: &Path| -> Value {
            serde_json::from_slice(&std::fs::read(w.join(id).join("ingest.json")).unwrap()).unwrap()
        };
        let (mut one, mut sharded) = (rec(&c.work), rec(&shared));
        assert_eq!(sharded["shard"]["index"], per[id]);
        assert_eq!(one["shard"], Value::Null);
        one.as_object_mut().unwrap().remove("shard");
        sharded.as_object_mut().unwrap().remove("shard");
        assert_eq!(one, sharded, "{id}");
    }
}

/// Runs `cmd`, killing it and failing the test when it runs longer than `secs`.
fn output_within(mut cmd: Command, secs: u64) -> Output {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let start = std::time::Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed().as_secs() >= secs {
            // The script is the init of its PID namespace: killing it ends the whole cluster.
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!("still running after {secs} s; killed: {}", stderr(&o));
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
}

#[test]
fn ray_cluster_with_a_killed_worker_gives_the_one_box_bytes() {
    let c = corpus();
    let t = tempfile::tempdir().unwrap();
    let (work, ds) = (t.path().join("work"), t.path().join("dataset"));
    let logs = t.path().join("logs");
    std::fs::create_dir(&logs).unwrap();
    // Its own network namespace (loopback only) and PID namespace (tests/tools/ray_cluster.sh).
    let mut cmd = Command::new("unshare");
    cmd.args(["-n", "-p", "-f", "--mount-proc"])
        .arg(root().join("tests/tools/ray_cluster.sh"))
        .args([
            "6379",
            s(&logs),
            env!("CARGO_BIN_EXE_aigd"),
            s(&work),
            s(&ds),
        ])
        .args(&c.sessions);
    let o = output_within(cmd, 420);
    let log = |name: &str| std::fs::read_to_string(logs.join(name)).unwrap_or_default();
    let all_logs = || {
        ["head.log", "worker.log", "driver.log", "stop.log"]
            .iter()
            .map(|n| {
                let l = log(n);
                // The end of each: ray stop's log alone runs to hundreds of kB.
                let cut = l.len().saturating_sub(3000);
                let cut = (cut..l.len()).find(|&i| l.is_char_boundary(i)).unwrap_or(0);
                format!("--- {n}\n{}", &l[cut..])
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert!(
        o.status.success(),
        "the cluster script failed (it needs root for unshare, and ray from ./dev): {}\n{}",
        stderr(&o),
        all_logs()
    );
    let out = stdout(&o);
    assert!(out.contains("driver 0"), "{out}\n{}", all_logs());
    // One worker was killed under a running aigd, and Ray ran its session again.
    let killed = out
        .lines()
        .find_map(|l| l.strip_prefix("killed "))
        .unwrap_or_else(|| panic!("no worker was killed: {out}\n{}", all_logs()));
    let session = killed.split(' ').nth(2).unwrap();
    let id = session_id(Path::new(session));
    let driver = log("driver.log");
    assert!(
        driver.contains(&format!("] {id}: done")),
        "{id} was not ingested again after the kill: {driver}"
    );
    assert!(driver.contains("[8/8 "), "{driver}");
    // Two nodes were up and both stopped.
    assert!(
        log("head.log").contains("Ray runtime started"),
        "{}",
        all_logs()
    );
    assert!(
        log("worker.log").contains("Ray runtime started"),
        "{}",
        all_logs()
    );
    assert!(log("stop.log").contains("Stopped"), "{}", all_logs());
    assert_same_dataset(&ds, &c.dataset, "the Ray run");
    // The killed run's temporary directory and lock file were removed by the retry.
    let left: Vec<String> = std::fs::read_dir(&work)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-") || n.ends_with(".lock"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn slurm_array_script_from_the_docs_gives_the_one_box_bytes() {
    let c = corpus();
    let t = tempfile::tempdir().unwrap();
    let work = t.path().join("work");
    let logs = t.path().join("slurm");
    std::fs::create_dir(&logs).unwrap();
    let sessions = c.sessions[0].parent().unwrap();
    // A one-node Slurm cluster in its own network and PID namespace (tests/tools/slurm_cluster.sh).
    let mut cmd = Command::new("unshare");
    cmd.args(["-n", "-p", "-f", "--mount-proc"])
        .arg(root().join("tests/tools/slurm_cluster.sh"))
        .args([s(&logs), env!("CARGO_BIN_EXE_aigd"), s(sessions), s(&work)]);
    for v in SLURM_VARS {
        cmd.env_remove(v);
    }
    let o = output_within(cmd, 300);
    let log = |name: &str| std::fs::read_to_string(logs.join(name)).unwrap_or_default();
    let tasks: BTreeMap<String, String> = std::fs::read_dir(&logs)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("aigd-ingest-"))
        .map(|n| (n.clone(), log(&n)))
        .collect();
    let report = || {
        format!(
            "{}\n--- sinfo\n{}--- sbatch\n{}--- tasks\n{tasks:?}\n--- slurmctld\n{}",
            stderr(&o),
            log("sinfo.log"),
            log("sbatch.log"),
            log("slurmctld.log")
        )
    };
    assert!(
        o.status.success() && stdout(&o).contains("sbatch 0"),
        "the Slurm array failed (it needs root for unshare, and slurm-wlm from ./dev): {}",
        report()
    );
    // Four array tasks, each one shard, as resolved from Slurm's variables.
    assert_eq!(tasks.len(), 4, "{}", report());
    for k in 0..4 {
        assert!(
            tasks.values().any(|l| l.contains(&format!(
                "shard {k}/4 (from SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN"
            ))),
            "no task took shard {k}: {}",
            report()
        );
    }
    let ds = t.path().join("dataset");
    ok(&["split", s(&work), "-o", s(&ds)]);
    assert_same_dataset(&ds, &c.dataset, "the Slurm array");
}
