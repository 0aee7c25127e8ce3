//! `rotorvib`: the command-line front of the rotorvib workspace.
//!
//! Only this binary prints, exits and parses arguments; the library crates return data and typed
//! errors. Every command validates its whole input before it writes anything, and writes its
//! outputs through a temporary file that is renamed into place only on success; an interrupt
//! (Ctrl-C) removes the temporaries and exits with status 130.

mod cb;
mod frf;
mod modes;
mod output;
mod run;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Rotorcraft vibration analysis: plants, absorbers as feedback loops, seated occupants.
#[derive(Debug, Parser)]
#[command(name = "rotorvib", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Frequency response of a state-space plant given as Matrix Market files.
    Frf(frf::FrfArgs),
    /// Craig–Bampton reduction of K and M (Matrix Market or OP4) to a boundary DOF set.
    Cb(cb::CbArgs),
    /// Normal modes of a TOML structure, full and Craig–Bampton reduced (convergence table).
    Modes(modes::ModesArgs),
    /// Run a TOML scenario and write its results (summary.json, one CSV per analysis).
    Run(run::RunArgs),
    /// Validate a TOML scenario without running it.
    Check(run::CheckArgs),
    /// List the analyses (and device presets) a scenario can use.
    List,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Ctrl-C removes the temporary outputs and leaves earlier results as they were (output.rs).
    if let Err(e) = output::install_interrupt_handler() {
        eprintln!("warning: {e:#}; an interrupt may leave temporary files behind");
    }
    let result = match cli.command {
        Command::Frf(args) => frf::run(&args),
        Command::Cb(args) => cb::run(&args),
        Command::Modes(args) => modes::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Check(args) => run::check(&args),
        Command::List => run::list(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
