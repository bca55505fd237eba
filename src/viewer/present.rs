//! Presentation: the swapchain (made again on resize), each frame's render, blit, UI
//! and present, and what the viewer writes of a frame: screenshots of the frame and of
//! the window, and `--report-memory`'s lines.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use winit::event_loop::ActiveEventLoop;

use crate::output;
use crate::passes::{FRAMES_IN_FLIGHT, Renderer, camera};
use crate::vk::{Context, Swapchain, SwapchainState, UiPass};

use super::{FIXED_STEP, State, ViewOptions, ui};

impl State {
    /// Recreates the swapchain at the window's size, and the renderer if its size
    /// changed. Nothing may be in flight, so it waits for the device first.
    fn recreate(&mut self, opts: &ViewOptions) -> anyhow::Result<()> {
        self.ctx.wait_idle()?;
        // Nothing is in flight: what egui let go of can go now, before the UI pass may
        // be replaced.
        let freed: Vec<_> = self
            .pending
            .ui_frees
            .iter_mut()
            .flat_map(std::mem::take)
            .collect();
        if let Some(p) = self.ui_pass.as_mut().filter(|_| !freed.is_empty()) {
            p.free_textures(&freed)?;
        }
        let size = self.window.inner_size();
        let wanted = [size.width, size.height];
        let extent = self.ctx.surface_extent(wanted)?;
        if extent.width == 0 || extent.height == 0 {
            self.minimized = true;
            return Ok(());
        }
        if let Some(p) = self.ui_pass.as_mut() {
            p.detach(&self.ctx);
        }
        if let Some(s) = self.swapchain.take() {
            self.ctx.destroy_swapchain(s);
        }
        let swapchain = self
            .ctx
            .create_swapchain(wanted, opts.pacing, FRAMES_IN_FLIGHT)?;
        match self.ui_pass.as_mut() {
            Some(p) if p.format() == swapchain.format => p.attach(&self.ctx, &swapchain)?,
            _ => {
                // First swapchain (or, in theory, a new format): a new pass, and a new
                // egui context so that it sends its textures again.
                if let Some(p) = self.ui_pass.take() {
                    p.destroy(&self.ctx);
                    self.ui = ui::Ui::new(&self.window, &self.controls, self.ui.visible);
                }
                self.ui_pass = Some(UiPass::new(&self.ctx, &swapchain, FRAMES_IN_FLIGHT)?);
            }
        }
        let size = [swapchain.extent.width, swapchain.extent.height];
        log::info!(
            "swapchain {}x{}, {:?}, {:?}",
            size[0],
            size[1],
            swapchain.format,
            swapchain.present_mode
        );
        self.swapchain = Some(swapchain);
        if self.renderer.as_ref().map(|r| r.settings.size) != Some(size) {
            if let Some(r) = self.renderer.take() {
                r.destroy(&self.ctx);
            }
            self.renderer = Some(self.build_renderer(opts, size)?);
        }
        self.needs_recreate = false;
        Ok(())
    }

