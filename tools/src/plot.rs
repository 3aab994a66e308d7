//! Figures (feature `plot`): plotters helpers for panels of line, dashed and marker series on linear or
//! logarithmic axes, drawn with plotters' SVG backend into a string.
//!
//! A figure is a grid of [`Panel`]s under one title ([`render`]). Every axis carries a label
//! with its unit, every labelled series appears in its panel's legend. Points that are not
//! finite, or not positive on a logarithmic axis, are left out. The output depends on the
//! data only (plotters' text metrics are estimated, no font files are read), so the same data
//! give the same bytes.

use crate::Error;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// A marker shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A hollow circle.
    Circle,
    /// A filled triangle.
    Triangle,
    /// A diagonal cross.
    Cross,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Draw {
    /// A solid line of this width (px).
    Line(u32),
    /// A dashed line of this width (px).
    Dashed(u32),
    /// Markers only.
    Points(Mark),
}

/// One series of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// The legend entry, `None` for no entry.
    pub label: Option<String>,
    /// Colour.
    pub color: RGBColor,
    /// Line or markers.
    pub draw: Draw,
    /// `(x, y)` in axis units.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A solid line.
    pub fn line(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: Some(label.into()),
            color,
            draw: Draw::Line(2),
            points,
        }
    }

    /// A dashed line.
    pub fn dashed(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: Some(label.into()),
            color,
            draw: Draw::Dashed(2),
            points,
        }
    }

    /// Markers.
    pub fn points(
        label: impl Into<String>,
        color: RGBColor,
        mark: Mark,
        points: Vec<(f64, f64)>,
    ) -> Self {
        Self {
            label: Some(label.into()),
            color,
            draw: Draw::Points(mark),
            points,
        }
    }

    /// The same series with another line width (no effect on markers).
    pub fn width(mut self, w: u32) -> Self {
        self.draw = match self.draw {
            Draw::Line(_) => Draw::Line(w),
            Draw::Dashed(_) => Draw::Dashed(w),
            d => d,
        };
        self
    }

    /// The same series without a legend entry.
    pub fn unlabelled(mut self) -> Self {
        self.label = None;
        self
    }
}

/// An axis: its label (with the unit), scale and optional fixed range.
#[derive(Debug, Clone)]
pub struct Axis {
    /// The label, e.g. `"time (s)"`.
    pub label: String,
    /// Logarithmic scale.
    pub log: bool,
    /// Fixed range; `None`: from the data.
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// A linear axis with a range from the data.
    pub fn linear(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            log: false,
            range: None,
        }
    }

    /// A logarithmic axis with a range from the data.
    pub fn log(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            log: true,
            range: None,
        }
    }

    /// The same axis with a fixed range.
    pub fn range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }
}

/// Where a panel's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    /// Upper left corner.
    UpperLeft,
    /// Upper right corner.
    UpperRight,
    /// Lower left corner.
    LowerLeft,
    /// Middle of the left side.
    MiddleLeft,
}

/// One chart: title, axes, series, legend position.
#[derive(Debug, Clone)]
pub struct Panel {
    /// The panel's caption.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// The series, drawn in order.
    pub series: Vec<Series>,
    /// Legend position.
    pub legend: Legend,
}

/// A few categorical colours (the "tab10" palette).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Black, for reference lines and the improved method.
pub const INK: RGBColor = RGBColor(20, 20, 20);

/// Grey, for reference lines.
pub const GREY: RGBColor = RGBColor(120, 120, 120);

