//! `caustics view`: the renderer in a window. Each frame the [`Renderer`] renders the
//! scene at time `t` and its frame image is blitted into an acquired swapchain image,
//! which is then presented; two frames are in flight, as in `bench`.
//!
//! The window comes from winit (X11), the surface from ash-window; everything Vulkan
//! stays in [`crate::vk`] ([`crate::vk::Swapchain`]). A resize recreates the swapchain
//! and the renderer at the new size; a minimised (zero-size) window renders nothing.
//! Mouse and keys change the camera, the sun and the plane count ([`orbit`] holds the
//! math); `--frames`, `--screenshot` and `--script` make runs reproducible for tests.
//!
//! Over the blitted frame an egui UI ([`ui`]) shows frame and pass times and sliders
//! for the renderer's settings and the scene's water and sun; [`crate::vk::UiPass`]
//! draws it on the swapchain image, so screenshots of the frame never hold it
//! (`--screenshot-window` saves the swapchain image, UI included).

pub mod orbit;
pub mod ui;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use glam::Vec3;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow};

/// The window system's event loop, opened by [`open_display`].
pub use winit::event_loop::EventLoop as WinitEventLoop;
pub type EventLoop = WinitEventLoop<()>;
use winit::keyboard::{Key, KeyCode, NamedKey, PhysicalKey};
use winit::window::{Window, WindowId};

use crate::capture::FrameCapture;
use crate::output;
use crate::passes::debug_view::{DebugMap, DebugView};
use crate::passes::{FRAMES_IN_FLIGHT, MAX_PLANES, Renderer, Settings, Toggles, camera};
use crate::scene::Scene;
use crate::shader_compiler::{self, ShaderSet};
use crate::vk::{Context, ContextDesc, PresentPacing, Swapchain, SwapchainState, UiPass};

use orbit::{Orbit, Sun};

/// Scene time per frame in runs with `--frames`: fixed, so that they are reproducible.
pub const FIXED_STEP: f32 = 1.0 / 60.0;
/// A script step runs every this many presented frames...
const SCRIPT_FRAMES: u32 = 3;
/// Pixels the cursor may move between press and release of a click (more is a drag).
const CLICK_SLOP: f64 = 4.0;

/// ...or, while nothing is presented (minimised), after this long.
const SCRIPT_IDLE: Duration = Duration::from_millis(250);
/// How often the viewer looks for changed shader sources.
const SHADER_POLL: Duration = Duration::from_secs(1);
/// The eye stays at least this far above the highest wave.
const EYE_CLEARANCE: f32 = 0.05;

pub const KEY_HELP: &str = "drag: orbit, wheel: zoom, right-drag: sun, +/-: planes, M: method, \
                            space: pause, F1: UI, C: caustics, R: refraction, W: wireframe, V: view, Tab: object, click: ripple, Backspace: flatten ripples, P/F12: screenshot, F9: RenderDoc capture, Esc: quit";

/// One step of a `--script`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScriptStep {
    /// Ask for this inner size, in physical pixels.
    Resize([u32; 2]),
    Minimize,
    Restore,
    /// Switch the caustic method, as the M key does.
    Method,
    /// Set the reference planes (1 to [`MAX_PLANES`]) and rebuild the renderer, as `+`
    /// and `-` do.
    Planes(u32),
    /// Drop a ripple at world `(x, z)`, as a click on the water there does.
    Ripple([f32; 2]),
    /// Run the hot reload now: compile every shader from the source tree's `glsl/` and
    /// rebuild the renderer from the new SPIR-V, as a changed file would.
    Reload,
    /// Run the next step this many presented frames after the step before the wait
    /// (instead of 3 after it; waits in a row add up); at the end of a script, hold the
    /// end of a `--frames` run until this many frames after the last step.
    Wait(u32),
}

/// What `--script` takes, for its help and its errors.
pub const SCRIPT_HELP: &str = "resize WxH, minimize, restore, method, planes N, ripple X,Z, \
                               reload, wait FRAMES";

/// Parses `"resize 200x150; minimize; restore; method; planes 16; ripple 0.3,-0.2;
/// reload; wait 30"` (see [`ScriptStep`]).
pub fn parse_script(text: &str) -> Result<Vec<ScriptStep>, String> {
    text.split(';')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|step| {
            let mut words = step.split_whitespace();
            match (words.next(), words.next(), words.next()) {
                (Some("minimize"), None, _) => Ok(ScriptStep::Minimize),
                (Some("restore"), None, _) => Ok(ScriptStep::Restore),
                (Some("method"), None, _) => Ok(ScriptStep::Method),
                (Some("reload"), None, _) => Ok(ScriptStep::Reload),
                (Some("resize"), Some(size), None) => size
                    .split_once('x')
                    .and_then(|(w, h)| Some([w.parse().ok()?, h.parse().ok()?]))
                    .filter(|s: &[u32; 2]| s.iter().all(|v| (1..=8192).contains(v)))
                    .map(ScriptStep::Resize)
                    .ok_or_else(|| format!("\"{step}\": expected resize WIDTHxHEIGHT")),
                (Some("planes"), Some(n), None) => n
                    .parse()
                    .ok()
                    .filter(|n| (1..=MAX_PLANES).contains(n))
                    .map(ScriptStep::Planes)
                    .ok_or_else(|| {
                        format!("\"{step}\": expected planes N, N from 1 to {MAX_PLANES}")
                    }),
                (Some("ripple"), Some(at), None) => at
                    .split_once(',')
                    .and_then(|(x, z)| {
                        let number = |s: &str| s.parse::<f32>().ok().filter(|v| v.is_finite());
                        Some([number(x)?, number(z)?])
                    })
                    .map(ScriptStep::Ripple)
                    .ok_or_else(|| format!("\"{step}\": expected ripple X,Z (world metres)")),
                (Some("wait"), Some(n), None) => n
                    .parse()
                    .ok()
                    .filter(|n| (1..=1_000_000).contains(n))
                    .map(ScriptStep::Wait)
                    .ok_or_else(|| format!("\"{step}\": expected wait FRAMES (1 or more)")),
                _ => Err(format!("unknown script step \"{step}\" ({SCRIPT_HELP})")),
            }
        })
        .collect()
}

