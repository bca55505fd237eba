//! The paper's caustic method: every water triangle's beam through every reference
//! plane, culled to the planes whose slab holds surface where it lands (slab tiles, then
//! beam lists), then one indirect draw per object and plane. It owns its pipelines, its
//! three buffers and the set that binds them.

use crate::gpu_shared::{MAX_OBJECTS, MAX_PLANES, SLAB_TILES, method_binding};
use crate::passes::object_maps::GpuObjectMaps;
use crate::passes::{FrameRecorder, Layout, PassSet, Settings};
use crate::vk::{self, Blend, Buffer, Context, GraphicsPipelineDesc, Guard, MemoryLocation};

use super::{BufferPlan, CausticMap, PLANE_BATCH, Targets, compute_pipeline, groups_2d};

// The set binds the three buffers in this order (`PassSet::new` numbers them from 0).
const _: () = assert!(
    method_binding::SLAB_TILES == 0
        && method_binding::BEAM_LISTS == 1
        && method_binding::BEAM_DRAWS == 2
);

/// Bytes of one beam-list entry (a water triangle's index, maybe with `CLIPPED_HALF`).
const ENTRY_BYTES: u64 = 4;

/// The batch of planes whose beam lists fit `cap` bytes.
pub(super) fn plan(
    limits: &vk::Limits,
    cap: u64,
    objects: u64,
    settings: &Settings,
) -> anyhow::Result<BufferPlan> {
    // Every list has room for two entries per triangle: a beam lands on a plane at most
    // once, as one triangle, or two where the plane meets it partly above the water
    // and it is clipped there.
    let triangles = settings.water_triangles();
    let per_plane = objects * triangles * 2 * ENTRY_BYTES;
    let planes = (cap / per_plane).min(settings.planes as u64) as u32;
    anyhow::ensure!(
        planes > 0,
        "one plane's beam lists ({triangles} water triangles x {objects} objects) need {} MiB, more than the {} MiB this device's storage buffers may hold (maxStorageBufferRange {} MiB): lower --water-grid",
        per_plane >> 20,
        cap >> 20,
        limits.max_storage_buffer_range >> 20
    );
    Ok(BufferPlan {
        planes_per_batch: planes,
        objects_per_batch: objects as u32,
        bytes: planes as u64 * per_plane,
    })
}

/// Zeroes `buffer` for the compute shaders that follow. The first barrier orders the
/// fill after `done` (the stages and accesses that last used the buffer) with `before`
/// as its destination (the transfer, and any compute that must wait too); the second
/// makes the zeros visible to compute reads and writes.
fn zero_for_compute(
    f: &FrameRecorder<'_>,
    buffer: &Buffer,
    done: (vk::PipelineStageFlags, vk::AccessFlags),
    before: (vk::PipelineStageFlags, vk::AccessFlags),
) {
    use vk::{AccessFlags as A, PipelineStageFlags as S};
    f.rec.memory_barrier(done.0, done.1, before.0, before.1);
    f.rec.fill_buffer(buffer, 0);
    f.rec.memory_barrier(
        S::TRANSFER,
        A::TRANSFER_WRITE,
        S::COMPUTE_SHADER,
        A::SHADER_READ | A::SHADER_WRITE,
    );
}

/// Byte offset of the indirect draw of object `o`'s list for plane `k`: of its beams
/// wholly below the water, or of its clipped side (`beam_draw` in common.glsl).
fn draw_offset(o: usize, k: u32, clipped: bool) -> u64 {
    let side = if clipped {
        MAX_OBJECTS * MAX_PLANES as usize
    } else {
        0
    };
    ((side + o * MAX_PLANES as usize + k as usize) * 16) as u64
}

pub(super) struct Planes {
    tiles: vk::Pipeline,
    beams: vk::Pipeline,
    /// The draws of the beams each plane meets wholly below the water, and of those it
    /// meets partly above, which are clipped there (`glsl/caustic.vert`).
    draw: vk::Pipeline,
    draw_clipped: vk::Pipeline,
    /// Per object and tile, the slabs holding surface there (`glsl/slab_tiles.comp`).
    slab_tiles: Buffer,
    /// Per object and plane, the triangles whose beams may land on it (`glsl/beams.comp`).
    beam_lists: Buffer,
    /// Per object and plane, the indirect draws of its list's two sides.
    beam_draws: Buffer,
    set: PassSet,
    stencil: bool,
    pub(super) plan: BufferPlan,
}

