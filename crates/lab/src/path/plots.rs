//! The figures of `dq-lab path` (PNG, plotters, the embedded font).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::metrics::{Sample, apparent_stiffness};
use super::{CORNER_WINDOW_S, PathReport, TOLERANCE, corners};
use crate::experiment::plot_helpers::{ensure_font, tick_label};

const DESIRED: RGBColor = RGBColor(120, 120, 120);
const FREE: RGBColor = RGBColor(31, 119, 180);
const PUSH: RGBColor = RGBColor(214, 39, 40);

fn error_of(path: &Path) -> impl Fn(String) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("{}: {e}", path.display())
}

/// `(lo, hi)` of `values`, padded by 5 % (or around a constant value).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1e-6)
    };
    (lo - pad, hi + pad)
}

/// Writes `path_free.png`, `tracking_error.png` and `push_stiffness.png` into `dir`.
///
/// # Errors
/// The font or a file.
pub fn write_all(
    dir: &Path,
    free: &[Sample],
    push: &[Sample],
    report: &PathReport,
) -> anyhow::Result<Vec<PathBuf>> {
    ensure_font().map_err(|e| anyhow::anyhow!("{e}"))?;
    let files = [
        dir.join("path_free.png"),
        dir.join("tracking_error.png"),
        dir.join("push_stiffness.png"),
    ];
    path_figure(&files[0], free, push)?;
    tracking_figure(&files[1], free, push, report)?;
    stiffness_figure(&files[2], push, report)?;
    Ok(files.to_vec())
}

/// x–y of the desired and measured tool point (mm from the plan's start).
fn path_figure(path: &Path, free: &[Sample], push: &[Sample]) -> anyhow::Result<()> {
    let err = error_of(path);
    let e = |e: DrawingAreaErrorKind<_>| err(e.to_string());
    let origin = |s: &[Sample]| s.first().map_or([0.0; 3], |s| s.p_d);
    let xy = |s: &[Sample], measured: bool| -> Vec<(f64, f64)> {
        let o = origin(s);
        s.iter()
            .map(|s| {
                let p = if measured { s.p } else { s.p_d };
                ((p[0] - o[0]) * 1e3, (p[1] - o[1]) * 1e3)
            })
            .collect()
    };
    let lines: Vec<Line> = vec![
        ("desired x_d (run A)".into(), xy(free, false), DESIRED, 4),
        (
            "measured x, free motion (run A)".into(),
            xy(free, true),
            FREE,
            2,
        ),
        (
            "measured x under the push (run B)".into(),
            xy(push, true),
            PUSH,
            1,
        ),
    ];
    let (x0, x1) = range(lines.iter().flat_map(|l| l.1.iter().map(|p| p.0)));
    let (y0, y1) = range(lines.iter().flat_map(|l| l.1.iter().map(|p| p.1)));
    let root = BitMapBackend::new(path, (900, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "dq-lab path: the 80 mm square in the base x-y plane",
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("x - x_d(0) (mm, base frame)")
        .y_desc("y - y_d(0) (mm)")
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    draw_lines(&mut chart, lines, SeriesLabelPosition::Coordinate(320, 360)).map_err(&err)?;
    root.present().map_err(e)
}

/// One line of a panel: label, points, colour, width.
type Line = (String, Vec<(f64, f64)>, RGBColor, u32);

/// A panel of lines against the time from the plan's start, y from 0.
fn time_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    caption: &str,
    y_desc: &str,
    lines: Vec<Line>,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let (t0, t1) = range(lines.iter().flat_map(|l| l.1.iter().map(|p| p.0)));
    let (_, y1) = range(lines.iter().flat_map(|l| l.1.iter().map(|p| p.1)));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(t0.max(0.0)..t1, 0.0..(1.3 * y1).max(1e-4))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("time from the plan's start (s, emulated)")
        .y_desc(y_desc)
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    draw_lines(&mut chart, lines, SeriesLabelPosition::UpperRight)
}

/// Draws `lines` on `chart` with their legend at `legend`.
fn draw_lines<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    lines: Vec<Line>,
    legend: SeriesLabelPosition,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    for (label, points, color, width) in lines {
        let style = color.stroke_width(width);
        chart
            .draw_series(LineSeries::new(points, style))
            .map_err(e)?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .position(legend)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e)
}

