//! The harness's charts, as PNG (to look at) and SVG (to scale): frame rate against
//! planes with the paper's figures beside it, per-pass time stacked against planes (the
//! paper's four steps and light visibility), and texture memory against planes beside
//! the volumetric-slice method.

use std::path::Path;

use anyhow::Context as _;
use plotters::coord::Shift;
use plotters::coord::combinators::{LogCoord, WithKeyPoints};
use plotters::prelude::*;

use super::{Measurement, PAPER_FPS};
use crate::passes::PASSES;

pub(crate) const SIZE: (u32, u32) = (900, 560);
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// In [`PASSES`] order.
const PASS_COLOURS: [RGBColor; PASSES.len()] = [
    RGBColor(51, 153, 255),
    RGBColor(130, 90, 210),
    RGBColor(255, 190, 40),
    RGBColor(90, 200, 90),
    RGBColor(220, 90, 200),
];

pub(crate) fn register_font() {
    // Plotters keeps the font in a global; registering twice is harmless.
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
}

/// Stages `fps`, `passes` and `memory` charts as PNG and SVG into `dir` (written at
/// `staged`'s commit); `device` names what the numbers were measured on.
pub fn write_all(
    staged: &mut crate::output::Staged,
    dir: &Path,
    device: &str,
    results: &[Measurement],
) -> anyhow::Result<Vec<String>> {
    register_font();
    let mut written = Vec::new();
    for name in ["fps", "passes", "memory"] {
        let png = dir.join(format!("{name}.png"));
        let mut pixels = bitmap(SIZE);
        let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
        draw(name, &root, device, results)?;
        root.present()
            .with_context(|| format!("cannot draw {}", png.display()))?;
        drop(root);
        stage_bitmap(staged, &png, SIZE, pixels)?;
        let svg = dir.join(format!("{name}.svg"));
        let mut text = String::new();
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        draw(name, &root, device, results)?;
        root.present()
            .with_context(|| format!("cannot draw {}", svg.display()))?;
        drop(root);
        staged.write(&svg, text)?;
        written.push(png.display().to_string());
        written.push(svg.display().to_string());
    }
    Ok(written)
}

/// The RGB pixels a chart of `size` is drawn into (black, as `BitMapBackend::new`
/// starts).
pub(crate) fn bitmap(size: (u32, u32)) -> Vec<u8> {
    vec![0; 3 * size.0 as usize * size.1 as usize]
}

/// Stages a chart drawn into [`bitmap`]'s pixels as the PNG `path`.
pub(crate) fn stage_bitmap(
    staged: &mut crate::output::Staged,
    path: &Path,
    size: (u32, u32),
    pixels: Vec<u8>,
) -> anyhow::Result<()> {
    let img = image::RgbImage::from_raw(size.0, size.1, pixels)
        .context("chart bitmap has the wrong size")?;
    staged.image(path, &img)
}

fn draw<DB: DrawingBackend>(
    name: &str,
    root: &DrawingArea<DB, Shift>,
    device: &str,
    results: &[Measurement],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    match name {
        "fps" => fps(root, device, results),
        "passes" => passes(root, device, results),
        _ => memory(root, device, results),
    }
}

/// Results grouped by every setting but the plane count, each sorted by planes.
fn series(results: &[Measurement]) -> Vec<(String, Vec<&Measurement>)> {
    let mut groups: Vec<(String, Vec<&Measurement>)> = Vec::new();
    for m in results {
        let s = m.config.settings;
        let key = format!(
            "{}, {}x{}, textures {}, water {}, {} objects{}",
            s.method,
            s.size[0],
            s.size[1],
            s.texture_size,
            s.water_grid,
            m.config.objects,
            if m.config.shadows { "" } else { ", no shadows" }
        );
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(m),
            None => groups.push((key, vec![m])),
        }
    }
    for g in &mut groups {
        g.1.sort_by_key(|m| m.config.settings.planes);
    }
    groups
}

/// The plane axis: log scale, with ticks at the swept counts and the paper's.
fn plane_axis(results: &[Measurement]) -> WithKeyPoints<LogCoord<f64>> {
    let mut ticks: Vec<f64> = results
        .iter()
        .map(|m| m.config.settings.planes as f64)
        .chain(PAPER_FPS.iter().map(|p| p.0 as f64))
        .collect();
    ticks.sort_by(f64::total_cmp);
    ticks.dedup();
    let (lo, hi) = (ticks[0], ticks[ticks.len() - 1]);
    ((lo * 0.8)..(hi * 1.25)).log_scale().with_key_points(ticks)
}

/// A log axis from `lo` to `hi` with ticks at 1, 2 and 5 of each decade.
pub(crate) fn decades(lo: f64, hi: f64) -> WithKeyPoints<LogCoord<f64>> {
    let mut ticks = Vec::new();
    let mut decade = 10f64.powf(lo.log10().floor());
    while decade <= hi {
        for m in [1.0, 2.0, 5.0] {
            let t = m * decade;
            if t >= lo && t <= hi {
                ticks.push(t);
            }
        }
        decade *= 10.0;
    }
    (lo..hi).log_scale().with_key_points(ticks)
}

pub(crate) fn tick_label(v: &f64) -> String {
    if *v >= 1.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}

/// Both axes logarithmic with chosen ticks: the fps and memory charts.
pub(crate) type LogLog<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<WithKeyPoints<LogCoord<f64>>, WithKeyPoints<LogCoord<f64>>>>;

