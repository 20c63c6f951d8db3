//! Absolute time: the scenario epoch (scenario `t = 0`) and ISO 8601 / CF date parsing,
//! with `jiff` doing the calendar.
//!
//! Accepted date-times (proleptic Gregorian, UTC unless an offset is given):
//! `YYYY-MM-DD`, `YYYY-MM-DDTHH:MM[:SS[.fffffffff]]`, the same with a space instead of
//! `T`, followed optionally by `Z`, `UTC`, `GMT` or an offset `±HH`, `±HHMM` or
//! `±HH:MM` (a space before the zone is allowed, as CF time units often have one).
//! Month and day may have one digit (`1950-1-1`, as in some CF files). Leap seconds are
//! not represented.
use jiff::civil::DateTime;
use jiff::tz::{Offset, TimeZone};
use jiff::Timestamp;

/// Seconds since 1970-01-01T00:00:00Z.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
pub struct Epoch {
    pub unix_seconds: f64,
}

impl Epoch {
    /// Parse an ISO 8601 date-time (see the module docs); the error says what is wrong.
    pub fn parse(text: &str) -> Result<Self, String> {
        parse_datetime(text).map(|unix_seconds| Self { unix_seconds })
    }

    /// Scenario seconds (relative to this epoch) of an absolute time.
    pub fn scenario_seconds(&self, unix_seconds: f64) -> f64 {
        unix_seconds - self.unix_seconds
    }

    /// `YYYY-MM-DD HH:MM:SS[.ffffff]` (UTC), the form CF time units use; the fraction
    /// is rounded to microseconds and left out when zero.
    pub fn to_cf_string(&self) -> String {
        let whole = self.unix_seconds.floor();
        let mut micros = ((self.unix_seconds - whole) * 1e6).round() as i64;
        let mut secs = whole as i64;
        if micros >= 1_000_000 {
            secs += 1;
            micros -= 1_000_000;
        }
        let Ok(ts) = Timestamp::new(secs, micros as i32 * 1000) else {
            return format!("{} seconds since 1970-01-01", self.unix_seconds);
        };
        let dt = TimeZone::UTC.to_datetime(ts);
        let base = dt.strftime("%Y-%m-%d %H:%M:%S").to_string();
        if micros > 0 {
            let f = format!("{:06}", micros);
            format!("{base}.{}", f.trim_end_matches('0'))
        } else {
            base
        }
    }

    /// ISO 8601 with `T` and `Z`.
    pub fn to_iso8601(&self) -> String {
        let s = self.to_cf_string();
        format!("{}Z", s.replacen(' ', "T", 1))
    }
}

/// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's algorithm).
pub fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m as i64 + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Zero-pad a one-digit month or day (`1950-1-1` → `1950-01-01`), as `jiff` wants ISO's
/// two digits.
fn pad_date(date: &str) -> String {
    let mut parts: Vec<String> = date.split('-').map(str::to_string).collect();
    // Only "Y-M-D" with a year not starting with a sign.
    if parts.len() == 3 {
        for p in &mut parts[1..] {
            if p.len() == 1 && p.bytes().all(|b| b.is_ascii_digit()) {
                *p = format!("0{p}");
            }
        }
    }
    parts.join("-")
}

/// The UTC offset of a zone designator: empty, `Z`, `UTC`, `GMT`, `±HH[[:]MM]`.
fn parse_zone(zone: &str, text: &str) -> Result<Offset, String> {
    match zone {
        "" | "Z" | "z" | "UTC" | "utc" | "GMT" | "gmt" => return Ok(Offset::UTC),
        _ => {}
    }
    let Some(body) = zone.strip_prefix(['+', '-']) else {
        return Err(format!(
            "`{text}`: unknown time zone `{zone}` (use Z, UTC or an offset ±HH:MM)"
        ));
    };
    let digits = match body.split_once(':') {
        Some((h, m)) if h.len() == 2 && m.len() == 2 => format!("{h}{m}"),
        Some(_) => String::new(),
        None => body.to_string(),
    };
    let ok = digits.bytes().all(|b| b.is_ascii_digit()) && matches!(digits.len(), 1 | 2 | 4);
    if !ok {
        return Err(format!(
            "`{text}`: bad UTC offset `{zone}` (expected ±HH, ±HHMM or ±HH:MM)"
        ));
    }
    let (h, m) = digits.split_at(digits.len().min(2));
    let (h, m): (i32, i32) = (h.parse().unwrap_or(0), m.parse().unwrap_or(0));
    if h > 23 || m > 59 {
        return Err(format!("`{text}`: UTC offset `{zone}` out of range"));
    }
    let sign = if zone.starts_with('-') { -1 } else { 1 };
    Offset::from_seconds(sign * (h * 3600 + m * 60))
        .map_err(|e| format!("`{text}`: UTC offset `{zone}`: {e}"))
}

