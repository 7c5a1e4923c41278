//! A figure as data (panels of series sharing an x axis), and its rendering to PNG
//! and SVG with plotters. Every plot of the project is one of these: the plots are
//! specified by what they show, drawn by one renderer.
//!
//! Text uses the bundled DejaVu Sans (data/fonts, Bitstream Vera licence) through
//! plotters' ab_glyph backend: no system font is needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::Error;
use crate::io::write_atomically;

static FONT: &[u8] = include_bytes!("../../data/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| ())
            .expect("the bundled font is a valid TrueType file");
    });
}

/// How a series is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Style {
    /// A polyline through the points.
    Line,
    /// A dot at each point.
    Markers,
    /// A vertical error bar (lo, hi) at each point.
    ErrorBars(Vec<(f64, f64)>),
    /// A large dot at each point (a place to find: a start, an end, a maneuver),
    /// with its tag beside it (none where the tag is empty).
    Marks(Vec<String>),
}

/// One data series.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend label (empty: not in the legend).
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
    /// Palette index.
    pub color: usize,
}

impl Series {
    /// A line.
    pub fn line(label: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Series {
            label: label.into(),
            points,
            style: Style::Line,
            color,
        }
    }

    /// Large dots with tags (`tags` empty: none).
    pub fn marks(label: &str, points: Vec<(f64, f64)>, tags: Vec<String>, color: usize) -> Self {
        Series {
            label: label.into(),
            points,
            style: Style::Marks(tags),
            color,
        }
    }

    /// Markers.
    pub fn markers(label: &str, points: Vec<(f64, f64)>, color: usize) -> Self {
        Series {
            label: label.into(),
            points,
            style: Style::Markers,
            color,
        }
    }
}

/// One panel: a y axis and what is drawn against it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Panel {
    /// y-axis title with unit.
    pub y_label: String,
    /// Series.
    pub series: Vec<Series>,
    /// Vertical lines (e.g. switch times), drawn dashed in a colour no series
    /// has, each tagged with its number (1, 2, ...) at the top.
    pub vlines: Vec<f64>,
    /// The legend's entry for the vertical lines and bands (e.g. "maneuver, 95 %
    /// interval"); empty: none.
    pub vlines_label: String,
    /// Vertical shaded bands [x0, x1] (e.g. ±1 sigma of a switch time).
    pub vbands: Vec<[f64; 2]>,
    /// Horizontal lines (e.g. zero).
    pub hlines: Vec<f64>,
    /// Draw the x axis's unit `aspect` times as long as the y axis's (1: equal
    /// axes, for a map in km; cos(latitude) for longitude against latitude): the
    /// ranges widen to fit. None: each axis fits its data.
    pub aspect: Option<f64>,
}

/// A figure: panels stacked vertically over one x axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// File name without extension (e.g. `altitude-vs-time`).
    pub name: String,
    /// Title.
    pub title: String,
    /// x-axis title with unit.
    pub x_label: String,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
}

/// The ranges `x` and `y` widened so that, drawn `plot_w` by `plot_h` pixels, a
/// unit of x is `aspect` times as long as a unit of y (each range keeps its
/// centre).
pub fn equal_scale(x: [f64; 2], y: [f64; 2], plot_w: f64, plot_h: f64, aspect: f64) -> [f64; 4] {
    let (xs, ys) = ((x[1] - x[0]).max(1e-12), (y[1] - y[0]).max(1e-12));
    // Pixels per unit: plot_w / xs for x, plot_h / ys for y; want px_x = aspect px_y.
    let (mut xs2, mut ys2) = (xs, ys);
    if plot_w / xs > aspect * plot_h / ys {
        xs2 = plot_w * ys / (aspect * plot_h);
    } else {
        ys2 = aspect * plot_h * xs / plot_w;
    }
    let (xc, yc) = (0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1]));
    [
        xc - 0.5 * xs2,
        xc + 0.5 * xs2,
        yc - 0.5 * ys2,
        yc + 0.5 * ys2,
    ]
}

/// Image formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// PNG.
    Png,
    /// SVG.
    Svg,
    /// Both.
    Both,
}

/// Image size in pixels.
pub const SIZE_PX: (u32, u32) = (1000, 700);

/// The colour of a panel's vertical lines and bands (no series is drawn in it).
const MARK_COLOR: RGBColor = RGBColor(128, 0, 128);

/// The largest and the smallest title font (px).
const TITLE_PX: (u32, u32) = (24, 12);

/// Margin of the title's text to the canvas's edges (px).
const TITLE_MARGIN_PX: u32 = 10;

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(0, 0, 0),
];

/// `[lo, hi]` covering `values` with 4 % padding (a unit either side if flat).
fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        0.04 * span
    } else {
        lo.abs().max(1.0) * 0.05
    };
    (lo - pad, hi + pad)
}

