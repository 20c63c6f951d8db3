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
    },
    /// Plan once on a given cost map and print the plan as JSON.
    Plan {
        /// Cost map CSV `k,m,n,U` (1-based step and area indices), as the cost map writes it.
        #[arg(long)]
        cost: PathBuf,
        /// The area `M,N` each UAV holds now; one per UAV.
        #[arg(long = "start", required = true, value_parser = planning::parse_area)]
        starts: Vec<(usize, usize)>,
        /// highs | microlp | exact
        #[arg(long, default_value = "highs")]
        backend: String,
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
    /// Run one strategy, same output layout as `compare`.
    Run {
        scenario: PathBuf,
        /// adaptive | static | circular | lawnmower | random_cost
        #[arg(long)]
        strategy: String,
        #[arg(long)]
        out: PathBuf,
    },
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
        } => {
            let s = Scenario::load(&scenario)?;
            let k = kinds(&strategies, &s)?;
            let t = std::time::Instant::now();
            let runs = app::compare(&s, &out, &k, !cli.quiet)?;
            print!("{}", app::summary_table(&runs));
            println!(
                "wall time {:.1} s; outputs in {}",
                t.elapsed().as_secs_f64(),
                out.display()
            );
        }
        Command::Plan {
            cost,
            starts,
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
            settings.backend = match backend.as_str() {
                "highs" => Backend::Highs,
                "microlp" => Backend::Microlp,
                "exact" => Backend::Exact,
                other => {
                    return Err(app::AppError::Invalid(format!(
                        "--backend `{other}`: expected highs, microlp or exact"
                    )))
                }
            };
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
            let json = planning::run_plan_cli(&cost, &starts, &settings)
                .map_err(|e| app::AppError::Invalid(e.to_string()))?;
            println!(
                "{}",
                serde_json::to_string_pretty(&json).unwrap_or_default()
            );
        }
        Command::Run {
            scenario,
            strategy,
            out,
        } => {
            let s = Scenario::load(&scenario)?;
            let k = kinds(&[strategy], &s)?;
            let runs = app::compare(&s, &out, &k, !cli.quiet)?;
            print!("{}", app::summary_table(&runs));
            println!("outputs in {}", out.display());
        }
    }
    Ok(())
}

fn main() -> ExitCode {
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
