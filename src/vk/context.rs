//! Instance, device choice, queue, allocator, and one-shot command submission.

use std::ffi::{CStr, c_char};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, RwLock, RwLockReadGuard, RwLockWriteGuard};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use raw_window_handle::{HasDisplayHandle, HasWindowHandle, RawDisplayHandle, RawWindowHandle};

use super::debug::{DebugUtils, ValidationReport, messenger_callback};
use super::guard::Guard;
use super::{Check, Error, Result};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// The Vulkan loader keeps every logical device of the process in one list. Up to
/// KhronosGroup/Vulkan-Loader#2018 (Debian 12 ships 1.3.239) `vkCreateDevice` and
/// `vkDestroyDevice` add and free its nodes without a lock, while
/// `vkSetDebugUtilsObjectNameEXT`, device proc-address lookups and
/// `vkCreateSwapchainKHR` walk it: contexts made and dropped on several threads at
/// once (the test suite's) read freed nodes. Creating and destroying a device holds
/// this lock for writing; the calls that walk the list hold it for reading.
static LOADER_DEVICES: RwLock<()> = RwLock::new(());

/// Held while a call walks the loader's device list (see [`LOADER_DEVICES`]).
pub(super) fn loader_devices_read() -> RwLockReadGuard<'static, ()> {
    // The lock guards no data of ours: a thread that panicked holding it left
    // nothing half-done here.
    LOADER_DEVICES.read().unwrap_or_else(|e| e.into_inner())
}

fn loader_devices_write() -> RwLockWriteGuard<'static, ()> {
    LOADER_DEVICES.write().unwrap_or_else(|e| e.into_inner())
}

/// What the caller wants of the context.
#[derive(Clone, Debug, Default)]
pub struct ContextDesc {
    /// Enable `VK_LAYER_KHRONOS_validation`, with synchronisation validation, and count
    /// its errors.
    pub validate: bool,
    /// Case-insensitive substring of the device name; `None` picks the best device.
    pub device: Option<String>,
    /// `VK_EXT_shader_stencil_export` (the stencil slab test): `None` enables it where
    /// the device has it, `Some(true)` requires it, `Some(false)` leaves it off.
    pub stencil_export: Option<bool>,
    /// With `validate`, GPU-assisted validation as well: shaders are instrumented to
    /// report out-of-bounds buffer and descriptor accesses as they run. On lavapipe
    /// (Mesa 22.3, layers 1.3.239) the instrumented form of most of the renderer's
    /// pipelines fails to build (`spirv_to_nir`: "Invalid back or cross-edge in the
    /// CFG"), so only tests that build their own pipelines turn it on.
    pub gpu_assisted: bool,
    /// Subgroup operations in fragment shaders (the camera pass visits only the objects
    /// some ray of a subgroup may meet): `None` uses them where the device has them,
    /// `Some(true)` requires them, `Some(false)` leaves them off.
    pub fragment_subgroups: Option<bool>,
}

/// What was chosen, for printing and for results files.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DeviceInfo {
    pub name: String,
    pub kind: String,
    pub api_version: String,
    pub driver_version: String,
    pub driver_name: String,
    pub timestamp_period_ns: f32,
    pub timestamp_valid_bits: u32,
    /// `VK_EXT_shader_stencil_export` is enabled.
    #[serde(skip)]
    pub stencil_export: bool,
    /// Fragment shaders may use subgroup arithmetic (`subgroupOr`).
    pub fragment_subgroups: bool,
    /// `fillModeNonSolid` is supported (and enabled): line polygon mode for wireframes.
    #[serde(skip)]
    pub wireframe: bool,
    /// The limits the renderer sizes its buffers, images and dispatches by.
    pub limits: Limits,
}

/// The device limits that bound what a renderer may create and dispatch.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Limits {
    /// `maxStorageBufferRange`: the largest storage buffer a descriptor may bind.
    pub max_storage_buffer_range: u64,
    /// `maxMemoryAllocationSize` (Vulkan 1.1): the largest single allocation.
    pub max_memory_allocation_size: u64,
    /// `maxImageDimension2D`: the largest side of a 2D image.
    pub max_image_dimension_2d: u32,
    /// `maxComputeWorkGroupCount[0]` and `[1]`.
    pub max_compute_work_groups: [u32; 2],
    /// `maxPushConstantsSize`, bytes.
    pub max_push_constants_size: u32,
}

