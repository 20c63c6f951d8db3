//! `spillsense make-large-area DIR`: the large-area scenario `DIR/large_area.toml`
//! with its forcing `DIR/large_area/current.nc` and tracks `DIR/large_area/ais.csv`,
//! generated reproducibly (shipped as `scenarios/large_area.toml`).
//!
//! A 5 km square at sea: 100 × 100 interior nodes at `h = 50 m` (domain
//! `[0, 5050] m²`), south-west corner at 60.55° N, 4.20° E, x east, y north, `t = 0` at
//! 2026-06-15T08:00:00Z. The current is [`EddyTideFlow`], the sum of
//!
//! - a Gaussian eddy (cyclonic, counter-clockwise) of radius `R = 1000 m` about
//!   `p_E = (2600, 2500) m` with azimuthal speed
//!   `u_θ(r) = U_E (r/R) exp((1 − r²/R²)/2)`, peak `U_E = 0.3 m s⁻¹` at `r = R`,
//!   divergence-free (it depends on `r` only and points along `θ`);
//! - an M2 tidal current, spatially uniform, `U_T cos(ω t) · (cos α, sin α)`,
//!   `U_T = 0.2 m s⁻¹`, `ω = 2π/(12.42 h) = 1.405·10⁻⁴ s⁻¹`, `α = 30°` (flood towards
//!   the east-north-east); over the 35 min run `cos(ω t)` falls from 1 to 0.95.
//!
//! so speeds lie in `[0, 0.5] m s⁻¹` (0.2 at the eddy centre, 0.1–0.5 on its rim). It is
//! sampled as an ocean service publishes it: `uo`/`vo`, f32, on a 0.0025° × 0.005°
//! lat/lon grid (≈ 278 m × 273 m, 4 points per eddy radius) of 23 × 23 points around
//! the domain, every 600 s from −600 s to 2400 s (6 times: the tide is linear in time
//! to 0.1 % over 600 s, the eddy is steady), 25 kB.
//!
//! Three leaking ships sail straight at 0.9–1.2 m s⁻¹ (1.7–2.4 kn) and report AIS every
//! 30 s from −600 s to 2400 s; all stay in the domain over the run.
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{ensure_dir, AppError};
use crate::geo::{Epoch, LocalFrame};
use crate::process::FlowField;
use crate::report::write_atomic;

/// Origin (grid `(0, 0)`), degrees.
pub const LARGE_AREA_ORIGIN: [f64; 2] = [60.55, 4.20];
/// UTC time of `t = 0`.
pub const LARGE_AREA_START: &str = "2026-06-15T08:00:00Z";
/// MMSIs of the three ships.
pub const LARGE_AREA_MMSI: [u64; 3] = [257_200_001, 257_200_002, 257_200_003];
/// The ships: position at `t = −600 s` (m) and constant velocity (m s⁻¹).
pub const LARGE_AREA_SHIPS: [([f64; 2], [f64; 2]); 3] = [
    ([800.0, 1200.0], [1.2, 0.3]),
    ([4200.0, 4300.0], [-0.8, -0.6]),
    ([1500.0, 4200.0], [0.3, -0.9]),
];

/// The analytic current of the scenario (module docs).
#[derive(Clone, Copy, Debug)]
pub struct EddyTideFlow {
    /// Eddy centre `p_E`, m.
    pub centre: [f64; 2],
    /// Eddy radius `R` (radius of peak speed), m.
    pub radius: f64,
    /// Peak azimuthal speed `U_E`, m s⁻¹ (positive: counter-clockwise).
    pub eddy_speed: f64,
    /// Tidal amplitude `U_T`, m s⁻¹.
    pub tide_speed: f64,
    /// Tidal angular frequency `ω`, s⁻¹.
    pub tide_omega: f64,
    /// Direction `α` of the flood current, radians counter-clockwise from east.
    pub tide_direction: f64,
}

impl Default for EddyTideFlow {
    fn default() -> Self {
        Self {
            centre: [2600.0, 2500.0],
            radius: 1000.0,
            eddy_speed: 0.3,
            tide_speed: 0.2,
            // M2 period 12.42 h.
            tide_omega: 2.0 * std::f64::consts::PI / (12.42 * 3600.0),
            tide_direction: 30f64.to_radians(),
        }
    }
}

impl FlowField for EddyTideFlow {
    fn velocity(&self, t: f64, p: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (p[0] - self.centre[0], p[1] - self.centre[1]);
        let r2 = (dx * dx + dy * dy) / (self.radius * self.radius);
        // u_θ / r = (U_E / R) exp((1 − r²/R²)/2); velocity = (u_θ/r)(−dy, dx).
        let k = self.eddy_speed / self.radius * (0.5 * (1.0 - r2)).exp();
        let tide = self.tide_speed * (self.tide_omega * t).cos();
        let (s, c) = self.tide_direction.sin_cos();
        [-k * dy + tide * c, k * dx + tide * s]
    }
}

