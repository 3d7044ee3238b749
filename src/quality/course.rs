//! Heading against the GPS course: outdoors, the course over ground of a walker going straight
//! is the walking direction, so a heading that labels turns correctly follows it up to a
//! constant offset (magnetic declination, the mounting angle, or the arbitrary zero of a gyro
//! heading). The offset is removed (circular mean) and reported; what is left is the RMS
//! disagreement, in degrees (issue 12, "Heading health").

use crate::angle::wrap180;
use crate::session::gps::Fix;
use geo::{Bearing, Distance, Haversine, Point};
use serde::Serialize;

/// How course windows are chosen. Defaults are documented in docs/quality.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CourseParams {
    /// A course is taken between fixes at least this far apart in time, s: with 5 m RMS of
    /// independent noise per fix at 1 m/s, 15 s of walking gives a course good to about 18°
    /// (phones' GPS errors are correlated over tens of seconds, so real courses do better).
    pub baseline_s: f64,
    /// Windows walked slower than this are left out, m/s: a near-still walker's course is noise.
    pub min_speed_mps: f64,
    /// Windows whose heading turns by more than this are left out, degrees.
    pub max_turn_deg: f64,
    /// Fewer windows than this give no figure.
    pub min_windows: usize,
}

impl Default for CourseParams {
    fn default() -> Self {
        CourseParams {
            baseline_s: 15.0,
            min_speed_mps: 0.8,
            max_turn_deg: 15.0,
            min_windows: 5,
        }
    }
}

/// The fit of heading to course.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct CourseFit {
    /// RMS of heading − course − offset (− drift · t) over the windows, degrees.
    pub rmse_deg: f64,
    /// Circular mean of heading − course, degrees, (−180, 180].
    pub offset_deg: f64,
    /// With a drifting (gyro-only) heading: the fitted drift of heading − course, deg/s, which
    /// is the gyro bias about gravity as the course sees it.
    pub drift_deg_per_s: Option<f64>,
    /// Straight windows walked faster than the minimum speed.
    pub windows: usize,
    /// From the first window's middle to the last's, s.
    pub span_s: f64,
}

/// One straight window walked fast enough: its middle, the mean heading over it and the GPS
/// course between its end fixes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CourseWindow {
    pub t: f64,
    pub heading_deg: f64,
    pub course_deg: f64,
}

/// The straight windows of `frames` (`(t, heading_deg)`, time order) along `fixes`: consecutive
/// pairs of fixes at least `baseline_s` apart, not overlapping, so that their errors are
/// independent.
pub fn windows(frames: &[(f64, f64)], fixes: &[Fix], p: &CourseParams) -> Vec<CourseWindow> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < fixes.len() {
        let Some(j) = (i + 1..fixes.len()).find(|&j| fixes[j].t - fixes[i].t >= p.baseline_s)
        else {
            break;
        };
        let (a, b) = (&fixes[i], &fixes[j]);
        let (pa, pb) = (Point::new(a.lon, a.lat), Point::new(b.lon, b.lat));
        let speed = Haversine.distance(pa, pb) / (b.t - a.t);
        if speed >= p.min_speed_mps {
            if let Some(h) = straight_heading(frames, a.t, b.t, p.max_turn_deg) {
                out.push(CourseWindow {
                    t: 0.5 * (a.t + b.t),
                    heading_deg: h,
                    course_deg: Haversine.bearing(pa, pb),
                });
            }
        }
        i = j;
    }
    out
}

/// Fits the frames' heading (`(t, heading_deg)` in time order, 2 fps) to the course of `fixes`
/// (cleaned, in time order). With `drift`, a linear drift is fitted besides the offset: a
/// gyro-only heading is not anchored, and its bias turns it slowly. `None` when fewer than
/// `min_windows` windows qualify.
pub fn fit(
    frames: &[(f64, f64)],
    fixes: &[Fix],
    p: &CourseParams,
    drift: bool,
) -> Option<CourseFit> {
    let w = windows(frames, fixes, p);
    let diffs: Vec<f64> = w
        .iter()
        .map(|w| wrap180(w.heading_deg - w.course_deg))
        .collect();
    let times: Vec<f64> = w.iter().map(|w| w.t).collect();
    if diffs.len() < p.min_windows.max(1) {
        return None;
    }
    let offset = circular_mean(&diffs);
    let n = diffs.len() as f64;
    if !drift {
        let ms = diffs
            .iter()
            .map(|d| wrap180(d - offset).powi(2))
            .sum::<f64>()
            / n;
        return Some(CourseFit {
            rmse_deg: ms.sqrt(),
            offset_deg: offset,
            drift_deg_per_s: None,
            windows: diffs.len(),
            span_s: times[times.len() - 1] - times[0],
        });
    }
    // Unwrap the differences in time order, then fit offset + drift by least squares.
    let mut un = vec![wrap180(diffs[0] - offset)];
    for w in diffs.windows(2) {
        let last = *un.last().unwrap_or(&0.0);
        un.push(last + wrap180(w[1] - w[0]));
    }
    let tm = times.iter().sum::<f64>() / n;
    let um = un.iter().sum::<f64>() / n;
    let sxx: f64 = times.iter().map(|t| (t - tm).powi(2)).sum();
    let sxy: f64 = times
        .iter()
        .zip(&un)
        .map(|(t, u)| (t - tm) * (u - um))
        .sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let ms = times
        .iter()
        .zip(&un)
        .map(|(t, u)| (u - um - slope * (t - tm)).powi(2))
        .sum::<f64>()
        / n;
    Some(CourseFit {
        rmse_deg: ms.sqrt(),
        offset_deg: wrap180(offset + um),
        drift_deg_per_s: Some(slope),
        windows: diffs.len(),
        span_s: times[times.len() - 1] - times[0],
    })
}

