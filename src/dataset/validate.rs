//! `aigd validate`: re-reads a dataset and lists every way it disagrees with its manifest or
//! with itself. Nothing is fixed; the report says which file, row or scene is wrong.

use super::check::Check;
use super::examples::examples_schema;
use super::manifest::{hash_file, list_files, Manifest};
use super::mcap_out::{TOPIC_CAMERA, TOPIC_GPS, TOPIC_INTENT, TOPIC_LABELS};
use super::*;
use crate::error::Panicked;
use crate::write::parquet::frames_schema;
use foxglove::schemas::RawImage;
use foxglove::Decode;
use polars::prelude::*;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Violation {
    /// Path relative to the dataset root.
    pub file: String,
    /// 1-based row of a Parquet file, when one row is at fault.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub row: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scene: Option<String>,
    /// The sentence.
    pub problem: String,
    /// The kind and its values (`kind`, then the fields), beside the sentence.
    #[serde(flatten)]
    pub check: Check,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Checked {
    pub files: usize,
    pub examples: u64,
    pub frames: u64,
    pub mcap_files: usize,
    pub mcap_messages: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub ok: bool,
    pub checked: Checked,
    pub violations: Vec<Violation>,
}

/// At most this many row-level problems per file are listed; the rest are counted.
const ROW_LIMIT: usize = 50;

#[derive(Default)]
struct Sink {
    v: Vec<Violation>,
    per_file: HashMap<String, usize>,
}

impl Sink {
    fn push(&mut self, file: &str, row: Option<u64>, scene: Option<&str>, check: Check) {
        if row.is_some() {
            let n = self.per_file.entry(file.to_string()).or_default();
            *n += 1;
            if *n > ROW_LIMIT {
                return;
            }
        }
        self.v.push(Violation {
            file: file.to_string(),
            row,
            scene: scene.map(str::to_string),
            problem: check.to_string(),
            check,
        });
    }
    fn file(&mut self, file: &str, check: Check) {
        self.push(file, None, None, check);
    }
    fn new() -> Self {
        Sink {
            v: Vec::new(),
            per_file: HashMap::new(),
        }
    }
    /// Appends what `other` collected, as if it had been pushed here.
    fn absorb(&mut self, other: Sink) {
        for (f, n) in other.per_file {
            *self.per_file.entry(f).or_default() += n;
        }
        self.v.extend(other.v);
    }
}

/// What one split's examples hold, per session, for the cross-checks.
#[derive(Default, Clone, Copy)]
struct SessionTally {
    examples: u64,
    frames: u64,
    intent: u64,
    gps: u64,
}

fn schema_problems(df: &DataFrame, want: &Schema) -> Vec<Check> {
    let mut out = Vec::new();
    let have = df.schema();
    for (name, dtype) in want.iter() {
        let column = name.to_string();
        match have.get(name) {
            None => out.push(Check::ColumnMissing { column }),
            Some(d) if d != dtype => out.push(Check::ColumnType {
                column,
                seen: d.to_string(),
                expected: dtype.to_string(),
            }),
            _ => {}
        }
    }
    for name in have.iter_names() {
        if want.get(name).is_none() {
            out.push(Check::ColumnNotInSchema {
                column: name.to_string(),
            });
        }
    }
    out
}

/// Why a Parquet file could not be read row group by row group.
#[derive(Debug, thiserror::Error)]
enum GroupReadError {
    #[error("{0}")]
    Open(std::io::Error),
    #[error("the Parquet reader failed on it: {0}")]
    Panicked(Panicked),
    #[error("{0}")]
    Parquet(polars::error::PolarsError),
}

/// Reads a Parquet file one row group at a time and hands `f` each group's rows with the 0-based
/// index of its first row, so that memory holds one row group, not the file (a 57 h split's
/// frames are gigabytes). A file without row groups gives `f` one empty frame, so that its
/// schema is still checked. `f` returns false to stop reading.
fn read_row_groups(
    path: &Path,
    mut f: impl FnMut(&DataFrame, u64) -> bool,
) -> std::result::Result<(), GroupReadError> {
    let open = || std::fs::File::open(path).map_err(GroupReadError::Open);
    let guard = |r: std::result::Result<PolarsResult<DataFrame>, Panicked>| {
        r.map_err(GroupReadError::Panicked)?
            .map_err(GroupReadError::Parquet)
    };
    let mut head = ParquetReader::new(open()?);
    let meta = crate::error::catch_panic(|| {
        head.schema()?;
        head.get_metadata().cloned()
    })
    .map_err(GroupReadError::Panicked)?
    .map_err(GroupReadError::Parquet)?;
    if meta.row_groups.is_empty() {
        let df = guard(crate::error::catch_panic(|| {
            head.with_slice(Some((0, 0))).finish()
        }))?;
        f(&df, 0);
        return Ok(());
    }
    let mut start = 0usize;
    for group in &meta.row_groups {
        let n = group.num_rows();
        let mut r = ParquetReader::new(open()?);
        r.set_metadata(meta.clone());
        let df = guard(crate::error::catch_panic(|| {
            r.with_slice(Some((start, n))).finish()
        }))?;
        if !f(&df, start as u64) {
            break;
        }
        start += n;
    }
    Ok(())
}

/// A split's frame keys, (session_id, frame_index), in 8 bytes each: the session's number in
/// the order first seen, and the frame index. Each session id is stored once.
#[derive(Default)]
struct FrameKeys {
    ids: HashMap<String, u32>,
    names: Vec<String>,
    keys: HashSet<u64>,
}

impl FrameKeys {
    fn key(&self, session: &str, k: u32) -> Option<u64> {
        self.ids.get(session).map(|&n| (n as u64) << 32 | k as u64)
    }
    /// False when the key was already there.
    fn insert(&mut self, session: &str, k: u32) -> bool {
        let n = match self.ids.get(session) {
            Some(&n) => n,
            None => {
                let n = self.names.len() as u32;
                self.ids.insert(session.to_string(), n);
                self.names.push(session.to_string());
                n
            }
        };
        self.keys.insert((n as u64) << 32 | k as u64)
    }
    fn contains(&self, session: &str, k: u32) -> bool {
        self.key(session, k).is_some_and(|x| self.keys.contains(&x))
    }
    fn split(&self, x: u64) -> (&str, u32) {
        (&self.names[(x >> 32) as usize], x as u32)
    }
}

/// The dimensions in a PNG's IHDR, if `b` starts like a PNG.
fn png_size(b: &[u8]) -> Option<(u32, u32)> {
    const SIG: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    if b.len() < 24 || b[..8] != SIG || &b[12..16] != b"IHDR" {
        return None;
    }
    let be = |x: &[u8]| u32::from_be_bytes([x[0], x[1], x[2], x[3]]);
    Some((be(&b[16..20]), be(&b[20..24])))
}

/// The manifest's curation exclusions agree with its sessions and its `exclude_verdict`: no
/// session is both excluded and in a split, every excluded one is at or past the threshold, and
/// every kept one with a verdict is below it.
fn check_exclusions(m: &Manifest, sink: &mut Sink) {
    let kept: HashMap<&str, &manifest::SessionEntry> = m
        .sessions
        .iter()
        .map(|s| (s.session_id.as_str(), s))
        .collect();
    for e in &m.excluded {
        if let Some(s) = kept.get(e.session_id.as_str()) {
            sink.file(
                MANIFEST_FILE,
                Check::ExcludedInSplit {
                    session: e.session_id.clone(),
                    verdict: e.verdict.to_string(),
                    split: s.split.to_string(),
                },
            );
        }
        match m.params.exclude_verdict {
            None => sink.file(
                MANIFEST_FILE,
                Check::ExcludedWithoutRule {
                    session: e.session_id.clone(),
                },
            ),
            Some(w) if e.verdict < w => sink.file(
                MANIFEST_FILE,
                Check::ExcludedBelowRule {
                    session: e.session_id.clone(),
                    verdict: e.verdict.to_string(),
                    exclude_verdict: w.to_string(),
                },
            ),
            Some(_) => {}
        }
    }
    if let Some(w) = m.params.exclude_verdict {
        for s in &m.sessions {
            if let Some(v) = s.verdict.filter(|v| *v >= w) {
                sink.file(
                    MANIFEST_FILE,
                    Check::VerdictInSplit {
                        session: s.session_id.clone(),
                        verdict: v.to_string(),
                        split: s.split.to_string(),
                        exclude_verdict: w.to_string(),
                    },
                );
            }
        }
    }
}

pub fn validate(root: &Path) -> crate::Result<Report> {
    if !root.is_dir() {
        return Err(crate::Error::input(
            crate::error::Location::file(root),
            crate::error::Problem::value("the path", "not a directory", "a dataset directory"),
            "give the DATASET_DIR that aigd split wrote",
        ));
    }
    not_a_work_dir(root)?;
    let mut t = Tally::default();
    let m: Manifest = match std::fs::read(root.join(MANIFEST_FILE))
        .map_err(|e| e.to_string())
        .and_then(|b| serde_json::from_slice(&b).map_err(|e| e.to_string()))
    {
        Ok(m) => m,
        Err(e) => {
            t.sink.file(MANIFEST_FILE, unreadable("file", e));
            return Ok(finish(t.sink, t.checked));
        }
    };
    if m.format != FORMAT {
        t.sink.file(
            MANIFEST_FILE,
            Check::Format {
                seen: m.format.clone(),
                expected: FORMAT.to_string(),
            },
        );
    }
    check_files(root, &m, &mut t)?;
    check_exclusions(&m, &mut t.sink);
    let session_split: HashMap<&str, Split> = m
        .sessions
        .iter()
        .map(|s| (s.session_id.as_str(), s.split))
        .collect();
    let scene_splits: HashMap<&str, &Vec<Split>> = m
        .scenes
        .iter()
        .map(|s| (s.scene.as_str(), &s.splits))
        .collect();
    for split in Split::ALL {
        // Frames first: the set every reference must land in.
        let frame_keys = check_frames(root, split, &m, &mut t);
        let ep = format!("{split}/{EXAMPLES_FILE}");
        let refs = SplitRefs {
            ep: &ep,
            split,
            m: &m,
            frame_keys: &frame_keys,
            session_split: &session_split,
            scene_splits: &scene_splits,
        };
        let totals = check_split_examples(root, &refs, &mut t);
        check_unused(
            &format!("{split}/{FRAMES_FILE}"),
            &frame_keys,
            &totals,
            &mut t.sink,
        );
    }
    check_disjoint(&m, &t.seen, &mut t.sink);
    check_ratios(&m, &t.seen, &mut t.sink);
    // MCAP, one file per session.
    for s in &m.sessions {
        let st = t
            .seen
            .tallies
            .get(&(s.split, s.session_id.clone()))
            .copied()
            .unwrap_or_default();
        check_mcap(
            root,
            &s.mcap,
            &s.session_id,
            s.split,
            st,
            &mut t.checked,
            &mut t.sink,
        );
    }
    Ok(finish(t.sink, t.checked))
}

/// What a validation has found and counted so far, shared by its checks.
#[derive(Default)]
struct Tally {
    sink: Sink,
    checked: Checked,
    /// What the data says, per split.
    seen: Seen,
}

/// Every file is listed in the manifest, and every listed file is there with its size and
/// sha256.
fn check_files(root: &Path, m: &Manifest, t: &mut Tally) -> crate::Result<()> {
    let listed: BTreeMap<&str, &manifest::FileEntry> =
        m.files.iter().map(|f| (f.path.as_str(), f)).collect();
    let present = list_files(root)?;
    for rel in &present {
        if rel != MANIFEST_FILE && !listed.contains_key(rel.as_str()) {
            t.sink.file(rel, Check::NotListed);
        }
    }
    let present: BTreeSet<&str> = present.iter().map(|s| s.as_str()).collect();
    for f in &m.files {
        t.checked.files += 1;
        if !present.contains(f.path.as_str()) {
            t.sink.file(&f.path, Check::ListedButMissing);
            continue;
        }
        let (sha, bytes) = hash_file(&root.join(&f.path))?;
        if bytes != f.bytes {
            t.sink.file(
                &f.path,
                Check::Size {
                    bytes,
                    manifest: f.bytes,
                },
            );
        }
        if sha != f.sha256 {
            t.sink.file(
                &f.path,
                Check::Checksum {
                    sha256: sha,
                    manifest: f.sha256.clone(),
                },
            );
        }
    }
    Ok(())
}

/// One split's frames.parquet: schema, unique keys, PNGs of the recorded size, and the count.
/// What the pass finds is kept aside and only counted once the whole file has been read: an
/// unreadable file yields the one "cannot be read" problem, as when it was read whole. Returns
/// the frame keys (none when the file is unreadable).
fn check_frames(root: &Path, split: Split, m: &Manifest, t: &mut Tally) -> FrameKeys {
    let fp = format!("{split}/{FRAMES_FILE}");
    let want = m.splits.get(&split).cloned().unwrap_or_default();
    let mut pass = FramesPass {
        fp: &fp,
        px: m.params.image_size,
        frame_keys: FrameKeys::default(),
        per_session: Vec::new(),
        sink: Sink::new(),
        rows: 0,
    };
    let (mut schema_checked, mut schema_ok, mut columns_ok) = (false, true, true);
    let read = read_row_groups(&root.join(&fp), |df, first| {
        if !schema_checked {
            schema_checked = true;
            let probs = schema_problems(df, &frames_schema());
            schema_ok = probs.is_empty();
            for p in probs {
                pass.sink.file(&fp, p);
            }
        }
        if !schema_ok {
            return false;
        }
        pass.rows += df.height() as u64;
        if !pass.check_rows(df, first) {
            columns_ok = false;
        }
        true
    });
    match read {
        Err(e) => {
            t.sink.file(&fp, unreadable("parquet", e));
            FrameKeys::default()
        }
        Ok(()) => {
            let FramesPass {
                frame_keys,
                per_session,
                mut sink,
                rows,
                ..
            } = pass;
            if schema_ok && columns_ok {
                for (n, c) in per_session.iter().enumerate() {
                    let id = frame_keys.names[n].clone();
                    t.seen.tallies.entry((split, id)).or_default().frames += c;
                }
                t.checked.frames += rows;
                if rows != want.frames {
                    sink.file(
                        &fp,
                        Check::FrameCount {
                            frames: rows,
                            manifest: want.frames,
                        },
                    );
                }
            }
            t.sink.absorb(sink);
            frame_keys
        }
    }
}

/// What a pass over one split's frames.parquet has found so far.
struct FramesPass<'a> {
    fp: &'a str,
    /// The image size the manifest records (0: any).
    px: u32,
    frame_keys: FrameKeys,
    /// Frames per session, by the session's number in `frame_keys`.
    per_session: Vec<u64>,
    sink: Sink,
    rows: u64,
}

