//! Step 3 (paper eq. 4, Fig. 4b): `I_o = I_c * I_d + I_a` per texel of each object.
//!
//! The paper stores the result back into the diffuse map; a render pass cannot read
//! and write the same texel without a feedback loop, so the result goes to a third
//! texture per object, the shaded map, which the camera pass samples.

use crate::vk::{self, AttachmentDesc, Clear, Context, GraphicsPipelineDesc, Image, ImageDesc};

use super::{FrameRecorder, Layout};

pub const SHADED_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;

pub struct Composite {
    render_pass: vk::RenderPass,
    pipeline: vk::Pipeline,
    /// Per object: (shaded map, framebuffer).
    pub targets: Vec<(Image, vk::Framebuffer)>,
}

impl Composite {
    pub fn new(ctx: &Context, layout: &Layout, names: &[String], size: u32) -> vk::Result<Self> {
        let render_pass = ctx.create_render_pass(
            &[AttachmentDesc {
                format: SHADED_FORMAT,
                // Every texel is written; clearing just tells the driver not to load.
                clear: true,
                store: true,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }],
            None,
            "composite: render pass",
        )?;
        let (vs, fs) = (
            layout.spirv("fullscreen.vert"),
            layout.spirv("composite.frag"),
        );
        let desc = GraphicsPipelineDesc::new(
            "composite: pipeline",
            &vs,
            &fs,
            render_pass,
            layout.pipeline,
        );
        let pipeline = ctx.create_graphics_pipeline(&desc)?;
        let extent = vk::Extent2D {
            width: size,
            height: size,
        };
        let mut targets = Vec::new();
        for name in names {
            let map = ctx.create_image(
                ImageDesc::colour(SHADED_FORMAT, extent),
                &format!("{name}: shaded map"),
            )?;
            let fb = ctx.create_framebuffer(
                render_pass,
                &[map.view],
                extent,
                &format!("{name}: composite framebuffer"),
            )?;
            targets.push((map, fb));
        }
        Ok(Self {
            render_pass,
            pipeline,
            targets,
        })
    }

    pub fn record(&self, f: &mut FrameRecorder<'_>) {
        for (o, (map, fb)) in self.targets.iter().enumerate() {
            f.begin(&format!("composite: {}", f.info.names[o]), f.info.fine);
            f.rec.begin_render_pass(
                self.render_pass,
                *fb,
                map.extent(),
                &[Clear::Colour([0.0; 4])],
            );
            f.bind(self.pipeline, o as u32, 0);
            f.rec.draw(3);
            f.rec.end_render_pass();
            f.end();
        }
    }

    pub fn destroy(self, ctx: &Context) {
        for (map, fb) in self.targets {
            ctx.destroy_framebuffer(fb);
            ctx.destroy_image(map);
        }
        ctx.destroy_pipeline(self.pipeline);
        ctx.destroy_render_pass(self.render_pass);
    }
}
