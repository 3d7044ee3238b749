//! Issue 17, part 1: an uninstrumented mutation harness on the stable toolchain. Every parser
//! and reader gets mutated copies of a seed input made from the fixtures (bit flips, bytes
//! set to delimiters and digits, cuts, deleted, repeated and inserted chunks), and the binary
//! runs on each in a child process with a time limit and an address-space cap. Properties:
//!
//! - no panic (exit 101), abort or other signal, hang (over `LIMIT_S`) or unbounded memory;
//! - exit 0 or 1 only; a refusal (exit 1) names the mutated file;
//! - a refused command writes nothing: the output is absent or unchanged.
//!
//! `AIGD_FUZZ_CASES` (default 16 per target) and `AIGD_FUZZ_SEED` (default 17) set the budget
//! and the seed; each target prints both, so a failure is reproducible, and a failing case is
//! kept under the test's temporary dir name printed with it. `just fuzz-mutate` runs 500 cases
//! each; `just fuzz` runs the coverage-guided AFL++ targets of fuzz/, whose minimised crashes
//! are kept in fuzz/regressions/ and replayed here by `afl_regression_cases_pass`.

mod common;
use common::*;
// The AFL++ targets (fuzz/src/targets.rs), for replaying their regression cases in-process.
#[allow(dead_code)]
#[path = "../fuzz/src/targets.rs"]
mod targets;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Seconds one case may run.
const LIMIT_S: u64 = 60;
/// Address-space cap of one case, KiB (ulimit -v): far above a normal run, far below a leak.
const MEM_KIB: u64 = 8 << 20;

fn cases() -> usize {
    env_num("AIGD_FUZZ_CASES", 16)
}

fn seed() -> u64 {
    env_num("AIGD_FUZZ_SEED", 17)
}

/// One to four mutations of `b`, placed inside `region` (a byte range of `b`) when given.
fn mutate(rng: &mut Rng, b: &[u8], region: Option<std::ops::Range<usize>>) -> Vec<u8> {
    const BYTES: &[u8] = b",;\t\n\r\"-.0919eE+ \x00\xff\x80{}[]:";
    let mut v = b.to_vec();
    for _ in 0..1 + rng.below(4) {
        if v.is_empty() {
            v.push(b'0');
        }
        let r = region
            .clone()
            .filter(|r| r.end <= v.len() && r.start < r.end)
            .unwrap_or(0..v.len());
        let at = r.start + rng.below(r.len());
        match rng.below(8) {
            0 => v[at] ^= 1 << rng.below(8),
            1 => v[at] = BYTES[rng.below(BYTES.len())],
            2 => v[at] = rng.next() as u8,
            3 => v.truncate(at),
            4 => {
                let n = 1 + rng.below(64.min(v.len() - at));
                v.drain(at..at + n);
            }
            5 => {
                let n = 1 + rng.below(256.min(v.len() - at));
                let chunk = v[at..at + n].to_vec();
                let to = r.start + rng.below(r.len());
                v.splice(to.min(v.len())..to.min(v.len()), chunk);
            }
            6 => {
                let n = 1 + rng.below(16);
                let junk: Vec<u8> = (0..n).map(|_| BYTES[rng.below(BYTES.len())]).collect();
                v.splice(at..at, junk);
            }
            _ => {
                // A big-endian u32 set to an extreme (box sizes, counts, lengths).
                let x = [0u32, 1, 7, 0x7fff_ffff, 0xffff_ffff][rng.below(5)].to_be_bytes();
                for (i, byte) in x.iter().enumerate() {
                    if let Some(p) = v.get_mut(at + i) {
                        *p = *byte;
                    }
                }
            }
        }
    }
    v
}

/// Runs aigd with `args` under the time limit and the address-space cap.
fn run_capped(args: &[String]) -> (Output, bool) {
    common::run_capped(args, LIMIT_S, MEM_KIB)
}

/// Every file under `dir` with its bytes, sorted by path.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    if !dir.exists() {
        return out;
    }
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let p = e.path();
            if e.file_type().unwrap().is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// Writes one case's input under the given dir: (arguments, name a refusal must mention,
/// directory a refusal must leave unchanged).
type Prepare<'a> = dyn Fn(&Path, &[u8]) -> (Vec<String>, String, PathBuf) + 'a;

