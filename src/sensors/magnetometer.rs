//! Magnetometer health: whether a recording's field can anchor a heading to north.
//!
//! A phone's magnetometer is often off, badly calibrated, or disturbed. The labels need only
//! heading *changes*, which the gyroscope gives without it, so a bad field is a reason to fall
//! back to the gyro heading, never to refuse a recording. The field is judged by:
//!
//! - its strength: Earth's field is 25–65 µT everywhere, so a median |B| outside
//!   [`MagLimits::min_ut`]–[`MagLimits::max_ut`], both as recorded and after removing a fitted
//!   hard-iron offset, is a miscalibrated or mis-scaled sensor (the fit sees only the offset's
//!   horizontal part, so neither figure alone is the true strength of an uncalibrated sensor);
//! - the stability of its dip (the angle of the field below the horizontal): Earth's dip is fixed
//!   at a place, so a dip that wanders by tens of degrees over 1 s bins of straight walking is a
//!   field that does not come from Earth (or axes that do not match the accelerometer's);
//! - the sign of the dip, where the latitude is known: the field points down in the northern
//!   hemisphere and up in the southern one.
//!
//! See docs/labels.md ("Magnetometer health").

use super::world::fit_hard_iron;
use crate::session::Sensors;
use nalgebra::Vector3;
use serde::Serialize;
use std::fmt;

/// The verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MagStatus {
    /// Usable: the fused heading may use it.
    Ok,
    /// Present but not Earth's field as it should read; `reasons` says why.
    Unusable,
    /// The recording has no magnetometer.
    Absent,
}

impl fmt::Display for MagStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MagStatus::Ok => "ok",
            MagStatus::Unusable => "unusable",
            MagStatus::Absent => "absent",
        })
    }
}

/// Thresholds of the verdict. Defaults are documented in docs/labels.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagLimits {
    /// Lowest plausible median |B|, µT.
    pub min_ut: f64,
    /// Highest plausible median |B|, µT.
    pub max_ut: f64,
    /// Largest spread (90th minus 10th percentile) of the 1 s dip over straight walking, degrees.
    pub max_dip_spread_deg: f64,
    /// Rotation rate about the vertical, deg/s, below which a 1 s bin counts as straight.
    pub straight_rate_deg_s: f64,
    /// Straight bins needed before the dip spread is judged.
    pub min_straight_bins: usize,
    /// The hemisphere test needs |latitude| at least this, degrees (the dip is shallow near the
    /// magnetic equator)…
    pub min_abs_lat_deg: f64,
    /// …and a median vertical field at least this strong, µT.
    pub min_vertical_ut: f64,
}

impl Default for MagLimits {
    fn default() -> Self {
        MagLimits {
            min_ut: 25.0,
            max_ut: 70.0,
            max_dip_spread_deg: 30.0,
            straight_rate_deg_s: 10.0,
            min_straight_bins: 10,
            min_abs_lat_deg: 25.0,
            min_vertical_ut: 5.0,
        }
    }
}

/// The figures behind the verdict, for reports (ingest.json, `aigd qa`).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct MagHealth {
    pub status: MagStatus,
    /// Median |B| as recorded, µT.
    pub median_ut: Option<f64>,
    /// Median |B| after removing the fitted hard-iron offset, µT (equal to `median_ut` when no
    /// offset could be fitted).
    pub median_corrected_ut: Option<f64>,
    /// Whether a hard-iron offset was fitted and removed before judging.
    pub hard_iron_applied: bool,
    /// Median dip over the recording, degrees, positive when the field points down.
    pub dip_deg: Option<f64>,
    /// 90th minus 10th percentile of the 1 s dip over straight walking, degrees.
    pub dip_spread_deg: Option<f64>,
    /// 1 s bins of straight walking that the spread was measured over.
    pub straight_bins: usize,
    /// Why it is unusable; empty when ok or absent.
    pub reasons: Vec<String>,
}

impl MagHealth {
    pub fn usable(&self) -> bool {
        self.status == MagStatus::Ok
    }

    /// One line for summaries: "ok", "absent", or "unusable (reason; reason)".
    pub fn summary(&self) -> String {
        match self.status {
            MagStatus::Unusable => format!("unusable ({})", self.reasons.join("; ")),
            s => s.to_string(),
        }
    }
}

