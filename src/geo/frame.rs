//! The local frame: WGS84 azimuthal-equidistant coordinates about an origin, rotated
//! to the grid.
//!
//! For a point `P`, the geodesic inverse problem origin → `P` (geographiclib, WGS84)
//! gives the distance `s` and the azimuth `α` at the origin (clockwise from north).
//! Then `east = s sin α`, `north = s cos α`, and the grid coordinates are
//!
//! ```text
//! x =  east cos θ + north sin θ
//! y = −east sin θ + north cos θ
//! ```
//!
//! with `θ = rotation_deg`, **the angle of the grid's x axis measured counter-clockwise
//! from east** (so `θ = 90°` makes x point north and y west). The reverse map rotates
//! back and solves the geodesic direct problem from the origin with `s = √(e² + n²)`,
//! `α = atan2(e, n)`. Distances from the origin are exactly geodesic distances (the
//! azimuthal-equidistant property); away from the origin the frame's axes turn against
//! true east/north by the meridian convergence (about `d tan φ / R`, 1.4·10⁻⁴ rad at
//! 500 m east of 60° N), which [`LocalFrame::velocity_to_local`] accounts for.
use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};

/// A georeferenced local frame (see the module docs for the convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFrame {
    /// Latitude of the origin (degrees north, WGS84).
    pub origin_lat: f64,
    /// Longitude of the origin (degrees east, WGS84).
    pub origin_lon: f64,
    /// Angle of the grid's x axis counter-clockwise from east (degrees).
    pub rotation_deg: f64,
}

/// Step (m) of the central differences in [`LocalFrame::velocity_to_local`].
const JACOBIAN_STEP: f64 = 10.0;

impl LocalFrame {
    pub fn new(origin_lat: f64, origin_lon: f64, rotation_deg: f64) -> Self {
        Self {
            origin_lat,
            origin_lon,
            rotation_deg,
        }
    }

    fn cos_sin(&self) -> (f64, f64) {
        let t = self.rotation_deg.to_radians();
        (t.cos(), t.sin())
    }

    /// Grid coordinates `[x, y]` (m) of a WGS84 point.
    pub fn to_local(&self, lat: f64, lon: f64) -> [f64; 2] {
        let (s, azi, _, _): (f64, f64, f64, f64) =
            Geodesic::wgs84().inverse(self.origin_lat, self.origin_lon, lat, lon);
        let a = azi.to_radians();
        let (e, n) = (s * a.sin(), s * a.cos());
        let (c, si) = self.cos_sin();
        [e * c + n * si, -e * si + n * c]
    }

    /// East/north offsets (m) of grid coordinates, before the geodesic step.
    pub fn to_east_north(&self, p: [f64; 2]) -> [f64; 2] {
        let (c, s) = self.cos_sin();
        [p[0] * c - p[1] * s, p[0] * s + p[1] * c]
    }

    /// WGS84 `(lat, lon)` of grid coordinates `[x, y]` (m); `lon` in −180…180.
    pub fn to_geodetic(&self, p: [f64; 2]) -> (f64, f64) {
        let [e, n] = self.to_east_north(p);
        let s = e.hypot(n);
        if s == 0.0 {
            return (self.origin_lat, wrap180(self.origin_lon));
        }
        let azi = e.atan2(n).to_degrees();
        let (lat, lon): (f64, f64) =
            Geodesic::wgs84().direct(self.origin_lat, self.origin_lon, azi, s);
        (lat, wrap180(lon))
    }

    /// The Jacobian `J` of the frame at a point: `J · [de, dn]` is the grid displacement
    /// of a displacement of `de` m east and `dn` m north there. Row-major `[[∂x/∂e,
    /// ∂x/∂n], [∂y/∂e, ∂y/∂n]]`, by central differences over ±10 m geodesics.
    pub fn jacobian(&self, lat: f64, lon: f64) -> [[f64; 2]; 2] {
        let g = Geodesic::wgs84();
        let d = JACOBIAN_STEP;
        let at = |azi: f64| {
            let (la, lo): (f64, f64) = g.direct(lat, lon, azi, d);
            self.to_local(la, lo)
        };
        let (pe, pw, pn, ps) = (at(90.0), at(270.0), at(0.0), at(180.0));
        [
            [(pe[0] - pw[0]) / (2.0 * d), (pn[0] - ps[0]) / (2.0 * d)],
            [(pe[1] - pw[1]) / (2.0 * d), (pn[1] - ps[1]) / (2.0 * d)],
        ]
    }

    /// A vector given as eastward/northward components at `(lat, lon)` (a current, a
    /// wind) in grid components.
    pub fn velocity_to_local(&self, lat: f64, lon: f64, en: [f64; 2]) -> [f64; 2] {
        let j = self.jacobian(lat, lon);
        [
            j[0][0] * en[0] + j[0][1] * en[1],
            j[1][0] * en[0] + j[1][1] * en[1],
        ]
    }

    /// The inverse of [`Self::velocity_to_local`]: grid components to east/north.
    pub fn velocity_to_east_north(&self, lat: f64, lon: f64, xy: [f64; 2]) -> [f64; 2] {
        let j = self.jacobian(lat, lon);
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        [
            (j[1][1] * xy[0] - j[0][1] * xy[1]) / det,
            (-j[1][0] * xy[0] + j[0][0] * xy[1]) / det,
        ]
    }

    /// One line stating the frame, for output files.
    pub fn frame_description(&self) -> String {
        format!(
            "WGS84 azimuthal-equidistant frame about (lat {:.8}, lon {:.8}) (geodesic \
             distance and azimuth from the origin, GeographicLib); x east, y north, \
             rotated by {} degrees counter-clockwise (x axis at {} degrees counter-clockwise \
             from east); units m",
            self.origin_lat, self.origin_lon, self.rotation_deg, self.rotation_deg
        )
    }
}

/// A longitude in −180…180.
pub fn wrap180(lon: f64) -> f64 {
    let l = (lon + 180.0).rem_euclid(360.0) - 180.0;
    if l == -180.0 && lon > 0.0 {
        180.0
    } else {
        l
    }
}
