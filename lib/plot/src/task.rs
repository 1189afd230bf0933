//! One task's trajectories per axis (thesis fig. 3.17: reference vs DDI vs ZUPT vs the
//! optimised trajectory) and velocity profiles of mocap vs ZUPT (fig. 3.24).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Figure, REF_COLOR, legend, pe, range, render, tick};
use imutraj_core::cli;
use imutraj_core::error::{Error, Result};
use imutraj_score::errors::{Label, Method};

/// Which task to draw.
#[derive(Debug, Clone)]
pub struct TaskSelect {
    pub subject: Option<String>,
    pub trial: Option<String>,
    pub task: i64,
}

/// Samples of one task: time from its first sample, the reference and each series.
#[derive(Debug, Clone, Default)]
pub struct TaskSamples {
    pub t: Vec<f64>,
    /// `phase` of each sample (1–4 dynamic; 0 or none static).
    pub phase: Vec<Option<i64>>,
    pub reference: Vec<Option<[f64; 3]>>,
    pub series: Vec<Vec<Option<[f64; 3]>>>,
}

/// Time spans (from the task start, s) of each run of samples in one dynamic phase, with
/// the phase: what the figures shade (issue 21 item 3).
pub fn phase_spans(t: &[f64], phase: &[Option<i64>]) -> Vec<(f64, f64, i64)> {
    let mut out: Vec<(f64, f64, i64)> = Vec::new();
    for (i, (&ti, p)) in t.iter().zip(phase).enumerate() {
        if let Some(p @ 1..=4) = p {
            match out.last_mut() {
                Some(last) if last.2 == *p && i > 0 && phase[i - 1] == Some(*p) => last.1 = ti,
                _ => out.push((ti, ti, *p)),
            }
        }
    }
    out
}

/// Read the samples of the selected task (the first matching run of samples).
pub fn read_task(
    inputs: &[PathBuf],
    sel: &TaskSelect,
    reference: &str,
    fields: &[String],
) -> Result<TaskSamples> {
    let stdin = [PathBuf::from("-")];
    let inputs: &[PathBuf] = if inputs.is_empty() { &stdin } else { inputs };
    let mut out = TaskSamples { series: vec![Vec::new(); fields.len()], ..Default::default() };
    for path in inputs {
        let mut r = cli::reader(Some(path))?;
        let name = cli::input_name(Some(path));
        let mut t0 = None;
        while let Some(rec) = r.next_record()? {
            let at = |m: String| Error::data_at(name.clone(), rec.line_no, m);
            let task: Option<i64> = rec.get("task").map_err(at)?;
            let subj = Label::from_raw(rec.raw("subject"), "subject").map_err(at)?;
            let trial = Label::from_raw(rec.raw("trial"), "trial").map_err(at)?;
            let hit = task == Some(sel.task)
                && sel.subject.as_ref().is_none_or(|s| *s == subj.text())
                && sel.trial.as_ref().is_none_or(|s| *s == trial.text());
            if !hit {
                if t0.is_some() {
                    break;
                }
                continue;
            }
            let t = rec.f64("t").map_err(at)?;
            let t0 = *t0.get_or_insert(t);
            out.t.push(t - t0);
            out.phase.push(rec.get("phase").map_err(at)?);
            out.reference.push(rec.vec3_opt(reference).map_err(at)?);
            for (f, s) in fields.iter().zip(out.series.iter_mut()) {
                s.push(rec.vec3_opt(f).map_err(at)?);
            }
        }
        if !out.t.is_empty() {
            return Ok(out);
        }
    }
    Err(Error::data(format!(
        "no samples of task {}{}{} in the input",
        sel.task,
        sel.subject.as_ref().map(|s| format!(", subject {s}")).unwrap_or_default(),
        sel.trial.as_ref().map(|s| format!(", trial {s}")).unwrap_or_default()
    )))
}

/// Velocity by central differences of positions (one-sided at the ends and next to gaps):
/// v(i) = (p(i+1) − p(i−1)) / (t(i+1) − t(i−1)). `None` where no neighbour exists.
pub fn differentiate(t: &[f64], p: &[Option<[f64; 3]>]) -> Vec<Option<[f64; 3]>> {
    (0..p.len())
        .map(|i| {
            p[i]?;
            let prev = if i > 0 { p[i - 1].map(|v| (i - 1, v)) } else { None };
            let next = p.get(i + 1).copied().flatten().map(|v| (i + 1, v));
            let cur = p[i].map(|v| (i, v));
            let (a, b) = match (prev, next) {
                (Some(a), Some(b)) => (a, b),
                (None, Some(b)) => (cur?, b),
                (Some(a), None) => (a, cur?),
                (None, None) => return None,
            };
            let dt = t[b.0] - t[a.0];
            (dt > 0.0).then(|| [0, 1, 2].map(|k| (b.1[k] - a.1[k]) / dt))
        })
        .collect()
}

