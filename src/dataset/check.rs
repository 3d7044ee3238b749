//! What `aigd validate` finds wrong, as values: one variant per kind of violation with its
//! fields. `Display` is the sentence (`problem` in the report); `Serialize` gives `kind` and the
//! fields beside `file`, `row` and `scene` (schemas/validate.schema.json).

use super::manifest::Counts;
use super::ClassCounts;
use serde::Serialize;
use std::fmt;

/// One violation's kind and values. `manifest` fields hold what manifest.json says.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Check {
    /// The file cannot be read: `reading` is "file", "parquet", "mcap" (its messages) or
    /// "mcap_summary".
    Unreadable {
        reading: String,
        detail: String,
    },
    NotMcap,
    NoMcapSummary,
    Format {
        seen: String,
        expected: String,
    },
    ColumnMissing {
        column: String,
    },
    ColumnType {
        column: String,
        seen: String,
        expected: String,
    },
    ColumnNotInSchema {
        column: String,
    },
    NotListed,
    ListedButMissing,
    /// An MCAP file that manifest.json lists for `session`, absent.
    McapMissing {
        session: String,
    },
    Size {
        bytes: u64,
        manifest: u64,
    },
    Checksum {
        sha256: String,
        manifest: String,
    },
    FrameCount {
        frames: u64,
        manifest: u64,
    },
    ExampleCount {
        examples: u64,
        manifest: u64,
    },
    ClassCounts {
        classes: ClassCounts,
        manifest: ClassCounts,
    },
    EnvironmentCounts {
        environment: String,
        counts: Box<Counts>,
        manifest: Box<Counts>,
    },
    RelabeledCount {
        relabeled: u64,
        manifest: u64,
    },
    /// A row where one of `columns` is null.
    NullKey {
        columns: Vec<String>,
    },
    DuplicateFrame {
        session: String,
        frame: u32,
    },
    NotPng {
        session: String,
        frame: u32,
    },
    ImageSize {
        session: String,
        frame: u32,
        width: u32,
        height: u32,
        expected: u32,
    },
    UnusedFrames {
        count: u64,
        first_session: String,
        first_frame: u32,
    },
    SceneInSplits {
        scene: String,
        splits: Vec<String>,
    },
    SessionInSplits {
        session: String,
        splits: Vec<String>,
    },
    SceneAssignments {
        scene: String,
        splits: usize,
    },
    NoRatios {
        environment: String,
    },
    Ratios {
        environment: String,
        examples: u64,
        shares: [f64; 3],
        manifest_examples: u64,
        manifest_shares: [f64; 3],
    },
    ExcludedInSplit {
        session: String,
        verdict: String,
        split: String,
    },
    ExcludedWithoutRule {
        session: String,
    },
    ExcludedBelowRule {
        session: String,
        verdict: String,
        exclude_verdict: String,
    },
    VerdictInSplit {
        session: String,
        verdict: String,
        split: String,
        exclude_verdict: String,
    },
    SessionNotInManifest {
        session: String,
    },
    SessionInOtherSplit {
        session: String,
        manifest: String,
    },
    SceneNotInManifest {
        scene: String,
    },
    SceneNotInSplit {
        scene: String,
        split: String,
    },
    /// An example's frame (`context: false`) or context frame absent from its split's frames.
    FrameNotInSplit {
        session: String,
        frame: u32,
        split: String,
        context: bool,
    },
    ContextNull,
    ContextEntryNull {
        index: usize,
    },
    ContextLength {
        frames: usize,
        expected: usize,
    },
    ContextOrder {
        index: usize,
        frame: u32,
        example_frame: u32,
    },
    /// An indoor example with `column` (intent or context_intent) set.
    IndoorIntent {
        column: String,
    },
    ContextIntentLength {
        entries: usize,
        expected: usize,
    },
    NoLabel,
    BadImages {
        count: u64,
        topic: String,
    },
    TopicCount {
        topic: String,
        messages: u64,
        split: String,
        parquet: u64,
        session: String,
    },
    NoSessionMetadata {
        session: String,
        split: String,
    },
    /// More row problems in the file than the report lists.
    MoreRowProblems {
        count: usize,
    },
}

const MANIFEST: &str = "manifest.json";

