//! Absolute time: the scenario epoch (scenario `t = 0`) and ISO 8601 / CF date parsing.
//!
//! Accepted date-times (proleptic Gregorian, UTC unless an offset is given):
//! `YYYY-MM-DD`, `YYYY-MM-DDTHH:MM[:SS[.fff]]`, the same with a space instead of `T`,
//! followed optionally by `Z`, `UTC`, `GMT` or an offset `±HH[:MM]` (a space before
//! the zone is allowed, as CF time units often have one). Month and day may have one
//! digit (`1950-1-1`, as in some CF files). Leap seconds are not represented.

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

    /// `YYYY-MM-DD HH:MM:SS[.fff]` (UTC), the form CF time units use.
    pub fn to_cf_string(&self) -> String {
        let whole = self.unix_seconds.floor();
        let frac = self.unix_seconds - whole;
        let w = whole as i64;
        let days = w.div_euclid(86_400);
        let sod = w.rem_euclid(86_400);
        let (y, m, d) = civil_from_days(days);
        let base = format!(
            "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}",
            sod / 3600,
            (sod / 60) % 60,
            sod % 60
        );
        if frac > 0.0 {
            let f = format!("{frac:.6}");
            format!("{base}{}", f.trim_start_matches('0').trim_end_matches('0'))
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

fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

fn days_in_month(y: i64, m: u32) -> u32 {
    match m {
        2 if (y % 4 == 0 && y % 100 != 0) || y % 400 == 0 => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

fn number<T: std::str::FromStr>(s: &str, what: &str, text: &str) -> Result<T, String> {
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!("`{text}`: bad {what} `{s}`"));
    }
    s.parse().map_err(|_| format!("`{text}`: bad {what} `{s}`"))
}

/// Seconds since the Unix epoch of an ISO 8601 / CF date-time.
pub fn parse_datetime(text: &str) -> Result<f64, String> {
    let t = text.trim();
    let (date, rest) = match t.find(['T', 't', ' ']) {
        Some(i) => (&t[..i], t[i + 1..].trim_start()),
        None => (t, ""),
    };
    let mut parts = date.splitn(3, '-');
    let (ys, ms, ds) = match (parts.next(), parts.next(), parts.next()) {
        (Some(y), Some(m), Some(d)) => (y, m, d),
        _ => return Err(format!("`{text}`: expected a date YYYY-MM-DD")),
    };
    let y: i64 = number(ys, "year", text)?;
    let m: u32 = number(ms, "month", text)?;
    let d: u32 = number(ds, "day", text)?;
    if !(1..=12).contains(&m) || d == 0 || d > days_in_month(y, m) {
        return Err(format!("`{text}`: no such date {y}-{m}-{d}"));
    }
    // Split the clock from the zone.
    let zone_at = rest
        .find(|c: char| c == 'Z' || c == 'z' || c == '+' || c == '-' || c.is_ascii_alphabetic())
        .unwrap_or(rest.len());
    let (clock, zone) = (rest[..zone_at].trim(), rest[zone_at..].trim());
    let mut secs = 0.0;
    if !clock.is_empty() {
        let f: Vec<&str> = clock.split(':').collect();
        if f.len() < 2 || f.len() > 3 {
            return Err(format!("`{text}`: expected a time HH:MM[:SS]"));
        }
        let hh: u32 = number(f[0], "hour", text)?;
        let mm: u32 = number(f[1], "minute", text)?;
        let ss: f64 = match f.get(2) {
            None => 0.0,
            Some(s) => {
                let (w, frac) = s.split_once('.').unwrap_or((s, ""));
                let w: u32 = number(w, "second", text)?;
                let fr = if frac.is_empty() {
                    0.0
                } else {
                    number::<u64>(frac, "fraction of a second", text)?;
                    format!("0.{frac}").parse::<f64>().unwrap_or(0.0)
                };
                w as f64 + fr
            }
        };
        if hh > 24 || mm > 59 || ss >= 61.0 {
            return Err(format!("`{text}`: no such time {clock}"));
        }
        secs = hh as f64 * 3600.0 + mm as f64 * 60.0 + ss;
    }
    let offset = match zone {
        "" | "Z" | "z" | "UTC" | "utc" | "GMT" => 0.0,
        z if z.starts_with('+') || z.starts_with('-') => {
            let sign = if z.starts_with('-') { -1.0 } else { 1.0 };
            let body = z[1..].replace(':', "");
            let (h, m) = match body.len() {
                1 | 2 => (body.as_str(), "0"),
                4 => (&body[..2], &body[2..]),
                _ => return Err(format!("`{text}`: bad UTC offset `{z}`")),
            };
            let h: u32 = number(h, "offset hours", text)?;
            let m: u32 = number(m, "offset minutes", text)?;
            sign * (h as f64 * 3600.0 + m as f64 * 60.0)
        }
        z => {
            return Err(format!(
                "`{text}`: unknown time zone `{z}` (use Z or ±HH:MM)"
            ))
        }
    };
    Ok(days_from_civil(y, m, d) as f64 * 86_400.0 + secs - offset)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_dates() {
        assert_eq!(parse_datetime("1970-01-01T00:00:00Z").unwrap(), 0.0);
        assert_eq!(parse_datetime("2000-03-01").unwrap(), 951_868_800.0);
        assert_eq!(
            parse_datetime("2026-12-14 10:00:00").unwrap(),
            parse_datetime("2026-12-14T11:00:00+01:00").unwrap()
        );
        assert_eq!(
            parse_datetime("1950-1-1 00:00:00.0 UTC").unwrap(),
            -631_152_000.0
        );
        assert!(parse_datetime("2026-02-30").is_err());
        assert!(parse_datetime("yesterday").is_err());
        let e = Epoch::parse("2026-12-14T10:00:00.5Z").unwrap();
        assert_eq!(e.to_iso8601(), "2026-12-14T10:00:00.5Z");
        assert_eq!(Epoch::parse(&e.to_cf_string()).unwrap(), e);
    }
}
