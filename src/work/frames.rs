//! frames.parquet read back (schemas/frames.parquet.json): the one reader that `aigd split` and
//! `aigd review` use. The Parquet reader's panics on a damaged file become a refusal naming it.

use crate::error::{Error, Location, Problem, Result};
use polars::prelude::*;
use std::path::Path;

/// The refusal of the frames.parquet at `path`.
pub fn refuse(path: &Path, problem: Problem) -> Error {
    Error::input(
        Location::file(path),
        problem,
        "rebuild it with aigd ingest --force",
    )
}

/// Reads the frames.parquet at `path` whole.
pub fn read_frames(path: &Path) -> Result<DataFrame> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    crate::error::catch_panic(|| ParquetReader::new(file).finish())
        .map_err(|p| {
            refuse(
                path,
                Problem::unreadable("a Parquet file the reader takes", p),
            )
        })?
        .map_err(|e| refuse(path, Problem::unreadable("a readable Parquet file", e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_damaged_frames_file_is_refused_naming_it() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("frames.parquet");
        std::fs::write(&p, b"PAR1\x00\x00\x00\x00garbagePAR1").unwrap();
        let e = read_frames(&p).unwrap_err().to_string();
        assert!(e.contains("frames.parquet") && e.contains("Parquet"), "{e}");
        assert!(e.contains("aigd ingest --force"), "{e}");
    }
}
