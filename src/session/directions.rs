//! `directions.json`: a walking route, as a Google Directions API response, a Routes API (v2)
//! response or an OSRM route response (`osrm.rs`), read into steps with legs concatenated.
//!
//! Step k's maneuver is the turn that *begins* step k (the first step usually has none, or
//! `DEPART`). The paper's intent is the action at the end of the current step, so for a walker
//! on step k it is step k+1's maneuver, and `arrive` on the last step (`upcoming`).

use super::polyline::{decode, LatLon};
use crate::error::{Error, Location, Problem, Result};
use geo::{Haversine, Length, LineString};
use serde_json::Value;
use std::path::Path;

/// The paper's seven walking maneuvers, plus `other` and `arrive`. The order is the one-hot order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WalkClass {
    TurnSlightLeft,
    TurnSharpLeft,
    TurnLeft,
    TurnSlightRight,
    TurnSharpRight,
    TurnRight,
    Straight,
    Other,
    Arrive,
}

impl WalkClass {
    pub const ALL: [WalkClass; 9] = [
        WalkClass::TurnSlightLeft,
        WalkClass::TurnSharpLeft,
        WalkClass::TurnLeft,
        WalkClass::TurnSlightRight,
        WalkClass::TurnSharpRight,
        WalkClass::TurnRight,
        WalkClass::Straight,
        WalkClass::Other,
        WalkClass::Arrive,
    ];

    pub fn name(&self) -> &'static str {
        match self {
            WalkClass::TurnSlightLeft => "turn-slight-left",
            WalkClass::TurnSharpLeft => "turn-sharp-left",
            WalkClass::TurnLeft => "turn-left",
            WalkClass::TurnSlightRight => "turn-slight-right",
            WalkClass::TurnSharpRight => "turn-sharp-right",
            WalkClass::TurnRight => "turn-right",
            WalkClass::Straight => "straight",
            WalkClass::Other => "other",
            WalkClass::Arrive => "arrive",
        }
    }
}

/// Maps a maneuver string, legacy Directions API (`turn-left`) or Routes API (`TURN_LEFT`),
/// onto a walking class. `None` for a missing maneuver (continue: straight). Unknown values map
/// to `Other` and are flagged so the caller can warn.
pub fn classify(maneuver: Option<&str>) -> (WalkClass, bool) {
    use WalkClass::*;
    let Some(m) = maneuver else {
        return (Straight, false);
    };
    let norm = m.trim().to_ascii_lowercase().replace('_', "-");
    let c = match norm.as_str() {
        "turn-slight-left" | "keep-left" | "fork-left" | "ramp-left" => TurnSlightLeft,
        "turn-sharp-left" | "uturn-left" => TurnSharpLeft,
        "turn-left" => TurnLeft,
        "turn-slight-right" | "keep-right" | "fork-right" | "ramp-right" => TurnSlightRight,
        "turn-sharp-right" | "uturn-right" => TurnSharpRight,
        "turn-right" => TurnRight,
        "straight" | "merge" | "depart" | "name-change" | "" => Straight,
        "ferry"
        | "ferry-train"
        | "roundabout-left"
        | "roundabout-right"
        | "maneuver-unspecified" => Other,
        _ => return (Other, true),
    };
    (c, false)
}

/// Steps shorter than this along their path count as zero-length: below the 1e-5° precision of
/// an encoded polyline, they are points (Google ends some routes with one).
pub const ZERO_LENGTH_M: f64 = 0.5;

/// One walking step.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    pub start: LatLon,
    pub end: LatLon,
    /// The decoded polyline, or start → end when the polyline is empty.
    pub path: Vec<LatLon>,
    /// The maneuver that begins this step, as written.
    pub maneuver: Option<String>,
    /// `maneuver` mapped onto the walking classes.
    pub begins_with: WalkClass,
    pub distance_m: f64,
    pub duration_s: f64,
    pub instructions: String,
}

impl Step {
    /// Length of `path` on the sphere, in metres.
    pub fn length_m(&self) -> f64 {
        let line: LineString<f64> = self.path.iter().map(|p| (p.lon, p.lat)).collect();
        Haversine.length(&line)
    }

    /// Shorter than `ZERO_LENGTH_M`: a point, which a walker passes rather than walks.
    pub fn is_zero_length(&self) -> bool {
        self.length_m() < ZERO_LENGTH_M
    }
}

