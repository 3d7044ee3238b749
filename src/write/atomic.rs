//! Outputs appear whole or not at all. Files: written to a temporary file beside the target,
//! synced, renamed. Directories ([`DirWriter`]): built in a temporary directory beside the
//! target, every file and directory synced, renamed into place. Nothing is replaced without
//! `force`.
//!
//! A run killed half-way leaves its temporary directory behind. The next run writing the same
//! target removes it, but only when its owner is gone: each temporary directory holds an
//! `owner` file that its writer keeps locked (`flock`) while it lives, and the lock dies with
//! the process. Where locks are not supported, the pid and host written in the file decide.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// Fails with `Error::Exists` when `path` exists and `force` is off.
pub fn check_new(path: &Path, force: bool) -> Result<()> {
    if !force && path.symlink_metadata().is_ok() {
        return Err(Error::Exists {
            path: path.to_path_buf(),
        });
    }
    Ok(())
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The directory that holds `path`, created when missing.
fn parent_of(path: &Path) -> Result<PathBuf> {
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    Ok(parent.to_path_buf())
}

/// Syncs a directory, so that the names created or renamed in it are on disk.
fn sync_dir(dir: &Path) -> Result<()> {
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| Error::io(dir, e))
}

/// A file written beside its target, synced, waiting to be renamed into place by
/// [`commit_files`]. Dropped uncommitted, it is removed.
#[derive(Debug)]
pub struct StagedFile {
    tmp: PathBuf,
    dest: PathBuf,
}

impl StagedFile {
    /// Where the file will go.
    pub fn dest(&self) -> &Path {
        &self.dest
    }
}

impl Drop for StagedFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.tmp);
    }
}

/// Writes what `path` will hold through `fill` into a temporary file beside it, and syncs it.
/// `path` itself is not touched until [`commit_files`].
pub fn stage_file<F>(path: &Path, fill: F) -> Result<StagedFile>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<()>,
{
    let dir = parent_of(path)?;
    recover(&dir);
    let (tmp, file) = create_unique(path, "tmp")?;
    let staged = StagedFile {
        tmp,
        dest: path.to_path_buf(),
    };
    let tmp = &staged.tmp;
    let mut w = BufWriter::new(file);
    fill(&mut w)?;
    w.flush().map_err(|e| Error::io(tmp, e))?;
    let file = w.into_inner().map_err(|e| Error::io(tmp, e.into_error()))?;
    file.sync_all().map_err(|e| Error::io(tmp, e))?;
    Ok(staged)
}

/// Renames staged files into place together. With several files, each one replaced is kept
/// (hard-linked) until all are in place, so that when a rename fails the earlier ones are put
/// back and the targets never disagree with each other.
pub fn commit_files(files: Vec<StagedFile>, force: bool) -> Result<()> {
    // Re-check: another run may have created an output meanwhile.
    for f in &files {
        check_new(&f.dest, force)?;
    }
    let keep_old = files.len() > 1;
    // A journal, so that a run killed between the renames is finished by the next ([recover]).
    let journal = if keep_old {
        Some(write_journal(&files)?)
    } else {
        None
    };
    // (file, the copy of what it replaced) for each file in place.
    let mut done: Vec<(&StagedFile, Option<PathBuf>)> = Vec::new();
    let mut failed = None;
    for f in &files {
        let old = f
            .dest
            .with_file_name(format!(".{}.old-{}", file_name(&f.dest), unique_tag()));
        let old = if keep_old && f.dest.is_file() {
            if let Err(e) = std::fs::hard_link(&f.dest, &old) {
                failed = Some(Error::io(&f.dest, e));
                break;
            }
            Some(old)
        } else {
            None
        };
        if let Err(e) = std::fs::rename(&f.tmp, &f.dest) {
            if let Some(old) = old {
                let _ = std::fs::remove_file(old);
            }
            failed = Some(Error::io(&f.dest, e));
            break;
        }
        done.push((f, old));
    }
    if let Some(e) = failed {
        // Put back what was replaced, newest first; remove what was created.
        for (f, old) in done.iter().rev() {
            let _ = match old {
                Some(old) => std::fs::rename(old, &f.dest),
                None => std::fs::remove_file(&f.dest),
            };
        }
        if let Some(j) = &journal {
            let _ = std::fs::remove_file(j);
        }
        return Err(e);
    }
    for (f, old) in &done {
        if let Some(old) = old {
            let _ = std::fs::remove_file(old);
        }
        sync_dir(&parent_of(&f.dest)?)?;
    }
    if let Some(j) = &journal {
        let _ = std::fs::remove_file(j);
        sync_dir(&parent_of(j)?)?;
    }
    Ok(())
}

