//! The command line: clap's types for every subcommand and its flags, the parsers of
//! their values, and their conversion into the library's scenes, settings and configs.

use std::path::{Path, PathBuf};

use clap::{Args, Parser, Subcommand};

use caustics::animation::{FPS_RANGE, Target};
use caustics::bench;
use caustics::capture::FrameCapture;
use caustics::gpu_shared::MAX_PLANE_BUDGET;
use caustics::output;
use caustics::passes::SlabTest;
use caustics::passes::{Method, PlaneChoice, Planes, Settings};
use caustics::reference;
use caustics::scene::Scene;
use caustics::viewer;
use caustics::vk::PresentPacing;

/// Most photons a reference may trace: each is kept for the picture's density estimate
/// (32 bytes, 6.4 GB at this count).
const MAX_PHOTONS: u64 = 200_000_000;

/// Real-time refractive water caustics with colour and depth textures.
///
/// Each object under water is rendered into a depth texture and a diffuse map along its
/// refracted viewing ray (the eye ray to it, bent at the water). Reference planes slice
/// each object's box across that ray: a point belongs to the plane whose slab holds its
/// depth. Sunlight through every water triangle forms a beam (illumination volume); its
/// intersection triangle with each plane is added into the object's caustic map where
/// the depth texture lies in that plane's slab. The eye then sees the objects through
/// the moving water by marching refracted rays through the same planes.
#[derive(Parser)]
#[command(name = "caustics", version, about, long_about)]
pub struct Cli {
    /// Without a subcommand: `view` where there is a display, else `render`.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// More log output (-v info, -vv debug); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
}

#[derive(Subcommand)]
pub enum Command {
    /// Render one frame headless to a PNG and print the GPU time of each pass; with
    /// --frames N, an animation (GIF, APNG, PNG frames or MP4) from one renderer.
    Render(RenderArgs),
    /// Show the moving water in a window: drag to orbit, wheel to zoom, right-drag to
    /// move the sun, A for fitted or even planes, +/- for planes (fitted: the
    /// tolerance), M for the caustic method, Space to pause, P or F12 for a screenshot,
    /// Esc to quit.
    View(ViewArgs),
    /// Write one frame's geometry (OBJ) and its light, camera and texture frames (JSON),
    /// or (--format mitsuba) the frame as a Mitsuba 3 scene.
    Export(ExportArgs),
    /// Sweep reference planes (and optionally sizes, textures, water grids, objects):
    /// per-pass GPU times, frame rate and texture memory, as CSV, JSON and charts.
    Bench(BenchArgs),
    /// Compute the CPU ground truth of one frame by photon tracing with exact ray-mesh
    /// intersections: every object's caustic map (PNG and EXR), the image, and
    /// reference.json with the flux budget and each map's noise.
    Reference(ReferenceArgs),
    /// Trace the CPU reference of one frame, then render it on the GPU at each plane count
    /// and method: caustic-map and picture errors beside GPU time, as CSV, JSON, charts
    /// and side-by-side pictures.
    Accuracy(AccuracyArgs),
}

#[derive(Args)]
pub struct ReferenceArgs {
    /// The frame: the reference has no planes and no method.
    #[command(flatten)]
    pub frame: FrameArgs,
    /// Photons traced (two independent halves of N/2 each).
    #[arg(long, value_name = "N", default_value_t = reference::Config::default().photons,
          value_parser = clap::value_parser!(u64).range(2..=MAX_PHOTONS))]
    pub photons: u64,
    /// Seed of the photons' random streams: for one frame the result depends on N and S
    /// alone, not on the number of threads.
    #[arg(long, value_name = "S", default_value_t = reference::Config::default().seed)]
    pub seed: u64,
    /// Radius of the image's photon density estimate, metres (default: about 64
    /// photons per disc on flat water).
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    pub radius: Option<f32>,
    /// Only the caustic maps, no image.
    #[arg(long)]
    pub no_image: bool,
    /// Folder for reference.png, <object>-caustic.png/.exr, <object>-depth.png/.exr and
    /// reference.json.
    #[arg(long, short, value_name = "DIR", default_value = "reference")]
    pub out: PathBuf,
}

/// How a sweep's `auto` points choose their planes (bench and accuracy).
#[derive(Args)]
pub struct FittedSweepArgs {
    /// Tolerances (texels) the auto planes are swept at.
    #[arg(long, value_name = "TEXELS,..", value_delimiter = ',', default_value = "0.5",
          allow_negative_numbers = true, value_parser = parse_tolerance)]
    pub plane_tolerance: Vec<f32>,
    /// The auto planes' budget: the most planes a frame holds, over all objects.
    #[arg(long, value_name = "PLANES", default_value_t = PlaneChoice::default().budget,
          value_parser = parse_budget())]
    pub plane_budget: u32,
}