/// The action at the end of step `k`: the maneuver that begins the next step, or `Arrive` on
/// the last step. Zero-length steps in between are passed: their maneuver is taken when the
/// next step with a length begins straight (both happen at the same point), and when only
/// zero-length steps follow, the action is to arrive.
pub fn upcoming(steps: &[Step], k: usize) -> WalkClass {
    let mut at_point = None;
    for s in steps.iter().skip(k + 1) {
        if !s.is_zero_length() {
            return match (at_point, s.begins_with) {
                (Some(m), WalkClass::Straight) => m,
                (_, b) => b,
            };
        }
        if at_point.is_none() && s.begins_with != WalkClass::Straight {
            at_point = Some(s.begins_with);
        }
    }
    WalkClass::Arrive
}

/// Steps of the chosen route, legs concatenated, and the unknown maneuvers seen (for warnings).
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    pub steps: Vec<Step>,
    pub unknown_maneuvers: Vec<String>,
}

/// Reads `path` and picks route `route_index`.
pub fn read_directions(path: &Path, route_index: usize) -> Result<Route> {
    let text = crate::session::read::read_text(path, crate::session::read::MAX_JSON)?;
    parse_directions(path, &text, route_index)
}

/// Parses a Directions API response (top-level `status`) or a Routes API v2 response (no
/// `status`, just `routes`) and picks route `route_index`.
pub fn parse_directions(path: &Path, text: &str, route_index: usize) -> Result<Route> {
    let v: Value = serde_json::from_str(text).map_err(|e| {
        Error::input(
            Location::at(path, e.line() as u64, e.column() as u64),
            Problem::unreadable(
                "valid JSON",
                e.to_string().split(" at line ").next().unwrap_or_default(),
            ),
            "save the Directions API or Routes API response as it came",
        )
    })?;
    let bad = |problem: Problem, fix: &str| Error::input(Location::file(path), problem, fix);
    let mut r = Route {
        steps: Vec::new(),
        unknown_maneuvers: Vec::new(),
    };
    if v.get("code").is_some() {
        // OSRM's answer, told apart before the Routes API rule (no `status`) takes it.
        super::osrm::parse(&v, route_index, &bad, &mut r)?;
    } else if v.get("status").is_some() {
        legacy(&v, route_index, &bad, &mut r)?;
    } else if let Some(e) = v.get("error") {
        let field = |k: &str| e.get(k).map_or_else(|| "(none)".into(), |x| x.to_string());
        return Err(bad(
            Problem::value(
                "the Routes API's answer",
                format!(
                    "an error: status {}, code {}, message {}",
                    field("status"),
                    field("code"),
                    field("message")
                ),
                "routes",
            ),
            "request the route again; only a successful response has a route",
        ));
    } else if v.get("routes").is_some() || v.as_object().is_some_and(|o| o.is_empty()) {
        // The Routes API answers `{}` when it finds no route.
        routes_v2(&v, route_index, &bad, &mut r)?;
    } else {
        return Err(bad(
            Problem::value(
                "the file",
                "neither a Directions API response (no \"status\" field), a Routes API \
                 response (no \"routes\" field) nor an OSRM response (no \"code\" field)",
                "one of the three",
            ),
            "save the Directions API or Routes API response as it came",
        ));
    }
    if r.steps.is_empty() {
        return Err(bad(
            Problem::lacks(format!("steps in route {route_index}")),
            "request the steps too (Routes API: a field mask with routes.legs.steps)",
        ));
    }
    Ok(r)
}

pub(super) type Bad<'a> = dyn Fn(Problem, &str) -> Error + 'a;

/// `routes[route_index]`, or an error saying how many there are.
pub(super) fn pick_route<'v>(v: &'v Value, route_index: usize, bad: &Bad) -> Result<&'v Value> {
    let routes = v
        .get("routes")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[]);
    if routes.is_empty() {
        return Err(bad(
            Problem::lacks("routes"),
            "request walking directions between two reachable places",
        ));
    }
    routes.get(route_index).ok_or_else(|| {
        bad(
            Problem::value_noted(
                "route_index",
                route_index,
                format!("out of range: the response has {} route(s)", routes.len()),
                format!("0 to {}", routes.len() - 1),
            ),
            "set route_index in session.json to a route that exists (0-based)",
        )
    })
}

fn list(v: Option<&Value>) -> &[Value] {
    v.and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[])
}

/// `(leg index, step index, step)` of a route, legs in order.
pub(super) fn steps_of(route: &Value) -> impl Iterator<Item = (usize, usize, &Value)> {
    list(route.get("legs"))
        .iter()
        .enumerate()
        .flat_map(move |(li, leg)| {
            list(leg.get("steps"))
                .iter()
                .enumerate()
                .map(move |(si, s)| (li, si, s))
        })
}

