//! Where the map is: latitude/longitude gridlines over the domain of a georeferenced
//! run, and a GeoJSON coastline, both in local metres (x east, y north, origin at the
//! south-west corner; the frame of [`crate::geo::LocalFrame`]). No tile server.
use serde::Serialize;
use serde_json::Value;

use crate::geo::LocalFrame;

/// One gridline: its value (degrees; latitude north positive, longitude east
/// positive) and its points in local metres.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Gridline {
    pub value: f64,
    pub points: Vec<[f64; 2]>,
}

/// Parallels and meridians across a domain.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Graticule {
    /// Spacing of the lines, degrees.
    pub step_deg: f64,
    pub lat: Vec<Gridline>,
    pub lon: Vec<Gridline>,
}

/// A "nice" spacing (1, 2 or 5 × 10ᵏ degrees) giving about 3–6 lines over `span`.
fn nice_step(span: f64) -> f64 {
    let raw = (span / 4.0).max(1e-9);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

/// The gridlines over `[0, extent[0]] × [0, extent[1]]` m, with a margin of one line
/// so the lines reach the corners of a rotated grid; 24 points per line.
pub fn graticule(frame: &LocalFrame, extent: [f64; 2]) -> Graticule {
    let corners = [
        [0.0, 0.0],
        [extent[0], 0.0],
        [0.0, extent[1]],
        [extent[0], extent[1]],
    ]
    .map(|p| frame.to_geodetic(p));
    let lo = |f: fn(&(f64, f64)) -> f64| corners.iter().map(f).fold(f64::INFINITY, f64::min);
    let hi = |f: fn(&(f64, f64)) -> f64| corners.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
    let (lat0, lat1) = (lo(|c| c.0), hi(|c| c.0));
    let (lon0, lon1) = (lo(|c| c.1), hi(|c| c.1));
    let step = nice_step((lat1 - lat0).max((lon1 - lon0) * lat0.to_radians().cos()));
    let values = |a: f64, b: f64| -> Vec<f64> {
        let (i0, i1) = ((a / step).floor() as i64 - 1, (b / step).ceil() as i64 + 1);
        (i0..=i1).map(|i| i as f64 * step).collect()
    };
    let samples = |a: f64, b: f64| (0..24).map(move |k| a + (b - a) * k as f64 / 23.0);
    let (pad_lat, pad_lon) = (step, step);
    let lat = values(lat0, lat1)
        .into_iter()
        .map(|v| Gridline {
            value: v,
            points: samples(lon0 - pad_lon, lon1 + pad_lon)
                .map(|lon| frame.to_local(v, lon))
                .collect(),
        })
        .collect();
    let lon = values(lon0, lon1)
        .into_iter()
        .map(|v| Gridline {
            value: v,
            points: samples(lat0 - pad_lat, lat1 + pad_lat)
                .map(|lat| frame.to_local(lat, v))
                .collect(),
        })
        .collect();
    Graticule {
        step_deg: step,
        lat,
        lon,
    }
}

/// The lines of a GeoJSON document (`[lon, lat]` positions, RFC 7946) in local
/// metres: every LineString, MultiLineString, Polygon ring and MultiPolygon ring, in
/// Features, FeatureCollections and GeometryCollections. Points are ignored.
pub fn coastline_lines(doc: &Value, frame: &LocalFrame) -> Result<Vec<Vec<[f64; 2]>>, String> {
    let mut out = Vec::new();
    walk(doc, frame, &mut out)?;
    if out.is_empty() {
        return Err("no LineString or Polygon in the GeoJSON".into());
    }
    Ok(out)
}

fn line(v: &Value, frame: &LocalFrame) -> Result<Vec<[f64; 2]>, String> {
    let pts = v
        .as_array()
        .ok_or("a line's coordinates are not an array")?;
    pts.iter()
        .map(|p| {
            let lon = p.get(0).and_then(Value::as_f64);
            let lat = p.get(1).and_then(Value::as_f64);
            match (lon, lat) {
                (Some(lon), Some(lat)) if (-90.0..=90.0).contains(&lat) && lon.is_finite() => {
                    Ok(frame.to_local(lat, lon))
                }
                _ => Err(format!("`{p}` is not a [lon, lat] position")),
            }
        })
        .collect()
}

fn walk(v: &Value, frame: &LocalFrame, out: &mut Vec<Vec<[f64; 2]>>) -> Result<(), String> {
    let coords = || v.get("coordinates").ok_or("a geometry without coordinates");
    let arr = |c: &Value| c.as_array().cloned().unwrap_or_default();
    match v.get("type").and_then(Value::as_str) {
        Some("FeatureCollection") => {
            for f in arr(v.get("features").unwrap_or(&Value::Null)) {
                walk(&f, frame, out)?;
            }
        }
        Some("Feature") => {
            if let Some(g) = v.get("geometry").filter(|g| !g.is_null()) {
                walk(g, frame, out)?;
            }
        }
        Some("GeometryCollection") => {
            for g in arr(v.get("geometries").unwrap_or(&Value::Null)) {
                walk(&g, frame, out)?;
            }
        }
        Some("LineString") => out.push(line(coords()?, frame)?),
        Some("MultiLineString") | Some("Polygon") => {
            for l in arr(coords()?) {
                out.push(line(&l, frame)?);
            }
        }
        Some("MultiPolygon") => {
            for poly in arr(coords()?) {
                for l in arr(&poly) {
                    out.push(line(&l, frame)?);
                }
            }
        }
        Some("Point") | Some("MultiPoint") => {}
        Some(t) => return Err(format!("unknown GeoJSON type `{t}`")),
        None => return Err("a GeoJSON object without `type`".into()),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gridlines_pass_through_their_latitude_and_longitude() {
        let f = LocalFrame::new(60.0, 5.0, 0.0);
        let g = graticule(&f, [500.0, 500.0]);
        assert!(g.lat.len() >= 3 && g.lon.len() >= 3, "{g:?}");
        for l in &g.lat {
            for p in &l.points {
                // 1e-9 degrees ≈ 0.1 mm: the round trip of the azimuthal-equidistant frame.
                assert!((f.to_geodetic(*p).0 - l.value).abs() < 1e-9);
            }
        }
        let doc: Value = serde_json::json!({"type": "FeatureCollection", "features": [
            {"type": "Feature", "geometry": {"type": "LineString", "coordinates": [[5.0, 60.0], [5.001, 60.001]]}},
            {"type": "Feature", "geometry": {"type": "Point", "coordinates": [5.0, 60.0]}}]});
        let lines = coastline_lines(&doc, &f).unwrap();
        assert_eq!(lines.len(), 1);
        assert!(lines[0][0][0].abs() < 1e-6 && lines[0][0][1].abs() < 1e-6);
        let bad = serde_json::json!({"type": "LineString", "coordinates": [[5.0, 91.0]]});
        assert!(coastline_lines(&bad, &f)
            .unwrap_err()
            .contains("[lon, lat]"));
    }
}
