//! Buffers and images, every one backed by gpu-allocator and named at creation.

use ash::vk;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};

use super::guard::Guard;
use super::{Check, Context, Error, Result};

pub struct Buffer {
    pub raw: vk::Buffer,
    pub size: u64,
    allocation: Allocation,
}

impl Buffer {
    /// The mapped bytes of a host-visible buffer.
    pub fn mapped(&mut self) -> Option<&mut [u8]> {
        self.allocation.mapped_slice_mut()
    }

    pub fn mapped_ref(&self) -> Option<&[u8]> {
        self.allocation.mapped_slice()
    }

    /// Copies `data` to the start of a host-visible buffer.
    pub fn write(&mut self, data: &[u8]) {
        let dst = self
            .mapped()
            .expect("write() is only called on host-visible buffers");
        dst[..data.len()].copy_from_slice(data);
    }
}

/// What an image is, with named constructors for the renderer's kinds of target.
#[derive(Clone, Copy, Debug)]
pub struct ImageDesc {
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    pub usage: vk::ImageUsageFlags,
    pub aspect: vk::ImageAspectFlags,
}

impl ImageDesc {
    pub fn colour(format: vk::Format, extent: vk::Extent2D) -> Self {
        Self {
            format,
            extent,
            usage: vk::ImageUsageFlags::COLOR_ATTACHMENT
                | vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::TRANSFER_SRC,
            aspect: vk::ImageAspectFlags::COLOR,
        }
    }

    /// A depth (and maybe stencil) target whose depth can also be sampled and read back.
    pub fn depth(format: vk::Format, extent: vk::Extent2D) -> Self {
        let aspect = if has_stencil(format) {
            vk::ImageAspectFlags::DEPTH | vk::ImageAspectFlags::STENCIL
        } else {
            vk::ImageAspectFlags::DEPTH
        };
        Self {
            format,
            extent,
            usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT
                | vk::ImageUsageFlags::SAMPLED
                | vk::ImageUsageFlags::TRANSFER_SRC,
            aspect,
        }
    }

    /// A depth target that render passes alone use: neither sampled nor read back.
    pub fn depth_attachment(format: vk::Format, extent: vk::Extent2D) -> Self {
        Self {
            format,
            extent,
            usage: vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            aspect: vk::ImageAspectFlags::DEPTH,
        }
    }
}

pub fn has_stencil(format: vk::Format) -> bool {
    matches!(
        format,
        vk::Format::D32_SFLOAT_S8_UINT
            | vk::Format::D24_UNORM_S8_UINT
            | vk::Format::D16_UNORM_S8_UINT
    )
}

pub struct Image {
    pub raw: vk::Image,
    /// All aspects: what render passes attach.
    pub view: vk::ImageView,
    /// Depth or colour aspect only: what shaders sample.
    pub sampled_view: vk::ImageView,
    pub desc: ImageDesc,
    allocation: Allocation,
}

impl Image {
    pub fn extent(&self) -> vk::Extent2D {
        self.desc.extent
    }

    /// Bytes of device memory the image holds.
    pub fn bytes(&self) -> u64 {
        self.allocation.size()
    }
}

