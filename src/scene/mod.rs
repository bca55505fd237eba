//! Scenes: what is in the pool, where the sun and the camera are, how the water moves.
//!
//! A scene is a TOML file (see `assets/default.toml`, embedded in the binary as the
//! default). Loading builds every object's mesh in world space once; the water surface
//! is evaluated per frame from its waves. Materials stay as small as the paper needs: a
//! constant albedo, optionally tiled (the pool's tiles are procedural, no texture files).

pub mod mesh;
pub mod teapot;
pub mod validate;
pub mod water;

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use glam::{Mat4, Vec3, Vec4};
use serde::{Deserialize, Serialize};

pub use mesh::{Aabb, Mesh};
pub use water::{Lens, Surface, Wave};

/// The default scene's text, embedded so that `caustics render` needs no file.
pub const DEFAULT_SCENE: &str = include_str!("../../assets/default.toml");

/// The camera's near plane, and its far plane unless the scene reaches further
/// ([`Scene::far_plane`]), metres.
pub const NEAR_PLANE: f32 = 0.05;
pub const FAR_PLANE: f32 = 100.0;

/// Most underwater objects one scene may hold (the shaders index fixed-size arrays).
pub use crate::gpu_shared::MAX_OBJECTS;

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    pub camera: CameraDesc,
    pub light: LightDesc,
    pub water: WaterDesc,
    #[serde(default)]
    pub objects: Vec<ObjectDesc>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    pub eye: [f32; 3],
    pub target: [f32; 3],
    /// Vertical field of view, degrees.
    #[serde(default = "default_fov")]
    pub fov_y_deg: f32,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LightDesc {
    /// Direction the sunlight travels (from the sun into the scene); must point down.
    pub direction: [f32; 3],
    /// `E0`: irradiance on a plane perpendicular to the light.
    #[serde(default = "one")]
    pub irradiance: f32,
    /// Ambient intensity `I_a` relative to `E0`, multiplied by each surface's albedo.
    #[serde(default = "default_ambient")]
    pub ambient: f32,
    /// Colour of the sky overhead (`optics::sky_radiance` makes it paler toward the
    /// horizon and brighter toward the sun), seen in the water's reflection and where
    /// no object is hit.
    #[serde(default = "default_sky")]
    pub sky: [f32; 3],
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WaterDesc {
    /// Width and length of the water surface (the pool's opening), metres.
    pub size: [f32; 2],
    /// Relative index of refraction water / air.
    #[serde(default = "default_eta")]
    pub eta: f32,
    /// Absorption coefficients `K` of the red, green and blue light, 1/m (paper eq. 2
    /// has one); one number in a scene file is grey water. Absent: pure water's
    /// ([`PURE_WATER_ABSORPTION`]).
    #[serde(default = "default_absorption", deserialize_with = "one_or_three")]
    pub absorption: [f32; 3],
    /// Fresnel transmittance of sunlight into the water (the paper's model has none,
    /// `false`). Eye rays are split by Fresnel's reflectance with reflection on; without
    /// it, `true` mixes in the sky colour by it.
    #[serde(default)]
    pub fresnel: bool,
    /// Colour of water where an eye ray meets no object.
    #[serde(default = "default_deep")]
    pub deep: [f32; 3],
    #[serde(default)]
    pub waves: Vec<Wave>,
    /// Still spherical caps on the surface, lenses of known focus (tests use them).
    #[serde(default)]
    pub lenses: Vec<Lens>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    pub name: String,
    pub shape: Shape,
    #[serde(default)]
    pub position: [f32; 3],
    #[serde(default = "one")]
    pub scale: f32,
    #[serde(default)]
    pub rotate_y_deg: f32,
    pub albedo: [f32; 3],
    #[serde(default)]
    pub tiles: Option<Tiles>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Shape {
    /// Newell's teapot, each patch split into `tessellation x tessellation` quads.
    Teapot {
        #[serde(default = "default_tessellation")]
        tessellation: u32,
    },
    /// An open pool: floor, inward walls, a deck around the opening.
    Pool {
        size: [f32; 2],
        depth: f32,
        #[serde(default)]
        rim: f32,
        #[serde(default)]
        deck: f32,
    },
    /// A flat rectangle facing up.
    Plane { size: [f32; 2] },
    /// A Wavefront OBJ file, relative to the scene file.
    Obj { path: PathBuf },
}

/// Grout lines of a tiled surface, in world space.
#[derive(Clone, Copy, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Tiles {
    pub size: f32,
    pub grout_width: f32,
    pub grout: [f32; 3],
}

/// A parser's message on one line: its lines joined with "; ".
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

fn default_fov() -> f32 {
    50.0
}
fn one() -> f32 {
    1.0
}
fn default_ambient() -> f32 {
    0.12
}
fn default_sky() -> [f32; 3] {
    [0.55, 0.7, 0.9]
}
fn default_eta() -> f32 {
    1.333
}
/// Pure water's absorption coefficients, 1/m, at 650, 550 and 450 nm for red, green and
/// blue: Pope and Fry, "Absorption spectrum (380-700 nm) of pure water. II. Integrating
/// cavity measurements", Applied Optics 36 (1997), table 3.
pub const PURE_WATER_ABSORPTION: [f32; 3] = [0.340, 0.0565, 0.00922];

fn default_absorption() -> [f32; 3] {
    PURE_WATER_ABSORPTION
}

/// A number (grey) or a list of three.
fn one_or_three<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f32; 3], D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum OneOrThree {
        One(f32),
        Three([f32; 3]),
    }
    match OneOrThree::deserialize(d) {
        Ok(OneOrThree::One(k)) => Ok([k; 3]),
        Ok(OneOrThree::Three(k)) => Ok(k),
        Err(_) => Err(serde::de::Error::custom(
            "expected one number (grey water) or three (red, green, blue)",
        )),
    }
}

