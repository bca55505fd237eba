//! The one check of a scene description, after parsing and before any mesh is built.
//!
//! Every number of a [`SceneDesc`] must be finite (TOML accepts `nan`, `inf` and `-inf`)
//! and inside the range `assets/default.toml` documents beside each field. The first
//! field out of range is reported as one line naming the field by its path in the file
//! (`objects[1].shape.size`); [`Invalid::located`] adds the file and the line, found by
//! re-parsing the text with spans kept.
//!
//! Ranges, in short (lengths in metres):
//! - coordinates and lengths are at most [`MAX_LENGTH`] in magnitude; other unbounded
//!   quantities (intensities, colours of light, absorption, angles) at most [`MAX_VALUE`];
//! - `camera.eye.y > 0`, `camera.target` at least [`MIN_VIEW_DISTANCE`] from the eye,
//!   `camera.fov_y_deg` in (0, 180);
//! - `light.direction` not zero and pointing down; `irradiance`, `ambient`, `sky` >= 0;
//! - `water.size` > 0, `eta` in (1, 3], `absorption` and `deep` >= 0; each wave's
//!   `wavelength` in [0.001, 1000] ([`MIN_WAVELENGTH`]), `direction` not zero, `speed`
//!   (if given), `amplitude` and `phase` finite; each lens `0 < aperture < radius`;
//! - at most [`MAX_OBJECTS`] objects, names non-empty, unique and without control
//!   characters; `scale` > 0; `albedo` and `tiles.grout` in [0, 1] (reflectances);
//!   `tiles.size` > 0, `tiles.grout_width` in [0, size); shapes of non-zero size, a
//!   pool's `rim` and `deck` >= 0 (a rim below the water would leave the deck under it),
//!   a teapot's `tessellation` in 1..=64, an OBJ `path` non-empty, without control
//!   characters.

use std::fmt;

use glam::{Vec2, Vec3};

use super::{MAX_OBJECTS, SceneDesc, Shape};

/// Largest magnitude of a coordinate or a length, metres (the camera sees 100 m at most).
pub const MAX_LENGTH: f32 = 1000.0;
/// Largest magnitude of any other number (intensities, colours of light, absorption,
/// angles, direction components): keeps products of two fields finite in `f32`.
pub const MAX_VALUE: f32 = 1e6;
/// Shortest wavelength of a wave, metres: keeps its wavenumber and slope finite.
pub const MIN_WAVELENGTH: f32 = 1e-3;
/// Least distance between the camera's eye and its target, metres.
pub const MIN_VIEW_DISTANCE: f32 = 1e-3;
/// Largest index of refraction water / air the scene accepts.
pub const MAX_ETA: f32 = 3.0;
/// Most quads per side of each teapot patch.
pub const MAX_TESSELLATION: u32 = 64;

/// One step of a field's path: a key of a table or an index into an array.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Step {
    Key(&'static str),
    Index(usize),
}

/// Where a field sits in the scene file, e.g. `water.waves[0].wavelength`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FieldPath(pub Vec<Step>);

impl FieldPath {
    fn key(&self, key: &'static str) -> FieldPath {
        let mut p = self.clone();
        p.0.push(Step::Key(key));
        p
    }

    fn index(&self, i: usize) -> FieldPath {
        let mut p = self.clone();
        p.0.push(Step::Index(i));
        p
    }

