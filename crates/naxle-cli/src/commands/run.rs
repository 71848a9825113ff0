//! `naxle run`: simulate a scenario and record it to MCAP.

use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use naxle_core::integrate::{SolverError, Stats};
use naxle_core::simulate::Tee;
use naxle_core::{NaxleError, Sample, SampleObserver};
use naxle_mcap::{Figures, McapRecorder, RunInfo, ScenarioFile};

use crate::scenario::{self, Overrides, Source};
use crate::Outcome;

/// `--view-rate`: a rate in Hz (finite, > 0) or `all` (every sample: infinity).
fn view_rate(s: &str) -> std::result::Result<f64, String> {
    match s {
        "all" => Ok(f64::INFINITY),
        _ => scenario::positive_f64(s).map_err(|e| format!("{e} (or `all`: every sample)")),
    }
}

/// Arguments of `naxle run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario file (TOML, or JSON with a .json extension).
    pub scenario: Option<PathBuf>,
    /// Run a scenario preset instead of a file (see `naxle presets`).
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// Output MCAP file [default: <scenario name>.mcap in the current directory].
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Surface preset, replacing the scenario's surface.
    #[arg(long, value_name = "PRESET")]
    pub surface: Option<String>,
    /// Terrain file (TOML `[[terrain]]` tables, or JSON), replacing the scenario's terrain.
    #[arg(long, value_name = "FILE")]
    pub terrain: Option<PathBuf>,
    /// Surface patches file (TOML `[[surface_patch]]` tables, or JSON), replacing the scenario's
    /// patches.
    #[arg(long, value_name = "FILE")]
    pub patches: Option<PathBuf>,
    /// End time [s].
    #[arg(long, value_name = "SECONDS", value_parser = scenario::positive_f64)]
    pub t_end: Option<f64>,
    /// The solver options: `--method --rtol --atol --h0 --h-max --dt --max-steps --dt-out`.
    #[command(
        flatten,
        next_help_heading = "Solver options (replace the scenario's [solver] values)"
    )]
    pub solver: scenario::SolverFlags,
    /// Record the traction force of every wheel as arrows on `/naxle/forces` (at the view rate, at most 50 Hz).
    #[arg(long)]
    pub forces: bool,
    /// Time base of the recording's log times: `sim` (the run starts at 0) or `wall` (it
    /// starts at the wall-clock time of the run, so a viewer shows its date).
    #[arg(long, value_name = "BASE", default_value = "sim", value_parser = time_base)]
    pub time_base: naxle_mcap::TimeBase,
    /// Serve the run on a Foxglove WebSocket while it records (open it in Foxglove with
    /// "Open connection" → `ws://localhost:8765`).
    #[arg(long)]
    pub live: bool,
    /// Port of the live view (0: any free port; the address is printed on stderr).
    #[arg(long, value_name = "PORT", default_value_t = 8765, requires = "live")]
    pub port: u16,
    /// Address the live view listens on (`0.0.0.0` to serve other machines).
    #[arg(
        long,
        value_name = "ADDRESS",
        default_value = "127.0.0.1",
        requires = "live"
    )]
    pub host: String,
    /// Pace the run at this many times real time (default: as fast as possible).
    #[arg(long, value_name = "FACTOR", value_parser = scenario::positive_f64)]
    pub realtime: Option<f64>,
    /// Rate of the viewer topics (`/tf`, `/naxle/body`, `/naxle/wheels`, … for Foxglove) in
    /// Hz of simulated time, or `all` for every sample; the exact record
    /// `/naxle/trajectory` has every sample either way.
    #[arg(long, value_name = "HZ", default_value = "25", value_parser = view_rate)]
    pub view_rate: f64,
    /// Seed of the sensors' noise (the `[[sensor]]` tables; as `seed=` of `naxle.simulate`).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    /// No progress bar and no summary.
    #[arg(short, long)]
    pub quiet: bool,
}

/// `--time-base`: the names of [`naxle_mcap::TimeBase`].
fn time_base(name: &str) -> Result<naxle_mcap::TimeBase, String> {
    naxle_mcap::TimeBase::from_name(name).map_err(|e| e.to_string())
}

impl RunArgs {
    fn overrides(&self) -> Overrides {
        Overrides {
            surface: self.surface.clone(),
            terrain: self.terrain.clone(),
            patches: self.patches.clone(),
            t_end: self.t_end,
            solver: self.solver.clone(),
        }
    }
}

