//! The sign convention from the export itself (docs/import.md, "The attitude rule"): the OS's
//! attitude quaternion (Sensor Logger's Orientation.csv) rotates device coordinates into a world
//! frame with z up on both platforms, while iOS without "Standardise Units & Frames" writes
//! acceleration and gravity negated. So under the right convention the measured gravity points
//! along the attitude's up, and the gyroscope's turning about gravity has the sign of the
//! attitude's own turning; under the wrong one both are reversed. Pure: values in, figures out.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::Serialize;

/// A yaw rate above this (either estimate, deg/s, after smoothing) counts as turning.
pub const TURNING_DEG_S: f64 = 10.0;
/// The windows over which the two headings' changes are compared, s.
const WINDOW_S: f64 = 1.0;
/// The smoothing of both yaw rates and of gravity, s.
const SMOOTH_S: f64 = 0.5;
/// Gravity and the attitude's up agree within this angle, degrees.
const GRAVITY_DEG: f64 = 30.0;
/// A convention is decided when its heading agreement is at least this, and its gravity figure
/// too. The two conventions' figures sum to 1 by construction (the wrong one negates gravity,
/// and with it the gyro's turning about it), so the other's is then at most 0.2. Measured: the
/// right convention 0.93–0.96, the wrong one 0.04–0.07, another walk's attitude 0.4–0.6.
pub const AGREE_AT_LEAST: f64 = 0.8;
/// Turning needed to judge at all, s.
pub const TURNING_AT_LEAST_S: f64 = 5.0;

/// A figure under each candidate convention.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PerConvention {
    pub android: f64,
    pub ios: f64,
}

/// What the attitude says about the convention.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Evidence {
    /// Seconds in which the gyroscope or the attitude turns faster than [`TURNING_DEG_S`].
    pub turning_s: f64,
    /// How the gyroscope's turning about gravity goes with the attitude's, under each
    /// convention: (1 + r) / 2, r the correlation of their heading changes over the 1 s windows
    /// in which either turns more than 10°: 1 together, 0 opposite, about 0.5 unrelated.
    pub agreement: PerConvention,
    /// The share of samples whose gravity lies within 30° of the attitude's up.
    pub gravity: PerConvention,
}

impl Evidence {
    /// The convention that alone agrees, by the margins above: true for Android, false for iOS;
    /// None when neither or both do, or when the walk turns too little to tell.
    pub fn decides_android(&self) -> Option<bool> {
        if self.turning_s < TURNING_AT_LEAST_S {
            return None;
        }
        let (a, i) = (self.agreement, self.gravity);
        let android = a.android >= AGREE_AT_LEAST && i.android >= AGREE_AT_LEAST;
        let ios = a.ios >= AGREE_AT_LEAST && i.ios >= AGREE_AT_LEAST;
        match (android, ios) {
            (true, false) => Some(true),
            (false, true) => Some(false),
            _ => None,
        }
    }
}

/// The evidence from the motion streams on their common times `t` (Unix s, increasing):
/// acceleration with gravity as exported (`acc`), the gyroscope (`gyr`, rad/s) and the attitude
/// samples (`qt` times, `q` as qw, qx, qy, qz). None without enough overlap.
pub fn evidence(
    t: &[f64],
    acc: &[Vector3<f64>],
    gyr: &[Vector3<f64>],
    qt: &[f64],
    q: &[[f64; 4]],
) -> Option<Evidence> {
    let n = t.len().min(acc.len()).min(gyr.len());
    if n < 10 || qt.len() < 2 {
        return None;
    }
    let mut steps: Vec<f64> = (1..n).map(|k| t[k] - t[k - 1]).collect();
    let dt = crate::num::median_in_place(&mut steps);
    if dt.is_nan() || dt <= 0.0 {
        return None;
    }
    let half = ((SMOOTH_S / dt / 2.0).round() as usize).max(1);
    let att = attitude_at(&t[..n], qt, q);
    let up: Vec<Option<Vector3<f64>>> = att
        .iter()
        .map(|a| a.map(|a| a.inverse() * Vector3::z()))
        .collect();
    let streams = Streams {
        dt,
        window: ((WINDOW_S / dt).round() as usize).max(1),
        gravity: smooth_vectors(&acc[..n], half),
        gyr: &gyr[..n],
        att_rate: smooth(&attitude_rate(&t[..n], &att, &up), half),
        up,
        half,
    };
    let android = streams.figures(1.0)?;
    let ios = streams.figures(-1.0)?;
    Some(Evidence {
        turning_s: android.turning_windows as f64 * streams.window as f64 * dt,
        agreement: PerConvention {
            android: android.agreement,
            ios: ios.agreement,
        },
        gravity: PerConvention {
            android: android.gravity,
            ios: ios.gravity,
        },
    })
}