impl Limits {
    /// The largest storage buffer the renderer may create and bind whole.
    pub fn max_storage_buffer(&self) -> u64 {
        self.max_storage_buffer_range
            .min(self.max_memory_allocation_size)
    }
}

/// The device and everything created once per run.
pub struct Context {
    // Field order is not drop order: `Drop` below destroys explicitly.
    pub(super) entry: ash::Entry,
    pub(super) instance: ash::Instance,
    pub(super) physical: vk::PhysicalDevice,
    pub(super) device: ash::Device,
    pub(super) queue: vk::Queue,
    pub(super) queue_family: u32,
    pub(super) allocator: ManuallyDrop<Mutex<Allocator>>,
    pub(super) debug: Option<DebugUtils>,
    messenger: vk::DebugUtilsMessengerEXT,
    validation: Arc<ValidationReport>,
    pub(super) command_pool: vk::CommandPool,
    command_buffer: vk::CommandBuffer,
    fence: vk::Fence,
    /// The window's surface and the extension functions that use it, for a context
    /// made by [`Context::for_window`].
    pub(super) surface: Option<super::swapchain::SurfaceFns>,
    pub info: DeviceInfo,
    /// Creations left before one is made to fail ([`Context::fail_creation_after`]);
    /// `u64::MAX`: none is.
    fail_countdown: AtomicU64,
}

impl Context {
    /// A headless context: nothing is presented.
    pub fn new(desc: &ContextDesc) -> Result<Self> {
        Self::create(desc, None)
    }

    /// A context that presents to `window`: the surface instance extensions and
    /// `VK_KHR_swapchain` are enabled, and the chosen queue family must be able to
    /// present to the window's surface. The window must outlive the context.
    pub fn for_window(
        desc: &ContextDesc,
        window: &(impl HasDisplayHandle + HasWindowHandle),
    ) -> Result<Self> {
        let handle_error = |e: raw_window_handle::HandleError| {
            Error::Unsupported(format!("a usable window handle ({e})"))
        };
        let display = window.display_handle().map_err(handle_error)?.as_raw();
        let window = window.window_handle().map_err(handle_error)?.as_raw();
        Self::create(desc, Some((display, window)))
    }