/// What `view` runs with.
pub struct ViewOptions {
    pub scene: Scene,
    /// Planes, texture size and water grid; `size` is the window's initial inner size.
    pub settings: Settings,
    pub device: Option<String>,
    pub validate: bool,
    pub pacing: PresentPacing,
    /// Present this many frames (and finish the script), then exit; time then advances
    /// by [`FIXED_STEP`] per frame instead of by the clock.
    pub frames: Option<u32>,
    /// Save the last frame here before exiting.
    pub screenshot: Option<PathBuf>,
    /// Scene time of the first frame.
    pub time: f32,
    pub paused: bool,
    pub script: Vec<ScriptStep>,
    /// Start with this object texture shown instead of the frame.
    pub debug_view: Option<DebugView>,
    /// RenderDoc, loaded before the window's Vulkan instance (`--renderdoc`).
    pub capture: Option<FrameCapture>,
    /// Capture the frame presented as number FRAME (0 is the first).
    pub capture_frame: Option<u32>,
    /// Caustics, refraction and wireframe at start (`C`, `R`, `W` change them).
    pub toggles: Toggles,
    /// Print the live GPU allocations before each script step and at the end of a
    /// `--frames` run (`--report-memory`).
    pub report_memory: bool,
    /// Save the last presented swapchain image, UI included, here (`--screenshot-window`).
    pub window_screenshot: Option<PathBuf>,
    /// Show the in-window UI at start (`--no-ui` hides it; F1 toggles it).
    pub ui: bool,
    /// Ripples dropped at world `(x, z)` on the first frame (`--ripple`).
    pub ripples: Vec<[f32; 2]>,
}

/// Connects to the window system, or says clearly that there is none.
pub fn open_display() -> anyhow::Result<EventLoop> {
    let set = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
    if !set("DISPLAY") && !set("WAYLAND_DISPLAY") {
        anyhow::bail!(
            "no display: neither DISPLAY nor WAYLAND_DISPLAY is set (`caustics render` renders headless)"
        );
    }
    WinitEventLoop::new().map_err(|e| {
        anyhow::anyhow!(
            "no display: cannot connect to the X server ({e}); `caustics render` renders headless"
        )
    })
}

/// Opens the window and runs until it is closed, Escape, or `--frames` is reached.
pub fn run(event_loop: EventLoop, opts: ViewOptions) -> anyhow::Result<()> {
    let mut app = App {
        opts,
        state: None,
        error: None,
        validation: (0, 0),
    };
    event_loop
        .run_app(&mut app)
        .context("the window's event loop failed")?;
    if let Some(e) = app.error {
        return Err(e);
    }
    let (errors, warnings) = app.validation;
    if app.opts.validate {
        // For soaks and scripts: the count, not only the messages on stderr.
        println!("validation: {errors} error(s), {warnings} warning(s)");
    }
    if app.opts.validate && errors > 0 {
        anyhow::bail!("the validation layers reported {errors} error(s)");
    }
    Ok(())
}

struct App {
    opts: ViewOptions,
    state: Option<State>,
    error: Option<anyhow::Error>,
    /// Validation errors and warnings seen while the window was open.
    validation: (usize, usize),
}

