//! The session log, JSON lines: every input event as it was consumed (received
//! datagrams with their wall arrival time and link verdict, clock ticks, and the
//! planner's outcome when it stopped on its time budget) and every decision with its
//! outcome. `replay` reads back the inputs; the decisions are for people.
//!
//! Datagrams are stored as hex so that replay decodes the very same bytes; numbers
//! that replay needs are integers (ms, area indices, f64 bit patterns), never decimal
//! floats, so reading the log back is exact.
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::link::Verdict;

/// An input of the session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "ev", rename_all = "snake_case")]
pub enum Event {
    /// A datagram on link `link` (the vehicle's index in `[[live.vehicles]]`).
    Packet {
        wall_ms: u64,
        link: usize,
        verdict: Verdict,
        hex: String,
    },
    /// Time passes (wall ms since the session started).
    Tick { wall_ms: u64 },
    /// The link is closed (the run ends): nothing more can arrive late, so the
    /// observer takes every node up to the last time heard.
    End { wall_ms: u64 },
}

/// The planner's answer at one replan, recorded so that replay can reuse a
/// budget-limited plan (see [`super::replay`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlanRecord {
    /// Replan index (0, 1, … at `t = k D_t`).
    pub k: usize,
    /// `PlanStatus::name()`.
    pub status: String,
    /// `Feasible { gap }` as f64 bits.
    #[serde(default)]
    pub gap_bits: Option<u64>,
    /// Did the solve stop on its time budget (`feasible` or `timed_out`)?
    pub budget_limited: bool,
    /// The inner solver's plans (before the receding-horizon fallbacks).
    pub plans: Vec<Vec<(usize, usize)>>,
}

/// The first line: what replay needs besides the events.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// `spillsense` version that wrote the log.
    pub version: String,
    /// The full resolved scenario (`Scenario::to_toml`).
    pub scenario_toml: String,
    /// UTC start of the live run, Unix s (the `history` of the NetCDF outputs).
    #[serde(default)]
    pub started_unix_s: u64,
}

/// One line of the log.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Line {
    Header { header: Header },
    Event(Event),
    Plan { plan: PlanRecord },
    Decision { decision: serde_json::Value },
}

/// Appends lines to `log.jsonl`, flushed after every line so that a crash loses nothing
/// that was consumed.
pub struct LogWriter {
    file: std::io::BufWriter<std::fs::File>,
}

impl LogWriter {
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(Self {
            file: std::io::BufWriter::new(std::fs::File::create(path)?),
        })
    }

    pub fn write(&mut self, line: &Line) -> std::io::Result<()> {
        let text = serde_json::to_string(line).map_err(std::io::Error::other)?;
        self.file.write_all(text.as_bytes())?;
        self.file.write_all(b"\n")?;
        self.file.flush()
    }
}

/// Every line of a log; an error names the line number.
pub fn read_log(path: &Path) -> Result<Vec<Line>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| format!("{}:{}: {e}", path.display(), i + 1))
        })
        .collect()
}

pub fn to_hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Bytes from hex digits: the logged packets' encoding, shared with the signing key
/// file's.
pub use crate::scenario::live_spec::from_hex;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trips_and_refuses_junk() {
        let b = [0u8, 1, 0xfd, 0xff];
        assert_eq!(from_hex(&to_hex(&b)).as_deref(), Some(&b[..]));
        assert_eq!(from_hex("abc"), None);
        assert_eq!(from_hex("zz"), None);
    }

    #[test]
    fn lines_round_trip() {
        let l = Line::Event(Event::Packet {
            wall_ms: 5,
            link: 1,
            verdict: Verdict::BadSignature,
            hex: "fd00".into(),
        });
        let s = serde_json::to_string(&l).unwrap();
        match serde_json::from_str::<Line>(&s).unwrap() {
            Line::Event(e) => assert_eq!(Line::Event(e).to_string_for_test(), s),
            other => panic!("{other:?}"),
        }
    }

    impl Line {
        fn to_string_for_test(&self) -> String {
            serde_json::to_string(self).unwrap()
        }
    }
}