fn push_step(
    r: &mut Route,
    start: LatLon,
    end: LatLon,
    path: Vec<LatLon>,
    maneuver: Option<String>,
    numbers: (f64, f64),
    instructions: String,
) {
    let class = classify(maneuver.as_deref());
    push_classified(r, start, end, path, maneuver, class, numbers, instructions);
}

/// A step whose maneuver is already mapped (`class`: the walking class, and whether the
/// maneuver is unknown, for the warning).
#[allow(clippy::too_many_arguments)]
pub(super) fn push_classified(
    r: &mut Route,
    start: LatLon,
    end: LatLon,
    mut path: Vec<LatLon>,
    maneuver: Option<String>,
    (begins_with, is_unknown): (WalkClass, bool),
    numbers: (f64, f64),
    instructions: String,
) {
    if path.len() < 2 {
        path = vec![start, end];
    }
    if is_unknown {
        r.unknown_maneuvers
            .push(maneuver.clone().unwrap_or_default());
    }
    r.steps.push(Step {
        start,
        end,
        path,
        maneuver,
        begins_with,
        distance_m: numbers.0,
        duration_s: numbers.1,
        instructions,
    });
}

fn in_globe(lat: f64, lon: f64) -> Option<LatLon> {
    ((-90.0..=90.0).contains(&lat) && (-180.0..=180.0).contains(&lon))
        .then_some(LatLon { lat, lon })
}

/// The Directions API: `status`, `routes[].legs[].steps[]` with `start_location {lat, lng}`,
/// `maneuver`, `polyline.points`, `distance.value`, `duration.value`, `html_instructions` and
/// `travel_mode`.
fn legacy(v: &Value, route_index: usize, bad: &Bad, r: &mut Route) -> Result<()> {
    match v.get("status").and_then(Value::as_str) {
        Some("OK") => {}
        Some(s) => {
            return Err(bad(
                Problem::value("status", format!("{s:?}"), "\"OK\""),
                "request the directions again; only a successful response has a route",
            ))
        }
        None => {
            return Err(bad(
                Problem::value("status", &v["status"], "\"OK\""),
                "save the Directions API response as it came",
            ))
        }
    }
    let route = pick_route(v, route_index, bad)?;
    let latlon = |v: &Value| in_globe(v.get("lat")?.as_f64()?, v.get("lng")?.as_f64()?);
    for (li, si, s) in steps_of(route) {
        let at = format!("routes[{route_index}].legs[{li}].steps[{si}]");
        let mode = s.get("travel_mode").and_then(Value::as_str).unwrap_or("");
        if mode != "WALKING" {
            return Err(bad(
                Problem::value(
                    format!("{at}.travel_mode"),
                    format!("{mode:?}"),
                    "\"WALKING\"",
                ),
                "request directions with mode=walking",
            ));
        }
        let start = s.get("start_location").and_then(latlon);
        let end = s.get("end_location").and_then(latlon);
        let (Some(start), Some(end)) = (start, end) else {
            return Err(bad(
                Problem::lacks(format!(
                    "valid start_location or end_location {{lat, lng}} in {at}"
                )),
                "",
            ));
        };
        let points = s
            .get("polyline")
            .and_then(|p| p.get("points"))
            .and_then(Value::as_str)
            .unwrap_or("");
        let path = decode(points).map_err(|e| {
            bad(
                Problem::value_noted(
                    format!("{at}.polyline.points"),
                    "malformed",
                    e.to_string(),
                    "an encoded polyline",
                ),
                "save the response without editing the polylines",
            )
        })?;
        let num = |k: &str| {
            s.get(k)
                .and_then(|d| d.get("value"))
                .and_then(Value::as_f64)
                .unwrap_or(f64::NAN)
        };
        let text = |k: &str| s.get(k).and_then(Value::as_str).map(String::from);
        push_step(
            r,
            start,
            end,
            path,
            text("maneuver"),
            (num("distance"), num("duration")),
            text("html_instructions").unwrap_or_default(),
        );
    }
    Ok(())
}