fn frame() -> LocalFrame {
    LocalFrame::new(LARGE_AREA_ORIGIN[0], LARGE_AREA_ORIGIN[1], 0.0)
}

fn epoch() -> Epoch {
    Epoch::parse(LARGE_AREA_START).expect("the start time parses")
}

/// The ships' AIS CSV (deterministic text).
pub fn large_area_ais() -> String {
    let (frame, epoch) = (frame(), epoch());
    let mut s = String::from("MMSI,BaseDateTime,LAT,LON,SOG,COG\n");
    for (k, (p0, v)) in LARGE_AREA_SHIPS.iter().enumerate() {
        let sog = v[0].hypot(v[1]) * 3600.0 / 1852.0;
        let cog = v[0].atan2(v[1]).to_degrees().rem_euclid(360.0);
        for j in 0..=100 {
            let dt = 30.0 * j as f64;
            let t = -600.0 + dt;
            let (lat, lon) = frame.to_geodetic([p0[0] + v[0] * dt, p0[1] + v[1] * dt]);
            let time = Epoch {
                unix_seconds: epoch.unix_seconds + t,
            }
            .to_iso8601();
            let _ = writeln!(
                s,
                "{},{time},{lat:.6},{lon:.6},{sog:.1},{cog:.1}",
                LARGE_AREA_MMSI[k]
            );
        }
    }
    s
}

/// The scenario's text (references `large_area/current.nc` and `large_area/ais.csv`).
pub const LARGE_AREA_TOML: &str = r#"# A 5 km square at sea with an eddy and a tide, three leaking ships on AIS tracks and
# four UAVs, on the TVD scheme. Generated by `spillsense make-large-area scenarios`
# (src/app/large_area.rs), which also writes large_area/current.nc and large_area/ais.csv.
# n = 10^4 states: observer.covariance = "auto" takes the localized P3 (a dense n x n P3
# would be 800 MB) and costmap.engine = "auto" the filter engine (no (n+3)^2 Gramian).
name = "large_area"
description = "5 km x 5 km at 60.55N 4.20E: NetCDF eddy + M2 tide, three AIS ships, four UAVs, TVD"

[geo]
origin = [60.55, 4.20]               # [lat, lon] of grid (0, 0), degrees WGS84
rotation_deg = 0.0                   # grid x axis, degrees counter-clockwise from east
start_time = "2026-06-15T08:00:00Z"  # UTC time of t = 0

[grid]
nx = 100        # N_x: 100 x 100 areas of 50 m
ny = 100
h = 50.0        # d_xy, m; domain [0, 5050] m x [0, 5050] m

[process]
diffusion = 1.0          # d, m^2/s: horizontal (sub-grid) diffusion of a coastal sea
t_start = -300.0         # s: 5 min of leaking before estimation starts
t_end = 1800.0           # s: a 30 min run
# s. TVD positivity (CFL) bound dt <= 1/max_i(2 sum_f (a.nu)+/h + 4d/h^2) = 34 s for
# this current (|a| <= 0.5 m/s; checked at load); 1 s keeps the time error of SSP-RK3
# small against the 100 s a 50 m area takes to cross at 0.5 m/s.
dt = 1.0
advection = "tvd"        # flux-limited (van Leer), positive under the bound above
source_scaling = "per_area"   # c in g/m^2
snapshot_times = [0.0, 900.0, 1800.0]
current = { kind = "netcdf", file = "large_area/current.nc" }

[process.boundary]       # open sea: inflow of clean water (rho = 0), free outflow
west = { kind = "dirichlet", value = 0.0 }
east = { kind = "dirichlet", value = 0.0 }
south = { kind = "dirichlet", value = 0.0 }
north = { kind = "dirichlet", value = 0.0 }

[[sources]]
name = "ship A"
leak_rate = 1.0                 # theta_1, g/s
track = { kind = "ais", file = "large_area/ais.csv", mmsi = 257200001 }

[[sources]]
name = "ship B"
leak_rate = 0.5                 # theta_2, g/s
track = { kind = "ais", file = "large_area/ais.csv", mmsi = 257200002 }

[[sources]]
name = "ship C"
leak_rate = 2.0                 # theta_3, g/s
track = { kind = "ais", file = "large_area/ais.csv", mmsi = 257200003 }

[sensing]
model = "four_row"
noise_std = 0.0
dropout = 0.0
seed = 1

