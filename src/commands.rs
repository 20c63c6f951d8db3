//! The commands whose options and bodies are long enough to stand alone: each takes
//! its clap `Args` and runs the library, printing what it reports (`main.rs` only
//! dispatches).
use std::path::PathBuf;

use spillsense::app::{self, AppError};
use spillsense::costmap::Measure;
use spillsense::planning::{self, Backend, PlannerSettings};
use spillsense::scenario::Scenario;

#[derive(clap::Args)]
pub struct PlanArgs {
    /// Cost map CSV `k,m,n,U` (1-based step and area indices), as the cost map writes it.
    #[arg(long)]
    cost: PathBuf,
    /// The area `M,N` each UAV holds now; one per UAV.
    #[arg(long = "start", required = true, value_parser = planning::parse_area)]
    starts: Vec<(usize, usize)>,
    /// The area `M,N` each UAV held before its start (step −1, for anti-winding
    /// across replans); one per UAV in `--start` order, or none.
    #[arg(long = "previous", value_parser = planning::parse_area)]
    previous: Vec<(usize, usize)>,
    #[arg(long, value_enum, default_value_t = Backend::Fleet)]
    backend: Backend,
    /// Solver time limit, s.
    #[arg(long, default_value_t = PlannerSettings::default().time_limit_s)]
    time_limit: f64,
    /// Relative MIP gap.
    #[arg(long, default_value_t = PlannerSettings::default().mip_rel_gap)]
    gap: f64,
    /// Allow a UAV to hold its area for a step.
    #[arg(long)]
    hover: bool,
    /// Drop the anti-winding constraint.
    #[arg(long, conflicts_with = "anti_winding")]
    no_anti_winding: bool,
    /// Anti-winding threshold (L∞ areas between steps k and k+2).
    #[arg(long)]
    anti_winding: Option<usize>,
    /// Minimum L∞ distance between UAVs at the same step.
    #[arg(long, default_value_t = PlannerSettings::default().separation)]
    separation: usize,
    /// An area `M,N` no UAV may enter; repeatable.
    #[arg(long = "no-fly", value_parser = planning::parse_area)]
    no_fly: Vec<(usize, usize)>,
}

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Interior nodes per side (same 500 m domain, finer h).
    #[arg(long, value_delimiter = ',', default_value = "9,19,39")]
    grids: Vec<usize>,
    #[arg(long, value_delimiter = ',', default_value = "2,4,8")]
    uavs: Vec<usize>,
    /// Cost measure (as `costmap.measure`).
    #[arg(long, value_enum, default_value_t = Measure::ThetaTraceLogDet, hide_possible_values = true)]
    measure: Measure,
    /// Samples per figure (median, min and max are reported).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Simulated seconds of closed loop for the real-time factor, timed after the cost
    /// map's past horizon T_H has filled (0: skip).
    #[arg(long, default_value_t = 20.0)]
    closed_loop_seconds: f64,
    /// Also time the whole `compare` on this scenario (`repeats` runs).
    #[arg(long)]
    compare: Option<PathBuf>,
}

