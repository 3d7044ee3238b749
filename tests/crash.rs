//! Issue 17, crash safety: `aigd ingest`, `split`, `relabel` and `import` killed with SIGKILL
//! at random points, then run again. The rerun (with `--force` where the killed run had
//! already renamed its output into place) must give outputs byte-identical to a clean run and
//! leave no stray files beside them; a killed relabel must never leave labels.parquet and its
//! audit disagreeing.
//!
//! Kill times are uniform over 1.2 × the clean run's duration, from `AIGD_CRASH_SEED`
//! (default 23), printed; `AIGD_CRASH_KILLS` kills per command (default 20).

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn kills() -> usize {
    env_num("AIGD_CRASH_KILLS", 20)
}

fn seed() -> u64 {
    env_num("AIGD_CRASH_SEED", 23)
}

/// Every file under `dir` (relative path, length and hash of its bytes), sorted.
fn tree(dir: &Path) -> Vec<(PathBuf, (usize, u64))> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                stack.push(e.path());
            } else {
                let rel = e.path().strip_prefix(dir).unwrap().to_path_buf();
                let b = std::fs::read(e.path()).unwrap();
                let mut h = std::collections::hash_map::DefaultHasher::new();
                std::hash::Hash::hash(&b, &mut h);
                out.push((rel, (b.len(), std::hash::Hasher::finish(&h))));
            }
        }
    }
    out.sort();
    out
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Starts aigd and kills it with SIGKILL after `after`, unless it ended first. True if killed.
fn run_and_kill(args: &[String], after: Duration) -> bool {
    let mut child = Command::new(env!("CARGO_BIN_EXE_aigd"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        if start.elapsed() >= after {
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();
            return true;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn run_ok(args: &[String]) {
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&refs);
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// The kill-and-rerun loop for a command whose output `out` sits alone in `parent`.
/// `args(force)` builds its arguments; `reset` restores the state before a run.
fn crash_loop(
    name: &str,
    parent: &Path,
    out: &Path,
    args: &dyn Fn(bool) -> Vec<String>,
    reset: &dyn Fn(),
) {
    reset();
    let t0 = Instant::now();
    run_ok(&args(false));
    let clean_s = t0.elapsed().as_secs_f64();
    // Kill times scale with the fastest run seen, so that a clean run slowed by a busy machine
    // does not put most kills after the command has ended.
    let mut fastest_s = clean_s;
    let want = tree(out);
    let want_names = names(parent);
    let mut rng = Rng(seed() ^ name.len() as u64 ^ ((name.as_bytes()[0] as u64) << 32));
    let (mut killed, mut placed) = (0, 0);
    for k in 0..kills() {
        reset();
        let after = Duration::from_secs_f64(rng.unit() * 1.2 * fastest_s);
        killed += run_and_kill(&args(false), after) as usize;
        let force = out.exists();
        placed += force as usize;
        let t1 = Instant::now();
        run_ok(&args(force));
        if !force {
            fastest_s = fastest_s.min(t1.elapsed().as_secs_f64());
        }
        assert_eq!(
            tree(out),
            want,
            "{name}: kill {k} after {after:?}: the rerun's output differs from a clean run's"
        );
        assert_eq!(
            names(parent),
            want_names,
            "{name}: kill {k} after {after:?}: stray files beside the output"
        );
    }
    println!(
        "{name}: clean run {clean_s:.2} s; {killed} of {} runs killed ({placed} after the output was in place), AIGD_CRASH_SEED={}",
        kills(),
        seed()
    );
    assert!(
        killed * 2 >= kills(),
        "{name}: only {killed} runs were killed"
    );
}

#[test]
fn ingest_killed_and_rerun() {
    let t = tempfile::tempdir().unwrap();
    let parent = t.path().join("out");
    let work = parent.join("work");
    let sessions: Vec<String> = ["synth-14", "synth-11"]
        .iter()
        .map(|i| s(&root().join("fixtures/sessions").join(i)))
        .collect();
    let args = |force: bool| {
        let mut a = vec!["ingest".to_string()];
        a.extend(sessions.iter().cloned());
        a.extend(["-o".into(), s(&work)]);
        if force {
            a.push("--force".into());
        }
        a
    };
    let reset = || {
        let _ = std::fs::remove_dir_all(&parent);
        std::fs::create_dir_all(&parent).unwrap();
    };
    crash_loop("ingest", &parent, &work, &args, &reset);
}

/// Work dirs of the five fixtures, ingested once.
fn fixture_work(dir: &Path) -> Vec<String> {
    let work = dir.join("work");
    let mut a = vec!["ingest".to_string()];
    for i in ["synth-11", "synth-12", "synth-13", "synth-14", "synth-15"] {
        a.push(s(&root().join("fixtures/sessions").join(i)));
    }
    a.extend(["-o".into(), s(&work)]);
    run_ok(&a);
    let mut w: Vec<String> = std::fs::read_dir(&work)
        .unwrap()
        .map(|e| s(&e.unwrap().path()))
        .collect();
    w.sort();
    w
}

#[test]
fn split_killed_and_rerun() {
    let t = tempfile::tempdir().unwrap();
    let works = fixture_work(t.path());
    let parent = t.path().join("out");
    let ds = parent.join("ds");
    let args = |force: bool| {
        let mut a = vec!["split".to_string()];
        a.extend(works.iter().cloned());
        a.extend(["-o".into(), s(&ds)]);
        if force {
            a.push("--force".into());
        }
        a
    };
    let reset = || {
        let _ = std::fs::remove_dir_all(&parent);
        std::fs::create_dir_all(&parent).unwrap();
    };
    crash_loop("split", &parent, &ds, &args, &reset);
}

#[test]
fn import_killed_and_rerun() {
    needs_realdata!("phyphox-hallway-loop");
    let t = tempfile::tempdir().unwrap();
    let export = realdata("phyphox-hallway-loop");
    let parent = t.path().join("out");
    let out = parent.join("hallway");
    let args = |force: bool| {
        let mut a: Vec<String> = ["import", "phyphox", &s(&export), "-o", &s(&out)]
            .map(String::from)
            .to_vec();
        a.extend(["--scene", "hallway", "--environment", "indoor"].map(String::from));
        a.extend(["--start-time", "1700000000"].map(String::from));
        if force {
            a.push("--force".into());
        }
        a
    };
    let reset = || {
        let _ = std::fs::remove_dir_all(&parent);
        std::fs::create_dir_all(&parent).unwrap();
    };
    crash_loop("import", &parent, &out, &args, &reset);
}

#[test]
fn relabel_killed_never_leaves_labels_and_audit_disagreeing() {
    let t = tempfile::tempdir().unwrap();
    let base = t.path().join("base");
    let src = root().join("fixtures/sessions/synth-11");
    run_ok(&["ingest".into(), s(&src), "-o".into(), s(&base)]);
    let turns = ok(&["turns", base.to_str().unwrap()]);
    let mut file = String::from("session_id,turn_id,t_start,t_end,labels,annotator,note\n");
    for line in turns.lines().skip(1).take(4) {
        let c: Vec<&str> = line.split(',').collect();
        file.push_str(&format!(
            "{},{},,,LEFT|FRONT|RIGHT,ann,crash test\n",
            c[0], c[1]
        ));
    }
    let rel = t.path().join("relabels.csv");
    std::fs::write(&rel, file).unwrap();
    let parent = t.path().join("out");
    let work = parent.join("work");
    let reset = || {
        let _ = std::fs::remove_dir_all(&parent);
        std::fs::create_dir_all(&parent).unwrap();
        let st = Command::new("cp")
            .arg("-a")
            .arg(&base)
            .arg(&work)
            .status()
            .unwrap();
        assert!(st.success());
    };
    let args = |_force: bool| {
        ["relabel", &s(&work), "--file", &s(&rel)]
            .map(String::from)
            .to_vec()
    };
    // The state before any relabel, and after a clean one.
    reset();
    let before = tree(&work);
    run_ok(&args(false));
    let after = tree(&work);
    assert_ne!(before, after, "the relabel changed nothing");
    let full_after = after.clone();
    let mut rng = Rng(seed() ^ 0x05e1_abe1);
    let clean_s = {
        reset();
        let t0 = Instant::now();
        run_ok(&args(false));
        t0.elapsed().as_secs_f64()
    };
    let (mut killed, mut old, mut new, mut mid) = (0, 0, 0, 0);
    // As in crash_loop: kill times scale with the fastest full run seen (a cold run found 14 of
    // 20 relabels done before their kill, the clean run having been slowed by a busy machine).
    let mut fastest_s = clean_s;
    for k in 0..kills() {
        reset();
        let at = Duration::from_secs_f64(rng.unit() * 1.2 * fastest_s);
        killed += run_and_kill(&args(false), at) as usize;
        // Either nothing happened or all of it did: labels.parquet and its audit together
        // (a killed run's hidden temporary files are the rerun's to clean up, checked below).
        let visible = |v: Vec<(PathBuf, (usize, u64))>| -> Vec<(PathBuf, (usize, u64))> {
            v.into_iter()
                .filter(|(p, _)| {
                    !p.components()
                        .any(|c| c.as_os_str().to_string_lossy().starts_with('.'))
                })
                .collect()
        };
        let now = visible(tree(&work));
        let (before, after) = (visible(before.clone()), visible(after.clone()));
        let was_before = now == before;
        // Killed between the commit's renames (a window of microseconds): some files are new,
        // and a complete journal says which. The next run rolls it forward, checked below.
        let journal_complete = || {
            std::fs::read_dir(work.join("synth-11"))
                .unwrap()
                .flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(".aigd-commit-"))
                .any(|e| {
                    std::fs::read_to_string(e.path()).is_ok_and(|t| t.lines().last() == Some("end"))
                })
        };
        if was_before {
            old += 1;
        } else if now == after {
            new += 1;
        } else if journal_complete() {
            mid += 1;
        } else {
            panic!("relabel kill {k} after {at:?}: the work dir is neither before nor after, and no complete commit journal says how to finish it (labels and audit disagree, or a stray file)");
        }
        // A rerun finishes the job (or repeats it): the clean result. From the state before,
        // it is a full run, which times the next kills.
        let t1 = Instant::now();
        run_ok(&args(false));
        if was_before {
            fastest_s = fastest_s.min(t1.elapsed().as_secs_f64());
        }
        assert_eq!(
            tree(&work),
            full_after,
            "relabel kill {k}: the rerun differs or left strays"
        );
        assert_eq!(names(&parent), ["work"], "relabel kill {k}: stray files");
    }
    println!(
        "relabel: clean run {clean_s:.2} s, fastest {fastest_s:.2} s; {killed} of {} killed; {old} left before, {new} after, {mid} mid-commit (rolled forward by the rerun); AIGD_CRASH_SEED={}",
        kills(),
        seed()
    );
    assert!(killed * 2 >= kills(), "only {killed} runs were killed");
}

/// Issue 17, concurrency: two `aigd split` runs into one output at once. One lands; the other
/// waits or is refused with a clear message; the dataset is never a mix of both.
#[test]
fn two_splits_into_one_output_never_mix() {
    let t = tempfile::tempdir().unwrap();
    let works = fixture_work(t.path());
    let reference = t.path().join("reference");
    let mut a = vec!["split".to_string()];
    a.extend(works.iter().cloned());
    run_ok(&[a.clone(), vec!["-o".into(), s(&reference)]].concat());
    let want = tree(&reference);
    // Another seed gives another assignment: a mix of the two would show.
    let mut other = a.clone();
    other.extend(["--seed".into(), "5".into()]);
    let other_ref = t.path().join("other");
    run_ok(&[other.clone(), vec!["-o".into(), s(&other_ref)]].concat());
    let want_other = tree(&other_ref);
    assert_ne!(want, want_other, "the two seeds give the same dataset");
    for round in 0..5 {
        let parent = t.path().join(format!("round-{round}"));
        std::fs::create_dir_all(&parent).unwrap();
        let ds = parent.join("ds");
        let spawn = |args: &[String]| {
            Command::new(env!("CARGO_BIN_EXE_aigd"))
                .args(args)
                .args(["-o", ds.to_str().unwrap()])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (p, q) = (spawn(&a), spawn(&other));
        let (op, oq) = (p.wait_with_output().unwrap(), q.wait_with_output().unwrap());
        let codes = (op.status.code(), oq.status.code());
        let got = tree(&ds);
        // Exactly one landed (the other found the output in place: no --force), whole.
        match codes {
            (Some(0), Some(1)) => {
                assert_eq!(got, want, "round {round}: not the first run's dataset");
                assert!(String::from_utf8_lossy(&oq.stderr).contains("already exists"));
            }
            (Some(1), Some(0)) => {
                assert_eq!(
                    got, want_other,
                    "round {round}: not the second run's dataset"
                );
                assert!(String::from_utf8_lossy(&op.stderr).contains("already exists"));
            }
            c => panic!("round {round}: exit codes {c:?}"),
        }
        assert_eq!(names(&parent), ["ds"], "round {round}: stray files");
    }
}