[observer]           # Table III and Section IV, as in the paper scenario
p3_initial = 100.0   # P3(0) = 100 I of (34), in the unit of c squared
q = 1.0              # Q = I of (34), per s
r = 1.0              # R = I of (33), a tuning (the run is noise-free)
gamma = 1.0          # gamma = I in (24)
dt = 1.0             # s: the truth steps with it from t = 0 (same CFL bound); the
                     # UAV loop (Table I gains, time constants >= 5 s) is resolved

[costmap]
# Planner areas D_xy = gamma_xy h = 250 m (20 x 20 areas: the MILP stays the size of a
# few hundred cells). A UAV at 10 m/s (Table I's 13-15 m/s initial speeds, the paper's
# one area per D_t) crosses one area in D_t = 25 s; N_H = 8 steps look 200 s = 2 km
# ahead, 40 % of the domain, about what the plumes drift (0.5 m/s x 1800 s = 0.9 km)
# in a run; T_H = 200 s of past measurements, quadrature every 2.5 s (10 per D_t).
gamma_xy = 5
dt_plan = 25.0
steps = 8
t_past = 200.0
quadrature_dt = 2.5
reference = "past_start"
prior_theta_variance = 1.0
measure = "theta_trace_log_det"
blend_weight = 0.5

[planner]
backend = "fleet"
time_limit_s = 2.0
mip_rel_gap = 1e-6
hover = false
anti_winding = 2
separation = 2
highs_presolve = false
terminal_continuation = true

[vehicle]            # Table I
mass = [30.0, 30.0]
damping = [1.0, 1.0]
k_pro = [1.3159, 1.3159]
k_der = [6.2835, 6.2835]
lambda = [0.001, 0.001]
max_speed = 20.0     # m/s, monitored

[[uavs]]
q0 = [1250.0, 1250.0]
r0 = [0.0, 0.0]

[[uavs]]
q0 = [3750.0, 1250.0]
r0 = [0.0, 0.0]

[[uavs]]
q0 = [1250.0, 3750.0]
r0 = [0.0, 0.0]

[[uavs]]
q0 = [3750.0, 3750.0]
r0 = [0.0, 0.0]

[mission]
altitude_m = 50.0
speed_m_s = 10.0
acceptance_radius_m = 10.0

[strategies]
run = ["lawnmower", "circular", "static"]
record_dt = 5.0

[strategies.static]
positions = [[1250.0, 1250.0], [3750.0, 1250.0], [1250.0, 3750.0], [3750.0, 3750.0]]

[strategies.circular]   # 500 m circles at 10 m/s: period 2 pi 500 / 10 = 314 s
centres = [[1250.0, 1250.0], [3750.0, 1250.0], [1250.0, 3750.0], [3750.0, 3750.0]]
radius = 500.0
period = 314.0
direction = "counter_clockwise"
phase = 0.0

[strategies.lawnmower]  # lanes one planner area (250 m) apart at 10 m/s
lane_spacing = 250.0
speed = 10.0
margin = 125.0
"#;

/// Write the scenario into `dir`: `large_area.toml`, `large_area/current.nc`,
/// `large_area/ais.csv`. Returns the files written.
#[cfg(feature = "netcdf")]
pub fn generate_large_area(dir: &Path) -> Result<Vec<PathBuf>, AppError> {
    use crate::io::current_writer::{write_current_netcdf, Packing, VectorGrid};
    let sub = dir.join("large_area");
    ensure_dir(&sub)?;
    let [la0, lo0] = LARGE_AREA_ORIGIN;
    let axis = |start: f64, step: f64, n: usize| -> Vec<f64> {
        (0..n).map(|k| start + k as f64 * step).collect()
    };
    let cur = VectorGrid::sample(
        &EddyTideFlow::default(),
        &frame(),
        axis(la0 - 0.005, 0.0025, 23),
        axis(lo0 - 0.01, 0.005, 23),
        &axis(-600.0, 600.0, 6),
        &epoch(),
    );
    let mut files = Vec::new();
    let p = sub.join("current.nc");
    write_current_netcdf(&p, &cur, Packing::F32).map_err(AppError::write)?;
    files.push(p);
    for (p, text) in [
        (sub.join("ais.csv"), large_area_ais()),
        (dir.join("large_area.toml"), LARGE_AREA_TOML.to_string()),
    ] {
        write_atomic(&p, text.as_bytes()).map_err(AppError::io(&p))?;
        files.push(p);
    }
    Ok(files)
}

/// Without the `netcdf` feature the current file cannot be written.
#[cfg(not(feature = "netcdf"))]
pub fn generate_large_area(_dir: &Path) -> Result<Vec<PathBuf>, AppError> {
    let _ = (ensure_dir, write_atomic);
    Err(AppError::Invalid(
        "make-large-area: this spillsense was built without NetCDF support (rebuild with the `netcdf` feature)".into(),
    ))
}
