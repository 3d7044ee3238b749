//! The paper's plain compass: each raw sample's tilt-compensated heading, nothing filtered.

use super::HeadingTrack;
use crate::angle::unwrap;
use crate::sensors::world::{heading_deg, world_frame};
use crate::session::Sensors;
use nalgebra::Vector3;
use std::ops::Range;

/// Empty when the recording has no magnetometer (the labeller refuses `--heading compass`
/// there before calling this).
pub fn estimate(s: &Sensors, range: Range<usize>, fwd: &Vector3<f64>) -> HeadingTrack {
    let mut t = Vec::with_capacity(range.len());
    let mut psi = Vec::with_capacity(range.len());
    let Some(mag) = &s.mag else {
        return HeadingTrack { t, psi };
    };
    for i in range {
        let h = world_frame(&s.acc[i], &mag[i]).and_then(|r| heading_deg(&r, fwd));
        if let Some(h) = h {
            t.push(s.t[i]);
            psi.push(h);
        }
    }
    HeadingTrack {
        t,
        psi: unwrap(&psi),
    }
}
