//! The `naxle` command-line tool: run scenarios into MCAP recordings, list presets, inspect,
//! export and plot recordings, and check scenario files.
//!
//! The tool lives in this library so that two front ends share it: the `naxle` binary of this
//! crate (`cargo install --path crates/naxle-cli`) and the `naxle` console script of the Python
//! package (`pip install naxle`), which calls [`main_from_args`] inside the extension module.
//! Both behave the same: same output, same exit codes.
//!
//! Exit codes: 0 success (and `--help`, `--version`); 1 a run that failed (the recording is
//! still valid and holds the trajectory up to the failure plus an error record); 2 bad usage or
//! invalid input; 130 a run stopped by Ctrl-C (the recording is finalized).

mod commands;
mod output;
mod scenario;

use std::ffi::OsString;
use std::io::Write;

use clap::{Parser, Subcommand};

/// Simulate N-axle skid-steered robots and work with their MCAP recordings.
#[derive(Debug, Parser)]
#[command(name = "naxle", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a scenario (a file or a preset) and record it to an MCAP file.
    Run(commands::run::RunArgs),
    /// List the robot, surface, scenario and torque presets.
    Presets(commands::presets::PresetsArgs),
    /// Show what a recording holds: configuration, duration, topics, summary figures.
    Info(commands::info::InfoArgs),
    /// Export a recording to CSV files, one per topic.
    Export(commands::export::ExportArgs),
    /// Plot a recording to PNG figures (the paper's Figs. 5-12, normal loads, energy).
    Plot(commands::plot::PlotArgs),
    /// Validate a scenario and print its resolved configuration (TOML).
    Check(commands::check::CheckArgs),
    /// Run a grid of variations of a scenario in parallel; one CSV row of metrics per run.
    Sweep(commands::sweep::SweepArgs),
}

/// How a command ended, when it did not simply succeed.
#[derive(Debug)]
pub(crate) enum Outcome {
    /// Everything worked.
    Success,
    /// The run failed; the file was written (exit 1).
    RunFailed,
    /// The run was stopped by Ctrl-C; the file was written (exit 130).
    Interrupted,
}

/// Runs the `naxle` command line `args` (the first item is the program name, as in
/// [`std::env::args_os`]) and returns the process exit code.
///
/// Everything the tool prints goes to the process's stdout and stderr, exactly as the binary
/// prints it: help and version on stdout (exit 0), usage errors from the argument parser on
/// stderr (exit 2), then what the subcommand prints. Stdout is flushed before returning, so a
/// caller that is not a Rust `main` (the Python console script) loses nothing.
///
/// `naxle run` installs a process-wide Ctrl-C handler (the first call in a process only) that
/// stops the run cleanly, finalizes the recording and returns 130.
pub fn main_from_args<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let code = match Cli::try_parse_from(args) {
        Ok(cli) => dispatch(cli),
        Err(e) => {
            // What `Cli::parse` does, without exiting: help and version go to stdout (exit 0),
            // errors to stderr (exit 2). A closed pipe while printing is not an error.
            let _ = e.print();
            u8::try_from(e.exit_code()).unwrap_or(2)
        }
    };
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    code
}

fn dispatch(cli: Cli) -> u8 {
    let result = match cli.command {
        Command::Run(args) => commands::run::run(args),
        Command::Presets(args) => commands::presets::run(args),
        Command::Info(args) => commands::info::run(args),
        Command::Export(args) => commands::export::run(args),
        Command::Plot(args) => commands::plot::run(args),
        Command::Check(args) => commands::check::run(args),
        Command::Sweep(args) => commands::sweep::run(args),
    };
    match result {
        Ok(Outcome::Success) => 0,
        Ok(Outcome::RunFailed) => 1,
        Ok(Outcome::Interrupted) => 130,
        Err(e) if output::is_broken_pipe(&e) => 0,
        Err(e) => {
            eprintln!("error: {e:#}");
            2
        }
    }
}
