//! The coverage-guided fuzz targets of issue 17, shared by the AFL++ binaries of this crate
//! (`fuzz/src/bin/<target>.rs`) and by `cargo test`, which replays every case kept in
//! `fuzz/regressions/<target>/` through the same code (tests/fuzz.rs includes this file).
//!
//! Each target calls the library in-process on one input. A reader that takes a path reads the
//! input from a file in a scratch directory of the process; the other files it needs come from
//! a base directory made once by [`prepare`] from fixtures/ (and the GoPro clip in
//! ../shared/realdata). Properties, checked by panicking (AFL records a crash):
//!
//! - no panic, abort, hang or unbounded allocation (afl-fuzz's `-t` and `-m` catch the last
//!   two);
//! - every refusal is a typed error whose message names the mutated file.
//!
//! Targets with several files (an export's CSVs, a dataset's files) take the file from the
//! input's first byte (modulo their count) and its content from the rest; every other file is
//! rewritten to its original first, so that one case never sees what an earlier one left.

use aigd::import::archive::{Export, Limits};
use aigd::session::SensorChecks;
use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// Every target, in the order `just fuzz` runs them.
pub const TARGETS: &[&str] = &[
    "sensors-csv",
    "session-json",
    "gps-csv",
    "directions-json",
    "orientation-csv",
    "relabel",
    "assign-csv",
    "phyphox-folder",
    "phyphox-zip",
    "sensorlogger-folder",
    "sensorlogger-zip",
    "sensorlogger-mp4",
    "gopro-mp4",
    "gpmf",
    "validate",
];

/// The repository root: this file is compiled from fuzz/ (the AFL binaries) and from the root
/// (tests/fuzz.rs).
pub fn repo() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    if here.join("fixtures").is_dir() {
        here.to_path_buf()
    } else {
        here.parent().expect("fuzz/ has a parent").to_path_buf()
    }
}

/// The real recordings, when present: `AIGD_REALDATA` (relative to the repository root when
/// relative), else ../shared/realdata beside the repository, as tests/common says.
pub fn realdata() -> Option<PathBuf> {
    let d = match std::env::var_os("AIGD_REALDATA").filter(|v| !v.is_empty()) {
        Some(v) => repo().join(v),
        None => repo().join("..").join("shared").join("realdata"),
    };
    d.is_dir().then_some(d)
}

/// One file a target may mutate, with the bytes it holds between cases.
struct Slot {
    path: PathBuf,
    original: Vec<u8>,
}

/// What a target checks once it has run.
enum Check {
    /// A library error must name this file.
    Names(String),
    /// Only "no panic": the reader has no file (it returns `Option` or a bare message).
    NoPanic,
}

/// One target, set up in a scratch directory of its process.
pub struct Harness {
    name: String,
    scratch: PathBuf,
    slots: Vec<Slot>,
    relabel_sessions: HashMap<String, aigd::labels::relabel::SessionInfo>,
    known_scenes: BTreeSet<String>,
}

fn copy_dir(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let to = dst.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to);
        } else {
            std::fs::copy(e.path(), &to).unwrap();
        }
    }
}

/// Every file under `dir`, as paths relative to it, sorted.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_dir() {
                stack.push(e.path());
            } else {
                out.push(e.path().strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// The files of an export folder a selector target mutates: its CSVs (not the camera video,
/// which `sensorlogger-mp4` covers).
fn export_slots(dir: &Path) -> Vec<PathBuf> {
    files_under(dir)
        .into_iter()
        .filter(|p| !p.starts_with("Camera"))
        .collect()
}

/// The files of the dataset `validate` mutates: one of each name among manifest.json, the
/// Parquet files and the session `.mcap` files (the splits hold the same kinds).
fn dataset_slots(dir: &Path) -> Vec<PathBuf> {
    let mut seen = BTreeSet::new();
    files_under(dir)
        .into_iter()
        .filter(|p| {
            let n = p.to_string_lossy();
            n.ends_with(".parquet") || n.ends_with(".mcap") || n.ends_with("manifest.json")
        })
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy().into_owned();
            // One .mcap stands for all sessions' files.
            let key = if n.ends_with(".mcap") {
                "mcap".into()
            } else {
                n
            };
            seen.insert(key)
        })
        .collect()
}

