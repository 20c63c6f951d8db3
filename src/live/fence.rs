//! The geofence: an inclusion polygon of the response area, uploaded to every vehicle
//! before its first plan (`[live].fence`), through the mission protocol with
//! `mission_type = FENCE` and acknowledged like a mission.
//!
//! The polygon is the domain `[0, L_x] × [0, L_y]` less `[live].fence_margin_m` on
//! every side, four `MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION` items (param1 = the
//! vertex count, x/y = latitude/longitude · 10⁷, `MAV_FRAME_GLOBAL`), counter-clockwise
//! from the south-west corner. An autopilot that holds the fence keeps the vehicle
//! inside it when a plan, or a lost link, would take it out.
use mavlink::dialects::ardupilotmega::{MavCmd, MavFrame, MavMissionType, MISSION_ITEM_INT_DATA};

use crate::geo::LocalFrame;
use crate::grid::Grid;

/// The fence's corners in the local frame (m), counter-clockwise from south-west.
pub fn fence_polygon(grid: &Grid, margin_m: f64) -> Vec<[f64; 2]> {
    let [lx, ly] = grid.extent();
    let m = margin_m;
    vec![[m, m], [lx - m, m], [lx - m, ly - m], [m, ly - m]]
}

/// The fence as mission items (the upload sets `seq` and the target).
pub fn fence_items(poly: &[[f64; 2]], frame: &LocalFrame) -> Vec<MISSION_ITEM_INT_DATA> {
    poly.iter()
        .map(|&q| {
            let (lat, lon) = frame.to_geodetic(q);
            MISSION_ITEM_INT_DATA {
                param1: poly.len() as f32,
                x: (lat * 1e7).round() as i32,
                y: (lon * 1e7).round() as i32,
                command: MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                frame: MavFrame::MAV_FRAME_GLOBAL,
                mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
                autocontinue: 1,
                ..Default::default()
            }
        })
        .collect()
}

/// The inclusion polygon of fence items (local m); `None` when they hold none.
pub fn polygon_of(items: &[MISSION_ITEM_INT_DATA], frame: &LocalFrame) -> Option<Vec<[f64; 2]>> {
    let poly: Vec<[f64; 2]> = items
        .iter()
        .filter(|it| it.command == MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION)
        .map(|it| frame.to_local(it.x as f64 * 1e-7, it.y as f64 * 1e-7))
        .collect();
    (poly.len() >= 3).then_some(poly)
}

/// Whether `q` is inside the polygon (even-odd rule; on an edge counts as inside up to
/// round-off).
pub fn inside(poly: &[[f64; 2]], q: [f64; 2]) -> bool {
    let mut c = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + n - 1) % n]);
        if (a[1] > q[1]) != (b[1] > q[1]) {
            let x = a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if q[0] < x {
                c = !c;
            }
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fence_round_trips_through_its_items() {
        let grid = Grid {
            nx: 9,
            ny: 9,
            h: 50.0,
        };
        let frame = LocalFrame::new(63.4305, 10.3951, 0.0);
        let poly = fence_polygon(&grid, 10.0);
        assert_eq!(poly[2], [490.0, 490.0]);
        let back = polygon_of(&fence_items(&poly, &frame), &frame).unwrap();
        for (a, b) in poly.iter().zip(&back) {
            // 1e-7 degrees of latitude is 1.1 cm.
            assert!(
                (a[0] - b[0]).abs() < 0.02 && (a[1] - b[1]).abs() < 0.02,
                "{a:?} {b:?}"
            );
        }
        assert!(inside(&back, [250.0, 250.0]));
        assert!(inside(&back, [11.0, 489.0]));
        assert!(!inside(&back, [5.0, 250.0]));
        assert!(!inside(&back, [250.0, 495.0]));
        assert!(!inside(&back, [-1.0, -1.0]));
    }
}
