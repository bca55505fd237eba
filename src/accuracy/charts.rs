//! Accuracy charts (PNG to look at, SVG to scale) and side-by-side pictures.
//!
//! - `error`: caustic-map and picture error against planes, one line per method and
//!   light visibility setting (without shadows: dashed, hollow dots), the reference's
//!   noise floor dashed grey; fitted planes (`auto`) one series per tolerance: a square
//!   at the planes per object they chose, tagged with the tolerance, and a dashed line
//!   across at their error (image-space with `auto` marches at the planes it chose);
//! - `pareto`: caustic-map and picture error against GPU frame time, every point
//!   labelled with its plane count (fitted: a square tagged with its tolerance), the
//!   points no other beats in both joined (the Pareto front, fitted points included);
//! - `compare-<method>-<planes>.png` (`compare-<method>-no-shadows-<planes>.png` without
//!   shadows, `<planes>` `auto-<tolerance>` for fitted planes): GPU, reference and
//!   difference, for the first object's caustic map (top) and for the picture (bottom,
//!   FLIP's error map).

use std::path::Path;

use anyhow::Context as _;
use image::{Rgb, RgbImage, imageops};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::metrics::{self, pareto_front};
use super::{GpuFrame, Point, Report};
use crate::bench::FittedRecord;
use crate::bench::charts::{
    SIZE, bitmap, decades, legend, palette, register_font, stage_bitmap, tick_label,
};
use crate::output::Staged;
use crate::passes::{Method, Planes};
use crate::reference::Reference;

/// Stages the `error` and `pareto` charts as PNG and SVG (written at `staged`'s commit);
/// the files staged.
pub fn write_all(staged: &mut Staged, dir: &Path, report: &Report) -> anyhow::Result<Vec<String>> {
    register_font();
    let mut written = Vec::new();
    let size = (SIZE.0 + 300, SIZE.1);
    for name in ["error", "pareto"] {
        let png = dir.join(format!("{name}.png"));
        let svg = dir.join(format!("{name}.svg"));
        {
            let mut pixels = bitmap(size);
            {
                let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
                draw(name, &root, report)?;
                root.present()
                    .with_context(|| format!("cannot draw {}", png.display()))?;
            }
            stage_bitmap(staged, &png, size, pixels)?;
        }
        {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
                draw(name, &root, report)?;
                root.present()
                    .with_context(|| format!("cannot draw {}", svg.display()))?;
            }
            staged.write(&svg, text)?;
        }
        written.push(png.display().to_string());
        written.push(svg.display().to_string());
    }
    Ok(written)
}

fn draw<DB: DrawingBackend>(
    name: &str,
    root: &DrawingArea<DB, Shift>,
    report: &Report,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    if name == "error" {
        let (left, right) = root.split_horizontally(root.dim_in_pixel().0 / 2);
        error_against_planes(&left, report, Quantity::Caustic)?;
        error_against_planes(&right, report, Quantity::Flip)?;
        Ok(())
    } else {
        let (left, right) = root.split_horizontally(root.dim_in_pixel().0 / 2);
        pareto(&left, report, Quantity::Caustic)?;
        pareto(&right, report, Quantity::Flip)?;
        Ok(())
    }
}

#[derive(Clone, Copy)]
enum Quantity {
    Caustic,
    Flip,
}

impl Quantity {
    fn of(self, p: &Point) -> f64 {
        match self {
            Quantity::Caustic => p.caustic.rel_rmse,
            Quantity::Flip => p.image.flip,
        }
    }

    fn noise(self, p: &Point) -> f64 {
        match self {
            Quantity::Caustic => p.caustic.noise_rel_rmse,
            Quantity::Flip => p.image.noise_flip,
        }
    }
}

/// One line of the charts: a method with shadows on or off, over the even plane
/// counts or (`tolerance`) fitted planes at one tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Series {
    method: Method,
    shadows: bool,
    tolerance: Option<f32>,
}

impl Series {
    /// `planes`, `planes, no shadows` in words: the legend's label.
    fn label(self) -> String {
        let method = match self.method {
            Method::Planes => "planes (the paper's)",
            Method::ImageSpace => "image-space",
        };
        let fitted = self
            .tolerance
            .map_or_else(String::new, |t| format!(", fitted {t} px"));
        let no_shadows = if self.shadows { "" } else { ", no shadows" };
        format!("{method}{fitted}{no_shadows}")
    }

