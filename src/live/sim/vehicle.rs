//! One simulated UAV: the paper's model (11)–(12) under the tracking controller (15),
//! integrated with RK4, and the reference it tracks, rebuilt from every accepted mission
//! or guided target. Mission items carry no times, so waypoint times come from the
//! `MAV_CMD_DO_CHANGE_SPEED` item before each waypoint: `τ_j = τ_{j−1} + |Q_j − Q_{j−1}| /
//! v_j`, starting from the reference in force at the switch (no jump in `q_ref`, `r_ref`,
//! `ṙ_ref`, as in the closed loop).
use std::sync::Arc;

use mavlink::dialects::ardupilotmega::{MavCmd, MISSION_ITEM_INT_DATA};

use crate::geo::LocalFrame;
use crate::live::fence::inside;
use crate::vehicle::{
    step_rk4, Reference, SplineReference, SplineStart, SwitchedReference, UavParams, UavState,
    Waypoint,
};

/// Shortest time between two waypoints, s (guards against a zero speed).
const MIN_LEG_S: f64 = 0.2;
/// Duration of a leg that stays put (a waypoint repeated), s: a guided target is
/// repeated so that the reference comes to rest there instead of running on.
const HOLD_LEG_S: f64 = 3.0;
/// Speed when a mission gives none, m s⁻¹.
pub const DEFAULT_SPEED_M_S: f64 = 10.0;

pub struct SimVehicle {
    pub params: UavParams,
    pub state: UavState,
    pub reference: Arc<dyn Reference>,
    /// Times of the current mission's waypoints (for `MISSION_CURRENT`).
    pub waypoint_times: Vec<f64>,
    /// Missions accepted so far.
    pub missions: usize,
    /// The inclusion geofence it holds (local m), once one was uploaded.
    pub fence: Option<Vec<[f64; 2]>>,
    /// Steps it stopped at the fence instead of crossing it.
    pub fence_holds: usize,
}

impl SimVehicle {
    /// At `t = 0` the reference is the UAV's own straight line `q(0) + r(0) t`.
    pub fn new(params: UavParams, state: UavState) -> Self {
        let wps = [
            Waypoint { t: 0.0, q: state.q },
            Waypoint {
                t: 1.0,
                q: [state.q[0] + state.r[0], state.q[1] + state.r[1]],
            },
        ];
        let reference: Arc<dyn Reference> = Arc::new(
            SplineReference::new(&wps, SplineStart::Velocity(state.r))
                .expect("two distinct finite waypoints make a spline"),
        );
        Self {
            params,
            state,
            reference,
            waypoint_times: Vec::new(),
            missions: 0,
            fence: None,
            fence_holds: 0,
        }
    }

    /// On deck from `t` (disarmed, or just armed): at rest where it is, its reference
    /// a point until a mission or a target moves it.
    pub fn hold(&mut self, t: f64) {
        self.state.r = [0.0; 2];
        let q = self.state.q;
        let wps = [
            Waypoint { t, q },
            Waypoint {
                t: t + HOLD_LEG_S,
                q,
            },
        ];
        if let Ok(s) = SplineReference::new(&wps, SplineStart::Velocity([0.0; 2])) {
            self.reference = Arc::new(s);
            self.waypoint_times.clear();
        }
    }

    /// One RK4 step `[t, t + dt]`.
    ///
    /// With a fence, a step that would carry the vehicle from inside to outside is not
    /// taken: it holds where it is (as an autopilot's fence action "hold" / "brake"),
    /// until a plan takes it back in.
    pub fn step(&mut self, t: f64, dt: f64) {
        let (next, _) = step_rk4(&self.params, &self.state, &*self.reference, t, dt);
        if let Some(poly) = &self.fence {
            if inside(poly, self.state.q) && !inside(poly, next.q) {
                self.fence_holds += 1;
                return self.hold(t + dt);
            }
        }
        self.state = next;
    }

    /// Fly to a guided target at `speed` (m s⁻¹) and stay there.
    pub fn go_to(&mut self, t: f64, target: [f64; 2], speed: f64) -> Result<(), String> {
        self.follow(t, &[target, target], &[speed, speed])
    }

    /// Fly through `points` (local m) at `speeds` (m s⁻¹), from `t`.
    pub fn follow(&mut self, t: f64, points: &[[f64; 2]], speeds: &[f64]) -> Result<(), String> {
        let mut prev = self.reference.eval(t).q;
        let mut tau = t;
        let mut wps = Vec::with_capacity(points.len());
        for (p, v) in points.iter().zip(speeds) {
            let d = ((p[0] - prev[0]).powi(2) + (p[1] - prev[1]).powi(2)).sqrt();
            let v = if v.is_finite() && *v > 0.0 {
                *v
            } else {
                DEFAULT_SPEED_M_S
            };
            tau += if d < 1e-6 {
                HOLD_LEG_S
            } else {
                (d / v).max(MIN_LEG_S)
            };
            wps.push(Waypoint { t: tau, q: *p });
            prev = *p;
        }
        if wps.is_empty() {
            return Err("a mission without waypoints".into());
        }
        let s =
            SplineReference::replan_from(&*self.reference, t, &wps).map_err(|e| e.to_string())?;
        self.reference = Arc::new(SwitchedReference::new(
            self.reference.clone(),
            Arc::new(s),
            t,
        ));
        self.waypoint_times = wps.iter().map(|w| w.t).collect();
        self.missions += 1;
        Ok(())
    }

