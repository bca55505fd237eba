//! The harness's charts, as PNG (to look at) and SVG (to scale): frame rate against
//! planes with the paper's figures beside it, per-pass time stacked against planes (the
//! paper's four steps and light visibility), and texture memory against planes beside
//! the volumetric-slice method.
//!
//! Fitted planes (`auto`) have no plane count of their own: each such point is drawn as
//! its own series, a dashed line across at what it measured and a cross (in the passes
//! chart, a stacked column) at the planes per object it chose, tagged with its tolerance.

use std::path::Path;

use anyhow::Context as _;
use plotters::coord::Shift;
use plotters::coord::combinators::{LogCoord, WithKeyPoints};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{FittedRecord, Measurement, PAPER_FPS};
use crate::passes::PASSES;

pub(crate) const SIZE: (u32, u32) = (900, 560);
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// In [`PASSES`] order.
const PASS_COLOURS: [RGBColor; PASSES.len()] = [
    RGBColor(51, 153, 255),
    RGBColor(130, 90, 210),
    RGBColor(255, 190, 40),
    RGBColor(70, 200, 200),
    RGBColor(220, 90, 200),
];

/// The fitted points' colours, in sweep order (apart from the even series' and the
/// passes').
const FITTED_COLOURS: [RGBColor; 5] = [
    RGBColor(20, 140, 60),
    RGBColor(150, 50, 180),
    RGBColor(230, 110, 0),
    RGBColor(0, 130, 160),
    RGBColor(120, 80, 30),
];

fn fitted_colour(j: usize) -> RGBColor {
    FITTED_COLOURS[j % FITTED_COLOURS.len()]
}

/// Per fitted point, how many before it chose (nearly) as many planes: their tags and
/// columns are moved aside by that many steps so that they do not overlap.
fn crowding(fitted: &[&Measurement]) -> Vec<i32> {
    let xs: Vec<Option<f64>> = fitted.iter().map(|m| fitted_x(m)).collect();
    (0..xs.len())
        .map(|j| {
            let near = |x: &Option<f64>| match (x, xs[j]) {
                (Some(a), Some(b)) => (a / b).ln().abs() < 1.4f64.ln(),
                _ => false,
            };
            xs[..j].iter().filter(|x| near(x)).count() as i32
        })
        .collect()
}

/// The fitted points' columns' places: each at its chosen planes (`fitted_x`), moved
/// right where it would overlap the one left of it (columns are `step` wide, as a ratio).
fn spread(fitted: &[&Measurement], step: f64) -> Vec<Option<f64>> {
    let mut xs: Vec<Option<f64>> = fitted.iter().map(|m| fitted_x(m)).collect();
    let mut order: Vec<usize> = (0..xs.len()).filter(|&i| xs[i].is_some()).collect();
    order.sort_by(|&a, &b| {
        xs[a]
            .partial_cmp(&xs[b])
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut last: Option<f64> = None;
    for i in order {
        let x = xs[i].map(|x| last.map_or(x, |l| x.max(l * step)));
        xs[i] = x;
        last = x;
    }
    xs
}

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

/// The points that share every setting but the planes.
struct Group<'a> {
    key: String,
    /// Even planes, sorted by their count.
    even: Vec<&'a Measurement>,
    /// Fitted planes, in sweep order.
    fitted: Vec<&'a Measurement>,
}

/// Results grouped by every setting but the planes, in sweep order.
fn series(results: &[Measurement]) -> Vec<Group<'_>> {
    let mut groups: Vec<Group<'_>> = Vec::new();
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
        let i = match groups.iter().position(|g| g.key == key) {
            Some(i) => i,
            None => {
                groups.push(Group {
                    key,
                    even: Vec::new(),
                    fitted: Vec::new(),
                });
                groups.len() - 1
            }
        };
        let g = &mut groups[i];
        if s.fitted.is_some() {
            g.fitted.push(m);
        } else {
            g.even.push(m);
        }
    }
    for g in &mut groups {
        g.even.sort_by_key(|m| m.config.settings.planes);
    }
    groups
}

/// Where a fitted point sits on the plane axis: the planes per object it chose (none
/// for even planes, or where none were read back).
fn fitted_x(m: &Measurement) -> Option<f64> {
    m.config.settings.fitted?;
    m.fitted_planes
        .as_deref()
        .and_then(FittedRecord::per_object)
        .map(|x| x.max(1.0))
}

/// A fitted point's tag: `auto 0.5 px`.
fn fitted_tag(m: &Measurement) -> String {
    m.config.settings.planes_label()
}

/// A fitted point's legend label: its tag, what it chose and `what` it measured.
fn fitted_label(m: &Measurement, what: &str) -> String {
    let chosen = match fitted_x(m) {
        Some(x) => format!("{x:.1} planes per object"),
        None => "no planes chosen".to_string(),
    };
    format!("fitted planes, {}: {chosen}, {what}", fitted_tag(m))
}

