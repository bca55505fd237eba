//! GPU timestamps: one pair of queries around each labelled scope of a frame.

use ash::vk;

use super::{Check, Context, Result};

/// A query pool of `2 * scopes` timestamps, read after the frame's fence.
pub struct TimestampPool {
    pub raw: vk::QueryPool,
    capacity: u32,
    names: Vec<String>,
}

impl TimestampPool {
    pub fn new(ctx: &Context, scopes: u32, name: &str) -> Result<Self> {
        let capacity = 2 * scopes;
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(capacity);
        // SAFETY: valid create info on a live device.
        let raw =
            unsafe { ctx.device.create_query_pool(&info, None) }.check("vkCreateQueryPool")?;
        ctx.name(raw, name);
        Ok(Self {
            raw,
            capacity,
            names: Vec::new(),
        })
    }

    /// Resets the pool at the start of a frame's command buffer.
    pub fn reset(&mut self, ctx: &Context, cmd: vk::CommandBuffer) {
        self.names.clear();
        // SAFETY: `cmd` is recording outside a render pass.
        unsafe {
            ctx.device
                .cmd_reset_query_pool(cmd, self.raw, 0, self.capacity)
        };
    }

    /// Opens the scope `name`: a label for RenderDoc and a timestamp for the profiler.
    /// Returns the scope's index, to be passed to [`Self::end`].
    pub fn begin(&mut self, ctx: &Context, cmd: vk::CommandBuffer, name: &str) -> usize {
        let index = self.names.len();
        assert!(
            2 * index as u32 + 1 < self.capacity,
            "more timestamp scopes than the pool holds"
        );
        self.names.push(name.to_string());
        ctx.begin_label(cmd, name);
        // SAFETY: the query was reset this frame and is written once.
        unsafe {
            ctx.device.cmd_write_timestamp(
                cmd,
                vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                self.raw,
                2 * index as u32,
            )
        };
        index
    }

    pub fn end(&mut self, ctx: &Context, cmd: vk::CommandBuffer, index: usize) {
        // SAFETY: as in `begin`.
        unsafe {
            ctx.device.cmd_write_timestamp(
                cmd,
                vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                self.raw,
                2 * index as u32 + 1,
            )
        };
        ctx.end_label(cmd);
    }

    /// Each scope's name and GPU milliseconds, once the frame's fence has signalled.
    pub fn read(&self, ctx: &Context) -> Result<Vec<(String, f64)>> {
        let n = 2 * self.names.len();
        if n == 0 {
            return Ok(Vec::new());
        }
        let mut ticks = vec![0u64; n];
        // SAFETY: every query in range was written by a submission that completed.
        unsafe {
            ctx.device.get_query_pool_results(
                self.raw,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .check("vkGetQueryPoolResults")?;
        let bits = ctx.info.timestamp_valid_bits;
        let mask = if bits >= 64 {
            u64::MAX
        } else {
            (1u64 << bits) - 1
        };
        let period = ctx.info.timestamp_period_ns as f64;
        Ok(self
            .names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let (t0, t1) = (ticks[2 * i] & mask, ticks[2 * i + 1] & mask);
                (name.clone(), t1.wrapping_sub(t0) as f64 * period * 1e-6)
            })
            .collect())
    }

    pub fn destroy(self, ctx: &Context) {
        // SAFETY: no submission using the pool is pending.
        unsafe { ctx.device.destroy_query_pool(self.raw, None) };
    }
}
