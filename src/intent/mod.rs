//! Outdoor intent (paper, "Intent-based Navigation"): Google Maps walking steps.
//!
//! In progress (issue 4), used by no command yet: directions.json into steps with decoded
//! paths and walking classes (`directions`, `polyline`), gps.csv cleaning and interpolation
//! (`gps`), step selection with forward-only hysteresis (`select`) and the intent vector. Still
//! to do: the columns in labels.parquet from `aigd label` and `aigd ingest`, synthetic outdoor
//! GPS and directions in `aigd synth`, docs/intent.md and the measured figures.

pub mod directions;
pub mod gps;
pub mod polyline;
pub mod select;

use directions::{upcoming, Step, WalkClass};
use polyline::LatLon;

/// Length of the intent vector: 9 one-hot maneuver classes, then step start lat/lng, step end
/// lat/lng and the current lat/lng.
pub const INTENT_LEN: usize = WalkClass::ALL.len() + 6;

/// The paper's Intent Feature for a walker on step `k` at `pos`: the one-hot upcoming maneuver
/// (in `WalkClass::ALL` order), the step's start and end, and the current position.
pub fn intent_vector(steps: &[Step], k: usize, pos: LatLon) -> Vec<f32> {
    let up = upcoming(steps, k);
    let mut v: Vec<f32> = WalkClass::ALL
        .iter()
        .map(|c| (*c == up) as u8 as f32)
        .collect();
    let s = &steps[k];
    v.extend(
        [
            s.start.lat,
            s.start.lon,
            s.end.lat,
            s.end.lon,
            pos.lat,
            pos.lon,
        ]
        .map(|x| x as f32),
    );
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intent_layout() {
        let p = |lat, lon| LatLon { lat, lon };
        let mk = |m: WalkClass, a: LatLon, b: LatLon| Step {
            start: a,
            end: b,
            path: vec![a, b],
            maneuver: None,
            begins_with: m,
            distance_m: 0.0,
            duration_s: 0.0,
            instructions: String::new(),
        };
        let steps = [
            mk(WalkClass::Straight, p(1.0, 2.0), p(3.0, 4.0)),
            mk(WalkClass::TurnLeft, p(3.0, 4.0), p(5.0, 6.0)),
        ];
        let v = intent_vector(&steps, 0, p(1.5, 2.5));
        assert_eq!(v.len(), INTENT_LEN);
        assert_eq!(&v[..9], &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(&v[9..], &[1.0, 2.0, 3.0, 4.0, 1.5, 2.5]);
        // On the last step the upcoming action is to arrive.
        assert_eq!(intent_vector(&steps, 1, p(4.0, 5.0))[8], 1.0);
    }
}