fn slot(path: PathBuf) -> Slot {
    let original = std::fs::read(&path).unwrap();
    Slot { path, original }
}

impl Harness {
    /// Sets target `name` up under `scratch` (made here; the caller removes it) from `base`,
    /// which [`prepare`] made.
    pub fn new(name: &str, base: &Path, scratch: &Path) -> Harness {
        assert!(TARGETS.contains(&name), "no fuzz target {name:?}");
        std::fs::create_dir_all(scratch).unwrap();
        let mut h = Harness {
            name: name.to_string(),
            scratch: scratch.to_path_buf(),
            slots: Vec::new(),
            relabel_sessions: HashMap::new(),
            known_scenes: BTreeSet::new(),
        };
        let file_of = |dir: &str, f: &str| {
            copy_dir(&base.join(dir), &scratch.join(dir));
            vec![slot(scratch.join(dir).join(f))]
        };
        h.slots = match name {
            "sensors-csv" => file_of("street", "sensors.csv"),
            "session-json" => file_of("street", "session.json"),
            "gps-csv" => file_of("street", "gps.csv"),
            "directions-json" => file_of("street", "directions.json"),
            "orientation-csv" => file_of("street", "orientation.csv"),
            "relabel" => {
                h.relabel_sessions = relabel_sessions(&base.join("work"));
                vec![Slot {
                    path: scratch.join("relabels.csv"),
                    original: Vec::new(),
                }]
            }
            "assign-csv" => {
                h.known_scenes = std::fs::read_to_string(base.join("scenes.txt"))
                    .unwrap()
                    .lines()
                    .map(String::from)
                    .collect();
                vec![Slot {
                    path: scratch.join("assign.csv"),
                    original: Vec::new(),
                }]
            }
            "phyphox-folder" | "sensorlogger-folder" => {
                let app = name.trim_end_matches("-folder");
                copy_dir(&base.join(app), &scratch.join(app));
                export_slots(&scratch.join(app))
                    .into_iter()
                    .map(|p| slot(scratch.join(app).join(p)))
                    .collect()
            }
            "phyphox-zip" | "sensorlogger-zip" => vec![Slot {
                path: scratch.join("walk.zip"),
                original: Vec::new(),
            }],
            "gopro-mp4" => vec![Slot {
                path: scratch.join("GH010001.MP4"),
                original: Vec::new(),
            }],
            "validate" => {
                copy_dir(&base.join("dataset"), &scratch.join("dataset"));
                dataset_slots(&scratch.join("dataset"))
                    .into_iter()
                    .map(|p| slot(scratch.join("dataset").join(p)))
                    .collect()
            }
            _ => Vec::new(), // in memory: sensorlogger-mp4, gpmf
        };
        h
    }

