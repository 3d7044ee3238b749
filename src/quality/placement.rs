//! Where the phone was carried, from its sensors alone: the paper's labels assume a phone fixed
//! to the chest and facing the walking direction, so a curator needs to know which recordings
//! meet that (issue 12).
//!
//! Two pieces of evidence:
//! - **the gravity direction in the phone frame** (the mean of the accelerometer): a phone
//!   upright on a lanyard, in a pocket or in a swinging hand has gravity along its long axis
//!   (y, or x in landscape); one held in front to be looked at has it within 60° of the screen
//!   normal (z);
//! - **the gait-band amplitude of its attitude**: the rotation rate perpendicular to gravity
//!   (pitch and roll, never the walker's turns), integrated to an angle and high-passed at
//!   0.25 Hz, so that only the swing at the stride and step rates remains; its 95th percentile
//!   is about the swing's amplitude. A lanyard swings a few degrees, a thigh tens of degrees, a
//!   hand swinging at the side more still.
//!
//! The gyroscope is used rather than the accelerometer's tilt because the walk's own linear
//! acceleration tilts the apparent gravity at the step rate by several degrees.

use crate::heading::gyro;
use crate::heading::FusedParams;
use crate::sensors::filter::Butterworth;
use crate::sensors::{resample, segments, working_rate};
use crate::session::Sensors;
use nalgebra::Vector3;
use serde::Serialize;
use std::fmt;

/// How the phone was carried.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// Upright or slightly tilted, forward axis horizontal, small swing: the paper's setting.
    Chest,
    /// Held in front, screen up or tilted toward the face, small swing.
    Hand,
    /// Large periodic swing at the stride rate, as a thigh swings it.
    Pocket,
    /// Larger swings still: a phone swinging in the hand.
    Swing,
    /// None of the above.
    Unknown,
}

impl fmt::Display for Placement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Placement::Chest => "chest",
            Placement::Hand => "hand",
            Placement::Pocket => "pocket",
            Placement::Swing => "swing",
            Placement::Unknown => "unknown",
        })
    }
}

/// Thresholds of the classes, degrees. Defaults are documented in docs/quality.md.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct PlacementLimits {
    /// Gravity within this of the screen normal (device ±z) is a phone held in front.
    pub screen_up_deg: f64,
    /// A swing up to this is a carried-steady phone (chest or hand).
    pub steady_deg: f64,
    /// A swing from `steady_deg` up to this is a pocket; above, a swinging hand.
    pub pocket_max_deg: f64,
}

impl Default for PlacementLimits {
    fn default() -> Self {
        PlacementLimits {
            screen_up_deg: 60.0,
            steady_deg: 10.0,
            pocket_max_deg: 42.0,
        }
    }
}

/// The class and the evidence behind it.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct PlacementReport {
    pub placement: Placement,
    /// Mean gravity direction in the phone frame (unit vector, Android convention: up).
    pub up_device: [f64; 3],
    /// Angle between gravity and the screen normal (device ±z), degrees.
    pub up_from_screen_normal_deg: f64,
    /// 95th percentile of the gait-band attitude swing, degrees; null when no gap-free stretch
    /// is long enough (8 s) to see a stride.
    pub swing_deg: Option<f64>,
}

/// Classifies the placement of a recording.
pub fn classify(s: &Sensors, lim: &PlacementLimits) -> PlacementReport {
    let mean = s.acc.iter().sum::<Vector3<f64>>() / s.acc.len().max(1) as f64;
    let up = mean.try_normalize(1e-9).unwrap_or_else(Vector3::z);
    let from_z = up.z.abs().clamp(0.0, 1.0).acos().to_degrees();
    let swing_deg = swing(s);
    let placement = class_of(from_z, swing_deg, lim);
    PlacementReport {
        placement,
        up_device: [up.x, up.y, up.z],
        up_from_screen_normal_deg: from_z,
        swing_deg: swing_deg.is_finite().then_some(swing_deg),
    }
}

