//! What the user asks of the viewer, as [`Command`]s: keys and mouse events are mapped
//! to commands here, without a window or a device, and the viewer's `State` applies
//! them in one place (as it does the commands of `--script` steps, [`super::script`]).
//!
//! [`Pointer`] owns the mouse state the mapping needs: which buttons are down, where the
//! cursor is and where a click started (a press and release that did not drag).

use winit::event::{ElementState, MouseButton, MouseScrollDelta};
use winit::keyboard::{Key, KeyCode, NamedKey, PhysicalKey};

use crate::passes::Planes;

/// Pixels the cursor may move between press and release of a click (more is a drag).
pub const CLICK_SLOP: f64 = 4.0;
/// Wheel pixels that count as one line (one zoom step) for touchpads.
const PIXELS_PER_LINE: f32 = 40.0;

/// One thing the viewer does, from a key, the mouse or a script step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    Quit,
    TogglePause,
    ToggleUi,
    /// Save the frame as `screenshot-NNN.png` after the next frame.
    Screenshot,
    /// Capture the next frame with RenderDoc.
    Capture,
    /// Double or halve the even reference planes; with fitted planes, halve or double
    /// their tolerance (more planes, or fewer).
    PlanesUp,
    PlanesDown,
    /// Set the reference planes: an even count (1 to `MAX_PLANES`) or fitted.
    SetPlanes(Planes),
    /// Fitted planes, or back to the last even count.
    ToggleFittedPlanes,
    /// Set the fitted planes' tolerance, texels (clamped to `live::TOLERANCES`).
    SetTolerance(f32),
    SwitchMethod,
    ToggleCaustics,
    ToggleRefraction,
    ToggleWireframe,
    /// Light visibility on / off (off: the paper's model, nothing shadows the light).
    ToggleShadows,
    /// The water's reflection on / off (off: the paper's picture).
    ToggleReflection,
    /// Frame, then each map of the current object, then the frame again.
    NextDebugMap,
    /// The next object whose maps [`Command::NextDebugMap`] shows.
    NextDebugObject,
    /// Turn the camera by a left drag of this many pixels.
    Orbit {
        dx: f32,
        dy: f32,
    },
    /// Move the sun by a right drag of this many pixels.
    MoveSun {
        dx: f32,
        dy: f32,
    },
    /// Zoom by this many wheel steps (positive: closer).
    Zoom(f32),
    /// A click at window pixel `(x, y)`: a ripple where it meets the water.
    Click {
        x: f64,
        y: f64,
    },
    /// A ripple at world `(x, z)`.
    Ripple {
        x: f32,
        z: f32,
    },
    FlattenRipples,
    /// Compile every shader again now and rebuild the renderer from them.
    Reload,
    /// Ask for this inner size, in physical pixels.
    Resize {
        width: u32,
        height: u32,
    },
    Minimize,
    Restore,
}

/// The command of a pressed key (`key` as the layout gives it, `code` where it is), or
/// `None` for keys that do nothing.
pub fn key_command(key: &Key, code: PhysicalKey) -> Option<Command> {
    let character = match key {
        Key::Character(c) => c.as_str(),
        _ => "",
    };
    let is = |c: &str| character.eq_ignore_ascii_case(c);
    Some(match (key, code) {
        (Key::Named(NamedKey::Escape), _) => Command::Quit,
        (Key::Named(NamedKey::Space), _) => Command::TogglePause,
        (Key::Named(NamedKey::F12), _) => Command::Screenshot,
        (Key::Named(NamedKey::F1), _) => Command::ToggleUi,
        (Key::Named(NamedKey::Tab), _) => Command::NextDebugObject,
        (Key::Named(NamedKey::Backspace), _) => Command::FlattenRipples,
        (Key::Named(NamedKey::F9), _) => Command::Capture,
        (_, PhysicalKey::Code(KeyCode::NumpadAdd)) => Command::PlanesUp,
        (_, PhysicalKey::Code(KeyCode::NumpadSubtract)) => Command::PlanesDown,
        _ if is("p") => Command::Screenshot,
        _ if is("a") => Command::ToggleFittedPlanes,
        _ if is("m") => Command::SwitchMethod,
        _ if is("v") => Command::NextDebugMap,
        _ if is("c") => Command::ToggleCaustics,
        _ if is("r") => Command::ToggleRefraction,
        _ if is("w") => Command::ToggleWireframe,
        _ if is("s") => Command::ToggleShadows,
        _ if is("f") => Command::ToggleReflection,
        // "=" is "+" without shift on most layouts.
        _ if character == "+" || character == "=" => Command::PlanesUp,
        _ if character == "-" => Command::PlanesDown,
        _ => return None,
    })
}

