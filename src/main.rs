//! `caustics`: the command-line front end over the renderer library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use caustics::bench;
use caustics::capture::FrameCapture;
use caustics::output;
use caustics::passes::{MAX_PLANES, Method, Renderer, Settings};
use caustics::reference;
use caustics::scene::Scene;
use caustics::viewer;
use caustics::vk::{Context, ContextDesc, PresentPacing, SlabTest};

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
struct Cli {
    /// Without a subcommand: `view` where there is a display, else `render`.
    #[command(subcommand)]
    command: Option<Command>,
    /// More log output (-v info, -vv debug); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
}

#[derive(Subcommand)]
enum Command {
    /// Render one frame headless to a PNG and print the GPU time of each pass.
    Render(RenderArgs),
    /// Show the moving water in a window: drag to orbit, wheel to zoom, right-drag to
    /// move the sun, +/- for planes, M for the caustic method, Space to pause, P or F12
    /// for a screenshot, Esc to quit.
    View(ViewArgs),
    /// Write one frame's geometry (OBJ) and its light, camera and texture frames (JSON).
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
struct ReferenceArgs {
    /// The frame: the reference has no planes and no method.
    #[command(flatten)]
    frame: FrameArgs,
    /// Photons traced (two independent halves of N/2 each).
    #[arg(long, value_name = "N", default_value_t = reference::Config::default().photons,
          value_parser = clap::value_parser!(u64).range(2..=MAX_PHOTONS))]
    photons: u64,
    /// Seed of the photons' random streams: for one frame the result depends on N and S
    /// alone, not on the number of threads.
    #[arg(long, value_name = "S", default_value_t = reference::Config::default().seed)]
    seed: u64,
    /// Radius of the image's photon density estimate, metres (default: about 64
    /// photons per disc on flat water).
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    radius: Option<f32>,
    /// Only the caustic maps, no image.
    #[arg(long)]
    no_image: bool,
    /// Folder for reference.png, <object>-caustic.png/.exr, <object>-depth.png/.exr and
    /// reference.json.
    #[arg(long, short, value_name = "DIR", default_value = "reference")]
    out: PathBuf,
}

#[derive(Args)]
struct AccuracyArgs {
    /// The frame compared (its planes and method are swept).
    #[command(flatten)]
    frame: FrameArgs,
    /// Plane counts to sweep (for the image-space method: march samples).
    #[arg(long, short = 'n', value_name = "N,..", value_delimiter = ',',
          default_value = "1,2,5,10,20,50",
          value_parser = clap::value_parser!(u32).range(1..=MAX_PLANES as i64))]
    planes: Vec<u32>,
    /// Caustic methods to compare.
    #[arg(long, value_name = "METHOD,..", value_delimiter = ',', default_value = "planes,image-space",
          value_parser = parse_method)]
    method: Vec<Method>,
    /// Photons the reference traces (half in each of its two independent halves).
    #[arg(long, value_name = "N", default_value_t = reference::Config::default().photons,
          value_parser = clap::value_parser!(u64).range(2..=MAX_PHOTONS))]
    photons: u64,
    /// Seed of the reference's photons: the same seed gives the same reference.
    #[arg(long, value_name = "S", default_value_t = reference::Config::default().seed)]
    seed: u64,
    /// Radius of the reference's photon density estimate, metres (default: from the
    /// photon density).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    radius: Option<f32>,
    /// Box-filter scale of the caustic-map errors, texels.
    #[arg(long, value_name = "TEXELS", default_value_t = 8,
          value_parser = clap::value_parser!(u32).range(1..=256))]
    filter: u32,
    /// Frames the harness times at each point (after 2 warm-up frames).
    #[arg(long, value_name = "FRAMES", default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..))]
    frames: u32,
    /// Folder for accuracy.csv, accuracy.json, the charts and the pictures.
    #[arg(long, short, value_name = "DIR", default_value = "accuracy")]
    out: PathBuf,
    /// Use the Vulkan device whose name contains NAME.
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
}

