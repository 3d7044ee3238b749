//! An app's export, as a folder or a zip, read without writing anything: zip entries are checked
//! up front (no absolute paths, no `..`, no symlinks, a capped number of entries and a capped
//! total size) and then read into memory on demand, with the size cap enforced on the bytes
//! actually inflated, not on what the archive claims.

use crate::error::{Error, Location, Problem, Result};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Caps on a zip export.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    pub max_entries: usize,
    pub max_bytes: u64,
}

impl Default for Limits {
    fn default() -> Limits {
        Limits {
            max_entries: 10_000,
            max_bytes: 4 << 30,
        }
    }
}

/// A folder, or a checked zip. Names are relative paths with `/`, relative to the folder that
/// holds the export's files (a zip's single top-level folder is looked through). It remembers
/// the files that [`Export::read_rows`] found empty and counted as absent.
pub struct Export {
    source: Source,
    ignored: Vec<Ignored>,
}

/// A file of the export that counts as absent: empty (0 bytes, as Sensor Logger writes for a
/// stream switched on that the phone lacks) or a header without rows.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Ignored {
    pub file: String,
    /// "empty (0 bytes)" or "a header and no rows".
    pub reason: String,
}

/// Why `bytes` hold no rows: none, or only whitespace (empty), or one line (a header).
pub fn no_rows(bytes: &[u8]) -> Option<&'static str> {
    let text = String::from_utf8_lossy(bytes);
    let mut lines = text
        .trim_start_matches('\u{feff}')
        .lines()
        .filter(|l| !l.trim().is_empty());
    match (lines.next(), lines.next()) {
        (None, _) if bytes.is_empty() => Some("empty (0 bytes)"),
        (None, _) => Some("empty (blank lines only)"),
        (Some(_), None) => Some("a header and no rows"),
        _ => None,
    }
}

enum Source {
    Dir(PathBuf),
    Zip {
        path: PathBuf,
        archive: zip::ZipArchive<std::fs::File>,
        /// Relative name → index in the archive.
        entries: BTreeMap<String, usize>,
        limits: Limits,
        read_so_far: u64,
    },
}

fn bad_zip(path: &Path, problem: Problem) -> Error {
    Error::input(
        Location::file(path),
        problem,
        "export again from the app, or unzip it yourself and pass the folder",
    )
}

/// Why a zip entry name is unsafe, if it is.
pub fn unsafe_name(name: &str) -> Option<&'static str> {
    let n = name.replace('\\', "/");
    if n.starts_with('/') || n.as_bytes().get(1) == Some(&b':') {
        return Some("an absolute path");
    }
    if n.split('/').any(|c| c == "..") {
        return Some("a path with `..`");
    }
    None
}

impl Export {
    /// The export in the folder `dir`.
    pub fn dir(dir: &Path) -> Export {
        Export {
            source: Source::Dir(dir.to_path_buf()),
            ignored: Vec::new(),
        }
    }

    pub fn open(path: &Path, limits: Limits) -> Result<Export> {
        if path.is_dir() {
            return Ok(Export::dir(path));
        }
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let mut archive = zip::ZipArchive::new(file)
            .map_err(|e| bad_zip(path, Problem::unreadable("a folder or a readable zip", e)))?;
        if archive.len() > limits.max_entries {
            return Err(bad_zip(
                path,
                Problem::value(
                    "its number of entries",
                    archive.len(),
                    format!("at most {} (a zip bomb?)", limits.max_entries),
                ),
            ));
        }
        let mut names = Vec::new();
        let mut total = 0u64;
        for i in 0..archive.len() {
            let e = archive.by_index_raw(i).map_err(|e| {
                bad_zip(
                    path,
                    Problem::unreadable(format!("a readable entry {i}"), e),
                )
            })?;
            let name = e
                .name()
                .map_err(|err| {
                    bad_zip(
                        path,
                        Problem::unreadable(format!("a readable name of entry {i}"), err),
                    )
                })?
                .to_string();
            if let Some(why) = unsafe_name(&name) {
                return Err(bad_zip(
                    path,
                    Problem::value(
                        format!("entry {name:?}"),
                        why,
                        "a relative path inside the export",
                    ),
                ));
            }
            if e.is_symlink() {
                return Err(bad_zip(
                    path,
                    Problem::value(
                        format!("entry {name:?}"),
                        "a symbolic link",
                        "a regular file",
                    ),
                ));
            }
            total = total.saturating_add(e.size());
            if total > limits.max_bytes {
                return Err(bad_zip(
                    path,
                    Problem::value(
                        "its entries' unpacked size",
                        format!("more than {} bytes", limits.max_bytes),
                        format!("at most {} bytes (a zip bomb?)", limits.max_bytes),
                    ),
                ));
            }
            if !e.is_dir() {
                names.push((name, i));
            }
        }
        // Look through one top-level folder that holds everything.
        let prefix = common_folder(names.iter().map(|(n, _)| n.as_str()));
        let entries = names
            .into_iter()
            .map(|(n, i)| (n[prefix.len()..].to_string(), i))
            .collect();
        Ok(Export {
            source: Source::Zip {
                path: path.to_path_buf(),
                archive,
                entries,
                limits,
                read_so_far: 0,
            },
            ignored: Vec::new(),
        })
    }

