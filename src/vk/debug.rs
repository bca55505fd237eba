//! Debug utils: the validation messenger, object names and command-buffer labels.
//!
//! Names and labels are no-ops when the extension is absent. The messenger counts
//! validation errors so that tests can fail on any, and forwards every message to
//! `log` with the object names Vulkan reports.

use std::ffi::{CStr, CString, c_void};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use ash::vk;

/// What the validation layers said during a context's life.
#[derive(Default, Debug)]
pub struct ValidationReport {
    errors: AtomicUsize,
    warnings: AtomicUsize,
    messages: Mutex<Vec<String>>,
}

impl ValidationReport {
    pub fn errors(&self) -> usize {
        self.errors.load(Ordering::SeqCst)
    }

    pub fn warnings(&self) -> usize {
        self.warnings.load(Ordering::SeqCst)
    }

    /// The first messages of severity warning or error, for a failing test to print.
    pub fn messages(&self) -> Vec<String> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }
}

const KEPT_MESSAGES: usize = 32;

/// # Safety
/// Called by the loader with `user_data` pointing at the `ValidationReport` owned by the
/// `Context`, which outlives the messenger.
pub(super) unsafe extern "system" fn messenger_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the loader passes valid callback data for the duration of the call.
    let message = unsafe {
        data.as_ref()
            .and_then(|d| (!d.p_message.is_null()).then(|| CStr::from_ptr(d.p_message)))
            .map(|m| m.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    // SAFETY: see the function's contract.
    let report = unsafe { (user_data as *const ValidationReport).as_ref() };
    let is_validation = kind.contains(vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION);
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        log::error!("vulkan: {message}");
        if let Some(r) = report {
            r.errors.fetch_add(1, Ordering::SeqCst);
            keep(r, format!("error: {message}"));
        }
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        log::warn!("vulkan: {message}");
        if let Some(r) = report.filter(|_| is_validation) {
            r.warnings.fetch_add(1, Ordering::SeqCst);
            keep(r, format!("warning: {message}"));
        }
    } else {
        log::debug!("vulkan: {message}");
    }
    vk::FALSE
}

fn keep(report: &ValidationReport, message: String) {
    if let Ok(mut m) = report.messages.lock()
        && m.len() < KEPT_MESSAGES
    {
        m.push(message);
    }
}

/// Object names and labels, present only when `VK_EXT_debug_utils` is.
pub(super) struct DebugUtils {
    pub(super) instance: ash::ext::debug_utils::Instance,
    pub(super) device: ash::ext::debug_utils::Device,
}

impl DebugUtils {
    pub(super) fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        let name = c_name(name);
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        let _loader_devices = super::context::loader_devices_read();
        // SAFETY: `handle` is a live object of this device; naming has no other effect.
        // A failure to name is not worth failing a frame for.
        let _ = unsafe { self.device.set_debug_utils_object_name(&info) };
    }

    pub(super) fn begin_label(&self, cmd: vk::CommandBuffer, name: &str, colour: [f32; 4]) {
        let name = c_name(name);
        let label = vk::DebugUtilsLabelEXT::default()
            .label_name(&name)
            .color(colour);
        // SAFETY: `cmd` is in the recording state.
        unsafe { self.device.cmd_begin_debug_utils_label(cmd, &label) };
    }

    pub(super) fn end_label(&self, cmd: vk::CommandBuffer) {
        // SAFETY: pairs with `begin_label` on the same recording command buffer.
        unsafe { self.device.cmd_end_debug_utils_label(cmd) };
    }
}

fn c_name(name: &str) -> CString {
    CString::new(name.replace('\0', " ")).unwrap_or_default()
}