/// Everything that lives while the window is open. `ctx` holds the window's surface,
/// so it is dropped (in [`State::destroy`]) before `window`.
struct State {
    window: Arc<Window>,
    ctx: Context,
    swapchain: Option<Swapchain>,
    renderer: Option<Renderer>,
    /// Camera and sun as the user moved them; `None` until moved, so that an untouched
    /// view renders exactly the scene file's camera and light.
    orbit: Orbit,
    sun: Sun,
    moved_camera: bool,
    moved_sun: bool,
    planes: u32,
    time: f32,
    paused: bool,
    last_tick: Instant,
    presented: u32,
    needs_recreate: bool,
    minimized: bool,
    left_down: bool,
    right_down: bool,
    cursor: Option<(f64, f64)>,
    /// Where the left button went down, while it is down and has not dragged.
    click_at: Option<(f64, f64)>,
    /// Ripples to drop at world `(x, z)` on the next frame.
    ripples: Vec<[f32; 2]>,
    /// Backspace: flatten the ripples on the next frame.
    reset_ripples: bool,
    fps_since: Instant,
    fps_frames: u32,
    fps: f64,
    gpu_ms: Option<f64>,
    script_next: usize,
    script_at_frame: u32,
    /// Presented frames from one script step to the next: 3, or what `wait` asked for.
    script_gap: u32,
    script_at: Instant,
    screenshot_requested: bool,
    /// The object texture shown instead of the frame (`V`), or `None`.
    debug_view: Option<DebugView>,
    /// The object `V` and `Tab` pick textures of.
    debug_object: u32,
    /// F9: capture the next frame with RenderDoc.
    capture_requested: bool,
    toggles: Toggles,
    /// The shaders the renderer is built from: the build's until a hot reload.
    shaders: ShaderSet,
    /// Hot reload: `glsl/` of the source tree, its files as last seen, when last looked.
    shader_dir: Option<PathBuf>,
    shader_files: Vec<(PathBuf, Option<std::time::SystemTime>)>,
    shader_checked: Instant,
    /// The compiler's error from the last reload that failed, until one succeeds.
    shader_error: Option<String>,
    /// The egui UI, its Vulkan pass (made with the first swapchain) and its controls.
    ui: ui::Ui,
    ui_pass: Option<UiPass>,
    controls: ui::Controls,
    /// The scene file's wave amplitudes, which the wave height slider scales.
    base_amplitudes: Vec<f32>,
    /// `--screenshot-window` has been written.
    window_saved: bool,
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.state.is_some() {
            return;
        }
        match State::new(event_loop, &self.opts) {
            Ok(s) => self.state = Some(s),
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        // egui first: a click on the UI is not an orbit, a key typed into it no command.
        let for_ui = state.ui.on_event(&state.window, &event);
        let result = match event {
            WindowEvent::CloseRequested => {
                event_loop.exit();
                Ok(())
            }
            WindowEvent::Resized(size) => {
                state.minimized = size.width == 0 || size.height == 0;
                let current = state.swapchain.as_ref().map(|s| s.extent);
                if current.is_none_or(|e| [e.width, e.height] != [size.width, size.height]) {
                    state.needs_recreate = true;
                }
                Ok(())
            }
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed
                    && !event.repeat
                    && !(for_ui && state.ui.wants_keyboard()) =>
            {
                state.key(
                    event_loop,
                    &mut self.opts,
                    &event.logical_key,
                    event.physical_key,
                )
            }
            WindowEvent::MouseInput {
                state: s, button, ..
            } => {
                let down = s == ElementState::Pressed && !state.ui.wants_pointer();
                match button {
                    MouseButton::Left => {
                        state.left_down = down;
                        if down {
                            state.click_at = state.cursor;
                        } else if let Some(at) = state.click_at.take() {
                            state.clicked(&self.opts.scene, at);
                        }
                    }
                    MouseButton::Right => state.right_down = down,
                    _ => {}
                }
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                let (x, y) = (position.x, position.y);
                if let Some((cx, cy)) = state.click_at
                    && (x - cx).hypot(y - cy) > CLICK_SLOP
                {
                    state.click_at = None;
                }
                if let Some((px, py)) = state.cursor {
                    state.dragged(&self.opts.scene, (x - px) as f32, (y - py) as f32);
                }
                state.cursor = Some((x, y));
                Ok(())
            }
            WindowEvent::CursorLeft { .. } => {
                state.cursor = None;
                Ok(())
            }
            WindowEvent::MouseWheel { .. } if state.ui.wants_pointer() => Ok(()),
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => p.y as f32 / 40.0,
                };
                state.zoomed(&self.opts.scene, steps);
                Ok(())
            }
            WindowEvent::RedrawRequested => state.frame(event_loop, &mut self.opts),
            _ => Ok(()),
        };
        if let Err(e) = result {
            self.fail(event_loop, e);
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        if state.minimized {
            // Nothing to draw: wake up now and then for the script only.
            if let Err(e) = state.run_script(&mut self.opts, true) {
                self.fail(event_loop, e);
                return;
            }
            event_loop.set_control_flow(ControlFlow::WaitUntil(Instant::now() + SCRIPT_IDLE));
        } else {
            event_loop.set_control_flow(ControlFlow::Poll);
            state.window.request_redraw();
        }
    }

    fn exiting(&mut self, _: &ActiveEventLoop) {
        if let Some(state) = self.state.take() {
            self.validation = state.destroy();
        }
    }
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: anyhow::Error) {
        if self.error.is_none() {
            self.error = Some(e);
        }
        event_loop.exit();
    }
}

impl State {
    fn new(event_loop: &ActiveEventLoop, opts: &ViewOptions) -> anyhow::Result<Self> {
        let [w, h] = opts.settings.size;
        let attributes = Window::default_attributes()
            .with_title("caustics")
            .with_inner_size(PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .context("cannot create a window")?,
        );
        let ctx = Context::for_window(
            &ContextDesc {
                validate: opts.validate,
                device: opts.device.clone(),
                slab_test: None,
            },
            &*window,
        )?;
        log::info!(
            "device: {} ({}), slab test: {:?}",
            ctx.info.name,
            ctx.info.driver_version,
            ctx.info.slab_test
        );
        let d = &opts.scene.desc;
        let now = Instant::now();
        let shader_dir = shader_compiler::source_dir();
        match &shader_dir {
            Some(dir) => log::info!("shader hot reload: watching {}", dir.display()),
            None => log::info!("shader hot reload off: the source tree's glsl/ is gone"),
        }
        let controls = ui::Controls {
            planes: opts.settings.planes,
            water_grid: opts.settings.water_grid,
            azimuth_deg: 0.0,
            elevation_deg: 0.0,
            eta: d.water.eta,
            absorption: d.water.absorption,
            wave_height: 1.0,
        };
        let ui = ui::Ui::new(&window, &controls, opts.ui);
        Ok(Self {
            ui,
            ui_pass: None,
            window_saved: false,
            controls,
            base_amplitudes: opts
                .scene
                .surface
                .waves
                .iter()
                .map(|w| w.amplitude)
                .collect(),
            window,
            ctx,
            swapchain: None,
            renderer: None,
            orbit: Orbit::new(Vec3::from(d.camera.eye), Vec3::from(d.camera.target)),
            sun: Sun::from_direction(Vec3::from(d.light.direction)),
            moved_camera: false,
            moved_sun: false,
            planes: opts.settings.planes,
            time: opts.time,
            paused: opts.paused,
            last_tick: now,
            presented: 0,
            needs_recreate: true,
            minimized: false,
            left_down: false,
            right_down: false,
            cursor: None,
            click_at: None,
            ripples: opts.ripples.clone(),
            reset_ripples: false,
            fps_since: now,
            fps_frames: 0,
            fps: 0.0,
            gpu_ms: None,
            script_next: 0,
            script_at_frame: 0,
            script_gap: SCRIPT_FRAMES,
            script_at: now,
            screenshot_requested: false,
            debug_view: opts.debug_view,
            debug_object: opts.debug_view.map_or(0, |d| d.object),
            capture_requested: false,
            toggles: opts.toggles,
            shaders: ShaderSet::built_in(),
            shader_files: shader_dir
                .as_deref()
                .map(shader_compiler::snapshot)
                .unwrap_or_default(),
            shader_dir,
            shader_checked: now,
            shader_error: None,
        })
    }

