//! PNG plots for the reports: line charts (linear or logarithmic axes) and
//! particle fields coloured by a value.
//!
//! Thin helpers over `plotters` with its bitmap backend. Text uses DejaVu
//! Sans compiled into the binary (registered once as the `sans-serif`
//! family), so no system font is needed. Input is checked first: empty data,
//! NaN or infinite values and non-positive values on a log axis are errors,
//! never silently dropped or drawn.

use std::fmt::Display;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::combinators::BindKeyPoints;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Size of a [`line_chart`] image, (width, height) in pixels.
pub const CHART_SIZE: (u32, u32) = (900, 600);

/// Width of a [`particle_field`] image in pixels. Its height is 600 px, or
/// with `equal_aspect` chosen in [`FIELD_HEIGHT_RANGE`] to fit the domain.
pub const FIELD_WIDTH: u32 = 900;

/// Smallest and largest height of a [`particle_field`] image, pixels.
pub const FIELD_HEIGHT_RANGE: (u32, u32) = (260, 900);

const FONT: &str = "sans-serif";
const TITLE_SIZE: u32 = 24;
const LABEL_SIZE: u32 = 16;
const DESC_SIZE: u32 = 18;
/// Margin added on each side of automatic ranges, as a fraction of the span
/// (of the span of log10 values on a log axis).
const RANGE_MARGIN: f64 = 0.05;

/// Why a plot could not be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// There is nothing to draw.
    #[error("{what} is empty")]
    Empty {
        /// What is empty.
        what: String,
    },
    /// Per-particle inputs differ in length.
    #[error("length mismatch: xs has {xs}, ys has {ys}, values has {values} entries")]
    LengthMismatch {
        /// Length of `xs`.
        xs: usize,
        /// Length of `ys`.
        ys: usize,
        /// Length of `values`.
        values: usize,
    },
    /// A value is NaN or infinite.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// Which input (series and coordinate, or particle field).
        what: String,
        /// Index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A value on a logarithmic axis is zero or negative.
    #[error("{what}[{index}] = {value} cannot be shown on a log axis")]
    NonPositive {
        /// Which input (series and coordinate).
        what: String,
        /// Index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// An explicit axis range is empty, reversed, not finite, or not
    /// positive on a log axis.
    #[error("invalid {axis} range [{lo}, {hi}]")]
    InvalidRange {
        /// `"x"` or `"y"`.
        axis: &'static str,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// The embedded font could not be registered.
    #[error("the embedded DejaVu Sans font could not be registered")]
    Font,
    /// plotters failed while drawing or writing the file.
    #[error("drawing {path}: {message}")]
    Draw {
        /// The output file.
        path: String,
        /// What plotters reported.
        message: String,
    },
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// A polyline through the points in the given order.
    Line,
    /// A filled circle at each point (measurements).
    Points,
    /// A polyline with a filled circle at each point.
    LineAndPoints,
}

/// One labelled data series of a [`line_chart`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points in axis units; lines join them in this order.
    pub points: Vec<(f64, f64)>,
    /// How the points are drawn.
    pub style: SeriesStyle,
}

impl Series {
    /// A series drawn as a line.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: SeriesStyle::Line,
        }
    }

    /// A series drawn as points.
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: SeriesStyle::Points,
        }
    }

    /// A series drawn as a line with points.
    pub fn line_and_points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: SeriesStyle::LineAndPoints,
        }
    }
}

/// Scale of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear.
    #[default]
    Linear,
    /// Base-10 logarithmic; every value must be positive.
    Log,
}

/// Corner of the plotting area that holds the legend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPosition {
    /// Top left (default).
    #[default]
    UpperLeft,
    /// Top right.
    UpperRight,
    /// Bottom left.
    LowerLeft,
    /// Bottom right.
    LowerRight,
}

/// Axis scales and ranges of a [`line_chart`].
///
/// A range left `None` is computed from the data with a margin of 5 % of the
/// span on each side (5 % of the span in decades on a log axis; a log range
/// that contains no power of ten is widened to the enclosing decades so that
/// it has labelled ticks).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Axes {
    /// Scale of the x axis.
    pub x_scale: Scale,
    /// Scale of the y axis.
    pub y_scale: Scale,
    /// Explicit x range (lo, hi), or `None` for automatic.
    pub x_range: Option<(f64, f64)>,
    /// Explicit y range (lo, hi), or `None` for automatic.
    pub y_range: Option<(f64, f64)>,
    /// Where the legend goes.
    pub legend: LegendPosition,
}