/// One target: `prepare` writes the mutated input for a case and returns the arguments, the
/// name a refusal must mention, and the directory that a refusal must leave as it was.
struct Target<'a> {
    name: &'a str,
    seed_bytes: Vec<u8>,
    region: Option<std::ops::Range<usize>>,
    prepare: &'a Prepare<'a>,
}

fn fuzz(t: Target<'_>) {
    let (n, s) = (cases(), seed());
    // Each target its own stream: the seed and the target's name.
    let mut rng = Rng(s ^ t
        .name
        .bytes()
        .fold(0u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64)));
    println!("fuzz {}: {n} cases, AIGD_FUZZ_SEED={s}", t.name);
    let (mut refused, mut accepted) = (0, 0);
    for case in 0..n {
        let dir = tempfile::tempdir().unwrap();
        let input = mutate(&mut rng, &t.seed_bytes, t.region.clone());
        let (args, names, out) = (t.prepare)(dir.path(), &input);
        let before = snapshot(&out);
        let (o, timed_out) = run_capped(&args);
        let keep = || {
            let k = dir.path().to_path_buf();
            std::mem::forget(dir);
            k
        };
        assert!(
            !timed_out,
            "{} case {case}: hung (> {LIMIT_S} s); kept in {}",
            t.name,
            keep().display()
        );
        let code = o.status.code();
        let err = stderr(&o);
        assert!(
            code == Some(0) || code == Some(1),
            "{} case {case}: exit {:?} (a panic is 101, a signal none): {err}\nkept in {}",
            t.name,
            o.status,
            keep().display()
        );
        if code == Some(1) {
            refused += 1;
            assert!(
                err.contains(&names),
                "{} case {case}: the refusal does not name {names}: {err}\nkept in {}",
                t.name,
                keep().display()
            );
            let after = snapshot(&out);
            assert!(
                before == after,
                "{} case {case}: a refused run changed {}\nkept in {}",
                t.name,
                out.display(),
                keep().display()
            );
        } else {
            accepted += 1;
        }
    }
    println!("fuzz {}: {refused} refused, {accepted} accepted", t.name);
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

/// Copies every file of `src` into `dst` (flat), hard-linking the large ones.
fn copy_dir(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let to = dst.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to);
        } else if e.metadata().unwrap().len() > 1 << 20 {
            std::fs::hard_link(e.path(), &to).unwrap();
        } else {
            std::fs::copy(e.path(), &to).unwrap();
        }
    }
}

/// The canonical session files: sensors.csv, session.json, gps.csv and directions.json of the
/// street fixture, and an orientation.csv, each read by `aigd label` (`--heading os` for the
/// last).
fn session_target(file: &'static str) {
    let fixture = root().join("fixtures/sessions/synth-13");
    let base = tempfile::tempdir().unwrap();
    let seed_dir = base.path().join("seed");
    copy_dir(&fixture, &seed_dir);
    std::fs::remove_file(seed_dir.join("truth.csv")).unwrap();
    if file == "orientation.csv" {
        // An upright phone (90° about x: the camera's −z axis level) on the sensors' clock, a
        // few rows per second. The identity quaternion, used before, has the camera axis
        // vertical, so no row gave a heading and every case was refused.
        let sensors = std::fs::read_to_string(seed_dir.join("sensors.csv")).unwrap();
        let mut o = String::from("time,qw,qx,qy,qz,yaw_deg\n");
        for l in sensors.lines().skip(1).step_by(10) {
            let t = l.split(',').next().unwrap();
            o.push_str(&format!("{t},0.70710678,0.70710678,0,0,0\n"));
        }
        std::fs::write(seed_dir.join("orientation.csv"), o).unwrap();
    }
    let seed_bytes = std::fs::read(seed_dir.join(file)).unwrap();
    let prepare = |d: &Path, input: &[u8]| {
        let sess = d.join("street");
        copy_dir(&seed_dir, &sess);
        std::fs::write(sess.join(file), input).unwrap();
        let out = d.join("out");
        let mut args = vec![
            "label".into(),
            s(&sess),
            "-o".into(),
            s(&out),
            "--json".into(),
        ];
        if file == "orientation.csv" {
            args.extend(["--heading".into(), "os".into()]);
        }
        (args, file.to_string(), out)
    };
    fuzz(Target {
        name: file,
        seed_bytes,
        region: None,
        prepare: &prepare,
    });
}