/// The attitude at each sample time (the latest at or before it, within 0.5 s), where there is
/// one.
fn attitude_at(t: &[f64], qt: &[f64], q: &[[f64; 4]]) -> Vec<Option<UnitQuaternion<f64>>> {
    t.iter()
        .map(|&ti| {
            let k = qt.partition_point(|&x| x <= ti);
            let j = k.checked_sub(1)?;
            (ti - qt[j] < 0.5).then(|| {
                let [w, x, y, z] = q[j];
                UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
            })
        })
        .collect()
}

/// The attitude's own yaw rate, deg/s: its body rate about its up (NaN where unknown).
fn attitude_rate(
    t: &[f64],
    att: &[Option<UnitQuaternion<f64>>],
    up: &[Option<Vector3<f64>>],
) -> Vec<f64> {
    let mut rate = vec![f64::NAN; t.len()];
    for k in 1..t.len() {
        if let (Some(a0), Some(a1), Some(u)) = (att[k - 1], att[k], up[k]) {
            let w = (a0.inverse() * a1).scaled_axis() / (t[k] - t[k - 1]);
            rate[k] = w.dot(&u).to_degrees();
        }
    }
    rate
}

/// The streams on one time base, for judging a convention.
struct Streams<'a> {
    dt: f64,
    /// Samples per comparison window, and of the smoothing's half-width.
    window: usize,
    half: usize,
    /// Acceleration averaged over 0.5 s, as exported.
    gravity: Vec<Vector3<f64>>,
    gyr: &'a [Vector3<f64>],
    /// The attitude's up in the device frame and its smoothed yaw rate.
    up: Vec<Option<Vector3<f64>>>,
    att_rate: Vec<f64>,
}

/// One convention's figures.
struct Figures {
    agreement: f64,
    gravity: f64,
    turning_windows: usize,
}

impl Streams<'_> {
    /// The figures with gravity as exported times `sign` (1 for Android's convention, −1 for
    /// iOS's without standardisation); None when no sample has both gravity and an attitude.
    fn figures(&self, sign: f64) -> Option<Figures> {
        let n = self.gyr.len();
        let (mut along, mut judged) = (0usize, 0usize);
        let mut rate = vec![f64::NAN; n];
        for (k, r) in rate.iter_mut().enumerate() {
            let g = self.gravity[k] * sign;
            if g.norm() < 1e-6 {
                continue;
            }
            *r = self.gyr[k].dot(&g.normalize()).to_degrees();
            if let Some(u) = self.up[k] {
                judged += 1;
                along += usize::from(g.angle(&u).to_degrees() < GRAVITY_DEG);
            }
        }
        if judged == 0 {
            return None;
        }
        let (agreement, turning_windows) = self.co_turning(&smooth(&rate, self.half));
        Some(Figures {
            agreement,
            gravity: along as f64 / judged as f64,
            turning_windows,
        })
    }

    /// How the gyro's turning `rate` goes with the attitude's over the windows in which either
    /// turns more than TURNING_DEG_S·WINDOW_S: (1 + r) / 2 for their correlation r (1 together,
    /// 0 opposite, about 0.5 unrelated), and the number of such windows.
    fn co_turning(&self, rate: &[f64]) -> (f64, usize) {
        let (mut cross, mut gg, mut aa, mut turns) = (0.0, 0.0, 0.0, 0usize);
        let limit = TURNING_DEG_S * WINDOW_S;
        for start in (0..rate.len()).step_by(self.window) {
            let end = (start + self.window).min(rate.len());
            let (mut dg, mut da, mut used) = (0.0, 0.0, 0usize);
            for (g, a) in rate[start..end].iter().zip(&self.att_rate[start..end]) {
                if !(g.is_nan() || a.is_nan()) {
                    dg += g * self.dt;
                    da += a * self.dt;
                    used += 1;
                }
            }
            if used * 2 >= end - start && (dg.abs() > limit || da.abs() > limit) {
                turns += 1;
                cross += dg * da;
                gg += dg * dg;
                aa += da * da;
            }
        }
        let r = cross / (gg * aa).sqrt().max(1e-9);
        ((1.0 + r) / 2.0, turns)
    }
}

