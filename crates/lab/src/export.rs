//! `dq-lab replay LOG --csv FILE` (one row per cycle) and `--plot DIR` (PNG figures with
//! plotters): exports plugged into the daemon's replay as [`CycleExport`]s.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use dq::{DualQuaternion, Vector8};
use plotters::coord::Shift;
use plotters::prelude::*;
use telemetry::CycleRecord;

use crate::experiment::plot_helpers::{ensure_font, tick_label};
use dq_admittance::replay::{CycleExport, ExportFactory, ReplayError, ScanInfo};

/// Points kept per series in a figure (the records are decimated to about this many).
const PLOT_POINTS: u64 = 5000;
/// Bins of the latency histogram.
const HISTOGRAM_BINS: usize = 60;

/// A pose of the record, `None` when it was not set (all zeros outside command mode).
fn pose(v: &[f64; 8]) -> Option<DualQuaternion> {
    (v[..4].iter().map(|x| x * x).sum::<f64>() > 0.5)
        .then(|| DualQuaternion::from_vec8(&Vector8::from(*v)))
}

fn position(x: Option<&DualQuaternion>) -> [f64; 3] {
    x.map_or([f64::NAN; 3], |x| {
        let p = x.translation();
        [p.x, p.y, p.z]
    })
}

fn rotation_between(a: Option<&DualQuaternion>, b: Option<&DualQuaternion>) -> f64 {
    match (a, b) {
        (Some(a), Some(b)) => control::safety::displacement(a, b).1,
        _ => f64::NAN,
    }
}

/// The per-cycle CSV.
#[derive(Debug)]
struct CycleCsv {
    path: PathBuf,
    w: BufWriter<File>,
    t0: u64,
    line: String,
}

impl CycleCsv {
    /// Creates the file and writes the header; `t0` is the first receive stamp, ns.
    ///
    /// # Errors
    /// The file cannot be created.
    fn create(path: &Path, t0: u64) -> Result<Self, ReplayError> {
        let file = File::create(path).map_err(ReplayError::output(path))?;
        let mut w = BufWriter::new(file);
        let mut header = String::from("cycle,time_s,krc_time_s");
        for prefix in ["q", "q_cmd"] {
            for j in 1..=7 {
                let _ = write!(header, ",{prefix}{j}");
            }
        }
        header.push_str(",fx,fy,fz,tx,ty,tz");
        for pose in ["x", "x_r", "x_d"] {
            for axis in ["px", "py", "pz"] {
                let _ = write!(header, ",{pose}_{axis}");
            }
        }
        header.push_str(
            ",rotation_x_x_d_rad,rotation_x_r_x_d_rad,y_tilde_norm,energy_j,latency_us,fri_state,controller_state,status_flags,fault_flags,sensor_fresh",
        );
        writeln!(w, "{header}").map_err(ReplayError::output(path))?;
        Ok(Self {
            path: path.to_path_buf(),
            w,
            t0,
            line: String::new(),
        })
    }

    /// One row.
    ///
    /// # Errors
    /// Writing failed.
    fn row(&mut self, rec: &CycleRecord) -> Result<(), ReplayError> {
        let o = &rec.output;
        let (x, x_r, x_d) = (pose(&o.x), pose(&o.x_r), pose(&o.x_d));
        let l = &mut self.line;
        l.clear();
        let t = rec.stamp_ns.saturating_sub(self.t0) as f64 / 1e9;
        let _ = write!(l, "{},{t},{}", rec.cycle, rec.fri.timestamp);
        for v in rec
            .measured_joints()
            .iter()
            .chain(&o.joint_position_command)
        {
            let _ = write!(l, ",{v}");
        }
        for v in &rec.sensor.wrench {
            let _ = write!(l, ",{v}");
        }
        for p in [&x, &x_r, &x_d] {
            for v in position(p.as_ref()) {
                let _ = write!(l, ",{v}");
            }
        }
        let y_tilde = o.y_tilde.iter().map(|v| v * v).sum::<f64>().sqrt();
        let _ = writeln!(
            l,
            ",{},{},{y_tilde},{},{},{},{},{},{},{}",
            rotation_between(x.as_ref(), x_d.as_ref()),
            rotation_between(x_r.as_ref(), x_d.as_ref()),
            o.energy,
            f64::from(rec.timing.receive_to_send_ns) / 1000.0,
            rec.fri.state,
            o.state,
            o.status_flags,
            o.fault_flags,
            rec.sensor.fresh
        );
        self.w
            .write_all(l.as_bytes())
            .map_err(ReplayError::output(&self.path))
    }

