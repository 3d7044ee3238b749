//! Writers: atomic file creation and Parquet.

pub mod atomic;
pub mod parquet;
pub mod qa_html;
pub mod session;