    fn create(
        desc: &ContextDesc,
        window: Option<(RawDisplayHandle, RawWindowHandle)>,
    ) -> Result<Self> {
        // SAFETY: loading the system loader library; its entry points are trusted.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| Error::NoLoader(e.to_string()))?;

        // SAFETY: plain enumeration calls on a loaded entry.
        let layers = unsafe { entry.enumerate_instance_layer_properties() }
            .check("vkEnumerateInstanceLayerProperties")?;
        let extensions = unsafe { entry.enumerate_instance_extension_properties(None) }
            .check("vkEnumerateInstanceExtensionProperties")?;
        let has_layer = |name: &CStr| layers.iter().any(|l| l.layer_name_as_c_str() == Ok(name));
        let has_ext = |name: &CStr| {
            extensions
                .iter()
                .any(|e| e.extension_name_as_c_str() == Ok(name))
        };
        if desc.validate && !has_layer(VALIDATION_LAYER) {
            return Err(Error::NoValidationLayer);
        }
        let debug_utils = has_ext(ash::ext::debug_utils::NAME);
        // The layer's own extension: which validation beyond the default to turn on.
        let validation_features = desc.validate
            && unsafe { entry.enumerate_instance_extension_properties(Some(VALIDATION_LAYER)) }
                .check("vkEnumerateInstanceExtensionProperties (validation layer)")?
                .iter()
                .any(|e| e.extension_name_as_c_str() == Ok(ash::ext::validation_features::NAME));

        let app = vk::ApplicationInfo::default()
            .application_name(c"caustics")
            .engine_name(c"caustics")
            .api_version(vk::API_VERSION_1_2);
        let layer_names: Vec<*const c_char> = if desc.validate {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            vec![]
        };
        let mut ext_names: Vec<*const c_char> = if debug_utils {
            vec![ash::ext::debug_utils::NAME.as_ptr()]
        } else {
            vec![]
        };
        if validation_features {
            ext_names.push(ash::ext::validation_features::NAME.as_ptr());
        }
        let mut enabled_checks = vec![vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        if desc.gpu_assisted {
            enabled_checks.push(vk::ValidationFeatureEnableEXT::GPU_ASSISTED);
        }
        let mut features_info =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_checks);
        if let Some((display, _)) = window {
            let required = ash_window::enumerate_required_extensions(display)
                .check("vkEnumerateInstanceExtensionProperties (surface)")?;
            for &name in required {
                // SAFETY: ash-window returns pointers to static NUL-terminated names.
                let name = unsafe { CStr::from_ptr(name) };
                if !has_ext(name) {
                    return Err(Error::Unsupported(format!(
                        "the instance extension {} needed to show a window",
                        name.to_string_lossy()
                    )));
                }
            }
            ext_names.extend_from_slice(required);
        }

        let validation = Arc::new(ValidationReport::default());
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                    | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(messenger_callback))
            .user_data(Arc::as_ptr(&validation) as *mut _);
        let mut instance_info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_names)
            .enabled_extension_names(&ext_names);
        if debug_utils && desc.validate {
            // Also catches messages from instance creation itself.
            instance_info = instance_info.push_next(&mut messenger_info);
        }
        if validation_features {
            instance_info = instance_info.push_next(&mut features_info);
        }
        // SAFETY: the create info and everything it points to outlive the call.
        let instance =
            unsafe { entry.create_instance(&instance_info, None) }.map_err(|r| match r {
                vk::Result::ERROR_INCOMPATIBLE_DRIVER => Error::NoDevice,
                result => Error::Call {
                    call: "vkCreateInstance",
                    result,
                },
            })?;

        // From here each object is guarded: an early return destroys, in reverse order,
        // what was made so far.
        let instance = Guard::new(instance, |instance| {
            // SAFETY: only on an error path; everything made from the instance was
            // destroyed first (its guards were declared later).
            unsafe { instance.destroy_instance(None) }
        });

        let debug_instance =
            debug_utils.then(|| ash::ext::debug_utils::Instance::new(&entry, &instance));
        let messenger = match (&debug_instance, desc.validate) {
            // SAFETY: the report the messenger points to is kept alive by `validation`.
            (Some(d), true) => unsafe { d.create_debug_utils_messenger(&messenger_info, None) }
                .check("vkCreateDebugUtilsMessengerEXT")?,
            _ => vk::DebugUtilsMessengerEXT::null(),
        };
        let messenger = Guard::new(messenger, {
            let debug_instance = debug_instance.clone();
            move |messenger| {
                if let Some(d) = debug_instance
                    && messenger != vk::DebugUtilsMessengerEXT::null()
                {
                    // SAFETY: only on an error path, on the instance that made it.
                    unsafe { d.destroy_debug_utils_messenger(messenger, None) }
                }
            }
        });

        let surface = match window {
            None => None,
            Some((display, window)) => Some(super::swapchain::SurfaceFns::new(
                &entry, &instance, display, window,
            )?),
        };
        let surface = Guard::new(surface, |surface| {
            if let Some(s) = surface {
                s.destroy();
            }
        });
        let (physical, queue_family) = pick_device(&instance, desc.device.as_deref())?;
        if let Some(s) = &*surface {
            s.check_present(physical, queue_family)?;
        }

        // SAFETY: `physical` came from this instance.
        let props = unsafe { instance.get_physical_device_properties(physical) };
        let device_exts = unsafe { instance.enumerate_device_extension_properties(physical) }
            .check("vkEnumerateDeviceExtensionProperties")?;
        let has_stencil_export = device_exts
            .iter()
            .any(|e| e.extension_name_as_c_str() == Ok(ash::ext::shader_stencil_export::NAME));
        let stencil_export = match desc.stencil_export {
            Some(true) if !has_stencil_export => {
                return Err(Error::Unsupported("VK_EXT_shader_stencil_export".into()));
            }
            Some(wanted) => wanted,
            None => has_stencil_export,
        };
        let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut subgroup);
        // SAFETY: Vulkan 1.1 query on a device that reports 1.2 or later.
        unsafe { instance.get_physical_device_properties2(physical, &mut props2) };
        let has_fragment_subgroups = subgroup
            .supported_stages
            .contains(vk::ShaderStageFlags::FRAGMENT)
            && subgroup
                .supported_operations
                .contains(vk::SubgroupFeatureFlags::ARITHMETIC);
        let fragment_subgroups = match desc.fragment_subgroups {
            Some(true) if !has_fragment_subgroups => {
                return Err(Error::Unsupported(
                    "subgroup arithmetic in fragment shaders".into(),
                ));
            }
            Some(wanted) => wanted,
            None => has_fragment_subgroups,
        };

        let priorities = [1.0];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let mut device_ext_names: Vec<*const c_char> = if stencil_export {
            vec![ash::ext::shader_stencil_export::NAME.as_ptr()]
        } else {
            vec![]
        };
        if surface.is_some() {
            if !device_exts
                .iter()
                .any(|e| e.extension_name_as_c_str() == Ok(ash::khr::swapchain::NAME))
            {
                return Err(Error::Unsupported("VK_KHR_swapchain".into()));
            }
            device_ext_names.push(ash::khr::swapchain::NAME.as_ptr());
        }
        // SAFETY: `physical` came from this instance.
        let supported = unsafe { instance.get_physical_device_features(physical) };
        let wireframe = supported.fill_mode_non_solid == vk::TRUE;
        // The camera pass writes the frame and the water surface's images from
        // different pipelines, each masking the others' attachments.
        if supported.independent_blend != vk::TRUE {
            return Err(Error::Unsupported("the independentBlend feature".into()));
        }
        // The direct draws above the water clip their geometry at the water's lowest
        // level (glsl/direct.vert).
        if supported.shader_clip_distance != vk::TRUE {
            return Err(Error::Unsupported("the shaderClipDistance feature".into()));
        }
        let features = vk::PhysicalDeviceFeatures::default()
            .fill_mode_non_solid(wireframe)
            .independent_blend(true)
            .shader_clip_distance(true);
        let device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(&device_ext_names)
            .enabled_features(&features);
        // The device's guard is made once the lock is released: it takes the lock to
        // destroy the device.
        let (device, queue, allocator, debug) = {
            let _loader_devices = loader_devices_write();
            // SAFETY: the create info outlives the call; the extension was checked above.
            let device = unsafe { instance.create_device(physical, &device_info, None) }
                .check("vkCreateDevice")?;
            // SAFETY: queue 0 of the family requested above.
            let queue = unsafe { device.get_device_queue(queue_family, 0) };
            let allocator = Allocator::new(&AllocatorCreateDesc {
                instance: (*instance).clone(),
                device: device.clone(),
                physical_device: physical,
                // The defaults log leaks on shutdown.
                debug_settings: Default::default(),
                buffer_device_address: false,
                allocation_sizes: Default::default(),
            });
            let debug = debug_instance.map(|debug_instance| DebugUtils {
                device: ash::ext::debug_utils::Device::new(&instance, &device),
                instance: debug_instance,
            });
            (device, queue, allocator, debug)
        };
        let device = Guard::new(device, |device| {
            let _loader_devices = loader_devices_write();
            // SAFETY: only on an error path; the allocator and every object made from
            // the device were dropped or destroyed first.
            unsafe { device.destroy_device(None) }
        });
        // Declared after the device's guard, so dropped (on an error path) before it.
        let allocator = allocator.map_err(|source| Error::Allocation {
            name: "allocator".into(),
            source,
        })?;

        // SAFETY: plain object creation on a live device.
        let command_pool = unsafe {
            device.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(queue_family)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
        }
        .check("vkCreateCommandPool")?;
        let command_pool = Guard::new(command_pool, |pool| {
            // SAFETY: only on an error path; nothing was submitted. Its command buffer
            // goes with it.
            unsafe { device.destroy_command_pool(pool, None) }
        });
        // SAFETY: the pool is live.
        let command_buffer = unsafe {
            device.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(*command_pool)
                    .level(vk::CommandBufferLevel::PRIMARY)
                    .command_buffer_count(1),
            )
        }
        .check("vkAllocateCommandBuffers")?[0];
        // SAFETY: plain object creation on a live device.
        let fence = unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }
            .check("vkCreateFence")?;

        let mut info = device_info_of(&instance, physical, &props, queue_family, stencil_export);
        info.wireframe = wireframe;
        info.fragment_subgroups = fragment_subgroups;
        let surface = surface.keep().map(|s| s.with_device(&instance, &device));
        // Nothing below fails: the context takes everything over, and its `Drop`
        // destroys it.
        let command_pool = command_pool.keep();
        let ctx = Self {
            entry,
            instance: instance.keep(),
            physical,
            device: device.keep(),
            queue,
            queue_family,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            debug,
            messenger: messenger.keep(),
            validation,
            command_pool,
            command_buffer,
            fence,
            surface,
            info,
            fail_countdown: AtomicU64::new(u64::MAX),
        };
        ctx.name(ctx.device.handle(), "caustics device");
        ctx.name(ctx.queue, "graphics queue");
        ctx.name(command_pool, "frame command pool");
        ctx.name(command_buffer, "frame command buffer");
        ctx.name(fence, "frame fence");
        Ok(ctx)
    }

    pub fn device(&self) -> &ash::Device {
        &self.device
    }

    pub fn queue_family(&self) -> u32 {
        self.queue_family
    }

    pub fn validation(&self) -> &ValidationReport {
        &self.validation
    }

    /// The validation report, kept past the context: what the layers say while the
    /// device is destroyed (objects left alive) arrives after the last use of `self`.
    pub fn validation_report(&self) -> Arc<ValidationReport> {
        Arc::clone(&self.validation)
    }

    /// For tests of construction that fails part way: after `creations` more Vulkan
    /// objects are created through this context, the next creation fails with
    /// [`Error::Injected`] (once); `None` turns it off.
    #[doc(hidden)]
    pub fn fail_creation_after(&self, creations: Option<u64>) {
        self.fail_countdown
            .store(creations.unwrap_or(u64::MAX), Ordering::Relaxed);
    }

    /// Called before each creation: the failure [`Context::fail_creation_after`] asked for.
    pub(super) fn creation(&self, call: &'static str) -> Result<()> {
        let left = self.fail_countdown.load(Ordering::Relaxed);
        match left {
            u64::MAX => Ok(()),
            0 => {
                self.fail_countdown.store(u64::MAX, Ordering::Relaxed);
                Err(Error::Injected(call))
            }
            _ => {
                self.fail_countdown.store(left - 1, Ordering::Relaxed);
                Ok(())
            }
        }
    }

    pub(super) fn allocator(&self) -> MutexGuard<'_, Allocator> {
        // A poisoned lock means a panic elsewhere already; the allocator itself is intact.
        self.allocator.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Names a Vulkan object for validation messages and RenderDoc.
    pub fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(d) = &self.debug {
            d.name(handle, name);
        }
    }

    /// Opens a labelled region of a command buffer (a pass or a step inside it).
    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str, colour: [f32; 4]) {
        if let Some(d) = &self.debug {
            d.begin_label(cmd, name, colour);
        }
    }

    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        if let Some(d) = &self.debug {
            d.end_label(cmd);
        }
    }

    /// Records commands with `record`, submits them and waits for the device: the
    /// headless renderer's whole frame, and uploads and readbacks.
    pub fn submit_and_wait<T>(
        &self,
        record: impl FnOnce(vk::CommandBuffer) -> Result<T>,
    ) -> Result<T> {
        // Every submission of this command buffer is waited for, so it is idle here.
        self.begin_commands(self.command_buffer)?;
        let out = record(self.command_buffer)?;
        self.end_and_submit(self.command_buffer, self.fence)?;
        self.wait_and_reset(self.fence)?;
        Ok(out)
    }

    /// Checks that `format` supports `features` with optimal tiling.
    pub fn require_format(
        &self,
        format: vk::Format,
        features: vk::FormatFeatureFlags,
        what: &str,
    ) -> Result<()> {
        // SAFETY: a query on the chosen physical device.
        let props = unsafe {
            self.instance
                .get_physical_device_format_properties(self.physical, format)
        };
        if props.optimal_tiling_features.contains(features) {
            Ok(())
        } else {
            Err(Error::Unsupported(format!(
                "{format:?} with {features:?} for {what}"
            )))
        }
    }

    /// Picks the first of `candidates` that supports `features` with optimal tiling.
    pub fn pick_format(
        &self,
        candidates: &[vk::Format],
        features: vk::FormatFeatureFlags,
        what: &str,
    ) -> Result<vk::Format> {
        candidates
            .iter()
            .copied()
            .find(|f| self.require_format(*f, features, what).is_ok())
            .ok_or_else(|| Error::Unsupported(format!("a format among {candidates:?} for {what}")))
    }

    pub fn wait_idle(&self) -> Result<()> {
        // SAFETY: no other thread submits to this device.
        unsafe { self.device.device_wait_idle() }.check("vkDeviceWaitIdle")
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: owners destroyed their resources before dropping the context; the
        // allocator goes before the device, the messenger before the instance.
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_fence(self.fence, None);
            self.device.destroy_command_pool(self.command_pool, None);
            ManuallyDrop::drop(&mut self.allocator);
            let loader_devices = loader_devices_write();
            self.device.destroy_device(None);
            drop(loader_devices);
            // The surface goes after the swapchains made from it (their owners destroyed
            // them) and before the instance.
            if let Some(s) = self.surface.take() {
                s.destroy();
            }
            if let Some(d) = &self.debug
                && self.messenger != vk::DebugUtilsMessengerEXT::null()
            {
                d.instance
                    .destroy_debug_utils_messenger(self.messenger, None);
            }
            self.instance.destroy_instance(None);
        }
        let _ = &self.entry;
    }
}

