//! Routes with known truth for tests/intent.rs: legs of steps laid out in metres, written as a
//! Directions API or a Routes API response, walked along their polyline with noisy GPS.

use aigd::session::gps::Fix;
use aigd::session::polyline::{encode, LatLon};
use aigd::synth::Rng;
use serde_json::{json, Value};

const ORIGIN: LatLon = LatLon {
    lat: 40.4406,
    lon: -79.9959,
};
const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Metres east and north of ORIGIN in degrees.
pub fn to_latlon((east, north): (f64, f64)) -> LatLon {
    let k = EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
    LatLon {
        lat: ORIGIN.lat + north / k,
        lon: ORIGIN.lon + east / (k * ORIGIN.lat.to_radians().cos()),
    }
}

/// One step: the points it passes after its start (none: a zero-length step), the maneuver
/// that begins it in each API's spelling, and the upcoming class a walker on it should get.
pub struct StepSpec {
    pub to: Vec<(f64, f64)>,
    pub legacy: Option<&'static str>,
    pub v2: Option<&'static str>,
    pub then: &'static str,
}

pub fn st(
    to: &[(f64, f64)],
    legacy: Option<&'static str>,
    v2: Option<&'static str>,
    then: &'static str,
) -> StepSpec {
    StepSpec {
        to: to.to_vec(),
        legacy,
        v2,
        then,
    }
}

/// A route from (0, 0): legs of steps, each step starting where the one before ended.
pub struct RouteSpec {
    pub name: &'static str,
    pub legs: Vec<Vec<StepSpec>>,
}

/// A step laid out: its polyline in metres (with vertices every 25 m or less, as Google's
/// polylines have) and where it begins and ends along the route.
pub struct Laid {
    pub pts: Vec<(f64, f64)>,
    pub s0: f64,
    pub s1: f64,
    pub then: &'static str,
    pub legacy: Option<&'static str>,
    pub v2: Option<&'static str>,
    pub leg: usize,
}

pub fn lay(r: &RouteSpec) -> Vec<Laid> {
    let mut out: Vec<Laid> = Vec::new();
    let (mut here, mut s) = ((0.0, 0.0), 0.0);
    for (leg, steps) in r.legs.iter().enumerate() {
        for spec in steps {
            let mut pts = vec![here];
            for &p in &spec.to {
                let d = dist(here, p);
                let n = (d / 25.0).ceil().max(1.0) as usize;
                for i in 1..=n {
                    let f = i as f64 / n as f64;
                    pts.push((here.0 + f * (p.0 - here.0), here.1 + f * (p.1 - here.1)));
                }
                here = p;
            }
            let len: f64 = pts.windows(2).map(|w| dist(w[0], w[1])).sum();
            out.push(Laid {
                pts,
                s0: s,
                s1: s + len,
                then: spec.then,
                legacy: spec.legacy,
                v2: spec.v2,
                leg,
            });
            s += len;
        }
    }
    out
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt()
}

/// The point `s` metres along the route (clamped to its ends).
pub fn point_at(laid: &[Laid], s: f64) -> (f64, f64) {
    for l in laid {
        if s <= l.s1 {
            let mut at = l.s0;
            for w in l.pts.windows(2) {
                let d = dist(w[0], w[1]);
                if s <= at + d && d > 0.0 {
                    let f = ((s - at) / d).max(0.0);
                    return (
                        w[0].0 + f * (w[1].0 - w[0].0),
                        w[0].1 + f * (w[1].1 - w[0].1),
                    );
                }
                at += d;
            }
        }
    }
    *laid.last().unwrap().pts.last().unwrap()
}

/// The step a walker `s` metres along is on (zero-length steps are passed, one at the very end
/// is reached there), and the distance to the nearest step boundary.
pub fn truth(laid: &[Laid], s: f64) -> (u32, &'static str, f64) {
    let k = laid.iter().rposition(|l| l.s0 <= s).unwrap_or(0);
    let d = laid[1..]
        .iter()
        .map(|l| (l.s0 - s).abs())
        .fold(f64::INFINITY, f64::min);
    (k as u32, laid[k].then, d)
}

pub fn total(laid: &[Laid]) -> f64 {
    laid.last().unwrap().s1
}

fn legs_of(laid: &[Laid]) -> Vec<Vec<&Laid>> {
    let n = laid.iter().map(|l| l.leg).max().unwrap() + 1;
    (0..n)
        .map(|i| laid.iter().filter(|l| l.leg == i).collect())
        .collect()
}