    /// The bytes of the table `name`, or None when the export has no such file or when it holds
    /// no rows (then it is remembered in [`Export::ignored`], once).
    pub fn read_rows(&mut self, name: &str) -> Result<Option<Vec<u8>>> {
        let Some(b) = self.read(name)? else {
            return Ok(None);
        };
        match no_rows(&b) {
            None => Ok(Some(b)),
            Some(reason) => {
                if self.ignored_as(name).is_none() {
                    self.ignored.push(Ignored {
                        file: name.to_string(),
                        reason: reason.to_string(),
                    });
                }
                Ok(None)
            }
        }
    }

    /// The files read so far that counted as absent, in the order they were read.
    pub fn ignored(&self) -> &[Ignored] {
        &self.ignored
    }

    /// Why `name` counted as absent, when it did.
    pub fn ignored_as(&self, name: &str) -> Option<&str> {
        self.ignored
            .iter()
            .find(|i| i.file == name)
            .map(|i| i.reason.as_str())
    }

    /// Where the export is, for messages: `EXPORT` or `EXPORT!/name` inside a zip.
    pub fn location(&self, name: &str) -> PathBuf {
        match &self.source {
            Source::Dir(d) => d.join(name),
            Source::Zip { path, .. } => PathBuf::from(format!("{}!/{name}", path.display())),
        }
    }

    /// The relative names of every file.
    pub fn names(&self) -> Vec<String> {
        match &self.source {
            Source::Dir(d) => {
                let mut out = Vec::new();
                walk(d, d, &mut out);
                out.sort();
                out
            }
            Source::Zip { entries, .. } => entries.keys().cloned().collect(),
        }
    }

    /// The bytes of `name`, or None when the export has no such file.
    pub fn read(&mut self, name: &str) -> Result<Option<Vec<u8>>> {
        match &mut self.source {
            Source::Dir(d) => {
                let p = d.join(name);
                if !p.is_file() {
                    return Ok(None);
                }
                std::fs::read(&p).map(Some).map_err(|e| Error::io(&p, e))
            }
            Source::Zip {
                path,
                archive,
                entries,
                limits,
                read_so_far,
            } => {
                let Some(&i) = entries.get(name) else {
                    return Ok(None);
                };
                let e = archive.by_index(i).map_err(|e| {
                    bad_zip(
                        path,
                        Problem::unreadable(format!("a readable entry {name}"), e),
                    )
                })?;
                let room = limits.max_bytes.saturating_sub(*read_so_far);
                let mut buf = Vec::new();
                e.take(room + 1).read_to_end(&mut buf).map_err(|e| {
                    bad_zip(
                        path,
                        Problem::unreadable(format!("an entry {name} that inflates"), e),
                    )
                })?;
                if buf.len() as u64 > room {
                    return Err(bad_zip(
                        path,
                        Problem::value_noted(
                            format!("entry {name}"),
                            format!("more than {} bytes inflated", limits.max_bytes),
                            "although its header says less (a zip bomb?)",
                            format!("at most {} bytes", limits.max_bytes),
                        ),
                    ));
                }
                *read_so_far += buf.len() as u64;
                Ok(Some(buf))
            }
        }
    }
}

/// Every file under `d`, descending into real directories only: a symbolic link to a directory
/// is not followed (it may loop back up the tree), and is listed like a file.
fn walk(root: &Path, d: &Path, out: &mut Vec<String>) {
    let Ok(rd) = std::fs::read_dir(d) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        // DirEntry::file_type does not follow symbolic links.
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            walk(root, &p, out);
        } else if let Ok(rel) = p.strip_prefix(root) {
            out.push(
                rel.components()
                    .map(|c| c.as_os_str().to_string_lossy())
                    .collect::<Vec<_>>()
                    .join("/"),
            );
        }
    }
}

/// `dir/` when every name starts with the same single folder, else "".
fn common_folder<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let mut prefix: Option<String> = None;
    for n in names {
        let Some((first, _)) = n.split_once('/') else {
            return String::new();
        };
        match &prefix {
            None => prefix = Some(format!("{first}/")),
            Some(p) if n.starts_with(p.as_str()) => {}
            Some(_) => return String::new(),
        }
    }
    prefix.unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unsafe_names_are_named() {
        assert_eq!(unsafe_name("/etc/passwd"), Some("an absolute path"));
        assert_eq!(unsafe_name("C:\\x.csv"), Some("an absolute path"));
        assert_eq!(unsafe_name("a/../../x"), Some("a path with `..`"));
        assert_eq!(unsafe_name("..\\x"), Some("a path with `..`"));
        assert_eq!(unsafe_name("export/Accelerometer.csv"), None);
        assert_eq!(unsafe_name("a..b.csv"), None);
    }

    #[test]
    fn one_top_folder_is_looked_through() {
        assert_eq!(
            common_folder(["x/a.csv", "x/meta/time.csv"].into_iter()),
            "x/"
        );
        assert_eq!(common_folder(["x/a.csv", "b.csv"].into_iter()), "");
        assert_eq!(common_folder(["x/a.csv", "y/b.csv"].into_iter()), "");
    }
}