#[derive(clap::Args)]
pub struct SweepArgs {
    scenario: PathBuf,
    #[arg(long)]
    seeds: usize,
    /// `all`, or a list like `adaptive:log_det,adaptive:sensitivity,random_cost,static`
    /// (default: the scenario's `strategies.run`).
    #[arg(long)]
    strategies: Option<String>,
    /// Run only slice I of N of the sorted (strategy, seed) list, e.g. `2/8`. Without
    /// it, in a Slurm job array (`--array=0-(N-1)`), the task's shard:
    /// I = SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN + 1 of N = SLURM_ARRAY_TASK_COUNT.
    #[arg(long, value_parser = |s: &str| app::parse_shard(s).map_err(|e| e.to_string()))]
    shard: Option<(usize, usize)>,
    /// Perturb each UAV's start by up to this many metres per seed.
    #[arg(long, default_value_t = 0.0)]
    jitter_uav_m: f64,
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
pub struct FlySimArgs {
    scenario: PathBuf,
    /// Vehicle seconds per wall second.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Fraction of packets dropped in each direction, in [0, 1).
    #[arg(long, default_value_t = 0.0)]
    drop: f64,
    /// NACK the first mission upload.
    #[arg(long)]
    nack_first: bool,
    /// Ignore the first mission upload (and its retries).
    #[arg(long)]
    ignore_first: bool,
    /// Ask for items with the legacy MISSION_REQUEST.
    #[arg(long)]
    legacy_request: bool,
    /// ArduPilot conventions: home item at seq 0.
    #[arg(long)]
    ardupilot_home: bool,
    /// Refuse every geofence upload, as an autopilot without fence support does.
    #[arg(long)]
    nack_fence: bool,
    /// `UAV:T1:T2`: UAV (1-based) is silent from T1 to T2 s of vehicle time; repeatable.
    #[arg(long = "silent")]
    silent: Vec<String>,
    /// Seed of the packet drops.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the true θ and c every `strategies.record_dt` as CSV.
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Sign with this key file (32 raw bytes or 64 hex digits).
    #[arg(long)]
    signing_key: Option<PathBuf>,
    /// Seconds before t = 0 that the autopilots booted: one value for all, or one
    /// per UAV (comma-separated). Try it with `[live].clock = "system_time"`.
    #[arg(long, value_delimiter = ',')]
    boot_offset: Vec<f64>,
    /// `ID:S`: readings come from component ID (e.g. 191, a companion computer)
    /// whose clock booted S seconds before t = 0.
    #[arg(long)]
    sensor_component: Option<String>,
    /// `UAV:T`: UAV (1-based) sits disarmed on deck until T s of vehicle time, then
    /// arms in the mode its `command` needs; repeatable.
    #[arg(long = "arm-at")]
    arm_at: Vec<String>,
}

#[derive(clap::Args)]
pub struct LiveArgs {
    scenario: PathBuf,
    #[arg(long)]
    out: PathBuf,
    /// Also serve the running mission on a map at http://ADDR/ (e.g.
    /// 127.0.0.1:8080), as `spillsense serve` does; keeps serving after the
    /// mission until interrupted.
    #[cfg(feature = "serve")]
    #[arg(long, value_name = "ADDR")]
    serve: Option<std::net::SocketAddr>,
}

/// `spillsense init`'s options (`app::InitOptions`).
#[cfg(feature = "netcdf")]
#[derive(clap::Args)]
pub struct InitArgs {
    /// South-west then north-east corner, degrees WGS84: LAT0,LON0,LAT1,LON1.
    #[arg(long, value_parser = degrees::<4>, allow_hyphen_values = true)]
    area: [f64; 4],
    /// Current forecast, CF-NetCDF (uo/vo or eastward/northward_sea_water_velocity).
    #[arg(long)]
    current: PathBuf,
    /// AIS positions, CSV with time, mmsi, lat, lon columns.
    #[arg(long)]
    ais: PathBuf,
    #[arg(long)]
    uavs: usize,
    /// Launch point, degrees: LAT,LON.
    #[arg(long, value_parser = degrees::<2>, allow_hyphen_values = true)]
    launch: [f64; 2],
    /// The scenario file to write.
    #[arg(long)]
    out: PathBuf,
    /// Grid spacing, m.
    #[arg(long, default_value_t = 50.0)]
    resolution: f64,
    /// UTC of t = 0 (ISO 8601); default: the current's first time.
    #[arg(long)]
    start: Option<String>,
    /// Run length, s.
    #[arg(long, default_value_t = 1800.0)]
    duration: f64,
    /// UTC when the leaks began (ISO 8601), if the incident report gives it.
    #[arg(long)]
    incident: Option<String>,
    /// UAV cruise speed, m/s.
    #[arg(long, default_value_t = 10.0)]
    uav_speed: f64,
    /// The simulated truth's leak rate per ship, g/s (unknown in a response).
    #[arg(long, default_value_t = 500.0)]
    leak_guess: f64,
}

/// `N` comma-separated numbers.
#[cfg(feature = "netcdf")]
fn degrees<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| format!("`{x}` is not a number"))
        })
        .collect::<Result<_, _>>()?;
    v.try_into()
        .map_err(|v: Vec<f64>| format!("{} numbers given, {N} expected (comma-separated)", v.len()))
}

pub fn plan(a: PlanArgs) -> Result<(), AppError> {
    let PlanArgs {
        cost,
        starts,
        previous,
        backend,
        time_limit,
        gap,
        hover,
        no_anti_winding,
        anti_winding,
        separation,
        no_fly,
    } = a;
    let mut settings = PlannerSettings::default();
    settings.backend = backend;
    settings.time_limit_s = time_limit;
    settings.mip_rel_gap = gap;
    settings.hover = hover;
    if no_anti_winding {
        settings.anti_winding = None;
    } else if let Some(d) = anti_winding {
        settings.anti_winding = Some(d);
    }
    settings.separation = separation;
    settings.no_fly = no_fly;
    let json = planning::run_plan_cli(&cost, &starts, &previous, &settings)?;
    println!(
        "{}",
        serde_json::to_string_pretty(&json).unwrap_or_default()
    );
    Ok(())
}

pub fn bench(a: BenchArgs) -> Result<(), AppError> {
    let BenchArgs {
        grids,
        uavs,
        measure,
        repeats,
        closed_loop_seconds,
        compare,
    } = a;
    let m = measure;
    println!(
        "{:>6} {:>5} {:>28} {:>28} {:>28} {:>8} {:>10} {:>16} {:>8} {:>9}",
        "grid",
        "UAVs",
        "observer step",
        "cost map",
        "plan",
        "backend",
        "real-time×",
        "P₃",
        "engine",
        "peak MiB"
    );
    app::bench_sweep(&grids, &uavs, m, repeats, closed_loop_seconds, |r| {
        let f = |x: &Option<app::Spread>| x.map_or("-".to_string(), |s| s.to_string());
        println!(
            "{:>6} {:>5} {:>28} {:>28} {:>28} {:>8} {:>10} {:>16} {:>8} {:>9} {}",
            format!("{}²", r.nx),
            r.uavs,
            r.observer_step.to_string(),
            f(&r.cost_map),
            f(&r.plan),
            format!("{:?}", r.plan_backend),
            r.real_time_factor
                .map_or("-".to_string(), |v| format!("{v:.1}")),
            r.covariance,
            r.engine,
            r.peak_mib.map_or("-".to_string(), |v| format!("{v:.0}")),
            r.note
        );
    })?;
    if let Some(path) = compare {
        let s = Scenario::load(&path)?;
        let sp = app::bench_compare(&s, repeats)?;
        println!("whole compare on {}: {sp}", path.display());
    }
    Ok(())
}