/// The plane axis: log scale, with ticks at the swept even counts and the paper's,
/// wide enough for the fitted points' chosen planes too.
fn plane_axis(results: &[Measurement]) -> WithKeyPoints<LogCoord<f64>> {
    let mut ticks: Vec<f64> = results
        .iter()
        .filter(|m| m.config.settings.fitted.is_none())
        .map(|m| m.config.settings.planes as f64)
        .chain(PAPER_FPS.iter().map(|p| p.0 as f64))
        .collect();
    ticks.sort_by(f64::total_cmp);
    ticks.dedup();
    let (lo, hi) = results
        .iter()
        .filter_map(fitted_x)
        .fold((ticks[0], ticks[ticks.len() - 1]), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    ((lo * 0.8)..(hi * 1.25)).log_scale().with_key_points(ticks)
}

/// The ends of a plane axis's range.
fn span(axis: &WithKeyPoints<LogCoord<f64>>) -> (f64, f64) {
    let r = axis.range();
    (r.start, r.end)
}

/// A fitted point's series on a chart against planes: a dashed line across the axis
/// `span` at `y`, labelled `label`, and where it chose planes (`x`) a cross tagged `tag`
/// (`crowded` lines higher, see [`crowding`]).
#[allow(clippy::too_many_arguments)]
fn fitted_mark<'a, DB: DrawingBackend + 'a, Y: Ranged<ValueType = f64>>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<WithKeyPoints<LogCoord<f64>>, Y>>,
    span: (f64, f64),
    x: Option<f64>,
    y: f64,
    colour: RGBColor,
    label: &str,
    tag: &str,
    crowded: i32,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let style = colour.stroke_width(2);
    chart
        .draw_series(DashedLineSeries::new(
            [(span.0, y), (span.1, y)],
            6,
            4,
            colour.mix(0.7).stroke_width(1),
        ))?
        .label(label)
        .legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new([(0, 0), (18, 0)], colour.mix(0.7).stroke_width(1))
                + Cross::new((9, 0), 5, style)
        });
    if let Some(x) = x {
        // Left of the cross: the fitted points often lie at the right end of the axis.
        let font = ("sans-serif", 13)
            .into_font()
            .color(&colour)
            .pos(Pos::new(HPos::Right, VPos::Bottom));
        chart.draw_series([EmptyElement::at((x, y))
            + Cross::new((0, 0), 6, style)
            + Text::new(tag.to_string(), (-6, -4 - 14 * crowded), font)])?;
    }
    Ok(())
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
    let across = span(&plane_axis(results));
    chart
        .configure_mesh()
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .x_desc("reference planes per object (log)")
        .y_desc("frames per second (log)")
        .label_style(("sans-serif", 14))
        .draw()?;
    let groups = series(results);
    for (i, g) in groups.iter().enumerate() {
        if g.even.is_empty() {
            continue;
        }
        let colour = palette(i);
        let points: Vec<(f64, f64)> = g
            .even
            .iter()
            .map(|m| (m.config.settings.planes as f64, m.fps))
            .collect();
        dotted_line(
            &mut chart,
            points,
            colour,
            &format!("this renderer, {}", g.key),
        )?;
    }
    let fitted: Vec<(&Group<'_>, &Measurement)> = groups
        .iter()
        .flat_map(|g| g.fitted.iter().map(move |m| (g, *m)))
        .collect();
    let crowded = crowding(&fitted.iter().map(|f| f.1).collect::<Vec<_>>());
    for (j, (g, m)) in fitted.iter().enumerate() {
        let label = fitted_label(m, &format!("{:.1} fps, {}", m.fps, g.key));
        fitted_mark(
            &mut chart,
            across,
            fitted_x(m),
            m.fps,
            fitted_colour(j),
            &label,
            &fitted_tag(m),
            crowded[j],
        )?;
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
    let Some(Group {
        key, even, fitted, ..
    }) = groups.first()
    else {
        return Ok(());
    };
    let median = |m: &Measurement, i: usize| m.passes.get(PASSES[i]).map_or(0.0, |s| s.median);
    let total = |m: &Measurement| (0..PASSES.len()).map(|i| median(m, i)).sum::<f64>();
    let top = even
        .iter()
        .chain(fitted)
        .map(|m| total(m))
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
    let across = span(&plane_axis(results));
    chart
        .configure_mesh()
        .x_label_formatter(&tick_label)
        .x_desc("reference planes per object (log)")
        .y_desc("median GPU ms per frame")
        .max_light_lines(2)
        .label_style(("sans-serif", 14))
        .draw()?;
    // Draw the cumulative sums from the top down so each band shows one pass.
    for i in (0..PASSES.len()).rev().filter(|_| !even.is_empty()) {
        let colour = PASS_COLOURS[i];
        let points: Vec<(f64, f64)> = even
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
    // A fitted point: its passes stacked in a column where it chose planes, and its
    // total across.
    // Columns at (nearly) the same planes stand side by side.
    let columns = spread(fitted, 1.12);
    for (j, m) in fitted.iter().enumerate() {
        let x = columns[j];
        if let Some(x) = x {
            let mut below = 0.0;
            for (i, colour) in PASS_COLOURS.iter().enumerate() {
                let above = below + median(m, i);
                chart.draw_series([Rectangle::new(
                    [(x / 1.05, below), (x * 1.05, above)],
                    colour.mix(0.85).filled(),
                )])?;
                below = above;
            }
        }
        let label = fitted_label(m, &format!("{:.2} ms", total(m)));
        fitted_mark(
            &mut chart,
            across,
            x,
            total(m),
            fitted_colour(j),
            &label,
            &fitted_tag(m),
            0,
        )?;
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
    let Some(Group {
        key, even, fitted, ..
    }) = groups.first()
    else {
        return Ok(());
    };
    let mib = |b: u64| b as f64 / (1 << 20) as f64;
    let top = even
        .iter()
        .chain(fitted)
        .map(|m| {
            mib(
                (m.texture_bytes + m.light_visibility_bytes + m.beam_list_bytes)
                    .max(m.volumetric_bytes.unwrap_or(0)),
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
    let across = span(&plane_axis(results));
    chart
        .configure_mesh()
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .x_desc("reference planes per object (log)")
        .y_desc("MiB for all objects (log)")
        .label_style(("sans-serif", 14))
        .draw()?;
    let line = |f: &dyn Fn(&Measurement) -> u64| -> Vec<(f64, f64)> {
        even.iter()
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
        line(&|m| m.volumetric_bytes.unwrap_or(0)),
        RGBColor(210, 60, 50),
        "volumetric slices: one RGBA8 texture per plane, same resolution",
    )?;
    // A fitted point: what it holds with its beam lists (it has no even slices).
    let crowded = crowding(fitted);
    for (j, m) in fitted.iter().enumerate() {
        let bytes = mib(m.texture_bytes + m.light_visibility_bytes + m.beam_list_bytes);
        let label = fitted_label(m, &format!("{bytes:.1} MiB with its beam lists"));
        fitted_mark(
            &mut chart,
            across,
            fitted_x(m),
            bytes,
            fitted_colour(j),
            &label,
            &fitted_tag(m),
            crowded[j],
        )?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::tests::{fitted_measurement, measurement};
    use crate::passes::Method;

    fn even(planes: u32) -> Measurement {
        let mut m = measurement(true);
        m.config.settings.planes = planes;
        m
    }

    #[test]
    fn fitted_points_are_their_own_series_at_the_planes_they_chose() {
        let mut image_space = fitted_measurement(2.0);
        image_space.config.settings.method = Method::ImageSpace;
        let results = [even(4), fitted_measurement(0.5), even(1), image_space];
        let groups = series(&results);
        assert_eq!(groups.len(), 2);
        let planes = |ms: &[&Measurement]| -> Vec<u32> {
            ms.iter().map(|m| m.config.settings.planes).collect()
        };
        assert_eq!(planes(&groups[0].even), [1, 4]);
        assert_eq!(groups[0].fitted.len(), 1);
        assert!(groups[1].even.is_empty() && groups[1].fitted.len() == 1);
        // 7 planes over 2 objects, not the camera pass's 8 march samples; image-space
        // at the planes whose depths it marched.
        assert_eq!(fitted_x(groups[0].fitted[0]), Some(3.5));
        assert_eq!(fitted_x(groups[1].fitted[0]), Some(3.5));
        assert_eq!(fitted_x(&results[0]), None);
        assert_eq!(fitted_tag(&results[1]), "auto 0.5 px");
        assert!(
            fitted_label(&results[1], "x").contains("3.5 planes per object"),
            "{}",
            fitted_label(&results[1], "x")
        );
        // The axis reaches a fitted point beyond the even counts and the paper's.
        let mut wide = fitted_measurement(0.5);
        wide.fitted_planes.as_mut().unwrap()[0].planes = 393;
        let (lo, hi) = span(&plane_axis(&[even(4), wide]));
        assert!(lo < 4.0 && hi > 198.5, "{lo}..{hi}");

        // Mixed, fitted alone, and nothing at all: every chart is drawn.
        let dir = tempfile::tempdir().unwrap();
        for results in [&results[..], &results[1..2], &[]] {
            let mut staged = crate::output::Staged::new();
            let files = write_all(&mut staged, dir.path(), "d", results).unwrap();
            assert_eq!((files.len(), staged.len()), (6, 6));
        }
    }
}
