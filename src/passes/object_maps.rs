//! Each object's four textures (paper 3.2), made, named and destroyed here.
//!
//! In the frame's order, who writes and who reads them:
//! - **depth texture** (`z'` along `v_r`, and with the stencil slab test each texel's slab
//!   index): written by [`super::object_textures`]; read by [`super::caustic_map`] (slab
//!   test, or the image-space march) and [`super::camera`];
//! - **diffuse map** (`I_d`, and `I_a` in alpha): written by [`super::object_textures`];
//!   read by [`super::camera`], which evaluates eq. 4 where the eye sees the object;
//! - **caustic map** (`I_c`, and flux per unit plane area): written by
//!   [`super::caustic_map`]; read by [`super::camera`];
//! - **shaded map** (`I_o`, eq. 4 per texel): written by [`super::composite`] when it is
//!   read back (`--dump`, the tests); no pass reads it.
//!
//! Each pass keeps only its own framebuffers over these images.

use super::SlabTest;
use crate::vk::{self, Context, Guard, Image, ImageDesc};

pub const DIFFUSE_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
pub const CAUSTIC_FORMAT: vk::Format = vk::Format::R32G32_SFLOAT;
pub const SHADED_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;

/// One object's textures, all `texture_size` square.
pub struct GpuObjectMaps {
    pub name: String,
    pub depth: Image,
    pub diffuse: Image,
    pub caustic: Image,
    pub shaded: Image,
}

impl GpuObjectMaps {
    /// The depth texture's format on this device: with an 8-bit stencil for the slab
    /// indices where the stencil slab test runs.
    pub fn depth_format(ctx: &Context) -> vk::Result<vk::Format> {
        let usage = vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT
            | vk::FormatFeatureFlags::SAMPLED_IMAGE
            | vk::FormatFeatureFlags::TRANSFER_SRC;
        if SlabTest::of(ctx) == SlabTest::Stencil {
            ctx.pick_format(
                &[vk::Format::D32_SFLOAT_S8_UINT],
                usage,
                "the depth texture with slab stencil",
            )
        } else {
            ctx.pick_format(&[vk::Format::D32_SFLOAT], usage, "the depth texture")
        }
    }

    /// Checks that the device renders every texture's format as the passes use it.
    pub fn require_formats(ctx: &Context) -> vk::Result<vk::Format> {
        let sampled = vk::FormatFeatureFlags::SAMPLED_IMAGE;
        ctx.require_format(
            DIFFUSE_FORMAT,
            vk::FormatFeatureFlags::COLOR_ATTACHMENT | sampled,
            "the diffuse map",
        )?;
        ctx.require_format(
            CAUSTIC_FORMAT,
            vk::FormatFeatureFlags::COLOR_ATTACHMENT_BLEND | sampled,
            "the caustic map's additive blending",
        )?;
        ctx.require_format(
            SHADED_FORMAT,
            vk::FormatFeatureFlags::COLOR_ATTACHMENT | sampled,
            "the shaded map",
        )?;
        Self::depth_format(ctx)
    }

    /// Every object's textures, named after the objects.
    pub fn create_all(ctx: &Context, names: &[String], size: u32) -> vk::Result<Vec<Self>> {
        let depth_format = Self::require_formats(ctx)?;
        let mut all = Guard::new(Vec::with_capacity(names.len()), |all: Vec<Self>| {
            all.into_iter().rev().for_each(|maps| maps.destroy(ctx))
        });
        for name in names {
            all.push(Self::new(ctx, name, size, depth_format)?);
        }
        Ok(all.keep())
    }

    fn new(ctx: &Context, name: &str, size: u32, depth_format: vk::Format) -> vk::Result<Self> {
        let extent = vk::Extent2D {
            width: size,
            height: size,
        };
        let image = |desc: ImageDesc, what: &str| -> vk::Result<_> {
            let image = ctx.create_image(desc, &format!("{name}: {what}"))?;
            Ok(Guard::new(image, move |image| ctx.destroy_image(image)))
        };
        let depth = image(ImageDesc::depth(depth_format, extent), "depth texture")?;
        let diffuse = image(ImageDesc::colour(DIFFUSE_FORMAT, extent), "diffuse map")?;
        let caustic = image(ImageDesc::colour(CAUSTIC_FORMAT, extent), "caustic map")?;
        let shaded = image(ImageDesc::colour(SHADED_FORMAT, extent), "shaded map")?;
        Ok(Self {
            name: name.to_string(),
            depth: depth.keep(),
            diffuse: diffuse.keep(),
            caustic: caustic.keep(),
            shaded: shaded.keep(),
        })
    }

    pub fn extent(&self) -> vk::Extent2D {
        self.depth.extent()
    }

    /// One framebuffer of `render_pass` per object, over the views `views` picks for it
    /// (from its index and its maps), named `"{object}: {pass} framebuffer"`; on failure none is left.
    pub fn framebuffers(
        ctx: &Context,
        render_pass: vk::RenderPass,
        maps: &[Self],
        pass: &str,
        views: impl Fn(usize, &Self) -> Vec<vk::ImageView>,
    ) -> vk::Result<Vec<vk::Framebuffer>> {
        let mut framebuffers = Guard::new(Vec::new(), |fbs: Vec<vk::Framebuffer>| {
            fbs.into_iter()
                .rev()
                .for_each(|fb| ctx.destroy_framebuffer(fb))
        });
        for (i, m) in maps.iter().enumerate() {
            framebuffers.push(ctx.create_framebuffer(
                render_pass,
                &views(i, m),
                m.extent(),
                &format!("{}: {pass} framebuffer", m.name),
            )?);
        }
        Ok(framebuffers.keep())
    }

    /// Bytes of device memory the four textures hold.
    pub fn bytes(&self) -> u64 {
        [&self.depth, &self.diffuse, &self.caustic, &self.shaded]
            .iter()
            .map(|i| i.bytes())
            .sum()
    }

    pub fn destroy(self, ctx: &Context) {
        ctx.destroy_image(self.shaded);
        ctx.destroy_image(self.caustic);
        ctx.destroy_image(self.diffuse);
        ctx.destroy_image(self.depth);
    }
}