impl Figure {
    /// The x range drawn: all panels' data, lines and bands.
    pub fn x_range(&self) -> (f64, f64) {
        padded(self.panels.iter().flat_map(|p| {
            p.series
                .iter()
                .flat_map(|s| s.points.iter().map(|q| q.0))
                .chain(p.vlines.iter().copied())
                .chain(p.vbands.iter().flatten().copied())
                .collect::<Vec<_>>()
        }))
    }

    /// The y range drawn in panel `i`: its data, error bars and horizontal lines.
    pub fn y_range(&self, i: usize) -> (f64, f64) {
        let p = &self.panels[i];
        padded(
            p.series
                .iter()
                .flat_map(|s| {
                    let bars: Vec<f64> = match &s.style {
                        Style::ErrorBars(b) => b.iter().flat_map(|&(lo, hi)| [lo, hi]).collect(),
                        _ => Vec::new(),
                    };
                    s.points.iter().map(|q| q.1).chain(bars).collect::<Vec<_>>()
                })
                .chain(p.hlines.iter().copied()),
        )
    }

    /// The title's font size (px, at most 24, at least 12) and its width at that
    /// size (px): the largest size at which it fits the canvas with 10 px to spare
    /// on either side.
    pub fn title_size(&self) -> (u32, u32) {
        register_font();
        let (w, _) = SIZE_PX;
        let mut buf = vec![0u8; 3];
        let area = BitMapBackend::with_buffer(&mut buf, (1, 1)).into_drawing_area();
        let width = |px: u32| {
            area.estimate_text_size(
                &self.title,
                &("sans-serif", px as f64).into_text_style(&area),
            )
            .map_or(0, |(tw, _)| tw)
        };
        let mut px = TITLE_PX.0;
        while px > TITLE_PX.1 && width(px) + 2 * TITLE_MARGIN_PX > w {
            px -= 1;
        }
        (px, width(px))
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (title_px, _) = self.title_size();
        let root = root
            .titled(&self.title, ("sans-serif", title_px as f64))
            .map_err(e)?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        let (x0, x1) = self.x_range();
        let last = self.panels.len().saturating_sub(1);
        // Stacked panels have little height: smaller axis titles.
        let desc_px = if self.panels.len() > 2 { 12 } else { 14 };
        for (i, (panel, area)) in self.panels.iter().zip(areas).enumerate() {
            let (mut x0, mut x1) = (x0, x1);
            let (mut y0, mut y1) = self.y_range(i);
            let x_label_px = if i == last { 45 } else { 25 };
            if let Some(k) = panel.aspect {
                // Room for the marks' tags at the edges.
                let pad = 0.04 * (x1 - x0);
                (x0, x1) = (x0 - pad, x1 + pad);
                let (w, h) = area.dim_in_pixel();
                let plot_w = w.saturating_sub(20 + 80).max(1) as f64;
                let plot_h = h.saturating_sub(20 + x_label_px).max(1) as f64;
                [x0, x1, y0, y1] = equal_scale([x0, x1], [y0, y1], plot_w, plot_h, k);
            }
            let mut chart = ChartBuilder::on(&area)
                .margin(10)
                .x_label_area_size(x_label_px)
                .y_label_area_size(80)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(e)?;
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(panel.y_label.as_str())
                .axis_desc_style(("sans-serif", desc_px))
                .label_style(("sans-serif", 14));
            if i == last {
                mesh.x_desc(self.x_label.as_str());
            }
            mesh.draw().map_err(e)?;
            draw_guides(&mut chart, panel, [x0, x1], [y0, y1]).map_err(e)?;
            let mut labeled = 0;
            // The vertical lines' legend entry: in the top panel only.
            let marks_entry = i == 0 && !panel.vlines_label.is_empty() && !panel.vlines.is_empty();
            if marks_entry {
                labeled += 1;
                chart
                    .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                    .map_err(e)?
                    .label(panel.vlines_label.as_str())
                    .legend(|(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 20, y + 5)], MARK_COLOR.mix(0.3).filled())
                    });
            }
            for s in &panel.series {
                let color = PALETTE[s.color % PALETTE.len()];
                let drawn = match &s.style {
                    Style::Line => chart
                        .draw_series(LineSeries::new(
                            s.points.iter().copied(),
                            color.stroke_width(2),
                        ))
                        .map_err(e)?,
                    Style::Markers => chart
                        .draw_series(s.points.iter().map(|&p| Circle::new(p, 2, color.filled())))
                        .map_err(e)?,
                    Style::ErrorBars(bars) => chart
                        .draw_series(s.points.iter().zip(bars).map(|(&(x, y), &(lo, hi))| {
                            ErrorBar::new_vertical(x, lo, y, hi, color.filled(), 10)
                        }))
                        .map_err(e)?,
                    Style::Marks(tags) => {
                        for (&p, tag) in s.points.iter().zip(tags) {
                            if !tag.is_empty() {
                                chart
                                    .draw_series(std::iter::once(
                                        EmptyElement::at(p)
                                            + Text::new(
                                                tag.clone(),
                                                (8, -18),
                                                ("sans-serif", 14).into_font().color(&color),
                                            ),
                                    ))
                                    .map_err(e)?;
                            }
                        }
                        chart
                            .draw_series(s.points.iter().map(|&p| {
                                EmptyElement::at(p)
                                    + Circle::new((0, 0), 6, color.filled())
                                    + Circle::new((0, 0), 6, BLACK.stroke_width(1))
                            }))
                            .map_err(e)?
                    }
                };
                if !s.label.is_empty() {
                    labeled += 1;
                    let entry = drawn.label(s.label.as_str());
                    if matches!(s.style, Style::Markers | Style::Marks(_)) {
                        entry.legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
                    } else {
                        entry.legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                    }
                }
            }
            if labeled > 1 || (labeled == 1 && marks_entry) {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 14))
                    .draw()
                    .map_err(e)?;
            }
        }
        root.present().map_err(e)?;
        Ok(())
    }

    /// PNG bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, String> {
        register_font();
        let (w, h) = SIZE_PX;
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        self.draw(BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area())?;
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut wr = enc.write_header().map_err(|e| e.to_string())?;
            wr.write_image_data(&rgb).map_err(|e| e.to_string())?;
        }
        Ok(out)
    }

    /// SVG text.
    pub fn to_svg(&self) -> Result<String, String> {
        register_font();
        let mut s = String::new();
        self.draw(SVGBackend::with_string(&mut s, SIZE_PX).into_drawing_area())?;
        Ok(s)
    }

    /// Writes `DIR/NAME.png` and/or `DIR/NAME.svg` (atomically); returns the paths.
    pub fn write(&self, dir: &Path, format: Format) -> Result<Vec<PathBuf>, Error> {
        let mut paths = Vec::new();
        let fail = |path: &Path, msg: String| Error::Output {
            path: path.to_path_buf(),
            source: std::io::Error::other(msg),
        };
        if matches!(format, Format::Png | Format::Both) {
            let path = dir.join(format!("{}.png", self.name));
            let bytes = self.to_png().map_err(|m| fail(&path, m))?;
            write_atomically(&path, |w| w.write_all(&bytes))?;
            paths.push(path);
        }
        if matches!(format, Format::Svg | Format::Both) {
            let path = dir.join(format!("{}.svg", self.name));
            let text = self.to_svg().map_err(|m| fail(&path, m))?;
            write_atomically(&path, |w| w.write_all(text.as_bytes()))?;
            paths.push(path);
        }
        Ok(paths)
    }
}

