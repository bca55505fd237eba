//! [`LiveSettings`]: everything the viewer changes while it runs, kept apart from the
//! loaded scene and from `ViewOptions`, which stay as the command line gave them. The
//! renderer is built from it ([`LiveSettings::renderer_settings`]) and the scene's
//! camera, sun and water follow it ([`LiveSettings::apply_view`],
//! [`LiveSettings::apply_water`]).

use glam::Vec3;

use crate::passes::debug_view::{DebugMap, DebugView};
use crate::passes::{Method, Settings, Toggles};
use crate::scene::Scene;

use super::ViewOptions;
use super::orbit::{Orbit, Sun};

/// The water as the UI's sliders set it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Water {
    pub eta: f32,
    pub absorption: f32,
    /// Scale on every wave's amplitude in the scene file.
    pub wave_height: f32,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveSettings {
    /// Changing these three needs a new renderer.
    pub planes: u32,
    pub method: Method,
    pub water_grid: u32,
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
        Self {
            planes: opts.settings.planes,
            method: opts.settings.method,
            water_grid: opts.settings.water_grid,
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
            planes: self.planes,
            method: self.method,
            water_grid: self.water_grid,
            size,
            ..*base
        }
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

    /// Puts the UI's water into the scene; `base_amplitudes` are the scene file's.
    pub fn apply_water(&self, scene: &mut Scene, base_amplitudes: &[f32]) {
        let Some(w) = self.water else {
            return;
        };
        let water = &mut scene.desc.water;
        water.eta = w.eta;
        water.absorption = w.absorption;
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
            planes: 16,
            method: Method::Planes,
            water_grid: 128,
            toggles: Toggles {
                caustics: true,
                refraction: true,
                wireframe: false,
                shadows: true,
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
        l.planes = 4;
        l.method = Method::Planes.other();
        l.water_grid = 32;
        let base = Settings::default();
        let s = l.renderer_settings(&base, [320, 200]);
        assert_eq!(
            (s.planes, s.method, s.water_grid, s.size, s.texture_size),
            (4, Method::Planes.other(), 32, [320, 200], base.texture_size)
        );
    }
}