impl FramesPass<'_> {
    /// Checks one row group's keys and images (first row: file row `first + 1`); false when its
    /// columns cannot be read as their types (then no row is checked).
    fn check_rows(&mut self, df: &DataFrame, first: u64) -> bool {
        let fp = self.fp;
        let sid = df.column("session_id").and_then(|c| c.str().cloned());
        let fi = df.column("frame_index").and_then(|c| c.u32().cloned());
        let img = df
            .column("image")
            .and_then(|c| c.struct_().cloned())
            .and_then(|s| s.field_by_name("bytes"));
        let (Ok(sid), Ok(fi), Ok(img)) = (sid, fi, img) else {
            return false;
        };
        let bytes = img.binary().ok();
        for i in 0..df.height() {
            let row = Some(first + i as u64 + 1);
            let (Some(s), Some(k)) = (sid.get(i), fi.get(i)) else {
                let problem = null_key(&["session_id", "frame_index"]);
                self.sink.push(fp, row, None, problem);
                continue;
            };
            if !self.frame_keys.insert(s, k) {
                let problem = Check::DuplicateFrame {
                    session: s.to_string(),
                    frame: k,
                };
                self.sink.push(fp, row, None, problem);
            }
            self.count(s);
            let size = bytes.as_ref().and_then(|b| b.get(i)).and_then(png_size);
            if let Some(problem) = self.image_problem(s, k, size) {
                self.sink.push(fp, row, None, problem);
            }
        }
        true
    }

    /// Counts one frame of session `s` (already in `frame_keys`).
    fn count(&mut self, s: &str) {
        let n = self.frame_keys.ids[s] as usize;
        if self.per_session.len() <= n {
            self.per_session.resize(n + 1, 0);
        }
        self.per_session[n] += 1;
    }

    /// What is wrong with frame `s`/`k`'s image, given its PNG size if it is a PNG.
    fn image_problem(&self, s: &str, k: u32, size: Option<(u32, u32)>) -> Option<Check> {
        let px = self.px;
        match size {
            None => Some(Check::NotPng {
                session: s.to_string(),
                frame: k,
            }),
            Some((w, h)) if px > 0 && (w != px || h != px) => Some(Check::ImageSize {
                session: s.to_string(),
                frame: k,
                width: w,
                height: h,
                expected: px,
            }),
            _ => None,
        }
    }
}