/// The Routes API (v2): `routes[].legs[].steps[]` with `startLocation.latLng {latitude,
/// longitude}`, `navigationInstruction {maneuver, instructions}`, `polyline.encodedPolyline`
/// (or `polyline.geoJsonLinestring`), `distanceMeters`, `staticDuration` ("73s") and
/// `travelMode`. Fields left out by a field mask are allowed; present ones must be well formed.
fn routes_v2(v: &Value, route_index: usize, bad: &Bad, r: &mut Route) -> Result<()> {
    let route = pick_route(v, route_index, bad)?;
    for (li, si, s) in steps_of(route) {
        let at = format!("routes[{route_index}].legs[{li}].steps[{si}]");
        let wrong = |field: &str, seen: &Value, expected: &str| {
            bad(
                Problem::value(format!("{at}.{field}"), seen, expected),
                "save the Routes API response as it came",
            )
        };
        if let Some(m) = s.get("travelMode") {
            if !matches!(m.as_str(), Some("WALK" | "WALKING")) {
                return Err(bad(
                    Problem::value(format!("{at}.travelMode"), m, "\"WALK\""),
                    "request the route with travelMode WALK",
                ));
            }
        }
        let location = |key: &str| -> Result<LatLon> {
            let mut deg = [0.0; 2];
            for (k, (name, lim)) in [("latitude", 90.0), ("longitude", 180.0)]
                .into_iter()
                .enumerate()
            {
                let field = format!("{key}.latLng.{name}");
                let x = s
                    .get(key)
                    .and_then(|l| l.get("latLng"))
                    .and_then(|l| l.get(name));
                deg[k] = match x.and_then(Value::as_f64) {
                    Some(d) if (-lim..=lim).contains(&d) => d,
                    _ => {
                        return Err(wrong(
                            &field,
                            x.unwrap_or(&Value::Null),
                            &format!("degrees in [-{lim}, {lim}]"),
                        ))
                    }
                };
            }
            Ok(LatLon {
                lat: deg[0],
                lon: deg[1],
            })
        };
        let start = location("startLocation")?;
        let end = location("endLocation")?;
        let poly = s.get("polyline");
        let path = match (
            poly.and_then(|p| p.get("encodedPolyline")),
            poly.and_then(|p| p.get("geoJsonLinestring")),
        ) {
            (Some(e), _) => {
                let text = e
                    .as_str()
                    .ok_or_else(|| wrong("polyline.encodedPolyline", e, "a string"))?;
                decode(text).map_err(|err| {
                    bad(
                        Problem::value_noted(
                            format!("{at}.polyline.encodedPolyline"),
                            "malformed",
                            err.to_string(),
                            "an encoded polyline",
                        ),
                        "save the response without editing the polylines",
                    )
                })?
            }
            (None, Some(g)) => geojson_path(g).ok_or_else(|| {
                wrong(
                    "polyline.geoJsonLinestring.coordinates",
                    g.get("coordinates").unwrap_or(&Value::Null),
                    "[[longitude, latitude], ...] in degrees",
                )
            })?,
            (None, None) => Vec::new(),
        };
        let nav = s.get("navigationInstruction");
        let text = |key: &str, expected: &str| -> Result<Option<String>> {
            match nav.and_then(|n| n.get(key)) {
                None => Ok(None),
                Some(Value::String(t)) => Ok(Some(t.clone())),
                Some(x) => Err(wrong(&format!("navigationInstruction.{key}"), x, expected)),
            }
        };
        let maneuver = text("maneuver", "a maneuver name such as \"TURN_LEFT\"")?;
        let instructions = text("instructions", "a string")?.unwrap_or_default();
        // Absent: zero, as proto3 JSON leaves zero values out (zero-length steps come that way).
        let distance_m = match s.get("distanceMeters") {
            None => 0.0,
            Some(x) => x
                .as_f64()
                .filter(|d| *d >= 0.0)
                .ok_or_else(|| wrong("distanceMeters", x, "metres, a number ≥ 0"))?,
        };
        let duration_s = match s.get("staticDuration") {
            None => f64::NAN,
            Some(x) => x
                .as_str()
                .and_then(parse_duration)
                .ok_or_else(|| wrong("staticDuration", x, "seconds such as \"73s\""))?,
        };
        push_step(
            r,
            start,
            end,
            path,
            maneuver,
            (distance_m, duration_s),
            instructions,
        );
    }
    Ok(())
}

/// A protobuf Duration in JSON: seconds with an `s` suffix, such as "73s" or "1.5s".
fn parse_duration(s: &str) -> Option<f64> {
    let n = s.strip_suffix('s')?;
    if n.is_empty() || !n.bytes().all(|b| b.is_ascii_digit() || b == b'.') {
        return None;
    }
    n.parse::<f64>().ok().filter(|d| d.is_finite())
}

