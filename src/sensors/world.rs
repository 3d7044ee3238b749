//! The world frame (east, north, up) from gravity and the magnetic field, hard-iron
//! calibration, and detection of the forward axis.

use crate::session::Axis;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// The rotation that takes device coordinates to world coordinates (x east, y magnetic north,
/// z up), or `None` when the field is parallel to gravity.
///
/// up comes from gravity, east = m × up, north = up × east: the tilt-compensated compass.
pub fn world_frame(up_dev: &Vector3<f64>, mag_dev: &Vector3<f64>) -> Option<Rotation3<f64>> {
    let up = up_dev.try_normalize(1e-9)?;
    let east = mag_dev.cross(&up).try_normalize(1e-9)?;
    let north = up.cross(&east);
    let m = Matrix3::from_rows(&[east.transpose(), north.transpose(), up.transpose()]);
    Some(Rotation3::from_matrix_unchecked(m))
}

/// Heading, in degrees clockwise from magnetic north in [-180, 180], of device axis `fwd` once
/// rotated to the world and projected on the horizontal plane. `None` when the axis is within
/// about 6° of vertical, where the projection carries no heading.
pub fn heading_deg(r: &Rotation3<f64>, fwd: &Vector3<f64>) -> Option<f64> {
    let w = r * fwd;
    let h = (w.x * w.x + w.y * w.y).sqrt();
    if h < 0.1 * w.norm() {
        return None;
    }
    Some(w.x.atan2(w.y).to_degrees())
}

/// The detected forward axis: with gravity mostly along y or x (phone upright on a lanyard, in
/// portrait or landscape) the back camera looks ahead, so forward is −z; with gravity along z
/// (phone held flat, as when reading it) the top edge leads, so forward is +y.
///
/// Turn labels depend only on heading changes, which are the same for every horizontal axis,
/// so this choice only moves the absolute `heading_deg`.
pub fn detect_forward(mean_up_dev: &Vector3<f64>) -> Axis {
    if mean_up_dev.iamax() == 2 {
        Axis::new(1, true)
    } else {
        Axis::new(2, false)
    }
}

/// A hard-iron offset estimate in device coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct HardIron {
    pub offset: Vector3<f64>,
    /// How much of the circle of headings the data covers, in degrees (30° bins).
    pub coverage_deg: f64,
    /// Whether the fit was good enough to apply; `offset` is zero otherwise.
    pub applied: bool,
}

