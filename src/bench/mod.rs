//! The headless profiling harness behind `caustics bench`: frame rate and per-pass GPU
//! time against the number of reference planes (the paper's study) and at fitted planes
//! (`auto`, per tolerance, with the planes they chose), and the memory the method holds
//! against what the volumetric-slice method would hold.
//!
//! Frames run as a real-time renderer runs them: [`crate::passes::FRAMES_IN_FLIGHT`] in flight, each
//! with its own query pool, whose results are read when its slot comes round again,
//! never with a stall per frame. The water keeps moving (time advances by 1/60 s a
//! frame), so every frame rebuilds every texture from new water.
//!
//! [`sweep`] makes a sweep's points and measures them in turn; [`charts`] draws the
//! results.

pub mod charts;
pub mod sweep;

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use serde::Serialize;

use crate::capture::FrameCapture;
use crate::passes::caustic_map::ObjectPlanes;
use crate::passes::{FrameTimings, PASSES, Planes, Renderer, Settings};
use crate::scene::{MAX_OBJECTS, Scene};
use crate::shader_compiler::ShaderSet;
use crate::vk::Context;

/// The paper's measurements (section 4 and Fig. 6b): 512x512 on a GeForce 6800.
pub const PAPER_FPS: [(u32, f64); 2] = [(5, 10.7), (50, 2.2)];

/// One point of the sweep. The results files give its planes as [`ConfigRecord`] does.
#[derive(Clone, Copy, Debug, Serialize)]
#[serde(into = "ConfigRecord")]
pub struct Config {
    pub settings: Settings,
    /// Objects in the scene (see [`with_objects`]).
    pub objects: usize,
    /// Light visibility on ([`crate::passes::Toggles::shadows`]); off, the paper's model
    /// is drawn and the light visibility pass skipped.
    pub shadows: bool,
    /// The water's reflection ([`crate::passes::Toggles::reflection`]); off, the paper's
    /// picture is drawn and the reflection pass skipped.
    pub reflection: bool,
    /// The floor (`bench --floor`): the raster passes' fragment shaders cut to the
    /// writes and reads they cannot do without ([`ShaderSet::floor`]), the same
    /// geometry, targets and compute steps.
    pub floor: bool,
}

/// A [`Config`] as the results files hold it: with fitted planes `settings.planes` is
/// only the camera pass's march samples, so the planes are given apart, as `planes`
/// (`16` or `"auto"`), `plane_tolerance` and `plane_budget` (null for even planes).
#[derive(Serialize)]
pub struct ConfigRecord {
    pub settings: Settings,
    pub objects: usize,
    pub shadows: bool,
    pub reflection: bool,
    pub floor: bool,
    #[serde(serialize_with = "serialize_planes")]
    pub planes: Planes,
    pub plane_tolerance: Option<f32>,
    pub plane_budget: Option<u32>,
}

impl From<Config> for ConfigRecord {
    fn from(c: Config) -> Self {
        let s = c.settings;
        ConfigRecord {
            settings: s,
            objects: c.objects,
            shadows: c.shadows,
            reflection: c.reflection,
            floor: c.floor,
            planes: s.plane_setting(),
            plane_tolerance: s.fitted.map(|f| f.tolerance),
            plane_budget: s.fitted.map(|f| f.budget),
        }
    }
}

/// Planes as the results files write them: an even count as its number, fitted planes
/// as `"auto"` (for `#[serde(serialize_with)]`).
pub fn serialize_planes<S: serde::Serializer>(planes: &Planes, s: S) -> Result<S::Ok, S::Error> {
    match planes {
        Planes::Even(n) => s.serialize_u32(*n),
        Planes::Auto => s.serialize_str("auto"),
    }
}

/// The planes of `settings` in words: `16 planes`, or `planes auto 0.5 px` (fitted, at
/// that tolerance).
pub fn planes_text(settings: &Settings) -> String {
    match settings.fitted {
        Some(c) => format!("planes auto {} px", c.tolerance),
        None => format!("{} planes", settings.planes),
    }
}

