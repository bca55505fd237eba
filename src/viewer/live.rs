//! [`LiveSettings`]: everything the viewer changes while it runs, kept apart from the
//! loaded scene and from `ViewOptions`, which stay as the command line gave them. The
//! renderer is built from it ([`LiveSettings::renderer_settings`]) and the scene's
//! camera, sun and water follow it ([`LiveSettings::apply_view`],
//! [`LiveSettings::apply_water`]).

use glam::Vec3;

use crate::passes::debug_view::{DebugMap, DebugView};
use crate::passes::{MAX_PLANES, Method, PlaneChoice, Planes, Settings, Toggles};
use crate::scene::Scene;

use super::ViewOptions;
use super::orbit::{self, Orbit, Sun};

/// The fitted planes' tolerances (texels) the keys, the slider and the script step
/// reach.
pub const TOLERANCES: std::ops::RangeInclusive<f32> = 0.05..=64.0;

/// The water as the UI's sliders set it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Water {
    pub eta: f32,
    /// Scale on the scene file's absorption of each colour.
    pub absorption: f32,
    /// Scale on every wave's amplitude in the scene file.
    pub wave_height: f32,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveSettings {
    /// Changing these (and the tolerance while fitted) needs a new renderer.
    pub planes: Planes,
    pub method: Method,
    pub water_grid: u32,
    /// The even plane count `A` and the planes slider go back to from fitted planes.
    pub even_planes: u32,
    /// The fitted planes' tolerance and budget (kept while the planes are even).
    pub choice: PlaneChoice,
    pub toggles: Toggles,
    /// The object texture shown instead of the frame (`V`), or `None`.
    pub debug_view: Option<DebugView>,
    /// The object `V` and `Tab` pick textures of.
    pub debug_object: u32,
    pub paused: bool,
    /// Scene time of the next frame.
    pub time: f32,
    /// Camera and sun as the user moved them; only used once moved, so that an
    /// untouched view renders exactly the scene file's camera and light.
    pub orbit: Orbit,
    pub sun: Sun,
    pub moved_camera: bool,
    pub moved_sun: bool,
    /// `None` until the UI's water sliders moved.
    pub water: Option<Water>,
}

impl LiveSettings {
    /// As the command line and the scene file start them.
    pub fn new(opts: &ViewOptions) -> Self {
        let d = &opts.scene.desc;
        let planes = opts.settings.plane_setting();
        Self {
            planes,
            method: opts.settings.method,
            water_grid: opts.settings.water_grid,
            even_planes: match planes {
                Planes::Even(n) => n,
                Planes::Auto => Settings::default().planes,
            },
            choice: opts.plane_choice,
            toggles: opts.toggles,
            debug_view: opts.debug_view,
            debug_object: opts.debug_view.map_or(0, |d| d.object),
            paused: opts.paused,
            time: opts.time,
            orbit: Orbit::new(Vec3::from(d.camera.eye), Vec3::from(d.camera.target)),
            sun: Sun::from_direction(Vec3::from(d.light.direction)),
            moved_camera: false,
            moved_sun: false,
            water: None,
        }
    }

    /// The renderer's settings at `size`: `base` (the command line's) with the live
    /// planes, method and water grid.
    pub fn renderer_settings(&self, base: &Settings, size: [u32; 2]) -> Settings {
        Settings {
            method: self.method,
            water_grid: self.water_grid,
            size,
            ..*base
        }
        .with_planes(self.planes, self.choice)
    }

    /// The planes in words, for the title and the UI: `16 planes`, `planes auto 0.5 px`.
    pub fn planes_text(&self) -> String {
        match self.planes {
            Planes::Even(n) => format!("{n} planes"),
            Planes::Auto => format!("planes auto {} px", self.choice.tolerance),
        }
    }

    /// Sets the planes; whether they changed (then the renderer is rebuilt).
    pub fn set_planes(&mut self, planes: Planes) -> bool {
        if let Planes::Even(n) = planes {
            self.even_planes = n;
        }
        std::mem::replace(&mut self.planes, planes) != planes
    }