impl Context {
    /// Memory for one buffer (`linear`) or optimal-tiling image, named as the resource is.
    fn allocate(
        &self,
        requirements: vk::MemoryRequirements,
        location: MemoryLocation,
        linear: bool,
        name: &str,
    ) -> Result<Allocation> {
        self.allocator()
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|source| Error::Allocation {
                name: name.into(),
                source,
            })
    }

    /// Gives an allocation back; a failure leaves nothing the renderer could act on.
    fn free_allocation(&self, allocation: Allocation) {
        let _ = self.allocator().free(allocation);
    }

    pub fn create_buffer(
        &self,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
        name: &str,
    ) -> Result<Buffer> {
        self.creation("vkCreateBuffer")?;
        let info = vk::BufferCreateInfo::default()
            .size(size.max(4))
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid create info on a live device.
        let raw = unsafe { self.device.create_buffer(&info, None) }.check("vkCreateBuffer")?;
        let raw = Guard::new(raw, |raw| {
            // SAFETY: only on an error path, before anything used the buffer.
            unsafe { self.device.destroy_buffer(raw, None) }
        });
        // SAFETY: `raw` is a live buffer of this device.
        let requirements = unsafe { self.device.get_buffer_memory_requirements(*raw) };
        let allocation = self.allocate(requirements, location, true, name)?;
        let allocation = Guard::new(allocation, |a| self.free_allocation(a));
        // SAFETY: fresh buffer and allocation sized by its requirements.
        unsafe {
            self.device
                .bind_buffer_memory(*raw, allocation.memory(), allocation.offset())
        }
        .check("vkBindBufferMemory")?;
        self.name(*raw, name);
        Ok(Buffer {
            raw: raw.keep(),
            size,
            allocation: allocation.keep(),
        })
    }

    /// A device-local buffer filled with `data` through a staging copy.
    pub fn create_buffer_with_data(
        &self,
        data: &[u8],
        usage: vk::BufferUsageFlags,
        name: &str,
    ) -> Result<Buffer> {
        let size = data.len() as u64;
        let buffer = self.create_buffer(
            size,
            usage | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
            name,
        )?;
        let buffer = Guard::new(buffer, |b| self.destroy_buffer(b));
        let mut staging = self.create_buffer(
            size,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
            &format!("{name} (staging)"),
        )?;
        staging.write(data);
        let result = self.submit_and_wait(|cmd| {
            let region = [vk::BufferCopy::default().size(size.max(4))];
            // SAFETY: both buffers are live and at least `size` bytes.
            unsafe {
                self.device
                    .cmd_copy_buffer(cmd, staging.raw, buffer.raw, &region)
            };
            Ok(())
        });
        // Whether or not it succeeded, nothing pending uses the buffers once
        // `submit_and_wait` returns (or the device is lost, when destroying is allowed).
        self.destroy_buffer(staging);
        result.map(|_| buffer.keep())
    }

    pub fn destroy_buffer(&self, buffer: Buffer) {
        // SAFETY: the caller guarantees the GPU no longer uses the buffer.
        unsafe { self.device.destroy_buffer(buffer.raw, None) };
        self.free_allocation(buffer.allocation);
    }

    pub fn create_image(&self, desc: ImageDesc, name: &str) -> Result<Image> {
        self.creation("vkCreateImage")?;
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(desc.format)
            .extent(vk::Extent3D {
                width: desc.extent.width,
                height: desc.extent.height,
                depth: 1,
            })
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: valid create info on a live device.
        let raw = unsafe { self.device.create_image(&info, None) }.check("vkCreateImage")?;
        let raw = Guard::new(raw, |raw| {
            // SAFETY: only on an error path, before anything used the image; its views
            // were destroyed first.
            unsafe { self.device.destroy_image(raw, None) }
        });
        // SAFETY: `raw` is a live image of this device.
        let requirements = unsafe { self.device.get_image_memory_requirements(*raw) };
        let allocation = self.allocate(requirements, MemoryLocation::GpuOnly, false, name)?;
        let allocation = Guard::new(allocation, |a| self.free_allocation(a));
        // SAFETY: fresh image and allocation sized by its requirements.
        unsafe {
            self.device
                .bind_image_memory(*raw, allocation.memory(), allocation.offset())
        }
        .check("vkBindImageMemory")?;
        let view = self.create_view(*raw, desc.format, desc.aspect, name)?;
        let view = Guard::new(view, |view| {
            // SAFETY: only on an error path, before anything used the view.
            unsafe { self.device.destroy_image_view(view, None) }
        });
        let sampled_aspect = if desc.aspect.contains(vk::ImageAspectFlags::DEPTH) {
            vk::ImageAspectFlags::DEPTH
        } else {
            desc.aspect
        };
        let sampled_view = self.create_view(
            *raw,
            desc.format,
            sampled_aspect,
            &format!("{name} (sampled)"),
        )?;
        self.name(*raw, name);
        Ok(Image {
            raw: raw.keep(),
            view: view.keep(),
            sampled_view,
            desc,
            allocation: allocation.keep(),
        })
    }

    /// A 1x1 black texture in `SHADER_READ_ONLY_OPTIMAL`: what per-object descriptors
    /// point at when a scene has no objects, so that every descriptor stays valid.
    pub fn create_placeholder_texture(&self, name: &str) -> Result<Image> {
        let desc = ImageDesc {
            format: vk::Format::R8G8B8A8_UNORM,
            extent: vk::Extent2D {
                width: 1,
                height: 1,
            },
            usage: vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            aspect: vk::ImageAspectFlags::COLOR,
        };
        let image = self.create_image(desc, name)?;
        let range = subresource_range(vk::ImageAspectFlags::COLOR);
        let cleared = self.submit_and_wait(|cmd| {
            let to_dst = [vk::ImageMemoryBarrier::default()
                .image(image.raw)
                .old_layout(vk::ImageLayout::UNDEFINED)
                .new_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
                .dst_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                .subresource_range(range)];
            let to_read = [vk::ImageMemoryBarrier::default()
                .image(image.raw)
                .old_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
                .new_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)
                .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                .dst_access_mask(vk::AccessFlags::SHADER_READ)
                .subresource_range(range)];
            // SAFETY: `cmd` is recording outside a render pass; the image is fresh.
            unsafe {
                self.device.cmd_pipeline_barrier(
                    cmd,
                    vk::PipelineStageFlags::TOP_OF_PIPE,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::DependencyFlags::empty(),
                    &[],
                    &[],
                    &to_dst,
                );
                self.device.cmd_clear_color_image(
                    cmd,
                    image.raw,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    &vk::ClearColorValue { float32: [0.0; 4] },
                    &[range],
                );
                self.device.cmd_pipeline_barrier(
                    cmd,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::PipelineStageFlags::ALL_COMMANDS,
                    vk::DependencyFlags::empty(),
                    &[],
                    &[],
                    &to_read,
                );
            }
            Ok(())
        });
        match cleared {
            Ok(()) => Ok(image),
            Err(e) => {
                self.destroy_image(image);
                Err(e)
            }
        }
    }

    fn create_view(
        &self,
        image: vk::Image,
        format: vk::Format,
        aspect: vk::ImageAspectFlags,
        name: &str,
    ) -> Result<vk::ImageView> {
        let info = vk::ImageViewCreateInfo::default()
            .image(image)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(subresource_range(aspect));
        // SAFETY: `image` is live and was created with `format`.
        let view =
            unsafe { self.device.create_image_view(&info, None) }.check("vkCreateImageView")?;
        self.name(view, name);
        Ok(view)
    }

    pub fn destroy_image(&self, image: Image) {
        // SAFETY: the caller guarantees the GPU no longer uses the image.
        unsafe {
            self.device.destroy_image_view(image.sampled_view, None);
            self.device.destroy_image_view(image.view, None);
            self.device.destroy_image(image.raw, None);
        }
        self.free_allocation(image.allocation);
    }

    /// Reads one aspect of an image back to the host, tightly packed, `texel_bytes` per
    /// texel. The image must be in `layout`, to which it is returned.
    pub fn read_image(
        &self,
        image: &Image,
        aspect: vk::ImageAspectFlags,
        layout: vk::ImageLayout,
        texel_bytes: u64,
    ) -> Result<Vec<u8>> {
        let extent = image.extent();
        let size = extent.width as u64 * extent.height as u64 * texel_bytes;
        let buffer = self.create_buffer(
            size,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
            "readback",
        )?;
        let result = self.submit_and_wait(|cmd| {
            let copy = ImageCopyOut {
                image: image.raw,
                all_aspects: image.desc.aspect,
                aspect,
                layout,
                extent,
            };
            // SAFETY: the image is in `layout` and the buffer holds the whole aspect.
            unsafe { copy.record(&self.device, cmd, buffer.raw) };
            Ok(())
        });
        let bytes = result.map(|_| {
            buffer
                .mapped_ref()
                .map(|m| m[..size as usize].to_vec())
                .unwrap_or_default()
        });
        self.destroy_buffer(buffer);
        bytes
    }
}

