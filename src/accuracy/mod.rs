//! `caustics accuracy`: each setting's error against the CPU reference of the same frame,
//! beside its GPU time measured in the same run by the harness.
//!
//! The reference ([`crate::reference`]) is traced once (it always models shadows); then
//! for every method, light visibility setting (shadows on, or off: the paper's model)
//! and plane setting (an even count, or fitted planes at each tolerance) the GPU renders the same frame (same scene, time, sizes), its caustic maps and
//! picture are read back and compared ([`metrics`]), and the harness times the same
//! settings on the same renderer ([`crate::bench::measure_with`]). Results go to CSV and
//! JSON, charts (error against planes, error against GPU frame time with the Pareto
//! front) and side-by-side pictures: GPU, reference, difference.

pub mod charts;
pub mod metrics;

use std::path::Path;

use serde::Serialize;

use crate::bench::{self, FittedRecord, Stats};
use crate::output::{self, ObjectMaps, Staged};
use crate::passes::{Method, Planes, Renderer, Settings};
use crate::reference::{self, Reference};
use crate::scene::Scene;
use crate::vk::Context;

pub use metrics::{ImageError, MapError, MapPair, MapView};

/// What `caustics accuracy` sweeps and how.
#[derive(Clone, Debug)]
pub struct Config {
    /// Sizes, texture size and water grid of every point (its planes and method are
    /// replaced by the sweep's).
    pub settings: Settings,
    pub time: f32,
    /// Even plane counts, and `auto` once per tolerance of `tolerances`.
    pub planes: Vec<Planes>,
    /// The tolerances (texels) of the `auto` points.
    pub tolerances: Vec<f32>,
    /// The `auto` points' plane budget.
    pub budget: u32,
    pub methods: Vec<Method>,
    /// Light visibility at each point: on ([`crate::passes::Toggles::shadows`]), off (the
    /// paper's model, nothing shadows the light), or both.
    pub shadows: Vec<bool>,
    /// The water's reflection, in both the renderer and the reference
    /// ([`crate::passes::Toggles::reflection`]).
    pub reflection: bool,
    /// Box-filter scale of the caustic-map errors, texels.
    pub filter: u32,
    pub reference: reference::Config,
    /// How the harness times each point.
    pub run: bench::Run,
}

impl Config {
    /// The plane axis: `settings` at each even count, and at `auto` per tolerance.
    pub fn plane_settings(&self) -> Vec<Settings> {
        bench::sweep::plane_settings(self.settings, &self.planes, &self.tolerances, self.budget)
    }

    /// The points of the sweep: every method, shadows setting and plane setting.
    pub fn points(&self) -> usize {
        self.methods.len() * self.shadows.len() * self.plane_settings().len()
    }
}