impl Axes {
    /// Linear axes, automatic ranges, legend upper left.
    pub fn linear() -> Self {
        Self::default()
    }

    /// Logarithmic axes (convergence and cost plots), automatic ranges,
    /// legend upper left.
    pub fn log_log() -> Self {
        Self {
            x_scale: Scale::Log,
            y_scale: Scale::Log,
            ..Self::default()
        }
    }

    /// Sets an explicit x range.
    pub fn with_x_range(self, lo: f64, hi: f64) -> Self {
        Self {
            x_range: Some((lo, hi)),
            ..self
        }
    }

    /// Sets an explicit y range.
    pub fn with_y_range(self, lo: f64, hi: f64) -> Self {
        Self {
            y_range: Some((lo, hi)),
            ..self
        }
    }

    /// Sets the legend position.
    pub fn with_legend(self, legend: LegendPosition) -> Self {
        Self { legend, ..self }
    }
}

/// Colour-blind-safe series colours (Okabe & Ito 2008), cycled in order:
/// blue, vermillion, bluish green, reddish purple, orange, sky blue, black,
/// yellow.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (0, 114, 178),
    (213, 94, 0),
    (0, 158, 115),
    (204, 121, 167),
    (230, 159, 0),
    (86, 180, 233),
    (0, 0, 0),
    (240, 228, 66),
];

/// The viridis colormap (van der Walt & Smith, matplotlib 2015) at nine
/// equally spaced stops, t = 0, 1/8, …, 1.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (72, 40, 120),
    (62, 73, 137),
    (49, 104, 142),
    (38, 130, 142),
    (31, 158, 137),
    (53, 183, 121),
    (110, 206, 88),
    (253, 231, 37),
];

/// Viridis colour at t in [0, 1] (clamped; NaN gives the t = 0 colour), as
/// RGB bytes, by linear interpolation between nine stops of the colormap:
/// perceptually uniform, colour-blind safe and monotone in lightness.
pub fn viridis(t: f64) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let s = t * (VIRIDIS.len() - 1) as f64;
    let i = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |u: u8, v: u8| (f64::from(u) + f * (f64::from(v) - f64::from(u))).round() as u8;
    [mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2)]
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn series_colour(k: usize) -> RGBColor {
    let (r, g, b) = PALETTE[k % PALETTE.len()];
    RGBColor(r, g, b)
}

fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Tick label: up to 6 significant digits, trailing zeros removed,
/// scientific notation outside [1e-3, 1e5); a value below 1e-9 of the axis
/// `span` (round-off such as 1.1e-16, pass 0 on a log axis) is written "0".
fn fmt_tick(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        return "0".to_string();
    }
    fmt_sig(v, 6)
}

/// Largest number of tick labels for an axis of `pixels` length: one per
/// 28 px, from 3 to 10 (plotters then picks a round step, often fewer).
fn tick_count(pixels: u32) -> usize {
    (pixels / 28).clamp(3, 10) as usize
}

fn fmt_sig(v: f64, digits: usize) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".to_string();
    }
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if (1e-3..1e5).contains(&a) {
        let decimals = (digits as i32 - 1 - a.log10().floor() as i32).max(0) as usize;
        trim(format!("{v:.decimals$}"))
    } else {
        let s = format!("{v:.prec$e}", prec = digits - 1);
        let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{exp}", trim(mantissa.to_string()))
    }
}

fn draw_err<E: Display>(path: &Path) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn check_values(what: impl Fn() -> String, values: &[f64], scale: Scale) -> Result<(), PlotError> {
    for (index, &value) in values.iter().enumerate() {
        if !value.is_finite() {
            return Err(PlotError::NonFinite {
                what: what(),
                index,
                value,
            });
        }
        if scale == Scale::Log && value <= 0.0 {
            return Err(PlotError::NonPositive {
                what: what(),
                index,
                value,
            });
        }
    }
    Ok(())
}

/// Range of finite `values` (at least one) with the margin of [`Axes`].
fn auto_range(values: impl Iterator<Item = f64>, scale: Scale) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    match scale {
        Scale::Linear => {
            let span = hi - lo;
            let pad = if span > 0.0 {
                RANGE_MARGIN * span
            } else if lo != 0.0 {
                RANGE_MARGIN * lo.abs()
            } else {
                1.0
            };
            (lo - pad, hi + pad)
        }
        Scale::Log => {
            let (llo, lhi) = (lo.log10(), hi.log10());
            let pad = if lhi > llo {
                RANGE_MARGIN * (lhi - llo)
            } else {
                RANGE_MARGIN
            };
            let (llo, lhi) = (llo - pad, lhi + pad);
            if llo.ceil() > lhi {
                (10f64.powf(llo.floor()), 10f64.powf(lhi.ceil()))
            } else {
                (10f64.powf(llo), 10f64.powf(lhi))
            }
        }
    }
}

