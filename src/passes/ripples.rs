//! Interactive ripples: a damped wave equation on a `G x G` height field (one value per
//! water vertex) stepped on the GPU each frame and added to the analytic waves.
//!
//! Two device-local buffers hold the current and the previous field (ping-pong); they
//! persist across frames and are created once, zeroed. Each frame, once a ripple was
//! ever added, `glsl/ripples.comp` steps the field once (adding at most one queued
//! impulse), then adds it to the frame's water vertices and tilts their normals by its
//! slope, before the object textures pass; until then nothing is recorded, so frames
//! without ripples are unchanged.

use std::collections::VecDeque;

use super::{FrameRecorder, Layout};
use crate::vk::{self, Buffer, Context, Guard};

/// What one frame records: nothing, or a step from field `current` (0 or 1).
#[derive(Clone, Copy, Debug, Default)]
pub struct Step {
    run: bool,
    clear: bool,
    current: u32,
    impulse: Option<[f32; 2]>,
}

pub struct Ripples {
    step_pipeline: vk::Pipeline,
    apply_pipeline: vk::Pipeline,
    /// The two height fields, bound at 11 and 12.
    pub fields: [Buffer; 2],
    grid: u32,
    current: u32,
    active: bool,
    clear: bool,
    queued: VecDeque<[f32; 2]>,
}

impl Ripples {
    pub const NAME: &str = "water ripples";

    pub fn new(ctx: &Context, layout: &Layout, grid: u32) -> vk::Result<Self> {
        let pipeline = |shader: &str, name: &str| -> vk::Result<_> {
            let pipeline =
                ctx.create_compute_pipeline(&layout.spirv(shader), layout.pipeline, name)?;
            Ok(Guard::new(pipeline, move |p| ctx.destroy_pipeline(p)))
        };
        let step_pipeline = pipeline("ripples.comp", "water ripples: step")?;
        let apply_pipeline = pipeline("ripples_apply.comp", "water ripples: apply")?;
        let zeros = vec![0u8; (grid * grid) as usize * 4];
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let field = |name: &str| -> vk::Result<_> {
            let buffer = ctx.create_buffer_with_data(&zeros, usage, name)?;
            Ok(Guard::new(buffer, move |b| ctx.destroy_buffer(b)))
        };
        let a = field("water ripples: height field a")?;
        let b = field("water ripples: height field b")?;
        Ok(Self {
            step_pipeline: step_pipeline.keep(),
            apply_pipeline: apply_pipeline.keep(),
            fields: [a.keep(), b.keep()],
            grid,
            current: 0,
            active: false,
            clear: false,
            queued: VecDeque::new(),
        })
    }

    /// Queues a ripple at world `(x, z)` on the water; one starts each frame.
    pub fn add(&mut self, x: f32, z: f32) {
        self.queued.push_back([x, z]);
        self.active = true;
    }

    /// Flattens the field (on the next frame) and forgets queued ripples.
    pub fn reset(&mut self) {
        self.queued.clear();
        if self.active {
            self.clear = true;
        }
        self.active = false;
    }

    /// Whether frames step the field: a ripple was added since creation or the last reset.
    pub fn active(&self) -> bool {
        self.active
    }

    /// This frame's step; advances the ping-pong.
    pub fn next_step(&mut self) -> Step {
        let clear = std::mem::take(&mut self.clear);
        if !self.active {
            return Step {
                clear,
                ..Step::default()
            };
        }
        let step = Step {
            run: true,
            clear,
            current: self.current,
            impulse: self.queued.pop_front(),
        };
        self.current ^= 1;
        step
    }

    /// Records `step` into the frame: a "water ripples" scope when there is work.
    pub fn record(&self, f: &mut FrameRecorder<'_>, step: Step) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        if !step.run && !step.clear {
            return;
        }
        f.begin(Self::NAME, true);
        if step.clear {
            // The previous frame's steps have read and written the fields.
            f.rec
                .memory_barrier(S::COMPUTE_SHADER, A::SHADER_WRITE, S::TRANSFER, A::empty());
            for field in &self.fields {
                f.rec.fill_buffer(field, 0);
            }
            f.rec.memory_barrier(
                S::TRANSFER,
                A::TRANSFER_WRITE,
                S::COMPUTE_SHADER,
                A::SHADER_READ | A::SHADER_WRITE,
            );
        }
        if step.run {
            // The previous frame's step wrote the field this one reads.
            f.rec.memory_barrier(
                S::COMPUTE_SHADER,
                A::SHADER_WRITE,
                S::COMPUTE_SHADER,
                A::SHADER_READ | A::SHADER_WRITE,
            );
            let groups = self.grid.div_ceil(8);
            let [x, z] = step.impulse.unwrap_or_default();
            f.bind_compute_indices(
                self.step_pipeline,
                [
                    step.current,
                    u32::from(step.impulse.is_some()),
                    x.to_bits(),
                    z.to_bits(),
                ],
            );
            f.rec.dispatch(groups, groups);
            f.rec.memory_barrier(
                S::COMPUTE_SHADER,
                A::SHADER_WRITE,
                S::COMPUTE_SHADER,
                A::SHADER_READ | A::SHADER_WRITE,
            );
            f.bind_compute_indices(self.apply_pipeline, [step.current ^ 1, 0, 0, 0]);
            f.rec.dispatch(groups, groups);
            f.rec.memory_barrier(
                S::COMPUTE_SHADER,
                A::SHADER_WRITE,
                S::VERTEX_INPUT | S::VERTEX_SHADER | S::COMPUTE_SHADER | S::FRAGMENT_SHADER,
                A::VERTEX_ATTRIBUTE_READ | A::SHADER_READ,
            );
        }
        f.end();
    }

    pub fn destroy(self, ctx: &Context) {
        let [a, b] = self.fields;
        ctx.destroy_buffer(b);
        ctx.destroy_buffer(a);
        ctx.destroy_pipeline(self.apply_pipeline);
        ctx.destroy_pipeline(self.step_pipeline);
    }
}