    /// `A`: fitted planes, or back from them to the last even count.
    pub fn toggle_fitted(&mut self) {
        let planes = match self.planes {
            Planes::Even(_) => Planes::Auto,
            Planes::Auto => Planes::Even(self.even_planes),
        };
        self.set_planes(planes);
    }

    /// `+` (`more`) and `-`: even planes doubled or halved; fitted planes' tolerance
    /// halved or doubled (within [`TOLERANCES`]). Whether anything changed.
    pub fn step_planes(&mut self, more: bool) -> bool {
        match self.planes {
            Planes::Even(n) => {
                self.set_planes(Planes::Even(orbit::planes_after(n, more, MAX_PLANES)))
            }
            Planes::Auto => {
                let t = self.choice.tolerance * if more { 0.5 } else { 2.0 };
                self.set_tolerance(t)
            }
        }
    }

    /// Sets the fitted planes' tolerance, clamped to [`TOLERANCES`]; whether the
    /// renderer must be rebuilt (it changed while the planes are fitted).
    pub fn set_tolerance(&mut self, tolerance: f32) -> bool {
        if tolerance.is_nan() {
            return false;
        }
        let t = tolerance.clamp(*TOLERANCES.start(), *TOLERANCES.end());
        let changed = t != self.choice.tolerance;
        self.choice.tolerance = t;
        changed && self.planes == Planes::Auto
    }

    /// Puts the moved camera and sun into the scene.
    pub fn apply_view(&self, scene: &mut Scene) {
        if self.moved_camera {
            scene.desc.camera.eye = self.orbit.eye().to_array();
        }
        if self.moved_sun {
            scene.desc.light.direction = self.sun.direction().to_array();
        }
    }

    /// Puts the UI's water into the scene; `base_amplitudes` and `base_absorption` are
    /// the scene file's.
    pub fn apply_water(
        &self,
        scene: &mut Scene,
        base_amplitudes: &[f32],
        base_absorption: [f32; 3],
    ) {
        let Some(w) = self.water else {
            return;
        };
        let water = &mut scene.desc.water;
        water.eta = w.eta;
        water.absorption = base_absorption.map(|k| k * w.absorption);
        for (wave, a) in water.waves.iter_mut().zip(base_amplitudes) {
            wave.amplitude = a * w.wave_height;
        }
        for (wave, a) in scene.surface.waves.iter_mut().zip(base_amplitudes) {
            wave.amplitude = a * w.wave_height;
        }
    }