    /// What a point of the series is tagged with on the charts: its plane count, or
    /// `auto 0.5` (fitted).
    fn tag(self, p: &Point) -> String {
        match self.tolerance {
            Some(t) => format!("auto {t}"),
            None => p.planes.to_string(),
        }
    }

    /// One colour per method, whether or not with shadows.
    fn colour(self) -> RGBColor {
        let i = Method::ALL
            .iter()
            .position(|m| *m == self.method)
            .unwrap_or_default();
        [RGBColor(40, 110, 220), RGBColor(220, 90, 40)]
            .get(i)
            .copied()
            .unwrap_or_else(|| palette(i))
    }

    /// Filled with shadows, a ring without.
    fn style(self) -> ShapeStyle {
        if self.shadows {
            self.colour().filled()
        } else {
            self.colour().stroke_width(2)
        }
    }

    /// A dot of the series at `at` (even planes).
    fn dot<C>(self, at: C, size: i32) -> Circle<C, i32> {
        Circle::new(at, size, self.style())
    }
}

/// The series measured, in sweep order, each with its points sorted by planes (fitted
/// series hold their tolerance's points).
fn by_series(report: &Report) -> Vec<(Series, Vec<&Point>)> {
    let mut groups: Vec<(Series, Vec<&Point>)> = Vec::new();
    for p in &report.points {
        let series = Series {
            method: p.method,
            shadows: p.shadows,
            tolerance: p.plane_tolerance,
        };
        match groups.iter_mut().find(|g| g.0 == series) {
            Some(g) => g.1.push(p),
            None => groups.push((series, vec![p])),
        }
    }
    for g in &mut groups {
        g.1.sort_by_key(|p| match p.planes {
            Planes::Even(n) => n,
            Planes::Auto => 0,
        });
    }
    groups
}

/// Where a point sits on the plane axis: its even count, or the planes per object its
/// fitted planes chose (none where none were read back).
fn plane_x(p: &Point) -> Option<f64> {
    match p.planes {
        Planes::Even(n) => Some(n as f64),
        Planes::Auto => p
            .fitted_planes
            .as_deref()
            .and_then(FittedRecord::per_object)
            .map(|x| x.max(1.0)),
    }
}

/// Per position on a log-log chart, how many before it lie nearly on it: its tag is
/// raised by that many lines so that tags do not overlap (`NaN`: no tag).
fn crowding(at: &[(f64, f64)]) -> Vec<i32> {
    let near = |a: (f64, f64), b: (f64, f64)| {
        (a.0 / b.0).ln().abs() < 0.2 && (a.1 / b.1).ln().abs() < 0.08
    };
    (0..at.len())
        .map(|i| at[..i].iter().filter(|&&b| near(at[i], b)).count() as i32)
        .collect()
}

/// The index of `p` in `report.points`.
fn index_of(report: &Report, p: &Point) -> usize {
    report
        .points
        .iter()
        .position(|q| std::ptr::eq(q, p))
        .unwrap_or_default()
}

/// A positive log range around `values`.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (1e-3, 1.0);
    }
    (lo / 1.6, hi * 1.6)
}

