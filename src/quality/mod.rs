//! Curation: how far a recording meets the paper's assumptions (issue 12). So far the
//! placement classifier (`placement.rs`), the heading's fit to the GPS course (`course.rs`) and
//! the label figures (`labels.rs`); the verdict, `aigd qa` and the split's exclusions are still
//! to come.

pub mod course;
pub mod labels;
pub mod placement;
