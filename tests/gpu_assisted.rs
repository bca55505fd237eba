//! GPU-assisted validation (`ContextDesc::gpu_assisted`) reaches this device's shaders:
//! a compute shader that writes within its storage buffer runs without a message, the
//! same shader told to write past the buffer's end is reported. The shared GLSL
//! functions run under it in `tests/shared_math.rs`.

mod common;

use caustics::vk::{self, DescriptorWrite, MemoryLocation, Recorder};

/// Values the buffer holds.
const VALUES: u32 = 256;

/// Runs `tests/shaders/out_of_bounds.comp` writing `count` values into a buffer of
/// `VALUES`; the validation errors it gave, and the values read back.
fn run(count: u32) -> (usize, Vec<u32>) {
    let ctx = common::context_gpu_assisted();
    let code = common::test_shader("out_of_bounds.comp");
    let bytes = u64::from(VALUES) * 4;
    let values = ctx
        .create_buffer(
            bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::GpuToCpu,
            "gpu-assisted: values",
        )
        .expect("buffer");
    let bindings = [(vk::DescriptorType::STORAGE_BUFFER, 1)];
    let set_layout = ctx
        .create_descriptor_set_layout(&bindings, "gpu-assisted: set 0")
        .expect("layout");
    let (pool, sets) = ctx
        .create_descriptor_sets(set_layout, &bindings, 1, "gpu-assisted: values")
        .expect("sets");
    ctx.write_descriptors(sets[0], &[DescriptorWrite::Storage(0, &values)]);
    let layout = ctx
        .create_pipeline_layout(&[set_layout], 16, "gpu-assisted")
        .expect("pipeline layout");
    let pipeline = ctx
        .create_compute_pipeline(&code, layout, "gpu-assisted: writes")
        .expect("the instrumented pipeline builds");
    ctx.submit_and_wait(|cmd| {
        let rec = Recorder::new(&ctx, cmd);
        rec.bind_compute_pipeline(pipeline, layout, &sets);
        rec.push_constants(layout, &[count, 0u32, 0u32, 0u32]);
        rec.dispatch(count.div_ceil(64), 1);
        rec.memory_barrier(
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::AccessFlags::SHADER_WRITE,
            vk::PipelineStageFlags::HOST,
            vk::AccessFlags::HOST_READ,
        );
        Ok(())
    })
    .expect("the dispatch runs");
    let read: Vec<u32> = bytemuck::pod_collect_to_vec(values.mapped_ref().expect("mapped"));
    ctx.destroy_pipeline(pipeline);
    ctx.destroy_pipeline_layout(layout);
    ctx.destroy_descriptor_pool(pool);
    ctx.destroy_descriptor_set_layout(set_layout);
    ctx.destroy_buffer(values);
    let v = ctx.validation();
    for m in v.messages() {
        println!("count {count}: {m}");
    }
    (v.errors(), read)
}

#[test]
fn writes_past_a_buffer_are_reported_and_writes_within_it_are_not() {
    let (errors, read) = run(VALUES);
    assert_eq!(errors, 0, "writes within the buffer were reported");
    assert!(
        read.iter().enumerate().all(|(i, &v)| v == i as u32 + 1),
        "the shader wrote every value"
    );
    let (errors, _) = run(VALUES + 64);
    assert!(
        errors > 0,
        "64 writes past the buffer's end went unreported"
    );
}
