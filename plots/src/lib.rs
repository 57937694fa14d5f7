//! PNG charts and CSV tables shared by every analysis and simulation output.
//!
//! Results in this crate write themselves the way ROSS results do (`result.write_png(..)`, `write_csv(..)`); this
//! module is the one place that knows plotters. Three chart kinds cover the project: [`line_chart`] (several
//! series of lines, dashed lines or markers against a common x axis: Campbell diagrams, time series, response
//! curves), [`orbit_plot`] (the same with equal axis scales centred on the origin: disc and damper orbits) and
//! [`bar_chart`] (grouped bars: control laws against metrics). The font is embedded (DejaVu Sans), so rendering
//! needs no system fonts. Non-finite samples are skipped rather than drawn or panicked on.

use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::OnceLock;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Why a chart or table could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("nothing to plot in `{0}`: every series is empty or non-finite")]
    NoData(String),
    #[error("column `{name}` has {got} rows, expected {expected}")]
    RaggedColumns { name: String, got: usize, expected: usize },
    #[error("{0} column names for {1} columns")]
    HeaderMismatch(usize, usize),
    #[error("cannot write {path}: {msg}")]
    Io { path: String, msg: String },
    #[error("drawing {path}: {msg}")]
    Draw { path: String, msg: String },
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Io { path: path.display().to_string(), msg: e.to_string() }
}
fn draw_err(path: &Path, e: impl std::fmt::Debug) -> PlotError {
    PlotError::Draw { path: path.display().to_string(), msg: format!("{e:?}") }
}

/// Whether `s` lies on one of `earlier` (same x samples, y within `tol` on the drawn axis) over at least a fifth
/// of its points, so that drawing it solid would hide that series there.
fn covers_earlier(earlier: &[Series], s: &Series, tol: f64, ty: impl Fn(f64) -> Option<f64>) -> bool {
    earlier.iter().filter(|e| e.style != SeriesStyle::Points && e.x == s.x && e.y.len() == s.y.len()).any(|e| {
        let same =
            e.y.iter()
                .zip(&s.y)
                .filter(|(a, b)| matches!((ty(**a), ty(**b)), (Some(a), Some(b)) if (a - b).abs() <= tol))
                .count();
        !s.y.is_empty() && 5 * same >= s.y.len()
    })
}

/// Register the embedded font once per process (plotters' ab_glyph backend has no system font lookup).
fn ensure_font() -> Result<(), PlotError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok()
            && plotters::style::register_font(FAMILY, FontStyle::Bold, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Draw { path: String::new(), msg: "embedded font failed to load".into() })
    }
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    Line,
    Dashed,
    /// Markers only (e.g. critical speeds on a Campbell diagram, scattered samples).
    Points,
}

/// One named data series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub style: SeriesStyle,
    /// Palette index; `None` picks the series' position in the chart.
    pub color: Option<usize>,
}

impl Series {
    pub fn line(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series { label: label.into(), x, y, style: SeriesStyle::Line, color: None }
    }
    pub fn dashed(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series { label: label.into(), x, y, style: SeriesStyle::Dashed, color: None }
    }
    pub fn points(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series { label: label.into(), x, y, style: SeriesStyle::Points, color: None }
    }
    /// Use palette colour `index` (several series can share a colour, e.g. the branches of one mode).
    pub fn with_color(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }
    fn finite_points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.x.iter().zip(&self.y).map(|(&x, &y)| (x, y)).filter(|(x, y)| x.is_finite() && y.is_finite())
    }
}

/// A chart: titles, series and optional fixed axis ranges. Empty labels hide the legend entry of a series.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub width_px: u32,
    pub height_px: u32,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Text, reference lines and shapes drawn over the series (in data coordinates).
    pub marks: Vec<Mark>,
    /// Logarithmic y axis (decades labelled; non-positive samples are skipped).
    pub log_y: bool,
    /// Where the legend goes; [`Legend::Right`] (the default) keeps it beside the data so it hides none.
    pub legend: Legend,
}

/// Legend placement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    /// A panel right of the plotting area: never covers data.
    Right,
    /// Inside the plotting area, upper right.
    Inside,
    /// No legend.
    Hidden,
}

/// Annotations in data coordinates. `color` is a palette index (`None`: black).
#[derive(Debug, Clone, PartialEq)]
pub enum Mark {
    /// Text whose top-left corner sits `offset_px` from the point `(x, y)`, with a small dot at the point when
    /// `dot` is set.
    Text { x: f64, y: f64, text: String, offset_px: (i32, i32), dot: bool, color: Option<usize> },
    /// A dashed vertical line across the plot, its label at the top.
    VLine { x: f64, label: String, color: Option<usize> },
    /// A dashed horizontal line across the plot, its label above its left end.
    HLine { y: f64, label: String, color: Option<usize> },
    /// A rectangle (filled or outlined) with an optional grey level instead of a palette colour.
    Rect { x0: f64, y0: f64, x1: f64, y1: f64, color: Option<usize>, grey: Option<u8>, filled: bool },
}