/// One split's examples.parquet, against its frames and the manifest. What the pass finds is
/// counted only once the whole file has been read (see [`check_frames`]).
fn check_split_examples(root: &Path, refs: &SplitRefs, t: &mut Tally) -> ExampleTotals {
    let ep = refs.ep;
    let want = refs.m.splits.get(&refs.split).cloned().unwrap_or_default();
    let before = t.seen.clone();
    let mut totals = ExampleTotals::default();
    let mut esink = Sink::new();
    let (mut schema_checked, mut schema_ok, mut columns_ok) = (false, true, true);
    let seen = &mut t.seen;
    let read = read_row_groups(&root.join(ep), |df, first| {
        if !schema_checked {
            schema_checked = true;
            let probs = schema_problems(df, &examples_schema());
            schema_ok = probs.is_empty();
            for p in probs {
                esink.file(ep, p);
            }
        }
        if !schema_ok {
            return false;
        }
        totals.rows += df.height() as u64;
        if columns_ok {
            columns_ok = check_examples(df, first, refs, &mut totals, seen, &mut esink);
        }
        true
    });
    match read {
        Err(e) => {
            t.sink.file(ep, unreadable("parquet", e));
            t.seen = before;
            return ExampleTotals::default();
        }
        Ok(()) => {
            if schema_ok {
                if columns_ok {
                    examples_totals(&totals, ep, &want, &mut esink);
                }
                t.checked.examples += totals.rows;
            } else {
                totals = ExampleTotals::default();
            }
            t.sink.absorb(esink);
        }
    }
    totals
}