impl std::fmt::Display for Config {
    /// The point in one line, as the progress bar names it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self.settings;
        write!(
            f,
            "{}, {}, {}x{}, textures {}, water {}, {} objects{}{}{}",
            s.method,
            planes_text(&s),
            s.size[0],
            s.size[1],
            s.texture_size,
            s.water_grid,
            self.objects,
            if self.shadows { "" } else { ", no shadows" },
            if self.reflection {
                ""
            } else {
                ", no reflection"
            },
            if self.floor { ", floor" } else { "" }
        )
    }
}

/// How long each point runs.
#[derive(Clone, Copy, Debug)]
pub struct Run {
    pub warmup: u32,
    /// Frames measured, unless `duration` ends the point first (at least 3 frames).
    pub frames: u32,
    pub duration: Option<Duration>,
    pub fine: bool,
    /// Global index (over the whole sweep) of the frame to capture with RenderDoc.
    pub capture_frame: Option<u64>,
}

/// Median and spread of one quantity over the measured frames.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Stats {
    pub median: f64,
    pub p5: f64,
    pub p95: f64,
}

impl Stats {
    pub fn of(values: &[f64]) -> Stats {
        if values.is_empty() {
            return Stats::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        Stats {
            median: at(0.5),
            p5: at(0.05),
            p95: at(0.95),
        }
    }
}

/// The device a result was measured on.
#[derive(Clone, Debug, Serialize)]
pub struct DeviceRecord {
    pub device: String,
    pub driver: String,
    pub api_version: String,
    pub slab_test: String,
    /// The camera pass visits only the objects some ray of a subgroup may meet (the
    /// device has subgroup arithmetic in fragment shaders); else every object.
    pub fragment_subgroups: bool,
}

impl DeviceRecord {
    pub fn of(ctx: &Context) -> DeviceRecord {
        DeviceRecord {
            device: ctx.info.name.clone(),
            driver: format!("{} {}", ctx.info.driver_name, ctx.info.driver_version),
            api_version: ctx.info.api_version.clone(),
            slab_test: format!("{:?}", crate::passes::SlabTest::of(ctx)),
            fragment_subgroups: ctx.info.fragment_subgroups,
        }
    }
}

/// The fitted planes one object had in a point's last frame.
#[derive(Clone, Debug, Serialize)]
pub struct FittedRecord {
    pub object: String,
    pub planes: u32,
    /// The worst plane's error in texels.
    pub worst_error: f32,
    /// Beams listed on its planes, and those dropped because the list was full.
    pub beams: u32,
    pub dropped: u32,
}

impl FittedRecord {
    pub fn of(p: &ObjectPlanes) -> Self {
        FittedRecord {
            object: p.object.clone(),
            planes: p.planes(),
            worst_error: p.worst_error,
            beams: p.beams,
            dropped: p.dropped,
        }
    }

    /// Planes over all `objects`, and the worst error of any.
    pub fn totals(objects: &[FittedRecord]) -> (u32, f32) {
        let planes = objects.iter().map(|o| o.planes).sum();
        let worst = objects.iter().map(|o| o.worst_error).fold(0.0, f32::max);
        (planes, worst)
    }

    /// Planes per object on average: where charts put a fitted point on the plane axis.
    pub fn per_object(objects: &[FittedRecord]) -> Option<f64> {
        let (planes, _) = Self::totals(objects);
        (!objects.is_empty()).then(|| planes as f64 / objects.len() as f64)
    }
}

/// Everything measured at one point of the sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Measurement {
    pub config: Config,
    pub frames: usize,
    /// Per pass of [`PASSES`], GPU ms.
    pub passes: BTreeMap<String, Stats>,
    pub gpu_frame_ms: Stats,
    /// Wall time between consecutive submissions in the measured run.
    pub cpu_frame_ms: Stats,
    /// Frames per second of wall time over the measured run.
    pub fps: f64,
    /// Bytes each object's textures hold (gpu-allocator's report), summed over objects;
    /// their visibility maps included.
    pub texture_bytes: u64,
    /// Bytes of the light visibility's depth maps and water shares (held whether or not
    /// shadows are on).
    pub light_visibility_bytes: u64,
    /// Bytes of the reflection's mirror view (image, depth, buffer and tiles; held
    /// whether or not reflection is on).
    pub reflection_bytes: u64,
    /// Bytes of the caustic pass's beam lists (planes x water triangles x objects x 4).
    pub beam_list_bytes: u64,
    /// What the volumetric-slice method would hold: one RGBA8 texture per plane, at the
    /// same resolution, per object; none for fitted planes, which have no even slices.
    pub volumetric_bytes: Option<u64>,
    /// With fitted planes (and the planes method), the planes each object had in the
    /// last frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fitted_planes: Option<Vec<FittedRecord>>,
    /// With `--fine`: every timed scope, GPU ms.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub scopes: BTreeMap<String, Stats>,
    /// Every measured frame: GPU ms of the frame and of each pass, in [`PASSES`] order.
    pub per_frame: Vec<FrameRecord>,
}

