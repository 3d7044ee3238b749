//! Absolute times: Unix seconds as f64 throughout the library, checked against one
//! plausibility window, parsed from a number or RFC 3339, and shown in RFC 3339 (chrono).
//!
//! f64 Unix seconds keep better than a microsecond until the year 2106, which the readers rely
//! on (they round nanosecond clocks to microseconds before converting).

use chrono::{DateTime, SecondsFormat, Utc};
use std::ops::Range;

/// Unix seconds that can be a recording's time: from 1973-03-03 (1e8 s) to 5138-11-16 (1e11
/// s). A time below is relative (seconds since the start); one above is milliseconds or
/// nanoseconds read as seconds.
pub const PLAUSIBLE_S: Range<f64> = 1.0e8..1.0e11;

/// `t` (Unix seconds) lies in [`PLAUSIBLE_S`].
pub fn plausible(t: f64) -> bool {
    PLAUSIBLE_S.contains(&t)
}

/// A time that is not one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimeError {
    #[error("{seen:?} is neither Unix seconds nor an RFC 3339 time (e.g. 2023-11-14T22:13:20.5Z)")]
    NotATime { seen: String },
    #[error("{seen} is not a Unix time in seconds between 1973 and 5138{hint}")]
    Implausible { seen: f64, hint: &'static str },
}

/// What a value outside the window probably is.
fn hint(t: f64) -> &'static str {
    if t < PLAUSIBLE_S.start {
        ": it looks relative (seconds since the start)"
    } else if t.is_finite() {
        ": it looks like milliseconds or nanoseconds"
    } else {
        ""
    }
}

/// `t` if it is plausible Unix seconds, else the typed error.
pub fn check(t: f64) -> Result<f64, TimeError> {
    if plausible(t) {
        Ok(t)
    } else {
        Err(TimeError::Implausible {
            seen: t,
            hint: hint(t),
        })
    }
}

/// Nanoseconds since the epoch as Unix seconds, to the microsecond (the precision f64 keeps),
/// when plausible.
pub fn from_ns(ns: i64) -> Option<f64> {
    let t = (ns / 1000) as f64 / 1e6;
    plausible(t).then_some(t)
}

/// Unix seconds as nanoseconds since the epoch, to the microsecond (the precision f64 keeps at
/// today's times), for the `timestamp` columns: `from_ns(to_ns(t)) == t` to the microsecond.
pub fn to_ns(t: f64) -> i64 {
    (t * 1e6).round() as i64 * 1000
}

/// Milliseconds since the epoch as Unix seconds, when plausible.
pub fn from_ms(ms: u64) -> Option<f64> {
    let t = ms as f64 / 1e3;
    plausible(t).then_some(t)
}

/// A time the user gives: Unix seconds (`1700000000.5`) or RFC 3339
/// (`2023-11-14T22:13:20.5Z`, `2023-11-14T23:13:20.5+01:00`); checked against [`PLAUSIBLE_S`].
pub fn parse(s: &str) -> Result<f64, TimeError> {
    let s = s.trim();
    if let Ok(t) = s.parse::<f64>() {
        return check(t);
    }
    let d = DateTime::parse_from_rfc3339(s).map_err(|_| TimeError::NotATime { seen: s.into() })?;
    check(d.timestamp() as f64 + f64::from(d.timestamp_subsec_nanos()) / 1e9)
}

/// `t` (Unix seconds) in RFC 3339, UTC, to the millisecond: `2023-11-14T22:13:20.500Z`. A time
/// chrono cannot represent is shown as the number.
pub fn rfc3339(t: f64) -> String {
    let secs = t.floor();
    let nanos = ((t - secs) * 1e9).round().min(999_999_999.0) as u32;
    match DateTime::<Utc>::from_timestamp(secs as i64, nanos).filter(|_| t.is_finite()) {
        Some(d) => d.to_rfc3339_opts(SecondsFormat::Millis, true),
        None => format!("{t}"),
    }
}

/// `t` as Unix seconds with its RFC 3339 form, for messages: `1700000000.5 (2023-11-14T22:13:20.500Z)`.
pub fn show(t: f64) -> String {
    if plausible(t) {
        format!("{t} ({})", rfc3339(t))
    } else {
        format!("{t}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_ns_keeps_the_microsecond_and_round_trips() {
        assert_eq!(to_ns(1_700_000_000.5), 1_700_000_000_500_000_000);
        assert_eq!(to_ns(1_700_000_000.123_456_2), 1_700_000_000_123_456_000);
        let t = 1_723_456_789.250_001;
        assert_eq!(from_ns(to_ns(t)), Some(1_723_456_789.250_001));
    }

    #[test]
    fn numbers_and_rfc3339_parse_to_the_same_unix_seconds() {
        assert_eq!(parse("1700000000.5"), Ok(1_700_000_000.5));
        assert_eq!(parse("2023-11-14T22:13:20.5Z"), Ok(1_700_000_000.5));
        assert_eq!(
            parse(" 2023-11-14T23:13:20.500+01:00 "),
            Ok(1_700_000_000.5)
        );
        assert_eq!(rfc3339(1_700_000_000.5), "2023-11-14T22:13:20.500Z");
        assert_eq!(
            show(1_700_000_000.25),
            "1700000000.25 (2023-11-14T22:13:20.250Z)"
        );
    }

    #[test]
    fn implausible_times_say_what_they_look_like() {
        let e = parse("12.5").unwrap_err().to_string();
        assert!(e.contains("looks relative"), "{e}");
        let e = parse("1700000000500").unwrap_err().to_string();
        assert!(e.contains("milliseconds or nanoseconds"), "{e}");
        let e = parse("yesterday").unwrap_err().to_string();
        assert!(e.contains("\"yesterday\" is neither"), "{e}");
        assert!(parse("NaN").is_err() && parse("inf").is_err());
        assert_eq!(
            from_ns(1_700_000_000_123_456_789),
            Some(1_700_000_000.123_456)
        );
        assert_eq!(from_ms(1_700_000_000_123), Some(1_700_000_000.123));
        assert_eq!(from_ns(1_700_000_000), None);
        assert_eq!(from_ms(1_700_000_000), None);
    }
}
