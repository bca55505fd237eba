//! The viewer's in-window UI: egui meshes drawn by egui-ash-renderer over the swapchain
//! image, after the frame is blitted into it, in a render pass of its own (LOAD, then
//! ready to present) labelled `ui`.
//!
//! The render pass and the framebuffers are ours; egui-ash-renderer owns its pipeline,
//! its textures (the font atlas) and its vertex and index buffers, one set per frame in
//! flight, allocated with its default allocator (plain `vkAllocateMemory`, outside
//! gpu-allocator and so outside [`Context::memory_report`]).

use ash::vk;
use egui_ash_renderer::allocator::DefaultAllocator;
use egui_ash_renderer::{Options, RenderMode, Renderer};

use super::guard::Guard;
use super::{Check, Context, Error, Recorder, Result, Swapchain};

/// The UI pass for one swapchain format; [`UiPass::attach`] makes its framebuffers for
/// each swapchain of that format.
pub struct UiPass {
    render_pass: vk::RenderPass,
    format: vk::Format,
    command_pool: vk::CommandPool,
    renderer: Option<Renderer<DefaultAllocator>>,
    /// Per swapchain image: its view and framebuffer.
    targets: Vec<(vk::ImageView, vk::Framebuffer)>,
    extent: vk::Extent2D,
}

fn ui_error(e: egui_ash_renderer::RendererError) -> Error {
    Error::Unsupported(format!("the egui renderer: {e}"))
}

impl UiPass {
    /// The render pass and the egui renderer for `swapchain`'s format, with `frames`
    /// frames in flight; then [`UiPass::attach`]es to `swapchain`.
    pub fn new(ctx: &Context, swapchain: &Swapchain, frames: usize) -> Result<Self> {
        let format = swapchain.format;
        let render_pass = create_render_pass(ctx, format)?;
        let render_pass = Guard::new(render_pass, |rp| ctx.destroy_render_pass(rp));
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(ctx.queue_family)
            .flags(vk::CommandPoolCreateFlags::TRANSIENT);
        // SAFETY: a plain create on the context's device.
        let command_pool = unsafe { ctx.device.create_command_pool(&pool_info, None) }
            .check("vkCreateCommandPool")?;
        let command_pool = Guard::new(command_pool, |pool| {
            // SAFETY: only on an error path, before anything used the pool.
            unsafe { ctx.device.destroy_command_pool(pool, None) }
        });
        ctx.name(*command_pool, "ui: texture uploads");
        let srgb = matches!(
            format,
            vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB
        );
        let renderer = Renderer::with_default_allocator(
            &ctx.instance,
            ctx.physical,
            ctx.device.clone(),
            RenderMode::RenderPass(*render_pass),
            Options {
                in_flight_frames: frames,
                srgb_framebuffer: srgb,
                ..Options::default()
            },
        )
        .map_err(ui_error)?;
        let pass = Self {
            render_pass: render_pass.keep(),
            format,
            command_pool: command_pool.keep(),
            renderer: Some(renderer),
            targets: Vec::new(),
            extent: swapchain.extent,
        };
        // From here the pass owns everything, framebuffers made before a failure too.
        let mut pass = Guard::new(pass, |pass| pass.destroy(ctx));
        pass.attach(ctx, swapchain)?;
        Ok(pass.keep())
    }

    /// Whether this pass can draw into swapchains of `format`.
    pub fn format(&self) -> vk::Format {
        self.format
    }

    /// Makes the framebuffers for `swapchain` (same format), replacing the previous
    /// swapchain's. Nothing may be in flight that uses the old ones.
    pub fn attach(&mut self, ctx: &Context, swapchain: &Swapchain) -> Result<()> {
        self.detach(ctx);
        self.extent = swapchain.extent;
        for (i, &image) in swapchain.images.iter().enumerate() {
            let view_info = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(swapchain.format)
                .subresource_range(vk::ImageSubresourceRange {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    base_mip_level: 0,
                    level_count: 1,
                    base_array_layer: 0,
                    layer_count: 1,
                });
            // SAFETY: a view of a live swapchain image of this device.
            let view = unsafe { ctx.device.create_image_view(&view_info, None) }
                .check("vkCreateImageView")?;
            let view = Guard::new(view, |view| {
                // SAFETY: only on an error path, before anything used the view.
                unsafe { ctx.device.destroy_image_view(view, None) }
            });
            let attachments = [*view];
            let fb_info = vk::FramebufferCreateInfo::default()
                .render_pass(self.render_pass)
                .attachments(&attachments)
                .width(self.extent.width)
                .height(self.extent.height)
                .layers(1);
            // SAFETY: the view matches the render pass's one attachment.
            let fb = unsafe { ctx.device.create_framebuffer(&fb_info, None) }
                .check("vkCreateFramebuffer")?;
            ctx.name(*view, &format!("ui: swapchain image {i}"));
            ctx.name(fb, &format!("ui: swapchain image {i}"));
            // The pass destroys the targets it holds (`detach`).
            self.targets.push((view.keep(), fb));
        }
        Ok(())
    }