impl fmt::Display for Check {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Exhaustive here, so that a new kind cannot lack a sentence; each group
        // formats its own kinds.
        match self {
            Check::Unreadable { .. }
            | Check::NotMcap
            | Check::NoMcapSummary
            | Check::Format { .. }
            | Check::ColumnMissing { .. }
            | Check::ColumnType { .. }
            | Check::ColumnNotInSchema { .. }
            | Check::NotListed
            | Check::ListedButMissing
            | Check::McapMissing { .. }
            | Check::Size { .. }
            | Check::Checksum { .. } => self.files(f),
            Check::FrameCount { .. }
            | Check::ExampleCount { .. }
            | Check::ClassCounts { .. }
            | Check::EnvironmentCounts { .. }
            | Check::RelabeledCount { .. }
            | Check::UnusedFrames { .. }
            | Check::BadImages { .. }
            | Check::TopicCount { .. }
            | Check::NoSessionMetadata { .. }
            | Check::MoreRowProblems { .. } => self.counts(f),
            Check::SceneInSplits { .. }
            | Check::SessionInSplits { .. }
            | Check::SceneAssignments { .. }
            | Check::NoRatios { .. }
            | Check::Ratios { .. }
            | Check::ExcludedInSplit { .. }
            | Check::ExcludedWithoutRule { .. }
            | Check::ExcludedBelowRule { .. }
            | Check::VerdictInSplit { .. }
            | Check::SessionNotInManifest { .. }
            | Check::SessionInOtherSplit { .. }
            | Check::SceneNotInManifest { .. }
            | Check::SceneNotInSplit { .. } => self.splits(f),
            Check::NullKey { .. }
            | Check::DuplicateFrame { .. }
            | Check::NotPng { .. }
            | Check::ImageSize { .. }
            | Check::FrameNotInSplit { .. }
            | Check::ContextNull
            | Check::ContextEntryNull { .. }
            | Check::ContextLength { .. }
            | Check::ContextOrder { .. }
            | Check::IndoorIntent { .. }
            | Check::ContextIntentLength { .. }
            | Check::NoLabel => self.rows(f),
        }
    }
}

impl Check {
    /// Files: readable, listed, their sizes, checksums and columns.
    fn files(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Check::*;
        match self {
            Unreadable { reading, detail } => match reading.as_str() {
                "parquet" => write!(f, "cannot be read as Parquet: {detail}"),
                "mcap" => write!(f, "unreadable: {detail}"),
                "mcap_summary" => write!(f, "summary unreadable: {detail}"),
                _ => write!(f, "cannot be read: {detail}"),
            },
            NotMcap => f.write_str("is not an MCAP file (magic bytes missing)"),
            NoMcapSummary => f.write_str("has no summary section"),
            Format { seen, expected } => write!(f, "format is {seen:?}, expected {expected:?}"),
            ColumnMissing { column } => write!(f, "column {column:?} is missing"),
            ColumnType {
                column,
                seen,
                expected,
            } => write!(f, "column {column:?} is {seen}, expected {expected}"),
            ColumnNotInSchema { column } => write!(f, "column {column:?} is not in the schema"),
            NotListed => write!(f, "is not listed in {MANIFEST}"),
            ListedButMissing => write!(f, "is listed in {MANIFEST} but missing"),
            McapMissing { session } => {
                write!(f, "is missing: {MANIFEST} lists it for session {session:?}")
            }
            Size { bytes, manifest } => write!(f, "is {bytes} bytes; {MANIFEST} says {manifest}"),
            Checksum { sha256, manifest } => {
                write!(f, "sha256 is {sha256}; {MANIFEST} says {manifest}")
            }
            _ => unreachable!("{self:?} is formatted by another group"),
        }
    }

    /// Counts against the manifest's.
    fn counts(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Check::*;
        match self {
            FrameCount { frames, manifest } => {
                write!(f, "has {frames} frames; {MANIFEST} says {manifest}")
            }
            ExampleCount { examples, manifest } => {
                write!(f, "has {examples} examples; {MANIFEST} says {manifest}")
            }
            ClassCounts { classes, manifest } => {
                write!(f, "class counts are {classes}; {MANIFEST} says {manifest}")
            }
            EnvironmentCounts {
                environment,
                counts: h,
                manifest: s,
            } => write!(
                f,
                "{environment}: {} examples in {} sessions, {} relabelled, {}; {MANIFEST} says {} examples in {} sessions, {} relabelled, {}",
                h.examples, h.sessions, h.relabeled, h.classes, s.examples, s.sessions, s.relabeled, s.classes
            ),
            RelabeledCount {
                relabeled,
                manifest,
            } => write!(f, "{relabeled} relabelled examples; {MANIFEST} says {manifest}"),
            UnusedFrames {
                count,
                first_session,
                first_frame,
            } => write!(
                f,
                "{count} frames are used by no example, the first {first_session}/{first_frame}"
            ),
            BadImages { count, topic } => {
                write!(f, "{count} {topic} messages are not mono8 RawImages")
            }
            TopicCount {
                topic,
                messages,
                split,
                parquet,
                session,
            } => write!(
                f,
                "{topic} has {messages} messages; {split} Parquet has {parquet} for session {session}"
            ),
            NoSessionMetadata { session, split } => {
                write!(f, "no session metadata record for {session} in {split}")
            }
            MoreRowProblems { count } => write!(f, "{count} more row problems not listed"),
            _ => unreachable!("{self:?} is formatted by another group"),
        }
    }