    /// Start a mission at `t`: waypoints and speeds from the items (seq 0 skipped when it
    /// is ArduPilot's home).
    pub fn start_mission(
        &mut self,
        t: f64,
        items: &[MISSION_ITEM_INT_DATA],
        home_at_seq0: bool,
        frame: &LocalFrame,
    ) -> Result<(), String> {
        let (points, speeds) = mission_path(items, home_at_seq0, frame);
        self.follow(t, &points, &speeds)
    }

    /// Index of the next waypoint at `t` (1-based with a home item, like ArduPilot).
    pub fn current_seq(&self, t: f64) -> usize {
        self.waypoint_times.iter().filter(|&&w| w <= t).count()
    }
}

/// The waypoints (local m) and the speed in force at each (m s⁻¹) of a mission.
pub fn mission_path(
    items: &[MISSION_ITEM_INT_DATA],
    home_at_seq0: bool,
    frame: &LocalFrame,
) -> (Vec<[f64; 2]>, Vec<f64>) {
    let mut speed = DEFAULT_SPEED_M_S;
    let mut points = Vec::new();
    let mut speeds = Vec::new();
    let skip = usize::from(home_at_seq0);
    for it in items.iter().skip(skip) {
        match it.command {
            MavCmd::MAV_CMD_DO_CHANGE_SPEED => {
                if it.param2.is_finite() && it.param2 > 0.0 {
                    speed = it.param2 as f64;
                }
            }
            MavCmd::MAV_CMD_NAV_WAYPOINT => {
                points.push(frame.to_local(it.x as f64 * 1e-7, it.y as f64 * 1e-7));
                speeds.push(speed);
            }
            _ => {}
        }
    }
    (points, speeds)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mission_path_skips_ardupilot_home_and_takes_speeds() {
        let frame = LocalFrame::new(63.43, 10.39, 0.0);
        let wp = |q: [f64; 2]| {
            let (lat, lon) = frame.to_geodetic(q);
            MISSION_ITEM_INT_DATA {
                x: (lat * 1e7).round() as i32,
                y: (lon * 1e7).round() as i32,
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                ..Default::default()
            }
        };
        let speed = |v: f32| MISSION_ITEM_INT_DATA {
            param2: v,
            command: MavCmd::MAV_CMD_DO_CHANGE_SPEED,
            ..Default::default()
        };
        let items = [
            wp([0.0, 0.0]),
            speed(7.0),
            wp([50.0, 0.0]),
            wp([100.0, 0.0]),
        ];
        let (p, v) = mission_path(&items, true, &frame);
        assert_eq!(p.len(), 2, "home dropped");
        assert!(
            (p[0][0] - 50.0).abs() < 0.02 && (p[1][0] - 100.0).abs() < 0.02,
            "{p:?}"
        );
        assert_eq!(v, [7.0, 7.0]);
        let (p, v) = mission_path(&items, false, &frame);
        assert_eq!(p.len(), 3);
        assert_eq!(v, [DEFAULT_SPEED_M_S, 7.0, 7.0]);
    }

    #[test]
    fn following_a_mission_reaches_its_waypoints_on_time() {
        let mut v = SimVehicle::new(
            UavParams::default(),
            UavState {
                q: [0.0, 0.0],
                r: [10.0, 0.0],
            },
        );
        v.follow(0.0, &[[50.0, 0.0], [100.0, 0.0]], &[10.0, 10.0])
            .unwrap();
        let dt = 0.1;
        for k in 0..100 {
            v.step(k as f64 * dt, dt);
        }
        // At t = 10 s the reference is at the last waypoint; the controller (15) tracks
        // it to within a few metres (Table I gains).
        let e = (v.state.q[0] - 100.0).hypot(v.state.q[1]);
        assert!(e < 5.0, "{e} m off at t = 10 s");
        assert_eq!(v.current_seq(10.0), 2);
    }

    /// A target outside the fence (a wrong plan, or a lost link's last command): the
    /// vehicle without a fence flies out, the one with it stops at the fence and holds.
    #[test]
    fn a_fenced_vehicle_holds_at_the_fence() {
        let fence = vec![[10.0, 10.0], [490.0, 10.0], [490.0, 490.0], [10.0, 490.0]];
        let start = UavState {
            q: [400.0, 250.0],
            r: [10.0, 0.0],
        };
        let mut free = SimVehicle::new(UavParams::default(), start);
        let mut fenced = SimVehicle::new(UavParams::default(), start);
        fenced.fence = Some(fence.clone());
        for v in [&mut free, &mut fenced] {
            v.go_to(0.0, [700.0, 250.0], 10.0).unwrap();
        }
        let dt = 0.1;
        for k in 0..600 {
            free.step(k as f64 * dt, dt);
            fenced.step(k as f64 * dt, dt);
            assert!(
                inside(&fence, fenced.state.q),
                "left at step {k}: {:?}",
                fenced.state.q
            );
        }
        assert!(
            free.state.q[0] > 650.0,
            "without a fence it flew out: {:?}",
            free.state.q
        );
        // It stopped within a step's travel (≤ 1.5 m at ≤ 15 m/s) of the fence.
        assert!(fenced.state.q[0] > 488.0, "{:?}", fenced.state.q);
        assert!(fenced.fence_holds > 0);
        assert_eq!(fenced.state.r, [0.0, 0.0]);
    }
}