#[derive(Args)]
#[command(mut_arg("device", |a| a.help("Use the Vulkan device whose name contains NAME")))]
pub struct AccuracyArgs {
    /// The frame compared (its planes and method are swept).
    #[command(flatten)]
    pub frame: FrameArgs,
    /// Planes to sweep: even plane counts (for the image-space method: march samples),
    /// and auto (fitted planes, at each --plane-tolerance; image-space marches at their
    /// depths).
    #[arg(
        long,
        short = 'n',
        value_name = "N|auto,..",
        value_delimiter = ',',
        default_value = "1,2,5,10,20,50,auto"
    )]
    pub planes: Vec<Planes>,
    #[command(flatten)]
    pub fitted: FittedSweepArgs,
    /// Caustic methods to compare.
    #[arg(long, value_name = "METHOD,..", value_delimiter = ',', default_value = "planes,image-space",
          value_parser = parse_method)]
    pub method: Vec<Method>,
    /// Light visibility to compare: on (objects and the pool's rim shadow the light, as
    /// in the reference), off (the paper's model: nothing shadows the light), or both.
    #[arg(long, value_name = "on|off,..", value_delimiter = ',', default_value = "on",
          value_parser = parse_on_off)]
    pub shadows: Vec<bool>,
    /// Only the paper's model, without shadows: --shadows off.
    #[arg(long, conflicts_with = "shadows")]
    pub no_shadows: bool,
    /// Photons the reference traces (half in each of its two independent halves).
    #[arg(long, value_name = "N", default_value_t = reference::Config::default().photons,
          value_parser = clap::value_parser!(u64).range(2..=MAX_PHOTONS))]
    pub photons: u64,
    /// Seed of the reference's photons: the same seed gives the same reference.
    #[arg(long, value_name = "S", default_value_t = reference::Config::default().seed)]
    pub seed: u64,
    /// Radius of the reference's photon density estimate, metres (default: from the
    /// photon density).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub radius: Option<f32>,
    /// Box-filter scale of the caustic-map errors, texels.
    #[arg(long, value_name = "TEXELS", default_value_t = 8,
          value_parser = clap::value_parser!(u32).range(1..=256))]
    pub filter: u32,
    /// Frames the harness times at each point (after 2 warm-up frames).
    #[arg(long, value_name = "FRAMES", default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    pub frames: u32,
    /// Folder for accuracy.csv, accuracy.json, the charts and the pictures.
    #[arg(long, short, value_name = "DIR", default_value = "accuracy")]
    pub out: PathBuf,
    #[command(flatten)]
    pub device: DeviceArgs,
}

#[derive(Args)]
#[command(
    mut_arg("device", |a| a.help("Use the Vulkan device whose name contains NAME")),
    mut_arg("validate", |a| a.help(
        "Enable the Vulkan validation layers (slow; for checking, not for timing)"
    ))
)]
pub struct BenchArgs {
    /// Scene file (TOML); the embedded default scene if absent.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Caustic methods to sweep: planes (the paper's reference planes), image-space
    /// (image-space caustic mapping: light rays marched through the depth texture).
    #[arg(long, value_name = "METHOD,..", value_delimiter = ',', default_value = "planes",
          value_parser = parse_method)]
    pub method: Vec<Method>,
    /// Planes to sweep: even plane counts (the paper's), and auto (fitted planes, at
    /// each --plane-tolerance).
    #[arg(
        long,
        short = 'n',
        value_name = "N|auto,..",
        value_delimiter = ',',
        default_value = "1,2,5,10,20,50,100,200,auto"
    )]
    pub planes: Vec<Planes>,
    #[command(flatten)]
    pub fitted: FittedSweepArgs,
    /// Output sizes to sweep, WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH,..", value_delimiter = ',', default_value = "512x512", value_parser = parse_size)]
    pub size: Vec<[u32; 2]>,
    /// Object texture sizes to sweep.
    #[arg(long, value_name = "S,..", value_delimiter = ',', default_value = "512",
          value_parser = clap::value_parser!(u32).range(8..=8192))]
    pub texture_size: Vec<u32>,
    /// Water grids (vertices per side) to sweep, and `auto`: as many as the scene's
    /// waves and lenses need.
    #[arg(long, value_name = "G|auto,..", value_delimiter = ',', default_value = "auto",
          value_parser = parse_water_grid)]
    pub water_grid: Vec<WaterGrid>,
    /// Object counts to sweep: the scene's objects, the last one repeated or dropped.
    #[arg(long, value_name = "K,..", value_delimiter = ',', default_value = "2",
          value_parser = clap::value_parser!(u32).range(1..=8))]
    pub objects: Vec<u32>,
    /// Measure the paper's model at every point: nothing shadows the light (no light
    /// visibility pass).
    #[arg(long)]
    pub no_shadows: bool,
    /// Measure the paper's picture at every point: the water reflects nothing (no
    /// reflection pass).
    #[arg(long)]
    pub no_reflection: bool,
    /// Frames rendered before measuring, at each point.
    #[arg(long, value_name = "FRAMES", default_value_t = 3)]
    pub warmup: u32,
    /// Frames measured at each point.
    #[arg(long, value_name = "FRAMES", default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..))]
    pub frames: u32,
    /// Measure each point for this many seconds instead of a frame count (at least 3 frames).
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Also time every object and every batch of 8 planes inside each pass.
    #[arg(long)]
    pub fine: bool,
    /// Measure each point again at its floor: every raster pass with its fragment
    /// shader cut to the reads and writes it cannot do without (same geometry, targets
    /// and compute steps); prints each pass's time against its floor.
    #[arg(long)]
    pub floor: bool,
    /// Folder for bench.csv, bench.json and the charts.
    #[arg(long, short, value_name = "DIR", default_value = "bench")]
    pub out: PathBuf,
    #[command(flatten)]
    pub device: DeviceArgs,
    #[command(flatten)]
    pub capture: CaptureArgs,
}

/// The Vulkan device and its validation layers: the flags of every subcommand that opens
/// a device. The help texts are the render's and the viewer's; a subcommand whose
/// wording differs sets its own with `mut_arg`.
#[derive(Args)]
pub struct DeviceArgs {
    /// Use the Vulkan device whose name contains NAME (default: discrete > integrated > CPU).
    #[arg(long, value_name = "NAME")]
    pub device: Option<String>,
    /// Enable the Vulkan validation layers; exit non-zero if they report an error.
    #[arg(long)]
    pub validate: bool,
}

