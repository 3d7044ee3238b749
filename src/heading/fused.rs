//! Gyroscope and compass fusion, offline and zero-phase.
//!
//! 1. Resample the segment to a uniform grid; low-pass the accelerometer for the up vector.
//! 2. Integrate the world-vertical rotation rate, −ω·up, for a gyro heading (`gyro.rs`):
//!    smooth, exact in the short term, and blind to magnetic disturbances, but drifting with
//!    gyro bias.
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
use crate::sensors::Uniform;
use nalgebra::Vector3;

/// What the fused estimator found, for the run summary.
#[derive(Debug, Clone, PartialEq)]
pub struct FusedReport {
    pub hard_iron: HardIron,
}

pub fn estimate(u: &Uniform, fwd: &Vector3<f64>, p: &FusedParams) -> (HeadingTrack, FusedReport) {
    let n = u.len();
    let super::gyro::Integrated {
        t,
        up,
        rate: rates,
        psi: psi_g,
    } = super::gyro::integrate(u, p);
    let no_mag = Vec::new();
    let mag = u.mag.as_ref().unwrap_or(&no_mag);
    let mean_up = up.iter().sum::<Vector3<f64>>() / n as f64;
    let hard_iron = fit_hard_iron(mag, &mean_up);

    // Turning samples: where the smoothed gyro rate about up exceeds TURN_RATE_DEG_S.
    let turning: Vec<bool> = Butterworth::lowpass(4, p.smooth_hz, u.fs)
        .filtfilt(&rates)
        .iter()
        .map(|r| r.abs() > TURN_RATE_DEG_S)
        .collect();

    // Compass minus gyro, unwrapped; samples without a compass heading are skipped.
    let mut ct = Vec::with_capacity(n);
    let mut cv = Vec::with_capacity(n);
    let mut cturn = Vec::with_capacity(n);
    for i in 0..mag.len() {
        let m = mag[i] - hard_iron.offset;
        if let Some(h) = world_frame(&up[i], &m).and_then(|r| heading_deg(&r, fwd)) {
            ct.push(t[i]);
            cv.push(wrap180(h - psi_g[i]));
            cturn.push(turning[i]);
        }
    }
    let correction = if cv.is_empty() {
        vec![0.0; n]
    } else {
        let cv = unwrap(&cv);
        let (bt, bv, bturn) = bin_medians(&ct, &cv, &cturn, 1.0);
        let (joined, offset) = join_across_turns(&bv, &bturn);
        let smooth = moving_average(&running_median(&joined, p.mag_median_s), p.mag_mean_s);
        t.iter()
            .map(|&ti| interp(&bt, &smooth, ti) + offset)
            .collect()
    };

    let fused: Vec<f64> = psi_g.iter().zip(&correction).map(|(g, c)| g + c).collect();
    let h_filter = Butterworth::lowpass(4, p.smooth_hz, u.fs);
    let psi = h_filter.filtfilt(&fused);
    (HeadingTrack { t, psi }, FusedReport { hard_iron })
}

/// Gyro heading rate, deg/s, above which the walker counts as turning.
const TURN_RATE_DEG_S: f64 = 10.0;