    /// Line (from 1) of the field in `text`, or of the header of the innermost table
    /// that holds it where the field is absent (a default); `None` where `text` does not
    /// parse.
    pub fn line_in(&self, text: &str) -> Option<usize> {
        let root = toml::de::DeTable::parse(text).ok()?;
        let mut span = root.span();
        let mut table = Some(root.get_ref());
        let mut array = None;
        for step in &self.0 {
            let next = match step {
                Step::Key(k) => table.and_then(|t| t.get(*k)),
                Step::Index(i) => array.and_then(|a: &toml::de::DeArray| a.get(*i)),
            };
            let Some(next) = next else { break };
            span = next.span();
            table = next.get_ref().as_table();
            array = next.get_ref().as_array();
        }
        let start = span.start.min(text.len());
        Some(
            text.as_bytes()[..start]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1,
        )
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, step) in self.0.iter().enumerate() {
            match step {
                Step::Key(k) if i == 0 => write!(f, "{k}")?,
                Step::Key(k) => write!(f, ".{k}")?,
                Step::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

/// A field out of its range: `camera.fov_y_deg must be in (0, 180), got 0`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Invalid {
    pub field: FieldPath,
    /// What is wrong, after the field's name: `must be in (0, 180), got 0`.
    pub reason: String,
}

impl Invalid {
    /// The message with the file and line in front: `scene.toml:14: camera.fov_y_deg
    /// must be in (0, 180), got 0`; `what` names the file, `text` is its content.
    pub fn located(&self, text: &str, what: &str) -> String {
        match self.field.line_in(text) {
            Some(line) => format!("{what}:{line}: {self}"),
            None => format!("{what}: {self}"),
        }
    }
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.field, self.reason)
    }
}

impl std::error::Error for Invalid {}

/// An interval of accepted values; every one of them is finite.
#[derive(Clone, Copy, Debug)]
struct Range {
    lo: f32,
    lo_open: bool,
    hi: f32,
    hi_open: bool,
}

impl Range {
    const fn closed(lo: f32, hi: f32) -> Range {
        Range {
            lo,
            lo_open: false,
            hi,
            hi_open: false,
        }
    }

    const fn open(lo: f32, hi: f32) -> Range {
        Range {
            lo,
            lo_open: true,
            hi,
            hi_open: true,
        }
    }

    /// `(lo, hi]`.
    const fn above(lo: f32, hi: f32) -> Range {
        Range {
            lo,
            lo_open: true,
            hi,
            hi_open: false,
        }
    }

    fn contains(&self, x: f32) -> bool {
        x.is_finite()
            && if self.lo_open {
                x > self.lo
            } else {
                x >= self.lo
            }
            && if self.hi_open {
                x < self.hi
            } else {
                x <= self.hi
            }
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}{}, {}{}",
            if self.lo_open { '(' } else { '[' },
            Num(self.lo),
            Num(self.hi),
            if self.hi_open { ')' } else { ']' }
        )
    }
}

/// A number as a person writes it: `0`, `0.25`, `1e30`, `NaN`.
struct Num(f32);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x.is_finite() && x != 0.0 && !(1e-4..1e6).contains(&x.abs()) {
            write!(f, "{x:e}")
        } else {
            write!(f, "{x}")
        }
    }
}

/// A list of numbers: `[0.5, -1, 0.2]`.
struct Nums<'a>(&'a [f32]);

impl fmt::Display for Nums<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[")?;
        for (i, x) in self.0.iter().enumerate() {
            if i > 0 {
                write!(f, ", ")?;
            }
            write!(f, "{}", Num(*x))?;
        }
        write!(f, "]")
    }
}

type Checked = Result<(), Invalid>;

fn fail(field: FieldPath, reason: impl Into<String>) -> Checked {
    Err(Invalid {
        field,
        reason: reason.into(),
    })
}

/// A number inside `range`.
fn number(field: FieldPath, x: f32, range: Range) -> Checked {
    if range.contains(x) {
        Ok(())
    } else if x.is_finite() {
        fail(field, format!("must be in {range}, got {}", Num(x)))
    } else {
        fail(
            field,
            format!("must be a finite number in {range}, got {}", Num(x)),
        )
    }
}

/// Every component of a vector inside `range`.
fn each(field: FieldPath, xs: &[f32], range: Range) -> Checked {
    if xs.iter().all(|x| range.contains(*x)) {
        Ok(())
    } else if xs.iter().all(|x| x.is_finite()) {
        fail(
            field,
            format!("must have every component in {range}, got {}", Nums(xs)),
        )
    } else {
        fail(
            field,
            format!(
                "must have every component a finite number in {range}, got {}",
                Nums(xs)
            ),
        )
    }
}

