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
/// right convention 0.92–0.96, the wrong one 0.04–0.08, another walk's attitude 0.4–0.6.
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
    // The attitude at each sample time (the latest at or before it), where there is one.
    let att: Vec<Option<UnitQuaternion<f64>>> = t[..n]
        .iter()
        .map(|&ti| {
            let k = qt.partition_point(|&x| x <= ti);
            let j = k.checked_sub(1)?;
            (ti - qt[j] < 0.5).then(|| {
                let [w, x, y, z] = q[j];
                UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
            })
        })
        .collect();
    let gravity = smooth_vectors(&acc[..n], half);
    let up: Vec<Option<Vector3<f64>>> = att
        .iter()
        .map(|a| a.map(|a| a.inverse() * Vector3::z()))
        .collect();
    // The attitude's own yaw rate: its body rate about its up.
    let mut att_rate = vec![f64::NAN; n];
    for k in 1..n {
        if let (Some(a0), Some(a1), Some(u)) = (att[k - 1], att[k], up[k]) {
            let w = (a0.inverse() * a1).scaled_axis() / (t[k] - t[k - 1]);
            att_rate[k] = w.dot(&u).to_degrees();
        }
    }
    let att_rate = smooth(&att_rate, half);
    let window = ((WINDOW_S / dt).round() as usize).max(1);
    let mut figures = [(0.0, 0.0); 2];
    let mut turning_windows = 0usize;
    let mut gravity_n = 0usize;
    for (c, sign) in [(0usize, 1.0), (1, -1.0)] {
        let rate: Vec<f64> = (0..n)
            .map(|k| {
                let g = gravity[k] * sign;
                let norm = g.norm();
                if norm < 1e-6 {
                    f64::NAN
                } else {
                    gyr[k].dot(&(g / norm)).to_degrees()
                }
            })
            .collect();
        let (mut along, mut judged) = (0usize, 0usize);
        for k in 0..n {
            if let Some(u) = up[k] {
                let g = gravity[k] * sign;
                if g.norm() > 1e-6 {
                    judged += 1;
                    along += usize::from(g.angle(&u).to_degrees() < GRAVITY_DEG);
                }
            }
        }
        // Heading changes over windows: a window turns when either estimate turns more than
        // TURNING_DEG_S·WINDOW_S.
        let (mut cross, mut gg, mut aa, mut turns) = (0.0, 0.0, 0.0, 0usize);
        for w in (0..n).collect::<Vec<_>>().chunks(window) {
            let (mut dg, mut da, mut used) = (0.0, 0.0, 0usize);
            for &k in w {
                if !(rate[k].is_nan() || att_rate[k].is_nan()) {
                    dg += rate[k] * dt;
                    da += att_rate[k] * dt;
                    used += 1;
                }
            }
            if used * 2 < w.len() {
                continue;
            }
            let limit = TURNING_DEG_S * WINDOW_S;
            if dg.abs() > limit || da.abs() > limit {
                turns += 1;
                cross += dg * da;
                gg += dg * dg;
                aa += da * da;
            }
        }
        turning_windows = turns;
        gravity_n = judged;
        // The correlation of the two headings' changes over the turning windows, as a share:
        // 1 when they turn together, 0 when oppositely, about 0.5 when unrelated.
        let r = cross / (gg * aa).sqrt().max(1e-9);
        figures[c] = ((1.0 + r) / 2.0, along as f64 / judged.max(1) as f64);
    }
    if gravity_n == 0 {
        return None;
    }
    Some(Evidence {
        turning_s: turning_windows as f64 * window as f64 * dt,
        agreement: PerConvention {
            android: figures[0].0,
            ios: figures[1].0,
        },
        gravity: PerConvention {
            android: figures[0].1,
            ios: figures[1].1,
        },
    })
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