/// Name prefix of a multi-file commit's journal: `.aigd-commit-<host>-<pid>-<random>`.
const JOURNAL: &str = ".aigd-commit-";
/// The last line of a complete journal. The renames start only after it is written and synced,
/// so a journal without it (its writer was killed while writing it) has renamed nothing.
const JOURNAL_END: &str = "end";

/// Writes the journal of a commit of `files` (all staged and synced) beside the first: this
/// process's pid and host, then `tmp<TAB>dest` per file, then [`JOURNAL_END`].
fn write_journal(files: &[StagedFile]) -> Result<PathBuf> {
    let dir = parent_of(&files[0].dest)?;
    let path = dir.join(format!("{JOURNAL}{}", unique_tag()));
    let mut text = format!("pid {}\nhost {}\n", std::process::id(), host());
    for f in files {
        text.push_str(&format!("{}\t{}\n", f.tmp.display(), f.dest.display()));
    }
    text.push_str(JOURNAL_END);
    text.push('\n');
    let mut file = File::create(&path).map_err(|e| Error::io(&path, e))?;
    file.write_all(text.as_bytes())
        .and_then(|_| file.sync_all())
        .map_err(|e| Error::io(&path, e))?;
    sync_dir(&dir)?;
    Ok(path)
}

/// Finishes or clears what killed writers left in `dir`. A complete commit journal whose process
/// is gone means that every file it lists was complete and synced before the first rename, so
/// each one still staged is renamed into place (rolled forward: the files land together), and
/// the copies of what they replaced are removed. An incomplete journal (its writer was killed
/// while writing it, before any rename) is judged by the tag in its name and removed. Staged files (`.<name>.tmp-<pid>`,
/// `.<name>.old-<pid>`) of processes that are gone are removed. Best effort; returns how many
/// entries it acted on.
pub fn recover(dir: &Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let names: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let mut acted = 0;
    for n in names.iter().filter(|n| n.starts_with(JOURNAL)) {
        let path = dir.join(n);
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let complete = text.lines().last() == Some(JOURNAL_END);
        let gone = if complete {
            owner_gone(&text)
        } else {
            tag_gone(&n[JOURNAL.len()..])
        };
        if !gone {
            continue;
        }
        if complete {
            for line in text.lines().filter(|l| l.contains('\t')) {
                let (tmp, dest) = line.split_once('\t').expect("a tab");
                if Path::new(tmp).is_file() && std::fs::rename(tmp, dest).is_ok() {
                    acted += 1;
                }
            }
        }
        let _ = sync_dir(dir);
        if std::fs::remove_file(&path).is_ok() {
            acted += 1;
        }
    }
    for n in &names {
        let tag = n
            .rsplit_once(".tmp-")
            .or_else(|| n.rsplit_once(".old-"))
            .filter(|_| n.starts_with('.') && !n.starts_with(JOURNAL))
            .map(|(_, tag)| tag);
        let Some(tag) = tag else {
            continue;
        };
        let p = dir.join(n);
        if tag_gone(tag) && p.is_file() && std::fs::remove_file(&p).is_ok() {
            acted += 1;
        }
    }
    acted
}

/// Whether the writer named by a staged file's tag is gone: `<host>-<pid>-<random>` (a process
/// of this host that has ended), or the older bare `<pid>`. Another host's are never judged.
fn tag_gone(tag: &str) -> bool {
    if !tag.is_empty() && tag.bytes().all(|b| b.is_ascii_digit()) {
        return !pid_alive(tag);
    }
    let mut parts = tag.rsplitn(3, '-');
    let (Some(_random), Some(pid), Some(host)) = (parts.next(), parts.next(), parts.next()) else {
        return false;
    };
    host == host_tag()
        && !pid.is_empty()
        && pid.bytes().all(|b| b.is_ascii_digit())
        && !pid_alive(pid)
}

/// `<host>-<pid>-<random>`: a name part that no other process, on this host or another one
/// sharing the file system, picks at the same time (the host alone may repeat a pid, and a
/// pid alone repeats across hosts).
pub fn unique_tag() -> String {
    use std::hash::{BuildHasher, Hasher};
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNT: AtomicU64 = AtomicU64::new(0);
    // RandomState's keys come from the OS's randomness.
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(COUNT.fetch_add(1, Ordering::Relaxed));
    h.write_u128(
        SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    format!(
        "{}-{}-{:012x}",
        host_tag(),
        std::process::id(),
        h.finish() & 0xffff_ffff_ffff
    )
}

/// The host name, made safe for a file name.
fn host_tag() -> String {
    let h: String = host()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if h.is_empty() {
        "nohost".into()
    } else {
        h
    }
}

/// Creates `.<name>.<kind>-<unique_tag>` beside `path`, never an existing file.
fn create_unique(path: &Path, kind: &str) -> Result<(PathBuf, File)> {
    loop {
        let tmp = path.with_file_name(format!(".{}.{kind}-{}", file_name(path), unique_tag()));
        match File::options().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(Error::io(&tmp, e)),
        }
    }
}