#[derive(Clone, Debug, Serialize)]
pub struct FrameRecord {
    pub gpu_frame_ms: f64,
    /// In [`PASSES`] order; 0 for a pass that did not run (light visibility without
    /// shadows).
    pub passes_ms: [f64; PASSES.len()],
    pub cpu_frame_ms: f64,
}

/// The flat row of `bench.csv` (the JSON holds the same and more).
#[derive(Serialize)]
struct CsvRow<'a> {
    device: &'a str,
    driver: &'a str,
    api_version: &'a str,
    slab_test: &'a str,
    fragment_subgroups: bool,
    method: &'static str,
    #[serde(serialize_with = "serialize_planes")]
    planes: Planes,
    plane_tolerance: Option<f32>,
    plane_budget: Option<u32>,
    /// Planes over all objects in the last frame, and the worst one's error (fitted).
    fitted_planes: Option<u32>,
    fitted_worst_error: Option<f32>,
    width: u32,
    height: u32,
    texture_size: u32,
    water_grid: u32,
    objects: usize,
    shadows: bool,
    floor: bool,
    frames: usize,
    object_textures_median_ms: f64,
    object_textures_p5_ms: f64,
    object_textures_p95_ms: f64,
    light_visibility_median_ms: f64,
    light_visibility_p5_ms: f64,
    light_visibility_p95_ms: f64,
    caustic_map_median_ms: f64,
    caustic_map_p5_ms: f64,
    caustic_map_p95_ms: f64,
    reflection_median_ms: f64,
    reflection_p5_ms: f64,
    reflection_p95_ms: f64,
    camera_pass_median_ms: f64,
    camera_pass_p5_ms: f64,
    camera_pass_p95_ms: f64,
    gpu_frame_median_ms: f64,
    gpu_frame_p5_ms: f64,
    gpu_frame_p95_ms: f64,
    cpu_frame_median_ms: f64,
    cpu_frame_p5_ms: f64,
    cpu_frame_p95_ms: f64,
    fps: f64,
    texture_bytes: u64,
    light_visibility_bytes: u64,
    reflection_bytes: u64,
    beam_list_bytes: u64,
    volumetric_bytes: Option<u64>,
}

/// The scene with `count` objects: its own, with the last repeated (on a grid across
/// the floor, 0.9 m apart) or dropped until there are `count`.
pub fn with_objects(scene: &Scene, count: usize) -> anyhow::Result<Scene> {
    anyhow::ensure!(
        (1..=MAX_OBJECTS).contains(&count),
        "the number of objects must be within 1..={MAX_OBJECTS}"
    );
    let mut desc = scene.desc.clone();
    let last = desc
        .objects
        .last()
        .cloned()
        .context("the scene has no object to repeat")?;
    desc.objects.truncate(count);
    let offsets = [
        (-0.9, 0.0),
        (0.9, 0.0),
        (0.0, -0.9),
        (0.0, 0.9),
        (-0.9, -0.9),
        (0.9, 0.9),
        (-0.9, 0.9),
        (0.9, -0.9),
    ];
    for i in 0..count.saturating_sub(desc.objects.len()) {
        let mut copy = last.clone();
        let (dx, dz) = offsets[i % offsets.len()];
        copy.name = format!("{} {}", last.name, i + 2);
        copy.position[0] += dx;
        copy.position[2] += dz;
        desc.objects.push(copy);
    }
    Scene::from_desc(desc, Path::new("."))
}