impl Chart {
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            width_px: 1000,
            height_px: 700,
            x_range: None,
            y_range: None,
            marks: Vec::new(),
            log_y: false,
            legend: Legend::Right,
        }
    }
    pub fn mark(mut self, m: Mark) -> Self {
        self.marks.push(m);
        self
    }
    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }
    pub fn legend(mut self, legend: Legend) -> Self {
        self.legend = legend;
        self
    }
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
    pub fn push(&mut self, s: Series) {
        self.series.push(s);
    }
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    pub fn size(mut self, width_px: u32, height_px: u32) -> Self {
        self.width_px = width_px;
        self.height_px = height_px;
        self
    }

    /// The plotted y of a value: itself, or its log10 on a log axis (`None` where not drawable).
    fn ty(&self, y: f64) -> Option<f64> {
        if !y.is_finite() {
            None
        } else if self.log_y {
            (y > 0.0).then(|| y.log10())
        } else {
            Some(y)
        }
    }

    /// Data bounds over all finite samples, `None` when there are none.
    fn bounds(&self) -> Option<((f64, f64), (f64, f64))> {
        let mut b: Option<((f64, f64), (f64, f64))> = None;
        let pts = self.series.iter().flat_map(Series::finite_points).filter_map(|(x, y)| Some((x, self.ty(y)?)));
        for (x, y) in pts {
            b = Some(match b {
                None => ((x, x), (y, y)),
                Some(((x0, x1), (y0, y1))) => ((x0.min(x), x1.max(x)), (y0.min(y), y1.max(y))),
            });
        }
        b
    }
}

/// Widen a degenerate or reversed range and add a small margin so that lines do not sit on the frame.
fn padded((lo, hi): (f64, f64), margin: f64) -> (f64, f64) {
    let (lo, hi) = if hi > lo { (lo, hi) } else { (lo.min(hi), lo.max(hi)) };
    let span = hi - lo;
    if span <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
        (lo - d, hi + d)
    } else {
        (lo - margin * span, hi + margin * span)
    }
}

fn color(i: usize) -> RGBColor {
    // a fixed, print-friendly palette (tab10); Palette99 is used beyond it
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    if i < TAB10.len() {
        let (r, g, b) = TAB10[i];
        RGBColor(r, g, b)
    } else {
        let c = Palette99::pick(i).to_rgba();
        RGBColor(c.0, c.1, c.2)
    }
}

type Area<'b> = DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>;

type XyChart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn xy_frame<'a, 'b>(
    area: &'a Area<'b>,
    path: &Path,
    chart: &Chart,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<XyChart<'a, 'b>, PlotError> {
    ChartBuilder::on(area)
        .caption(&chart.title, (FAMILY, 22))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(|e| draw_err(path, e))
}

/// The axis ranges and the plotting area (pixels) a chart was drawn with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub area_px: (u32, u32),
}

