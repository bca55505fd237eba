//! Scenes: what is in the pool, where the sun and the camera are, how the water moves.
//!
//! A scene is a TOML file (see `assets/default.toml`, embedded in the binary as the
//! default). Loading builds every object's mesh in world space once; the water surface
//! is evaluated per frame from its waves. Materials stay as small as the paper needs: a
//! constant albedo, optionally tiled (the pool's tiles are procedural, no texture files).

pub mod mesh;
pub mod teapot;
pub mod water;

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

pub use mesh::{Aabb, Mesh};
pub use water::{Lens, Surface, Wave};

/// The default scene's text, embedded so that `caustics render` needs no file.
pub const DEFAULT_SCENE: &str = include_str!("../../assets/default.toml");

/// Most underwater objects one scene may hold (the shaders index fixed-size arrays).
pub const MAX_OBJECTS: usize = 8;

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
    /// Colour of the sky, seen in Fresnel reflections and where no object is hit.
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
    /// Absorption coefficient `K`, 1/m (paper eq. 2).
    #[serde(default)]
    pub absorption: f32,
    /// Fresnel transmittance of sunlight and reflection of the sky for eye rays. The
    /// paper's model has neither (`false`).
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

/// Finite and greater than zero (false for NaN).
fn positive(x: f32) -> bool {
    x.is_finite() && x > 0.0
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
fn default_deep() -> [f32; 3] {
    [0.02, 0.12, 0.18]
}
fn default_tessellation() -> u32 {
    8
}

/// An object ready to render: its mesh in world space and its material.
#[derive(Clone, Debug)]
pub struct Object {
    pub name: String,
    pub mesh: Mesh,
    pub albedo: Vec3,
    pub tiles: Option<Tiles>,
}

/// A loaded scene.
#[derive(Clone, Debug)]
pub struct Scene {
    pub desc: SceneDesc,
    pub objects: Vec<Object>,
    pub surface: Surface,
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
    pub fn from_toml(text: &str, dir: &Path, what: &str) -> anyhow::Result<Scene> {
        let desc: SceneDesc = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
                .unwrap_or(1);
            anyhow::anyhow!(
                "malformed scene file {what}, line {line}: {}",
                e.message().trim()
            )
        })?;
        Self::from_desc(desc, dir).with_context(|| format!("invalid scene {what}"))
    }

    pub fn from_desc(desc: SceneDesc, dir: &Path) -> anyhow::Result<Scene> {
        let l = Vec3::from(desc.light.direction);
        if !l.is_finite() || l.length() < 1e-6 || l.normalize().y > -1e-3 {
            bail!("light.direction must point down into the water (negative y), got {l}");
        }
        if !positive(desc.water.eta - 1.0) {
            bail!("water.eta must be greater than 1, got {}", desc.water.eta);
        }
        if desc.water.absorption < 0.0 {
            bail!("water.absorption must not be negative");
        }
        if desc.water.size.iter().any(|s| !positive(*s)) {
            bail!("water.size must be positive");
        }
        if desc
            .water
            .waves
            .iter()
            .any(|w| !positive(w.wavelength) || !w.amplitude.is_finite())
        {
            bail!("every wave needs a positive wavelength and a finite amplitude");
        }
        if desc
            .water
            .lenses
            .iter()
            .any(|l| !positive(l.aperture) || !positive(l.radius - l.aperture))
        {
            bail!("every lens needs 0 < aperture < radius");
        }
        if Vec3::from(desc.camera.eye).y <= 0.0 {
            bail!("the camera must be above the water (camera.eye y > 0)");
        }
        if desc.objects.len() > MAX_OBJECTS {
            bail!(
                "a scene holds at most {MAX_OBJECTS} objects, this one has {}",
                desc.objects.len()
            );
        }
        let mut objects = Vec::with_capacity(desc.objects.len());
        for o in &desc.objects {
            let local = match &o.shape {
                Shape::Teapot { tessellation } => {
                    if *tessellation == 0 || *tessellation > 64 {
                        bail!(
                            "object {}: teapot tessellation must be within 1..=64",
                            o.name
                        );
                    }
                    teapot::default_teapot(*tessellation)
                }
                Shape::Pool {
                    size,
                    depth,
                    rim,
                    deck,
                } => {
                    if size.iter().any(|s| !positive(*s)) || !positive(*depth) {
                        bail!("object {}: pool size and depth must be positive", o.name);
                    }
                    Mesh::pool(*size, *depth, *rim, *deck)
                }
                Shape::Plane { size } => {
                    if size.iter().any(|s| !positive(*s)) {
                        bail!("object {}: plane size must be positive", o.name);
                    }
                    Mesh::plane(*size, 8)
                }
                Shape::Obj { path } => {
                    Mesh::load_obj(&dir.join(path)).with_context(|| format!("object {}", o.name))?
                }
            };
            let transform = Mat4::from_translation(Vec3::from(o.position))
                * Mat4::from_rotation_y(o.rotate_y_deg.to_radians())
                * Mat4::from_scale(Vec3::splat(o.scale));
            objects.push(Object {
                name: o.name.clone(),
                mesh: local.transformed(transform),
                albedo: Vec3::from(o.albedo),
                tiles: o.tiles,
            });
        }
        let surface = Surface {
            size: desc.water.size,
            waves: desc.water.waves.clone(),
            lenses: desc.water.lenses.clone(),
        };
        Ok(Scene {
            desc,
            objects,
            surface,
        })
    }

    /// Unit direction the light travels, `L` (`L.y < 0`).
    pub fn light_dir(&self) -> Vec3 {
        Vec3::from(self.desc.light.direction).normalize()
    }

    pub fn camera(&self, width: u32, height: u32) -> Camera {
        let c = &self.desc.camera;
        let eye = Vec3::from(c.eye);
        let target = Vec3::from(c.target);
        let forward = (target - eye).normalize_or(Vec3::NEG_Y);
        // Looking straight down, "up" on screen is -z (the far side of the pool).
        let up = if forward.cross(Vec3::Y).length() < 1e-4 {
            Vec3::NEG_Z
        } else {
            Vec3::Y
        };
        let view = Mat4::look_at_rh(eye, target, up);
        let mut proj = Mat4::perspective_rh(
            c.fov_y_deg.to_radians(),
            width as f32 / height.max(1) as f32,
            0.05,
            100.0,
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
        assert_eq!(names, ["pool", "teapot"]);
        let teapot = s.objects[1].mesh.bounds().unwrap();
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
}
