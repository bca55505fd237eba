//! Contexts made, used and dropped on several threads at once, as any program with one
//! renderer per thread does: the loader's process-wide device list is changed by one
//! thread while another names objects, and nothing may crash. Without validation: the
//! validation layer of Debian 12 (1.3.239) is not safe for this itself, which is why
//! the other tests never hold two validated contexts on two threads at once.

use caustics::vk::{BufferUsageFlags, Context, ContextDesc, MemoryLocation};

#[test]
fn contexts_on_several_threads_at_once_do_not_interfere() {
    const THREADS: usize = 4;
    const ROUNDS: usize = 24;
    std::thread::scope(|s| {
        for t in 0..THREADS {
            s.spawn(move || {
                for round in 0..ROUNDS {
                    let ctx = Context::new(&ContextDesc::default()).expect("a Vulkan device");
                    // Each buffer is named: a walk of the loader's device list.
                    let buffers: Vec<_> = (0..64)
                        .map(|i| {
                            ctx.create_buffer(
                                256,
                                BufferUsageFlags::STORAGE_BUFFER,
                                MemoryLocation::GpuOnly,
                                &format!("thread {t} round {round} buffer {i}"),
                            )
                            .expect("buffer")
                        })
                        .collect();
                    for b in buffers {
                        ctx.destroy_buffer(b);
                    }
                }
            });
        }
    });
}
