//! The window title: what is shown, the toggles that are off, the frame rate, GPU time,
//! method, planes, time and the last shader error, then the key help.

use std::time::Instant;

use crate::passes::{Method, Toggles};

pub const KEY_HELP: &str = "drag: orbit, wheel: zoom, right-drag: sun, +/-: planes (fitted: tolerance), A: fitted planes, M: method, \
                            space: pause, F1: UI, C: caustics, R: refraction, W: wireframe, S: shadows, F: reflection, V: view, Tab: object, click: ripple, Backspace: flatten ripples, P/F12: screenshot, F9: RenderDoc capture, Esc: quit";

/// Presented frames per second, measured over half a second at a time.
pub struct FrameRate {
    since: Instant,
    frames: u32,
    pub fps: f64,
}

impl FrameRate {
    pub fn new(now: Instant) -> Self {
        Self {
            since: now,
            frames: 0,
            fps: 0.0,
        }
    }

    /// One more frame presented.
    pub fn count(&mut self) {
        self.frames += 1;
    }

    /// Takes the rate once half a second has passed; whether the title is due (then,
    /// or always when `now`).
    pub fn update(&mut self, now: bool) -> bool {
        let elapsed = self.since.elapsed().as_secs_f64();
        if elapsed >= 0.5 {
            self.fps = self.frames as f64 / elapsed;
            self.frames = 0;
            self.since = Instant::now();
        }
        now || elapsed >= 0.5
    }
}

/// What the title shows.
pub struct Title<'a> {
    /// `frame`, or the debug view's object and map.
    pub shown: &'a str,
    pub toggles: Toggles,
    pub fps: f64,
    pub gpu_ms: Option<f64>,
    /// The renderer's method, while there is a renderer.
    pub method: Option<Method>,
    /// `16 planes`, or `planes auto 0.5 px` (fitted).
    pub planes: &'a str,
    pub time: f32,
    pub paused: bool,
    pub shader_error: Option<&'a str>,
}

impl Title<'_> {
    pub fn text(&self) -> String {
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
            "{}{}{}{}{}",
            off(self.toggles.caustics, "caustics"),
            off(self.toggles.refraction, "refraction"),
            off(self.toggles.shadows, "shadows"),
            off(self.toggles.reflection, "reflection"),
            if self.toggles.wireframe {
                ", wireframe"
            } else {
                ""
            }
        );
        let shader_error = self
            .shader_error
            .map_or_else(String::new, |line| format!(" | shader error: {line}"));
        let method = self
            .method
            .map_or_else(String::new, |m| format!("{m} caustics, "));
        format!(
            "caustics [{}{toggles}]: {:.1} fps, GPU {gpu} ms, {method}{}, t = {:.2} s{paused}{shader_error} | {KEY_HELP}",
            self.shown, self.fps, self.planes, self.time
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn title_text() {
        let mut title = Title {
            shown: "frame",
            toggles: Toggles {
                caustics: true,
                refraction: true,
                wireframe: false,
                shadows: true,
                full_walk: false,
                reflection: true,
            },
            fps: 0.0,
            gpu_ms: None,
            method: None,
            planes: "16 planes",
            time: 1.5,
            paused: false,
            shader_error: None,
        };
        assert_eq!(
            title.text(),
            format!("caustics [frame]: 0.0 fps, GPU - ms, 16 planes, t = 1.50 s | {KEY_HELP}")
        );
        title = Title {
            shown: "teapot caustic map",
            toggles: Toggles {
                caustics: false,
                refraction: false,
                wireframe: true,
                shadows: false,
                full_walk: false,
                reflection: false,
            },
            fps: 59.94,
            gpu_ms: Some(3.24),
            method: Some(Method::Planes),
            paused: true,
            shader_error: Some("composite.frag:22: error"),
            ..title
        };
        assert_eq!(
            title.text(),
            format!(
                "caustics [teapot caustic map, caustics off, refraction off, shadows off, reflection off, wireframe]: \
                 59.9 fps, \
                 GPU 3.2 ms, {} caustics, 16 planes, t = 1.50 s, paused | shader error: \
                 composite.frag:22: error | {KEY_HELP}",
                Method::Planes
            )
        );
        // Shadows alone off.
        title.toggles = Toggles {
            shadows: false,
            ..Toggles::default()
        };
        title.shader_error = None;
        assert!(
            title
                .text()
                .starts_with("caustics [teapot caustic map, shadows off]: 59.9 fps"),
            "{}",
            title.text()
        );
        assert!(KEY_HELP.contains("S: shadows") && KEY_HELP.contains("A: fitted planes"));
        assert!(KEY_HELP.contains("F: reflection"));
        title.planes = "planes auto 0.5 px";
        assert!(
            title
                .text()
                .contains("GPU 3.2 ms, planes caustics, planes auto 0.5 px, t = 1.50 s, paused | "),
            "{}",
            title.text()
        );
    }
}
