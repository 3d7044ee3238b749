//! The gyro bias about gravity (issue 12, "Heading health"): the rate at which a gyro-only
//! heading drifts. Labels use heading changes over W = 0.5 s against θ = 5°, so a bias of
//! b °/s moves every change by b/2 degrees; the gyro heading also drifts from the course by
//! b·t. Three estimates, the most direct first:
//! - **stationary**: 1 s bins where the walker stands still (the accelerometer's magnitude
//!   steady, no rotation beyond noise), whose mean rate about gravity is the bias;
//! - **compass**: with a usable magnetometer, the slope of the gyro heading minus the
//!   hard-iron-corrected, tilt-compensated compass over time: the compass has no drift, only
//!   noise and heading-dependent errors, which a fit over a minute or more averages out. (Not
//!   the fused heading: its compass correction holds a small bias but follows a large one,
//!   about 3.6°/s of a 3.4°/s bias on a synthetic walk; nor the plain compass, whose
//!   uncorrected hard iron gave 3.4°/s on a fixture whose gyro drifts 0.05°/s.)
//! - **gps_course**: outdoors with a gyro-only heading, the drift fitted against the GPS course
//!   (`course.rs`).

use crate::angle::{unwrap, wrap180};
use crate::heading::{gyro, FusedParams};
use crate::sensors::world::{fit_hard_iron, heading_deg, world_frame};
use crate::sensors::{resample, segments, working_rate};
use crate::session::Sensors;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Which evidence gave the estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BiasMethod {
    Stationary,
    Compass,
    GpsCourse,
}

impl fmt::Display for BiasMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            BiasMethod::Stationary => "stationary",
            BiasMethod::Compass => "compass",
            BiasMethod::GpsCourse => "gps_course",
        })
    }
}

/// The estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GyroBias {
    /// Drift of the gyro heading, deg/s, clockwise positive (a still phone's heading turns
    /// right at this rate).
    pub deg_per_s: f64,
    pub method: BiasMethod,
    /// Seconds of evidence: still time, or the span of the fit.
    pub evidence_s: f64,
}

/// Thresholds of the estimates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiasParams {
    /// A 1 s bin is still when the accelerometer's magnitude varies by less than this, m/s²
    /// (walking varies it by several m/s² at the step rate)…
    pub still_acc_sd: f64,
    /// …and the rate about gravity varies by less than this, deg/s.
    pub still_rate_sd: f64,
    /// Still seconds needed for a stationary estimate.
    pub min_still_s: f64,
    /// Span needed for a compass estimate, s: over shorter spans the compass's own slow errors
    /// (a few degrees) are a slope comparable to a small bias.
    pub min_compass_span_s: f64,
}

impl Default for BiasParams {
    fn default() -> Self {
        BiasParams {
            still_acc_sd: 0.15,
            still_rate_sd: 1.0,
            min_still_s: 3.0,
            min_compass_span_s: 60.0,
        }
    }
}

/// The mean rate about gravity over still 1 s bins, when there are enough of them.
pub fn stationary(s: &Sensors, fused: &FusedParams, p: &BiasParams) -> Option<GyroBias> {
    let fs = working_rate(&s.t);
    let bin = fs.round().max(1.0) as usize;
    let mut rates = Vec::new();
    for seg in segments(&s.t, crate::sensors::MAX_GAP_S) {
        if seg.len() < 2 {
            continue;
        }
        let u = resample(s, seg, fs);
        let g = gyro::integrate(&u, fused);
        for (k, acc) in u.acc.chunks_exact(bin).enumerate() {
            let mags: Vec<f64> = acc.iter().map(|a| a.norm()).collect();
            let rate = &g.rate[k * bin..(k + 1) * bin];
            if sd(&mags) < p.still_acc_sd && sd(rate) < p.still_rate_sd {
                rates.push(mean(rate));
            }
        }
    }
    let still_s = rates.len() as f64;
    (still_s >= p.min_still_s).then(|| GyroBias {
        deg_per_s: mean(&rates),
        method: BiasMethod::Stationary,
        evidence_s: still_s,
    })
}