fn error_against_planes<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    report: &Report,
    q: Quantity,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let (title, y_desc) = match q {
        Quantity::Caustic => (
            format!("Caustic-map error ({0}x{0} texel filter)", report.filter),
            "relative RMSE of I_c against the reference (log)",
        ),
        Quantity::Flip => (
            "Picture error".to_string(),
            "mean FLIP against the reference picture (log)",
        ),
    };
    let (lo, hi) = log_range(report.points.iter().flat_map(|p| [q.of(p), q.noise(p)]));
    let planes: Vec<f64> = report.points.iter().filter_map(plane_x).collect();
    let (pmin, pmax) = match planes.is_empty() {
        true => (1.0, 1.0),
        false => planes
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x))),
    };
    let (xlo, xhi) = (pmin * 0.8, pmax * 1.25);
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(decades(xlo, xhi), decades(lo, hi))?;
    chart
        .configure_mesh()
        .x_label_formatter(&tick_label)
        .y_label_formatter(&|v| format!("{v:.3}"))
        .x_desc("reference planes N (image-space: N march samples; auto: planes chosen per object) (log)")
        .y_desc(y_desc)
        .label_style(("sans-serif", 13))
        .draw()?;
    // Where each fitted point's tag goes: at its square, or at the left end.
    let tags: Vec<(f64, f64)> = report
        .points
        .iter()
        .map(|p| match p.planes {
            Planes::Auto => (plane_x(p).unwrap_or(xlo), q.of(p).max(lo)),
            Planes::Even(_) => (f64::NAN, f64::NAN),
        })
        .collect();
    let raised = crowding(&tags);
    for (series, points) in by_series(report) {
        let colour = series.colour();
        if series.tolerance.is_some() {
            // Fitted: no line over plane counts; each point across at its error, and a
            // square where it chose planes.
            for p in &points {
                let y = q.of(p).max(lo);
                chart
                    .draw_series(DashedLineSeries::new(
                        [(xlo, y), (xhi, y)],
                        3,
                        4,
                        colour.mix(0.6).stroke_width(1),
                    ))?
                    .label(series.label())
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new([(0, 0), (18, 0)], colour.mix(0.6).stroke_width(1))
                            + Rectangle::new([(5, -4), (13, 4)], series.style())
                    });
                let font = ("sans-serif", 12).into_font().color(&colour);
                let up = 13 * raised[index_of(report, p)];
                match plane_x(p) {
                    // Left of the square: fitted points often choose the most planes.
                    Some(x) => {
                        let font = font.pos(Pos::new(HPos::Right, VPos::Bottom));
                        chart.draw_series([EmptyElement::at((x, y))
                            + Rectangle::new([(-4, -4), (4, 4)], series.style())
                            + Text::new(series.tag(p), (-6, -4 - up), font)])?
                    }
                    None => chart
                        .draw_series([EmptyElement::at((xlo, y))
                            + Text::new(series.tag(p), (4, -14 - up), font)])?,
                };
            }
            continue;
        }
        let line: Vec<(f64, f64)> = points
            .iter()
            .filter_map(|p| Some((plane_x(p)?, q.of(p).max(lo))))
            .collect();
        let drawn = if series.shadows {
            chart.draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))?
        } else {
            chart.draw_series(DashedLineSeries::new(
                line.clone(),
                8,
                5,
                colour.stroke_width(2),
            ))?
        };
        // Solid with shadows, a dashed stroke without; the dot as on the line.
        let gap = if series.shadows { 0 } else { 4 };
        drawn.label(series.label()).legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new([(0, 0), (7 - gap / 2, 0)], colour.stroke_width(2))
                + PathElement::new([(11 + gap / 2, 0), (18, 0)], colour.stroke_width(2))
                + series.dot((9, 0), 3)
        });
        chart.draw_series(line.iter().map(|p| series.dot(*p, 4)))?;
    }
    let noise = report.points.first().map(|p| q.noise(p)).unwrap_or(0.0);
    if noise > 0.0 {
        let grey = RGBColor(90, 90, 90);
        chart
            .draw_series(DashedLineSeries::new(
                [(xlo, noise), (xhi, noise)],
                6,
                4,
                grey.stroke_width(1),
            ))?
            .label(format!("reference noise, {} photons", report.photons))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], grey.stroke_width(1)));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

/// Every point's (GPU ms, error), in report order: fitted ones too, so that the Pareto
/// front weighs them against the even counts.
fn pareto_points(report: &Report, q: Quantity) -> Vec<(f64, f64)> {
    report
        .points
        .iter()
        .map(|p| (p.gpu_frame_ms.median, q.of(p)))
        .collect()
}