#[derive(Args)]
struct BenchArgs {
    /// Scene file (TOML); the embedded default scene if absent.
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Caustic methods to sweep: planes (the paper's reference planes), image-space
    /// (image-space caustic mapping: light rays marched through the depth texture).
    #[arg(long, value_name = "METHOD,..", value_delimiter = ',', default_value = "planes",
          value_parser = parse_method)]
    method: Vec<Method>,
    /// Plane counts to sweep.
    #[arg(long, short = 'n', value_name = "N,..", value_delimiter = ',',
          default_value = "1,2,5,10,20,50,100,200",
          value_parser = clap::value_parser!(u32).range(1..=MAX_PLANES as i64))]
    planes: Vec<u32>,
    /// Output sizes to sweep, WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH,..", value_delimiter = ',', default_value = "512x512", value_parser = parse_size)]
    size: Vec<[u32; 2]>,
    /// Object texture sizes to sweep.
    #[arg(long, value_name = "S,..", value_delimiter = ',', default_value = "512",
          value_parser = clap::value_parser!(u32).range(8..=8192))]
    texture_size: Vec<u32>,
    /// Water grids (vertices per side) to sweep.
    #[arg(long, value_name = "G,..", value_delimiter = ',', default_value = "128",
          value_parser = clap::value_parser!(u32).range(2..=2048))]
    water_grid: Vec<u32>,
    /// Object counts to sweep: the scene's objects, the last one repeated or dropped.
    #[arg(long, value_name = "K,..", value_delimiter = ',', default_value = "2",
          value_parser = clap::value_parser!(u32).range(1..=8))]
    objects: Vec<u32>,
    /// Frames rendered before measuring, at each point.
    #[arg(long, value_name = "FRAMES", default_value_t = 3)]
    warmup: u32,
    /// Frames measured at each point.
    #[arg(long, value_name = "FRAMES", default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..))]
    frames: u32,
    /// Measure each point for this many seconds instead of a frame count (at least 3 frames).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Also time every object and every batch of 8 planes inside each pass.
    #[arg(long)]
    fine: bool,
    /// Folder for bench.csv, bench.json and the charts.
    #[arg(long, short, value_name = "DIR", default_value = "bench")]
    out: PathBuf,
    /// Use the Vulkan device whose name contains NAME.
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
    /// Enable the Vulkan validation layers (slow; for checking, not for timing).
    #[arg(long)]
    validate: bool,
    #[command(flatten)]
    capture: CaptureArgs,
}

/// Which frame: the scene, the time, and the sizes of its targets and water.
#[derive(Args)]
struct FrameArgs {
    /// Scene file (TOML); the embedded default scene (a pool and a teapot) if absent.
    #[arg(long, value_name = "FILE")]
    scene: Option<PathBuf>,
    /// Time in seconds: the water's waves are a deterministic function of it. Any finite
    /// number, negative ones included (`-t -5`).
    #[arg(long, short = 't', value_name = "T", default_value_t = 1.0,
          allow_hyphen_values = true, value_parser = parse_time)]
    time: f32,
    /// Output size, WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH", default_value = "512x512", value_parser = parse_size)]
    size: [u32; 2],
    /// Width and height of each object's depth texture, diffuse map and caustic map.
    #[arg(long, value_name = "S", default_value_t = Settings::default().texture_size,
          value_parser = clap::value_parser!(u32).range(8..=8192))]
    texture_size: u32,
    /// Water surface vertices per side (G x G vertices, 2 (G-1)^2 triangles, one beam each).
    #[arg(long, value_name = "G", default_value_t = Settings::default().water_grid,
          value_parser = clap::value_parser!(u32).range(2..=2048))]
    water_grid: u32,
}

