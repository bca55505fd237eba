//! Step 3 (paper eq. 4, Fig. 4b): `I_o = I_c * I_d + I_a` per texel of each object.
//!
//! The paper stores the result back into the diffuse map; a render pass cannot read
//! and write the same texel without a feedback loop, so the result goes to a third
//! texture per object, the shaded map, which the camera pass samples.
//!
//! Each object's mesh is drawn as the object textures drew it, so that only the texels
//! holding its surface are shaded (a wall's are a sixth of its texture); the others
//! keep the clear colour, which is what eq. 4 gives where the diffuse map is empty.

use crate::vk::{self, AttachmentDesc, Clear, Context, GraphicsPipelineDesc, Guard};

use super::object_maps::{GpuObjectMaps, SHADED_FORMAT};
use super::{FrameRecorder, GpuMesh, Layout};

pub struct Composite {
    render_pass: vk::RenderPass,
    /// Eq. 4 with the caustic map's `I_c`.
    pipeline: vk::Pipeline,
    /// Caustics off: `I_c` of flat water, the same at every texel.
    uniform_light: vk::Pipeline,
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
        let vs = layout.spirv("object_coverage.vert");
        let pipeline = |name: &str, fs: &str| -> vk::Result<_> {
            let fs = layout.spirv(fs);
            let mut desc = GraphicsPipelineDesc::new(name, &vs, &fs, *render_pass, layout.pipeline);
            // The object textures' coverage: the same vertices, the same culling.
            desc.vertex_input = Some(GpuMesh::POSITION_INPUT);
            desc.cull = vk::CullModeFlags::BACK;
            let pipeline = ctx.create_graphics_pipeline(&desc)?;
            Ok(Guard::new(pipeline, move |p| ctx.destroy_pipeline(p)))
        };
        let lit = pipeline("composite: pipeline", "composite.frag")?;
        let uniform_light = pipeline(
            "composite: uniform light pipeline",
            "composite_uniform.frag",
        )?;
        let framebuffers =
            GpuObjectMaps::framebuffers(ctx, *render_pass, maps, Self::NAME, |_, m| {
                vec![m.shaded.view]
            })?;
        Ok(Self {
            render_pass: render_pass.keep(),
            pipeline: lit.keep(),
            uniform_light: uniform_light.keep(),
            framebuffers,
        })
    }

    /// Reads every object's diffuse and caustic maps, writes its shaded map; with
    /// `caustics` off, lights every texel as flat water would.
    pub fn record(
        &self,
        f: &mut FrameRecorder<'_>,
        meshes: &[GpuMesh],
        maps: &[GpuObjectMaps],
        caustics: bool,
    ) {
        let pipeline = if caustics {
            self.pipeline
        } else {
            self.uniform_light
        };
        for (o, ((fb, mesh), m)) in self.framebuffers.iter().zip(meshes).zip(maps).enumerate() {
            f.begin(&format!("{}: {}", Self::NAME, m.name), f.info.fine);
            f.rec.begin_render_pass(
                self.render_pass,
                *fb,
                m.extent(),
                &[Clear::Colour([0.0, 0.0, 0.0, 1.0])],
            );
            f.bind(pipeline, o as u32, 0);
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
        ctx.destroy_pipeline(self.uniform_light);
        ctx.destroy_pipeline(self.pipeline);
        ctx.destroy_render_pass(self.render_pass);
    }
}