#[test]
fn fuzz_sensors_csv() {
    session_target("sensors.csv");
}

#[test]
fn fuzz_session_json() {
    session_target("session.json");
}

#[test]
fn fuzz_gps_csv() {
    session_target("gps.csv");
}

#[test]
fn fuzz_directions_json() {
    session_target("directions.json");
}

#[test]
fn fuzz_orientation_csv() {
    session_target("orientation.csv");
}

/// Ingests fixture synth-11 (no video) into a work dir under `dir`.
fn work_of(dir: &Path, ids: &[&str]) -> PathBuf {
    let work = dir.join("work");
    let mut a = vec!["ingest".to_string()];
    a.extend(
        ids.iter()
            .map(|i| s(&root().join("fixtures/sessions").join(i))),
    );
    a.extend(["-o".into(), s(&work)]);
    let refs: Vec<&str> = a.iter().map(String::as_str).collect();
    ok(&refs);
    work
}

#[test]
fn fuzz_relabel_csv() {
    let base = tempfile::tempdir().unwrap();
    let work = work_of(base.path(), &["synth-11"]);
    let turns = ok(&["turns", &s(&work)]);
    // A relabel file for the first turns, in the documented layout.
    let mut seed = String::from("session_id,turn_id,t_start,t_end,labels,annotator,note\n");
    for line in turns.lines().skip(1).take(3) {
        let c: Vec<&str> = line.split(',').collect();
        seed.push_str(&format!("{},{},,,LEFT|FRONT|RIGHT,ann,fuzz\n", c[0], c[1]));
    }
    let prepare = |d: &Path, input: &[u8]| {
        let w = d.join("work");
        copy_dir(&work, &w);
        let f = d.join("relabels.csv");
        std::fs::write(&f, input).unwrap();
        let args = vec!["relabel".into(), s(&w), "--file".into(), s(&f)];
        (args, "relabels.csv".to_string(), w)
    };
    fuzz(Target {
        name: "relabel-csv",
        seed_bytes: seed.into_bytes(),
        region: None,
        prepare: &prepare,
    });
}

/// An export made by the fixture tools from a canonical session.
fn export(dir: &Path, tool: &str, session: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(format!("{tool}-export"));
    let st = Command::new("python3")
        .arg(root().join("tests/tools").join(tool))
        .arg(root().join("fixtures/sessions").join(session))
        .arg(&out)
        .args(extra)
        .status()
        .unwrap();
    assert!(st.success(), "{tool} failed");
    out
}

fn export_target(name: &str, app: &str, src: &Path, file: &str) {
    let seed_bytes = std::fs::read(src.join(file)).unwrap();
    let region = file.ends_with(".mp4").then(|| {
        // The moov box and the timed-metadata samples sit at the end of the file.
        seed_bytes.len().saturating_sub(64 << 10)..seed_bytes.len()
    });
    let prepare = |d: &Path, input: &[u8]| {
        let e = d.join("export");
        copy_dir(src, &e);
        std::fs::write(e.join(file), input).unwrap();
        let out = d.join("sessions/out");
        std::fs::create_dir_all(d.join("sessions")).unwrap();
        let mut args: Vec<String> = vec!["import".into(), app.into(), s(&e), "-o".into(), s(&out)];
        args.extend([
            "--scene".into(),
            "s".into(),
            "--environment".into(),
            "outdoor".into(),
        ]);
        if app == "phyphox" {
            args.extend(["--start-time".into(), "1700000000".into()]);
        }
        let name = Path::new(file)
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        (args, name, d.join("sessions"))
    };
    fuzz(Target {
        name,
        seed_bytes,
        region,
        prepare: &prepare,
    });
}

#[test]
fn fuzz_phyphox_export() {
    let base = tempfile::tempdir().unwrap();
    let e = export(base.path(), "make_phyphox.py", "synth-11", &[]);
    export_target("phyphox-accelerometer", "phyphox", &e, "Accelerometer.csv");
    export_target("phyphox-time", "phyphox", &e, "meta/time.csv");
}

