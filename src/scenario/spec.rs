//! The typed schema of a scenario file. Defaults are `PAPER-SCENARIO.md`'s; each field
//! names its unit and the table or equation it comes from.
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::costmap::CostMapSettings;
use crate::estimation::ObserverSettings;
use crate::geo::GeoSpec;
use crate::grid::Grid;
use crate::io::mission::MissionSettings;
use crate::planning::PlannerSettings;
use crate::process::{Advection, Boundary, SourceScaling};
use crate::sensing::{Footprint, SensorModel};
use crate::vehicle::UavParams;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A short name, used in output files.
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub grid: GridSpec,
    pub process: ProcessSpec,
    pub sources: Vec<SourceSpec>,
    #[serde(default)]
    pub sensing: SensingSpec,
    #[serde(default)]
    pub observer: ObserverSettings,
    #[serde(default)]
    pub costmap: CostMapSettings,
    #[serde(default)]
    pub planner: PlannerSettings,
    /// Model and controller parameters shared by all UAVs (Table I); a UAV may
    /// override them with its own `params`.
    #[serde(default)]
    pub vehicle: UavParams,
    /// The UAVs and their initial states (Table I).
    pub uavs: Vec<UavSpec>,
    #[serde(default)]
    pub strategies: StrategiesSpec,
    /// Georeferencing: the WGS84 origin of the grid's `(0, 0)`, the grid rotation and
    /// the UTC time of `t = 0` ([`GeoSpec`]). Needed by NetCDF currents, AIS tracks and
    /// the geographic outputs (missions, CF files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geo: Option<GeoSpec>,
    /// Flight parameters of exported missions (`export-mission`).
    #[serde(default)]
    pub mission: MissionSpec,
    /// The vehicles of `spillsense live` and `fly-sim` ([`super::live_spec::LiveSpec`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub live: Option<super::live_spec::LiveSpec>,
    /// Folder of the scenario file; relative paths inside it are resolved against this.
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// Forcing and tracks read from files at load time, so that [`Scenario::process_model`]
    /// does not read them again.
    #[serde(skip)]
    pub(crate) inputs: super::validate::LoadedInputs,
}

/// `[mission]`: how the exported QGroundControl missions are flown.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionSpec {
    /// Altitude above home, m.
    pub altitude_m: f64,
    /// Cruise speed, m s⁻¹.
    pub speed_m_s: f64,
    /// Waypoint acceptance radius, m.
    pub acceptance_radius_m: f64,
}

impl Default for MissionSpec {
    fn default() -> Self {
        let d = MissionSettings::default();
        Self {
            altitude_m: d.altitude_m,
            speed_m_s: d.speed_mps,
            acceptance_radius_m: d.acceptance_radius_m,
        }
    }
}

impl MissionSpec {
    /// The writer's settings (hold time, firmware and vehicle type at their defaults).
    pub fn settings(&self) -> MissionSettings {
        MissionSettings {
            altitude_m: self.altitude_m,
            speed_mps: self.speed_m_s,
            acceptance_radius_m: self.acceptance_radius_m,
            ..MissionSettings::default()
        }
    }
}

