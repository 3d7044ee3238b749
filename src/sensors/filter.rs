//! Zero-phase filters for offline sensor processing.
//!
//! The work is offline, so every filter runs forward and backward (`filtfilt`): no lag, and the
//! magnitude response is the square of the one-way filter's.

pub use crate::num::median_in_place;
use std::f64::consts::PI;

/// One second-order section in transposed direct form II, normalised so a0 = 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    pub b: [f64; 3],
    pub a: [f64; 2],
}

impl Biquad {
    /// Low-pass section from the bilinear transform with pre-warping (RBJ cookbook form).
    pub fn lowpass(cutoff_hz: f64, fs_hz: f64, q: f64) -> Biquad {
        let w0 = 2.0 * PI * cutoff_hz / fs_hz;
        let (sin, cos) = w0.sin_cos();
        let alpha = sin / (2.0 * q);
        let a0 = 1.0 + alpha;
        let b1 = (1.0 - cos) / a0;
        Biquad {
            b: [b1 / 2.0, b1, b1 / 2.0],
            a: [-2.0 * cos / a0, (1.0 - alpha) / a0],
        }
    }

    /// Runs the section over `x` in place, starting from the steady state of `x[0]`.
    fn run(&self, x: &mut [f64]) {
        let Some(&x0) = x.first() else { return };
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let gain = (b0 + b1 + b2) / (1.0 + a1 + a2);
        let y0 = gain * x0;
        let mut z2 = b2 * x0 - a2 * y0;
        let mut z1 = b1 * x0 - a1 * y0 + z2;
        for v in x.iter_mut() {
            let xin = *v;
            let y = b0 * xin + z1;
            z1 = b1 * xin - a1 * y + z2;
            z2 = b2 * xin - a2 * y;
            *v = y;
        }
    }
}

/// A Butterworth low-pass filter of even order as a cascade of biquads.
#[derive(Debug, Clone, PartialEq)]
pub struct Butterworth {
    sections: Vec<Biquad>,
    /// Samples of reflection padding at each end: ten cut-off periods, so the start-up
    /// transient has died out (below 1e-5 of a ramp's lag) before the data begins.
    pad: usize,
}

impl Butterworth {
    /// `order` must be even and at least 2. The cutoff is clamped below Nyquist.
    pub fn lowpass(order: usize, cutoff_hz: f64, fs_hz: f64) -> Butterworth {
        assert!(
            order >= 2 && order.is_multiple_of(2),
            "Butterworth order must be even"
        );
        let cutoff = cutoff_hz.min(0.45 * fs_hz);
        let n = order as f64;
        let sections = (0..order / 2)
            .map(|k| {
                // Pole pair k of the analogue prototype sets the section's Q.
                let theta = PI * (2.0 * k as f64 + 1.0) / (2.0 * n);
                let q = 1.0 / (2.0 * theta.sin());
                Biquad::lowpass(cutoff, fs_hz, q)
            })
            .collect();
        let pad = (10.0 * fs_hz / cutoff).ceil() as usize;
        Butterworth { sections, pad }
    }

    /// Zero-phase filtering: forward, then backward, with odd reflection at both ends so that the
    /// edges neither ring nor droop.
    pub fn filtfilt(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len();
        if n < 2 {
            return x.to_vec();
        }
        let pad = self.pad.min(n - 1);
        let mut buf = Vec::with_capacity(n + 2 * pad);
        let (first, last) = (x[0], x[n - 1]);
        buf.extend((1..=pad).rev().map(|i| 2.0 * first - x[i]));
        buf.extend_from_slice(x);
        buf.extend((1..=pad).map(|i| 2.0 * last - x[n - 1 - i]));
        for s in &self.sections {
            s.run(&mut buf);
        }
        buf.reverse();
        for s in &self.sections {
            s.run(&mut buf);
        }
        buf.reverse();
        buf[pad..pad + n].to_vec()
    }
}

/// Centred running median with a window of `2 * half + 1` samples, truncated at the ends.
pub fn running_median(x: &[f64], half: usize) -> Vec<f64> {
    let mut win: Vec<f64> = Vec::with_capacity(2 * half + 1);
    (0..x.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(x.len());
            win.clear();
            win.extend_from_slice(&x[lo..hi]);
            median_in_place(&mut win)
        })
        .collect()
}