impl WaterDesc {
    /// The absorption the caustic maps carry along each beam: green's (the renderer
    /// turns it into red's and blue's, `eq4` in `glsl/common.glsl`).
    pub fn map_absorption(&self) -> f32 {
        self.absorption[1]
    }
}

fn default_deep() -> [f32; 3] {
    [0.02, 0.12, 0.18]
}
fn default_tessellation() -> u32 {
    8
}

impl ObjectDesc {
    /// The names of the objects this one is rendered as, each with its own texture frame:
    /// its own name, and for a pool `"{name} wall {side}"` for each wall
    /// ([`Mesh::pool_parts`]).
    pub fn part_names(&self) -> Vec<String> {
        self.names_as_drawn(true)
    }

    /// [`ObjectDesc::part_names`], or the object's own name alone where `split_pools` is
    /// off.
    fn names_as_drawn(&self, split_pools: bool) -> Vec<String> {
        let mut names = vec![self.name.clone()];
        if let (Shape::Pool { .. }, true) = (&self.shape, split_pools) {
            names.extend(
                Mesh::POOL_WALLS
                    .iter()
                    .map(|side| format!("{} wall {side}", self.name)),
            );
        }
        names
    }
}

/// An object ready to render: its mesh in world space and its material.
#[derive(Clone, Debug)]
pub struct Object {
    pub name: String,
    pub mesh: Mesh,
    pub albedo: Vec3,
    pub tiles: Option<Tiles>,
    /// The plane `n . p + d = 0` (`n` unit, facing the mesh's normals) that holds every
    /// surface of the object under the water, where one does: the camera pass then meets
    /// it exactly, without marching.
    pub plane: Option<Vec4>,
}

/// The plane that holds every triangle of `mesh` lying wholly at or below `clip`, if
/// there are such triangles and one plane holds them (to 1e-5 of their extent).
fn plane_below(mesh: &Mesh, clip: f32) -> Option<Vec4> {
    let below: Vec<&[u32]> = mesh
        .indices
        .chunks_exact(3)
        .filter(|t| t.iter().all(|&i| mesh.positions[i as usize].y <= clip))
        .collect();
    let at = |i: u32| mesh.positions[i as usize];
    // The area-weighted normal: each triangle's cross product, turned to its normals' side.
    let n = below
        .iter()
        .map(|t| {
            let c = (at(t[1]) - at(t[0])).cross(at(t[2]) - at(t[0]));
            let facing = mesh
                .normals
                .get(t[0] as usize)
                .map_or(1.0, |n| c.dot(*n).signum());
            c * facing
        })
        .sum::<Vec3>()
        .try_normalize()?;
    let points = || below.iter().flat_map(|t| t.iter().map(|&i| at(i)));
    let d = -points().map(|p| n.dot(p)).sum::<f32>() / (3 * below.len()) as f32;
    let (lo, hi) = points().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), p| (lo.min(p), hi.max(p)));
    let tolerance = 1e-5 * (hi - lo).max_element().max(1.0);
    points()
        .all(|p| (n.dot(p) + d).abs() <= tolerance)
        .then(|| n.extend(d))
}