/// Shows simulated time and the real-time factor.
struct Progress {
    bar: ProgressBar,
    start: Instant,
    last_draw: Instant,
}

impl SampleObserver for Progress {
    fn on_sample(&mut self, s: &Sample<'_>) -> ControlFlow<()> {
        let now = Instant::now();
        if now.duration_since(self.last_draw) > Duration::from_millis(50) {
            self.last_draw = now;
            self.bar.set_position((s.t * 1e3) as u64);
            let wall = now.duration_since(self.start).as_secs_f64();
            if wall > 0.0 {
                self.bar
                    .set_message(format!("t = {:.3} s, {:.1}× real time", s.t, s.t / wall));
            }
        }
        ControlFlow::Continue(())
    }
}

/// `naxle run`.
pub fn run(args: RunArgs) -> Result<Outcome> {
    let source = Source::new(args.scenario.clone(), args.preset.clone())?;
    let mut loaded = scenario::load(source)?;
    args.overrides().apply(&mut loaded.config)?;
    let mut sc = loaded.build()?;
    // The `[[sensor]]` tables, recorded on `/naxle/sensors/<name>` (their periods multiples of
    // the output grid, as for a run in memory).
    let sensors = sc
        .sensor_suite(args.seed)
        .and_then(|suite| {
            if let Some(suite) = &suite {
                suite.check_grid(sc.options.solver.dt_out, "solver.dt_out")?;
            }
            Ok(suite)
        })
        .map_err(|e| anyhow!("{}: {e}", loaded.source.label()))?;
    // A warning, not an error: the limit is a linear estimate at standstill.
    if let Ok(Some(warning)) = naxle_core::rk4_warning(&sc.model, &sc.world, &sc.options.solver) {
        eprintln!("warning: {warning}");
    }
    let name = loaded.source.name();
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{name}.mcap")));
    check_output_dir(&output)?;
    let mut inputs: Vec<(&str, &Path)> = Vec::new();
    if let Some(scenario) = &args.scenario {
        inputs.push(("scenario file", scenario));
    }
    if let Some(terrain) = &args.terrain {
        inputs.push(("terrain file", terrain));
    }
    if let Some(patches) = &args.patches {
        inputs.push(("patches file", patches));
    }
    check_output_not_input(&output, &inputs)?;

    let mut info = RunInfo::from_scenario(&name, &loaded.config)
        .map_err(|e| anyhow!("{}: {e}", loaded.source.label()))?;
    if let (Source::File(path), Some(text)) = (&loaded.source, &loaded.text) {
        info = info.with_scenario_file(ScenarioFile {
            name: path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario.toml".into()),
            media_type: if path.extension().is_some_and(|e| e == "json") {
                "application/json".into()
            } else {
                "application/toml".into()
            },
            data: text.clone().into_bytes(),
        });
    }

    // SIGINT, SIGTERM and SIGHUP stop the run after its current step (checked by the core).
    let stop = crate::stop_on_signals();
    sc.options.stop = Some(stop.clone());
    let t_end = sc.options.t_end;
    let bar = if args.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::with_draw_target(
            Some((t_end * 1e3).ceil() as u64),
            ProgressDrawTarget::stderr(),
        );
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {percent:>3}% {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar
    };
    let options = naxle_mcap::RecordOptions {
        time_base: args.time_base,
        forces: args.forces,
        live: args.live.then(|| naxle_mcap::LiveOptions {
            host: args.host.clone(),
            port: args.port,
        }),
        realtime: args.realtime,
        view_rate: args.view_rate,
    };
    let recorder = match sensors {
        None => McapRecorder::create_with(&output, &sc.model, &sc.world, info, options),
        Some(suite) => {
            McapRecorder::create_with_sensors(&output, &sc.model, &sc.world, info, options, suite)
        }
    };
    let mut recorder = recorder.with_context(|| format!("cannot create {}", output.display()))?;
    if let Some(port) = recorder.live_port() {
        // Always shown (also with --quiet): a client needs the address.
        eprintln!(
            "live view on ws://{}:{port} (Foxglove: Open connection → Foxglove WebSocket)",
            args.host
        );
    }
    let start = Instant::now();
    let mut progress = Progress {
        bar: bar.clone(),
        start,
        last_draw: start,
    };
    let summary = naxle_core::run(
        &sc.model,
        &sc.world,
        sc.torque_input(),
        &sc.options,
        &mut Tee(&mut recorder, &mut progress),
    )
    .map_err(|e| anyhow!("{}: {e}", loaded.source.label()))?;
    let wall = start.elapsed();
    bar.finish_and_clear();
    let figures = recorder.figures().clone();
    let path = recorder
        .finish(&summary)
        .with_context(|| format!("cannot write {}", output.display()))?;

    let interrupted = matches!(
        summary.error,
        Some(NaxleError::Solver(SolverError::Interrupted { .. }))
    ) && stop.is_set();
    let report = Report {
        interrupted,
        path: &path,
        t_end,
        figures: &figures,
        stats: summary.stats,
        t_final: summary.t_final,
        wall,
        error: summary.error.as_ref().map(|e| e.to_string()),
    };
    if !args.quiet {
        eprint!("{}", render_summary(&report));
    }
    Ok(match (&summary.error, interrupted) {
        (None, _) => Outcome::Success,
        (Some(_), true) => {
            if args.quiet {
                eprintln!(
                    "interrupted at t = {}; wrote {}",
                    summary.t_final,
                    path.display()
                );
            }
            Outcome::Interrupted
        }
        (Some(e), false) => {
            if args.quiet {
                eprintln!(
                    "error: run failed: {e}; the recording up to t = {} is in {}",
                    summary.t_final,
                    path.display()
                );
            }
            Outcome::RunFailed
        }
    })
}

