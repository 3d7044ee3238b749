//! The video–sensor offset, measured from the data (issue 13). The gyroscope sees a walker's
//! turns as a yaw rate about gravity; the video sees them as the picture panning sideways
//! (`video::motion`). Their cross-correlation over lags of ± `max_lag_s` peaks where the
//! video's clock matches the sensors'.
//!
//! The image pan is converted to an angular rate with a nominal horizontal field of view; the
//! lag does not depend on it (correlation ignores scale), and the gain fitted at the peak,
//! times the nominal field of view, estimates the real one.
//!
//! `offset_s` is the correction to add to `video.start_time`: the picture at presentation time
//! p shows the camera at sensor time `start_time + offset_s + p`.

use crate::heading::{gyro, FusedParams};
use crate::sensors::{resample, segments, working_rate};
use crate::session::Sensors;
use crate::video::motion::MotionSample;
use serde::{Deserialize, Serialize};

/// Tuning of the estimate. Defaults are documented in docs/video.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyncParams {
    /// Lags searched, ± seconds.
    pub max_lag_s: f64,
    /// Nominal horizontal field of view of the upright picture, degrees (only the reported
    /// rates and gain depend on it).
    pub fov_deg: f64,
    /// A turn: the gyro's yaw rate, smoothed over 0.5 s, above this, deg/s…
    pub turn_rate_deg_s: f64,
    /// …for at least this long, s.
    pub turn_min_s: f64,
    /// Fewer turns inside the video than this give no estimate.
    pub min_turns: usize,
    /// A peak correlation below this gives no estimate: the picture does not follow the gyro.
    pub min_correlation: f64,
    /// A confidence below this gives no estimate: another lag fits nearly as well.
    pub min_confidence: f64,
    /// Pairs of decoded frames further apart than this are not used, s.
    pub max_pair_gap_s: f64,
}

impl Default for SyncParams {
    fn default() -> Self {
        SyncParams {
            max_lag_s: 2.0,
            fov_deg: 65.0,
            turn_rate_deg_s: 20.0,
            turn_min_s: 0.5,
            min_turns: 2,
            min_correlation: 0.3,
            min_confidence: 0.1,
            max_pair_gap_s: 0.2,
        }
    }
}

/// The estimate for one session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SyncEstimate {
    /// The correction to add to `video.start_time`, s; null when the data cannot carry one.
    pub offset_s: Option<f64>,
    /// 1 − (the best correlation at a lag at least 0.3 s from the peak) / (the peak's): 0 when
    /// another lag fits as well, 1 when nothing else fits.
    pub confidence: Option<f64>,
    /// The correlation of image and gyro rate at the peak.
    pub peak_correlation: Option<f64>,
    /// Turns of the gyro inside the video's span that carry the estimate.
    pub turns_used: usize,
    /// RMS of gyro rate − gain · image rate at the peak, deg/s.
    pub residual_deg_s: Option<f64>,
    /// The horizontal field of view that the fitted gain implies, degrees.
    pub fov_deg_estimate: Option<f64>,
    /// Image-motion samples used.
    pub samples: usize,
    /// Why `offset_s` is null; null when there is an estimate.
    pub reason: Option<String>,
}

/// The gyro's yaw rate about gravity over one gap-free segment, uniformly sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct RateTrack {
    pub t0: f64,
    pub fs: f64,
    /// deg/s, clockwise positive (a turn to the right is positive).
    pub rate: Vec<f64>,
}

impl RateTrack {
    fn at(&self, t: f64) -> Option<f64> {
        let x = (t - self.t0) * self.fs;
        if x < 0.0 || x > (self.rate.len() - 1) as f64 {
            return None;
        }
        let i = (x.floor() as usize).min(self.rate.len().saturating_sub(2));
        let f = x - i as f64;
        Some(self.rate[i] * (1.0 - f) + self.rate[(i + 1).min(self.rate.len() - 1)] * f)
    }
}

/// The yaw rate about gravity of each gap-free segment of `s`.
pub fn yaw_rates(s: &Sensors, p: &FusedParams) -> Vec<RateTrack> {
    let fs = working_rate(&s.t);
    segments(&s.t, crate::sensors::MAX_GAP_S)
        .into_iter()
        .filter(|seg| seg.len() >= 2)
        .map(|seg| {
            let u = resample(s, seg, fs);
            let g = gyro::integrate(&u, p);
            RateTrack {
                t0: u.t0,
                fs,
                rate: g.rate,
            }
        })
        .collect()
}