/// Every frame of a split is used by an example (when the examples could be read).
fn check_unused(fp: &str, frame_keys: &FrameKeys, totals: &ExampleTotals, sink: &mut Sink) {
    if frame_keys.keys.is_empty() || !totals.used_any {
        return;
    }
    let mut unused = 0usize;
    let mut first: Option<(&str, u32)> = None;
    for &x in frame_keys.keys.difference(&totals.used) {
        unused += 1;
        let key = frame_keys.split(x);
        if first.is_none_or(|f| key < f) {
            first = Some(key);
        }
    }
    if let Some((s, k)) = first {
        sink.file(
            fp,
            Check::UnusedFrames {
                count: unused as u64,
                first_session: s.to_string(),
                first_frame: k,
            },
        );
    }
}

/// No scene (when grouping by scene) and no session is in two splits.
fn check_disjoint(m: &Manifest, seen: &Seen, sink: &mut Sink) {
    for (scene, splits) in &seen.scene {
        if splits.len() > 1 && m.params.group == Grouping::Scene {
            let names: Vec<String> = splits.iter().map(|s| s.name().to_string()).collect();
            sink.push(
                MANIFEST_FILE,
                None,
                Some(scene),
                Check::SceneInSplits {
                    scene: scene.clone(),
                    splits: names,
                },
            );
        }
    }
    for (session, splits) in &seen.session {
        if splits.len() > 1 {
            let names: Vec<String> = splits.iter().map(|s| s.name().to_string()).collect();
            sink.file(
                MANIFEST_FILE,
                Check::SessionInSplits {
                    session: session.clone(),
                    splits: names,
                },
            );
        }
    }
    for sc in &m.scenes {
        if m.params.group == Grouping::Scene && sc.splits.len() != 1 {
            sink.push(
                MANIFEST_FILE,
                None,
                Some(&sc.scene),
                Check::SceneAssignments {
                    scene: sc.scene.clone(),
                    splits: sc.splits.len(),
                },
            );
        }
    }
}

/// The split ratios the manifest records are those of the data, per environment.
fn check_ratios(m: &Manifest, seen: &Seen, sink: &mut Sink) {
    for (env, c) in &seen.env_counts {
        let n: u64 = c.iter().sum();
        let Some(r) = m.ratios.get(env) else {
            sink.file(
                MANIFEST_FILE,
                Check::NoRatios {
                    environment: env.clone(),
                },
            );
            continue;
        };
        let share = c.map(|x| x as f64 / n.max(1) as f64);
        if share
            .iter()
            .zip(&r.achieved)
            .any(|(a, b)| (a - b).abs() > 1e-9)
            || r.examples != n
        {
            sink.file(
                MANIFEST_FILE,
                Check::Ratios {
                    environment: env.clone(),
                    examples: n,
                    shares: share,
                    manifest_examples: r.examples,
                    manifest_shares: r.achieved,
                },
            );
        }
    }
}

/// Refuses a work dir (or a session's) given in place of a dataset, naming the command that
/// makes one; a dataset without its manifest is a violation, not this.
fn not_a_work_dir(root: &Path) -> crate::Result<()> {
    let manifest = root.join(MANIFEST_FILE);
    if manifest.is_file() {
        return Ok(());
    }
    let Some(found) = crate::session::elsewhere::what_it_is(root).filter(|f| f.work_dir) else {
        return Ok(());
    };
    let what = found.what;
    Err(crate::Error::input(
        crate::error::Location::file(&manifest),
        crate::error::Problem::Missing {
            needed_for: format!("{} is {what}, not a dataset", root.display()),
            have: Vec::new(),
        },
        format!(
            "make a dataset of it first: aigd split {} -o DATASET_DIR, then aigd validate DATASET_DIR",
            root.display()
        ),
    ))
}

