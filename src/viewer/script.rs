//! `--script`: its steps, their parsing, and [`Script`], which owns when each step is
//! due. A step other than `wait` is a [`Command`], the same one a key gives where they
//! mean the same; the viewer applies it as it does keys.

use std::time::{Duration, Instant};

use crate::passes::{MAX_PLANES, Planes};

use super::input::Command;
use super::live::TOLERANCES;

/// A script step runs every this many presented frames...
pub const SCRIPT_FRAMES: u32 = 3;
/// ...or, while nothing is presented (minimised), after this long.
pub const SCRIPT_IDLE: Duration = Duration::from_millis(250);

/// One step of a `--script`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScriptStep {
    /// Ask for this inner size, in physical pixels.
    Resize([u32; 2]),
    Minimize,
    Restore,
    /// Switch the caustic method, as the M key does.
    Method,
    /// Set the reference planes, `N` even ones (1 to [`MAX_PLANES`], as `+` and `-` set
    /// them) or `auto` (fitted, as `A` sets them), and rebuild the renderer.
    Planes(Planes),
    /// Set the fitted planes' tolerance in texels (within [`TOLERANCES`], as the UI's
    /// slider does); rebuilds the renderer while the planes are fitted.
    Tolerance(f32),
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

impl ScriptStep {
    /// What the step does; `None` for `wait`, which only times the others.
    pub fn command(self) -> Option<Command> {
        Some(match self {
            ScriptStep::Resize([width, height]) => Command::Resize { width, height },
            ScriptStep::Minimize => Command::Minimize,
            ScriptStep::Restore => Command::Restore,
            ScriptStep::Method => Command::SwitchMethod,
            ScriptStep::Planes(p) => Command::SetPlanes(p),
            ScriptStep::Tolerance(t) => Command::SetTolerance(t),
            ScriptStep::Ripple([x, z]) => Command::Ripple { x, z },
            ScriptStep::Reload => Command::Reload,
            ScriptStep::Wait(_) => return None,
        })
    }
}

/// What `--script` takes, for its help and its errors.
pub const SCRIPT_HELP: &str = "resize WxH, minimize, restore, method, planes N|auto, \
                               tolerance TEXELS, ripple X,Z, reload, wait FRAMES";