/// `(x, y)` widened about their centres so that one unit is the same number of pixels on both axes.
fn equal_scale(x: (f64, f64), y: (f64, f64), (w, h): (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let (sx, sy) = ((x.1 - x.0) / w, (y.1 - y.0) / h);
    let widen = |r: (f64, f64), half: f64| {
        let c = 0.5 * (r.0 + r.1);
        (c - half, c + half)
    };
    if sx < sy {
        (widen(x, 0.5 * sy * w), y)
    } else {
        (x, widen(y, 0.5 * sx * h))
    }
}

/// Width of the legend panel right of the plot (0 without one): room for the longest label at 15 px.
pub fn legend_width_px(chart: &Chart) -> u32 {
    let longest = chart.series.iter().map(|s| s.label.chars().count()).max().unwrap_or(0);
    if chart.legend != Legend::Right || longest == 0 {
        return 0;
    }
    (45 + 8 * longest as u32).min(chart.width_px * 45 / 100)
}

/// A decade label of a log axis: `0.01`, `1`, `1000`, `1e6`.
fn decade_label(v: f64) -> String {
    let n = v.round();
    if (v - n).abs() > 1e-6 {
        return String::new();
    }
    let n = n as i32;
    if (-3..=4).contains(&n) {
        format!("{}", 10f64.powi(n))
    } else {
        format!("1e{n}")
    }
}

fn mark_color(c: Option<usize>) -> RGBColor {
    c.map_or(BLACK, color)
}

/// Draw `chart` into `area` with the given (already transformed) axis ranges; `legend_w` px on the right hold
/// the legend. `same_scale`: widen the ranges so that both axes have the same units per pixel.
fn draw_into(
    area: &Area<'_>,
    path: &Path,
    chart: &Chart,
    x: (f64, f64),
    y: (f64, f64),
    same_scale: bool,
    legend_w: u32,
) -> Result<Frame, PlotError> {
    let (w, _) = area.dim_in_pixel();
    let (plot_area, legend_area) = if legend_w > 0 {
        let (a, b) = area.split_horizontally(w.saturating_sub(legend_w));
        (a, Some(b))
    } else {
        (area.clone(), None)
    };
    let (x, y) = if same_scale {
        // the plotting area is known only once the labels are laid out: measure it, then set the ranges
        let dims = xy_frame(&plot_area, path, chart, x, y)?.plotting_area().dim_in_pixel();
        plot_area.fill(&WHITE).map_err(|e| draw_err(path, e))?;
        equal_scale(x, y, dims)
    } else {
        (x, y)
    };
    let mut cc = xy_frame(&plot_area, path, chart, x, y)?;
    let frame = Frame { x, y, area_px: cc.plotting_area().dim_in_pixel() };
    let log_y = chart.log_y;
    let y_fmt = move |v: &f64| if log_y { decade_label(*v) } else { format!("{v}") };
    let (pw, ph) = frame.area_px;
    let mut mesh = cc.configure_mesh();
    mesh.x_labels((pw / 80).clamp(3, 12) as usize)
        .y_labels((ph / 45).clamp(3, 12) as usize)
        .x_desc(chart.x_label.as_str())
        .y_desc(chart.y_label.as_str())
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .light_line_style(RGBColor(235, 235, 235));
    if log_y {
        mesh.y_label_formatter(&y_fmt).y_labels(((y.1 - y.0).ceil() as usize * 2 + 1).clamp(3, 40));
    }
    mesh.draw().map_err(|e| draw_err(path, e))?;
    let ty = |v: f64| chart.ty(v);
    for m in &chart.marks {
        let res = match m {
            Mark::Rect { x0, y0, x1, y1, color: c, grey, filled } => {
                let (Some(a), Some(b)) = (ty(*y0), ty(*y1)) else { continue };
                let c = grey.map_or(mark_color(*c), |g| RGBColor(g, g, g));
                let style = if *filled { c.filled() } else { c.stroke_width(2) };
                cc.draw_series(std::iter::once(Rectangle::new([(*x0, a), (*x1, b)], style))).map(|_| ())
            }
            _ => Ok(()),
        };
        res.map_err(|e| draw_err(path, e))?;
    }
    let mut legend: Vec<(String, SeriesStyle, RGBColor)> = Vec::new();
    let y_span = (y.1 - y.0).abs();
    for (i, s) in chart.series.iter().enumerate() {
        let c = color(s.color.unwrap_or(i));
        // a line drawn over an earlier one would hide it: drawn dashed, the earlier one shows in the gaps
        let mut s = s.clone();
        if s.style == SeriesStyle::Line && covers_earlier(&chart.series[..i], &s, 0.004 * y_span, |v| chart.ty(v)) {
            s.style = SeriesStyle::Dashed;
        }
        let s = &s;
        // on a log axis, samples below the range are left out rather than drawn along its lower edge
        let pts: Vec<(f64, f64)> = s
            .finite_points()
            .filter_map(|(px, py)| Some((px, ty(py)?)))
            .filter(|&(_, py)| !log_y || py >= y.0)
            .collect();
        let anno = match s.style {
            SeriesStyle::Line => cc.draw_series(LineSeries::new(pts, c.stroke_width(2))),
            SeriesStyle::Dashed => cc.draw_series(DashedLineSeries::new(pts, 8, 5, c.stroke_width(2))),
            SeriesStyle::Points => cc.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, c.filled()))),
        }
        .map_err(|e| draw_err(path, e))?;
        if !s.label.is_empty() {
            match chart.legend {
                Legend::Inside => {
                    let style = s.style;
                    anno.label(s.label.as_str()).legend(move |(lx, ly)| match style {
                        SeriesStyle::Points => Circle::new((lx + 10, ly), 4, c.filled()).into_dyn(),
                        _ => PathElement::new(vec![(lx, ly), (lx + 20, ly)], c.stroke_width(2)).into_dyn(),
                    });
                }
                Legend::Right => legend.push((s.label.clone(), s.style, c)),
                Legend::Hidden => {}
            }
        }
    }
    for m in &chart.marks {
        let font = |c: RGBColor| (FAMILY, 14).into_font().color(&c);
        let res = match m {
            Mark::Text { x: px, y: py, text, offset_px, dot, color: c } => {
                let Some(py) = ty(*py) else { continue };
                let c = mark_color(*c);
                let e = EmptyElement::at((*px, py))
                    + Circle::new((0, 0), if *dot { 3 } else { 0 }, c.filled())
                    + Text::new(text.clone(), *offset_px, font(c));
                cc.draw_series(std::iter::once(e)).map(|_| ())
            }
            Mark::VLine { x: vx, label, color: c } => {
                let c = mark_color(*c);
                let line = DashedLineSeries::new(vec![(*vx, y.0), (*vx, y.1)], 6, 4, c.stroke_width(1));
                let t = EmptyElement::at((*vx, y.1)) + Text::new(label.clone(), (4, 4), font(c));
                cc.draw_series(line).map(|_| ()).and_then(|_| cc.draw_series(std::iter::once(t)).map(|_| ()))
            }
            Mark::HLine { y: hy, label, color: c } => {
                let Some(hy) = ty(*hy) else { continue };
                let c = mark_color(*c);
                let line = DashedLineSeries::new(vec![(x.0, hy), (x.1, hy)], 6, 4, c.stroke_width(2));
                let t = EmptyElement::at((x.0, hy)) + Text::new(label.clone(), (6, -18), font(c));
                cc.draw_series(line).map(|_| ()).and_then(|_| cc.draw_series(std::iter::once(t)).map(|_| ()))
            }
            Mark::Rect { .. } => Ok(()),
        };
        res.map_err(|e| draw_err(path, e))?;
    }
    if chart.legend == Legend::Inside && chart.series.iter().any(|s| !s.label.is_empty()) {
        cc.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 15))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| draw_err(path, e))?;
    }
    if let Some(la) = legend_area {
        // the panel starts level with the top of the plotting area (below the caption)
        let top = 15 + 40;
        for (k, (label, style, c)) in legend.iter().enumerate() {
            let ly = top + 22 * k as i32;
            let sample: DynElement<BitMapBackend<'_>, (i32, i32)> = match style {
                SeriesStyle::Points => Circle::new((15, ly), 4, c.filled()).into_dyn(),
                SeriesStyle::Dashed => {
                    PathElement::new(vec![(2, ly), (12, ly), (16, ly), (26, ly)], c.stroke_width(2)).into_dyn()
                }
                SeriesStyle::Line => PathElement::new(vec![(2, ly), (28, ly)], c.stroke_width(2)).into_dyn(),
            };
            la.draw(&sample).map_err(|e| draw_err(path, e))?;
            if *style == SeriesStyle::Dashed {
                la.draw(&PathElement::new(vec![(12, ly), (16, ly)], WHITE.stroke_width(3)))
                    .map_err(|e| draw_err(path, e))?;
            }
            la.draw(&Text::new(label.clone(), (36, ly - 8), (FAMILY, 15).into_font()))
                .map_err(|e| draw_err(path, e))?;
        }
    }
    Ok(frame)
}