/// Centred moving average over 2·half+1 samples, skipping NaN.
fn smooth(v: &[f64], half: usize) -> Vec<f64> {
    (0..v.len())
        .map(|k| {
            let w = &v[k.saturating_sub(half)..(k + half + 1).min(v.len())];
            let (s, c) = w
                .iter()
                .filter(|x| !x.is_nan())
                .fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
            if c == 0 {
                f64::NAN
            } else {
                s / c as f64
            }
        })
        .collect()
}

/// Centred moving average of vectors over 2·half+1 samples.
fn smooth_vectors(v: &[Vector3<f64>], half: usize) -> Vec<Vector3<f64>> {
    (0..v.len())
        .map(|k| {
            let w = &v[k.saturating_sub(half)..(k + half + 1).min(v.len())];
            w.iter().sum::<Vector3<f64>>() / w.len() as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A phone upright on the chest (screen forward, top up: device y is world up), walking and
    /// turning left then right; acceleration as Android writes it (+g along up).
    type Walk = (
        Vec<f64>,
        Vec<Vector3<f64>>,
        Vec<Vector3<f64>>,
        Vec<[f64; 4]>,
    );

    fn walk(n: usize, dt: f64) -> Walk {
        let upright =
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        let (mut t, mut acc, mut gyr, mut q) = (vec![], vec![], vec![], vec![]);
        let mut yaw = 0.0f64;
        for k in 0..n {
            let tk = k as f64 * dt;
            // Turning at 40°/s for 2 s every 5 s, alternating sides.
            let phase = (tk / 5.0) as usize;
            let rate = if tk % 5.0 < 2.0 {
                if phase.is_multiple_of(2) {
                    40f64
                } else {
                    -40f64
                }
            } else {
                0.0
            };
            yaw += rate.to_radians() * dt;
            let a = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * upright;
            let up = a.inverse() * Vector3::z();
            t.push(1.7e9 + tk);
            acc.push(up * 9.81 + Vector3::new(0.3 * (tk * 11.0).sin(), 0.0, 0.0));
            gyr.push(up * rate.to_radians());
            q.push([a.w, a.i, a.j, a.k]);
        }
        (t, acc, gyr, q)
    }

    #[test]
    fn android_signs_agree_and_negated_ones_do_not() {
        let (t, acc, gyr, q) = walk(600, 0.05);
        let e = evidence(&t, &acc, &gyr, &t, &q).unwrap();
        assert!(
            e.agreement.android > 0.95 && e.agreement.ios < 0.05,
            "{e:?}"
        );
        assert!(e.gravity.android > 0.95 && e.gravity.ios < 0.05, "{e:?}");
        assert!(e.turning_s > 10.0, "{e:?}");
        assert_eq!(e.decides_android(), Some(true));
        // The same walk as iOS writes it without standardisation: acceleration negated.
        let neg: Vec<Vector3<f64>> = acc.iter().map(|a| -a).collect();
        let e = evidence(&t, &neg, &gyr, &t, &q).unwrap();
        assert_eq!(e.decides_android(), Some(false), "{e:?}");
    }

    #[test]
    fn another_walks_attitude_decides_nothing() {
        let (t, acc, gyr, _) = walk(600, 0.05);
        // The attitude of a walk that turns at other times.
        let (_, _, _, q2) = walk(600 + 37, 0.05);
        let e = evidence(&t, &acc, &gyr, &t, &q2[37..]).unwrap();
        assert_eq!(e.decides_android(), None, "{e:?}");
    }

    #[test]
    fn too_little_turning_decides_nothing() {
        let e = Evidence {
            turning_s: 2.0,
            agreement: PerConvention {
                android: 1.0,
                ios: 0.0,
            },
            gravity: PerConvention {
                android: 1.0,
                ios: 0.0,
            },
        };
        assert_eq!(e.decides_android(), None);
    }
}