/// A loaded scene.
#[derive(Clone, Debug)]
pub struct Scene {
    pub desc: SceneDesc,
    pub objects: Vec<Object>,
    pub surface: Surface,
    /// The highest point of any object (minus infinity without objects): how far up the
    /// water's reflected rays can meet anything.
    pub highest_point: f32,
    /// The box around every object (none without objects), for the far plane.
    pub object_bounds: Option<Aabb>,
}

/// The camera, resolved for one output size.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub eye: Vec3,
    pub view: Mat4,
    pub proj: Mat4,
}

impl Scene {
    /// The embedded default scene: a tiled pool and a teapot under moving water.
    pub fn default_scene() -> anyhow::Result<Scene> {
        Self::from_toml(DEFAULT_SCENE, Path::new("."), "the default scene")
    }

    pub fn load(path: &Path) -> anyhow::Result<Scene> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read scene file {}", path.display()))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::from_toml(&text, dir, &path.display().to_string())
    }

    /// Parses a scene; `dir` resolves relative OBJ paths, `what` names it in errors.
    /// Every field is checked ([`validate::validate`]) before any mesh is built; an
    /// error names the file, the line and the field.
    pub fn from_toml(text: &str, dir: &Path, what: &str) -> anyhow::Result<Scene> {
        let desc: SceneDesc = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
                .unwrap_or(1);
            anyhow::anyhow!(
                "malformed scene file {what}, line {line}: {}",
                one_line(e.message())
            )
        })?;
        validate::validate(&desc).map_err(|e| anyhow::anyhow!("{}", e.located(text, what)))?;
        Self::build(desc, dir).with_context(|| format!("invalid scene {what}"))
    }

    /// A scene made in code, checked as a file is ([`validate::validate`]); an error
    /// names the field, without a line.
    pub fn from_desc(desc: SceneDesc, dir: &Path) -> anyhow::Result<Scene> {
        validate::validate(&desc).context("invalid scene")?;
        Self::build(desc, dir)
    }

    /// Builds the meshes of a checked description.
    fn build(desc: SceneDesc, dir: &Path) -> anyhow::Result<Scene> {
        let surface = Surface {
            size: desc.water.size,
            waves: desc.water.waves.clone(),
            lenses: desc.water.lenses.clone(),
        };
        // What lies above this is seen directly, never through the water.
        let clip = surface.highest() + crate::optics::WATER_CONTACT;
        // The shaders hold MAX_OBJECTS texture frames: where a pool's five do not fit,
        // pools keep one frame each (what a single frame cannot hold of the walls then
        // goes missing, README "A pool's walls have texture frames of their own").
        let frames: usize = desc.objects.iter().map(|o| o.part_names().len()).sum();
        let split_pools = frames <= MAX_OBJECTS;
        if !split_pools {
            log::warn!(
                "the scene's pools are drawn with one texture frame each: with a frame per \
                 wall they would need {frames}, at most {MAX_OBJECTS}"
            );
        }
        let mut objects = Vec::with_capacity(desc.objects.len());
        for o in &desc.objects {
            let local = match &o.shape {
                Shape::Teapot { tessellation } => vec![teapot::default_teapot(*tessellation)],
                Shape::Pool {
                    size,
                    depth,
                    rim,
                    deck,
                } if split_pools => Mesh::pool_parts(*size, *depth, *rim, *deck),
                Shape::Pool {
                    size,
                    depth,
                    rim,
                    deck,
                } => vec![Mesh::pool(*size, *depth, *rim, *deck)],
                Shape::Plane { size } => vec![Mesh::plane(*size, 8)],
                Shape::Obj { path } => vec![
                    Mesh::load_obj(&dir.join(path))
                        .with_context(|| format!("object {}", o.name))?,
                ],
            };
            let transform = Mat4::from_translation(Vec3::from(o.position))
                * Mat4::from_rotation_y(o.rotate_y_deg.to_radians())
                * Mat4::from_scale(Vec3::splat(o.scale));
            for (local, name) in local.into_iter().zip(o.names_as_drawn(split_pools)) {
                let mesh = local.transformed(transform);
                if mesh.positions.iter().any(|p| !p.is_finite()) {
                    bail!("object {name}: a vertex is not finite once scaled and placed");
                }
                objects.push(Object {
                    name,
                    plane: plane_below(&mesh, clip),
                    mesh,
                    albedo: Vec3::from(o.albedo),
                    tiles: o.tiles,
                });
            }
        }
        let object_bounds = objects
            .iter()
            .filter_map(|o| o.mesh.bounds())
            .reduce(|a, b| Aabb {
                min: a.min.min(b.min),
                max: a.max.max(b.max),
            });
        Ok(Scene {
            desc,
            objects,
            surface,
            highest_point: object_bounds.map_or(f32::NEG_INFINITY, |b| b.max.y),
            object_bounds,
        })
    }

    /// Unit direction the light travels, `L` (`L.y < 0`).
    pub fn light_dir(&self) -> Vec3 {
        Vec3::from(self.desc.light.direction).normalize()
    }

    /// The camera's up vector: y, or -z looking straight down ("up" on screen is then
    /// the far side of the pool).
    pub fn camera_up(&self) -> Vec3 {
        let c = &self.desc.camera;
        let forward = (Vec3::from(c.target) - Vec3::from(c.eye)).normalize_or(Vec3::NEG_Y);
        if forward.cross(Vec3::Y).length() < 1e-4 {
            Vec3::NEG_Z
        } else {
            Vec3::Y
        }
    }

    /// The camera's far plane: [`FAR_PLANE`], or a quarter beyond the farthest corner of
    /// the water's box (over its heights) and of the objects' bounds, where the scene
    /// reaches further from the eye: scene coordinates go to 1000 m, and a camera
    /// hundreds of metres from the water must still see it.
    pub fn far_plane(&self) -> f32 {
        let eye = Vec3::from(self.desc.camera.eye);
        let [w, l] = self.desc.water.size;
        let water = Aabb {
            min: Vec3::new(-0.5 * w, self.surface.lowest(), -0.5 * l),
            max: Vec3::new(0.5 * w, self.surface.highest(), 0.5 * l),
        };
        // A box's farthest corner from the eye: on each axis the farther of its two sides.
        let reach = |b: &Aabb| (eye - b.min).abs().max((eye - b.max).abs()).length();
        let farthest = self
            .object_bounds
            .iter()
            .map(reach)
            .fold(reach(&water), f32::max);
        FAR_PLANE.max(1.25 * farthest)
    }

    pub fn camera(&self, width: u32, height: u32) -> Camera {
        let c = &self.desc.camera;
        let eye = Vec3::from(c.eye);
        let target = Vec3::from(c.target);
        let view = Mat4::look_at_rh(eye, target, self.camera_up());
        let mut proj = Mat4::perspective_rh(
            c.fov_y_deg.to_radians(),
            width as f32 / height.max(1) as f32,
            NEAR_PLANE,
            self.far_plane(),
        );
        // Vulkan's framebuffer y points down.
        proj.y_axis.y *= -1.0;
        Camera { eye, view, proj }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_loads_with_a_pool_and_a_teapot() {
        let s = Scene::default_scene().unwrap();
        let names: Vec<_> = s.objects.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "pool",
                "pool wall zmin",
                "pool wall xmax",
                "pool wall zmax",
                "pool wall xmin",
                "teapot"
            ]
        );
        // The floor and each wall lie in one plane under the water, facing into the pool;
        // the teapot does not.
        let depth = 1.5;
        let planes = [
            Vec4::new(0.0, 1.0, 0.0, depth),
            Vec4::new(0.0, 0.0, 1.0, 2.0),
            Vec4::new(-1.0, 0.0, 0.0, 2.0),
            Vec4::new(0.0, 0.0, -1.0, 2.0),
            Vec4::new(1.0, 0.0, 0.0, 2.0),
        ];
        for (o, want) in s.objects.iter().zip(planes) {
            let got = o.plane.unwrap_or_else(|| panic!("{} is flat", o.name));
            assert!(
                (got - want).abs().max_element() < 1e-5,
                "{}: {got} != {want}",
                o.name
            );
        }
        assert!(s.objects[5].plane.is_none());
        let teapot = s.objects[5].mesh.bounds().unwrap();
        let pool = s.objects[0].mesh.bounds().unwrap();
        assert!(
            teapot.max.y < s.surface.lowest(),
            "the teapot must be under water"
        );
        assert!(
            (teapot.min.y - pool.min.y).abs() < 0.01,
            "the teapot rests on the floor"
        );
    }

    #[test]
    fn pools_keep_one_frame_where_their_walls_would_not_fit() {
        let with_stones = |n: usize| {
            let mut text = DEFAULT_SCENE.to_string();
            for i in 0..n {
                text += &format!(
                    "\n[[objects]]\nname = \"stone {i}\"\nshape = {{ kind = \"plane\", size = [0.2, 0.2] }}\nposition = [{i}.0, -1.49, 0.5]\nalbedo = [0.4, 0.4, 0.4]\n"
                );
            }
            Scene::from_toml(&text, Path::new("."), "stones.toml").unwrap()
        };
        // Pool (5), teapot and two stones: 8 frames.
        assert_eq!(with_stones(2).objects.len(), 8);
        // One stone more: the pool is drawn whole, and still holds every triangle.
        let nine = with_stones(3);
        assert_eq!(nine.objects.len(), 5);
        assert_eq!(nine.objects[0].name, "pool");
        let split = Scene::default_scene().unwrap();
        let triangles = |s: &Scene| {
            s.objects
                .iter()
                .map(|o| o.mesh.triangle_count())
                .sum::<usize>()
        };
        assert_eq!(
            nine.objects[0].mesh.triangle_count(),
            triangles(&split) - split.objects[5].mesh.triangle_count()
        );
        assert!(nine.objects[0].plane.is_none());
    }

    #[test]
    fn malformed_scenes_are_rejected_with_the_reason() {
        let err = Scene::from_toml("camera = 3", Path::new("."), "x.toml").unwrap_err();
        assert!(format!("{err:#}").contains("x.toml"), "{err:#}");
        let text = DEFAULT_SCENE.replace(
            "direction = [0.35, -1.0, 0.3]",
            "direction = [0.0, 1.0, 0.0]",
        );
        let err = Scene::from_toml(&text, Path::new("."), "up.toml").unwrap_err();
        assert!(format!("{err:#}").contains("point down"), "{err:#}");
    }

    #[test]
    fn absorption_is_one_number_or_three() {
        let with = |line: &str| {
            let text = DEFAULT_SCENE.replace("absorption = [0.340, 0.0565, 0.00922]", line);
            assert_ne!(
                text, DEFAULT_SCENE,
                "the default scene states its absorption"
            );
            Scene::from_toml(&text, Path::new("."), "k.toml")
        };
        assert_eq!(
            Scene::default_scene().unwrap().desc.water.absorption,
            PURE_WATER_ABSORPTION
        );
        assert_eq!(
            with("absorption = 0.2").unwrap().desc.water.absorption,
            [0.2; 3]
        );
        let rgb = with("absorption = [1.0, 0.5, 0.25]").unwrap();
        assert_eq!(rgb.desc.water.absorption, [1.0, 0.5, 0.25]);
        assert_eq!(rgb.desc.water.map_absorption(), 0.5);
        assert_eq!(
            with("").unwrap().desc.water.absorption,
            PURE_WATER_ABSORPTION
        );
        for bad in ["absorption = [1.0, 0.5]", "absorption = \"blue\""] {
            let err = format!("{:#}", with(bad).unwrap_err());
            assert!(
                err.contains("one number (grey water) or three"),
                "{bad}: {err}"
            );
        }
    }
}
