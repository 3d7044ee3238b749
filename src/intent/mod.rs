//! Outdoor intent (paper, "Intent-based Navigation"): Google Maps walking steps.
//!
//! In progress (issue 4): this module so far reads directions.json into steps with decoded
//! paths and maps maneuvers onto the paper's walking classes. GPS cleaning, step selection and
//! the intent columns are not built yet, and no command uses this module.

pub mod directions;
pub mod gps;
pub mod polyline;