/// §1: `N_x × N_y` interior nodes at spacing `h`; domain `[0, (N_x+1)h] × [0, (N_y+1)h]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// `N_x` (Table IV: 9).
    pub nx: usize,
    /// `N_y` (Table IV: 9).
    pub ny: usize,
    /// `h = d_xy` in m (Table IV: 50).
    pub h: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessSpec {
    /// Diffusion constant `d` in m² s⁻¹ (Table IV: 60·10⁻⁶).
    pub diffusion: f64,
    /// Start of the true process in s (§7: −30).
    pub t_start: f64,
    /// End of the run in s (§7: 300).
    pub t_end: f64,
    /// Step of the true process in s (RK4 for `central`, SSP-RK3 for `upwind`/`tvd`;
    /// default 0.1; see `tests/process.rs` for the step-halving check). Used by `simulate` and, in closed-loop runs, from `t_start`
    /// to 0; from `t = 0` the truth and the observer step together with `observer.dt`.
    #[serde(default = "default_dt")]
    pub dt: f64,
    #[serde(default)]
    pub source_scaling: SourceScaling,
    pub current: CurrentSpec,
    #[serde(default)]
    pub boundary: Boundary,
    /// Times (s) at which `simulate` writes concentration snapshots.
    #[serde(default)]
    pub snapshot_times: Vec<f64>,
    /// Spatial scheme of the advective term: `"central"` (default, the paper's, RK4),
    /// `"upwind"` or `"tvd"` (flux form, SSP-RK3, positive under the CFL bound of
    /// `process::advection` that validation checks for `dt` and `observer.dt`). Left
    /// out of the written TOML when central, so the paper's outputs are unchanged.
    #[serde(default, skip_serializing_if = "Advection::is_central")]
    pub advection: Advection,
}

fn default_dt() -> f64 {
    0.1
}

/// The current field `a(t, p)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CurrentSpec {
    /// The analytic field (44).
    Paper,
    /// A constant current, m s⁻¹.
    Uniform { u: f64, v: f64 },
    /// A regular grid read from a CSV file with header `t,x,y,u,v` (s, m, m, m s⁻¹,
    /// m s⁻¹), one row per grid point and time, interpolated trilinearly.
    GriddedCsv { file: PathBuf },
    /// A CF-NetCDF current (`uo`/`vo` or the names and standard names
    /// [`crate::io::netcdf_reader`] lists), optionally plus `windage` times a 10 m wind
    /// from `wind_file`, resampled onto the grid over `[t_start, t_end]`. Needs `[geo]`
    /// with `start_time`, and a build with the `netcdf` feature (the key is accepted
    /// in every build; without the feature it is an error that says so).
    Netcdf {
        file: PathBuf,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wind_file: Option<PathBuf>,
        /// Fraction of the wind added to the current (default 0.03).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        windage: Option<f64>,
    },
}

/// One leaking ship: its known track and its (unknown to the observer) leak rate.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SourceSpec {
    #[serde(default)]
    pub name: String,
    /// True leak rate `θ_i` in g s⁻¹ (Table IV: 0.05), constant.
    pub leak_rate: f64,
    pub track: TrackSpec,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrackSpec {
    /// (45) times `scale` (`ξ₂ = ½ ξ₁`: scale 0.5).
    Paper { scale: f64 },
    /// A fixed position (m; or `[latitude, longitude]` in degrees when `lat_lon =
    /// true`, which needs `[geo]` and becomes local metres at load time).
    Fixed {
        position: [f64; 2],
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        lat_lon: bool,
    },
    /// Timed positions (s, m), linear between them, held at the ends (`lat_lon = true`:
    /// points as `[latitude, longitude]`, as for `Fixed`).
    Waypoints {
        times: Vec<f64>,
        points: Vec<[f64; 2]>,
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        lat_lon: bool,
    },
    /// The positions of one MMSI in an AIS CSV file ([`crate::io::ais`]), linear in
    /// time between them and held at the ends. Needs `[geo]` with `start_time`.
    Ais { file: PathBuf, mmsi: u64 },
}

/// §4: the sensor model and what can go wrong with a sample.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingSpec {
    pub model: SensorModel,
    /// Standard deviation of additive Gaussian measurement noise (units of `c`); the
    /// paper's runs are noise-free (0).
    pub noise_std: f64,
    /// `ρ`: multiplicative noise on top of `noise_std`, a fraction of the reading
    /// (dimensionless; 0.1 for the 10 % of an IR/UV scanner): `y = C c (1 + ρ ε₂) + σ ε₁`
    /// with independent standard normal `ε₁`, `ε₂`, so a reading's variance is
    /// `σ² + ρ² (C c)²`.
    pub noise_relative: f64,
    /// Probability that a UAV's sample is dropped at an observer step (0: never).
    pub dropout: f64,
    /// Seed of the noise and dropout generator.
    pub seed: u64,
    /// `model = "swath"`: the scanner's cross-track width in m (its footprint on the
    /// water: about twice the flying height for a 90° field of view).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub swath_m: Option<f64>,
    /// `model = "swath"`: readings per sample across the swath (at least 2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub swath_samples: Option<usize>,
}

