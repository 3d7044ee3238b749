//! The phone's own fused orientation as a comparison heading (`--heading os`): orientation.csv
//! (read by `session::orientation`, written by `aigd import sensorlogger` from the app's Orientation.csv) holds a quaternion per
//! sample that rotates device coordinates into a world frame with z up (Android's rotation
//! vector; iOS's reference frame is also right-handed with z up). The heading is that of the
//! session's forward axis in the world frame, atan2(x, y), clockwise; its zero is the OS's
//! reference (magnetic north on Android, true north on iOS), which the turn labels, built on
//! heading changes, do not depend on.

use super::HeadingTrack;
use crate::angle::unwrap;
use crate::session::orientation::Sample;
use nalgebra::Vector3;

/// Heading of `forward` (device frame) over [t0, t1], degrees clockwise, unwrapped.
pub fn estimate(samples: &[Sample], t0: f64, t1: f64, forward: &Vector3<f64>) -> HeadingTrack {
    let mut t = Vec::new();
    let mut psi = Vec::new();
    for s in samples.iter().filter(|s| s.t >= t0 && s.t <= t1) {
        let w = s.q * forward;
        if w.x.hypot(w.y) < 0.2 {
            continue; // forward axis near vertical: no heading
        }
        t.push(s.t);
        psi.push(w.x.atan2(w.y).to_degrees());
    }
    HeadingTrack {
        t,
        psi: unwrap(&psi),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn heading_of_the_forward_axis_turns_clockwise() {
        // Device upright, camera (−z) ahead; a yaw of −90° about world z (clockwise seen from
        // above) turns the walker from north to east.
        let upright =
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        let fwd = Vector3::new(0.0, 0.0, -1.0);
        let samples: Vec<Sample> = (0..=90)
            .map(|k| Sample {
                t: k as f64,
                q: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -(k as f64).to_radians())
                    * upright,
            })
            .collect();
        let tr = estimate(&samples, 0.0, 90.0, &fwd);
        assert_eq!(tr.t.len(), 91);
        let d = tr.psi[90] - tr.psi[0];
        assert!((d - 90.0).abs() < 1e-9, "{d}");
    }
}
