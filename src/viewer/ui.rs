//! The in-window UI (egui): frame rate and GPU times with a live graph of the five
//! passes, checkboxes for caustics, refraction, wireframe, shadows and reflection, the planes (even
//! or fitted, with the fitted planes' tolerance and what they chose per object),
//! sliders for planes, water grid, sun, IOR, absorption and wave height, and the key
//! help. egui-winit turns window events into egui input; [`crate::vk::UiPass`] draws
//! the meshes over the swapchain image.

use std::collections::VecDeque;

use crate::passes::{MAX_PLANES, PASSES, Toggles};

use super::live::TOLERANCES;
use super::orbit::{MAX_ELEVATION, MIN_ELEVATION};

/// Frames of per-pass GPU times the graph shows.
pub const HISTORY: usize = 120;

/// What the checkboxes and sliders edit. The viewer applies the differences after each
/// UI frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controls {
    /// Caustics, refraction, wireframe, shadows and reflection, as the keys `C`, `R`,
    /// `W`, `S`, `F` set them too.
    pub toggles: Toggles,
    /// Fitted planes (`A`), else `planes` even ones.
    pub fitted: bool,
    /// The even plane count.
    pub planes: u32,
    /// The fitted planes' tolerance, texels.
    pub tolerance: f32,
    pub water_grid: u32,
    pub azimuth_deg: f32,
    pub elevation_deg: f32,
    pub eta: f32,
    /// Scale on the water's absorption per colour (1: as in the scene file).
    pub absorption: f32,
    /// Scale on every wave's amplitude (1: as in the scene file).
    pub wave_height: f32,
}

/// What fitted planes chose for one object in a recent frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ChosenPlanes {
    pub object: String,
    pub planes: usize,
    /// The worst plane's error, texels.
    pub worst_error: f32,
    /// Beams dropped because the object's list was full.
    pub dropped: u32,
    /// With image-space caustic mapping, the depths its march samples at the planes (an
    /// object in one plane is met there, not marched).
    pub march_depths: Option<usize>,
}

impl ChosenPlanes {
    /// `pool: 12 planes, worst 0.41 px`, with the dropped beams where there are any;
    /// `teapot: 16 planes, marched at 17 depths` with image-space caustic mapping.
    pub fn text(&self) -> String {
        if let Some(depths) = self.march_depths {
            return format!(
                "{}: {} planes, marched at {depths} depths",
                self.object, self.planes
            );
        }
        let dropped = if self.dropped > 0 {
            format!(", {} beams dropped", self.dropped)
        } else {
            String::new()
        };
        format!(
            "{}: {} planes, worst {:.2} px{dropped}",
            self.object, self.planes, self.worst_error
        )
    }
}

/// What the viewer shows in the UI besides the controls.
pub struct Readout<'a> {
    pub fps: f64,
    pub frame_ms: Option<f64>,
    pub status: &'a str,
    /// With fitted planes, what they chose per object (empty until first read).
    pub chosen: &'a [ChosenPlanes],
    pub help: &'a str,
}

/// Requests from one UI frame.
#[derive(Default)]
pub struct Requests {
    /// Planes (even or fitted, the tolerance) or water grid were let go at a new value:
    /// rebuild the renderer.
    pub rebuild: bool,
    /// The sun sliders moved.
    pub sun: bool,
    /// IOR, absorption or wave height moved.
    pub water: bool,
    /// A toggle's checkbox was clicked.
    pub toggles: bool,
}

pub struct Ui {
    pub ctx: egui::Context,
    winit: egui_winit::State,
    pub visible: bool,
    /// Per-pass GPU milliseconds of the last [`HISTORY`] frames with timings.
    history: VecDeque<[f32; PASSES.len()]>,
    /// Planes, tolerance and water grid as dragged, applied when the slider is let go.
    pending_planes: u32,
    pending_tolerance: f32,
    pending_grid: u32,
}

/// In [`PASSES`] order.
const PASS_COLOURS: [egui::Color32; PASSES.len()] = [
    egui::Color32::from_rgb(230, 160, 60),
    egui::Color32::from_rgb(160, 120, 240),
    egui::Color32::from_rgb(90, 200, 250),
    egui::Color32::from_rgb(80, 210, 200),
    egui::Color32::from_rgb(230, 110, 200),
];