    /// Waits for the device, then destroys the renderer, the swapchain, the context
    /// (and with it the surface) and the window, in that order. Returns the number of
    /// validation errors and warnings seen.
    fn destroy(mut self) -> (usize, usize) {
        let _ = self.ctx.wait_idle();
        if let Some(r) = self.renderer.take() {
            r.destroy(&self.ctx);
        }
        if let Some(p) = self.ui_pass.take() {
            p.destroy(&self.ctx);
        }
        if let Some(s) = self.swapchain.take() {
            self.ctx.destroy_swapchain(s);
        }
        let v = self.ctx.validation();
        let seen = (v.errors(), v.warnings());
        drop(self.ctx);
        drop(self.window);
        seen
    }

    fn key(
        &mut self,
        event_loop: &ActiveEventLoop,
        opts: &mut ViewOptions,
        key: &Key,
        code: PhysicalKey,
    ) -> anyhow::Result<()> {
        let character = match key {
            Key::Character(c) => c.as_str(),
            _ => "",
        };
        match (key, code) {
            (Key::Named(NamedKey::Escape), _) => event_loop.exit(),
            (Key::Named(NamedKey::Space), _) => self.paused = !self.paused,
            (Key::Named(NamedKey::F12), _) => self.screenshot_requested = true,
            (Key::Named(NamedKey::F1), _) => self.ui.visible = !self.ui.visible,
            (Key::Named(NamedKey::Tab), _) => self.next_debug_object(opts),
            (Key::Named(NamedKey::Backspace), _) => {
                self.ripples.clear();
                self.reset_ripples = true;
            }
            (Key::Named(NamedKey::F9), _) => {
                if opts.capture.is_some() {
                    self.capture_requested = true;
                } else {
                    println!(
                        "F9: RenderDoc is not loaded; start the viewer with --renderdoc to capture frames"
                    );
                }
            }
            (_, PhysicalKey::Code(KeyCode::NumpadAdd)) => self.set_planes(opts, true)?,
            (_, PhysicalKey::Code(KeyCode::NumpadSubtract)) => self.set_planes(opts, false)?,
            _ if character.eq_ignore_ascii_case("p") => self.screenshot_requested = true,
            _ if character.eq_ignore_ascii_case("m") => self.switch_method(opts)?,
            _ if character.eq_ignore_ascii_case("v") => self.next_debug_map(opts),
            _ if character.eq_ignore_ascii_case("c") => {
                self.toggles.caustics = !self.toggles.caustics;
                self.update_title(true);
            }
            _ if character.eq_ignore_ascii_case("r") => {
                self.toggles.refraction = !self.toggles.refraction;
                self.update_title(true);
            }
            _ if character.eq_ignore_ascii_case("w") => {
                self.toggles.wireframe = !self.toggles.wireframe;
                self.warn_no_wireframe();
                self.update_title(true);
            }
            // "=" is "+" without shift on most layouts.
            _ if character == "+" || character == "=" => self.set_planes(opts, true)?,
            _ if character == "-" => self.set_planes(opts, false)?,
            _ => {}
        }
        Ok(())
    }

    /// Says once per request that the device cannot draw the wireframe.
    fn warn_no_wireframe(&self) {
        let supported = self
            .renderer
            .as_ref()
            .is_none_or(|r| r.camera.has_wireframe());
        if self.toggles.wireframe && !supported {
            println!(
                "W: no wireframe: the device does not support fillModeNonSolid (line polygon mode)"
            );
        }
    }

    /// Frame, then each map of the current object in turn, then the frame again.
    fn next_debug_map(&mut self, opts: &ViewOptions) {
        if opts.scene.objects.is_empty() {
            return;
        }
        let all = DebugMap::ALL;
        let map = match self.debug_view {
            None => Some(all[0]),
            Some(d) => all.get(d.map.index() as usize + 1).copied(),
        };
        self.debug_view = map.map(|map| DebugView {
            object: self.debug_object,
            map,
        });
        self.update_title(true);
    }

    /// The next object whose textures `V` shows.
    fn next_debug_object(&mut self, opts: &ViewOptions) {
        let n = opts.scene.objects.len() as u32;
        if n == 0 {
            return;
        }
        self.debug_object = (self.debug_object + 1) % n;
        if let Some(d) = self.debug_view.as_mut() {
            d.object = self.debug_object;
        }
        self.update_title(true);
    }

    /// Doubles or halves the planes and rebuilds the renderer with them.
    fn set_planes(&mut self, opts: &ViewOptions, more: bool) -> anyhow::Result<()> {
        let planes = orbit::planes_after(self.planes, more, MAX_PLANES);
        if planes != self.planes {
            self.planes = planes;
            self.rebuild_renderer(opts)?;
        }
        Ok(())
    }

    /// Switches between the planes method and image-space caustic mapping, rebuilding
    /// the renderer.
    fn switch_method(&mut self, opts: &mut ViewOptions) -> anyhow::Result<()> {
        opts.settings.method = opts.settings.method.other();
        self.rebuild_renderer(opts)
    }

    /// Builds the renderer again at its size, with the current planes and water grid.
    fn rebuild_renderer(&mut self, opts: &ViewOptions) -> anyhow::Result<()> {
        if let Some(r) = self.renderer.take() {
            let size = r.settings.size;
            r.destroy(&self.ctx);
            self.renderer = Some(self.build_renderer(opts, size)?);
        }
        self.update_title(true);
        Ok(())
    }

