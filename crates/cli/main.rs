//! `rotorvib`: the command-line front of the rotorvib workspace.
//!
//! Only this binary prints, exits and parses arguments; the library crates return data and typed
//! errors. Every command validates its whole input before it writes anything, and writes its
//! outputs through a temporary file or folder that is put in place only on success (the result
//! writer of `rotorvib-results`); a termination signal (Ctrl-C, SIGTERM, SIGHUP) removes the
//! temporaries and exits with status 130; standard output closed by its reader ends the command
//! quietly with status 0.

mod cb;
mod frf;
mod modes;
mod output;
mod report;
mod run;
mod shard;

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
    /// Run a TOML scenario (default: the embedded generic 5-blade helicopter) and write its
    /// results (summary.json, one CSV per analysis, plots, UFF files).
    Run(run::RunArgs),
    /// Combine the shard folders of `rotorvib run --shard K/N` into the folder a whole run
    /// writes.
    Merge(shard::MergeArgs),
    /// Validate a TOML scenario without running it.
    Check(run::CheckArgs),
    /// List the analyses (and device presets) a scenario can use.
    List,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // A signal removes the temporary outputs and leaves earlier results as they were (output.rs).
    if let Err(e) = output::install_signal_handler() {
        eprintln!("warning: {e:#}; an interrupt may leave temporary files behind");
    }
    let result = match cli.command {
        Command::Frf(args) => frf::run(&args),
        Command::Cb(args) => cb::run(&args),
        Command::Modes(args) => modes::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Check(args) => run::check(&args),
        Command::Merge(args) => shard::merge(&args),
        Command::List => run::list(),
    };
    let interrupted = ExitCode::from(output::INTERRUPTED_STATUS as u8);
    match result {
        Ok(()) if rotorvib_results::is_cancelled() => {
            eprintln!("error: interrupted after the command had written its outputs");
            interrupted
        }
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<output::ClosedPipe>().is_some() => ExitCode::SUCCESS,
        Err(e)
            if matches!(
                e.downcast_ref::<rotorvib_results::Error>(),
                Some(rotorvib_results::Error::Cancelled)
            ) =>
        {
            eprintln!("error: interrupted; no output written, earlier results left as they were");
            interrupted
        }
        Err(_) if rotorvib_results::is_cancelled() => {
            // An analysis stopped at the signal's request; waiting for the registry lets the
            // handler's clean-up finish first.
            let _cleanup = rotorvib_results::request_cancel();
            eprintln!("error: interrupted; no output written, earlier results left as they were");
            interrupted
        }
        Err(e) => {
            eprintln!("error: {}", output::message(&e));
            ExitCode::FAILURE
        }
    }
}