/// Writes `path` through `fill`, atomically. On any error the temporary file is removed and the
/// previous `path`, if any, is untouched.
pub fn write_atomic<F>(path: &Path, force: bool, fill: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<()>,
{
    check_new(path, force)?;
    commit_files(vec![stage_file(path, fill)?], force)
}

/// The file in each temporary directory that its writer holds locked.
const OWNER: &str = "owner";
/// The directory inside the temporary one that becomes the target.
const OUT: &str = "out";
/// A temporary directory without an owner file (its writer died between creating it and the
/// file, or it is being created right now) is left alone for this long.
const UNOWNED_GRACE: Duration = Duration::from_secs(3600);

/// Writes `files` (name, bytes) into the directory `dir`, which appears whole or not at all;
/// an existing `dir` is replaced only with `force`.
pub fn write_dir(dir: &Path, force: bool, files: &[(String, Vec<u8>)]) -> Result<()> {
    let out = DirWriter::create(dir, force)?;
    for (name, bytes) in files {
        let p = out.path().join(name);
        std::fs::write(&p, bytes).map_err(|e| Error::io(&p, e))?;
    }
    out.commit()
}

/// A directory written whole or not at all. [`DirWriter::create`] makes a temporary directory
/// beside `dest` (`.<name>.tmp-XXXXXX.aigd/`, holding `owner` and `out/`); fill [`DirWriter::path`];
/// [`DirWriter::commit`] syncs it and renames it to `dest`. Dropped uncommitted, it is removed.
#[derive(Debug)]
pub struct DirWriter {
    dest: PathBuf,
    force: bool,
    out: PathBuf,
    staging: tempfile::TempDir,
    // Declared last: the lock is released after the directory is removed.
    _owner: File,
}

impl DirWriter {
    /// Starts writing `dest`, which must not exist unless `force`. Removes the temporary
    /// directories of earlier runs for `dest` whose owners are gone.
    pub fn create(dest: &Path, force: bool) -> Result<DirWriter> {
        check_new(dest, force)?;
        let parent = parent_of(dest)?;
        let prefix = temp_prefix(dest);
        remove_stale(&parent, &prefix);
        // Host and pid, then tempfile's random part: unique across the hosts of a shared file
        // system. The suffix keeps a new name from looking like the old `.<name>.tmp-<pid>`.
        let staging = tempfile::Builder::new()
            .prefix(&format!("{prefix}{}-{}-", host_tag(), std::process::id()))
            .suffix(".aigd")
            .tempdir_in(&parent)
            .map_err(|e| Error::io(&parent.join(format!("{prefix}XXXXXX.aigd")), e))?;
        let owner = take_ownership(staging.path())?;
        let out = staging.path().join(OUT);
        std::fs::create_dir(&out).map_err(|e| Error::io(&out, e))?;
        Ok(DirWriter {
            dest: dest.to_path_buf(),
            force,
            out,
            staging,
            _owner: owner,
        })
    }

    /// The directory to fill; it becomes `dest` on commit.
    pub fn path(&self) -> &Path {
        &self.out
    }

    /// Syncs every file and directory written, then renames the directory to `dest`. An older
    /// `dest` (with `force`) is moved into the temporary directory first and removed with it,
    /// so `dest` is at every moment the old directory, absent, or the new one.
    pub fn commit(self) -> Result<()> {
        sync_tree(&self.out)?;
        check_new(&self.dest, self.force)?;
        let old = self.staging.path().join("old");
        let replacing = self.dest.symlink_metadata().is_ok();
        if replacing {
            std::fs::rename(&self.dest, &old).map_err(|e| Error::io(&self.dest, e))?;
        }
        if let Err(e) = std::fs::rename(&self.out, &self.dest) {
            if replacing {
                let _ = std::fs::rename(&old, &self.dest);
            }
            // Another run put its output in place between the check and the rename.
            let taken = matches!(
                e.kind(),
                std::io::ErrorKind::DirectoryNotEmpty | std::io::ErrorKind::AlreadyExists
            );
            if taken && !replacing {
                return Err(Error::Exists {
                    path: self.dest.clone(),
                });
            }
            return Err(Error::io(&self.dest, e));
        }
        sync_dir(&parent_of(&self.dest)?)?;
        // The output is in place; a temporary directory that cannot be removed now is stale
        // once this process ends, and the next run removes it.
        let _ = self.staging.close();
        Ok(())
    }
}

/// A lock on writing one target: `.<name>.lock` beside it, held (`flock`) for as long as this
/// value lives, so that writers of the same target take turns: `aigd ingest` runs sharing a
/// work dir, on one host or on several over a shared file system whose locks reach every host
/// (NFS, and Lustre or BeeGFS mounted with global locks). The file records the holder's pid
/// and host. The holder removes it before it lets go; a waiter that then gets the lock of the
/// removed file sees that the name no longer leads to it, and starts again on a new one.
#[derive(Debug)]
pub struct DestLock {
    path: PathBuf,
    // None where the file system has no locks: the writers then rely on DirWriter's renames
    // alone (the second to commit finds the target there).
    file: Option<File>,
}

impl Drop for DestLock {
    fn drop(&mut self) {
        if self.file.is_some() {
            // Still locked: no one else holds this file, and who waits on it will look again.
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// The lock file of `dest`.
pub fn lock_path(dest: &Path) -> PathBuf {
    dest.with_file_name(format!(".{}.lock", file_name(dest)))
}

/// Takes the lock of `dest` ([`DestLock`]), waiting while another process holds it. Returns
/// the lock and, when it had to wait, what the holder's lock file said (`pid N, host H`).
pub fn lock_dest(dest: &Path) -> Result<(DestLock, Option<String>)> {
    use std::os::unix::fs::MetadataExt;
    parent_of(dest)?;
    let path = lock_path(dest);
    let mut waited = None;
    loop {
        let mut f = File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| Error::io(&path, e))?;
        match f.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                if waited.is_none() && !holder.trim().is_empty() {
                    waited = Some(holder.trim().replace('\n', ", "));
                }
                f.lock().map_err(|e| Error::io(&path, e))?;
            }
            Err(std::fs::TryLockError::Error(e)) if e.kind() == std::io::ErrorKind::Unsupported => {
                return Ok((DestLock { path, file: None }, None))
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(Error::io(&path, e)),
        }
        // Locked; but the holder before may have removed the file meanwhile.
        let same = match (f.metadata(), std::fs::metadata(&path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        };
        if !same {
            continue;
        }
        f.set_len(0)
            .and_then(|_| {
                use std::io::Seek;
                f.rewind()?;
                writeln!(f, "pid {}\nhost {}", std::process::id(), host())
            })
            .map_err(|e| Error::io(&path, e))?;
        return Ok((
            DestLock {
                path,
                file: Some(f),
            },
            waited,
        ));
    }
}

/// `.<name>.tmp-`: the start of every temporary directory name for `dest`.
fn temp_prefix(dest: &Path) -> String {
    format!(".{}.tmp-", file_name(dest))
}

/// Creates `dir/owner`, locked, holding this process's pid and host. The file is created under
/// another name and renamed once locked, so that no one sees it unlocked.
fn take_ownership(dir: &Path) -> Result<File> {
    let new = dir.join(format!("{OWNER}.new"));
    let path = dir.join(OWNER);
    let mut f = File::create(&new).map_err(|e| Error::io(&new, e))?;
    match f.lock() {
        Ok(()) => {}
        // Some file systems have no locks; the pid and host then decide.
        Err(e) if e.kind() == std::io::ErrorKind::Unsupported => {}
        Err(e) => return Err(Error::io(&new, e)),
    }
    writeln!(f, "pid {}\nhost {}", std::process::id(), host()).map_err(|e| Error::io(&new, e))?;
    std::fs::rename(&new, &path).map_err(|e| Error::io(&path, e))?;
    Ok(f)
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|h| h.trim().to_string())
        .unwrap_or_default()
}

/// The `host` line of `owner` text.
fn owner_field(text: &str, k: &str) -> Option<String> {
    text.lines()
        .find_map(|l| l.strip_prefix(k).map(|v| v.trim().to_string()))
}

/// Whether `owner` text names this host.
fn owned_here(text: &str) -> bool {
    owner_field(text, "host ").is_some_and(|h| h == host())
}

/// Whether the process that wrote `owner` text (`pid N`, `host H`) is gone. Only a process of
/// this host can be known to be gone; on other systems than Linux, none is.
fn owner_gone(text: &str) -> bool {
    match (owner_field(text, "pid "), owner_field(text, "host ")) {
        (Some(pid), Some(h)) if h == host() => !pid_alive(&pid),
        _ => false,
    }
}

fn pid_alive(pid: &str) -> bool {
    if pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return true;
    }
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid).exists()
    } else {
        true
    }
}