/// Seconds since the Unix epoch of an ISO 8601 / CF date-time (see the module docs);
/// the error quotes the text and says what is wrong.
pub fn parse_datetime(text: &str) -> Result<f64, String> {
    let t = text.trim();
    if t.is_empty() {
        return Err("empty date-time: expected YYYY-MM-DD[THH:MM[:SS]][Z|±HH:MM]".into());
    }
    let (date, rest) = match t.find(['T', 't', ' ']) {
        Some(i) => (&t[..i], t[i + 1..].trim_start()),
        None => (t, ""),
    };
    if date.split('-').count() != 3 {
        return Err(format!("`{text}`: expected a date YYYY-MM-DD"));
    }
    // Split the clock from the zone.
    let zone_at = rest
        .find(|c: char| c == '+' || c == '-' || c.is_ascii_alphabetic())
        .unwrap_or(rest.len());
    let (clock, zone) = (rest[..zone_at].trim(), rest[zone_at..].trim());
    let offset = parse_zone(zone, text)?;
    let clock = if clock.is_empty() { "00:00" } else { clock };
    let civil = format!("{}T{clock}", pad_date(date));
    let dt: DateTime = civil.parse().map_err(|e| format!("`{text}`: {e}"))?;
    let ts = offset
        .to_timestamp(dt)
        .map_err(|e| format!("`{text}`: {e}"))?;
    Ok(ts.as_second() as f64 + f64::from(ts.subsec_nanosecond()) * 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::CfTimeUnits;

    /// 2000-01-01T00:00:00Z, a well-known Unix time (10 957 days after 1970).
    const Y2K: f64 = 946_684_800.0;

    #[test]
    fn known_dates() {
        assert_eq!(parse_datetime("1970-01-01T00:00:00Z").unwrap(), 0.0);
        assert_eq!(parse_datetime("2000-01-01").unwrap(), Y2K);
        // 2000 is a leap year: Jan (31) + Feb (29) days after Y2K.
        assert_eq!(parse_datetime("2000-03-01").unwrap(), Y2K + 60.0 * 86_400.0);
        assert_eq!(
            parse_datetime("2026-12-14 10:00:00").unwrap(),
            parse_datetime("2026-12-14T11:00:00+01:00").unwrap()
        );
        // 1950 → 1970: 20 years with 5 leap days.
        assert_eq!(
            parse_datetime("1950-1-1 00:00:00.0 UTC").unwrap(),
            -(20.0 * 365.0 + 5.0) * 86_400.0
        );
        let e = Epoch::parse("2026-12-14T10:00:00.5Z").unwrap();
        assert_eq!(e.to_iso8601(), "2026-12-14T10:00:00.5Z");
        assert_eq!(Epoch::parse(&e.to_cf_string()).unwrap(), e);
        assert_eq!(
            Epoch { unix_seconds: Y2K }.to_cf_string(),
            "2000-01-01 00:00:00"
        );
    }

    #[test]
    fn time_zones_and_fractions() {
        let h = 3600.0;
        for (text, want) in [
            ("2000-01-01T00:00:00Z", Y2K),
            ("2000-01-01T00:00:00z", Y2K),
            ("2000-01-01 00:00:00 GMT", Y2K),
            // Local 02:00 at +02:00 is midnight UTC.
            ("2000-01-01T02:00:00+02:00", Y2K),
            ("2000-01-01T02:00+02", Y2K),
            // Local 1999-12-31 18:30 at −05:30 is midnight UTC.
            ("1999-12-31T18:30:00-0530", Y2K),
            ("1999-12-31 18:30:00 -05:30", Y2K),
            ("2000-01-01T00:00:00.25Z", Y2K + 0.25),
            ("2000-01-01T01:00:00.000001+01:00", Y2K + 1e-6),
            ("2000-01-01T00:00:07.123456789Z", Y2K + 7.123_456_789),
            ("2000-01-01T10:30", Y2K + 10.5 * h),
        ] {
            let got = parse_datetime(text).unwrap_or_else(|e| panic!("{e}"));
            // An f64 near 1e9 s resolves about 1.2e-7 s, so the sums above round to
            // within 2.5e-7 of the exact instant.
            assert!((got - want).abs() < 2.5e-7, "{text}: {got} vs {want}");
        }
    }

    #[test]
    fn errors_say_what_is_wrong() {
        let err = |t: &str| parse_datetime(t).unwrap_err();
        // jiff's own message says which part is out of range.
        let e = err("2026-02-30");
        assert!(e.starts_with("`2026-02-30`: ") && e.contains("day"), "{e}");
        let e = err("2026-13-01");
        assert!(e.contains("month"), "{e}");
        let e = err("2026-01-01T25:00");
        assert!(e.contains("hour"), "{e}");
        assert!(err("yesterday").contains("expected a date YYYY-MM-DD"));
        assert!(err("2026-01-01T10:00 CET").contains("unknown time zone `CET`"));
        assert!(err("2026-01-01T10:00+5:3").contains("bad UTC offset `+5:3`"));
        assert!(err("2026-01-01T10:00+25:00").contains("out of range"));
        assert!(err("").contains("empty"));
    }

    #[test]
    fn cf_time_units() {
        // Date-only reference: midnight UTC.
        let d = CfTimeUnits::parse("days since 1950-01-01").unwrap();
        assert_eq!(d.seconds_per_unit, 86_400.0);
        assert_eq!(d.to_unix(0.0), -7305.0 * 86_400.0);
        // 1950-01-01 + 18 262 days = 2000-01-01 (50 years, 12 leap days).
        assert_eq!(d.to_unix(18_262.0), Y2K);
        let h = CfTimeUnits::parse("hours since 2000-01-01 02:00:00 +02:00").unwrap();
        assert_eq!(h.to_unix(1.5), Y2K + 5400.0);
        let s = CfTimeUnits::parse("seconds since 1999-12-31T18:30:00.5-0530").unwrap();
        assert_eq!(s.to_unix(-0.5), Y2K);
        let e = CfTimeUnits::parse("days since 1950-02-30").unwrap_err();
        assert!(e.contains("reference date") && e.contains("day"), "{e}");
    }
}