/// The axis ranges of a chart (transformed for a log axis): the fixed ranges where set, else the data bounds.
/// An x range and a y range.
type Ranges = ((f64, f64), (f64, f64));

fn ranges(chart: &Chart) -> Result<Ranges, PlotError> {
    let fixed_y = chart.y_range.and_then(|(a, b)| Some((chart.ty(a)?, chart.ty(b)?)));
    if let (Some(x), Some(y)) = (chart.x_range, fixed_y) {
        // a drawing of marks only (e.g. a rotor drawing) needs no data
        if !chart.marks.is_empty() || chart.bounds().is_some() {
            return Ok((padded(x, 0.0), padded(y, 0.0)));
        }
    }
    let (bx, by) = chart.bounds().ok_or_else(|| PlotError::NoData(chart.title.clone()))?;
    let x = chart.x_range.map(|r| padded(r, 0.0)).unwrap_or_else(|| padded(bx, 0.0));
    let y = fixed_y.map(|r| padded(r, 0.0)).unwrap_or_else(|| padded(by, 0.05));
    Ok((x, y))
}

/// Draw `chart` as a PNG at `path` (parent directories are created). Axis ranges default to the data bounds.
pub fn line_chart(path: &Path, chart: &Chart) -> Result<(), PlotError> {
    stacked_charts(path, std::slice::from_ref(chart), &[1]).map(|_| ())
}

