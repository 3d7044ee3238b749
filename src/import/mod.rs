//! Importers, one file per foreign format; `archive.rs` opens exports (folders or zips) safely.
pub mod archive;
pub mod phyphox;
pub mod sensorlogger;
pub mod timed_meta;