/// A frame and how the renderer makes it: the caustic method and the planes.
#[derive(Args)]
struct SceneArgs {
    #[command(flatten)]
    frame: FrameArgs,
    /// How the caustic map is made: planes (the paper's reference planes) or image-space
    /// (image-space caustic mapping: each water vertex's light ray marched through the
    /// depth texture, at the planes' depths, to the surface it meets).
    #[arg(long, value_name = "METHOD", default_value_t = Method::Planes, value_parser = parse_method)]
    method: Method,
    /// Number of reference planes N slicing each object along its refracted viewing ray.
    #[arg(long, short = 'n', value_name = "N", default_value_t = Settings::default().planes,
          value_parser = clap::value_parser!(u32).range(1..=MAX_PLANES as i64))]
    planes: u32,
}

#[derive(Args)]
struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Output PNG.
    #[arg(long, short, value_name = "FILE", default_value = "frame.png", value_parser = parse_png)]
    out: PathBuf,
    /// Also write every object's depth texture, diffuse map, caustic map and shaded map
    /// (PNG to look at, EXR floats to compute with) into this folder.
    #[arg(long, value_name = "DIR")]
    dump: Option<PathBuf>,
    /// Which files `--dump` writes.
    #[arg(long, value_enum, default_value_t = DumpFormat::Both, requires = "dump")]
    dump_format: DumpFormat,
    /// Use the Vulkan device whose name contains NAME (default: discrete > integrated > CPU).
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
    /// Enable the Vulkan validation layers; exit non-zero if they report an error.
    #[arg(long)]
    validate: bool,
    /// How the caustic pass tests fragments against a plane's slab.
    #[arg(long, value_enum, default_value_t = SlabArg::Auto)]
    slab_test: SlabArg,
    #[command(flatten)]
    capture: CaptureArgs,
}

#[derive(Args)]
struct CaptureArgs {
    /// Capture frame FRAME (0 is the first) with RenderDoc, if RenderDoc is installed.
    #[arg(long, value_name = "FRAME")]
    renderdoc_capture: Option<u32>,
    /// Path template for RenderDoc captures (RenderDoc appends a frame suffix and .rdc).
    #[arg(
        long,
        value_name = "PATH",
        default_value = "captures/caustics",
        requires = "renderdoc_capture"
    )]
    renderdoc_template: PathBuf,
}

impl CaptureArgs {
    /// Loads RenderDoc when a capture is asked for; before any Vulkan object exists.
    fn load(&self) -> anyhow::Result<Option<FrameCapture>> {
        self.renderdoc_capture
            .map(|_| FrameCapture::load(&self.renderdoc_template))
            .transpose()
    }
}