    /// Runs the target on one input: the refusal's message, or `None` when the library
    /// accepted it. Panics when a property fails.
    pub fn run(&self, data: &[u8]) -> Option<String> {
        // The file and the content: a selector byte first when there are several files.
        let (pick, content) = match self.slots.len() {
            0 | 1 => (0, data),
            n => match data.split_first() {
                Some((b, rest)) => (*b as usize % n, rest),
                None => return None,
            },
        };
        for (i, s) in self.slots.iter().enumerate() {
            let bytes = if i == pick { content } else { &s.original };
            std::fs::write(&s.path, bytes).unwrap();
        }
        let name_of = |i: usize| {
            self.slots[i]
                .path
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        };
        let check = match self.slots.is_empty() {
            true => Check::NoPanic,
            false => Check::Names(name_of(pick)),
        };
        let s = &self.scratch;
        let result: aigd::Result<()> = match self.name.as_str() {
            "sensors-csv" | "session-json" | "gps-csv" | "directions-json" => {
                label(&s.join("street"), aigd::heading::HeadingMethod::Auto)
            }
            "orientation-csv" => label(&s.join("street"), aigd::heading::HeadingMethod::Os),
            "relabel" => {
                relabel(&self.slots[0].path, &self.relabel_sessions);
                Ok(())
            }
            "assign-csv" => aigd::dataset::build::read_pins(
                &self.slots[0].path,
                aigd::dataset::Grouping::Scene,
                &self.known_scenes,
            )
            .map(drop),
            "phyphox-folder" => import_phyphox(&s.join("phyphox")),
            "phyphox-zip" => import_phyphox(&self.slots[0].path),
            "sensorlogger-folder" => import_sensorlogger(&s.join("sensorlogger")),
            "sensorlogger-zip" => import_sensorlogger(&self.slots[0].path),
            "sensorlogger-mp4" => {
                if let Some(t) = aigd::import::timed_meta::read_epoch_track(data) {
                    let _ = t.start_time();
                }
                Ok(())
            }
            "gopro-mp4" => {
                aigd::import::gopro::import(&[self.slots[0].path.clone()], None).map(drop)
            }
            "gpmf" => {
                if let Ok(streams) = aigd::import::gpmf::parse_payload(data) {
                    for st in &streams {
                        for i in 0..st.len() {
                            let _ = st.scaled(i);
                        }
                    }
                }
                Ok(())
            }
            "validate" => validate(&s.join("dataset"), &name_of(pick)),
            other => unreachable!("target {other}"),
        };
        if let (Err(e), Check::Names(file)) = (&result, &check) {
            let m = e.to_string();
            assert!(
                m.contains(file.as_str()),
                "{}: a refusal that does not name {file}: {m}",
                self.name
            );
        }
        result.err().map(|e| e.to_string())
    }
}

/// `aigd label`'s reading and labelling of a session directory.
fn label(dir: &Path, method: aigd::heading::HeadingMethod) -> aigd::Result<()> {
    let s = aigd::session::read_session(dir, SensorChecks::default())?;
    let o = aigd::pipeline::LabelOptions {
        method,
        ..Default::default()
    };
    aigd::pipeline::label_session(&s, &o).map(drop)
}

/// Every session's frames and turn events of a work dir, as `aigd relabel` reads them.
fn relabel_sessions(work: &Path) -> HashMap<String, aigd::labels::relabel::SessionInfo> {
    let mut out = HashMap::new();
    for d in std::fs::read_dir(work).unwrap() {
        let f = d.unwrap().path().join(aigd::work::LABELS_FILE);
        if !f.is_file() {
            continue;
        }
        let (id, frames, meta) = aigd::work::labels::read_labels(&f).unwrap();
        let rec = aigd::work::LabelRecord::from_metadata(&f, &meta).unwrap();
        let events = aigd::labels::turns::turn_events(&id, &frames, rec.fps, rec.window_s);
        out.insert(
            id,
            aigd::labels::relabel::SessionInfo {
                frames,
                events,
                fps: rec.fps,
            },
        );
    }
    out
}

/// `aigd relabel`'s reading and planning of a relabel file (`--window` 2 s, its default). The
/// command adds the file's name to the problems; each must have a line and a message.
fn relabel(file: &Path, sessions: &HashMap<String, aigd::labels::relabel::SessionInfo>) {
    let text = match aigd::session::read::read_text(file, aigd::session::read::MAX_TABLE) {
        Ok(t) => t,
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("relabels.csv"), "relabel: {m}");
            return;
        }
    };
    match aigd::labels::relabel::parse_relabels(&text) {
        Ok(rows) => {
            let (_, errors, warnings) = aigd::labels::relabel::plan(&rows, sessions, 2.0, false);
            for p in errors.iter().chain(&warnings) {
                assert!(
                    !p.what.to_string().is_empty(),
                    "relabel: a problem without a message"
                );
            }
        }
        Err(problems) => {
            assert!(!problems.is_empty(), "relabel: refused without a problem");
        }
    }
}

fn import_phyphox(export: &Path) -> aigd::Result<()> {
    let mut e = Export::open(export, Limits::default())?;
    aigd::import::phyphox::import(&mut e, Some(1_700_000_000.0)).map(drop)
}

