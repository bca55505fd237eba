//! RenderDoc frame captures through its in-application API (the `renderdoc` crate),
//! for `--renderdoc-capture FRAME`.
//!
//! This module owns the loaded RenderDoc library (`librenderdoc.so`, opened in-process),
//! the capture file path template, and the bracketing of one frame's GPU work.
//! RenderDoc must be loaded before the Vulkan instance exists, so that its capture layer
//! sees every object being created: [`FrameCapture::load`] runs first, and the frame to
//! capture is bracketed with [`FrameCapture::start`] and [`FrameCapture::end`].
//!
//! Captures use a null device and window: RenderDoc's wildcard, which captures the one
//! Vulkan device this process creates (headless, there is no window).

use std::path::{Path, PathBuf};
use std::ptr;

use anyhow::Context as _;
use renderdoc::{InputButton, OverlayBits, RenderDoc, V141};

/// Environment variable that enables RenderDoc's implicit Vulkan layer (see
/// `renderdoc_capture.json`, `enable_environment`).
const LAYER_ENABLE_ENV: &str = "ENABLE_VULKAN_RENDERDOC_CAPTURE";

/// A loaded RenderDoc and at most one capture in progress.
pub struct FrameCapture {
    api: RenderDoc<V141>,
    template: PathBuf,
    /// Number of captures RenderDoc had written when [`Self::start`] ran; `None` when
    /// no capture is in progress.
    started_with: Option<u32>,
}

impl FrameCapture {
    /// Loads RenderDoc and sets where captures go (`template` plus RenderDoc's suffix).
    /// Fails with a clear message when RenderDoc is not installed.
    pub fn load(template: &Path) -> anyhow::Result<FrameCapture> {
        // The crate panics on templates that are not UTF-8 or hold a NUL: refuse them here.
        match template.to_str() {
            Some(s) if !s.is_empty() && !s.contains('\0') => {}
            _ => anyhow::bail!(
                "the RenderDoc capture template {} must be a non-empty UTF-8 path",
                template.display()
            ),
        }
        let mut api = RenderDoc::<V141>::new().map_err(|e| {
            anyhow::anyhow!(
                "RenderDoc is not installed (Debian/Ubuntu: apt-get install librenderdoc): {}",
                error_chain(&e)
            )
        })?;
        // Loading librenderdoc.so registers its implicit Vulkan layer for this process by
        // setting this variable (checked with RenderDoc 1.24: it overrides even a "0"), so
        // the instance created next is captured. Should a RenderDoc build not do so, say
        // why the capture will come out empty rather than guess at the environment.
        if std::env::var_os(LAYER_ENABLE_ENV).is_none_or(|v| v != "1") {
            log::warn!(
                "RenderDoc did not set {LAYER_ENABLE_ENV}=1: its Vulkan layer may stay \
                 inactive and the capture empty (set it before starting the program)"
            );
        }
        if let Some(dir) = template.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| {
                format!(
                    "cannot create the RenderDoc capture folder {}",
                    dir.display()
                )
            })?;
        }
        api.set_capture_file_path_template(template);
        let (major, minor, patch) = api.get_api_version();
        log::info!(
            "RenderDoc API {major}.{minor}.{patch} loaded; captures go to {}_*.rdc",
            template.display()
        );
        Ok(FrameCapture {
            api,
            template: template.to_path_buf(),
            started_with: None,
        })
    }

    /// For a window whose keys the application handles: RenderDoc's own capture keys
    /// (F12, Print Screen) and focus keys are turned off, and so is its overlay, which
    /// would name those keys and draw over the presented images.
    pub fn leave_keys_to_the_application(&mut self) {
        self.api.set_capture_keys::<InputButton>(&[]);
        self.api.set_focus_toggle_keys::<InputButton>(&[]);
        self.api
            .mask_overlay_bits(OverlayBits::empty(), OverlayBits::empty());
    }

    /// Starts capturing all GPU work of every device until [`Self::end`]. A second call
    /// while a capture is in progress does nothing.
    pub fn start(&mut self) {
        if self.started_with.is_some() {
            return;
        }
        self.started_with = Some(self.api.get_num_captures());
        self.api.start_frame_capture(ptr::null(), ptr::null());
    }

    /// Ends the capture started by [`Self::start`] and returns the capture file.
    pub fn end(&mut self) -> anyhow::Result<PathBuf> {
        let Some(before) = self.started_with.take() else {
            anyhow::bail!("no RenderDoc capture was started");
        };
        self.api.end_frame_capture(ptr::null(), ptr::null());
        let count = self.api.get_num_captures();
        if count <= before {
            anyhow::bail!(
                "RenderDoc wrote no capture for {}: its Vulkan layer was not active when \
                 the instance was created",
                self.template.display()
            );
        }
        let (path, _time) = self
            .api
            .get_capture(count - 1)
            .context("RenderDoc lists a capture it cannot describe")?;
        if !path.is_file() {
            anyhow::bail!(
                "RenderDoc reported capture {} but the file is missing",
                path.display()
            );
        }
        Ok(path)
    }
}

/// `error: cause: cause ...` on one line.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}