fn ends(l: &Laid) -> (LatLon, LatLon, String) {
    let pts: Vec<LatLon> = l.pts.iter().map(|&p| to_latlon(p)).collect();
    let pts = if pts.len() < 2 {
        vec![pts[0], pts[0]]
    } else {
        pts
    };
    (pts[0], *pts.last().unwrap(), encode(&pts))
}

/// A Directions API response (`status` "OK", snake_case, `maneuver` per step).
pub fn legacy_json(laid: &[Laid]) -> String {
    let legs: Vec<Value> = legs_of(laid)
        .iter()
        .map(|steps| {
            let steps: Vec<Value> = steps
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    let (a, b, poly) = ends(l);
                    let len = l.s1 - l.s0;
                    let mut s = json!({
                        "distance": {"text": format!("{len:.0} m"), "value": len.round()},
                        "duration": {"text": "1 min", "value": (len / 1.3).round()},
                        "end_location": {"lat": b.lat, "lng": b.lon},
                        "html_instructions": format!("Step {}", i + 1),
                        "polyline": {"points": poly},
                        "start_location": {"lat": a.lat, "lng": a.lon},
                        "travel_mode": "WALKING"
                    });
                    if let Some(m) = l.legacy {
                        s["maneuver"] = json!(m);
                    }
                    s
                })
                .collect();
            json!({"steps": steps})
        })
        .collect();
    json!({"geocoded_waypoints": [], "routes": [{"legs": legs, "summary": "test"}], "status": "OK"})
        .to_string()
}

/// A Routes API (v2) response: no `status`, camelCase, `navigationInstruction.maneuver`,
/// `staticDuration` as "73s", `distanceMeters` left out when zero.
pub fn routes_v2_json(laid: &[Laid]) -> String {
    let legs: Vec<Value> = legs_of(laid)
        .iter()
        .map(|steps| {
            let steps: Vec<Value> = steps
                .iter()
                .map(|l| {
                    let (a, b, poly) = ends(l);
                    let len = (l.s1 - l.s0).round();
                    let ll = |p: LatLon| json!({"latLng": {"latitude": p.lat, "longitude": p.lon}});
                    let mut s = json!({
                        "staticDuration": format!("{}s", (len / 1.3).round()),
                        "polyline": {"encodedPolyline": poly},
                        "startLocation": ll(a),
                        "endLocation": ll(b),
                        "navigationInstruction": {"instructions": "Walk"},
                        "travelMode": "WALK"
                    });
                    if len > 0.0 {
                        s["distanceMeters"] = json!(len);
                    }
                    if let Some(m) = l.v2 {
                        s["navigationInstruction"]["maneuver"] = json!(m);
                    }
                    s
                })
                .collect();
            json!({"steps": steps})
        })
        .collect();
    json!({"routes": [{"legs": legs, "distanceMeters": total(laid).round()}]}).to_string()
}

/// An OSRM route response (`code` "Ok", `maneuver {type, modifier, location: [lon, lat]}`,
/// `geometry` an encoded polyline of precision 5, `distance`, `duration`, `name`): each leg
/// begins with `depart` and ends with a zero-length `arrive` step, as OSRM writes them.
pub fn osrm_json(laid: &[Laid]) -> String {
    let osrm = |m: Option<&str>| -> (&str, Option<&str>) {
        match m {
            None => ("depart", None),
            Some("straight") => ("continue", Some("straight")),
            Some("turn-left") => ("turn", Some("left")),
            Some("turn-right") => ("turn", Some("right")),
            Some("turn-slight-left") => ("turn", Some("slight left")),
            Some("turn-slight-right") => ("turn", Some("slight right")),
            Some("turn-sharp-left") => ("turn", Some("sharp left")),
            Some("turn-sharp-right") => ("turn", Some("sharp right")),
            Some(other) => panic!("no OSRM spelling for {other}"),
        }
    };
    let legs: Vec<Value> = legs_of(laid)
        .iter()
        .map(|steps| {
            let mut out: Vec<Value> = steps
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    let (a, _, poly) = ends(l);
                    let len = l.s1 - l.s0;
                    // A leg's first step departs, whatever Google says of it.
                    let (kind, modifier) = if i == 0 {
                        ("depart", None)
                    } else {
                        osrm(l.legacy)
                    };
                    let mut man = json!({"type": kind, "location": [a.lon, a.lat],
                        "bearing_before": 0, "bearing_after": 0});
                    if let Some(md) = modifier {
                        man["modifier"] = json!(md);
                    }
                    json!({"geometry": poly, "maneuver": man, "mode": "walking",
                        "name": format!("Street {i}"), "distance": len, "duration": len / 1.3,
                        "weight": len / 1.3, "driving_side": "right", "intersections": []})
                })
                .collect();
            let last = steps.last().unwrap();
            let (_, b, _) = ends(last);
            let end = encode(&[b, b]);
            out.push(
                json!({"geometry": end, "maneuver": {"type": "arrive", "location": [b.lon, b.lat],
                "bearing_before": 0, "bearing_after": 0}, "mode": "walking", "name": "",
                "distance": 0, "duration": 0, "weight": 0, "intersections": []}),
            );
            json!({"steps": out, "summary": "", "distance": 0, "duration": 0, "weight": 0})
        })
        .collect();
    json!({"code": "Ok", "routes": [{"legs": legs, "geometry": "", "distance": total(laid),
        "duration": total(laid) / 1.3, "weight_name": "duration", "weight": 0}],
        "waypoints": []})
    .to_string()
}

