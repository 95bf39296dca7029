//! PNG figures of `slidewire compare --plots DIR`, after the paper's Figs. 3–26.
//!
//! Drawn with plotters into bitmaps, with the DejaVu Sans font embedded (no system fonts).

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::offline::LoopSample;
use crate::studies::RunResult;

/// Width of every figure, px (the sweep's figures share it).
pub const WIDTH: u32 = 1200;
const PANEL_HEIGHT: u32 = 380;
/// The font family every figure draws with (the embedded DejaVu Sans, [`register_font`]).
pub const FONT: &str = "sans-serif";
/// Line colours, one per law in the paper's order.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// A figure could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The file.
    pub path: String,
    /// What failed.
    pub message: String,
}

/// Registers the embedded font as [`FONT`] (once per process): figures need no system fonts.
pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is valid TrueType; if registration failed, text would be
        // missing from the figures, not wrong.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// One curve: legend name and points.
struct Series<'a> {
    name: String,
    points: Vec<(f64, f64)>,
    color: &'a RGBColor,
}

/// One panel: title, axis labels and curves.
struct Panel<'a> {
    title: String,
    y_label: &'a str,
    series: Vec<Series<'a>>,
}

fn bounds(panels: &[Panel<'_>]) -> Vec<(f64, f64, f64, f64)> {
    panels
        .iter()
        .map(|p| {
            let (mut x0, mut x1, mut y0, mut y1) =
                (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
            for (x, y) in p
                .series
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|(x, y)| x.is_finite() && y.is_finite())
            {
                x0 = x0.min(*x);
                x1 = x1.max(*x);
                y0 = y0.min(*y);
                y1 = y1.max(*y);
            }
            if !x0.is_finite() {
                return (0.0, 1.0, -1.0, 1.0);
            }
            let pad = ((y1 - y0) * 0.05).max(1e-9);
            (x0, x1.max(x0 + 1e-9), y0 - pad, y1 + pad)
        })
        .collect()
}

fn draw_panels(path: &Path, panels: &[Panel<'_>]) -> Result<(), PlotError> {
    register_font();
    let err = |e: &dyn std::fmt::Display| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let height = PANEL_HEIGHT * u32::try_from(panels.len()).unwrap_or(1);
    let root = BitMapBackend::new(path, (WIDTH, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let areas = root.split_evenly((panels.len(), 1));
    for ((panel, area), (x0, x1, y0, y1)) in panels.iter().zip(areas.iter()).zip(bounds(panels)) {
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, (FONT, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc(panel.y_label)
            .light_line_style(RGBColor(240, 240, 240))
            .label_style((FONT, 14))
            .draw()
            .map_err(|e| err(&e))?;
        for s in &panel.series {
            let color = *s.color;
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(s.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))
}

/// Grouped bars: one group per joint, one bar per run.
fn draw_bars(
    path: &Path,
    title: &str,
    y_label: &str,
    runs: &[(&str, [f64; 2])],
) -> Result<(), PlotError> {
    register_font();
    let err = |e: &dyn std::fmt::Display| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let root = BitMapBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let y_max =
        runs.iter().flat_map(|(_, v)| v.iter().copied()).fold(0.0_f64, f64::max).max(1e-12) * 1.15;
    let n = runs.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..2.0, 0.0..y_max)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(3)
        .x_label_formatter(&|x: &f64| {
            if (*x - 0.5).abs() < 0.26 {
                "joint 1".into()
            } else if (*x - 1.5).abs() < 0.26 {
                "joint 2".into()
            } else {
                String::new()
            }
        })
        .y_desc(y_label)
        .label_style((FONT, 14))
        .draw()
        .map_err(|e| err(&e))?;
    let width = 0.8 / n;
    for (i, (name, values)) in runs.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let bars = (0..2).map(move |j| {
            let x0 = j as f64 + 0.1 + i as f64 * width;
            Rectangle::new([(x0, 0.0), (x0 + width * 0.9, values[j])], color.filled())
        });
        chart
            .draw_series(bars)
            .map_err(|e| err(&e))?
            .label(format!("{name}: {:.4e}, {:.4e}", values[0], values[1]))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], color.filled()));
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))
}

fn series<'a>(
    name: String,
    trace: &[LoopSample],
    color: &'a RGBColor,
    until_s: f64,
    f: impl Fn(&LoopSample) -> f64,
) -> Series<'a> {
    Series {
        name,
        points: trace.iter().take_while(|s| s.t_s <= until_s).map(|s| (s.t_s, f(s))).collect(),
        color,
    }
}