impl Planes {
    pub(super) fn new(
        ctx: &Context,
        layout: &Layout,
        render_pass: vk::RenderPass,
        stencil: bool,
        plan: BufferPlan,
    ) -> anyhow::Result<Self> {
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let buffer = |bytes: u64, usage: vk::BufferUsageFlags, name: &str| -> vk::Result<_> {
            let buffer = ctx.create_buffer(bytes, usage, MemoryLocation::GpuOnly, name)?;
            Ok(Guard::new(buffer, move |b| ctx.destroy_buffer(b)))
        };
        let slab_tiles = buffer(
            MAX_OBJECTS as u64 * (SLAB_TILES * SLAB_TILES) as u64 * MAX_PLANES as u64 / 8,
            storage,
            "caustic map: slab tiles",
        )?;
        let beam_lists = buffer(plan.bytes, storage, "caustic map: beam lists")?;
        let beam_draws = buffer(
            (2 * MAX_OBJECTS * MAX_PLANES as usize * 16) as u64,
            storage | vk::BufferUsageFlags::INDIRECT_BUFFER,
            "caustic map: beam draws",
        )?;
        let buffers = [&*slab_tiles, &*beam_lists, &*beam_draws];
        let set = PassSet::new(ctx, layout, &buffers, "caustic map: planes method bindings")?;
        let set = Guard::new(set, |s| s.destroy(ctx));
        // Additive blending, and fragments at depth 1, the depth texture's clear value,
        // so that `!=` rejects texels where no surface was drawn before the fragment
        // shader runs; the slab test keeps plane k's slab.
        let fragment = if stencil {
            "caustic.frag"
        } else {
            "caustic_discard.frag"
        };
        let fs = layout.spirv(fragment);
        let draw = |vertex: &str, name: &str| -> vk::Result<_> {
            let vs = layout.spirv(vertex);
            let mut desc = GraphicsPipelineDesc::new(name, &vs, &fs, render_pass, set.pipeline);
            desc.blend = Blend::Additive;
            desc.stencil_equal = stencil;
            desc.depth_test = stencil;
            desc.depth_compare = vk::CompareOp::NOT_EQUAL;
            let pipeline = ctx.create_graphics_pipeline(&desc)?;
            Ok(Guard::new(pipeline, move |p| ctx.destroy_pipeline(p)))
        };
        let draw_clipped = draw(
            "caustic_clipped.vert",
            "caustic map: clipped beams pipeline",
        )?;
        let draw = draw("caustic.vert", "caustic map: pipeline")?;
        let compute = |shader: &str, name: &str| compute_pipeline(ctx, layout, &set, shader, name);
        let tiles = compute("slab_tiles.comp", "caustic map: slab tiles")?;
        let beams = compute("beams.comp", "caustic map: beam lists")?;
        Ok(Self {
            tiles: tiles.keep(),
            beams: beams.keep(),
            draw: draw.keep(),
            draw_clipped: draw_clipped.keep(),
            slab_tiles: slab_tiles.keep(),
            beam_lists: beam_lists.keep(),
            beam_draws: beam_draws.keep(),
            set: set.keep(),
            stencil,
            plan,
        })
    }