/// The zoom of a wheel turn; none while the pointer is over the UI.
pub fn wheel_command(delta: MouseScrollDelta, over_ui: bool) -> Option<Command> {
    if over_ui {
        return None;
    }
    Some(Command::Zoom(match delta {
        MouseScrollDelta::LineDelta(_, y) => y,
        MouseScrollDelta::PixelDelta(p) => p.y as f32 / PIXELS_PER_LINE,
    }))
}

/// The mouse as far as commands depend on it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pointer {
    pub left_down: bool,
    pub right_down: bool,
    /// Where the cursor is, while it is in the window.
    pub cursor: Option<(f64, f64)>,
    /// Where the left button went down, while it is down and has not dragged.
    pub click_at: Option<(f64, f64)>,
}

impl Pointer {
    /// A button went down or up. A press over the UI counts as a release, so that a
    /// drag on a slider moves neither camera nor sun. Returns the click of a left
    /// release that did not drag.
    pub fn button(
        &mut self,
        button: MouseButton,
        state: ElementState,
        over_ui: bool,
    ) -> Option<Command> {
        let down = state == ElementState::Pressed && !over_ui;
        match button {
            MouseButton::Left => {
                self.left_down = down;
                if down {
                    self.click_at = self.cursor;
                } else if let Some((x, y)) = self.click_at.take() {
                    return Some(Command::Click { x, y });
                }
            }
            MouseButton::Right => self.right_down = down,
            _ => {}
        }
        None
    }

    /// The cursor moved to `(x, y)`: the drags of the buttons that are down (the
    /// orbit first).
    pub fn moved(&mut self, x: f64, y: f64) -> Vec<Command> {
        if let Some((cx, cy)) = self.click_at
            && (x - cx).hypot(y - cy) > CLICK_SLOP
        {
            self.click_at = None;
        }
        let mut commands = Vec::new();
        if let Some((px, py)) = self.cursor {
            let (dx, dy) = ((x - px) as f32, (y - py) as f32);
            if self.left_down {
                commands.push(Command::Orbit { dx, dy });
            }
            if self.right_down {
                commands.push(Command::MoveSun { dx, dy });
            }
        }
        self.cursor = Some((x, y));
        commands
    }

