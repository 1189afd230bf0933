//! The report's figures, drawn with plotters into SVG strings (inlined in the page, text in
//! the embedded DejaVu Sans of lib/plot). Long series are decimated first so a report stays
//! small: a figure never needs more points than it has pixels.

use plotters::coord::Shift;
use plotters::prelude::*;

use imutraj_plot::{REF_COLOR, register_fonts};
use serde_json::Value;

use crate::load::{TaskData, label};

/// Points kept per curve of a task figure (the figure is ~900 px wide).
pub const TASK_POINTS: usize = 300;
/// Buckets of the whole-recording Ω figure (each keeps its min and max).
pub const OMEGA_BUCKETS: usize = 700;

/// The method's colour in every figure of the project (lib/plot's `method_colour`).
pub fn colour(field: &str) -> RGBColor {
    imutraj_plot::method_colour(field)
}

/// CSS `#rrggbb` of a colour.
pub fn css(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// Shading of dynamic phases 1..4.
const PHASE_FILL: [RGBColor; 4] =
    [RGBColor(86, 180, 233), RGBColor(0, 158, 115), RGBColor(230, 159, 0), RGBColor(204, 121, 167)];

fn phase_fill(p: i64) -> RGBColor {
    PHASE_FILL[((p - 1).rem_euclid(4)) as usize]
}

/// Indices of at most `max` evenly spaced samples of `n` (first and last always kept).
pub fn stride(n: usize, max: usize) -> Vec<usize> {
    if n <= max || max < 2 {
        return (0..n).collect();
    }
    let step = (n - 1) as f64 / (max - 1) as f64;
    let mut v: Vec<usize> = (0..max).map(|i| ((i as f64 * step).round() as usize).min(n - 1)).collect();
    v.dedup();
    v
}

/// Min-max decimation: per bucket of samples, its smallest and largest value in time order,
/// so peaks (and the threshold crossings they make) survive.
pub fn minmax(t: &[f64], v: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(v.len());
    if n <= 2 * buckets.max(1) {
        return (0..n).map(|i| (t[i], v[i])).collect();
    }
    let mut out = Vec::with_capacity(2 * buckets);
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, ((b + 1) * n / buckets).max(b * n / buckets + 1));
        let (mut imin, mut imax) = (lo, lo);
        for i in lo..hi.min(n) {
            if v[i] < v[imin] {
                imin = i;
            }
            if v[i] > v[imax] {
                imax = i;
            }
        }
        let (a, b) = if imin <= imax { (imin, imax) } else { (imax, imin) };
        out.push((t[a], v[a]));
        if b != a {
            out.push((t[b], v[b]));
        }
    }
    out
}

fn pe<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn tick(v: &f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" || s.is_empty() { "0".into() } else { s.replace('-', "−") }
}

fn svg(
    w: u32,
    h: u32,
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
) -> Result<String, String> {
    register_fonts();
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(pe)?;
        draw(&root)?;
        root.present().map_err(pe)?;
    }
    Ok(s)
}

