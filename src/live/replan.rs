//! Replanning every `D_t` and sending the plans: the cost map (35)–(41) with the point
//! sensor, the receding-horizon plan (42) for the UAVs that are not lost, and per UAV a
//! mission (ArduPilot: home at seq 0, real items from 1; a `DO_CHANGE_SPEED` before each
//! waypoint so that the vehicle reaches area `k` near `t + k D_t`) or a guided target.
//! The planner's solves are recorded and replayed through [`super::oracle`].
use mavlink::dialects::ardupilotmega::*;
use serde_json::json;

use super::fence::{fence_items, fence_polygon};
use super::log::{Line, PlanRecord};
use super::mission::{Upload, UploadOutcome};
use super::registry::{FenceState, SentPlan, UploadKind};
use super::session::Session;
use super::spec::{Autopilot, CommandMode};
use crate::costmap::Area;
use crate::planning::{PlanRequest, Planner};
use crate::simulation::strategies::CostSource;
use crate::simulation::{Observe, PlanEvent};
use crate::vehicle::UavState;

impl Session {
    /// The area whose `D_xy` square holds `q`, clamped to the grid (§9).
    fn area_of(&self, q: [f64; 2]) -> Area {
        let (ax, ay) = self.s.costmap.areas(&self.grid);
        let d = self.d_xy();
        let idx = |v: f64, max: usize| ((v / d + 0.5).floor().max(1.0) as usize).min(max);
        (idx(q[0], ax), idx(q[1], ay))
    }

    fn d_xy(&self) -> f64 {
        self.s.costmap.gamma_xy as f64 * self.grid.h
    }

    /// Replan `j` at `t = j D_t`.
    pub(super) fn replan(&mut self, j: usize, t: f64) {
        let boundary_ms = self.now_ms;
        self.lead.boundary(boundary_ms, self.clock_t);
        self.busy_since = Some(boundary_ms);
        // Heard, not lost, armed and in a mode that follows our commands (`modes.rs`);
        // the others wait for a later replan.
        let waiting: Vec<usize> = self
            .vehicles
            .iter()
            .enumerate()
            .filter(|(_, v)| v.present() && !v.ready())
            .map(|(i, _)| i)
            .collect();
        if !waiting.is_empty() {
            self.counters.add("waiting", waiting.len() as u64);
            self.decision(json!({"plan": j, "t": t, "waiting": waiting}));
        }
        let active: Vec<(usize, [f64; 2])> = self
            .vehicles
            .iter()
            .enumerate()
            .filter(|(_, v)| v.ready())
            .filter_map(|(i, v)| v.position_at(t).map(|q| (i, q)))
            .collect();
        if active.is_empty() {
            self.decision(
                json!({"plan": j, "t": t, "skipped": "no ready vehicle with a position"}),
            );
            return;
        }
        let uavs: Vec<UavState> = active
            .iter()
            .map(|(_, q)| UavState { q: *q, r: [0.0; 2] })
            .collect();
        let ctx = self.asm.plan_context(t, &uavs, &[]);
        let cost = match self.cost.cost(&ctx, &self.s.costmap) {
            Ok((c, _)) => c,
            Err(e) => {
                self.decision(
                    json!({"plan": j, "t": t, "cost_map_failed": e, "keep": "last plans"}),
                );
                return;
            }
        };
        let starts: Vec<Area> = active.iter().map(|(_, q)| self.area_of(*q)).collect();
        let previous: Vec<Option<Area>> = active
            .iter()
            .map(|(i, _)| self.vehicles[*i].previous_start)
            .collect();
        let req = PlanRequest::new(cost, starts.clone()).with_previous(previous);
        self.oracle.lock().unwrap_or_else(|e| e.into_inner()).index = j;
        let outcome = self.planner.plan(&req);
        let records: Vec<PlanRecord> = std::mem::take(
            &mut self
                .oracle
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .records,
        );
        for r in records {
            self.log.push(Line::Plan { plan: r });
        }
        for ((i, _), s) in active.iter().zip(&starts) {
            self.vehicles[*i].previous_start = Some(*s);
        }
        let status = outcome.status.name();
        let source = outcome.source.name();
        let lead_s = self.lead.lead_s();
        self.decision(json!({"plan": j, "t": t, "status": status, "source": source,
            "uavs": active.iter().map(|a| a.0).collect::<Vec<_>>(), "plans": outcome.plans, "wall_ms": boundary_ms,
            "lead_s": lead_s}));
        self.latency.push((j, boundary_ms, None));
        let planned = outcome.plans.len() == active.len();
        let mut plans = vec![Vec::new(); self.vehicles.len()];
        if planned {
            for ((i, _), plan) in active.iter().zip(&outcome.plans) {
                plans[*i] = plan.clone();
            }
        }
        self.out.observe_plan(
            t,
            &PlanEvent {
                status: Some(outcome.status.clone()),
                cost_seconds: 0.0,
                plan_seconds: 0.0,
                source: Some(outcome.source),
                plans,
                note: String::new(),
                cost: None,
            },
        );
        if !planned {
            return;
        }
        for ((i, q), plan) in active.iter().zip(&outcome.plans) {
            let sent = self.sent_plan(j, t, *i, *q, plan);
            self.deliver(*i, sent);
        }
        self.dirty = true;
    }

