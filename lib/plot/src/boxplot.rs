//! Per-subject error distributions per method (thesis figs. 3.18–3.23): one panel per axis,
//! one box per subject and method, drawn like MATLAB `boxplot`: box from the 25th to the
//! 75th percentile (MATLAB `prctile`: midpoint rule, NumPy `method='hazen'`), median line,
//! whiskers to the most extreme values within 1.5 IQR of the box, values beyond drawn as
//! `+` (outliers).

use std::path::PathBuf;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Figure, legend, pe, range, render, tick};
use imutraj_core::error::{Error, Result};
use imutraj_score::errors::{Label, Method, TaskRow};

/// Percentile of sorted data by MATLAB's `prctile` rule: the i-th smallest of n values is
/// the (i − 0.5)/n quantile, linear in between, clamped to the extremes.
pub fn prctile(sorted: &[f64], pct: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let pos = pct / 100.0 * n as f64 - 0.5; // 0-based fractional index
    if pos <= 0.0 {
        return Some(sorted[0]);
    }
    if pos >= (n - 1) as f64 {
        return Some(sorted[n - 1]);
    }
    let i = pos.floor() as usize;
    let f = pos - i as f64;
    Some(sorted[i] + f * (sorted[i + 1] - sorted[i]))
}

/// Box statistics of one group.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxStats {
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub whisker_lo: f64,
    pub whisker_hi: f64,
    pub outliers: Vec<f64>,
}

/// MATLAB-style box statistics; `None` for no data.
pub fn box_stats(values: &[f64]) -> Option<BoxStats> {
    let mut s: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    s.sort_by(f64::total_cmp);
    let (q1, median, q3) = (prctile(&s, 25.0)?, prctile(&s, 50.0)?, prctile(&s, 75.0)?);
    let iqr = q3 - q1;
    let (lo_f, hi_f) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let inside: Vec<f64> = s.iter().copied().filter(|v| *v >= lo_f && *v <= hi_f).collect();
    let whisker_lo = inside.first().copied().unwrap_or(q1).min(q1);
    let whisker_hi = inside.last().copied().unwrap_or(q3).max(q3);
    let outliers = s.iter().copied().filter(|v| *v < lo_f || *v > hi_f).collect();
    Some(BoxStats { q1, median, q3, whisker_lo, whisker_hi, outliers })
}

/// Which per-task value the boxes show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum BoxMetric {
    MaeCm,
    MaePct,
    FinalCm,
}

impl BoxMetric {
    fn value(self, r: &TaskRow) -> Option<f64> {
        match self {
            BoxMetric::MaeCm => Some(r.mae_cm),
            BoxMetric::MaePct => r.mae_pct,
            BoxMetric::FinalCm => Some(r.final_cm.abs()),
        }
    }
    fn label(self, axis: &str) -> String {
        match self {
            BoxMetric::MaeCm => format!("mean abs. error {axis} (cm)"),
            BoxMetric::MaePct => format!("mean abs. error {axis} (% of ROM)"),
            BoxMetric::FinalCm => format!("final error |{axis}| (cm)"),
        }
    }
}

/// The figure: subjects along x, one panel per axis.
pub struct ErrorBoxes {
    pub title: String,
    pub subjects: Vec<Label>,
    pub methods: Vec<Method>,
    pub axes: Vec<String>,
    pub metric: BoxMetric,
    /// stats[axis][subject][method]
    pub stats: Vec<Vec<Vec<Option<BoxStats>>>>,
}