/// Discrete, then integrated, then virtual, then CPU; or the one `wanted` names.
fn pick_device(
    instance: &ash::Instance,
    wanted: Option<&str>,
) -> Result<(vk::PhysicalDevice, u32)> {
    // SAFETY: enumeration on a live instance.
    let devices =
        unsafe { instance.enumerate_physical_devices() }.check("vkEnumeratePhysicalDevices")?;
    let mut candidates: Vec<(vk::PhysicalDevice, u32, String, u32)> = Vec::new();
    for pd in devices {
        // SAFETY: `pd` came from this instance.
        let props = unsafe { instance.get_physical_device_properties(pd) };
        let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
        let Some(family) = families.iter().position(|f| {
            f.queue_flags.contains(vk::QueueFlags::GRAPHICS) && f.timestamp_valid_bits > 0
        }) else {
            continue;
        };
        if props.api_version < vk::API_VERSION_1_2 {
            continue;
        }
        let name = props
            .device_name_as_c_str()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let rank = match props.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        };
        candidates.push((pd, family as u32, name, rank));
    }
    if candidates.is_empty() {
        return Err(Error::NoDevice);
    }
    candidates.sort_by_key(|c| c.3);
    match wanted {
        None => Ok((candidates[0].0, candidates[0].1)),
        Some(w) => candidates
            .iter()
            .find(|c| c.2.to_lowercase().contains(&w.to_lowercase()))
            .map(|c| (c.0, c.1))
            .ok_or_else(|| Error::UnknownDevice {
                wanted: w.to_string(),
                available: candidates
                    .iter()
                    .map(|c| format!("\"{}\"", c.2))
                    .collect::<Vec<_>>()
                    .join(", "),
            }),
    }
}