/// Several charts stacked vertically in one PNG (`weights`: relative heights), the width and height of the first
/// chart. Every panel gets the same legend width, so that panels sharing an x range line up (a Bode plot's
/// magnitude and phase, a mode shape over the rotor drawing). Returns the frame of each panel.
pub fn stacked_charts(path: &Path, charts: &[Chart], weights: &[u32]) -> Result<Vec<Frame>, PlotError> {
    ensure_font()?;
    let first = charts.first().ok_or_else(|| PlotError::NoData(path.display().to_string()))?;
    if weights.len() != charts.len() {
        return Err(PlotError::HeaderMismatch(weights.len(), charts.len()));
    }
    let all_ranges = charts.iter().map(ranges).collect::<Result<Vec<_>, _>>()?;
    let root = white_bitmap(path, first.width_px, first.height_px)?;
    let legend_w = charts.iter().map(legend_width_px).max().unwrap_or(0);
    let total: u32 = weights.iter().sum::<u32>().max(1);
    let mut frames = Vec::with_capacity(charts.len());
    let mut rest = root.clone();
    for (k, (chart, (x, y))) in charts.iter().zip(all_ranges).enumerate() {
        let area = if k + 1 == charts.len() {
            rest.clone()
        } else {
            let h = first.height_px * weights[k] / total;
            let (a, b) = rest.split_vertically(h);
            rest = b;
            a
        };
        frames.push(draw_into(&area, path, chart, x, y, false, legend_w)?);
    }
    root.present().map_err(|e| draw_err(path, e))?;
    Ok(frames)
}

/// Draw an orbit (y against x) centred on the origin with the same scale on both axes (a circle plots round: the
/// ranges are set from the plotting area once the labels are laid out). Returns the frame drawn.
pub fn orbit_plot(path: &Path, chart: &Chart) -> Result<Frame, PlotError> {
    let ((x0, x1), (y0, y1)) = chart.bounds().ok_or_else(|| PlotError::NoData(chart.title.clone()))?;
    let r = [x0, x1, y0, y1].iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let r = if r > 0.0 { 1.1 * r } else { 1.0 };
    equal_axes_plot(path, chart, (-r, r), (-r, r))
}

/// Draw `chart` over at least the ranges `x`, `y` with the same scale on both axes (widened to fill the square
/// plotting area), the legend beside it. Returns the frame drawn.
pub fn equal_axes_plot(path: &Path, chart: &Chart, x: (f64, f64), y: (f64, f64)) -> Result<Frame, PlotError> {
    ensure_font()?;
    let side = chart.width_px.max(chart.height_px).min(chart.width_px.min(chart.height_px).max(700));
    let sq = Chart { width_px: side + 60, height_px: side, ..chart.clone() };
    let legend_w = legend_width_px(&sq);
    let root = white_bitmap(path, side + 60 + legend_w, side)?;
    let frame = draw_into(&root, path, &sq, x, y, true, legend_w)?;
    root.present().map_err(|e| draw_err(path, e))?;
    Ok(frame)
}

/// Grouped bars: one group of bars per category, one bar colour per named group.
#[derive(Debug, Clone, PartialEq)]
pub struct BarChart {
    pub title: String,
    pub y_label: String,
    pub categories: Vec<String>,
    /// `(group name, one value per category)`.
    pub groups: Vec<(String, Vec<f64>)>,
    pub width_px: u32,
    pub height_px: u32,
}

impl BarChart {
    pub fn new(title: impl Into<String>, y_label: impl Into<String>, categories: Vec<String>) -> Self {
        BarChart {
            title: title.into(),
            y_label: y_label.into(),
            categories,
            groups: Vec::new(),
            width_px: 1000,
            height_px: 650,
        }
    }
    pub fn group(mut self, name: impl Into<String>, values: Vec<f64>) -> Self {
        self.groups.push((name.into(), values));
        self
    }
}