#[test]
fn fuzz_sensorlogger_export_and_its_timed_metadata() {
    let base = tempfile::tempdir().unwrap();
    let e = export(
        base.path(),
        "make_sensorlogger.py",
        "synth-12",
        &[
            "ios",
            "--standardised",
            "yes",
            "--camera",
            "--timed-metadata",
            "700",
        ],
    );
    export_target(
        "sensorlogger-gyroscope",
        "sensorlogger",
        &e,
        "Gyroscope.csv",
    );
    export_target("sensorlogger-metadata", "sensorlogger", &e, "Metadata.csv");
    let mp4 = std::fs::read_dir(e.join("Camera"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .file_name()
        .to_string_lossy()
        .into_owned();
    export_target(
        "sensorlogger-mp4",
        "sensorlogger",
        &e,
        &format!("Camera/{mp4}"),
    );
}

#[test]
fn fuzz_zip_export() {
    let base = tempfile::tempdir().unwrap();
    let e = export(base.path(), "make_phyphox.py", "synth-11", &[]);
    let zip = base.path().join("walk.zip");
    let st = Command::new("python3")
        .arg(root().join("tests/tools/make_zip.py"))
        .args(["folder"])
        .arg(&zip)
        .arg(&e)
        .status()
        .unwrap();
    assert!(st.success());
    let seed_bytes = std::fs::read(&zip).unwrap();
    // The central directory at the end holds the sizes and offsets the safety checks use.
    let region = Some(seed_bytes.len().saturating_sub(2048)..seed_bytes.len());
    let prepare = |d: &Path, input: &[u8]| {
        let z = d.join("walk.zip");
        std::fs::write(&z, input).unwrap();
        std::fs::create_dir_all(d.join("sessions")).unwrap();
        let out = d.join("sessions/out");
        let args = ["import", "phyphox", &s(&z), "-o", &s(&out), "--scene", "s"]
            .iter()
            .map(|x| x.to_string())
            .chain(["--environment", "indoor", "--start-time", "1700000000"].map(String::from))
            .collect();
        (args, "walk.zip".to_string(), d.join("sessions"))
    };
    fuzz(Target {
        name: "phyphox-zip",
        seed_bytes,
        region,
        prepare: &prepare,
    });
}

#[test]
fn fuzz_gopro_gpmf_and_boxes() {
    needs_realdata!("gopro-max-walk");
    let clip = realdata("gopro-max-walk").join("max-heromode.mp4");
    let seed_bytes = std::fs::read(&clip).unwrap();
    // Half the cases in the moov box (the file's last 42 KB), half in the telemetry samples.
    let moov = seed_bytes.len() - 42_142..seed_bytes.len();
    let mut f = std::fs::File::open(&clip).unwrap();
    let movie = aigd::import::mp4::read_movie(&mut f, &clip).unwrap();
    let tracks = aigd::import::mp4::tracks(&movie.moov, &clip).unwrap();
    let gpmd = tracks.iter().find(|t| &t.format == b"gpmd").unwrap();
    let first = gpmd.samples.first().unwrap().offset as usize;
    let last = gpmd
        .samples
        .last()
        .map(|s| s.offset as usize + s.size as usize)
        .unwrap();
    for (name, region) in [("gopro-moov", moov), ("gopro-gpmf", first..last)] {
        let prepare = |d: &Path, input: &[u8]| {
            let c = d.join("GH010001.MP4");
            std::fs::write(&c, input).unwrap();
            std::fs::create_dir_all(d.join("sessions")).unwrap();
            let out = d.join("sessions/out");
            let args = ["import", "gopro", &s(&c), "-o", &s(&out), "--scene", "s"]
                .iter()
                .map(|x| x.to_string())
                .chain(["--environment", "outdoor"].map(String::from))
                .collect();
            (args, "GH010001.MP4".to_string(), d.join("sessions"))
        };
        fuzz(Target {
            name,
            seed_bytes: seed_bytes.clone(),
            region: Some(region),
            prepare: &prepare,
        });
    }
}

#[test]
fn fuzz_split_assign_and_validate() {
    let base = tempfile::tempdir().unwrap();
    let work = work_of(
        base.path(),
        &["synth-11", "synth-12", "synth-13", "synth-14", "synth-15"],
    );
    let works: Vec<String> = std::fs::read_dir(&work)
        .unwrap()
        .map(|e| s(&e.unwrap().path()))
        .filter(|p| Path::new(p).is_dir())
        .collect();
    // --assign: a CSV of scene,split pins.
    let meta = |id: &str| -> String {
        let v: serde_json::Value = serde_json::from_slice(
            &std::fs::read(
                root()
                    .join("fixtures/sessions")
                    .join(id)
                    .join("session.json"),
            )
            .unwrap(),
        )
        .unwrap();
        v["scene"].as_str().unwrap().to_string()
    };
    let pins = format!(
        "scene,split\n{},train\n{},test\n",
        meta("synth-11"),
        meta("synth-13")
    );
    let prepare = |d: &Path, input: &[u8]| {
        let a = d.join("assign.csv");
        std::fs::write(&a, input).unwrap();
        std::fs::create_dir_all(d.join("out")).unwrap();
        let mut args: Vec<String> = vec!["split".into()];
        args.extend(works.iter().cloned());
        args.extend(["-o".into(), s(&d.join("out/ds")), "--assign".into(), s(&a)]);
        (args, "assign.csv".to_string(), d.join("out"))
    };
    fuzz(Target {
        name: "assign-csv",
        seed_bytes: pins.into_bytes(),
        region: None,
        prepare: &prepare,
    });
    // validate on a dataset with one file mutated: exit 0 or 1, never a panic.
    let ds = base.path().join("ds");
    let mut a = vec!["split".to_string()];
    a.extend(works.iter().cloned());
    a.extend(["-o".into(), s(&ds)]);
    let refs: Vec<&str> = a.iter().map(String::as_str).collect();
    ok(&refs);
    let files: Vec<PathBuf> = snapshot(&ds)
        .into_iter()
        .map(|(p, _)| p)
        .filter(|p| {
            let n = p.to_string_lossy();
            n.ends_with(".parquet") || n.ends_with(".mcap") || n.ends_with("manifest.json")
        })
        .collect();
    // One file of each name (the splits hold the same kinds).
    let mut seen = std::collections::BTreeSet::new();
    let files: Vec<PathBuf> = files
        .into_iter()
        .filter(|p| seen.insert(p.file_name().unwrap().to_os_string()))
        .collect();
    for f in &files {
        let rel = f.strip_prefix(&ds).unwrap().to_path_buf();
        let prepare = |d: &Path, input: &[u8]| {
            let c = d.join("ds");
            copy_dir(&ds, &c);
            std::fs::write(c.join(&rel), input).unwrap();
            let args = vec!["validate".into(), s(&c)];
            // validate writes nothing; its refusal lists the violations, each naming its file.
            let name = rel.file_name().unwrap().to_string_lossy().into_owned();
            (args, name, c)
        };
        fuzz(Target {
            name: &format!("validate-{}", rel.display()),
            seed_bytes: std::fs::read(f).unwrap(),
            region: None,
            prepare: &prepare,
        });
    }
}

/// Every case kept in fuzz/regressions/<target>/ (crashes AFL++ found, minimised, named after
/// what broke) runs through the same in-process target that `just fuzz` ran, over a base
/// directory made the same way: each must now pass the target's properties (no panic; a
/// refusal names the file).
#[test]
fn afl_regression_cases_pass() {
    let dir = root().join("fuzz/regressions");
    let mut cases: Vec<(String, PathBuf)> = Vec::new();
    for t in std::fs::read_dir(&dir).unwrap() {
        let t = t.unwrap();
        if !t.file_type().unwrap().is_dir() {
            continue;
        }
        let name = t.file_name().to_string_lossy().into_owned();
        assert!(
            targets::TARGETS.contains(&name.as_str()),
            "fuzz/regressions/{name}: not a fuzz target (fuzz/src/targets.rs)"
        );
        for c in std::fs::read_dir(t.path()).unwrap() {
            cases.push((name.clone(), c.unwrap().path()));
        }
    }
    cases.sort();
    println!("AFL regression cases: {}", cases.len());
    if cases.is_empty() {
        return;
    }
    let base = tempfile::tempdir().unwrap();
    targets::prepare(base.path());
    let scratch = tempfile::tempdir().unwrap();
    let mut harnesses = std::collections::BTreeMap::new();
    for (t, case) in &cases {
        let h = harnesses
            .entry(t.clone())
            .or_insert_with(|| targets::Harness::new(t, base.path(), &scratch.path().join(t)));
        println!("{t}: {}", case.display());
        let refused = h.run(&std::fs::read(case).unwrap());
        println!("  {}", refused.as_deref().unwrap_or("accepted"));
    }
}
