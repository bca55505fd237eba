//! `caustics`: the command-line front end over the renderer library. It parses the
//! arguments ([`args`]), opens the Vulkan context, calls the library, prints what it
//! reports and turns errors into exit codes.

mod args;

use std::process::ExitCode;

use clap::Parser;

use caustics::animation::{self, Target, Timeline};
use caustics::bench::{self, sweep};
use caustics::output;
use caustics::passes::SlabTest;
use caustics::passes::caustic_map::ObjectPlanes;
use caustics::passes::{Method, PASSES, Renderer, Settings};
use caustics::reference::{self, summary::ReferenceSummary};
use caustics::scene::Scene;
use caustics::viewer;
use caustics::vk::{Context, ContextDesc};

use args::{
    AccuracyArgs, BenchArgs, Cli, Command, DeviceArgs, ExportArgs, ReferenceArgs, RenderArgs,
    ViewArgs,
};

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

/// The context of `--device` and `--validate`; `slab_test` overrides the device's choice.
fn open_context(device: &DeviceArgs, slab_test: Option<SlabTest>) -> anyhow::Result<Context> {
    Ok(Context::new(&ContextDesc {
        validate: device.validate,
        device: device.device.clone(),
        stencil_export: SlabTest::stencil_export(slab_test),
        gpu_assisted: false,
        fragment_subgroups: None,
    })?)
}

/// With `--validate`, fails if the validation layers reported an error.
fn check_validation(device: &DeviceArgs, ctx: &Context) -> anyhow::Result<()> {
    let errors = ctx.validation().errors();
    anyhow::ensure!(
        !device.validate || errors == 0,
        "the validation layers reported {errors} error(s)"
    );
    Ok(())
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

fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let (scene, settings) = args.scene.load()?;
    let target = Target::of(&args.out).map_err(anyhow::Error::msg)?;
    let timeline = Timeline::new(args.scene.frame.time, args.frames, args.fps)?;
    // One frame to a .png is the still, printed pass by pass; anything else an animation.
    let still = matches!(target, Target::Png(_)) && args.frames == 1;
    let capture_frame = args.capture.renderdoc_capture;
    if let Some(f) = capture_frame.filter(|f| *f >= args.frames) {
        anyhow::bail!(
            "--renderdoc-capture {f}: only {} frame(s) are drawn (--frames)",
            args.frames
        );
    }
    if args.dump.is_some() && args.frames > 1 {
        anyhow::bail!(
            "--dump writes the textures of one frame: it cannot be used with --frames {}",
            args.frames
        );
    }
    // An MP4 without ffmpeg is refused before any GPU work.
    let encoder = target.encoder()?;
    // Everything the command writes is staged and committed at its end: a failure on
    // the way leaves no file. What can be refused without the GPU is refused first.
    let mut staged = output::Staged::new();
    if let Some(dir) = &args.dump {
        output::check_file_stems(
            scene.objects.iter().map(|o| o.name.as_str()),
            &output::LIGHT_MAP_STEMS,
        )?;
        staged.create_dir(dir)?;
    }
    let mut capture = args.capture.load()?;
    let ctx = open_context(&args.device, args.slab_test.slab_test())?;
    println!(
        "device: {} ({}, Vulkan {}, driver {}), slab test: {:?}",
        ctx.info.name,
        ctx.info.kind,
        ctx.info.api_version,
        ctx.info.driver_version,
        SlabTest::of(&ctx)
    );
    let mut renderer = Renderer::new(&ctx, &scene, settings)?;
    renderer.toggles.shadows = !args.scene.no_shadows;
    renderer.toggles.reflection = !args.scene.frame.no_reflection;
    let mut captured = None;
    let result = if still {
        if let Some(c) = capture.as_mut() {
            c.start();
        }
        let result = render_frame(&ctx, &mut renderer, &scene, args, settings, &mut staged);
        captured = capture.as_mut().map(|c| c.end());
        result
    } else {
        let frames = Frames {
            target: &target,
            timeline: &timeline,
            encoder: encoder.as_deref(),
            capture: capture.as_mut().zip(capture_frame),
        };
        render_animation(&ctx, &mut renderer, &scene, frames, &mut staged).and_then(
            |(report, c)| {
                captured = c;
                report.print(settings, &target);
                // With one frame, --dump writes that frame's textures.
                match &args.dump {
                    Some(dir) => {
                        let planes = renderer.fitted_planes(&ctx).transpose()?;
                        let planes = planes.as_deref();
                        dump_textures(
                            &ctx,
                            &mut renderer,
                            args,
                            settings,
                            dir,
                            planes,
                            &mut staged,
                        )
                    }
                    None => Ok(0),
                }
            },
        )
    };
    renderer.destroy(&ctx);
    let dumped = result?;
    if let Some(path) = captured.transpose()? {
        println!("RenderDoc capture: {}", path.display());
    }
    check_validation(&args.device, &ctx)?;
    let written = staged.commit()?;
    if let Some(dir) = &args.dump {
        println!("dumped {dumped} files into {}", dir.display());
    }
    if !still {
        // The animation's files are staged before the dump's.
        let files = written.len() - dumped;
        let bytes: u64 = written[..files]
            .iter()
            .filter_map(|p| std::fs::metadata(p).ok())
            .map(|m| m.len())
            .sum();
        println!(
            "wrote {} ({}{}, {}){}",
            args.out.display(),
            target.describe(args.frames),
            if files > 1 {
                format!(", {files} files")
            } else {
                String::new()
            },
            if bytes >= 1_000_000 {
                format!("{:.2} MB", bytes as f64 / 1e6)
            } else {
                format!("{:.1} kB", bytes as f64 / 1e3)
            },
            gif_rate_note(&target, &timeline)
        );
    }
    Ok(())
}

