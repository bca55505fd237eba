//! `caustics view`: the renderer in a window. Each frame the [`Renderer`] renders the
//! scene at time `t` and its frame image is blitted into an acquired swapchain image,
//! which is then presented; two frames are in flight, as in `bench`.
//!
//! The window comes from winit (X11), the surface from ash-window; everything Vulkan
//! stays in [`crate::vk`] ([`crate::vk::Swapchain`]). A resize recreates the swapchain
//! and the renderer at the new size; a minimised (zero-size) window renders nothing.
//! `--frames`, `--screenshot` and `--script` make runs reproducible for tests.
//!
//! The parts: [`input`] maps keys and mouse to [`Command`]s and [`script`] maps
//! `--script` steps to the same commands, which `State::apply` (here) carries out on
//! [`LiveSettings`] ([`live`]), what the viewer changes while it runs; [`orbit`] holds
//! the camera and sun math, [`hot_reload`] the shaders and their watcher, [`title`] the
//! window title, and `present` the swapchain and each frame's render and present.
//!
//! Over the blitted frame an egui UI ([`ui`]) shows frame and pass times and sliders
//! for the renderer's settings and the scene's water and sun; [`crate::vk::UiPass`]
//! draws it on the swapchain image, so screenshots of the frame never hold it
//! (`--screenshot-window` saves the swapchain image, UI included).

pub mod hot_reload;
pub mod input;
pub mod live;
pub mod orbit;
mod present;
pub mod script;
pub mod title;
pub mod ui;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context as _;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow};

/// The window system's event loop, opened by [`open_display`].
pub use winit::event_loop::EventLoop as WinitEventLoop;
pub type EventLoop = WinitEventLoop<()>;
use winit::window::{Window, WindowId};

use crate::capture::FrameCapture;
use crate::passes::debug_view::DebugView;
use crate::passes::{Method, PlaneChoice, Planes, Renderer, Settings, Toggles};
use crate::scene::Scene;
use crate::vk::{Context, ContextDesc, PresentPacing, Swapchain, UiPass};

use hot_reload::HotReload;
pub use input::Command;
use live::LiveSettings;
use orbit::Sun;
pub use script::{SCRIPT_HELP, ScriptStep, parse_script};
use script::{SCRIPT_IDLE, Script};
pub use title::KEY_HELP;
use title::{FrameRate, Title};

/// Scene time per frame in runs with `--frames`: fixed, so that they are reproducible.
pub const FIXED_STEP: f32 = 1.0 / 60.0;
/// The eye stays at least this far above the highest wave.
const EYE_CLEARANCE: f32 = 0.05;
/// The UI reads what fitted planes chose at most this often: the read waits for the
/// device.
const CHOSEN_EVERY: std::time::Duration = std::time::Duration::from_millis(500);

/// What `view` runs with, as the command line gave it; what changes while the viewer
/// runs is in [`LiveSettings`].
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
    /// Caustics, refraction, wireframe, shadows and reflection at start (`C`, `R`, `W`,
    /// `S`, `F` change them).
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
    /// The fitted planes' tolerance and budget as given, also where the planes start
    /// even (`A` turns fitted planes on).
    pub plane_choice: PlaneChoice,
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

/// One-shot requests that the next frame (or the one after it) carries out.
#[derive(Default)]
struct Pending {
    /// Ripples to drop at world `(x, z)` on the next frame.
    ripples: Vec<[f32; 2]>,
    /// Backspace: flatten the ripples on the next frame.
    reset_ripples: bool,
    /// Save the frame as `screenshot-NNN.png` once it is presented.
    screenshot: bool,
    /// F9: capture the next frame with RenderDoc.
    capture: bool,
    /// UI textures egui let go of, per frame slot: freed once that slot's frame is done.
    ui_frees: [Vec<egui::TextureId>; crate::passes::FRAMES_IN_FLIGHT],
}