/// Judges the magnetometer of `s`. `latitude` (degrees, from GPS) enables the hemisphere test.
pub fn assess(s: &Sensors, latitude: Option<f64>, lim: &MagLimits) -> MagHealth {
    let Some(mag) = s.mag.as_ref().filter(|m| !m.is_empty()) else {
        return MagHealth {
            status: MagStatus::Absent,
            median_ut: None,
            median_corrected_ut: None,
            hard_iron_applied: false,
            dip_deg: None,
            dip_spread_deg: None,
            straight_bins: 0,
            reasons: Vec::new(),
        };
    };
    let mean_acc = s.acc.iter().sum::<Vector3<f64>>() / s.acc.len() as f64;
    let hi = fit_hard_iron(mag, &mean_acc);
    let median_ut = median(mag.iter().map(|m| m.norm()).collect());
    let median_corrected_ut = median(mag.iter().map(|m| (m - hi.offset).norm()).collect());
    let bins = bins_1s(s, mag, &hi.offset);
    let dips: Vec<f64> = bins.iter().filter_map(|b| b.dip_deg).collect();
    let dip_deg = (!dips.is_empty()).then(|| median(dips.clone()));
    let straight: Vec<f64> = bins
        .iter()
        .filter(|b| b.rate_deg_s.abs() < lim.straight_rate_deg_s)
        .filter_map(|b| b.dip_deg)
        .collect();
    let dip_spread_deg = (straight.len() >= lim.min_straight_bins)
        .then(|| percentile(&straight, 0.9) - percentile(&straight, 0.1));
    let vertical = median(bins.iter().filter_map(|b| b.down_ut).collect());

    let mut reasons = Vec::new();
    // The hard-iron fit sees only the offset's horizontal part (turns are about the vertical),
    // so the corrected magnitude still carries the vertical part: either figure in range will do.
    let in_range = |b: f64| (lim.min_ut..=lim.max_ut).contains(&b);
    if !in_range(median_corrected_ut) && !in_range(median_ut) {
        let hint = if median_corrected_ut < 2.0 {
            " (this looks like gauss or a normalised field: µT are expected)"
        } else if median_corrected_ut > 1000.0 {
            " (this looks like nT: µT are expected)"
        } else {
            ""
        };
        reasons.push(format!(
            "median |B| is {median_corrected_ut:.1} µT{}, outside the {:.0}–{:.0} µT of Earth's field{hint}",
            if hi.applied {
                format!(" after removing a hard-iron offset ({median_ut:.1} µT as recorded)")
            } else {
                String::new()
            },
            lim.min_ut,
            lim.max_ut
        ));
    }
    if let Some(sp) = dip_spread_deg.filter(|sp| *sp > lim.max_dip_spread_deg) {
        reasons.push(format!(
            "the dip wanders over {sp:.0}° (10th to 90th percentile over {} s of straight walking), more than {:.0}°",
            straight.len(),
            lim.max_dip_spread_deg
        ));
    }
    if let Some(lat) = latitude.filter(|l| l.abs() >= lim.min_abs_lat_deg) {
        if vertical.is_finite()
            && vertical.abs() >= lim.min_vertical_ut
            && (vertical > 0.0) != (lat > 0.0)
        {
            reasons.push(format!(
                "the field points {} ({:.1} µT vertical) at latitude {lat:.1}°, where Earth's points {}: the magnetometer's axes or calibration do not match the accelerometer's",
                if vertical > 0.0 { "down" } else { "up" },
                vertical.abs(),
                if lat > 0.0 { "down" } else { "up" },
            ));
        }
    }
    MagHealth {
        status: if reasons.is_empty() {
            MagStatus::Ok
        } else {
            MagStatus::Unusable
        },
        median_ut: Some(median_ut),
        median_corrected_ut: Some(median_corrected_ut),
        hard_iron_applied: hi.applied,
        dip_deg,
        dip_spread_deg,
        straight_bins: straight.len(),
        reasons,
    }
}

/// One second of the recording: the dip, the downward field and the rotation rate about the
/// vertical, from the bin's mean acceleration (gravity), field and rate.
struct Bin {
    dip_deg: Option<f64>,
    down_ut: Option<f64>,
    rate_deg_s: f64,
}