    /// Flushes; returns the path.
    ///
    /// # Errors
    /// Flushing failed.
    fn close(mut self) -> Result<PathBuf, ReplayError> {
        self.w.flush().map_err(ReplayError::output(&self.path))?;
        Ok(self.path)
    }
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    t: f64,
    x: [f64; 3],
    x_r: [f64; 3],
    x_d: [f64; 3],
    wrench: [f64; 6],
    displacement: f64,
    rotation: f64,
    y_tilde: f64,
    energy: f64,
}

/// Decimated samples for the figures.
#[derive(Debug)]
struct PlotData {
    every: u64,
    seen: u64,
    t0: Option<f64>,
    samples: Vec<Sample>,
}

impl PlotData {
    /// For a log of `cycles` records; time is the KRC's (`intf.timestamp`) from the first.
    fn new(cycles: u64) -> Self {
        Self {
            every: cycles.div_ceil(PLOT_POINTS).max(1),
            seen: 0,
            t0: None,
            samples: Vec::new(),
        }
    }

    /// Keeps every n-th record.
    fn push(&mut self, rec: &CycleRecord) {
        self.seen += 1;
        if !(self.seen - 1).is_multiple_of(self.every) {
            return;
        }
        let o = &rec.output;
        let (x, x_r, x_d) = (pose(&o.x), pose(&o.x_r), pose(&o.x_d));
        let (px, pd) = (position(x.as_ref()), position(x_d.as_ref()));
        let displacement = (0..3).map(|i| (px[i] - pd[i]).powi(2)).sum::<f64>().sqrt();
        self.samples.push(Sample {
            t: f64::from(rec.fri.timestamp) - *self.t0.get_or_insert(f64::from(rec.fri.timestamp)),
            x: px,
            x_r: position(x_r.as_ref()),
            x_d: pd,
            wrench: rec.sensor.wrench,
            displacement,
            rotation: rotation_between(x.as_ref(), x_d.as_ref()),
            y_tilde: o.y_tilde.iter().map(|v| v * v).sum::<f64>().sqrt(),
            energy: o.energy,
        });
    }

    /// Draws the figures into `dir`; returns their paths.
    ///
    /// # Errors
    /// The folder or a file cannot be written.
    fn draw(&self, dir: &Path, latencies_ns: &[u32]) -> Result<Vec<PathBuf>, ReplayError> {
        std::fs::create_dir_all(dir).map_err(ReplayError::output(dir))?;
        ensure_font().map_err(|e| ReplayError::Output {
            path: dir.display().to_string(),
            reason: e.to_string(),
        })?;
        let s = &self.samples;
        let series = |f: &dyn Fn(&Sample) -> f64| -> Vec<(f64, f64)> {
            s.iter()
                .map(|p| (p.t, f(p)))
                .filter(|p| p.1.is_finite())
                .collect()
        };
        let colors = [RGBColor(31, 119, 180), RGBColor(214, 39, 40), BLACK];
        let mut paths = Vec::new();
        let poses: Vec<Panel> = ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(i, axis)| Panel {
                title: format!("position {axis}"),
                y: "m",
                lines: vec![
                    ("x_d (desired)".into(), series(&|p| p.x_d[i]), colors[2]),
                    ("x_r (reference)".into(), series(&|p| p.x_r[i]), colors[1]),
                    ("x (measured)".into(), series(&|p| p.x[i]), colors[0]),
                ],
            })
            .collect();
        let xyz = ["x", "y", "z"];
        let wrench = |offset: usize, title: &str, unit: &'static str| Panel {
            title: title.to_owned(),
            y: unit,
            lines: (0..3)
                .map(|i| {
                    (
                        xyz[i].to_owned(),
                        series(&|p| p.wrench[offset + i]),
                        colors[i],
                    )
                })
                .collect(),
        };
        let one = |title: &str, y: &'static str, f: &dyn Fn(&Sample) -> f64| Panel {
            title: title.to_owned(),
            y,
            lines: vec![(title.to_owned(), series(f), colors[0])],
        };
        let figures: [(&str, Vec<Panel>); 4] = [
            ("poses.png", poses),
            (
                "wrench.png",
                vec![
                    wrench(0, "force (base frame)", "N"),
                    wrench(3, "torque (base frame)", "Nm"),
                ],
            ),
            (
                "errors.png",
                vec![
                    one("|p - p_d|", "m", &|p| p.displacement),
                    one("rotation x vs x_d", "rad", &|p| p.rotation),
                    one("|y_tilde|", "", &|p| p.y_tilde),
                ],
            ),
            ("energy.png", vec![one("energy E", "J", &|p| p.energy)]),
        ];
        for (name, panels) in figures {
            let path = dir.join(name);
            line_figure(&path, &panels)?;
            paths.push(path);
        }
        let path = dir.join("latency.png");
        histogram(&path, latencies_ns)?;
        paths.push(path);
        Ok(paths)
    }
}

