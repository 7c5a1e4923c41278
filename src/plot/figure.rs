//! A figure as data (panels of series sharing an x axis), and its rendering to PNG
//! and SVG with plotters. Every plot of the project is one of these: the plots are
//! specified by what they show, drawn by one renderer.
//!
//! Text uses the bundled DejaVu Sans (data/fonts, Bitstream Vera licence) through
//! plotters' ab_glyph backend: no system font is needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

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
    /// Vertical lines (e.g. switch times).
    pub vlines: Vec<f64>,
    /// Vertical shaded bands [x0, x1] (e.g. ±1 sigma of a switch time).
    pub vbands: Vec<[f64; 2]>,
    /// Horizontal lines (e.g. zero).
    pub hlines: Vec<f64>,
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

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(&self.title, ("sans-serif", 24)).map_err(e)?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        let (x0, x1) = self.x_range();
        let last = self.panels.len().saturating_sub(1);
        for (i, (panel, area)) in self.panels.iter().zip(areas).enumerate() {
            let (y0, y1) = self.y_range(i);
            let mut chart = ChartBuilder::on(&area)
                .margin(10)
                .x_label_area_size(if i == last { 45 } else { 25 })
                .y_label_area_size(80)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(e)?;
            let mut mesh = chart.configure_mesh();
            mesh.y_desc(panel.y_label.as_str())
                .label_style(("sans-serif", 14));
            if i == last {
                mesh.x_desc(self.x_label.as_str());
            }
            mesh.draw().map_err(e)?;
            for b in &panel.vbands {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(b[0], y0), (b[1], y1)],
                        PALETTE[3].mix(0.25).filled(),
                    )))
                    .map_err(e)?;
            }
            for &x in &panel.vlines {
                chart
                    .draw_series(LineSeries::new(
                        [(x, y0), (x, y1)],
                        PALETTE[1].stroke_width(1),
                    ))
                    .map_err(e)?;
            }
            for &y in &panel.hlines {
                chart
                    .draw_series(LineSeries::new(
                        [(x0, y), (x1, y)],
                        BLACK.mix(0.6).stroke_width(1),
                    ))
                    .map_err(e)?;
            }
            let mut labeled = 0;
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
                };
                if !s.label.is_empty() {
                    labeled += 1;
                    drawn.label(s.label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                }
            }
            if labeled > 1 {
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