/// Any coordinate or signed length.
const COORDINATE: Range = Range::closed(-MAX_LENGTH, MAX_LENGTH);
/// A size: greater than zero.
const SIZE: Range = Range::above(0.0, MAX_LENGTH);
/// A length that may be zero.
const NON_NEGATIVE_LENGTH: Range = Range::closed(0.0, MAX_LENGTH);
/// An intensity, a colour of light, an absorption coefficient.
const NON_NEGATIVE: Range = Range::closed(0.0, MAX_VALUE);
/// Any other signed number: a direction's component, an angle.
const SIGNED: Range = Range::closed(-MAX_VALUE, MAX_VALUE);
/// A reflectance.
const REFLECTANCE: Range = Range::closed(0.0, 1.0);

/// Checks every field of `desc`; the first one out of range is the error.
pub fn validate(desc: &SceneDesc) -> Checked {
    camera(desc)?;
    light(desc)?;
    water(desc)?;
    objects(desc)
}

fn camera(desc: &SceneDesc) -> Checked {
    let c = &desc.camera;
    let at = FieldPath::default().key("camera");
    each(at.key("eye"), &c.eye, COORDINATE)?;
    if c.eye[1] <= 0.0 {
        return fail(
            at.key("eye"),
            format!("must be above the water (y > 0), got {}", Nums(&c.eye)),
        );
    }
    each(at.key("target"), &c.target, COORDINATE)?;
    let distance = (Vec3::from(c.target) - Vec3::from(c.eye)).length();
    if distance < MIN_VIEW_DISTANCE {
        return fail(
            at.key("target"),
            format!(
                "must be at least {} m from camera.eye, got {} (eye {})",
                Num(MIN_VIEW_DISTANCE),
                Nums(&c.target),
                Nums(&c.eye)
            ),
        );
    }
    number(at.key("fov_y_deg"), c.fov_y_deg, Range::open(0.0, 180.0))
}

fn light(desc: &SceneDesc) -> Checked {
    let l = &desc.light;
    let at = FieldPath::default().key("light");
    each(at.key("direction"), &l.direction, SIGNED)?;
    let d = Vec3::from(l.direction);
    if d.length() < 1e-6 || d.normalize().y > -1e-3 {
        return fail(
            at.key("direction"),
            format!(
                "must point down into the water (negative y), got {}",
                Nums(&l.direction)
            ),
        );
    }
    number(at.key("irradiance"), l.irradiance, NON_NEGATIVE)?;
    number(at.key("ambient"), l.ambient, NON_NEGATIVE)?;
    each(at.key("sky"), &l.sky, NON_NEGATIVE)
}

fn water(desc: &SceneDesc) -> Checked {
    let w = &desc.water;
    let at = FieldPath::default().key("water");
    each(at.key("size"), &w.size, SIZE)?;
    number(at.key("eta"), w.eta, Range::above(1.0, MAX_ETA))?;
    each(at.key("absorption"), &w.absorption, NON_NEGATIVE)?;
    each(at.key("deep"), &w.deep, NON_NEGATIVE)?;
    for (i, wave) in w.waves.iter().enumerate() {
        let at = at.key("waves").index(i);
        number(at.key("amplitude"), wave.amplitude, COORDINATE)?;
        number(
            at.key("wavelength"),
            wave.wavelength,
            Range::closed(MIN_WAVELENGTH, MAX_LENGTH),
        )?;
        each(at.key("direction"), &wave.direction, SIGNED)?;
        if Vec2::from(wave.direction).length() < 1e-6 {
            return fail(
                at.key("direction"),
                format!("must not be zero, got {}", Nums(&wave.direction)),
            );
        }
        if let Some(speed) = wave.speed {
            number(at.key("speed"), speed, COORDINATE)?;
        }
        number(at.key("phase"), wave.phase, SIGNED)?;
    }
    for (i, lens) in w.lenses.iter().enumerate() {
        let at = at.key("lenses").index(i);
        each(at.key("center"), &lens.center, COORDINATE)?;
        number(at.key("radius"), lens.radius, SIZE)?;
        if !(lens.aperture.is_finite() && lens.aperture > 0.0 && lens.aperture < lens.radius) {
            return fail(
                at.key("aperture"),
                format!(
                    "must be in (0, radius = {}), got {}",
                    Num(lens.radius),
                    Num(lens.aperture)
                ),
            );
        }
    }
    Ok(())
}