fn bins_1s(s: &Sensors, mag: &[Vector3<f64>], offset: &Vector3<f64>) -> Vec<Bin> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < s.t.len() {
        let k = (s.t[i] - s.t[0]).floor();
        let mut j = i;
        while j < s.t.len() && (s.t[j] - s.t[0]).floor() == k {
            j += 1;
        }
        let n = (j - i) as f64;
        let up = (s.acc[i..j].iter().sum::<Vector3<f64>>() / n).try_normalize(1e-6);
        let b = mag[i..j].iter().sum::<Vector3<f64>>() / n - offset;
        let w = s.gyr[i..j].iter().sum::<Vector3<f64>>() / n;
        out.push(match up {
            Some(up) => {
                let down = -b.dot(&up);
                Bin {
                    dip_deg: (b.norm() > 1e-6)
                        .then(|| (down / b.norm()).clamp(-1.0, 1.0).asin().to_degrees()),
                    down_ut: Some(down),
                    rate_deg_s: w.dot(&up).to_degrees(),
                }
            }
            None => Bin {
                dip_deg: None,
                down_ut: None,
                rate_deg_s: f64::INFINITY,
            },
        });
        i = j;
    }
    out
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    super::filter::median_in_place(&mut v)
}

/// The `q` quantile of `v` by linear interpolation between order statistics.
fn percentile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let x = q * (s.len() - 1) as f64;
    let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
    s[lo] + (s[hi] - s[lo]) * (x - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A phone upright (up = +y) walking straight north at `rate` Hz for `secs`, in a field of
    /// `strength` µT dipping `dip` degrees down, with the field's vertical part wobbling by
    /// `wobble` µT per bin (a disturbance that changes the dip).
    fn walk(strength: f64, dip: f64, wobble: f64, secs: usize) -> Sensors {
        let n = secs * 50;
        let (d, h) = (
            dip.to_radians().sin() * strength,
            dip.to_radians().cos() * strength,
        );
        let mut s = Sensors::default();
        for i in 0..n {
            s.t.push(1.7e9 + i as f64 / 50.0);
            s.acc.push(Vector3::new(0.0, 9.81, 0.0));
            s.gyr.push(Vector3::zeros());
            let w = if (i / 50) % 2 == 0 { wobble } else { -wobble };
            // North is -z (the back camera looks ahead), down is -y.
            s.mag
                .get_or_insert_with(Vec::new)
                .push(Vector3::new(0.0, -(d + w), -h));
        }
        s
    }

    #[test]
    fn earths_field_is_ok_and_a_weak_one_is_not() {
        let lim = MagLimits::default();
        let ok = assess(&walk(48.0, 65.0, 0.0, 30), Some(47.6), &lim);
        assert_eq!(ok.status, MagStatus::Ok, "{ok:?}");
        assert!((ok.dip_deg.unwrap() - 65.0).abs() < 1e-6, "{ok:?}");
        assert!(ok.dip_spread_deg.unwrap() < 1e-6);
        assert_eq!(ok.straight_bins, 30);
        // The miscalibrated Android phone of issue 11 read 13-21 µT.
        let weak = assess(&walk(15.0, 65.0, 0.0, 30), Some(47.6), &lim);
        assert_eq!(weak.status, MagStatus::Unusable);
        assert!(
            weak.reasons[0].starts_with("median |B| is 15.0 µT"),
            "{weak:?}"
        );
        let gauss = assess(&walk(0.48, 65.0, 0.0, 30), None, &lim);
        assert!(gauss.reasons[0].contains("gauss"), "{gauss:?}");
    }

    #[test]
    fn a_wandering_dip_and_a_wrong_hemisphere_are_unusable() {
        let lim = MagLimits::default();
        // ±20 µT on the vertical of a 48 µT field moves the dip by tens of degrees.
        let wander = assess(&walk(40.0, 50.0, 20.0, 30), None, &lim);
        assert_eq!(wander.status, MagStatus::Unusable, "{wander:?}");
        assert!(wander.reasons[0].contains("the dip wanders"), "{wander:?}");
        // Pointing down is right in Seattle and wrong in Sydney.
        assert!(assess(&walk(48.0, 60.0, 0.0, 30), Some(47.6), &lim).usable());
        let south = assess(&walk(48.0, 60.0, 0.0, 30), Some(-33.9), &lim);
        assert!(south.reasons[0].contains("points down"), "{south:?}");
        // Near the equator the sign is not judged.
        assert!(assess(&walk(48.0, 10.0, 0.0, 30), Some(-3.0), &lim).usable());
    }

    #[test]
    fn no_magnetometer_is_absent() {
        let mut s = walk(48.0, 60.0, 0.0, 5);
        s.mag = None;
        let h = assess(&s, None, &MagLimits::default());
        assert_eq!(h.status, MagStatus::Absent);
        assert_eq!(h.summary(), "absent");
    }
}