/// Centred moving average with a window of `2 * half + 1` samples, truncated at the ends.
pub fn moving_average(x: &[f64], half: usize) -> Vec<f64> {
    let mut prefix = Vec::with_capacity(x.len() + 1);
    prefix.push(0.0);
    for v in x {
        prefix.push(prefix.last().unwrap() + v);
    }
    (0..x.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(x.len());
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

/// Linear interpolation of samples `(ts, ys)` (ts strictly increasing) at `t`, clamped at the ends.
pub fn interp(ts: &[f64], ys: &[f64], t: f64) -> f64 {
    debug_assert_eq!(ts.len(), ys.len());
    let n = ts.len();
    if t <= ts[0] {
        return ys[0];
    }
    if t >= ts[n - 1] {
        return ys[n - 1];
    }
    let j = ts.partition_point(|&v| v <= t);
    let (t0, t1) = (ts[j - 1], ts[j]);
    let f = (t - t0) / (t1 - t0);
    ys[j - 1] + f * (ys[j] - ys[j - 1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    fn sine(f: f64, fs: f64, secs: f64) -> Vec<f64> {
        (0..(fs * secs) as usize)
            .map(|i| (2.0 * PI * f * i as f64 / fs).sin())
            .collect()
    }

    fn rms_mid(x: &[f64]) -> f64 {
        let mid = &x[x.len() / 4..3 * x.len() / 4];
        (mid.iter().map(|v| v * v).sum::<f64>() / mid.len() as f64).sqrt()
    }

    #[test]
    fn biquad_golden_coefficients() {
        // Butterworth 2nd order, fc = 1 Hz, fs = 10 Hz: scipy.signal.butter(2, 0.2) gives
        // b = [0.06745527, 0.13491055, 0.06745527], a = [1, -1.1429805, 0.4128016].
        let s = Biquad::lowpass(1.0, 10.0, std::f64::consts::FRAC_1_SQRT_2);
        assert_abs_diff_eq!(s.b[0], 0.06745527, epsilon = 1e-7);
        assert_abs_diff_eq!(s.b[1], 0.13491055, epsilon = 1e-7);
        assert_abs_diff_eq!(s.a[0], -1.1429805, epsilon = 1e-7);
        assert_abs_diff_eq!(s.a[1], 0.4128016, epsilon = 1e-7);
    }

    #[test]
    fn filtfilt_magnitude_is_squared_butterworth() {
        let fs = 50.0;
        let f = Butterworth::lowpass(4, 0.5, fs);
        for (freq, want) in [(0.1, 1.0), (0.5, 0.5), (1.0, 1.0 / (1.0 + 2f64.powi(8)))] {
            let x = sine(freq, fs, 200.0);
            let got = rms_mid(&f.filtfilt(&x)) / rms_mid(&x);
            // Bilinear warping at these low ratios is tiny: 1% tolerance.
            assert_abs_diff_eq!(got, want, epsilon = 0.01 * want.max(0.01));
        }
    }

    #[test]
    fn filtfilt_has_no_lag_and_keeps_edges() {
        let fs = 50.0;
        let f = Butterworth::lowpass(4, 0.5, fs);
        // A ramp passes through a zero-phase low-pass unchanged, edges included.
        let x: Vec<f64> = (0..2000).map(|i| 3.0 + 0.1 * i as f64).collect();
        let y = f.filtfilt(&x);
        for (a, b) in x.iter().zip(&y) {
            assert_abs_diff_eq!(a, b, epsilon = 1e-3);
        }
    }

    #[test]
    fn running_median_rejects_short_spikes() {
        let mut x = vec![1.0; 21];
        x[10] = 100.0;
        x[11] = 100.0;
        assert!(running_median(&x, 3).iter().all(|&v| v == 1.0));
    }

    #[test]
    fn moving_average_golden() {
        assert_eq!(
            moving_average(&[1.0, 2.0, 3.0, 4.0], 1),
            vec![1.5, 2.0, 3.0, 3.5]
        );
    }

    #[test]
    fn interp_golden() {
        let ts = [0.0, 1.0, 3.0];
        let ys = [0.0, 10.0, 30.0];
        assert_abs_diff_eq!(interp(&ts, &ys, 2.0), 20.0);
        assert_abs_diff_eq!(interp(&ts, &ys, -1.0), 0.0);
        assert_abs_diff_eq!(interp(&ts, &ys, 1.0), 10.0);
        assert_abs_diff_eq!(interp(&ts, &ys, 9.0), 30.0);
    }
}