#[derive(Args)]
struct ViewArgs {
    /// Scene, planes, textures and water grid; --size is the window's initial size and
    /// --time the time of the first frame.
    #[command(flatten)]
    scene: SceneArgs,
    /// Use the Vulkan device whose name contains NAME (default: discrete > integrated > CPU).
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
    /// Enable the Vulkan validation layers; exit non-zero if they report an error.
    #[arg(long)]
    validate: bool,
    /// Present without waiting for vertical blank (MAILBOX or IMMEDIATE where available).
    #[arg(long)]
    no_vsync: bool,
    /// Present N frames, then exit; time advances 1/60 s per frame, not by the clock.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    frames: Option<u32>,
    /// Save the last frame to this PNG before exiting.
    #[arg(long, value_name = "FILE", value_parser = parse_png)]
    screenshot: Option<PathBuf>,
    /// Start with the water paused (Space resumes it).
    #[arg(long)]
    paused: bool,
    /// Window steps for tests, one every 3 frames, separated by ";": resize WxH, minimize,
    /// restore, method (switch the caustic method, as M does), planes N (1 to 256, as
    /// +/-), ripple X,Z (a ripple at world X,Z), reload (the shader hot reload, now),
    /// wait N (the next step N frames after the last one instead of 3).
    #[arg(long, value_name = "STEPS")]
    script: Option<String>,
    /// Show an object texture instead of the frame: MAP[:OBJECT] with MAP one of depth,
    /// diffuse, caustic, shaded (e.g. caustic:teapot; the first object if left out), or
    /// frame. V and Tab change it while the viewer runs.
    #[arg(long, value_name = "VIEW")]
    view: Option<String>,
    /// Capture frame FRAME (0 is the first presented) with RenderDoc, if installed.
    #[arg(long, value_name = "FRAME")]
    renderdoc_capture: Option<u32>,
    /// Load RenderDoc without capturing a particular frame: F9 captures the next one.
    #[arg(long)]
    renderdoc: bool,
    /// Path template for RenderDoc captures (RenderDoc appends a frame suffix and .rdc);
    /// default captures/caustics. Needs --renderdoc or --renderdoc-capture.
    #[arg(long, value_name = "PATH")]
    renderdoc_template: Option<PathBuf>,
    /// Start with caustics off: objects lit as flat water would light them (C toggles).
    #[arg(long)]
    no_caustics: bool,
    /// Start with refraction off: eye rays go straight through the water (R toggles).
    #[arg(long)]
    no_refraction: bool,
    /// Start with the water surface's wireframe drawn over the frame (W toggles).
    #[arg(long)]
    wireframe: bool,
    /// Print `memory: WxH ALLOCATIONS BYTES` (live gpu-allocator allocations), then on
    /// Linux `rss: KIB KiB` (the process's resident set size), on stdout before each
    /// --script step and once more at the end of a --frames run.
    #[arg(long)]
    report_memory: bool,
    /// Save the last presented window image, UI included, to this PNG (needs --frames).
    #[arg(long, value_name = "FILE", requires = "frames", value_parser = parse_png)]
    screenshot_window: Option<PathBuf>,
    /// Start with the in-window UI hidden (F1 shows it).
    #[arg(long)]
    no_ui: bool,
    /// Drop a ripple on the water at world X,Z on the first frame, as a click there
    /// does (repeatable).
    #[arg(long, value_name = "X,Z", value_parser = parse_ripple)]
    ripple: Vec<[f32; 2]>,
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

#[derive(Args)]
struct ExportArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Folder for the OBJ files and frame.json.
    #[arg(long, short, value_name = "DIR")]
    out: PathBuf,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum DumpFormat {
    Png,
    Exr,
    Both,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum SlabArg {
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

/// `planes` or `image-space`.
fn parse_method(s: &str) -> Result<Method, String> {
    s.parse()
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

impl FrameArgs {
    /// The scene, and settings of these sizes (the default method and planes).
    fn load(&self) -> anyhow::Result<(Scene, Settings)> {
        let scene = match &self.scene {
            Some(path) => Scene::load(path)?,
            None => Scene::default_scene()?,
        };
        let settings = Settings {
            size: self.size,
            texture_size: self.texture_size,
            water_grid: self.water_grid,
            ..Settings::default()
        };
        settings.validate()?;
        Ok((scene, settings))
    }
}

impl SceneArgs {
    fn load(&self) -> anyhow::Result<(Scene, Settings)> {
        let (scene, frame) = self.frame.load()?;
        let settings = Settings {
            method: self.method,
            planes: self.planes,
            ..frame
        };
        settings.validate()?;
        Ok((scene, settings))
    }
}

fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let (scene, settings) = args.scene.load()?;
    let slab_test = match args.slab_test {
        SlabArg::Auto => None,
        SlabArg::Stencil => Some(SlabTest::Stencil),
        SlabArg::Discard => Some(SlabTest::Discard),
    };
    if args.capture.renderdoc_capture.is_some_and(|f| f > 0) {
        anyhow::bail!("render draws one frame: --renderdoc-capture must be 0");
    }
    // Everything the command writes is staged and committed at its end: a failure on
    // the way leaves no file. What can be refused without the GPU is refused first.
    let mut staged = output::Staged::new();
    if let Some(dir) = &args.dump {
        output::check_file_stems(scene.objects.iter().map(|o| o.name.as_str()), &[])?;
        staged.create_dir(dir)?;
    }
    let mut capture = args.capture.load()?;
    let ctx = Context::new(&ContextDesc {
        validate: args.validate,
        device: args.device.clone(),
        slab_test,
    })?;
    println!(
        "device: {} ({}, Vulkan {}, driver {}), slab test: {:?}",
        ctx.info.name,
        ctx.info.kind,
        ctx.info.api_version,
        ctx.info.driver_version,
        ctx.info.slab_test
    );
    let mut renderer = Renderer::new(&ctx, &scene, settings)?;
    if let Some(c) = capture.as_mut() {
        c.start();
    }
    let result = render_frame(&ctx, &mut renderer, &scene, args, settings, &mut staged);
    let captured = capture.as_mut().map(|c| c.end());
    renderer.destroy(&ctx);
    let dumped = result?;
    if let Some(path) = captured.transpose()? {
        println!("RenderDoc capture: {}", path.display());
    }
    let errors = ctx.validation().errors();
    if args.validate && errors > 0 {
        anyhow::bail!("the validation layers reported {errors} error(s)");
    }
    staged.commit()?;
    if let Some(dir) = &args.dump {
        println!("dumped {dumped} files into {}", dir.display());
    }
    Ok(())
}

/// Renders the frame and stages it and (`--dump`) every texture into `staged`; the
/// number of dump files staged.
fn render_frame(
    ctx: &Context,
    renderer: &mut Renderer,
    scene: &Scene,
    args: &RenderArgs,
    settings: Settings,
    staged: &mut output::Staged,
) -> anyhow::Result<usize> {
    let start = std::time::Instant::now();
    let timings = renderer.render(ctx, scene, args.scene.frame.time)?;
    let cpu_ms = start.elapsed().as_secs_f64() * 1e3;
    let frame = output::read_frame(ctx, renderer)?;
    staged.image(&args.out, &frame)?;
    println!(
        "frame t = {} s, {} caustics, {} planes, {}x{}, textures {}^2, water {}^2 -> {}",
        args.scene.frame.time,
        settings.method,
        settings.planes,
        settings.size[0],
        settings.size[1],
        settings.texture_size,
        settings.water_grid,
        args.out.display()
    );
    for (name, ms) in timings.passes() {
        println!("  {name:<16} {ms:9.3} ms");
    }
    println!(
        "  {:<16} {:9.3} ms (GPU), {cpu_ms:.3} ms (CPU: inputs, recording, GPU, wait)",
        "frame",
        timings.frame_ms()
    );
    if let Some(dir) = &args.dump {
        let maps = output::read_object_maps(ctx, renderer)?;
        let (png, exr) = match args.dump_format {
            DumpFormat::Png => (true, false),
            DumpFormat::Exr => (false, true),
            DumpFormat::Both => (true, true),
        };
        return Ok(output::write_dump(staged, dir, &maps, png, exr)?.len());
    }
    Ok(0)
}

/// The bar of the harness's sweeps: elapsed time, frames done, what is measured.
fn progress_bar(len: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {pos}/{len} {msg}")
            .expect("valid progress template"),
    );
    bar
}

fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    let scene = match &args.scene {
        Some(path) => Scene::load(path)?,
        None => Scene::default_scene()?,
    };
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d > 0.0 && d.is_finite(),
            "--duration must be a positive number of seconds"
        );
    }
    let mut configs = Vec::new();
    for &objects in &args.objects {
        for &size in &args.size {
            for &texture_size in &args.texture_size {
                for &water_grid in &args.water_grid {
                    for &method in &args.method {
                        for &planes in &args.planes {
                            let settings = Settings {
                                method,
                                planes,
                                size,
                                texture_size,
                                water_grid,
                            };
                            settings.validate()?;
                            configs.push(bench::Config {
                                settings,
                                objects: objects as usize,
                            });
                        }
                    }
                }
            }
        }
    }
    let run = bench::Run {
        warmup: args.warmup,
        frames: args.frames,
        duration: args.duration.map(std::time::Duration::from_secs_f64),
        fine: args.fine,
        capture_frame: args.capture.renderdoc_capture.map(u64::from),
    };
    // The results are staged and written together at the end, or not at all.
    let mut staged = output::Staged::new();
    staged.create_dir(&args.out)?;
    let mut capture = args.capture.load()?;
    let ctx = Context::new(&ContextDesc {
        validate: args.validate,
        device: args.device.clone(),
        slab_test: None,
    })?;
    let device = bench::DeviceRecord::of(&ctx);
    eprintln!(
        "device: {} ({}), {} points",
        device.device,
        device.driver,
        configs.len()
    );
    let per_point = u64::from(args.warmup) + u64::from(args.frames);
    let progress = progress_bar(if args.duration.is_some() {
        configs.len() as u64
    } else {
        per_point * configs.len() as u64
    });
    let mut results = Vec::new();
    let mut frame_counter = 0u64;
    for config in &configs {
        let s = config.settings;
        progress.set_message(format!(
            "{}, {} planes, {}x{}, textures {}, water {}, {} objects",
            s.method, s.planes, s.size[0], s.size[1], s.texture_size, s.water_grid, config.objects
        ));
        let by_frame = args.duration.is_none();
        let m = bench::measure(
            &ctx,
            &scene,
            *config,
            &run,
            &mut capture,
            &mut frame_counter,
            || {
                if by_frame {
                    progress.inc(1);
                }
            },
        )?;
        if !by_frame {
            progress.inc(1);
        }
        results.push(m);
    }
    progress.finish_and_clear();
    let errors = ctx.validation().errors();
    anyhow::ensure!(
        !args.validate || errors == 0,
        "the validation layers reported {errors} error(s)"
    );
    bench::write_results(&mut staged, &args.out, &device, &results)?;
    let charts = bench::charts::write_all(&mut staged, &args.out, &device.device, &results)?;
    staged.commit()?;
    print!("{}", bench::summary(&results));
    println!(
        "wrote {}, {} and {} charts",
        args.out.join("bench.csv").display(),
        args.out.join("bench.json").display(),
        charts.len()
    );
    Ok(())
}

