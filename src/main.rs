//! The `spillsense` command line: parse, call the library, print, exit non-zero on error.
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use spillsense::app;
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
