//! The walk within a recording (docs/labels.md, "The walk and the handling"): steps at a gait
//! cadence with a plausible amplitude, from the first to the last. Before and after them the
//! phone is being handled (tapped to start, put on the lanyard, taken back to stop), and those
//! frames are not walking. Works at 10 Hz: the cadence band (1.2–2.5 Hz) is below the Nyquist
//! frequency of the fixtures' rate. Pure: samples in, a span out.

use nalgebra::Vector3;
use serde::Serialize;

/// What makes a window of samples walking.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitParams {
    /// The step cadence band, Hz (a slow, cautious walk to a brisk one).
    pub min_hz: f64,
    pub max_hz: f64,
    /// Window length and hop, s.
    pub window_s: f64,
    pub hop_s: f64,
    /// The acceleration magnitude's standard deviation (gravity removed) a step needs, m/s².
    pub min_std: f64,
    /// The normalised autocorrelation at the step period a window needs.
    pub min_corr: f64,
    /// Walking windows must run for this long to count, s: a jolt of handling is not a walk.
    pub min_run_s: f64,
}

impl Default for GaitParams {
    fn default() -> Self {
        GaitParams {
            min_hz: 1.2,
            max_hz: 2.5,
            window_s: 2.5,
            hop_s: 0.5,
            min_std: 0.25,
            min_corr: 0.4,
            min_run_s: 3.0,
        }
    }
}

/// The walking span of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WalkSpan {
    /// The first and the last step, Unix s: the centres of the first and the last walking
    /// window, or the recording's first (last) sample when the walk is under way there.
    pub first_step: f64,
    pub last_step: f64,
    /// Seconds of walking windows in between (stops inside the walk are not walking but are
    /// not trimmed).
    pub walking_s: f64,
    /// The median step cadence of the walking windows, Hz.
    pub cadence_hz: f64,
    /// The pedometer's first and last counted step, Unix s, where the export has one.
    pub pedometer: Option<[f64; 2]>,
}

/// The rate the magnitude is resampled to before the search, Hz.
const GRID_HZ: f64 = 20.0;

/// The walking span of the samples `t` (Unix s, increasing) with acceleration `acc` (with
/// gravity, m/s²) and, optionally, the pedometer's cumulative `steps`; None when no run of
/// walking windows is found.
pub fn walking_span(
    t: &[f64],
    acc: &[Vector3<f64>],
    steps: Option<&[f64]>,
    p: &GaitParams,
) -> Option<WalkSpan> {
    let n = t.len().min(acc.len());
    if n < 2 || t[n - 1] - t[0] < p.window_s {
        return None;
    }
    let (t0, t1) = (t[0], t[n - 1]);
    let m = (((t1 - t0) * GRID_HZ).floor() as usize) + 1;
    let grid: Vec<f64> = (0..m).map(|k| t0 + k as f64 / GRID_HZ).collect();
    let mag: Vec<f64> = acc[..n].iter().map(|a| a.norm()).collect();
    let on_grid: Vec<f64> = grid
        .iter()
        .map(|&x| super::filter::interp(&t[..n], &mag, x))
        .collect();
    // Gravity and slow changes out: the magnitude less its 2 s moving average.
    let d = detrend(&on_grid, (GRID_HZ * 1.0) as usize);
    let win = (p.window_s * GRID_HZ).round() as usize;
    let hop = ((p.hop_s * GRID_HZ).round() as usize).max(1);
    let lags = (
        (GRID_HZ / p.max_hz).floor() as usize,
        (GRID_HZ / p.min_hz).ceil() as usize,
    );
    let mut walking: Vec<(usize, f64)> = Vec::new(); // window start, cadence
    let mut k = 0;
    while k + win <= m {
        if let Some(hz) = step_cadence(&d[k..k + win], lags, p) {
            walking.push((k, hz));
        }
        k += hop;
    }
    // Runs of consecutive walking windows long enough to be a walk.
    let need = ((p.min_run_s - p.window_s).max(0.0) / p.hop_s).ceil() as usize + 1;
    let mut runs: Vec<(usize, usize)> = Vec::new(); // first and last window index
    let mut i = 0;
    while i < walking.len() {
        let mut j = i;
        while j + 1 < walking.len() && walking[j + 1].0 == walking[j].0 + hop {
            j += 1;
        }
        if j - i + 1 >= need {
            runs.push((i, j));
        }
        i = j + 1;
    }
    let (first, last) = (runs.first()?, runs.last()?);
    // A window passes once about half of it is walking: the walk starts near the first
    // walking window's centre and ends near the last one's.
    let centre = |i: usize| grid[(walking[i].0 + win / 2).min(m - 1)];
    // A walk already under way at the first sample (or still at the last) starts (ends) there.
    let first_step = if walking[first.0].0 == 0 {
        t0
    } else {
        centre(first.0)
    };
    let last_step = if walking[last.1].0 + win + hop > m {
        t1
    } else {
        centre(last.1)
    };
    let walking_s: f64 = runs
        .iter()
        .map(|&(a, b)| centre(b) - centre(a) + p.hop_s)
        .sum();
    let mut cadences: Vec<f64> = runs
        .iter()
        .flat_map(|&(a, b)| walking[a..=b].iter().map(|w| w.1))
        .collect();
    let cadence_hz = crate::num::median_in_place(&mut cadences);
    Some(WalkSpan {
        first_step,
        last_step,
        walking_s,
        cadence_hz,
        pedometer: steps.and_then(|s| pedometer_span(&t[..n], s)),
    })
}

