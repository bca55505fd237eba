//! `caustics view` in a real window, on a private Xvfb server: the presented frame is the
//! headless frame, resizing recreates swapchain and renderer without validation errors,
//! and without a display the viewer fails clearly (and the bare command falls back).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::Xvfb;

/// Small settings, so that a validated frame takes little time on lavapipe.
const SMALL: [&str; 6] = [
    "--planes",
    "4",
    "--texture-size",
    "128",
    "--water-grid",
    "32",
];

fn caustics(args: &[&str], display: Option<&str>, dir: &Path) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_caustics"));
    cmd.args(args)
        .current_dir(dir)
        .env("RUST_BACKTRACE", "1")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("RUST_LOG");
    match display {
        Some(d) => cmd.env("DISPLAY", d),
        None => cmd.env_remove("DISPLAY"),
    };
    cmd.output().expect("the binary runs")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn assert_ok(out: &Output, what: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{what} failed: {stderr}");
    // Validation errors and warnings and gpu-allocator's leak reports are all logged.
    for bad in ["ERROR", "WARN", "error", "leak", "panicked"] {
        assert!(
            !stderr.contains(bad),
            "{what}: \"{bad}\" on stderr:\n{stderr}"
        );
    }
}

fn load(path: &Path) -> image::RgbaImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
        .to_rgba8()
}

/// The presented frame is the headless one. Tolerance: none. Both runs draw the same
/// scene at the same time with the same settings, device and shaders, and read the frame
/// image back the same way; the viewer only adds semaphores and a blit that reads the
/// frame image. Rasterisation and blending order are defined by primitive order, so any
/// differing pixel is a bug (for example a camera rebuilt from orbit angles with rounding).
#[test]
fn presented_frame_matches_headless_render() {
    let x = Xvfb::start();
    let dir = temp_dir("view-matches-render");
    let mut view = vec![
        "view",
        "--validate",
        "--frames",
        "8",
        "--paused",
        "--time",
        "1.5",
        "--size",
        "256x256",
        "--screenshot",
        "view.png",
    ];
    view.extend(SMALL);
    assert_ok(&caustics(&view, Some(&x.display), &dir), "view");
    let mut render = vec![
        "render",
        "-t",
        "1.5",
        "--size",
        "256x256",
        "-o",
        "render.png",
    ];
    render.extend(SMALL);
    assert_ok(&caustics(&render, None, &dir), "render");
    let (v, r) = (load(&dir.join("view.png")), load(&dir.join("render.png")));
    assert_eq!(v.dimensions(), (256, 256));
    let differing = v.pixels().zip(r.pixels()).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "pixels differ between view and render");

    // Unpaused, the water moves: 8 frames at 1/60 s end elsewhere than t = 1.5.
    let mut moving = vec![
        "view",
        "--frames",
        "8",
        "--time",
        "1.5",
        "--size",
        "256x256",
        "--screenshot",
        "moving.png",
    ];
    moving.extend(SMALL);
    assert_ok(&caustics(&moving, Some(&x.display), &dir), "view (moving)");
    let m = load(&dir.join("moving.png"));
    let changed = m.pixels().zip(r.pixels()).filter(|(a, b)| a != b).count();
    assert!(
        changed > 1000,
        "the water did not move: {changed} pixels changed"
    );
}

/// The `M` key's switch (as the script step `method`) rebuilds the renderer with
/// image-space caustic mapping: validated, and the presented frame is `render
/// --method image-space`'s, pixel for pixel, and not the planes method's.
#[test]
fn switching_the_method_presents_the_image_space_frame() {
    let x = Xvfb::start();
    let dir = temp_dir("view-method");
    let mut view = vec![
        "view",
        "--validate",
        "--frames",
        "8",
        "--paused",
        "--time",
        "1.5",
        "--size",
        "256x256",
        "--script",
        "method",
        "--screenshot",
        "view.png",
    ];
    view.extend(SMALL);
    assert_ok(
        &caustics(&view, Some(&x.display), &dir),
        "view --script method",
    );
    let v = load(&dir.join("view.png"));
    for (method, same) in [("image-space", true), ("planes", false)] {
        let png = format!("{method}.png");
        let mut render = vec![
            "render", "-t", "1.5", "--size", "256x256", "--method", method, "-o", &png,
        ];
        render.extend(SMALL);
        assert_ok(&caustics(&render, None, &dir), "render");
        let r = load(&dir.join(&png));
        let differing = v.pixels().zip(r.pixels()).filter(|(a, b)| a != b).count();
        assert_eq!(
            differing == 0,
            same,
            "{differing} pixels differ between view and render --method {method}"
        );
    }
}

