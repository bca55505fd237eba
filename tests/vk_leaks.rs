//! Construction that fails part way leaks nothing: a buffer or an image whose raw
//! object exists but whose memory cannot be allocated is destroyed before the error
//! returns. The validation layer reports objects still alive when the device is
//! destroyed, after the last moment `ctx.validation()` can be read, so its messages
//! are also caught from the log (the messenger forwards each one there).

mod common;

use std::sync::{Mutex, Once};

use caustics::vk::{self, Context, Error, ImageDesc, MemoryLocation};

static VULKAN_ERRORS: Mutex<Vec<String>> = Mutex::new(Vec::new());

struct Capture;

impl log::Log for Capture {
    fn enabled(&self, metadata: &log::Metadata<'_>) -> bool {
        metadata.level() <= log::Level::Error
    }

    fn log(&self, record: &log::Record<'_>) {
        let message = record.args().to_string();
        if record.level() == log::Level::Error && message.starts_with("vulkan:") {
            VULKAN_ERRORS
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .push(message);
        }
    }

    fn flush(&self) {}
}

fn capture_vulkan_errors() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        log::set_logger(&Capture).expect("no other logger in this test binary");
        log::set_max_level(log::LevelFilter::Error);
    });
}

/// Drops the context and fails on any validation error reported up to and during its
/// destruction (leaked objects among them).
fn assert_clean_drop(ctx: common::TestContext, what: &str) {
    common::assert_no_validation_errors(&ctx);
    drop(ctx);
    let errors = std::mem::take(&mut *VULKAN_ERRORS.lock().unwrap_or_else(|e| e.into_inner()));
    assert!(
        errors.is_empty(),
        "{what}: validation errors up to the device's destruction:\n{}",
        errors.join("\n")
    );
}

fn no_allocation_named(ctx: &Context, name: &str) {
    let report = ctx.memory_report();
    assert!(
        report.iter().all(|(n, _)| !n.starts_with(name)),
        "allocations left behind: {report:?}"
    );
}

const GIB: u64 = 1 << 30;

/// 16384 x 16384 texels of 16 bytes: 4 GiB, more than lavapipe's 2 GiB heap, so the
/// image is created and its allocation refused. A device with room for it makes and
/// destroys it instead.
#[test]
fn an_image_without_memory_is_destroyed() {
    capture_vulkan_errors();
    let ctx = common::context();
    let side = ctx.info.limits.max_image_dimension_2d.min(16384);
    let desc = ImageDesc::colour(
        vk::Format::R32G32B32A32_SFLOAT,
        vk::Extent2D {
            width: side,
            height: side,
        },
    );
    match ctx.create_image(desc, "too large image") {
        Err(Error::Allocation { .. }) => {}
        Ok(image) => {
            eprintln!("{}: the device had room for the image", ctx.info.name);
            ctx.destroy_image(image);
        }
        Err(e) => eprintln!("{}: the image was refused itself: {e}", ctx.info.name),
    }
    no_allocation_named(&ctx, "too large image");
    assert_clean_drop(ctx, "image");
}

/// Buffers ever larger until one is created but gets no memory (lavapipe: the first;
/// its buffers stop at 4 GiB, its heap at 2 GiB).
#[test]
fn a_buffer_without_memory_is_destroyed() {
    capture_vulkan_errors();
    let ctx = common::context();
    let mut refused = None;
    for size in [3 * GIB, 256 * GIB, 4096 * GIB] {
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER;
        match ctx.create_buffer(size, usage, MemoryLocation::GpuOnly, "too large buffer") {
            Err(Error::Allocation { .. }) => {
                refused = Some(size);
                break;
            }
            Ok(buffer) => ctx.destroy_buffer(buffer),
            Err(e) => eprintln!("{size} bytes: the buffer was refused itself: {e}"),
        }
    }
    eprintln!(
        "{}: memory refused for a buffer of {refused:?} bytes",
        ctx.info.name
    );
    no_allocation_named(&ctx, "too large buffer");
    assert_clean_drop(ctx, "buffer");
}
