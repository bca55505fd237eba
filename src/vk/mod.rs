//! The Vulkan layer: the only place in the renderer that calls `unsafe` Vulkan.
//!
//! It owns the instance, the chosen physical device, one graphics queue, the
//! gpu-allocator that backs every buffer and image, and the debug-utils machinery
//! (validation messenger, object names, command labels). The passes above it speak in
//! terms of [`Buffer`], [`Image`], render passes and pipelines created through
//! [`Context`], each with a name that reaches validation messages and RenderDoc.
//!
//! Lifetime: resources are destroyed explicitly, by their owners, in reverse order of
//! creation; [`Context`] itself is dropped last and waits for the device to go idle.
//! Construction that fails part way destroys what it made so far, in reverse order,
//! through the scope guards of `guard`.
//! Synchronisation is the classic render-pass model: every pass declares its
//! attachments' initial and final layouts and its external dependencies, so the frame
//! needs no free-standing barriers except around copies.

mod commands;
mod context;
mod debug;
mod guard;
mod pipeline;
mod resources;
mod swapchain;
mod timestamps;
mod ui;

pub use ash::vk;
// Plain Vulkan types (formats, layouts, flags, handles) under the layer's name, so the
// passes write `vk::Format`; the layer's own `Buffer`, `Image`, `Result` take precedence.
pub use ash::vk::*;
pub use commands::{Clear, DescriptorWrite, Recorder};
pub use context::{Context, ContextDesc, DeviceInfo, Limits};
pub use debug::ValidationReport;
pub use gpu_allocator::MemoryLocation;
pub(crate) use guard::Guard;
pub use pipeline::{AttachmentDesc, Blend, GraphicsPipelineDesc, VertexInput};
pub use resources::{Buffer, Image, ImageDesc, has_stencil};
pub use swapchain::{PresentPacing, Swapchain, SwapchainState};
pub use timestamps::TimestampPool;
pub use ui::UiPass;

/// Errors of the Vulkan layer, typed so that callers can tell a missing driver from a
/// lost device.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(
        "cannot load the Vulkan loader ({0}); install it (Debian/Ubuntu: apt-get install libvulkan1 mesa-vulkan-drivers)"
    )]
    NoLoader(String),
    #[error(
        "no Vulkan device found; install a driver (Debian/Ubuntu: apt-get install mesa-vulkan-drivers for lavapipe)"
    )]
    NoDevice,
    #[error("no Vulkan device matches \"{wanted}\"; available: {available}")]
    UnknownDevice { wanted: String, available: String },
    #[error(
        "Vulkan validation layers requested but VK_LAYER_KHRONOS_validation is not installed (Debian/Ubuntu: apt-get install vulkan-validationlayers)"
    )]
    NoValidationLayer,
    #[error("{0} failed: a failure injected for a test")]
    Injected(&'static str),
    #[error("the Vulkan device was lost during {0}")]
    DeviceLost(&'static str),
    #[error("{call} failed: {result}")]
    Call {
        call: &'static str,
        result: vk::Result,
    },
    #[error("GPU memory allocation for {name} failed: {source}")]
    Allocation {
        name: String,
        source: gpu_allocator::AllocationError,
    },
    #[error("the Vulkan device lacks {0}")]
    Unsupported(String),
}

pub type Result<T> = std::result::Result<T, Error>;

/// Attaches the name of the failed call to a raw Vulkan result.
pub(crate) trait Check<T> {
    fn check(self, call: &'static str) -> Result<T>;
}

impl<T> Check<T> for std::result::Result<T, vk::Result> {
    fn check(self, call: &'static str) -> Result<T> {
        self.map_err(|result| match result {
            vk::Result::ERROR_DEVICE_LOST => Error::DeviceLost(call),
            result => Error::Call { call, result },
        })
    }
}
