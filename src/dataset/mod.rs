//! Dataset assembly (`aigd split`), its checker (`aigd validate`) and summary (`aigd stats`).
//! Layout and manifest: docs/dataset.md, schemas/manifest.schema.json,
//! schemas/examples.parquet.json.

pub mod assign;
pub mod build;
pub mod card;
pub mod check;
pub mod examples;
pub mod manifest;
pub mod mcap_out;
pub mod stats;
pub mod validate;

use serde::{Deserialize, Serialize};
use std::fmt;

/// Format tag of manifest.json.
pub const FORMAT: &str = "aigd-dataset/1";
/// Frames of context before each example: 5 s at 2 fps, the paper's window.
pub const CONTEXT: usize = 10;
pub const MANIFEST_FILE: &str = "manifest.json";
pub const CARD_FILE: &str = "README.md";
pub const EXAMPLES_FILE: &str = "examples.parquet";
pub const FRAMES_FILE: &str = "frames.parquet";
pub const MCAP_DIR: &str = "mcap";

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    Train,
    Val,
    Test,
}

impl Split {
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];
    pub fn index(self) -> usize {
        self as usize
    }
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
}

impl fmt::Display for Split {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(self.name())
    }
}

impl std::str::FromStr for Split {
    type Err = crate::error::UnknownName;
    fn from_str(s: &str) -> Result<Split, Self::Err> {
        match s {
            "train" => Ok(Split::Train),
            "val" => Ok(Split::Val),
            "test" => Ok(Split::Test),
            _ => Err(crate::error::UnknownName::new(
                "split",
                s,
                &["train", "val", "test"],
            )),
        }
    }
}

/// What a group is: the unit that never straddles two splits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Grouping {
    #[default]
    Scene,
    Session,
}

impl fmt::Display for Grouping {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Grouping::Scene => "scene",
            Grouping::Session => "session",
        })
    }
}

/// Label classes of one example, counted in the manifest and by `aigd stats`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ClassCounts {
    pub left: u64,
    pub right: u64,
    pub front: u64,
    /// Examples with two or more labels (the annotators' intersections).
    pub multi: u64,
}

impl fmt::Display for ClassCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "LEFT {}, RIGHT {}, FRONT {}, multi-label {}",
            self.left, self.right, self.front, self.multi
        )
    }
}

impl ClassCounts {
    pub fn add(&mut self, left: bool, right: bool, front: bool) {
        self.left += left as u64;
        self.right += right as u64;
        self.front += front as u64;
        self.multi += ((left as u8 + right as u8 + front as u8) >= 2) as u64;
    }
    pub fn merge(&mut self, o: &ClassCounts) {
        self.left += o.left;
        self.right += o.right;
        self.front += o.front;
        self.multi += o.multi;
    }
}