/// Fitted planes in the viewer, validated: the default (`-n auto`) presents `render -n
/// auto`'s frame pixel for pixel (the UI reads the planes chosen meanwhile, as it does
/// twice a second); in a viewer started with even planes the script steps `tolerance 64`
/// (kept while even) and `planes auto` present `render -n auto --plane-tolerance 64`'s
/// frame, which differs from 0.5 px's; `planes 4` goes back to `render --planes 4`'s.
#[test]
fn fitted_planes_present_the_headless_frames() {
    let x = Xvfb::start();
    let dir = temp_dir("view-fitted");
    let sizes = [
        "--time",
        "1.5",
        "--size",
        "256x256",
        "--texture-size",
        "128",
        "--water-grid",
        "32",
    ];
    let view = |flags: &[&str], file: &str| {
        let mut args = vec![
            "view",
            "--validate",
            "--frames",
            "12",
            "--paused",
            "--screenshot",
            file,
        ];
        args.extend(sizes);
        args.extend(flags);
        assert_ok(&caustics(&args, Some(&x.display), &dir), file);
        load(&dir.join(file))
    };
    let render = |flags: &[&str], file: &str| {
        let mut args = vec!["render", "-o", file];
        args.extend(sizes);
        args.extend(flags);
        let out = caustics(&args, None, &dir);
        assert_ok(&out, file);
        let stdout = String::from_utf8_lossy(&out.stdout).to_string();
        (load(&dir.join(file)), stdout)
    };
    let differing = |a: &image::RgbaImage, b: &image::RgbaImage| {
        a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count()
    };
    let (auto, stdout) = render(&[], "render-auto.png");
    assert!(stdout.contains("fitted planes"), "render -n auto: {stdout}");
    let (coarse, _) = render(
        &["-n", "auto", "--plane-tolerance", "64"],
        "render-auto-64.png",
    );
    let (even, _) = render(&["--planes", "4"], "render-4.png");
    assert!(
        differing(&auto, &coarse) > 50 && differing(&auto, &even) > 50,
        "the tolerance and the planes must show in the frame"
    );

    let v = view(&[], "view-auto.png");
    assert_eq!(differing(&v, &auto), 0, "view -n auto and render differ");
    let v = view(
        &["--planes", "4", "--script", "tolerance 64; planes auto"],
        "view-to-auto.png",
    );
    assert_eq!(
        differing(&v, &coarse),
        0,
        "after `planes auto` at 64 px the viewer differs from render"
    );
    let v = view(&["--script", "planes auto; planes 4"], "view-to-even.png");
    assert_eq!(
        differing(&v, &even),
        0,
        "after `planes 4` the viewer differs from render --planes 4"
    );
    // A bad step is refused before the window opens, naming the step.
    let out = caustics(
        &["view", "--script", "planes fitted"],
        Some(&x.display),
        &dir,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("planes auto") && !stderr.contains("panicked"),
        "{stderr}"
    );
}

/// Resizes recreate the swapchain and the renderer: validated, no errors, no leaks,
/// and the last frame has the last size. Under Xvfb there is no window manager, so
/// `minimize` and `restore` are requests nobody acts on: they run, but the zero-size
/// path (no rendering while minimised) is not exercised here.
#[test]
fn scripted_resizes_are_clean() {
    let x = Xvfb::start();
    let dir = temp_dir("view-resize");
    let mut args = vec![
        "view",
        "--validate",
        "--frames",
        "16",
        "--size",
        "256x256",
        "--script",
        "resize 200x150; minimize; restore; resize 320x240",
        "--screenshot",
        "last.png",
    ];
    args.extend(SMALL);
    assert_ok(&caustics(&args, Some(&x.display), &dir), "view --script");
    assert_eq!(load(&dir.join("last.png")).dimensions(), (320, 240));
}

