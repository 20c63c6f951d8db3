//! `spillsense replay LOG --out DIR`: the live run again from its log alone. The header
//! gives the scenario; the events are fed to a fresh [`Session`] in their order; the
//! planner's recorded outcomes are reused when the solve stopped on its time budget and
//! re-computed and compared otherwise ([`super::replan`]). The run directory it writes
//! is byte for byte the one `live` wrote.
use std::path::Path;

use super::log::{read_log, Line};
use super::session::Session;
use crate::scenario::Scenario;

/// What a replay did.
pub struct ReplayReport {
    pub session: Session,
    pub events: usize,
    /// Replans whose re-computed plan differed from the recorded one.
    pub diverged: Vec<usize>,
    /// Budget-limited plans taken from the log.
    pub reused: usize,
}

pub fn replay(log: &Path, out: &Path) -> Result<ReplayReport, String> {
    let lines = read_log(log)?;
    let header = lines
        .iter()
        .find_map(|l| match l {
            Line::Header { header } => Some(header.clone()),
            _ => None,
        })
        .ok_or_else(|| format!("{}: no header line (not a live log?)", log.display()))?;
    let s = Scenario::from_toml_str(
        &header.scenario_toml,
        &format!("{} (header)", log.display()),
    )
    .map_err(|e| e.to_string())?;
    let plans = lines
        .iter()
        .filter_map(|l| match l {
            Line::Plan { plan } => Some(plan.clone()),
            _ => None,
        })
        .collect();
    let mut session = Session::new(&s, Some(plans), header.started_unix_s)?;
    let mut events = 0;
    for l in &lines {
        if let Line::Event(ev) = l {
            session.handle(ev);
            session.log.clear();
            session.send.clear();
            events += 1;
        }
    }
    session.write_final_outputs(out)?;
    let (diverged, reused) = {
        let o = session.oracle.lock().unwrap_or_else(|e| e.into_inner());
        (o.diverged.clone(), o.reused)
    };
    Ok(ReplayReport {
        session,
        events,
        diverged,
        reused,
    })
}
