//! Parquet tables via polars. Column specs: schemas/labels.parquet.md.

use crate::error::{Error, Result};
use crate::labels::{Frame, Turn};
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

/// The labels table of one session, in frame order. `heading_source` names the estimator used.
pub fn labels_frame(
    session_id: &str,
    heading_source: &str,
    frames: &[Frame],
) -> PolarsResult<DataFrame> {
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
            timestamp_column(&frames.iter().map(|f| f.t).collect::<Vec<f64>>()),
            Column::new(
                "heading_deg".into(),
                frames.iter().map(|f| f.heading_deg).collect::<Vec<f64>>(),
            ),
            Column::new("heading_source".into(), vec![heading_source; n]),
            Column::new(
                "delta_deg".into(),
                frames.iter().map(|f| f.delta_deg).collect::<Vec<f64>>(),
            ),
            Column::new("left".into(), is(Turn::Left)),
            Column::new("right".into(), is(Turn::Right)),
            Column::new("front".into(), is(Turn::Front)),
            Column::new("label_source".into(), vec!["auto"; n]),
            Column::new("auto_left".into(), is(Turn::Left)),
            Column::new("auto_right".into(), is(Turn::Right)),
            Column::new("auto_front".into(), is(Turn::Front)),
            Column::new(
                "gps_lat".into(),
                frames
                    .iter()
                    .map(|f| f.intent.gps.map(|g| g.0))
                    .collect::<Vec<Option<f64>>>(),
            ),
            Column::new(
                "gps_lon".into(),
                frames
                    .iter()
                    .map(|f| f.intent.gps.map(|g| g.1))
                    .collect::<Vec<Option<f64>>>(),
            ),
            Column::new(
                "gps_accuracy_m".into(),
                frames
                    .iter()
                    .map(|f| f.intent.gps.map(|g| g.2))
                    .collect::<Vec<Option<f64>>>(),
            ),
            Column::new(
                "step_index".into(),
                frames
                    .iter()
                    .map(|f| f.intent.step_index)
                    .collect::<Vec<Option<u32>>>(),
            ),
            Column::new(
                "maneuver".into(),
                frames
                    .iter()
                    .map(|f| f.intent.maneuver)
                    .collect::<Vec<Option<&str>>>(),
            ),
            Column::new(
                "dist_to_step_end_m".into(),
                frames
                    .iter()
                    .map(|f| f.intent.dist_to_step_end_m)
                    .collect::<Vec<Option<f64>>>(),
            ),
            intent_column(frames).into(),
        ],
    )
}

/// `intent` as list<f32>, null where a frame has no step.
fn intent_column(frames: &[Frame]) -> Series {
    let dtype = DataType::List(Box::new(DataType::Float32));
    if frames.iter().all(|f| f.intent.intent.is_none()) {
        return Series::full_null("intent".into(), frames.len(), &dtype);
    }
    let lists: ListChunked = frames
        .iter()
        .map(|f| {
            f.intent
                .intent
                .as_ref()
                .map(|v| Series::new("".into(), v.as_slice()))
        })
        .collect();
    lists.into_series().with_name("intent".into())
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

/// Reads labels.parquet back: the session id, the frames (in file order, with their automatic
/// labels, so turn ids survive relabelling) and the `aigd`
/// metadata (parameters), for the worklist and relabelling.
pub fn read_labels(
    path: &Path,
) -> Result<(
    String,
    Vec<crate::labels::turns::LabelledFrame>,
    serde_json::Value,
)> {
    let t = crate::work::labels::LabelsTable::read(path)?;
    let frames = labelled_frames(&t)?;
    let id = t.meta["session_id"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    Ok((id, frames, t.meta))
}

/// The frames of a labels table with their automatic labels.
pub fn labelled_frames(
    t: &crate::work::labels::LabelsTable,
) -> Result<Vec<crate::labels::turns::LabelledFrame>> {
    use crate::labels::{turns::LabelledFrame, Turn};
    let (fi, tt, h, d) = (
        t.u32("frame_index")?,
        t.f64("t")?,
        t.f64("heading_deg")?,
        t.f64("delta_deg")?,
    );
    let (l, r) = (t.bool("auto_left")?, t.bool("auto_right")?);
    Ok((0..t.height())
        .map(|i| LabelledFrame {
            frame_index: fi.get(i).unwrap_or(0),
            t: tt.get(i).unwrap_or(f64::NAN),
            heading_deg: h.get(i).unwrap_or(f64::NAN),
            delta_deg: d.get(i).unwrap_or(0.0),
            turn: match (l.get(i), r.get(i)) {
                (Some(true), _) => Turn::Left,
                (_, Some(true)) => Turn::Right,
                _ => Turn::Front,
            },
        })
        .collect())
}

/// The PNG of every frame in frames.parquet, by frame index.
pub fn read_frame_pngs(path: &Path) -> Result<Vec<(u32, Vec<u8>)>> {
    let bad = |e: PolarsError| {
        crate::work::frames::refuse(
            path,
            crate::error::Problem::unreadable("a frames table with frame_index and image", e),
        )
    };
    let df = crate::work::frames::read_frames(path)?;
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

/// Reads what the `aigd qa --html` plot of a session needs from its labels.parquet: per frame,
/// the time, heading, automatic label and GPS position.
pub fn read_qa_series(path: &Path) -> Result<crate::quality::report::Series> {
    let t = crate::work::labels::LabelsTable::read(path)?;
    let frames = labelled_frames(&t)?;
    let (lat, lon) = (t.f64("gps_lat")?, t.f64("gps_lon")?);
    Ok(crate::quality::report::Series {
        t: frames.iter().map(|f| f.t).collect(),
        heading_deg: frames.iter().map(|f| f.heading_deg).collect(),
        turn: frames.iter().map(|f| f.turn).collect(),
        position: (0..t.height())
            .map(|i| lat.get(i).zip(lon.get(i)))
            .collect(),
    })
}
