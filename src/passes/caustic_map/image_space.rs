//! Image-space caustic mapping (Shah et al., Wallace): every water vertex's refracted
//! light ray marched through each object's depth texture to the surface it meets
//! first, then one draw of every water triangle at its vertices' hits. With fitted
//! planes (`--planes auto`) the march samples the depths the planes are fitted at
//! (`fitted.rs`'s choice, which it owns and runs). It owns its pipelines, the hit buffer
//! and the set that binds them.

use crate::gpu_shared::{HIT_BYTES, method_binding};
use crate::passes::{FrameRecorder, Layout, PassSet, Settings};
use crate::vk::{self, Blend, Buffer, Context, GraphicsPipelineDesc, Guard, MemoryLocation};

use super::fitted::{ObjectPlanes, PlaneFit};
use super::{BufferPlan, CausticMap, Targets, compute_pipeline};

// The set binds the choice's buffers, then the hits.
const _: () = assert!(
    method_binding::PLANE_NODES == 0
        && method_binding::PLANE_STATS == 1
        && method_binding::HITS == 2
);

/// The batch of objects whose hits fit `cap` bytes.
pub(super) fn plan(
    limits: &vk::Limits,
    cap: u64,
    objects: u64,
    settings: &Settings,
) -> anyhow::Result<BufferPlan> {
    let grid = settings.water_grid as u64;
    // Per vertex and object: the hit and s, and the surface normal.
    let vertices = grid * grid;
    let per_object = vertices * HIT_BYTES;
    let batch = (cap / per_object).min(objects) as u32;
    anyhow::ensure!(
        batch > 0,
        "one object's ray hits ({vertices} water vertices) need {} MiB, more than the {} MiB this device's storage buffers may hold (maxStorageBufferRange {} MiB): lower --water-grid",
        per_object >> 20,
        cap >> 20,
        limits.max_storage_buffer_range >> 20
    );
    Ok(BufferPlan {
        planes_per_batch: settings.planes,
        objects_per_batch: batch,
        bytes: batch as u64 * per_object,
    })
}

/// What the march's set binds first: the fitted planes' choice, or in its place a
/// buffer of its size (the march's shader declares the choice, and reads it only with
/// fitted planes).
enum Choice {
    Fitted(PlaneFit),
    Even(Buffer),
}

impl Choice {
    fn new(ctx: &Context, layout: &Layout, settings: &Settings) -> anyhow::Result<Self> {
        Ok(match settings.fitted {
            Some(choice) => Choice::Fitted(PlaneFit::new(ctx, layout, choice)?),
            None => Choice::Even(PlaneFit::placeholder(
                ctx,
                "caustic map: image-space even samples, no plane choice",
            )?),
        })
    }

    /// The set's first two buffers, at `PLANE_NODES` and `PLANE_STATS`.
    fn buffers(&self) -> [&Buffer; 2] {
        match self {
            Choice::Fitted(fit) => [&fit.nodes, &fit.stats],
            Choice::Even(b) => [b, b],
        }
    }

    fn fit(&self) -> Option<&PlaneFit> {
        match self {
            Choice::Fitted(fit) => Some(fit),
            Choice::Even(_) => None,
        }
    }

    fn destroy(self, ctx: &Context) {
        match self {
            Choice::Fitted(fit) => fit.destroy(ctx),
            Choice::Even(b) => ctx.destroy_buffer(b),
        }
    }
}

pub(super) struct ImageSpace {
    hits_pipeline: vk::Pipeline,
    draw: vk::Pipeline,
    /// Per object of a batch and water vertex, where its light ray meets the surface
    /// (`glsl/image_space_hits.comp`).
    hits: Buffer,
    /// With fitted planes, their choice, whose depths the march samples.
    choice: Choice,
    set: PassSet,
    pub(super) plan: BufferPlan,
}