/// Which frame: the scene, the time, and the sizes of its targets and water.
#[derive(Args)]
pub struct FrameArgs {
    /// Scene file (TOML); the embedded default scene (a pool and a teapot) if absent.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Time in seconds: the water's waves are a deterministic function of it. Any finite
    /// number, negative ones included (`-t -5`).
    #[arg(long, short = 't', value_name = "T", default_value_t = 1.0,
          allow_hyphen_values = true, value_parser = parse_time)]
    pub time: f32,
    /// Output size, WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH", default_value = "512x512", value_parser = parse_size)]
    pub size: [u32; 2],
    /// Width and height of each object's depth texture, diffuse map and caustic map.
    #[arg(long, value_name = "S", default_value_t = Settings::default().texture_size,
          value_parser = clap::value_parser!(u32).range(8..=8192))]
    pub texture_size: u32,
    /// Water surface vertices per side (G x G vertices, 2 (G-1)^2 triangles, one beam
    /// each), or `auto`: as many as the scene's waves and lenses need (the default
    /// scene's grid error at its 128 vertices, 8 cells on the shortest wave, 96 across
    /// the smallest lens; 64 to 512).
    #[arg(long, value_name = "G|auto", default_value_t = WaterGrid::Auto,
          value_parser = parse_water_grid)]
    pub water_grid: WaterGrid,
    /// The paper's picture: the water reflects nothing (with the scene's `fresnel`, a
    /// constant sky colour), instead of the sky, the sun and the geometry above it.
    #[arg(long)]
    pub no_reflection: bool,
}

/// A frame and how the renderer makes it: the caustic method and the planes.
#[derive(Args)]
pub struct SceneArgs {
    #[command(flatten)]
    pub frame: FrameArgs,
    /// How the caustic map is made: planes (the paper's reference planes) or image-space
    /// (image-space caustic mapping: each water vertex's light ray marched through the
    /// depth texture, at the planes' depths, to the surface it meets).
    #[arg(long, value_name = "METHOD", default_value_t = Method::Planes, value_parser = parse_method)]
    pub method: Method,
    /// Reference planes per object: auto (planes fitted to each object's surfaces, as
    /// many as --plane-tolerance asks within --plane-budget), or N even planes across
    /// each object's box along its refracted viewing ray (the paper's, 1 to 256).
    #[arg(long, short = 'n', value_name = "auto|N", default_value = "auto")]
    pub planes: Planes,
    /// With --planes auto: the texels a beam may land away from the surface it lights
    /// because it is drawn on a fitted plane instead.
    #[arg(long, value_name = "TEXELS", default_value_t = PlaneChoice::default().tolerance,
          allow_negative_numbers = true, value_parser = parse_tolerance)]
    pub plane_tolerance: f32,
    /// With --planes auto: the most planes a frame holds, over all objects.
    #[arg(long, value_name = "PLANES", default_value_t = PlaneChoice::default().budget,
          value_parser = parse_budget())]
    pub plane_budget: u32,
    /// Draw the paper's model: nothing shadows the light (no light visibility pass).
    #[arg(long)]
    pub no_shadows: bool,
}

#[derive(Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Output, by its name: FILE.png is the frame (with --frames N > 1 an animated
    /// PNG, APNG); FILE.gif an animated GIF (delays in whole hundredths of a second);
    /// FILE.mp4 an MP4 encoded by ffmpeg, which must be on the PATH; a path ending in /
    /// (or an existing folder) numbered PNG frames DIR/frame-0000.png, frame-0001.png,
    /// ... Animations loop.
    #[arg(long, short, value_name = "FILE|DIR/", default_value = "frame.png",
          value_parser = parse_render_out)]
    pub out: PathBuf,
    /// Frames to render, at --time, --time + 1/FPS, ...: 1 is a still; more reuse one
    /// renderer and show a progress bar.
    #[arg(long, value_name = "N", default_value_t = 1, allow_negative_numbers = true,
          value_parser = parse_frames)]
    pub frames: u32,
    /// Frames per second of the animation (--frames): the time step and the playback
    /// rate, from 0.01 to 1000.
    #[arg(long, value_name = "FPS", default_value_t = 30.0, allow_negative_numbers = true,
          value_parser = parse_fps)]
    pub fps: f64,
    /// Also write every object's depth texture, diffuse map, caustic map and shaded map
    /// (PNG to look at, EXR floats to compute with) into this folder (one frame only:
    /// not with --frames N > 1).
    #[arg(long, value_name = "DIR")]
    pub dump: Option<PathBuf>,
    /// Which files `--dump` writes.
    #[arg(long, value_enum, default_value_t = DumpFormat::Both, requires = "dump")]
    pub dump_format: DumpFormat,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// How the caustic pass tests fragments against a plane's slab.
    #[arg(long, value_enum, default_value_t = SlabArg::Auto)]
    pub slab_test: SlabArg,
    #[command(flatten)]
    pub capture: CaptureArgs,
}

#[derive(Args)]
pub struct CaptureArgs {
    /// Capture frame FRAME (0 is the first) with RenderDoc, if RenderDoc is installed.
    #[arg(long, value_name = "FRAME")]
    pub renderdoc_capture: Option<u32>,
    /// Path template for RenderDoc captures (RenderDoc appends a frame suffix and .rdc).
    #[arg(
        long,
        value_name = "PATH",
        default_value = "captures/caustics",
        requires = "renderdoc_capture"
    )]
    pub renderdoc_template: PathBuf,
}

impl CaptureArgs {
    /// Loads RenderDoc when a capture is asked for; before any Vulkan object exists.
    pub fn load(&self) -> anyhow::Result<Option<FrameCapture>> {
        self.renderdoc_capture
            .map(|_| FrameCapture::load(&self.renderdoc_template))
            .transpose()
    }
}

