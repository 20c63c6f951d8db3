//! `spillsense init`: a scenario for a new incident from the responder's own data, an
//! area, a current forecast (CF-NetCDF, as CMEMS publishes it), AIS positions and a
//! fleet, written as a commented TOML file that `run`, `compare` and `live` accept.
//!
//! Every number the file holds is derived from the inputs by a rule written beside it:
//!
//! - **Grid.** Origin at the area's south-west corner, x east, y north; spacing `h` =
//!   `--resolution`; `N_x, N_y` the smallest multiples of the planner's `γ_xy` with
//!   `(N + 1) h` at least the area's width and height. At most [`MAX_STATES`] nodes.
//! - **Clock.** `[geo].start_time` is `--start`, or the current's first time; the run
//!   lasts `--duration` s and must end inside the current's time axis. With
//!   `--incident`, the truth leaks from then (`process.t_start`) and the observer knows
//!   it (`observer.leak_start`).
//! - **Sources.** One per MMSI of the AIS file whose track is inside the area at some
//!   time of the run (sampled every [`TRACK_SAMPLE_S`] s). Its leak rate is unknown: the
//!   file's `leak_rate` is only the simulated truth of `run` and `compare`.
//! - **Planner areas and timing.** `D_xy = γ_xy h` about [`AREA_M`] m, but at most
//!   [`MAX_AREAS_PER_SIDE`] areas a side (the MILP's size); `D_t = D_xy / v` (one area
//!   per `D_t` at the UAV speed `v`, as the paper's reference flies); `N_H` looks 40 %
//!   of the area's larger side ahead, 4 to 10 steps; `T_H = N_H D_t`.
//! - **Steps.** `process.dt = observer.dt` is half the TVD scheme's positivity bound
//!   for the current read (`process::cfl_dt_max_over`), at most 1 s.
//! - **Observer.** `kalman` with noise in physical units (`response_5km.toml`'s
//!   choices, which `RESULTS.md` measures).
use std::path::{Path, PathBuf};

use super::AppError;
use crate::geo::{Epoch, LocalFrame};
use crate::grid::Grid;
use crate::io::ais::{list_mmsis, read_ais_track, AisError, AisQuery, NumericTime};
use crate::io::netcdf_reader::{
    current_extent, read_current, Extent, Forcing, ForcingError, ForcingRequest,
};
use crate::io::FillPolicy;
use crate::process::{cfl_dt_max_over, cfl_samples, Advection, SourceTrack};
use crate::report::write_atomic;
use crate::scenario::Scenario;

use super::init_text::{scenario_text, Given, Text};
pub use super::init_text::{AREA_M, DIFFUSION, MAX_AREAS_PER_SIDE};

/// Largest `N_x N_y`: `scenarios/large_area_200.toml` (40 000 nodes, localized `P₃`,
/// the filter engine) peaks at 787 MiB (`BENCHMARKS.md`); memory grows with `n`.
pub const MAX_STATES: usize = 40_000;
/// Step of the track sampling that decides whether a ship crosses the area, s.
pub const TRACK_SAMPLE_S: f64 = 10.0;

/// What `init` is given (the CLI's options).
#[derive(Clone, Debug)]
pub struct InitOptions {
    /// South-west then north-east corner: `[lat0, lon0, lat1, lon1]`, degrees WGS84.
    pub area: [f64; 4],
    pub current: PathBuf,
    pub ais: PathBuf,
    pub uavs: usize,
    /// `[lat, lon]` of the launch point, degrees.
    pub launch: [f64; 2],
    pub out: PathBuf,
    /// Grid spacing `h`, m.
    pub resolution_m: f64,
    /// UTC of `t = 0` (ISO 8601); `None`: the current's first time.
    pub start: Option<String>,
    /// Run length, s.
    pub duration_s: f64,
    /// UTC when the leaks began (ISO 8601), at or before the start.
    pub incident: Option<String>,
    /// UAV cruise speed, m/s.
    pub uav_speed: f64,
    /// The simulated truth's leak rate per ship, g/s (a planning guess; unknown).
    pub leak_guess: f64,
}

/// What `init` found, for the command's summary.
#[derive(Clone, Debug)]
pub struct InitReport {
    pub grid: Grid,
    pub sources: Vec<u64>,
    pub dt_plan: f64,
    pub steps: usize,
    pub dt: f64,
}