/// Measures one point of the sweep. `frame_counter` counts frames over the sweep, for
/// `capture_frame`; `tick` is called after every frame (the progress bar).
pub fn measure(
    ctx: &Context,
    scene: &Scene,
    config: Config,
    run: &Run,
    capture: &mut Option<FrameCapture>,
    frame_counter: &mut u64,
    mut tick: impl FnMut(),
) -> anyhow::Result<Measurement> {
    let scene = with_objects(scene, config.objects)?;
    let shaders = ShaderSet::built_in();
    let shaders = if config.floor {
        shaders.floor()
    } else {
        shaders
    };
    let mut renderer = Renderer::with_shaders(ctx, &scene, config.settings, &shaders)?;
    let result = measure_with(
        ctx,
        &scene,
        &mut renderer,
        config,
        run,
        capture,
        frame_counter,
        &mut tick,
    );
    renderer.destroy(ctx);
    result
}

/// As [`measure`], with a renderer built for `scene` (which holds `config.objects`
/// objects) and `config.settings`; its shadows toggle is set to `config.shadows`.
#[allow(clippy::too_many_arguments)]
pub fn measure_with(
    ctx: &Context,
    scene: &Scene,
    renderer: &mut Renderer,
    config: Config,
    run: &Run,
    capture: &mut Option<FrameCapture>,
    frame_counter: &mut u64,
    mut tick: impl FnMut(),
) -> anyhow::Result<Measurement> {
    renderer.fine_timestamps = run.fine;
    renderer.toggles.shadows = config.shadows;
    renderer.toggles.reflection = config.reflection;
    let (timings, cpu_ms, wall) =
        run_frames(ctx, scene, renderer, run, capture, frame_counter, &mut tick)?;
    let texture_bytes: u64 = renderer.texture_bytes().iter().map(|t| t.1).sum();
    let beam_list_bytes = renderer.beam_list_bytes(ctx);
    let light_visibility_bytes = renderer.light_visibility_bytes();
    let reflection_bytes = renderer.reflection_bytes();
    let fitted_planes = renderer
        .fitted_planes(ctx)
        .transpose()?
        .map(|p| p.iter().map(FittedRecord::of).collect());

    let frames = timings.len();
    let gpu: Vec<f64> = timings.iter().map(FrameTimings::frame_ms).collect();
    let mut passes = BTreeMap::new();
    for p in PASSES {
        let ms: Vec<f64> = timings
            .iter()
            .map(|t| t.get(p).unwrap_or_default())
            .collect();
        passes.insert(p.to_string(), Stats::of(&ms));
    }
    let mut scopes = BTreeMap::new();
    if run.fine {
        let mut by_name: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for t in &timings {
            for (name, ms) in &t.scopes {
                by_name.entry(name.clone()).or_default().push(*ms);
            }
        }
        scopes = by_name
            .into_iter()
            .map(|(k, v)| (k, Stats::of(&v)))
            .collect();
    }
    let per_frame = timings
        .iter()
        .zip(&cpu_ms)
        .map(|(t, cpu)| {
            let p = t.passes();
            FrameRecord {
                gpu_frame_ms: t.frame_ms(),
                passes_ms: std::array::from_fn(|i| p[i].1),
                cpu_frame_ms: *cpu,
            }
        })
        .collect();
    let s = config.settings;
    Ok(Measurement {
        config,
        frames,
        passes,
        gpu_frame_ms: Stats::of(&gpu),
        cpu_frame_ms: Stats::of(&cpu_ms),
        fps: frames as f64 / wall.as_secs_f64().max(1e-9),
        texture_bytes,
        light_visibility_bytes,
        reflection_bytes,
        beam_list_bytes,
        volumetric_bytes: s.fitted.is_none().then(|| {
            config.objects as u64
                * s.planes as u64
                * s.texture_size as u64
                * s.texture_size as u64
                * 4
        }),
        fitted_planes,
        scopes,
        per_frame,
    })
}