    /// Frame, then each map of the current object in turn, then the frame again; false
    /// (nothing changes) where the scene has no objects.
    pub fn next_debug_map(&mut self, objects: usize) -> bool {
        if objects == 0 {
            return false;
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
        true
    }

    /// The next of `objects` objects whose textures `V` shows; false where there are
    /// none.
    pub fn next_debug_object(&mut self, objects: usize) -> bool {
        let n = objects as u32;
        if n == 0 {
            return false;
        }
        self.debug_object = (self.debug_object + 1) % n;
        if let Some(d) = self.debug_view.as_mut() {
            d.object = self.debug_object;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn live() -> LiveSettings {
        LiveSettings {
            planes: Planes::Even(16),
            method: Method::Planes,
            water_grid: 128,
            even_planes: 16,
            choice: PlaneChoice::default(),
            toggles: Toggles {
                caustics: true,
                refraction: true,
                wireframe: false,
                shadows: true,
                full_walk: false,
                reflection: true,
            },
            debug_view: None,
            debug_object: 0,
            paused: false,
            time: 0.0,
            orbit: Orbit::new(Vec3::new(0.0, 1.0, 2.0), Vec3::ZERO),
            sun: Sun::from_direction(Vec3::new(0.0, -1.0, 0.0)),
            moved_camera: false,
            moved_sun: false,
            water: None,
        }
    }

    #[test]
    fn debug_maps_cycle_back_to_the_frame() {
        let mut l = live();
        let mut seen = Vec::new();
        for _ in 0..=DebugMap::ALL.len() {
            assert!(l.next_debug_map(2));
            seen.push(l.debug_view.map(|d| d.map));
        }
        let mut expected: Vec<_> = DebugMap::ALL.iter().copied().map(Some).collect();
        expected.push(None);
        assert_eq!(seen, expected);
        assert!(!l.next_debug_map(0));
    }

    #[test]
    fn debug_objects_wrap_and_follow_the_view() {
        let mut l = live();
        l.next_debug_map(3);
        assert!(l.next_debug_object(3));
        assert!(l.next_debug_object(3));
        assert_eq!(l.debug_view.map(|d| d.object), Some(2));
        assert!(l.next_debug_object(3));
        assert_eq!(l.debug_object, 0);
        assert!(!l.next_debug_object(0));
    }

    #[test]
    fn renderer_settings_take_the_live_values() {
        let mut l = live();
        l.planes = Planes::Even(4);
        l.method = Method::Planes.other();
        l.water_grid = 32;
        let base = Settings::default();
        let s = l.renderer_settings(&base, [320, 200]);
        assert_eq!(
            (s.planes, s.method, s.water_grid, s.size, s.texture_size),
            (4, Method::Planes.other(), 32, [320, 200], base.texture_size)
        );
        assert!(s.fitted.is_none());
        // Fitted: the live tolerance and budget, and the camera pass's march samples.
        l.planes = Planes::Auto;
        l.choice = PlaneChoice {
            tolerance: 2.0,
            budget: 40,
        };
        let fitted = Settings {
            fitted: Some(PlaneChoice::default()),
            ..base
        };
        let s = l.renderer_settings(&fitted, [320, 200]);
        assert_eq!(s.fitted, Some(l.choice));
        assert_eq!(s.planes, Planes::AUTO_MARCH_SAMPLES);
        assert_eq!(s.plane_setting(), Planes::Auto);
    }

    #[test]
    fn a_toggles_fitted_planes_and_back_to_the_last_even_count() {
        let mut l = live();
        assert!(l.step_planes(true));
        assert_eq!(l.planes, Planes::Even(32));
        assert_eq!(l.planes_text(), "32 planes");
        l.toggle_fitted();
        assert_eq!(l.planes, Planes::Auto);
        assert_eq!(l.planes_text(), "planes auto 0.5 px");
        l.toggle_fitted();
        assert_eq!(l.planes, Planes::Even(32));
        // A count set while fitted (the slider, a script step) is the one A goes back to.
        l.toggle_fitted();
        assert!(l.set_planes(Planes::Even(3)));
        assert!(!l.set_planes(Planes::Even(3)));
        l.toggle_fitted();
        l.toggle_fitted();
        assert_eq!(l.planes, Planes::Even(3));
    }

    #[test]
    fn plus_and_minus_step_the_tolerance_while_fitted() {
        let mut l = live();
        l.set_planes(Planes::Auto);
        // `+`: more planes, a finer tolerance.
        assert!(l.step_planes(true));
        assert_eq!(l.choice.tolerance, 0.25);
        assert!(l.step_planes(false) && l.step_planes(false));
        assert_eq!(l.choice.tolerance, 1.0);
        assert_eq!(l.planes, Planes::Auto, "the planes stay fitted");
        for _ in 0..12 {
            l.step_planes(false);
        }
        assert_eq!(l.choice.tolerance, *TOLERANCES.end());
        assert!(!l.step_planes(false), "clamped: nothing to rebuild");
        for _ in 0..20 {
            l.step_planes(true);
        }
        assert_eq!(l.choice.tolerance, *TOLERANCES.start());
        // While even, a tolerance is kept for later but rebuilds nothing.
        l.toggle_fitted();
        assert!(!l.set_tolerance(4.0));
        l.toggle_fitted();
        assert_eq!(l.planes_text(), "planes auto 4 px");
        assert!(l.set_tolerance(f32::MAX));
        assert_eq!(l.choice.tolerance, 64.0);
        assert!(!l.set_tolerance(f32::NAN));
        assert_eq!(l.choice.tolerance, 64.0);
    }
}
