//! Heading estimators, one per file. Each turns one gap-free sensor segment into a heading
//! track: unwrapped degrees clockwise of the forward axis, from magnetic north (fused,
//! compass), the OS's reference (os) or the segment's first sample (gyro).

pub mod compass;
pub mod fused;
pub mod gyro;
pub mod os;

use crate::angle::wrap360;
use crate::sensors::filter::interp;
use std::fmt;
use std::str::FromStr;

/// How heading is estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HeadingMethod {
    /// Per session: `Fused` when the magnetometer is usable, else `Gyro`. The default.
    #[default]
    Auto,
    /// Gyroscope integrated in the world frame, held to the hard-iron-corrected compass by a
    /// robust zero-phase complementary filter, then low-passed below gait sway.
    Fused,
    /// The fused estimator without the magnetic correction: relative heading, no magnetometer
    /// needed.
    Gyro,
    /// The paper's plain method: tilt-compensated compass on raw accelerometer and
    /// magnetometer, no filtering.
    Compass,
    /// The phone's own fused orientation (orientation.csv), for comparison.
    Os,
}

impl HeadingMethod {
    pub const NAMES: [&'static str; 5] = ["auto", "fused", "gyro", "compass", "os"];

    /// Whether this estimator needs a usable magnetometer.
    pub fn needs_magnetometer(self) -> bool {
        matches!(self, HeadingMethod::Fused | HeadingMethod::Compass)
    }
}

impl FromStr for HeadingMethod {
    type Err = crate::error::UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(HeadingMethod::Auto),
            "fused" => Ok(HeadingMethod::Fused),
            "gyro" => Ok(HeadingMethod::Gyro),
            "compass" => Ok(HeadingMethod::Compass),
            "os" => Ok(HeadingMethod::Os),
            _ => Err(crate::error::UnknownName::new(
                "heading method",
                s,
                &Self::NAMES,
            )),
        }
    }
}

impl fmt::Display for HeadingMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            HeadingMethod::Auto => "auto",
            HeadingMethod::Fused => "fused",
            HeadingMethod::Gyro => "gyro",
            HeadingMethod::Compass => "compass",
            HeadingMethod::Os => "os",
        })
    }
}

impl serde::Serialize for HeadingMethod {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for HeadingMethod {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// Tuning of the fused estimator. Defaults are documented in docs/labels.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusedParams {
    /// Zero-phase low-pass of the heading, below gait sway (half the step rate, 0.7–1 Hz).
    pub smooth_hz: f64,
    /// Zero-phase low-pass of the accelerometer for the up vector.
    pub gravity_hz: f64,
    /// Running-median half-width, in 1 s bins, of the compass correction: rejects magnetic
    /// disturbances shorter than about this.
    pub mag_median_s: usize,
    /// Moving-average half-width, in 1 s bins, of the compass correction.
    pub mag_mean_s: usize,
}

impl Default for FusedParams {
    fn default() -> Self {
        FusedParams {
            smooth_hz: 0.5,
            gravity_hz: 0.5,
            mag_median_s: 4,
            mag_mean_s: 15,
        }
    }
}

/// Heading over one segment.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadingTrack {
    /// Unix seconds, strictly increasing.
    pub t: Vec<f64>,
    /// Unwrapped degrees.
    pub psi: Vec<f64>,
}

impl HeadingTrack {
    pub fn start(&self) -> f64 {
        self.t[0]
    }
    pub fn end(&self) -> f64 {
        self.t[self.t.len() - 1]
    }
    pub fn covers(&self, a: f64, b: f64) -> bool {
        !self.t.is_empty() && a >= self.start() && b <= self.end()
    }
    /// Unwrapped heading at `t`, interpolated.
    pub fn at(&self, t: f64) -> f64 {
        interp(&self.t, &self.psi, t)
    }
    /// Heading at `t` in [0, 360).
    pub fn compass_at(&self, t: f64) -> f64 {
        wrap360(self.at(t))
    }

    /// The track resampled onto a uniform grid at `fs` and low-passed at `hz` (4th-order
    /// Butterworth, zero-phase), as the fused and gyro headings are: removes gait sway from a
    /// heading that carries it, such as the phone's own orientation.
    pub fn smoothed(&self, fs: f64, hz: f64) -> HeadingTrack {
        if self.t.len() < 2 {
            return self.clone();
        }
        let n = ((self.end() - self.start()) * fs).floor() as usize + 1;
        let t: Vec<f64> = (0..n).map(|i| self.start() + i as f64 / fs).collect();
        let psi: Vec<f64> = t.iter().map(|&x| self.at(x)).collect();
        let psi = crate::sensors::filter::Butterworth::lowpass(4, hz, fs).filtfilt(&psi);
        HeadingTrack { t, psi }
    }
}
