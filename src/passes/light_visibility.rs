//! Light visibility: where the sunlight is blocked before it reaches a surface, which
//! the paper's model leaves out (every beam lights every surface in its slab, and
//! nothing shadows the water).
//!
//! Two depth maps, orthographic along the light like a shadow map:
//! - **sun depth**, along `L` in air, over the water and everything that reaches above
//!   its lowest level: the pool's rim and deck, objects above the water. The water's
//!   triangles are tested against it at 16 points each (`glsl/water_sunlit.comp`): the
//!   share of each triangle the sun reaches, which scales its beam's flux in both
//!   caustic methods. Surfaces seen directly above the water are lit only where it
//!   shows them first (`glsl/direct.frag`).
//! - **under-water depth**, along `t_mean` (sunlight refracted by flat water), over
//!   every object below the highest water level. Each object's **visibility map**
//!   holds, per texel of its textures, the share of the surface point its depth
//!   texture holds that this map shows first (`glsl/visibility.comp`). The caustic pass multiplies every beam's fragment by it,
//!   so a surface receives a beam only where it is the first along the light: objects
//!   shadow each other and themselves, and a beam no longer lights the surfaces behind
//!   the first in its slab.
//!
//! The shaders read both depth maps and the visibility maps as storage buffers (each
//! depth map is copied out of its depth image after it is drawn): the per-object image
//! arrays of the frame take 24 of the 32 images a stage may see on some devices
//! (lavapipe corrupts its memory past them), and the light's maps would need more.
//!
//! The approximation: under the water every beam is taken to travel along `t_mean`,
//! where the waves tilt each beam's own direction by a few degrees; a shadow's edge is
//! displaced by the occluder's height over the receiver times that tilt (README, "Light
//! visibility").

use glam::Vec3;

use crate::optics::{self, TextureFrame};
use crate::scene::Scene;
use crate::vk::{
    self, AttachmentDesc, Buffer, Clear, Context, GraphicsPipelineDesc, Guard, Image, ImageDesc,
    MemoryLocation, Recorder,
};

use super::object_maps::GpuObjectMaps;
use super::{FrameRecorder, GpuMesh, Layout};

/// The light frames of one frame: the boxes the two depth maps are rendered in.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct LightFrames {
    /// Along `L`: the water's opening and what reaches above its lowest level.
    pub sun: TextureFrame,
    /// Along `t_mean`: every object below the highest water level.
    pub under_water: TextureFrame,
}

impl LightFrames {
    /// The frames of `scene`, given each object's part below the highest water level
    /// (`clipped_points` at `highest + WATER_CONTACT`, as the object frames clip).
    pub fn new(scene: &Scene, below: &[Vec<Vec3>]) -> Self {
        let (lowest, highest) = (scene.surface.lowest(), scene.surface.highest());
        let [w, l] = scene.desc.water.size;
        let water: Vec<Vec3> = [lowest, highest]
            .into_iter()
            .flat_map(|y| {
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .map(|(x, z)| Vec3::new(0.5 * w * x, y, 0.5 * l * z))
            })
            .collect();
        let mut in_air = water.clone();
        for o in &scene.objects {
            in_air.extend(optics::clipped_points(
                &o.mesh,
                lowest - optics::WATER_CONTACT,
                false,
            ));
        }
        let mut under: Vec<Vec3> = below.concat();
        if under.is_empty() {
            under = water;
        }
        let light = scene.light_dir();
        Self {
            sun: TextureFrame::along(light, &in_air),
            under_water: TextureFrame::along(
                optics::mean_transmitted(light, scene.desc.water.eta),
                &under,
            ),
        }
    }
}

/// The format of both depth maps.
pub const LIGHT_DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// The layout both depth images are left in after each frame (and read back from).
pub const LIGHT_DEPTH_LAYOUT: vk::ImageLayout = vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL;

