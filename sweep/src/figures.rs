//! `slidewire sweep --plots DIR`: IAE against the constant delay per controller, and a
//! delay × jitter map of bounded and unbounded cells per controller.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::cell::CellResult;
use slidewire_sim::plots::{FONT, PALETTE, PlotError, WIDTH, register_font};
use slidewire_sim::scenario::Scenario;

fn err(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> PlotError + '_ {
    move |e| PlotError { path: path.display().to_string(), message: e.to_string() }
}

/// Whether a cell lies on the delay × jitter plane (no loss, no misses, no trace).
fn on_plane(r: &CellResult) -> bool {
    r.cell.trace.is_none() && r.cell.loss == 0.0 && r.cell.misses.is_none()
}

/// Writes the sweep's figures into `dir`; returns the files written.
pub fn write_sweep_figures(
    dir: &Path,
    cells: &[CellResult],
    scenario: &Scenario,
) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| PlotError { path: dir.display().to_string(), message: e.to_string() })?;
    register_font();
    let ms = scenario.plant.control_period_s * 1e3;
    let mut names: Vec<&str> = Vec::new();
    for r in cells {
        if !names.contains(&r.cell.spec.name.as_str()) {
            names.push(&r.cell.spec.name);
        }
    }
    let mut written = Vec::new();

    // IAE1 + IAE2 against the delay, bounded constant-delay cells only.
    let file = dir.join("sweep_iae_vs_delay.png");
    let e = err(&file);
    let series: Vec<(&str, Vec<(f64, f64)>)> = names
        .iter()
        .map(|name| {
            let pts = cells
                .iter()
                .filter(|r| r.cell.spec.name == *name && on_plane(r) && r.cell.jitter == 0)
                .filter(|r| r.verdict.is_bounded())
                .map(|r| (r.cell.delay as f64 * ms, r.report.iae[0] + r.report.iae[1]))
                .filter(|(_, y)| y.is_finite() && *y > 0.0)
                .collect();
            (*name, pts)
        })
        .collect();
    let all = series.iter().flat_map(|(_, p)| p.iter());
    let (mut x1, mut y0, mut y1) = (1e-9_f64, f64::INFINITY, 0.0_f64);
    for (x, y) in all {
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    if !y0.is_finite() {
        (y0, y1) = (1e-3, 1.0);
    }
    {
        let root = BitMapBackend::new(&file, (WIDTH, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "IAE1 + IAE2 against the constant command delay (bounded cells only)",
                (FONT, 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..x1 * 1.05, (y0 * 0.8..y1 * 1.25).log_scale())
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("delay (ms)")
            .y_desc("IAE1 + IAE2 (rad·s)")
            .label_style((FONT, 14))
            .draw()
            .map_err(|x| e(&x))?;
        for (i, (name, pts)) in series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
                .map_err(|x| e(&x))?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled())))
                .map_err(|x| e(&x))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    written.push(file.clone());

    // Delay × jitter: green where every seed is bounded, red where one is not.
    let file = dir.join("sweep_delay_jitter_map.png");
    let e = err(&file);
    let mut delays: Vec<u64> = cells.iter().filter(|r| on_plane(r)).map(|r| r.cell.delay).collect();
    let mut jitters: Vec<u64> =
        cells.iter().filter(|r| on_plane(r)).map(|r| r.cell.jitter).collect();
    delays.sort_unstable();
    delays.dedup();
    jitters.sort_unstable();
    jitters.dedup();
    {
        let cols = 3;
        let rows = names.len().div_ceil(cols).max(1);
        let height = 320 * u32::try_from(rows).unwrap_or(1);
        let root = BitMapBackend::new(&file, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(&x))?;
        let areas = root.split_evenly((rows, cols));
        for (name, area) in names.iter().zip(areas.iter()) {
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{name}: bounded (green) / not (red)"), (FONT, 16))
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(50)
                .build_cartesian_2d(0..delays.len(), 0..jitters.len())
                .map_err(|x| e(&x))?;
            let (dl, jl) = (delays.clone(), jitters.clone());
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("delay (ms)")
                .y_desc("jitter (ms)")
                .x_labels(delays.len() + 1)
                .y_labels(jitters.len() + 1)
                .x_label_formatter(&|i| {
                    dl.get(*i).map_or(String::new(), |d| format!("{}", *d as f64 * ms))
                })
                .y_label_formatter(&|i| {
                    jl.get(*i).map_or(String::new(), |j| format!("{}", *j as f64 * ms))
                })
                .label_style((FONT, 12))
                .draw()
                .map_err(|x| e(&x))?;
            let mut rects = Vec::new();
            for (xi, d) in delays.iter().enumerate() {
                for (yi, j) in jitters.iter().enumerate() {
                    let here: Vec<&CellResult> = cells
                        .iter()
                        .filter(|r| r.cell.spec.name == *name && on_plane(r))
                        .filter(|r| r.cell.delay == *d && r.cell.jitter == *j)
                        .collect();
                    let color = if here.is_empty() {
                        RGBColor(220, 220, 220)
                    } else if here.iter().all(|r| r.verdict.is_bounded()) {
                        RGBColor(120, 200, 120)
                    } else {
                        RGBColor(220, 90, 80)
                    };
                    rects.push(Rectangle::new([(xi, yi), (xi + 1, yi + 1)], color.filled()));
                }
            }
            chart.draw_series(rects).map_err(|x| e(&x))?;
        }
        root.present().map_err(|x| e(&x))?;
    }
    written.push(file.clone());
    Ok(written)
}