fn axis_range(
    axis: &'static str,
    explicit: Option<(f64, f64)>,
    scale: Scale,
    values: impl Iterator<Item = f64>,
) -> Result<(f64, f64), PlotError> {
    match explicit {
        Some((lo, hi)) => {
            let valid =
                lo.is_finite() && hi.is_finite() && lo < hi && (scale == Scale::Linear || lo > 0.0);
            if valid {
                Ok((lo, hi))
            } else {
                Err(PlotError::InvalidRange { axis, lo, hi })
            }
        }
        None => Ok(auto_range(values, scale)),
    }
}

/// Draws `series` as a line chart and writes it to `path` as a PNG of
/// [`CHART_SIZE`] (900 × 600 px): title on top, axis labels, a legend in the
/// corner chosen by `axes`, one [`PALETTE`] colour per series. Axis units
/// are the caller's; put them in the labels, e.g. `"H/h"`, `"R/h"`.
///
/// # Errors
/// No series, a series without points, a non-finite value, a value ≤ 0 on a
/// log axis, an invalid explicit range, or a drawing/IO failure.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    axes: Axes,
) -> Result<(), PlotError> {
    if series.is_empty() {
        return Err(PlotError::Empty {
            what: "series list".to_string(),
        });
    }
    for s in series {
        if s.points.is_empty() {
            return Err(PlotError::Empty {
                what: format!("series '{}'", s.label),
            });
        }
        let xs: Vec<f64> = s.points.iter().map(|p| p.0).collect();
        let ys: Vec<f64> = s.points.iter().map(|p| p.1).collect();
        check_values(|| format!("series '{}' x", s.label), &xs, axes.x_scale)?;
        check_values(|| format!("series '{}' y", s.label), &ys, axes.y_scale)?;
    }
    let all = || series.iter().flat_map(|s| s.points.iter());
    let x = axis_range("x", axes.x_range, axes.x_scale, all().map(|p| p.0))?;
    let y = axis_range("y", axes.y_range, axes.y_scale, all().map(|p| p.1))?;
    ensure_font()?;

    let root = BitMapBackend::new(path, CHART_SIZE).into_drawing_area();
    let labels = ChartLabels {
        title,
        x_label,
        y_label,
        legend: axes.legend,
        spans: (
            if axes.x_scale == Scale::Linear {
                x.1 - x.0
            } else {
                0.0
            },
            if axes.y_scale == Scale::Linear {
                y.1 - y.0
            } else {
                0.0
            },
        ),
    };
    let (xr, yr) = (x.0..x.1, y.0..y.1);
    let log_axis = |r: std::ops::Range<f64>| {
        let (bold, light) = log_ticks(r.start, r.end);
        r.log_scale().with_key_points(bold).with_light_points(light)
    };
    match (axes.x_scale, axes.y_scale) {
        (Scale::Linear, Scale::Linear) => draw_lines(&root, path, xr, yr, &labels, series),
        (Scale::Linear, Scale::Log) => draw_lines(&root, path, xr, log_axis(yr), &labels, series),
        (Scale::Log, Scale::Linear) => draw_lines(&root, path, log_axis(xr), yr, &labels, series),
        (Scale::Log, Scale::Log) => {
            draw_lines(&root, path, log_axis(xr), log_axis(yr), &labels, series)
        }
    }?;
    root.present().map_err(draw_err(path))
}

/// Ticks of a log axis over [lo, hi] (0 < lo < hi): labelled (bold) ticks at
/// 1 × 10^k over 3.5 decades or more, at 1, 2, 5 × 10^k over one decade or
/// more, otherwise at 1, 2, …, 9 × 10^k; the range ends are labelled when
/// fewer than two ticks fall inside. Light grid lines at the remaining
/// m × 10^k, m = 1…9, up to 6 decades.
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let decades = (hi / lo).log10();
    let bold_mantissas: &[u32] = if decades >= 3.5 {
        &[1]
    } else if decades >= 1.0 {
        &[1, 2, 5]
    } else {
        &[1, 2, 3, 4, 5, 6, 7, 8, 9]
    };
    let (mut bold, mut light) = (Vec::new(), Vec::new());
    let tol = 1e-9 * lo;
    for k in lo.log10().floor() as i32..=hi.log10().ceil() as i32 {
        for m in 1..=9u32 {
            let v = f64::from(m) * 10f64.powi(k);
            if v < lo - tol || v > hi + tol {
                continue;
            }
            if bold_mantissas.contains(&m) {
                bold.push(v);
            } else if decades <= 6.0 {
                light.push(v);
            }
        }
    }
    if bold.len() < 2 {
        bold = vec![lo, hi];
    }
    (bold, light)
}