/// A GeoJSON LineString's `coordinates`, `[longitude, latitude]` pairs.
pub(super) fn geojson_path(g: &Value) -> Option<Vec<LatLon>> {
    g.get("coordinates")?
        .as_array()?
        .iter()
        .map(|c| match c.as_array()?.as_slice() {
            [lon, lat, ..] => in_globe(lat.as_f64()?, lon.as_f64()?),
            _ => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const LEGACY: [&str; 20] = [
        "turn-slight-left",
        "turn-sharp-left",
        "turn-left",
        "turn-slight-right",
        "turn-sharp-right",
        "keep-right",
        "keep-left",
        "uturn-left",
        "uturn-right",
        "turn-right",
        "straight",
        "ramp-left",
        "ramp-right",
        "merge",
        "fork-left",
        "fork-right",
        "ferry",
        "ferry-train",
        "roundabout-left",
        "roundabout-right",
    ];

    #[test]
    fn every_documented_maneuver_is_known_in_both_spellings() {
        for m in LEGACY {
            assert!(!classify(Some(m)).1, "{m}");
            let upper = m.to_ascii_uppercase().replace('-', "_");
            assert_eq!(classify(Some(&upper)), classify(Some(m)), "{upper}");
        }
        assert_eq!(classify(Some("turn-left")).0, WalkClass::TurnLeft);
        assert_eq!(classify(Some("keep-right")).0, WalkClass::TurnSlightRight);
        assert_eq!(classify(Some("uturn-left")).0, WalkClass::TurnSharpLeft);
        assert_eq!(classify(Some("roundabout-left")).0, WalkClass::Other);
        assert_eq!(classify(None), (WalkClass::Straight, false));
        assert_eq!(classify(Some("teleport-left")), (WalkClass::Other, true));
    }

    fn step(maneuver: Option<&str>, poly: &str, mode: &str) -> Value {
        let mut s = serde_json::json!({
            "start_location": {"lat": 40.0, "lng": -80.0},
            "end_location": {"lat": 40.001, "lng": -80.0},
            "polyline": {"points": poly},
            "distance": {"value": 111, "text": "0.1 km"},
            "duration": {"value": 80, "text": "1 min"},
            "html_instructions": "Head <b>north</b>",
            "travel_mode": mode
        });
        if let Some(m) = maneuver {
            s["maneuver"] = Value::from(m);
        }
        s
    }

    fn response(steps: Vec<Value>) -> String {
        serde_json::json!({"status": "OK", "routes": [{"legs": [{"steps": steps}]}]}).to_string()
    }

    #[test]
    fn upcoming_is_the_next_steps_maneuver_then_arrive() {
        let text = response(vec![
            step(None, "", "WALKING"),
            step(Some("turn-left"), "", "WALKING"),
            step(Some("turn-right"), "", "WALKING"),
        ]);
        let r = parse_directions(Path::new("d.json"), &text, 0).unwrap();
        assert_eq!(r.steps.len(), 3);
        assert_eq!(upcoming(&r.steps, 0), WalkClass::TurnLeft);
        assert_eq!(upcoming(&r.steps, 1), WalkClass::TurnRight);
        assert_eq!(upcoming(&r.steps, 2), WalkClass::Arrive);
        // An empty polyline falls back to start → end.
        assert_eq!(r.steps[0].path.len(), 2);
        assert_eq!(r.steps[0].distance_m, 111.0);
    }

    #[test]
    fn bad_responses() {
        let p = Path::new("d.json");
        let err = |text: &str, idx: usize| parse_directions(p, text, idx).unwrap_err().to_string();
        assert!(err(r#"{"status": "ZERO_RESULTS", "routes": []}"#, 0)
            .contains("status is \"ZERO_RESULTS\""));
        assert!(err(r#"{"status": "OK", "routes": []}"#, 0).contains("no routes"));
        assert!(err(&response(vec![step(None, "", "WALKING")]), 1)
            .contains("route_index is 1, out of range"));
        assert!(err(&response(vec![step(None, "", "DRIVING")]), 0)
            .contains("travel_mode is \"DRIVING\""));
        assert!(err(&response(vec![step(None, "_p~iF", "WALKING")]), 0)
            .contains("polyline.points is malformed"));
        let e = err("{\"status\": \"OK\",\n \"routes\": [}", 0);
        assert!(
            e.contains("d.json:2:") && e.contains("not valid JSON"),
            "{e}"
        );
    }

    /// The Routes API's Maneuver enum (routes v2 reference), with the class each maps to.
    const ROUTES_V2: [(&str, WalkClass); 21] = [
        ("MANEUVER_UNSPECIFIED", WalkClass::Other),
        ("TURN_SLIGHT_LEFT", WalkClass::TurnSlightLeft),
        ("TURN_SHARP_LEFT", WalkClass::TurnSharpLeft),
        ("UTURN_LEFT", WalkClass::TurnSharpLeft),
        ("TURN_LEFT", WalkClass::TurnLeft),
        ("TURN_SLIGHT_RIGHT", WalkClass::TurnSlightRight),
        ("TURN_SHARP_RIGHT", WalkClass::TurnSharpRight),
        ("UTURN_RIGHT", WalkClass::TurnSharpRight),
        ("TURN_RIGHT", WalkClass::TurnRight),
        ("STRAIGHT", WalkClass::Straight),
        ("RAMP_LEFT", WalkClass::TurnSlightLeft),
        ("RAMP_RIGHT", WalkClass::TurnSlightRight),
        ("MERGE", WalkClass::Straight),
        ("FORK_LEFT", WalkClass::TurnSlightLeft),
        ("FORK_RIGHT", WalkClass::TurnSlightRight),
        ("FERRY", WalkClass::Other),
        ("FERRY_TRAIN", WalkClass::Other),
        ("ROUNDABOUT_LEFT", WalkClass::Other),
        ("ROUNDABOUT_RIGHT", WalkClass::Other),
        ("DEPART", WalkClass::Straight),
        ("NAME_CHANGE", WalkClass::Straight),
    ];

    #[test]
    fn every_routes_api_maneuver_is_known() {
        for (m, class) in ROUTES_V2 {
            assert_eq!(classify(Some(m)), (class, false), "{m}");
        }
    }

    fn v2_step(maneuver: Option<&str>, from: (f64, f64), to: (f64, f64)) -> Value {
        let ll = |(lat, lon): (f64, f64)| serde_json::json!({"latLng": {"latitude": lat, "longitude": lon}});
        let mut s = serde_json::json!({
            "distanceMeters": 111,
            "staticDuration": "80s",
            "polyline": {"encodedPolyline": ""},
            "startLocation": ll(from),
            "endLocation": ll(to),
            "navigationInstruction": {"instructions": "Head north"},
            "travelMode": "WALK"
        });
        if let Some(m) = maneuver {
            s["navigationInstruction"]["maneuver"] = Value::from(m);
        }
        s
    }

    fn v2_response(legs: Vec<Vec<Value>>) -> Value {
        let legs: Vec<Value> = legs
            .into_iter()
            .map(|steps| serde_json::json!({"steps": steps}))
            .collect();
        serde_json::json!({"routes": [{"legs": legs, "distanceMeters": 333}]})
    }

    #[test]
    fn a_routes_api_response_with_two_legs() {
        let (a, b, c) = ((40.0, -80.0), (40.001, -80.0), (40.001, -79.999));
        let mut v = v2_response(vec![
            vec![v2_step(Some("DEPART"), a, b)],
            vec![
                v2_step(Some("DEPART"), b, a),
                v2_step(Some("TURN_LEFT"), a, c),
            ],
        ]);
        v["routes"][0]["legs"][1]["steps"][1]["polyline"] = serde_json::json!({"geoJsonLinestring": {"type": "LineString", "coordinates": [[-80.0, 40.0], [-79.9995, 40.0005], [-79.999, 40.001]]}});
        v["routes"][0]["legs"][1]["steps"][1]
            .as_object_mut()
            .unwrap()
            .remove("staticDuration");
        let r = parse_directions(Path::new("d.json"), &v.to_string(), 0).unwrap();
        assert_eq!(r.steps.len(), 3);
        assert_eq!(
            r.steps[1].start,
            LatLon {
                lat: 40.001,
                lon: -80.0
            }
        );
        assert_eq!(r.steps[1].path, vec![r.steps[1].start, r.steps[1].end]);
        assert_eq!(r.steps[2].path.len(), 3);
        assert_eq!(
            r.steps[2].path[1],
            LatLon {
                lat: 40.0005,
                lon: -79.9995
            }
        );
        assert_eq!(r.steps[0].distance_m, 111.0);
        assert_eq!(r.steps[0].duration_s, 80.0);
        assert!(r.steps[2].duration_s.is_nan());
        assert_eq!(r.steps[0].instructions, "Head north");
        assert_eq!(r.steps[2].maneuver.as_deref(), Some("TURN_LEFT"));
        assert_eq!(upcoming(&r.steps, 0), WalkClass::Straight);
        assert_eq!(upcoming(&r.steps, 1), WalkClass::TurnLeft);
        assert_eq!(upcoming(&r.steps, 2), WalkClass::Arrive);
        // Encoded polylines decode as in the legacy form.
        let mut v = v2_response(vec![vec![v2_step(None, a, b)]]);
        v["routes"][0]["legs"][0]["steps"][0]["polyline"]["encodedPolyline"] =
            Value::from(crate::session::polyline::encode(&[
                LatLon {
                    lat: 40.0,
                    lon: -80.0,
                },
                LatLon {
                    lat: 40.001,
                    lon: -80.0,
                },
            ]));
        let r = parse_directions(Path::new("d.json"), &v.to_string(), 0).unwrap();
        assert_eq!(r.steps[0].path.len(), 2);
        assert!(
            (r.steps[0].length_m() - 111.2).abs() < 0.1,
            "{}",
            r.steps[0].length_m()
        );
        assert_eq!(r.steps[0].begins_with, WalkClass::Straight);
    }

    #[test]
    fn durations_in_protobuf_json() {
        assert_eq!(parse_duration("73s"), Some(73.0));
        assert_eq!(parse_duration("1.5s"), Some(1.5));
        assert_eq!(parse_duration("0s"), Some(0.0));
        for bad in ["73", "73 s", "-3s", "s", "1e3s", "73m"] {
            assert_eq!(parse_duration(bad), None, "{bad}");
        }
    }

    #[test]
    fn bad_routes_api_responses_name_the_field_the_value_and_what_was_expected() {
        let p = Path::new("d.json");
        let (a, b) = ((40.0, -80.0), (40.001, -80.0));
        let err = |f: &dyn Fn(&mut Value)| {
            let mut v = v2_response(vec![vec![
                v2_step(None, a, b),
                v2_step(Some("TURN_LEFT"), b, a),
            ]]);
            f(&mut v);
            parse_directions(p, &v.to_string(), 0)
                .unwrap_err()
                .to_string()
        };
        let at = "routes[0].legs[0].steps[1]";
        type Edit = Box<dyn Fn(&mut Value)>;
        let cases: Vec<(Edit, String)> = vec![
            (
                Box::new(|v| v["routes"][0]["legs"][0]["steps"][1]["travelMode"] = "DRIVE".into()),
                format!("{at}.travelMode is \"DRIVE\", expected \"WALK\""),
            ),
            (
                Box::new(|v| v["routes"][0]["legs"][0]["steps"][1]["startLocation"]["latLng"]["latitude"] = "40.1".into()),
                format!("{at}.startLocation.latLng.latitude is \"40.1\", expected degrees in [-90, 90]"),
            ),
            (
                Box::new(|v| v["routes"][0]["legs"][0]["steps"][1]["endLocation"]["latLng"]["longitude"] = 200.0.into()),
                format!("{at}.endLocation.latLng.longitude is 200.0, expected degrees in [-180, 180]"),
            ),
            (
                Box::new(|v| {
                    v["routes"][0]["legs"][0]["steps"][1]
                        .as_object_mut()
                        .unwrap()
                        .remove("endLocation");
                }),
                format!("{at}.endLocation.latLng.latitude is null, expected degrees in [-90, 90]"),
            ),
            (
                Box::new(|v| v["routes"][0]["legs"][0]["steps"][1]["staticDuration"] = "80 sec".into()),
                format!("{at}.staticDuration is \"80 sec\", expected seconds such as \"73s\""),
            ),
            (
                Box::new(|v| v["routes"][0]["legs"][0]["steps"][1]["distanceMeters"] = (-4).into()),
                format!("{at}.distanceMeters is -4, expected metres, a number ≥ 0"),
            ),
            (
                Box::new(|v| v["routes"][0]["legs"][0]["steps"][1]["navigationInstruction"]["maneuver"] = 7.into()),
                format!("{at}.navigationInstruction.maneuver is 7, expected a maneuver name such as \"TURN_LEFT\""),
            ),
            (
                Box::new(|v| v["routes"][0]["legs"][0]["steps"][1]["polyline"]["encodedPolyline"] = "_p~iF".into()),
                format!("{at}.polyline.encodedPolyline is malformed, a latitude without its longitude"),
            ),
            (
                Box::new(|v| v["routes"][0]["legs"][0]["steps"][1]["polyline"] = serde_json::json!({"geoJsonLinestring": {"coordinates": [[-80.0]]}})),
                format!("{at}.polyline.geoJsonLinestring.coordinates is [[-80.0]], expected [[longitude, latitude], ...] in degrees"),
            ),
            (
                Box::new(|v| v["routes"][0]["legs"] = serde_json::json!([{"distanceMeters": 3}])),
                "has no steps in route 0".to_string(),
            ),
            (
                Box::new(|v| *v = serde_json::json!({})),
                "d.json: has no routes".to_string(),
            ),
            (
                Box::new(|v| *v = serde_json::json!({"error": {"code": 403, "message": "API key not valid", "status": "PERMISSION_DENIED"}})),
                "the Routes API's answer is an error: status \"PERMISSION_DENIED\", code 403, message \"API key not valid\"".to_string(),
            ),
            (
                Box::new(|v| *v = serde_json::json!({"geocoded_waypoints": []})),
                "neither a Directions API response".to_string(),
            ),
        ];
        for (f, want) in cases {
            let e = err(&*f);
            assert!(
                e.starts_with("d.json: ") && e.contains(&want),
                "want {want:?} in {e}"
            );
        }
        let e = parse_directions(
            p,
            &v2_response(vec![vec![v2_step(None, a, b)]]).to_string(),
            2,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("route_index is 2, out of range: the response has 1 route(s)"),
            "{e}"
        );
        // Absent optional fields are allowed: a field mask may leave them out.
        let mut v = v2_response(vec![vec![v2_step(None, a, b)]]);
        for k in [
            "travelMode",
            "polyline",
            "navigationInstruction",
            "distanceMeters",
            "staticDuration",
        ] {
            v["routes"][0]["legs"][0]["steps"][0]
                .as_object_mut()
                .unwrap()
                .remove(k);
        }
        let r = parse_directions(p, &v.to_string(), 0).unwrap();
        assert_eq!(r.steps[0].distance_m, 0.0);
        assert_eq!(r.steps[0].maneuver, None);
    }

    fn point_step(m: WalkClass, len_deg: f64) -> Step {
        let a = LatLon {
            lat: 40.0,
            lon: -80.0,
        };
        let b = LatLon {
            lat: 40.0 + len_deg,
            lon: -80.0,
        };
        Step {
            start: a,
            end: b,
            path: vec![a, b],
            maneuver: None,
            begins_with: m,
            distance_m: 0.0,
            duration_s: 0.0,
            instructions: String::new(),
        }
    }

    #[test]
    fn zero_length_steps_are_passed_by_upcoming() {
        use WalkClass::*;
        let long = 0.001; // 111 m
        let zero = 0.0;
        // A zero-length last step: the final stretch's upcoming action is to arrive.
        let s = [
            point_step(Straight, long),
            point_step(TurnLeft, long),
            point_step(TurnRight, zero),
        ];
        assert!(s[2].is_zero_length() && !s[1].is_zero_length());
        assert_eq!(upcoming(&s, 0), TurnLeft);
        assert_eq!(upcoming(&s, 1), Arrive);
        assert_eq!(upcoming(&s, 2), Arrive);
        // One between: its turn is taken when the next step begins straight...
        let s = [
            point_step(Straight, long),
            point_step(TurnLeft, zero),
            point_step(Straight, long),
        ];
        assert_eq!(upcoming(&s, 0), TurnLeft);
        // ...and the next step's own turn otherwise.
        let s = [
            point_step(Straight, long),
            point_step(Straight, zero),
            point_step(TurnRight, long),
        ];
        assert_eq!(upcoming(&s, 0), TurnRight);
        // Under half a metre is a point; a metre is a step.
        assert!(point_step(Straight, 0.4 / 111_195.0).is_zero_length());
        assert!(!point_step(Straight, 1.0 / 111_195.0).is_zero_length());
    }

    #[test]
    fn legacy_multi_leg_route_with_a_zero_length_last_step() {
        let mut last = step(Some("turn-left"), "", "WALKING");
        last["end_location"] = last["start_location"].clone();
        let text = serde_json::json!({"status": "OK", "routes": [{"legs": [
            {"steps": [step(None, "", "WALKING")]},
            {"steps": [step(None, "", "WALKING"), step(Some("turn-right"), "", "WALKING"), last]}
        ]}]})
        .to_string();
        let r = parse_directions(Path::new("d.json"), &text, 0).unwrap();
        assert_eq!(r.steps.len(), 4);
        assert!(r.steps[3].is_zero_length());
        assert_eq!(upcoming(&r.steps, 0), WalkClass::Straight);
        assert_eq!(upcoming(&r.steps, 1), WalkClass::TurnRight);
        assert_eq!(upcoming(&r.steps, 2), WalkClass::Arrive);
    }
}