    /// Send a plan by the vehicle's command kind; first its geofence, when it has none
    /// yet (the plan then waits for the fence's acceptance).
    pub(super) fn deliver(&mut self, i: usize, sent: SentPlan) {
        if self.live.fence {
            match &mut self.vehicles[i].fence {
                FenceState::Accepted => {}
                FenceState::Uploading { pending, .. } => {
                    *pending = Some(sent);
                    return;
                }
                FenceState::Needed => return self.start_fence(i, sent),
            }
        }
        match self.live.vehicles[i].command {
            CommandMode::Mission => self.start_upload(i, UploadKind::Plan, sent),
            CommandMode::Guided => self.guided(i, sent),
        }
    }

    /// Start the upload of UAV `i`'s geofence, `pending` to follow it.
    fn start_fence(&mut self, i: usize, pending: SentPlan) {
        let poly = fence_polygon(&self.grid, self.live.fence_margin_m);
        let items = fence_items(&poly, &self.frame);
        let now = self.now_ms;
        self.decision(json!({"fence_start": {"uav": i, "vertices": poly, "wall_ms": now}}));
        let v = &self.live.vehicles[i];
        let (up, step) = Upload::start_typed(
            (v.system_id, v.component_id),
            items,
            MavMissionType::MAV_MISSION_TYPE_FENCE,
            self.timeouts,
            now,
        );
        self.vehicles[i].fence = FenceState::Uploading {
            up,
            pending: Some(pending),
        };
        self.fence_step(i, step);
    }

    /// What the fence upload of UAV `i` asks for; on its end, the pending plan or a
    /// retry at the next replan.
    pub(super) fn fence_step(&mut self, i: usize, step: super::mission::Step) {
        for m in step.send {
            self.send.push((i, m));
        }
        let Some(outcome) = step.done else { return };
        let state = std::mem::take(&mut self.vehicles[i].fence);
        let FenceState::Uploading { pending, .. } = state else {
            self.vehicles[i].fence = state;
            return;
        };
        let now = self.now_ms;
        self.decision(json!({"fence": {"uav": i, "result": outcome, "wall_ms": now}}));
        if outcome == UploadOutcome::Accepted {
            self.counters.add("fences_accepted", 1);
            self.vehicles[i].fence = FenceState::Accepted;
            if let Some(p) = pending {
                self.deliver(i, p);
            }
        } else {
            // No plan flies without its fence: the next replan tries again.
            self.counters.add("fences_failed", 1);
            self.vehicles[i].fence = FenceState::Needed;
        }
    }

