//! Presenting to a window: the surface (owned by the [`Context`] made with
//! [`Context::for_window`]), the swapchain, its semaphores, and the blit that copies the
//! renderer's frame image into an acquired swapchain image.
//!
//! Synchronisation of one presented frame: the image is acquired with the acquire
//! semaphore of the renderer's frame slot (free again once that slot's fence has been
//! waited for); the frame's submission waits for it at the transfer stage, where the
//! blit writes the image, and signals the image's own present semaphore, which the
//! present waits for. Present semaphores are per swapchain image because a present has
//! no fence: an image's semaphore is free again only once that image is acquired again.

use ash::vk;
use raw_window_handle::{RawDisplayHandle, RawWindowHandle};

use super::resources::{ImageCopyOut, subresource_range};
use super::{Buffer, Check, Context, Error, Image, Recorder, Result};

/// The surface and the `VK_KHR_surface` / `VK_KHR_swapchain` functions.
pub(crate) struct SurfaceFns {
    surface_fns: ash::khr::surface::Instance,
    surface: vk::SurfaceKHR,
    swapchain_fns: Option<ash::khr::swapchain::Device>,
}

impl SurfaceFns {
    pub(super) fn new(
        entry: &ash::Entry,
        instance: &ash::Instance,
        display: RawDisplayHandle,
        window: RawWindowHandle,
    ) -> Result<Self> {
        // SAFETY: the handles come from a live window, which the caller keeps alive
        // for as long as the context (and so the surface) lives.
        let surface = unsafe { ash_window::create_surface(entry, instance, display, window, None) }
            .check("vkCreateSurfaceKHR")?;
        Ok(Self {
            surface_fns: ash::khr::surface::Instance::new(entry, instance),
            surface,
            swapchain_fns: None,
        })
    }

    /// Fails with a clear error unless queue family `family` of `physical` can present.
    pub(super) fn check_present(&self, physical: vk::PhysicalDevice, family: u32) -> Result<()> {
        // SAFETY: a query on a live physical device and surface.
        let ok = unsafe {
            self.surface_fns
                .get_physical_device_surface_support(physical, family, self.surface)
        }
        .check("vkGetPhysicalDeviceSurfaceSupportKHR")?;
        if ok {
            Ok(())
        } else {
            Err(Error::Unsupported(format!(
                "presentation to this window from its graphics queue family {family}"
            )))
        }
    }

    pub(super) fn with_device(mut self, instance: &ash::Instance, device: &ash::Device) -> Self {
        let _loader_devices = super::context::loader_devices_read();
        self.swapchain_fns = Some(ash::khr::swapchain::Device::new(instance, device));
        self
    }

    pub(super) fn destroy(self) {
        // SAFETY: every swapchain of this surface has been destroyed by its owner.
        unsafe { self.surface_fns.destroy_surface(self.surface, None) };
    }
}

/// Frame pacing: FIFO waits for vertical blank; the others do not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PresentPacing {
    /// `FIFO` (always available): no tearing, at most the display's refresh rate.
    Vsync,
    /// `MAILBOX`, else `IMMEDIATE`, else `FIFO`.
    Uncapped,
}

/// What a present or an acquire says about the swapchain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SwapchainState {
    Optimal,
    /// Still usable, but no longer matches the surface: recreate it soon.
    Suboptimal,
    /// Unusable: recreate it before the next frame.
    OutOfDate,
}

/// A swapchain, its images and the semaphores of their frames.
pub struct Swapchain {
    raw: vk::SwapchainKHR,
    pub(super) images: Vec<vk::Image>,
    pub extent: vk::Extent2D,
    pub format: vk::Format,
    pub present_mode: vk::PresentModeKHR,
    /// Whether the images can be copied from ([`Swapchain::record_copy_out`]).
    pub readable: bool,
    /// Per renderer frame slot: signalled when the acquired image may be written.
    acquire: Vec<vk::Semaphore>,
    /// Per swapchain image: signalled when the frame's commands are done.
    present: Vec<vk::Semaphore>,
}

impl Context {
    fn surface_fns(&self) -> Result<&SurfaceFns> {
        self.surface
            .as_ref()
            .ok_or_else(|| Error::Unsupported("a window surface (headless context)".into()))
    }

