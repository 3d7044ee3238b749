//! A synthetic street walk's GPS and Google Maps directions: the walker's track from the body
//! heading at 1 m/s, GPS fixes at 1 Hz with 5 m RMS of noise, and a directions.json whose
//! steps break at the walk's turns, each turn becoming the next step's maneuver.

use super::{body_heading, Rng, SynthParams, TurnEvent};
use crate::session::gps::Fix;
use crate::session::polyline::{encode, LatLon};
use serde_json::json;

/// Where synthetic street walks start: Pittsburgh, as in the paper's data.
pub const ORIGIN: LatLon = LatLon {
    lat: 40.4406,
    lon: -79.9959,
};
pub const SPEED_MPS: f64 = 1.0;
const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// A street walk's outdoor files and the truth about them.
#[derive(Debug, Clone)]
pub struct Street {
    pub gps: Vec<Fix>,
    pub directions_json: String,
    /// Seconds from the start at which step k+1 begins (the middle of turn k).
    pub boundaries: Vec<f64>,
    /// The Directions API maneuver that begins each step (`None` for the first).
    pub maneuvers: Vec<Option<&'static str>>,
}

/// Google's name for a turn of `angle` degrees (positive = right).
pub fn maneuver_for(angle: f64) -> &'static str {
    let right = angle > 0.0;
    match angle.abs() {
        a if a <= 50.0 => {
            if right {
                "turn-slight-right"
            } else {
                "turn-slight-left"
            }
        }
        a if a <= 120.0 => {
            if right {
                "turn-right"
            } else {
                "turn-left"
            }
        }
        a if a < 160.0 => {
            if right {
                "turn-sharp-right"
            } else {
                "turn-sharp-left"
            }
        }
        _ => {
            if right {
                "uturn-right"
            } else {
                "uturn-left"
            }
        }
    }
}

fn to_latlon(east: f64, north: f64) -> LatLon {
    let k = EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
    LatLon {
        lat: ORIGIN.lat + north / k,
        lon: ORIGIN.lon + east / (k * ORIGIN.lat.to_radians().cos()),
    }
}

/// The walker's position, metres east and north of ORIGIN, every 0.1 s from the start.
fn track(p: &SynthParams, turns: &[TurnEvent]) -> Vec<(f64, f64)> {
    let dt = 0.1;
    let n = (p.duration_s / dt).ceil() as usize + 1;
    let mut out = Vec::with_capacity(n);
    let (mut e, mut no) = (0.0, 0.0);
    for i in 0..n {
        out.push((e, no));
        let h = body_heading(turns, p.heading0_deg, (i as f64 + 0.5) * dt)
            .0
            .to_radians();
        e += SPEED_MPS * h.sin() * dt;
        no += SPEED_MPS * h.cos() * dt;
    }
    out
}

pub fn street(p: &SynthParams, turns: &[TurnEvent]) -> Street {
    let pos = track(p, turns);
    let at = |t: f64| pos[((t / 0.1).round() as usize).min(pos.len() - 1)];
    let mut boundaries: Vec<f64> = turns.iter().map(|e| e.t0 + e.dur / 2.0).collect();
    boundaries.retain(|b| *b < p.duration_s);
    let mut maneuvers: Vec<Option<&'static str>> = vec![None];
    maneuvers.extend(
        turns
            .iter()
            .take(boundaries.len())
            .map(|e| Some(maneuver_for(e.angle))),
    );

    let mut edges = vec![0.0];
    edges.extend(&boundaries);
    edges.push(p.duration_s);
    let steps: Vec<serde_json::Value> = edges
        .windows(2)
        .enumerate()
        .map(|(k, w)| {
            let (a, b) = (w[0], w[1]);
            let mut pts: Vec<LatLon> = Vec::new();
            let mut t = a;
            while t < b {
                let (e, n) = at(t);
                pts.push(to_latlon(e, n));
                t += 2.0;
            }
            let (e, n) = at(b);
            pts.push(to_latlon(e, n));
            let (s, f) = (pts[0], *pts.last().unwrap());
            let mut step = json!({
                "start_location": {"lat": s.lat, "lng": s.lon},
                "end_location": {"lat": f.lat, "lng": f.lon},
                "polyline": {"points": encode(&pts)},
                "distance": {"value": ((b - a) * SPEED_MPS).round(), "text": format!("{:.0} m", (b - a) * SPEED_MPS)},
                "duration": {"value": (b - a).round(), "text": format!("{:.0} s", b - a)},
                "html_instructions": format!("Step {}", k + 1),
                "travel_mode": "WALKING"
            });
            if let Some(m) = maneuvers[k] {
                step["maneuver"] = json!(m);
            }
            step
        })
        .collect();
    let directions = json!({
        "geocoded_waypoints": [],
        "routes": [{"summary": "synthetic street walk", "legs": [{"steps": steps}]}],
        "status": "OK"
    });

    // GPS: 1 Hz, independent noise of 5 m RMS (3.5 m per axis), from its own generator so
    // that the sensor rows do not depend on it.
    let mut rng = Rng::new(p.seed ^ 0x6770_735f_6e6f_6973);
    let mut gps = Vec::new();
    let mut t = 0.0;
    while t <= p.duration_s {
        let (e, n) = at(t);
        let s = 5.0 / std::f64::consts::SQRT_2;
        let q = to_latlon(e + s * rng.normal(), n + s * rng.normal());
        let acc = ((4.0 + 2.0 * rng.uniform()) * 100.0).round() / 100.0;
        gps.push(Fix {
            t: p.start_time + t,
            lat: q.lat,
            lon: q.lon,
            accuracy_m: acc,
        });
        t += 1.0;
    }
    let mut text = serde_json::to_string_pretty(&directions).expect("directions serialise");
    text.push('\n');
    Street {
        gps,
        directions_json: text,
        boundaries,
        maneuvers,
    }
}

/// Truth for frame time `rel` (seconds from the start): the step the walker is on, the upcoming
/// maneuver class, and the distance along the route to the nearest step boundary.
pub fn truth_at(s: &Street, rel: f64) -> (u32, &'static str, f64) {
    let k = s.boundaries.iter().filter(|b| **b <= rel).count();
    let next = s.maneuvers.get(k + 1).copied().flatten();
    let class = match next {
        Some(m) => crate::session::directions::classify(Some(m)).0.name(),
        None => "arrive",
    };
    let d = s
        .boundaries
        .iter()
        .map(|b| (b - rel).abs() * SPEED_MPS)
        .fold(f64::INFINITY, f64::min);
    (k as u32, class, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maneuvers_by_angle() {
        assert_eq!(maneuver_for(30.0), "turn-slight-right");
        assert_eq!(maneuver_for(-45.0), "turn-slight-left");
        assert_eq!(maneuver_for(90.0), "turn-right");
        assert_eq!(maneuver_for(-90.0), "turn-left");
        assert_eq!(maneuver_for(135.0), "turn-sharp-right");
        assert_eq!(maneuver_for(-180.0), "uturn-left");
    }

    #[test]
    fn directions_parse_and_follow_the_walk() {
        let p = SynthParams {
            outdoor: true,
            duration_s: 180.0,
            ..SynthParams::default()
        };
        let s = super::super::generate(&p);
        let st = street(&p, &s.turns);
        let route = crate::session::directions::parse_directions(
            std::path::Path::new("d.json"),
            &st.directions_json,
            0,
        )
        .unwrap();
        assert_eq!(route.steps.len(), st.boundaries.len() + 1);
        assert!(route.steps.len() >= 4, "{} steps", route.steps.len());
        assert_eq!(st.gps.len(), 181);
    }
}
