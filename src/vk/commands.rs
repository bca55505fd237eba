//! Safe recording of the commands the passes use, on a command buffer in the
//! recording state.

use ash::vk;

use super::{Buffer, Check, Context, Result};

/// A command buffer being recorded, with the context that owns it.
#[derive(Clone, Copy)]
pub struct Recorder<'a> {
    pub ctx: &'a Context,
    pub cmd: vk::CommandBuffer,
}

pub enum Clear {
    Colour([f32; 4]),
    DepthStencil(f32, u32),
}

impl<'a> Recorder<'a> {
    pub fn new(ctx: &'a Context, cmd: vk::CommandBuffer) -> Self {
        Self { ctx, cmd }
    }

    /// Begins a render pass covering the whole framebuffer, with viewport and scissor set
    /// to match.
    pub fn begin_render_pass(
        &self,
        render_pass: vk::RenderPass,
        framebuffer: vk::Framebuffer,
        extent: vk::Extent2D,
        clears: &[Clear],
    ) {
        let values: Vec<vk::ClearValue> = clears
            .iter()
            .map(|c| match *c {
                Clear::Colour(float32) => vk::ClearValue {
                    color: vk::ClearColorValue { float32 },
                },
                Clear::DepthStencil(depth, stencil) => vk::ClearValue {
                    depth_stencil: vk::ClearDepthStencilValue { depth, stencil },
                },
            })
            .collect();
        let area = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent,
        };
        let info = vk::RenderPassBeginInfo::default()
            .render_pass(render_pass)
            .framebuffer(framebuffer)
            .render_area(area)
            .clear_values(&values);
        let viewport = vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: extent.width as f32,
            height: extent.height as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        // SAFETY: the framebuffer matches the render pass; `cmd` is recording.
        unsafe {
            let d = &self.ctx.device;
            d.cmd_begin_render_pass(self.cmd, &info, vk::SubpassContents::INLINE);
            d.cmd_set_viewport(self.cmd, 0, &[viewport]);
            d.cmd_set_scissor(self.cmd, 0, &[area]);
        }
    }

    pub fn end_render_pass(&self) {
        // SAFETY: pairs with `begin_render_pass`.
        unsafe { self.ctx.device.cmd_end_render_pass(self.cmd) };
    }

    /// Binds a graphics `pipeline` and `sets` from set 0 on.
    pub fn bind_pipeline(
        &self,
        pipeline: vk::Pipeline,
        layout: vk::PipelineLayout,
        sets: &[vk::DescriptorSet],
    ) {
        self.bind(vk::PipelineBindPoint::GRAPHICS, pipeline, layout, sets);
    }

    /// Binds a compute `pipeline` and `sets` from set 0 on.
    pub fn bind_compute_pipeline(
        &self,
        pipeline: vk::Pipeline,
        layout: vk::PipelineLayout,
        sets: &[vk::DescriptorSet],
    ) {
        self.bind(vk::PipelineBindPoint::COMPUTE, pipeline, layout, sets);
    }

    fn bind(
        &self,
        point: vk::PipelineBindPoint,
        pipeline: vk::Pipeline,
        layout: vk::PipelineLayout,
        sets: &[vk::DescriptorSet],
    ) {
        // SAFETY: each set was allocated with the layout the pipeline layout holds at its
        // index, and the pipeline was built with that pipeline layout.
        unsafe {
            let d = &self.ctx.device;
            d.cmd_bind_pipeline(self.cmd, point, pipeline);
            d.cmd_bind_descriptor_sets(self.cmd, point, layout, 0, sets, &[]);
        }
    }

    pub fn dispatch(&self, x: u32, y: u32) {
        // SAFETY: a compute pipeline is bound, outside any render pass.
        unsafe { self.ctx.device.cmd_dispatch(self.cmd, x, y, 1) };
    }

    /// A dispatch whose group counts the GPU wrote into `buffer` at `offset`.
    pub fn dispatch_indirect(&self, buffer: &Buffer, offset: u64) {
        // SAFETY: a compute pipeline is bound, outside any render pass; the buffer holds a
        // VkDispatchIndirectCommand at `offset` and was created with INDIRECT_BUFFER.
        unsafe {
            self.ctx
                .device
                .cmd_dispatch_indirect(self.cmd, buffer.raw, offset)
        };
    }

    /// Copies one aspect of a whole image into `buffer`, tightly packed; the image is
    /// in `layout` before and after. Earlier writes to the image must be available (a
    /// render pass's end dependency makes them so).
    pub fn copy_image_to_buffer(
        &self,
        image: &super::Image,
        aspect: vk::ImageAspectFlags,
        layout: vk::ImageLayout,
        buffer: &Buffer,
    ) {
        let copy = super::resources::ImageCopyOut {
            image: image.raw,
            all_aspects: image.desc.aspect,
            aspect,
            layout,
            extent: image.extent(),
        };
        // SAFETY: outside any render pass; the buffer was created with TRANSFER_DST and
        // holds the whole aspect (the caller sizes it).
        unsafe { copy.record(&self.ctx.device, self.cmd, buffer.raw) };
    }

    /// Fills a whole buffer with a repeated 32-bit word.
    pub fn fill_buffer(&self, buffer: &Buffer, word: u32) {
        // SAFETY: outside any render pass; the buffer was created with TRANSFER_DST.
        unsafe {
            self.ctx
                .device
                .cmd_fill_buffer(self.cmd, buffer.raw, 0, vk::WHOLE_SIZE, word)
        };
    }

    /// A global memory barrier: `src` writes at `src_stage` become visible to `dst`
    /// accesses at `dst_stage`.
    pub fn memory_barrier(
        &self,
        src_stage: vk::PipelineStageFlags,
        src: vk::AccessFlags,
        dst_stage: vk::PipelineStageFlags,
        dst: vk::AccessFlags,
    ) {
        let barrier = vk::MemoryBarrier::default()
            .src_access_mask(src)
            .dst_access_mask(dst);
        self.pipeline_barrier(src_stage, dst_stage, &[barrier], &[]);
    }

    /// A barrier over the whole of one colour image: `src` writes at `src_stage` become
    /// visible to `dst` accesses at `dst_stage`, and the image goes from layout `old` to
    /// `new` (from `UNDEFINED`, its contents are dropped).
    pub fn image_barrier(
        &self,
        image: &super::Image,
        (old, new): (vk::ImageLayout, vk::ImageLayout),
        (src_stage, src): (vk::PipelineStageFlags, vk::AccessFlags),
        (dst_stage, dst): (vk::PipelineStageFlags, vk::AccessFlags),
    ) {
        let barrier = vk::ImageMemoryBarrier::default()
            .src_access_mask(src)
            .dst_access_mask(dst)
            .old_layout(old)
            .new_layout(new)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .image(image.raw)
            .subresource_range(vk::ImageSubresourceRange {
                aspect_mask: image.desc.aspect,
                base_mip_level: 0,
                level_count: 1,
                base_array_layer: 0,
                layer_count: 1,
            });
        self.pipeline_barrier(src_stage, dst_stage, &[], &[barrier]);
    }

    fn pipeline_barrier(
        &self,
        src_stage: vk::PipelineStageFlags,
        dst_stage: vk::PipelineStageFlags,
        memory: &[vk::MemoryBarrier<'_>],
        images: &[vk::ImageMemoryBarrier<'_>],
    ) {
        // SAFETY: outside any render pass; every image barrier names an image this
        // device made, over its whole range.
        unsafe {
            self.ctx.device.cmd_pipeline_barrier(
                self.cmd,
                src_stage,
                dst_stage,
                vk::DependencyFlags::empty(),
                memory,
                &[],
                images,
            )
        };
    }

    pub fn push_constants<T: bytemuck::Pod>(&self, layout: vk::PipelineLayout, value: &T) {
        // SAFETY: the layout's push-constant range covers `T` for both stages.
        unsafe {
            self.ctx.device.cmd_push_constants(
                self.cmd,
                layout,
                super::pipeline::ALL_STAGES,
                0,
                bytemuck::bytes_of(value),
            )
        };
    }

    pub fn set_stencil_reference(&self, reference: u32) {
        // SAFETY: the bound pipeline declares the stencil reference dynamic.
        unsafe {
            self.ctx.device.cmd_set_stencil_reference(
                self.cmd,
                vk::StencilFaceFlags::FRONT_AND_BACK,
                reference,
            )
        };
    }

    pub fn bind_mesh(&self, vertices: &Buffer, indices: &Buffer) {
        // SAFETY: both buffers are live and were created with the matching usage.
        unsafe {
            let d = &self.ctx.device;
            d.cmd_bind_vertex_buffers(self.cmd, 0, &[vertices.raw], &[0]);
            d.cmd_bind_index_buffer(self.cmd, indices.raw, 0, vk::IndexType::UINT32);
        }
    }

    pub fn draw(&self, vertices: u32) {
        // SAFETY: a pipeline is bound inside a render pass.
        unsafe { self.ctx.device.cmd_draw(self.cmd, vertices, 1, 0, 0) };
    }

    /// One draw whose parameters the GPU wrote into `buffer` at `offset`.
    pub fn draw_indirect(&self, buffer: &Buffer, offset: u64) {
        // SAFETY: a pipeline is bound inside a render pass; the buffer holds a
        // VkDrawIndirectCommand at `offset` and was created with INDIRECT_BUFFER.
        unsafe {
            self.ctx
                .device
                .cmd_draw_indirect(self.cmd, buffer.raw, offset, 1, 16)
        };
    }

    pub fn draw_indexed(&self, indices: u32) {
        // SAFETY: a pipeline and an index buffer are bound inside a render pass.
        unsafe {
            self.ctx
                .device
                .cmd_draw_indexed(self.cmd, indices, 1, 0, 0, 0)
        };
    }

    /// Makes host writes to mapped buffers visible to the frame's shaders.
    pub fn host_to_shaders_barrier(&self) {
        let barrier = [vk::MemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::HOST_WRITE)
            .dst_access_mask(
                vk::AccessFlags::SHADER_READ
                    | vk::AccessFlags::UNIFORM_READ
                    | vk::AccessFlags::VERTEX_ATTRIBUTE_READ
                    | vk::AccessFlags::INDEX_READ,
            )];
        // SAFETY: a global memory barrier outside any render pass.
        unsafe {
            self.ctx.device.cmd_pipeline_barrier(
                self.cmd,
                vk::PipelineStageFlags::HOST,
                vk::PipelineStageFlags::VERTEX_INPUT
                    | vk::PipelineStageFlags::VERTEX_SHADER
                    | vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::DependencyFlags::empty(),
                &barrier,
                &[],
                &[],
            )
        };
    }
}