fn pareto<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    report: &Report,
    q: Quantity,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let pts = pareto_points(report, q);
    let (xlo, xhi) = log_range(pts.iter().map(|p| p.0));
    let (ylo, yhi) = log_range(pts.iter().map(|p| p.1));
    // Room below the points for the legend: its lower half of the (log) range.
    let ylo = ylo * (ylo / yhi);
    let (title, y_desc) = match q {
        Quantity::Caustic => (
            format!(
                "Caustic map against GPU time, {}",
                report.device.device.split(" (").next().unwrap_or("")
            ),
            format!(
                "caustic-map relative RMSE, {0}x{0} texel filter (log)",
                report.filter
            ),
        ),
        Quantity::Flip => (
            format!(
                "Picture against GPU time, {}x{}",
                report.settings.size[0], report.settings.size[1]
            ),
            "mean FLIP of the picture (log)".to_string(),
        ),
    };
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(decades(xlo, xhi), decades(ylo, yhi))?;
    chart
        .configure_mesh()
        .x_label_formatter(&tick_label)
        .y_label_formatter(&|v| format!("{v:.3}"))
        .x_desc("median GPU ms per frame (log)")
        .y_desc(y_desc)
        .label_style(("sans-serif", 13))
        .draw()?;
    // Over every point, fitted ones included.
    let front = pareto_front(&pts);
    let black = RGBColor(20, 20, 20);
    chart
        .draw_series(LineSeries::new(
            front.iter().map(|&i| pts[i]),
            black.stroke_width(1),
        ))?
        .label("Pareto front (ringed): none faster and more accurate")
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], black.stroke_width(1)));
    for &i in &front {
        chart.draw_series([Circle::new(pts[i], 8, black.stroke_width(1))])?;
    }
    let raised = crowding(&pts);
    for (series, points) in by_series(report) {
        let colour = series.colour();
        let xy: Vec<(f64, f64)> = points
            .iter()
            .map(|p| (p.gpu_frame_ms.median, q.of(p)))
            .collect();
        if series.tolerance.is_some() {
            let style = series.style();
            chart
                .draw_series(
                    xy.iter()
                        .map(|p| EmptyElement::at(*p) + Rectangle::new([(-5, -5), (5, 5)], style)),
                )?
                .label(series.label())
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y)) + Rectangle::new([(4, -5), (14, 5)], style)
                });
        } else {
            chart
                .draw_series(xy.iter().map(|p| series.dot(*p, 5)))?
                .label(format!("{}, N beside each point", series.label()))
                .legend(move |(x, y)| series.dot((x + 9, y), 5));
        }
        let font = ("sans-serif", 12).into_font().color(&colour);
        chart.draw_series(points.iter().zip(&xy).map(|(p, xy)| {
            let up = 13 * raised[index_of(report, p)];
            EmptyElement::at(*xy) + Text::new(series.tag(p), (7, -14 - up), font.clone())
        }))?;
    }
    legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    Ok(())
}

/// Side of every panel of a side-by-side picture.
const PANEL: u32 = 320;
const CAPTION: u32 = 26;

/// Viridis, sampled at five stops and interpolated: `t` in `[0, 1]`.
fn viridis(t: f64) -> Rgb<u8> {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let x = t.clamp(0.0, 1.0) * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    Rgb([0, 1, 2].map(|c| (STOPS[i][c] * (1.0 - f) + STOPS[i + 1][c] * f) as u8))
}

/// Blue (negative) to white to red (positive), `t` in `[-1, 1]`.
fn diverging(t: f64) -> Rgb<u8> {
    let t = t.clamp(-1.0, 1.0);
    let a = (255.0 * (1.0 - t.abs())) as u8;
    if t >= 0.0 {
        Rgb([255, a, a])
    } else {
        Rgb([a, a, 255])
    }
}

/// A map panel: `cells x cells` block values (`None`: no surface, black) through `colour`.
fn map_panel(
    cells: u32,
    value: impl Fn(usize) -> Option<f64>,
    colour: impl Fn(f64) -> Rgb<u8>,
) -> RgbImage {
    let img = RgbImage::from_fn(cells, cells, |x, y| {
        value((y * cells + x) as usize).map_or(Rgb([0, 0, 0]), &colour)
    });
    imageops::resize(&img, PANEL, PANEL, imageops::FilterType::Nearest)
}

fn rgb_panel(img: &image::RgbaImage) -> RgbImage {
    let rgb = image::DynamicImage::ImageRgba8(img.clone()).to_rgb8();
    imageops::resize(&rgb, PANEL, PANEL, imageops::FilterType::Triangle)
}

