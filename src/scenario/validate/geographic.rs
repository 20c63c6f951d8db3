//! Positions given as latitude/longitude, turned into local metres at load time.
use super::super::{Scenario, ScenarioError, TrackSpec};
use super::Check;

impl Scenario {
    /// Positions given as latitude/longitude become local metres through the `[geo]`
    /// frame (azimuthal equidistant about the origin, exact in 2-D).
    pub(super) fn resolve_geographic(&mut self, file: &str) -> Result<(), ScenarioError> {
        let c = Check { file };
        for i in 0..self.uavs.len() {
            let Some([lat, lon]) = self.uavs[i].q0_lat_lon else {
                continue;
            };
            let key = format!("uavs[{i}].q0_lat_lon");
            let geo = self.geo.as_ref().ok_or_else(|| {
                c.fail(
                    &key,
                    "a latitude/longitude needs a [geo] section with an origin",
                )
            })?;
            if !((-90.0..=90.0).contains(&lat) && lon.is_finite()) {
                return Err(c.fail(
                    &key,
                    format!("({lat}, {lon}) is not a latitude in [-90, 90] and a finite longitude"),
                ));
            }
            self.uavs[i].q0 = geo.frame().to_local(lat, lon);
        }
        for i in 0..self.sources.len() {
            let key = format!("sources[{i}].track");
            let needs = matches!(
                self.sources[i].track,
                TrackSpec::Fixed { lat_lon: true, .. } | TrackSpec::Waypoints { lat_lon: true, .. }
            );
            if !needs {
                continue;
            }
            let geo = self.geo.as_ref().ok_or_else(|| {
                c.fail(
                    &key,
                    "`lat_lon = true` needs a [geo] section with an origin",
                )
            })?;
            let frame = geo.frame();
            let conv = |j: usize, p: [f64; 2]| -> Result<[f64; 2], ScenarioError> {
                if (-90.0..=90.0).contains(&p[0]) && p[1].is_finite() {
                    Ok(frame.to_local(p[0], p[1]))
                } else {
                    Err(c.fail(
                        format!("{key}[{j}]"),
                        format!(
                            "({}, {}) is not a latitude in [-90, 90] and a finite longitude",
                            p[0], p[1]
                        ),
                    ))
                }
            };
            match &mut self.sources[i].track {
                TrackSpec::Fixed { position, lat_lon } => {
                    *position = conv(0, *position)?;
                    *lat_lon = false;
                }
                TrackSpec::Waypoints {
                    points, lat_lon, ..
                } => {
                    for (j, p) in points.iter_mut().enumerate() {
                        *p = conv(j, *p)?;
                    }
                    *lat_lon = false;
                }
                _ => {}
            }
        }
        let lists = [
            (
                "strategies.static.positions_lat_lon",
                self.strategies.fixed.positions_lat_lon.clone(),
            ),
            (
                "strategies.circular.centres_lat_lon",
                self.strategies.circular.centres_lat_lon.clone(),
            ),
        ];
        for (which, (key, list)) in lists.into_iter().enumerate() {
            if list.is_empty() {
                continue;
            }
            let geo = self.geo.as_ref().ok_or_else(|| {
                c.fail(
                    key,
                    "latitudes/longitudes need a [geo] section with an origin",
                )
            })?;
            let frame = geo.frame();
            let mut local = Vec::with_capacity(list.len());
            for (j, [lat, lon]) in list.into_iter().enumerate() {
                if !((-90.0..=90.0).contains(&lat) && lon.is_finite()) {
                    return Err(c.fail(
                        format!("{key}[{j}]"),
                        format!(
                            "({lat}, {lon}) is not a latitude in [-90, 90] and a finite longitude"
                        ),
                    ));
                }
                local.push(frame.to_local(lat, lon));
            }
            if which == 0 {
                self.strategies.fixed.positions = local;
            } else {
                self.strategies.circular.centres = local;
            }
        }
        Ok(())
    }
}
