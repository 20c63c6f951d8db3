//! CF time units: `<unit> since <date-time>`, with unit one of seconds (`s`, `sec`,
//! `secs`, `second`, `seconds`), minutes (`min`, `mins`, `minute`, `minutes`), hours
//! (`h`, `hr`, `hrs`, `hour`, `hours`) or days (`d`, `day`, `days`), and the date-time
//! as [`crate::geo::Epoch`] parses it (`1950-01-01`, `1970-01-01 00:00:00`,
//! `2026-12-14T10:00:00Z`, …). Calendars `standard`, `gregorian` and
//! `proleptic_gregorian` are accepted (identical after 1582); others are refused.
use crate::geo::parse_datetime;

/// Parsed time units: `unix = reference + value · seconds_per_unit`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CfTimeUnits {
    pub seconds_per_unit: f64,
    /// Unix seconds of the reference date.
    pub reference: f64,
}

impl CfTimeUnits {
    pub fn parse(units: &str) -> Result<Self, String> {
        let u = units.trim();
        let (unit, since) = u
            .split_once(" since ")
            .ok_or_else(|| format!("time units `{u}` are not `<unit> since <date>`"))?;
        let seconds_per_unit = match unit.trim().to_ascii_lowercase().as_str() {
            "s" | "sec" | "secs" | "second" | "seconds" => 1.0,
            "min" | "mins" | "minute" | "minutes" => 60.0,
            "h" | "hr" | "hrs" | "hour" | "hours" => 3600.0,
            "d" | "day" | "days" => 86_400.0,
            other => {
                return Err(format!(
                    "time units `{u}`: unit `{other}` is not seconds, minutes, hours or days"
                ))
            }
        };
        let reference =
            parse_datetime(since).map_err(|e| format!("time units `{u}`: reference date {e}"))?;
        Ok(Self {
            seconds_per_unit,
            reference,
        })
    }

    /// Unix seconds of a value in these units.
    pub fn to_unix(&self, value: f64) -> f64 {
        self.reference + value * self.seconds_per_unit
    }
}

/// Whether a CF `calendar` attribute is one we convert exactly.
pub fn calendar_supported(calendar: &str) -> bool {
    matches!(
        calendar.trim().to_ascii_lowercase().as_str(),
        "standard" | "gregorian" | "proleptic_gregorian"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units() {
        let u = CfTimeUnits::parse("hours since 1950-01-01 00:00:00").unwrap();
        assert_eq!(u.seconds_per_unit, 3600.0);
        assert_eq!(u.to_unix(0.0), -631_152_000.0);
        let d = CfTimeUnits::parse("days since 1970-01-01").unwrap();
        assert_eq!(d.to_unix(1.5), 129_600.0);
        assert!(CfTimeUnits::parse("fortnights since 1970-01-01").is_err());
        assert!(CfTimeUnits::parse("seconds").is_err());
        assert!(CfTimeUnits::parse("seconds since noon").is_err());
    }
}
