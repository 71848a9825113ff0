//! `naxle plot`: PNG figures of a recording, the ones a reader of the paper expects.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{anyhow, Context, Result};
use clap::Args;
use naxle_core::{DriveConfig, ScenarioConfig};
use naxle_mcap::{read_recording, Recording};
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::Outcome;

/// Arguments of `naxle plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The MCAP recording.
    pub file: PathBuf,
    /// Directory for the PNG files (created if missing).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

/// One curve: a label and its points.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
}

/// One figure.
pub struct Figure {
    /// File name (`wheel_angles.png`).
    pub file: &'static str,
    /// Caption.
    pub title: String,
    /// Axis labels.
    pub x_label: &'static str,
    /// Axis labels.
    pub y_label: &'static str,
    /// The curves.
    pub series: Vec<Series>,
}

fn register_fonts() -> Result<()> {
    static ONCE: Once = Once::new();
    let mut ok = true;
    ONCE.call_once(|| {
        // Embedded DejaVu: no system fonts or fontconfig needed.
        ok = register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold()).is_ok();
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("cannot load the embedded font"))
    }
}

/// `naxle plot`.
pub fn run(args: PlotArgs) -> Result<Outcome> {
    let rec = read_recording(&args.file)?;
    if rec.is_empty() {
        return Err(anyhow!(
            "{}: the recording has no samples",
            args.file.display()
        ));
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create directory {}", args.output.display()))?;
    register_fonts()?;
    let mut report = String::new();
    for fig in figures(&rec) {
        let path = args.output.join(fig.file);
        draw(&path, &fig).map_err(|e| anyhow!("cannot draw {}: {e}", path.display()))?;
        report.push_str(&format!("{}\n", path.display()));
    }
    crate::output::print(&report)?;
    Ok(Outcome::Success)
}

fn wheel_label(j: usize) -> String {
    format!(
        "wheel {j} ({})",
        if j.is_multiple_of(2) { "right" } else { "left" }
    )
}

/// The most wheels a figure draws a curve for: a legend of more is unreadable (and a hostile
/// file would make drawing it slow). The title says when some are left out.
const MAX_PLOTTED_WHEELS: usize = 64;

/// Entry `i` of row `k` of a row-major array of rows of `n` entries: NaN (not drawn) where the
/// recording has none, so that a file whose arrays are shorter than its sizes say plots what it
/// has instead of panicking.
fn entry(values: &[f64], n: usize, k: usize, i: usize) -> f64 {
    if i >= n {
        return f64::NAN;
    }
    k.checked_mul(n)
        .and_then(|row| row.checked_add(i))
        .and_then(|at| values.get(at))
        .copied()
        .unwrap_or(f64::NAN)
}

/// Per-wheel series of `value(k, j)` against time.
fn per_wheel(rec: &Recording, value: impl Fn(usize, usize) -> f64) -> Vec<Series> {
    (0..rec.trajectory.n_wheels.min(MAX_PLOTTED_WHEELS))
        .map(|j| Series {
            label: wheel_label(j),
            points: rec
                .trajectory
                .t
                .iter()
                .enumerate()
                .map(|(k, &t)| (t, value(k, j)))
                .collect(),
        })
        .collect()
}

fn index(rec: &Recording, name: &str) -> Option<usize> {
    rec.q_names.iter().position(|n| n == name)
}

fn v_index(rec: &Recording, name: &str) -> Option<usize> {
    rec.v_names.iter().position(|n| n == name)
}

/// The drive of the recorded run, when it had one: the `[drive]` table of the scenario file
/// attached to the recording, else the recording's `torque` metadata entry (where the writer
/// stores the drive table, `{"controller": "twist", …}`: runs of a preset have no attachment).
/// Both are read by the core's readers (`ScenarioConfig`, `DriveConfig`).
fn recorded_drive(rec: &Recording) -> Option<DriveConfig> {
    let attached = rec.attachments.iter().find_map(|a| {
        let text = std::str::from_utf8(&a.data).ok()?;
        let json = a.media_type == "application/json" || a.name.ends_with(".json");
        let config = if json {
            ScenarioConfig::from_json_str(text, &a.name)
        } else {
            ScenarioConfig::from_toml_str(text, &a.name)
        };
        config.ok()
    });
    match attached {
        Some(config) => config.drive,
        None => serde_json::from_value(rec.metadata.get("torque")?.clone()).ok(),
    }
}

/// The points of the commanded path of a twist-driven run: the exact unicycle path of the
/// commanded `(v, ω)` ([`naxle_core::TwistConfig::commanded_path`]) from the pose `(x, y, yaw)`
/// of the first sample, over the recorded time span. `None` for any other run, or when the
/// recording lacks what it needs (no `yaw` entry, non-finite values).
fn commanded_path(rec: &Recording) -> Option<Vec<(f64, f64)>> {
    let Some(DriveConfig::Twist(twist)) = recorded_drive(rec) else {
        return None;
    };
    let tr = &rec.trajectory;
    let pose = |name: &str| index(rec, name).map(|i| entry(&tr.q, tr.nq, 0, i));
    let (x0, y0, yaw0) = (pose("x")?, pose("y")?, pose("yaw")?);
    let (t0, t_end) = (*tr.t.first()?, *tr.t.last()?);
    // Arcs drawn as chords of at most 1/4000 of the span (and 1 ms).
    let dt = ((t_end - t0) / 4000.0).max(1e-3);
    let path = twist.commanded_path(x0, y0, yaw0, t0, t_end, dt).ok()?;
    Some(path.iter().map(|p| (p[1], p[2])).collect())
}

/// The figures of a recording: the paper's Figs. 5–12, normal loads and the energy balance.
/// The path figure (`path_xy.png`) also draws the commanded path when the run was driven by the
/// twist controller (see `commanded_path`).
///
/// Every value is looked up with its bounds checked: an entry a recording lacks (a name beyond
/// `nq`, a short array, no `x`, `y`, `z` in a model of fewer coordinates) is NaN and is not
/// drawn.
pub fn figures(rec: &Recording) -> Vec<Figure> {
    let tr = &rec.trajectory;
    let w = tr.n_wheels;
    let q = |k: usize, i: Option<usize>| i.map_or(f64::NAN, |i| entry(&tr.q, tr.nq, k, i));
    let v = |k: usize, i: Option<usize>| i.map_or(f64::NAN, |i| entry(&tr.v, tr.nv, k, i));
    let qi = |group: &str, j: usize| index(rec, &format!("{group}_{j}"));
    let vi = |group: &str, j: usize| v_index(rec, &format!("{group}_{j}"));
    let wheel = |field: &Vec<f64>| per_wheel(rec, |k, j| entry(field, w, k, j));
    let at = |values: &[f64], k: usize| values.get(k).copied().unwrap_or(f64::NAN);
    let wheels_title = |title: &str| {
        if w > MAX_PLOTTED_WHEELS {
            format!("{title}, wheels 0–{} of {w}", MAX_PLOTTED_WHEELS - 1)
        } else {
            title.to_string()
        }
    };
    let fig = |file, title: &str, y_label, series| Figure {
        file,
        title: title.to_string(),
        x_label: "time [s]",
        y_label,
        series,
    };
    let time_series = |label: &str, f: &dyn Fn(usize) -> f64| Series {
        label: label.into(),
        points: tr.t.iter().enumerate().map(|(k, &t)| (t, f(k))).collect(),
    };
    let potential0 = tr.potential.first().copied().unwrap_or(f64::NAN);
    vec![
        fig(
            "wheel_angles.png",
            &wheels_title("Wheel angles θw (paper Fig. 5)"),
            "angle [rad]",
            per_wheel(rec, |k, j| q(k, qi("theta_w", j))),
        ),
        fig(
            "motor_angles.png",
            &wheels_title("Motor angles θm (paper Fig. 6)"),
            "angle [rad]",
            per_wheel(rec, |k, j| q(k, qi("theta_m", j))),
        ),
        fig(
            "wheel_rates.png",
            &wheels_title("Wheel rates θw' (paper Fig. 8)"),
            "rate [rad/s]",
            per_wheel(rec, |k, j| v(k, vi("theta_w_dot", j))),
        ),
        fig(
            "motor_rates.png",
            &wheels_title("Motor rates θm' (paper Fig. 8)"),
            "rate [rad/s]",
            per_wheel(rec, |k, j| v(k, vi("theta_m_dot", j))),
        ),
        Figure {
            file: "path_xy.png",
            title: "Path of the centre of mass (paper Fig. 7)".into(),
            x_label: "x [m]",
            y_label: "y [m]",
            series: std::iter::once(Series {
                label: "centre of mass".into(),
                points: (0..rec.len())
                    .map(|k| (q(k, Some(0)), q(k, Some(1))))
                    .collect(),
            })
            .chain(commanded_path(rec).map(|points| Series {
                label: "commanded (v, ω), unicycle".into(),
                points,
            }))
            .collect(),
        },
        fig(
            "height_z.png",
            "Height of the centre of mass z (paper Fig. 12)",
            "z [m]",
            vec![time_series("z", &|k| q(k, Some(2)))],
        ),
        fig(
            "lateral_slip.png",
            &wheels_title("Lateral slip η (paper Fig. 9)"),
            "η [m]",
            wheel(&tr.wheels.lateral_slip),
        ),
        fig(
            "longitudinal_slip.png",
            &wheels_title("Longitudinal slip r θw − ρ (paper Fig. 10)"),
            "slip [m]",
            wheel(&tr.wheels.longitudinal_slip),
        ),
        fig(
            "slip_velocity.png",
            &wheels_title("Slip velocity r θw' − ρ' (paper Fig. 11)"),
            "slip velocity [m/s]",
            wheel(&tr.wheels.slip_velocity),
        ),
        fig(
            "normal_loads.png",
            &wheels_title("Normal loads"),
            "N [N]",
            wheel(&tr.wheels.normal_load),
        ),
        fig(
            "energy.png",
            "Energy balance",
            "energy [J]",
            vec![
                time_series("kinetic T", &|k| at(&tr.kinetic, k)),
                time_series("potential U − U(0)", &|k| {
                    at(&tr.potential, k) - potential0
                }),
                time_series("input work", &|k| at(&tr.input_work, k)),
                time_series("dissipated", &|k| at(&tr.dissipated, k)),
            ],
        ),
        fig(
            "energy_residual.png",
            "Energy balance residual E − E(0) − (W_in − W_diss)",
            "residual [J]",
            vec![time_series("residual", &|k| at(&rec.balance_residual, k))],
        ),
    ]
}

/// Whether a value is drawn: finite and at most [`LARGEST_PLOTTED`] in magnitude (a larger one
/// is a damaged or diverged value; axis ranges near `f64::MAX` would overflow).
fn plottable(x: f64) -> bool {
    x.is_finite() && x.abs() <= LARGEST_PLOTTED
}

/// The largest magnitude drawn.
const LARGEST_PLOTTED: f64 = 1e300;

/// The axis range of `values`: the range of the [`plottable`] ones, padded; `(-1, 1)` when
/// there is none.
fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|&x| plottable(x))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
        0.05 * span
    } else {
        0.5 * lo.abs().max(1e-9)
    };
    (lo - pad, hi + pad)
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn draw(path: &Path, fig: &Figure) -> Result<(), Box<dyn std::error::Error>> {
    let (x0, x1) = bounds(fig.series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let (y0, y1) = bounds(fig.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&fig.title, ("sans-serif", 24).into_font())
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(fig.x_label)
        .y_desc(fig.y_label)
        .label_style(("sans-serif", 14))
        .draw()?;
    for (i, s) in fig.series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let style = color.stroke_width(2);
        chart
            .draw_series(LineSeries::new(
                s.points
                    .iter()
                    .copied()
                    .filter(|p| plottable(p.0) && plottable(p.1)),
                style,
            ))?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_pad_and_handle_flat_and_empty_data() {
        let (lo, hi) = bounds([0.0, 10.0].into_iter());
        assert!((lo + 0.5).abs() < 1e-12 && (hi - 10.5).abs() < 1e-12);
        let (lo, hi) = bounds([2.0, 2.0].into_iter());
        assert!(lo < 2.0 && hi > 2.0);
        assert_eq!(bounds([f64::NAN].into_iter()), (-1.0, 1.0));
    }

    #[test]
    fn bounds_of_extreme_values_are_finite_and_ordered() {
        for values in [
            vec![f64::MAX, -f64::MAX],
            vec![1e300, -1e300],
            vec![-1e300, -1e300],
            vec![5e-324],
            vec![0.0],
            vec![1e-300, 2e-300],
            vec![f64::INFINITY, f64::NEG_INFINITY, 1.0],
            vec![1e15, 1e15 + 0.125],
        ] {
            let (lo, hi) = bounds(values.iter().copied());
            assert!(
                lo.is_finite() && hi.is_finite() && lo < hi,
                "{values:?}: {lo}..{hi}"
            );
        }
    }

    #[test]
    fn figures_of_a_recording_whose_sizes_disagree_do_not_panic() {
        // Names beyond `nq`, fewer coordinates than x, y, z, arrays shorter than the samples,
        // more wheels than a figure draws.
        let rec = Recording {
            q_names: (0..50).map(|j| format!("theta_w_{j}")).collect(),
            v_names: vec!["theta_m_dot_0".into()],
            trajectory: naxle_core::Trajectory {
                n_wheels: 1000,
                nq: 1,
                nv: 0,
                t: vec![0.0, 1.0, 2.0],
                q: vec![1.0],
                kinetic: vec![0.0],
                ..Default::default()
            },
            ..Default::default()
        };
        let figs = figures(&rec);
        assert_eq!(figs.len(), 12);
        assert_eq!(figs[0].series.len(), MAX_PLOTTED_WHEELS);
        assert!(figs[0].title.contains("of 1000"), "{}", figs[0].title);
        assert_eq!(figs[0].series[0].points[0].1, 1.0);
        for fig in &figs {
            for s in &fig.series {
                assert_eq!(s.points.len(), 3, "{}", fig.file);
                assert!(s.points[1..].iter().all(|p| p.1.is_nan()), "{}", fig.file);
            }
        }
    }

    fn path_figure(rec: &Recording) -> Figure {
        figures(rec)
            .into_iter()
            .find(|f| f.file == "path_xy.png")
            .expect("the path figure")
    }

    /// `naxle run` of a twist-driven scenario, then `naxle plot`: the path figure has the
    /// achieved and the commanded path, for a scenario file (read from the attachment) and for
    /// a preset (no attachment: read from the metadata); a torque-driven run has the achieved
    /// path alone.
    #[test]
    fn path_figure_of_a_twist_run_has_the_commanded_path() {
        let dir = tempfile::tempdir().unwrap();
        let example =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/square_gravel.toml");
        let out = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
        let cli = |args: &[&str]| {
            let mut all = vec!["naxle"];
            all.extend_from_slice(args);
            assert_eq!(crate::main_from_args(all), 0, "{args:?}");
        };
        let run = |scenario: &[&str], output: &str| {
            let output = out(output);
            let mut args = vec!["run"];
            args.extend_from_slice(scenario);
            args.extend_from_slice(&["--t-end", "1.5", "--dt-out", "0.01", "-q", "-o", &output]);
            cli(&args);
        };
        run(&[&example.to_string_lossy()], "file.mcap");
        run(&["--preset", "square-ice"], "preset.mcap");
        run(&["--preset", "paper-case1"], "torque.mcap");
        cli(&["plot", &out("file.mcap"), "-o", &out("plots")]);
        let png = std::fs::read(dir.path().join("plots/path_xy.png")).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");

        for name in ["file.mcap", "preset.mcap"] {
            let rec = read_recording(dir.path().join(name)).unwrap();
            assert_eq!(rec.attachments.is_empty(), name == "preset.mcap");
            let fig = path_figure(&rec);
            assert_eq!(fig.series.len(), 2, "{name}");
            let (achieved, commanded) = (&fig.series[0].points, &fig.series[1].points);
            // The commanded path starts at the first sample's pose: 1 s straight ahead at
            // 0.5 m/s (the rest pose's yaw is 0), then turns on the spot.
            assert_eq!(commanded[0], achieved[0], "{name}");
            let (x0, y0) = commanded[0];
            let (x1, y1) = commanded[commanded.len() - 1];
            assert!(
                (x1 - x0 - 0.5).abs() < 1e-9 && (y1 - y0).abs() < 1e-9,
                "{name}: {x1} {y1}"
            );
            assert!(fig.series[1].label.contains("commanded"));
        }
        // The attachment alone suffices (the metadata cleared).
        let mut rec = read_recording(dir.path().join("file.mcap")).unwrap();
        rec.metadata = serde_json::Value::Null;
        assert_eq!(path_figure(&rec).series.len(), 2);
        let rec = read_recording(dir.path().join("torque.mcap")).unwrap();
        assert_eq!(path_figure(&rec).series.len(), 1);
    }

    #[test]
    fn every_figure_has_one_series_per_wheel_or_its_curves() {
        let rec = Recording {
            q_names: vec!["x".into(), "y".into()],
            balance_residual: vec![0.0; 2],
            trajectory: naxle_core::Trajectory {
                n_wheels: 2,
                nq: 2,
                nv: 0,
                t: vec![0.0, 1.0],
                q: vec![0.0; 4],
                kinetic: vec![0.0; 2],
                potential: vec![0.0; 2],
                input_work: vec![0.0; 2],
                dissipated: vec![0.0; 2],
                ..Default::default()
            },
            ..Default::default()
        };
        let _ = rec.trajectory.q_at(1);
        // Only the shapes are checked here; a real recording is plotted by the e2e tests.
        let rec = Recording {
            trajectory: naxle_core::Trajectory {
                nq: 6,
                q: vec![0.0; 12],
                ..rec.trajectory
            },
            ..rec
        };
        let figs = figures(&rec);
        assert_eq!(figs.len(), 12);
        assert_eq!(figs[0].series.len(), 2);
        assert_eq!(figs[0].series[0].label, "wheel 0 (right)");
    }
}
