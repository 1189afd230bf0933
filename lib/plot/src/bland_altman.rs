//! Bland–Altman figure of the clinical outcomes (Bland & Altman 1986, Lancet 327:307): one
//! panel per outcome, x = mean of the method's and the mocap value, y = method − mocap, one
//! colour per method, its bias as a solid line and its 95 % limits of agreement
//! (bias ± 1.96 SD) as dashed lines. The numbers are those of
//! `imutraj_score::outcomes::agreement` (the same pairs as the table).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Figure, legend, pe, range, render};
use imutraj_core::error::{Error, Result};
use imutraj_score::outcomes::agreement::{bland_altman, methods, pairs};
use imutraj_score::outcomes::tool::{AgreementArgs, agreement_rows, write_agreement};
use imutraj_score::outcomes::{OutcomeRow, SCALARS};

/// Outcomes drawn when `--outcome` is not given.
pub const DEFAULT_OUTCOMES: [&str; 8] = [
    "movement_time_s",
    "peak_speed_m_s",
    "mean_speed_m_s",
    "time_to_peak_pct",
    "movement_units",
    "sparc",
    "ldlj",
    "path_length_m",
];

/// (mean of the two, method − mocap) of one pair.
pub type Point = (f64, f64);
/// Bias and the 95 % limits of agreement (low, high).
pub type Limits = (f64, f64, f64);

/// One panel: the outcome, its unit, and per method its points and limits.
pub struct Panel {
    pub outcome: String,
    pub unit: String,
    pub series: Vec<(Vec<Point>, Option<Limits>)>,
}

/// Tick labels with enough decimals for the axis span (two significant digits of the span).
fn ticks(span: f64) -> impl Fn(&f64) -> String {
    let dec = if span > 0.0 { (1.0 - span.log10().floor()).clamp(0.0, 6.0) as usize } else { 3 };
    move |v: &f64| {
        let s = format!("{v:.dec$}");
        if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
            "0".into()
        } else {
            s.replace('-', "−")
        }
    }
}

/// The figure.
pub struct BlandAltman {
    pub title: String,
    pub subtitle: Option<String>,
    pub methods: Vec<String>,
    pub panels: Vec<Panel>,
}

impl BlandAltman {
    pub fn from_rows(
        rows: &[OutcomeRow],
        phase: Option<i64>,
        outcomes: &[String],
        subtitle: Option<String>,
    ) -> Self {
        let ms = methods(rows);
        let panels = outcomes
            .iter()
            .map(|o| {
                let unit =
                    SCALARS.iter().find(|(n, _)| n == o).map(|(_, u)| (*u).to_owned()).unwrap_or_default();
                let series = ms
                    .iter()
                    .map(|m| {
                        let (p, _) = pairs(rows, m, phase, o);
                        let (bias, _, lo, hi) = bland_altman(&p);
                        let pts = p.iter().map(|(a, b)| ((a + b) / 2.0, b - a)).collect();
                        (pts, bias.zip(lo).zip(hi).map(|((b, l), h)| (b, l, h)))
                    })
                    .collect();
                Panel { outcome: o.clone(), unit, series }
            })
            .collect();
        let seg = match phase {
            None => "whole tasks".to_owned(),
            Some(k) => format!("phase {k}"),
        };
        BlandAltman {
            title: format!("Clinical outcomes, IMU − mocap ({seg})"),
            subtitle,
            methods: ms,
            panels,
        }
    }
}

