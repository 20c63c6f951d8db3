//! The true process of the paper's Section II-A/C: current fields, moving sources and
//! the discretised advection–diffusion model (5).
mod flow;
mod model;
mod source;

pub use flow::{Axis, FlowField, GriddedFlow, PaperFlow, UniformFlow};
pub use model::{
    integrate, Boundary, BoundaryCondition, Operators, ProcessModel, Rk4Workspace, SourceScaling,
};
pub use source::{FixedSource, PaperTrack, SourceTrack, WaypointTrack};
