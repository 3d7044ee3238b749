//! Gyroscope and compass fusion, offline and zero-phase.
//!
//! 1. Resample the segment to a uniform grid; low-pass the accelerometer for the up vector.
//! 2. Integrate the world-vertical rotation rate, −ω·up, for a gyro heading: smooth, exact in
//!    the short term, and blind to magnetic disturbances, but drifting with gyro bias.
//! 3. The compass, with hard iron removed, gives the absolute heading. The difference compass −
//!    gyro is drift plus magnetic error; a 1 s-binned running median and a long moving average
//!    keep the drift and reject disturbances of a few seconds. Added back, it anchors the gyro.
//! 4. A zero-phase Butterworth low-pass removes gait sway before the 0.5 s differences are taken.

use super::{FusedParams, HeadingTrack};
use crate::angle::{unwrap, wrap180};
use crate::sensors::filter::{
    interp, median_in_place, moving_average, running_median, Butterworth,
};
use crate::sensors::world::{fit_hard_iron, heading_deg, world_frame, HardIron};
use crate::sensors::{lowpass3, Uniform};
use nalgebra::Vector3;

/// What the fused estimator found, for the run summary.
#[derive(Debug, Clone, PartialEq)]
pub struct FusedReport {
    pub hard_iron: HardIron,
}

pub fn estimate(u: &Uniform, fwd: &Vector3<f64>, p: &FusedParams) -> (HeadingTrack, FusedReport) {
    let n = u.len();
    let t = u.times();
    let g_filter = Butterworth::lowpass(4, p.gravity_hz, u.fs);
    let up: Vec<Vector3<f64>> = lowpass3(&u.acc, &g_filter)
        .into_iter()
        .map(|a| a.try_normalize(1e-9).unwrap_or_else(Vector3::z))
        .collect();
    let mean_up = up.iter().sum::<Vector3<f64>>() / n as f64;
    let hard_iron = fit_hard_iron(&u.mag, &mean_up);

    // Gyro heading: heading is clockwise, rotation about up is counter-clockwise.
    let mut psi_g = Vec::with_capacity(n);
    let mut acc = 0.0;
    let dt = 1.0 / u.fs;
    let rate = |i: usize| -u.gyr[i].dot(&up[i]).to_degrees();
    psi_g.push(0.0);
    for i in 1..n {
        acc += 0.5 * (rate(i - 1) + rate(i)) * dt;
        psi_g.push(acc);
    }

    // Compass minus gyro, unwrapped; samples without a compass heading are skipped.
    let mut ct = Vec::with_capacity(n);
    let mut cv = Vec::with_capacity(n);
    for i in 0..n {
        let m = u.mag[i] - hard_iron.offset;
        if let Some(h) = world_frame(&up[i], &m).and_then(|r| heading_deg(&r, fwd)) {
            ct.push(t[i]);
            cv.push(wrap180(h - psi_g[i]));
        }
    }
    let correction = if cv.is_empty() {
        vec![0.0; n]
    } else {
        let cv = unwrap(&cv);
        let (bt, bv) = bin_medians(&ct, &cv, 1.0);
        let smooth = moving_average(&running_median(&bv, p.mag_median_s), p.mag_mean_s);
        t.iter().map(|&ti| interp(&bt, &smooth, ti)).collect()
    };

    let fused: Vec<f64> = psi_g.iter().zip(&correction).map(|(g, c)| g + c).collect();
    let h_filter = Butterworth::lowpass(4, p.smooth_hz, u.fs);
    let psi = h_filter.filtfilt(&fused);
    (HeadingTrack { t, psi }, FusedReport { hard_iron })
}

/// Medians of `v` in consecutive bins of `width` seconds, placed at each bin's mean time.
fn bin_medians(t: &[f64], v: &[f64], width: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut bt, mut bv) = (Vec::new(), Vec::new());
    let t0 = t[0];
    let mut i = 0;
    let mut buf = Vec::new();
    while i < t.len() {
        let k = ((t[i] - t0) / width).floor();
        let mut j = i;
        while j < t.len() && ((t[j] - t0) / width).floor() == k {
            j += 1;
        }
        buf.clear();
        buf.extend_from_slice(&v[i..j]);
        bt.push(t[i..j].iter().sum::<f64>() / (j - i) as f64);
        bv.push(median_in_place(&mut buf));
        i = j;
    }
    (bt, bv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins() {
        let t = [0.0, 0.5, 1.0, 1.2, 2.5];
        let v = [1.0, 3.0, 5.0, 7.0, 9.0];
        let (bt, bv) = bin_medians(&t, &v, 1.0);
        assert_eq!(bt, vec![0.25, 1.1, 2.5]);
        assert_eq!(bv, vec![2.0, 6.0, 9.0]);
    }
}