impl Context {
    /// Reads a whole buffer back to the host (one the GPU wrote: it needs
    /// `TRANSFER_SRC`); every write to it must have been submitted and waited for.
    pub fn read_buffer(&self, source: &Buffer) -> Result<Vec<u8>> {
        let staging = self.create_buffer(
            source.size,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
            "readback",
        )?;
        let result = self.submit_and_wait(|cmd| {
            let region = [vk::BufferCopy::default().size(source.size)];
            // SAFETY: both buffers are live and hold `size` bytes; the GPU is idle.
            unsafe {
                self.device
                    .cmd_copy_buffer(cmd, source.raw, staging.raw, &region)
            };
            Ok(())
        });
        let bytes = result.map(|_| {
            staging
                .mapped_ref()
                .map(|m| m[..source.size as usize].to_vec())
                .unwrap_or_default()
        });
        self.destroy_buffer(staging);
        bytes
    }
}

/// The copy of one aspect of a whole image into a host-readable buffer, recorded
/// between barriers that take the image from `layout` to a transfer source and back:
/// `read_image` and the swapchain's window screenshot share it.
pub(crate) struct ImageCopyOut {
    pub image: vk::Image,
    /// Every aspect the image has (what the layout transitions cover).
    pub all_aspects: vk::ImageAspectFlags,
    /// The aspect copied.
    pub aspect: vk::ImageAspectFlags,
    pub layout: vk::ImageLayout,
    pub extent: vk::Extent2D,
}

