//! Step 2 (paper 3.2, Fig. 4a): the caustic map of each object.
//!
//! For every reference plane `k` one draw of `3 x (water triangles)` vertices: the
//! vertex shader intersects each triangle's illumination volume with plane `k` and
//! computes eq. 3 at the corners; fragments add into an `R32G32_SFLOAT` target (`r`:
//! `I_c`, `g`: flux per unit plane area, which tests sum to check energy). The slab test
//! keeps a fragment only where the depth texture lies in plane `k`'s slab. With
//! [`SlabTest::Stencil`] it is the stencil test `== k` against the slab indices the
//! object pass wrote, run before the fragment shader: the cost of a plane is then
//! rasterisation alone, not shading. Beams whose intersection triangle is smaller than
//! a texel are drawn into exactly one texel (see `glsl/caustic.vert`), so that foci keep
//! their flux instead of falling between samples.

use crate::vk::{
    self, AttachmentDesc, Blend, Buffer, Clear, Context, GraphicsPipelineDesc, Image, ImageDesc,
    MemoryLocation, SlabTest,
};

use super::object_textures::ObjectTextures;
use super::{FrameRecorder, Layout, MAX_PLANES};
use crate::scene::MAX_OBJECTS;

pub const CAUSTIC_FORMAT: vk::Format = vk::Format::R32G32_SFLOAT;

/// Planes per labelled (and, with `--fine`, timed) batch.
pub const PLANE_BATCH: u32 = 8;

/// Tiles per side of the slab-tile grid (`SLAB_TILES` in `glsl/common.glsl`).
const SLAB_TILES: usize = 32;

pub struct CausticMap {
    render_pass: vk::RenderPass,
    pipeline: vk::Pipeline,
    bounds_pipeline: vk::Pipeline,
    /// Per object and tile, the slabs holding surface there (`glsl/slab_bounds.comp`).
    pub slab_tiles: Buffer,
    stencil: bool,
    /// Per object: (caustic map, framebuffer).
    pub targets: Vec<(Image, vk::Framebuffer)>,
}

impl CausticMap {
    pub fn new(
        ctx: &Context,
        layout: &Layout,
        names: &[String],
        objects: &ObjectTextures,
    ) -> vk::Result<Self> {
        let stencil = ctx.info.slab_test == SlabTest::Stencil;
        ctx.require_format(
            CAUSTIC_FORMAT,
            vk::FormatFeatureFlags::COLOR_ATTACHMENT_BLEND | vk::FormatFeatureFlags::SAMPLED_IMAGE,
            "the caustic map's additive blending",
        )?;
        let read_only = vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL;
        let render_pass = ctx.create_render_pass(
            &[AttachmentDesc {
                format: CAUSTIC_FORMAT,
                clear: true,
                store: true,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }],
            // The depth texture, read-only: its stencil holds the slab indices.
            Some(AttachmentDesc {
                format: objects.depth_format,
                clear: false,
                store: true,
                initial: read_only,
                layout: read_only,
                final_layout: read_only,
            }),
            "caustic map: render pass",
        )?;
        let fragment = if stencil {
            crate::shaders::CAUSTIC_FRAG
        } else {
            crate::shaders::CAUSTIC_DISCARD_FRAG
        };
        let (vs, fs) = (
            super::spirv(crate::shaders::CAUSTIC_VERT),
            super::spirv(fragment),
        );
        let mut desc = GraphicsPipelineDesc::new(
            "caustic map: pipeline",
            &vs,
            &fs,
            render_pass,
            layout.pipeline,
        );
        desc.blend = Blend::Additive;
        desc.stencil_equal = stencil;
        // Fragments sit at depth 1, the depth texture's clear value: `!=` rejects texels
        // where no surface was drawn, before the fragment shader, whatever the slab test.
        desc.depth_test = true;
        desc.depth_compare = vk::CompareOp::NOT_EQUAL;
        let pipeline = ctx.create_graphics_pipeline(&desc)?;
        let bounds_pipeline = ctx.create_compute_pipeline(
            &super::spirv(crate::shaders::SLAB_BOUNDS_COMP),
            layout.pipeline,
            "caustic map: slab bounds",
        )?;
        let slab_tiles = ctx.create_buffer(
            (MAX_OBJECTS * SLAB_TILES * SLAB_TILES * MAX_PLANES as usize / 8) as u64,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
            "caustic map: slab tiles",
        )?;
        let mut targets = Vec::new();
        for (name, (depth, _, _)) in names.iter().zip(&objects.targets) {
            let map = ctx.create_image(
                ImageDesc::colour(CAUSTIC_FORMAT, depth.extent()),
                &format!("{name}: caustic map"),
            )?;
            let fb = ctx.create_framebuffer(
                render_pass,
                &[map.view, depth.view],
                depth.extent(),
                &format!("{name}: caustic map framebuffer"),
            )?;
            targets.push((map, fb));
        }
        Ok(Self {
            render_pass,
            pipeline,
            bounds_pipeline,
            slab_tiles,
            stencil,
            targets,
        })
    }

    pub fn record(&self, f: &mut FrameRecorder<'_>) {
        self.record_slab_bounds(f);
        let planes = f.info.planes;
        for (o, (map, fb)) in self.targets.iter().enumerate() {
            let object = format!("caustic map: {}", f.info.names[o]);
            f.begin(&object, f.info.fine);
            f.rec.begin_render_pass(
                self.render_pass,
                *fb,
                map.extent(),
                &[Clear::Colour([0.0; 4]), Clear::DepthStencil(1.0, 0)],
            );
            // Batches of planes, so that `--fine` timings give the cost of one plane.
            for first in (0..planes).step_by(PLANE_BATCH as usize) {
                let last = (first + PLANE_BATCH).min(planes) - 1;
                f.begin(&format!("{object}: planes {first}-{last}"), f.info.fine);
                for k in first..=last {
                    f.bind(self.pipeline, o as u32, k);
                    if self.stencil {
                        f.rec.set_stencil_reference(k);
                    }
                    f.rec.draw(3 * f.info.water_triangles);
                }
                f.end();
            }
            f.rec.end_render_pass();
            f.end();
        }
    }

    /// Every object's slab tiles, from its depth texture.
    fn record_slab_bounds(&self, f: &mut FrameRecorder<'_>) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        f.begin("caustic map: slab bounds", f.info.fine);
        // The previous frame's caustic pass has read the tiles before they reset.
        f.rec
            .memory_barrier(S::VERTEX_SHADER, A::empty(), S::TRANSFER, A::empty());
        f.rec.fill_buffer(&self.slab_tiles, 0);
        f.rec.memory_barrier(
            S::TRANSFER,
            A::TRANSFER_WRITE,
            S::COMPUTE_SHADER,
            A::SHADER_READ | A::SHADER_WRITE,
        );
        for (o, (map, _)) in self.targets.iter().enumerate() {
            f.bind_compute(self.bounds_pipeline, o as u32);
            let e = map.extent();
            f.rec.dispatch(e.width.div_ceil(8), e.height.div_ceil(8));
        }
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::VERTEX_SHADER,
            A::SHADER_READ,
        );
        f.end();
    }

    pub fn destroy(self, ctx: &Context) {
        for (map, fb) in self.targets {
            ctx.destroy_framebuffer(fb);
            ctx.destroy_image(map);
        }
        ctx.destroy_buffer(self.slab_tiles);
        ctx.destroy_pipeline(self.bounds_pipeline);
        ctx.destroy_pipeline(self.pipeline);
        ctx.destroy_render_pass(self.render_pass);
    }
}
