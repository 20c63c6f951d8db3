//! `<strategy>/fields.json`: what a map of the run needs at each time and the time
//! series do not hold. Field snapshots every `D_t` (`costmap.dt_plan`, 5 s in the
//! paper scenario) of the estimate `ĉ`, its standard error `sqrt(diag P₃)`, and, where
//! the run is simulated, the true `c` and `χ₃ = z − ẑ` (27); at every step record
//! (`strategies.record_dt`) the standard deviation of each `θ̂_i` and the source
//! positions `ξ_i(t)`; and the static facts (grid, areas, `N_H`, `D_t`, `[geo]`).
//!
//! Fields are vectors in the natural ordering of [`crate::grid`] (state
//! `(n − 1) N_x + (m − 1)` is node `(m, n)` at `(m h, n h)`), positions are local
//! metres (x east, y north, origin at the south-west corner), times are scenario
//! seconds. `spillsense serve` reads it; any process that writes it atomically (the
//! same schema, [`FieldsDoc`]) can drive the map.
use serde::{Deserialize, Serialize};

use crate::scenario::Scenario;
use crate::simulation::{RunInfo, StepRecord};

/// The format tag of `fields.json`.
pub const FIELDS_FORMAT: &str = "spillsense-fields/1";

/// The schema of `fields.json`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct FieldsDoc {
    pub format: String,
    pub scenario: String,
    pub strategy: String,
    /// Units of the quantities, e.g. `concentration: "g m-2"`.
    pub units: Units,
    pub grid: GridDoc,
    /// The planner's areas: `count = [M, N]` areas of side `d_xy` m, area `(m, n)`
    /// (1-based) centred at `(m d_xy, n d_xy)`.
    pub areas: AreasDoc,
    /// `N_H`: the planned areas per UAV and plan.
    pub horizon_steps: usize,
    /// `D_t`, s: the planning period, and the interval of [`FieldsDoc::frames`].
    pub plan_period_s: f64,
    /// `[geo]` of the scenario (the local frame is azimuthal-equidistant about
    /// `origin`, x rotated `rotation_deg` counter-clockwise from east), if any.
    pub geo: Option<GeoDoc>,
    pub n_uavs: usize,
    pub source_names: Vec<String>,
    /// The true leak rates `θ`, g s⁻¹, where known (simulated runs).
    pub theta: Option<Vec<f64>>,
    pub frames: Vec<FieldFrame>,
    pub steps: StepSeries,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Units {
    pub concentration: String,
    pub position: String,
    pub time: String,
    pub theta: String,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct GridDoc {
    pub nx: usize,
    pub ny: usize,
    /// Node spacing, m.
    pub h: f64,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct AreasDoc {
    /// Area side `D_xy`, m.
    pub d_xy: f64,
    pub count: [usize; 2],
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct GeoDoc {
    /// `[lat, lon]` of the local origin, degrees WGS84.
    pub origin: [f64; 2],
    pub rotation_deg: f64,
    pub start_time: Option<String>,
}

/// The fields at one time `t` (s).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct FieldFrame {
    pub t: f64,
    /// `ĉ = ẑ + Ψ θ̂`.
    pub estimate: Vec<f64>,
    /// `sqrt(diag P₃)`, same unit as `ĉ`.
    pub std_error: Vec<f64>,
    /// The true `c`, where known.
    pub concentration: Option<Vec<f64>>,
    /// `χ₃`, where known.
    pub chi3: Option<Vec<f64>>,
}

/// Per step record (`strategies.record_dt`): the time, the standard deviation of each
/// `θ̂_i` (g s⁻¹; `null` where undefined) and each source's position (m).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct StepSeries {
    pub t: Vec<f64>,
    pub theta_std: Vec<Vec<Option<f64>>>,
    pub sources: Vec<Vec<[f64; 2]>>,
}

/// Builds a [`FieldsDoc`] from the step records of one run.
#[derive(Clone, Debug, Default)]
pub struct FieldLog {
    pub doc: FieldsDoc,
    next: usize,
}

impl FieldLog {
    /// The static part for scenario `s`.
    pub fn for_scenario(s: &Scenario) -> Self {
        let grid = s.grid();
        let (mx, my) = s.costmap.areas(&grid);
        let units = Units {
            concentration: match s.process.source_scaling {
                crate::process::SourceScaling::Literal => "g".into(),
                crate::process::SourceScaling::PerArea => "g m-2".into(),
            },
            position: "m".into(),
            time: "s".into(),
            theta: "g s-1".into(),
        };
        Self {
            doc: FieldsDoc {
                format: FIELDS_FORMAT.into(),
                scenario: s.name.clone(),
                units,
                grid: GridDoc {
                    nx: grid.nx,
                    ny: grid.ny,
                    h: grid.h,
                },
                areas: AreasDoc {
                    d_xy: s.costmap.gamma_xy as f64 * grid.h,
                    count: [mx, my],
                },
                horizon_steps: s.costmap.steps,
                plan_period_s: s.costmap.dt_plan,
                geo: s.geo.as_ref().map(|g| GeoDoc {
                    origin: g.origin,
                    rotation_deg: g.rotation_deg,
                    start_time: g.start_time.clone(),
                }),
                source_names: s.sources.iter().map(|x| x.name.clone()).collect(),
                theta: Some(s.theta()),
                ..FieldsDoc::default()
            },
            next: 0,
        }
    }

    pub fn init(&mut self, info: &RunInfo) {
        self.doc.strategy = info.strategy.clone();
        self.doc.n_uavs = info.n_uavs;
        self.doc.frames.clear();
        self.doc.steps = StepSeries::default();
        self.next = 0;
    }

    pub fn step(&mut self, r: &StepRecord<'_>) {
        // The loop's clock accumulates steps (20.000000000000004 s); keep whole ns.
        let t = (r.t * 1e9).round() / 1e9;
        let st = &mut self.doc.steps;
        st.t.push(t);
        st.theta_std.push(
            r.theta_std
                .iter()
                .map(|v| Some(*v).filter(|v| v.is_finite()))
                .collect(),
        );
        st.sources.push(r.sources.to_vec());
        let every = self.doc.plan_period_s;
        if every > 0.0 && r.t >= self.next as f64 * every - 1e-9 {
            self.doc.frames.push(FieldFrame {
                t,
                estimate: r.estimate.to_vec(),
                std_error: r.variance.iter().map(|v| v.max(0.0).sqrt()).collect(),
                concentration: Some(r.concentration.to_vec()),
                chi3: Some(r.chi3.to_vec()),
            });
            while self.next as f64 * every <= r.t + 1e-9 {
                self.next += 1;
            }
        }
    }
}