fn objects(desc: &SceneDesc) -> Checked {
    let at = FieldPath::default().key("objects");
    if desc.objects.len() > MAX_OBJECTS {
        return fail(
            at,
            format!(
                "must hold at most {MAX_OBJECTS} objects, got {}",
                desc.objects.len()
            ),
        );
    }
    for (i, o) in desc.objects.iter().enumerate() {
        let at = at.index(i);
        if o.name.trim().is_empty() {
            return fail(at.key("name"), "must not be empty");
        }
        if o.name.chars().any(char::is_control) {
            return fail(
                at.key("name"),
                format!("must not hold control characters, got {:?}", o.name),
            );
        }
        if let Some(first) = desc.objects[..i].iter().position(|p| p.name == o.name) {
            return fail(
                at.key("name"),
                format!("must be unique, {:?} is also objects[{first}].name", o.name),
            );
        }
        // A pool's walls are named after it: no other object may take those names.
        for (j, other) in desc.objects.iter().enumerate().filter(|&(j, _)| j != i) {
            if let Some(part) = other
                .part_names()
                .into_iter()
                .skip(1)
                .find(|p| *p == o.name)
            {
                return fail(
                    at.key("name"),
                    format!("must differ from {part:?}, a wall of objects[{j}]"),
                );
            }
        }
        shape(&at.key("shape"), &o.shape)?;
        each(at.key("position"), &o.position, COORDINATE)?;
        number(at.key("scale"), o.scale, SIZE)?;
        number(at.key("rotate_y_deg"), o.rotate_y_deg, SIGNED)?;
        each(at.key("albedo"), &o.albedo, REFLECTANCE)?;
        if let Some(t) = &o.tiles {
            let at = at.key("tiles");
            number(at.key("size"), t.size, SIZE)?;
            if !(t.grout_width.is_finite() && t.grout_width >= 0.0 && t.grout_width < t.size) {
                return fail(
                    at.key("grout_width"),
                    format!(
                        "must be in [0, size = {}), got {}",
                        Num(t.size),
                        Num(t.grout_width)
                    ),
                );
            }
            each(at.key("grout"), &t.grout, REFLECTANCE)?;
        }
    }
    Ok(())
}

