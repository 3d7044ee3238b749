//! directions.json as an OSRM route response (the open-data router's `route` service,
//! `GET /route/v1/foot/{lon,lat;…}?steps=true`): `code`, `routes[].legs[].steps[]` with
//! `maneuver {type, modifier, location: [lon, lat]}`, `geometry` (an encoded polyline of
//! precision 5, or GeoJSON), `distance`, `duration` and `name`. Told apart from Google's two
//! formats by its `code` field. The maneuver table is in docs/intent.md. The zero-length
//! `arrive` step that ends each leg is left out, as Google's responses have none.

use super::directions::{
    geojson_path, pick_route, push_classified, steps_of, Bad, Route, WalkClass,
};
use super::polyline::{decode, LatLon};
use crate::error::{Problem, Result};
use serde_json::Value;

/// An OSRM `maneuver.type` and `modifier` mapped onto the walking classes; true when the type
/// is not one OSRM documents (then `Other`, and the caller warns).
pub fn classify(kind: &str, modifier: Option<&str>) -> (WalkClass, bool) {
    use WalkClass::*;
    let by_modifier = |m: Option<&str>| match m {
        Some("sharp left") => TurnSharpLeft,
        Some("left") => TurnLeft,
        Some("slight left") => TurnSlightLeft,
        Some("sharp right") => TurnSharpRight,
        Some("right") => TurnRight,
        Some("slight right") => TurnSlightRight,
        // A U-turn has no walking class of its own (nor a side, in OSRM).
        Some("uturn") => Other,
        _ => Straight,
    };
    let c = match kind {
        "depart" | "new name" | "notification" => Straight,
        "arrive" => Arrive,
        "turn" | "continue" | "merge" | "on ramp" | "off ramp" | "fork" | "end of road" => {
            by_modifier(modifier)
        }
        "roundabout" | "rotary" | "roundabout turn" | "exit roundabout" | "exit rotary" => Other,
        _ => return (Other, true),
    };
    (c, false)
}

/// Reads route `route_index` of an OSRM response into `r`.
pub fn parse(v: &Value, route_index: usize, bad: &Bad, r: &mut Route) -> Result<()> {
    let code = v.get("code").and_then(Value::as_str).unwrap_or_default();
    if code != "Ok" {
        let message = v
            .get("message")
            .and_then(Value::as_str)
            .unwrap_or("(no message)");
        return Err(bad(
            Problem::value(
                "OSRM's answer",
                format!("code {code:?}: {message}"),
                "code \"Ok\"",
            ),
            "request the route again between two places the foot profile reaches",
        ));
    }
    let route = pick_route(v, route_index, bad)?;
    for (li, si, s) in steps_of(route) {
        let at = format!("routes[{route_index}].legs[{li}].steps[{si}]");
        let wrong = |field: &str, seen: &Value, expected: &str| {
            bad(
                Problem::value(format!("{at}.{field}"), seen, expected),
                "save the OSRM response as it came",
            )
        };
        let m = s
            .get("maneuver")
            .ok_or_else(|| wrong("maneuver", &Value::Null, "an object"))?;
        let kind = m.get("type").and_then(Value::as_str).ok_or_else(|| {
            wrong(
                "maneuver.type",
                m.get("type").unwrap_or(&Value::Null),
                "a string",
            )
        })?;
        let modifier = m.get("modifier").and_then(Value::as_str);
        if kind == "arrive" {
            // OSRM ends each leg with a zero-length step at the waypoint; Google has none, and
            // the last step's action is to arrive either way (`upcoming`). An intermediate one
            // kept would read as arriving at a waypoint the walker passes.
            continue;
        }
        let loc = m.get("location").unwrap_or(&Value::Null);
        let start = lon_lat(loc)
            .ok_or_else(|| wrong("maneuver.location", loc, "[longitude, latitude] in degrees"))?;
        let path = match s.get("geometry") {
            Some(Value::String(text)) => decode(text).map_err(|err| {
                bad(
                    Problem::value_noted(
                        format!("{at}.geometry"),
                        "malformed",
                        err.to_string(),
                        "an encoded polyline (precision 5)",
                    ),
                    "request the route with the default geometries=polyline",
                )
            })?,
            Some(g @ Value::Object(_)) => geojson_path(g).ok_or_else(|| {
                wrong(
                    "geometry.coordinates",
                    g,
                    "[[longitude, latitude], ...] in degrees",
                )
            })?,
            _ => Vec::new(),
        };
        let end = path.last().copied().unwrap_or(start);
        let number = |field: &str| -> Result<f64> {
            match s.get(field) {
                None => Ok(0.0),
                Some(x) => x
                    .as_f64()
                    .filter(|d| *d >= 0.0 && d.is_finite())
                    .ok_or_else(|| wrong(field, x, "a number ≥ 0")),
            }
        };
        let (distance_m, duration_s) = (number("distance")?, number("duration")?);
        let maneuver = match modifier {
            Some(md) => format!("{kind} {md}"),
            None => kind.to_string(),
        };
        let name = s.get("name").and_then(Value::as_str).unwrap_or_default();
        let instructions = if name.is_empty() {
            maneuver.clone()
        } else {
            format!("{maneuver} onto {name}")
        };
        push_classified(
            r,
            start,
            end,
            path,
            Some(maneuver),
            classify(kind, modifier),
            (distance_m, duration_s),
            instructions,
        );
    }
    Ok(())
}

/// `[longitude, latitude]` in degrees.
fn lon_lat(v: &Value) -> Option<LatLon> {
    let a = v.as_array()?;
    let (lon, lat) = (a.first()?.as_f64()?, a.get(1)?.as_f64()?);
    ((-90.0..=90.0).contains(&lat) && (-180.0..=180.0).contains(&lon))
        .then_some(LatLon { lat, lon })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_documented_type_and_modifier_has_a_class() {
        use WalkClass::*;
        for kind in [
            "turn",
            "new name",
            "depart",
            "arrive",
            "merge",
            "on ramp",
            "off ramp",
            "fork",
            "end of road",
            "continue",
            "roundabout",
            "rotary",
            "roundabout turn",
            "notification",
            "exit roundabout",
            "exit rotary",
        ] {
            assert!(!classify(kind, None).1, "{kind}");
        }
        assert_eq!(classify("turn", Some("left")).0, TurnLeft);
        assert_eq!(classify("turn", Some("sharp right")).0, TurnSharpRight);
        assert_eq!(classify("fork", Some("slight left")).0, TurnSlightLeft);
        assert_eq!(classify("end of road", Some("right")).0, TurnRight);
        assert_eq!(classify("continue", Some("straight")).0, Straight);
        assert_eq!(classify("turn", Some("uturn")).0, Other);
        assert_eq!(classify("roundabout", Some("left")).0, Other);
        assert_eq!(classify("arrive", None).0, Arrive);
        assert_eq!(classify("depart", Some("right")).0, Straight);
        assert_eq!(classify("teleport", None), (Other, true));
    }
}
