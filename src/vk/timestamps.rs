//! GPU timestamps around labelled scopes of a frame.
//!
//! Every scope opens a debug label (what RenderDoc and validation messages show); a
//! timed scope also gets a pair of timestamp queries. Results are read once the frame's
//! fence has signalled, masked by `timestampValidBits` and scaled by `timestampPeriod`.

use ash::vk;

use super::{Check, Context, Result};

/// A query pool for one frame in flight.
pub struct TimestampPool {
    pub raw: vk::QueryPool,
    capacity: u32,
    /// Names of the timed scopes, in the order they were opened.
    names: Vec<String>,
    /// Open scopes: the query pair of each, or `None` when untimed.
    open: Vec<Option<u32>>,
}

impl TimestampPool {
    pub fn new(ctx: &Context, scopes: u32, name: &str) -> Result<Self> {
        ctx.creation("vkCreateQueryPool")?;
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
            open: Vec::new(),
        })
    }

    /// Resets the pool at the start of a frame's command buffer.
    pub fn reset(&mut self, ctx: &Context, cmd: vk::CommandBuffer) {
        self.names.clear();
        self.open.clear();
        // SAFETY: `cmd` is recording outside a render pass.
        unsafe {
            ctx.device
                .cmd_reset_query_pool(cmd, self.raw, 0, self.capacity)
        };
    }

    /// Opens the scope `name`, labelled in `colour`; `timed` adds timestamps (if the
    /// pool has room left and the queue has timestamps at all: `timestampValidBits` 0
    /// means none).
    pub fn begin(
        &mut self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        name: &str,
        colour: [f32; 4],
        timed: bool,
    ) {
        ctx.begin_label(cmd, name, colour);
        let first = 2 * self.names.len() as u32;
        let supported = ctx.info.timestamp_valid_bits > 0;
        let slot = (timed && supported && first + 1 < self.capacity).then_some(first);
        if let Some(q) = slot {
            self.names.push(name.to_string());
            // SAFETY: the query was reset this frame and is written once.
            unsafe {
                ctx.device.cmd_write_timestamp(
                    cmd,
                    vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                    self.raw,
                    q,
                )
            };
        }
        self.open.push(slot);
    }

    /// Closes the innermost open scope.
    pub fn end(&mut self, ctx: &Context, cmd: vk::CommandBuffer) {
        if let Some(Some(q)) = self.open.pop() {
            // SAFETY: as in `begin`.
            unsafe {
                ctx.device.cmd_write_timestamp(
                    cmd,
                    vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                    self.raw,
                    q + 1,
                )
            };
        }
        ctx.end_label(cmd);
    }

    /// Each timed scope's name and GPU milliseconds, once the frame's fence has signalled.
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
                // Wrap-around within the valid bits.
                let elapsed = t1.wrapping_sub(t0) & mask;
                (name.clone(), elapsed as f64 * period * 1e-6)
            })
            .collect())
    }

    pub fn destroy(self, ctx: &Context) {
        // SAFETY: no submission using the pool is pending.
        unsafe { ctx.device.destroy_query_pool(self.raw, None) };
    }
}
