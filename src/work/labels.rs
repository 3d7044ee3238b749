//! labels.parquet read back (schemas/labels.parquet.json): the one reader that the worklist,
//! review, relabelling and the dataset use. Each takes the columns it needs, typed; a file aigd
//! did not write, or one that lacks a column, is refused naming the file and the column.

use crate::error::{Error, Location, Problem, Result};
use crate::write::parquet::METADATA_KEY;
use polars::prelude::*;
use std::path::{Path, PathBuf};

/// A labels.parquet, read whole, with its `aigd` metadata.
pub struct LabelsTable {
    path: PathBuf,
    pub df: DataFrame,
    /// The `aigd` key-value metadata as written (relabelling writes it back unchanged).
    pub meta_text: String,
    /// The same, parsed.
    pub meta: serde_json::Value,
}

impl LabelsTable {
    /// Reads `path`. The Parquet reader's panics on damaged files become refusals.
    pub fn read(path: &Path) -> Result<LabelsTable> {
        let bad = |m: Problem| refuse(path, m);
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let (df, meta_text) = crate::error::catch_panic(|| -> PolarsResult<(DataFrame, _)> {
            let mut reader = ParquetReader::new(file);
            let meta = reader
                .get_metadata()?
                .key_value_metadata()
                .clone()
                .and_then(|kv| {
                    kv.into_iter()
                        .find(|k| k.key == METADATA_KEY)
                        .and_then(|k| k.value)
                });
            Ok((reader.finish()?, meta))
        })
        .map_err(|p| bad(Problem::unreadable("a Parquet file the reader takes", p)))?
        .map_err(|e| bad(Problem::unreadable("a readable Parquet file", e)))?;
        let meta_text =
            meta_text.ok_or_else(|| bad(Problem::lacks("aigd metadata: not written by aigd")))?;
        let meta = serde_json::from_str(&meta_text)
            .map_err(|e| bad(Problem::unreadable("aigd metadata in JSON", e)))?;
        Ok(LabelsTable {
            path: path.to_path_buf(),
            df,
            meta_text,
            meta,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn height(&self) -> usize {
        self.df.height()
    }

    /// The refusal of this file: `problem`, and how to get a readable one.
    pub fn bad(&self, problem: Problem) -> Error {
        refuse(&self.path, problem)
    }

    /// Column `name`, or the refusal naming it.
    pub fn column(&self, name: &str) -> Result<&Column> {
        self.df.column(name).map_err(|_| {
            self.bad(Problem::missing_column(
                name,
                self.df.get_column_names().iter().map(|n| n.as_str()),
            ))
        })
    }

    fn typed(&self, name: &str, e: PolarsError) -> Error {
        self.bad(Problem::unreadable(
            format!("column {name:?} of the type aigd writes"),
            e,
        ))
    }

    pub fn u32(&self, name: &str) -> Result<UInt32Chunked> {
        let c = self.column(name)?;
        c.u32().cloned().map_err(|e| self.typed(name, e))
    }

    pub fn f64(&self, name: &str) -> Result<Float64Chunked> {
        let c = self.column(name)?;
        c.f64().cloned().map_err(|e| self.typed(name, e))
    }

    pub fn bool(&self, name: &str) -> Result<BooleanChunked> {
        let c = self.column(name)?;
        c.bool().cloned().map_err(|e| self.typed(name, e))
    }

    pub fn str(&self, name: &str) -> Result<StringChunked> {
        let c = self.column(name)?;
        c.str().cloned().map_err(|e| self.typed(name, e))
    }

    /// A text field of the metadata (`session_id`, `scene`, `environment`).
    pub fn meta_str(&self, key: &str) -> Result<String> {
        self.meta[key].as_str().map(str::to_string).ok_or_else(|| {
            self.bad(Problem::lacks(format!(
                "{key:?} in its metadata (written by an aigd before 0.1's dataset support)"
            )))
        })
    }
}

fn refuse(path: &Path, problem: Problem) -> Error {
    Error::input(
        Location::file(path),
        problem,
        "rebuild it with aigd label or aigd ingest --force",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_that_is_not_labels_is_refused_naming_it_and_a_missing_column_is_named() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("labels.parquet");
        std::fs::write(&p, b"PAR1 not really").unwrap();
        let e = LabelsTable::read(&p).err().unwrap().to_string();
        assert!(e.contains("labels.parquet") && e.contains("Parquet"), "{e}");
        // A Parquet file without aigd's metadata.
        let mut df = df!("frame_index" => [0u32, 1]).unwrap();
        let f = std::fs::File::create(&p).unwrap();
        ParquetWriter::new(f).finish(&mut df).unwrap();
        let e = LabelsTable::read(&p).err().unwrap().to_string();
        assert!(e.contains("no aigd metadata"), "{e}");
        // With it: columns are typed, and a missing one is named.
        let mut df = df!("frame_index" => [0u32, 1]).unwrap();
        let f = std::fs::File::create(&p).unwrap();
        let kv = KeyValueMetadata::from_static(vec![(
            METADATA_KEY.to_string(),
            r#"{"session_id":"s"}"#.to_string(),
        )]);
        ParquetWriter::new(f)
            .with_key_value_metadata(Some(kv))
            .finish(&mut df)
            .unwrap();
        let t = LabelsTable::read(&p).unwrap();
        assert_eq!(t.u32("frame_index").unwrap().get(1), Some(1));
        assert_eq!(t.meta_str("session_id").unwrap(), "s");
        let e = t.f64("t").err().unwrap().to_string();
        assert!(e.contains("missing column \"t\""), "{e}");
        let e = t.f64("frame_index").err().unwrap().to_string();
        assert!(e.contains("of the type aigd writes"), "{e}");
    }
}