/// Where a GIF's whole hundredths of a second change the rate it plays at, says so.
fn gif_rate_note(target: &Target, timeline: &Timeline) -> String {
    let plays = 100.0 / f64::from(timeline.gif_delay_cs());
    let animated = matches!(target, Target::Gif(_)) && timeline.frames > 1;
    if animated && (plays - timeline.fps).abs() > 1e-6 * timeline.fps {
        format!("; GIF delays are whole hundredths of a second: it plays at {plays:.3} fps")
    } else {
        String::new()
    }
}

/// What an animation is drawn into and how.
struct Frames<'a> {
    target: &'a Target,
    timeline: &'a Timeline,
    /// `ffmpeg`, for an MP4.
    encoder: Option<&'a std::path::Path>,
    /// RenderDoc and the frame it captures.
    capture: Option<(&'a mut caustics::capture::FrameCapture, u32)>,
}

/// What an animation took.
struct AnimationReport {
    frames: u32,
    fps: f64,
    first: f32,
    last: f32,
    gpu_ms: f64,
    cpu_s: f64,
}

impl AnimationReport {
    fn print(&self, settings: Settings, target: &Target) {
        println!(
            "{} frames at {} fps, t = {} to {} s, {} -> {}",
            self.frames,
            self.fps,
            self.first,
            self.last,
            settings.summary(),
            target.path().display()
        );
        println!(
            "  GPU {:.3} ms in all, {:.3} ms a frame; {:.1} s in all on the CPU (drawing, reading back, encoding)",
            self.gpu_ms,
            self.gpu_ms / f64::from(self.frames),
            self.cpu_s
        );
    }
}