#[derive(Args)]
pub struct ViewArgs {
    /// Scene, planes, textures and water grid; --size is the window's initial size,
    /// --time the time of the first frame, and --no-shadows starts with shadows off (S
    /// toggles).
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Present without waiting for vertical blank (MAILBOX or IMMEDIATE where available).
    #[arg(long)]
    pub no_vsync: bool,
    /// Present N frames, then exit; time advances 1/60 s per frame, not by the clock.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub frames: Option<u32>,
    /// Save the last frame to this PNG before exiting.
    #[arg(long, value_name = "FILE", value_parser = parse_png)]
    pub screenshot: Option<PathBuf>,
    /// Start with the water paused (Space resumes it).
    #[arg(long)]
    pub paused: bool,
    /// Window steps for tests, one every 3 frames, separated by ";": resize WxH, minimize,
    /// restore, method (switch the caustic method, as M does), planes N|auto (N even
    /// planes, 1 to 256, or fitted planes), tolerance TEXELS (the fitted planes'
    /// tolerance, 0.05 to 64), ripple X,Z (a ripple at world X,Z), reload (the shader
    /// hot reload, now), wait N (the next step N frames after the last one instead of
    /// 3).
    #[arg(long, value_name = "STEPS")]
    pub script: Option<String>,
    /// Show an object texture instead of the frame: MAP[:OBJECT] with MAP one of depth,
    /// diffuse, caustic, shaded (e.g. caustic:teapot; the first object if left out), or
    /// frame. V and Tab change it while the viewer runs.
    #[arg(long, value_name = "VIEW")]
    pub view: Option<String>,
    /// Capture frame FRAME (0 is the first presented) with RenderDoc, if installed.
    #[arg(long, value_name = "FRAME")]
    pub renderdoc_capture: Option<u32>,
    /// Load RenderDoc without capturing a particular frame: F9 captures the next one.
    #[arg(long)]
    pub renderdoc: bool,
    /// Path template for RenderDoc captures (RenderDoc appends a frame suffix and .rdc);
    /// default captures/caustics. Needs --renderdoc or --renderdoc-capture.
    #[arg(long, value_name = "PATH")]
    pub renderdoc_template: Option<PathBuf>,
    /// Start with caustics off: objects lit as flat water would light them (C toggles).
    #[arg(long)]
    pub no_caustics: bool,
    /// Start with refraction off: eye rays go straight through the water (R toggles).
    #[arg(long)]
    pub no_refraction: bool,
    /// Start with the water surface's wireframe drawn over the frame (W toggles).
    #[arg(long)]
    pub wireframe: bool,
    /// Print `memory: WxH ALLOCATIONS BYTES` (live gpu-allocator allocations), then on
    /// Linux `rss: KIB KiB` (the process's resident set size), on stdout before each
    /// --script step and once more at the end of a --frames run.
    #[arg(long)]
    pub report_memory: bool,
    /// Save the last presented window image, UI included, to this PNG (needs --frames).
    #[arg(long, value_name = "FILE", requires = "frames", value_parser = parse_png)]
    pub screenshot_window: Option<PathBuf>,
    /// Start with the in-window UI hidden (F1 shows it).
    #[arg(long)]
    pub no_ui: bool,
    /// Drop a ripple on the water at world X,Z on the first frame, as a click there
    /// does (repeatable).
    #[arg(long, value_name = "X,Z", value_parser = parse_ripple)]
    pub ripple: Vec<[f32; 2]>,
}

/// `X,Z` of `--ripple`.
fn parse_ripple(text: &str) -> Result<[f32; 2], String> {
    let (x, z) = text
        .split_once(',')
        .ok_or_else(|| format!("expected X,Z, got {text:?}"))?;
    let number = |s: &str| {
        s.trim()
            .parse::<f32>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{s:?} is not a number"))
    };
    Ok([number(x)?, number(z)?])
}

/// `--no-shadows` and `--no-reflection` of the scene flags are accepted but hidden:
/// export draws nothing.
#[derive(Args)]
#[command(mut_arg("no_shadows", |a| a.hide(true)))]
#[command(mut_arg("no_reflection", |a| a.hide(true)))]
pub struct ExportArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Folder for the OBJ files and frame.json (or scene.xml).
    #[arg(long, short, value_name = "DIR")]
    pub out: PathBuf,
    /// What is written beside the OBJ files: obj, frame.json (light, camera, water and
    /// texture frames); mitsuba, scene.xml, the frame as a Mitsuba 3 scene (water a
    /// dielectric with its absorption inside, diffuse objects, the sun, the camera;
    /// tools/render_mitsuba.py renders it).
    #[arg(long, value_enum, value_name = "FORMAT", default_value_t = ExportFormatArg::Obj)]
    pub format: ExportFormatArg,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum ExportFormatArg {
    /// The OBJ files and frame.json.
    Obj,
    /// The OBJ files and a Mitsuba 3 scene.xml.
    Mitsuba,
}