    /// Renders, blits and presents one frame, then applies what follows it: script
    /// steps, screenshots, the title, the end of a `--frames` run.
    pub(super) fn frame(
        &mut self,
        event_loop: &ActiveEventLoop,
        opts: &mut ViewOptions,
    ) -> anyhow::Result<()> {
        if self.needs_recreate && !self.minimized {
            self.recreate(opts)?;
        }
        if self.minimized || self.needs_recreate {
            return Ok(());
        }
        self.check_shaders(opts)?;
        self.live.apply_view(&mut opts.scene);
        let ui_frame = if self.ui.visible && self.ui_pass.is_some() {
            Some(self.run_ui(opts)?)
        } else {
            None
        };
        // Whether the script will be done once this frame is presented.
        let script_done = self.script.done(self.presented + 1);
        let (Some(renderer), Some(swapchain)) = (self.renderer.as_mut(), self.swapchain.as_ref())
        else {
            return Ok(());
        };
        renderer.debug_view = self.live.debug_view;
        renderer.toggles = self.live.toggles;
        if std::mem::take(&mut self.pending.reset_ripples) {
            renderer.ripples.reset();
        }
        for [x, z] in self.pending.ripples.drain(..) {
            renderer.ripples.add(x, z);
        }
        let ctx = &self.ctx;
        // The slot's last frame is done: its acquire semaphore is free, its timings in.
        if let Some(t) = renderer.wait_next(ctx)? {
            self.gpu_ms = Some(t.frame_ms());
            self.ui.push_timings(&t.passes());
        }
        let slot = renderer.next_slot();
        // That frame was the last to draw the textures egui let go of with it.
        let freed = std::mem::take(&mut self.pending.ui_frees[slot]);
        if let Some(pass) = self.ui_pass.as_mut().filter(|_| !freed.is_empty()) {
            pass.free_textures(&freed)?;
        }
        let Some((index, acquired)) = ctx.acquire_image(swapchain, slot)? else {
            self.needs_recreate = true;
            return Ok(());
        };
        let numbered = opts.capture_frame == Some(self.presented);
        let capturing = match opts.capture.as_mut() {
            Some(c) if numbered || self.pending.capture => {
                c.start();
                true
            }
            _ => false,
        };
        // The last frame of a `--frames` run with `--screenshot-window`: copy the
        // swapchain image out at the end of its commands.
        let last = opts.frames.is_some_and(|n| self.presented + 1 >= n) && script_done;
        let copy_out = if last && opts.window_screenshot.is_some() && !self.window_saved {
            anyhow::ensure!(
                swapchain.readable,
                "--screenshot-window: the swapchain's images cannot be copied from (no TRANSFER_SRC)"
            );
            let e = swapchain.extent;
            Some(ctx.create_buffer(
                e.width as u64 * e.height as u64 * 4,
                crate::vk::BufferUsageFlags::TRANSFER_DST,
                crate::vk::MemoryLocation::GpuToCpu,
                "window screenshot",
            )?)
        } else {
            None
        };
        let ui_pass = self.ui_pass.as_mut();
        let mut ui_drawn = Ok(());
        let record = |rec: &crate::vk::Recorder<'_>, frame: &crate::vk::Image| {
            match (ui_pass, &ui_frame) {
                (Some(pass), Some((primitives, pixels_per_point, _))) => {
                    swapchain.record_blit_then(rec, frame, camera::FRAME_LAYOUT, index, true);
                    ui_drawn = pass.record(rec, index, *pixels_per_point, primitives);
                }
                _ => swapchain.record_blit(rec, frame, camera::FRAME_LAYOUT, index),
            };
            if let Some(buffer) = &copy_out {
                swapchain.record_copy_out(rec, index, buffer);
            }
        };
        let submitted = renderer.submit_with(
            ctx,
            &opts.scene,
            self.live.time,
            &[swapchain.wait_for(slot)],
            &[swapchain.signal_for(index)],
            record,
        );
        if let Err(e) = submitted {
            if let Some(b) = copy_out {
                ctx.destroy_buffer(b);
            }
            return Err(e);
        }
        ui_drawn?;
        if let Some((_, _, free)) = ui_frame {
            // Freed when this slot's frame is done (egui replaced a texture).
            self.pending.ui_frees[slot].extend(free);
        }
        let presented = ctx.present(swapchain, index);
        if let Some(buffer) = copy_out {
            let saved = save_window(ctx, renderer, swapchain, &buffer, opts);
            ctx.destroy_buffer(buffer);
            saved?;
            self.window_saved = true;
        }
        let presented = presented?;
        if let Some(c) = opts.capture.as_mut().filter(|_| capturing) {
            self.pending.capture = false;
            match c.end() {
                Ok(path) => println!("RenderDoc capture: {}", path.display()),
                // A numbered capture is what the run was for; F9 may simply be tried again.
                Err(e) if numbered => return Err(e),
                Err(e) => eprintln!("F9: {e:#}"),
            }
        }
        if acquired != SwapchainState::Optimal || presented != SwapchainState::Optimal {
            self.needs_recreate = true;
        }
        self.presented += 1;
        self.rate.count();
        // After a submit: the renderer has drawn a frame to read the choice of.
        self.refresh_chosen()?;

        let now = Instant::now();
        if !self.live.paused {
            self.live.time += match opts.frames {
                Some(_) => FIXED_STEP,
                None => (now - self.last_tick).as_secs_f32(),
            };
        }
        self.last_tick = now;