fn rate_at(tracks: &[RateTrack], t: f64) -> Option<f64> {
    tracks.iter().find_map(|tr| tr.at(t))
}

fn pearson(pairs: &[(f64, f64)]) -> Option<f64> {
    let n = pairs.len() as f64;
    if pairs.len() < 3 {
        return None;
    }
    let (mx, my) = pairs
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in pairs {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx).powi(2);
        syy += (y - my).powi(2);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// The estimate from the image motion `motion` (pts seconds) of a video that starts at
/// `start_time` (Unix s, as session.json says) and the gyro yaw rates `rates`.
pub fn estimate(
    motion: &[MotionSample],
    start_time: f64,
    rates: &[RateTrack],
    p: &SyncParams,
) -> SyncEstimate {
    // Image rate, deg/s clockwise: the picture moves left when the camera turns right.
    let image: Vec<(f64, f64)> = motion
        .iter()
        .filter(|m| m.t1 > m.t0 && m.t1 - m.t0 <= p.max_pair_gap_s)
        .map(|m| (0.5 * (m.t0 + m.t1), -m.shift * p.fov_deg / (m.t1 - m.t0)))
        .collect();
    let mut e = SyncEstimate {
        offset_s: None,
        confidence: None,
        peak_correlation: None,
        turns_used: 0,
        residual_deg_s: None,
        fov_deg_estimate: None,
        samples: image.len(),
        reason: None,
    };
    if image.len() < 30 {
        e.reason = Some(format!(
            "only {} pairs of decoded frames show a measurable pan: too few",
            image.len()
        ));
        return e;
    }
    let pairs_at = |lag: f64| -> Vec<(f64, f64)> {
        image
            .iter()
            .filter_map(|(t, r)| Some((*r, rate_at(rates, start_time + t + lag)?)))
            .collect()
    };
    let corr_at = |lag: f64| -> f64 {
        let pr = pairs_at(lag);
        // Lags that leave most of the video without gyro data do not count.
        if pr.len() * 2 < image.len() {
            return f64::NAN;
        }
        pearson(&pr).unwrap_or(f64::NAN)
    };
    let step = 1.0 / 120.0;
    let k = (p.max_lag_s / step).round() as i64;
    let lags: Vec<f64> = (-k..=k).map(|i| i as f64 * step).collect();
    let cs: Vec<f64> = lags.iter().map(|l| corr_at(*l)).collect();
    let Some((best, &peak)) = cs
        .iter()
        .enumerate()
        .filter(|(_, c)| c.is_finite())
        .max_by(|a, b| a.1.total_cmp(b.1))
    else {
        e.reason = Some("the video and the sensors do not overlap".into());
        return e;
    };
    // Sub-step refinement: a parabola through the peak and its neighbours.
    let mut lag = lags[best];
    if best > 0 && best + 1 < cs.len() && cs[best - 1].is_finite() && cs[best + 1].is_finite() {
        let (l, r) = (cs[best - 1], cs[best + 1]);
        let d = l - 2.0 * peak + r;
        if d < 0.0 {
            lag += 0.5 * (l - r) / d * step;
        }
    }
    // The best other local maximum at least 0.3 s away.
    let second = (1..cs.len().saturating_sub(1))
        .filter(|&i| (lags[i] - lags[best]).abs() >= 0.3)
        .filter(|&i| cs[i].is_finite() && cs[i] >= cs[i - 1] && cs[i] >= cs[i + 1])
        .map(|i| cs[i])
        .fold(f64::NEG_INFINITY, f64::max);
    let confidence = if second.is_finite() && peak > 0.0 {
        (1.0 - second.max(0.0) / peak).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let pr = pairs_at(lag);
    let (sxy, sxx) = pr
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x * y, b + x * x));
    let gain = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let residual =
        (pr.iter().map(|(x, y)| (y - gain * x).powi(2)).sum::<f64>() / pr.len() as f64).sqrt();
    let (first, last) = (image[0].0, image[image.len() - 1].0);
    e.turns_used = count_turns(rates, start_time + first + lag, start_time + last + lag, p);
    e.peak_correlation = Some(peak);
    e.confidence = Some(confidence);
    e.residual_deg_s = Some(residual);
    e.fov_deg_estimate = Some(gain * p.fov_deg);
    e.reason = if e.turns_used < p.min_turns {
        Some(format!(
            "{} turn(s) inside the video: fewer than the {} needed to carry an estimate",
            e.turns_used, p.min_turns
        ))
    } else if peak < p.min_correlation {
        Some(format!(
            "the picture's pan does not follow the gyro (peak correlation {peak:.2}, below {})",
            p.min_correlation
        ))
    } else if confidence < p.min_confidence {
        Some(format!(
            "ambiguous: a lag at least 0.3 s away fits nearly as well (confidence {confidence:.2})"
        ))
    } else {
        None
    };
    if e.reason.is_none() {
        e.offset_s = Some(lag);
    }
    e
}