/// One series of a panel: legend label, points, colour.
type Line = (String, Vec<(f64, f64)>, RGBColor);

struct Panel {
    title: String,
    y: &'static str,
    lines: Vec<Line>,
}

fn out_err(path: &Path) -> impl Fn(String) -> ReplayError + '_ {
    move |reason| ReplayError::Output {
        path: path.display().to_string(),
        reason,
    }
}

fn bounds(points: impl Iterator<Item = (f64, f64)>) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
    let pad = if y1 > y0 {
        0.05 * (y1 - y0)
    } else {
        0.5 * y0.abs().max(1e-6)
    };
    ((x0, x1), (y0 - pad, y1 + pad))
}

fn draw_panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, p: &Panel) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let ((x0, x1), (y0, y1)) = bounds(p.lines.iter().flat_map(|l| l.1.iter().copied()));
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("KRC time from the first cycle (s)")
        .y_desc(p.y)
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(if v.abs() < 1e-12 { 0.0 } else { *v }))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    for (label, points, color) in &p.lines {
        let style = color.stroke_width(2);
        chart
            .draw_series(LineSeries::new(points.iter().copied(), style))
            .map_err(e)?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)
}

fn line_figure(path: &Path, panels: &[Panel]) -> Result<(), ReplayError> {
    let err = out_err(path);
    let height = 330 * u32::try_from(panels.len()).unwrap_or(1);
    let root = BitMapBackend::new(path, (1300, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
        draw_panel(area, panel).map_err(&err)?;
    }
    root.present().map_err(|e| err(e.to_string()))
}

fn histogram(path: &Path, latencies_ns: &[u32]) -> Result<(), ReplayError> {
    let err = out_err(path);
    let e = |e: DrawingAreaErrorKind<_>| err(e.to_string());
    let us: Vec<f64> = latencies_ns
        .iter()
        .map(|v| f64::from(*v) / 1000.0)
        .collect();
    let top = us.iter().copied().fold(0.0_f64, f64::max).max(1.0);
    let width = top / HISTOGRAM_BINS as f64;
    let mut counts = [0u64; HISTOGRAM_BINS];
    for v in &us {
        counts[((v / width) as usize).min(HISTOGRAM_BINS - 1)] += 1;
    }
    let peak = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("receive to send latency, {} cycles", us.len()),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..top, 0.0..1.05 * peak)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("latency (us)")
        .y_desc("cycles")
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    let fill = RGBColor(31, 119, 180).filled();
    chart
        .draw_series(counts.iter().enumerate().map(|(i, c)| {
            let x = i as f64 * width;
            Rectangle::new([(x, 0.0), (x + width, *c as f64)], fill)
        }))
        .map_err(e)?;
    root.present().map_err(e)
}

impl CycleExport for CycleCsv {
    fn cycle(&mut self, record: &CycleRecord) -> Result<(), ReplayError> {
        self.row(record)
    }

    fn finish(self: Box<Self>, _scan: &ScanInfo<'_>) -> Result<Vec<String>, ReplayError> {
        let path = self.close()?;
        Ok(vec![format!("csv: {}", path.display())])
    }
}

/// The figures of one replay, drawn into `dir` when the pass is done.
struct PlotExport {
    data: PlotData,
    dir: PathBuf,
}

impl CycleExport for PlotExport {
    fn cycle(&mut self, record: &CycleRecord) -> Result<(), ReplayError> {
        self.data.push(record);
        Ok(())
    }

    fn finish(self: Box<Self>, scan: &ScanInfo<'_>) -> Result<Vec<String>, ReplayError> {
        let paths = self.data.draw(&self.dir, scan.latencies_ns)?;
        Ok(paths
            .iter()
            .map(|p| format!("plot: {}", p.display()))
            .collect())
    }
}

/// The exports asked for (`None` when neither is), for
/// [`dq_admittance::replay::run_with_exports`].
#[must_use]
pub fn exports(csv: Option<PathBuf>, plot: Option<PathBuf>) -> Option<Box<ExportFactory<'static>>> {
    if csv.is_none() && plot.is_none() {
        return None;
    }
    Some(Box::new(move |scan: &ScanInfo<'_>| {
        let mut out: Vec<Box<dyn CycleExport>> = Vec::new();
        if let Some(path) = &csv {
            out.push(Box::new(CycleCsv::create(path, scan.first_stamp_ns)?));
        }
        if let Some(dir) = plot {
            out.push(Box::new(PlotExport {
                data: PlotData::new(scan.cycles),
                dir,
            }));
        }
        Ok(out)
    }))
}