/// Which light frame a depth map is rendered in (`pc.indices.y` of the shaders).
#[derive(Clone, Copy)]
enum Light {
    Sun = 0,
    UnderWater = 1,
}

pub struct LightVisibility {
    /// The depth map along `L` (`frame.sun` in the shaders).
    pub sun_depth: Image,
    /// The depth map along `t_mean` (`frame.under_water`).
    pub under_water_depth: Image,
    /// The two depth maps as the shaders read them, copied from the images.
    pub sun_depth_buffer: Buffer,
    pub under_water_depth_buffer: Buffer,
    /// Every object's visibility map, one after the other, `texture_size` square.
    pub visibility: Buffer,
    /// Per water triangle, the share of it the sun reaches.
    pub water_sunlit: Buffer,
    depth_pass: vk::RenderPass,
    depth_pipeline: vk::Pipeline,
    /// Over `sun_depth`, then `under_water_depth`.
    depth_framebuffers: [vk::Framebuffer; 2],
    sunlit_pipeline: vk::Pipeline,
    visibility_pipeline: vk::Pipeline,
    /// Texels a side of each visibility map.
    texture_size: u32,
}

impl LightVisibility {
    pub const NAME: &str = "light visibility";

    /// The passes for `objects` objects, depth maps `size` square (the object textures'
    /// size), and a share for each of `water_triangles`. Everything it writes is cleared to "all
    /// lit" before the first frame, so that a frame drawn with shadows off dumps valid
    /// maps.
    pub fn new(
        ctx: &Context,
        layout: &Layout,
        objects: usize,
        size: u32,
        water_triangles: u32,
    ) -> vk::Result<Self> {
        ctx.require_format(
            LIGHT_DEPTH_FORMAT,
            vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT
                | vk::FormatFeatureFlags::SAMPLED_IMAGE
                | vk::FormatFeatureFlags::TRANSFER_SRC,
            "the light visibility depth maps",
        )?;
        let extent = vk::Extent2D {
            width: size,
            height: size,
        };
        let image = |name: &str| -> vk::Result<_> {
            let image = ctx.create_image(ImageDesc::depth(LIGHT_DEPTH_FORMAT, extent), name)?;
            Ok(Guard::new(image, move |i| ctx.destroy_image(i)))
        };
        let sun_depth = image("light visibility: sun depth map")?;
        let under_water_depth = image("light visibility: under-water depth map")?;
        let buffer = |bytes: u64, usage, name: &str| -> vk::Result<_> {
            let buffer = ctx.create_buffer(bytes, usage, MemoryLocation::GpuOnly, name)?;
            Ok(Guard::new(buffer, move |b| ctx.destroy_buffer(b)))
        };
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_DST
            | vk::BufferUsageFlags::TRANSFER_SRC;
        let texels = u64::from(size) * u64::from(size);
        let sun_depth_buffer = buffer(4 * texels, storage, "light visibility: sun depth")?;
        let under_water_depth_buffer =
            buffer(4 * texels, storage, "light visibility: under-water depth")?;
        let visibility = buffer(
            4 * texels * objects.max(1) as u64,
            storage,
            "light visibility: visibility maps",
        )?;
        let water_sunlit = buffer(
            u64::from(water_triangles.max(1)) * 4,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            "light visibility: water sunlit",
        )?;

        let depth_pass = ctx.create_render_pass(
            &[],
            Some(AttachmentDesc {
                format: LIGHT_DEPTH_FORMAT,
                clear: true,
                store: true,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
                final_layout: LIGHT_DEPTH_LAYOUT,
            }),
            "light visibility: depth render pass",
        )?;
        let depth_pass = Guard::new(depth_pass, |rp| ctx.destroy_render_pass(rp));
        let (vs, fs) = (
            layout.spirv("light_depth.vert"),
            layout.spirv("light_depth.frag"),
        );
        let mut desc = GraphicsPipelineDesc::new(
            "light visibility: depth pipeline",
            &vs,
            &fs,
            *depth_pass,
            layout.pipeline,
        );
        desc.vertex_input = Some(GpuMesh::POSITION_INPUT);
        // Both faces: whatever the winding, a surface is in the light's way.
        desc.cull = vk::CullModeFlags::NONE;
        desc.depth_test = true;
        desc.depth_write = true;
        desc.colour_attachments = 0;
        let depth_pipeline = Guard::new(ctx.create_graphics_pipeline(&desc)?, |p| {
            ctx.destroy_pipeline(p)
        });
        let framebuffer = |image: &Image, name: &str| -> vk::Result<_> {
            let fb = ctx.create_framebuffer(*depth_pass, &[image.view], extent, name)?;
            Ok(Guard::new(fb, move |fb| ctx.destroy_framebuffer(fb)))
        };
        let sun_fb = framebuffer(&sun_depth, "light visibility: sun depth framebuffer")?;
        let under_fb = framebuffer(
            &under_water_depth,
            "light visibility: under-water depth framebuffer",
        )?;

        let sunlit_pipeline = ctx.create_compute_pipeline(
            &layout.spirv("water_sunlit.comp"),
            layout.pipeline,
            "light visibility: water sunlit",
        )?;
        let sunlit_pipeline = Guard::new(sunlit_pipeline, |p| ctx.destroy_pipeline(p));

        let visibility_pipeline = ctx.create_compute_pipeline(
            &layout.spirv("visibility.comp"),
            layout.pipeline,
            "light visibility: visibility maps",
        )?;
        let visibility_pipeline = Guard::new(visibility_pipeline, |p| ctx.destroy_pipeline(p));

        let pass = Self {
            sun_depth: sun_depth.keep(),
            under_water_depth: under_water_depth.keep(),
            sun_depth_buffer: sun_depth_buffer.keep(),
            under_water_depth_buffer: under_water_depth_buffer.keep(),
            visibility: visibility.keep(),
            water_sunlit: water_sunlit.keep(),
            depth_pass: depth_pass.keep(),
            depth_pipeline: depth_pipeline.keep(),
            depth_framebuffers: [sun_fb.keep(), under_fb.keep()],
            sunlit_pipeline: sunlit_pipeline.keep(),
            visibility_pipeline: visibility_pipeline.keep(),
            texture_size: size,
        };
        match pass.clear_all(ctx) {
            Ok(()) => Ok(pass),
            Err(e) => {
                pass.destroy(ctx);
                Err(e)
            }
        }
    }

