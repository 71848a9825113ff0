//! The `naxle` command-line tool: run scenarios into MCAP recordings, list presets, inspect,
//! export and plot recordings, and check scenario files.
//!
//! Exit codes: 0 success; 1 a run that failed (the recording is still valid and holds the
//! trajectory up to the failure plus an error record); 2 bad usage or invalid input;
//! 130 a run stopped by Ctrl-C (the recording is finalized).

mod commands;
mod output;
mod scenario;

use std::process::ExitCode;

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
pub enum Outcome {
    /// Everything worked.
    Success,
    /// The run failed; the file was written (exit 1).
    RunFailed,
    /// The run was stopped by Ctrl-C; the file was written (exit 130).
    Interrupted,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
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
        Ok(Outcome::Success) => ExitCode::SUCCESS,
        Ok(Outcome::RunFailed) => ExitCode::from(1),
        Ok(Outcome::Interrupted) => ExitCode::from(130),
        Err(e) if output::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
