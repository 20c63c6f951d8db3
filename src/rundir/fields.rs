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
//! seconds. `spillsense serve` reads it; any process that writes the same two files
//! the same way ([`FieldsWriter`]) can drive the map.
//!
//! Two files, so that a live run's write costs one frame, not the run: `fields.json`
//! holds everything but the frames (rewritten atomically; its step records grow by a few
//! hundred bytes per record step), and `frames.jsonl` the frames, one [`FieldFrame`]
//! per line in time order, appended a whole line per write. A reader takes the complete
//! lines and leaves a last line without its newline for the next read
//! ([`read_new_frames`]), so it never sees half a frame, and it can read only what was
//! appended since it last looked. (Format `spillsense-fields/1` had the frames inside
//! `fields.json`; [`read_fields`] still reads it.)
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::RunDirError;

use crate::scenario::Scenario;
use crate::simulation::{RunInfo, StepRecord};

/// The format tag of `fields.json`.
pub const FIELDS_FORMAT: &str = "spillsense-fields/2";
/// The file of everything but the frames.
pub const FIELDS_FILE: &str = "fields.json";
/// The frames, one JSON [`FieldFrame`] per line (module docs).
pub const FRAMES_FILE: &str = "frames.jsonl";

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
    /// Every `D_t`; on disk in [`FRAMES_FILE`], not in `fields.json` (format /1 had
    /// them here, and is still read).
    #[serde(default, skip_serializing)]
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
                concentration: r.truth.as_ref().map(|tr| tr.concentration.to_vec()),
                chi3: r.truth.as_ref().map(|tr| tr.chi3.to_vec()),
            });
            while self.next as f64 * every <= r.t + 1e-9 {
                self.next += 1;
            }
        }
    }
}

/// Writes one folder's `fields.json` and `frames.jsonl` (module docs), remembering
/// which frames are on disk already.
#[derive(Clone, Debug, Default)]
pub struct FieldsWriter {
    /// Frames in `frames.jsonl`; `None` before the first write, which starts it anew.
    on_disk: Option<usize>,
}

impl FieldsWriter {
    /// Append the frames of `doc` not yet on disk, a line per write, then replace
    /// `fields.json`. Returns the largest single write in bytes. A `doc` with fewer
    /// frames than are on disk (a new run into the same folder) starts the file anew.
    pub fn write(&mut self, dir: &Path, doc: &FieldsDoc) -> Result<usize, RunDirError> {
        let io = |p: &Path| {
            let path = p.to_path_buf();
            move |source: std::io::Error| RunDirError::Write { path, source }
        };
        let fp = dir.join(FRAMES_FILE);
        let start = self.on_disk.filter(|&k| k <= doc.frames.len());
        let mut file = match start {
            Some(_) => std::fs::OpenOptions::new().append(true).open(&fp),
            None => std::fs::File::create(&fp),
        }
        .map_err(io(&fp))?;
        let mut largest = 0;
        for f in &doc.frames[start.unwrap_or(0)..] {
            let mut line = serde_json::to_vec(f).map_err(|e| io(&fp)(e.into()))?;
            line.push(b'\n');
            file.write_all(&line).map_err(io(&fp))?;
            largest = largest.max(line.len());
        }
        self.on_disk = Some(doc.frames.len());
        let hp = dir.join(FIELDS_FILE);
        let text = serde_json::to_string(doc).map_err(|e| io(&hp)(e.into()))?;
        crate::report::write_atomic(&hp, text.as_bytes()).map_err(io(&hp))?;
        Ok(largest.max(text.len()))
    }
}

/// The complete lines of `frames.jsonl` after byte `*offset`, parsed and appended to
/// `into`; `*offset` moves past them. A last line without its newline is left for the
/// next call (a writer is appending it). A file shorter than `*offset` was started
/// anew: `into` is cleared and it is read from the start. A missing file is no frames.
pub fn read_new_frames(
    path: &Path,
    offset: &mut u64,
    into: &mut Vec<FieldFrame>,
) -> Result<(), RunDirError> {
    let bad = |e: String| RunDirError::Invalid(format!("{}: {e}", path.display()));
    let mut f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            into.clear();
            *offset = 0;
            return Ok(());
        }
        Err(e) => return Err(bad(e.to_string())),
    };
    let len = f.metadata().map_err(|e| bad(e.to_string()))?.len();
    if len < *offset {
        into.clear();
        *offset = 0;
    }
    f.seek(SeekFrom::Start(*offset))
        .map_err(|e| bad(e.to_string()))?;
    let mut buf = Vec::new();
    f.read_to_end(&mut buf).map_err(|e| bad(e.to_string()))?;
    let complete = buf.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let mut line_no = into.len();
    for line in buf[..complete]
        .split(|&b| b == b'\n')
        .filter(|l| !l.is_empty())
    {
        line_no += 1;
        let frame: FieldFrame =
            serde_json::from_slice(line).map_err(|e| bad(format!("line {line_no}: {e}")))?;
        into.push(frame);
    }
    *offset += complete as u64;
    Ok(())
}