fn bad(option: &str, why: impl std::fmt::Display) -> AppError {
    AppError::Invalid(format!("{option}: {why}"))
}

/// The `--current` forecast could not be read.
fn forcing(source: ForcingError) -> AppError {
    AppError::Forcing {
        option: "--current",
        source,
    }
}

/// The `--ais` file could not be read.
fn ais(source: AisError) -> AppError {
    AppError::Ais {
        option: "--ais",
        source,
    }
}

fn parse_time(option: &str, text: &str) -> Result<Epoch, AppError> {
    Epoch::parse(text).map_err(|e| bad(option, format!("`{text}` is not a UTC time: {e}")))
}

fn check_options(o: &InitOptions) -> Result<(), AppError> {
    let [la0, lo0, la1, lo1] = o.area;
    if !o.area.iter().all(|v| v.is_finite()) || la0.abs() > 85.0 || la1.abs() > 85.0 {
        return Err(bad("--area", "latitudes must be finite and within ±85°"));
    }
    if !(la1 > la0 && lo1 > lo0) {
        return Err(bad(
            "--area",
            format!("give the south-west corner first, then the north-east: got {la0},{lo0} then {la1},{lo1}"),
        ));
    }
    if !(o.resolution_m.is_finite() && (5.0..=2000.0).contains(&o.resolution_m)) {
        return Err(bad(
            "--resolution",
            format!("{} m is outside 5..2000 m", o.resolution_m),
        ));
    }
    if o.uavs == 0 || o.uavs > 16 {
        return Err(bad("--uavs", format!("{} UAVs: give 1 to 16", o.uavs)));
    }
    if !(o.uav_speed.is_finite() && o.uav_speed > 0.0 && o.uav_speed <= 40.0) {
        return Err(bad(
            "--uav-speed",
            format!("{} m/s is outside (0, 40] m/s", o.uav_speed),
        ));
    }
    if !(o.duration_s.is_finite() && (60.0..=86_400.0).contains(&o.duration_s)) {
        return Err(bad(
            "--duration",
            format!("{} s is outside 60..86400 s", o.duration_s),
        ));
    }
    if !(o.leak_guess.is_finite() && o.leak_guess > 0.0) {
        return Err(bad(
            "--leak-guess",
            format!("{} g/s must be positive", o.leak_guess),
        ));
    }
    Ok(())
}

/// `path` as the scenario file should name it: relative to the scenario's folder when
/// it lies below it, else absolute.
fn relative_to(path: &Path, dir: &Path) -> String {
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let (p, d) = (abs(path), abs(dir));
    p.strip_prefix(&d)
        .map(Path::to_path_buf)
        .unwrap_or(p)
        .display()
        .to_string()
}

/// The grid and the planner's `γ_xy` for an area of `w × h_m` metres at spacing `h`.
fn size_grid(w: f64, hgt: f64, h: f64) -> Result<(Grid, usize), AppError> {
    let interior = |len: f64| ((len / h) - 1.0).ceil().max(2.0) as usize;
    let (nx0, ny0) = (interior(w), interior(hgt));
    let mut gamma = (AREA_M / h).round().max(1.0) as usize;
    gamma = gamma
        .max(nx0.div_ceil(MAX_AREAS_PER_SIDE))
        .max(ny0.div_ceil(MAX_AREAS_PER_SIDE));
    let (nx, ny) = (nx0.div_ceil(gamma) * gamma, ny0.div_ceil(gamma) * gamma);
    if nx * ny > MAX_STATES {
        let h_min = (w.max(hgt) / (MAX_STATES as f64).sqrt()).ceil();
        return Err(bad(
            "--resolution",
            format!(
                "{nx} × {ny} = {} nodes at {h} m exceed the {MAX_STATES} this machine's \
                 memory is sized for (BENCHMARKS.md): use --resolution {h_min} or more, \
                 or a smaller --area",
                nx * ny
            ),
        ));
    }
    Ok((Grid::new(nx, ny, h), gamma))
}

