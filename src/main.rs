//! The `spillsense` command line: parse, call the library, print, exit non-zero on error.
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use spillsense::app;
use spillsense::scenario::Scenario;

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