/// The panel's guides, under its series: the shaded bands, the dashed vertical
/// lines (numbered when they have a legend label) and the horizontal lines.
fn draw_guides<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    panel: &Panel,
    [x0, x1]: [f64; 2],
    [y0, y1]: [f64; 2],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for b in &panel.vbands {
        chart.draw_series(std::iter::once(Rectangle::new(
            [(b[0], y0), (b[1], y1)],
            MARK_COLOR.mix(0.15).filled(),
        )))?;
    }
    for (k, &x) in panel.vlines.iter().enumerate() {
        chart.draw_series(DashedLineSeries::new(
            [(x, y0), (x, y1)],
            6,
            4,
            MARK_COLOR.stroke_width(1),
        ))?;
        if !panel.vlines_label.is_empty() {
            chart.draw_series(std::iter::once(Text::new(
                format!("{}", k + 1),
                (x, y1),
                ("sans-serif", 13).into_font().color(&MARK_COLOR),
            )))?;
        }
    }
    for &y in &panel.hlines {
        chart.draw_series(LineSeries::new(
            [(x0, y), (x1, y)],
            BLACK.mix(0.6).stroke_width(1),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_scale_gives_the_asked_pixels_per_unit() {
        for aspect in [1.0, 0.6] {
            let [x0, x1, y0, y1] = equal_scale([0.0, 1.0], [0.0, 10.0], 800.0, 400.0, aspect);
            let (px_x, px_y) = (800.0 / (x1 - x0), 400.0 / (y1 - y0));
            assert!((px_x / px_y - aspect).abs() < 1e-12, "{px_x} {px_y}");
            // Both ranges still hold the data.
            assert!(x0 <= 0.0 && x1 >= 1.0 && y0 <= 0.0 && y1 >= 10.0);
        }
    }
}