/// Turns of the gyro between `a` and `b`: runs where the yaw rate, smoothed over 0.5 s, stays
/// above `turn_rate_deg_s` for `turn_min_s` or longer.
fn count_turns(rates: &[RateTrack], a: f64, b: f64, p: &SyncParams) -> usize {
    let mut n = 0;
    for tr in rates {
        let w = ((0.5 * tr.fs).round() as usize).max(1);
        let need = (p.turn_min_s * tr.fs).round() as usize;
        let mut run = 0usize;
        let mut sum: f64 = tr.rate.iter().take(w).sum();
        for i in 0..tr.rate.len().saturating_sub(w) {
            let t = tr.t0 + (i as f64 + w as f64 / 2.0) / tr.fs;
            let fast = (sum / w as f64).abs() > p.turn_rate_deg_s && t >= a && t <= b;
            if fast {
                run += 1;
                if run == need.max(1) {
                    n += 1;
                }
            } else {
                run = 0;
            }
            sum += tr.rate[i + w] - tr.rate[i];
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Yaw rate of a walk with turns at 5, 12 and 20 s (raised cosine, 60°/s peak) plus sway.
    fn rate(t: f64) -> f64 {
        let mut r = 8.0 * (t * std::f64::consts::PI).sin();
        for (t0, sign) in [(5.0, 1.0), (12.0, -1.0), (20.0, 1.0)] {
            let x = (t - t0) / 2.0;
            if (0.0..1.0).contains(&x) {
                r += sign * 30.0 * (1.0 - (std::f64::consts::TAU * x).cos());
            }
        }
        r
    }

    fn motion(true_start: f64, fov: f64) -> Vec<MotionSample> {
        // 30 fps frames; the pan of each pair is the rate at its true time.
        (0..25 * 30)
            .map(|i| {
                let (t0, t1) = (i as f64 / 30.0, (i + 1) as f64 / 30.0);
                let r = rate(true_start + 0.5 * (t0 + t1) - 1000.0);
                MotionSample {
                    t0,
                    t1,
                    shift: -r * (t1 - t0) / fov,
                    correlation: 1.0,
                }
            })
            .collect()
    }

    fn gyro() -> Vec<RateTrack> {
        let fs = 50.0;
        vec![RateTrack {
            t0: 1000.0 - 3.0,
            fs,
            rate: (0..(31.0 * fs) as usize)
                .map(|i| rate(i as f64 / fs - 3.0))
                .collect(),
        }]
    }

    #[test]
    fn the_offset_is_found_and_does_not_depend_on_the_field_of_view() {
        for err in [-1.5, -0.4, 0.0, 0.25, 1.2] {
            // session.json says the video starts at 1000 + err; it really starts at 1000.
            for fov in [40.0, 90.0] {
                let e = estimate(
                    &motion(1000.0, fov),
                    1000.0 + err,
                    &gyro(),
                    &SyncParams::default(),
                );
                let got = e.offset_s.unwrap_or_else(|| panic!("{e:?}"));
                assert!((got + err).abs() < 0.005, "err {err}: {e:?}");
                assert_eq!(e.turns_used, 3, "{e:?}");
                assert!((e.fov_deg_estimate.unwrap() - fov).abs() < 1.0, "{e:?}");
            }
        }
    }

    #[test]
    fn a_straight_walk_gets_no_estimate() {
        let straight: Vec<MotionSample> = (0..300)
            .map(|i| MotionSample {
                t0: i as f64 / 30.0,
                t1: (i + 1) as f64 / 30.0,
                shift: -8.0 * ((i as f64 / 30.0) * std::f64::consts::PI).sin() / 30.0 / 65.0,
                correlation: 1.0,
            })
            .collect();
        let tr = vec![RateTrack {
            t0: 1000.0,
            fs: 50.0,
            rate: (0..600)
                .map(|i| 8.0 * ((i as f64 / 50.0) * std::f64::consts::PI).sin())
                .collect(),
        }];
        let e = estimate(&straight, 1000.0, &tr, &SyncParams::default());
        assert_eq!(e.offset_s, None);
        assert!(e.reason.as_deref().unwrap().contains("0 turn(s)"), "{e:?}");
    }
}
