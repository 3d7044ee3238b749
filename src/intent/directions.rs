//! `directions.json`: a Google Maps Directions API response in walking mode, read into steps.
//!
//! Step k's `maneuver` is the turn that *begins* step k (the first step usually has none). The
//! paper's intent is the action at the end of the current step, so for a walker on step k it is
//! step k+1's maneuver, and `arrive` on the last step (`upcoming`).

use super::polyline::{decode, LatLon};
use crate::error::{Error, Location, Result};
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

/// The action at the end of step `k`: step k+1's maneuver, or `Arrive` on the last step.
pub fn upcoming(steps: &[Step], k: usize) -> WalkClass {
    steps
        .get(k + 1)
        .map(|s| s.begins_with)
        .unwrap_or(WalkClass::Arrive)
}

/// Steps of the chosen route, legs concatenated, and the unknown maneuvers seen (for warnings).
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    pub steps: Vec<Step>,
    pub unknown_maneuvers: Vec<String>,
}

fn latlon(v: &Value) -> Option<LatLon> {
    let lat = v.get("lat")?.as_f64()?;
    let lon = v.get("lng")?.as_f64()?;
    ((-90.0..=90.0).contains(&lat) && (-180.0..=180.0).contains(&lon))
        .then_some(LatLon { lat, lon })
}

/// Reads `path` and picks route `route_index`.
pub fn read_directions(path: &Path, route_index: usize) -> Result<Route> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_directions(path, &text, route_index)
}

pub fn parse_directions(path: &Path, text: &str, route_index: usize) -> Result<Route> {
    let bad = |problem: String, fix: &str| Error::input(Location::file(path), problem, fix);
    let v: Value = serde_json::from_str(text).map_err(|e| {
        Error::input(
            Location::at(path, e.line() as u64, e.column() as u64),
            format!(
                "not valid JSON: {}",
                e.to_string().split(" at line ").next().unwrap_or_default()
            ),
            "save the Directions API response as it came",
        )
    })?;
    match v.get("status").and_then(Value::as_str) {
        Some("OK") => {}
        Some(s) => {
            return Err(bad(
                format!("status is {s:?}, expected \"OK\""),
                "request the directions again; only a successful response has a route",
            ))
        }
        None => {
            return Err(bad(
                "no \"status\" field: not a Directions API response".into(),
                "",
            ))
        }
    }
    let routes = v
        .get("routes")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[]);
    if routes.is_empty() {
        return Err(bad(
            "the response has no routes".into(),
            "request walking directions between two reachable places",
        ));
    }
    let route = routes.get(route_index).ok_or_else(|| {
        bad(
            format!(
                "route_index {route_index} is out of range: the response has {} route(s)",
                routes.len()
            ),
            "set route_index in session.json to a route that exists (0-based)",
        )
    })?;
    let mut steps = Vec::new();
    let mut unknown = Vec::new();
    let legs = route
        .get("legs")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[]);
    for (li, leg) in legs.iter().enumerate() {
        let raw = leg
            .get("steps")
            .and_then(Value::as_array)
            .map(Vec::as_slice)
            .unwrap_or(&[]);
        for (si, s) in raw.iter().enumerate() {
            let at = format!("routes[{route_index}].legs[{li}].steps[{si}]");
            let mode = s.get("travel_mode").and_then(Value::as_str).unwrap_or("");
            if mode != "WALKING" {
                return Err(bad(
                    format!("{at}.travel_mode is {mode:?}, expected \"WALKING\""),
                    "request directions with mode=walking",
                ));
            }
            let start = s.get("start_location").and_then(latlon);
            let end = s.get("end_location").and_then(latlon);
            let (Some(start), Some(end)) = (start, end) else {
                return Err(bad(
                    format!("{at} lacks a valid start_location or end_location {{lat, lng}}"),
                    "",
                ));
            };
            let points = s
                .get("polyline")
                .and_then(|p| p.get("points"))
                .and_then(Value::as_str)
                .unwrap_or("");
            let mut path_pts = decode(points).map_err(|e| {
                bad(
                    format!("{at}.polyline.points is malformed: {e}"),
                    "save the response without editing the polylines",
                )
            })?;
            if path_pts.len() < 2 {
                path_pts = vec![start, end];
            }
            let maneuver = s.get("maneuver").and_then(Value::as_str).map(String::from);
            let (begins_with, is_unknown) = classify(maneuver.as_deref());
            if is_unknown {
                unknown.push(maneuver.clone().unwrap_or_default());
            }
            let num = |k: &str| {
                s.get(k)
                    .and_then(|d| d.get("value"))
                    .and_then(Value::as_f64)
                    .unwrap_or(f64::NAN)
            };
            steps.push(Step {
                start,
                end,
                path: path_pts,
                maneuver,
                begins_with,
                distance_m: num("distance"),
                duration_s: num("duration"),
                instructions: s
                    .get("html_instructions")
                    .and_then(Value::as_str)
                    .unwrap_or("")
                    .to_string(),
            });
        }
    }
    if steps.is_empty() {
        return Err(bad(format!("route {route_index} has no steps"), ""));
    }
    Ok(Route {
        steps,
        unknown_maneuvers: unknown,
    })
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
            .contains("route_index 1 is out of range"));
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
}