#[test]
fn no_display_is_a_clear_error_and_the_bare_command_renders_headless() {
    let dir = temp_dir("view-no-display");
    let out = caustics(&["view"], None, &dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "should fail: {stderr}");
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    let lines: Vec<_> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected, got:\n{stderr}");
    assert!(lines[0].starts_with("error: no display"), "{stderr}");

    let out = caustics(&[], None, &dir);
    assert_ok(&out, "caustics without a subcommand");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.starts_with("no display: rendering frame.png headless instead"),
        "{stdout}"
    );
    assert_eq!(load(&dir.join("frame.png")).dimensions(), (512, 512));
}

/// `--view caustic:teapot` shows the teapot's caustic map instead of the frame: the
/// screenshot differs from the normal frame and is not blank (several distinct values);
/// `--view shaded:teapot` its shaded map, which differs from the caustic map's view.
#[test]
fn debug_view_shows_the_caustic_and_shaded_maps() {
    let x = Xvfb::start();
    let dir = temp_dir("view-debug");
    let run = |view: &str, file: &str| {
        let mut args = vec![
            "view",
            "--validate",
            "--frames",
            "3",
            "--paused",
            "--time",
            "1.5",
            "--size",
            "192x160",
            "--view",
            view,
            "--screenshot",
            file,
        ];
        args.extend(SMALL);
        assert_ok(&caustics(&args, Some(&x.display), &dir), view);
        load(&dir.join(file))
    };
    // `view` shows a map that differs from `other` at more than `least` pixels, and is
    // not (nearly) blank: more than 16 distinct red values.
    let shows = |view: &str, other: &image::RgbaImage, least: usize| {
        let file = format!("{}.png", view.replace(':', "-"));
        let shown = run(view, &file);
        let differing = shown
            .pixels()
            .zip(other.pixels())
            .filter(|(a, b)| a != b)
            .count();
        assert!(
            differing > least,
            "the {view} view looks like the one before: {differing} pixels differ"
        );
        let mut values: Vec<u8> = shown.pixels().map(|p| p[0]).collect();
        values.sort_unstable();
        values.dedup();
        assert!(
            values.len() > 16,
            "the {view} view is (nearly) blank: {} distinct values",
            values.len()
        );
        shown
    };
    let frame = run("frame", "frame.png");
    let caustic = shows("caustic:teapot", &frame, 192 * 160 / 4);
    // The shaded map's view evaluates eq. 4 per texel (`shaded_texel`, which the
    // composite writes the shaded maps with): the caustic map's light in the diffuse
    // map's colours, so not the caustic view's greys.
    shows("shaded:teapot", &caustic, 192 * 160 / 8);

    let bad = caustics(
        &["view", "--view", "caustic:kettle"],
        Some(&x.display),
        &dir,
    );
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success() && stderr.contains("kettle"),
        "{stderr}"
    );
}

/// `view --renderdoc-capture 1` writes a RenderDoc capture of the second presented frame,
/// whose labels hold the debug view's draw (`tools/inspect_capture.py`, as in
/// tests/renderdoc.rs; needs RenderDoc and its Python module, which `tools/setup.sh`
/// installs).
#[test]
fn renderdoc_captures_a_presented_frame() {
    let x = Xvfb::start();
    let dir = temp_dir("view-renderdoc");
    let template = dir.join("cap");
    let template = template.to_str().expect("UTF-8 path");
    let out = caustics(
        &[
            "view",
            "--frames",
            "3",
            "--paused",
            "--size",
            "96x96",
            "--texture-size",
            "64",
            "--water-grid",
            "16",
            "--planes",
            "3",
            "--view",
            "caustic:teapot",
            "--renderdoc-capture",
            "1",
            "--renderdoc-template",
            template,
        ],
        Some(&x.display),
        &dir,
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "view with a capture failed:\n{stdout}\n{stderr}"
    );
    let capture = stdout
        .lines()
        .find_map(|l| l.strip_prefix("RenderDoc capture: "))
        .unwrap_or_else(|| panic!("no \"RenderDoc capture: PATH\" line in:\n{stdout}\n{stderr}"));
    let capture = Path::new(capture.trim());
    assert!(
        capture.is_file() && capture.starts_with(&dir),
        "{}",
        capture.display()
    );

    let summary = common::inspect_capture(capture);
    let json = summary.to_string();
    let labels = summary["labels"].as_array().expect("a labels array");
    // One frame: one frame label, with the debug view's fullscreen draw inside it.
    let count = |name: &str| labels.iter().filter(|l| l["name"] == name).count();
    assert_eq!(count("frame"), 1, "{json}");
    let debug = labels
        .iter()
        .find(|l| l["name"] == "debug view: teapot caustic map")
        .unwrap_or_else(|| panic!("no debug view label in the capture:\n{json}"));
    assert_eq!(debug["draws"], 1, "{json}");
}