/// The mean heading over [a, b] when the frames cover it without a hole and it turns by at most
/// `max_turn_deg`.
fn straight_heading(frames: &[(f64, f64)], a: f64, b: f64, max_turn_deg: f64) -> Option<f64> {
    let lo = frames.partition_point(|f| f.0 < a - 0.5);
    let hi = frames.partition_point(|f| f.0 <= b + 0.5);
    let w = &frames[lo..hi];
    let covered = w.len() >= 2
        && w[0].0 <= a + 0.5
        && w[w.len() - 1].0 >= b - 0.5
        && w.windows(2).all(|x| x[1].0 - x[0].0 <= 1.01);
    if !covered {
        return None;
    }
    let mut un = vec![w[0].1];
    for x in w.windows(2) {
        let last = *un.last().unwrap_or(&0.0);
        un.push(last + wrap180(x[1].1 - x[0].1));
    }
    let (mn, mx) = un
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
    (mx - mn <= max_turn_deg).then(|| un.iter().sum::<f64>() / un.len() as f64)
}

/// Circular mean of angles in degrees, in (−180, 180].
pub fn circular_mean(v: &[f64]) -> f64 {
    let (s, c) = v.iter().fold((0.0, 0.0), |(s, c), d: &f64| {
        (s + d.to_radians().sin(), c + d.to_radians().cos())
    });
    wrap180(s.atan2(c).to_degrees())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A walk north at 1.3 m/s for 60 s, then east for 60 s, fixes at 1 Hz with `noise_m`
    /// (a fixed pseudo-random pattern), and frames whose heading is the true direction plus
    /// `offset`.
    fn walk(offset: f64, noise_m: f64) -> (Vec<(f64, f64)>, Vec<Fix>) {
        let m_per_deg = 111_320.0;
        let (mut x, mut y) = (0.0, 0.0);
        let mut fixes = Vec::new();
        let mut frames = Vec::new();
        for k in 0..=240 {
            let t = k as f64 * 0.5;
            let dir: f64 = if t < 60.0 { 0.0 } else { 90.0 };
            if k % 2 == 0 {
                let n = noise_m * (k as f64 * 1.7).sin();
                let e = noise_m * (k as f64 * 2.3).cos();
                fixes.push(Fix {
                    t,
                    lat: 40.0 + (y + n) / m_per_deg,
                    lon: -80.0 + (x + e) / (m_per_deg * 40f64.to_radians().cos()),
                    accuracy_m: 5.0,
                });
            }
            frames.push((t, (dir + offset).rem_euclid(360.0)));
            x += 1.3 * 0.5 * dir.to_radians().sin();
            y += 1.3 * 0.5 * dir.to_radians().cos();
        }
        (frames, fixes)
    }

    #[test]
    fn a_heading_that_follows_the_course_fits_up_to_its_offset() {
        let (frames, fixes) = walk(-25.0, 0.0);
        let f = fit(&frames, &fixes, &CourseParams::default(), false).unwrap();
        assert!((f.offset_deg + 25.0).abs() < 0.5, "{f:?}");
        assert!(f.rmse_deg < 0.5, "{f:?}");
        // Eight 15 s windows; the two that touch the corner (with half a frame's margin) turn,
        // so they are left out.
        assert_eq!(f.windows, 6, "{f:?}");
        let noisy = fit(
            &walk(10.0, 3.0).0,
            &walk(10.0, 3.0).1,
            &CourseParams::default(),
            false,
        )
        .unwrap();
        assert!(
            noisy.rmse_deg < 25.0 && (noisy.offset_deg - 10.0).abs() < 10.0,
            "{noisy:?}"
        );
    }

    #[test]
    fn a_heading_from_another_walk_does_not_fit() {
        // The heading says east, then north: the GPS walked north, then east.
        let (frames, _) = walk(0.0, 0.0);
        let swapped: Vec<(f64, f64)> = frames
            .iter()
            .map(|(t, h)| (*t, if *h < 45.0 { 90.0 } else { 0.0 }))
            .collect();
        let (_, fixes) = walk(0.0, 0.0);
        let f = fit(&swapped, &fixes, &CourseParams::default(), false).unwrap();
        assert!(f.rmse_deg > 40.0, "{f:?}");
        // Too short a walk gives no figure.
        assert!(fit(&frames[..30], &fixes[..15], &CourseParams::default(), false).is_none());
    }

    #[test]
    fn a_drifting_heading_fits_with_its_drift() {
        // 0.2°/s of gyro bias over 120 s: 24° of drift.
        let (frames, fixes) = walk(5.0, 0.0);
        let drifting: Vec<(f64, f64)> = frames
            .iter()
            .map(|(t, h)| (*t, (h + 0.2 * t).rem_euclid(360.0)))
            .collect();
        let f = fit(&drifting, &fixes, &CourseParams::default(), true).unwrap();
        assert!((f.drift_deg_per_s.unwrap() - 0.2).abs() < 0.01, "{f:?}");
        assert!(f.rmse_deg < 1.0, "{f:?}");
        let plain = fit(&drifting, &fixes, &CourseParams::default(), false).unwrap();
        assert!(plain.rmse_deg > 5.0, "{plain:?}");
    }
}
