//! Google's encoded polyline format (precision 1e-5), as in the Directions API's
//! `polyline.points`.

/// A point in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatLon {
    pub lat: f64,
    pub lon: f64,
}

/// Why a polyline does not decode, and at which character (1-based) or point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolylineError {
    #[error("ends inside a number at character {at}")]
    EndsInsideNumber { at: usize },
    #[error("character {at} ({ch:?}) is not in the polyline alphabet")]
    NotInAlphabet { at: usize, ch: char },
    #[error("number too long at character {at}")]
    NumberTooLong { at: usize },
    #[error("a latitude without its longitude at character {at}")]
    NoLongitude { at: usize },
    #[error("point {point} ({lat}, {lon}) is outside the globe")]
    OutsideGlobe { point: usize, lat: f64, lon: f64 },
}

/// Decodes an encoded polyline. Errors say at which character the encoding breaks.
///
/// (The `polyline` crate was considered: its 0.11 decoder accepts a polyline that ends inside a
/// number, and bytes above `~`, both of which this one refuses.)
pub fn decode(s: &str) -> Result<Vec<LatLon>, PolylineError> {
    let bytes = s.as_bytes();
    let mut i = 0;
    let next = |i: &mut usize| -> Result<i64, PolylineError> {
        let (mut shift, mut result) = (0u32, 0i64);
        loop {
            let Some(&b) = bytes.get(*i) else {
                return Err(PolylineError::EndsInsideNumber { at: *i + 1 });
            };
            if !(63..=126).contains(&b) {
                return Err(PolylineError::NotInAlphabet {
                    at: *i + 1,
                    ch: b as char,
                });
            }
            if shift > 30 {
                return Err(PolylineError::NumberTooLong { at: *i + 1 });
            }
            let chunk = (b - 63) as i64;
            result |= (chunk & 0x1f) << shift;
            shift += 5;
            *i += 1;
            if chunk < 0x20 {
                break;
            }
        }
        Ok(if result & 1 == 1 {
            !(result >> 1)
        } else {
            result >> 1
        })
    };
    let (mut lat, mut lon) = (0i64, 0i64);
    let mut out = Vec::new();
    while i < bytes.len() {
        lat += next(&mut i)?;
        if i >= bytes.len() {
            return Err(PolylineError::NoLongitude { at: i });
        }
        lon += next(&mut i)?;
        let p = LatLon {
            lat: lat as f64 * 1e-5,
            lon: lon as f64 * 1e-5,
        };
        if !(-90.0..=90.0).contains(&p.lat) || !(-180.0..=180.0).contains(&p.lon) {
            return Err(PolylineError::OutsideGlobe {
                point: out.len() + 1,
                lat: p.lat,
                lon: p.lon,
            });
        }
        out.push(p);
    }
    Ok(out)
}

/// Encodes points (rounded to 1e-5 degrees) as a polyline.
pub fn encode(points: &[LatLon]) -> String {
    let mut out = String::new();
    let (mut plat, mut plon) = (0i64, 0i64);
    let put = |v: i64, out: &mut String| {
        let mut u = if v < 0 { !(v << 1) } else { v << 1 };
        while u >= 0x20 {
            out.push((((u & 0x1f) | 0x20) as u8 + 63) as char);
            u >>= 5;
        }
        out.push((u as u8 + 63) as char);
    };
    for p in points {
        let (lat, lon) = ((p.lat * 1e5).round() as i64, (p.lon * 1e5).round() as i64);
        put(lat - plat, &mut out);
        put(lon - plon, &mut out);
        (plat, plon) = (lat, lon);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_round_trips_and_matches_google() {
        let pts = [
            LatLon {
                lat: 38.5,
                lon: -120.2,
            },
            LatLon {
                lat: 40.7,
                lon: -120.95,
            },
            LatLon {
                lat: 43.252,
                lon: -126.453,
            },
        ];
        assert_eq!(encode(&pts), "_p~iF~ps|U_ulLnnqC_mqNvxq`@");
        let back = decode(&encode(&pts)).unwrap();
        assert_eq!(back.len(), 3);
    }

    #[test]
    fn googles_documented_example() {
        // developers.google.com/maps/documentation/utilities/polylinealgorithm
        let p = decode("_p~iF~ps|U_ulLnnqC_mqNvxq`@").unwrap();
        let want = [(38.5, -120.2), (40.7, -120.95), (43.252, -126.453)];
        assert_eq!(p.len(), 3);
        for (got, (lat, lon)) in p.iter().zip(want) {
            assert!(
                (got.lat - lat).abs() < 1e-9 && (got.lon - lon).abs() < 1e-9,
                "{got:?}"
            );
        }
    }

    #[test]
    fn empty_is_no_points() {
        assert_eq!(decode("").unwrap(), vec![]);
    }

    #[test]
    fn malformed() {
        assert_eq!(
            decode("_p~iF~ps|"),
            Err(PolylineError::EndsInsideNumber { at: 10 })
        );
        assert_eq!(decode("_p~iF"), Err(PolylineError::NoLongitude { at: 5 }));
        assert_eq!(
            decode("_p~iF~ps|U\u{7f}"),
            Err(PolylineError::NotInAlphabet {
                at: 11,
                ch: '\u{7f}'
            })
        );
        let e = decode("ab cd").unwrap_err();
        assert_eq!(e, PolylineError::NotInAlphabet { at: 3, ch: ' ' });
        assert!(e.to_string().contains("character 3"), "{e}");
    }
}
