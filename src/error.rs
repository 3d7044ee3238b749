//! Typed errors of the library. Each carries where the problem is and how to fix it; the command
//! layer only adds exit codes.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input a problem was found: a file, and when known a 1-based line and column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    pub path: PathBuf,
    pub line: Option<u64>,
    pub column: Option<u64>,
}

impl Location {
    pub fn file(path: &Path) -> Location {
        Location {
            path: path.to_path_buf(),
            line: None,
            column: None,
        }
    }
    pub fn at(path: &Path, line: u64, column: u64) -> Location {
        Location {
            path: path.to_path_buf(),
            line: Some(line),
            column: Some(column),
        }
    }
    pub fn line(path: &Path, line: u64) -> Location {
        Location {
            path: path.to_path_buf(),
            line: Some(line),
            column: None,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        Ok(())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read, created or renamed.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The input is malformed: `problem` says what was seen and what was expected, `fix` how to
    /// repair it.
    #[error("{loc}: {problem}{}", fix_suffix(fix))]
    Input {
        loc: Location,
        problem: String,
        fix: String,
    },
    /// An output exists and `--force` was not given.
    #[error("{}: already exists; pass --force to overwrite it", path.display())]
    Exists { path: PathBuf },
    /// A writer failed after the input was accepted.
    #[error("{}: could not write: {message}", path.display())]
    Write { path: PathBuf, message: String },
}

fn fix_suffix(fix: &str) -> String {
    if fix.is_empty() {
        String::new()
    } else {
        format!("\n  fix: {fix}")
    }
}

impl Error {
    pub fn io(path: &Path, source: std::io::Error) -> Error {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    pub fn input(loc: Location, problem: impl Into<String>, fix: impl Into<String>) -> Error {
        Error::Input {
            loc,
            problem: problem.into(),
            fix: fix.into(),
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Runs `f`, a call into a dependency that may panic on malformed input (polars' Parquet
/// reader), returning the panic's message as `Err` instead of unwinding through aigd. The
/// caller turns it into a typed error that names the file.
pub fn catch_panic<T>(f: impl FnOnce() -> T) -> std::result::Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|p| {
        p.downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".into())
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_panic_in_a_dependency_becomes_its_message() {
        assert_eq!(super::catch_panic(|| 7), Ok(7));
        let r: std::result::Result<(), String> = super::catch_panic(|| panic!("bad page {}", 3));
        assert_eq!(r, Err("bad page 3".to_string()));
    }
}