    /// The paper's method: slab tiles, then per batch of planes (one, unless the beam
    /// lists would not fit the device) the beam lists and, per object and plane, one
    /// indirect draw of the plane's list.
    /// With `keep_tiles`, the depth textures, and so the slab tiles, are the last
    /// frame's.
    pub(super) fn record(
        &self,
        f: &mut FrameRecorder<'_>,
        targets: &Targets<'_>,
        keep_tiles: bool,
    ) {
        let maps = targets.maps;
        self.record_slab_tiles(f, maps, keep_tiles);
        let planes = f.info.planes;
        let capacity = self.plan.planes_per_batch;
        for first in (0..planes).step_by(capacity as usize) {
            let end = (first + capacity).min(planes);
            self.record_beam_lists(f, first);
            for (o, m) in maps.iter().enumerate() {
                let object = format!("{}: {}", CausticMap::NAME, m.name);
                f.begin(&object, f.info.fine);
                targets.begin(f, o, first == 0);
                // Labelled batches of planes; with `--fine` also timed, which gives the
                // cost of one plane on GPUs that run draws as they are recorded.
                for from in (first..end).step_by(PLANE_BATCH as usize) {
                    let to = (from + PLANE_BATCH).min(end) - 1;
                    f.begin(&format!("{object}: planes {from}-{to}"), f.info.fine);
                    for (pipeline, clipped) in [(self.draw, false), (self.draw_clipped, true)] {
                        // Bound once: between planes only the plane index changes (a
                        // pipeline and its descriptor sets bound again cost a software
                        // driver more than a nearly empty draw).
                        f.bind_with(&self.set, pipeline, [o as u32, from, first, capacity]);
                        for k in from..=to {
                            f.push_with(&self.set, [o as u32, k, first, capacity]);
                            if self.stencil {
                                f.rec.set_stencil_reference(k);
                            }
                            f.rec
                                .draw_indirect(&self.beam_draws, draw_offset(o, k, clipped));
                        }
                    }
                    f.end();
                }
                f.rec.end_render_pass();
                f.end();
            }
        }
    }

    /// Step 1: which slabs hold surface in each tile of every object's depth texture
    /// (with `keep`, the last frame's: the depth textures are).
    fn record_slab_tiles(&self, f: &mut FrameRecorder<'_>, maps: &[GpuObjectMaps], keep: bool) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        if keep {
            f.begin(&format!("{}: slab tiles", CausticMap::NAME), f.info.fine);
            f.end();
            return;
        }
        // The previous frame's caustic pass has written and read the tiles before they
        // reset.
        zero_for_compute(
            f,
            &self.slab_tiles,
            (S::COMPUTE_SHADER, A::SHADER_WRITE),
            (S::TRANSFER, A::TRANSFER_WRITE),
        );
        f.begin(&format!("{}: slab tiles", CausticMap::NAME), f.info.fine);
        for (o, m) in maps.iter().enumerate() {
            f.bind_compute_with(&self.set, self.tiles, [o as u32, 0, 0, 0]);
            let e = m.extent();
            f.rec.dispatch(e.width.div_ceil(8), e.height.div_ceil(8));
        }
        f.end();
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::COMPUTE_SHADER,
            A::SHADER_READ | A::SHADER_WRITE,
        );
    }

    /// Step 2, for the batch of planes from `first`: every object's beam lists and their
    /// draws.
    fn record_beam_lists(&self, f: &mut FrameRecorder<'_>, first: u32) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        // Earlier draws (the previous frame's, or batch's) have read the lists and their
        // draws, and the compute writes that made them are done, before they reset.
        zero_for_compute(
            f,
            &self.beam_draws,
            (
                S::VERTEX_SHADER | S::DRAW_INDIRECT | S::COMPUTE_SHADER,
                A::SHADER_WRITE,
            ),
            (
                S::TRANSFER | S::COMPUTE_SHADER,
                A::TRANSFER_WRITE | A::SHADER_WRITE,
            ),
        );
        f.begin(&format!("{}: beam lists", CausticMap::NAME), f.info.fine);
        // One dispatch for every object: each invocation loads its beam once.
        let (x, y) = groups_2d(f.limits(), f.info.water_triangles.div_ceil(64));
        f.bind_compute_with(
            &self.set,
            self.beams,
            [0, 0, first, self.plan.planes_per_batch],
        );
        f.rec.dispatch(x, y);
        f.end();
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::DRAW_INDIRECT | S::VERTEX_SHADER,
            A::INDIRECT_COMMAND_READ | A::SHADER_READ,
        );
    }

    pub(super) fn destroy(self, ctx: &Context) {
        ctx.destroy_pipeline(self.draw_clipped);
        ctx.destroy_pipeline(self.draw);
        ctx.destroy_pipeline(self.beams);
        ctx.destroy_pipeline(self.tiles);
        self.set.destroy(ctx);
        ctx.destroy_buffer(self.beam_draws);
        ctx.destroy_buffer(self.beam_lists);
        ctx.destroy_buffer(self.slab_tiles);
    }
}