/// A file that cannot be read by `reading` ("file", "parquet", "mcap", "mcap_summary").
fn unreadable(reading: &str, e: impl std::fmt::Display) -> Check {
    Check::Unreadable {
        reading: reading.to_string(),
        detail: e.to_string(),
    }
}

/// A row where one of `columns` is null.
fn null_key(columns: &[&str]) -> Check {
    Check::NullKey {
        columns: columns.iter().map(|c| c.to_string()).collect(),
    }
}

fn finish(mut sink: Sink, checked: Checked) -> Report {
    let mut extra: Vec<(String, usize)> = sink
        .per_file
        .iter()
        .filter(|(_, &n)| n > ROW_LIMIT)
        .map(|(f, &n)| (f.clone(), n))
        .collect();
    extra.sort();
    for (f, n) in extra {
        let check = Check::MoreRowProblems {
            count: n - ROW_LIMIT,
        };
        sink.v.push(Violation {
            file: f,
            row: None,
            scene: None,
            problem: check.to_string(),
            check,
        });
    }
    Report {
        ok: sink.v.is_empty(),
        checked,
        violations: sink.v,
    }
}

/// What the data says across the splits, for the cross-checks after them: a few entries per
/// scene and per session, whatever the number of examples.
#[derive(Default, Clone)]
struct Seen {
    scene: BTreeMap<String, BTreeSet<Split>>,
    session: BTreeMap<String, BTreeSet<Split>>,
    env_counts: BTreeMap<String, [u64; 3]>,
    tallies: HashMap<(Split, String), SessionTally>,
}

/// What one split's examples are checked against.
struct SplitRefs<'a> {
    ep: &'a str,
    split: Split,
    m: &'a Manifest,
    frame_keys: &'a FrameKeys,
    session_split: &'a HashMap<&'a str, Split>,
    scene_splits: &'a HashMap<&'a str, &'a Vec<Split>>,
}

/// One split's examples, summed over its row groups for the comparison with the manifest.
#[derive(Default)]
struct ExampleTotals {
    rows: u64,
    counts: BTreeMap<String, manifest::Counts>,
    sessions_here: BTreeMap<String, BTreeSet<String>>,
    /// The frame keys referenced that are in the frames table.
    used: HashSet<u64>,
    /// Whether any frame was referenced at all.
    used_any: bool,
}

/// `map[k]`, inserted as the default when missing; allocates the key only then.
fn entry<'a, V: Default>(map: &'a mut BTreeMap<String, V>, k: &str) -> &'a mut V {
    if !map.contains_key(k) {
        map.insert(k.to_string(), V::default());
    }
    map.get_mut(k).expect("just inserted")
}

/// Checks one row group of a split's examples, whose first row is the file's row `first + 1`.
/// False when the columns cannot be read as their types (then no row is checked).
fn check_examples(
    df: &DataFrame,
    first: u64,
    refs: &SplitRefs,
    totals: &mut ExampleTotals,
    seen: &mut Seen,
    sink: &mut Sink,
) -> bool {
    let Some(cols) = ExampleColumns::read(df) else {
        return false;
    };
    for i in 0..df.height() {
        let row = Some(first + i as u64 + 1);
        let (Some(id), Some(sc), Some(en), Some(k)) = (
            cols.sid.get(i),
            cols.scene.get(i),
            cols.env.get(i),
            cols.fi.get(i),
        ) else {
            sink.push(
                refs.ep,
                row,
                None,
                null_key(&["session_id", "scene", "environment", "frame_index"]),
            );
            continue;
        };
        let r = ExampleRow {
            refs,
            cols: &cols,
            i,
            row,
            id,
            sc,
            en,
            k,
        };
        r.note_membership(totals, seen);
        r.check_assignment(sink);
        r.check_frame(totals, sink);
        r.check_context(totals, sink);
        r.check_intent(sink);
        let labels = r.check_labels(sink);
        r.count(labels, totals, seen);
    }
    true
}

/// One row group's example columns, read as their types.
struct ExampleColumns {
    sid: StringChunked,
    scene: StringChunked,
    env: StringChunked,
    src: StringChunked,
    left: BooleanChunked,
    right: BooleanChunked,
    front: BooleanChunked,
    fi: UInt32Chunked,
    ctx: ListChunked,
    /// Per row, whether `intent` is null (None when the column is absent).
    intent_null: Option<BooleanChunked>,
    cint: Option<ListChunked>,
    /// Per row, whether `gps_lat` is null (None when the column is absent).
    gps_null: Option<BooleanChunked>,
}

impl ExampleColumns {
    /// The columns, or None when one the checks need cannot be read as its type.
    fn read(df: &DataFrame) -> Option<Self> {
        let s = |n: &str| df.column(n).ok().and_then(|c| c.str().ok().cloned());
        let b = |n: &str| df.column(n).ok().and_then(|c| c.bool().ok().cloned());
        let (Some(sid), Some(scene), Some(env), Some(src)) = (
            s("session_id"),
            s("scene"),
            s("environment"),
            s("label_source"),
        ) else {
            return None;
        };
        let (Some(left), Some(right), Some(front)) = (b("left"), b("right"), b("front")) else {
            return None;
        };
        let fi = df
            .column("frame_index")
            .and_then(|c| c.u32().cloned())
            .ok()?;
        let ctx = df.column("context").and_then(|c| c.list().cloned()).ok()?;
        Some(ExampleColumns {
            sid,
            scene,
            env,
            src,
            left,
            right,
            front,
            fi,
            ctx,
            intent_null: df.column("intent").ok().map(|c| c.is_null()),
            cint: df
                .column("context_intent")
                .and_then(|c| c.list().cloned())
                .ok(),
            gps_null: df.column("gps_lat").ok().map(|c| c.is_null()),
        })
    }
}