fn view(event_loop: viewer::EventLoop, args: &ViewArgs) -> anyhow::Result<()> {
    let (scene, settings) = args.scene.load()?;
    let script = match &args.script {
        Some(text) => viewer::parse_script(text).map_err(|e| anyhow::anyhow!("--script: {e}"))?,
        None => Vec::new(),
    };
    let names: Vec<String> = scene.objects.iter().map(|o| o.name.clone()).collect();
    let debug_view = match &args.view {
        Some(text) => caustics::passes::debug_view::parse_view(text, &names)
            .map_err(|e| anyhow::anyhow!("--view: {e}"))?,
        None => None,
    };
    if let (Some(frame), Some(frames)) = (args.renderdoc_capture, args.frames) {
        anyhow::ensure!(
            frame < frames,
            "--renderdoc-capture {frame}: only {frames} frames are presented (--frames)"
        );
    }
    let wants_renderdoc = args.renderdoc || args.renderdoc_capture.is_some();
    anyhow::ensure!(
        wants_renderdoc || args.renderdoc_template.is_none(),
        "--renderdoc-template needs --renderdoc or --renderdoc-capture"
    );
    // Before the viewer creates any Vulkan object, so that RenderDoc's layer sees them.
    let capture = if wants_renderdoc {
        let template = args
            .renderdoc_template
            .clone()
            .unwrap_or_else(|| PathBuf::from("captures/caustics"));
        let mut c = FrameCapture::load(&template)?;
        c.leave_keys_to_the_application();
        Some(c)
    } else {
        None
    };
    viewer::run(
        event_loop,
        viewer::ViewOptions {
            scene,
            settings,
            device: args.device.clone(),
            validate: args.validate,
            pacing: if args.no_vsync {
                PresentPacing::Uncapped
            } else {
                PresentPacing::Vsync
            },
            frames: args.frames,
            screenshot: args.screenshot.clone(),
            time: args.scene.frame.time,
            paused: args.paused,
            script,
            debug_view,
            capture,
            capture_frame: args.renderdoc_capture,
            toggles: caustics::passes::Toggles {
                caustics: !args.no_caustics,
                refraction: !args.no_refraction,
                wireframe: args.wireframe,
            },
            report_memory: args.report_memory,
            ui: !args.no_ui,
            window_screenshot: args.screenshot_window.clone(),
            ripples: args.ripple.clone(),
        },
    )
}

