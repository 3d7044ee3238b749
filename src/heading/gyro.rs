//! The gyro heading (`--heading gyro`, and `auto` without a usable magnetometer): the fused
//! estimator without its magnetic correction. The rotation rate about the low-passed gravity
//! direction is integrated and low-passed below gait sway, exactly as the fused estimator does
//! before the compass anchors it.
//!
//! Its zero is not north: the labeller sets it to the heading at the first frame time of each
//! gap-free segment, so `heading_deg` is relative; turn labels use only heading changes over 0.5 s, over which the
//! drift from an uncorrected gyro bias is a fraction of a degree (0.3° at 0.01 rad/s).

use super::{FusedParams, HeadingTrack};
use crate::sensors::filter::Butterworth;
use crate::sensors::{lowpass3, Uniform};
use nalgebra::Vector3;

/// The integrated gyro heading of one uniform segment, before smoothing, with what the fused
/// estimator reuses.
#[derive(Debug, Clone)]
pub struct Integrated {
    pub t: Vec<f64>,
    /// Unit up vector per sample, from the low-passed accelerometer.
    pub up: Vec<Vector3<f64>>,
    /// Heading rate, deg/s, clockwise (−ω·up).
    pub rate: Vec<f64>,
    /// Integrated heading, degrees, 0 at the first sample.
    pub psi: Vec<f64>,
}

/// Integrates the heading rate about gravity by the trapezoid rule.
pub fn integrate(u: &Uniform, p: &FusedParams) -> Integrated {
    let n = u.len();
    let g_filter = Butterworth::lowpass(4, p.gravity_hz, u.fs);
    let up: Vec<Vector3<f64>> = lowpass3(&u.acc, &g_filter)
        .into_iter()
        .map(|a| a.try_normalize(1e-9).unwrap_or_else(Vector3::z))
        .collect();
    // Heading is clockwise, rotation about up is counter-clockwise.
    let rate: Vec<f64> = (0..n).map(|i| -u.gyr[i].dot(&up[i]).to_degrees()).collect();
    let dt = 1.0 / u.fs;
    let mut psi = Vec::with_capacity(n);
    let mut acc = 0.0;
    if n > 0 {
        psi.push(0.0);
    }
    for i in 1..n {
        acc += 0.5 * (rate[i - 1] + rate[i]) * dt;
        psi.push(acc);
    }
    Integrated {
        t: u.times(),
        up,
        rate,
        psi,
    }
}

/// The gyro heading of one segment: integrated, then low-passed like the fused heading.
pub fn estimate(u: &Uniform, p: &FusedParams) -> HeadingTrack {
    let g = integrate(u, p);
    let psi = Butterworth::lowpass(4, p.smooth_hz, u.fs).filtfilt(&g.psi);
    HeadingTrack { t: g.t, psi }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steady_turn_about_gravity_integrates_to_its_angle() {
        // Upright phone (up = +y), turning right (clockwise) at 30°/s for 3 s at 100 Hz: the
        // gyro reads -30°/s about +y.
        let n = 301;
        let u = Uniform {
            t0: 1.7e9,
            fs: 100.0,
            acc: vec![Vector3::new(0.0, 9.81, 0.0); n],
            gyr: vec![Vector3::new(0.0, -30f64.to_radians(), 0.0); n],
            mag: None,
        };
        let g = integrate(&u, &FusedParams::default());
        assert!((g.psi[300] - 90.0).abs() < 1e-9, "{}", g.psi[300]);
        assert!((g.rate[0] - 30.0).abs() < 1e-9);
        let tr = estimate(&u, &FusedParams::default());
        // The low-pass keeps a ramp's middle.
        assert!(
            (tr.at(1.7e9 + 1.5) - 45.0).abs() < 0.5,
            "{}",
            tr.at(1.7e9 + 1.5)
        );
    }
}