/// One point of the sweep: its errors and its cost.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    pub method: Method,
    /// Whether light visibility was on (off: the paper's model).
    pub shadows: bool,
    /// An even count (image-space: march samples), or `auto` (fitted planes; image-space
    /// then marches at their depths).
    #[serde(serialize_with = "bench::serialize_planes")]
    pub planes: Planes,
    /// With fitted planes: their tolerance (texels) and budget.
    pub plane_tolerance: Option<f32>,
    pub plane_budget: Option<u32>,
    /// With fitted planes and the planes method: the planes each object had in the
    /// frame compared.
    pub fitted_planes: Option<Vec<FittedRecord>>,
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
    let plane_settings = config.plane_settings();
    for &method in &config.methods {
        for &shadows in &config.shadows {
            for planes in &plane_settings {
                let settings = Settings { method, ..*planes };
                let label = point_label(&settings, shadows);
                // One renderer per point: the frame compared, then the harness's frames.
                let mut renderer = Renderer::new(ctx, scene, settings)?;
                renderer.toggles.shadows = shadows;
                renderer.toggles.reflection = config.reflection;
                let mut at_point = |renderer: &mut Renderer| -> anyhow::Result<Point> {
                    let gpu = render_with(ctx, renderer, scene, config.time)?;
                    let fitted_planes = renderer
                        .fitted_planes(ctx)
                        .transpose()?
                        .map(|p| p.iter().map(FittedRecord::of).collect());
                    let (caustic, objects, image) =
                        compare(&gpu, &reference, halves.as_ref(), config.filter);
                    if pictured(&plane_settings, &settings) {
                        charts::side_by_side(
                            staged,
                            &out.join(picture_name(&settings, shadows)),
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
                            reflection: config.reflection,
                            floor: false,
                        },
                        &config.run,
                        &mut None,
                        &mut frame_counter,
                        || tick(&label),
                    )?;
                    Ok(Point {
                        method,
                        shadows,
                        planes: settings.plane_setting(),
                        plane_tolerance: settings.fitted.map(|f| f.tolerance),
                        plane_budget: settings.fitted.map(|f| f.budget),
                        fitted_planes,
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
/// `planes 4 planes`, `image-space 4 planes, no shadows`, `planes auto 0.5 px`.
fn point_label(settings: &Settings, shadows: bool) -> String {
    let no_shadows = if shadows { "" } else { ", no shadows" };
    let planes = match settings.fitted {
        Some(_) => settings.planes_label(),
        None => format!("{} planes", settings.planes),
    };
    format!("{} {planes}{no_shadows}", settings.method.name())
}

/// The side-by-side picture of a point: `compare-planes-4.png`, with shadows off
/// `compare-planes-no-shadows-4.png`, with fitted planes at 0.5 texels
/// `compare-planes-auto-0.5.png`.
pub fn picture_name(settings: &Settings, shadows: bool) -> String {
    let no_shadows = if shadows { "" } else { "-no-shadows" };
    let planes = match settings.fitted {
        Some(c) => format!("auto-{}", c.tolerance),
        None => settings.planes.to_string(),
    };
    format!(
        "compare-{}{no_shadows}-{planes}.png",
        settings.method.name()
    )
}

/// Whether the side-by-side pictures of the point `settings` of the plane axis
/// `planes` are written: at every fitted point, and at the even counts
/// [`picture_planes`] picks.
fn pictured(planes: &[Settings], settings: &Settings) -> bool {
    let even: Vec<u32> = planes
        .iter()
        .filter(|s| s.fitted.is_none())
        .map(|s| s.planes)
        .collect();
    settings.fitted.is_some() || picture_planes(&even).contains(&settings.planes)
}

/// The even plane counts whose side-by-side pictures are written: the fewest, the
/// most, and one between.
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
    #[serde(serialize_with = "bench::serialize_planes")]
    planes: Planes,
    plane_tolerance: Option<f32>,
    plane_budget: Option<u32>,
    /// Fitted planes over all objects in the frame compared.
    fitted_planes: Option<u32>,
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
            plane_tolerance: p.plane_tolerance,
            plane_budget: p.plane_budget,
            fitted_planes: p
                .fitted_planes
                .as_deref()
                .map(|f| FittedRecord::totals(f).0),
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
        "{:<12} {:>7} {:>6} {:>6} {:>10} {:>8} {:>9} {:>10} {:>8} {:>9} {:>9}\n",
        "method",
        "shadows",
        "planes",
        "tol px",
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
            "{:<12} {:>7} {:>6} {:>6} {:>10.4} {:>8.4} {:>+9.4} {:>10.4} {:>8.4} {:>9.2} {:>9.2}\n",
            p.method.name(),
            if p.shadows { "on" } else { "off" },
            p.planes.to_string(),
            p.plane_tolerance
                .map_or_else(|| "-".to_string(), |t| t.to_string()),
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
            "{:<12} {:>7} {:>6} {:>6} {:>10.4} {:>8.4} {:>9} {:>10.4} {:>8.4}\n",
            "ref. noise",
            "",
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::PlaneChoice;

    #[test]
    fn fitted_points_have_labels_and_pictures_of_their_own() {
        let even = |n| Settings::default().with_planes(Planes::Even(n), PlaneChoice::default());
        let auto = |tolerance| {
            Settings::default().with_planes(
                Planes::Auto,
                PlaneChoice {
                    tolerance,
                    budget: 256,
                },
            )
        };
        assert_eq!(point_label(&even(4), true), "planes 4 planes");
        assert_eq!(point_label(&auto(0.5), true), "planes auto 0.5 px");
        let image_space = Settings {
            method: Method::ImageSpace,
            ..auto(2.0)
        };
        assert_eq!(
            point_label(&image_space, false),
            "image-space auto 2 px, no shadows"
        );
        assert_eq!(picture_name(&even(4), true), "compare-planes-4.png");
        assert_eq!(
            picture_name(&auto(0.5), true),
            "compare-planes-auto-0.5.png"
        );
        assert_eq!(
            picture_name(&image_space, false),
            "compare-image-space-no-shadows-auto-2.png"
        );
        // Every fitted point is pictured, and of the even counts the fewest, the most
        // and one between.
        let axis = [even(1), even(2), even(5), even(10), auto(0.5), auto(2.0)];
        let pictured: Vec<bool> = axis.iter().map(|s| pictured(&axis, s)).collect();
        assert_eq!(pictured, [true, false, true, true, true, true]);
    }

    #[test]
    fn auto_points_come_once_per_tolerance_after_the_counts_given_before() {
        let config = Config {
            settings: Settings::default(),
            time: 1.0,
            planes: vec![Planes::Even(2), Planes::Auto, Planes::Even(8)],
            tolerances: vec![0.5, 2.0],
            budget: 32,
            methods: vec![Method::Planes],
            shadows: vec![true, false],
            reflection: true,
            filter: 4,
            reference: reference::Config::default(),
            run: bench::Run {
                warmup: 0,
                frames: 1,
                duration: None,
                fine: false,
                capture_frame: None,
            },
        };
        let labels: Vec<String> = config
            .plane_settings()
            .iter()
            .map(|s| point_label(s, true))
            .collect();
        assert_eq!(
            labels,
            [
                "planes 2 planes",
                "planes auto 0.5 px",
                "planes auto 2 px",
                "planes 8 planes"
            ]
        );
        assert_eq!(config.points(), 4 * 2);
        assert!(
            config.plane_settings()[1..3]
                .iter()
                .all(|s| s.fitted.is_some_and(|c| c.budget == 32))
        );
    }
}
