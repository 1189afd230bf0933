//! Chapter 2 figures: the slide template with its chosen points, the displacement norm of
//! every slide against mocap, and the error of that norm over time within the slides.

use std::path::PathBuf;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Figure, PALETTE, REF_COLOR, legend, pe, range, render, tick};
use imutraj_core::cli;
use imutraj_core::error::{Error, Result};

/// One slide: time from its start, ‖p − p(start)‖ of the reference and of the estimate (m).
#[derive(Debug, Clone, Default)]
pub struct SlideCurve {
    pub movement: i64,
    pub t: Vec<f64>,
    pub d_ref: Vec<Option<f64>>,
    pub d_est: Vec<Option<f64>>,
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Read the slides (runs of the same non-null `slide_field`, e.g. `movement`) of one input.
pub fn read_slides(
    path: &std::path::Path,
    slide_field: &str,
    reference: &str,
    estimate: &str,
) -> Result<Vec<SlideCurve>> {
    let mut r = cli::reader(Some(path))?;
    let name = cli::input_name(Some(path));
    let mut out: Vec<SlideCurve> = Vec::new();
    let mut origin: (Option<[f64; 3]>, Option<[f64; 3]>, f64) = (None, None, 0.0);
    let mut last: Option<i64> = None;
    while let Some(rec) = r.next_record()? {
        let at = |m: String| Error::data_at(name.clone(), rec.line_no, m);
        let mv: Option<i64> = rec.get(slide_field).map_err(at)?;
        let Some(mv) = mv else {
            last = None;
            continue;
        };
        let t = rec.f64("t").map_err(at)?;
        let rp = rec.vec3_opt(reference).map_err(at)?;
        let ep = rec.vec3_opt(estimate).map_err(at)?;
        if last != Some(mv) {
            out.push(SlideCurve { movement: mv, ..Default::default() });
            origin = (rp, ep, t);
            last = Some(mv);
        }
        let c = out.last_mut().ok_or_else(|| at("internal: no slide".into()))?;
        c.t.push(t - origin.2);
        c.d_ref.push(rp.zip(origin.0).map(|(p, o)| dist(p, o)));
        c.d_est.push(ep.zip(origin.1).map(|(p, o)| dist(p, o)));
    }
    Ok(out)
}

/// Panels (one per run) of curves of every slide.
pub struct SlidesFigure {
    pub title: String,
    pub panels: Vec<(String, Vec<SlideCurve>)>,
    /// false: both norms (cm); true: their difference (cm).
    pub error: bool,
    pub est_name: String,
}

impl Figure for SlidesFigure {
    fn size(&self) -> (u32, u32) {
        let n = self.panels.len().max(1) as u32;
        let cols = if n > 1 { 2 } else { 1 };
        let rows = n.div_ceil(cols);
        (600 * cols, 80 + 400 * rows)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        let root = root.titled(&self.title, ("sans-serif", 26)).map_err(pe)?;
        let n = self.panels.len().max(1);
        let cols = if n > 1 { 2 } else { 1 };
        let areas = root.split_evenly((n.div_ceil(cols), cols));
        for ((label, slides), area) in self.panels.iter().zip(areas.iter()) {
            let series: Vec<Vec<(f64, f64)>> = slides
                .iter()
                .flat_map(|s| {
                    let pair = |v: &Vec<Option<f64>>| -> Vec<(f64, f64)> {
                        s.t.iter().zip(v).filter_map(|(t, d)| d.map(|d| (*t, d * 100.0))).collect()
                    };
                    if self.error {
                        let e: Vec<(f64, f64)> =
                            s.t.iter()
                                .zip(s.d_est.iter().zip(&s.d_ref))
                                .filter_map(|(t, (e, r))| e.zip(*r).map(|(e, r)| (*t, (e - r) * 100.0)))
                                .collect();
                        vec![e]
                    } else {
                        vec![pair(&s.d_ref), pair(&s.d_est)]
                    }
                })
                .collect();
            let tr = range(series.iter().flatten().map(|p| p.0));
            let yr = range(series.iter().flatten().map(|p| p.1));
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{label} ({} slides)", slides.len()), ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d(tr, yr)
                .map_err(pe)?;
            chart
                .configure_mesh()
                .x_desc("time from slide start (s)")
                .y_desc(if self.error {
                    "‖IMU‖ − ‖mocap‖ displacement (cm)"
                } else {
                    "displacement norm (cm)"
                })
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 17))
                .light_line_style(TRANSPARENT)
                .draw()
                .map_err(pe)?;
            let ref_style = ShapeStyle::from(&REF_COLOR.mix(0.55)).stroke_width(2);
            let est_style = ShapeStyle::from(&PALETTE[1].mix(0.7)).stroke_width(1);
            let err_style = ShapeStyle::from(&PALETTE[0].mix(0.6)).stroke_width(1);
            let mut labelled = [false; 2];
            for (i, s) in series.into_iter().enumerate() {
                let (style, which, name) = if self.error {
                    (err_style, 0, format!("{} − mocap", self.est_name))
                } else if i % 2 == 0 {
                    (ref_style, 0, "mocap".to_owned())
                } else {
                    (est_style, 1, self.est_name.clone())
                };
                let a = chart.draw_series(LineSeries::new(s, style)).map_err(pe)?;
                if !labelled[which] {
                    a.label(name).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], style.stroke_width(3))
                    });
                    labelled[which] = true;
                }
            }
            legend(&mut chart, SeriesLabelPosition::LowerRight, 15)?;
        }
        Ok(())
    }
}