impl ImageCopyOut {
    /// # Safety
    /// `cmd` is recording outside a render pass, the image is in `layout` with all
    /// earlier writes made available, and `buffer` holds the whole aspect tightly packed.
    pub(crate) unsafe fn record(
        &self,
        device: &ash::Device,
        cmd: vk::CommandBuffer,
        buffer: vk::Buffer,
    ) {
        let range = subresource_range(self.all_aspects);
        let to_src = [vk::ImageMemoryBarrier::default()
            .image(self.image)
            .old_layout(self.layout)
            .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
            .src_access_mask(vk::AccessFlags::MEMORY_WRITE)
            .dst_access_mask(vk::AccessFlags::TRANSFER_READ)
            .subresource_range(range)];
        let back = [vk::ImageMemoryBarrier::default()
            .image(self.image)
            .old_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
            .new_layout(self.layout)
            .src_access_mask(vk::AccessFlags::TRANSFER_READ)
            .dst_access_mask(vk::AccessFlags::MEMORY_READ)
            .subresource_range(range)];
        let region = [vk::BufferImageCopy::default()
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: self.aspect,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D {
                width: self.extent.width,
                height: self.extent.height,
                depth: 1,
            })];
        let host = [vk::MemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .dst_access_mask(vk::AccessFlags::HOST_READ)];
        // SAFETY: per this function's contract.
        unsafe {
            device.cmd_pipeline_barrier(
                cmd,
                // All: whichever wrote the image last.
                vk::PipelineStageFlags::ALL_COMMANDS,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &to_src,
            );
            device.cmd_copy_image_to_buffer(
                cmd,
                self.image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                buffer,
                &region,
            );
            device.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::ALL_COMMANDS | vk::PipelineStageFlags::HOST,
                vk::DependencyFlags::empty(),
                &host,
                &[],
                &back,
            );
        }
    }
}

pub(crate) fn subresource_range(aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: aspect,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: 1,
    }
}