    fn home_at_seq0(&self, i: usize) -> bool {
        match self.live.vehicles[i].autopilot {
            Autopilot::Ardupilot => true,
            Autopilot::Px4 => false,
            Autopilot::Auto => self.vehicles[i].ardupilot.unwrap_or(false),
        }
    }

    /// The mission of one UAV's plan: timed waypoints and the MAVLink items.
    fn sent_plan(&self, j: usize, t: f64, i: usize, q: [f64; 2], plan: &[Area]) -> SentPlan {
        let d_t = self.s.costmap.dt_plan;
        let alt = self.s.mission.altitude_m as f32;
        let item = |cmd: MavCmd, p: [f64; 2], speed: f32| {
            let (lat, lon) = self.frame.to_geodetic(p);
            MISSION_ITEM_INT_DATA {
                param1: if cmd == MavCmd::MAV_CMD_DO_CHANGE_SPEED {
                    1.0
                } else {
                    0.0
                },
                param2: if cmd == MavCmd::MAV_CMD_DO_CHANGE_SPEED {
                    speed
                } else {
                    self.s.mission.acceptance_radius_m as f32
                },
                param3: if cmd == MavCmd::MAV_CMD_DO_CHANGE_SPEED {
                    -1.0
                } else {
                    0.0
                },
                param4: 0.0,
                x: if cmd == MavCmd::MAV_CMD_DO_CHANGE_SPEED {
                    0
                } else {
                    (lat * 1e7).round() as i32
                },
                y: if cmd == MavCmd::MAV_CMD_DO_CHANGE_SPEED {
                    0
                } else {
                    (lon * 1e7).round() as i32
                },
                z: if cmd == MavCmd::MAV_CMD_DO_CHANGE_SPEED {
                    0.0
                } else {
                    alt
                },
                command: cmd,
                frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                autocontinue: 1,
                ..Default::default()
            }
        };
        let mut items = Vec::new();
        if self.home_at_seq0(i) {
            items.push(item(MavCmd::MAV_CMD_NAV_WAYPOINT, q, 0.0));
        }
        // The first leg starts where the UAV is now (the session clock, `assimilation_lag_s`
        // after the boundary) and keeps the plan's time: area 1 at `t + D_t`, as the
        // closed loop's reference reaches it.
        let (start_t, start_q, mut leg_t) = self.first_leg(i, t, q);
        let mut prev = start_q;
        let mut waypoints = Vec::new();
        for (k, a) in plan.iter().enumerate() {
            let c = [self.d_xy() * a.0 as f64, self.d_xy() * a.1 as f64];
            let dist = ((c[0] - prev[0]).powi(2) + (c[1] - prev[1]).powi(2)).sqrt();
            items.push(item(
                MavCmd::MAV_CMD_DO_CHANGE_SPEED,
                c,
                (dist / leg_t) as f32,
            ));
            leg_t = d_t;
            items.push(item(MavCmd::MAV_CMD_NAV_WAYPOINT, c, 0.0));
            waypoints.push((t + d_t * (k + 1) as f64, c));
            prev = c;
        }
        SentPlan {
            k: j,
            t,
            areas: plan.to_vec(),
            waypoints,
            items,
            leg_start: (start_t, start_q),
        }
    }

    /// Where UAV `i` is when plan `t`'s first leg starts, and the time left to reach
    /// area 1 at `t + D_t`. The leg starts at the plan's predicted delivery, the session
    /// clock `T` (the latest vehicle time heard, `assimilation_lag_s` or more past `t`)
    /// plus the lead `ℓ` the last deliveries took (`lead.rs`), from the UAV's position
    /// then (its last fix flown on with its velocity). The leg keeps at least `D_t / 4`
    /// (a clock far ahead of `t` must not ask for a sprint).
    fn first_leg(&self, i: usize, t: f64, q_at_t: [f64; 2]) -> (f64, [f64; 2], f64) {
        let d_t = self.s.costmap.dt_plan;
        let now = (self.clock_t + self.lead.lead_s()).clamp(t, t + 0.75 * d_t);
        let q = self.vehicles[i]
            .position_ahead(now, 0.75 * d_t)
            .unwrap_or(q_at_t);
        (now, q, t + d_t - now)
    }