    /// The extent a swapchain would have now: the surface's, or `wanted` clamped to
    /// what the surface allows where it lets the application choose. Zero while the
    /// window is minimised.
    pub fn surface_extent(&self, wanted: [u32; 2]) -> Result<vk::Extent2D> {
        let s = self.surface_fns()?;
        // SAFETY: a query on the chosen device and the context's surface.
        let caps = unsafe {
            s.surface_fns
                .get_physical_device_surface_capabilities(self.physical, s.surface)
        }
        .check("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")?;
        Ok(extent_of(&caps, wanted))
    }

    /// Creates a swapchain of `wanted` size (or the surface's) for `slots` frames in
    /// flight. The caller destroys the previous one first, after the device is idle.
    pub fn create_swapchain(
        &self,
        wanted: [u32; 2],
        pacing: PresentPacing,
        slots: usize,
    ) -> Result<Swapchain> {
        let s = self.surface_fns()?;
        let fns = s
            .swapchain_fns
            .as_ref()
            .expect("set by Context::for_window");
        // SAFETY: queries on the chosen device and the context's surface.
        let (caps, formats, modes) = unsafe {
            (
                s.surface_fns
                    .get_physical_device_surface_capabilities(self.physical, s.surface)
                    .check("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")?,
                s.surface_fns
                    .get_physical_device_surface_formats(self.physical, s.surface)
                    .check("vkGetPhysicalDeviceSurfaceFormatsKHR")?,
                s.surface_fns
                    .get_physical_device_surface_present_modes(self.physical, s.surface)
                    .check("vkGetPhysicalDeviceSurfacePresentModesKHR")?,
            )
        };
        if !caps
            .supported_usage_flags
            .contains(vk::ImageUsageFlags::TRANSFER_DST)
        {
            return Err(Error::Unsupported(
                "swapchain images that can be blitted to (TRANSFER_DST)".into(),
            ));
        }
        // An sRGB format, like the frame image, so that the blit keeps its values.
        let format = formats
            .iter()
            .find(|f| {
                matches!(
                    f.format,
                    vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB
                ) && f.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR
            })
            .or(formats.first())
            .copied()
            .ok_or_else(|| Error::Unsupported("any surface format".into()))?;
        self.require_format(
            format.format,
            vk::FormatFeatureFlags::BLIT_DST,
            "the swapchain (blit destination)",
        )?;
        let present_mode = match pacing {
            PresentPacing::Vsync => vk::PresentModeKHR::FIFO,
            PresentPacing::Uncapped => [vk::PresentModeKHR::MAILBOX, vk::PresentModeKHR::IMMEDIATE]
                .into_iter()
                .find(|m| modes.contains(m))
                .unwrap_or(vk::PresentModeKHR::FIFO),
        };
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let alpha = [
            vk::CompositeAlphaFlagsKHR::OPAQUE,
            vk::CompositeAlphaFlagsKHR::INHERIT,
            vk::CompositeAlphaFlagsKHR::PRE_MULTIPLIED,
            vk::CompositeAlphaFlagsKHR::POST_MULTIPLIED,
        ]
        .into_iter()
        .find(|a| caps.supported_composite_alpha.contains(*a))
        .unwrap_or(vk::CompositeAlphaFlagsKHR::OPAQUE);
        let extent = extent_of(&caps, wanted);
        let readable = caps
            .supported_usage_flags
            .contains(vk::ImageUsageFlags::TRANSFER_SRC);
        let mut usage = vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::COLOR_ATTACHMENT;
        if readable {
            usage |= vk::ImageUsageFlags::TRANSFER_SRC;
        }
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(s.surface)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            // Colour attachment (always supported for swapchains) for the UI pass;
            // transfer source, where supported, for window screenshots.
            .image_usage(usage)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(alpha)
            .present_mode(present_mode)
            .clipped(true);
        let raw = {
            let _loader_devices = super::context::loader_devices_read();
            // SAFETY: the surface is live and supports every value chosen above.
            unsafe { fns.create_swapchain(&info, None) }.check("vkCreateSwapchainKHR")?
        };
        self.name(raw, "swapchain");
        // SAFETY: `raw` was just created.
        let images = match unsafe { fns.get_swapchain_images(raw) } {
            Ok(i) => i,
            Err(r) => {
                // SAFETY: nothing uses the new swapchain yet.
                unsafe { fns.destroy_swapchain(raw, None) };
                return Err(r).check("vkGetSwapchainImagesKHR");
            }
        };
        let mut swapchain = Swapchain {
            raw,
            images,
            extent,
            format: format.format,
            present_mode,
            readable,
            acquire: Vec::new(),
            present: Vec::new(),
        };
        let created = (|| {
            for i in 0..slots {
                let s = self.create_semaphore(&format!("frame {i}: swapchain image acquired"))?;
                swapchain.acquire.push(s);
            }
            for (i, &image) in swapchain.images.iter().enumerate() {
                self.name(image, &format!("swapchain image {i}"));
                let s = self.create_semaphore(&format!("swapchain image {i}: frame done"))?;
                swapchain.present.push(s);
            }
            Ok(())
        })();
        match created {
            Ok(()) => Ok(swapchain),
            Err(e) => {
                self.destroy_swapchain(swapchain);
                Err(e)
            }
        }
    }

