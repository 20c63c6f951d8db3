//! spillsense: adaptive sampling of an oil spill with a UAV sensor network.
pub mod costmap;
pub mod planning;
pub mod vehicle;