impl ExportFormatArg {
    pub fn format(self) -> output::ExportFormat {
        match self {
            ExportFormatArg::Obj => output::ExportFormat::Obj,
            ExportFormatArg::Mitsuba => output::ExportFormat::Mitsuba,
        }
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum DumpFormat {
    Png,
    Exr,
    Both,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum SlabArg {
    /// Stencil where the device exports stencil from shaders, discard elsewhere.
    Auto,
    /// Stencil test against slab indices: rejected before the fragment shader.
    Stencil,
    /// The fragment shader reads the depth texture and discards.
    Discard,
}

/// A file name the program writes a PNG to: anything but `.png` is refused before any
/// work is done, rather than failing (or writing another format) once the frame is made.
fn parse_png(s: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(s);
    if output::is_png_path(&path) {
        Ok(path)
    } else {
        Err("the frame is written as PNG; use a .png file name".into())
    }
}

/// `render --out`: a name [`Target::of`] knows, refused before any work is done.
fn parse_render_out(s: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(s);
    Target::of(&path).map(|_| path)
}

/// `--frames`: at least one.
fn parse_frames(s: &str) -> Result<u32, String> {
    match s.trim().parse::<u32>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!(
            "expected a number of frames, at least 1, got \"{s}\""
        )),
    }
}

/// `--fps`: a finite rate within [`FPS_RANGE`].
fn parse_fps(s: &str) -> Result<f64, String> {
    let (lo, hi) = FPS_RANGE;
    match s.trim().parse::<f64>() {
        Ok(f) if f.is_finite() && (lo..=hi).contains(&f) => Ok(f),
        _ => Err(format!(
            "expected a number of frames per second from {lo} to {hi}, got \"{s}\""
        )),
    }
}

/// `planes` or `image-space`.
fn parse_method(s: &str) -> Result<Method, String> {
    s.parse()
}

/// `--plane-tolerance`: a positive, finite number of texels.
fn parse_tolerance(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(t) if t.is_finite() && t > 0.0 => Ok(t),
        _ => Err(format!(
            "the plane tolerance must be a positive number of texels, got \"{s}\""
        )),
    }
}

/// `--plane-budget`: 1 to the most planes the fitted planes' buffers hold.
fn parse_budget() -> clap::builder::RangedI64ValueParser<u32> {
    clap::value_parser!(u32).range(1..=i64::from(MAX_PLANE_BUDGET))
}

/// `on` or `off` (`--shadows`).
fn parse_on_off(s: &str) -> Result<bool, String> {
    match s.trim() {
        "on" => Ok(true),
        "off" => Ok(false),
        _ => Err("expected on or off".into()),
    }
}

/// `--time`: a finite number of seconds (`nan` and `inf` parse as `f32` but are refused).
fn parse_time(s: &str) -> Result<f32, String> {
    let t: f32 = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a number of seconds, got \"{s}\""))?;
    if t.is_finite() {
        Ok(t)
    } else {
        Err(format!(
            "the time must be a finite number of seconds, got \"{s}\""
        ))
    }
}

/// `--water-grid`: vertices per side, or as many as the scene's surface needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WaterGrid {
    Auto,
    Vertices(u32),
}

impl std::fmt::Display for WaterGrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WaterGrid::Auto => f.write_str("auto"),
            WaterGrid::Vertices(g) => write!(f, "{g}"),
        }
    }
}

impl WaterGrid {
    /// The vertices per side on `scene`'s surface; says so (at `-v`) where a grid given
    /// in numbers is too coarse for its waves (tests and quick looks choose such grids).
    pub fn resolve(self, scene: &Scene) -> u32 {
        match self {
            WaterGrid::Auto => scene.surface.grid_needed(),
            WaterGrid::Vertices(g) => {
                if scene.surface.grid_too_coarse(g) {
                    log::info!(
                        "--water-grid {g} is too coarse for the scene's water: its caustic \
                         maps err about 2.5 times as much as the default scene's at its \
                         grid, or more; --water-grid auto gives {}",
                        scene.surface.grid_needed()
                    );
                }
                g
            }
        }
    }
}

fn parse_water_grid(s: &str) -> Result<WaterGrid, String> {
    if s.trim() == "auto" {
        return Ok(WaterGrid::Auto);
    }
    s.trim()
        .parse::<u32>()
        .ok()
        .filter(|g| (2..=2048).contains(g))
        .map(WaterGrid::Vertices)
        .ok_or_else(|| format!("expected auto or a number of vertices in 2..=2048, got \"{s}\""))
}

fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, got \"{s}\""))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|n| (1..=8192).contains(n))
            .ok_or_else(|| format!("\"{v}\" is not a size within 1..=8192"))
    };
    Ok([parse(w)?, parse(h)?])
}

/// `--scene`'s file, or the embedded default scene without one.
fn load_scene(path: Option<&Path>) -> anyhow::Result<Scene> {
    Ok(match path {
        Some(path) => Scene::load(path)?,
        None => Scene::default_scene()?,
    })
}

impl FrameArgs {
    /// The scene, and settings of these sizes (the default method and planes).
    pub fn load(&self) -> anyhow::Result<(Scene, Settings)> {
        let scene = load_scene(self.scene.as_deref())?;
        let settings = Settings {
            size: self.size,
            texture_size: self.texture_size,
            water_grid: self.water_grid.resolve(&scene),
            ..Settings::default()
        };
        settings.validate()?;
        Ok((scene, settings))
    }
}

impl SceneArgs {
    pub fn load(&self) -> anyhow::Result<(Scene, Settings)> {
        let (scene, frame) = self.frame.load()?;
        let choice = PlaneChoice {
            tolerance: self.plane_tolerance,
            budget: self.plane_budget,
        };
        let settings = Settings {
            method: self.method,
            ..frame
        }
        .with_planes(self.planes, choice);
        settings.validate()?;
        Ok((scene, settings))
    }
}

impl DumpFormat {
    /// Whether `--dump` writes PNG files, and whether EXR files.
    pub fn files(self) -> (bool, bool) {
        match self {
            DumpFormat::Png => (true, false),
            DumpFormat::Exr => (false, true),
            DumpFormat::Both => (true, true),
        }
    }
}

impl SlabArg {
    /// The slab test asked for; `None` leaves the choice to the device.
    pub fn slab_test(self) -> Option<SlabTest> {
        match self {
            SlabArg::Auto => None,
            SlabArg::Stencil => Some(SlabTest::Stencil),
            SlabArg::Discard => Some(SlabTest::Discard),
        }
    }
}

impl BenchArgs {
    pub fn scene(&self) -> anyhow::Result<Scene> {
        load_scene(self.scene.as_deref())
    }

