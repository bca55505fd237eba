//! `caustics accuracy`: each setting's error against the CPU reference of the same frame,
//! beside its GPU time measured in the same run by the harness.
//!
//! The reference ([`crate::reference`]) is traced once (it always models shadows); then
//! for every method, light visibility setting (shadows on, or off: the paper's model)
//! and plane count the GPU renders the same frame (same scene, time, sizes), its caustic maps and
//! picture are read back and compared ([`metrics`]), and the harness times the same
//! settings on the same renderer ([`crate::bench::measure_with`]). Results go to CSV and
//! JSON, charts (error against planes, error against GPU frame time with the Pareto
//! front) and side-by-side pictures: GPU, reference, difference.

pub mod charts;
pub mod metrics;

use std::path::Path;

use serde::Serialize;

use crate::bench::{self, Stats};
use crate::output::{self, ObjectMaps, Staged};
use crate::passes::{Method, Renderer, Settings};
use crate::reference::{self, Reference};
use crate::scene::Scene;
use crate::vk::Context;

pub use metrics::{ImageError, MapError, MapPair, MapView};

/// What `caustics accuracy` sweeps and how.
#[derive(Clone, Debug)]
pub struct Config {
    /// Sizes, texture size and water grid of every point (its plane count and method are
    /// replaced by the sweep's).
    pub settings: Settings,
    pub time: f32,
    pub planes: Vec<u32>,
    pub methods: Vec<Method>,
    /// Light visibility at each point: on ([`crate::passes::Toggles::shadows`]), off (the
    /// paper's model, nothing shadows the light), or both.
    pub shadows: Vec<bool>,
    /// Box-filter scale of the caustic-map errors, texels.
    pub filter: u32,
    pub reference: reference::Config,
    /// How the harness times each point.
    pub run: bench::Run,
}

impl Config {
    /// The points of the sweep: every method, shadows setting and plane count.
    pub fn points(&self) -> usize {
        self.methods.len() * self.shadows.len() * self.planes.len()
    }
}

/// One point of the sweep: its errors and its cost.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    pub method: Method,
    /// Whether light visibility was on (off: the paper's model).
    pub shadows: bool,
    pub planes: u32,
    /// Every object's caustic maps pooled.
    pub caustic: MapError,
    /// Per object.
    pub objects: Vec<(String, MapError)>,
    pub image: ImageError,
    pub gpu_frame_ms: Stats,
    pub caustic_map_ms: Stats,
    pub fps: f64,
}

/// Everything a run measured.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub device: bench::DeviceRecord,
    pub settings: Settings,
    pub time: f32,
    pub filter: u32,
    pub photons: u64,
    pub seed: u64,
    pub radius: f32,
    pub reference_seconds: f64,
    pub reference_flux: reference::Flux,
    pub points: Vec<Point>,
}

/// One GPU frame read back: the picture and every object's maps.
pub struct GpuFrame {
    pub image: image::RgbaImage,
    pub maps: Vec<ObjectMaps>,
}

/// Renders the frame at `time` with `settings` and reads it back.
pub fn render_gpu(
    ctx: &Context,
    scene: &Scene,
    settings: Settings,
    time: f32,
) -> anyhow::Result<GpuFrame> {
    let mut renderer = Renderer::new(ctx, scene, settings)?;
    let result = render_with(ctx, &mut renderer, scene, time);
    renderer.destroy(ctx);
    result
}

/// Renders the frame at `time` with `renderer` and reads it back.
fn render_with(
    ctx: &Context,
    renderer: &mut Renderer,
    scene: &Scene,
    time: f32,
) -> anyhow::Result<GpuFrame> {
    renderer.render(ctx, scene, time)?;
    Ok(GpuFrame {
        image: output::read_frame(ctx, renderer)?,
        maps: output::read_object_maps(ctx, renderer)?,
    })
}

/// The pairs of every object's GPU and reference maps, for [`metrics::compare_maps`].
pub fn map_pairs<'a>(gpu: &'a [ObjectMaps], reference: &'a Reference) -> Vec<MapPair<'a>> {
    gpu.iter()
        .zip(&reference.maps)
        .map(|(g, r)| MapPair {
            gpu: MapView {
                size: g.size,
                caustic: &g.caustic,
                depth: &g.depth,
            },
            reference: MapView {
                size: r.size,
                caustic: &r.caustic,
                depth: &r.depth,
            },
            halves: [&r.halves[0], &r.halves[1]],
            landing: &r.landing,
        })
        .collect()
}