/// One curve: legend name, samples (null where missing), whether it is the reference.
pub type Curve = (String, Vec<Option<[f64; 3]>>, bool);

/// Panels of per-axis curves against time.
pub struct AxesFigure {
    pub title: String,
    /// Unit label, e.g. `cm` or `m/s`.
    pub unit: String,
    pub quantity: String,
    /// Scale applied to the data (100 for m → cm).
    pub scale: f64,
    pub t: Vec<f64>,
    /// Dynamic phases to shade: (start s, end s, phase 1–4), from [`phase_spans`].
    pub phases: Vec<(f64, f64, i64)>,
    pub curves: Vec<Curve>,
    /// Add a fourth panel with the Euclidean norm.
    pub with_norm: bool,
}

impl AxesFigure {
    fn value(&self, v: &[f64; 3], k: usize) -> f64 {
        if k < 3 { v[k] * self.scale } else { (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() * self.scale }
    }
}

impl Figure for AxesFigure {
    fn size(&self) -> (u32, u32) {
        (1000, if self.with_norm { 1150 } else { 900 })
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        let root = root.titled(&self.title, ("sans-serif", 26)).map_err(pe)?;
        let n = if self.with_norm { 4 } else { 3 };
        let panels = root.split_evenly((n, 1));
        let names = ["x", "y", "z", "‖·‖"];
        let tr = range(self.t.iter().copied());
        for (k, area) in panels.iter().enumerate() {
            let vals =
                self.curves.iter().flat_map(|(_, s, _)| s.iter().flatten().map(move |v| self.value(v, k)));
            let yr = range(vals);
            // Head room for the legend in the first panel.
            let yr = if k == 0 { yr.start..yr.end + 0.35 * (yr.end - yr.start) } else { yr };
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(45)
                .y_label_area_size(80)
                .build_cartesian_2d(tr.clone(), yr)
                .map_err(pe)?;
            chart
                .configure_mesh()
                .x_desc("time from task start (s)")
                .x_label_formatter(&tick)
                .y_desc(format!("{} {} ({})", self.quantity, names[k], self.unit))
                .y_label_formatter(&tick)
                .label_style(("sans-serif", 16))
                .axis_desc_style(("sans-serif", 18))
                .light_line_style(TRANSPARENT)
                .draw()
                .map_err(pe)?;
            // Phases 1–4 shaded, light to dark, under the curves (labelled in the top panel).
            let (y0, y1) = (chart.y_range().start, chart.y_range().end);
            for &(a, b, p) in &self.phases {
                let shade = RGBColor(120, 120, 120).mix(0.06 + 0.04 * p as f64).filled();
                chart.draw_series(std::iter::once(Rectangle::new([(a, y0), (b, y1)], shade))).map_err(pe)?;
                if k == 0 {
                    let label =
                        Text::new(format!("P{p}"), ((a + b) / 2.0, y1), ("sans-serif", 14).into_font());
                    chart.draw_series(std::iter::once(label)).map_err(pe)?;
                }
            }
            for (name, s, is_ref) in &self.curves {
                let color = if *is_ref { REF_COLOR } else { super::method_colour(name) };
                let style = ShapeStyle::from(&color).stroke_width(if *is_ref { 3 } else { 2 });
                // One line per run of samples without nulls.
                let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                for (t, v) in self.t.iter().zip(s) {
                    match v {
                        Some(v) => runs.last_mut().map(|r| r.push((*t, self.value(v, k)))).unwrap_or(()),
                        None => runs.push(Vec::new()),
                    }
                }
                let mut first = true;
                for run in runs.into_iter().filter(|r| !r.is_empty()) {
                    let a = chart.draw_series(LineSeries::new(run, style)).map_err(pe)?;
                    if first && k == 0 {
                        a.label(name.clone())
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
                    }
                    first = false;
                }
            }
            if k == 0 {
                legend(&mut chart, SeriesLabelPosition::UpperLeft, 16)?;
            }
        }
        Ok(())
    }
}

/// Options of `score plot task`.
#[derive(Debug, Clone)]
pub struct TaskPlot {
    pub reference: String,
    pub methods: Vec<Method>,
    pub select: TaskSelect,
    pub out: PathBuf,
    /// Appended to the title (where the data come from).
    pub subtitle: Option<String>,
}

/// `title` with the data's provenance appended: `… — simulated`.
pub(crate) fn with_subtitle(title: String, subtitle: Option<&str>) -> String {
    match subtitle {
        Some(s) if !s.is_empty() => format!("{title} — {s}"),
        _ => title,
    }
}

fn title(sel: &TaskSelect, what: &str) -> String {
    let mut s = format!("{what}, task {}", sel.task);
    if let Some(x) = &sel.subject {
        s = format!("{s}, subject {x}");
    }
    if let Some(x) = &sel.trial {
        s = format!("{s}, trial {x}");
    }
    s
}

/// Thesis fig. 3.17: reference and estimated positions of one task, per axis, in cm.
pub fn plot_task(inputs: &[PathBuf], o: &TaskPlot) -> Result<()> {
    let fields: Vec<String> = o.methods.iter().map(|m| m.field.clone()).collect();
    let s = read_task(inputs, &o.select, &o.reference, &fields)?;
    let mut curves = vec![("mocap reference".to_string(), s.reference, true)];
    for (m, v) in o.methods.iter().zip(s.series) {
        curves.push((m.label.clone(), v, false));
    }
    let fig = AxesFigure {
        title: with_subtitle(title(&o.select, "Position in the task frame"), o.subtitle.as_deref()),
        unit: "cm".into(),
        quantity: "position".into(),
        scale: 100.0,
        phases: phase_spans(&s.t, &s.phase),
        t: s.t,
        curves,
        with_norm: false,
    };
    render(&fig, &o.out)
}

/// Options of `score plot velocity`.
#[derive(Debug, Clone)]
pub struct VelocityPlot {
    /// Reference position field, differentiated (central differences) unless `ref_vel`.
    pub reference: String,
    pub ref_vel: Option<String>,
    pub methods: Vec<Method>,
    pub select: TaskSelect,
    pub out: PathBuf,
    /// Appended to the title (where the data come from).
    pub subtitle: Option<String>,
}

/// Thesis fig. 3.24: velocity profiles of the mocap reference against the estimates.
pub fn plot_velocity(inputs: &[PathBuf], o: &VelocityPlot) -> Result<()> {
    let fields: Vec<String> = o.methods.iter().map(|m| m.field.clone()).collect();
    let ref_field = o.ref_vel.clone().unwrap_or_else(|| o.reference.clone());
    let s = read_task(inputs, &o.select, &ref_field, &fields)?;
    let (rv, rname) = match &o.ref_vel {
        Some(_) => (s.reference, "mocap reference".to_string()),
        None => (differentiate(&s.t, &s.reference), "mocap reference".to_string()),
    };
    let mut curves = vec![(rname, rv, true)];
    for (m, v) in o.methods.iter().zip(s.series) {
        curves.push((m.label.clone(), v, false));
    }
    let fig = AxesFigure {
        title: with_subtitle(title(&o.select, "Velocity in the task frame"), o.subtitle.as_deref()),
        unit: "m/s".into(),
        quantity: "velocity".into(),
        scale: 1.0,
        phases: phase_spans(&s.t, &s.phase),
        t: s.t,
        curves,
        with_norm: true,
    };
    render(&fig, &o.out)
}

/// Check that an output path names a figure format we write.
pub fn check_out(p: &Path) -> Result<()> {
    match p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("svg" | "png") => Ok(()),
        _ => Err(Error::usage(format!("{}: output must end in .svg or .png", p.display()))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn central_differences_are_exact_on_a_parabola_and_skip_gaps() {
        // p = t² → v = 2t exactly for central differences on a uniform grid.
        let t: Vec<f64> = (0..6).map(|i| i as f64 * 0.1).collect();
        let mut p: Vec<Option<[f64; 3]>> = t.iter().map(|&t| Some([t * t, 0.0, -t])).collect();
        let v = differentiate(&t, &p);
        assert!((v[2].unwrap()[0] - 0.4).abs() < 1e-12);
        assert!((v[0].unwrap()[0] - 0.1).abs() < 1e-12); // one-sided at the start
        assert!((v[3].unwrap()[2] + 1.0).abs() < 1e-12);
        p[3] = None;
        let v = differentiate(&t, &p);
        assert!(v[3].is_none());
        assert!((v[2].unwrap()[0] - (0.04 - 0.01) / 0.1).abs() < 1e-12); // backward next to the gap
    }
}
