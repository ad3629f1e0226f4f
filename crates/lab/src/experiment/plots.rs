//! PNG figures like the paper's: Fig. 2 (unwinding), Fig. 5 (error discrepancy), Fig. 6
//! (outer-loop effort, plus the same for the inner loop) and Fig. 7 (special cases).

use std::path::Path;

use dq::{DualQuaternion, Vector3};
use plotters::prelude::*;

use super::ExperimentError;
use super::plot_helpers::{
    ACIM_COLOR, ACLOG_COLOR, draw_box_panel, ensure_font, plot_error, tick_label,
};
use super::report::ExperimentReport;
use super::runs::ErrorSeries;
use super::special_cases::CaseTraces;
use super::statistical::MetricComparison;
use super::unwinding::UnwindingPaths;

/// One box-plot panel: caption, y-axis label and the metric.
type BoxPanel<'a> = (&'a str, &'a str, &'a MetricComparison);

/// Writes every figure into `dir` (created if missing) and returns the file names.
///
/// # Errors
/// [`ExperimentError::Output`] if the folder or a file cannot be written.
pub fn write_all(
    dir: &Path,
    report: &ExperimentReport,
    special: &[CaseTraces],
    unwinding: &[UnwindingPaths],
) -> Result<Vec<String>, ExperimentError> {
    ensure_font()?;
    std::fs::create_dir_all(dir).map_err(|e| ExperimentError::Output {
        path: dir.display().to_string(),
        reason: e.to_string(),
    })?;
    let m = &report.statistical.metrics;
    let mut files = Vec::new();
    let boxes: [(&str, &str, [BoxPanel<'_>; 3]); 3] = [
        (
            "fig5_error_discrepancy.png",
            "Fig. 5: error dynamics discrepancy",
            [
                (
                    "(a) sqrt(∫ ẽ² dt)",
                    "sqrt(∫ ẽ² dt)",
                    &m.discrepancy_integral,
                ),
                ("(b) max ẽ", "max ẽ", &m.discrepancy_max),
                ("(c) mean ẽ", "mean ẽ", &m.discrepancy_mean),
            ],
        ),
        (
            "fig6_outer_effort.png",
            "Fig. 6: outer-loop control signal ẍ_r",
            [
                (
                    "(a) sqrt(∫ ‖ẍ_r‖² dt)",
                    "sqrt(∫ ‖ẍ_r‖² dt)",
                    &m.outer_effort_integral,
                ),
                ("(b) max ‖ẍ_r‖", "max ‖ẍ_r‖", &m.outer_effort_max),
                ("(c) mean ‖ẍ_r‖", "mean ‖ẍ_r‖", &m.outer_effort_mean),
            ],
        ),
        (
            "fig6_inner_effort.png",
            "Inner-loop control signal u (section IV-D.5)",
            [
                (
                    "(a) sqrt(∫ ‖u‖² dt)",
                    "sqrt(∫ ‖u‖² dt)",
                    &m.inner_effort_integral,
                ),
                ("(b) max ‖u‖", "max ‖u‖", &m.inner_effort_max),
                ("(c) mean ‖u‖", "mean ‖u‖", &m.inner_effort_mean),
            ],
        ),
    ];
    for (file, title, panels) in boxes {
        let path = dir.join(file);
        box_figure(&path, title, report.statistical.samples, &panels)?;
        files.push(file.to_string());
    }
    let file = "fig7_special_cases.png";
    special_cases_figure(&dir.join(file), special)?;
    files.push(file.to_string());
    let file = "fig2_unwinding.png";
    unwinding_figure(&dir.join(file), unwinding)?;
    files.push(file.to_string());
    Ok(files)
}

fn box_figure(
    path: &Path,
    title: &str,
    samples: usize,
    panels: &[BoxPanel<'_>; 3],
) -> Result<(), ExperimentError> {
    let name = path.display().to_string();
    let err = plot_error(&name);
    let root = BitMapBackend::new(path, (1500, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let root = root
        .titled(
            &format!("{title} ({samples} desired poses, Wilcoxon rank-sum p-values)"),
            ("sans-serif", 22),
        )
        .map_err(&err)?;
    for (area, (caption, y_label, metric)) in root.split_evenly((1, 3)).iter().zip(panels) {
        let caption = format!("{caption}   p = {:.3e}", metric.p_value);
        draw_box_panel(area, &caption, y_label, &metric.aclog, &metric.acim, &name)?;
    }
    root.present().map_err(&err)
}

fn special_cases_figure(path: &Path, traces: &[CaseTraces]) -> Result<(), ExperimentError> {
    let name = path.display().to_string();
    let err = plot_error(&name);
    let root = BitMapBackend::new(path, (1400, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let root = root
        .titled(
            "Fig. 7: error norm ‖e(t)‖ in free motion, special cases (closed loop)",
            ("sans-serif", 22),
        )
        .map_err(&err)?;
    let letters = ["(a)", "(b)", "(c)", "(d)"];
    for ((area, trace), letter) in root.split_evenly((2, 2)).iter().zip(traces).zip(letters) {
        let series: [(&str, &ErrorSeries, ShapeStyle); 2] = [
            ("ACLog", &trace.aclog, ACLOG_COLOR.stroke_width(2)),
            ("ACIm", &trace.acim, ACIM_COLOR.stroke_width(2)),
        ];
        let t_max = trace.aclog.t.last().copied().unwrap_or(1.0).max(1e-3);
        let y_max = series
            .iter()
            .flat_map(|(_, s, _)| s.error_norm.iter().chain(&s.desired_norm))
            .fold(0.0_f64, |a, &b| a.max(b));
        let y_max = if y_max > 1e-9 { 1.08 * y_max } else { 1.0 };
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{letter} case {}", trace.case), ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_max, 0.0..y_max)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("‖e‖")
            .x_label_formatter(&|v| linear_tick(*v))
            .y_label_formatter(&|v| linear_tick(*v))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(&err)?;
        for (label, s, style) in series {
            let points: Vec<(f64, f64)> =
                s.t.iter()
                    .copied()
                    .zip(s.error_norm.iter().copied())
                    .collect();
            chart
                .draw_series(LineSeries::new(points, style))
                .map_err(&err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        let desired: Vec<(f64, f64)> = trace
            .aclog
            .t
            .iter()
            .copied()
            .zip(trace.aclog.desired_norm.iter().copied())
            .collect();
        let dashed = BLACK.stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new(desired, 6, 4, dashed))
            .map_err(&err)?
            .label("desired ‖e_d‖")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], dashed));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(&err)?;
    }
    root.present().map_err(&err)
}

/// Tick label on a linear axis in metres, seconds or radians: round-off around zero
/// (e.g. 1e-17 from the tick grid) reads as 0.
fn linear_tick(v: f64) -> String {
    tick_label(if v.abs() < 1e-9 { 0.0 } else { v })
}

/// Length (m) of the drawn body axes in Fig. 2.
const AXIS_LENGTH: f64 = 0.1;
/// Number of body frames drawn along each path in Fig. 2.
const FRAMES_DRAWN: usize = 14;

fn rotate(pose: &DualQuaternion, v: &Vector3) -> Vector3 {
    pose.rotation().rotation_matrix() * v
}

fn unwinding_figure(path: &Path, cases: &[UnwindingPaths]) -> Result<(), ExperimentError> {
    let name = path.display().to_string();
    let err = plot_error(&name);
    let root = BitMapBackend::new(path, (1200, 1200)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let root = root
        .titled(
            "Fig. 2: free-flying body (top view, x red / y green, older frames lighter)",
            ("sans-serif", 22),
        )
        .map_err(&err)?;
    let mut panels = Vec::new();
    for case in cases {
        panels.push((
            format!("{} case, without eq. 17", case.case),
            &case.without_switching,
        ));
        panels.push((
            format!("{} case, with eq. 17", case.case),
            &case.with_switching,
        ));
    }
    let letters = ["(a)", "(b)", "(c)", "(d)"];
    for ((area, (title, poses)), letter) in
        root.split_evenly((2, 2)).iter().zip(&panels).zip(letters)
    {
        let mut travel = super::metrics::PathTravel::new();
        poses.iter().for_each(|p| travel.push(p));
        // Square window around everything drawn.
        let points: Vec<Vector3> = poses
            .iter()
            .flat_map(|p| {
                [
                    p.translation(),
                    p.translation() + rotate(p, &(Vector3::x() * AXIS_LENGTH)),
                ]
            })
            .collect();
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for p in &points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let half = 0.5 * (hi - lo).x.max((hi - lo).y).max(2.0 * AXIS_LENGTH) + 0.05;
        let centre = 0.5 * (lo + hi);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{letter} {title}: turned {:.3} rad", travel.rotation_rad()),
                ("sans-serif", 17),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(
                (centre.x - half)..(centre.x + half),
                (centre.y - half)..(centre.y + half),
            )
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .x_label_formatter(&|v| linear_tick(*v))
            .y_label_formatter(&|v| linear_tick(*v))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(&err)?;
        let origin_path: Vec<(f64, f64)> = poses
            .iter()
            .map(|p| (p.translation().x, p.translation().y))
            .collect();
        chart
            .draw_series(LineSeries::new(origin_path, BLACK.stroke_width(2)))
            .map_err(&err)?;
        let tip_path: Vec<(f64, f64)> = poses
            .iter()
            .map(|p| {
                let tip = p.translation() + rotate(p, &(Vector3::x() * AXIS_LENGTH));
                (tip.x, tip.y)
            })
            .collect();
        chart
            .draw_series(LineSeries::new(tip_path, RED.mix(0.5).stroke_width(1)))
            .map_err(&err)?;
        let last = poses.len().saturating_sub(1);
        let picks = (0..=FRAMES_DRAWN).map(|i| frame_index(i, last));
        for (i, index) in picks.enumerate() {
            let pose = &poses[index];
            let shade = 0.25 + 0.75 * i as f64 / FRAMES_DRAWN as f64;
            let o = pose.translation();
            for (axis, color) in [(Vector3::x(), RED), (Vector3::y(), GREEN)] {
                let end = o + rotate(pose, &(axis * AXIS_LENGTH));
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(o.x, o.y), (end.x, end.y)],
                        color.mix(shade).stroke_width(2),
                    )))
                    .map_err(&err)?;
            }
        }
    }
    root.present().map_err(&err)
}

/// Index of the i-th of `FRAMES_DRAWN + 1` frames spread over `0..=last`, denser at the start
/// (where the motion is fast: the decay is exponential).
fn frame_index(i: usize, last: usize) -> usize {
    let s = i as f64 / FRAMES_DRAWN as f64;
    ((s * s) * last as f64).round() as usize
}