/// The reference's two half-photon pictures, tone-mapped and encoded as the GPU's are.
pub fn reference_halves(reference: &Reference) -> Option<[image::RgbaImage; 2]> {
    let img = reference.image.as_ref()?;
    Some([0, 1].map(|h| output::srgb_image(img.width, img.height, &img.halves[h])))
}

/// Compares one GPU frame with the reference: pooled and per-object map errors, and the
/// picture's (zero when the reference has no picture).
pub fn compare(
    gpu: &GpuFrame,
    reference: &Reference,
    halves: Option<&[image::RgbaImage; 2]>,
    filter: u32,
) -> (MapError, Vec<(String, MapError)>, ImageError) {
    let pairs = map_pairs(&gpu.maps, reference);
    let pooled = metrics::compare_maps(&pairs, filter);
    let objects = gpu
        .maps
        .iter()
        .zip(&pairs)
        .map(|(m, p)| (m.name.clone(), metrics::compare_maps(&[*p], filter)))
        .collect();
    let image = match (&reference.image, halves) {
        (Some(r), Some(h)) => metrics::compare_images(&gpu.image, &r.srgb, [&h[0], &h[1]]),
        _ => ImageError::NONE,
    };
    (pooled, objects, image)
}

/// Runs the sweep: the reference, then every method, shadows setting and plane count on
/// the GPU (in that order, the plane count innermost). `tick`
/// is called after every GPU frame (the progress bar), with what is being measured. The
/// side-by-side pictures are staged into `staged`, in `out`.
pub fn run(
    ctx: &Context,
    scene: &Scene,
    config: &Config,
    out: &Path,
    staged: &mut Staged,
    reference_progress: bool,
    mut tick: impl FnMut(&str),
) -> anyhow::Result<Report> {
    staged.create_dir(out)?;
    let reference = reference::render(
        scene,
        &config.settings,
        config.time,
        &config.reference,
        reference_progress,
    )?;
    let halves = reference_halves(&reference);
    let mut points = Vec::new();
    let mut frame_counter = 0;
    let pictures = picture_planes(&config.planes);
    for &method in &config.methods {
        for &shadows in &config.shadows {
            for &planes in &config.planes {
                let settings = Settings {
                    planes,
                    method,
                    ..config.settings
                };
                let label = point_label(method, shadows, planes);
                // One renderer per point: the frame compared, then the harness's frames.
                let mut renderer = Renderer::new(ctx, scene, settings)?;
                renderer.toggles.shadows = shadows;
                let mut at_point = |renderer: &mut Renderer| -> anyhow::Result<Point> {
                    let gpu = render_with(ctx, renderer, scene, config.time)?;
                    let (caustic, objects, image) =
                        compare(&gpu, &reference, halves.as_ref(), config.filter);
                    if pictures.contains(&planes) {
                        charts::side_by_side(
                            staged,
                            &out.join(picture_name(method, shadows, planes)),
                            &label,
                            &gpu,
                            &reference,
                            config.filter,
                        )?;
                    }
                    let m = bench::measure_with(
                        ctx,
                        scene,
                        renderer,
                        bench::Config {
                            settings,
                            objects: scene.objects.len(),
                            shadows,
                        },
                        &config.run,
                        &mut None,
                        &mut frame_counter,
                        || tick(&label),
                    )?;
                    Ok(Point {
                        method,
                        shadows,
                        planes,
                        caustic,
                        objects,
                        image,
                        gpu_frame_ms: m.gpu_frame_ms,
                        caustic_map_ms: m
                            .passes
                            .get(crate::passes::caustic_map::CausticMap::NAME)
                            .copied()
                            .unwrap_or_default(),
                        fps: m.fps,
                    })
                };
                let point = at_point(&mut renderer);
                renderer.destroy(ctx);
                points.push(point?);
            }
        }
    }
    Ok(Report {
        device: bench::DeviceRecord::of(ctx),
        settings: config.settings,
        time: config.time,
        filter: config.filter,
        photons: reference.photons,
        seed: reference.seed,
        radius: reference.radius,
        reference_seconds: reference.seconds,
        reference_flux: reference.flux,
        points,
    })
}

/// What the progress bar and the side-by-side picture call a point:
/// `planes 4 planes`, `image-space 4 planes, no shadows`.
fn point_label(method: Method, shadows: bool, planes: u32) -> String {
    let no_shadows = if shadows { "" } else { ", no shadows" };
    format!("{} {planes} planes{no_shadows}", method.name())
}