impl ImageSpace {
    pub(super) fn new(
        ctx: &Context,
        layout: &Layout,
        render_pass: vk::RenderPass,
        plan: BufferPlan,
        settings: &Settings,
    ) -> anyhow::Result<Self> {
        let choice = Choice::new(ctx, layout, settings)?;
        let choice = Guard::new(choice, |c| c.destroy(ctx));
        let hits = ctx.create_buffer(
            plan.bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::GpuOnly,
            "caustic map: image-space hits",
        )?;
        let hits = Guard::new(hits, |b| ctx.destroy_buffer(b));
        let [nodes, stats] = choice.buffers();
        let set = PassSet::new(
            ctx,
            layout,
            &[nodes, stats, &*hits],
            "caustic map: image-space bindings",
        )?;
        let set = Guard::new(set, |s| s.destroy(ctx));
        // Additive blending, and fragments at depth 1, the depth texture's clear value,
        // so that `!=` rejects texels where no surface was drawn; no slab test.
        let (vs, fs) = (
            layout.spirv("image_space.vert"),
            layout.spirv("caustic.frag"),
        );
        let mut desc = GraphicsPipelineDesc::new(
            "caustic map: image-space pipeline",
            &vs,
            &fs,
            render_pass,
            set.pipeline,
        );
        desc.blend = Blend::Additive;
        desc.depth_test = true;
        desc.depth_compare = vk::CompareOp::NOT_EQUAL;
        let draw = ctx.create_graphics_pipeline(&desc)?;
        let draw = Guard::new(draw, |p| ctx.destroy_pipeline(p));
        let hits_pipeline = compute_pipeline(
            ctx,
            layout,
            &set,
            "image_space_hits.comp",
            "caustic map: image-space hits",
        )?;
        Ok(Self {
            hits_pipeline: hits_pipeline.keep(),
            draw: draw.keep(),
            hits: hits.keep(),
            choice: choice.keep(),
            set: set.keep(),
            plan,
        })
    }

    /// Image-space caustic mapping: with fitted planes, the frame's planes (with
    /// `keep_planes`, the last frame's: the depth textures are the same); then per batch
    /// of objects, every vertex's ray hit, then per object one draw of every water
    /// triangle at its vertices' hits.
    pub(super) fn record(
        &self,
        f: &mut FrameRecorder<'_>,
        targets: &Targets<'_>,
        keep_planes: bool,
    ) {
        let maps = targets.maps;
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        let vertices = f.info.water_vertices;
        let objects = maps.len() as u32;
        if let Some(fit) = self.choice.fit().filter(|_| !keep_planes) {
            f.begin(&format!("{}: fitted planes", CausticMap::NAME), f.info.fine);
            let size = maps.first().map_or(0, |m| m.extent().width);
            fit.record(f, objects, size);
            f.end();
        }
        for first in (0..objects).step_by(self.plan.objects_per_batch as usize) {
            let last = (first + self.plan.objects_per_batch).min(objects);
            // Earlier draws (the previous frame's, or batch's) have read the hits, and
            // earlier writes are done, before they are written again.
            f.rec.memory_barrier(
                S::VERTEX_SHADER | S::COMPUTE_SHADER,
                A::SHADER_WRITE,
                S::COMPUTE_SHADER,
                A::SHADER_WRITE,
            );
            f.begin(
                &format!("{}: image-space hits", CausticMap::NAME),
                f.info.fine,
            );
            for o in first..last {
                let fitted = u32::from(self.choice.fit().is_some());
                f.bind_compute_with(&self.set, self.hits_pipeline, [o, vertices, first, fitted]);
                f.rec.dispatch(vertices.div_ceil(256).max(1), 1);
            }
            f.end();
            f.rec.memory_barrier(
                S::COMPUTE_SHADER,
                A::SHADER_WRITE,
                S::VERTEX_SHADER,
                A::SHADER_READ,
            );
            for o in first..last {
                let m = &maps[o as usize];
                f.begin(&format!("{}: {}", CausticMap::NAME, m.name), f.info.fine);
                targets.begin(f, o as usize, true);
                f.bind_with(&self.set, self.draw, [o, vertices, first, 0]);
                f.rec.draw(3 * f.info.water_triangles);
                f.rec.end_render_pass();
                f.end();
            }
        }
    }

    /// With fitted planes, the planes of the last frame rendered, whose depths the march
    /// sampled (see [`PlaneFit::read`]).
    pub(super) fn read(
        &self,
        ctx: &Context,
        names: &[String],
        texture_size: u32,
    ) -> Option<vk::Result<Vec<ObjectPlanes>>> {
        self.choice
            .fit()
            .map(|fit| fit.read(ctx, names, texture_size))
    }

    pub(super) fn destroy(self, ctx: &Context) {
        ctx.destroy_pipeline(self.hits_pipeline);
        ctx.destroy_pipeline(self.draw);
        self.set.destroy(ctx);
        ctx.destroy_buffer(self.hits);
        self.choice.destroy(ctx);
    }
}