/// `v` less its centred moving average over 2·half+1 samples.
fn detrend(v: &[f64], half: usize) -> Vec<f64> {
    let mut prefix = vec![0.0; v.len() + 1];
    for (k, x) in v.iter().enumerate() {
        prefix[k + 1] = prefix[k] + x;
    }
    (0..v.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(half), (k + half + 1).min(v.len()));
            v[k] - (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

/// The step cadence of a window (Hz) when it is walking: enough amplitude, and a normalised
/// autocorrelation peak within the cadence band's lags.
fn step_cadence(w: &[f64], lags: (usize, usize), p: &GaitParams) -> Option<f64> {
    let mean = w.iter().sum::<f64>() / w.len() as f64;
    let c: Vec<f64> = w.iter().map(|x| x - mean).collect();
    let var = c.iter().map(|x| x * x).sum::<f64>() / c.len() as f64;
    if var.sqrt() < p.min_std {
        return None;
    }
    let (lo, hi) = (lags.0.max(1), lags.1.min(c.len() / 2));
    let corr = |lag: usize| {
        let s: f64 = (0..c.len() - lag).map(|i| c[i] * c[i + lag]).sum();
        s / ((c.len() - lag) as f64 * var)
    };
    let (best, r) = (lo..=hi)
        .map(|lag| (lag, corr(lag)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    (r >= p.min_corr).then(|| GRID_HZ / best as f64)
}

/// The times of the pedometer's first and last counted step.
fn pedometer_span(t: &[f64], steps: &[f64]) -> Option<[f64; 2]> {
    let rises: Vec<f64> = (1..t.len().min(steps.len()))
        .filter(|&k| steps[k] > steps[k - 1])
        .map(|k| t[k])
        .collect();
    Some([*rises.first()?, *rises.last()?])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `secs` of samples at `hz`: standing, walking from `a` to `b` s (bounce `amp` at 1.6 Hz),
    /// with the phone turned by hand (slow tilts, no steps) before and after.
    fn recording(hz: f64, secs: f64, a: f64, b: f64, amp: f64) -> (Vec<f64>, Vec<Vector3<f64>>) {
        let n = (secs * hz) as usize;
        let t: Vec<f64> = (0..n).map(|k| 1.7e9 + k as f64 / hz).collect();
        let acc = (0..n)
            .map(|k| {
                let s = k as f64 / hz;
                if s >= a && s < b {
                    let step = 2.0 * std::f64::consts::PI * 1.6 * s;
                    Vector3::new(0.0, 9.81 + amp * step.sin(), 0.3 * step.cos())
                } else {
                    // Handling: gravity swings between axes as the phone is tilted.
                    let tilt = 0.8 * (0.4 * s).sin();
                    Vector3::new(9.81 * tilt.sin(), 9.81 * tilt.cos(), 0.2 * (1.3 * s).sin())
                }
            })
            .collect();
        (t, acc)
    }

    #[test]
    fn the_walk_is_found_between_the_handling_at_10_hz() {
        let (t, acc) = recording(10.0, 60.0, 6.0, 52.0, 1.5);
        let w = walking_span(&t, &acc, None, &GaitParams::default()).unwrap();
        let (a, b) = (w.first_step - t[0], w.last_step - t[0]);
        assert!((a - 6.0).abs() <= 1.0, "first step at {a}");
        assert!((b - 52.0).abs() <= 1.0, "last step at {b}");
        assert!((w.cadence_hz - 1.6).abs() < 0.2, "{w:?}");
    }

    #[test]
    fn a_stop_inside_the_walk_does_not_split_its_span() {
        let (t, mut acc) = recording(10.0, 60.0, 5.0, 55.0, 1.5);
        for (k, a) in acc.iter_mut().enumerate() {
            let s = k as f64 / 10.0;
            if (25.0..35.0).contains(&s) {
                *a = Vector3::new(0.0, 9.81, 0.0);
            }
        }
        let w = walking_span(&t, &acc, None, &GaitParams::default()).unwrap();
        assert!(
            w.first_step - t[0] < 6.0 && w.last_step - t[0] > 54.0,
            "{w:?}"
        );
        assert!(w.walking_s < 45.0, "{w:?}");
    }

    #[test]
    fn a_walk_under_way_at_both_ends_spans_the_recording() {
        let (t, acc) = recording(10.0, 30.0, 0.0, 30.0, 1.5);
        let w = walking_span(&t, &acc, None, &GaitParams::default()).unwrap();
        assert_eq!((w.first_step, w.last_step), (t[0], t[t.len() - 1]));
    }

    #[test]
    fn no_steps_no_walk() {
        let (t, acc) = recording(10.0, 60.0, 0.0, 0.0, 1.5);
        assert_eq!(walking_span(&t, &acc, None, &GaitParams::default()), None);
        let (t, acc) = recording(10.0, 60.0, 5.0, 55.0, 0.05);
        assert_eq!(walking_span(&t, &acc, None, &GaitParams::default()), None);
    }
}