/// One example row whose keys are all set, with what it is checked against.
struct ExampleRow<'a> {
    refs: &'a SplitRefs<'a>,
    cols: &'a ExampleColumns,
    /// The row's index in its row group.
    i: usize,
    /// The row's 1-based number in the file.
    row: Option<u64>,
    id: &'a str,
    sc: &'a str,
    en: &'a str,
    k: u32,
}

impl ExampleRow<'_> {
    /// The row's frame `k` (or a context frame) is not among its split's frames.
    fn not_in_split(&self, k: u32, context: bool) -> Check {
        Check::FrameNotInSplit {
            session: self.id.to_string(),
            frame: k,
            split: self.refs.split.to_string(),
            context,
        }
    }

    /// Reports `problem` at this row and its scene.
    fn push(&self, sink: &mut Sink, problem: Check) {
        sink.push(self.refs.ep, self.row, Some(self.sc), problem);
    }

    /// Records the row's scene, session, and session per environment as seen in this split.
    fn note_membership(&self, totals: &mut ExampleTotals, seen: &mut Seen) {
        let split = self.refs.split;
        entry(&mut seen.scene, self.sc).insert(split);
        entry(&mut seen.session, self.id).insert(split);
        let here = entry(&mut totals.sessions_here, self.en);
        if !here.contains(self.id) {
            here.insert(self.id.to_string());
        }
    }

    /// The manifest puts the row's session and scene in this split.
    fn check_assignment(&self, sink: &mut Sink) {
        let (id, sc, split) = (self.id, self.sc, self.refs.split);
        match self.refs.session_split.get(id) {
            None => self.push(
                sink,
                Check::SessionNotInManifest {
                    session: id.to_string(),
                },
            ),
            Some(&s) if s != split => self.push(
                sink,
                Check::SessionInOtherSplit {
                    session: id.to_string(),
                    manifest: s.to_string(),
                },
            ),
            _ => {}
        }
        match self.refs.scene_splits.get(sc) {
            None => self.push(
                sink,
                Check::SceneNotInManifest {
                    scene: sc.to_string(),
                },
            ),
            Some(v) if !v.contains(&split) => self.push(
                sink,
                Check::SceneNotInSplit {
                    scene: sc.to_string(),
                    split: split.to_string(),
                },
            ),
            _ => {}
        }
    }

    /// The row's frame is in the split's frames; marks it used.
    fn check_frame(&self, totals: &mut ExampleTotals, sink: &mut Sink) {
        let (id, k) = (self.id, self.k);
        totals.used_any = true;
        if !self.refs.frame_keys.contains(id, k) {
            self.push(sink, self.not_in_split(k, false));
        } else if let Some(x) = self.refs.frame_keys.key(id, k) {
            totals.used.insert(x);
        }
    }

    /// The context has the manifest's length and every entry is set and passes the frame check.
    fn check_context(&self, totals: &mut ExampleTotals, sink: &mut Sink) {
        let params = &self.refs.m.params;
        let Some(c) = self.cols.ctx.get_as_series(self.i) else {
            return self.push(sink, Check::ContextNull);
        };
        let c: Vec<Option<u32>> = c.u32().map(|c| c.iter().collect()).unwrap_or_default();
        if c.len() != params.context_frames {
            self.push(
                sink,
                Check::ContextLength {
                    frames: c.len(),
                    expected: params.context_frames,
                },
            );
        }
        for (j, x) in c.iter().enumerate() {
            match x {
                None => self.push(sink, Check::ContextEntryNull { index: j }),
                Some(x) => self.check_context_frame(j, *x, totals, sink),
            }
        }
    }

    /// Context entry `j` (frame `x`) is before the row's frame and in the split's frames (used).
    fn check_context_frame(&self, j: usize, x: u32, totals: &mut ExampleTotals, sink: &mut Sink) {
        let (id, k) = (self.id, self.k);
        let earlier = if self.refs.m.params.pad {
            x <= k
        } else {
            x < k
        };
        if !earlier {
            self.push(
                sink,
                Check::ContextOrder {
                    index: j,
                    frame: x,
                    example_frame: k,
                },
            );
        }
        if !self.refs.frame_keys.contains(id, x) {
            self.push(sink, self.not_in_split(x, true));
        } else if let Some(x) = self.refs.frame_keys.key(id, x) {
            totals.used.insert(x);
        }
    }

    /// Whether the row has an intent vector.
    fn has_intent(&self) -> bool {
        let intent = self.cols.intent_null.as_ref();
        intent.is_some_and(|n| n.get(self.i) == Some(false))
    }

    /// Indoor rows have no intent or context_intent; outdoor context_intent is context-long.
    fn check_intent(&self, sink: &mut Sink) {
        if self.en == "indoor" && self.has_intent() {
            self.push(
                sink,
                Check::IndoorIntent {
                    column: "intent".into(),
                },
            );
        }
        let Some(ci) = &self.cols.cint else {
            return;
        };
        let Some(v) = ci.get_as_series(self.i) else {
            return;
        };
        let want = self.refs.m.params.context_frames;
        if self.en == "indoor" {
            self.push(
                sink,
                Check::IndoorIntent {
                    column: "context_intent".into(),
                },
            );
        } else if v.len() != want {
            self.push(
                sink,
                Check::ContextIntentLength {
                    entries: v.len(),
                    expected: want,
                },
            );
        }
    }

    /// The row's left, right and front labels; at least one is set.
    fn check_labels(&self, sink: &mut Sink) -> (bool, bool, bool) {
        let set = |c: &BooleanChunked| c.get(self.i) == Some(true);
        let labels = (
            set(&self.cols.left),
            set(&self.cols.right),
            set(&self.cols.front),
        );
        if !(labels.0 || labels.1 || labels.2) {
            self.push(sink, Check::NoLabel);
        }
        labels
    }

    /// Adds the row to its environment's counts and its session's tally.
    fn count(&self, (li, ri, fr): (bool, bool, bool), totals: &mut ExampleTotals, seen: &mut Seen) {
        let split = self.refs.split;
        let c = entry(&mut totals.counts, self.en);
        c.examples += 1;
        c.classes.add(li, ri, fr);
        c.relabeled += (self.cols.src.get(self.i) == Some("relabel")) as u64;
        let t = seen
            .tallies
            .entry((split, self.id.to_string()))
            .or_default();
        t.examples += 1;
        t.intent += self.has_intent() as u64;
        let gps = self.cols.gps_null.as_ref();
        t.gps += gps.is_some_and(|n| n.get(self.i) == Some(false)) as u64;
        entry(&mut seen.env_counts, self.en)[split.index()] += 1;
    }
}