/// Draw a grouped bar chart as a PNG. Bars start at zero; negative values draw downwards.
pub fn bar_chart(path: &Path, chart: &BarChart) -> Result<(), PlotError> {
    ensure_font()?;
    let nc = chart.categories.len();
    for (name, v) in &chart.groups {
        if v.len() != nc {
            return Err(PlotError::RaggedColumns { name: name.clone(), got: v.len(), expected: nc });
        }
    }
    let vals = chart.groups.iter().flat_map(|(_, v)| v.iter().copied()).filter(|v| v.is_finite());
    let (lo, hi) = vals.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    if nc == 0
        || chart.groups.is_empty()
        || (lo == 0.0 && hi == 0.0 && chart.groups.iter().all(|(_, v)| v.iter().all(|x| !x.is_finite())))
    {
        return Err(PlotError::NoData(chart.title.clone()));
    }
    let (ylo, yhi) = padded((lo, hi), 0.08);
    let (ylo, yhi) = (if lo >= 0.0 { 0.0 } else { ylo }, if hi <= 0.0 { 0.0 } else { yhi });
    let root = white_bitmap(path, chart.width_px, chart.height_px)?;
    // the legend in a panel beside the bars (it hides none of them)
    let longest = chart.groups.iter().map(|(n, _)| n.chars().count()).max().unwrap_or(0) as u32;
    let legend_w = (45 + 8 * longest).min(chart.width_px * 3 / 10);
    let (left, legend_area) = root.split_horizontally(chart.width_px.saturating_sub(legend_w));
    // category labels that do not fit side by side go on two staggered rows
    let slot_px = f64::from(chart.width_px.saturating_sub(legend_w + 110)) / nc.max(1) as f64;
    let widest = chart.categories.iter().map(|c| c.chars().count()).max().unwrap_or(0) as f64 * 8.0;
    let staggered = widest > 0.95 * slot_px;
    let mut cc = ChartBuilder::on(&left)
        .caption(&chart.title, (FAMILY, 24))
        .margin(15)
        .x_label_area_size(if staggered { 70 } else { 50 })
        .y_label_area_size(80)
        .build_cartesian_2d(-0.5f64..(nc as f64 - 0.5), ylo..yhi)
        .map_err(|e| draw_err(path, e))?;
    cc.configure_mesh()
        .disable_x_mesh()
        .x_labels(nc.max(1))
        .x_label_formatter(&|_: &f64| String::new())
        .y_desc(chart.y_label.as_str())
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| draw_err(path, e))?;
    let ng = chart.groups.len() as f64;
    let w = 0.8 / ng;
    for (gi, (_, v)) in chart.groups.iter().enumerate() {
        let c = color(gi);
        let bars = v.iter().enumerate().filter(|(_, y)| y.is_finite()).map(|(ci, &y)| {
            let x0 = ci as f64 - 0.4 + gi as f64 * w;
            Rectangle::new([(x0, 0.0), (x0 + 0.95 * w, y)], c.filled())
        });
        cc.draw_series(bars).map_err(|e| draw_err(path, e))?;
    }
    for (i, name) in chart.categories.iter().enumerate() {
        let w = (name.chars().count() as f64 * 7.5 / 2.0) as i32;
        let dy = if staggered && i % 2 == 1 { 26 } else { 8 };
        let t = EmptyElement::at((i as f64, ylo)) + Text::new(name.clone(), (-w, dy), (FAMILY, 15).into_font());
        cc.draw_series(std::iter::once(t)).map_err(|e| draw_err(path, e))?;
    }
    for (gi, (name, _)) in chart.groups.iter().enumerate() {
        let ly = 55 + 22 * gi as i32;
        legend_area
            .draw(&Rectangle::new([(4, ly - 6), (22, ly + 6)], color(gi).filled()))
            .and_then(|_| legend_area.draw(&Text::new(name.clone(), (30, ly - 8), (FAMILY, 15).into_font())))
            .map_err(|e| draw_err(path, e))?;
    }
    root.present().map_err(|e| draw_err(path, e))?;
    Ok(())
}

/// Write equal-length numeric columns as CSV with a header row. Values use Rust's shortest round-trip format, so
/// the file reads back bit-exact.
pub fn write_csv(path: &Path, header: &[&str], columns: &[&[f64]]) -> Result<(), PlotError> {
    write_csv_labelled(path, &[], header, columns)
}

/// [`write_csv`] with leading text columns of one value each (`(name, value)`: the law, scenario or parameter
/// of a run), repeated on every row so that files of several runs concatenate into one long table. A value with
/// a comma or a quote is quoted.
pub fn write_csv_labelled(
    path: &Path,
    labels: &[(&str, &str)],
    header: &[&str],
    columns: &[&[f64]],
) -> Result<(), PlotError> {
    if header.len() != columns.len() {
        return Err(PlotError::HeaderMismatch(header.len(), columns.len()));
    }
    let rows = columns.first().map_or(0, |c| c.len());
    for (name, c) in header.iter().zip(columns) {
        if c.len() != rows {
            return Err(PlotError::RaggedColumns { name: name.to_string(), got: c.len(), expected: rows });
        }
    }
    let prefix: String = labels.iter().map(|(_, v)| format!("{},", quote(v))).collect();
    let mut out = String::with_capacity(rows * (columns.len() * 12 + prefix.len()) + 64);
    let names: Vec<&str> = labels.iter().map(|(n, _)| *n).chain(header.iter().copied()).collect();
    out.push_str(&names.join(","));
    out.push('\n');
    for r in 0..rows {
        out.push_str(&prefix);
        for (j, c) in columns.iter().enumerate() {
            if j > 0 {
                out.push(',');
            }
            out.push_str(&format!("{}", c[r]));
        }
        out.push('\n');
    }
    write_text(path, &out)
}

/// A CSV field: quoted when it holds a comma, a quote or a newline.
fn quote(v: &str) -> String {
    if v.contains([',', '"', '\n']) {
        format!("\"{}\"", v.replace('"', "\"\""))
    } else {
        v.to_string()
    }
}