    /// Split membership, disjointness, ratios and verdicts.
    fn splits(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Check::*;
        match self {
            SceneInSplits { scene, splits } => {
                write!(f, "scene {scene:?} is in {}", splits.join(" and "))
            }
            SessionInSplits { session, splits } => {
                write!(f, "session {session:?} is in {}", splits.join(" and "))
            }
            SceneAssignments { scene, splits } => {
                write!(f, "scene {scene:?} is assigned to {splits} splits")
            }
            NoRatios { environment } => write!(f, "no ratios recorded for {environment}"),
            Ratios {
                environment,
                examples,
                shares: a,
                manifest_examples,
                manifest_shares: b,
            } => write!(
                f,
                "{environment}: the data splits {examples} examples as {:.4}/{:.4}/{:.4}; the manifest records {manifest_examples} as {:.4}/{:.4}/{:.4}",
                a[0], a[1], a[2], b[0], b[1], b[2]
            ),
            ExcludedInSplit {
                session,
                verdict,
                split,
            } => write!(
                f,
                "session {session} is excluded (verdict {verdict}) but also in split {split}"
            ),
            ExcludedWithoutRule { session } => write!(
                f,
                "session {session} is excluded although exclude_verdict is null"
            ),
            ExcludedBelowRule {
                session,
                verdict,
                exclude_verdict,
            } => write!(
                f,
                "session {session} is excluded with verdict {verdict}, below exclude_verdict {exclude_verdict}"
            ),
            VerdictInSplit {
                session,
                verdict,
                split,
                exclude_verdict,
            } => write!(
                f,
                "session {session} has verdict {verdict} but is in split {split}, although exclude_verdict is {exclude_verdict}"
            ),
            SessionNotInManifest { session } => {
                write!(f, "session {session:?} is not in {MANIFEST}")
            }
            SessionInOtherSplit { session, manifest } => {
                write!(f, "session {session:?} belongs to {manifest} in {MANIFEST}")
            }
            SceneNotInManifest { scene } => write!(f, "scene {scene:?} is not in {MANIFEST}"),
            SceneNotInSplit { scene, split } => {
                write!(f, "scene {scene:?} is not assigned to {split} in {MANIFEST}")
            }
            _ => unreachable!("{self:?} is formatted by another group"),
        }
    }

    /// A row's frames, context, intent and labels.
    fn rows(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Check::*;
        match self {
            NullKey { columns } => match columns.as_slice() {
                [rest @ .., last] if !rest.is_empty() => {
                    write!(f, "{} or {last} is null", rest.join(", "))
                }
                _ => write!(f, "{} is null", columns.join("")),
            },
            DuplicateFrame { session, frame } => {
                write!(f, "frame {session}/{frame} appears twice")
            }
            NotPng { session, frame } => write!(f, "frame {session}/{frame}: image is not a PNG"),
            ImageSize {
                session,
                frame,
                width,
                height,
                expected,
            } => write!(
                f,
                "frame {session}/{frame}: image is {width}×{height}, expected {expected}×{expected}"
            ),
            FrameNotInSplit {
                session,
                frame,
                split,
                context,
            } => write!(
                f,
                "{}frame {session}/{frame} is not in {split}/frames.parquet",
                if *context { "context " } else { "" }
            ),
            ContextNull => f.write_str("context is null"),
            ContextEntryNull { index } => write!(f, "context[{index}] is null"),
            ContextLength { frames, expected } => {
                write!(f, "context has {frames} frames, expected {expected}")
            }
            ContextOrder {
                index,
                frame,
                example_frame,
            } => write!(
                f,
                "context[{index}] = {frame} is not before frame {example_frame}"
            ),
            IndoorIntent { column } => {
                if column == "intent" {
                    f.write_str("an indoor example has an intent vector")
                } else {
                    write!(f, "an indoor example has {column}")
                }
            }
            ContextIntentLength { entries, expected } => write!(
                f,
                "context_intent has {entries} entries, expected {expected}"
            ),
            NoLabel => f.write_str("no label is set"),
            _ => unreachable!("{self:?} is formatted by another group"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sentences_and_fields() {
        let c = Check::NullKey {
            columns: ["session_id", "scene", "environment", "frame_index"]
                .map(String::from)
                .to_vec(),
        };
        assert_eq!(
            c.to_string(),
            "session_id, scene, environment or frame_index is null"
        );
        let d = Check::FrameNotInSplit {
            session: "s1".into(),
            frame: 4,
            split: "val".into(),
            context: true,
        };
        assert_eq!(
            d.to_string(),
            "context frame s1/4 is not in val/frames.parquet"
        );
        assert_eq!(
            serde_json::to_value(&d).unwrap(),
            serde_json::json!({"kind": "frame_not_in_split", "session": "s1", "frame": 4, "split": "val", "context": true})
        );
    }
}