/// A split's example totals against the manifest's summary of it.
fn examples_totals(
    totals: &ExampleTotals,
    ep: &str,
    want: &manifest::SplitSummary,
    sink: &mut Sink,
) {
    let mut counts = totals.counts.clone();
    for (en, c) in &mut counts {
        c.sessions = totals.sessions_here.get(en).map_or(0, |s| s.len() as u64);
    }
    let mut total = ClassCounts::default();
    for c in counts.values() {
        total.merge(&c.classes);
    }
    if totals.rows != want.examples {
        sink.file(
            ep,
            Check::ExampleCount {
                examples: totals.rows,
                manifest: want.examples,
            },
        );
    }
    if total != want.classes {
        sink.file(
            ep,
            Check::ClassCounts {
                classes: total,
                manifest: want.classes,
            },
        );
    }
    let envs: BTreeSet<&String> = counts.keys().chain(want.by_environment.keys()).collect();
    for en in envs {
        let have = counts.get(en).cloned().unwrap_or_default();
        let said = want.by_environment.get(en).cloned().unwrap_or_default();
        if have != said {
            sink.file(
                ep,
                Check::EnvironmentCounts {
                    environment: en.to_string(),
                    counts: Box::new(have),
                    manifest: Box::new(said),
                },
            );
        }
    }
    let relabeled: u64 = counts.values().map(|c| c.relabeled).sum();
    if relabeled != want.relabeled {
        sink.file(
            ep,
            Check::RelabeledCount {
                relabeled,
                manifest: want.relabeled,
            },
        );
    }
}

/// The largest chunk accepted, uncompressed (aigd writes one chunk per few MB of frames).
const MAX_CHUNK: u64 = 1 << 30;