    /// Destroys a swapchain and its semaphores; the device must be idle.
    pub fn destroy_swapchain(&self, swapchain: Swapchain) {
        let Ok(s) = self.surface_fns() else { return };
        let fns = s
            .swapchain_fns
            .as_ref()
            .expect("set by Context::for_window");
        // SAFETY: the caller waited for the device, so nothing uses these any more.
        unsafe {
            for sem in swapchain.acquire.into_iter().chain(swapchain.present) {
                self.device.destroy_semaphore(sem, None);
            }
            fns.destroy_swapchain(swapchain.raw, None);
        }
    }

    fn create_semaphore(&self, name: &str) -> Result<vk::Semaphore> {
        // SAFETY: plain object creation.
        let sem = unsafe {
            self.device
                .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
        }
        .check("vkCreateSemaphore")?;
        self.name(sem, name);
        Ok(sem)
    }

    /// Acquires the next image for frame slot `slot`, whose fence the caller has waited
    /// for. `None` when the swapchain is out of date (nothing was acquired).
    pub fn acquire_image(
        &self,
        swapchain: &Swapchain,
        slot: usize,
    ) -> Result<Option<(u32, SwapchainState)>> {
        let fns = self.surface_fns()?.swapchain_fns.as_ref().expect("set");
        // SAFETY: the slot's semaphore is unsignalled: its last wait has completed.
        let acquired = unsafe {
            fns.acquire_next_image(
                swapchain.raw,
                u64::MAX,
                swapchain.acquire[slot],
                vk::Fence::null(),
            )
        };
        match acquired {
            Ok((index, false)) => Ok(Some((index, SwapchainState::Optimal))),
            Ok((index, true)) => Ok(Some((index, SwapchainState::Suboptimal))),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(None),
            Err(r) => Err(r).check("vkAcquireNextImageKHR"),
        }
    }

    /// Presents image `index` once its frame's commands are done.
    pub fn present(&self, swapchain: &Swapchain, index: u32) -> Result<SwapchainState> {
        let fns = self.surface_fns()?.swapchain_fns.as_ref().expect("set");
        let waits = [swapchain.present[index as usize]];
        let chains = [swapchain.raw];
        let indices = [index];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&chains)
            .image_indices(&indices);
        // SAFETY: the image was acquired and the submission that signals `waits` is queued.
        match unsafe { fns.queue_present(self.queue, &info) } {
            Ok(false) => Ok(SwapchainState::Optimal),
            Ok(true) => Ok(SwapchainState::Suboptimal),
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(SwapchainState::OutOfDate),
            Err(r) => Err(r).check("vkQueuePresentKHR"),
        }
    }
}

impl Swapchain {
    /// Records, at the end of a frame (after the blit, or the UI pass, left image
    /// `index` ready to present), a copy of that image into `buffer` (host-visible,
    /// `width * height * 4` bytes, texels in the swapchain's format), readable by the
    /// host once the frame's fence is signalled. The image goes back to PRESENT_SRC.
    pub fn record_copy_out(&self, rec: &Recorder<'_>, index: u32, buffer: &Buffer) {
        let copy = ImageCopyOut {
            image: self.images[index as usize],
            all_aspects: vk::ImageAspectFlags::COLOR,
            aspect: vk::ImageAspectFlags::COLOR,
            layout: vk::ImageLayout::PRESENT_SRC_KHR,
            extent: self.extent,
        };
        // SAFETY: outside any render pass; the image is acquired, in PRESENT_SRC after
        // this frame's writes, and was created with TRANSFER_SRC (`readable`); the
        // buffer holds the whole image.
        unsafe { copy.record(&rec.ctx.device, rec.cmd, buffer.raw) };
    }

