//! # slung-cli
//!
//! The `slung` command line: TOML scenarios in, MCAP logs, CSV, figures and mission summaries
//! out. The binary (`src/main.rs`) calls [`main`]. Everything a run is made of lives in the
//! library crate `slung-sim`; this crate adds what only a command line needs: argument parsing,
//! exit codes, batch result files, shards and merge, progress bars, Ctrl-C and plots.
//!
//! Exit codes: 0 delivered (or completed, without a target); 2 bad input (scenario, arguments,
//! output paths); 3 mission failed (collided or timed out); 4 diverged; 5 a batch in which
//! some runs failed or diverged; 130 interrupted; 1 anything else.
//!
//! ```
//! use clap::Parser;
//! let cli = slung_cli::Cli::try_parse_from(["slung", "run", "scenarios/paper-exp3.toml", "--seed", "7"]).unwrap();
//! let slung_cli::Command::Run(args) = cli.command else { panic!("a run") };
//! assert_eq!(args.seed, Some(7));
//! ```

pub mod batch;
pub mod commands;
pub mod error;
pub mod observers;
pub mod plot;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Quadrotor with a cable-suspended load through a forest of tree trunks (Pizetta, Brandão &
/// Sarcinelli-Filho, IEEE Access 2020).
#[derive(Debug, Parser)]
#[command(name = "slung", version)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands, one clap struct each (see `commands`).
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario, print its mission summary, optionally log it.
    Run(commands::RunArgs),
    /// Validate a scenario without running it.
    Check(commands::CheckArgs),
    /// Export the state in a log as CSV.
    Export(commands::ExportArgs),
    /// Show what a log holds.
    Inspect(commands::InspectArgs),
    /// Recover the complete chunks of an unfinished log (a killed run's temporary file).
    Recover(commands::RecoverArgs),
    /// Write a scenario with a seeded random forest.
    Forest(commands::ForestArgs),
    /// Run a batch of scenario variations in parallel.
    Batch(commands::BatchArgs),
    /// Merge the results of batch shards.
    Merge(commands::MergeArgs),
    /// Draw the paper's kinds of figure from a log (SVG and PNG).
    Plot(commands::PlotArgs),
    /// Overlay several logs in one set of figures.
    Compare(commands::CompareArgs),
}

/// Parses the arguments, runs the command, and maps errors to exit codes.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run(args) => args.run(),
        Command::Check(args) => args.run(),
        Command::Export(args) => args.run(),
        Command::Inspect(args) => args.run(),
        Command::Recover(args) => args.run(),
        Command::Forest(args) => args.run(),
        Command::Batch(args) => args.run(),
        Command::Merge(args) => args.run(),
        Command::Plot(args) => args.run(),
        Command::Compare(args) => args.run(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            let code = error::exit_code(&error);
            // A failed run's summary already said how it ended; a partial batch listed its
            // failures.
            if error.downcast_ref::<error::RunFailed>().is_none() {
                if code == 5 { eprintln!("error: {error}") } else { eprintln!("error: {error:#}") }
            }
            ExitCode::from(code)
        }
    }
}
