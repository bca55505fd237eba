//! `caustics`: the command-line front end over the renderer library. It parses the
//! arguments ([`args`]), opens the Vulkan context, calls the library, prints what it
//! reports and turns errors into exit codes.

mod args;

use std::process::ExitCode;

use clap::Parser;

use caustics::bench::{self, sweep};
use caustics::output;
use caustics::passes::SlabTest;
use caustics::passes::{Renderer, Settings};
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
    if args.capture.renderdoc_capture.is_some_and(|f| f > 0) {
        anyhow::bail!("render draws one frame: --renderdoc-capture must be 0");
    }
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
    check_validation(&args.device, &ctx)?;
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
        settings.planes_label(),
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
    let planes = renderer.fitted_planes(ctx).transpose()?;
    for p in planes.iter().flatten() {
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
    if let Some(dir) = &args.dump {
        let maps = output::read_object_maps(ctx, renderer)?;
        let light = output::read_light_maps(ctx, renderer)?;
        let (png, exr) = args.dump_format.files();
        let mut written = output::write_dump(staged, dir, &maps, &light, png, exr)?;
        if let (Some(planes), Some(choice)) = (&planes, settings.fitted) {
            let tolerance = choice.tolerance;
            written.extend(output::write_fitted_planes(
                staged, dir, &maps, planes, tolerance, png,
            )?);
        }
        return Ok(written.len());
    }
    Ok(0)
}

fn bench(args: &BenchArgs) -> anyhow::Result<()> {
    let scene = args.scene()?;
    let run = args.run()?;
    let configs = args.sweep().configs()?;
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
    let files = output::export(&args.out, &scene, &settings, args.scene.frame.time)?;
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