/// Write the scenario of the module docs; nothing is written if it would not load.
pub fn init(o: &InitOptions) -> Result<InitReport, AppError> {
    check_options(o)?;
    let [la0, lo0, la1, lo1] = o.area;
    let frame = LocalFrame::new(la0, lo0, 0.0);
    let ne = frame.to_local(la1, lo1);
    let (grid, gamma) = size_grid(ne[0], ne[1], o.resolution_m)?;
    let side = (grid.nx + 1) as f64 * grid.h;
    let side_y = (grid.ny + 1) as f64 * grid.h;

    // The current: area and clock.
    let ext = current_extent(&o.current).map_err(forcing)?;
    let (nla, nlo) = frame.to_geodetic([side, side_y]);
    if la0 < ext.lat.0 || nla > ext.lat.1 || lo0 < ext.lon.0 || nlo > ext.lon.1 {
        return Err(bad(
            "--current",
            format!(
                "{} covers latitudes {:.4}..{:.4} and longitudes {:.4}..{:.4}, but the \
                 grid spans {la0:.4}..{nla:.4} N, {lo0:.4}..{nlo:.4} E: choose an --area \
                 inside the forecast, or a forecast that covers it",
                o.current.display(),
                ext.lat.0,
                ext.lat.1,
                ext.lon.0,
                ext.lon.1
            ),
        ));
    }
    let (epoch, t_start) = time_window(o, &ext)?;
    let t_end = o.duration_s;
    let forcing = read_current(
        &o.current,
        &ForcingRequest {
            frame: &frame,
            epoch,
            grid,
            spacing: None,
            window: [t_start, t_end],
            fill: FillPolicy::Error,
        },
    )
    .map_err(forcing)?;
    let (dt, bound) = choose_dt(&grid, &forcing, t_start, t_end)?;

    // The ships that cross the area.
    let area = [side, side_y];
    let sources = ships_inside(o, &frame, epoch, [t_start, t_end], area)?;

    // The launch point and the UAVs' starts, 20 m apart along x.
    let launch = launch_point(o, &frame, &grid, area)?;

    // Planner timing.
    let d_xy = gamma as f64 * grid.h;
    let dt_plan = ((d_xy / o.uav_speed) * 2.0).round().max(1.0) / 2.0;
    let steps = ((0.4 * side.max(side_y) / d_xy).round() as usize).clamp(4, 10);
    let out_dir = o
        .out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let text = scenario_text(&Text {
        o: Given {
            area: o.area,
            uavs: o.uavs,
            uav_speed: o.uav_speed,
            leak_guess: o.leak_guess,
            start: o.start.is_some(),
            incident: o.incident.is_some(),
        },
        grid,
        gamma,
        epoch,
        t_start,
        t_end,
        dt,
        bound,
        dt_plan,
        steps,
        sources: &sources,
        launch,
        current: relative_to(&o.current, out_dir),
        ais: relative_to(&o.ais, out_dir),
    });
    // Load it as `run` will, from a temporary file beside the output.
    super::ensure_dir(out_dir)?;
    let tmp = crate::io::temp_path(&o.out);
    write_atomic(&tmp, text.as_bytes()).map_err(AppError::io(&tmp))?;
    let loaded = Scenario::load(&tmp);
    let _ = std::fs::remove_file(&tmp);
    loaded.map_err(AppError::InitScenario)?;
    write_atomic(&o.out, text.as_bytes()).map_err(AppError::io(&o.out))?;
    Ok(InitReport {
        grid,
        sources,
        dt_plan,
        steps,
        dt,
    })
}

/// The clock of the run: the epoch of `t = 0` and the incident's `t_start ≤ 0`, both
/// inside the forecast's time span.
fn time_window(o: &InitOptions, ext: &Extent) -> Result<(Epoch, f64), AppError> {
    let first = Epoch {
        unix_seconds: ext.time_unix.0,
    };
    let epoch = match &o.start {
        Some(s) => parse_time("--start", s)?,
        None => first,
    };
    let t_start = match &o.incident {
        Some(s) => {
            let t = parse_time("--incident", s)?.unix_seconds - epoch.unix_seconds;
            if t > 0.0 {
                return Err(bad(
                    "--incident",
                    "is after the start: the leaks begin before estimation does, or at it",
                ));
            }
            t
        }
        None => 0.0,
    };
    let t_end = o.duration_s;
    let (f0, f1) = (
        epoch.scenario_seconds(ext.time_unix.0),
        epoch.scenario_seconds(ext.time_unix.1),
    );
    if t_start < f0 - 1e-6 {
        return Err(bad(
            if o.incident.is_some() { "--incident" } else { "--start" },
            format!(
                "the current begins at {}, {:.0} s after the {} ({}): start later or get an earlier forecast",
                first.to_iso8601(),
                f0 - t_start,
                if o.incident.is_some() { "incident" } else { "start" },
                Epoch { unix_seconds: epoch.unix_seconds + t_start }.to_iso8601()
            ),
        ));
    }
    if t_end > f1 + 1e-6 {
        return Err(bad(
            "--duration",
            format!(
                "the current ends at {}, {:.0} s before the run would: use --duration {:.0} or less, or a longer forecast",
                Epoch { unix_seconds: ext.time_unix.1 }.to_iso8601(),
                t_end - f1,
                f1.max(0.0)
            ),
        ));
    }
    Ok((epoch, t_start))
}