/// Warm-up, then the measured frames; returns each measured frame's timings, the wall
/// time between its submission and the previous one, and the run's total wall time.
#[allow(clippy::type_complexity)]
fn run_frames(
    ctx: &Context,
    scene: &Scene,
    renderer: &mut Renderer,
    run: &Run,
    capture: &mut Option<FrameCapture>,
    frame_counter: &mut u64,
    tick: &mut impl FnMut(),
) -> anyhow::Result<(Vec<FrameTimings>, Vec<f64>, Duration)> {
    let mut time = 0.0f32;
    let mut submit = |renderer: &mut Renderer,
                      capture: &mut Option<FrameCapture>|
     -> anyhow::Result<Option<FrameTimings>> {
        let capturing = run.capture_frame == Some(*frame_counter) && capture.is_some();
        if capturing && let Some(c) = capture.as_mut() {
            c.start();
        }
        let done = renderer.submit(ctx, scene, time)?;
        if capturing && let Some(c) = capture.as_mut() {
            let path = c.end()?;
            eprintln!(
                "RenderDoc capture of frame {}: {}",
                *frame_counter,
                path.display()
            );
        }
        *frame_counter += 1;
        time += 1.0 / 60.0;
        Ok(done)
    };
    for _ in 0..run.warmup {
        submit(renderer, capture)?;
        tick();
    }
    // Warm-up frames are waited for and their timings dropped.
    renderer.finish(ctx)?;
    let start = Instant::now();
    let mut last = start;
    let mut timings = Vec::new();
    let mut cpu_ms = Vec::new();
    let mut submitted = 0u32;
    loop {
        let enough_frames = submitted >= run.frames;
        let out_of_time = run.duration.is_some_and(|d| start.elapsed() >= d) && submitted >= 3;
        if (run.duration.is_none() && enough_frames) || out_of_time {
            break;
        }
        if let Some(t) = submit(renderer, capture)? {
            timings.push(t);
        }
        let now = Instant::now();
        cpu_ms.push((now - last).as_secs_f64() * 1e3);
        last = now;
        submitted += 1;
        tick();
    }
    timings.extend(renderer.finish(ctx)?);
    let wall = start.elapsed();
    Ok((timings, cpu_ms, wall))
}

/// Stages `bench.csv` and `bench.json` into `dir` (written at `staged`'s commit).
pub fn write_results(
    staged: &mut crate::output::Staged,
    dir: &Path,
    device: &DeviceRecord,
    results: &[Measurement],
) -> anyhow::Result<()> {
    staged.create_dir(dir)?;
    let csv_path = dir.join("bench.csv");
    staged.write_with(&csv_path, |file| write_csv(file, device, results))?;
    #[derive(Serialize)]
    struct Json<'a> {
        device: &'a DeviceRecord,
        paper_fps: &'a [(u32, f64)],
        results: &'a [Measurement],
    }
    let json_path = dir.join("bench.json");
    staged.write(
        &json_path,
        serde_json::to_string_pretty(&Json {
            device,
            paper_fps: &PAPER_FPS,
            results,
        })?,
    )?;
    Ok(())
}

/// `bench.csv`: one row per measurement.
fn write_csv(
    file: &mut impl std::io::Write,
    device: &DeviceRecord,
    results: &[Measurement],
) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(file);
    for m in results {
        let s = m.config.settings;
        let p = |name: &str| m.passes.get(name).copied().unwrap_or_default();
        let [ot, lv, cm, rf, cp] = PASSES.map(p);
        let fitted = m.fitted_planes.as_deref().map(FittedRecord::totals);
        w.serialize(CsvRow {
            device: &device.device,
            driver: &device.driver,
            api_version: &device.api_version,
            slab_test: &device.slab_test,
            fragment_subgroups: device.fragment_subgroups,
            method: s.method.name(),
            planes: s.plane_setting(),
            plane_tolerance: s.fitted.map(|f| f.tolerance),
            plane_budget: s.fitted.map(|f| f.budget),
            fitted_planes: fitted.map(|f| f.0),
            fitted_worst_error: fitted.map(|f| f.1),
            width: s.size[0],
            height: s.size[1],
            texture_size: s.texture_size,
            water_grid: s.water_grid,
            objects: m.config.objects,
            shadows: m.config.shadows,
            floor: m.config.floor,
            frames: m.frames,
            object_textures_median_ms: ot.median,
            object_textures_p5_ms: ot.p5,
            object_textures_p95_ms: ot.p95,
            light_visibility_median_ms: lv.median,
            light_visibility_p5_ms: lv.p5,
            light_visibility_p95_ms: lv.p95,
            caustic_map_median_ms: cm.median,
            caustic_map_p5_ms: cm.p5,
            caustic_map_p95_ms: cm.p95,
            reflection_median_ms: rf.median,
            reflection_p5_ms: rf.p5,
            reflection_p95_ms: rf.p95,
            camera_pass_median_ms: cp.median,
            camera_pass_p5_ms: cp.p5,
            camera_pass_p95_ms: cp.p95,
            gpu_frame_median_ms: m.gpu_frame_ms.median,
            gpu_frame_p5_ms: m.gpu_frame_ms.p5,
            gpu_frame_p95_ms: m.gpu_frame_ms.p95,
            cpu_frame_median_ms: m.cpu_frame_ms.median,
            cpu_frame_p5_ms: m.cpu_frame_ms.p5,
            cpu_frame_p95_ms: m.cpu_frame_ms.p95,
            fps: m.fps,
            texture_bytes: m.texture_bytes,
            light_visibility_bytes: m.light_visibility_bytes,
            reflection_bytes: m.reflection_bytes,
            beam_list_bytes: m.beam_list_bytes,
            volumetric_bytes: m.volumetric_bytes,
        })?;
    }
    w.flush()?;
    Ok(())
}