/// Whether `a` and `b` name the same existing file (the same inode on Unix, so hard links and
/// symbolic links count; the same canonical path elsewhere). A path that does not exist is no
/// existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    matches!(
        (std::fs::canonicalize(a), std::fs::canonicalize(b)),
        (Ok(ca), Ok(cb)) if ca == cb
    )
}

/// Refuses an output path that is one of the command's input files (`what` names each input),
/// so that the output never replaces what was read.
pub(crate) fn check_output_not_input(output: &Path, inputs: &[(&str, &Path)]) -> Result<()> {
    for (what, input) in inputs {
        if same_file(output, input) {
            return Err(anyhow!(
                "output {} is the {what} {}; choose another output file",
                output.display(),
                input.display()
            ));
        }
    }
    Ok(())
}

/// Refuses an output whose directory does not exist, or that is a directory (exit 2).
pub(crate) fn check_output_dir(output: &Path) -> Result<()> {
    let dir = match output.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(anyhow!(
            "output {}: directory {} does not exist",
            output.display(),
            dir.display()
        ));
    }
    if output.is_dir() {
        return Err(anyhow!("output {} is a directory", output.display()));
    }
    Ok(())
}

/// What the end-of-run summary shows.
pub struct Report<'a> {
    /// Whether a signal (SIGINT, SIGTERM, SIGHUP) stopped the run.
    pub interrupted: bool,
    /// The recording.
    pub path: &'a Path,
    /// Requested end time [s].
    pub t_end: f64,
    /// Figures of the samples.
    pub figures: &'a Figures,
    /// Solver statistics.
    pub stats: Stats,
    /// Time reached [s].
    pub t_final: f64,
    /// Wall-clock time of the run.
    pub wall: Duration,
    /// The error that ended the run, if any.
    pub error: Option<String>,
}