/// Reads the records of an MCAP file through mcap's linear reader, which checks the data and
/// summary section CRCs and refuses a record longer than the file. Chunks are not decompressed
/// here (the message reader checks their CRCs), but each one's declared uncompressed size must
/// be plausible before the message reader trusts it: it allocates that size, so a corrupt one
/// would abort the process.
fn mcap_integrity(buf: &[u8]) -> mcap::McapResult<()> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut r = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(buf.len()),
    );
    let mut rest = buf;
    while let Some(event) = r.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(n) => {
                let n = n.min(rest.len());
                r.insert(n).copy_from_slice(&rest[..n]);
                r.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                if opcode == mcap::records::op::CHUNK {
                    if let mcap::records::Record::Chunk { header, .. } =
                        mcap::parse_record(opcode, data)?
                    {
                        if header.uncompressed_size > MAX_CHUNK {
                            return Err(mcap::McapError::ChunkTooLarge(header.uncompressed_size));
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// One session's MCAP file: readable and intact, its camera images mono8, its message counts
/// per topic those of the split's Parquet, and a metadata record naming the session.
fn check_mcap(
    root: &Path,
    rel: &str,
    session: &str,
    split: Split,
    t: SessionTally,
    checked: &mut Checked,
    sink: &mut Sink,
) {
    let buf = match std::fs::read(root.join(rel)) {
        Ok(b) => b,
        // The name came from the manifest, which may be what is wrong (found by AFL, issue 17).
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return sink.file(
                rel,
                Check::McapMissing {
                    session: session.to_string(),
                },
            )
        }
        Err(e) => return sink.file(rel, unreadable("file", e)),
    };
    checked.mcap_files += 1;
    let stream = match open_mcap(&buf) {
        Ok(s) => s,
        Err(problem) => return sink.file(rel, problem),
    };
    let counts = match count_mcap_messages(stream, checked) {
        Ok(c) => c,
        Err(e) => return sink.file(rel, unreadable("mcap", e)),
    };
    let here = McapSession {
        rel,
        session,
        split,
    };
    here.check_counts(&counts, t, sink);
    here.check_metadata(&buf, sink);
}

/// A message stream over `buf` once magic bytes and integrity are checked, or the problem.
fn open_mcap(buf: &[u8]) -> std::result::Result<mcap::MessageStream<'_>, Check> {
    if buf.len() < 8 + 8 + 37 || &buf[..8] != mcap::MAGIC || &buf[buf.len() - 8..] != mcap::MAGIC {
        return Err(Check::NotMcap);
    }
    if let Err(e) = mcap_integrity(buf) {
        return Err(unreadable("file", e));
    }
    mcap::MessageStream::new_with_options(buf, mcap::read::Options::ValidateChunkCrcs.into())
        .map_err(|e| unreadable("file", e))
}

/// What an MCAP file's messages hold.
struct McapCounts {
    per_topic: BTreeMap<String, u64>,
    /// Camera messages that are not mono8 RawImages.
    bad_images: u64,
}

/// Messages per topic and bad camera images (each also counted in `checked`), or a read error.
fn count_mcap_messages(
    stream: mcap::MessageStream<'_>,
    checked: &mut Checked,
) -> mcap::McapResult<McapCounts> {
    let mut c = McapCounts {
        per_topic: BTreeMap::new(),
        bad_images: 0,
    };
    for msg in stream {
        let msg = msg?;
        *c.per_topic.entry(msg.channel.topic.clone()).or_default() += 1;
        checked.mcap_messages += 1;
        if msg.channel.topic == TOPIC_CAMERA {
            let ok = RawImage::decode(&msg.data[..]).is_ok_and(|im| {
                im.encoding == "mono8" && im.data.len() as u64 == im.step as u64 * im.height as u64
            });
            c.bad_images += !ok as u64;
        }
    }
    Ok(c)
}

/// The MCAP file of one session, as its problems name it.
struct McapSession<'a> {
    rel: &'a str,
    session: &'a str,
    split: Split,
}

impl McapSession<'_> {
    /// The camera images are mono8 and each topic's message count is the Parquet's (`t`).
    fn check_counts(&self, counts: &McapCounts, t: SessionTally, sink: &mut Sink) {
        let McapSession {
            rel,
            session,
            split,
        } = *self;
        let bad_images = counts.bad_images;
        if bad_images > 0 {
            sink.file(
                rel,
                Check::BadImages {
                    count: bad_images,
                    topic: TOPIC_CAMERA.to_string(),
                },
            );
        }
        for (topic, want) in [
            (TOPIC_CAMERA, t.frames),
            (TOPIC_LABELS, t.examples),
            (TOPIC_INTENT, t.intent),
            (TOPIC_GPS, t.gps),
        ] {
            let have = counts.per_topic.get(topic).copied().unwrap_or(0);
            if have != want {
                sink.file(
                    rel,
                    Check::TopicCount {
                        topic: topic.to_string(),
                        messages: have,
                        split: split.to_string(),
                        parquet: want,
                        session: session.to_string(),
                    },
                );
            }
        }
    }

    /// The session metadata record names this session and split.
    fn check_metadata(&self, buf: &[u8], sink: &mut Sink) {
        let McapSession {
            rel,
            session,
            split,
        } = *self;
        match mcap::Summary::read(buf) {
            Ok(Some(sum)) => {
                let named = sum
                    .metadata_indexes
                    .iter()
                    .filter(|i| i.name == "session")
                    .any(|i| {
                        mcap::read::metadata(buf, i).is_ok_and(|md| {
                            md.metadata.get("session_id").map(String::as_str) == Some(session)
                                && md.metadata.get("split").map(String::as_str)
                                    == Some(split.name())
                        })
                    });
                if !named {
                    sink.file(
                        rel,
                        Check::NoSessionMetadata {
                            session: session.to_string(),
                            split: split.to_string(),
                        },
                    );
                }
            }
            Ok(None) => sink.file(rel, Check::NoMcapSummary),
            Err(e) => sink.file(rel, unreadable("mcap_summary", e)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small valid MCAP file: one chunk holding one message, every CRC written.
    fn small_mcap() -> Vec<u8> {
        let mut w = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
        let ch = w
            .add_channel(0, "t", "raw", &std::collections::BTreeMap::new())
            .unwrap();
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: 1,
            publish_time: 1,
        };
        w.write_to_known_channel(&header, b"hello").unwrap();
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    /// The byte offset of the first record with opcode `op` in `buf`.
    fn record_at(buf: &[u8], op: u8) -> usize {
        let mut at = 8;
        while buf[at] != op {
            let len = u64::from_le_bytes(buf[at + 1..at + 9].try_into().unwrap());
            at += 9 + len as usize;
        }
        at
    }

    /// Found by tests/fuzz.rs (seed 17, validate of a mutated .mcap, case 12): a chunk whose
    /// uncompressed size was corrupted made the mcap reader allocate it and abort.
    #[test]
    fn a_chunk_declaring_an_absurd_size_is_refused_before_the_reader_allocates_it() {
        let good = small_mcap();
        assert!(mcap_integrity(&good).is_ok());
        let size_at = record_at(&good, mcap::records::op::CHUNK) + 9 + 16;
        let mut absurd = good.clone();
        absurd[size_at..size_at + 8].copy_from_slice(&2_748_926_567_846_932_106u64.to_le_bytes());
        let e = mcap_integrity(&absurd).unwrap_err().to_string();
        assert!(e.contains("2748926567846932106"), "{e}");
    }

    #[test]
    fn a_record_longer_than_the_file_and_a_bad_section_crc_are_refused() {
        let good = small_mcap();
        let mut long = good.clone();
        let at = record_at(&long, mcap::records::op::CHUNK);
        long[at + 1..at + 9].copy_from_slice(&u64::MAX.to_le_bytes());
        let e = mcap_integrity(&long).unwrap_err().to_string();
        assert!(e.contains("length exceeds limit"), "{e}");
        // A flipped byte in the chunk's compressed data: the data section CRC no longer holds.
        let mut flipped = good.clone();
        flipped[record_at(&good, mcap::records::op::CHUNK) + 60] ^= 1;
        let e = mcap_integrity(&flipped).unwrap_err().to_string();
        assert!(e.contains("Data section CRC failed"), "{e}");
        // A flipped byte in the summary (after DataEnd): the summary CRC fails.
        let mut summary = good.clone();
        let s = record_at(&good, mcap::records::op::DATA_END) + 13 + 10;
        summary[s] ^= 1;
        let e = mcap_integrity(&summary).unwrap_err().to_string();
        assert!(
            e.contains("CRC failed") || e.contains("Record parse failed"),
            "{e}"
        );
    }
}