    /// Start (or replace) the upload of `plan` to UAV `i`.
    pub(super) fn start_upload(&mut self, i: usize, kind: UploadKind, plan: SentPlan) {
        if let Some((_, old_kind, old)) = self.vehicles[i].upload.take() {
            let now = self.now_ms;
            self.counters.add("uploads_superseded", 1);
            self.decision(json!({"upload": {"uav": i, "plan": old.k, "kind": old_kind, "result": {"outcome": "superseded"}, "wall_ms": now}}));
        }
        let now = self.now_ms;
        self.decision(json!({"upload_start": {"uav": i, "plan": plan.k, "kind": kind, "items": plan.items.len(), "wall_ms": now}}));
        let v = &self.live.vehicles[i];
        let (up, step) = Upload::start(
            (v.system_id, v.component_id),
            plan.items.clone(),
            self.timeouts,
            self.now_ms,
        );
        self.vehicles[i].upload = Some((up, kind, plan));
        self.upload_step(i, step);
    }

    /// Guided: the next area with the speed to reach it at `t + D_t`, as ArduPilot's
    /// `SET_POSITION_TARGET_GLOBAL_INT` or PX4's `MAV_CMD_DO_REPOSITION` (`COMMAND_INT`).
    /// Delivery is not confirmed (the log says so; PX4's `COMMAND_ACK` is not awaited).
    fn guided(&mut self, i: usize, mut plan: SentPlan) {
        let Some(&(_, c)) = plan.waypoints.first() else {
            return;
        };
        let v = &self.live.vehicles[i];
        let (lat, lon) = self.frame.to_geodetic(c);
        // Now (a plan held back by its fence's upload is sent later than it was made).
        let (start_t, q, leg_t) = self.first_leg(i, plan.t, plan.leg_start.1);
        plan.leg_start = (start_t, q);
        let en = self.frame.velocity_to_east_north(
            lat,
            lon,
            [(c[0] - q[0]) / leg_t, (c[1] - q[1]) / leg_t],
        );
        let msg = if self.home_at_seq0(i) {
            // ArduPilot: a position target with the velocity to reach it in D_t.
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
                time_boot_ms: (self.clock_t.max(0.0) * 1000.0) as u32,
                lat_int: (lat * 1e7).round() as i32,
                lon_int: (lon * 1e7).round() as i32,
                alt: self.s.mission.altitude_m as f32,
                vx: en[1] as f32,
                vy: en[0] as f32,
                type_mask: PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE
                    | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE
                    | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
                    | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_IGNORE
                    | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
                target_system: v.system_id,
                target_component: v.component_id,
                coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                ..Default::default()
            })
        } else {
            // PX4: MAV_CMD_DO_REPOSITION, param1 = ground speed (m/s), param2 = 1
            // (MAV_DO_REPOSITION_FLAGS_CHANGE_MODE), NaN yaw (unchanged).
            MavMessage::COMMAND_INT(COMMAND_INT_DATA {
                param1: en[0].hypot(en[1]) as f32,
                param2: 1.0,
                param3: 0.0,
                param4: f32::NAN,
                x: (lat * 1e7).round() as i32,
                y: (lon * 1e7).round() as i32,
                z: self.s.mission.altitude_m as f32,
                command: MavCmd::MAV_CMD_DO_REPOSITION,
                target_system: v.system_id,
                target_component: v.component_id,
                frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                current: 0,
                autocontinue: 0,
            })
        };
        self.send.push((i, msg));
        let now = self.now_ms;
        self.decision(json!({"guided": {"uav": i, "plan": plan.k, "result": "sent; guided targets are not acknowledged", "wall_ms": now}}));
        self.vehicles[i].good = Some(plan);
    }
}