/// The end-of-run summary, as text.
pub fn render_summary(r: &Report<'_>) -> String {
    let f = r.figures;
    let p = f.final_pose;
    let wall = r.wall.as_secs_f64();
    let rtf = if wall > 0.0 {
        r.t_final / wall
    } else {
        f64::INFINITY
    };
    let mut s = String::new();
    match &r.error {
        Some(_) if r.interrupted => s.push_str(&format!(
            "run stopped by a signal at t = {} s of {} s; the recording ({} samples) is in {}\n",
            r.t_final,
            r.t_end,
            f.samples,
            r.path.display()
        )),
        None => s.push_str(&format!(
            "simulated {:.3} s ({} samples) → {}\n",
            r.t_final,
            f.samples,
            r.path.display()
        )),
        Some(e) => s.push_str(&format!(
            "run FAILED at t = {} s of {} s: {e}\n  the recording up to the failure ({} samples) is in {}\n",
            r.t_final,
            r.t_end,
            f.samples,
            r.path.display()
        )),
    }
    s.push_str(&format!(
        "  final pose      x = {:.4} m, y = {:.4} m, z = {:.4} m, roll = {:.4}°, pitch = {:.4}°, yaw = {:.3}°\n",
        p[0],
        p[1],
        p[2],
        p[3].to_degrees(),
        p[4].to_degrees(),
        p[5].to_degrees()
    ));
    s.push_str(&format!(
        "  suspension      z in [{:.4}, {:.4}] m, max |roll| {:.3}°, max |pitch| {:.3}°\n",
        f.z_range[0],
        f.z_range[1],
        f.max_abs_roll_pitch[0].to_degrees(),
        f.max_abs_roll_pitch[1].to_degrees()
    ));
    s.push_str(&format!(
        "  normal loads    {:.2} … {:.2} N\n",
        f.normal_load_range[0], f.normal_load_range[1]
    ));
    s.push_str(&format!("  distance        {:.4} m\n", f.distance));
    s.push_str(&format!(
        "  heading change  {:.3}°\n",
        f.heading_change.to_degrees()
    ));
    s.push_str(&format!("  max |slip ratio| {:.4}\n", f.max_abs_slip_ratio));
    s.push_str(&format!(
        "  energy balance  residual {:.3e} J at the end, max |residual| {:.3e} J\n",
        f.final_balance_residual, f.max_abs_balance_residual
    ));
    s.push_str(&format!(
        "  solver          {} accepted, {} rejected steps, {} RHS evaluations\n",
        r.stats.accepted_steps, r.stats.rejected_steps, r.stats.rhs_evaluations
    ));
    s.push_str(&format!(
        "  wall time       {:.3} s ({:.1}× real time)\n",
        wall, rtf
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figures() -> Figures {
        Figures {
            samples: 4001,
            t_final: 4.0,
            final_pose: [1.5, 0.25, 0.1, 0.0, 0.0, 0.5],
            distance: 1.6,
            heading_change: 0.5,
            max_abs_slip_ratio: 0.3,
            max_abs_balance_residual: 2e-7,
            final_balance_residual: -1e-7,
            initial_energy: 10.0,
            z_range: [0.098, 0.1012],
            max_abs_roll_pitch: [0.01, 0.05],
            normal_load_range: [20.5, 31.25],
            ..Default::default()
        }
    }

    #[test]
    fn summary_of_a_successful_run() {
        let f = figures();
        let text = render_summary(&Report {
            interrupted: false,
            path: Path::new("run.mcap"),
            t_end: 4.0,
            figures: &f,
            stats: Stats {
                rhs_evaluations: 700,
                accepted_steps: 100,
                rejected_steps: 3,
            },
            t_final: 4.0,
            wall: Duration::from_millis(200),
            error: None,
        });
        assert!(
            text.starts_with("simulated 4.000 s (4001 samples) → run.mcap\n"),
            "{text}"
        );
        assert!(text.contains("x = 1.5000 m, y = 0.2500 m"), "{text}");
        assert!(text.contains("yaw = 28.648°"), "{text}");
        assert!(text.contains("distance        1.6000 m"), "{text}");
        assert!(
            text.contains("z in [0.0980, 0.1012] m, max |roll| 0.573°, max |pitch| 2.865°"),
            "{text}"
        );
        assert!(text.contains("normal loads    20.50 … 31.25 N"), "{text}");
        assert!(text.contains("heading change  28.648°"), "{text}");
        assert!(text.contains("max |slip ratio| 0.3000"), "{text}");
        assert!(text.contains("residual -1.000e-7 J"), "{text}");
        assert!(
            text.contains("100 accepted, 3 rejected steps, 700 RHS evaluations"),
            "{text}"
        );
        assert!(text.contains("0.200 s (20.0× real time)"), "{text}");
    }

    #[test]
    fn summary_of_a_failed_run_says_so() {
        let f = figures();
        let text = render_summary(&Report {
            interrupted: false,
            path: Path::new("bad.mcap"),
            t_end: 4.0,
            figures: &f,
            stats: Stats::default(),
            t_final: 0.5,
            wall: Duration::from_millis(10),
            error: Some("too many steps".into()),
        });
        assert!(
            text.starts_with("run FAILED at t = 0.5 s of 4 s: too many steps"),
            "{text}"
        );
        assert!(text.contains("is in bad.mcap"), "{text}");
    }
}