/// Draws every frame of the animation with one renderer and stages its output; the
/// report and, where a frame was captured, the capture's result.
fn render_animation(
    ctx: &Context,
    renderer: &mut Renderer,
    scene: &Scene,
    frames: Frames<'_>,
    staged: &mut output::Staged,
) -> anyhow::Result<(AnimationReport, Option<anyhow::Result<std::path::PathBuf>>)> {
    let Frames {
        target,
        timeline,
        encoder,
        mut capture,
    } = frames;
    let start = std::time::Instant::now();
    let bar = progress_bar(u64::from(timeline.frames));
    bar.set_message("frames");
    let mut gpu_ms = 0.0;
    let mut captured = None;
    let written = animation::write(staged, target, timeline, encoder, |i, time| {
        let capturing = capture.as_ref().is_some_and(|(_, f)| *f == i);
        if let Some((c, _)) = capture.as_mut().filter(|_| capturing) {
            c.start();
        }
        let timings = renderer.render(ctx, scene, time);
        if let Some((c, _)) = capture.as_mut().filter(|_| capturing) {
            captured = Some(c.end());
        }
        gpu_ms += timings?.frame_ms();
        let frame = output::read_frame(ctx, renderer)?;
        bar.inc(1);
        Ok(frame)
    });
    // Cleared on failure too, so that the error line stands alone.
    bar.finish_and_clear();
    written?;
    let report = AnimationReport {
        frames: timeline.frames,
        fps: timeline.fps,
        first: timeline.time(0),
        last: timeline.time(timeline.frames - 1),
        gpu_ms,
        cpu_s: start.elapsed().as_secs_f64(),
    };
    Ok((report, captured))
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
        "frame t = {} s, {} -> {}",
        args.scene.frame.time,
        settings.summary(),
        args.out.display()
    );
    if scene.surface.grid_too_coarse(settings.water_grid) {
        println!(
            "  the water grid ({}) is too coarse for these waves: --water-grid auto gives {}",
            settings.water_grid,
            scene.surface.grid_needed()
        );
    }
    for name in PASSES {
        match timings.get(name) {
            Some(ms) => println!("  {name:<16} {ms:9.3} ms"),
            None => println!("  {name:<16}         - (not in this frame)"),
        }
    }
    println!(
        "  {:<16} {:9.3} ms (GPU), {cpu_ms:.3} ms (CPU: inputs, recording, GPU, wait)",
        "frame",
        timings.frame_ms()
    );
    let planes = renderer.fitted_planes(ctx).transpose()?;
    print_fitted_planes(
        planes.as_deref().unwrap_or_default(),
        settings.method,
        scene,
    );
    match &args.dump {
        Some(dir) => dump_textures(
            ctx,
            renderer,
            args,
            settings,
            dir,
            planes.as_deref(),
            staged,
        ),
        None => Ok(0),
    }
}

/// Prints each object's fitted planes (`--planes auto`, in `scene`'s object order): for
/// image-space caustic mapping, the depths its march samples there.
fn print_fitted_planes(planes: &[ObjectPlanes], method: Method, scene: &Scene) {
    for (p, object) in planes.iter().zip(&scene.objects) {
        if method == Method::ImageSpace {
            let marched = match (p.march_depths.first(), p.march_depths.last()) {
                _ if object.plane.is_some() && !p.leaves.is_empty() => {
                    "met at its plane, not marched".to_string()
                }
                (Some(near), Some(far)) => format!(
                    "marched at {} depths, z' {near:.3} to {far:.3}",
                    p.march_depths.len()
                ),
                _ => "no surface".to_string(),
            };
            println!(
                "  {:<16} {:3} fitted planes, {marched}",
                p.object,
                p.planes()
            );
            continue;
        }
        println!(
            "  {:<16} {:3} fitted planes, worst error {:.2} texels, {} beams listed{}",
            p.object,
            p.planes(),
            p.worst_error,
            p.beams,
            if p.dropped > 0 {
                format!(", {} dropped: the beam list is full", p.dropped)
            } else {
                String::new()
            }
        );
    }
}