/// The observer's step, s, and the TVD positivity bound it was chosen under.
fn choose_dt(
    grid: &Grid,
    forcing: &Forcing,
    t_start: f64,
    t_end: f64,
) -> Result<(f64, f64), AppError> {
    let (bound, _) = cfl_dt_max_over(
        Advection::Tvd,
        grid,
        &forcing.flow,
        DIFFUSION,
        (t_start, t_end),
        cfl_samples(t_start, t_end),
    );
    // Half the bound, rounded down to a tenth of a second, at most 1 s.
    let dt = if bound.is_finite() {
        ((0.5 * bound).min(1.0) * 10.0).floor() / 10.0
    } else {
        1.0
    };
    if dt < 0.1 {
        return Err(bad(
            "--resolution",
            format!(
                "at {} m the forecast's current needs steps under {:.3} s (TVD positivity \
                 bound {bound:.3} s), too many for a run: use a coarser --resolution",
                grid.h,
                0.5 * bound
            ),
        ));
    }

    Ok((dt, bound))
}

/// The MMSIs of the ships of `--ais` inside the area (`[x, y]` extent, m) at some time
/// of `window`, sampled every `TRACK_SAMPLE_S`.
fn ships_inside(
    o: &InitOptions,
    frame: &LocalFrame,
    epoch: Epoch,
    window: [f64; 2],
    area: [f64; 2],
) -> Result<Vec<u64>, AppError> {
    let [t_start, t_end] = window;
    let [side, side_y] = area;
    let mmsis = list_mmsis(&o.ais).map_err(ais)?;
    let inside = |p: [f64; 2]| p[0] > 0.0 && p[1] > 0.0 && p[0] < side && p[1] < side_y;
    let mut sources = Vec::new();
    for &mmsi in &mmsis {
        let q = AisQuery {
            mmsi,
            frame,
            epoch,
            numeric_time: NumericTime::UnixSeconds,
        };
        let tr = read_ais_track(&o.ais, &q).map_err(ais)?;
        let n = ((t_end - t_start) / TRACK_SAMPLE_S).ceil() as usize;
        if (0..=n).any(|k| inside(tr.track.position(t_start + k as f64 * TRACK_SAMPLE_S))) {
            sources.push(mmsi);
        }
    }
    if sources.is_empty() {
        return Err(bad(
            "--ais",
            format!(
                "no ship of {} is inside the area between {} and t = {t_end} s (MMSIs in the file: {}): check the area, the start, or the file",
                o.ais.display(),
                Epoch { unix_seconds: epoch.unix_seconds + t_start }.to_iso8601(),
                mmsis.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
            ),
        ));
    }

    Ok(sources)
}

/// The launch point in grid metres: inside the area, one node from its edge, with room
/// for the UAVs side by side.
fn launch_point(
    o: &InitOptions,
    frame: &LocalFrame,
    grid: &Grid,
    area: [f64; 2],
) -> Result<[f64; 2], AppError> {
    let [side, side_y] = area;
    let launch = frame.to_local(o.launch[0], o.launch[1]);
    let spread = 20.0 * (o.uavs - 1) as f64;
    if !(launch[0] > grid.h
        && launch[1] > grid.h
        && launch[0] + spread < side - grid.h
        && launch[1] < side_y - grid.h)
    {
        return Err(bad(
            "--launch",
            format!(
                "{},{} is {:.0} m east, {:.0} m north of the area's south-west corner: it must lie inside the area ({side:.0} m × {side_y:.0} m, one node from its edge, with {spread:.0} m for the UAVs side by side)",
                o.launch[0], o.launch[1], launch[0], launch[1]
            ),
        ));
    }

    Ok(launch)
}