/// Writes GPU | reference | difference for the first object's caustic map and for the
/// picture into one PNG at `path`, titled `label` (written at `staged`'s commit).
pub fn side_by_side(
    staged: &mut Staged,
    path: &Path,
    label: &str,
    gpu: &GpuFrame,
    reference: &Reference,
    filter: u32,
) -> anyhow::Result<()> {
    let mut panels: Vec<(RgbImage, String)> = Vec::new();
    if let (Some(g), Some(r)) = (gpu.maps.first(), reference.maps.first()) {
        let size = g.size;
        let surface = |i: usize| g.depth[i] < 1.0 && r.depth[i] < 1.0;
        let ic = |m: &[[f32; 2]]| metrics::block_means(size, filter, |i| m[i][0] as f64, surface);
        let (gf, rf) = (ic(&g.caustic), ic(&r.caustic));
        let cells = size / filter.clamp(1, size);
        let lit: Vec<f64> = rf.iter().flatten().copied().collect();
        let mean = lit.iter().sum::<f64>() / lit.len().max(1) as f64;
        // Maps from 0 to twice the reference's mean; the difference in units of the mean.
        let inv_mean = if mean > 0.0 { 1.0 / mean } else { 1.0 };
        let scaled = |v: Vec<Option<f64>>, k: f64| move |i: usize| v[i].map(|x| x * k);
        let diff: Vec<Option<f64>> = gf
            .iter()
            .zip(&rf)
            .map(|(a, b)| Some((*a)? - (*b)?))
            .collect();
        panels.push((
            map_panel(cells, scaled(gf, 0.5 * inv_mean), viridis),
            format!("GPU: {} caustic map", g.name),
        ));
        panels.push((
            map_panel(cells, scaled(rf, 0.5 * inv_mean), viridis),
            "reference (0 to 2x its mean)".into(),
        ));
        panels.push((
            map_panel(cells, scaled(diff, inv_mean), diverging),
            "GPU - reference (red: brighter; +-mean)".into(),
        ));
    }
    if let Some(r) = &reference.image {
        let (flip_map, mean) = metrics::flip(&r.srgb, &gpu.image);
        let lut = flip_map.apply_color_lut(&nv_flip::magma_lut());
        let flip_rgb = RgbImage::from_raw(lut.width(), lut.height(), lut.to_vec())
            .context("FLIP error map has the wrong size")?;
        panels.push((rgb_panel(&gpu.image), "GPU picture".into()));
        panels.push((rgb_panel(&r.srgb), "reference picture".into()));
        panels.push((
            imageops::resize(&flip_rgb, PANEL, PANEL, imageops::FilterType::Triangle),
            format!("FLIP error, mean {mean:.3}"),
        ));
    }
    compose(staged, path, label, &panels)
}

