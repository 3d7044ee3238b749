//! Sensor conditioning: segmentation at gaps, uniform resampling, zero-phase filters and the
//! world frame.

pub mod filter;
pub mod gait;
pub mod magnetometer;
pub mod world;

use crate::session::Sensors;
use nalgebra::Vector3;
use std::ops::Range;

/// Gaps longer than this split the recording into segments that are processed apart.
pub const MAX_GAP_S: f64 = 1.0;

/// Splits sample indices into runs with no gap longer than `max_gap_s`.
pub fn segments(t: &[f64], max_gap_s: f64) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    if t.is_empty() {
        return out;
    }
    let mut start = 0;
    for i in 1..t.len() {
        if t[i] - t[i - 1] > max_gap_s {
            out.push(start..i);
            start = i;
        }
    }
    out.push(start..t.len());
    out
}

/// One segment resampled onto a uniform grid `t0 + i / fs`.
#[derive(Debug, Clone)]
pub struct Uniform {
    pub t0: f64,
    pub fs: f64,
    pub acc: Vec<Vector3<f64>>,
    pub gyr: Vec<Vector3<f64>>,
    /// `None` when the recording has no magnetometer.
    pub mag: Option<Vec<Vector3<f64>>>,
}

impl Uniform {
    pub fn len(&self) -> usize {
        self.acc.len()
    }
    pub fn is_empty(&self) -> bool {
        self.acc.is_empty()
    }
    pub fn times(&self) -> Vec<f64> {
        (0..self.len())
            .map(|i| self.t0 + i as f64 / self.fs)
            .collect()
    }
}

/// The internal rate: the native median rate, kept within 50–200 Hz so that 5–10 Hz logs are
/// upsampled for smooth integration and 200 Hz logs are not thinned.
pub fn working_rate(t: &[f64]) -> f64 {
    let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if dts.is_empty() {
        return 50.0;
    }
    let native = 1.0 / filter::median_in_place(&mut dts);
    native.round().clamp(50.0, 200.0)
}

/// Linear interpolation of the samples in `range` onto a uniform grid at `fs`.
pub fn resample(s: &Sensors, range: Range<usize>, fs: f64) -> Uniform {
    let t = &s.t[range.clone()];
    let (acc, gyr) = (&s.acc[range.clone()], &s.gyr[range.clone()]);
    let mag = s.mag.as_ref().map(|m| &m[range]);
    let t0 = t[0];
    let n = ((t[t.len() - 1] - t0) * fs).floor() as usize + 1;
    let mut u = Uniform {
        t0,
        fs,
        acc: Vec::with_capacity(n),
        gyr: Vec::with_capacity(n),
        mag: mag.map(|_| Vec::with_capacity(n)),
    };
    let mut j = 0;
    for i in 0..n {
        let ti = t0 + i as f64 / fs;
        while j + 2 < t.len() && t[j + 1] <= ti {
            j += 1;
        }
        let f = if t.len() == 1 {
            0.0
        } else {
            ((ti - t[j]) / (t[j + 1] - t[j])).clamp(0.0, 1.0)
        };
        let lerp = |v: &[Vector3<f64>]| v[j] + (v[(j + 1).min(v.len() - 1)] - v[j]) * f;
        u.acc.push(lerp(acc));
        u.gyr.push(lerp(gyr));
        if let (Some(out), Some(m)) = (u.mag.as_mut(), mag) {
            out.push(lerp(m));
        }
    }
    u
}

/// Zero-phase low-pass of each component of a vector series.
pub fn lowpass3(v: &[Vector3<f64>], f: &filter::Butterworth) -> Vec<Vector3<f64>> {
    let comps: Vec<Vec<f64>> = (0..3)
        .map(|k| f.filtfilt(&v.iter().map(|x| x[k]).collect::<Vec<_>>()))
        .collect();
    (0..v.len())
        .map(|i| Vector3::new(comps[0][i], comps[1][i], comps[2][i]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_split_at_gaps() {
        let t = [0.0, 0.1, 0.2, 1.5, 1.6, 3.0];
        assert_eq!(segments(&t, 1.0), vec![0..3, 3..5, 5..6]);
        assert_eq!(segments(&t, 2.0), vec![0..6]);
    }

    #[test]
    fn resample_is_linear() {
        let s = Sensors {
            t: vec![10.0, 10.1, 10.3],
            acc: vec![
                Vector3::new(0.0, 0.0, 0.0),
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(3.0, 0.0, 0.0),
            ],
            gyr: vec![Vector3::zeros(); 3],
            mag: None,
            ..Default::default()
        };
        let u = resample(&s, 0..3, 20.0);
        let got: Vec<f64> = u.acc.iter().map(|a| a.x).collect();
        let want = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0];
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-9, "{got:?}");
        }
    }
}