/// Removes the temporary directories in `parent` whose names start with `prefix` and whose
/// owners are gone. Best effort: one that cannot be removed is left for a later run.
/// Returns how many were removed.
pub fn remove_stale(parent: &Path, prefix: &str) -> usize {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(suffix) = name.strip_prefix(prefix) else {
            continue;
        };
        if !e.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let dir = e.path();
        // Held until the directory is gone, so that two runs never both remove it.
        let mut _lock = None;
        let owner_text = || std::fs::read_to_string(dir.join(OWNER)).unwrap_or_default();
        let stale = match File::open(dir.join(OWNER)) {
            // Only a process of the owner's host judges it: a lock taken over a shared file
            // system may be one that the owner's host still thinks it holds (a host cut off,
            // a file system that keeps locks per host).
            Ok(f) => match f.try_lock() {
                Ok(()) if owned_here(&owner_text()) => {
                    _lock = Some(f);
                    true
                }
                Ok(()) => false,
                Err(std::fs::TryLockError::WouldBlock) => false,
                Err(std::fs::TryLockError::Error(_)) => owner_gone(&owner_text()),
            },
            // `.<name>.tmp-<pid>`: the layout of aigd before owner files.
            Err(_) if !suffix.is_empty() && suffix.bytes().all(|b| b.is_ascii_digit()) => {
                !pid_alive(suffix)
            }
            // No owner file yet: its writer was killed between making the directory and the
            // file. The name carries the writer's host and pid (`<host>-<pid>-<random>.aigd`):
            // gone from this host, it is stale. Otherwise (another host, an older name), wait.
            Err(_) if tag_gone(suffix.strip_suffix(".aigd").unwrap_or(suffix)) => true,
            Err(_) => e
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| SystemTime::now().duration_since(t).ok())
                .is_some_and(|age| age > UNOWNED_GRACE),
        };
        if stale && std::fs::remove_dir_all(&dir).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Syncs every file and directory under `root`, and `root` itself.