/// Without RenderDoc loaded, asking for a template alone is refused clearly.
#[test]
fn renderdoc_template_needs_renderdoc() {
    let x = Xvfb::start();
    let dir = temp_dir("view-renderdoc-template");
    let out = caustics(
        &["view", "--renderdoc-template", "x"],
        Some(&x.display),
        &dir,
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("--renderdoc-template needs"), "{stderr}");
}

/// `--no-caustics`, `--no-refraction`, `--wireframe` and `--no-shadows` (the `C`, `R`,
/// `W` and `S` keys at start) each change the picture, validated; the defaults are the headless frame (see
/// `presented_frame_matches_headless_render`).
#[test]
fn toggles_change_the_frame() {
    let x = Xvfb::start();
    let dir = temp_dir("view-toggles");
    let run = |flag: Option<&str>, file: &str| {
        let mut args = vec![
            "view",
            "--validate",
            "--frames",
            "3",
            "--paused",
            "--time",
            "1.5",
            "--size",
            "192x160",
            "--screenshot",
            file,
        ];
        args.extend(flag);
        args.extend(SMALL);
        assert_ok(&caustics(&args, Some(&x.display), &dir), file);
        load(&dir.join(file))
    };
    let plain = run(None, "plain.png");
    for flag in [
        "--no-caustics",
        "--no-refraction",
        "--wireframe",
        "--no-shadows",
        "--no-reflection",
    ] {
        let changed = run(Some(flag), &format!("{}.png", &flag[2..]));
        let differing = plain
            .pixels()
            .zip(changed.pixels())
            .filter(|(a, b)| a != b)
            .count();
        assert!(differing > 500, "{flag} changed only {differing} pixels");
    }
    // Without shadows the viewer draws `render --no-shadows`'s frame, pixel for pixel.
    let mut render = vec![
        "render",
        "--no-shadows",
        "-t",
        "1.5",
        "--size",
        "192x160",
        "-o",
        "render-no-shadows.png",
    ];
    render.extend(SMALL);
    assert_ok(&caustics(&render, None, &dir), "render --no-shadows");
    let (v, r) = (
        load(&dir.join("no-shadows.png")),
        load(&dir.join("render-no-shadows.png")),
    );
    let differing = v.pixels().zip(r.pixels()).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "view and render differ without shadows");
}

/// Resizing away and back does not grow GPU memory: with `--report-memory` the viewer
/// prints the live gpu-allocator allocations before each script step and at the end;
/// at 256x256 their number and total bytes are the same before and after the round trip
/// 256x256 -> 200x150 -> 320x240 -> 256x256 (the renderer is rebuilt three times).
#[test]
fn resizing_back_does_not_grow_memory() {
    let x = Xvfb::start();
    let dir = temp_dir("view-memory");
    let mut args = vec![
        "view",
        "--validate",
        "--report-memory",
        // A step every 3 frames: the last one (at frame 9) is rendered for 3 more.
        "--frames",
        "12",
        "--paused",
        "--size",
        "256x256",
        "--script",
        "resize 200x150; resize 320x240; resize 256x256",
    ];
    args.extend(SMALL);
    let out = caustics(&args, Some(&x.display), &dir);
    assert_ok(&out, "view --report-memory");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let reports: Vec<(String, u64, u64)> = stdout
        .lines()
        .filter_map(|l| l.strip_prefix("memory: "))
        .map(|l| {
            let words: Vec<&str> = l.split_whitespace().collect();
            assert_eq!(words.len(), 3, "\"{l}\"");
            let number = |w: &str| w.parse::<u64>().unwrap_or_else(|e| panic!("\"{l}\": {e}"));
            (words[0].to_string(), number(words[1]), number(words[2]))
        })
        .collect();
    let sizes: Vec<&str> = reports.iter().map(|r| r.0.as_str()).collect();
    // One line before each of the three steps (each shows the previous step's size),
    // one at the end.
    assert_eq!(
        sizes,
        ["256x256", "200x150", "320x240", "256x256"],
        "{stdout}"
    );
    let (first, last) = (&reports[0], &reports[3]);
    assert!(first.1 > 0 && first.2 > 0, "{stdout}");
    assert_eq!(
        (first.1, first.2),
        (last.1, last.2),
        "allocations at 256x256 before and after resizing differ:\n{stdout}"
    );
    // The sizes differ, so the renderer really was rebuilt: its memory follows the size.
    assert_ne!(reports[1].2, reports[2].2, "{stdout}");
}