/// The summary table printed on stdout: per point its settings (for fitted planes
/// `auto`, the tolerance, the budget and the planes chosen over all objects), frame
/// rate, GPU frame time and the median of each of [`PASSES`], and memory.
pub fn summary(results: &[Measurement]) -> String {
    let mut out = format!(
        "{:>11} {:>6} {:>6} {:>6} {:>6} {:>9} {:>7} {:>5} {:>4} {:>7} {:>5} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10}\n",
        "method",
        "planes",
        "tol px",
        "budget",
        "chosen",
        "size",
        "texture",
        "grid",
        "obj",
        "shadows",
        "floor",
        "fps",
        "GPU ms",
        "objects",
        "light",
        "caustic",
        "reflect.",
        "camera",
        "tex MiB",
        "slices MiB"
    );
    let or_dash = |v: Option<String>| v.unwrap_or_else(|| "-".to_string());
    for m in results {
        let s = m.config.settings;
        let [ot, lv, cm, rf, cp] = PASSES.map(|p| m.passes.get(p).map_or(0.0, |s| s.median));
        let chosen = m
            .fitted_planes
            .as_deref()
            .map(|f| FittedRecord::totals(f).0.to_string());
        out.push_str(&format!(
            "{:>11} {:>6} {:>6} {:>6} {:>6} {:>9} {:>7} {:>5} {:>4} {:>7} {:>5} {:>8.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>10.1} {:>10}\n",
            s.method.name(),
            s.plane_setting().to_string(),
            or_dash(s.fitted.map(|f| f.tolerance.to_string())),
            or_dash(s.fitted.map(|f| f.budget.to_string())),
            or_dash(chosen),
            format!("{}x{}", s.size[0], s.size[1]),
            s.texture_size,
            s.water_grid,
            m.config.objects,
            if m.config.shadows { "on" } else { "off" },
            if m.config.floor { "yes" } else { "-" },
            m.fps,
            m.gpu_frame_ms.median,
            ot,
            lv,
            cm,
            rf,
            cp,
            m.texture_bytes as f64 / (1 << 20) as f64,
            or_dash(
                m.volumetric_bytes
                    .map(|b| format!("{:.1}", b as f64 / (1 << 20) as f64))
            ),
        ));
    }
    out
}