/// A walk along the route at `speed` m/s from t = 0, standing `dwell_s` at the destination:
/// 1 Hz fixes with `sigma` m of Gaussian noise on each axis, at Unix time `t0` + t.
pub fn walk(laid: &[Laid], speed: f64, dwell_s: f64, sigma: f64, seed: u64, t0: f64) -> Vec<Fix> {
    let mut rng = Rng::new(seed);
    let end = total(laid) / speed + dwell_s;
    (0..=end.floor() as usize)
        .map(|i| {
            let t = i as f64;
            let (e, n) = point_at(laid, (t * speed).min(total(laid)));
            let q = to_latlon((e + sigma * rng.normal(), n + sigma * rng.normal()));
            Fix {
                t: t0 + t,
                lat: q.lat,
                lon: q.lon,
                accuracy_m: ((4.0 + 2.0 * rng.uniform()) * 100.0).round() / 100.0,
            }
        })
        .collect()
}

/// What a labelled walk got right.
#[derive(Debug, Default, Clone, Copy)]
pub struct Score {
    /// Frames more than 10 m from a step boundary.
    pub far: usize,
    pub step_ok: usize,
    pub maneuver_ok: usize,
    /// Frames whose step index is below the one before.
    pub backward: usize,
    pub frames: usize,
}

impl Score {
    pub fn add(&mut self, o: Score) {
        self.far += o.far;
        self.step_ok += o.step_ok;
        self.maneuver_ok += o.maneuver_ok;
        self.backward += o.backward;
        self.frames += o.frames;
    }
    pub fn step_pct(&self) -> f64 {
        100.0 * self.step_ok as f64 / self.far as f64
    }
    pub fn maneuver_pct(&self) -> f64 {
        100.0 * self.maneuver_ok as f64 / self.far as f64
    }
}

/// Scores (time from the walk's start, step index, upcoming maneuver) per frame against the
/// truth of a walk at `speed`.
pub fn score(laid: &[Laid], speed: f64, frames: &[(f64, u32, &str)]) -> Score {
    let mut sc = Score::default();
    let mut prev = 0;
    for &(t, step, man) in frames {
        sc.frames += 1;
        sc.backward += (step < prev) as usize;
        prev = step;
        let (want_step, want_man, d) = truth(laid, (t * speed).min(total(laid)));
        if d > 10.0 {
            sc.far += 1;
            sc.step_ok += (step == want_step) as usize;
            sc.maneuver_ok += (man == want_man) as usize;
        }
    }
    sc
}

