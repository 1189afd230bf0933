//! Figures with plotters: SVG, or PNG when the output name ends in `.png`. Text is measured
//! and drawn with an embedded DejaVu Sans subset (`lib/plot/assets/fonts/`, plotters' `ab_glyph`
//! backend), so the figures look the same on a fresh machine without system fonts.
//!
//! - [`task`]: one task's reference and estimated trajectories per axis (thesis fig. 3.17)
//!   and mocap vs ZUPT velocity profiles (fig. 3.24);
//! - [`bland_altman`]: agreement of the clinical outcomes with mocap (score agreement);
//! - [`boxplot`]: per-subject error distributions per method (figs. 3.18–3.23);
//! - [`slides`]: chapter 2: the template with its chosen points, the displacement norm of
//!   every slide against mocap, and the error over time within the slides.

pub mod bland_altman;
pub mod boxplot;
pub mod slides;
pub mod task;
pub mod tool;

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use imutraj_core::error::{Error, Result};

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans-subset.ttf");
static REGISTER: Once = Once::new();

/// Register the embedded font as plotters' `sans-serif` (all styles fall back to it).
pub fn register_fonts() {
    REGISTER.call_once(|| {
        // The bytes are a valid TrueType file checked by a test; a failure would only
        // leave text unmeasured, never panic.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Colour-blind-safe palette (Okabe & Ito 2008): one colour per estimate.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(213, 94, 0),
    RGBColor(0, 114, 178),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// Colours for methods beyond the six of [`PALETTE`] (grey last: an unknown method).
pub const EXTRA: [RGBColor; 3] = [RGBColor(160, 130, 0), RGBColor(90, 60, 150), RGBColor(120, 120, 120)];

/// One colour per method in every figure and report (issue 21: a consistent palette), from
/// its field (`pos_zupt`, `vel_zupt`) or its legend name (`ZUPT`, `RTS smoother`, …); case,
/// spaces and punctuation are ignored. An unknown method is grey.
pub fn method_colour(name: &str) -> RGBColor {
    let k: String = name.chars().filter(char::is_ascii_alphanumeric).collect::<String>().to_ascii_lowercase();
    let k = k.strip_prefix("pos").or_else(|| k.strip_prefix("vel")).unwrap_or(&k);
    let i = match k {
        "ddi" => 0,
        "zupt" => 1,
        "rts" | "rtssmoother" => 2,
        "mj" | "minjerk" | "minimumjerk" => 3,
        "opt" | "optimised" | "optimized" => 4,
        "optrts" | "optimisedfromrts" => 5,
        "optimutraj" | "imutrajobjective" => 6,
        "zuptplain" => 7,
        _ => 8,
    };
    if i < PALETTE.len() { PALETTE[i] } else { EXTRA[i - PALETTE.len()] }
}

/// Colour of the reference (mocap) curves.
pub const REF_COLOR: RGBColor = RGBColor(0, 0, 0);

/// A figure that can be drawn on any plotters backend.
pub trait Figure {
    /// Pixel size (width, height).
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String>;
}

/// Draw `fig` into `path` (`.png` → PNG bitmap, anything else → SVG).
pub fn render(fig: &impl Figure, path: &Path) -> Result<()> {
    register_fonts();
    let name = path.display().to_string();
    let fail = |e: String| Error::data_in(name.clone(), format!("cannot draw the figure: {e}"));
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty() && !d.is_dir()) {
        return Err(Error::usage(format!("{name}: directory {} does not exist", dir.display())));
    }
    let png = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if png {
        let root = BitMapBackend::new(path, fig.size()).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        fig.draw(&root).map_err(fail)?;
        root.present().map_err(|e| fail(e.to_string()))
    } else {
        let root = SVGBackend::new(path, fig.size()).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        fig.draw(&root).map_err(fail)?;
        root.present().map_err(|e| fail(e.to_string()))
    }
}

/// Map any displayable plotters error to a message.
pub(crate) fn pe<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The legend box of every figure: white, framed, sans-serif of `font_px`, at `pos`.
pub(crate) fn legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    pos: SeriesLabelPosition,
    font_px: u32,
) -> std::result::Result<(), String>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(pos)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", font_px))
        .draw()
        .map_err(pe)
}