impl SensingSpec {
    /// What one sample reads.
    ///
    /// # Panics
    /// On `model = "swath"` without `swath_m` and `swath_samples`. [`Scenario::load`]
    /// and [`Scenario::validate`] refuse such a scenario naming the key, so only one
    /// built in code and never validated reaches this; it is stopped rather than read
    /// as another sensor.
    ///
    /// [`Scenario::load`]: crate::scenario::Scenario::load
    /// [`Scenario::validate`]: crate::scenario::Scenario::validate
    #[track_caller]
    pub fn footprint(&self) -> Footprint {
        match (self.model, self.swath_m, self.swath_samples) {
            (SensorModel::FourRow, ..) => Footprint::FourRow,
            (SensorModel::Point, ..) => Footprint::Point,
            (SensorModel::Swath, Some(width_m), Some(samples)) => {
                Footprint::Swath { width_m, samples }
            }
            (SensorModel::Swath, w, k) => panic!(
                "sensing.model = \"swath\" needs sensing.swath_m and sensing.swath_samples \
                 (given: {w:?}, {k:?}); Scenario::load refuses a file without them"
            ),
        }
    }
}

impl Default for SensingSpec {
    fn default() -> Self {
        Self {
            model: SensorModel::FourRow,
            noise_std: 0.0,
            noise_relative: 0.0,
            dropout: 0.0,
            seed: 1,
            swath_m: None,
            swath_samples: None,
        }
    }
}

/// One UAV: initial position and velocity (Table I), optional own parameters.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavSpec {
    /// `q_i(0)` in m (local frame). May be left out when `q0_lat_lon` is given.
    #[serde(default)]
    pub q0: [f64; 2],
    /// `q_i(0)` as `[latitude, longitude]` in degrees (WGS84); needs a `[geo]`
    /// section, and sets `q0` when the scenario is loaded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q0_lat_lon: Option<[f64; 2]>,
    /// `r_i(0)` in m s⁻¹.
    #[serde(default)]
    pub r0: [f64; 2],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<UavParams>,
}

/// The sampling strategies a `compare` runs, and the baselines' parameters (§10).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StrategiesSpec {
    pub run: Vec<StrategyKind>,
    /// Interval of the rows of `timeseries.csv`, s.
    pub record_dt: f64,
    #[serde(rename = "static")]
    pub fixed: StaticSpec,
    pub circular: CircularSpec,
    pub lawnmower: LawnmowerSpec,
    pub random_cost: RandomCostSpec,
    /// Write every cost map as CSV (`k,m,n,x,y,U`) and one PNG per future step under
    /// `DIR/<strategy>/costmaps/`.
    pub write_cost_maps: bool,
}

