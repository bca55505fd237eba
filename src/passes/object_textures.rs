//! Step 1 (paper 3.2, Fig. 3): each object's depth texture and diffuse map, rendered
//! orthographically along its refracted viewing ray `v_r` into its texture frame.
//!
//! The depth texture holds `z'` of the surface visible along `v_r` (depth test `<`,
//! back faces culled, so an open pool shows its inside). With the stencil slab test the
//! same pass writes each texel's slab index `floor(z' N)` to stencil, which is what lets
//! the caustic pass reject fragments before shading.

use crate::vk::{self, AttachmentDesc, Clear, Context, GraphicsPipelineDesc, Guard};

use super::object_maps::{DIFFUSE_FORMAT, GpuObjectMaps};
use super::{FrameRecorder, GpuMesh, Layout, SlabTest};

pub struct ObjectTextures {
    render_pass: vk::RenderPass,
    pipeline: vk::Pipeline,
    /// Per object: the framebuffer over its diffuse map and depth texture.
    framebuffers: Vec<vk::Framebuffer>,
}

impl ObjectTextures {
    pub const NAME: &str = "object textures";

    pub fn new(ctx: &Context, layout: &Layout, maps: &[GpuObjectMaps]) -> vk::Result<Self> {
        let stencil = SlabTest::of(ctx) == SlabTest::Stencil;
        let depth_format = GpuObjectMaps::depth_format(ctx)?;
        let render_pass = ctx.create_render_pass(
            &[AttachmentDesc {
                format: DIFFUSE_FORMAT,
                clear: true,
                store: true,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }],
            Some(AttachmentDesc {
                format: depth_format,
                clear: true,
                store: true,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL,
            }),
            "object textures: render pass",
        )?;
        let render_pass = Guard::new(render_pass, |rp| ctx.destroy_render_pass(rp));
        let fragment = if stencil {
            "object_stencil.frag"
        } else {
            "object.frag"
        };
        let (vs, fs) = (layout.spirv("object.vert"), layout.spirv(fragment));
        let mut desc = GraphicsPipelineDesc::new(
            "object textures: pipeline",
            &vs,
            &fs,
            *render_pass,
            layout.pipeline,
        );
        desc.vertex_input = Some(GpuMesh::VERTEX_INPUT);
        desc.cull = vk::CullModeFlags::BACK;
        desc.depth_test = true;
        desc.depth_write = true;
        desc.stencil_export = stencil;
        let pipeline = Guard::new(ctx.create_graphics_pipeline(&desc)?, |p| {
            ctx.destroy_pipeline(p)
        });

        let framebuffers =
            GpuObjectMaps::framebuffers(ctx, *render_pass, maps, Self::NAME, |_, m| {
                vec![m.diffuse.view, m.depth.view]
            })?;
        Ok(Self {
            render_pass: render_pass.keep(),
            pipeline: pipeline.keep(),
            framebuffers,
        })
    }

    /// Writes every object's depth texture and diffuse map.
    pub fn record(&self, f: &mut FrameRecorder<'_>, meshes: &[GpuMesh], maps: &[GpuObjectMaps]) {
        for (o, ((fb, mesh), m)) in self.framebuffers.iter().zip(meshes).zip(maps).enumerate() {
            f.begin(&format!("{}: {}", Self::NAME, m.name), f.info.fine);
            f.rec.begin_render_pass(
                self.render_pass,
                *fb,
                m.extent(),
                &[Clear::Colour([0.0; 4]), Clear::DepthStencil(1.0, 0)],
            );
            f.bind(self.pipeline, o as u32, 0);
            f.rec.bind_mesh(&mesh.vertices, &mesh.indices);
            f.rec.draw_indexed(mesh.index_count);
            f.rec.end_render_pass();
            f.end();
        }
    }

    pub fn destroy(self, ctx: &Context) {
        for fb in self.framebuffers {
            ctx.destroy_framebuffer(fb);
        }
        ctx.destroy_pipeline(self.pipeline);
        ctx.destroy_render_pass(self.render_pass);
    }
}