/// Tracking error vs time, both runs, one panel each (run B: in the path's plane; its z is
/// the push's).
fn tracking_figure(
    path: &Path,
    free: &[Sample],
    push: &[Sample],
    report: &PathReport,
) -> anyhow::Result<()> {
    let err = error_of(path);
    let root = BitMapBackend::new(path, (1300, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let panels = root.split_evenly((2, 1));
    let (a, b) = (&report.free.tracking, &report.push.tracking_xy);
    let free_line: Vec<(f64, f64)> = free.iter().map(|s| (s.t_s, s.error_norm() * 1e3)).collect();
    time_panel(
        &panels[0],
        &format!(
            "Run A, free motion: |p(x) - p(x_d)| max {:.3} mm, RMS {:.3} mm",
            a.max_mm, a.rms_mm
        ),
        "mm",
        vec![("|p(x) - p(x_d)|".into(), free_line, FREE, 2)],
    )
    .map_err(&err)?;
    let push_line: Vec<(f64, f64)> = push.iter().map(|s| (s.t_s, s.error_xy() * 1e3)).collect();
    let p = report.stiffness.predicted_mm;
    let spring = p[0].hypot(p[1]);
    let (t0, t1) = range(push_line.iter().map(|p| p.0));
    time_panel(
        &panels[1],
        &format!(
            "Run B, {:.1} N push along z: in-plane |p(x) - p(x_d)| max {:.3} mm, RMS {:.3} mm",
            report.stiffness.force_n, b.max_mm, b.rms_mm
        ),
        "mm",
        vec![
            ("|p(x) - p(x_d)| in x-y".into(), push_line, PUSH, 2),
            (
                format!("|mean F_xy| / K = {spring:.3} mm (the tool-frame deadband turns part of the push sideways)"),
                vec![(t0.max(0.0), spring), (t1, spring)],
                DESIRED,
                1,
            ),
        ],
    )
    .map_err(&err)?;
    root.present().map_err(|e| err(e.to_string()))
}

/// Apparent stiffness along the path vs time, with K and the ±3 % band.
fn stiffness_figure(path: &Path, push: &[Sample], report: &PathReport) -> anyhow::Result<()> {
    let err = error_of(path);
    let e = |e: DrawingAreaErrorKind<_>| err(e.to_string());
    let s = &report.stiffness;
    let k = s.k;
    let line: Vec<(f64, f64)> = push
        .iter()
        .map(|p| (p.t_s, apparent_stiffness(p)))
        .collect();
    let (t0, t1) = range(line.iter().map(|p| p.0));
    let band = (k * (1.0 - TOLERANCE), k * (1.0 + TOLERANCE));
    let (y0, y1) = range(
        line.iter()
            .map(|p| p.1)
            .chain([band.0 - 0.01 * k, band.1 + 0.01 * k]),
    );
    let root = BitMapBackend::new(path, (1300, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let caption = format!(
        "Apparent stiffness F_z/d_z along the path ({:.1} N push): mean {:.2} N/m ({:+.2} %), min {:.2}, max {:.2}",
        s.force_n,
        s.whole.mean,
        100.0 * s.whole.deviation[0],
        s.whole.min,
        s.whole.max
    );
    let t0 = t0.max(0.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("time from the plan's start (s, emulated)")
        .y_desc("N/m")
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    let band_color = RGBColor(44, 160, 44);
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(t0, band.0), (t1, band.1)],
            band_color.mix(0.15).filled(),
        )))
        .map_err(e)?
        .label(format!("K ± {:.0} %", 100.0 * TOLERANCE))
        .legend(move |(x, y)| {
            Rectangle::new([(x, y - 5), (x + 20, y + 5)], band_color.mix(0.3).filled())
        });
    chart
        .draw_series(corners().into_iter().map(|c| {
            Rectangle::new(
                [(c, y0), ((c + CORNER_WINDOW_S).min(t1), y1)],
                DESIRED.mix(0.12).filled(),
            )
        }))
        .map_err(e)?
        .label(format!("{CORNER_WINDOW_S} s after a corner"))
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], DESIRED.mix(0.3).filled()));
    let k_style = band_color.stroke_width(2);
    chart
        .draw_series(LineSeries::new([(t0, k), (t1, k)], k_style))
        .map_err(e)?
        .label(format!("K = {k} N/m (stiffness_translation)"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], k_style));
    let style = PUSH.stroke_width(1);
    chart
        .draw_series(LineSeries::new(line, style))
        .map_err(e)?
        .label("F_z / (z(x) - z(x_d)) per cycle")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}