/// Three legs, 15 steps, 3.7 km, like the Pittsburgh route of issue 11: at each waypoint the
/// route walks back along the street it came on, and the last step has zero length.
pub fn three_legs_doubling_back() -> RouteSpec {
    // Headings for the diagonal steps: 146° (south-east) and 236° (south-west).
    let (se, sw) = ((0.559, -0.829), (-0.829, -0.559));
    let (x10, y10) = (500.0 + 180.0 * se.0, -50.0 + 180.0 * se.1);
    let (x11, y11) = (x10 + 250.0 * sw.0, y10 + 250.0 * sw.1);
    let (x12, y12) = (x11 + 300.0 * se.0, y11 + 300.0 * se.1);
    let (x13, y13) = (x12 + 200.0 * sw.0, y12 + 200.0 * sw.1);
    RouteSpec {
        name: "3 legs doubling back",
        legs: vec![
            vec![
                st(&[(0.0, 400.0)], None, Some("DEPART"), "turn-right"),
                st(
                    &[(300.0, 400.0)],
                    Some("turn-right"),
                    Some("TURN_RIGHT"),
                    "turn-left",
                ),
                // To the first waypoint.
                st(
                    &[(300.0, 650.0)],
                    Some("turn-left"),
                    Some("TURN_LEFT"),
                    "straight",
                ),
            ],
            vec![
                // Back along the same street.
                st(&[(300.0, 400.0)], None, Some("DEPART"), "turn-left"),
                st(
                    &[(650.0, 400.0)],
                    Some("turn-left"),
                    Some("TURN_LEFT"),
                    "turn-right",
                ),
                st(
                    &[(650.0, 100.0)],
                    Some("turn-right"),
                    Some("TURN_RIGHT"),
                    "turn-slight-left",
                ),
                st(
                    &[(800.0, -50.0)],
                    Some("turn-slight-left"),
                    Some("TURN_SLIGHT_LEFT"),
                    "turn-slight-right",
                ),
                // To the second waypoint.
                st(
                    &[(800.0, -250.0)],
                    Some("turn-slight-right"),
                    Some("TURN_SLIGHT_RIGHT"),
                    "straight",
                ),
            ],
            vec![
                // Back along the same street.
                st(&[(800.0, -50.0)], None, Some("DEPART"), "turn-left"),
                st(
                    &[(500.0, -50.0)],
                    Some("turn-left"),
                    Some("TURN_LEFT"),
                    "turn-sharp-left",
                ),
                st(
                    &[(x10, y10)],
                    Some("turn-sharp-left"),
                    Some("TURN_SHARP_LEFT"),
                    "turn-right",
                ),
                st(
                    &[(x11, y11)],
                    Some("turn-right"),
                    Some("TURN_RIGHT"),
                    "turn-left",
                ),
                st(
                    &[(x12, y12)],
                    Some("turn-left"),
                    Some("TURN_LEFT"),
                    "turn-right",
                ),
                // The final stretch: the zero-length step after it is not walked.
                st(
                    &[(x13, y13)],
                    Some("turn-right"),
                    Some("TURN_RIGHT"),
                    "arrive",
                ),
                st(&[], Some("turn-left"), Some("TURN_LEFT"), "arrive"),
            ],
        ],
    }
}

/// Two legs, 500 m: out 120 m north and 80 m east to a waypoint, back the whole way, then
/// 100 m east; a zero-length last step.
pub fn out_and_back() -> RouteSpec {
    RouteSpec {
        name: "out and back",
        legs: vec![
            vec![
                st(&[(0.0, 120.0)], None, Some("DEPART"), "turn-right"),
                st(
                    &[(80.0, 120.0)],
                    Some("turn-right"),
                    Some("TURN_RIGHT"),
                    "straight",
                ),
            ],
            vec![
                st(&[(0.0, 120.0)], None, Some("DEPART"), "turn-left"),
                st(
                    &[(0.0, 0.0)],
                    Some("turn-left"),
                    Some("TURN_LEFT"),
                    "turn-left",
                ),
                st(
                    &[(100.0, 0.0)],
                    Some("turn-left"),
                    Some("TURN_LEFT"),
                    "arrive",
                ),
                st(&[], None, None, "arrive"),
            ],
        ],
    }
}

/// One leg with a zero-length step in the middle that carries the turn (the step after it
/// begins straight), and a last step that has a length.
pub fn zero_length_turn() -> RouteSpec {
    RouteSpec {
        name: "zero-length turn",
        legs: vec![vec![
            st(&[(0.0, 200.0)], None, Some("DEPART"), "turn-left"),
            st(&[], Some("turn-left"), Some("TURN_LEFT"), "turn-left"),
            st(
                &[(-150.0, 200.0)],
                Some("straight"),
                Some("STRAIGHT"),
                "turn-right",
            ),
            st(
                &[(-150.0, 350.0)],
                Some("turn-right"),
                Some("TURN_RIGHT"),
                "arrive",
            ),
        ]],
    }
}