/// Lays `panels` out three to a row under `title`, each with its caption.
fn compose(
    staged: &mut Staged,
    path: &Path,
    title: &str,
    panels: &[(RgbImage, String)],
) -> anyhow::Result<()> {
    register_font();
    let rows = panels.len().div_ceil(3).max(1) as u32;
    let (w, h) = (3 * PANEL + 4 * 8, CAPTION + rows * (PANEL + CAPTION) + 8);
    let mut canvas = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    for (i, (img, _)) in panels.iter().enumerate() {
        let (col, row) = (i as u32 % 3, i as u32 / 3);
        let x = 8 + col * (PANEL + 8);
        let y = CAPTION + row * (PANEL + CAPTION) + CAPTION;
        imageops::replace(&mut canvas, img, x as i64, y as i64);
    }
    let mut buf = canvas.into_raw();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let style = ("sans-serif", 15).into_font().color(&BLACK);
        root.draw(&Text::new(
            title.to_string(),
            (8, 4),
            ("sans-serif", 18).into_font(),
        ))?;
        for (i, (_, caption)) in panels.iter().enumerate() {
            let (col, row) = (i as u32 % 3, i as u32 / 3);
            let x = 8 + col * (PANEL + 8);
            let y = CAPTION + row * (PANEL + CAPTION) + 5;
            root.draw(&Text::new(
                caption.clone(),
                (x as i32, y as i32),
                style.clone(),
            ))?;
        }
        root.present()?;
    }
    let img = RgbImage::from_raw(w, h, buf).context("canvas has the wrong size")?;
    staged.image(path, &img)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::{ImageError, MapError};
    use crate::bench::Stats;

    fn point(method: Method, shadows: bool, planes: u32) -> Point {
        Point {
            method,
            shadows,
            planes: Planes::Even(planes),
            plane_tolerance: None,
            plane_budget: None,
            fitted_planes: None,
            caustic: MapError::NONE,
            objects: Vec::new(),
            image: ImageError::NONE,
            gpu_frame_ms: Stats::default(),
            caustic_map_ms: Stats::default(),
            fps: 0.0,
        }
    }

    /// A fitted point at `tolerance` whose objects chose `chosen` planes each.
    fn fitted(method: Method, tolerance: f32, chosen: &[u32]) -> Point {
        let records = chosen
            .iter()
            .map(|&planes| FittedRecord {
                object: "o".into(),
                planes,
                worst_error: tolerance,
                beams: 1,
                dropped: 0,
            })
            .collect();
        Point {
            planes: Planes::Auto,
            plane_tolerance: Some(tolerance),
            plane_budget: Some(256),
            fitted_planes: Some(records),
            ..point(method, true, 1)
        }
    }

    fn report(points: Vec<Point>) -> Report {
        Report {
            device: crate::bench::DeviceRecord {
                device: "d".into(),
                driver: "r".into(),
                api_version: "1.3".into(),
                slab_test: "Stencil".into(),
                fragment_subgroups: true,
            },
            settings: crate::passes::Settings::default(),
            time: 1.0,
            filter: 4,
            photons: 2,
            seed: 1,
            radius: 0.1,
            reference_seconds: 0.0,
            reference_flux: Default::default(),
            points,
        }
    }

    #[test]
    fn series_tell_shadows_apart() {
        let report = report(vec![
            point(Method::Planes, true, 4),
            point(Method::Planes, true, 1),
            point(Method::Planes, false, 1),
            point(Method::ImageSpace, false, 1),
        ]);
        let groups = by_series(&report);
        let planes: Vec<Vec<String>> = groups
            .iter()
            .map(|g| g.1.iter().map(|p| p.planes.to_string()).collect())
            .collect();
        assert_eq!(planes, [vec!["1", "4"], vec!["1"], vec!["1"]]);
        let labels: Vec<String> = groups.iter().map(|g| g.0.label()).collect();
        assert_eq!(
            labels,
            [
                "planes (the paper's)",
                "planes (the paper's), no shadows",
                "image-space, no shadows",
            ]
        );
        // One colour per method.
        assert_eq!(groups[0].0.colour(), groups[1].0.colour());
        assert_ne!(groups[1].0.colour(), groups[2].0.colour());
    }

    #[test]
    fn fitted_points_are_series_of_their_own_at_the_planes_they_chose() {
        let mut points = vec![
            point(Method::Planes, true, 4),
            fitted(Method::Planes, 0.5, &[3, 4]),
            point(Method::Planes, true, 1),
            fitted(Method::Planes, 2.0, &[1, 1]),
            fitted(Method::ImageSpace, 0.5, &[2, 2]),
        ];
        // The fitted point at 0.5 px is both the fastest and the most accurate.
        let measured = [(4.0, 0.3), (1.0, 0.1), (2.0, 0.9), (3.0, 0.5), (5.0, 0.2)];
        for (p, (ms, error)) in points.iter_mut().zip(measured) {
            p.gpu_frame_ms.median = ms;
            p.caustic.rel_rmse = error;
        }
        let report = report(points);
        let groups = by_series(&report);
        let labels: Vec<String> = groups.iter().map(|g| g.0.label()).collect();
        assert_eq!(
            labels,
            [
                "planes (the paper's)",
                "planes (the paper's), fitted 0.5 px",
                "planes (the paper's), fitted 2 px",
                "image-space, fitted 0.5 px",
            ]
        );
        assert_eq!(groups[0].1.len(), 2, "the even counts alone on the line");
        let tags: Vec<String> = groups.iter().map(|g| g.0.tag(g.1[0])).collect();
        assert_eq!(tags, ["1", "auto 0.5", "auto 2", "auto 0.5"]);
        // Placed at the planes per object chosen, never at the march samples.
        let xs: Vec<Option<f64>> = report.points.iter().map(plane_x).collect();
        assert_eq!(xs, [Some(4.0), Some(3.5), Some(1.0), Some(1.0), Some(2.0)]);
        assert_eq!(
            pareto_front(&pareto_points(&report, Quantity::Caustic)),
            [1],
            "the front holds fitted points"
        );
        let dir = tempfile::tempdir().unwrap();
        let mut staged = Staged::new();
        let files = write_all(&mut staged, dir.path(), &report).unwrap();
        assert_eq!((files.len(), staged.len()), (4, 4));
    }
}
