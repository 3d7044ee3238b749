//! Angle helpers in degrees: wrapping and unwrapping.

/// Wraps an angle into (−180, 180].
pub fn wrap180(deg: f64) -> f64 {
    let w = deg - 360.0 * ((deg - 180.0) / 360.0).ceil();
    // ceil() can land exactly on −180 through rounding; keep the half-open interval.
    if w <= -180.0 {
        w + 360.0
    } else {
        w
    }
}

/// Wraps an angle into [0, 360).
pub fn wrap360(deg: f64) -> f64 {
    let w = deg.rem_euclid(360.0);
    if w >= 360.0 {
        0.0
    } else {
        w
    }
}

/// Removes 360° jumps so that consecutive samples differ by at most 180°.
pub fn unwrap(deg: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(deg.len());
    let mut prev = match deg.first() {
        Some(&d) => d,
        None => return out,
    };
    out.push(prev);
    let mut acc = prev;
    for &d in &deg[1..] {
        acc += wrap180(d - prev);
        prev = d;
        out.push(acc);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use proptest::prelude::*;

    #[test]
    fn wrap180_golden() {
        let cases = [
            (0.0, 0.0),
            (180.0, 180.0),
            (-180.0, 180.0),
            (181.0, -179.0),
            (-181.0, 179.0),
            (540.0, 180.0),
            (359.0, -1.0),
            (-359.0, 1.0),
            (720.5, 0.5),
        ];
        for (x, want) in cases {
            assert_abs_diff_eq!(wrap180(x), want, epsilon = 1e-9);
        }
    }

    #[test]
    fn wrap360_golden() {
        assert_abs_diff_eq!(wrap360(-90.0), 270.0);
        assert_abs_diff_eq!(wrap360(360.0), 0.0);
        assert_abs_diff_eq!(wrap360(725.0), 5.0);
    }

    #[test]
    fn unwrap_crosses_north() {
        let u = unwrap(&[350.0, 355.0, 2.0, 10.0, -170.0]);
        assert_eq!(u, vec![350.0, 355.0, 362.0, 370.0, 550.0]);
    }

    proptest! {
        #[test]
        fn wrap180_range_and_congruence(x in -1.0e6f64..1.0e6) {
            let w = wrap180(x);
            prop_assert!(w > -180.0 && w <= 180.0, "{x} -> {w}");
            let k = (x - w) / 360.0;
            prop_assert!((k - k.round()).abs() < 1e-6, "{x} -> {w} not congruent");
        }

        #[test]
        fn wrap180_idempotent(x in -1.0e4f64..1.0e4) {
            prop_assert_eq!(wrap180(wrap180(x)), wrap180(x));
        }

        #[test]
        fn unwrap_then_wrap_is_identity(v in proptest::collection::vec(-180.0f64..180.0, 1..50)) {
            let u = unwrap(&v);
            for (a, b) in v.iter().zip(&u) {
                prop_assert!((wrap180(*b) - a).abs() < 1e-9 || (wrap180(*b) - a).abs() > 359.9);
            }
            for w in u.windows(2) {
                prop_assert!((w[1] - w[0]).abs() <= 180.0 + 1e-9);
            }
        }
    }
}