impl Default for StrategiesSpec {
    fn default() -> Self {
        Self {
            run: vec![
                StrategyKind::Adaptive,
                StrategyKind::Static,
                StrategyKind::Circular,
                StrategyKind::Lawnmower,
                StrategyKind::RandomCost,
            ],
            record_dt: 1.0,
            fixed: StaticSpec::default(),
            circular: CircularSpec::default(),
            lawnmower: LawnmowerSpec::default(),
            random_cost: RandomCostSpec::default(),
            write_cost_maps: false,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum StrategyKind {
    /// Cost map + MILP, the paper's method.
    Adaptive,
    /// Fixed sensors, no dynamics.
    Static,
    /// Circles tracked by the controller.
    Circular,
    /// A boustrophedon sweep tracked by the controller.
    Lawnmower,
    /// The adaptive planner fed uniformly random costs (the control of §11).
    RandomCost,
}

impl StrategyKind {
    pub fn name(self) -> &'static str {
        match self {
            StrategyKind::Adaptive => "adaptive",
            StrategyKind::Static => "static",
            StrategyKind::Circular => "circular",
            StrategyKind::Lawnmower => "lawnmower",
            StrategyKind::RandomCost => "random_cost",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        <Self as clap::ValueEnum>::from_str(s, false).ok()
    }

    /// Every strategy's name, comma-separated (for messages).
    pub fn names() -> String {
        let all = <Self as clap::ValueEnum>::value_variants();
        all.iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
    }
}

/// §10: two sensors fixed at (150, 300) and (450, 300) m.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StaticSpec {
    /// Sensor positions, m (local frame).
    pub positions: Vec<[f64; 2]>,
    /// The same as `[latitude, longitude]` (degrees, WGS84; needs `[geo]`); when given,
    /// they replace `positions` at load time.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub positions_lat_lon: Vec<[f64; 2]>,
}

impl Default for StaticSpec {
    fn default() -> Self {
        Self {
            positions: vec![[150.0, 300.0], [450.0, 300.0]],
            positions_lat_lon: Vec::new(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Turn {
    CounterClockwise,
    Clockwise,
}

/// §10: circles of radius 50 m, period 100 s, counter-clockwise, phase 0 (due east of
/// the centre) at t = 0, one per UAV.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CircularSpec {
    /// Circle centres, m (local frame), one per UAV.
    pub centres: Vec<[f64; 2]>,
    /// The same as `[latitude, longitude]` (degrees, WGS84; needs `[geo]`); when given,
    /// they replace `centres` at load time.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub centres_lat_lon: Vec<[f64; 2]>,
    /// m.
    pub radius: f64,
    /// s.
    pub period: f64,
    pub direction: Turn,
    /// rad, 0 = due east of the centre at t = 0.
    pub phase: f64,
}

impl Default for CircularSpec {
    fn default() -> Self {
        Self {
            centres: vec![[150.0, 300.0], [450.0, 300.0]],
            centres_lat_lon: Vec::new(),
            radius: 50.0,
            period: 100.0,
            direction: Turn::CounterClockwise,
            phase: 0.0,
        }
    }
}

/// A sweep in east–west lanes, the domain split into one band per UAV.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LawnmowerSpec {
    /// Distance between lanes, m.
    pub lane_spacing: f64,
    /// Ground speed along the sweep, m s⁻¹ (10 m/s ≈ one 50 m area per D_t = 5 s, as
    /// the adaptive planner moves).
    pub speed: f64,
    /// Distance of the outer lanes from the domain edge, m.
    pub margin: f64,
}

impl LawnmowerSpec {
    /// The lane waypoints (m), in order, of UAV `i` of `n` on `grid`: its band of the
    /// domain inside the margins, swept east–west in lanes about `lane_spacing` apart.
    pub fn lanes(&self, grid: &Grid, i: usize, n: usize) -> Vec<[f64; 2]> {
        let [lx, ly] = grid.extent();
        let m = self.margin.min(lx / 2.0).min(ly / 2.0);
        let band = (ly - 2.0 * m) / n as f64;
        let y0 = m + band * i as f64;
        let lanes = ((band / self.lane_spacing).floor() as usize).max(1);
        let dy = band / lanes as f64;
        let mut pts = Vec::new();
        for k in 0..lanes {
            let y = y0 + dy * (k as f64 + 0.5);
            let (a, b) = if k % 2 == 0 { (m, lx - m) } else { (lx - m, m) };
            pts.push([a, y]);
            pts.push([b, y]);
        }
        pts
    }
}

impl Default for LawnmowerSpec {
    fn default() -> Self {
        Self {
            lane_spacing: 100.0,
            speed: 10.0,
            margin: 50.0,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomCostSpec {
    /// Seed of the uniformly random cost maps.
    pub seed: u64,
}

impl Default for RandomCostSpec {
    fn default() -> Self {
        Self { seed: 7 }
    }
}