struct ChartLabels<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    legend: LegendPosition,
    /// Spans of linear axes (0 for log axes), for [`fmt_tick`].
    spans: (f64, f64),
}

fn draw_lines<X, Y>(
    root: &Area<'_>,
    path: &Path,
    x: X,
    y: Y,
    labels: &ChartLabels<'_>,
    series: &[Series],
) -> Result<(), PlotError>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let err = draw_err(path);
    root.fill(&WHITE).map_err(&err)?;
    let mut chart = ChartBuilder::on(root)
        .caption(labels.title, (FONT, TITLE_SIZE))
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(x, y)
        .map_err(&err)?;
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let (sx, sy) = labels.spans;
    chart
        .configure_mesh()
        .x_desc(labels.x_label)
        .y_desc(labels.y_label)
        .x_labels(tick_count(pw))
        .y_labels(tick_count(ph))
        .x_label_formatter(&|v| fmt_tick(*v, sx))
        .y_label_formatter(&|v| fmt_tick(*v, sy))
        .label_style((FONT, LABEL_SIZE))
        .axis_desc_style((FONT, DESC_SIZE))
        .light_line_style(BLACK.mix(0.05))
        .draw()
        .map_err(&err)?;
    for (k, s) in series.iter().enumerate() {
        let colour = series_colour(k);
        let line = colour.stroke_width(2);
        let dot = colour.filled();
        let pts = s.points.iter().copied();
        match s.style {
            SeriesStyle::Line => {
                chart
                    .draw_series(LineSeries::new(pts, line))
                    .map_err(&err)?
                    .label(&s.label)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], line));
            }
            SeriesStyle::Points => {
                chart
                    .draw_series(pts.map(|p| Circle::new(p, 4, dot)))
                    .map_err(&err)?
                    .label(&s.label)
                    .legend(move |(x, y)| Circle::new((x + 12, y), 4, dot));
            }
            SeriesStyle::LineAndPoints => {
                chart
                    .draw_series(LineSeries::new(pts.clone(), line))
                    .map_err(&err)?;
                chart
                    .draw_series(pts.map(|p| Circle::new(p, 4, dot)))
                    .map_err(&err)?
                    .label(&s.label)
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new([(0, 0), (24, 0)], line)
                            + Circle::new((12, 0), 4, dot)
                    });
            }
        }
    }
    let position = match labels.legend {
        LegendPosition::UpperLeft => SeriesLabelPosition::UpperLeft,
        LegendPosition::UpperRight => SeriesLabelPosition::UpperRight,
        LegendPosition::LowerLeft => SeriesLabelPosition::LowerLeft,
        LegendPosition::LowerRight => SeriesLabelPosition::LowerRight,
    };
    chart
        .configure_series_labels()
        .position(position)
        .margin(12)
        .legend_area_size(32)
        .label_font((FONT, LABEL_SIZE))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.5))
        .draw()
        .map_err(&err)
}

/// A drawing area of the bitmap backend, in pixel coordinates.
type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// Result of a plotters call on the bitmap backend.
type DrawResult<'a, T> =
    Result<T, DrawingAreaErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>>;
/// A chart with linear f64 axes on the bitmap backend.
type LinearChart<'a, 'b> =
    ChartContext<'b, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Width of the colour-bar panel of a [`particle_field`], pixels.
const BAR_PANEL: u32 = 160;

/// Splits a particle-field image into the main panel and the colour-bar
/// panel, below the title.
fn field_panels<'a>(root: &Area<'a>, title: &str) -> DrawResult<'a, (Area<'a>, Area<'a>)> {
    let body = root.margin(8, 0, 0, 0).titled(title, (FONT, TITLE_SIZE))?;
    let width = body.dim_in_pixel().0;
    Ok(body.split_horizontally(width.saturating_sub(BAR_PANEL)))
}

fn field_chart<'a, 'b>(
    area: &'b Area<'a>,
    x: (f64, f64),
    y: (f64, f64),
) -> DrawResult<'a, LinearChart<'a, 'b>> {
    ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
}