    /// Runs one UI frame and applies what its sliders changed: the sun, the water's IOR,
    /// absorption and wave height (for this frame), planes and water grid (rebuilding
    /// the renderer). Uploads egui's new textures and returns the meshes to draw and
    /// egui's scale, and the textures to free once the frame is done.
    fn run_ui(
        &mut self,
        opts: &mut ViewOptions,
    ) -> anyhow::Result<(Vec<egui::ClippedPrimitive>, f32, Vec<egui::TextureId>)> {
        // Keys and drags change these too.
        self.controls.planes = self.planes;
        self.controls.azimuth_deg = self.sun.azimuth.to_degrees().rem_euclid(360.0);
        self.controls.elevation_deg = self.sun.elevation.to_degrees();
        self.ui.sync(&self.controls);
        let before = self.controls;
        let status = format!(
            "{} caustics, {} planes, water grid {}, t = {:.2} s{}",
            opts.settings.method,
            self.planes,
            opts.settings.water_grid,
            self.time,
            if self.paused { ", paused" } else { "" }
        );
        let readout = ui::Readout {
            fps: self.fps,
            frame_ms: self.gpu_ms,
            status: &status,
            help: KEY_HELP,
        };
        let (requests, mut output) = self.ui.run(&self.window, &readout, &mut self.controls);
        // Every delta is handled (egui asserts it): uploaded now, freed after the frame.
        let uploaded = match self.ui_pass.as_mut() {
            Some(pass) => pass.set_textures(&self.ctx, &output.textures_delta),
            None => Ok(()),
        };
        output.textures_delta.set.clear();
        let free: Vec<egui::TextureId> = output.textures_delta.free.drain().collect();
        uploaded?;
        let pixels_per_point = output.pixels_per_point;
        let primitives = self
            .ui
            .ctx
            .tessellate(std::mem::take(&mut output.shapes), pixels_per_point);
        let c = self.controls;
        if requests.sun {
            self.sun = Sun {
                azimuth: c.azimuth_deg.to_radians(),
                elevation: c.elevation_deg.to_radians(),
            };
            self.moved_sun = true;
        }
        let water = &mut opts.scene.desc.water;
        if requests.water {
            water.eta = c.eta.max(1.01);
            water.absorption = c.absorption.max(0.0);
        }
        if requests.water && c.wave_height != before.wave_height {
            let scale = c.wave_height.max(0.0);
            for (w, a) in water.waves.iter_mut().zip(&self.base_amplitudes) {
                w.amplitude = a * scale;
            }
            for (w, a) in opts
                .scene
                .surface
                .waves
                .iter_mut()
                .zip(&self.base_amplitudes)
            {
                w.amplitude = a * scale;
            }
        }
        if requests.rebuild {
            self.planes = c.planes;
            opts.settings.water_grid = c.water_grid;
            self.rebuild_renderer(opts)?;
        }
        Ok((primitives, pixels_per_point, free))
    }

    fn build_renderer(&self, opts: &ViewOptions, size: [u32; 2]) -> anyhow::Result<Renderer> {
        let settings = Settings {
            planes: self.planes,
            size,
            ..opts.settings
        };
        Renderer::with_shaders(&self.ctx, &opts.scene, settings, &self.shaders)
    }

    /// Once a second: when a file in `glsl/` changed, compiles every shader again and
    /// rebuilds the renderer (and so its pipelines) from them. A failed compile keeps
    /// the old shaders and reports the compiler's error on stderr and in the title.
    fn check_shaders(&mut self, opts: &ViewOptions) -> anyhow::Result<()> {
        let Some(dir) = self.shader_dir.clone() else {
            return Ok(());
        };
        if self.shader_checked.elapsed() < SHADER_POLL {
            return Ok(());
        }
        self.shader_checked = Instant::now();
        let files = shader_compiler::snapshot(&dir);
        if files == self.shader_files {
            return Ok(());
        }
        self.shader_files = files;
        self.reload_shaders(opts, &dir)
    }

    /// The hot reload: compiles every shader in `dir` again and rebuilds the renderer
    /// (and so its pipelines) from them. A failed compile keeps the old shaders and
    /// reports the compiler's error on stderr and in the title.
    fn reload_shaders(&mut self, opts: &ViewOptions, dir: &std::path::Path) -> anyhow::Result<()> {
        let started = Instant::now();
        match ShaderSet::compile(dir) {
            Ok(shaders) => {
                let old = std::mem::replace(&mut self.shaders, shaders);
                if let Some(r) = self.renderer.take() {
                    let size = r.settings.size;
                    r.destroy(&self.ctx);
                    match self.build_renderer(opts, size) {
                        Ok(r) => self.renderer = Some(r),
                        Err(e) => {
                            // Compiled but refused by the driver: back to the old shaders.
                            self.shaders = old;
                            self.renderer = Some(self.build_renderer(opts, size)?);
                            self.shader_failed(format!("{e:#}"));
                            return Ok(());
                        }
                    }
                }
                println!(
                    "shaders reloaded from {} in {:.0} ms",
                    dir.display(),
                    started.elapsed().as_secs_f64() * 1e3
                );
                self.shader_error = None;
            }
            Err(e) => self.shader_failed(e),
        }
        self.update_title(true);
        Ok(())
    }

    fn shader_failed(&mut self, error: String) {
        eprintln!("shader reload failed, keeping the previous shaders:\n{error}");
        self.shader_error = Some(error);
    }

    /// A left click without drag at window pixel `at`: a ripple where it meets the water.
    fn clicked(&mut self, scene: &Scene, at: (f64, f64)) {
        let size = self.window.inner_size();
        let camera = scene.camera(size.width, size.height);
        let frame = glam::Vec2::new(size.width as f32, size.height as f32);
        let pixel = glam::Vec2::new(at.0 as f32, at.1 as f32);
        if let Some(hit) = orbit::water_hit(&camera, pixel, frame, scene.surface.size) {
            self.ripples.push(hit.to_array());
        }
    }

    fn dragged(&mut self, scene: &Scene, dx: f32, dy: f32) {
        if self.left_down {
            let turned = self.orbit.dragged(dx, dy);
            if turned.eye().y > scene.surface.highest() + EYE_CLEARANCE {
                self.orbit = turned;
                self.moved_camera = true;
            }
        }
        if self.right_down {
            self.sun = self.sun.dragged(dx, dy);
            self.moved_sun = true;
        }
    }