/// Segmentation over the whole recording: Ω with the threshold, every task and its
/// dynamic phases shaded, and the corrections segment.json reports.
pub fn segmentation(t: &[f64], omega: &[f64], seg: Option<&Value>, caption: &str) -> Result<String, String> {
    let pts = minmax(t, omega, OMEGA_BUCKETS);
    let th = seg.and_then(|s| s.get("threshold_rad_s")).and_then(Value::as_f64);
    let tasks: Vec<&Value> = seg
        .and_then(|s| s.get("tasks"))
        .and_then(Value::as_array)
        .map(|a| a.iter().collect())
        .unwrap_or_default();
    let corr_t: Vec<f64> = seg
        .and_then(|s| s.get("corrections"))
        .and_then(Value::as_array)
        .map(|a| {
            a.iter().filter_map(|c| c.get("onset_s").or_else(|| c.get("t")).and_then(Value::as_f64)).collect()
        })
        .unwrap_or_default();
    svg(1100, 340, |root| {
        let root = root.titled(caption, ("sans-serif", 18)).map_err(pe)?;
        let xr = imutraj_plot::range(pts.iter().map(|p| p.0));
        let top = pts.iter().map(|p| p.1).fold(th.unwrap_or(0.0), f64::max);
        // Head room above the tallest peak for the legend and the task labels.
        let yr = 0.0..(top * 1.4).max(1e-3);
        let lab = top * 1.06;
        let mut c = ChartBuilder::on(&root)
            .margin(8)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.clone(), yr.clone())
            .map_err(pe)?;
        c.configure_mesh()
            .x_desc("time (s)")
            .y_desc("Ω (rad/s)")
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(pe)?;
        for task in &tasks {
            let (Some(a), Some(b)) =
                (task.get("onset_s").and_then(Value::as_f64), task.get("offset_s").and_then(Value::as_f64))
            else {
                continue;
            };
            c.draw_series(std::iter::once(Rectangle::new(
                [(a, yr.start), (b, yr.end)],
                RGBColor(120, 120, 120).mix(0.10).filled(),
            )))
            .map_err(pe)?;
            for ph in task.get("phases").and_then(Value::as_array).into_iter().flatten() {
                let (Some(pa), Some(pb), Some(k)) = (
                    ph.get("onset_s").and_then(Value::as_f64),
                    ph.get("offset_s").and_then(Value::as_f64),
                    ph.get("phase").and_then(Value::as_i64),
                ) else {
                    continue;
                };
                c.draw_series(std::iter::once(Rectangle::new(
                    [(pa, yr.start), (pb, top)],
                    phase_fill(k).mix(0.30).filled(),
                )))
                .map_err(pe)?;
            }
            if let Some(n) = task.get("task").and_then(Value::as_i64) {
                c.draw_series(std::iter::once(Text::new(
                    format!("T{n}"),
                    ((a + b) / 2.0, lab),
                    ("sans-serif", 13).into_font().color(&BLACK),
                )))
                .map_err(pe)?;
            }
        }
        c.draw_series(LineSeries::new(pts.iter().copied(), ShapeStyle::from(&BLACK).stroke_width(1)))
            .map_err(pe)?
            .label("Ω (low-pass angular-velocity norm)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        if let Some(th) = th {
            let red = RGBColor(213, 94, 0);
            c.draw_series(LineSeries::new(
                [(xr.start, th), (xr.end, th)],
                ShapeStyle::from(&red).stroke_width(2),
            ))
            .map_err(pe)?
            .label(format!("threshold {th:.3} rad/s"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], ShapeStyle::from(&red).stroke_width(2))
            });
        }
        for &ct in &corr_t {
            c.draw_series(LineSeries::new(
                [(ct, yr.start), (ct, yr.end)],
                ShapeStyle::from(&MAGENTA).stroke_width(2),
            ))
            .map_err(pe)?;
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(pe)
    })
}

/// Runs of equal dynamic phase (≥ 1) of a task: (phase, first t, last t).
pub fn phase_runs(t: &[f64], phase: &[Option<i64>]) -> Vec<(i64, f64, f64)> {
    let mut runs: Vec<(i64, f64, f64)> = Vec::new();
    let mut prev: Option<i64> = None;
    for (&t, &p) in t.iter().zip(phase) {
        match p.filter(|&p| p >= 1) {
            Some(p) if prev == Some(p) => {
                if let Some(r) = runs.last_mut() {
                    r.2 = t;
                }
            }
            Some(p) => runs.push((p, t, t)),
            None => {}
        }
        prev = p.filter(|&p| p >= 1);
    }
    runs
}

