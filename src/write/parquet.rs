//! Parquet tables via polars. Column specs: schemas/labels.parquet.md.

use crate::error::{Error, Result};
use crate::write::atomic::{check_new, commit_files, stage_file, StagedFile};
use polars::prelude::*;
use std::path::Path;

/// Key of the file-level metadata entry that records the tool version and parameters.
pub const METADATA_KEY: &str = "aigd";

/// The `timestamp` column beside `t`: the same instant, to the microsecond, as Arrow
/// timestamp[ns, UTC], so that DuckDB, pandas and polars show dates.
pub fn timestamp_column(t: &[f64]) -> Column {
    let ns: Vec<i64> = t.iter().map(|&s| crate::time::to_ns(s)).collect();
    Int64Chunked::from_vec(TIMESTAMP.into(), ns)
        .into_datetime(TimeUnit::Nanoseconds, Some(TimeZone::UTC))
        .into_series()
        .into()
}

/// The name of the UTC timestamp column.
pub const TIMESTAMP: &str = "timestamp";

/// The type of the UTC timestamp column.
pub fn timestamp_type() -> DataType {
    DataType::Datetime(TimeUnit::Nanoseconds, Some(TimeZone::UTC))
}

/// Writes `df` to `path` atomically, with `metadata_json` under the `aigd` key.
pub fn write_parquet(
    path: &Path,
    force: bool,
    df: &mut DataFrame,
    metadata_json: &str,
) -> Result<()> {
    check_new(path, force)?;
    commit_files(vec![stage_parquet(path, df, metadata_json)?], force)
}

/// Writes what [`write_parquet`] would into a temporary file beside `path`, for
/// [`commit_files`] to rename together with others.
pub fn stage_parquet(path: &Path, df: &mut DataFrame, metadata_json: &str) -> Result<StagedFile> {
    stage_file(path, |w| {
        ParquetWriter::new(w)
            .with_compression(ParquetCompression::Zstd(None))
            .with_key_value_metadata(Some(KeyValueMetadata::from_static(vec![(
                METADATA_KEY.to_string(),
                metadata_json.to_string(),
            )])))
            .set_parallel(false)
            .finish(df)
            .map(|_| ())
            .map_err(|e| Error::write(path, e))
    })
}

pub fn frames_schema() -> Schema {
    Schema::from_iter([
        Field::new("session_id".into(), DataType::String),
        Field::new("frame_index".into(), DataType::UInt32),
        Field::new("t".into(), DataType::Float64),
        Field::new(TIMESTAMP.into(), timestamp_type()),
        Field::new(
            "image".into(),
            DataType::Struct(vec![
                Field::new("bytes".into(), DataType::Binary),
                Field::new("path".into(), DataType::String),
            ]),
        ),
    ])
}

/// A frames table built from parallel columns: `image` is struct{bytes: PNG, path: null}, the
/// layout Hugging Face `datasets` reads as an Image.
pub fn frames_frame(
    session_id: &str,
    index: &[u32],
    t: &[f64],
    png: &[Vec<u8>],
) -> PolarsResult<DataFrame> {
    let n = index.len();
    let bytes = Series::new("bytes".into(), png);
    let path = Series::full_null("path".into(), n, &DataType::String);
    let image = StructChunked::from_series("image".into(), n, [bytes, path].iter())?.into_series();
    DataFrame::new(
        n,
        vec![
            Column::new("session_id".into(), vec![session_id; n]),
            Column::new("frame_index".into(), index.to_vec()),
            Column::new("t".into(), t.to_vec()),
            timestamp_column(t),
            image.into(),
        ],
    )
}

/// Streams frames to a Parquet file in row groups of `ROWS` frames, so memory does not grow
/// with the video's length. The caller writes to a temporary path and renames on success.
pub struct FramesWriter {
    path: std::path::PathBuf,
    session_id: String,
    writer: polars::io::parquet::write::BatchedWriter<std::fs::File>,
    index: Vec<u32>,
    t: Vec<f64>,
    png: Vec<Vec<u8>>,
    pub rows: usize,
}

impl FramesWriter {
    const ROWS: usize = 256;

    pub fn create(path: &Path, session_id: &str, metadata_json: &str) -> Result<FramesWriter> {
        let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
        let writer = ParquetWriter::new(file)
            .with_compression(ParquetCompression::Uncompressed)
            .with_key_value_metadata(Some(KeyValueMetadata::from_static(vec![(
                METADATA_KEY.to_string(),
                metadata_json.to_string(),
            )])))
            .set_parallel(false)
            .batched(&frames_schema())
            .map_err(|e| Error::write(path, e))?;
        Ok(FramesWriter {
            path: path.to_path_buf(),
            session_id: session_id.to_string(),
            writer,
            index: Vec::new(),
            t: Vec::new(),
            png: Vec::new(),
            rows: 0,
        })
    }

    pub fn push(&mut self, frame_index: u32, t: f64, png: Vec<u8>) -> Result<()> {
        self.index.push(frame_index);
        self.t.push(t);
        self.png.push(png);
        if self.index.len() >= Self::ROWS {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<()> {
        if self.index.is_empty() {
            return Ok(());
        }
        let werr = |e: PolarsError| Error::write(&self.path, e);
        let df = frames_frame(&self.session_id, &self.index, &self.t, &self.png).map_err(werr)?;
        self.writer.write_batch(&df).map_err(werr)?;
        self.rows += self.index.len();
        self.index.clear();
        self.t.clear();
        self.png.clear();
        Ok(())
    }

    /// Writes the last row group and the footer; returns the number of rows.
    pub fn finish(mut self) -> Result<usize> {
        self.flush()?;
        self.writer
            .finish()
            .map_err(|e| Error::write(&self.path, e))?;
        Ok(self.rows)
    }
}

/// The JSON under the `aigd` key of a Parquet file's key-value metadata, if any.
pub fn aigd_metadata<R: polars::io::mmap::MmapBytesReader>(
    reader: &mut ParquetReader<R>,
) -> Option<serde_json::Value> {
    reader
        .get_metadata()
        .ok()
        .and_then(|m| m.key_value_metadata().clone())
        .and_then(|kv| {
            kv.into_iter()
                .find(|k| k.key == METADATA_KEY)
                .and_then(|k| k.value)
        })
        .and_then(|v| serde_json::from_str(&v).ok())
}