impl Ui {
    pub fn new(window: &winit::window::Window, controls: &Controls, visible: bool) -> Self {
        let ctx = egui::Context::default();
        let winit = egui_winit::State::new(
            ctx.clone(),
            egui::ViewportId::ROOT,
            window,
            Some(window.scale_factor() as f32),
            None,
            None,
        );
        Self {
            ctx,
            winit,
            visible,
            history: VecDeque::with_capacity(HISTORY),
            pending_planes: controls.planes,
            pending_tolerance: controls.tolerance,
            pending_grid: controls.water_grid,
        }
    }

    /// Feeds a window event to egui; true where egui used it (a key into a focused
    /// widget, a click on a window).
    pub fn on_event(
        &mut self,
        window: &winit::window::Window,
        event: &winit::event::WindowEvent,
    ) -> bool {
        self.visible && self.winit.on_window_event(window, event).consumed
    }

    /// Whether the pointer is over the UI or dragging one of its widgets: then mouse
    /// drags and the wheel do not move the camera or the sun.
    pub fn wants_pointer(&self) -> bool {
        self.visible && (self.ctx.egui_wants_pointer_input() || self.ctx.is_pointer_over_egui())
    }

    /// Whether a widget has the keyboard (a slider being typed into).
    pub fn wants_keyboard(&self) -> bool {
        self.visible && self.ctx.egui_wants_keyboard_input()
    }

    /// Adds one frame's per-pass GPU times to the graph.
    pub fn push_timings(&mut self, passes: &[(String, f64)]) {
        let mut row = [0.0; PASSES.len()];
        for (slot, (_, ms)) in row.iter_mut().zip(passes) {
            *slot = *ms as f32;
        }
        if self.history.len() == HISTORY {
            self.history.pop_front();
        }
        self.history.push_back(row);
    }

    /// Keeps the pending slider values in step with changes made by keys (`+`, `-`).
    pub fn sync(&mut self, controls: &Controls) {
        self.pending_planes = controls.planes;
        self.pending_tolerance = controls.tolerance;
        self.pending_grid = controls.water_grid;
    }