/// Draws particles at (`xs`, `ys`) (m) as small filled circles coloured by
/// `values` with the [`viridis`] colormap, from the smallest value (dark
/// purple) to the largest (yellow), with a colour bar labelled
/// `value_label` whose ends state the minimum and maximum. Axes are
/// labelled x (m) and y (m); ranges follow the particles with a 5 % margin.
///
/// The image is [`FIELD_WIDTH`] (900) px wide. Its height is 600 px, or,
/// with `equal_aspect`, chosen within [`FIELD_HEIGHT_RANGE`] so that one
/// metre spans the same number of pixels on both axes (one range is widened
/// when the domain does not fit). The circle radius (1–6 px) follows the
/// mean particle spacing on screen. A constant field is drawn in the middle
/// colour.
///
/// # Errors
/// Empty or mismatched inputs, a NaN or infinite coordinate or value, or a
/// drawing/IO failure.
pub fn particle_field(
    path: &Path,
    title: &str,
    xs: &[f64],
    ys: &[f64],
    values: &[f64],
    value_label: &str,
    equal_aspect: bool,
) -> Result<(), PlotError> {
    if xs.is_empty() {
        return Err(PlotError::Empty {
            what: "particle field".to_string(),
        });
    }
    if xs.len() != ys.len() || xs.len() != values.len() {
        return Err(PlotError::LengthMismatch {
            xs: xs.len(),
            ys: ys.len(),
            values: values.len(),
        });
    }
    check_values(|| "particle x".to_string(), xs, Scale::Linear)?;
    check_values(|| "particle y".to_string(), ys, Scale::Linear)?;
    check_values(|| format!("particle {value_label}"), values, Scale::Linear)?;
    ensure_font()?;
    let err = draw_err(path);

    let mut x = auto_range(xs.iter().copied(), Scale::Linear);
    let mut y = auto_range(ys.iter().copied(), Scale::Linear);
    let mut height = CHART_SIZE.1;
    if equal_aspect {
        // Measure the fixed vertical overhead (title, margins, labels) on a
        // scratch buffer, then choose the height that fits the domain.
        let mut scratch = vec![0u8; (FIELD_WIDTH * height * 3) as usize];
        let trial =
            BitMapBackend::with_buffer(&mut scratch, (FIELD_WIDTH, height)).into_drawing_area();
        let (main, _) = field_panels(&trial, title).map_err(&err)?;
        let chart = field_chart(&main, x, y).map_err(&err)?;
        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        let wanted = f64::from(pw) * (y.1 - y.0) / (x.1 - x.0);
        let overhead = f64::from(height - ph);
        height = (wanted + overhead).round().clamp(
            f64::from(FIELD_HEIGHT_RANGE.0),
            f64::from(FIELD_HEIGHT_RANGE.1),
        ) as u32;
    }

    let root = BitMapBackend::new(path, (FIELD_WIDTH, height)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let (main, bar) = field_panels(&root, title).map_err(&err)?;
    if equal_aspect {
        let (pw, ph) = field_chart(&main, x, y)
            .map_err(&err)?
            .plotting_area()
            .dim_in_pixel();
        let per_px = ((x.1 - x.0) / f64::from(pw)).max((y.1 - y.0) / f64::from(ph));
        let widen = |r: (f64, f64), px: u32| {
            let half = 0.5 * per_px * f64::from(px);
            let mid = 0.5 * (r.0 + r.1);
            (mid - half, mid + half)
        };
        x = widen(x, pw);
        y = widen(y, ph);
    }
    let mut chart = field_chart(&main, x, y).map_err(&err)?;
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .x_labels(tick_count(pw))
        .y_labels(tick_count(ph))
        .x_label_formatter(&|v| fmt_tick(*v, x.1 - x.0))
        .y_label_formatter(&|v| fmt_tick(*v, y.1 - y.0))
        .label_style((FONT, LABEL_SIZE))
        .axis_desc_style((FONT, DESC_SIZE))
        .light_line_style(BLACK.mix(0.04))
        .bold_line_style(BLACK.mix(0.12))
        .draw()
        .map_err(&err)?;

    let (vmin, vmax) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let t_of = |v: f64| {
        if vmax > vmin {
            (v - vmin) / (vmax - vmin)
        } else {
            0.5
        }
    };
    let radius = particle_radius(xs, ys, &chart);
    chart
        .draw_series(
            xs.iter().zip(ys).zip(values).map(|((&px, &py), &v)| {
                Circle::new((px, py), radius, rgb(viridis(t_of(v))).filled())
            }),
        )
        .map_err(&err)?;

    colour_bar(&root, &bar, vmin, vmax, value_label).map_err(&err)?;
    root.present().map_err(&err)
}

/// Circle radius in pixels: 0.4 × the mean particle spacing on screen,
/// estimated as sqrt(bounding-box area / N), within 1–6 px.
fn particle_radius(xs: &[f64], ys: &[f64], chart: &LinearChart<'_, '_>) -> u32 {
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let (xr, yr) = (chart.x_range(), chart.y_range());
    let sx = f64::from(pw) / (xr.end - xr.start);
    let sy = f64::from(ph) / (yr.end - yr.start);
    let span = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
                (lo.min(a), hi.max(a))
            });
        hi - lo
    };
    let (wx, wy) = (span(xs) * sx, span(ys) * sy);
    let n = xs.len() as f64;
    let spacing = if wx > 0.0 && wy > 0.0 {
        (wx * wy / n).sqrt()
    } else {
        (wx + wy) / n
    };
    (0.4 * spacing).round().clamp(1.0, 6.0) as u32
}