/// Removes the jumps that the compass-minus-gyro difference makes across turns.
///
/// Over a turn of a few seconds the gyro is exact to a fraction of a degree, so a jump in the
/// difference there is compass error: an uncalibrated hard-iron offset bends the compass by an
/// amount that depends on the heading. Left in, a long average would smear the jump into a
/// false turn rate of several degrees per second around every turn. Each straight stretch is
/// shifted to continue the one before (3-bin medians at each side of the turn), turn bins are
/// bridged linearly, and the median shift is returned, to keep the absolute heading where the
/// compass puts it on average.
fn join_across_turns(v: &[f64], turn: &[bool]) -> (Vec<f64>, f64) {
    let n = v.len();
    // Dilate turn bins by one on each side: the edges of a turn are still turning.
    let dil: Vec<bool> = (0..n)
        .map(|i| turn[i.saturating_sub(1)..(i + 2).min(n)].iter().any(|b| *b))
        .collect();
    let mut out = vec![f64::NAN; n];
    let mut shifts = Vec::new();
    let mut shift = 0.0;
    // The previous stretch, as (first, last) bin.
    let mut prev: Option<(usize, usize)> = None;
    let mut i = 0;
    while i < n {
        if dil[i] {
            i += 1;
            continue;
        }
        let mut j = i;
        while j < n && !dil[j] {
            j += 1;
        }
        // Stretch i..j continues where the previous one, already shifted, ended. The drift
        // during the turn itself is not followed: a fraction of a degree.
        if let Some((s0, e)) = prev {
            shift =
                median_of(&out[e.saturating_sub(2).max(s0)..=e]) - median_of(&v[i..(i + 3).min(j)]);
        }
        for (o, x) in out[i..j].iter_mut().zip(&v[i..j]) {
            *o = x + shift;
        }
        shifts.extend(std::iter::repeat_n(shift, j - i));
        prev = Some((i, j - 1));
        i = j;
    }
    if shifts.is_empty() {
        return (v.to_vec(), 0.0);
    }
    // Bridge the turns (and any leading or trailing turn) linearly.
    let known: Vec<usize> = (0..n).filter(|&k| !out[k].is_nan()).collect();
    let kt: Vec<f64> = known.iter().map(|&k| k as f64).collect();
    let kv: Vec<f64> = known.iter().map(|&k| out[k]).collect();
    for (k, o) in out.iter_mut().enumerate() {
        if o.is_nan() {
            *o = interp(&kt, &kv, k as f64);
        }
    }
    let offset = -median_in_place(&mut shifts);
    (out, offset)
}

fn median_of(v: &[f64]) -> f64 {
    median_in_place(&mut v.to_vec())
}

/// Medians of `v` in consecutive bins of `width` seconds, placed at each bin's mean time, and
/// whether any sample of the bin is flagged.
fn bin_medians(t: &[f64], v: &[f64], flag: &[bool], width: f64) -> (Vec<f64>, Vec<f64>, Vec<bool>) {
    let (mut bt, mut bv, mut bf) = (Vec::new(), Vec::new(), Vec::new());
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
        bf.push(flag[i..j].iter().any(|f| *f));
        i = j;
    }
    (bt, bv, bf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins() {
        let t = [0.0, 0.5, 1.0, 1.2, 2.5];
        let v = [1.0, 3.0, 5.0, 7.0, 9.0];
        let (bt, bv, bf) = bin_medians(&t, &v, &[false, false, true, false, false], 1.0);
        assert_eq!(bt, vec![0.25, 1.1, 2.5]);
        assert_eq!(bv, vec![2.0, 6.0, 9.0]);
        assert_eq!(bf, vec![false, true, false]);
    }

    #[test]
    fn jumps_across_turns_are_removed() {
        // A slow drift of 0.1 per bin, and a compass jump of 40 across the turn at bins 10-12.
        let v: Vec<f64> = (0..30)
            .map(|i| 0.1 * i as f64 + if i > 11 { 40.0 } else { 0.0 })
            .collect();
        let turn: Vec<bool> = (0..30).map(|i| (10..=11).contains(&i)).collect();
        let (out, offset) = join_across_turns(&v, &turn);
        // No jump is left; the drift is kept within stretches and lost only across the turn.
        for w in out.windows(2) {
            assert!((w[1] - w[0]).abs() < 0.2, "{out:?}");
        }
        assert!((out[29] - out[13] - 1.6).abs() < 1e-9);
        assert!((out[8] - out[0] - 0.8).abs() < 1e-9);
        // Most bins are after the jump, so the median shift keeps their absolute value.
        assert!((out[20] + offset - v[20]).abs() < 1e-9, "{offset}");
        // A one-bin stretch between two turns joins without reading the bridged bins.
        let turn: Vec<bool> = (0..30)
            .map(|i| (5..=6).contains(&i) || (10..=11).contains(&i))
            .collect();
        let (out, _) = join_across_turns(&v, &turn);
        assert!(out.iter().all(|x| x.is_finite()), "{out:?}");
    }
}