fn shape(at: &FieldPath, shape: &Shape) -> Checked {
    match shape {
        Shape::Teapot { tessellation } => {
            if !(1..=MAX_TESSELLATION).contains(tessellation) {
                return fail(
                    at.key("tessellation"),
                    format!("must be in 1..={MAX_TESSELLATION}, got {tessellation}"),
                );
            }
            Ok(())
        }
        Shape::Pool {
            size,
            depth,
            rim,
            deck,
        } => {
            each(at.key("size"), size, SIZE)?;
            number(at.key("depth"), *depth, SIZE)?;
            number(at.key("rim"), *rim, NON_NEGATIVE_LENGTH)?;
            number(at.key("deck"), *deck, NON_NEGATIVE_LENGTH)
        }
        Shape::Plane { size } => each(at.key("size"), size, SIZE),
        Shape::Obj { path } => {
            if path.as_os_str().is_empty() {
                return fail(at.key("path"), "must not be empty");
            }
            if path.to_string_lossy().chars().any(char::is_control) {
                return fail(
                    at.key("path"),
                    format!("must not hold control characters, got {path:?}"),
                );
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::scene::{DEFAULT_SCENE, Scene};

    /// The default scene with `old` (which must occur once) replaced by `new`, and the
    /// line (from 1) where `new` starts.
    fn edit(old: &str, new: &str) -> (String, usize) {
        assert_eq!(DEFAULT_SCENE.matches(old).count(), 1, "{old}");
        let at = DEFAULT_SCENE.find(old).unwrap();
        let line = DEFAULT_SCENE[..at].matches('\n').count() + 1;
        (DEFAULT_SCENE.replacen(old, new, 1), line)
    }

    /// The one-line error of loading `text` as `scene.toml`.
    fn error(text: &str) -> String {
        let e = Scene::from_toml(text, Path::new("."), "scene.toml")
            .expect_err("the scene must be refused");
        let message = format!("{e:#}");
        assert!(!message.contains('\n'), "one line expected: {message}");
        message
    }

    /// Replacing `old` by `new` in the default scene is refused with a message that
    /// starts with the file, the line of the edit and `field`, and goes on with `reason`.
    #[track_caller]
    fn refused(old: &str, new: &str, field: &str, reason: &str) {
        let (text, line) = edit(old, new);
        let message = error(&text);
        let start = format!("scene.toml:{line}: {field} ");
        assert!(
            message.starts_with(&start),
            "expected {start:?}..., got {message}"
        );
        assert!(message.contains(reason), "expected {reason:?} in {message}");
    }

    #[test]
    fn the_default_scene_is_valid() {
        let desc: SceneDesc = toml::from_str(DEFAULT_SCENE).unwrap();
        validate(&desc).unwrap();
    }

    #[test]
    fn non_finite_numbers_are_refused_in_every_table() {
        refused(
            "fov_y_deg = 50.0",
            "fov_y_deg = nan",
            "camera.fov_y_deg",
            "must be a finite number in (0, 180), got NaN",
        );
        refused(
            "eye = [1.3, 3.4, 3.1]",
            "eye = [1.3, inf, 3.1]",
            "camera.eye",
            "got [1.3, inf, 3.1]",
        );
        refused(
            "irradiance = 1.0",
            "irradiance = inf",
            "light.irradiance",
            "got inf",
        );
        refused(
            "direction = [0.35, -1.0, 0.3]",
            "direction = [0.35, -nan, 0.3]",
            "light.direction",
            "finite",
        );
        refused(
            "absorption = [0.340, 0.0565, 0.00922]",
            "absorption = [0.340, nan, 0.00922]",
            "water.absorption",
            "NaN",
        );
        refused(
            "absorption = [0.340, 0.0565, 0.00922]",
            "absorption = -0.1",
            "water.absorption",
            "-0.1",
        );
        refused(
            "wavelength = 0.45",
            "wavelength = nan",
            "water.waves[1].wavelength",
            "got NaN",
        );
        refused(
            "amplitude = 0.008",
            "amplitude = -inf",
            "water.waves[1].amplitude",
            "got -inf",
        );
        refused(
            "phase = 4.0",
            "phase = inf",
            "water.waves[3].phase",
            "got inf",
        );
        refused("scale = 0.24", "scale = nan", "objects[1].scale", "got NaN");
        refused(
            "position = [0.25, -1.5, -0.3]",
            "position = [0.25, -1.5, 1e30]",
            "objects[1].position",
            "got [0.25, -1.5, 1e30]",
        );
        refused(
            "depth = 1.5",
            "depth = inf",
            "objects[0].shape.depth",
            "got inf",
        );
        refused(
            "grout_width = 0.012",
            "grout_width = nan",
            "objects[0].tiles.grout_width",
            "got NaN",
        );
    }

    #[test]
    fn the_field_of_view_must_be_inside_0_to_180_degrees() {
        for bad in ["0.0", "-10.0", "180.0", "1e9"] {
            refused(
                "fov_y_deg = 50.0",
                &format!("fov_y_deg = {bad}"),
                "camera.fov_y_deg",
                "must be in (0, 180), got ",
            );
        }
        let (text, line) = edit("fov_y_deg = 50.0", "fov_y_deg = 0");
        assert_eq!(
            error(&text),
            format!("scene.toml:{line}: camera.fov_y_deg must be in (0, 180), got 0")
        );
    }

    #[test]
    fn the_eye_must_not_sit_on_the_target_nor_under_the_water() {
        refused(
            "target = [-0.1, -1.3, -0.3]",
            "target = [1.3, 3.4, 3.1]",
            "camera.target",
            "from camera.eye",
        );
        refused(
            "target = [-0.1, -1.3, -0.3]",
            "target = [1.3, 3.4000001, 3.1]",
            "camera.target",
            "from camera.eye",
        );
        refused(
            "eye = [1.3, 3.4, 3.1]",
            "eye = [1.3, -0.1, 3.1]",
            "camera.eye",
            "above the water",
        );
    }

    #[test]
    fn negative_or_zero_scales_are_refused() {
        for bad in ["0.0", "-0.24"] {
            refused(
                "scale = 0.24",
                &format!("scale = {bad}"),
                "objects[1].scale",
                "must be in (0, 1000]",
            );
        }
    }

    #[test]
    fn negative_light_and_colours_are_refused() {
        refused(
            "irradiance = 1.0",
            "irradiance = -1.0",
            "light.irradiance",
            "must be in [0, 1e6], got -1",
        );
        refused(
            "ambient = 0.12",
            "ambient = -0.1",
            "light.ambient",
            "got -0.1",
        );
        refused(
            "sky = [0.55, 0.7, 0.9]",
            "sky = [0.55, -0.7, 0.9]",
            "light.sky",
            "every component in [0, 1e6]",
        );
        refused(
            "deep = [0.02, 0.12, 0.18]",
            "deep = [-0.02, 0.12, 0.18]",
            "water.deep",
            "every component",
        );
        refused(
            "albedo = [0.85, 0.55, 0.35]",
            "albedo = [1.2, 0.55, 0.35]",
            "objects[1].albedo",
            "every component in [0, 1], got [1.2, 0.55, 0.35]",
        );
        refused(
            "grout = [0.18, 0.28, 0.36]",
            "grout = [0.18, -0.28, 0.36]",
            "objects[0].tiles.grout",
            "in [0, 1]",
        );
    }

    #[test]
    fn a_pool_rim_below_the_water_or_a_negative_deck_is_refused() {
        refused(
            "rim = 0.12",
            "rim = -0.2",
            "objects[0].shape.rim",
            "must be in [0, 1000], got -0.2",
        );
        refused(
            "deck = 0.4",
            "deck = -0.1",
            "objects[0].shape.deck",
            "got -0.1",
        );
    }

    #[test]
    fn zero_size_shapes_and_tiles_are_refused() {
        refused(
            "size = [4.0, 4.0], depth",
            "size = [0.0, 4.0], depth",
            "objects[0].shape.size",
            "every component in (0, 1000], got [0, 4]",
        );
        refused(
            "depth = 1.5",
            "depth = 0.0",
            "objects[0].shape.depth",
            "got 0",
        );
        refused(
            "shape = { kind = \"teapot\", tessellation = 8 }",
            "shape = { kind = \"plane\", size = [1.0, -1.0] }",
            "objects[1].shape.size",
            "got [1, -1]",
        );
        refused(
            "shape = { kind = \"teapot\", tessellation = 8 }",
            "shape = { kind = \"teapot\", tessellation = 0 }",
            "objects[1].shape.tessellation",
            "1..=64",
        );
        refused(
            "tiles = { size = 0.25,",
            "tiles = { size = 0.0,",
            "objects[0].tiles.size",
            "got 0",
        );
        refused(
            "grout_width = 0.012",
            "grout_width = 0.25",
            "objects[0].tiles.grout_width",
            "must be in [0, size = 0.25), got 0.25",
        );
        refused(
            "size = [4.0, 4.0]\n",
            "size = [4.0, 0.0]\n",
            "water.size",
            "got [4, 0]",
        );
    }

    #[test]
    fn waves_lenses_and_the_water_are_checked() {
        refused(
            "wavelength = 0.62",
            "wavelength = 0.0",
            "water.waves[0].wavelength",
            "must be in [0.001, 1000], got 0",
        );
        refused(
            "direction = [1.0, 0.35]",
            "direction = [0.0, 0.0]",
            "water.waves[0].direction",
            "must not be zero",
        );
        refused(
            "phase = 1.3",
            "speed = nan\nphase = 1.3",
            "water.waves[1].speed",
            "got NaN",
        );
        refused("eta = 1.333", "eta = 1.0", "water.eta", "(1, 3], got 1");
        refused("eta = 1.333", "eta = 4.0", "water.eta", "got 4");
        refused(
            "fresnel = true",
            "lenses = [{ center = [0.0, 0.0], radius = 0.2, aperture = 0.3 }]\nfresnel = true",
            "water.lenses[0].aperture",
            "must be in (0, radius = 0.2), got 0.3",
        );
        refused(
            "fresnel = true",
            "lenses = [{ center = [nan, 0.0], radius = 0.2, aperture = 0.1 }]\nfresnel = true",
            "water.lenses[0].center",
            "finite",
        );
    }

    #[test]
    fn object_names_must_be_non_empty_and_unique() {
        refused(
            "name = \"teapot\"",
            "name = \"pool\"",
            "objects[1].name",
            "must be unique, \"pool\" is also objects[0].name",
        );
        refused(
            "name = \"teapot\"",
            "name = \" \"",
            "objects[1].name",
            "must not be empty",
        );
        refused(
            "name = \"teapot\"",
            "name = \"tea\\npot\"",
            "objects[1].name",
            "control characters",
        );
    }

    #[test]
    fn too_many_objects_point_at_the_first_objects_table() {
        let mut text = DEFAULT_SCENE.to_string();
        for i in 0..MAX_OBJECTS {
            text.push_str(&format!(
                "\n[[objects]]\nname = \"plane {i}\"\nshape = {{ kind = \"plane\", size = [1.0, 1.0] }}\nalbedo = [0.5, 0.5, 0.5]\n"
            ));
        }
        let first = DEFAULT_SCENE[..DEFAULT_SCENE.find("[[objects]]").unwrap()]
            .matches('\n')
            .count()
            + 1;
        let message = error(&text);
        assert!(
            message.starts_with(&format!("scene.toml:{first}: objects must hold at most 8")),
            "{message}"
        );
    }

    #[test]
    fn an_absent_field_points_at_its_table_header() {
        let text = "# a scene\n\n[camera]\neye = [0.0, 1.0, 0.0]\n\n[[objects]]\nname = \"a\"\n\n[[objects]]\nname = \"b\"\nshape = { kind = \"pool\" }\n";
        let field = |steps: Vec<Step>| FieldPath(steps);
        use Step::{Index, Key};
        assert_eq!(
            field(vec![Key("camera"), Key("fov_y_deg")]).line_in(text),
            Some(3)
        );
        assert_eq!(
            field(vec![Key("camera"), Key("eye")]).line_in(text),
            Some(4)
        );
        assert_eq!(
            field(vec![Key("objects"), Index(1), Key("scale")]).line_in(text),
            Some(9)
        );
        assert_eq!(
            field(vec![Key("objects"), Index(1), Key("shape"), Key("rim")]).line_in(text),
            Some(11)
        );
        assert_eq!(field(vec![Key("light"), Key("sky")]).line_in(text), Some(1));
        assert_eq!(field(vec![Key("camera")]).line_in("camera = ["), None);
    }

    #[test]
    fn multi_line_values_point_at_their_first_line_and_the_default_scene_is_named() {
        let (text, line) = edit(
            "eye = [1.3, 3.4, 3.1]",
            "eye = [\n  1.3,\n  nan,\n  3.1,\n]",
        );
        assert!(error(&text).starts_with(&format!("scene.toml:{line}: camera.eye ")));
        let mut desc: SceneDesc = toml::from_str(DEFAULT_SCENE).unwrap();
        desc.camera.fov_y_deg = 0.0;
        let e = validate(&desc).unwrap_err();
        let line = DEFAULT_SCENE[..DEFAULT_SCENE.find("fov_y_deg = 50.0").unwrap()]
            .matches('\n')
            .count()
            + 1;
        assert_eq!(
            e.located(DEFAULT_SCENE, "the default scene"),
            format!("the default scene:{line}: camera.fov_y_deg must be in (0, 180), got 0")
        );
    }

    #[test]
    fn scenes_built_in_code_are_checked_and_name_the_field_without_a_line() {
        let mut desc = Scene::default_scene().unwrap().desc;
        desc.objects[1].scale = -1.0;
        let e = Scene::from_desc(desc, Path::new(".")).unwrap_err();
        assert_eq!(
            format!("{e:#}"),
            "invalid scene: objects[1].scale must be in (0, 1000], got -1"
        );
        let mut desc = Scene::default_scene().unwrap().desc;
        desc.camera.target = desc.camera.eye;
        let e = Scene::from_desc(desc, Path::new(".")).unwrap_err();
        assert!(
            format!("{e:#}").contains("camera.target must be at least"),
            "{e:#}"
        );
    }
}
