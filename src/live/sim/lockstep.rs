//! `live` against the simulated fleet in one thread, over in-memory links, on one
//! virtual clock: wall time is vehicle time divided by `opts.speed`, and nothing takes
//! wall time (a plan reaches its UAVs in the step it was made). The run is a function
//! of the scenario and the options alone, however loaded the machine, so tests of the
//! protocol, the faults and the closed-loop match can assert on it.
//!
//! One step at vehicle time `t`: the fleet's telemetry at `t`; then `live` and the
//! fleet answer each other at wall time `1000 t / speed` ms until neither has
//! anything more to say (a mission upload's whole handshake fits in one step); then
//! the fleet advances to `t + dt`.
use std::path::Path;

use super::fleet::{FlySim, FlySimOptions, FlySimReport};
use crate::live::driver::{LiveDriver, LiveOptions, Poll};
use crate::live::transport::{mem_hub, mem_pair, share, Transport};
use crate::live::Session;
use crate::scenario::Scenario;

/// Exchanges in one step beyond which `live` and the fleet are taken to be talking
/// in a loop (a mission upload of `2 N_H + 1` items takes `2 N_H + 3` of them).
const MAX_EXCHANGES: usize = 10_000;

/// In-memory links for `[[live.vehicles]]`: the ground station's ends and the fleet's,
/// in order. Vehicles that name the same `connection` share one hub (one radio for
/// the fleet), told apart by system id as on a real shared link.
fn mem_links(s: &Scenario) -> (Vec<Box<dyn Transport>>, Vec<Box<dyn Transport>>) {
    let Some(live) = s.live.as_ref() else {
        return (Vec::new(), Vec::new());
    };
    let n = live.vehicles.len();
    let mut ours: Vec<Option<Box<dyn Transport>>> = (0..n).map(|_| None).collect();
    let mut theirs: Vec<Option<Box<dyn Transport>>> = (0..n).map(|_| None).collect();
    for g in live.connection_groups() {
        if let [i] = g[..] {
            let (a, b) = mem_pair();
            ours[i] = Some(Box::new(a));
            theirs[i] = Some(Box::new(b));
            continue;
        }
        let (hub, ends) = mem_hub(g.len());
        let ports = share(Box::new(hub), &live.system_ids(&g));
        for ((&j, port), end) in g.iter().zip(ports).zip(ends) {
            ours[j] = Some(port);
            theirs[j] = Some(Box::new(end));
        }
    }
    (
        ours.into_iter().flatten().collect(),
        theirs.into_iter().flatten().collect(),
    )
}

/// `live` and the simulated fleet, joined by in-memory links.
pub struct Lockstep {
    live: LiveDriver,
    sim: FlySim,
    speed: f64,
    live_done: bool,
}

/// What one [`Lockstep::step`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepReport {
    /// `live` rewrote the run directory in this step.
    pub wrote: bool,
    /// The run is over: `live` is done or the fleet reached `t_stop`.
    pub done: bool,
}

impl Lockstep {
    /// `live` writing to `out`, the fleet flying `opts` (its `speed` sets the virtual
    /// wall clock, so the timeouts of `[live]` and the mission protocol mean what they
    /// mean at that speed). The log header's start time is 0.
    pub fn new(
        s: &Scenario,
        opts: &FlySimOptions,
        live_opts: &LiveOptions,
        out: &Path,
    ) -> Result<Self, String> {
        let (ours, theirs) = mem_links(s);
        let sim = FlySim::new(s, opts, theirs)?;
        let live = LiveDriver::new(s, out, live_opts, ours, 0)?;
        Ok(Self {
            live,
            sim,
            speed: if opts.speed > 0.0 { opts.speed } else { 1.0 },
            live_done: false,
        })
    }

    /// The virtual wall time at vehicle time `t`, ms.
    fn wall_ms(&self) -> u64 {
        (self.sim.t() / self.speed * 1000.0).round() as u64
    }

    pub fn session(&self) -> &Session {
        self.live.session()
    }

    /// Vehicle time of the fleet, s.
    pub fn t(&self) -> f64 {
        self.sim.t()
    }

    /// One step (see the module's docs).
    pub fn step(&mut self) -> Result<StepReport, String> {
        let wall = self.wall_ms();
        self.sim.telemetry();
        let mut wrote = false;
        for n in 0.. {
            if n == MAX_EXCHANGES {
                return Err(format!(
                    "live and fly-sim still exchanging after {MAX_EXCHANGES} rounds at t = {} s",
                    self.sim.t()
                ));
            }
            let Poll {
                received,
                wrote: w,
                done,
            } = self.live.poll(wall)?;
            wrote |= w;
            self.live_done |= done;
            let heard = self.sim.listen(wall);
            if !received && !heard {
                break;
            }
        }
        let done = self.live_done || self.sim.done();
        if !done {
            self.sim.advance();
        }
        Ok(StepReport { wrote, done })
    }

    /// Step until done; then the session (its outputs written) and the fleet's report.
    pub fn run(mut self) -> Result<(Session, FlySimReport), String> {
        while !self.step()?.done {}
        self.finish()
    }

    /// End here: `live` writes its run directory, the fleet its truth file.
    pub fn finish(self) -> Result<(Session, FlySimReport), String> {
        Ok((self.live.finish()?, self.sim.finish()?))
    }
}

/// Fly `s` in lockstep (see the module's docs).
pub fn lockstep(
    s: &Scenario,
    opts: &FlySimOptions,
    out: &Path,
) -> Result<(Session, FlySimReport), String> {
    Lockstep::new(s, opts, &LiveOptions::default(), out)?.run()
}