/// The class of a phone whose gravity is `from_z` degrees from the screen normal and whose
/// gait-band attitude swings `swing_deg` (NaN: not measured). Pure, so that `aigd qa` can
/// re-judge stored figures with other limits.
pub fn class_of(from_z: f64, swing_deg: f64, lim: &PlacementLimits) -> Placement {
    if !swing_deg.is_finite() {
        Placement::Unknown
    } else if swing_deg <= lim.steady_deg {
        if from_z <= lim.screen_up_deg {
            Placement::Hand
        } else {
            Placement::Chest
        }
    } else if from_z <= lim.screen_up_deg {
        // A phone looked at does not swing like a limb; a swinging flat phone is something else.
        Placement::Unknown
    } else if swing_deg <= lim.pocket_max_deg {
        Placement::Pocket
    } else {
        Placement::Swing
    }
}

/// The 95th percentile of the gait-band attitude angle over the recording's gap-free segments.
fn swing(s: &Sensors) -> f64 {
    let fs = working_rate(&s.t);
    let mut angles = Vec::new();
    for seg in segments(&s.t, crate::sensors::MAX_GAP_S) {
        if seg.len() < 2 {
            continue;
        }
        let u = resample(s, seg, fs);
        if (u.len() as f64) < 8.0 * fs {
            continue; // too short to see a stride
        }
        let g = gyro::integrate(&u, &FusedParams::default());
        // Rotation rate perpendicular to gravity, integrated per component (rad).
        let dt = 1.0 / fs;
        let mut tilt = [
            Vec::with_capacity(u.len()),
            Vec::with_capacity(u.len()),
            Vec::with_capacity(u.len()),
        ];
        let mut acc = Vector3::zeros();
        for (w, up) in u.gyr.iter().zip(&g.up) {
            acc += (w - up * w.dot(up)) * dt;
            for k in 0..3 {
                tilt[k].push(acc[k]);
            }
        }
        // High-pass: remove the slow drift (gyro bias, posture changes) below 0.25 Hz.
        let lp = Butterworth::lowpass(2, 0.25, fs);
        let band: Vec<Vec<f64>> = tilt
            .iter()
            .map(|c| {
                let slow = lp.filtfilt(c);
                c.iter().zip(&slow).map(|(x, m)| x - m).collect()
            })
            .collect();
        // Skip the filters' edges.
        let edge = (2.0 * fs) as usize;
        let keep = u.len().saturating_sub(2 * edge);
        let (x, y, z) = (&band[0], &band[1], &band[2]);
        for ((a, b), c) in x.iter().zip(y).zip(z).skip(edge).take(keep) {
            angles.push(Vector3::new(*a, *b, *c).norm().to_degrees());
        }
    }
    if angles.is_empty() {
        return f64::NAN;
    }
    angles.sort_by(f64::total_cmp);
    angles[((angles.len() - 1) as f64 * 0.95) as usize]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{generate, Mount, SynthParams};

    fn sensors_of(mount: Mount, seed: u64) -> Sensors {
        let p = SynthParams {
            seed,
            mount,
            rate_hz: 50.0,
            duration_s: 60.0,
            ..SynthParams::default()
        };
        let s = generate(&p);
        Sensors {
            t: s.rows.iter().map(|r| r.t).collect(),
            acc: s.rows.iter().map(|r| r.acc).collect(),
            gyr: s.rows.iter().map(|r| r.gyr).collect(),
            mag: None,
            ..Default::default()
        }
    }

    #[test]
    fn each_synthetic_placement_is_told_apart_in_nine_of_ten_seeds() {
        let lim = PlacementLimits::default();
        for (mount, want) in [
            (Mount::Chest, Placement::Chest),
            (Mount::Flat, Placement::Hand),
            (Mount::Hand, Placement::Hand),
            (Mount::Pocket, Placement::Pocket),
            (Mount::Swing, Placement::Swing),
        ] {
            let got: Vec<PlacementReport> = (0..10)
                .map(|k| classify(&sensors_of(mount, 40 + k), &lim))
                .collect();
            let right = got.iter().filter(|r| r.placement == want).count();
            assert!(right >= 9, "{mount:?}: {right}/10 {want}: {got:?}");
        }
    }
}