/// The side-by-side picture of a point: `compare-planes-4.png`, with shadows off
/// `compare-planes-no-shadows-4.png`.
pub fn picture_name(method: Method, shadows: bool, planes: u32) -> String {
    let no_shadows = if shadows { "" } else { "-no-shadows" };
    format!("compare-{}{no_shadows}-{planes}.png", method.name())
}

/// The plane counts whose side-by-side pictures are written: the fewest, the most, and
/// one between.
fn picture_planes(planes: &[u32]) -> Vec<u32> {
    let mut sorted = planes.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    match sorted.len() {
        0 => vec![],
        n => vec![sorted[0], sorted[n / 2], sorted[n - 1]],
    }
}

/// The flat row of `accuracy.csv`.
#[derive(Serialize)]
struct CsvRow {
    method: &'static str,
    shadows: bool,
    planes: u32,
    filter_texels: u32,
    caustic_rel_rmse: f64,
    caustic_mare: f64,
    caustic_flux_error: f64,
    caustic_noise_rel_rmse: f64,
    caustic_noise_mare: f64,
    image_rmse: f64,
    image_flip: f64,
    image_noise_rmse: f64,
    image_noise_flip: f64,
    gpu_frame_ms: f64,
    caustic_map_ms: f64,
    fps: f64,
}

/// Stages `accuracy.csv`, `accuracy.json` and the charts into `out` (written at
/// `staged`'s commit); the files staged.
pub fn write_results(
    staged: &mut Staged,
    out: &Path,
    report: &Report,
) -> anyhow::Result<Vec<String>> {
    staged.create_dir(out)?;
    let csv_path = out.join("accuracy.csv");
    staged.write_with(&csv_path, |file| write_csv(file, report))?;
    let json_path = out.join("accuracy.json");
    staged.write(&json_path, serde_json::to_string_pretty(report)?)?;
    let mut files = vec![
        csv_path.display().to_string(),
        json_path.display().to_string(),
    ];
    files.extend(charts::write_all(staged, out, report)?);
    Ok(files)
}

/// `accuracy.csv`: one row per point.
fn write_csv(file: &mut impl std::io::Write, report: &Report) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(file);
    for p in &report.points {
        w.serialize(CsvRow {
            method: p.method.name(),
            shadows: p.shadows,
            planes: p.planes,
            filter_texels: report.filter,
            caustic_rel_rmse: p.caustic.rel_rmse,
            caustic_mare: p.caustic.mare,
            caustic_flux_error: p.caustic.flux_error,
            caustic_noise_rel_rmse: p.caustic.noise_rel_rmse,
            caustic_noise_mare: p.caustic.noise_mare,
            image_rmse: p.image.rmse,
            image_flip: p.image.flip,
            image_noise_rmse: p.image.noise_rmse,
            image_noise_flip: p.image.noise_flip,
            gpu_frame_ms: p.gpu_frame_ms.median,
            caustic_map_ms: p.caustic_map_ms.median,
            fps: p.fps,
        })?;
    }
    w.flush()?;
    Ok(())
}

/// The table printed at the end of a run.
pub fn summary(report: &Report) -> String {
    let mut s = format!(
        "reference: {} photons (seed {}), {:.1} s; caustic errors at {}x{} texels\n",
        report.photons, report.seed, report.reference_seconds, report.filter, report.filter
    );
    s += &format!(
        "{:<12} {:>7} {:>6} {:>10} {:>8} {:>9} {:>10} {:>8} {:>9} {:>9}\n",
        "method",
        "shadows",
        "planes",
        "rel RMSE",
        "MARE",
        "flux",
        "img RMSE",
        "FLIP",
        "GPU ms",
        "map ms"
    );
    for p in &report.points {
        s += &format!(
            "{:<12} {:>7} {:>6} {:>10.4} {:>8.4} {:>+9.4} {:>10.4} {:>8.4} {:>9.2} {:>9.2}\n",
            p.method.name(),
            if p.shadows { "on" } else { "off" },
            p.planes,
            p.caustic.rel_rmse,
            p.caustic.mare,
            p.caustic.flux_error,
            p.image.rmse,
            p.image.flip,
            p.gpu_frame_ms.median,
            p.caustic_map_ms.median
        );
    }
    if let Some(p) = report.points.first() {
        s += &format!(
            "{:<12} {:>7} {:>6} {:>10.4} {:>8.4} {:>9} {:>10.4} {:>8.4}\n",
            "ref. noise",
            "",
            "",
            p.caustic.noise_rel_rmse,
            p.caustic.noise_mare,
            "",
            p.image.noise_rmse,
            p.image.noise_flip
        );
    }
    s
}