/// Tick label: at most 3 decimals, trailing zeros trimmed, never `-0`.
pub(crate) fn tick(v: &f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" || s.is_empty() { "0".into() } else { s.replace('-', "−") }
}

/// A padded range that contains every value (and is never empty).
pub fn range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5f64.max(lo.abs() * 0.1) };
    (lo - pad)..(hi + pad)
}

#[cfg(test)]
mod tests {
    #[test]
    fn embedded_font_registers_and_measures_text() {
        use plotters::style::{FontDesc, FontFamily, FontStyle};
        // TrueType magic; the glyph coverage (every character the labels use, incl. ‖ ± ² µ −)
        // was checked with fontTools when the subset was made (lib/plot/assets/fonts/README.md).
        assert_eq!(&super::FONT[..4], &[0, 1, 0, 0]);
        super::register_fonts();
        let f = FontDesc::new(FontFamily::SansSerif, 20.0, FontStyle::Normal);
        let (w1, h1) = f.box_size("x").unwrap();
        let (w2, _) = f.box_size("‖·‖ (cm)").unwrap();
        assert!(w1 > 0 && h1 > 0 && w2 > 4 * w1, "{w1} {h1} {w2}");
    }

    #[test]
    fn tick_labels() {
        assert_eq!(super::tick(&-0.0000001), "0");
        assert_eq!(super::tick(&2.5), "2.5");
        assert_eq!(super::tick(&-0.05), "−0.05");
        assert_eq!(super::tick(&10.0), "10");
    }

    #[test]
    fn ranges_are_padded_and_never_empty() {
        let r = super::range([1.0, 3.0].into_iter());
        assert!((r.start - 0.9).abs() < 1e-12 && (r.end - 3.1).abs() < 1e-12);
        let r = super::range([2.0].into_iter());
        assert!(r.end > r.start);
        assert_eq!(super::range(std::iter::empty()), 0.0..1.0);
    }
}

#[cfg(test)]
mod render_tests {
    use super::boxplot::{BoxMetric, ErrorBoxes};
    use super::slides::{SlideCurve, SlidesFigure, TemplateFigure};
    use super::task::AxesFigure;
    use super::*;
    use imutraj_score::errors::{Label, Method, TaskRow};

    fn svg(fig: &impl Figure, name: &str) -> String {
        let dir = std::env::temp_dir().join(format!("imutraj-score-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        render(fig, &p).unwrap();
        if name.ends_with(".png") {
            let b = std::fs::read(&p).unwrap();
            assert_eq!(&b[1..4], b"PNG");
            return String::new();
        }
        std::fs::read_to_string(p).unwrap()
    }

    #[test]
    fn every_figure_renders_with_labelled_axes() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.02).collect();
        let p: Vec<Option<[f64; 3]>> = t.iter().map(|&t| Some([0.2 * t, 0.05 * t, 0.1 * t * t])).collect();
        let mut q = p.clone();
        q[10] = None;
        let fig = AxesFigure {
            title: "task 1".into(),
            unit: "cm".into(),
            quantity: "position".into(),
            scale: 100.0,
            t: t.clone(),
            phases: vec![(0.1, 0.4, 1), (0.5, 0.9, 2)],
            curves: vec![("reference".into(), p.clone(), true), ("ZUPT".into(), q, false)],
            with_norm: true,
        };
        let s = svg(&fig, "task.svg");
        for want in [
            "position x (cm)",
            "position z (cm)",
            "time from task start (s)",
            "ZUPT",
            "reference",
            "\nP1\n",
            "\nP2\n",
        ] {
            assert!(s.contains(want), "missing {want:?}");
        }
        svg(&fig, "task.png");

        let rows: Vec<TaskRow> = (0..12)
            .map(|i| TaskRow {
                row: "task".into(),
                input: "in".into(),
                subject: Label(Some((1 + i % 3).into())),
                trial: Label(Some(1.into())),
                task: i,
                reference: "ref_task".into(),
                method: "pos_zupt".into(),
                axis: ["x", "y", "z"][(i % 3) as usize].into(),
                n: 10,
                n_ref_null: 0,
                t_start: 0.0,
                t_end: 1.0,
                mae_m: 0.01 * i as f64,
                mae_cm: i as f64,
                rom_m: 0.2,
                mae_pct: Some(i as f64 * 5.0),
                final_m: 0.0,
                final_cm: 0.0,
                final_pct: Some(0.0),
            })
            .collect();
        let m = [Method::parse("pos_zupt").unwrap()];
        let s = svg(&ErrorBoxes::from_rows(&rows, &m, BoxMetric::MaeCm, "errors".into()), "box.svg");
        assert!(s.contains("mean abs. error x (cm)") && s.contains("subject"));

        let curve = SlideCurve {
            movement: 1,
            t: t.clone(),
            d_ref: t.iter().map(|&t| Some(0.15 * t)).collect(),
            d_est: t.iter().map(|&t| Some(0.16 * t)).collect(),
        };
        for error in [false, true] {
            let f = SlidesFigure {
                title: "slides".into(),
                panels: vec![("+x".into(), vec![curve.clone()]), ("−x".into(), vec![curve.clone()])],
                error,
                est_name: "pos_zupt".into(),
            };
            let s = svg(&f, "slides.svg");
            assert!(s.contains("time from slide start (s)"));
            assert!(s.contains(if error { "displacement (cm)" } else { "displacement norm (cm)" }));
        }
        let f = TemplateFigure {
            t: t.clone(),
            v: t.iter().map(|t| t.sin()).collect(),
            points: vec![("start".into(), 0.2), ("end".into(), 0.7)],
            y_label: "acceleration norm (m/s²)".into(),
        };
        let s = svg(&f, "template.svg");
        assert!(s.contains("start (0.200 s)") && s.contains("acceleration norm (m/s²)"));
    }

