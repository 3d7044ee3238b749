//! Choosing the current Maps step for each frame from GPS: nearest step path, progress that
//! only moves forward, with hysteresis so GPS noise near a corner cannot flip the step.

use super::directions::Step;
use super::polyline::LatLon;

const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Metres east and north of an origin; equirectangular, exact enough over a walk.
#[derive(Debug, Clone, Copy)]
struct Local {
    lat0: f64,
    lon0: f64,
    cos0: f64,
}

impl Local {
    fn new(o: LatLon) -> Local {
        Local {
            lat0: o.lat,
            lon0: o.lon,
            cos0: o.lat.to_radians().cos(),
        }
    }
    fn xy(&self, p: LatLon) -> (f64, f64) {
        let k = EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
        ((p.lon - self.lon0) * self.cos0 * k, (p.lat - self.lat0) * k)
    }
}

/// One step's path in local metres, with the length along it to each vertex.
#[derive(Debug, Clone)]
struct StepPath {
    pts: Vec<(f64, f64)>,
    along: Vec<f64>,
}

impl StepPath {
    fn length(&self) -> f64 {
        *self.along.last().unwrap_or(&0.0)
    }
    /// Distance from `p` to the path, and the length along the path to the nearest point.
    fn project(&self, p: (f64, f64)) -> (f64, f64) {
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..self.pts.len().saturating_sub(1) {
            let (a, b) = (self.pts[i], self.pts[i + 1]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            let u = if len2 > 0.0 {
                (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = (a.0 + u * dx, a.1 + u * dy);
            let d = ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt();
            if d < best.0 {
                best = (d, self.along[i] + u * len2.sqrt());
            }
        }
        best
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelectParams {
    /// A later step must be nearer than the current one by this much to take over.
    pub hysteresis_m: f64,
    /// Steps ahead of the current one that are considered.
    pub lookahead: usize,
    /// A frame further than this from the current step gets no step.
    pub max_distance_m: f64,
}

impl Default for SelectParams {
    fn default() -> Self {
        SelectParams {
            hysteresis_m: 5.0,
            lookahead: 2,
            max_distance_m: 50.0,
        }
    }
}

/// The step of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Selected {
    pub step_index: u32,
    /// Along the step's path, from the nearest point to its end.
    pub dist_to_step_end_m: f64,
    /// From the position to the step's path.
    pub off_route_m: f64,
}

/// Chooses a step for each position in time order (`None` for frames without GPS). The step
/// never goes back; a frame further than `max_distance_m` from its step gets `None`.
pub fn select_steps(
    steps: &[Step],
    positions: &[Option<LatLon>],
    p: &SelectParams,
) -> Vec<Option<Selected>> {
    let Some(first) = steps.first() else {
        return vec![None; positions.len()];
    };
    let local = Local::new(first.start);
    let paths: Vec<StepPath> = steps
        .iter()
        .map(|s| {
            let pts: Vec<(f64, f64)> = s.path.iter().map(|q| local.xy(*q)).collect();
            let mut along = vec![0.0];
            for w in pts.windows(2) {
                along.push(
                    along.last().unwrap()
                        + ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt(),
                );
            }
            StepPath { pts, along }
        })
        .collect();
    let mut cur: Option<usize> = None;
    positions
        .iter()
        .map(|pos| {
            let xy = local.xy((*pos)?);
            let k = match cur {
                // The first fix: the nearest step of the whole route.
                None => (0..paths.len())
                    .min_by(|&a, &b| paths[a].project(xy).0.total_cmp(&paths[b].project(xy).0))?,
                Some(c) => {
                    let here = paths[c].project(xy).0;
                    let ahead = (c + 1..(c + 1 + p.lookahead).min(paths.len()))
                        .min_by(|&a, &b| paths[a].project(xy).0.total_cmp(&paths[b].project(xy).0));
                    match ahead {
                        Some(a) if paths[a].project(xy).0 + p.hysteresis_m < here => a,
                        _ => c,
                    }
                }
            };
            cur = Some(k);
            let (d, along) = paths[k].project(xy);
            (d <= p.max_distance_m).then(|| Selected {
                step_index: k as u32,
                dist_to_step_end_m: (paths[k].length() - along).max(0.0),
                off_route_m: d,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::intent::directions::WalkClass;
    use crate::synth::Rng;

    /// Metres east/north of (40, -80) to degrees.
    fn ll(east: f64, north: f64) -> LatLon {
        let k = EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
        LatLon {
            lat: 40.0 + north / k,
            lon: -80.0 + east / (k * 40f64.to_radians().cos()),
        }
    }

    fn step(a: (f64, f64), b: (f64, f64)) -> Step {
        Step {
            start: ll(a.0, a.1),
            end: ll(b.0, b.1),
            path: vec![ll(a.0, a.1), ll(b.0, b.1)],
            maneuver: None,
            begins_with: WalkClass::Straight,
            distance_m: 0.0,
            duration_s: 0.0,
            instructions: String::new(),
        }
    }

    #[test]
    fn an_l_shaped_route_with_noisy_gps() {
        // 100 m north, then 100 m east: a right turn at (0, 100).
        let steps = [
            step((0.0, 0.0), (0.0, 100.0)),
            step((0.0, 100.0), (100.0, 100.0)),
        ];
        let mut rng = Rng::new(5);
        let truth: Vec<(f64, f64, u32)> = (0..200)
            .map(|i| {
                let s = i as f64;
                if s < 100.0 {
                    (0.0, s, 0)
                } else {
                    (s - 100.0, 100.0, 1)
                }
            })
            .collect();
        let pos: Vec<Option<LatLon>> = truth
            .iter()
            .map(|&(e, n, _)| Some(ll(e + 5.0 * rng.normal(), n + 5.0 * rng.normal())))
            .collect();
        let sel = select_steps(&steps, &pos, &SelectParams::default());
        let got: Vec<u32> = sel.iter().map(|s| s.unwrap().step_index).collect();
        assert!(
            got.windows(2).all(|w| w[1] >= w[0]),
            "never backwards: {got:?}"
        );
        // Right on every frame more than 15 m from the corner.
        for (i, &(_, _, want)) in truth.iter().enumerate() {
            if (i as f64 - 100.0).abs() > 15.0 {
                assert_eq!(got[i], want, "frame {i}: {got:?}");
            }
        }
        // Remaining distance on the first step near its start is about 100 m.
        assert!((sel[0].unwrap().dist_to_step_end_m - 100.0).abs() < 20.0);
    }

    #[test]
    fn frames_without_gps_or_far_away_get_no_step() {
        let steps = [step((0.0, 0.0), (0.0, 100.0))];
        let pos = [None, Some(ll(0.0, 10.0)), Some(ll(500.0, 10.0))];
        let sel = select_steps(&steps, &pos, &SelectParams::default());
        assert!(sel[0].is_none());
        assert_eq!(sel[1].unwrap().step_index, 0);
        assert!(sel[2].is_none());
    }
}
