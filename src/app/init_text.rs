//! The scenario file `spillsense init` writes (`app::init`): every value with the rule
//! that chose it beside it, as TOML comments.
use std::fmt::Write as _;

use crate::geo::Epoch;
use crate::grid::Grid;

/// Target planner area side, m: `large_area.toml`'s 250 m, crossed in 25 s at 10 m/s.
pub const AREA_M: f64 = 250.0;
/// Most planner areas along a side: 20 × 20 areas keep the MILP at a few hundred cells.
pub const MAX_AREAS_PER_SIDE: usize = 20;
/// Horizontal diffusion, m²/s: a coastal sea's sub-grid mixing (`large_area.toml`).
pub const DIFFUSION: f64 = 1.0;

/// What the file says of the inputs (`app::InitOptions`).
pub(super) struct Given {
    pub(super) area: [f64; 4],
    pub(super) uavs: usize,
    pub(super) uav_speed: f64,
    pub(super) leak_guess: f64,
    pub(super) start: bool,
    pub(super) incident: bool,
}

pub(super) struct Text<'a> {
    pub(super) o: Given,
    pub(super) grid: Grid,
    pub(super) gamma: usize,
    pub(super) epoch: Epoch,
    pub(super) t_start: f64,
    pub(super) t_end: f64,
    pub(super) dt: f64,
    pub(super) bound: f64,
    pub(super) dt_plan: f64,
    pub(super) steps: usize,
    pub(super) sources: &'a [u64],
    pub(super) launch: [f64; 2],
    pub(super) current: String,
    pub(super) ais: String,
}

pub(super) fn scenario_text(x: &Text) -> String {
    let mut s = String::new();
    place(&mut s, x);
    process(&mut s, x);
    estimation(&mut s, x);
    fleet(&mut s, x);
    s
}

/// The header, `[geo]` and `[grid]`.
fn place(s: &mut String, x: &Text) {
    let o = &x.o;
    let g = x.grid;
    let (w, hgt) = ((g.nx + 1) as f64 * g.h, (g.ny + 1) as f64 * g.h);
    let [la0, lo0, la1, lo1] = o.area;
    let _ = writeln!(
        s,
        "# Written by `spillsense init` for the area {la0},{lo0} to {la1},{lo1} (SW, NE; degrees\n\
         # WGS84). Every value is derived from the inputs by the rule beside it; edit freely.\n\
         name = \"incident\"\n\
         description = \"{} ship(s), {} UAV(s), {:.1} km x {:.1} km from {}\"\n",
        x.sources.len(),
        o.uavs,
        w / 1000.0,
        hgt / 1000.0,
        x.epoch.to_iso8601()
    );
    let _ = writeln!(
        s,
        "[geo]\n\
         origin = [{la0}, {lo0}]   # [lat, lon] of grid (0, 0): the area's south-west corner\n\
         rotation_deg = 0.0        # x east, y north\n\
         start_time = \"{}\"   # t = 0: {}\n",
        x.epoch.to_iso8601(),
        if o.start {
            "--start"
        } else {
            "the current's first time"
        }
    );
    let _ = writeln!(
        s,
        "[grid]   # (N + 1) h covers the area; N a multiple of costmap.gamma_xy\n\
         nx = {}\nny = {}\nh = {:?}          # m (--resolution); domain [0, {w}] m x [0, {hgt}] m\n",
        g.nx, g.ny, g.h
    );
}

/// `[process]` (the simulated truth) and a `[[sources]]` per ship.
fn process(s: &mut String, x: &Text) {
    let o = &x.o;
    let _ = writeln!(
        s,
        "[process]   # the simulated truth of run/compare (live reads the sensors instead)\n\
         diffusion = {DIFFUSION:?}        # m^2/s: a coastal sea's sub-grid mixing\n\
         t_start = {:.1}           # s: {}\n\
         t_end = {:.1}            # s (--duration)\n\
         dt = {:?}                 # s: half the TVD positivity bound {:.1} s for this current, at most 1 s\n\
         advection = \"tvd\"        # flux-limited, positive: no negative oil on a real grid\n\
         source_scaling = \"per_area\"   # c in g/m^2\n\
         snapshot_times = [0.0, {:.1}, {:.1}]\n\
         current = {{ kind = \"netcdf\", file = \"{}\" }}\n\n\
         [process.boundary]   # open sea: clean water flows in, oil flows out\n\
         west = {{ kind = \"dirichlet\", value = 0.0 }}\n\
         east = {{ kind = \"dirichlet\", value = 0.0 }}\n\
         south = {{ kind = \"dirichlet\", value = 0.0 }}\n\
         north = {{ kind = \"dirichlet\", value = 0.0 }}\n",
        x.t_start,
        if o.incident { "the incident (--incident): the leaks began then" } else { "no --incident: the leaks begin at t = 0" },
        x.t_end,
        x.dt,
        x.bound,
        0.5 * x.t_end,
        x.t_end,
        x.current
    );
    for (i, m) in x.sources.iter().enumerate() {
        let _ = writeln!(
            s,
            "[[sources]]   # MMSI {m}: inside the area during the run\n\
             name = \"MMSI {m}\"\n\
             leak_rate = {:?}   # g/s, UNKNOWN: theta_{} is what the estimate learns; this value is\n\
             \x20                  # only run/compare's simulated truth (--leak-guess)\n\
             track = {{ kind = \"ais\", file = \"{}\", mmsi = {m} }}\n",
            o.leak_guess,
            i + 1,
            x.ais
        );
    }
}