    /// How long each point runs; refuses a `--duration` that is not a positive time.
    pub fn run(&self) -> anyhow::Result<bench::Run> {
        if let Some(d) = self.duration {
            anyhow::ensure!(
                d > 0.0 && d.is_finite(),
                "--duration must be a positive number of seconds"
            );
        }
        Ok(bench::Run {
            warmup: self.warmup,
            frames: self.frames,
            duration: self.duration.map(std::time::Duration::from_secs_f64),
            fine: self.fine,
            capture_frame: self.capture.renderdoc_capture.map(u64::from),
        })
    }

    /// The axes of the sweep, as given (`auto` water grids as `scene` needs them).
    pub fn sweep(&self, scene: &Scene) -> bench::sweep::Sweep {
        let mut water_grids: Vec<u32> = Vec::new();
        for g in &self.water_grid {
            let g = g.resolve(scene);
            if !water_grids.contains(&g) {
                water_grids.push(g);
            }
        }
        bench::sweep::Sweep {
            objects: self.objects.iter().map(|&k| k as usize).collect(),
            sizes: self.size.clone(),
            texture_sizes: self.texture_size.clone(),
            water_grids,
            methods: self.method.clone(),
            planes: self.planes.clone(),
            tolerances: self.fitted.plane_tolerance.clone(),
            budget: self.fitted.plane_budget,
            shadows: !self.no_shadows,
            reflection: !self.no_reflection,
            floor: self.floor,
        }
    }
}

impl ReferenceArgs {
    pub fn config(&self) -> reference::Config {
        reference::Config {
            photons: self.photons,
            seed: self.seed,
            radius: self.radius,
            image: !self.no_image,
            reflection: !self.frame.no_reflection,
        }
    }
}

impl AccuracyArgs {
    /// The light visibility settings to sweep, in the order given, each once
    /// (`--no-shadows`: off only).
    pub fn shadows(&self) -> Vec<bool> {
        if self.no_shadows {
            return vec![false];
        }
        let mut shadows = self.shadows.clone();
        let mut seen = Vec::new();
        shadows.retain(|s| {
            let new = !seen.contains(s);
            seen.push(*s);
            new
        });
        shadows
    }

    /// The sweep of the frame made with `settings`; refuses a `--radius` that is not a
    /// positive length.
    pub fn config(&self, settings: Settings) -> anyhow::Result<caustics::accuracy::Config> {
        anyhow::ensure!(
            self.radius.is_none_or(|r| r > 0.0 && r.is_finite()),
            "--radius must be a positive number of metres"
        );
        Ok(caustics::accuracy::Config {
            settings,
            time: self.frame.time,
            planes: self.planes.clone(),
            tolerances: self.fitted.plane_tolerance.clone(),
            budget: self.fitted.plane_budget,
            methods: self.method.clone(),
            shadows: self.shadows(),
            reflection: !self.frame.no_reflection,
            filter: self.filter,
            reference: reference::Config {
                photons: self.photons,
                seed: self.seed,
                radius: self.radius,
                image: true,
                reflection: !self.frame.no_reflection,
            },
            run: bench::Run {
                warmup: 2,
                frames: self.frames,
                duration: None,
                fine: false,
                capture_frame: None,
            },
        })
    }
}