/// Options of `score plot slides` / `score plot slide-errors`.
#[derive(Debug, Clone)]
pub struct SlidesPlot {
    pub reference: String,
    pub estimate: String,
    /// Field that numbers the slides.
    pub slide_field: String,
    /// Panel names, one per input (default: the file names).
    pub names: Vec<String>,
    pub error: bool,
    pub out: PathBuf,
}

/// Displacement norms of all slides against mocap (or their difference), one panel per run.
pub fn plot_slides(inputs: &[PathBuf], o: &SlidesPlot) -> Result<()> {
    if inputs.is_empty() {
        return Err(Error::usage("give the slide streams as files, one per run"));
    }
    if !o.names.is_empty() && o.names.len() != inputs.len() {
        return Err(Error::usage(format!(
            "--name given {} times for {} inputs",
            o.names.len(),
            inputs.len()
        )));
    }
    let mut panels = Vec::new();
    for (i, p) in inputs.iter().enumerate() {
        let slides = read_slides(p, &o.slide_field, &o.reference, &o.estimate)?;
        if slides.is_empty() {
            return Err(Error::data_in(
                p.display().to_string(),
                format!("no sample carries a non-null `{}` label", o.slide_field),
            ));
        }
        let name = o.names.get(i).cloned().unwrap_or_else(|| p.display().to_string());
        panels.push((name, slides));
    }
    let title = if o.error {
        "Error of the slide displacement over time".to_owned()
    } else {
        "Displacement norm of every slide, IMU against mocap".to_owned()
    };
    render(&SlidesFigure { title, panels, error: o.error, est_name: o.estimate.clone() }, &o.out)
}

/// The slide template (e.g. the mean acceleration norm around the collisions) with the
/// start and end points placed on it.
pub struct TemplateFigure {
    pub t: Vec<f64>,
    pub v: Vec<f64>,
    pub points: Vec<(String, f64)>,
    pub y_label: String,
}

impl Figure for TemplateFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        let tr = range(self.t.iter().copied().chain(self.points.iter().map(|p| p.1)));
        let yr = range(self.v.iter().copied());
        let mut chart = ChartBuilder::on(root)
            .caption("Slide template and its chosen points", ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(tr, yr.clone())
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(self.y_label.clone())
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(pe)?;
        let line = ShapeStyle::from(&REF_COLOR).stroke_width(2);
        chart
            .draw_series(LineSeries::new(self.t.iter().copied().zip(self.v.iter().copied()), line))
            .map_err(pe)?
            .label("template")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], line));
        for (k, (name, tp)) in self.points.iter().enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            let st = ShapeStyle::from(&c).stroke_width(2);
            let y = interp(&self.t, &self.v, *tp).unwrap_or(yr.start);
            chart.draw_series([PathElement::new(vec![(*tp, yr.start), (*tp, yr.end)], st)]).map_err(pe)?;
            chart
                .draw_series([Circle::new((*tp, y), 6, st.filled())])
                .map_err(pe)?
                .label(format!("{name} ({tp:.3} s)"))
                .legend(move |(x, y)| Circle::new((x + 12, y), 5, st.filled()));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight, 16)?;
        Ok(())
    }
}

fn interp(t: &[f64], v: &[f64], x: f64) -> Option<f64> {
    let j = t.iter().position(|&ti| ti >= x)?;
    if j == 0 {
        return v.first().copied();
    }
    let u = (x - t[j - 1]) / (t[j] - t[j - 1]);
    Some(v[j - 1] + u * (v[j] - v[j - 1]))
}

/// Options of `score plot template`.
#[derive(Debug, Clone)]
pub struct TemplatePlot {
    pub field: String,
    /// `NAME=SECONDS` points.
    pub points: Vec<String>,
    pub y_label: String,
    pub out: PathBuf,
}

/// Draw a template stream (`t` and a numeric `field` per record) with its points.
pub fn plot_template(input: Option<&std::path::Path>, o: &TemplatePlot) -> Result<()> {
    let mut points = Vec::new();
    for p in &o.points {
        let (n, v) =
            p.split_once('=').ok_or_else(|| Error::usage(format!("--point `{p}`: expected NAME=SECONDS")))?;
        let v: f64 =
            v.trim().parse().map_err(|_| Error::usage(format!("--point `{p}`: `{v}` is not a number")))?;
        points.push((n.trim().to_owned(), v));
    }
    let mut r = cli::reader(input)?;
    let name = cli::input_name(input);
    let (mut t, mut v) = (Vec::new(), Vec::new());
    while let Some(rec) = r.next_record()? {
        t.push(rec.f64("t").map_err(|m| Error::data_at(name.clone(), rec.line_no, m))?);
        v.push(rec.f64(&o.field).map_err(|m| Error::data_at(name.clone(), rec.line_no, m))?);
    }
    if t.len() < 2 {
        return Err(Error::data_in(name, "a template needs at least 2 samples"));
    }
    render(&TemplateFigure { t, v, points, y_label: o.y_label.clone() }, &o.out)
}
