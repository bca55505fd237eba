//! What a frame is rendered with, apart from the scene: the caustic method, the slab
//! test, the sizes, the toggles the viewer flips, and their checks against the device.

use crate::gpu_shared::WATER_VERTEX_BYTES;
use crate::vk::{self, Context};

use super::MAX_PLANES;
use super::caustic_map::PlaneChoice;

/// How the caustic pass tests a fragment against its plane's slab (DESIGN: a fragment
/// is kept where the depth texture's value lies in plane k's slab).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SlabTest {
    /// The object pass writes each texel's slab index into stencil
    /// (`VK_EXT_shader_stencil_export`), and the caustic pass draws plane k with
    /// stencil test `== k`: rejected fragments never reach the fragment shader.
    Stencil,
    /// The caustic fragment shader reads the depth texture and discards (the paper's
    /// formulation), for devices without stencil export.
    Discard,
}

impl SlabTest {
    /// The slab test a context runs: the stencil test where it enabled stencil export.
    pub fn of(ctx: &Context) -> Self {
        if ctx.info.stencil_export {
            SlabTest::Stencil
        } else {
            SlabTest::Discard
        }
    }

    /// What a context must enable for `test` ([`vk::ContextDesc::stencil_export`]);
    /// `None` leaves the choice to the device.
    pub fn stencil_export(test: Option<SlabTest>) -> Option<bool> {
        test.map(|t| t == SlabTest::Stencil)
    }
}

/// How the caustic map finds where each beam lands (see [`caustic_map`](super::caustic_map)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The paper's: every beam meets every reference plane; a plane keeps the fragments
    /// whose depth lies in its slab.
    #[default]
    Planes,
    /// Image-space caustic mapping (Shah et al., Wallace): every water vertex's light ray
    /// is marched through the depth texture to the surface it meets first, and each water
    /// triangle is drawn at its vertices' hit points.
    ImageSpace,
}

impl Method {
    pub const ALL: [Method; 2] = [Method::Planes, Method::ImageSpace];

    /// The name the command line and the results files use.
    pub fn name(self) -> &'static str {
        match self {
            Method::Planes => "planes",
            Method::ImageSpace => "image-space",
        }
    }

    /// The other method (the viewer's M key).
    pub fn other(self) -> Method {
        match self {
            Method::Planes => Method::ImageSpace,
            Method::ImageSpace => Method::Planes,
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown method {s:?}: expected planes or image-space"))
    }
}

/// The planes method's planes as the command line gives them: `N` even planes across
/// each object's box (the paper's), or `auto`: planes fitted per object to its surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Planes {
    Even(u32),
    Auto,
}

impl Planes {
    /// With fitted planes, the samples of the camera pass's march: enough to bracket the
    /// surface that the march's last step (`on_surface` in `glsl/water.frag`) then finds.
    /// (Image-space caustic mapping's march samples the fitted planes' depths, at least
    /// this many.)
    pub const AUTO_MARCH_SAMPLES: u32 = crate::gpu_shared::AUTO_MARCH_SAMPLES;
}

impl std::fmt::Display for Planes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Planes::Even(n) => write!(f, "{n}"),
            Planes::Auto => f.write_str("auto"),
        }
    }
}

impl std::str::FromStr for Planes {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s == "auto" {
            return Ok(Planes::Auto);
        }
        match s.parse::<u32>() {
            Ok(n) if (1..=MAX_PLANES).contains(&n) => Ok(Planes::Even(n)),
            _ => Err(format!(
                "expected auto or a number of planes within 1..={MAX_PLANES}, got {s:?}"
            )),
        }
    }
}

/// What a frame is rendered with, apart from the scene.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Settings {
    /// How the caustic map is made.
    pub method: Method,
    /// Number of reference planes `N` per object (with [`Method::ImageSpace`]: samples of
    /// each light ray's march, at the planes' depths). With fitted planes, the samples
    /// of the camera pass's march.
    pub planes: u32,
    /// Fitted planes (`--planes auto`): the planes method's planes chosen per object from
    /// its depth texture ([`PlaneChoice`]) instead of `planes` even ones.
    pub fitted: Option<PlaneChoice>,
    /// Output width and height.
    pub size: [u32; 2],
    /// Width and height of every object texture.
    pub texture_size: u32,
    /// Water vertices per side (the default's 128 is what the command line's `auto`
    /// gives the default scene).
    pub water_grid: u32,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            method: Method::Planes,
            planes: 16,
            fitted: None,
            size: [512, 512],
            texture_size: 512,
            water_grid: 128,
        }
    }
}

impl Settings {
    /// These settings with `planes`: `N` even ones, or planes fitted as `choice` says.
    pub fn with_planes(self, planes: Planes, choice: PlaneChoice) -> Self {
        match planes {
            Planes::Even(n) => Self {
                planes: n,
                fitted: None,
                ..self
            },
            Planes::Auto => Self {
                planes: Planes::AUTO_MARCH_SAMPLES,
                fitted: Some(choice),
                ..self
            },
        }
    }