/// No subcommand: the viewer with its defaults where a window can be opened, else the
/// default headless render.
fn default_command() -> anyhow::Result<()> {
    let defaults = |name: &str| match Cli::try_parse_from(["caustics", name]) {
        Ok(Cli {
            command: Some(c), ..
        }) => c,
        _ => unreachable!("the subcommands parse without arguments"),
    };
    match viewer::open_display() {
        Ok(event_loop) => match defaults("view") {
            Command::View(a) => view(event_loop, &a),
            _ => unreachable!(),
        },
        Err(_) => {
            println!("no display: rendering frame.png headless instead");
            match defaults("render") {
                Command::Render(a) => render(&a),
                _ => unreachable!(),
            }
        }
    }
}

fn accuracy(args: &AccuracyArgs) -> anyhow::Result<()> {
    let (scene, settings) = args.frame.load()?;
    anyhow::ensure!(
        args.radius.is_none_or(|r| r > 0.0 && r.is_finite()),
        "--radius must be a positive number of metres"
    );
    let config = caustics::accuracy::Config {
        settings,
        time: args.frame.time,
        planes: args.planes.clone(),
        methods: args.method.clone(),
        filter: args.filter,
        reference: reference::Config {
            photons: args.photons,
            seed: args.seed,
            radius: args.radius,
            image: true,
        },
        run: bench::Run {
            warmup: 2,
            frames: args.frames,
            duration: None,
            fine: false,
            capture_frame: None,
        },
    };
    // The pictures and results are staged and written together at the end, or not at all.
    let mut staged = output::Staged::new();
    staged.create_dir(&args.out)?;
    let ctx = Context::new(&ContextDesc {
        validate: false,
        device: args.device.clone(),
        slab_test: None,
    })?;
    eprintln!(
        "device: {} ({}); reference: {} photons",
        ctx.info.name, ctx.info.kind, args.photons
    );
    let points = config.planes.len() * config.methods.len();
    let progress = progress_bar((points as u64) * u64::from(2 + args.frames));
    // Hidden while the reference draws its own bars; shown from the first GPU frame.
    progress.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    let report = caustics::accuracy::run(
        &ctx,
        &scene,
        &config,
        &args.out,
        &mut staged,
        true,
        |label| {
            if progress.is_hidden() {
                progress.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            }
            progress.set_message(label.to_string());
            progress.inc(1);
        },
    )?;
    progress.finish_and_clear();
    let files = caustics::accuracy::write_results(&mut staged, &args.out, &report)?;
    staged.commit()?;
    print!("{}", caustics::accuracy::summary(&report));
    println!(
        "wrote {} and the side-by-side pictures into {}",
        files
            .iter()
            .filter_map(|f| std::path::Path::new(f).file_name()?.to_str())
            .collect::<Vec<_>>()
            .join(", "),
        args.out.display()
    );
    Ok(())
}