fn import_sensorlogger(export: &Path) -> aigd::Result<()> {
    let mut e = Export::open(export, Limits::default())?;
    aigd::import::sensorlogger::import(&mut e, None, export).map(drop)
}

/// `aigd validate` on the dataset: an error, or each violation, must name the file.
fn validate(dataset: &Path, file: &str) -> aigd::Result<()> {
    let r = aigd::dataset::validate::validate(dataset)?;
    if !r.violations.is_empty() {
        assert!(
            r.violations
                .iter()
                .any(|v| v.file.contains(file) || v.problem.contains(file)),
            "validate: no violation names {file}: {:?}",
            r.violations
        );
    }
    Ok(())
}

/// Makes the base directory every target reads besides its input: the street fixture with an
/// orientation.csv, a work dir and a dataset of the five fixtures, phyphox and Sensor Logger
/// exports made by tests/tools/ (folders and zips), and the scenes the `--assign` pins name.
pub fn prepare(base: &Path) {
    let fixtures = repo().join("fixtures/sessions");
    let street = base.join("street");
    copy_dir(&fixtures.join("synth-13"), &street);
    std::fs::remove_file(street.join("truth.csv")).unwrap();
    // The phone upright (90° about x, so the camera's −z axis is level), facing north, on
    // the sensors' clock, a few rows per second. (The identity has the camera axis vertical:
    // no heading at all.)
    let sensors = std::fs::read_to_string(street.join("sensors.csv")).unwrap();
    let mut o = String::from("time,qw,qx,qy,qz,yaw_deg\n");
    for l in sensors.lines().skip(1).step_by(10) {
        let t = l.split(',').next().unwrap();
        o.push_str(&format!("{t},0.70710678,0.70710678,0,0,0\n"));
    }
    std::fs::write(street.join("orientation.csv"), o).unwrap();

    let ids = ["synth-11", "synth-12", "synth-13", "synth-14", "synth-15"];
    let work = base.join("work");
    let mut scenes = String::new();
    for id in ids {
        let opts = aigd::ingest::IngestOptions::default();
        aigd::ingest::ingest_session(&fixtures.join(id), &work, &opts, false).unwrap();
        let meta = aigd::session::read_meta(&fixtures.join(id)).unwrap();
        scenes.push_str(&format!("{}\n", meta.scene));
    }
    std::fs::write(base.join("scenes.txt"), scenes).unwrap();
    let dirs: Vec<PathBuf> = std::fs::read_dir(&work)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    let so = aigd::dataset::build::SplitOptions {
        jobs: 1,
        ..Default::default()
    };
    aigd::dataset::build::split_dataset(&dirs, &base.join("dataset"), &so).unwrap();

    let tool = |t: &str, session: &str, out: &Path, extra: &[&str]| {
        let st = std::process::Command::new("python3")
            .arg(repo().join("tests/tools").join(t))
            .arg(fixtures.join(session))
            .arg(out)
            .args(extra)
            .status()
            .unwrap();
        assert!(st.success(), "{t} failed");
    };
    tool("make_phyphox.py", "synth-11", &base.join("phyphox"), &[]);
    let sl = ["ios", "--standardised", "yes"];
    // The shortest fixture for the export (AFL mutates small inputs faster); synth-12 for
    // the camera clip, which synth-11 has not.
    let sl_dir = base.join("sensorlogger");
    tool("make_sensorlogger.py", "synth-11", &sl_dir, &sl);
    let cam = [&sl[..], &["--camera", "--timed-metadata", "700"]].concat();
    tool(
        "make_sensorlogger.py",
        "synth-12",
        &base.join("camera"),
        &cam,
    );
    for app in ["phyphox", "sensorlogger"] {
        let st = std::process::Command::new("python3")
            .arg(repo().join("tests/tools/make_zip.py"))
            .arg("folder")
            .arg(base.join(format!("{app}.zip")))
            .arg(base.join(app))
            .status()
            .unwrap();
        assert!(st.success(), "make_zip.py failed");
    }
}