impl ErrorBoxes {
    pub fn from_rows(rows: &[TaskRow], methods: &[Method], metric: BoxMetric, title: String) -> Self {
        let mut subjects: Vec<Label> = Vec::new();
        for r in rows {
            if !subjects.contains(&r.subject) {
                subjects.push(r.subject.clone());
            }
        }
        subjects.sort_by_key(|l| l.sort_key());
        let axes: Vec<String> = ["x", "y", "z"].map(String::from).to_vec();
        let stats = axes
            .iter()
            .map(|a| {
                subjects
                    .iter()
                    .map(|s| {
                        methods
                            .iter()
                            .map(|m| {
                                let v: Vec<f64> = rows
                                    .iter()
                                    .filter(|r| r.axis == *a && r.subject == *s && r.method == m.field)
                                    .filter_map(|r| metric.value(r))
                                    .collect();
                                box_stats(&v)
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        ErrorBoxes { title, subjects, methods: methods.to_vec(), axes, metric, stats }
    }
}

impl Figure for ErrorBoxes {
    fn size(&self) -> (u32, u32) {
        (1100, 1000)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        let root = root.titled(&self.title, ("sans-serif", 26)).map_err(pe)?;
        let panels = root.split_evenly((self.axes.len(), 1));
        let ns = self.subjects.len();
        let nm = self.methods.len().max(1);
        let width = 0.8 / nm as f64;
        for (a, area) in panels.iter().enumerate() {
            let all = self.stats[a].iter().flatten().flatten();
            let yr =
                range(all.flat_map(|b| {
                    [b.whisker_lo, b.whisker_hi].into_iter().chain(b.outliers.iter().copied())
                }));
            // Head room for the legend in the first panel.
            let top = if a == 0 && nm > 1 { yr.end + 0.3 * (yr.end - yr.start) } else { yr.end };
            let yr = yr.start.min(0.0)..top;
            let subjects = self.subjects.clone();
            let fmt = move |x: &f64| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < subjects.len() {
                    subjects[i as usize].text()
                } else {
                    String::new()
                }
            };
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(45)
                .y_label_area_size(80)
                .build_cartesian_2d(-0.5..(ns as f64 - 0.5), yr)
                .map_err(pe)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(2 * ns + 2)
                .x_label_formatter(&fmt)
                .x_desc("subject")
                .y_desc(self.metric.label(&self.axes[a]))
                .y_label_formatter(&tick)
                .label_style(("sans-serif", 16))
                .axis_desc_style(("sans-serif", 18))
                .light_line_style(TRANSPARENT)
                .draw()
                .map_err(pe)?;
            for (j, m) in self.methods.iter().enumerate() {
                let color = super::method_colour(&m.field);
                let style = ShapeStyle::from(&color).stroke_width(2);
                let mut shapes: Vec<PathElement<(f64, f64)>> = Vec::new();
                let mut marks: Vec<(f64, f64)> = Vec::new();
                for (i, per_method) in self.stats[a].iter().enumerate() {
                    let Some(b) = &per_method[j] else { continue };
                    let c = i as f64 + (j as f64 - (nm as f64 - 1.0) / 2.0) * width;
                    let (l, r) = (c - 0.4 * width, c + 0.4 * width);
                    shapes.push(PathElement::new(
                        vec![(l, b.q1), (r, b.q1), (r, b.q3), (l, b.q3), (l, b.q1)],
                        style,
                    ));
                    shapes.push(PathElement::new(vec![(l, b.median), (r, b.median)], style.stroke_width(3)));
                    shapes.push(PathElement::new(vec![(c, b.q3), (c, b.whisker_hi)], style));
                    shapes.push(PathElement::new(vec![(c, b.q1), (c, b.whisker_lo)], style));
                    let (wl, wr) = (c - 0.2 * width, c + 0.2 * width);
                    shapes.push(PathElement::new(vec![(wl, b.whisker_hi), (wr, b.whisker_hi)], style));
                    shapes.push(PathElement::new(vec![(wl, b.whisker_lo), (wr, b.whisker_lo)], style));
                    marks.extend(b.outliers.iter().map(|v| (c, *v)));
                }
                let ann = chart.draw_series(shapes).map_err(pe)?;
                if a == 0 {
                    ann.label(m.label.clone())
                        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], style));
                }
                chart
                    .draw_series(marks.into_iter().map(|p| Cross::new(p, 4, style.stroke_width(1))))
                    .map_err(pe)?;
            }
            if a == 0 && nm > 1 {
                legend(&mut chart, SeriesLabelPosition::UpperRight, 16)?;
            }
        }
        Ok(())
    }
}

/// Options of `score plot errors`.
#[derive(Debug, Clone)]
pub struct ErrorsPlot {
    /// Methods to show (empty: every method in the rows).
    pub methods: Vec<Method>,
    pub metric: BoxMetric,
    pub out: PathBuf,
    /// Appended to the title (where the data come from).
    pub subtitle: Option<String>,
}

/// Read `score` task rows and draw the per-subject boxplots.
pub fn plot_errors(inputs: &[PathBuf], o: &ErrorsPlot) -> Result<()> {
    let stdin = [PathBuf::from("-")];
    let inputs: &[PathBuf] = if inputs.is_empty() { &stdin } else { inputs };
    let mut rows: Vec<TaskRow> = Vec::new();
    for path in inputs {
        let (name, r) = imutraj_core::cli::open_input(Some(path))?;
        let mut r = imutraj_core::stream::Reader::new(r, name.clone()).require_increasing_t(false);
        while let Some(rec) = r.next_record()? {
            if rec.raw("row") != Some("\"task\"") {
                continue;
            }
            let row: TaskRow = serde_json::from_str(&rec.to_json_line()).map_err(|e| {
                Error::data_at(name.clone(), rec.line_no, format!("not a `score` task row: {e}"))
            })?;
            rows.push(row);
        }
    }
    let mut methods = o.methods.clone();
    if methods.is_empty() {
        for r in &rows {
            if !methods.iter().any(|m| m.field == r.method) {
                methods.push(Method::parse(&r.method).map_err(Error::usage)?);
            }
        }
    }
    rows.retain(|r| methods.iter().any(|m| m.field == r.method));
    if rows.is_empty() {
        return Err(Error::data(
            "no `score` task rows for the chosen methods in the input (write them with `score` without --by)",
        ));
    }
    let names: Vec<&str> = methods.iter().map(|m| m.label.as_str()).collect();
    let what = match o.metric {
        BoxMetric::MaeCm | BoxMetric::MaePct => "Mean absolute error per task",
        BoxMetric::FinalCm => "Final-displacement error per task",
    };
    let title = super::task::with_subtitle(format!("{what}: {}", names.join(", ")), o.subtitle.as_deref());
    let fig = ErrorBoxes::from_rows(&rows, &methods, o.metric, title);
    render(&fig, &o.out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_follow_matlab_prctile() {
        // numpy.percentile(x, [25, 50, 75], method='hazen') = MATLAB prctile:
        //   [1, 2, 3, 4] → 1.5, 2.5, 3.5; [3.1, 0.2, 5.5, 2.2, 9.9, 4.0, 1.1] → 1.375, 3.1, 5.125
        let s = [1.0, 2.0, 3.0, 4.0];
        assert_eq!([25.0, 50.0, 75.0].map(|p| prctile(&s, p).unwrap()), [1.5, 2.5, 3.5]);
        let mut s = vec![3.1, 0.2, 5.5, 2.2, 9.9, 4.0, 1.1];
        s.sort_by(f64::total_cmp);
        let q = [25.0, 50.0, 75.0].map(|p| prctile(&s, p).unwrap());
        for (a, b) in q.iter().zip([1.375, 3.1, 5.125]) {
            assert!((a - b).abs() < 1e-12, "{q:?}");
        }
        assert_eq!(prctile(&s, 0.0), Some(0.2));
        assert_eq!(prctile(&s, 100.0), Some(9.9));
    }

    #[test]
    fn whiskers_stop_at_data_and_outliers_are_listed() {
        let b = box_stats(&[1.0, 2.0, 3.0, 4.0, 100.0]).unwrap();
        // numpy.percentile([1,2,3,4,100], [25,75], method='hazen') = [1.75, 28.0]
        assert!((b.q1 - 1.75).abs() < 1e-12 && (b.q3 - 28.0).abs() < 1e-12, "{b:?}");
        assert_eq!(b.whisker_lo, 1.0);
        // upper fence 28 + 1.5·26.25 = 67.4: 100 is an outlier; the largest value inside the
        // fence (4) lies inside the box, so the whisker has zero length at q3, as in MATLAB.
        assert_eq!((b.whisker_hi, b.outliers.clone()), (28.0, vec![100.0]));
        // [1..8, 100]: quartiles 2.75, 7.25 (numpy hazen), upper fence 14 → 100 is an outlier
        let b = box_stats(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 100.0]).unwrap();
        assert_eq!(b.outliers, vec![100.0]);
        assert_eq!(b.whisker_hi, 8.0);
        assert!(box_stats(&[]).is_none());
    }
}