/// `fields.json` of `dir` with its frames: from `frames.jsonl`, or inline (format /1).
pub fn read_fields(dir: &Path) -> Result<FieldsDoc, RunDirError> {
    let hp = dir.join(FIELDS_FILE);
    let text = std::fs::read_to_string(&hp)
        .map_err(|e| RunDirError::Invalid(format!("{}: {e}", hp.display())))?;
    let mut doc: FieldsDoc = serde_json::from_str(&text)
        .map_err(|e| RunDirError::Invalid(format!("{}: {e}", hp.display())))?;
    if doc.format != "spillsense-fields/1" {
        let mut offset = 0;
        read_new_frames(&dir.join(FRAMES_FILE), &mut offset, &mut doc.frames)?;
    }
    Ok(doc)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(t: f64) -> FieldFrame {
        FieldFrame {
            t,
            estimate: vec![t, 2.0 * t],
            std_error: vec![1.0, 0.5],
            ..FieldFrame::default()
        }
    }

    /// The writer appends, the reader takes whole lines from where it stopped, leaves a
    /// half-written line for later, and starts again on a file that was started anew.
    #[test]
    fn frames_are_appended_and_read_incrementally() {
        let dir = tempfile::tempdir().unwrap();
        let mut doc = FieldsDoc {
            format: FIELDS_FORMAT.into(),
            frames: vec![frame(0.0), frame(5.0)],
            ..FieldsDoc::default()
        };
        let mut w = FieldsWriter::default();
        w.write(dir.path(), &doc).unwrap();
        let fp = dir.path().join(FRAMES_FILE);
        let (mut off, mut got) = (0, Vec::new());
        read_new_frames(&fp, &mut off, &mut got).unwrap();
        assert_eq!(got, doc.frames);
        let first = std::fs::read(&fp).unwrap();
        assert_eq!(off, first.len() as u64);

        doc.frames.push(frame(10.0));
        w.write(dir.path(), &doc).unwrap();
        let all = std::fs::read(&fp).unwrap();
        assert_eq!(&all[..first.len()], &first[..], "rewritten, not appended");
        // A writer half-way through the next line.
        let mut f = std::fs::OpenOptions::new().append(true).open(&fp).unwrap();
        f.write_all(br#"{"t":15.0,"estim"#).unwrap();
        read_new_frames(&fp, &mut off, &mut got).unwrap();
        assert_eq!(got, doc.frames, "only the complete line is new");
        assert_eq!(off, all.len() as u64);
        // fields.json has no frames; read_fields puts them back.
        let header = std::fs::read_to_string(dir.path().join(FIELDS_FILE)).unwrap();
        assert!(!header.contains("frames"), "{header}");
        let mut back = read_fields(dir.path());
        assert!(back.is_ok());
        assert_eq!(back.as_mut().unwrap().frames, doc.frames);

        // A new run into the same folder: the file is shorter than the offset.
        let fresh = FieldsDoc {
            frames: vec![frame(0.0)],
            ..doc.clone()
        };
        FieldsWriter::default().write(dir.path(), &fresh).unwrap();
        read_new_frames(&fp, &mut off, &mut got).unwrap();
        assert_eq!(got, fresh.frames);
    }

    /// Format /1 kept the frames inside `fields.json`; it is still read.
    #[test]
    fn format_1_with_inline_frames_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let mut v = serde_json::to_value(FieldsDoc::default()).unwrap();
        v["format"] = "spillsense-fields/1".into();
        v["frames"] = serde_json::to_value(vec![frame(0.0), frame(5.0)]).unwrap();
        std::fs::write(dir.path().join(FIELDS_FILE), v.to_string()).unwrap();
        let doc = read_fields(dir.path()).unwrap();
        assert_eq!(doc.frames, vec![frame(0.0), frame(5.0)]);
    }
}