/// `[sensing]`, `[observer]` and `[costmap]`.
fn estimation(s: &mut String, x: &Text) {
    let o = &x.o;
    let d_xy = x.gamma as f64 * x.grid.h;
    // The swath the hint offers (response_5km_swath.toml's scanner) and the localized
    // P3's radius it needs on this grid (`Footprint::reach_nodes`), at least the default.
    let (swath_m, swath_samples) = (200.0, 5);
    let swath = crate::sensing::Footprint::Swath {
        width_m: swath_m,
        samples: swath_samples,
    };
    let radius = swath
        .reach_nodes(x.grid.h)
        .max(crate::estimation::DEFAULT_LOCALIZATION_RADIUS);
    let _ = writeln!(
        s,
        "[sensing]   # an IR/UV scanner: RESULTS.md measures these on response_5km.toml\n\
         model = \"four_row\"     # or a line scanner across the track: model = \"swath\", swath_m = {swath_m:.1} (m), swath_samples = {swath_samples},\n\
         \x20                      # with observer.localization_radius = {radius} or more (the nodes one sample reads)\n\
         noise_std = 0.01       # g/m^2: the floor on clean water\n\
         noise_relative = 0.1   # 10 % of the reading\n\
         dropout = 0.05         # 5 % of the samples lost\n\
         seed = 1\n"
    );
    let leak = if o.incident {
        format!(
            "leak_start = {:.1}       # s: the incident; the oil at t = 0 is Psi(0) theta\n",
            x.t_start
        )
    } else {
        String::new()
    };
    let _ = writeln!(
        s,
        "[observer]   # the scale-invariant Kalman leak-rate estimate, noise in physical units\n\
         theta_update = \"kalman\"\n\
         p3_initial = 0.01         # (g/m^2)^2: z(0) known to 0.1 g/m^2\n\
         model_error = 0.01        # g/m^2 per sqrt(s): what the forecast's errors add\n\
         theta_prior_std = {:.1}   # g/s: twice the guess, so the prior does not decide\n\
         {leak}\
         dt = {:?}                  # s: as process.dt\n",
        2.0 * o.leak_guess,
        x.dt
    );
    let _ = writeln!(
        s,
        "[costmap]\n\
         gamma_xy = {}             # D_xy = {d_xy} m: about {AREA_M} m, at most {MAX_AREAS_PER_SIDE} areas a side\n\
         dt_plan = {:?}          # s: D_t = D_xy / {} m/s (--uav-speed), one area per D_t\n\
         steps = {}                # N_H: 40 % of the area's larger side ahead (4..10)\n\
         t_past = {:?}           # s: T_H = N_H D_t\n\
         quadrature_dt = {:?}     # s: D_t / 10\n\
         reference = \"past_start\"\n\
         prior_theta_variance = {:.1}   # (g/s)^2: observer.theta_prior_std^2\n\
         measure = \"theta_trace_log_det\"\n\
         blend_weight = 0.5\n",
        x.gamma,
        x.dt_plan,
        o.uav_speed,
        x.steps,
        x.steps as f64 * x.dt_plan,
        x.dt_plan / 10.0,
        (2.0 * o.leak_guess).powi(2)
    );
}

/// `[planner]`, `[vehicle]`, the `[[uavs]]`, `[mission]`, `[strategies]` and `[live]`.
fn fleet(s: &mut String, x: &Text) {
    let o = &x.o;
    let d_xy = x.gamma as f64 * x.grid.h;
    let _ = writeln!(
        s,
        "[planner]\n\
         backend = \"fleet\"\n\
         time_limit_s = 2.0\n\n\
         [vehicle]   # Table I\n\
         mass = [30.0, 30.0]\n\
         damping = [1.0, 1.0]\n\
         k_pro = [1.3159, 1.3159]\n\
         k_der = [6.2835, 6.2835]\n\
         lambda = [0.001, 0.001]\n\
         max_speed = {:.1}\n",
        (2.0 * o.uav_speed).max(20.0)
    );
    for i in 0..o.uavs {
        let _ = writeln!(
            s,
            "[[uavs]]   # at the launch point (--launch), 20 m apart\n\
             q0 = [{:.1}, {:.1}]\n\
             r0 = [0.0, 0.0]\n",
            x.launch[0] + 20.0 * i as f64,
            x.launch[1]
        );
    }
    let _ = writeln!(
        s,
        "[mission]\n\
         altitude_m = 50.0\n\
         speed_m_s = {:?}\n\
         acceptance_radius_m = 10.0\n\n\
         [strategies]\n\
         run = [\"adaptive\", \"lawnmower\", \"random_cost\"]\n\
         record_dt = 5.0\n\n\
         [strategies.lawnmower]   # lanes one planner area apart\n\
         lane_spacing = {d_xy:?}\n\
         speed = {:?}\n\
         margin = {:?}\n",
        o.uav_speed,
        o.uav_speed,
        0.5 * d_xy
    );
    let _ = writeln!(
        s,
        "[live]   # the fleet through one telemetry radio or router (one UDP port, told apart\n\
         \x20        # by system id); real autopilots' clocks from SYSTEM_TIME\n\
         gcs_system_id = 255\n\
         assimilation_lag_s = 1.0\n\
         min_reading = 0.0\n\
         clock = \"system_time\"\n"
    );
    for i in 0..o.uavs {
        let _ = writeln!(
            s,
            "[[live.vehicles]]\n\
             connection = \"udpin:127.0.0.1:14550\"   # a router (mavlink-router, MAVProxy) forwards the radio here\n\
             system_id = {}\n\
             sensor = \"OIL\"\n\
             command = \"mission\"\n\
             timeout_s = 3.0\n",
            i + 1
        );
    }
}