fn device_info_of(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    props: &vk::PhysicalDeviceProperties,
    family: u32,
    stencil_export: bool,
) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut maintenance3 = vk::PhysicalDeviceMaintenance3Properties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default()
        .push_next(&mut driver)
        .push_next(&mut maintenance3);
    // SAFETY: Vulkan 1.2 query on a device that reports 1.2 or later.
    unsafe { instance.get_physical_device_properties2(physical, &mut props2) };
    let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
    let v = props.api_version;
    let dv = props.driver_version;
    let driver_name = driver
        .driver_name_as_c_str()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let driver_info = driver
        .driver_info_as_c_str()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    DeviceInfo {
        name: props
            .device_name_as_c_str()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        kind: format!("{:?}", props.device_type),
        api_version: format!(
            "{}.{}.{}",
            vk::api_version_major(v),
            vk::api_version_minor(v),
            vk::api_version_patch(v)
        ),
        driver_version: if driver_info.is_empty() {
            format!(
                "{}.{}.{}",
                vk::api_version_major(dv),
                vk::api_version_minor(dv),
                vk::api_version_patch(dv)
            )
        } else {
            driver_info
        },
        driver_name,
        timestamp_period_ns: props.limits.timestamp_period,
        timestamp_valid_bits: families[family as usize].timestamp_valid_bits,
        stencil_export,
        fragment_subgroups: false,
        wireframe: false,
        limits: Limits {
            max_storage_buffer_range: props.limits.max_storage_buffer_range as u64,
            max_memory_allocation_size: maintenance3.max_memory_allocation_size,
            max_image_dimension_2d: props.limits.max_image_dimension2_d,
            max_compute_work_groups: [
                props.limits.max_compute_work_group_count[0],
                props.limits.max_compute_work_group_count[1],
            ],
            max_push_constants_size: props.limits.max_push_constants_size,
        },
    }
}