    /// What the frame's submission waits for and at which stage: the acquire, before
    /// the blit writes the image.
    pub fn wait_for(&self, slot: usize) -> (vk::Semaphore, vk::PipelineStageFlags) {
        (self.acquire[slot], vk::PipelineStageFlags::TRANSFER)
    }

    /// What the frame's submission signals for the present of image `index`.
    pub fn signal_for(&self, index: u32) -> vk::Semaphore {
        self.present[index as usize]
    }

    /// Records the blit of `frame` (in `frame_layout`, written by an earlier render
    /// pass whose external dependency makes its writes visible to transfers) into
    /// swapchain image `index`, scaled to fit, and leaves that image ready to present.
    pub fn record_blit(
        &self,
        rec: &Recorder<'_>,
        frame: &Image,
        frame_layout: vk::ImageLayout,
        index: u32,
    ) {
        self.record_blit_then(rec, frame, frame_layout, index, false);
    }

    /// As [`Swapchain::record_blit`]; with `ui` the image is left in
    /// COLOR_ATTACHMENT_OPTIMAL, its writes visible to colour attachment reads and
    /// writes, for the UI pass ([`crate::vk::UiPass`]), which leaves it ready to present.
    pub fn record_blit_then(
        &self,
        rec: &Recorder<'_>,
        frame: &Image,
        frame_layout: vk::ImageLayout,
        index: u32,
        ui: bool,
    ) {
        let image = self.images[index as usize];
        let range = subresource_range(vk::ImageAspectFlags::COLOR);
        // From UNDEFINED: the previous contents are not needed. The source stage is
        // the stage the acquire semaphore is waited at, so the transition follows it.
        let to_dst = [vk::ImageMemoryBarrier::default()
            .image(image)
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .src_access_mask(vk::AccessFlags::empty())
            .dst_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .subresource_range(range)];
        let (after_layout, after_stage, after_access) = if ui {
            (
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT,
                vk::AccessFlags::COLOR_ATTACHMENT_READ | vk::AccessFlags::COLOR_ATTACHMENT_WRITE,
            )
        } else {
            (
                vk::ImageLayout::PRESENT_SRC_KHR,
                vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                vk::AccessFlags::empty(),
            )
        };
        let to_present = [vk::ImageMemoryBarrier::default()
            .image(image)
            .old_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .new_layout(after_layout)
            .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .dst_access_mask(after_access)
            .subresource_range(range)];
        let layers = vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        };
        let corner = |e: vk::Extent2D| vk::Offset3D {
            x: e.width as i32,
            y: e.height as i32,
            z: 1,
        };
        let src = frame.extent();
        let region = [vk::ImageBlit::default()
            .src_subresource(layers)
            .src_offsets([vk::Offset3D::default(), corner(src)])
            .dst_subresource(layers)
            .dst_offsets([vk::Offset3D::default(), corner(self.extent)])];
        // Same size (the usual case): a copy, texel for texel.
        let filter = if src == self.extent {
            vk::Filter::NEAREST
        } else {
            vk::Filter::LINEAR
        };
        let d = &rec.ctx.device;
        // SAFETY: outside any render pass; both images are live, `frame` is in
        // `frame_layout` and was created with TRANSFER_SRC, the swapchain image with
        // TRANSFER_DST, and the format was checked for BLIT_DST.
        unsafe {
            d.cmd_pipeline_barrier(
                rec.cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &to_dst,
            );
            d.cmd_blit_image(
                rec.cmd,
                frame.raw,
                frame_layout,
                image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
                filter,
            );
            d.cmd_pipeline_barrier(
                rec.cmd,
                vk::PipelineStageFlags::TRANSFER,
                after_stage,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &to_present,
            );
        }
    }
}

fn extent_of(caps: &vk::SurfaceCapabilitiesKHR, wanted: [u32; 2]) -> vk::Extent2D {
    if caps.current_extent.width != u32::MAX {
        return caps.current_extent;
    }
    vk::Extent2D {
        width: wanted[0].clamp(caps.min_image_extent.width, caps.max_image_extent.width),
        height: wanted[1].clamp(caps.min_image_extent.height, caps.max_image_extent.height),
    }
}