/// The in-window UI (egui, drawn over the swapchain image after the blit) is on by
/// default and runs validated through a resize (its framebuffers follow the swapchain);
/// `--no-ui` hides it. `--screenshot` is of the frame image, before the UI, so it is the
/// same either way; `--screenshot-window` reads back the presented swapchain image: with
/// `--no-ui` it is the frame, texel for texel (same size, so the blit is a copy), with
/// the UI a good part of it differs.
#[test]
fn ui_is_drawn_over_the_window_and_not_into_the_frame() {
    let x = Xvfb::start();
    let dir = temp_dir("view-ui");
    let run = |flag: Option<&str>, name: &str| {
        let (frame, window) = (format!("{name}-frame.png"), format!("{name}-window.png"));
        let mut args = vec![
            "view",
            "--validate",
            "--frames",
            "5",
            "--paused",
            "--time",
            "1.5",
            "--size",
            "320x240",
            "--script",
            "resize 256x200",
            "--screenshot",
            &frame,
            "--screenshot-window",
            &window,
        ];
        args.extend(flag);
        args.extend(SMALL);
        assert_ok(&caustics(&args, Some(&x.display), &dir), name);
        (load(&dir.join(&frame)), load(&dir.join(&window)))
    };
    let (ui_frame, ui_window) = run(None, "ui");
    let (frame, window) = run(Some("--no-ui"), "no-ui");
    assert_eq!(ui_frame.dimensions(), (256, 200));
    assert_eq!(ui_window.dimensions(), (256, 200));
    assert!(ui_frame == frame, "the UI reached the frame image");
    let differing = |a: &image::RgbaImage, b: &image::RgbaImage| {
        a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count()
    };
    assert_eq!(
        differing(&window, &frame),
        0,
        "without the UI the window is the frame"
    );
    let covered = differing(&ui_window, &frame);
    assert!(
        covered > 256 * 200 / 10,
        "the UI changed only {covered} pixels of the window"
    );
}

/// `--ripple X,Z` (a click on the water there) drops a ripple that the GPU's height
/// field spreads over the frames, validated: the frame differs from the one without it
/// in the pool by a clear margin. The height fields are made once with the renderer, so
/// the live allocations are the same at the script step (frame 3) and at the end.
#[test]
fn a_ripple_changes_the_water_and_allocates_nothing_per_frame() {
    let x = Xvfb::start();
    let dir = temp_dir("view-ripple");
    let run = |ripple: Option<&str>, file: &str| {
        let mut args = vec![
            "view",
            "--validate",
            "--frames",
            "12",
            "--paused",
            "--size",
            "192x160",
            "--report-memory",
            "--script",
            "resize 192x160",
            "--screenshot",
            file,
        ];
        if let Some(r) = ripple {
            args.extend(["--ripple", r]);
        }
        args.extend(SMALL);
        let out = caustics(&args, Some(&x.display), &dir);
        assert_ok(&out, file);
        let stdout = String::from_utf8_lossy(&out.stdout).to_string();
        let reports: Vec<&str> = stdout
            .lines()
            .filter_map(|l| l.strip_prefix("memory: "))
            .collect();
        assert_eq!(reports.len(), 2, "{stdout}");
        assert_eq!(reports[0], reports[1], "memory grew:\n{stdout}");
        load(&dir.join(file))
    };
    let plain = run(None, "plain.png");
    let rippled = run(Some("0.3,-0.2"), "ripple.png");
    // The pool fills the middle of the frame.
    let (w, h) = plain.dimensions();
    let differing = (h / 5..h * 4 / 5)
        .flat_map(|y| (w / 5..w * 4 / 5).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (a, b) = (plain.get_pixel(x, y), rippled.get_pixel(x, y));
            (0..3).any(|c| a[c].abs_diff(b[c]) > 8)
        })
        .count();
    assert!(
        differing > 800,
        "the ripple changed only {differing} pool pixels"
    );
}