impl Figure for BlandAltman {
    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(2).max(1) as u32;
        (1100, 120 + 330 * rows)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
        let root = root.titled(&self.title, ("sans-serif", 26)).map_err(pe)?;
        let root = match &self.subtitle {
            Some(s) => root.titled(s, ("sans-serif", 18)).map_err(pe)?,
            None => root,
        };
        let nrows = self.panels.len().div_ceil(2).max(1);
        let areas = root.split_evenly((nrows, 2));
        for (i, (p, area)) in self.panels.iter().zip(areas.iter()).enumerate() {
            let xs = p.series.iter().flat_map(|(pts, _)| pts.iter().map(|q| q.0));
            let ys = p
                .series
                .iter()
                .flat_map(|(pts, l)| pts.iter().map(|q| q.1).chain(l.iter().flat_map(|l| [l.0, l.1, l.2])))
                .chain([0.0]);
            let xr = range(xs);
            let yr = range(ys);
            let yr = if i == 0 { yr.start..yr.end + 0.35 * (yr.end - yr.start) } else { yr };
            let (xt, yt) = (ticks(xr.end - xr.start), ticks(yr.end - yr.start));
            let unit = if p.unit == "–" { String::new() } else { format!(" ({})", p.unit) };
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .caption(&p.outcome, ("sans-serif", 18))
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(xr.clone(), yr)
                .map_err(pe)?;
            chart
                .configure_mesh()
                .x_desc(format!("mean of method and mocap{unit}"))
                .y_desc(format!("method − mocap{unit}"))
                .x_label_formatter(&xt)
                .y_label_formatter(&yt)
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 15))
                .light_line_style(TRANSPARENT)
                .draw()
                .map_err(pe)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(xr.start, 0.0), (xr.end, 0.0)],
                    BLACK.mix(0.4),
                )))
                .map_err(pe)?;
            for (j, (pts, lim)) in p.series.iter().enumerate() {
                let color = super::method_colour(&self.methods[j]);
                let ann = chart
                    .draw_series(pts.iter().map(|q| Circle::new(*q, 3, color.mix(0.7).filled())))
                    .map_err(pe)?;
                if i == 0 {
                    ann.label(self.methods[j].clone())
                        .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
                }
                if let Some((b, lo, hi)) = lim {
                    let solid = ShapeStyle::from(&color).stroke_width(2);
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            vec![(xr.start, *b), (xr.end, *b)],
                            solid,
                        )))
                        .map_err(pe)?;
                    for v in [*lo, *hi] {
                        chart
                            .draw_series(DashedLineSeries::new(
                                vec![(xr.start, v), (xr.end, v)],
                                6,
                                4,
                                ShapeStyle::from(&color).stroke_width(1),
                            ))
                            .map_err(pe)?;
                    }
                }
            }
            if i == 0 {
                legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
            }
        }
        Ok(())
    }
}

/// `score agreement`: the table (or rows) on standard output and, with `--plot`, the figure.
pub fn agreement(a: &AgreementArgs) -> Result<()> {
    let (rows, ag) = agreement_rows(a)?;
    if let Some(path) = &a.plot {
        let outcomes: Vec<String> = if a.outcome.is_empty() {
            DEFAULT_OUTCOMES.iter().map(|s| (*s).to_owned()).collect()
        } else {
            a.outcome.clone()
        };
        if let Some(bad) = outcomes.iter().find(|o| !SCALARS.iter().any(|(n, _)| n == o)) {
            let known: Vec<&str> = SCALARS.iter().map(|(n, _)| *n).collect();
            return Err(Error::usage(format!(
                "--outcome `{bad}`: not an outcome (one of {})",
                known.join(", ")
            )));
        }
        render(&BlandAltman::from_rows(&rows, a.phase.phase(), &outcomes, a.subtitle.clone()), path)?;
    }
    write_agreement(a, &ag)
}

#[cfg(test)]
mod tests {
    use super::*;
    use imutraj_score::outcomes::Outcomes;

    #[test]
    fn the_figure_has_the_subtitle_the_panels_and_the_limits_of_the_table() {
        let mut rows = Vec::new();
        for (task, (r, z)) in [(0.50, 0.52), (0.60, 0.64), (0.55, 0.55)].into_iter().enumerate() {
            let mut o = Outcomes::NAN;
            o.peak_speed_m_s = r;
            rows.push(o.row("a", task as i64 + 1, None, "ref", "ref_task"));
            o.peak_speed_m_s = z;
            rows.push(o.row("a", task as i64 + 1, None, "ZUPT", "pos_zupt"));
        }
        let fig = BlandAltman::from_rows(
            &rows,
            None,
            &["peak_speed_m_s".to_owned()],
            Some("synthesised from real kinematics".into()),
        );
        // Differences 0.02, 0.04, 0: bias 0.02, SD 0.02.
        let (b, lo, hi) = fig.panels[0].series[0].1.unwrap();
        assert!(
            (b - 0.02).abs() < 1e-12
                && (hi - b - 1.96 * 0.02).abs() < 1e-12
                && (b - lo - 1.96 * 0.02).abs() < 1e-12
        );
        assert_eq!(fig.panels[0].series[0].0.len(), 3);
        let dir = std::env::temp_dir().join(format!("imutraj-ba-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("ba.svg");
        render(&fig, &p).unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        for want in ["synthesised from real kinematics", "peak_speed_m_s", "method − mocap (m/s)", "ZUPT"] {
            assert!(svg.contains(want), "{want} missing");
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}