    /// Destroys the framebuffers (before their swapchain is destroyed); nothing in
    /// flight may use them.
    pub fn detach(&mut self, ctx: &Context) {
        for (view, fb) in self.targets.drain(..) {
            // SAFETY: the caller guarantees nothing in flight uses them.
            unsafe {
                ctx.device.destroy_framebuffer(fb, None);
                ctx.device.destroy_image_view(view, None);
            }
        }
    }

    /// Uploads the textures egui added or changed (the font atlas). Waits for the
    /// queue to be idle (egui-ash-renderer does), so call it before recording a frame.
    pub fn set_textures(&mut self, ctx: &Context, delta: &egui::TexturesDelta) -> Result<()> {
        let Some(r) = self.renderer.as_mut() else {
            return Ok(());
        };
        for (id, images) in &delta.set {
            for image in images {
                r.set_texture(ctx.queue, self.command_pool, *id, image)
                    .map_err(ui_error)?;
            }
        }
        Ok(())
    }

    /// Frees textures egui no longer uses; nothing in flight may use them.
    pub fn free_textures(&mut self, ids: &[egui::TextureId]) -> Result<()> {
        if let Some(r) = self.renderer.as_mut() {
            for id in ids {
                r.free_texture(*id).map_err(ui_error)?;
            }
        }
        Ok(())
    }

    /// Records the UI over swapchain image `index`, which [`Swapchain::record_blit_then`]
    /// with `ui` left in COLOR_ATTACHMENT_OPTIMAL; leaves it in PRESENT_SRC.
    pub fn record(
        &mut self,
        rec: &Recorder<'_>,
        index: u32,
        pixels_per_point: f32,
        primitives: &[egui::ClippedPrimitive],
    ) -> Result<()> {
        let Some(renderer) = self.renderer.as_mut() else {
            return Ok(());
        };
        let fb = self.targets[index as usize].1;
        rec.ctx.begin_label(rec.cmd, "ui", [0.7, 0.7, 0.7, 1.0]);
        rec.begin_render_pass(self.render_pass, fb, self.extent, &[]);
        let drawn = renderer.cmd_draw(rec.cmd, self.extent, pixels_per_point, primitives);
        rec.end_render_pass();
        rec.ctx.end_label(rec.cmd);
        drawn.map_err(ui_error)
    }

    /// Destroys everything; nothing in flight may use it.
    pub fn destroy(mut self, ctx: &Context) {
        self.detach(ctx);
        // egui-ash-renderer frees its pipeline, textures and buffers when dropped.
        drop(self.renderer.take());
        // SAFETY: idle, per the caller.
        unsafe {
            ctx.device.destroy_command_pool(self.command_pool, None);
            ctx.device.destroy_render_pass(self.render_pass, None);
        }
    }
}

/// One colour attachment: loaded (the blitted frame), stored, from COLOR_ATTACHMENT_OPTIMAL
/// to PRESENT_SRC. The blit's barrier made its writes visible to this pass's colour
/// attachment stage; the present waits on the submission's semaphore.
fn create_render_pass(ctx: &Context, format: vk::Format) -> Result<vk::RenderPass> {
    let attachments = [vk::AttachmentDescription::default()
        .format(format)
        .samples(vk::SampleCountFlags::TYPE_1)
        .load_op(vk::AttachmentLoadOp::LOAD)
        .store_op(vk::AttachmentStoreOp::STORE)
        .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
        .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
        .initial_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
        .final_layout(vk::ImageLayout::PRESENT_SRC_KHR)];
    let colour = [vk::AttachmentReference {
        attachment: 0,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }];
    let subpasses = [vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&colour)];
    let rw = vk::AccessFlags::COLOR_ATTACHMENT_READ | vk::AccessFlags::COLOR_ATTACHMENT_WRITE;
    let dependencies = [
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
            .dst_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
            .src_access_mask(rw)
            .dst_access_mask(rw),
        vk::SubpassDependency::default()
            .src_subpass(0)
            .dst_subpass(vk::SUBPASS_EXTERNAL)
            .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
            .dst_stage_mask(vk::PipelineStageFlags::BOTTOM_OF_PIPE)
            .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
            .dst_access_mask(vk::AccessFlags::empty()),
    ];
    let info = vk::RenderPassCreateInfo::default()
        .attachments(&attachments)
        .subpasses(&subpasses)
        .dependencies(&dependencies);
    // SAFETY: a plain create on the context's device.
    let render_pass =
        unsafe { ctx.device.create_render_pass(&info, None) }.check("vkCreateRenderPass")?;
    ctx.name(render_pass, "ui");
    Ok(render_pass)
}