    fn zoomed(&mut self, scene: &Scene, steps: f32) {
        let zoomed = self.orbit.zoomed(steps);
        if zoomed.eye().y > scene.surface.highest() + EYE_CLEARANCE {
            self.orbit = zoomed;
            self.moved_camera = true;
        }
    }

    /// Recreates the swapchain at the window's size, and the renderer if its size
    /// changed. Nothing may be in flight, so it waits for the device first.
    fn recreate(&mut self, opts: &ViewOptions) -> anyhow::Result<()> {
        self.ctx.wait_idle()?;
        let size = self.window.inner_size();
        let wanted = [size.width, size.height];
        let extent = self.ctx.surface_extent(wanted)?;
        if extent.width == 0 || extent.height == 0 {
            self.minimized = true;
            return Ok(());
        }
        if let Some(p) = self.ui_pass.as_mut() {
            p.detach(&self.ctx);
        }
        if let Some(s) = self.swapchain.take() {
            self.ctx.destroy_swapchain(s);
        }
        let swapchain = self
            .ctx
            .create_swapchain(wanted, opts.pacing, FRAMES_IN_FLIGHT)?;
        match self.ui_pass.as_mut() {
            Some(p) if p.format() == swapchain.format => p.attach(&self.ctx, &swapchain)?,
            _ => {
                // First swapchain (or, in theory, a new format): a new pass, and a new
                // egui context so that it sends its textures again.
                if let Some(p) = self.ui_pass.take() {
                    p.destroy(&self.ctx);
                    self.ui = ui::Ui::new(&self.window, &self.controls, self.ui.visible);
                }
                self.ui_pass = Some(UiPass::new(&self.ctx, &swapchain, FRAMES_IN_FLIGHT)?);
            }
        }
        let size = [swapchain.extent.width, swapchain.extent.height];
        log::info!(
            "swapchain {}x{}, {:?}, {:?}",
            size[0],
            size[1],
            swapchain.format,
            swapchain.present_mode
        );
        self.swapchain = Some(swapchain);
        if self.renderer.as_ref().map(|r| r.settings.size) != Some(size) {
            if let Some(r) = self.renderer.take() {
                r.destroy(&self.ctx);
            }
            self.renderer = Some(self.build_renderer(opts, size)?);
        }
        self.needs_recreate = false;
        Ok(())
    }

    /// Renders, blits and presents one frame, then applies what follows it: script
    /// steps, screenshots, the title, the end of a `--frames` run.
    fn frame(
        &mut self,
        event_loop: &ActiveEventLoop,
        opts: &mut ViewOptions,
    ) -> anyhow::Result<()> {
        if self.needs_recreate && !self.minimized {
            self.recreate(opts)?;
        }
        if self.minimized || self.needs_recreate {
            return Ok(());
        }
        self.check_shaders(opts)?;
        if self.moved_camera {
            opts.scene.desc.camera.eye = self.orbit.eye().to_array();
        }
        if self.moved_sun {
            opts.scene.desc.light.direction = self.sun.direction().to_array();
        }
        let ui_frame = if self.ui.visible && self.ui_pass.is_some() {
            Some(self.run_ui(opts)?)
        } else {
            None
        };
        // Whether the script will be done once this frame is presented.
        let script_done = self.script_done(opts, self.presented + 1);
        let (Some(renderer), Some(swapchain)) = (self.renderer.as_mut(), self.swapchain.as_ref())
        else {
            return Ok(());
        };
        renderer.debug_view = self.debug_view;
        renderer.toggles = self.toggles;
        if std::mem::take(&mut self.reset_ripples) {
            renderer.ripples.reset();
        }
        for [x, z] in self.ripples.drain(..) {
            renderer.ripples.add(x, z);
        }
        let ctx = &self.ctx;
        // The slot's last frame is done: its acquire semaphore is free, its timings in.
        if let Some(t) = renderer.wait_next(ctx)? {
            self.gpu_ms = Some(t.frame_ms());
            self.ui.push_timings(&t.passes());
        }
        let slot = renderer.next_slot();
        let Some((index, acquired)) = ctx.acquire_image(swapchain, slot)? else {
            self.needs_recreate = true;
            return Ok(());
        };
        let numbered = opts.capture_frame == Some(self.presented);
        let capturing = match opts.capture.as_mut() {
            Some(c) if numbered || self.capture_requested => {
                c.start();
                true
            }
            _ => false,
        };
        // The last frame of a `--frames` run with `--screenshot-window`: copy the
        // swapchain image out at the end of its commands.
        let last = opts.frames.is_some_and(|n| self.presented + 1 >= n) && script_done;
        let copy_out = if last && opts.window_screenshot.is_some() && !self.window_saved {
            anyhow::ensure!(
                swapchain.readable,
                "--screenshot-window: the swapchain's images cannot be copied from (no TRANSFER_SRC)"
            );
            let e = swapchain.extent;
            Some(ctx.create_buffer(
                e.width as u64 * e.height as u64 * 4,
                crate::vk::BufferUsageFlags::TRANSFER_DST,
                crate::vk::MemoryLocation::GpuToCpu,
                "window screenshot",
            )?)
        } else {
            None
        };
        let ui_pass = self.ui_pass.as_mut();
        let mut ui_drawn = Ok(());
        let record = |rec: &crate::vk::Recorder<'_>, frame: &crate::vk::Image| {
            match (ui_pass, &ui_frame) {
                (Some(pass), Some((primitives, pixels_per_point, _))) => {
                    swapchain.record_blit_then(rec, frame, camera::FRAME_LAYOUT, index, true);
                    ui_drawn = pass.record(rec, index, *pixels_per_point, primitives);
                }
                _ => swapchain.record_blit(rec, frame, camera::FRAME_LAYOUT, index),
            };
            if let Some(buffer) = &copy_out {
                swapchain.record_copy_out(rec, index, buffer);
            }
        };
        let submitted = renderer.submit_with(
            ctx,
            &opts.scene,
            self.time,
            &[swapchain.wait_for(slot)],
            &[swapchain.signal_for(index)],
            record,
        );
        if let Err(e) = submitted {
            if let Some(b) = copy_out {
                ctx.destroy_buffer(b);
            }
            return Err(e);
        }
        ui_drawn?;
        if let Some((_, _, free)) = ui_frame.filter(|f| !f.2.is_empty())
            && let Some(pass) = self.ui_pass.as_mut()
        {
            // Rare (egui replaces a texture): wait until no frame uses the old one.
            ctx.wait_idle()?;
            pass.free_textures(&free)?;
        }
        let presented = ctx.present(swapchain, index);
        if let Some(buffer) = copy_out {
            let saved = save_window(ctx, renderer, swapchain, &buffer, opts);
            ctx.destroy_buffer(buffer);
            saved?;
            self.window_saved = true;
        }
        let presented = presented?;
        if let Some(c) = opts.capture.as_mut().filter(|_| capturing) {
            self.capture_requested = false;
            match c.end() {
                Ok(path) => println!("RenderDoc capture: {}", path.display()),
                // A numbered capture is what the run was for; F9 may simply be tried again.
                Err(e) if numbered => return Err(e),
                Err(e) => eprintln!("F9: {e:#}"),
            }
        }
        if acquired != SwapchainState::Optimal || presented != SwapchainState::Optimal {
            self.needs_recreate = true;
        }
        self.presented += 1;
        self.fps_frames += 1;