impl ViewArgs {
    /// The viewer's options: the scene, the parsed `--script` and `--view`, and RenderDoc
    /// loaded when asked for.
    pub fn options(&self) -> anyhow::Result<viewer::ViewOptions> {
        let (scene, settings) = self.scene.load()?;
        let script = match &self.script {
            Some(text) => {
                viewer::parse_script(text).map_err(|e| anyhow::anyhow!("--script: {e}"))?
            }
            None => Vec::new(),
        };
        let names: Vec<String> = scene.objects.iter().map(|o| o.name.clone()).collect();
        let debug_view = match &self.view {
            Some(text) => caustics::passes::debug_view::parse_view(text, &names)
                .map_err(|e| anyhow::anyhow!("--view: {e}"))?,
            None => None,
        };
        if let (Some(frame), Some(frames)) = (self.renderdoc_capture, self.frames) {
            anyhow::ensure!(
                frame < frames,
                "--renderdoc-capture {frame}: only {frames} frames are presented (--frames)"
            );
        }
        let wants_renderdoc = self.renderdoc || self.renderdoc_capture.is_some();
        anyhow::ensure!(
            wants_renderdoc || self.renderdoc_template.is_none(),
            "--renderdoc-template needs --renderdoc or --renderdoc-capture"
        );
        // Before the viewer creates any Vulkan object, so that RenderDoc's layer sees them.
        let capture = if wants_renderdoc {
            let template = self
                .renderdoc_template
                .clone()
                .unwrap_or_else(|| PathBuf::from("captures/caustics"));
            let mut c = FrameCapture::load(&template)?;
            c.leave_keys_to_the_application();
            Some(c)
        } else {
            None
        };
        Ok(viewer::ViewOptions {
            scene,
            settings,
            device: self.device.device.clone(),
            validate: self.device.validate,
            pacing: if self.no_vsync {
                PresentPacing::Uncapped
            } else {
                PresentPacing::Vsync
            },
            frames: self.frames,
            screenshot: self.screenshot.clone(),
            time: self.scene.frame.time,
            paused: self.paused,
            script,
            debug_view,
            capture,
            capture_frame: self.renderdoc_capture,
            toggles: caustics::passes::Toggles {
                caustics: !self.no_caustics,
                refraction: !self.no_refraction,
                wireframe: self.wireframe,
                shadows: !self.scene.no_shadows,
                full_walk: false,
                reflection: !self.scene.frame.no_reflection,
            },
            report_memory: self.report_memory,
            ui: !self.no_ui,
            window_screenshot: self.screenshot_window.clone(),
            ripples: self.ripple.clone(),
            plane_choice: PlaneChoice {
                tolerance: self.scene.plane_tolerance,
                budget: self.scene.plane_budget,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("caustics").chain(args.iter().copied()))
    }

    fn command(args: &[&str]) -> Command {
        parse(args)
            .unwrap_or_else(|e| panic!("{args:?}: {e}"))
            .command
            .expect("a subcommand")
    }

    #[test]
    fn the_water_grid_is_a_number_or_what_the_scene_needs() {
        let oblique = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/oblique-floor.toml");
        for (args, grid) in [
            (&["render"][..], 128),
            (&["render", "--water-grid", "96"][..], 96),
            (&["render", "--water-grid", "auto"][..], 128),
            (
                &["render", "--scene", oblique, "--water-grid", "auto"][..],
                160,
            ),
            (&["render", "--scene", oblique][..], 160),
            (
                &["render", "--scene", oblique, "--water-grid", "128"][..],
                128,
            ),
        ] {
            let Command::Render(a) = command(args) else {
                panic!("{args:?}")
            };
            let (_, settings) = a.scene.load().unwrap();
            assert_eq!(settings.water_grid, grid, "{args:?}");
        }
        for bad in ["0", "1", "2049", "12x", "Auto2", ""] {
            assert!(parse(&["render", "--water-grid", bad]).is_err(), "{bad}");
        }
        let Command::Bench(b) = command(&["bench", "--water-grid", "auto,128,64"]) else {
            panic!("bench")
        };
        let scene = Scene::default_scene().unwrap();
        // auto is the default scene's 128: swept once.
        assert_eq!(b.sweep(&scene).water_grids, [128, 64]);
    }

    #[test]
    fn the_command_line_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn render_and_view_take_no_shadows() {
        for (args, no_shadows) in [
            (&["render"][..], false),
            (&["render", "--no-shadows"][..], true),
        ] {
            let Command::Render(a) = command(args) else {
                panic!("{args:?}")
            };
            assert_eq!(a.scene.no_shadows, no_shadows, "{args:?}");
        }
        for (args, shadows) in [
            (&["view"][..], true),
            (&["view", "--no-shadows"][..], false),
        ] {
            let Command::View(a) = command(args) else {
                panic!("{args:?}")
            };
            let toggles = a.options().unwrap().toggles;
            assert_eq!(toggles.shadows, shadows, "{args:?}");
            assert!(toggles.caustics && toggles.refraction && !toggles.wireframe);
        }
        // Accepted (the scene flags are shared) but hidden: export draws nothing.
        assert!(matches!(
            command(&["export", "--no-shadows", "--out", "x"]),
            Command::Export(_)
        ));
    }

    #[test]
    fn every_frame_command_takes_no_reflection() {
        for (flag, reflection) in [(None, true), (Some("--no-reflection"), false)] {
            let with = |args: &[&'static str]| -> Vec<&'static str> {
                args.iter().copied().chain(flag).collect()
            };
            let Command::Render(a) = command(&with(&["render"])) else {
                panic!("render")
            };
            assert_eq!(a.scene.frame.no_reflection, !reflection);
            let Command::View(a) = command(&with(&["view"])) else {
                panic!("view")
            };
            assert_eq!(a.options().unwrap().toggles.reflection, reflection);
            let Command::Reference(a) = command(&with(&["reference"])) else {
                panic!("reference")
            };
            assert_eq!(a.config().reflection, reflection);
            let Command::Accuracy(a) = command(&with(&["accuracy"])) else {
                panic!("accuracy")
            };
            let config = a.config(Settings::default()).unwrap();
            assert_eq!(config.reflection, reflection);
            assert_eq!(config.reference.reflection, reflection);
            let Command::Bench(a) = command(&with(&["bench", "-n", "1,2"])) else {
                panic!("bench")
            };
            let configs = a.sweep(&Scene::default_scene().unwrap()).configs().unwrap();
            assert!(configs.iter().all(|c| c.reflection == reflection));
        }
        // Accepted (the frame flags are shared) but hidden: export draws nothing.
        assert!(matches!(
            command(&["export", "--no-reflection", "--out", "x"]),
            Command::Export(_)
        ));
    }

    #[test]
    fn bench_no_shadows_turns_them_off_at_every_point() {
        for (args, shadows) in [
            (
                &["bench", "-n", "1,2", "--method", "planes,image-space"][..],
                true,
            ),
            (
                &[
                    "bench",
                    "-n",
                    "1,2",
                    "--method",
                    "planes,image-space",
                    "--no-shadows",
                ][..],
                false,
            ),
        ] {
            let Command::Bench(a) = command(args) else {
                panic!("{args:?}")
            };
            let configs = a.sweep(&Scene::default_scene().unwrap()).configs().unwrap();
            assert_eq!(configs.len(), 4);
            assert!(configs.iter().all(|c| c.shadows == shadows), "{args:?}");
        }
    }

    #[test]
    fn bench_expands_auto_per_tolerance() {
        let Command::Bench(a) = command(&["bench", "-n", "1,auto", "--plane-tolerance", "0.5,2"])
        else {
            panic!("bench")
        };
        let configs = a.sweep(&Scene::default_scene().unwrap()).configs().unwrap();
        let planes: Vec<String> = configs.iter().map(|c| c.settings.planes_label()).collect();
        assert_eq!(planes, ["1", "auto 0.5 px", "auto 2 px"]);
        assert!(
            configs[1..]
                .iter()
                .all(|c| c.settings.fitted.unwrap().budget == PlaneChoice::default().budget)
        );
        assert!(
            configs[2].to_string().contains("planes auto 2 px"),
            "{}",
            configs[2]
        );
        let Command::Bench(a) = command(&["bench", "-n", "auto", "--plane-budget", "9"]) else {
            panic!("bench")
        };
        let configs = a.sweep(&Scene::default_scene().unwrap()).configs().unwrap();
        assert_eq!(configs.len(), 1);
        assert_eq!(
            configs[0].settings.fitted,
            Some(PlaneChoice {
                tolerance: 0.5,
                budget: 9
            })
        );
    }

    #[test]
    fn accuracy_sweeps_fitted_planes_after_the_even_counts() {
        let Command::Accuracy(a) = command(&["accuracy"]) else {
            panic!("accuracy")
        };
        let config = a.config(Settings::default()).unwrap();
        let even: Vec<Planes> = [1, 2, 5, 10, 20, 50].map(Planes::Even).to_vec();
        assert_eq!(config.planes[..6], even[..]);
        assert_eq!(config.planes[6..], [Planes::Auto]);
        let Command::Accuracy(a) = command(&[
            "accuracy",
            "-n",
            "2,auto",
            "--plane-tolerance",
            "0.25,4",
            "--plane-budget",
            "64",
            "--method",
            "planes,image-space",
        ]) else {
            panic!("accuracy")
        };
        let config = a.config(Settings::default()).unwrap();
        assert_eq!(config.points(), 2 * 3);
        let planes: Vec<String> = config
            .plane_settings()
            .iter()
            .map(|s| s.planes_label())
            .collect();
        assert_eq!(planes, ["2", "auto 0.25 px", "auto 4 px"]);
        assert!(
            config.plane_settings()[1..]
                .iter()
                .all(|s| s.fitted.unwrap().budget == 64)
        );
    }

    #[test]
    fn view_keeps_the_plane_choice_for_even_planes_too() {
        let Command::View(a) = command(&[
            "view",
            "-n",
            "16",
            "--plane-tolerance",
            "2",
            "--plane-budget",
            "64",
        ]) else {
            panic!("view")
        };
        let options = a.options().unwrap();
        assert!(options.settings.fitted.is_none());
        assert_eq!(
            options.plane_choice,
            PlaneChoice {
                tolerance: 2.0,
                budget: 64
            }
        );
        let Command::View(a) = command(&["view"]) else {
            panic!("view")
        };
        let settings = a.options().unwrap().settings;
        assert_eq!(settings.plane_setting(), Planes::Auto, "auto by default");
        assert_eq!(settings.fitted, Some(PlaneChoice::default()));
    }

    #[test]
    fn bad_plane_tolerances_and_budgets_are_refused_by_every_command() {
        for command in ["render", "view", "export", "bench", "accuracy"] {
            for bad in ["0", "-1", "nan", "inf", "-0.5", "x"] {
                let e = parse(&[command, "--plane-tolerance", bad]).err().unwrap();
                assert_eq!(
                    e.kind(),
                    clap::error::ErrorKind::ValueValidation,
                    "{command} {bad}"
                );
                assert!(
                    e.to_string().contains("positive number of texels"),
                    "{command} {bad}: {e}"
                );
            }
            let over = (MAX_PLANE_BUDGET + 1).to_string();
            for bad in ["0", over.as_str(), "5000", "-1"] {
                let e = parse(&[command, &format!("--plane-budget={bad}")])
                    .err()
                    .unwrap();
                assert_eq!(
                    e.kind(),
                    clap::error::ErrorKind::ValueValidation,
                    "{command} {bad}"
                );
                assert!(
                    e.to_string().contains("--plane-budget"),
                    "{command} {bad}: {e}"
                );
            }
            // Export needs its folder.
            let out: &[&str] = if command == "export" {
                &["--out", "x"]
            } else {
                &[]
            };
            let most = MAX_PLANE_BUDGET.to_string();
            for good in [
                ["--plane-budget", most.as_str()],
                ["--plane-tolerance", "0.05"],
            ] {
                let args: Vec<&str> = [command].iter().chain(&good).chain(out).copied().collect();
                assert!(parse(&args).is_ok(), "{args:?}");
            }
        }
        // In a list, one bad tolerance refuses the sweep.
        for command in ["bench", "accuracy"] {
            let e = parse(&[command, "--plane-tolerance", "0.5,0"])
                .err()
                .unwrap();
            assert!(e.to_string().contains("positive number of texels"), "{e}");
        }
        let e = parse(&["bench", "-n", "1,automatic"]).err().unwrap();
        assert!(e.to_string().contains("expected auto or a number"), "{e}");
    }

    #[test]
    fn accuracy_sweeps_shadows() {
        for (args, shadows) in [
            (&["accuracy"][..], vec![true]),
            (&["accuracy", "--shadows", "on,off"][..], vec![true, false]),
            (
                &["accuracy", "--shadows", "off,on,off"][..],
                vec![false, true],
            ),
            (&["accuracy", "--shadows=off"][..], vec![false]),
            (&["accuracy", "--no-shadows"][..], vec![false]),
        ] {
            let Command::Accuracy(a) = command(args) else {
                panic!("{args:?}")
            };
            let config = a.config(Settings::default()).unwrap();
            assert_eq!(config.shadows, shadows, "{args:?}");
            assert_eq!(
                config.points(),
                config.methods.len() * shadows.len() * config.planes.len()
            );
        }
        let e = parse(&["accuracy", "--shadows", "maybe"]).err().unwrap();
        assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation);
        assert!(e.to_string().contains("expected on or off"), "{e}");
        for args in [
            &["accuracy", "--no-shadows", "--shadows", "on"][..],
            &["accuracy", "--shadows", "off", "--no-shadows"][..],
        ] {
            let e = parse(args).err().unwrap();
            assert_eq!(
                e.kind(),
                clap::error::ErrorKind::ArgumentConflict,
                "{args:?}"
            );
        }
    }
}