/// Writes every figure into `dir`; returns the files written.
pub fn write_figures(dir: &Path, runs: &[RunResult]) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| PlotError { path: dir.display().to_string(), message: e.to_string() })?;
    let find = |name: &str| {
        runs.iter().find(|r| r.report.name == name).map(|r| (&r.report, r.trace.as_slice()))
    };
    let mut written = Vec::new();
    let full = f64::INFINITY;

    // Per run: tracking, errors, torques (Figs. 3–6, 8–11, 15–17, 21–25).
    for RunResult { report, trace } in runs {
        let label = report.controller.title();
        let file = dir.join(format!("{}_tracking.png", report.name));
        let panels: Vec<Panel<'_>> = (0..2)
            .map(|j| Panel {
                title: format!("{} ({}): position tracking, joint {}", label, report.name, j + 1),
                y_label: "rad",
                series: vec![
                    series(format!("q{}", j + 1), trace, &PALETTE[0], full, |s| s.x.q[j]),
                    series(format!("q_d{}", j + 1), trace, &PALETTE[1], full, |s| s.reference.q[j]),
                ],
            })
            .collect();
        draw_panels(&file, &panels)?;
        written.push(file);

        let file = dir.join(format!("{}_torque.png", report.name));
        let panels: Vec<Panel<'_>> = (0..2)
            .map(|j| {
                let mut series_list =
                    vec![series(format!("applied τ{}", j + 1), trace, &PALETTE[0], full, |s| {
                        s.tau_applied_nm[j]
                    })];
                if report.saturation.is_some() {
                    series_list.push(series(
                        format!("commanded u{}", j + 1),
                        trace,
                        &PALETTE[1],
                        full,
                        |s| s.tau_cmd_nm[j],
                    ));
                }
                Panel {
                    title: format!("{label} ({}): torque, joint {}", report.name, j + 1),
                    y_label: "N·m",
                    series: series_list,
                }
            })
            .collect();
        draw_panels(&file, &panels)?;
        written.push(file);
    }

    // Fig. 14: errors of the compared controllers.
    let compared = ["anfsmc", "sfsmc", "anftsmc", "fntsmc"];
    let present: Vec<_> = compared.iter().filter_map(|n| find(n)).collect();
    if !present.is_empty() {
        let file = dir.join("fig14_errors_compared.png");
        let panels: Vec<Panel<'_>> = (0..2)
            .map(|j| Panel {
                title: format!("Position tracking error, joint {} (Fig. 14)", j + 1),
                y_label: "rad",
                series: present
                    .iter()
                    .enumerate()
                    .map(|(i, (r, t))| {
                        series(r.controller.title().into(), t, &PALETTE[i], 4.0, |s| s.control.e[j])
                    })
                    .collect(),
            })
            .collect();
        draw_panels(&file, &panels)?;
        written.push(file);
        for (fig, metric, unit, pick) in [
            ("fig18_iae.png", "IAE (Fig. 18)", "rad", 0),
            ("fig19_eci.png", "ECI (Fig. 19)", "N·m", 1),
            ("fig20_aice.png", "AICE (Fig. 20)", "N·m", 2),
        ] {
            let bars: Vec<(&str, [f64; 2])> = present
                .iter()
                .map(|(r, _)| (r.controller.title(), [r.iae, r.eci, r.aice][pick]))
                .collect();
            let file = dir.join(fig);
            draw_bars(&file, metric, unit, &bars)?;
            written.push(file);
        }
    }

    // Fig. 13: adaptive estimates of ANFSMC.
    if let Some((_, trace)) = find("anfsmc") {
        let file = dir.join("fig13_b_hat.png");
        let panel = Panel {
            title: "ANFSMC adaptive estimates (Fig. 13)".into(),
            y_label: "b̂",
            series: (0..3)
                .map(|i| {
                    series(format!("b̂{i}"), trace, &PALETTE[i], full, |s| {
                        s.control.b_hat.map_or(f64::NAN, |b| b[i])
                    })
                })
                .collect(),
        };
        draw_panels(&file, &[panel])?;
        written.push(file);
    }

    // Figs. 23, 24, 26: the saturation study.
    if let Some((_, trace)) = find("anfsmc_as") {
        let file = dir.join("fig23_zeta.png");
        let panel = Panel {
            title: "ANFSMC-AS compensator variable ζ (Fig. 23)".into(),
            y_label: "ζ",
            series: (0..2)
                .map(|i| {
                    series(format!("ζ{}", i + 1), trace, &PALETTE[i], full, |s| {
                        s.control.zeta.map_or(f64::NAN, |z| z[i])
                    })
                })
                .collect(),
        };
        draw_panels(&file, &[panel])?;
        written.push(file);
    }
    let sat_runs: Vec<_> = [("anfsmc", "NCS"), ("anfsmc_saturated", "CSNC"), ("anfsmc_as", "CSC")]
        .iter()
        .filter_map(|(n, label)| find(n).map(|r| (r, *label)))
        .collect();
    if sat_runs.len() == 3 {
        let file = dir.join("fig24_errors_saturation.png");
        let panels: Vec<Panel<'_>> = (0..2)
            .map(|j| Panel {
                title: format!(
                    "Position tracking error under ±50 N·m saturation, joint {} (Fig. 24)",
                    j + 1
                ),
                y_label: "rad",
                series: sat_runs
                    .iter()
                    .enumerate()
                    .map(|(i, ((_, t), label))| {
                        series((*label).into(), t, &PALETTE[i], 4.0, |s| s.control.e[j])
                    })
                    .collect(),
            })
            .collect();
        draw_panels(&file, &panels)?;
        written.push(file);
        let bars: Vec<(&str, [f64; 2])> =
            sat_runs.iter().map(|((r, _), label)| (*label, r.aice)).collect();
        let file = dir.join("fig26_aice_saturation.png");
        draw_bars(&file, "AICE: NCS / CSNC / CSC (Fig. 26)", "N·m", &bars)?;
        written.push(file);
    }
    Ok(written)
}