/// The seed inputs of target `name`, from `base`.
pub fn seeds(name: &str, base: &Path) -> Vec<Vec<u8>> {
    let read = |p: PathBuf| std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let street = base.join("street");
    let selector = |dir: &Path, slots: Vec<PathBuf>| -> Vec<Vec<u8>> {
        slots
            .iter()
            .enumerate()
            .map(|(i, p)| [vec![i as u8], read(dir.join(p))].concat())
            .collect()
    };
    match name {
        "sensors-csv" => {
            // Its first 5 s: AFL mutates small inputs faster, and label needs 2 H = 2 s.
            let text = String::from_utf8(read(street.join("sensors.csv"))).unwrap();
            let head: String = text.lines().take(501).map(|l| format!("{l}\n")).collect();
            vec![head.into_bytes()]
        }
        "session-json" | "gps-csv" | "directions-json" | "orientation-csv" => {
            let file = name.replacen('-', ".", 1);
            vec![read(street.join(file))]
        }
        "relabel" => {
            let events: Vec<(String, String)> = relabel_sessions(&base.join("work"))
                .into_values()
                .flat_map(|s| s.events)
                .map(|e| (e.session_id, e.turn_id))
                .take(3)
                .collect();
            let mut csv = String::from("session_id,turn_id,t_start,t_end,labels,annotator,note\n");
            let mut jsonl = String::new();
            for (s, t) in &events {
                csv.push_str(&format!("{s},{t},,,LEFT|FRONT|RIGHT,ann,fuzz\n"));
                jsonl.push_str(&format!(
                    "{{\"session_id\": \"{s}\", \"turn_id\": \"{t}\", \"labels\": [\"LEFT\", \"FRONT\"], \"note\": \"fuzz\"}}\n"
                ));
            }
            if let Some((s, _)) = events.first() {
                csv.push_str(&format!("{s},,10,12,front|left,,\n"));
            }
            vec![csv.into_bytes(), jsonl.into_bytes()]
        }
        "assign-csv" => {
            let scenes: Vec<String> = std::fs::read_to_string(base.join("scenes.txt"))
                .unwrap()
                .lines()
                .map(String::from)
                .collect();
            vec![format!("scene,split\n{},train\n{},test\n", scenes[0], scenes[2]).into_bytes()]
        }
        "phyphox-folder" | "sensorlogger-folder" => {
            let dir = base.join(name.trim_end_matches("-folder"));
            selector(&dir, export_slots(&dir))
        }
        "phyphox-zip" => vec![read(base.join("phyphox.zip"))],
        "sensorlogger-zip" => vec![read(base.join("sensorlogger.zip"))],
        "sensorlogger-mp4" => files_under(&base.join("camera/Camera"))
            .into_iter()
            .map(|p| read(base.join("camera/Camera").join(p)))
            .collect(),
        "gopro-mp4" => match realdata() {
            Some(d) => vec![small_gopro(&d.join("gopro-max-walk/max-heromode.mp4"))],
            None => Vec::new(),
        },
        "gpmf" => match realdata() {
            Some(d) => gpmf_samples(&d.join("gopro-max-walk/max-heromode.mp4"), 4),
            None => Vec::new(),
        },
        "validate" => {
            let dir = base.join("dataset");
            selector(&dir, dataset_slots(&dir))
        }
        other => panic!("no fuzz target {other:?}"),
    }
}

/// The `trak` boxes of a `moov` payload whose first sample entry is `format`, as
/// (trak, stbl) boxes.
fn trak_with(moov: &[u8], format: &[u8; 4]) -> Option<aigd::import::mp4::Box4> {
    use aigd::import::mp4::{children, find};
    for t in children(moov, 0, moov.len())
        .into_iter()
        .filter(|c| &c.kind == b"trak")
    {
        let stbl = find(&children(moov, t.start, t.end), b"mdia")
            .and_then(|m| find(&children(moov, m.start, m.end), b"minf"))
            .and_then(|m| find(&children(moov, m.start, m.end), b"stbl"));
        let Some(stbl) = stbl else { continue };
        let stsd = find(&children(moov, stbl.start, stbl.end), b"stsd");
        if stsd.is_some_and(|s| moov.get(s.start + 12..s.start + 16) == Some(&format[..])) {
            return Some(stbl);
        }
    }
    None
}