    #[test]
    fn a_missing_output_directory_is_a_usage_error() {
        let f = TemplateFigure { t: vec![0.0, 1.0], v: vec![0.0, 1.0], points: vec![], y_label: "v".into() };
        let e = render(&f, Path::new("/nonexistent-dir-imutraj/x.svg")).unwrap_err();
        assert_eq!(e.kind, imutraj_core::error::Kind::Usage);
    }
}

#[cfg(test)]
mod colour_tests {
    use super::*;

    /// A method keeps its colour whether named by field or legend, in any figure; the eight
    /// known methods are told apart; an unknown one is grey.
    #[test]
    fn one_colour_per_method() {
        assert_eq!(method_colour("pos_zupt"), method_colour("ZUPT"));
        assert_eq!(method_colour("vel_zupt"), method_colour("zupt"));
        assert_eq!(method_colour("pos_rts"), method_colour("RTS smoother"));
        assert_eq!(method_colour("pos_opt_rts"), method_colour("optimised-from-RTS"));
        let known = [
            "DDI",
            "ZUPT",
            "RTS",
            "min-jerk",
            "optimised",
            "optimised from RTS",
            "imutraj objective",
            "ZUPT-plain",
        ];
        let c: Vec<RGBColor> = known.iter().map(|k| method_colour(k)).collect();
        for i in 0..c.len() {
            for j in 0..i {
                assert_ne!(c[i], c[j], "{} and {}", known[i], known[j]);
            }
        }
        assert_eq!(method_colour("something else"), RGBColor(120, 120, 120));
    }

    /// Runs of samples in one dynamic phase become spans; static samples (0, null) split them.
    #[test]
    fn phases_become_spans() {
        let t = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
        let ph = [Some(0), Some(1), Some(1), None, Some(2), Some(2), Some(2), Some(0)];
        assert_eq!(task::phase_spans(&t, &ph), vec![(0.1, 0.2, 1), (0.4, 0.6, 2)]);
        assert!(task::phase_spans(&t, &[None; 8]).is_empty());
    }

    #[test]
    fn titles_say_where_the_data_come_from() {
        assert_eq!(task::with_subtitle("Position".into(), Some("simulated")), "Position — simulated");
        assert_eq!(task::with_subtitle("Position".into(), Some("")), "Position");
        assert_eq!(task::with_subtitle("Position".into(), None), "Position");
    }
}
