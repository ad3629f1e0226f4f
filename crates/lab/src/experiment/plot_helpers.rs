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
pub(crate) fn ensure_font() -> Result<(), ExperimentError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| register_font("sans-serif", FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(ExperimentError::Output {
            path: "assets/fonts/DejaVuSans.ttf".to_string(),
            reason: "invalid font".to_string(),
        })
    }
}

/// Maps a plotters error to [`ExperimentError::Output`] for `path`.
pub(super) fn plot_error<E: std::fmt::Display>(path: &str) -> impl Fn(E) -> ExperimentError + '_ {
    move |e| ExperimentError::Output {
        path: path.to_string(),
        reason: e.to_string(),
    }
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
        let (q1, median, q3) = (
            quantile(&sorted, 0.25),
            quantile(&sorted, 0.5),
            quantile(&sorted, 0.75),
        );
        let iqr = q3 - q1;
        let (fence_low, fence_high) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
        let inside = sorted
            .iter()
            .copied()
            .filter(|v| *v >= fence_low && *v <= fence_high);
        let whisker_low = inside.clone().fold(f64::INFINITY, f64::min);
        let whisker_high = inside.fold(f64::NEG_INFINITY, f64::max);
        let outliers = sorted
            .iter()
            .copied()
            .filter(|v| *v < fence_low || *v > fence_high)
            .collect();
        Some(Self {
            q1,
            median,
            q3,
            whisker_low,
            whisker_high,
            outliers,
        })
    }
}

/// A tick label without trailing zeros: plain decimals for moderate magnitudes, else
/// scientific notation.
pub(crate) fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".to_string();
    }
    let a = v.abs();
    if (1e-2..1e4).contains(&a) {
        let text = format!("{v:.3}");
        let text = text.trim_end_matches('0').trim_end_matches('.');
        if text == "-0" {
            "0".to_string()
        } else {
            text.to_string()
        }
    } else {
        format!("{v:.1e}")
    }
}

/// When the values span more than this ratio (all positive), the panel uses a log10 axis.
const LOG_AXIS_RATIO: f64 = 100.0;

/// Draws one panel of a two-group box plot (ACLog at x = 1, ACIm at x = 2). Box statistics
/// are computed on the values; with a log axis they are drawn at log10 of those statistics
/// (quantiles commute with the monotone map up to interpolation, which is what R's
/// `boxplot(log = "y")` shows as well).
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
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let log_axis = lo > 0.0 && hi / lo > LOG_AXIS_RATIO;
    let map = |v: f64| if log_axis { v.log10() } else { v };
    let (lo_m, hi_m) = (map(lo), map(hi));
    let pad = if hi_m > lo_m {
        0.08 * (hi_m - lo_m)
    } else {
        0.5 * hi_m.abs().max(1e-12)
    };
    // Non-negative metrics on a linear axis keep a zero floor.
    let y_low = if !log_axis && lo >= 0.0 {
        (lo_m - pad).max(0.0)
    } else {
        lo_m - pad
    };
    let y_range = y_low..(hi_m + pad);
    let caption = if log_axis {
        format!("{title} (log axis)")
    } else {
        title.to_string()
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .build_cartesian_2d(0.4_f64..2.6_f64, y_range)
        .map_err(&err)?;
    let x_names = |x: &f64| match x.round() as i64 {
        1 if (x - 1.0).abs() < 1e-9 => "ACLog".to_string(),
        2 if (x - 2.0).abs() < 1e-9 => "ACIm".to_string(),
        _ => String::new(),
    };
    let y_names = |v: &f64| {
        if log_axis {
            tick_label(10f64.powf(*v))
        } else {
            tick_label(*v)
        }
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(5)
        .x_label_formatter(&x_names)
        .y_label_formatter(&y_names)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(&err)?;
    for (x, values, color) in [(1.0, aclog, ACLOG_COLOR), (2.0, acim, ACIM_COLOR)] {
        let Some(stats) = BoxStats::of(values) else {
            continue;
        };
        let (q1, median, q3) = (map(stats.q1), map(stats.median), map(stats.q3));
        let (w_lo, w_hi) = (map(stats.whisker_low), map(stats.whisker_high));
        let half = 0.22;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x - half, q1), (x + half, q3)],
                color.mix(0.25).filled(),
            )))
            .map_err(&err)?;
        let stroke = color.stroke_width(2);
        let lines = [
            vec![
                (x - half, q1),
                (x + half, q1),
                (x + half, q3),
                (x - half, q3),
                (x - half, q1),
            ],
            vec![(x - half, median), (x + half, median)],
            vec![(x, q3), (x, w_hi)],
            vec![(x, q1), (x, w_lo)],
            vec![(x - half / 2.0, w_hi), (x + half / 2.0, w_hi)],
            vec![(x - half / 2.0, w_lo), (x + half / 2.0, w_lo)],
        ];
        chart
            .draw_series(lines.into_iter().map(|l| PathElement::new(l, stroke)))
            .map_err(&err)?;
        chart
            .draw_series(
                stats
                    .outliers
                    .iter()
                    .map(|&v| Circle::new((x, map(v)), 3, color.stroke_width(1))),
            )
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

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(0.5), "0.5");
        assert_eq!(tick_label(-0.0), "0");
        assert_eq!(tick_label(-0.0001), "-1.0e-4");
        assert_eq!(tick_label(20.0), "20");
        assert_eq!(tick_label(1.3e-3), "1.3e-3");
    }
}