/// A small GoPro file made from the clip: its `ftyp`, an `mdat` holding only the GPMF
/// telemetry chunks, and its `moov` with the telemetry track's chunk offsets moved onto them
/// (the video track's samples are never read by the importer, so their offsets may point past
/// the end). About 100 KB instead of 3.6 MB.
pub fn small_gopro(clip: &Path) -> Vec<u8> {
    use aigd::import::mp4::{be32, children, find};
    let b = std::fs::read(clip).unwrap();
    let top = children(&b, 0, b.len());
    let ftyp = find(&top, b"ftyp").expect("ftyp");
    let moov = find(&top, b"moov").expect("moov");
    let ftyp = &b[ftyp.start - 8..ftyp.end];
    let mut moov_payload = b[moov.start..moov.end].to_vec();
    let tracks = aigd::import::mp4::tracks(&moov_payload, clip).unwrap();
    let gpmd = tracks.iter().find(|t| &t.format == b"gpmd").expect("gpmd");
    let stbl = trak_with(&moov_payload, b"gpmd").expect("the gpmd track's stbl");
    let tables = children(&moov_payload, stbl.start, stbl.end);
    let (table, wide) = match find(&tables, b"stco") {
        Some(t) => (t, false),
        None => (find(&tables, b"co64").expect("stco or co64"), true),
    };
    let n = be32(&moov_payload, table.start + 4).unwrap() as usize;
    let width = if wide { 8 } else { 4 };
    let at = |i: usize| table.start + 8 + i * width;
    let offsets: Vec<u64> = (0..n)
        .map(|i| match wide {
            false => be32(&moov_payload, at(i)).unwrap() as u64,
            true => aigd::import::mp4::be64(&moov_payload, at(i)).unwrap(),
        })
        .collect();
    // Each chunk runs to the end of its last sample.
    let mut ends = offsets.clone();
    for s in &gpmd.samples {
        let c = offsets
            .iter()
            .rposition(|o| *o <= s.offset)
            .expect("a chunk");
        ends[c] = ends[c].max(s.offset + s.size as u64);
    }
    let mut mdat = Vec::new();
    let data_start = (ftyp.len() + 8) as u64;
    for (i, (o, e)) in offsets.iter().zip(&ends).enumerate() {
        let new = data_start + mdat.len() as u64;
        match wide {
            false => moov_payload[at(i)..at(i) + 4].copy_from_slice(&(new as u32).to_be_bytes()),
            true => moov_payload[at(i)..at(i) + 8].copy_from_slice(&new.to_be_bytes()),
        }
        mdat.extend_from_slice(&b[*o as usize..*e as usize]);
    }
    let mut out = ftyp.to_vec();
    out.extend_from_slice(&((mdat.len() + 8) as u32).to_be_bytes());
    out.extend_from_slice(b"mdat");
    out.extend_from_slice(&mdat);
    out.extend_from_slice(&((moov_payload.len() + 8) as u32).to_be_bytes());
    out.extend_from_slice(b"moov");
    out.extend_from_slice(&moov_payload);
    out
}

/// The first `n` GPMF payloads of the clip's telemetry track.
pub fn gpmf_samples(clip: &Path, n: usize) -> Vec<Vec<u8>> {
    let mut f = std::fs::File::open(clip).unwrap();
    let movie = aigd::import::mp4::read_movie(&mut f, clip).unwrap();
    let tracks = aigd::import::mp4::tracks(&movie.moov, clip).unwrap();
    let gpmd = tracks.iter().find(|t| &t.format == b"gpmd").expect("gpmd");
    gpmd.samples
        .iter()
        .take(n)
        .map(|s| aigd::import::mp4::read_sample(&mut f, s, movie.file_len, clip).unwrap())
        .collect()
}