    /// Clears both depth maps to "nothing in the way" and every visibility map to 1,
    /// leaving the images in the layout the frame leaves them in.
    fn clear_all(&self, ctx: &Context) -> vk::Result<()> {
        ctx.submit_and_wait(|cmd| {
            let rec = Recorder::new(ctx, cmd);
            for (fb, image) in self
                .depth_framebuffers
                .iter()
                .zip([&self.sun_depth, &self.under_water_depth])
            {
                rec.begin_render_pass(
                    self.depth_pass,
                    *fb,
                    image.extent(),
                    &[Clear::DepthStencil(1.0, 0)],
                );
                rec.end_render_pass();
            }
            let one = 1.0f32.to_bits();
            for b in [
                &self.sun_depth_buffer,
                &self.under_water_depth_buffer,
                &self.visibility,
            ] {
                rec.fill_buffer(b, one);
            }
            Ok(())
        })
    }

    /// Bytes of device memory the pass holds: the two depth maps (images and buffers),
    /// the visibility maps and the water's shares.
    pub fn bytes(&self) -> u64 {
        self.sun_depth.bytes()
            + self.under_water_depth.bytes()
            + self.sun_depth_buffer.size
            + self.under_water_depth_buffer.size
            + self.visibility.size
            + self.water_sunlit.size
    }

