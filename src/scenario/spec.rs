//! The typed schema of a scenario file. Defaults are `PAPER-SCENARIO.md`'s; each field
//! names its unit and the table or equation it comes from.
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::costmap::CostMapSettings;
use crate::estimation::ObserverSettings;
use crate::process::{Boundary, SourceScaling};
use crate::sensing::SensorModel;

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
    /// Folder of the scenario file; relative paths inside it are resolved against this.
    #[serde(skip)]
    pub base_dir: PathBuf,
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
    /// RK4 step of the true process in s (default 0.1; see `tests/process.rs` for the
    /// step-halving check).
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
}

fn default_dt() -> f64 {
    0.1
}

/// The current field `a(t, p)`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CurrentSpec {
    /// The analytic field (44).
    Paper,
    /// A constant current, m s⁻¹.
    Uniform { u: f64, v: f64 },
    /// A regular grid read from a CSV file with header `t,x,y,u,v` (s, m, m, m s⁻¹,
    /// m s⁻¹), one row per grid point and time, interpolated trilinearly.
    GriddedCsv { file: PathBuf },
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

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrackSpec {
    /// (45) times `scale` (`ξ₂ = ½ ξ₁`: scale 0.5).
    Paper { scale: f64 },
    /// A fixed position (m).
    Fixed { position: [f64; 2] },
    /// Timed positions (s, m), linear between them, held at the ends.
    Waypoints {
        times: Vec<f64>,
        points: Vec<[f64; 2]>,
    },
}

/// §4: the sensor model and what can go wrong with a sample.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingSpec {
    pub model: SensorModel,
    /// Standard deviation of additive Gaussian measurement noise (units of `c`); the
    /// paper's runs are noise-free (0).
    pub noise_std: f64,
    /// Probability that a UAV's sample is dropped at an observer step (0: never).
    pub dropout: f64,
    /// Seed of the noise and dropout generator.
    pub seed: u64,
}

impl Default for SensingSpec {
    fn default() -> Self {
        Self {
            model: SensorModel::FourRow,
            noise_std: 0.0,
            dropout: 0.0,
            seed: 1,
        }
    }
}
