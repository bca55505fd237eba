//! Step 3 (paper eq. 4, Fig. 4b): `I_o = I_c * I_d + I_a` per texel of each object.
//!
//! The paper stores the result back into the diffuse map, which the camera pass then
//! samples. Here the camera pass evaluates eq. 4 itself (`shaded_at` in
//! `glsl/common.glsl`), from the diffuse and caustic maps, at the texels the eye sees:
//! a frame shades about a pixel's worth of texels, not every object's whole texture.
//! This pass writes the same eq. 4 per texel into a third texture per object, the
//! shaded map, when something reads it (`--dump`, the tests): the renderer records it
//! on request ([`super::Renderer::write_shaded_maps`]), not in the frame.
//!
//! Each object's mesh is drawn as the object textures drew it, so that only the texels
//! holding its surface are shaded (a wall's are a sixth of its texture); the others
//! keep the clear colour, which is what eq. 4 gives where the diffuse map is empty.

use crate::vk::{self, AttachmentDesc, Clear, Context, GraphicsPipelineDesc, Guard};

use super::object_maps::{GpuObjectMaps, SHADED_FORMAT};
use super::{FrameRecorder, GpuMesh, Layout};

pub struct Composite {
    render_pass: vk::RenderPass,
    /// Eq. 4 (with caustics off, `I_c` of flat water, the same at every texel).
    pipeline: vk::Pipeline,
    /// Per object: the framebuffer over its shaded map.
    framebuffers: Vec<vk::Framebuffer>,
}

impl Composite {
    pub const NAME: &str = "composite";

    pub fn new(ctx: &Context, layout: &Layout, maps: &[GpuObjectMaps]) -> vk::Result<Self> {
        let render_pass = ctx.create_render_pass(
            &[AttachmentDesc {
                format: SHADED_FORMAT,
                // Texels without surface: I_o = 0 (the diffuse map holds 0 there).
                clear: true,
                store: true,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }],
            None,
            "composite: render pass",
        )?;
        let render_pass = Guard::new(render_pass, |rp| ctx.destroy_render_pass(rp));
        let (vs, fs) = (
            layout.spirv("object_coverage.vert"),
            layout.spirv("composite.frag"),
        );
        let mut desc = GraphicsPipelineDesc::new(
            "composite: pipeline",
            &vs,
            &fs,
            *render_pass,
            layout.pipeline,
        );
        // The object textures' coverage: the same vertices, the same culling.
        desc.vertex_input = Some(GpuMesh::POSITION_INPUT);
        desc.cull = vk::CullModeFlags::BACK;
        let pipeline = ctx.create_graphics_pipeline(&desc)?;
        let pipeline = Guard::new(pipeline, |p| ctx.destroy_pipeline(p));
        let framebuffers =
            GpuObjectMaps::framebuffers(ctx, *render_pass, maps, Self::NAME, |_, m| {
                vec![m.shaded.view]
            })?;
        Ok(Self {
            render_pass: render_pass.keep(),
            pipeline: pipeline.keep(),
            framebuffers,
        })
    }

    /// Reads every object's diffuse and caustic maps, writes its shaded map; with
    /// caustics off (the frame's toggle), lights every texel as flat water would.
    pub fn record(&self, f: &mut FrameRecorder<'_>, meshes: &[GpuMesh], maps: &[GpuObjectMaps]) {
        for (o, ((fb, mesh), m)) in self.framebuffers.iter().zip(meshes).zip(maps).enumerate() {
            f.begin(&format!("{}: {}", Self::NAME, m.name), f.info.fine);
            f.rec.begin_render_pass(
                self.render_pass,
                *fb,
                m.extent(),
                &[Clear::Colour([0.0, 0.0, 0.0, 1.0])],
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
