//! Parquet tables via polars. Column specs: schemas/labels.parquet.md.

use crate::error::{Error, Result};
use crate::labels::{Frame, Turn};
use crate::write::atomic::write_atomic;
use polars::prelude::*;
use std::path::Path;

/// Key of the file-level metadata entry that records the tool version and parameters.
pub const METADATA_KEY: &str = "aigd";

/// The labels table of one session, in frame order.
pub fn labels_frame(session_id: &str, frames: &[Frame]) -> PolarsResult<DataFrame> {
    let n = frames.len();
    let is = |d: Turn| frames.iter().map(|f| f.turn == d).collect::<Vec<bool>>();
    DataFrame::new(
        n,
        vec![
            Column::new("session_id".into(), vec![session_id; n]),
            Column::new(
                "frame_index".into(),
                frames.iter().map(|f| f.frame_index).collect::<Vec<u32>>(),
            ),
            Column::new("t".into(), frames.iter().map(|f| f.t).collect::<Vec<f64>>()),
            Column::new(
                "heading_deg".into(),
                frames.iter().map(|f| f.heading_deg).collect::<Vec<f64>>(),
            ),
            Column::new(
                "delta_deg".into(),
                frames.iter().map(|f| f.delta_deg).collect::<Vec<f64>>(),
            ),
            Column::new("left".into(), is(Turn::Left)),
            Column::new("right".into(), is(Turn::Right)),
            Column::new("front".into(), is(Turn::Front)),
            Column::new("label_source".into(), vec!["auto"; n]),
        ],
    )
}

/// Writes `df` to `path` atomically, with `metadata_json` under the `aigd` key.
pub fn write_parquet(
    path: &Path,
    force: bool,
    df: &mut DataFrame,
    metadata_json: &str,
) -> Result<()> {
    write_atomic(path, force, |w| {
        ParquetWriter::new(w)
            .with_compression(ParquetCompression::Zstd(None))
            .with_key_value_metadata(Some(KeyValueMetadata::from_static(vec![(
                METADATA_KEY.to_string(),
                metadata_json.to_string(),
            )])))
            .set_parallel(false)
            .finish(df)
            .map(|_| ())
            .map_err(|e| Error::Write {
                path: path.to_path_buf(),
                message: e.to_string(),
            })
    })
}