fn export(args: &ExportArgs) -> anyhow::Result<()> {
    let (scene, settings) = args.scene.load()?;
    let files = output::export(&args.out, &scene, &settings, args.scene.frame.time)?;
    println!("wrote {}", files.join(", "));
    Ok(())
}

/// What `reference` writes into reference.json about each map.
#[derive(serde::Serialize)]
struct ReferenceMapSummary<'a> {
    name: &'a str,
    size: u32,
    /// Texels with a visible surface.
    visible_texels: usize,
    /// Mean I_c over the visible texels (E0 units).
    mean_intensity: f64,
    /// rms(A - B) / 2 / mean over the visible texels: the full estimate's relative
    /// noise at texel scale.
    relative_noise: f64,
    /// Flux landed in the map, E0 m^2.
    flux: f64,
    files: Vec<String>,
}

#[derive(serde::Serialize)]
struct ReferenceSummary<'a> {
    scene: String,
    time: f32,
    settings: &'a Settings,
    photons: u64,
    seed: u64,
    radius_m: f32,
    seconds: f64,
    flux: &'a reference::Flux,
    flux_imbalance: f64,
    maps: Vec<ReferenceMapSummary<'a>>,
    image: Option<String>,
}

fn trace_reference(args: &ReferenceArgs) -> anyhow::Result<()> {
    let (scene, settings) = args.frame.load()?;
    let config = reference::Config {
        photons: args.photons,
        seed: args.seed,
        radius: args.radius,
        image: !args.no_image,
    };
    // Every object's maps get files of their own; all are staged and written together at
    // the end, or not at all.
    output::check_file_stems(scene.objects.iter().map(|o| o.name.as_str()), &[])?;
    let dir = &args.out;
    let mut staged = output::Staged::new();
    staged.create_dir(dir)?;
    let r = reference::render(&scene, &settings, args.frame.time, &config, true)?;
    let image = match &r.image {
        Some(img) => {
            let path = dir.join("reference.png");
            staged.image(&path, &img.srgb)?;
            Some(path.display().to_string())
        }
        None => None,
    };
    let mut maps = Vec::new();
    for m in &r.maps {
        let mut files = output::write_caustic_map(&mut staged, dir, &m.name, m.size, &m.caustic)?;
        files.extend(output::write_depth_texture(
            &mut staged,
            dir,
            &m.name,
            m.size,
            &m.depth,
        )?);
        let (mean, noise) = m.noise();
        maps.push(ReferenceMapSummary {
            name: &m.name,
            size: m.size,
            visible_texels: m.depth.iter().filter(|d| **d < 1.0).count(),
            mean_intensity: mean,
            relative_noise: noise,
            flux: m.flux,
            files,
        });
    }
    println!(
        "reference t = {} s, {} photons (seed {}), textures {}^2, water {}^2, radius {:.4} m: {:.1} s",
        args.frame.time,
        r.photons,
        r.seed,
        settings.texture_size,
        settings.water_grid,
        r.radius,
        r.seconds
    );
    let f = &r.flux;
    println!(
        "  flux (E0 m^2): emitted {:.4} = shadowed {:.4} + absorbed {:.4} + missed {:.4} + hidden {:.4} + in maps {:.4} (imbalance {:.1e}); Fresnel-reflected {:.4}",
        f.emitted,
        f.shadowed_above_water,
        f.absorbed,
        f.missed,
        f.hidden,
        f.in_maps,
        f.imbalance(),
        f.reflected
    );
    for m in &maps {
        println!(
            "  {:<12} mean I_c {:.4} over {} texels, relative noise {:.3}, flux {:.4}",
            m.name, m.mean_intensity, m.visible_texels, m.relative_noise, m.flux
        );
    }
    let summary = ReferenceSummary {
        scene: args
            .frame
            .scene
            .as_ref()
            .map_or_else(|| "default".to_string(), |p| p.display().to_string()),
        time: args.frame.time,
        settings: &settings,
        photons: r.photons,
        seed: r.seed,
        radius_m: r.radius,
        seconds: r.seconds,
        flux: &r.flux,
        flux_imbalance: r.flux.imbalance(),
        maps,
        image,
    };
    staged.write(
        &dir.join("reference.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    let files = staged.commit()?.len();
    println!("wrote {files} files into {}", dir.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Help and version go to stdout as clap prints them; usage errors are one line.
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            let text = e.render().to_string();
            let line = text.lines().next().unwrap_or("invalid arguments");
            eprintln!("{line} (see --help)");
            return ExitCode::from(2);
        }
    };
    let level = match cli.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level))
        .format_timestamp(None)
        .init();
    let result = match &cli.command {
        Some(Command::Render(a)) => render(a),
        Some(Command::View(a)) => viewer::open_display().and_then(|e| view(e, a)),
        Some(Command::Export(a)) => export(a),
        Some(Command::Bench(a)) => bench(a),
        Some(Command::Reference(a)) => trace_reference(a),
        Some(Command::Accuracy(a)) => accuracy(a),
        None => default_command(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the chain of causes, outermost first.
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