    /// Runs one UI frame: edits `controls`, returns what to rebuild and the output to
    /// draw.
    pub fn run(
        &mut self,
        window: &winit::window::Window,
        readout: &Readout<'_>,
        controls: &mut Controls,
    ) -> (Requests, egui::FullOutput) {
        let input = self.winit.take_egui_input(window);
        let mut requests = Requests::default();
        let history = &self.history;
        let pending_planes = &mut self.pending_planes;
        let pending_tolerance = &mut self.pending_tolerance;
        let pending_grid = &mut self.pending_grid;
        let output = self.ctx.run_ui(input, |root| {
            let ctx = root.ctx().clone();
            egui::Window::new("caustics")
                .default_pos([8.0, 8.0])
                .default_width(260.0)
                .resizable(false)
                .show(&ctx, |ui| {
                    let ms = readout
                        .frame_ms
                        .map_or_else(|| "-".to_string(), |ms| format!("{ms:.2}"));
                    ui.label(format!("{:.1} fps, GPU {ms} ms a frame", readout.fps));
                    ui.label(readout.status);
                    graph(ui, history);
                    ui.separator();
                    let toggles = &mut controls.toggles;
                    ui.horizontal_wrapped(|ui| {
                        for (on, text) in [
                            (&mut toggles.caustics, "caustics"),
                            (&mut toggles.refraction, "refraction"),
                            (&mut toggles.wireframe, "wireframe"),
                            (&mut toggles.shadows, "shadows"),
                            (&mut toggles.reflection, "reflection"),
                        ] {
                            requests.toggles |= ui.checkbox(on, text).changed();
                        }
                    });
                    let released =
                        |r: &egui::Response| r.drag_stopped() || (r.changed() && !r.dragged());
                    requests.rebuild |= ui
                        .checkbox(&mut controls.fitted, "fitted planes (A)")
                        .changed();
                    // Moving the even count leaves fitted planes for even ones.
                    let r = ui.add(
                        egui::Slider::new(pending_planes, 1..=MAX_PLANES)
                            .text("even planes")
                            .logarithmic(true),
                    );
                    if released(&r) && (*pending_planes != controls.planes || controls.fitted) {
                        controls.planes = *pending_planes;
                        controls.fitted = false;
                        requests.rebuild = true;
                    }
                    let r = ui.add_enabled(
                        controls.fitted,
                        egui::Slider::new(pending_tolerance, TOLERANCES)
                            .text("tolerance")
                            .suffix(" px")
                            .max_decimals(2)
                            .logarithmic(true),
                    );
                    if released(&r) && *pending_tolerance != controls.tolerance {
                        controls.tolerance = *pending_tolerance;
                        requests.rebuild = true;
                    }
                    match readout.chosen {
                        _ if !controls.fitted => {}
                        [] => {
                            ui.label("fitted planes: choosing...");
                        }
                        chosen => {
                            for c in chosen {
                                ui.label(c.text());
                            }
                        }
                    }
                    let r = ui.add(
                        egui::Slider::new(pending_grid, 2..=512)
                            .text("water grid")
                            .logarithmic(true),
                    );
                    if released(&r) && *pending_grid != controls.water_grid {
                        controls.water_grid = *pending_grid;
                        requests.rebuild = true;
                    }
                    // On copies: a slider may clamp what it shows, which must not
                    // count as a change (the untouched view is the scene file's).
                    let slide = |ui: &mut egui::Ui,
                                 value: &mut f32,
                                 range: std::ops::RangeInclusive<f32>,
                                 text: &str,
                                 suffix: &str| {
                        let mut v = *value;
                        let r = ui.add(egui::Slider::new(&mut v, range).text(text).suffix(suffix));
                        if r.changed() {
                            *value = v;
                        }
                        r.changed()
                    };
                    let elevation = MIN_ELEVATION.to_degrees()..=MAX_ELEVATION.to_degrees();
                    requests.sun |= slide(
                        ui,
                        &mut controls.azimuth_deg,
                        0.0..=360.0,
                        "sun azimuth",
                        "°",
                    );
                    requests.sun |= slide(
                        ui,
                        &mut controls.elevation_deg,
                        elevation,
                        "sun elevation",
                        "°",
                    );
                    requests.water |= slide(ui, &mut controls.eta, 1.01..=2.0, "IOR (eta)", "");
                    requests.water |=
                        slide(ui, &mut controls.absorption, 0.0..=4.0, "absorption", "x");
                    requests.water |=
                        slide(ui, &mut controls.wave_height, 0.0..=2.0, "wave height", "");
                    ui.separator();
                    ui.label(readout.help);
                });
        });
        self.winit
            .handle_platform_output(window, output.platform_output.clone());
        (requests, output)
    }
}

/// The per-pass GPU times of the last frames as lines, newest on the right, with a
/// legend of the latest values.
fn graph(ui: &mut egui::Ui, history: &VecDeque<[f32; PASSES.len()]>) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(240.0, 70.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, egui::Color32::from_black_alpha(120));
    let top = history
        .iter()
        .flat_map(|r| r.iter().copied())
        .fold(0.1_f32, f32::max);
    let dx = rect.width() / (HISTORY - 1) as f32;
    let x0 = rect.right() - dx * history.len().saturating_sub(1) as f32;
    for (pass, colour) in PASS_COLOURS.iter().enumerate() {
        let points: Vec<egui::Pos2> = history
            .iter()
            .enumerate()
            .map(|(i, r)| {
                egui::pos2(
                    x0 + dx * i as f32,
                    rect.bottom() - rect.height() * (r[pass] / top).min(1.0),
                )
            })
            .collect();
        if points.len() > 1 {
            painter.add(egui::Shape::line(points, egui::Stroke::new(1.5, *colour)));
        }
    }
    painter.text(
        rect.left_top() + egui::vec2(4.0, 2.0),
        egui::Align2::LEFT_TOP,
        format!("{top:.2} ms"),
        egui::FontId::monospace(10.0),
        egui::Color32::GRAY,
    );
    let latest = history.back().copied().unwrap_or_default();
    for ((name, colour), ms) in PASSES.iter().zip(PASS_COLOURS).zip(latest) {
        ui.colored_label(colour, format!("{name}: {ms:.2} ms"));
    }
}