/// Parses `"resize 200x150; minimize; restore; method; planes 16; planes auto;
/// tolerance 2; ripple 0.3,-0.2; reload; wait 30"` (see [`ScriptStep`]).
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
                (Some("planes"), Some(n), None) => {
                    n.parse().map(ScriptStep::Planes).map_err(|_| {
                        format!("\"{step}\": expected planes N (1 to {MAX_PLANES}) or planes auto")
                    })
                }
                (Some("tolerance"), Some(t), None) => t
                    .parse::<f32>()
                    .ok()
                    .filter(|t| TOLERANCES.contains(t))
                    .map(ScriptStep::Tolerance)
                    .ok_or_else(|| {
                        format!(
                            "\"{step}\": expected tolerance TEXELS, from {} to {}",
                            TOLERANCES.start(),
                            TOLERANCES.end()
                        )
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

/// A running script: its steps and how far it has got.
pub struct Script {
    steps: Vec<ScriptStep>,
    /// The next step to run.
    next: usize,
    /// The presented frame count and the time when the last step ran (or the start).
    at_frame: u32,
    at: Instant,
    /// Presented frames from one step to the next: 3, or what `wait` asked for.
    gap: u32,
}

impl Script {
    pub fn new(steps: Vec<ScriptStep>) -> Self {
        Self {
            steps,
            next: 0,
            at_frame: 0,
            at: Instant::now(),
            gap: SCRIPT_FRAMES,
        }
    }

    /// The next step, if it is due after `presented` frames (or, while nothing is
    /// presented, `idle`, after a time). Once it has run, call [`Script::ran`].
    pub fn due(&mut self, presented: u32, idle: bool) -> Option<ScriptStep> {
        self.take_waits();
        let step = *self.steps.get(self.next)?;
        let due = if idle {
            self.at.elapsed() >= SCRIPT_IDLE * self.gap / SCRIPT_FRAMES
        } else {
            presented >= self.at_frame + self.gap
        };
        due.then_some(step)
    }

    /// The step [`Script::due`] gave has run at `presented` frames.
    pub fn ran(&mut self, presented: u32) {
        self.gap = SCRIPT_FRAMES;
        self.next += 1;
        self.at_frame = presented;
        self.at = Instant::now();
        self.take_waits();
    }

    /// `wait N` steps take no frame of their own: the next step (or, at the end of the
    /// script, the end of the run) comes N presented frames after the step before them
    /// (the sum of their N where several follow each other).
    fn take_waits(&mut self) {
        let mut first = true;
        while let Some(&ScriptStep::Wait(n)) = self.steps.get(self.next) {
            self.gap = if first { n } else { self.gap.saturating_add(n) };
            first = false;
            self.next += 1;
        }
    }

    /// Every step has run, and a trailing `wait`'s frames have been presented by the
    /// time `presented` frames have.
    pub fn done(&self, presented: u32) -> bool {
        self.next >= self.steps.len()
            && (!matches!(self.steps.last(), Some(ScriptStep::Wait(_)))
                || presented >= self.at_frame + self.gap)
    }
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
                ScriptStep::Planes(Planes::Even(16)),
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
            "planes automatic",
            "planes auto 2",
            "tolerance",
            "tolerance 0",
            "tolerance 0.01",
            "tolerance 65",
            "tolerance nan",
            "tolerance x",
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
        let e = parse_script("planes 0").unwrap_err();
        assert!(e.contains("planes auto"), "{e}");
    }

    #[test]
    fn fitted_plane_steps_parse() {
        assert_eq!(
            parse_script("planes auto; tolerance 2; tolerance 0.05; planes 4"),
            Ok(vec![
                ScriptStep::Planes(Planes::Auto),
                ScriptStep::Tolerance(2.0),
                ScriptStep::Tolerance(0.05),
                ScriptStep::Planes(Planes::Even(4)),
            ])
        );
        assert_eq!(
            ScriptStep::Planes(Planes::Auto).command(),
            Some(Command::SetPlanes(Planes::Auto))
        );
        assert_eq!(
            ScriptStep::Tolerance(2.0).command(),
            Some(Command::SetTolerance(2.0))
        );
    }

    #[test]
    fn steps_are_the_keys_commands() {
        assert_eq!(ScriptStep::Method.command(), Some(Command::SwitchMethod));
        assert_eq!(
            ScriptStep::Planes(Planes::Even(8)).command(),
            Some(Command::SetPlanes(Planes::Even(8)))
        );
        assert_eq!(
            ScriptStep::Ripple([0.5, -1.0]).command(),
            Some(Command::Ripple { x: 0.5, z: -1.0 })
        );
        assert_eq!(
            ScriptStep::Resize([64, 32]).command(),
            Some(Command::Resize {
                width: 64,
                height: 32
            })
        );
        assert_eq!(ScriptStep::Wait(3).command(), None);
    }

    /// The frames (presented counts) at which each step runs, and the first count at
    /// which the script is done.
    fn schedule(text: &str) -> (Vec<u32>, u32) {
        let mut script = Script::new(parse_script(text).unwrap());
        let mut ran = Vec::new();
        let mut presented = 0;
        while !script.done(presented) {
            if script.due(presented, false).is_some() {
                ran.push(presented);
                script.ran(presented);
            } else {
                presented += 1;
            }
            assert!(presented < 1000);
        }
        (ran, presented)
    }

    #[test]
    fn steps_run_every_three_frames_or_after_waits() {
        assert_eq!(schedule("minimize; restore"), (vec![3, 6], 6));
        assert_eq!(
            schedule("wait 5; method; wait 2; wait 4; method"),
            (vec![5, 11], 11)
        );
        // A trailing wait holds the end.
        assert_eq!(schedule("method; wait 10"), (vec![3], 13));
        assert_eq!(schedule(""), (vec![], 0));
    }
}