        let now = Instant::now();
        if !self.paused {
            self.time += match opts.frames {
                Some(_) => FIXED_STEP,
                None => (now - self.last_tick).as_secs_f32(),
            };
        }
        self.last_tick = now;

        if self.screenshot_requested {
            self.screenshot_requested = false;
            let path = next_screenshot_path();
            self.save_frame(&path)?;
            println!("screenshot: {}", path.display());
        }
        self.run_script(opts, false)?;
        self.update_title(false);
        if let Some(n) = opts.frames
            && self.presented >= n
            && self.script_done(opts, self.presented)
            // The last script step ran this frame: one more for the window screenshot.
            && (opts.window_screenshot.is_none() || self.window_saved)
        {
            if opts.report_memory {
                self.report_memory();
            }
            if let Some(path) = &opts.screenshot {
                self.save_frame(path)?;
            }
            event_loop.exit();
        }
        Ok(())
    }

    /// Waits for the last frame and writes its image as PNG.
    fn save_frame(&mut self, path: &std::path::Path) -> anyhow::Result<()> {
        let Some(renderer) = self.renderer.as_mut() else {
            anyhow::bail!("no frame has been rendered yet");
        };
        if let Some(t) = renderer.finish(&self.ctx)?.pop() {
            self.gpu_ms = Some(t.frame_ms());
        }
        let image = output::read_frame(&self.ctx, renderer)?;
        output::write_image(path, &image)
    }

    /// Prints `memory: WxH ALLOCATIONS BYTES`: the renderer's size and the number and
    /// total size of the live gpu-allocator allocations (all of them, the renderer's and
    /// any other); then, on Linux, `rss: KIB KiB`, the process's resident set size.
    /// The RSS has a line of its own so that the `memory:` line stays comparable as a
    /// whole (the RSS of two moments is rarely equal).
    fn report_memory(&self) {
        let size = self.renderer.as_ref().map_or_else(
            || "-".to_string(),
            |r| format!("{}x{}", r.settings.size[0], r.settings.size[1]),
        );
        let report = self.ctx.memory_report();
        let bytes: u64 = report.iter().map(|(_, b)| b).sum();
        println!("memory: {size} {} {bytes}", report.len());
        if let Some(kib) = resident_kib() {
            println!("rss: {kib} KiB");
        }
    }

    /// Runs the next script step once enough frames (or, minimised, time) have passed.
    fn run_script(&mut self, opts: &mut ViewOptions, idle: bool) -> anyhow::Result<()> {
        self.take_waits(opts);
        let Some(&step) = opts.script.get(self.script_next) else {
            return Ok(());
        };
        let due = if idle {
            self.script_at.elapsed() >= SCRIPT_IDLE * self.script_gap / SCRIPT_FRAMES
        } else {
            self.presented >= self.script_at_frame + self.script_gap
        };
        if !due {
            return Ok(());
        }
        if opts.report_memory {
            self.report_memory();
        }
        log::info!("script: {step:?}");
        match step {
            ScriptStep::Resize([w, h]) => {
                // Where the size is applied at once no Resized event may follow.
                if self
                    .window
                    .request_inner_size(PhysicalSize::new(w, h))
                    .is_some()
                {
                    self.needs_recreate = true;
                }
            }
            ScriptStep::Minimize => self.window.set_minimized(true),
            ScriptStep::Restore => {
                self.window.set_minimized(false);
                self.needs_recreate = true;
            }
            ScriptStep::Method => self.switch_method(opts)?,
            ScriptStep::Planes(n) => {
                if n != self.planes {
                    self.planes = n;
                    self.rebuild_renderer(opts)?;
                }
            }
            ScriptStep::Ripple(at) => self.ripples.push(at),
            ScriptStep::Reload => {
                let dir = self.shader_dir.clone().context(
                    "script step reload: no hot reload (the source tree's glsl/ is gone)",
                )?;
                // What the watcher has seen so far counts as seen.
                self.shader_files = shader_compiler::snapshot(&dir);
                self.reload_shaders(opts, &dir)?;
            }
            ScriptStep::Wait(_) => unreachable!("taken by take_waits"),
        }
        self.script_gap = SCRIPT_FRAMES;
        self.script_next += 1;
        self.script_at_frame = self.presented;
        self.script_at = Instant::now();
        self.take_waits(opts);
        Ok(())
    }

    /// `wait N` steps take no frame of their own: the next step (or, at the end of the
    /// script, the end of the run) comes N presented frames after the step before them
    /// (the sum of their N where several follow each other).
    fn take_waits(&mut self, opts: &ViewOptions) {
        let mut first = true;
        while let Some(&ScriptStep::Wait(n)) = opts.script.get(self.script_next) {
            self.script_gap = if first {
                n
            } else {
                self.script_gap.saturating_add(n)
            };
            first = false;
            self.script_next += 1;
        }
    }

    /// Every script step has run, and a trailing `wait`'s frames have been presented
    /// by the time `presented` frames have.
    fn script_done(&self, opts: &ViewOptions, presented: u32) -> bool {
        self.script_next >= opts.script.len()
            && (!matches!(opts.script.last(), Some(ScriptStep::Wait(_)))
                || presented >= self.script_at_frame + self.script_gap)
    }

    /// Shows fps, GPU frame time, planes and the keys, twice a second (or `now`).
    fn update_title(&mut self, now: bool) {
        let elapsed = self.fps_since.elapsed().as_secs_f64();
        if !now && elapsed < 0.5 {
            return;
        }
        if elapsed >= 0.5 {
            self.fps = self.fps_frames as f64 / elapsed;
            self.fps_frames = 0;
            self.fps_since = Instant::now();
        }
        let gpu = self
            .gpu_ms
            .map_or_else(|| "-".to_string(), |ms| format!("{ms:.1}"));
        let paused = if self.paused { ", paused" } else { "" };
        let off = |on: bool, what: &str| {
            if on {
                String::new()
            } else {
                format!(", {what} off")
            }
        };
        let toggles = format!(
            "{}{}{}",
            off(self.toggles.caustics, "caustics"),
            off(self.toggles.refraction, "refraction"),
            if self.toggles.wireframe {
                ", wireframe"
            } else {
                ""
            }
        );
        let shader_error = self
            .shader_error
            .as_deref()
            .and_then(|e| e.lines().next())
            .map_or_else(String::new, |line| format!(" | shader error: {line}"));
        let shown = match self.debug_view {
            None => "frame".to_string(),
            Some(d) => format!("{} {}", self.object_name(d.object), d.map.name()),
        };
        let method = self
            .renderer
            .as_ref()
            .map_or_else(String::new, |r| format!("{} caustics, ", r.settings.method));
        self.window.set_title(&format!(
            "caustics [{shown}{toggles}]: {:.1} fps, GPU {gpu} ms, {method}{} planes, t = {:.2} s{paused}{shader_error} | {KEY_HELP}",
            self.fps, self.planes, self.time
        ));
    }
}