/// One descriptor write, for [`Context::write_descriptors`].
pub enum DescriptorWrite<'a> {
    Uniform(u32, &'a Buffer),
    Storage(u32, &'a Buffer),
    /// Binding, sampler, then `(view, layout)` per array element.
    Images(u32, vk::Sampler, Vec<(vk::ImageView, vk::ImageLayout)>),
    /// Binding, then the view of each array element, in layout `GENERAL`.
    StorageImages(u32, Vec<vk::ImageView>),
}

impl Context {
    pub fn write_descriptors(&self, set: vk::DescriptorSet, writes: &[DescriptorWrite<'_>]) {
        let mut buffer_infos = Vec::new();
        let mut image_infos = Vec::new();
        for w in writes {
            match w {
                DescriptorWrite::Uniform(_, b) | DescriptorWrite::Storage(_, b) => {
                    buffer_infos.push([vk::DescriptorBufferInfo {
                        buffer: b.raw,
                        offset: 0,
                        range: vk::WHOLE_SIZE,
                    }]);
                }
                DescriptorWrite::Images(_, sampler, views) => {
                    image_infos.push(
                        views
                            .iter()
                            .map(|&(view, layout)| vk::DescriptorImageInfo {
                                sampler: *sampler,
                                image_view: view,
                                image_layout: layout,
                            })
                            .collect::<Vec<_>>(),
                    );
                }
                DescriptorWrite::StorageImages(_, views) => {
                    image_infos.push(
                        views
                            .iter()
                            .map(|&view| vk::DescriptorImageInfo {
                                sampler: vk::Sampler::null(),
                                image_view: view,
                                image_layout: vk::ImageLayout::GENERAL,
                            })
                            .collect::<Vec<_>>(),
                    );
                }
            }
        }
        let (mut bi, mut ii) = (0, 0);
        let vk_writes: Vec<_> = writes
            .iter()
            .map(|w| {
                let base = vk::WriteDescriptorSet::default().dst_set(set);
                match w {
                    DescriptorWrite::Uniform(binding, _) => {
                        bi += 1;
                        base.dst_binding(*binding)
                            .descriptor_type(vk::DescriptorType::UNIFORM_BUFFER)
                            .buffer_info(&buffer_infos[bi - 1])
                    }
                    DescriptorWrite::Storage(binding, _) => {
                        bi += 1;
                        base.dst_binding(*binding)
                            .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                            .buffer_info(&buffer_infos[bi - 1])
                    }
                    DescriptorWrite::Images(binding, _, _) => {
                        ii += 1;
                        base.dst_binding(*binding)
                            .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                            .image_info(&image_infos[ii - 1])
                    }
                    DescriptorWrite::StorageImages(binding, _) => {
                        ii += 1;
                        base.dst_binding(*binding)
                            .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                            .image_info(&image_infos[ii - 1])
                    }
                }
            })
            .collect();
        // SAFETY: every buffer and view is live; the set is not in use by the GPU.
        unsafe { self.device.update_descriptor_sets(&vk_writes, &[]) };
    }

    /// Destroys objects created through this module's `create_*` calls.
    pub fn destroy_pipeline(&self, pipeline: vk::Pipeline) {
        // SAFETY: the caller guarantees the GPU no longer uses it.
        unsafe { self.device.destroy_pipeline(pipeline, None) };
    }

    pub fn destroy_render_pass(&self, rp: vk::RenderPass) {
        // SAFETY: as above.
        unsafe { self.device.destroy_render_pass(rp, None) };
    }

    pub fn destroy_framebuffer(&self, fb: vk::Framebuffer) {
        // SAFETY: as above.
        unsafe { self.device.destroy_framebuffer(fb, None) };
    }

    pub fn destroy_pipeline_layout(&self, layout: vk::PipelineLayout) {
        // SAFETY: as above.
        unsafe { self.device.destroy_pipeline_layout(layout, None) };
    }

    pub fn destroy_descriptor_set_layout(&self, layout: vk::DescriptorSetLayout) {
        // SAFETY: as above.
        unsafe { self.device.destroy_descriptor_set_layout(layout, None) };
    }

    pub fn destroy_descriptor_pool(&self, pool: vk::DescriptorPool) {
        // SAFETY: as above; freeing the pool frees its sets.
        unsafe { self.device.destroy_descriptor_pool(pool, None) };
    }

    pub fn destroy_sampler(&self, sampler: vk::Sampler) {
        // SAFETY: as above.
        unsafe { self.device.destroy_sampler(sampler, None) };
    }
}

/// Command buffers and fences for frames in flight.
impl Context {
    pub fn allocate_command_buffer(&self, name: &str) -> Result<vk::CommandBuffer> {
        self.creation("vkAllocateCommandBuffers")?;
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool is live and owned by this context.
        let cmd = unsafe { self.device.allocate_command_buffers(&info) }
            .check("vkAllocateCommandBuffers")?[0];
        self.name(cmd, name);
        Ok(cmd)
    }

    pub fn free_command_buffer(&self, cmd: vk::CommandBuffer) {
        // SAFETY: the caller waited for the buffer's last submission.
        unsafe { self.device.free_command_buffers(self.command_pool, &[cmd]) };
    }

    pub fn create_fence(&self, name: &str) -> Result<vk::Fence> {
        self.creation("vkCreateFence")?;
        // SAFETY: plain object creation.
        let fence = unsafe {
            self.device
                .create_fence(&vk::FenceCreateInfo::default(), None)
        }
        .check("vkCreateFence")?;
        self.name(fence, name);
        Ok(fence)
    }

    pub fn destroy_fence(&self, fence: vk::Fence) {
        // SAFETY: the caller waited for the fence's last submission.
        unsafe { self.device.destroy_fence(fence, None) };
    }

    /// Resets `cmd` and begins recording it.
    pub fn begin_commands(&self, cmd: vk::CommandBuffer) -> Result<()> {
        // SAFETY: the caller waited for the buffer's last submission.
        unsafe {
            self.device
                .reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .check("vkResetCommandBuffer")?;
            self.device
                .begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
                .check("vkBeginCommandBuffer")
        }
    }

    /// Ends `cmd` and submits it; `fence` signals when it completes.
    pub fn end_and_submit(&self, cmd: vk::CommandBuffer, fence: vk::Fence) -> Result<()> {
        self.end_and_submit_with(cmd, fence, &[], &[])
    }

    /// As [`Context::end_and_submit`], also waiting for each `(semaphore, stage)` of
    /// `waits` before that stage and signalling `signals` when done.
    pub fn end_and_submit_with(
        &self,
        cmd: vk::CommandBuffer,
        fence: vk::Fence,
        waits: &[(vk::Semaphore, vk::PipelineStageFlags)],
        signals: &[vk::Semaphore],
    ) -> Result<()> {
        let cmds = [cmd];
        let (wait_sems, wait_stages): (Vec<_>, Vec<_>) = waits.iter().copied().unzip();
        let submit = [vk::SubmitInfo::default()
            .command_buffers(&cmds)
            .wait_semaphores(&wait_sems)
            .wait_dst_stage_mask(&wait_stages)
            .signal_semaphores(signals)];
        // SAFETY: `cmd` is recording; the fence is unsignalled; each wait semaphore has
        // a pending signal and each signal semaphore is unsignalled (the caller's part).
        unsafe {
            self.device
                .end_command_buffer(cmd)
                .check("vkEndCommandBuffer")?;
            self.device
                .queue_submit(self.queue, &submit, fence)
                .check("vkQueueSubmit")
        }
    }

    /// Waits for `fence` and resets it for the next submission.
    pub fn wait_and_reset(&self, fence: vk::Fence) -> Result<()> {
        // SAFETY: the fence belongs to this device and was submitted.
        unsafe {
            self.device
                .wait_for_fences(&[fence], true, u64::MAX)
                .check("vkWaitForFences")?;
            self.device.reset_fences(&[fence]).check("vkResetFences")
        }
    }

    /// Bytes held by each live allocation, by name, as gpu-allocator accounts them.
    pub fn memory_report(&self) -> Vec<(String, u64)> {
        self.allocator()
            .generate_report()
            .allocations
            .into_iter()
            .map(|a| (a.name, a.size))
            .collect()
    }
}