/// Stages every texture of the last frame (and its fitted `planes`) into `dir`; the
/// number of files staged.
fn dump_textures(
    ctx: &Context,
    renderer: &mut Renderer,
    args: &RenderArgs,
    settings: Settings,
    dir: &std::path::Path,
    planes: Option<&[ObjectPlanes]>,
    staged: &mut output::Staged,
) -> anyhow::Result<usize> {
    let maps = output::read_object_maps(ctx, renderer)?;
    let light = output::read_light_maps(ctx, renderer)?;
    let (png, exr) = args.dump_format.files();
    let mut written = output::write_dump(staged, dir, &maps, &light, png, exr)?;
    if let (Some(planes), Some(choice)) = (planes, settings.fitted) {
        let tolerance = choice.tolerance;
        written.extend(output::write_fitted_planes(
            staged, dir, &maps, planes, tolerance, png,
        )?);
    }
    Ok(written.len())
}

fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    let scene = args.scene()?;
    let run = args.run()?;
    let configs = args.sweep(&scene).configs()?;
    // The results are staged and written together at the end, or not at all.
    let mut staged = output::Staged::new();
    staged.create_dir(&args.out)?;
    let mut capture = args.capture.load()?;
    let ctx = open_context(&args.device, None)?;
    let device = bench::DeviceRecord::of(&ctx);
    eprintln!(
        "device: {} ({}), {} points",
        device.device,
        device.driver,
        configs.len()
    );
    let progress = progress_bar(sweep::steps(&configs, &run));
    let results = sweep::measure_all(&ctx, &scene, &configs, &run, &mut capture, |p| match p {
        sweep::Progress::Point(config) => progress.set_message(config.to_string()),
        sweep::Progress::Step => progress.inc(1),
    })?;
    progress.finish_and_clear();
    check_validation(&args.device, &ctx)?;
    bench::write_results(&mut staged, &args.out, &device, &results)?;
    // The charts show what the renderer does; the floor is in the files and the table.
    let measured: Vec<_> = results
        .iter()
        .filter(|m| !m.config.floor)
        .cloned()
        .collect();
    let charts = bench::charts::write_all(&mut staged, &args.out, &device.device, &measured)?;
    staged.commit()?;
    print!("{}", bench::summary(&results));
    if let Some(table) = bench::floor_table(&results) {
        print!("{table}");
    }
    println!(
        "wrote {}, {} and {} charts",
        args.out.join("bench.csv").display(),
        args.out.join("bench.json").display(),
        charts.len()
    );
    Ok(())
}

fn view(event_loop: viewer::EventLoop, args: &ViewArgs) -> anyhow::Result<()> {
    viewer::run(event_loop, args.options()?)
}

fn accuracy(args: &AccuracyArgs) -> anyhow::Result<()> {
    let (scene, settings) = args.frame.load()?;
    let config = args.config(settings)?;
    // The pictures and results are staged and written together at the end, or not at all.
    let mut staged = output::Staged::new();
    staged.create_dir(&args.out)?;
    let ctx = open_context(&args.device, None)?;
    eprintln!(
        "device: {} ({}); reference: {} photons",
        ctx.info.name, ctx.info.kind, args.photons
    );
    let points = config.points();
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
    check_validation(&args.device, &ctx)?;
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
    let format = args.format.format();
    let files = output::export(&args.out, &scene, &settings, args.scene.frame.time, format)?;
    println!("wrote {}", files.join(", "));
    Ok(())
}

fn trace_reference(args: &ReferenceArgs) -> anyhow::Result<()> {
    let (scene, settings) = args.frame.load()?;
    let config = args.config();
    // Every object's maps get files of their own; all are staged and written together at
    // the end, or not at all.
    output::check_file_stems(scene.objects.iter().map(|o| o.name.as_str()), &[])?;
    let dir = &args.out;
    let mut staged = output::Staged::new();
    staged.create_dir(dir)?;
    let r = reference::render(&scene, &settings, args.frame.time, &config, true)?;
    let summary = ReferenceSummary::stage(
        &mut staged,
        dir,
        args.frame.scene.as_deref(),
        args.frame.time,
        &settings,
        &r,
    )?;
    print!("{}", summary.report());
    summary.stage_json(&mut staged, dir)?;
    let files = staged.commit()?.len();
    println!("wrote {files} files into {}", dir.display());
    Ok(())
}
