//! Importers, one file per foreign format.
pub mod phyphox;