/// Central-difference velocity (lib/plot's `differentiate`), m/s.
fn velocity(t: &[f64], p: &[Option<[f64; 3]>]) -> Vec<Option<[f64; 3]>> {
    imutraj_plot::task::differentiate(t, p)
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// One task: position x, y, z (cm) and hand speed (m/s) of the reference and every method
/// against time from the task's first sample, its dynamic phases shaded.
pub fn task(d: &TaskData, methods: &[String], caption: &str) -> Result<String, String> {
    let t0 = d.t.first().copied().unwrap_or(0.0);
    let tt: Vec<f64> = d.t.iter().map(|t| t - t0).collect();
    let idx = stride(tt.len(), TASK_POINTS);
    let runs = phase_runs(&tt, &d.phase);
    // (legend, colour, width, positions, speeds) of each curve, decimated.
    type C = (String, RGBColor, u32, Vec<Option<[f64; 3]>>, Vec<Option<f64>>);
    let pick = |v: &[Option<[f64; 3]>]| -> Vec<Option<[f64; 3]>> { idx.iter().map(|&i| v[i]).collect() };
    let speed = |v: &[Option<[f64; 3]>]| -> Vec<Option<f64>> {
        idx.iter().map(|&i| v[i].map(|v| norm(&v))).collect()
    };
    let mut curves: Vec<C> = vec![(
        "reference (mocap)".into(),
        REF_COLOR,
        3,
        pick(&d.reference),
        speed(&velocity(&d.t, &d.reference)),
    )];
    for (k, m) in methods.iter().enumerate() {
        let Some(p) = d.pos.get(k) else { continue };
        if p.iter().all(Option::is_none) {
            continue;
        }
        let v = match d.vel.get(k).and_then(Option::as_ref) {
            Some(v) => v.clone(),
            None => velocity(&d.t, p),
        };
        curves.push((label(m), colour(m), 2, pick(p), speed(&v)));
    }
    let ts: Vec<f64> = idx.iter().map(|&i| tt[i]).collect();
    svg(1000, 860, |root| {
        let root = root.titled(caption, ("sans-serif", 18)).map_err(pe)?;
        let (top, bottom) = root.split_vertically(630);
        let panels = top.split_evenly((3, 1));
        let xr = imutraj_plot::range(ts.iter().copied());
        let names = ["x", "y", "z"];
        for k in 0..4 {
            let area = if k < 3 { &panels[k] } else { &bottom };
            let val = |c: &C, i: usize| -> Option<f64> {
                if k < 3 { c.3[i].map(|v| 100.0 * v[k]) } else { c.4[i] }
            };
            let yr =
                imutraj_plot::range(curves.iter().flat_map(|c| (0..ts.len()).filter_map(move |i| val(c, i))));
            let yr = if k == 0 { yr.start..yr.end + 0.45 * (yr.end - yr.start) } else { yr };
            // Speed: scaled to the reference's peak (×1.6) so a method's spike at a task's end
            // (a jump of its position) does not flatten every profile; higher values are
            // clipped to the top of the panel.
            let ref_peak = (0..ts.len()).filter_map(|i| curves[0].4[i]).fold(0.0, f64::max);
            let yr = if k == 3 {
                0.0..if ref_peak > 0.0 { (1.6 * ref_peak).min(yr.end) } else { yr.end }
            } else {
                yr
            };
            let top = yr.end;
            let mut c = ChartBuilder::on(area)
                .margin(6)
                .x_label_area_size(if k >= 2 { 36 } else { 22 })
                .y_label_area_size(72)
                .build_cartesian_2d(xr.clone(), yr.clone())
                .map_err(pe)?;
            let ydesc = if k < 3 { format!("position {} (cm)", names[k]) } else { "speed (m/s)".into() };
            c.configure_mesh()
                .x_desc(if k >= 2 { "time from task start (s)" } else { "" })
                .y_desc(ydesc)
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .y_labels(5)
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 14))
                .light_line_style(TRANSPARENT)
                .draw()
                .map_err(pe)?;
            for &(p, a, b) in &runs {
                c.draw_series(std::iter::once(Rectangle::new(
                    [(a, yr.start), (b, yr.end)],
                    phase_fill(p).mix(0.18).filled(),
                )))
                .map_err(pe)?;
                if k == 3 || k == 1 {
                    c.draw_series(std::iter::once(Text::new(
                        format!("P{p}"),
                        (a, yr.end - 0.02 * (yr.end - yr.start)),
                        ("sans-serif", 12).into_font().color(&BLACK),
                    )))
                    .map_err(pe)?;
                }
            }
            for cv in &curves {
                let style = ShapeStyle::from(&cv.1).stroke_width(cv.2);
                let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                for (i, &t) in ts.iter().enumerate() {
                    match val(cv, i) {
                        Some(v) => runs.last_mut().into_iter().for_each(|r| r.push((t, v.min(top)))),
                        None => runs.push(Vec::new()),
                    }
                }
                let mut first = true;
                for run in runs.into_iter().filter(|r| !r.is_empty()) {
                    let a = c.draw_series(LineSeries::new(run, style)).map_err(pe)?;
                    if first && k == 0 {
                        a.label(cv.0.clone())
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                    }
                    first = false;
                }
            }
            if k == 0 {
                c.configure_series_labels()
                    .position(SeriesLabelPosition::UpperLeft)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 12))
                    .draw()
                    .map_err(pe)?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stride_keeps_ends_and_bounds_the_count() {
        let v = stride(10_000, 300);
        assert_eq!(v.len(), 300);
        assert_eq!((v[0], v[299]), (0, 9999));
        assert_eq!(stride(5, 300), vec![0, 1, 2, 3, 4]);
    }

    #[test]
    fn minmax_keeps_the_peak() {
        let t: Vec<f64> = (0..10_000).map(|i| i as f64 * 0.01).collect();
        let mut v = vec![0.0; 10_000];
        v[4321] = 7.0;
        v[777] = -3.0;
        let p = minmax(&t, &v, 100);
        assert!(p.len() <= 200);
        assert!(p.contains(&(t[4321], 7.0)) && p.contains(&(t[777], -3.0)));
        assert!(p.windows(2).all(|w| w[0].0 <= w[1].0), "time order");
    }

    #[test]
    fn phase_runs_split_on_changes_and_skip_static() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let p = [Some(0), Some(1), Some(1), Some(0), Some(2), None, Some(2)];
        assert_eq!(phase_runs(&t, &p), vec![(1, 1.0, 2.0), (2, 4.0, 4.0), (2, 6.0, 6.0)]);
    }
}