/// The drift of the gyro heading against the hard-iron-corrected compass, sample by sample
/// over each gap-free segment, pooled (each segment's gyro heading has its own zero, so each is
/// centred first). `fwd` is the forward axis.
pub fn against_compass(
    s: &Sensors,
    fwd: &Vector3<f64>,
    fused: &FusedParams,
    p: &BiasParams,
) -> Option<GyroBias> {
    let fs = working_rate(&s.t);
    let (mut sxx, mut sxy, mut span) = (0.0, 0.0, 0.0);
    for seg in segments(&s.t, crate::sensors::MAX_GAP_S) {
        if seg.len() < 2 {
            continue;
        }
        let u = resample(s, seg, fs);
        let mag = u.mag.as_ref()?;
        let g = gyro::integrate(&u, fused);
        let mean_up = g.up.iter().sum::<Vector3<f64>>() / g.up.len() as f64;
        let offset = fit_hard_iron(mag, &mean_up).offset;
        let (mut ts, mut d) = (Vec::new(), Vec::new());
        for (i, m) in mag.iter().enumerate() {
            let h = world_frame(&g.up[i], &(m - offset)).and_then(|r| heading_deg(&r, fwd));
            if let Some(h) = h {
                ts.push(g.t[i]);
                // Gyro minus compass: the gyro's drift, plus compass noise.
                d.push(wrap180(g.psi[i] - h));
            }
        }
        if ts.len() < 2 {
            continue;
        }
        let d = unwrap(&d);
        let tm = mean(&ts);
        let dm = mean(&d);
        sxx += ts.iter().map(|t| (t - tm).powi(2)).sum::<f64>();
        sxy += ts
            .iter()
            .zip(&d)
            .map(|(t, x)| (t - tm) * (x - dm))
            .sum::<f64>();
        span += ts[ts.len() - 1] - ts[0];
    }
    (span >= p.min_compass_span_s && sxx > 0.0).then(|| GyroBias {
        deg_per_s: sxy / sxx,
        method: BiasMethod::Compass,
        evidence_s: span,
    })
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn sd(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_still_phone_reads_its_bias_and_a_walking_one_does_not() {
        // Upright phone (up = +y) at 50 Hz: 10 s still with 0.02 rad/s of bias about +y, then
        // 10 s of walking (the accelerometer bouncing by 2 m/s² at 2 Hz).
        let n = 1000;
        let t: Vec<f64> = (0..n).map(|i| 1.7e9 + i as f64 / 50.0).collect();
        let acc: Vec<Vector3<f64>> = (0..n)
            .map(|i| {
                let bounce = if i < 500 {
                    0.0
                } else {
                    2.0 * (t[i] * 2.0 * std::f64::consts::TAU).sin()
                };
                Vector3::new(0.0, 9.81 + bounce, 0.0)
            })
            .collect();
        let gyr = vec![Vector3::new(0.0, 0.02, 0.0); n];
        let s = Sensors {
            t,
            acc,
            gyr,
            mag: None,
            ..Default::default()
        };
        let b = stationary(&s, &FusedParams::default(), &BiasParams::default()).unwrap();
        // Counter-clockwise about up: the heading turns left, −1.146°/s.
        assert!((b.deg_per_s + 0.02f64.to_degrees()).abs() < 1e-6, "{b:?}");
        assert!((8.0..=10.0).contains(&b.evidence_s), "{b:?}");
        let walking = Sensors {
            t: s.t[500..].to_vec(),
            acc: s.acc[500..].to_vec(),
            gyr: s.gyr[500..].to_vec(),
            mag: None,
            ..Default::default()
        };
        assert_eq!(
            stationary(&walking, &FusedParams::default(), &BiasParams::default()),
            None
        );
    }
}
