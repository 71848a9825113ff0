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
//! invalid input; 3 an I/O failure (no space left on the device, permission denied, a read-only
//! file system: the OS message is in the error); 130 a run or sweep stopped by SIGINT, SIGTERM
//! or SIGHUP (the recording or the CSV is finalized).

mod commands;
mod output;
mod scenario;

use std::ffi::OsString;
use std::io::Write;
use std::sync::{Mutex, Once};

use clap::{Parser, Subcommand};
use naxle_core::StopFlag;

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
    Run(Box<commands::run::RunArgs>),
    /// List the robot, surface, scenario and torque presets.
    Presets(commands::presets::PresetsArgs),
    /// Show what a recording holds: configuration, duration, topics, summary figures.
    Info(commands::info::InfoArgs),
    /// Export a recording to CSV files, one per topic.
    Export(commands::export::ExportArgs),
    /// Plot a recording to PNG figures (the paper's Figs. 5-12 with the commanded path of a
    /// twist drive, normal loads, energy).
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
    /// The run or sweep was stopped by SIGINT, SIGTERM or SIGHUP; the file was written (exit 130).
    Interrupted,
}

/// The exit code of an error: 3 for an I/O failure ([`output::is_io_failure`]), 2 for bad usage
/// or input.
pub(crate) const EXIT_IO: u8 = 3;

/// The stop flag of the command running now, set by the signal handler.
static CURRENT_STOP: Mutex<Option<StopFlag>> = Mutex::new(None);

/// A new stop flag that SIGINT, SIGTERM and SIGHUP set (for the rest of the process, or until
/// the next call replaces it). The handler is installed once per process, on the first call;
/// it runs on a thread of its own (the `ctrlc` crate), not in the signal context.
pub(crate) fn stop_on_signals() -> StopFlag {
    static INSTALL: Once = Once::new();
    let flag = StopFlag::new();
    if let Ok(mut current) = CURRENT_STOP.lock() {
        *current = Some(flag.clone());
    }
    INSTALL.call_once(|| {
        // Fails only when another handler of the `ctrlc` crate exists in the process.
        let _ = ctrlc::set_handler(|| {
            if let Ok(current) = CURRENT_STOP.lock() {
                if let Some(flag) = current.as_ref() {
                    flag.stop();
                }
            }
        });
    });
    flag
}

/// Runs the `naxle` command line `args` (the first item is the program name, as in
/// [`std::env::args_os`]) and returns the process exit code.
///
/// Everything the tool prints goes to the process's stdout and stderr, exactly as the binary
/// prints it: help and version on stdout (exit 0), usage errors from the argument parser on
/// stderr (exit 2), then what the subcommand prints. Stdout is flushed before returning, so a
/// caller that is not a Rust `main` (the Python console script) loses nothing.
///
/// `naxle run` and `naxle sweep` install a process-wide handler of SIGINT, SIGTERM and SIGHUP
/// (once per process) that stops the run or the sweep cleanly, finalizes the recording or the
/// CSV and returns 130.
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
        Command::Run(args) => commands::run::run(*args),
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
            eprintln!("error: {}", error_text(&e));
            if output::is_io_failure(&e) {
                EXIT_IO
            } else {
                2
            }
        }
    }
}

/// The message of an error and its causes, joined by ": " as `{:#}` does, without a cause that
/// the text so far already ends with (an error that shows its source, like
/// `naxle_mcap::McapError::Io`, would print the OS message twice).
fn error_text(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.ends_with(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_text_shows_each_cause_once() {
        let mcap = naxle_mcap::McapError::Io {
            path: "x.mcap".into(),
            source: std::io::Error::from_raw_os_error(28),
        };
        let e = anyhow::Error::new(mcap).context("cannot write x.mcap");
        let text = error_text(&e);
        assert_eq!(text.matches("No space left on device").count(), 1, "{text}");
        assert!(
            text.starts_with("cannot write x.mcap: x.mcap: No space"),
            "{text}"
        );
        let e = anyhow::anyhow!("inner").context("outer");
        assert_eq!(error_text(&e), "outer: inner");
    }
}