/// Everything that lives while the window is open. `ctx` holds the window's surface,
/// so it is dropped (in [`State::destroy`]) before `window`.
struct State {
    window: Arc<Window>,
    ctx: Context,
    swapchain: Option<Swapchain>,
    renderer: Option<Renderer>,
    live: LiveSettings,
    pointer: input::Pointer,
    pending: Pending,
    script: Script,
    hot: HotReload,
    last_tick: Instant,
    presented: u32,
    needs_recreate: bool,
    minimized: bool,
    rate: FrameRate,
    gpu_ms: Option<f64>,
    /// The egui UI, its Vulkan pass (made with the first swapchain) and its controls.
    ui: ui::Ui,
    ui_pass: Option<UiPass>,
    controls: ui::Controls,
    /// The scene file's wave amplitudes and absorption, which the wave height and
    /// absorption sliders scale.
    base_amplitudes: Vec<f32>,
    base_absorption: [f32; 3],
    /// `--screenshot-window` has been written.
    window_saved: bool,
    /// What fitted planes chose per object when last read, and when.
    chosen: Vec<ui::ChosenPlanes>,
    chosen_at: Option<Instant>,
    /// Per object, whether it lies in one plane (image-space meets it there unmarched).
    flat: Vec<bool>,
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
        let commands = match event {
            WindowEvent::CloseRequested => vec![Command::Quit],
            WindowEvent::Resized(size) => {
                state.minimized = size.width == 0 || size.height == 0;
                let current = state.swapchain.as_ref().map(|s| s.extent);
                if current.is_none_or(|e| [e.width, e.height] != [size.width, size.height]) {
                    state.needs_recreate = true;
                }
                Vec::new()
            }
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed
                    && !event.repeat
                    && !(for_ui && state.ui.wants_keyboard()) =>
            {
                input::key_command(&event.logical_key, event.physical_key)
                    .into_iter()
                    .collect()
            }
            WindowEvent::MouseInput {
                state: s, button, ..
            } => {
                let over_ui = state.ui.wants_pointer();
                state
                    .pointer
                    .button(button, s, over_ui)
                    .into_iter()
                    .collect()
            }
            WindowEvent::CursorMoved { position, .. } => {
                state.pointer.moved(position.x, position.y)
            }
            WindowEvent::CursorLeft { .. } => {
                state.pointer.left();
                Vec::new()
            }
            WindowEvent::MouseWheel { delta, .. } => {
                input::wheel_command(delta, state.ui.wants_pointer())
                    .into_iter()
                    .collect()
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = state.frame(event_loop, &mut self.opts) {
                    self.fail(event_loop, e);
                }
                return;
            }
            _ => Vec::new(),
        };
        for command in commands {
            if let Err(e) = state.apply(event_loop, &mut self.opts, command) {
                self.fail(event_loop, e);
                return;
            }
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        if state.minimized {
            // Nothing to draw: wake up now and then for the script only.
            if let Err(e) = state.run_script(event_loop, &mut self.opts, true) {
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
                stencil_export: None,
                gpu_assisted: false,
                fragment_subgroups: None,
            },
            &*window,
        )?;
        log::info!(
            "device: {} ({}), slab test: {:?}",
            ctx.info.name,
            ctx.info.driver_version,
            crate::passes::SlabTest::of(&ctx)
        );
        let d = &opts.scene.desc;
        let now = Instant::now();
        let hot = HotReload::start();
        let live = LiveSettings::new(opts);
        let controls = ui::Controls {
            toggles: opts.toggles,
            fitted: live.planes == Planes::Auto,
            planes: live.even_planes,
            tolerance: live.choice.tolerance,
            water_grid: opts.settings.water_grid,
            azimuth_deg: 0.0,
            elevation_deg: 0.0,
            eta: d.water.eta,
            absorption: 1.0,
            wave_height: 1.0,
        };
        let ui = ui::Ui::new(&window, &controls, opts.ui);
        Ok(Self {
            ui,
            ui_pass: None,
            window_saved: false,
            controls,
            base_absorption: opts.scene.desc.water.absorption,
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
            live,
            chosen: Vec::new(),
            chosen_at: None,
            flat: opts
                .scene
                .objects
                .iter()
                .map(|o| o.plane.is_some())
                .collect(),
            pointer: input::Pointer::default(),
            pending: Pending {
                ripples: opts.ripples.clone(),
                ..Pending::default()
            },
            script: Script::new(opts.script.clone()),
            hot,
            last_tick: now,
            presented: 0,
            needs_recreate: true,
            minimized: false,
            rate: FrameRate::new(now),
            gpu_ms: None,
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

    /// Carries out one command, from a key, the mouse or a script step.
    fn apply(
        &mut self,
        event_loop: &ActiveEventLoop,
        opts: &mut ViewOptions,
        command: Command,
    ) -> anyhow::Result<()> {
        let live = &mut self.live;
        match command {
            Command::Quit => event_loop.exit(),
            Command::TogglePause => live.paused = !live.paused,
            Command::ToggleUi => self.ui.visible = !self.ui.visible,
            Command::Screenshot => self.pending.screenshot = true,
            Command::Capture => {
                if opts.capture.is_some() {
                    self.pending.capture = true;
                } else {
                    println!(
                        "F9: RenderDoc is not loaded; start the viewer with --renderdoc to capture frames"
                    );
                }
            }
            Command::PlanesUp | Command::PlanesDown => {
                if live.step_planes(command == Command::PlanesUp) {
                    self.rebuild_renderer(opts)?;
                }
            }
            Command::SetPlanes(planes) => {
                if live.set_planes(planes) {
                    self.rebuild_renderer(opts)?;
                }
            }
            Command::ToggleFittedPlanes => {
                live.toggle_fitted();
                self.rebuild_renderer(opts)?;
            }
            Command::SetTolerance(t) => {
                if live.set_tolerance(t) {
                    self.rebuild_renderer(opts)?;
                }
            }
            Command::SwitchMethod => {
                live.method = live.method.other();
                self.rebuild_renderer(opts)?;
            }
            Command::ToggleCaustics => {
                live.toggles.caustics = !live.toggles.caustics;
                self.update_title(true);
            }
            Command::ToggleRefraction => {
                live.toggles.refraction = !live.toggles.refraction;
                self.update_title(true);
            }
            Command::ToggleWireframe => {
                live.toggles.wireframe = !live.toggles.wireframe;
                self.warn_no_wireframe();
                self.update_title(true);
            }
            Command::ToggleShadows => {
                // The renderer reads the toggle every frame: no rebuild.
                live.toggles.shadows = !live.toggles.shadows;
                self.update_title(true);
            }
            Command::ToggleReflection => {
                live.toggles.reflection = !live.toggles.reflection;
                self.update_title(true);
            }
            Command::NextDebugMap => {
                if live.next_debug_map(opts.scene.objects.len()) {
                    self.update_title(true);
                }
            }
            Command::NextDebugObject => {
                if live.next_debug_object(opts.scene.objects.len()) {
                    self.update_title(true);
                }
            }
            Command::Orbit { dx, dy } => {
                let turned = live.orbit.dragged(dx, dy);
                if turned.eye().y > opts.scene.surface.highest() + EYE_CLEARANCE {
                    live.orbit = turned;
                    live.moved_camera = true;
                }
            }
            Command::MoveSun { dx, dy } => {
                live.sun = live.sun.dragged(dx, dy);
                live.moved_sun = true;
            }
            Command::Zoom(steps) => {
                let zoomed = live.orbit.zoomed(steps);
                if zoomed.eye().y > opts.scene.surface.highest() + EYE_CLEARANCE {
                    live.orbit = zoomed;
                    live.moved_camera = true;
                }
            }
            Command::Click { x, y } => self.clicked(&opts.scene, (x, y)),
            Command::Ripple { x, z } => self.pending.ripples.push([x, z]),
            Command::FlattenRipples => {
                self.pending.ripples.clear();
                self.pending.reset_ripples = true;
            }
            Command::Reload => {
                let dir = self.hot.force()?;
                self.reload_shaders(opts, &dir)?;
            }
            Command::Resize { width, height } => {
                // Where the size is applied at once no Resized event may follow.
                if self
                    .window
                    .request_inner_size(PhysicalSize::new(width, height))
                    .is_some()
                {
                    self.needs_recreate = true;
                }
            }
            Command::Minimize => self.window.set_minimized(true),
            Command::Restore => {
                self.window.set_minimized(false);
                self.needs_recreate = true;
            }
        }
        Ok(())
    }

    /// Says once per request that the device cannot draw the wireframe.
    fn warn_no_wireframe(&self) {
        let supported = self
            .renderer
            .as_ref()
            .is_none_or(|r| r.camera.has_wireframe());
        if self.live.toggles.wireframe && !supported {
            println!(
                "W: no wireframe: the device does not support fillModeNonSolid (line polygon mode)"
            );
        }
    }

    /// Builds the renderer again at its size, from the live settings.
    fn rebuild_renderer(&mut self, opts: &ViewOptions) -> anyhow::Result<()> {
        // The choice shown was the old renderer's.
        self.chosen.clear();
        self.chosen_at = None;
        if let Some(r) = self.renderer.take() {
            let size = r.settings.size;
            r.destroy(&self.ctx);
            self.renderer = Some(self.build_renderer(opts, size)?);
        }
        self.update_title(true);
        Ok(())
    }

    fn build_renderer(&self, opts: &ViewOptions, size: [u32; 2]) -> anyhow::Result<Renderer> {
        let settings = self.live.renderer_settings(&opts.settings, size);
        Renderer::with_shaders(&self.ctx, &opts.scene, settings, &self.hot.shaders)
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
        self.controls.toggles = self.live.toggles;
        self.controls.fitted = self.live.planes == Planes::Auto;
        self.controls.planes = self.live.even_planes;
        self.controls.tolerance = self.live.choice.tolerance;
        self.controls.azimuth_deg = self.live.sun.azimuth.to_degrees().rem_euclid(360.0);
        self.controls.elevation_deg = self.live.sun.elevation.to_degrees();
        self.ui.sync(&self.controls);
        let live = &self.live;
        let status = format!(
            "{} caustics, {}, water grid {}, t = {:.2} s{}",
            live.method,
            live.planes_text(),
            live.water_grid,
            live.time,
            if live.paused { ", paused" } else { "" }
        );
        let readout = ui::Readout {
            fps: self.rate.fps,
            frame_ms: self.gpu_ms,
            status: &status,
            chosen: &self.chosen,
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
        if requests.toggles {
            let wireframe = self.live.toggles.wireframe != c.toggles.wireframe;
            self.live.toggles = c.toggles;
            if wireframe {
                self.warn_no_wireframe();
            }
            self.update_title(true);
        }
        if requests.sun {
            self.live.sun = Sun {
                azimuth: c.azimuth_deg.to_radians(),
                elevation: c.elevation_deg.to_radians(),
            };
            self.live.moved_sun = true;
        }
        if requests.water {
            self.live.water = Some(live::Water {
                eta: c.eta.max(1.01),
                absorption: c.absorption.max(0.0),
                wave_height: c.wave_height.max(0.0),
            });
            self.live
                .apply_water(&mut opts.scene, &self.base_amplitudes, self.base_absorption);
        }
        if requests.rebuild {
            self.live.set_planes(if c.fitted {
                Planes::Auto
            } else {
                Planes::Even(c.planes)
            });
            self.live.even_planes = c.planes;
            self.live.set_tolerance(c.tolerance);
            self.live.water_grid = c.water_grid;
            self.rebuild_renderer(opts)?;
        }
        Ok((primitives, pixels_per_point, free))
    }

    /// With fitted planes and the UI shown, reads what they chose per object in the
    /// last frame, at most every [`CHOSEN_EVERY`] (the read waits for the device).
    fn refresh_chosen(&mut self) -> anyhow::Result<()> {
        if self.live.planes != Planes::Auto
            || !self.ui.visible
            || self.chosen_at.is_some_and(|t| t.elapsed() < CHOSEN_EVERY)
        {
            return Ok(());
        }
        let Some(renderer) = self.renderer.as_ref() else {
            return Ok(());
        };
        let planes = renderer.fitted_planes(&self.ctx).transpose()?;
        let marched = self.live.method == Method::ImageSpace;
        self.chosen = planes
            .iter()
            .flatten()
            .zip(&self.flat)
            .map(|(p, &flat)| ui::ChosenPlanes {
                object: p.object.clone(),
                planes: p.planes() as usize,
                worst_error: p.worst_error,
                dropped: p.dropped,
                march_depths: (marched && !flat).then_some(p.march_depths.len()),
            })
            .collect();
        self.chosen_at = Some(Instant::now());
        Ok(())
    }

    /// Once a second: when a file in `glsl/` changed, the hot reload.
    fn check_shaders(&mut self, opts: &ViewOptions) -> anyhow::Result<()> {
        match self.hot.poll() {
            Some(dir) => self.reload_shaders(opts, &dir),
            None => Ok(()),
        }
    }

    /// The hot reload: compiles every shader in `dir` again and rebuilds the renderer
    /// (and so its pipelines) from them. A failed compile keeps the old shaders and
    /// reports the compiler's error on stderr and in the title.
    fn reload_shaders(&mut self, opts: &ViewOptions, dir: &std::path::Path) -> anyhow::Result<()> {
        let started = Instant::now();
        match HotReload::compile(dir) {
            Ok(shaders) => {
                let old = std::mem::replace(&mut self.hot.shaders, shaders);
                if let Some(r) = self.renderer.take() {
                    let size = r.settings.size;
                    r.destroy(&self.ctx);
                    match self.build_renderer(opts, size) {
                        Ok(r) => self.renderer = Some(r),
                        Err(e) => {
                            // Compiled but refused by the driver: back to the old shaders.
                            self.hot.shaders = old;
                            self.renderer = Some(self.build_renderer(opts, size)?);
                            self.hot.failed(format!("{e:#}"));
                            return Ok(());
                        }
                    }
                }
                self.hot.reloaded(dir, started);
            }
            Err(e) => self.hot.failed(e),
        }
        self.update_title(true);
        Ok(())
    }

    /// A left click without drag at window pixel `at`: a ripple where it meets the water.
    fn clicked(&mut self, scene: &Scene, at: (f64, f64)) {
        let size = self.window.inner_size();
        let camera = scene.camera(size.width, size.height);
        let frame = glam::Vec2::new(size.width as f32, size.height as f32);
        let pixel = glam::Vec2::new(at.0 as f32, at.1 as f32);
        if let Some(hit) = orbit::water_hit(&camera, pixel, frame, scene.surface.size) {
            self.pending.ripples.push(hit.to_array());
        }
    }

    /// Runs the next script step once enough frames (or, minimised, time) have passed.
    fn run_script(
        &mut self,
        event_loop: &ActiveEventLoop,
        opts: &mut ViewOptions,
        idle: bool,
    ) -> anyhow::Result<()> {
        let Some(step) = self.script.due(self.presented, idle) else {
            return Ok(());
        };
        if opts.report_memory {
            self.report_memory();
        }
        log::info!("script: {step:?}");
        let command = step.command().expect("due steps are no waits");
        self.apply(event_loop, opts, command)?;
        self.script.ran(self.presented);
        Ok(())
    }

    /// Shows fps, GPU frame time, planes and the keys, twice a second (or `now`).
    fn update_title(&mut self, now: bool) {
        if !self.rate.update(now) {
            return;
        }
        let live = &self.live;
        let shown = match live.debug_view {
            None => "frame".to_string(),
            Some(d) => format!("{} {}", self.object_name(d.object), d.map.name()),
        };
        let planes = live.planes_text();
        let title = Title {
            shown: &shown,
            toggles: live.toggles,
            fps: self.rate.fps,
            gpu_ms: self.gpu_ms,
            method: self.renderer.as_ref().map(|r| r.settings.method),
            planes: &planes,
            time: live.time,
            paused: live.paused,
            shader_error: self.hot.error_line(),
        };
        self.window.set_title(&title.text());
    }

    fn object_name(&self, object: u32) -> &str {
        self.renderer
            .as_ref()
            .and_then(|r| r.object_names().get(object as usize))
            .map_or("?", |n| n.as_str())
    }
}