/// A labelled line with a dot at every measured point.
pub(crate) fn dotted_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut LogLog<'a, DB>,
    points: Vec<(f64, f64)>,
    colour: RGBColor,
    label: &str,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))?
        .label(label)
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], colour.stroke_width(2)));
    chart.draw_series(points.iter().map(|p| Circle::new(*p, 4, colour.filled())))?;
    Ok(())
}

/// The legend, in the same style on every chart.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    position: SeriesLabelPosition,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .position(position)
        .draw()?;
    Ok(())
}

pub(crate) fn palette(i: usize) -> RGBColor {
    let c = Palette99::pick(i).to_rgba();
    RGBColor(c.0, c.1, c.2)
}

fn fps<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    device: &str,
    results: &[Measurement],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let top = results
        .iter()
        .map(|m| m.fps)
        .chain(PAPER_FPS.iter().map(|p| p.1))
        .fold(1.0f64, f64::max);
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!("Frame rate against reference planes: {device}"),
            ("sans-serif", 20),
        )
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(plane_axis(results), decades(0.05, top * 2.0))?;
    chart
        .configure_mesh()
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .x_desc("reference planes per object (log)")
        .y_desc("frames per second (log)")
        .label_style(("sans-serif", 14))
        .draw()?;
    for (i, (key, ms)) in series(results).iter().enumerate() {
        let colour = palette(i);
        let points: Vec<(f64, f64)> = ms
            .iter()
            .map(|m| (m.config.settings.planes as f64, m.fps))
            .collect();
        dotted_line(&mut chart, points, colour, &format!("this renderer, {key}"))?;
    }
    let paper: Vec<(f64, f64)> = PAPER_FPS.iter().map(|p| (p.0 as f64, p.1)).collect();
    let black = RGBColor(30, 30, 30);
    chart
        .draw_series(LineSeries::new(paper.clone(), black.stroke_width(1)))?
        .label("paper: GeForce 6800, 512x512 (2.2 fps at 50 planes, 10.7 at 5)")
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], black.stroke_width(1)));
    chart.draw_series(
        paper
            .iter()
            .map(|p| TriangleMarker::new(*p, 6, black.filled())),
    )?;
    legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    Ok(())
}

fn passes<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    device: &str,
    results: &[Measurement],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let groups = series(results);
    let Some((key, ms)) = groups.first() else {
        return Ok(());
    };
    let median = |m: &Measurement, i: usize| m.passes.get(PASSES[i]).map_or(0.0, |s| s.median);
    let top = ms
        .iter()
        .map(|m| (0..PASSES.len()).map(|i| median(m, i)).sum::<f64>())
        .fold(1e-3, f64::max);
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!("GPU time per pass, stacked: {device}, {key}"),
            ("sans-serif", 18),
        )
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(plane_axis(results), 0.0..top * 1.1)?;
    chart
        .configure_mesh()
        .x_label_formatter(&tick_label)
        .x_desc("reference planes per object (log)")
        .y_desc("median GPU ms per frame")
        .max_light_lines(2)
        .label_style(("sans-serif", 14))
        .draw()?;
    // Draw the cumulative sums from the top down so each band shows one pass.
    for i in (0..PASSES.len()).rev() {
        let colour = PASS_COLOURS[i];
        let points: Vec<(f64, f64)> = ms
            .iter()
            .map(|m| {
                (
                    m.config.settings.planes as f64,
                    (0..=i).map(|j| median(m, j)).sum(),
                )
            })
            .collect();
        chart
            .draw_series(
                AreaSeries::new(points, 0.0, colour.mix(0.85)).border_style(colour.stroke_width(1)),
            )?
            .label(PASSES[i])
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.filled()));
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    Ok(())
}

fn memory<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    device: &str,
    results: &[Measurement],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let groups = series(results);
    let Some((key, ms)) = groups.first() else {
        return Ok(());
    };
    let mib = |b: u64| b as f64 / (1 << 20) as f64;
    let top = ms
        .iter()
        .map(|m| {
            mib(
                (m.texture_bytes + m.light_visibility_bytes + m.beam_list_bytes)
                    .max(m.volumetric_bytes),
            )
        })
        .fold(1.0, f64::max);
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!("Texture memory against planes: {device}, {key}"),
            ("sans-serif", 18),
        )
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(plane_axis(results), decades(0.01, top * 2.0))?;
    chart
        .configure_mesh()
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .x_desc("reference planes per object (log)")
        .y_desc("MiB for all objects (log)")
        .label_style(("sans-serif", 14))
        .draw()?;
    let line = |f: &dyn Fn(&Measurement) -> u64| -> Vec<(f64, f64)> {
        ms.iter()
            .map(|m| (m.config.settings.planes as f64, mib(f(m))))
            .collect()
    };
    dotted_line(
        &mut chart,
        line(&|m| m.texture_bytes),
        RGBColor(40, 110, 220),
        "this method: depth texture, diffuse, caustic, shaded and visibility maps (gpu-allocator)",
    )?;
    dotted_line(
        &mut chart,
        line(&|m| m.texture_bytes + m.light_visibility_bytes),
        RGBColor(130, 90, 210),
        "with the light visibility's depth maps and water shares",
    )?;
    dotted_line(
        &mut chart,
        line(&|m| m.texture_bytes + m.light_visibility_bytes + m.beam_list_bytes),
        RGBColor(20, 150, 140),
        "with the caustic pass's beam lists too (planes x water triangles)",
    )?;
    dotted_line(
        &mut chart,
        line(&|m| m.volumetric_bytes),
        RGBColor(210, 60, 50),
        "volumetric slices: one RGBA8 texture per plane, same resolution",
    )?;
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    Ok(())
}