        if self.pending.screenshot {
            self.pending.screenshot = false;
            let path = next_screenshot_path();
            self.save_frame(&path)?;
            println!("screenshot: {}", path.display());
        }
        self.run_script(event_loop, opts, false)?;
        self.update_title(false);
        if let Some(n) = opts.frames
            && self.presented >= n
            && self.script.done(self.presented)
            // The last script step ran this frame: one more for the window screenshot.
            && (opts.window_screenshot.is_none() || self.window_saved)
        {
            if opts.report_memory {
                self.report_memory();
            }
            if let Some(path) = &opts.screenshot {
                self.save_frame(path)?;
            }
            event_loop.exit();
        }
        Ok(())
    }

    /// Waits for the last frame and writes its image as PNG.
    fn save_frame(&mut self, path: &std::path::Path) -> anyhow::Result<()> {
        let Some(renderer) = self.renderer.as_mut() else {
            anyhow::bail!("no frame has been rendered yet");
        };
        if let Some(t) = renderer.finish(&self.ctx)?.pop() {
            self.gpu_ms = Some(t.frame_ms());
        }
        let image = output::read_frame(&self.ctx, renderer)?;
        output::write_image(path, &image)
    }

    /// Prints `memory: WxH ALLOCATIONS BYTES`: the renderer's size and the number and
    /// total size of the live gpu-allocator allocations (all of them, the renderer's and
    /// any other); then, on Linux, `rss: KIB KiB`, the process's resident set size.
    /// The RSS has a line of its own so that the `memory:` line stays comparable as a
    /// whole (the RSS of two moments is rarely equal).
    pub(super) fn report_memory(&self) {
        let size = self.renderer.as_ref().map_or_else(
            || "-".to_string(),
            |r| format!("{}x{}", r.settings.size[0], r.settings.size[1]),
        );
        let report = self.ctx.memory_report();
        let bytes: u64 = report.iter().map(|(_, b)| b).sum();
        println!("memory: {size} {} {bytes}", report.len());
        if let Some(kib) = resident_kib() {
            println!("rss: {kib} KiB");
        }
    }
}

/// Waits for the frame whose commands copied the swapchain image into `buffer` and
/// writes it as PNG to `--screenshot-window`.
fn save_window(
    ctx: &Context,
    renderer: &mut Renderer,
    swapchain: &Swapchain,
    buffer: &crate::vk::Buffer,
    opts: &ViewOptions,
) -> anyhow::Result<()> {
    let Some(path) = &opts.window_screenshot else {
        return Ok(());
    };
    renderer.finish(ctx)?;
    let e = swapchain.extent;
    let mut bytes = buffer
        .mapped_ref()
        .context("the window screenshot buffer is not mapped")?
        [..(e.width * e.height * 4) as usize]
        .to_vec();
    if matches!(
        swapchain.format,
        crate::vk::Format::B8G8R8A8_SRGB | crate::vk::Format::B8G8R8A8_UNORM
    ) {
        for texel in bytes.chunks_exact_mut(4) {
            texel.swap(0, 2);
        }
    }
    let image = image::RgbaImage::from_raw(e.width, e.height, bytes)
        .context("window screenshot of the wrong size")?;
    output::write_image(path, &image)?;
    println!("window screenshot: {}", path.display());
    Ok(())
}

/// The process's resident set size in KiB (`VmRSS` of `/proc/self/status`, the
/// kernel's count of resident pages that `/proc/self/statm` gives in pages), or `None`
/// where there is no such file. It includes heap pages the allocator holds free: a
/// shader compile's temporary heap (about 14 MiB) may stay resident after it.
fn resident_kib() -> Option<u64> {
    if !cfg!(target_os = "linux") {
        return None;
    }
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find_map(|l| l.strip_prefix("VmRSS:"))?;
    line.trim().strip_suffix("kB")?.trim().parse().ok()
}

/// `screenshot-001.png`, or the first number not taken, in the current folder.
fn next_screenshot_path() -> PathBuf {
    (1..)
        .map(|i| PathBuf::from(format!("screenshot-{i:03}.png")))
        .find(|p| !p.exists())
        .expect("some number is free")
}