    /// Both depth maps, the water's sunlit shares, then every object's visibility map
    /// (after the object textures, whose depth textures and diffuse maps it reads).
    /// With `keep_maps`, the depth maps and visibility maps are the last frame's (the
    /// sun, the objects and their texture frames are the same): only the water's
    /// sunlit share is found again.
    pub fn record(
        &self,
        f: &mut FrameRecorder<'_>,
        meshes: &[GpuMesh],
        maps: &[GpuObjectMaps],
        keep_maps: bool,
    ) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        let shaders = S::VERTEX_SHADER | S::FRAGMENT_SHADER | S::COMPUTE_SHADER;
        if !keep_maps {
            self.record_depth(f, Light::Sun, meshes, "sun depth");
        }

        f.begin(&format!("{}: water", Self::NAME), f.info.fine);
        f.bind_compute(self.sunlit_pipeline, 0);
        f.rec.dispatch(f.info.water_triangles.div_ceil(256), 1);
        f.end();

        if !keep_maps {
            self.record_depth(f, Light::UnderWater, meshes, "under-water depth");
            let groups = self.texture_size.div_ceil(8);
            for (o, m) in maps.iter().enumerate() {
                f.begin(&format!("{}: {}", Self::NAME, m.name), f.info.fine);
                f.bind_compute(self.visibility_pipeline, o as u32);
                f.rec.dispatch(groups, groups);
                f.end();
            }
        }
        // The water's shares and the visibility maps, for the caustic map and eq. 4.
        f.rec
            .memory_barrier(S::COMPUTE_SHADER, A::SHADER_WRITE, shaders, A::SHADER_READ);
    }

    /// One depth map, then its copy into the buffer the shaders read.
    fn record_depth(
        &self,
        f: &mut FrameRecorder<'_>,
        light: Light,
        meshes: &[GpuMesh],
        what: &str,
    ) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        let (image, buffer) = match light {
            Light::Sun => (&self.sun_depth, &self.sun_depth_buffer),
            Light::UnderWater => (&self.under_water_depth, &self.under_water_depth_buffer),
        };
        f.begin(&format!("{}: {what}", Self::NAME), f.info.fine);
        // The copy overwrites what the last frame's shaders read.
        f.rec.memory_barrier(
            S::VERTEX_SHADER | S::FRAGMENT_SHADER | S::COMPUTE_SHADER,
            A::empty(),
            S::TRANSFER,
            A::empty(),
        );
        f.rec.begin_render_pass(
            self.depth_pass,
            self.depth_framebuffers[light as usize],
            image.extent(),
            &[Clear::DepthStencil(1.0, 0)],
        );
        for (o, mesh) in meshes.iter().enumerate() {
            f.bind(self.depth_pipeline, o as u32, light as u32);
            f.rec.bind_mesh(&mesh.vertices, &mesh.indices);
            f.rec.draw_indexed(mesh.index_count);
        }
        f.rec.end_render_pass();
        f.rec.copy_image_to_buffer(
            image,
            vk::ImageAspectFlags::DEPTH,
            LIGHT_DEPTH_LAYOUT,
            buffer,
        );
        f.rec.memory_barrier(
            S::TRANSFER,
            A::TRANSFER_WRITE,
            S::FRAGMENT_SHADER | S::COMPUTE_SHADER,
            A::SHADER_READ,
        );
        f.end();
    }

    pub fn destroy(self, ctx: &Context) {
        ctx.destroy_pipeline(self.visibility_pipeline);
        ctx.destroy_pipeline(self.sunlit_pipeline);
        for fb in self.depth_framebuffers.into_iter().rev() {
            ctx.destroy_framebuffer(fb);
        }
        ctx.destroy_pipeline(self.depth_pipeline);
        ctx.destroy_render_pass(self.depth_pass);
        ctx.destroy_buffer(self.water_sunlit);
        ctx.destroy_buffer(self.visibility);
        ctx.destroy_buffer(self.under_water_depth_buffer);
        ctx.destroy_buffer(self.sun_depth_buffer);
        ctx.destroy_image(self.under_water_depth);
        ctx.destroy_image(self.sun_depth);
    }
}