/// A table of text cells as CSV (rows of a summary: names, verdicts and numbers formatted by the caller), every row
/// as long as the header.
pub fn write_table_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<(), PlotError> {
    let mut out = header.join(",");
    out.push('\n');
    for (i, r) in rows.iter().enumerate() {
        if r.len() != header.len() {
            return Err(PlotError::RaggedColumns { name: format!("row {i}"), got: r.len(), expected: header.len() });
        }
        out.push_str(&r.iter().map(|v| quote(v)).collect::<Vec<_>>().join(","));
        out.push('\n');
    }
    write_text(path, &out)
}

/// Create the parent directories of `path` (none for a bare file name).
fn create_parent_dir(path: &Path) -> Result<(), PlotError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| io_err(path, e))?;
    }
    Ok(())
}

/// A white bitmap canvas of the given size at `path`, its parent directories created.
fn white_bitmap(
    path: &Path,
    width_px: u32,
    height_px: u32,
) -> Result<DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>, PlotError> {
    create_parent_dir(path)?;
    let root = BitMapBackend::new(path, (width_px, height_px)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    Ok(root)
}

/// Write a text file (CSV with mixed text columns, JSON), creating parent directories.
pub fn write_text(path: &Path, text: &str) -> Result<(), PlotError> {
    create_parent_dir(path)?;
    std::fs::write(path, text).map_err(|e| io_err(path, e))
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_line_on_an_earlier_one_is_found_and_one_beside_it_is_not() {
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let a = Series::line("a", x.clone(), x.iter().map(|v| v * 2.0).collect());
        // equal to `a` on the last 20 of 50 points (40 %), 5 units off elsewhere
        let b =
            Series::line("b", x.clone(), x.iter().map(|v| if *v >= 30.0 { v * 2.0 } else { v * 2.0 + 5.0 }).collect());
        let c = Series::line("c", x.clone(), x.iter().map(|v| v * 2.0 + 1.0).collect());
        let id = |v: f64| Some(v);
        assert!(covers_earlier(std::slice::from_ref(&a), &b, 0.4, id));
        assert!(!covers_earlier(std::slice::from_ref(&a), &c, 0.4, id), "1 unit apart is beside it");
        assert!(covers_earlier(std::slice::from_ref(&a), &c, 1.5, id), "within a coarser tolerance");
        let other_x = Series::line("d", x.iter().map(|v| v + 0.5).collect(), a.y.clone());
        assert!(!covers_earlier(std::slice::from_ref(&a), &other_x, 0.4, id), "other samples are not compared");
    }

    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("host-sim-plot-{}-{name}", std::process::id()))
    }

    fn png_size(path: &Path) -> (u32, u32) {
        let b = std::fs::read(path).unwrap();
        assert_eq!(&b[1..4], b"PNG");
        (u32::from_be_bytes(b[16..20].try_into().unwrap()), u32::from_be_bytes(b[20..24].try_into().unwrap()))
    }

    #[test]
    fn line_orbit_and_bar_charts_render() {
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let s: Vec<f64> = t.iter().map(|t| (6.0 * t).sin()).collect();
        let c: Vec<f64> = t.iter().map(|t| (6.0 * t).cos()).collect();
        let mut nan = c.clone();
        nan[5] = f64::NAN;
        let chart = Chart::new("test", "t [s]", "y [-]")
            .with(Series::line("sin", t.clone(), s.clone()))
            .with(Series::dashed("cos", t.clone(), nan))
            .with(Series::points("", vec![0.5], vec![0.0]).with_color(3));
        let p = tmp("line.png");
        line_chart(&p, &chart).unwrap();
        assert_eq!(png_size(&p), (1000, 700));
        let p = tmp("orbit.png");
        let f = orbit_plot(&p, &Chart::new("orbit", "x [um]", "y [um]").with(Series::line("disc", c, s))).unwrap();
        let (w, h) = png_size(&p);
        assert_eq!(w, h + 60 + legend_width_px(&Chart::new("", "", "").with(Series::line("disc", vec![], vec![]))));
        // the same scale on both axes (units per pixel), and the whole unit circle inside both ranges
        let per_px = |r: (f64, f64), n: u32| (r.1 - r.0) / f64::from(n);
        let (sx, sy) = (per_px(f.x, f.area_px.0), per_px(f.y, f.area_px.1));
        assert!((sx - sy).abs() < 1e-9 * sx.max(sy), "x {sx} vs y {sy} per pixel ({f:?})");
        assert!(f.x.0 <= -1.0 && f.x.1 >= 1.0 && f.y.0 <= -1.0 && f.y.1 >= 1.0, "{f:?}");
        assert_ne!(f.area_px.0, f.area_px.1, "a non-square area, so the test sees the correction");
        let p = tmp("bar.png");
        let bc = BarChart::new("laws", "reduction [%]", vec!["PD".into(), "fuzzy".into()])
            .group("1000 rpm", vec![30.0, 45.0])
            .group("1180 rpm", vec![20.0, -5.0]);
        bar_chart(&p, &bc).unwrap();
        assert_eq!(png_size(&p), (1000, 650));
        // many long categories: staggered labels, same canvas
        let cats: Vec<String> = (0..15).map(|i| format!("const-{i}.5A")).collect();
        let bc = BarChart::new("crowded", "radius [um]", cats).group("max", (0..15).map(f64::from).collect());
        let p = tmp("bar-crowded.png");
        bar_chart(&p, &bc).unwrap();
        assert_eq!(png_size(&p), (1000, 650));
    }

    #[test]
    fn log_axis_marks_and_stacked_panels() {
        let x: Vec<f64> = (1..50).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| 10f64.powf(v / 10.0)).collect();
        let mag = Chart::new("bode", "speed [rpm]", "amplitude [um]")
            .with(Series::line("a long label for the legend panel", x.clone(), y.clone()))
            .with(Series::line("non-positive is skipped", vec![1.0, 2.0], vec![-1.0, 0.0]))
            .log_y()
            .mark(Mark::HLine { y: 100.0, label: "clearance".into(), color: Some(3) })
            .mark(Mark::VLine { x: 20.0, label: "critical".into(), color: None })
            .mark(Mark::Text { x: 20.0, y: 100.0, text: "1288 rpm".into(), offset_px: (5, 5), dot: true, color: None })
            .mark(Mark::Rect { x0: 1.0, y0: 1.0, x1: 2.0, y1: 10.0, color: None, grey: Some(128), filled: true });
        // log10 of the data: 0.1 .. 4.9 decades, padded
        let (_, (y0, y1)) = ranges(&mag).unwrap();
        assert!(y0 < 0.1 && y0 > -0.2 && y1 > 4.9 && y1 < 5.2, "{y0} {y1}");
        assert_eq!(decade_label(2.0), "100");
        assert_eq!(decade_label(2.5), "");
        assert_eq!(decade_label(-6.0), "1e-6");
        let phase = Chart::new("", "speed [rpm]", "phase [deg]").with(Series::line("short", x.clone(), x.clone()));
        let p = tmp("stacked.png");
        let frames = stacked_charts(&p, &[mag.clone(), phase], &[2, 1]).unwrap();
        assert_eq!(png_size(&p), (1000, 700));
        // both panels share the x pixel width (one legend width for all) and the first is taller
        assert_eq!(frames[0].area_px.0, frames[1].area_px.0);
        assert!(frames[0].area_px.1 > frames[1].area_px.1);
        // the legend is beside the data: the plotting area ends before the legend panel
        assert!(frames[0].area_px.0 + legend_width_px(&mag) <= 1000);
    }

    #[test]
    fn empty_and_ragged_inputs_are_errors() {
        let chart = Chart::new("empty", "x", "y").with(Series::line("nan", vec![f64::NAN], vec![1.0]));
        assert!(matches!(line_chart(&tmp("e.png"), &chart), Err(PlotError::NoData(_))));
        let bc = BarChart::new("b", "y", vec!["a".into()]).group("g", vec![1.0, 2.0]);
        assert!(matches!(bar_chart(&tmp("b.png"), &bc), Err(PlotError::RaggedColumns { .. })));
        assert!(matches!(
            write_csv(&tmp("r.csv"), &["a", "b"], &[&[1.0, 2.0], &[1.0]]),
            Err(PlotError::RaggedColumns { .. })
        ));
        assert!(matches!(write_csv(&tmp("h.csv"), &["a"], &[&[1.0], &[1.0]]), Err(PlotError::HeaderMismatch(1, 2))));
    }

    #[test]
    fn labelled_csv_repeats_the_labels_and_quotes() {
        let p = tmp("l.csv");
        write_csv_labelled(&p, &[("law", "fl"), ("note", "a,b")], &["time_s"], &[&[0.0, 0.5]]).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "law,note,time_s\nfl,\"a,b\",0\nfl,\"a,b\",0.5\n");
    }

    #[test]
    fn csv_round_trips_exactly() {
        let p = tmp("x.csv");
        let a = [0.1, 1.0 / 3.0, -2.5e-7];
        let b = [1.0, 2.0, f64::MAX];
        write_csv(&p, &["a", "b"], &[&a, &b]).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("a,b"));
        for (i, l) in lines.enumerate() {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v, vec![a[i], b[i]]);
        }
    }
}
