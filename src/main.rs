//! The `spillsense` command line: parse, call the library, print, exit non-zero on error.
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use spillsense::app;
use spillsense::planning::{self, Backend, PlannerSettings};
use spillsense::scenario::{Scenario, StrategyKind};

#[derive(Parser)]
#[command(
    name = "spillsense",
    version,
    about = "Adaptive sampling of an oil spill with a UAV sensor network"
)]
struct Cli {
    /// Hide progress bars.
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Integrate the true process and write concentration snapshots (CSV and PNG).
    Simulate {
        /// Scenario file (TOML), e.g. scenarios/paper.toml.
        scenario: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run every strategy the scenario lists (or those given) and write the paper's
    /// comparison: time series, summary.json and Figs 2-6.
    Compare {
        scenario: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Strategies to run (default: the scenario's `strategies.run`).
        #[arg(long, value_delimiter = ',')]
        strategies: Vec<String>,
        /// Also write every cost map (CSV and a PNG per future step).
        #[arg(long)]
        cost_maps: bool,
    },
    /// Plan once on a given cost map and print the plan as JSON.
    Plan {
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
    },
    /// Scaling sweep: observer step, cost map, plan and closed-loop real-time factor
    /// against grid size and number of UAVs; optionally the whole `compare`.
    Bench {
        /// Interior nodes per side (same 500 m domain, finer h).
        #[arg(long, value_delimiter = ',', default_value = "9,19,39")]
        grids: Vec<usize>,
        #[arg(long, value_delimiter = ',', default_value = "2,4,8")]
        uavs: Vec<usize>,
        /// Cost measure (snake_case name of `costmap.measure`).
        #[arg(long, default_value = "theta_trace_log_det")]
        measure: String,
        /// Samples per figure (median, min and max are reported).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
        /// Simulated seconds of closed loop for the real-time factor (0: skip).
        #[arg(long, default_value_t = 20.0)]
        closed_loop_seconds: f64,
        /// Also time the whole `compare` on this scenario (`repeats` runs).
        #[arg(long)]
        compare: Option<PathBuf>,
    },
    /// Write QGroundControl missions (.plan, QGC WPL 110) and a GeoJSON of planned and
    /// flown paths for a finished run or compare of a georeferenced scenario.
    ExportMission {
        /// The output folder of `run` or `compare` (it holds scenario.toml).
        run_dir: PathBuf,
    },
    /// Write a scenario for a new incident from an area, a current forecast (NetCDF),
    /// AIS positions and a fleet: the grid, the ships that cross the area, the
    /// planner's timing and the observer, each with the rule that chose it.
    Init(InitArgs),
    /// Generate the georeferenced example (current and wind NetCDF, AIS CSV, scenario).
    MakeGeoExample { dir: PathBuf },
    /// Generate the large-area scenario (DIR/large_area.toml, its eddy-and-tide NetCDF
    /// current and AIS tracks under DIR/large_area/).
    MakeLargeArea { dir: PathBuf },
    /// Batch runs: every strategy (or measure variant) over N seeds, in parallel, with
    /// runs.csv, summary.csv/json (mean, sd, 95 % interval) and box plots.
    Sweep {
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
    },
    /// Merge the outputs of sharded sweeps into one, identical to an unsharded sweep.
    SweepMerge {
        /// The shard output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
    /// Show a run directory (`run`, `compare` or `live` output) on a map in the
    /// browser: http://ADDR/ (and a JSON API under /api/).
    #[cfg(feature = "serve")]
    Serve {
        /// The output folder of `run`, `compare` or `live`.
        dir: PathBuf,
        /// Address to listen on (127.0.0.1 unless told otherwise).
        #[arg(long, default_value = "127.0.0.1:8080")]
        addr: std::net::SocketAddr,
        /// A GeoJSON coastline (lon/lat, WGS84) to draw over a georeferenced run.
        #[arg(long)]
        coastline: Option<PathBuf>,
    },
    /// A simulated fleet speaking MAVLink over UDP to the `[live]` vehicles' addresses:
    /// the paper's UAVs flying uploaded missions over the true process.
    FlySim {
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
    },
    /// Fly the `[live]` vehicles over MAVLink: assimilate their readings, replan every
    /// D_t and send the plans; writes the run directory and `log.jsonl` as it goes.
    Live {
        scenario: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Also serve the running mission on a map at http://ADDR/ (e.g.
        /// 127.0.0.1:8080), as `spillsense serve` does; keeps serving after the
        /// mission until interrupted.
        #[cfg(feature = "serve")]
        #[arg(long, value_name = "ADDR")]
        serve: Option<std::net::SocketAddr>,
    },
    /// Recompute a live run from its `log.jsonl` alone, into `--out`.
    Replay {
        log: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Run one strategy, same output layout as `compare`.
    Run {
        scenario: PathBuf,
        #[arg(long, value_enum)]
        strategy: StrategyKind,
        #[arg(long)]
        out: PathBuf,
        /// Also write every cost map (CSV and a PNG per future step).
        #[arg(long)]
        cost_maps: bool,
    },
}

/// `spillsense init`'s options (`app::InitOptions`).
#[derive(clap::Args)]
struct InitArgs {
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

fn kinds(names: &[String], s: &Scenario) -> Result<Vec<StrategyKind>, app::AppError> {
    if names.is_empty() {
        return Ok(s.strategies.run.clone());
    }
    names
        .iter()
        .map(|n| {
            StrategyKind::parse(n).ok_or_else(|| {
                app::AppError::Invalid(format!("unknown strategy `{n}`: expected adaptive, static, circular, lawnmower or random_cost"))
            })
        })
        .collect()
}

fn run(cli: Cli) -> Result<(), app::AppError> {
    match cli.command {
        Command::Simulate { scenario, out } => {
            let s = Scenario::load(&scenario)?;
            let r = app::simulate(&s, &out, !cli.quiet)?;
            println!(
                "simulated {} from t = {} s to {} s; total Σc at the end = {:.4}",
                s.name, s.process.t_start, s.process.t_end, r.final_total
            );
            for f in &r.files {
                println!("  wrote {}", f.display());
            }
        }
        Command::Compare {
            scenario,
            out,
            strategies,
            cost_maps,
        } => {
            let mut s = Scenario::load(&scenario)?;
            s.strategies.write_cost_maps |= cost_maps;
            let k = kinds(&strategies, &s)?;
            let t = std::time::Instant::now();
            let runs = app::compare(&s, &out, &k, !cli.quiet)?;
            let wall = t.elapsed().as_secs_f64();
            print!("{}", app::finished_report(&runs, wall, &out));
        }
        Command::Plan {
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
        } => {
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
            let json = planning::run_plan_cli(&cost, &starts, &previous, &settings)
                .map_err(|e| app::AppError::Invalid(e.to_string()))?;
            println!(
                "{}",
                serde_json::to_string_pretty(&json).unwrap_or_default()
            );
        }
        Command::Bench {
            grids,
            uavs,
            measure,
            repeats,
            closed_loop_seconds,
            compare,
        } => {
            let m: spillsense::costmap::Measure = serde_json::from_value(
                serde_json::Value::String(measure.clone()),
            )
            .map_err(|_| {
                app::AppError::Invalid(format!("--measure `{measure}` is not a cost measure"))
            })?;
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
        }
        Command::ExportMission { run_dir } => {
            for f in app::export_run_dir(&run_dir)? {
                println!("wrote {}", f.display());
            }
        }
        Command::Init(a) => {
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
                r.sources.iter().map(u64::to_string).collect::<Vec<_>>().join(", "),
                r.dt_plan,
                r.steps,
                r.dt
            );
        }
        Command::MakeGeoExample { dir } => {
            for f in app::generate_geo_example(&dir)? {
                println!("wrote {}", f.display());
            }
        }
        Command::MakeLargeArea { dir } => {
            for f in app::generate_large_area(&dir)? {
                println!("wrote {}", f.display());
            }
        }
        Command::Sweep {
            scenario,
            seeds,
            strategies,
            shard,
            jitter_uav_m,
            out,
        } => {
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
                show_progress: !cli.quiet,
                jitter_uav_m,
                ..Default::default()
            };
            let r = app::sweep(&s, &opts)?;
            print!("{}", app::markdown_table(&r.stats));
            println!("{} runs; outputs in {}", r.rows.len(), out.display());
        }
        Command::SweepMerge { dirs, out } => {
            let r = app::merge_shards(&dirs, &out)?;
            print!("{}", app::markdown_table(&r.stats));
            println!("{} runs merged into {}", r.rows.len(), out.display());
        }
        #[cfg(feature = "serve")]
        Command::Serve {
            dir,
            addr,
            coastline,
        } => {
            let settings = spillsense::serve::ServeSettings { addr, coastline };
            spillsense::serve::serve_blocking(dir.clone(), settings, |h| {
                println!("serving {} on {}", dir.display(), h.url());
            })
            .map_err(|e| app::AppError::Invalid(e.to_string()))?;
        }
        Command::FlySim {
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
        } => {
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
            let r =
                spillsense::live::sim::fly_sim(&s, &opts, &stop).map_err(app::AppError::Invalid)?;
            println!(
                "fly-sim: flew to t = {:.1} s; {} packets sent, {} dropped; missions accepted per UAV {:?}",
                r.t_end, r.packets_sent, r.packets_dropped, r.missions_accepted
            );
        }
        Command::Live {
            scenario,
            out,
            #[cfg(feature = "serve")]
            serve,
        } => {
            let s = Scenario::load(&scenario)?;
            #[cfg(feature = "serve")]
            let server = match serve {
                Some(addr) => {
                    std::fs::create_dir_all(&out)
                        .map_err(|e| app::AppError::Invalid(format!("{}: {e}", out.display())))?;
                    let settings = spillsense::serve::ServeSettings {
                        addr,
                        coastline: None,
                    };
                    let h = spillsense::serve::spawn(out.clone(), settings)
                        .map_err(|e| app::AppError::Invalid(e.to_string()))?;
                    println!("serving the live run in {} on {}", out.display(), h.url());
                    Some(h)
                }
                None => None,
            };
            let r = app::live(&s, &out, !cli.quiet)?;
            print!("{r}");
            #[cfg(feature = "serve")]
            if let Some(h) = server {
                println!(
                    "mission over; still serving on {} (Ctrl-C to stop)",
                    h.url()
                );
                h.wait();
            }
        }
        Command::Replay { log, out } => {
            let r = app::replay(&log, &out)?;
            print!("{r}");
        }
        Command::Run {
            scenario,
            strategy,
            out,
            cost_maps,
        } => {
            let mut s = Scenario::load(&scenario)?;
            s.strategies.write_cost_maps |= cost_maps;
            let k = [strategy];
            let t = std::time::Instant::now();
            let runs = if s.geo.is_some() {
                // Georeferenced: also CF NetCDF estimates and tracks, and the missions.
                vec![app::run_geo_report(&s, k[0], &out, !cli.quiet)?.0]
            } else {
                app::compare(&s, &out, &k, !cli.quiet)?
            };
            let wall = t.elapsed().as_secs_f64();
            print!("{}", app::finished_report(&runs, wall, &out));
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    spillsense::report::register_fonts();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            let mut src = std::error::Error::source(&e);
            while let Some(s) = src {
                eprintln!("  caused by: {s}");
                src = s.source();
            }
            ExitCode::FAILURE
        }
    }
}
