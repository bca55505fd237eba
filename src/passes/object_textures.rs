//! Step 1 (paper 3.2, Fig. 3): each object's depth texture and diffuse map, rendered
//! orthographically along its refracted viewing ray `v_r` into its texture frame.
//!
//! The depth texture holds `z'` of the surface visible along `v_r` (depth test `<`,
//! back faces culled, so an open pool shows its inside). With the stencil slab test the
//! same pass writes each texel's slab index `floor(z' N)` to stencil, which is what lets
//! the caustic pass reject fragments before shading.

use crate::vk::{
    self, AttachmentDesc, Clear, Context, GraphicsPipelineDesc, Image, ImageDesc, SlabTest,
};

use super::{FrameRecorder, GpuMesh, Layout};

pub const DIFFUSE_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;

pub struct ObjectTextures {
    render_pass: vk::RenderPass,
    pipeline: vk::Pipeline,
    /// Per object: (depth texture, diffuse map, framebuffer).
    pub targets: Vec<(Image, Image, vk::Framebuffer)>,
    pub depth_format: vk::Format,
}

impl ObjectTextures {
    pub fn new(ctx: &Context, layout: &Layout, names: &[String], size: u32) -> vk::Result<Self> {
        let stencil = ctx.info.slab_test == SlabTest::Stencil;
        let usage = vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT
            | vk::FormatFeatureFlags::SAMPLED_IMAGE
            | vk::FormatFeatureFlags::TRANSFER_SRC;
        let depth_format = if stencil {
            ctx.pick_format(
                &[vk::Format::D32_SFLOAT_S8_UINT],
                usage,
                "the depth texture with slab stencil",
            )?
        } else {
            ctx.pick_format(&[vk::Format::D32_SFLOAT], usage, "the depth texture")?
        };
        ctx.require_format(
            DIFFUSE_FORMAT,
            vk::FormatFeatureFlags::COLOR_ATTACHMENT | vk::FormatFeatureFlags::SAMPLED_IMAGE,
            "the diffuse map",
        )?;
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
            render_pass,
            layout.pipeline,
        );
        desc.vertex_input = Some(GpuMesh::VERTEX_INPUT);
        desc.cull = vk::CullModeFlags::BACK;
        desc.depth_test = true;
        desc.depth_write = true;
        desc.stencil_export = stencil;
        let pipeline = ctx.create_graphics_pipeline(&desc)?;

        let extent = vk::Extent2D {
            width: size,
            height: size,
        };
        let mut targets = Vec::new();
        for name in names {
            let depth = ctx.create_image(
                ImageDesc::depth(depth_format, extent),
                &format!("{name}: depth texture"),
            )?;
            let diffuse = ctx.create_image(
                ImageDesc::colour(DIFFUSE_FORMAT, extent),
                &format!("{name}: diffuse map"),
            )?;
            let fb = ctx.create_framebuffer(
                render_pass,
                &[diffuse.view, depth.view],
                extent,
                &format!("{name}: object textures framebuffer"),
            )?;
            targets.push((depth, diffuse, fb));
        }
        Ok(Self {
            render_pass,
            pipeline,
            targets,
            depth_format,
        })
    }

    pub fn record(&self, f: &mut FrameRecorder<'_>, meshes: &[GpuMesh]) {
        for (o, ((_, diffuse, fb), mesh)) in self.targets.iter().zip(meshes).enumerate() {
            f.begin(
                &format!("object textures: {}", f.info.names[o]),
                f.info.fine,
            );
            f.rec.begin_render_pass(
                self.render_pass,
                *fb,
                diffuse.extent(),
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
        for (depth, diffuse, fb) in self.targets {
            ctx.destroy_framebuffer(fb);
            ctx.destroy_image(diffuse);
            ctx.destroy_image(depth);
        }
        ctx.destroy_pipeline(self.pipeline);
        ctx.destroy_render_pass(self.render_pass);
    }
}