pub fn sync_tree(root: &Path) -> Result<()> {
    for e in std::fs::read_dir(root).map_err(|e| Error::io(root, e))? {
        let e = e.map_err(|e| Error::io(root, e))?;
        let p = e.path();
        let t = e.file_type().map_err(|e| Error::io(&p, e))?;
        if t.is_dir() {
            sync_tree(&p)?;
        } else if t.is_file() {
            File::open(&p)
                .and_then(|f| f.sync_all())
                .map_err(|e| Error::io(&p, e))?;
        }
    }
    sync_dir(root)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn failed_fill_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.bin");
        let r = write_atomic(&p, false, |w| {
            w.write_all(b"half").unwrap();
            Err(Error::write(&p, "boom"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn refuses_to_overwrite_without_force() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.bin");
        std::fs::write(&p, b"old").unwrap();
        let r = write_atomic(&p, false, |w| {
            w.write_all(b"new").map_err(|e| Error::io(&p, e))
        });
        assert!(matches!(r, Err(Error::Exists { .. })));
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        write_atomic(&p, true, |w| {
            w.write_all(b"new").map_err(|e| Error::io(&p, e))
        })
        .unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
    }

    #[test]
    fn files_committed_together_are_put_back_when_one_rename_fails() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.txt");
        let b = dir.path().join("b");
        std::fs::write(&a, b"old a").unwrap();
        // A non-empty directory where b goes: its rename fails.
        std::fs::create_dir(&b).unwrap();
        std::fs::write(b.join("x"), b"").unwrap();
        let put = |p: &Path, s: &'static [u8]| {
            let p = p.to_path_buf();
            stage_file(&p.clone(), move |w| {
                w.write_all(s).map_err(|e| Error::io(&p, e))
            })
            .unwrap()
        };
        let staged = vec![put(&a, b"new a"), put(&b, b"new b")];
        assert!(commit_files(staged, true).is_err());
        assert_eq!(std::fs::read(&a).unwrap(), b"old a");
        assert_eq!(names(dir.path()), ["a.txt", "b"]);
        // Without the obstacle both land.
        std::fs::remove_dir_all(&b).unwrap();
        commit_files(vec![put(&a, b"new a"), put(&b, b"new b")], true).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");
        assert_eq!(names(dir.path()), ["a.txt", "b"]);
    }

    #[test]
    fn a_directory_is_complete_or_absent() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("sub").join("ds");
        // Dropped before commit: nothing is left, not even the temporary directory.
        {
            let w = DirWriter::create(&dest, false).unwrap();
            std::fs::write(w.path().join("half"), b"x").unwrap();
        }
        assert!(names(&root.path().join("sub")).is_empty());
        let w = DirWriter::create(&dest, false).unwrap();
        std::fs::create_dir(w.path().join("d")).unwrap();
        std::fs::write(w.path().join("d").join("f"), b"one").unwrap();
        w.commit().unwrap();
        assert_eq!(names(&root.path().join("sub")), ["ds"]);
        assert_eq!(std::fs::read(dest.join("d").join("f")).unwrap(), b"one");
        // Not replaced without force, replaced whole with it.
        assert!(matches!(
            DirWriter::create(&dest, false),
            Err(Error::Exists { .. })
        ));
        let w = DirWriter::create(&dest, true).unwrap();
        std::fs::write(w.path().join("g"), b"two").unwrap();
        w.commit().unwrap();
        assert_eq!(names(&dest), ["g"]);
        assert_eq!(names(&root.path().join("sub")), ["ds"]);
    }

    #[test]
    fn a_directory_that_appears_meanwhile_is_not_replaced_without_force() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("ds");
        let w = DirWriter::create(&dest, false).unwrap();
        std::fs::write(w.path().join("mine"), b"").unwrap();
        std::fs::create_dir(&dest).unwrap();
        std::fs::write(dest.join("theirs"), b"").unwrap();
        assert!(matches!(w.commit(), Err(Error::Exists { .. })));
        assert_eq!(names(&dest), ["theirs"]);
        assert_eq!(names(root.path()), ["ds"]);
    }

    /// A temporary directory as a killed run leaves it: an owner file nobody holds.
    fn abandoned(parent: &Path, name: &str, owner: &str) -> PathBuf {
        let d = parent.join(name);
        std::fs::create_dir_all(d.join(OUT)).unwrap();
        std::fs::write(d.join(OUT).join("half.parquet"), b"half").unwrap();
        std::fs::write(d.join(OWNER), owner).unwrap();
        d
    }

    fn dead_pid() -> u32 {
        let mut c = std::process::Command::new("true").spawn().unwrap();
        let pid = c.id();
        c.wait().unwrap();
        pid
    }

    #[test]
    fn a_stale_temporary_dir_from_a_dead_process_is_removed() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("ds");
        let owner = format!("pid {}\nhost {}\n", dead_pid(), host());
        abandoned(root.path(), ".ds.tmp-Ab3dE9.aigd", &owner);
        // Another target's temporary directory is not this run's business.
        abandoned(root.path(), ".other.tmp-Ab3dE9.aigd", &owner);
        // aigd before owner files: `.<name>.tmp-<pid>`.
        std::fs::create_dir(root.path().join(format!(".ds.tmp-{}", dead_pid()))).unwrap();
        let w = DirWriter::create(&dest, false).unwrap();
        let staging = w.staging.path().file_name().unwrap().to_string_lossy();
        assert_eq!(names(root.path()), [&*staging, ".other.tmp-Ab3dE9.aigd"]);
        w.commit().unwrap();
        assert_eq!(names(root.path()), [".other.tmp-Ab3dE9.aigd", "ds"]);
    }

    #[test]
    fn a_temporary_dir_of_a_live_process_is_left_alone() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("ds");
        // A live writer in this process: its lock keeps it.
        let first = DirWriter::create(&dest, false).unwrap();
        let first_name = first.staging.path().file_name().unwrap().to_owned();
        assert_eq!(remove_stale(root.path(), ".ds.tmp-"), 0);
        assert!(root.path().join(&first_name).is_dir());
        // A live writer in another process: a shell takes the lock with flock(1) on its
        // descriptor 9 and becomes `sleep`, which holds it until killed.
        let d = abandoned(
            root.path(),
            ".ds.tmp-Zz9yX8.aigd",
            &format!("pid 1\nhost {}\n", host()),
        );
        let mut holder = std::process::Command::new("sh")
            .args(["-c", "exec 9<\"$0\" && flock -x 9 && exec sleep 60"])
            .arg(d.join(OWNER))
            .spawn()
            .expect("sh and flock(1) from util-linux");
        let probe = File::open(d.join(OWNER)).unwrap();
        while probe.try_lock().is_ok() {
            probe.unlock().unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        // An old-layout directory named after a live pid: this process's.
        let legacy = root.path().join(format!(".ds.tmp-{}", std::process::id()));
        std::fs::create_dir(&legacy).unwrap();
        assert_eq!(remove_stale(root.path(), ".ds.tmp-"), 0);
        assert!(d.is_dir() && legacy.is_dir());
        // Once that process is gone, its directory is stale.
        holder.kill().unwrap();
        holder.wait().unwrap();
        assert_eq!(remove_stale(root.path(), ".ds.tmp-"), 1);
        assert!(!d.exists() && legacy.is_dir());
        assert!(root.path().join(&first_name).is_dir());
        drop(first);
        assert_eq!(
            names(root.path()),
            [legacy.file_name().unwrap().to_str().unwrap()]
        );
    }

    /// Found by tests/crash.rs in a cold CI run: a split killed between creating its temporary
    /// directory and its owner file left `.ds.tmp-<host>-<pid>-<random>.aigd` for an hour.
    #[test]
    fn a_temporary_dir_killed_before_its_owner_file_is_judged_by_its_name() {
        let root = tempfile::tempdir().unwrap();
        let unowned = |name: &str| {
            let d = root.path().join(name);
            std::fs::create_dir(&d).unwrap();
            std::fs::write(d.join(format!("{OWNER}.new")), b"").unwrap();
            d
        };
        let dead = unowned(&format!(
            ".ds.tmp-{}-{}-Ab3dE9.aigd",
            host_tag(),
            dead_pid()
        ));
        let live = unowned(&format!(
            ".ds.tmp-{}-{}-Cd4eF0.aigd",
            host_tag(),
            std::process::id()
        ));
        let other = unowned(&format!(
            ".ds.tmp-not{}-{}-Gh5iJ1.aigd",
            host_tag(),
            dead_pid()
        ));
        assert_eq!(remove_stale(root.path(), ".ds.tmp-"), 1);
        assert!(!dead.exists() && live.is_dir() && other.is_dir());
    }

    #[test]
    fn another_hosts_temporary_dir_is_left_to_that_host() {
        let root = tempfile::tempdir().unwrap();
        // Unlocked and its pid dead here, but written on another host of a shared file
        // system: only that host can tell whether its writer is gone.
        let other = format!("pid {}\nhost not-{}\n", dead_pid(), host());
        let d = abandoned(root.path(), ".ds.tmp-otherhost-7-Ab3dE9.aigd", &other);
        assert_eq!(remove_stale(root.path(), ".ds.tmp-"), 0);
        assert!(d.is_dir());
        let mine = format!("pid {}\nhost {}\n", dead_pid(), host());
        abandoned(root.path(), ".ds.tmp-myhost-7-Ab3dE9.aigd", &mine);
        assert_eq!(remove_stale(root.path(), ".ds.tmp-"), 1);
        assert!(d.is_dir());
    }

    #[test]
    fn temporary_names_carry_host_pid_and_a_random_part() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("ds");
        let w = DirWriter::create(&dest, false).unwrap();
        let name = w
            .staging
            .path()
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let want = format!(".ds.tmp-{}-{}-", host_tag(), std::process::id());
        assert!(
            name.starts_with(&want) && name.len() > want.len() + 5,
            "{name}"
        );
        let f = root.path().join("f.txt");
        let staged = stage_file(&f, |w| w.write_all(b"x").map_err(|e| Error::io(&f, e))).unwrap();
        let tmp = staged
            .tmp
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        assert!(
            tmp.starts_with(&format!(
                ".f.txt.tmp-{}-{}-",
                host_tag(),
                std::process::id()
            )),
            "{tmp}"
        );
        assert_ne!(unique_tag(), unique_tag());
        drop(staged);
        assert!(!root.path().join(&tmp).exists());
    }

    #[test]
    fn a_destination_lock_makes_writers_take_turns() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("s1");
        let (first, waited) = lock_dest(&dest).unwrap();
        assert!(waited.is_none());
        let text = std::fs::read_to_string(lock_path(&dest)).unwrap();
        assert!(owned_here(&text) && text.contains(&format!("pid {}", std::process::id())));
        let order = std::sync::Mutex::new(Vec::new());
        std::thread::scope(|s| {
            for _ in 0..3 {
                s.spawn(|| {
                    // flock is per open file: these opens wait for the first, and for each
                    // other, also across the removal and re-creation of the file.
                    let (held, waited) = lock_dest(&dest).unwrap();
                    assert!(waited.unwrap().contains("host "));
                    order.lock().unwrap().push("in");
                    std::thread::sleep(Duration::from_millis(50));
                    order.lock().unwrap().push("out");
                    drop(held);
                });
            }
            std::thread::sleep(Duration::from_millis(200));
            order.lock().unwrap().push("first released");
            drop(first);
        });
        assert_eq!(
            *order.lock().unwrap(),
            ["first released", "in", "out", "in", "out", "in", "out"]
        );
        // The last one out removed the file.
        assert!(!lock_path(&dest).exists());
    }

    #[test]
    fn owners_are_judged_by_pid_only_on_this_host() {
        assert!(!owner_gone(&format!(
            "pid {}\nhost {}\n",
            std::process::id(),
            host()
        )));
        assert!(owner_gone(&format!(
            "pid {}\nhost {}\n",
            dead_pid(),
            host()
        )));
        assert!(!owner_gone(&format!(
            "pid {}\nhost not-{}\n",
            dead_pid(),
            host()
        )));
        assert!(!owner_gone("garbage"));
    }

    /// labels.parquet and audit.jsonl as a commit of both found them, and a dead writer's pid
    /// and name tag.
    fn committed_pair() -> (tempfile::TempDir, PathBuf, PathBuf, u32, String) {
        let d = tempfile::tempdir().unwrap();
        let (a, b) = (
            d.path().join("labels.parquet"),
            d.path().join("audit.jsonl"),
        );
        std::fs::write(&a, "old labels").unwrap();
        std::fs::write(&b, "old audit").unwrap();
        let pid = dead_pid();
        let tag = format!("{}-{pid}-0123456789ab", host_tag());
        (d, a, b, pid, tag)
    }

    /// tests/crash.rs kills relabel at random points, but the window between its two renames
    /// is hit about once in a thousand kills: the state it leaves is made here.
    #[test]
    fn a_commit_killed_between_its_renames_is_finished_by_the_next_writer() {
        let (d, a, b, pid, tag) = committed_pair();
        // Staged both, renamed the first, then killed: new labels beside the old audit.
        let (ta, tb) = (
            d.path().join(format!(".labels.parquet.tmp-{tag}")),
            d.path().join(format!(".audit.jsonl.tmp-{tag}")),
        );
        std::fs::write(&ta, "new labels").unwrap();
        std::fs::write(&tb, "new audit").unwrap();
        std::fs::hard_link(&a, d.path().join(format!(".labels.parquet.old-{tag}"))).unwrap();
        std::fs::write(
            d.path().join(format!("{JOURNAL}{tag}")),
            format!(
                "pid {pid}\nhost {}\n{}\t{}\n{}\t{}\n{JOURNAL_END}\n",
                host(),
                ta.display(),
                a.display(),
                tb.display(),
                b.display()
            ),
        )
        .unwrap();
        std::fs::rename(&ta, &a).unwrap();
        // Stray staged files of dead writers (the bare-pid layout of older aigd too), another
        // host's (never judged here), and a live one's.
        std::fs::write(d.path().join(format!(".qa.json.tmp-{pid}")), "x").unwrap();
        std::fs::write(d.path().join(format!(".gps.csv.tmp-{tag}")), "x").unwrap();
        let other = d
            .path()
            .join(format!(".gps.csv.tmp-elsewhere-{pid}-0123456789ab"));
        std::fs::write(&other, "theirs").unwrap();
        let live = d.path().join(format!(
            ".qa.json.tmp-{}-{}-0123456789ab",
            host_tag(),
            std::process::id()
        ));
        std::fs::write(&live, "mine").unwrap();
        assert!(recover(d.path()) >= 3);
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "new labels");
        assert_eq!(std::fs::read_to_string(&b).unwrap(), "new audit");
        let mut left: Vec<String> = std::fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        let name = |p: &Path| p.file_name().unwrap().to_string_lossy().into_owned();
        let mut want = vec![
            name(&other),
            name(&live),
            "audit.jsonl".into(),
            "labels.parquet".into(),
        ];
        want.sort();
        assert_eq!(left, want);
        // A journal of a live process is left alone.
        let j = d.path().join(format!("{JOURNAL}{}", unique_tag()));
        std::fs::write(&j, format!("pid {}\nhost {}\n", std::process::id(), host())).unwrap();
        recover(d.path());
        assert!(j.exists());
    }

    /// A relabel killed in CI between creating its journal and writing it left an empty
    /// `.aigd-commit-…` that no rerun removed. An incomplete journal renamed nothing: it is
    /// judged by its name, removed, and rolls nothing forward, even when part of it was written.
    #[test]
    fn a_journal_killed_while_being_written_is_removed_and_rolls_nothing_forward() {
        let (d, a, b, pid, tag) = committed_pair();
        let ta = d.path().join(format!(".labels.parquet.tmp-{tag}"));
        std::fs::write(&ta, "new labels").unwrap();
        // Empty, and cut after its first file's line (no end line): both from dead writers.
        let empty = d.path().join(format!("{JOURNAL}{tag}"));
        std::fs::write(&empty, "").unwrap();
        let tag2 = format!("{}-{pid}-ba9876543210", host_tag());
        let partial = d.path().join(format!("{JOURNAL}{tag2}"));
        std::fs::write(
            &partial,
            format!(
                "pid {pid}\nhost {}\n{}\t{}\n",
                host(),
                ta.display(),
                a.display()
            ),
        )
        .unwrap();
        // A live writer's journal, being written, is left alone.
        let live = d.path().join(format!(
            "{JOURNAL}{}-{}-0123456789ab",
            host_tag(),
            std::process::id()
        ));
        std::fs::write(&live, "").unwrap();
        recover(d.path());
        assert!(!empty.exists() && !partial.exists());
        assert!(live.exists());
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "old labels");
        assert_eq!(std::fs::read_to_string(&b).unwrap(), "old audit");
        assert!(!ta.exists(), "a dead writer's staged file is removed");
    }
}
