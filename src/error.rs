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
    /// A table's cell holds a value its column does not allow (boxed: the variant is large).
    #[error("{0}")]
    Cell(Box<CellError>),
    /// An output exists and `--force` was not given.
    #[error("{}: already exists; pass --force to overwrite it", path.display())]
    Exists { path: PathBuf },
    /// A writer failed after the input was accepted: what it was `doing` (empty when the
    /// writer's own error says it), and that error.
    #[error("{}: could not write: {}{source}", path.display(), doing_prefix(doing))]
    Write {
        path: PathBuf,
        doing: &'static str,
        #[source]
        source: BoxError,
    },
}

/// The error of a dependency, kept whole as an [`Error::Write`]'s source.
pub type BoxError = Box<dyn std::error::Error + Send + Sync>;

fn doing_prefix(doing: &str) -> String {
    if doing.is_empty() {
        String::new()
    } else {
        format!("{doing}: ")
    }
}

/// A cell of a table whose value its column does not allow: where, the column, the cell's text
/// as `seen` (empty for an empty cell), what the column `expected`, and how to repair it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{loc}: {}{}", cell_problem(column, seen, *expected), fix_suffix(fix))]
pub struct CellError {
    pub loc: Location,
    pub column: String,
    pub seen: String,
    pub expected: Expected,
    pub fix: String,
}

/// What a table's column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expected {
    /// A number (NaN and infinities allowed where the reader drops them itself).
    Number,
    /// A finite number.
    FiniteNumber,
}

impl fmt::Display for Expected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Expected::Number => "a number",
            Expected::FiniteNumber => "a finite number",
        })
    }
}

fn cell_problem(column: &str, seen: &str, expected: Expected) -> String {
    if seen.is_empty() {
        format!("empty cell in column {column:?}, expected {expected}")
    } else {
        format!("{seen:?} in column {column:?} is not {expected}")
    }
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
    /// A writer's failure at `path`, keeping its error as the source.
    pub fn write(path: &Path, source: impl Into<BoxError>) -> Error {
        Error::write_doing(path, "", source)
    }
    /// [`Error::write`], saying what the writer was doing.
    pub fn write_doing(path: &Path, doing: &'static str, source: impl Into<BoxError>) -> Error {
        Error::Write {
            path: path.to_path_buf(),
            doing,
            source: source.into(),
        }
    }
    /// The cell at `loc`, in `column`, holds `seen` where `expected` was wanted.
    pub fn cell(
        loc: Location,
        column: &str,
        seen: &str,
        expected: Expected,
        fix: impl Into<String>,
    ) -> Error {
        Error::Cell(Box::new(CellError {
            loc,
            column: column.into(),
            seen: seen.into(),
            expected,
            fix: fix.into(),
        }))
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

/// A name that is not one of those allowed: a flag's value, a field's, or a table cell's. The
/// caller adds where it was found.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} {seen:?} is not one of {}", allowed.join(", "))]
pub struct UnknownName {
    /// What the name names ("axis", "split", "heading method").
    pub what: &'static str,
    pub seen: String,
    pub allowed: &'static [&'static str],
}

impl UnknownName {
    pub fn new(what: &'static str, seen: &str, allowed: &'static [&'static str]) -> UnknownName {
        UnknownName {
            what,
            seen: seen.into(),
            allowed,
        }
    }
}

/// Runs `f`, a call into a dependency that may panic on malformed input (polars' Parquet
/// reader), returning the panic's message as `Err` instead of unwinding through aigd. The
/// caller turns it into a typed error that names the file.
pub fn catch_panic<T>(f: impl FnOnce() -> T) -> std::result::Result<T, Panicked> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|p| {
        Panicked(
            p.downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".into()),
        )
    })
}

/// A dependency panicked: its panic message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Panicked(pub String);

#[cfg(test)]
mod tests {
    #[test]
    fn a_panic_in_a_dependency_becomes_its_message() {
        assert_eq!(super::catch_panic(|| 7), Ok(7));
        let r = super::catch_panic(|| panic!("bad page {}", 3));
        assert_eq!(r, Err(super::Panicked("bad page 3".to_string())));
    }
}