    /// The planes as the command line gives them.
    pub fn plane_setting(&self) -> Planes {
        match self.fitted {
            Some(_) => Planes::Auto,
            None => Planes::Even(self.planes),
        }
    }

    /// The planes for reports: `16`, or `auto` with its tolerance (`auto 0.5 px`).
    pub fn planes_label(&self) -> String {
        match self.fitted {
            Some(c) => format!("auto {} px", c.tolerance),
            None => self.planes.to_string(),
        }
    }

    /// The settings in one line, as `render` prints them: `planes caustics, 16 planes,
    /// 512x512, textures 512^2, water 128^2`.
    pub fn summary(&self) -> String {
        format!(
            "{} caustics, {} planes, {}x{}, textures {}^2, water {}^2",
            self.method,
            self.planes_label(),
            self.size[0],
            self.size[1],
            self.texture_size,
            self.water_grid
        )
    }

    /// Triangles of the water grid: two per cell.
    pub fn water_triangles(&self) -> u64 {
        2 * (self.water_grid as u64 - 1).pow(2)
    }

    pub fn validate(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            (1..=MAX_PLANES).contains(&self.planes),
            "the number of reference planes must be within 1..={MAX_PLANES}, got {}",
            self.planes
        );
        if let Some(choice) = &self.fitted {
            choice.validate()?;
        }
        anyhow::ensure!(
            self.size.iter().all(|s| (1..=8192).contains(s)),
            "the output size must be within 1..=8192 per side"
        );
        anyhow::ensure!(
            (8..=8192).contains(&self.texture_size),
            "the texture size must be within 8..=8192"
        );
        anyhow::ensure!(
            (2..=2048).contains(&self.water_grid),
            "the water grid must be within 2..=2048 vertices per side"
        );
        Ok(())
    }
}

/// Steps of the picture the viewer turns on and off.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Toggles {
    /// Off: eq. 4 lights objects as flat water would, evenly (`eq4` in `glsl/common.glsl`).
    pub caustics: bool,
    /// Off: eye rays go straight through the water surface.
    pub refraction: bool,
    /// A wireframe of the water surface over the frame, where the device draws lines
    /// (`fillModeNonSolid`).
    pub wireframe: bool,
    /// Off: the paper's model, where nothing shadows the light ([`super::light_visibility`]
    /// is not run).
    pub shadows: bool,
    /// On: the beam lists cull less: each fitted leaf takes every water triangle, on
    /// every layer and wherever its texels hold surface or not
    /// (`glsl/fitted_beams.comp`), and even planes take every plane for a flat object
    /// (`narrow_to_surface` in `glsl/beams.comp`); the caustic maps must not change.
    pub full_walk: bool,
    /// Off: the paper's picture, where the water shows only what it refracts (and, with
    /// the scene's `fresnel`, a constant sky colour; the eye ray is still absorbed under
    /// the water as the scene's absorption says); on, the Fresnel share of each eye ray
    /// is reflected and sees the sky, the sun and the geometry above the water
    /// ([`super::reflection`]).
    pub reflection: bool,
}

impl Default for Toggles {
    fn default() -> Self {
        Self {
            caustics: true,
            refraction: true,
            wireframe: false,
            shadows: true,
            full_walk: false,
            reflection: true,
        }
    }
}

/// Checks the sizes `settings` ask for against the device's limits (the method's
/// buffers are checked by [`plan_buffers`](super::caustic_map::plan_buffers), which splits them first).
pub fn check_limits(limits: &vk::Limits, settings: &Settings) -> anyhow::Result<()> {
    let max = limits.max_image_dimension_2d;
    anyhow::ensure!(
        settings.size.iter().all(|s| *s <= max),
        "the output size {}x{} exceeds this device's largest image side (maxImageDimension2D {max}): lower --size",
        settings.size[0],
        settings.size[1]
    );
    anyhow::ensure!(
        settings.texture_size <= max,
        "the texture size {} exceeds this device's largest image side (maxImageDimension2D {max}): lower --texture-size",
        settings.texture_size
    );
    // The push constants: four indices (glsl/common.glsl's Push block).
    anyhow::ensure!(
        limits.max_push_constants_size >= 16,
        "this device allows {} bytes of push constants; the renderer needs 16",
        limits.max_push_constants_size
    );
    let water_bytes = (settings.water_grid as u64).pow(2) * WATER_VERTEX_BYTES;
    anyhow::ensure!(
        water_bytes <= limits.max_storage_buffer(),
        "the water grid {} needs {} MiB of water vertices, more than this device's storage buffers hold ({} MiB): lower --water-grid",
        settings.water_grid,
        water_bytes >> 20,
        limits.max_storage_buffer() >> 20
    );
    Ok(())
}