/// Fits the hard-iron offset from the circle that the field traces in the device's horizontal
/// plane as the walker turns (Kåsa least-squares circle fit). The vertical part of the offset
/// does not change heading (east = m × up ignores it), so it is not estimated.
///
/// The fit is applied only when the headings cover at least 180° and the circle fits well; a
/// straight walk cannot reveal the offset, and there the offset also does not move the heading.
pub fn fit_hard_iron(mag: &[Vector3<f64>], mean_up: &Vector3<f64>) -> HardIron {
    let none = |coverage_deg| HardIron {
        offset: Vector3::zeros(),
        coverage_deg,
        applied: false,
    };
    let Some(u) = mean_up.try_normalize(1e-9) else {
        return none(0.0);
    };
    let helper = if u.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = helper.cross(&u).normalize();
    let e2 = u.cross(&e1);
    let pts: Vec<(f64, f64)> = mag.iter().map(|m| (m.dot(&e1), m.dot(&e2))).collect();
    if pts.len() < 10 {
        return none(0.0);
    }
    // Solve [x y 1] [D E F]^T = -(x² + y²) in least squares via the normal equations.
    let mut ata = Matrix3::<f64>::zeros();
    let mut atb = Vector3::<f64>::zeros();
    for &(x, y) in &pts {
        let row = Vector3::new(x, y, 1.0);
        ata += row * row.transpose();
        atb += row * -(x * x + y * y);
    }
    let Some(sol) = ata.lu().solve(&atb) else {
        return none(0.0);
    };
    let (cx, cy) = (-sol.x / 2.0, -sol.y / 2.0);
    let r2 = cx * cx + cy * cy - sol.z;
    if r2.is_nan() || r2 <= 0.0 {
        return none(0.0);
    }
    let r = r2.sqrt();
    let mut bins = [false; 12];
    let mut sq = 0.0;
    for &(x, y) in &pts {
        let (dx, dy) = (x - cx, y - cy);
        let a = dy.atan2(dx).to_degrees().rem_euclid(360.0);
        bins[((a / 30.0) as usize).min(11)] = true;
        sq += ((dx * dx + dy * dy).sqrt() - r).powi(2);
    }
    let coverage_deg = 30.0 * bins.iter().filter(|b| **b).count() as f64;
    let rms = (sq / pts.len() as f64).sqrt();
    if coverage_deg < 180.0 || rms > 0.25 * r || !(3.0..=120.0).contains(&r) {
        return none(coverage_deg);
    }
    HardIron {
        offset: e1 * cx + e2 * cy,
        coverage_deg,
        applied: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    /// Earth field: 20 µT north, 40 µT down.
    fn field_world() -> Vector3<f64> {
        Vector3::new(0.0, 20.0, -40.0)
    }

    #[test]
    fn flat_phone_facing_north_east() {
        // Flat, screen up, top edge toward heading h: device y = (sin h, cos h, 0) in world.
        for h in [0.0f64, 45.0, 90.0, -135.0, 180.0] {
            let hr = h.to_radians();
            let dev_to_world = Matrix3::from_columns(&[
                Vector3::new(hr.cos(), -hr.sin(), 0.0),
                Vector3::new(hr.sin(), hr.cos(), 0.0),
                Vector3::new(0.0, 0.0, 1.0),
            ]);
            let world_to_dev = dev_to_world.transpose();
            let up = world_to_dev * Vector3::z() * 9.81;
            let mag = world_to_dev * field_world();
            let r = world_frame(&up, &mag).unwrap();
            let got = heading_deg(&r, &Vector3::y()).unwrap();
            assert_abs_diff_eq!(crate::angle::wrap180(got - h), 0.0, epsilon = 1e-9);
        }
    }

    #[test]
    fn upright_phone_camera_forward() {
        // Portrait on the chest facing east: device y = up, device -z = east, x = south.
        let world_to_dev = Matrix3::from_rows(&[
            Vector3::new(0.0, -1.0, 0.0).transpose(),
            Vector3::new(0.0, 0.0, 1.0).transpose(),
            Vector3::new(-1.0, 0.0, 0.0).transpose(),
        ]);
        let up = world_to_dev * Vector3::z() * 9.81;
        let mag = world_to_dev * field_world();
        assert_eq!(detect_forward(&up), Axis::new(2, false));
        let r = world_frame(&up, &mag).unwrap();
        assert_abs_diff_eq!(
            heading_deg(&r, &-Vector3::z()).unwrap(),
            90.0,
            epsilon = 1e-9
        );
        // The up axis itself carries no heading.
        assert!(heading_deg(&r, &Vector3::y()).is_none());
    }

    #[test]
    fn hard_iron_recovered_from_a_full_turn() {
        let offset = Vector3::new(12.0, -7.0, 0.0);
        let mag: Vec<_> = (0..360)
            .map(|d| {
                let a = (d as f64).to_radians();
                Vector3::new(20.0 * a.cos(), 20.0 * a.sin(), -40.0) + offset
            })
            .collect();
        let hi = fit_hard_iron(&mag, &Vector3::z());
        assert!(hi.applied);
        assert_abs_diff_eq!(hi.offset.x, 12.0, epsilon = 1e-6);
        assert_abs_diff_eq!(hi.offset.y, -7.0, epsilon = 1e-6);
        assert_abs_diff_eq!(hi.offset.z, 0.0, epsilon = 1e-6);
    }

    #[test]
    fn hard_iron_not_applied_on_a_straight_walk() {
        let mag: Vec<_> = (0..100)
            .map(|i| Vector3::new(20.0 + 0.01 * i as f64, 0.5, -40.0))
            .collect();
        assert!(!fit_hard_iron(&mag, &Vector3::z()).applied);
    }
}
