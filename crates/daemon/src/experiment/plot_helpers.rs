//! Shared pieces of the figures: the embedded font, box-plot statistics and drawing.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;

use super::ExperimentError;

/// DejaVu Sans (Bitstream Vera licence, see `assets/fonts/LICENSE_DEJAVU`), embedded so the
/// figures need no system fonts.
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Colour of ACLog in every figure.
pub(super) const ACLOG_COLOR: RGBColor = RGBColor(31, 119, 180);
/// Colour of ACIm in every figure.
pub(super) const ACIM_COLOR: RGBColor = RGBColor(214, 39, 40);

/// Registers the embedded font as "sans-serif" once.
pub(super) fn ensure_font() -> Result<(), ExperimentError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font("sans-serif", FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(ExperimentError::Output { path: "assets/fonts/DejaVuSans.ttf".to_string(), reason: "invalid font".to_string() })
    }
}

/// Maps a plotters error to [`ExperimentError::Output`] for `path`.
pub(super) fn plot_error<E: std::fmt::Display>(path: &str) -> impl Fn(E) -> ExperimentError + '_ {
    move |e| ExperimentError::Output { path: path.to_string(), reason: e.to_string() }
}

/// Tukey box-plot statistics (quartiles by R's default type 7, whiskers to the most extreme
/// value within 1.5 IQR of the box, the rest outliers).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct BoxStats {
    pub(super) q1: f64,
    pub(super) median: f64,
    pub(super) q3: f64,
    pub(super) whisker_low: f64,
    pub(super) whisker_high: f64,
    pub(super) outliers: Vec<f64>,
}

fn quantile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

impl BoxStats {
    /// Statistics of `values`; `None` if empty.
    pub(super) fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let (q1, median, q3) = (quantile(&sorted, 0.25), quantile(&sorted, 0.5), quantile(&sorted, 0.75));
        let iqr = q3 - q1;
        let (fence_low, fence_high) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
        let inside = sorted.iter().copied().filter(|v| *v >= fence_low && *v <= fence_high);
        let whisker_low = inside.clone().fold(f64::INFINITY, f64::min);
        let whisker_high = inside.fold(f64::NEG_INFINITY, f64::max);
        let outliers = sorted.iter().copied().filter(|v| *v < fence_low || *v > fence_high).collect();
        Some(Self { q1, median, q3, whisker_low, whisker_high, outliers })
    }
}

/// Draws one panel of a two-group box plot (ACLog at x = 1, ACIm at x = 2).
pub(super) fn draw_box_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    y_label: &str,
    aclog: &[f64],
    acim: &[f64],
    path: &str,
) -> Result<(), ExperimentError> {
    let err = plot_error(path);
    let all = aclog.iter().chain(acim).copied();
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let pad = if hi > lo { 0.08 * (hi - lo) } else { 0.5 * hi.abs().max(1e-12) };
    // Non-negative metrics keep a zero floor.
    let y_low = if lo >= 0.0 { (lo - pad).max(0.0) } else { lo - pad };
    let y_range = y_low..(hi + pad);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(75)
        .build_cartesian_2d(0.4_f64..2.6_f64, y_range)
        .map_err(&err)?;
    let x_names = |x: &f64| match x.round() as i64 {
        1 if (x - 1.0).abs() < 1e-9 => "ACLog".to_string(),
        2 if (x - 2.0).abs() < 1e-9 => "ACIm".to_string(),
        _ => String::new(),
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(5)
        .x_label_formatter(&x_names)
        .y_label_formatter(&|v| format!("{v:.3e}"))
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(&err)?;
    for (x, values, color) in [(1.0, aclog, ACLOG_COLOR), (2.0, acim, ACIM_COLOR)] {
        let Some(stats) = BoxStats::of(values) else { continue };
        let half = 0.22;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x - half, stats.q1), (x + half, stats.q3)],
                color.mix(0.25).filled(),
            )))
            .map_err(&err)?;
        let stroke = color.stroke_width(2);
        let lines = [
            vec![(x - half, stats.q1), (x + half, stats.q1), (x + half, stats.q3), (x - half, stats.q3), (x - half, stats.q1)],
            vec![(x - half, stats.median), (x + half, stats.median)],
            vec![(x, stats.q3), (x, stats.whisker_high)],
            vec![(x, stats.q1), (x, stats.whisker_low)],
            vec![(x - half / 2.0, stats.whisker_high), (x + half / 2.0, stats.whisker_high)],
            vec![(x - half / 2.0, stats.whisker_low), (x + half / 2.0, stats.whisker_low)],
        ];
        chart.draw_series(lines.into_iter().map(|l| PathElement::new(l, stroke))).map_err(&err)?;
        chart
            .draw_series(stats.outliers.iter().map(|&v| Circle::new((x, v), 3, color.stroke_width(1))))
            .map_err(&err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_stats_match_r() {
        // R: quantile(c(1:9, 30), type = 7) -> 3.25 5.5 7.75; Tukey fences at -3.5 and 14.5.
        let values: Vec<f64> = (1..=9).map(f64::from).chain([30.0]).collect();
        let s = BoxStats::of(&values).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (3.25, 5.5, 7.75));
        assert_eq!((s.whisker_low, s.whisker_high), (1.0, 9.0));
        assert_eq!(s.outliers, vec![30.0]);
        assert!(BoxStats::of(&[]).is_none());
    }
}