/// With `--floor`: each point's passes and frame against its floor (the point measured
/// right after it with [`Config::floor`]), as `time / floor = ratio` in ms; `None`
/// without floor points.
pub fn floor_table(results: &[Measurement]) -> Option<String> {
    let pairs: Vec<(&Measurement, &Measurement)> = results
        .windows(2)
        .filter(|w| !w[0].config.floor && w[1].config.floor)
        .map(|w| (&w[0], &w[1]))
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let mut out = format!("{:>32}", "against the floor (ms)");
    for p in PASSES {
        out.push_str(&format!(" {p:>24}"));
    }
    out.push_str(&format!(" {:>24}\n", "frame"));
    let cell = |ms: f64, floor: f64| {
        let ratio = if floor > 0.0 {
            format!("{:.1}x", ms / floor)
        } else {
            "-".to_string()
        };
        format!("{ms:.2} / {floor:.2} = {ratio}")
    };
    for (m, f) in pairs {
        let s = m.config.settings;
        out.push_str(&format!(
            "{:>32}",
            format!("{}, {}", s.method, planes_text(&s))
        ));
        for p in PASSES {
            let median = |m: &Measurement| m.passes.get(p).map_or(0.0, |s| s.median);
            out.push_str(&format!(" {:>24}", cell(median(m), median(f))));
        }
        out.push_str(&format!(
            " {:>24}\n",
            cell(m.gpu_frame_ms.median, f.gpu_frame_ms.median)
        ));
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_set() {
        let v: Vec<f64> = (1..=101).map(f64::from).collect();
        let s = Stats::of(&v);
        assert_eq!((s.p5, s.median, s.p95), (6.0, 51.0, 96.0));
        assert_eq!(Stats::of(&[]).median, 0.0);
    }

    pub(crate) fn measurement(shadows: bool) -> Measurement {
        let stats = |ms: f64| Stats {
            median: ms,
            p5: ms,
            p95: ms,
        };
        Measurement {
            config: Config {
                settings: Settings::default(),
                objects: 2,
                shadows,
                reflection: true,
                floor: false,
            },
            frames: 1,
            passes: PASSES
                .iter()
                .enumerate()
                .map(|(i, p)| (p.to_string(), stats(1.0 + i as f64)))
                .collect(),
            gpu_frame_ms: stats(20.0),
            cpu_frame_ms: stats(21.0),
            fps: 50.0,
            texture_bytes: 100,
            light_visibility_bytes: 7,
            reflection_bytes: 5,
            beam_list_bytes: 3,
            volumetric_bytes: Some(9),
            fitted_planes: None,
            scopes: BTreeMap::new(),
            per_frame: vec![FrameRecord {
                gpu_frame_ms: 20.0,
                passes_ms: [1.0, 2.0, 3.0, 4.0, 5.0],
                cpu_frame_ms: 21.0,
            }],
        }
    }

    #[test]
    fn results_record_shadows_and_the_light_visibility() {
        let device = DeviceRecord {
            device: "d".into(),
            driver: "r".into(),
            api_version: "1.3".into(),
            slab_test: "Stencil".into(),
            fragment_subgroups: true,
        };
        let mut csv = Vec::new();
        write_csv(&mut csv, &device, &[measurement(true), measurement(false)]).unwrap();
        let text = String::from_utf8(csv).unwrap();
        let lines: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
        let at = |row: usize, column: &str| {
            let i = lines[0].iter().position(|h| *h == column).unwrap();
            lines[row][i]
        };
        assert_eq!((at(1, "shadows"), at(2, "shadows")), ("true", "false"));
        // Each pass's column holds its own time (PASSES order: 1, 2, 3, ... ms).
        for (i, pass) in PASSES.iter().enumerate() {
            let column = format!("{}_median_ms", pass.replace(' ', "_"));
            assert_eq!(at(1, &column).parse::<f64>().unwrap(), 1.0 + i as f64);
        }
        assert_eq!(at(1, "light_visibility_bytes"), "7");
        assert_eq!(at(1, "reflection_bytes"), "5");
        let json = serde_json::to_value(measurement(false)).unwrap();
        assert_eq!(json["config"]["shadows"], false);
        assert_eq!(json["light_visibility_bytes"], 7);
        assert_eq!(
            json["per_frame"][0]["passes_ms"].as_array().unwrap().len(),
            PASSES.len()
        );
        let table = summary(&[measurement(true), measurement(false)]);
        let rows: Vec<&str> = table.lines().collect();
        assert!(rows[0].contains("shadows") && rows[0].contains("light"));
        assert!(
            rows[1].contains(" on ") && rows[2].contains(" off "),
            "{table}"
        );
        assert!(
            measurement(false)
                .config
                .to_string()
                .ends_with(", no shadows")
        );
        assert!(!measurement(true).config.to_string().contains("shadows"));
    }

    /// A point with fitted planes at `tolerance`, which chose 3 and 4 planes.
    pub(crate) fn fitted_measurement(tolerance: f32) -> Measurement {
        let mut m = measurement(true);
        let choice = crate::passes::PlaneChoice {
            tolerance,
            budget: 64,
        };
        m.config.settings = m.config.settings.with_planes(Planes::Auto, choice);
        m.volumetric_bytes = None;
        m.fitted_planes = Some(
            [("pool", 3, 0.25), ("teapot", 4, 0.5)]
                .map(|(object, planes, worst_error)| FittedRecord {
                    object: object.into(),
                    planes,
                    worst_error,
                    beams: 10,
                    dropped: 0,
                })
                .to_vec(),
        );
        m
    }

    #[test]
    fn fitted_points_say_auto_with_their_tolerance_in_every_result() {
        let device = DeviceRecord {
            device: "d".into(),
            driver: "r".into(),
            api_version: "1.3".into(),
            slab_test: "Stencil".into(),
            fragment_subgroups: true,
        };
        let results = [measurement(true), fitted_measurement(0.5)];
        let mut csv = Vec::new();
        write_csv(&mut csv, &device, &results).unwrap();
        let mut reader = csv::Reader::from_reader(csv.as_slice());
        let headers = reader.headers().unwrap().clone();
        let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
        let at = |row: usize, column: &str| {
            let i = headers.iter().position(|h| h == column);
            rows[row][i.unwrap_or_else(|| panic!("no column {column}"))].to_string()
        };
        let columns = [
            "planes",
            "plane_tolerance",
            "plane_budget",
            "fitted_planes",
            "fitted_worst_error",
            "volumetric_bytes",
        ];
        assert_eq!(columns.map(|c| at(0, c)), ["16", "", "", "", "", "9"]);
        assert_eq!(
            columns.map(|c| at(1, c)),
            ["auto", "0.5", "64", "7", "0.5", ""]
        );

        let json = serde_json::to_value(&results).unwrap();
        let config = |i: usize| &json[i]["config"];
        assert_eq!(config(0)["planes"], 16);
        assert!(config(0)["plane_tolerance"].is_null() && config(0)["plane_budget"].is_null());
        assert_eq!(config(1)["planes"], "auto");
        assert_eq!(config(1)["plane_tolerance"], 0.5);
        assert_eq!(config(1)["plane_budget"], 64);
        assert!(json[1]["volumetric_bytes"].is_null());
        assert_eq!(json[1]["fitted_planes"][1]["planes"], 4);
        assert!(json[0].get("fitted_planes").is_none());

        let table = summary(&results);
        let rows: Vec<Vec<&str>> = table
            .lines()
            .map(|l| l.split_whitespace().collect())
            .collect();
        assert_eq!(&rows[0][..5], ["method", "planes", "tol", "px", "budget"]);
        assert_eq!(&rows[1][..5], ["planes", "16", "-", "-", "-"]);
        assert_eq!(&rows[2][..5], ["planes", "auto", "0.5", "64", "7"]);
        assert_eq!(rows[2].last(), Some(&"-"), "no slices to compare: {table}");

        assert!(
            results[0]
                .config
                .to_string()
                .starts_with("planes, 16 planes, "),
            "{}",
            results[0].config
        );
        assert!(
            results[1]
                .config
                .to_string()
                .starts_with("planes, planes auto 0.5 px, "),
            "{}",
            results[1].config
        );
    }

    #[test]
    fn object_count_repeats_the_last_object() {
        let scene = Scene::default_scene().unwrap();
        let four = with_objects(&scene, 4).unwrap();
        let names: Vec<_> = four.desc.objects.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, ["pool", "teapot", "teapot 2", "teapot 3"]);
        // The pool is drawn as its floor and four walls.
        assert_eq!(four.objects.len(), 8);
        assert_eq!(with_objects(&scene, 1).unwrap().desc.objects.len(), 1);
        // Five objects with the pool's walls on their own would make nine frames: the
        // pool keeps one.
        assert_eq!(with_objects(&scene, 5).unwrap().objects.len(), 5);
        assert!(with_objects(&scene, 9).is_err());
    }
}