    /// The cursor left the window: the next move starts a new drag.
    pub fn left(&mut self) {
        self.cursor = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use winit::dpi::PhysicalPosition;
    use winit::keyboard::NativeKey;

    fn character(c: &str) -> Option<Command> {
        key_command(&Key::Character(c.into()), PhysicalKey::Code(KeyCode::KeyA))
    }

    fn named(key: NamedKey) -> Option<Command> {
        key_command(&Key::Named(key), PhysicalKey::Code(KeyCode::F24))
    }

    #[test]
    fn keys_map_to_commands() {
        assert_eq!(named(NamedKey::Escape), Some(Command::Quit));
        assert_eq!(named(NamedKey::Space), Some(Command::TogglePause));
        assert_eq!(named(NamedKey::F12), Some(Command::Screenshot));
        assert_eq!(named(NamedKey::F1), Some(Command::ToggleUi));
        assert_eq!(named(NamedKey::Tab), Some(Command::NextDebugObject));
        assert_eq!(named(NamedKey::Backspace), Some(Command::FlattenRipples));
        assert_eq!(named(NamedKey::F9), Some(Command::Capture));
        assert_eq!(named(NamedKey::Enter), None);
        for (c, command) in [
            ("p", Command::Screenshot),
            ("a", Command::ToggleFittedPlanes),
            ("m", Command::SwitchMethod),
            ("v", Command::NextDebugMap),
            ("c", Command::ToggleCaustics),
            ("r", Command::ToggleRefraction),
            ("w", Command::ToggleWireframe),
            ("s", Command::ToggleShadows),
            ("f", Command::ToggleReflection),
            ("+", Command::PlanesUp),
            ("=", Command::PlanesUp),
            ("-", Command::PlanesDown),
        ] {
            assert_eq!(character(c), Some(command), "{c}");
            assert_eq!(character(&c.to_uppercase()), Some(command), "{c}");
        }
        assert_eq!(character("x"), None);
        assert_eq!(character("mm"), None);
    }

    #[test]
    fn s_toggles_shadows_by_its_character_not_its_position() {
        // The layout's character counts: S wherever the layout puts it, not the key
        // where QWERTY has S.
        assert_eq!(
            key_command(
                &Key::Character("s".into()),
                PhysicalKey::Code(KeyCode::KeyO)
            ),
            Some(Command::ToggleShadows)
        );
        assert_eq!(
            key_command(
                &Key::Character("o".into()),
                PhysicalKey::Code(KeyCode::KeyS)
            ),
            None
        );
        assert_eq!(character("S"), Some(Command::ToggleShadows));
        assert_eq!(character("ss"), None);
    }

    #[test]
    fn keypad_keys_go_by_position() {
        let keypad = |code| {
            key_command(
                &Key::Unidentified(NativeKey::Unidentified),
                PhysicalKey::Code(code),
            )
        };
        assert_eq!(keypad(KeyCode::NumpadAdd), Some(Command::PlanesUp));
        assert_eq!(keypad(KeyCode::NumpadSubtract), Some(Command::PlanesDown));
        // The layout's key wins over the position for named keys.
        assert_eq!(
            key_command(
                &Key::Named(NamedKey::Escape),
                PhysicalKey::Code(KeyCode::NumpadAdd)
            ),
            Some(Command::Quit)
        );
    }

    #[test]
    fn wheel_zooms_unless_over_the_ui() {
        let lines = MouseScrollDelta::LineDelta(0.0, 2.0);
        assert_eq!(wheel_command(lines, false), Some(Command::Zoom(2.0)));
        assert_eq!(wheel_command(lines, true), None);
        let pixels = MouseScrollDelta::PixelDelta(PhysicalPosition::new(0.0, -80.0));
        assert_eq!(wheel_command(pixels, false), Some(Command::Zoom(-2.0)));
    }

    #[test]
    fn a_press_and_release_in_place_is_a_click() {
        let mut p = Pointer::default();
        assert!(p.moved(10.0, 20.0).is_empty());
        assert_eq!(
            p.button(MouseButton::Left, ElementState::Pressed, false),
            None
        );
        // Within the slop it stays a click, though it orbits a little.
        assert_eq!(
            p.moved(12.0, 21.0),
            vec![Command::Orbit { dx: 2.0, dy: 1.0 }]
        );
        assert_eq!(
            p.button(MouseButton::Left, ElementState::Released, false),
            Some(Command::Click { x: 10.0, y: 20.0 })
        );
        assert!(p.moved(13.0, 21.0).is_empty());
    }

    #[test]
    fn a_drag_is_no_click() {
        let mut p = Pointer::default();
        p.moved(0.0, 0.0);
        p.button(MouseButton::Left, ElementState::Pressed, false);
        assert_eq!(p.moved(5.0, 0.0), vec![Command::Orbit { dx: 5.0, dy: 0.0 }]);
        assert_eq!(
            p.button(MouseButton::Left, ElementState::Released, false),
            None
        );
    }

    #[test]
    fn right_drags_move_the_sun() {
        let mut p = Pointer::default();
        p.moved(0.0, 0.0);
        p.button(MouseButton::Right, ElementState::Pressed, false);
        assert_eq!(
            p.moved(1.0, -3.0),
            vec![Command::MoveSun { dx: 1.0, dy: -3.0 }]
        );
        p.button(MouseButton::Left, ElementState::Pressed, false);
        assert_eq!(
            p.moved(2.0, -3.0),
            vec![
                Command::Orbit { dx: 1.0, dy: 0.0 },
                Command::MoveSun { dx: 1.0, dy: 0.0 }
            ]
        );
        p.button(MouseButton::Right, ElementState::Released, false);
        p.button(MouseButton::Left, ElementState::Released, false);
        assert!(p.moved(9.0, 9.0).is_empty());
    }

    #[test]
    fn presses_over_the_ui_do_nothing() {
        let mut p = Pointer::default();
        p.moved(0.0, 0.0);
        assert_eq!(
            p.button(MouseButton::Left, ElementState::Pressed, true),
            None
        );
        assert!(!p.left_down);
        assert!(p.moved(50.0, 0.0).is_empty());
        assert_eq!(
            p.button(MouseButton::Left, ElementState::Released, true),
            None
        );
    }

    #[test]
    fn leaving_the_window_ends_a_drag_step() {
        let mut p = Pointer::default();
        p.moved(0.0, 0.0);
        p.button(MouseButton::Left, ElementState::Pressed, false);
        p.left();
        // Back in elsewhere: no jump.
        assert!(p.moved(100.0, 100.0).is_empty());
        assert_eq!(
            p.moved(101.0, 100.0),
            vec![Command::Orbit { dx: 1.0, dy: 0.0 }]
        );
    }
}