fn colour_bar<'a>(
    root: &Area<'a>,
    bar: &Area<'a>,
    vmin: f64,
    vmax: f64,
    value_label: &str,
) -> DrawResult<'a, ()> {
    let (lo, hi) = if vmax > vmin {
        (vmin, vmax)
    } else {
        auto_range([vmin].into_iter(), Scale::Linear)
    };
    let mut chart = ChartBuilder::on(bar)
        .margin_top(40)
        .margin_left(10)
        .margin_right(10)
        .x_label_area_size(50)
        .right_y_label_area_size(90)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    let bar_px = chart.plotting_area().dim_in_pixel().1;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(value_label)
        .y_labels(tick_count(bar_px))
        .y_label_formatter(&|v| fmt_tick(*v, hi - lo))
        .label_style((FONT, LABEL_SIZE))
        .axis_desc_style((FONT, DESC_SIZE))
        .draw()?;
    const STEPS: usize = 256;
    chart.draw_series((0..STEPS).map(|k| {
        let (a, b) = (k as f64 / STEPS as f64, (k + 1) as f64 / STEPS as f64);
        let colour = if vmax > vmin {
            viridis(0.5 * (a + b))
        } else {
            viridis(0.5)
        };
        Rectangle::new(
            [(0.0, lo + a * (hi - lo)), (1.0, lo + b * (hi - lo))],
            rgb(colour).filled(),
        )
    }))?;
    let (px, py) = chart.plotting_area().get_pixel_range();
    let centre = (px.start + px.end) / 2;
    let style = TextStyle::from((FONT, LABEL_SIZE).into_font()).color(&BLACK);
    root.draw(&Text::new(
        format!("max {}", fmt_sig(vmax, 5)),
        (centre, py.start - 8),
        style.pos(Pos::new(HPos::Center, VPos::Bottom)),
    ))?;
    root.draw(&Text::new(
        format!("min {}", fmt_sig(vmin, 5)),
        (centre, py.end + 8),
        style.pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// A fresh directory under the system temp dir for this test; remove it
    /// with [`clean`] (kept when `MPS_VERIFY_KEEP_TEST_PLOTS` is set, to look
    /// at the pictures).
    fn temp_dir(test: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("mps-verify-plot-{}-{test}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn clean(dir: &Path) {
        if std::env::var_os("MPS_VERIFY_KEEP_TEST_PLOTS").is_none() {
            std::fs::remove_dir_all(dir).unwrap();
        }
    }

    /// Decodes the PNG, checks its size and that it is not one colour;
    /// returns the number of distinct colours.
    fn check_png(path: &Path, size: (u32, u32)) -> usize {
        let img = image::open(path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .to_rgb8();
        assert_eq!(img.dimensions(), size, "{}", path.display());
        let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        colours.sort_unstable();
        colours.dedup();
        assert!(colours.len() > 1, "{} is a single colour", path.display());
        colours.len()
    }

    fn count_pixels(path: &Path, colour: [u8; 3]) -> usize {
        let img = image::open(path).unwrap().to_rgb8();
        img.pixels().filter(|p| p.0 == colour).count()
    }

    #[test]
    fn viridis_hits_its_stops_and_clamps() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(0.5), [38, 130, 142]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        // Halfway between the last two stops.
        assert_eq!(viridis(15.0 / 16.0), [182, 219, 63]);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(fmt_tick(0.30000000000000004, 1.0), "0.3");
        assert_eq!(fmt_tick(-0.0, 1.0), "0");
        assert_eq!(fmt_tick(1.1102e-16, 1.7), "0");
        assert_eq!(fmt_tick(1500.0, 1e4), "1500");
        assert_eq!(fmt_tick(2.5e-5, 0.0), "2.5e-5");
        assert_eq!(fmt_sig(4905.123, 4), "4905");
        assert_eq!(fmt_sig(123456.0, 4), "1.235e5");
    }

    #[test]
    fn auto_ranges_have_margins_and_log_ranges_have_a_decade() {
        let (lo, hi) = auto_range([1.0, 3.0].into_iter(), Scale::Linear);
        assert!((lo - 0.9).abs() < 1e-12 && (hi - 3.1).abs() < 1e-12);
        assert_eq!(auto_range([0.0].into_iter(), Scale::Linear), (-1.0, 1.0));
        let (lo, hi) = auto_range([0.02, 0.08].into_iter(), Scale::Log);
        assert!(
            (lo - 0.01).abs() < 1e-12 && (hi - 0.1).abs() < 1e-12,
            "{lo} {hi}"
        );
        let (lo, hi) = auto_range([1e-4, 1e-2].into_iter(), Scale::Log);
        assert!((lo - 10f64.powf(-4.1)).abs() < 1e-12 && (hi - 10f64.powf(-1.9)).abs() < 1e-12);
    }

    #[test]
    fn line_chart_writes_a_png_with_every_series_colour() {
        let dir = temp_dir("line");
        let path = dir.join("runup.png");
        let theory: Vec<(f64, f64)> = (0..=30)
            .map(|i| {
                let e = 0.3 + 0.01 * f64::from(i);
                (e, 2.0 * e + 0.5 * e * e)
            })
            .collect();
        let data: Vec<(f64, f64)> = crate::reference::RunupData::embedded()
            .in_range(0.29, 0.61)
            .iter()
            .map(|p| (p.h_over_h, p.r_over_h))
            .collect();
        let model = vec![(0.3, 0.70), (0.4, 0.98), (0.5, 1.27), (0.6, 1.62)];
        let series = [
            Series::line("theory", theory),
            Series::points("Chan & Street (1970)", data),
            Series::line_and_points("MPS, l0 = 0.05 m", model),
        ];
        line_chart(
            &path,
            "Run-up on a vertical wall",
            "H/h",
            "R/h",
            &series,
            Axes::linear(),
        )
        .unwrap();
        assert!(check_png(&path, CHART_SIZE) > 10);
        for (k, &(r, g, b)) in PALETTE.iter().enumerate().take(series.len()) {
            assert!(count_pixels(&path, [r, g, b]) > 20, "series {k} not drawn");
        }
        clean(&dir);
    }

    #[test]
    fn log_log_chart_writes_a_png() {
        let dir = temp_dir("loglog");
        let path = dir.join("convergence.png");
        let h = [0.1, 0.05, 0.025, 0.0125];
        let err: Vec<(f64, f64)> = h.iter().map(|&h| (h, 0.3 * h * h)).collect();
        let slope: Vec<(f64, f64)> = h.iter().map(|&h| (h, 0.6 * h * h)).collect();
        let series = [
            Series::line_and_points("crest height error", err),
            Series::line("slope 2", slope),
        ];
        let axes = Axes::log_log().with_legend(LegendPosition::LowerRight);
        line_chart(&path, "Convergence", "l0 (m)", "error (m)", &series, axes).unwrap();
        check_png(&path, CHART_SIZE);
        clean(&dir);
    }

    #[test]
    fn log_ticks_follow_the_span_in_decades() {
        let close = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12 * y)
        };
        let (bold, light) = log_ticks(0.012, 0.1);
        assert!(
            close(
                &bold,
                &[0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.1]
            ),
            "{bold:?}"
        );
        assert!(light.is_empty(), "{light:?}");
        let (bold, light) = log_ticks(1e-3, 0.5);
        assert!(
            close(&bold, &[1e-3, 2e-3, 5e-3, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5]),
            "{bold:?}"
        );
        assert_eq!(light.len(), 6 + 6 + 2);
        let (bold, light) = log_ticks(1e-6, 1.0);
        assert_eq!(bold.len(), 7);
        assert_eq!(light.len(), 6 * 8);
        assert_eq!(log_ticks(2.1, 2.9).0, vec![2.1, 2.9]);
    }

    #[test]
    fn line_chart_rejects_bad_data() {
        let dir = temp_dir("bad");
        let path = dir.join("never.png");
        let axes = Axes::linear();
        assert!(matches!(
            line_chart(&path, "t", "x", "y", &[], axes),
            Err(PlotError::Empty { .. })
        ));
        let empty = [Series::line("a", vec![])];
        assert!(matches!(
            line_chart(&path, "t", "x", "y", &empty, axes),
            Err(PlotError::Empty { .. })
        ));
        let nan = [Series::line("a", vec![(0.0, 1.0), (1.0, f64::NAN)])];
        let e = line_chart(&path, "t", "x", "y", &nan, axes).unwrap_err();
        assert!(matches!(e, PlotError::NonFinite { index: 1, .. }), "{e}");
        assert!(e.to_string().contains("series 'a' y"), "{e}");
        let zero = [Series::line("a", vec![(0.0, 1.0), (1.0, 2.0)])];
        assert!(matches!(
            line_chart(&path, "t", "x", "y", &zero, Axes::log_log()),
            Err(PlotError::NonPositive { index: 0, .. })
        ));
        assert!(matches!(
            line_chart(&path, "t", "x", "y", &zero, axes.with_x_range(1.0, 0.0)),
            Err(PlotError::InvalidRange { axis: "x", .. })
        ));
        assert!(!path.exists());
        clean(&dir);
    }

    /// A still-water tank with a hydrostatic pressure field.
    fn tank(nx: usize, ny: usize, l0: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut xs, mut ys, mut ps) = (vec![], vec![], vec![]);
        let depth = l0 * (ny - 1) as f64;
        for i in 0..nx {
            for j in 0..ny {
                let y = l0 * j as f64;
                xs.push(l0 * i as f64);
                ys.push(y);
                ps.push(1000.0 * 9.81 * (depth - y));
            }
        }
        (xs, ys, ps)
    }

    #[test]
    fn particle_field_writes_a_png_with_a_colour_bar() {
        let dir = temp_dir("field");
        let (xs, ys, ps) = tank(60, 20, 0.05);
        let path = dir.join("pressure.png");
        particle_field(
            &path,
            "Hydrostatic pressure",
            &xs,
            &ys,
            &ps,
            "p (Pa)",
            false,
        )
        .unwrap();
        assert!(check_png(&path, (FIELD_WIDTH, 600)) > 50);
        // Both ends of the colormap appear (deepest and surface particles).
        assert!(count_pixels(&path, viridis(0.0)) > 20);
        assert!(count_pixels(&path, viridis(1.0)) > 20);
        clean(&dir);
    }

    #[test]
    fn equal_aspect_fits_the_height_to_the_domain() {
        let dir = temp_dir("aspect");
        // A 7.5 m by 0.5 m channel: the height shrinks to its minimum.
        let (xs, ys, ps) = tank(151, 11, 0.05);
        let path = dir.join("channel.png");
        particle_field(&path, "Channel", &xs, &ys, &ps, "p (Pa)", true).unwrap();
        check_png(&path, (FIELD_WIDTH, FIELD_HEIGHT_RANGE.0));
        // A 3 m by 1.5 m tank: the height follows the aspect ratio.
        let (xs, ys, ps) = tank(61, 31, 0.05);
        let path = dir.join("tank.png");
        particle_field(&path, "Tank", &xs, &ys, &ps, "p (Pa)", true).unwrap();
        let img = image::open(&path).unwrap();
        let h = img.height();
        assert!(h > 400 && h < 600, "height {h}");
        // A constant field is allowed and drawn.
        let zeros = vec![0.0; xs.len()];
        let path = dir.join("constant.png");
        particle_field(&path, "Constant", &xs, &ys, &zeros, "p (Pa)", true).unwrap();
        assert!(count_pixels(&path, viridis(0.5)) > 100);
        clean(&dir);
    }

    #[test]
    fn particle_field_rejects_nan_and_bad_lengths() {
        let dir = temp_dir("field-bad");
        let path = dir.join("never.png");
        let e = particle_field(
            &path,
            "t",
            &[0.0, 1.0],
            &[0.0, 1.0],
            &[1.0, f64::NAN],
            "p",
            false,
        )
        .unwrap_err();
        assert!(matches!(e, PlotError::NonFinite { index: 1, .. }), "{e}");
        assert!(e.to_string().contains("particle p"), "{e}");
        assert!(matches!(
            particle_field(&path, "t", &[0.0], &[0.0, 1.0], &[1.0], "p", false),
            Err(PlotError::LengthMismatch { .. })
        ));
        assert!(matches!(
            particle_field(&path, "t", &[], &[], &[], "p", false),
            Err(PlotError::Empty { .. })
        ));
        assert!(!path.exists());
        clean(&dir);
    }
}