impl State {
    fn object_name(&self, object: u32) -> &str {
        self.renderer
            .as_ref()
            .and_then(|r| r.object_names().get(object as usize))
            .map_or("?", |n| n.as_str())
    }
}

/// Waits for the frame whose commands copied the swapchain image into `buffer` and
/// writes it as PNG to `--screenshot-window`.
fn save_window(
    ctx: &Context,
    renderer: &mut Renderer,
    swapchain: &Swapchain,
    buffer: &crate::vk::Buffer,
    opts: &ViewOptions,
) -> anyhow::Result<()> {
    let Some(path) = &opts.window_screenshot else {
        return Ok(());
    };
    renderer.finish(ctx)?;
    let e = swapchain.extent;
    let mut bytes = buffer
        .mapped_ref()
        .context("the window screenshot buffer is not mapped")?
        [..(e.width * e.height * 4) as usize]
        .to_vec();
    if matches!(
        swapchain.format,
        crate::vk::Format::B8G8R8A8_SRGB | crate::vk::Format::B8G8R8A8_UNORM
    ) {
        for texel in bytes.chunks_exact_mut(4) {
            texel.swap(0, 2);
        }
    }
    let image = image::RgbaImage::from_raw(e.width, e.height, bytes)
        .context("window screenshot of the wrong size")?;
    output::write_image(path, &image)?;
    println!("window screenshot: {}", path.display());
    Ok(())
}

/// The process's resident set size in KiB (`VmRSS` of `/proc/self/status`, the
/// kernel's count of resident pages that `/proc/self/statm` gives in pages), or `None`
/// where there is no such file. It includes heap pages the allocator holds free: a
/// shader compile's temporary heap (about 14 MiB) may stay resident after it.
fn resident_kib() -> Option<u64> {
    if !cfg!(target_os = "linux") {
        return None;
    }
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find_map(|l| l.strip_prefix("VmRSS:"))?;
    line.trim().strip_suffix("kB")?.trim().parse().ok()
}

/// `screenshot-001.png`, or the first number not taken, in the current folder.
fn next_screenshot_path() -> PathBuf {
    (1..)
        .map(|i| PathBuf::from(format!("screenshot-{i:03}.png")))
        .find(|p| !p.exists())
        .expect("some number is free")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn script_parses() {
        assert_eq!(
            parse_script("resize 200x150; minimize; restore ;resize 320x240;"),
            Ok(vec![
                ScriptStep::Resize([200, 150]),
                ScriptStep::Minimize,
                ScriptStep::Restore,
                ScriptStep::Resize([320, 240]),
            ])
        );
        assert!(parse_script("resize 0x10").is_err());
        assert!(parse_script("resize 10").is_err());
        assert!(parse_script("jump").is_err());
    }

    #[test]
    fn soak_steps_parse() {
        assert_eq!(
            parse_script("planes 16; ripple 0.3,-0.2; reload; wait 30; method"),
            Ok(vec![
                ScriptStep::Planes(16),
                ScriptStep::Ripple([0.3, -0.2]),
                ScriptStep::Reload,
                ScriptStep::Wait(30),
                ScriptStep::Method,
            ])
        );
        for bad in [
            "planes 0",
            "planes 257",
            "planes",
            "ripple 1",
            "ripple x,1",
            "ripple inf,0",
            "reload now",
            "wait 0",
            "wait",
        ] {
            assert!(parse_script(bad).is_err(), "{bad}");
        }
        let e = parse_script("jump").unwrap_err();
        assert!(e.contains(SCRIPT_HELP), "{e}");
    }
}