pub fn sweep(a: SweepArgs, quiet: bool) -> Result<(), AppError> {
    let SweepArgs {
        scenario,
        seeds,
        strategies,
        shard,
        jitter_uav_m,
        out,
    } = a;
    let s = Scenario::load(&scenario)?;
    // Without --shard, a Slurm array task runs its own shard.
    let shard = match shard {
        Some(sh) => Some(sh),
        None => {
            let sh = app::shard_from_env()?;
            if let Some((i, n)) = sh {
                eprintln!("sweep: shard {i}/{n} from the Slurm array task");
            }
            sh
        }
    };
    let variants = match strategies {
        Some(list) => app::parse_variants(&list)?,
        None => Vec::new(),
    };
    let opts = app::SweepOptions {
        seeds,
        variants,
        shard,
        out: out.clone(),
        show_progress: !quiet,
        jitter_uav_m,
        ..Default::default()
    };
    let r = app::sweep(&s, &opts)?;
    print!("{}", app::markdown_table(&r.stats));
    println!("{} runs; outputs in {}", r.rows.len(), out.display());
    Ok(())
}

pub fn fly_sim(a: FlySimArgs) -> Result<(), AppError> {
    let FlySimArgs {
        scenario,
        speed,
        drop,
        nack_first,
        ignore_first,
        legacy_request,
        ardupilot_home,
        nack_fence,
        silent,
        seed,
        truth,
        signing_key,
        boot_offset,
        sensor_component,
        arm_at,
    } = a;
    let s = Scenario::load(&scenario)?;
    let mut opts = app::fly_sim_options(
        speed,
        drop,
        (nack_first, ignore_first, legacy_request, ardupilot_home),
        &silent,
        seed,
        truth,
        signing_key.as_deref(),
    )?;
    opts.faults.nack_fence = nack_fence;
    app::fly_sim_vehicle_flags(
        &mut opts,
        &boot_offset,
        sensor_component.as_deref(),
        &arm_at,
    )?;
    let stop = std::sync::atomic::AtomicBool::new(false);
    let r = spillsense::live::sim::fly_sim(&s, &opts, &stop).map_err(app::AppError::Invalid)?;
    println!(
        "fly-sim: flew to t = {:.1} s; {} packets sent, {} dropped; missions accepted per UAV {:?}",
        r.t_end, r.packets_sent, r.packets_dropped, r.missions_accepted
    );
    Ok(())
}

pub fn live(a: LiveArgs, quiet: bool) -> Result<(), AppError> {
    let LiveArgs {
        scenario,
        out,
        #[cfg(feature = "serve")]
        serve,
    } = a;
    let s = Scenario::load(&scenario)?;
    #[cfg(feature = "serve")]
    let server = match serve {
        Some(addr) => {
            std::fs::create_dir_all(&out).map_err(|source| app::AppError::Io {
                path: out.clone(),
                source,
            })?;
            let settings = spillsense::serve::ServeSettings {
                addr,
                coastline: None,
            };
            let h = spillsense::serve::spawn(out.clone(), settings)?;
            println!("serving the live run in {} on {}", out.display(), h.url());
            Some(h)
        }
        None => None,
    };
    let r = app::live(&s, &out, !quiet)?;
    print!("{r}");
    #[cfg(feature = "serve")]
    if let Some(h) = server {
        println!(
            "mission over; still serving on {} (Ctrl-C to stop)",
            h.url()
        );
        h.wait();
    }
    Ok(())
}

#[cfg(feature = "netcdf")]
pub fn init(a: InitArgs) -> Result<(), AppError> {
    let r = app::init(&app::InitOptions {
        area: a.area,
        current: a.current,
        ais: a.ais,
        uavs: a.uavs,
        launch: a.launch,
        out: a.out.clone(),
        resolution_m: a.resolution,
        start: a.start,
        duration_s: a.duration,
        incident: a.incident,
        uav_speed: a.uav_speed,
        leak_guess: a.leak_guess,
    })?;
    println!(
        "wrote {}: {} x {} nodes at {} m, {} source(s) (MMSI {}), D_t = {} s, N_H = {}, dt = {} s",
        a.out.display(),
        r.grid.nx,
        r.grid.ny,
        r.grid.h,
        r.sources.len(),
        r.sources
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(", "),
        r.dt_plan,
        r.steps,
        r.dt
    );
    Ok(())
}
