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

/// The PNG of every frame in frames.parquet, by frame index.
pub fn read_frame_pngs(path: &Path) -> Result<Vec<(u32, Vec<u8>)>> {
    let bad = |e: PolarsError| {
        refuse(
            path,
            Problem::unreadable("a frames table with frame_index and image", e),
        )
    };
    let df = read_frames(path)?;
    let fi = df
        .column("frame_index")
        .map_err(bad)?
        .as_materialized_series()
        .clone();
    let img = df
        .column("image")
        .map_err(bad)?
        .as_materialized_series()
        .clone();
    let bytes = img
        .struct_()
        .map_err(bad)?
        .field_by_name("bytes")
        .map_err(bad)?;
    let (fi, bytes) = (fi.u32().map_err(bad)?, bytes.binary().map_err(bad)?);
    Ok((0..df.height())
        .filter_map(|i| Some((fi.get(i)?, bytes.get(i)?.to_vec())))
        .collect())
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