/// Draw `panels` on a `grid` (rows, columns) under `title` in an SVG of `size` pixels.
///
/// # Errors
/// [`Error::Compute`] if plotters fails (it does not for finite data).
pub fn render(
    title: &str,
    size: (u32, u32),
    grid: (usize, usize),
    panels: &[Panel],
) -> Result<String, Error> {
    let fail = |e: String| Error::Compute(format!("cannot draw `{title}`: {e}"));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let root = root
            .titled(title, ("sans-serif", 20))
            .map_err(|e| fail(e.to_string()))?;
        for (area, panel) in root.split_evenly(grid).iter().zip(panels) {
            draw_panel(area, panel).map_err(fail)?;
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(svg)
}

/// The points of `s` that can be drawn on the axes.
fn drawable(s: &Series, x_log: bool, y_log: bool) -> Vec<(f64, f64)> {
    s.points
        .iter()
        .copied()
        .filter(|&(x, y)| {
            x.is_finite() && y.is_finite() && (!x_log || x > 0.0) && (!y_log || y > 0.0)
        })
        .collect()
}

/// The range of an axis: fixed, or the data's padded (5 % linear, a factor 1.25 log).
fn axis_range(axis: &Axis, values: impl Iterator<Item = f64>) -> (f64, f64) {
    if let Some(r) = axis.range {
        return r;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return if axis.log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if axis.log {
        if hi <= lo {
            return (lo / 2.0, hi * 2.0);
        }
        (lo / 1.25, hi * 1.25)
    } else {
        if hi <= lo {
            let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
            return (lo - d, hi + d);
        }
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), String> {
    let pts: Vec<Vec<(f64, f64)>> = panel
        .series
        .iter()
        .map(|s| drawable(s, panel.x.log, panel.y.log))
        .collect();
    let (x0, x1) = axis_range(&panel.x, pts.iter().flatten().map(|p| p.0));
    let (y0, y1) = axis_range(&panel.y, pts.iter().flatten().map(|p| p.1));
    match (panel.x.log, panel.y.log) {
        (false, false) => draw_in(area, panel, &pts, x0..x1, y0..y1),
        (true, false) => draw_in(area, panel, &pts, (x0..x1).log_scale(), y0..y1),
        (false, true) => draw_in(area, panel, &pts, x0..x1, (y0..y1).log_scale()),
        (true, true) => draw_in(
            area,
            panel,
            &pts,
            (x0..x1).log_scale(),
            (y0..y1).log_scale(),
        ),
    }
}

/// A tick label: the value with at most six decimals, trailing zeros dropped; exponent form
/// with at most three significant digits outside [1e-4, 1e5); rounding noise (below 1e-12)
/// is zero.
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
        return "0".to_owned();
    }
    if !(1e-4..1e5).contains(&a) {
        let s = format!("{v:.2e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        return format!("{m}e{e}");
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_owned()
    } else {
        s.to_owned()
    }
}

/// One panel drawn into `area`: the chart, its mesh, every series with its legend entry,
/// the legend. Longer than the rest, and kept whole: the chart's type (a `ChartContext` over
/// the two coordinate types) would make each piece a function with the same five generic
/// bounds, for no gain in reading.
fn draw_in<DB, X, Y>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    pts: &[Vec<(f64, f64)>],
    x: X,
    y: Y,
) -> Result<(), String>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(x, y)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(panel.x.label.as_str())
        .y_desc(panel.y.label.as_str())
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(RGBColor(236, 236, 236))
        .bold_line_style(RGBColor(205, 205, 205))
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;

    for (s, p) in panel.series.iter().zip(pts) {
        let color = s.color;
        match s.draw {
            Draw::Line(w) => {
                let style = color.stroke_width(w);
                let anno = chart
                    .draw_series(LineSeries::new(p.iter().copied(), style))
                    .map_err(e)?;
                if let Some(l) = &s.label {
                    anno.label(l.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], style));
                }
            }
            Draw::Dashed(w) => {
                let style = color.stroke_width(w);
                let anno = chart
                    .draw_series(DashedLineSeries::new(p.iter().copied(), 7, 4, style))
                    .map_err(e)?;
                if let Some(l) = &s.label {
                    anno.label(l.as_str()).legend(move |(x, y)| {
                        DashedPathElement::new(vec![(x, y), (x + 22, y)], 7, 4, style)
                    });
                }
            }
            Draw::Points(mark) => {
                let style = color.stroke_width(2);
                let filled = color.filled();
                let anno = match mark {
                    Mark::Circle => chart
                        .draw_series(p.iter().map(|&q| Circle::new(q, 4, style)))
                        .map_err(e)?,
                    Mark::Triangle => chart
                        .draw_series(p.iter().map(|&q| TriangleMarker::new(q, 5, filled)))
                        .map_err(e)?,
                    Mark::Cross => chart
                        .draw_series(p.iter().map(|&q| Cross::new(q, 4, style)))
                        .map_err(e)?,
                };
                if let Some(l) = &s.label {
                    anno.label(l.as_str()).legend(
                        move |(x, y)| -> DynElement<'static, DB, (i32, i32)> {
                            match mark {
                                Mark::Circle => Circle::new((x + 11, y), 4, style).into_dyn(),
                                Mark::Triangle => {
                                    TriangleMarker::new((x + 11, y), 5, filled).into_dyn()
                                }
                                Mark::Cross => Cross::new((x + 11, y), 4, style).into_dyn(),
                            }
                        },
                    );
                }
            }
        }
    }

    if panel.series.iter().any(|s| s.label.is_some()) {
        let position = match panel.legend {
            Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
            Legend::UpperRight => SeriesLabelPosition::UpperRight,
            Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
            Legend::MiddleLeft => SeriesLabelPosition::MiddleLeft,
        };
        chart
            .configure_series_labels()
            .position(position)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_linear_and_log_panels_deterministically() {
        let panel = |xlog, ylog| Panel {
            title: "t".into(),
            x: if xlog {
                Axis::log("x (Hz)")
            } else {
                Axis::linear("x (s)")
            },
            y: if ylog {
                Axis::log("y (m/s²)")
            } else {
                Axis::linear("y (m/s²)").range(-1.0, 2.0)
            },
            series: vec![
                Series::line("a", PALETTE[0], vec![(0.1, 1.0), (1.0, 0.5), (10.0, 0.2)]),
                Series::dashed("b", PALETTE[1], vec![(0.1, 0.3), (10.0, f64::NAN)]),
                Series::points("c", PALETTE[2], Mark::Circle, vec![(1.0, 0.7)]),
                Series::points("d", PALETTE[3], Mark::Triangle, vec![(2.0, 0.7)]),
                Series::points("e", PALETTE[4], Mark::Cross, vec![(3.0, 0.7), (-1.0, 0.0)]),
            ],
            legend: Legend::UpperRight,
        };
        let panels = [
            panel(false, false),
            panel(true, false),
            panel(false, true),
            panel(true, true),
        ];
        let a = render("fig", (800, 600), (2, 2), &panels).unwrap();
        let b = render("fig", (800, 600), (2, 2), &panels).unwrap();
        assert_eq!(a, b);
        assert!(a.starts_with("<svg"), "{}", &a[..40]);
        assert!(a.contains("x (Hz)") && a.contains("y (m/s²)"));
        assert!(!a.contains("NaN"));
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(&0.30000000000000004), "0.3");
        assert_eq!(tick(&0.01), "0.01");
        assert_eq!(tick(&1000.0), "1000");
        assert_eq!(tick(&-0.0), "0");
        assert_eq!(tick(&1e-6), "1e-6");
        assert_eq!(tick(&2e6), "2e6");
        assert_eq!(tick(&0.99999999999e-5), "1e-5");
        assert_eq!(tick(&2.5e-6), "2.5e-6");
        assert_eq!(tick(&3.4694469519536e-18), "0");
    }
}
