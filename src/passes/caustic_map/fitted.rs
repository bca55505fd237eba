//! Fitted planes (`--planes auto`): the paper's reference planes, chosen per object from
//! its own depth texture (whenever it is drawn anew) instead of spaced evenly across
//! its box.
//!
//! A plane makes an error where a surface lies off it: a beam that would land on the
//! surface is drawn where it meets the plane, `r z_ext |t x v_r| |n.v_r| / |n.t|` away
//! across the map for a residual `r` (`plane_error_texels` in `glsl/common.glsl`). A
//! plane across `v_r` makes that error all over an oblique floor; a plane that lies on
//! the floor makes none. So each object's planes are fitted to its surface, and tilted
//! as it is:
//! 1. `fitted planes` (compute, `glsl/fit_planes.comp`): a quadtree over every object's
//!    depth texture, down to nodes of 8 x 8 texels. Each node holds the least-squares
//!    plane of its surface texels (sums per finest node, merged up the levels) and its
//!    worst residual. One invocation then chooses the leaves over all objects: from the
//!    roots, while leaves exceed the tolerance and the frame's planes stay within the
//!    budget, it steps on the leaf whose step takes the most error off the most texels
//!    per plane it adds (a floor off its walls before a curved spout that stays over
//!    the tolerance however fine). Each leaf lies on its fitted plane or on a plane
//!    across `v_r` through its depth range, whichever errs less (a steep fit across a
//!    depth jump places beams worst; a fit the sunlight grazes makes slivers). A step
//!    slices a leaf into one more plane across `v_r` instead of splitting it where that
//!    takes more error off per plane (a curved body, sliced whole) or where it cannot
//!    split (a finest leaf: a spout in front of the body); each plane owns its slab's
//!    texels as the paper's planes do.
//! 2. `beam lists` (compute, `glsl/fitted_beams.comp`): the bounds of the refracted
//!    light's slopes and the water's heights over the water's vertices; then per leaf,
//!    the water cells from which light can reach its texels (its corners followed back
//!    up to the water within those bounds), and of their triangles those whose beams
//!    land on the leaf; (triangle, leaf) goes on the leaf's object's list.
//! 3. per object, the leaf keys (`glsl/leaf_keys.*`): each texel of a leaf's rect that
//!    holds surface takes the leaf's key as its depth, made whenever the planes are
//!    chosen and kept with them; then indirect draws of its list (`glsl/caustic.vert`
//!    with `FITTED_PLANES`): each beam meets its leaf's plane, eq. 3 takes the
//!    cross-section on that plane, and the depth test `==` keeps the beam to its leaf's
//!    texels. The leaves tile the texture, so every texel is lit by one plane.
//!
//! Image-space caustic mapping makes the same choice (step 1, [`PlaneFit`]) and marches
//! its rays at the depths of each object's planes.
//!
//! Nothing is read back within the frame; [`PlaneFit::read`] reads the choice after it,
//! for `render`'s report, `--dump` and the viewer.

use bytemuck::{Pod, Zeroable};

use crate::gpu_shared::{
    FIT_MAX_LAYERS, FIT_MAX_LEVELS, FIT_MIN_TEXELS, FIT_NODES, MARCH_DEPTHS, MAX_OBJECTS,
    MAX_PLANE_BUDGET, method_binding,
};
use crate::passes::{FrameRecorder, Layout, PassSet, Settings};
use crate::vk::{self, Blend, Buffer, Context, GraphicsPipelineDesc, Guard, MemoryLocation};

use super::{BufferPlan, CausticMap, Targets, compute_pipeline, groups_2d};

// The sets bind the buffers in this order (`PassSet::new` numbers them from 0): the
// choice's two first, in every set that reads it.
const _: () = assert!(
    method_binding::PLANE_NODES == 0
        && method_binding::PLANE_STATS == 1
        && method_binding::FITTED_BEAMS == 2
        && method_binding::FITTED_DRAWS == 3
);

/// Bytes of one beam-list entry: the water triangle (maybe with `CLIPPED_HALF`) and the
/// leaf.
const ENTRY_BYTES: u64 = 8;

/// List entries per water triangle an object's list has room for: a beam lands on one
/// leaf, or a few where it straddles their edges, twice each where it is clipped at the
/// water.
const ENTRIES_PER_TRIANGLE: u64 = 6;

/// `PlaneStats` of `glsl/common.glsl`: per object its choice (16 bytes), then the light's
/// bounds (32), the beam lists' dispatch (16), the leaf keys' draw (16), the leaves'
/// planes (16 bytes a layer), per object its march depths (4 bytes each) and their
/// count (4), and the leaves (4 bytes each).
const LIST_DISPATCH_OFFSET: u64 = MAX_OBJECTS as u64 * 16 + 32;
const KEY_DRAW_OFFSET: u64 = LIST_DISPATCH_OFFSET + 16;
const LEAF_PLANES_BYTES: u64 = MAX_PLANE_BUDGET as u64 * FIT_MAX_LAYERS as u64 * 16;
const MARCH_DEPTHS_OFFSET: u64 = KEY_DRAW_OFFSET + 16 + LEAF_PLANES_BYTES;
const MARCH_COUNTS_OFFSET: u64 =
    MARCH_DEPTHS_OFFSET + (MAX_OBJECTS as u64 * MARCH_DEPTHS as u64) * 4;
const STATS_BYTES: u64 = MARCH_COUNTS_OFFSET + MAX_OBJECTS as u64 * 4 + MAX_PLANE_BUDGET as u64 * 4;
// `PlaneFit::read` reads the buffer as `uvec4`s.
const _: () = assert!(STATS_BYTES.is_multiple_of(16));

/// The leaf keys' format (`glsl/leaf_keys.frag`): keys up to `MAX_PLANE_BUDGET` x
/// `FIT_MAX_LAYERS`, each exact as a 16-bit depth, so that the beams' test `==` holds
/// on any rasteriser.
pub(super) const LEAF_KEY_FORMAT: vk::Format = vk::Format::D16_UNORM;
const _: () = assert!(MAX_PLANE_BUDGET * FIT_MAX_LAYERS < u16::MAX as u32);

/// How a frame chooses its fitted planes (`--plane-tolerance`, `--plane-budget`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PlaneChoice {
    /// Texels a beam may land away from the surface it lights, because it is drawn on
    /// its plane instead (at the sun's mean refracted direction).
    pub tolerance: f32,
    /// Most planes a frame holds, over all objects (every object keeps one).
    pub budget: u32,
}

impl Default for PlaneChoice {
    fn default() -> Self {
        Self {
            tolerance: 0.5,
            budget: 256,
        }
    }
}

impl PlaneChoice {
    pub fn validate(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            self.tolerance.is_finite() && self.tolerance > 0.0,
            "the plane tolerance must be a positive number of texels, got {}",
            self.tolerance
        );
        anyhow::ensure!(
            (1..=MAX_PLANE_BUDGET).contains(&self.budget),
            "the plane budget must be within 1..={MAX_PLANE_BUDGET}, got {}",
            self.budget
        );
        Ok(())
    }
}

/// Levels below each quadtree's root for textures `size` texels a side (`fit_levels` in
/// `glsl/common.glsl`).
pub fn fit_levels(size: u32) -> u32 {
    let mut l = 0;
    while l < FIT_MAX_LEVELS && (size >> (l + 1)) >= FIT_MIN_TEXELS {
        l += 1;
    }
    l
}

/// `PlaneNode` of `glsl/common.glsl` (std430, vec4s).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuPlaneNode {
    m0: [f32; 4],
    m1: [f32; 4],
    m2: [f32; 4],
    fit: [f32; 4],
    state: [u32; 4],
}

/// Bytes of one `PlaneNode`.
const NODE_BYTES: u64 = std::mem::size_of::<GpuPlaneNode>() as u64;
const _: () = assert!(NODE_BYTES == 80);

/// `NODE_LEAF` of `glsl/common.glsl`.
const NODE_LEAF: u32 = 2;

/// One fitted plane: the texels it owns and the plane `z' = c + a u + b w` over them
/// (`u`, `w` from -1 to 1 across the rect).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Leaf {
    /// Quadtree level (0: the whole texture).
    pub level: u32,
    /// Texels `[x0, x1) x [y0, y1)`.
    pub rect: [u32; 4],
    /// `a`, `b`, `c`.
    pub plane: [f32; 3],
    /// Normalised depths of the surface in it, nearest and farthest.
    pub depth_range: [f32; 2],
    /// Texels with surface.
    pub texels: u32,
    /// 0: its fitted plane; `K`: `K` planes across `v_r` over its depth range, each
    /// owning the surface in its slab.
    pub layers: u32,
    /// Its error in texels (see the module docs).
    pub error: f32,
}

/// The planes one object was given in a frame.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ObjectPlanes {
    pub object: String,
    pub leaves: Vec<Leaf>,
    /// The worst leaf's error in texels.
    pub worst_error: f32,
    /// Beams listed on its planes, and those dropped because the list was full (none
    /// with image-space caustic mapping, which lists no beams).
    pub beams: u32,
    pub dropped: u32,
    /// The depths `z'` its planes lie at, nearest first: where image-space caustic
    /// mapping samples its rays' march.
    pub march_depths: Vec<f32>,
}

impl ObjectPlanes {
    /// Planes drawn on: one per leaf, or its layers.
    pub fn planes(&self) -> u32 {
        self.leaves.iter().map(|l| l.layers.max(1)).sum()
    }
}

/// The texels of node (x, y) of level `l` (`node_rect` in `glsl/common.glsl`).
fn node_rect(size: u32, l: u32, x: u32, y: u32) -> [u32; 4] {
    [
        (x * size) >> l,
        (y * size) >> l,
        ((x + 1) * size) >> l,
        ((y + 1) * size) >> l,
    ]
}

/// The list size per object, and the buffer plan: all objects at once.
pub(super) fn plan(
    limits: &vk::Limits,
    cap: u64,
    objects: u64,
    settings: &Settings,
) -> anyhow::Result<BufferPlan> {
    let triangles = settings.water_triangles();
    // A coarse grid's beams are wide and land on many leaves: room for each on every
    // plane (twice, clipped), up to 64k entries.
    let budget = settings.fitted.unwrap_or_default().budget as u64;
    let wide = (triangles * 2 * budget).min(1 << 16);
    // Each object's list has two sides of that room: the beams met wholly below the water,
    // and the clipped ones (`glsl/caustic.vert`).
    let per_object =
        (cap / objects / ENTRY_BYTES / 2).min((triangles * ENTRIES_PER_TRIANGLE).max(wide));
    anyhow::ensure!(
        per_object >= triangles,
        "the fitted planes' beam lists ({triangles} water triangles x {objects} objects) need {} MiB, more than the {} MiB this device's storage buffers may hold (maxStorageBufferRange {} MiB): lower --water-grid",
        (2 * objects * triangles * ENTRY_BYTES) >> 20,
        cap >> 20,
        limits.max_storage_buffer_range >> 20
    );
    Ok(BufferPlan {
        planes_per_batch: settings.planes,
        objects_per_batch: objects as u32,
        bytes: 2 * objects * per_object * ENTRY_BYTES,
    })
}

/// A buffer read back by [`PlaneFit::read`] or the tests, destroyed unless kept.
fn storage_buffer<'a>(
    ctx: &'a Context,
    bytes: u64,
    usage: vk::BufferUsageFlags,
    name: &str,
) -> vk::Result<Guard<Buffer, impl FnOnce(Buffer) + use<'a>>> {
    let usage = usage | vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC;
    let buffer = ctx.create_buffer(bytes, usage, MemoryLocation::GpuOnly, name)?;
    Ok(Guard::new(buffer, move |b| ctx.destroy_buffer(b)))
}

/// Step 1, the choice: every object's quadtree of planes and the leaves chosen from it,
/// made whenever the depth textures are drawn anew. Fitted planes draw their beams on
/// the leaves; image-space caustic mapping marches its rays at their depths.
pub(super) struct PlaneFit {
    cells: vk::Pipeline,
    merge: vk::Pipeline,
    residual: vk::Pipeline,
    select: vk::Pipeline,
    /// Per object, its quadtree of planes (`FIT_NODES` nodes).
    pub(super) nodes: Buffer,
    /// Per object: leaves, worst error, beams listed and dropped, march depths; then
    /// the leaves chosen and what the beam lists need of them.
    pub(super) stats: Buffer,
    /// Binds the two buffers, for the choice's own pipelines.
    set: PassSet,
    choice: PlaneChoice,
}

impl PlaneFit {
    pub(super) fn new(ctx: &Context, layout: &Layout, choice: PlaneChoice) -> anyhow::Result<Self> {
        let none = vk::BufferUsageFlags::empty();
        let nodes = storage_buffer(
            ctx,
            MAX_OBJECTS as u64 * FIT_NODES as u64 * NODE_BYTES,
            none,
            "caustic map: fitted plane nodes",
        )?;
        let stats = storage_buffer(
            ctx,
            STATS_BYTES,
            vk::BufferUsageFlags::INDIRECT_BUFFER,
            "caustic map: fitted plane choice",
        )?;
        let set = PassSet::new(
            ctx,
            layout,
            &[&nodes, &stats],
            "caustic map: plane choice bindings",
        )?;
        let set = Guard::new(set, |s| s.destroy(ctx));
        let compute = |shader: &str, name: &str| compute_pipeline(ctx, layout, &set, shader, name);
        let cells = compute("fit_cells.comp", "caustic map: fit cells")?;
        let merge = compute("fit_merge.comp", "caustic map: fit merge")?;
        let residual = compute("fit_residual.comp", "caustic map: fit residuals")?;
        let select = compute("fit_select.comp", "caustic map: choose planes")?;
        Ok(Self {
            cells: cells.keep(),
            merge: merge.keep(),
            residual: residual.keep(),
            select: select.keep(),
            nodes: nodes.keep(),
            stats: stats.keep(),
            set: set.keep(),
            choice,
        })
    }

    /// A buffer the size of the choice's, for a set that binds the choice where none is
    /// made (image-space caustic mapping at even samples).
    pub(super) fn placeholder(ctx: &Context, name: &str) -> vk::Result<Buffer> {
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER;
        ctx.create_buffer(STATS_BYTES, usage, MemoryLocation::GpuOnly, name)
    }

    /// Builds every object's quadtree from its depth texture (`size` texels a side) and
    /// chooses the leaves. Earlier readers of the nodes and the choice (the last frame's)
    /// are done first; the choice is written for compute shaders when it returns.
    pub(super) fn record(&self, f: &FrameRecorder<'_>, objects: u32, size: u32) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        let levels = fit_levels(size);
        let cells = 1u32 << (2 * levels);
        let compute = |f: &FrameRecorder<'_>| {
            f.rec.memory_barrier(
                S::COMPUTE_SHADER,
                A::SHADER_WRITE,
                S::COMPUTE_SHADER,
                A::SHADER_READ | A::SHADER_WRITE,
            )
        };
        f.rec.memory_barrier(
            S::VERTEX_SHADER | S::DRAW_INDIRECT | S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::COMPUTE_SHADER,
            A::SHADER_READ | A::SHADER_WRITE,
        );
        f.bind_compute_with(&self.set, self.cells, [0; 4]);
        f.rec.dispatch(cells.div_ceil(64), objects);
        compute(f);
        for l in (0..levels).rev() {
            f.bind_compute_with(&self.set, self.merge, [0, l, 0, 0]);
            f.rec.dispatch((objects << (2 * l)).div_ceil(64), 1);
            compute(f);
        }
        f.bind_compute_with(&self.set, self.residual, [0; 4]);
        f.rec.dispatch(cells.div_ceil(64), objects);
        compute(f);
        let tolerance = self.choice.tolerance.to_bits();
        f.bind_compute_with(
            &self.set,
            self.select,
            [0, self.choice.budget, tolerance, 0],
        );
        f.rec.dispatch(1, 1);
        compute(f);
    }

    /// The planes of the last frame rendered, per object named in `names` (the device
    /// must be idle).
    pub(super) fn read(
        &self,
        ctx: &Context,
        names: &[String],
        texture_size: u32,
    ) -> vk::Result<Vec<ObjectPlanes>> {
        let nodes = ctx.read_buffer(&self.nodes)?;
        let stats = ctx.read_buffer(&self.stats)?;
        let nodes: &[GpuPlaneNode] = bytemuck::cast_slice(&nodes);
        let words: &[u32] = bytemuck::cast_slice(&stats);
        let stats: &[[u32; 4]] = bytemuck::cast_slice(&stats);
        let levels = fit_levels(texture_size);
        let per_object = ((1u32 << (2 * (levels + 1))) - 1) / 3;
        let word = |offset: u64| (offset / 4) as usize;
        Ok(names
            .iter()
            .enumerate()
            .map(|(o, name)| {
                let base = o * FIT_NODES as usize;
                let leaves = nodes[base..base + per_object as usize]
                    .iter()
                    .filter(|n| n.state[0] == NODE_LEAF)
                    .map(|n| {
                        let (x, y) = (n.state[3] & 0xffff, n.state[3] >> 16);
                        Leaf {
                            level: n.state[2],
                            rect: node_rect(texture_size, n.state[2], x, y),
                            plane: [n.fit[0], n.fit[1], n.fit[2]],
                            depth_range: [n.m2[2], n.m2[3]],
                            texels: n.m0[0] as u32,
                            layers: n.m1[3] as u32,
                            error: n.fit[3],
                        }
                    })
                    .collect();
                let s = stats[o];
                let count = words[word(MARCH_COUNTS_OFFSET) + o].min(MARCH_DEPTHS) as usize;
                let first = word(MARCH_DEPTHS_OFFSET) + o * MARCH_DEPTHS as usize;
                let march_depths = words[first..first + count]
                    .iter()
                    .map(|&b| f32::from_bits(b))
                    .collect();
                ObjectPlanes {
                    object: name.clone(),
                    leaves,
                    worst_error: f32::from_bits(s[1]),
                    beams: s[2] - s[3],
                    dropped: s[3],
                    march_depths,
                }
            })
            .collect())
    }

    pub(super) fn destroy(self, ctx: &Context) {
        for p in [self.select, self.residual, self.merge, self.cells] {
            ctx.destroy_pipeline(p);
        }
        self.set.destroy(ctx);
        ctx.destroy_buffer(self.stats);
        ctx.destroy_buffer(self.nodes);
    }
}

pub(super) struct FittedPlanes {
    /// Step 1: the planes.
    fit: PlaneFit,
    reset: vk::Pipeline,
    bounds: vk::Pipeline,
    draws_pipeline: vk::Pipeline,
    beams_pipeline: vk::Pipeline,
    keys: vk::Pipeline,
    /// The draws of the beams a leaf's plane meets wholly below the water, and of those
    /// it meets partly above, clipped there (`glsl/caustic.vert`).
    draw: vk::Pipeline,
    draw_clipped: vk::Pipeline,
    /// Per object, the listed (water triangle, leaf) pairs: those met wholly below the
    /// water, then (`capacity` entries on) the clipped ones.
    beams: Buffer,
    /// Per object, the indirect draws of its list's two sides.
    draws: Buffer,
    /// The choice's buffers, then the lists and their draws.
    set: PassSet,
    /// List entries per object.
    capacity: u32,
    pub(super) plan: BufferPlan,
}

impl FittedPlanes {
    pub(super) fn new(
        ctx: &Context,
        layout: &Layout,
        render_pass: vk::RenderPass,
        settings: &Settings,
        plan: BufferPlan,
    ) -> anyhow::Result<Self> {
        let fit = PlaneFit::new(ctx, layout, settings.fitted.unwrap_or_default())?;
        let fit = Guard::new(fit, |f| f.destroy(ctx));
        let objects = plan.objects_per_batch as u64;
        let beams = storage_buffer(
            ctx,
            plan.bytes,
            vk::BufferUsageFlags::empty(),
            "caustic map: fitted beam lists",
        )?;
        let draws = storage_buffer(
            ctx,
            2 * MAX_OBJECTS as u64 * 16,
            vk::BufferUsageFlags::INDIRECT_BUFFER,
            "caustic map: fitted beam draws",
        )?;
        let buffers = [&fit.nodes, &fit.stats, &*beams, &*draws];
        let set = PassSet::new(ctx, layout, &buffers, "caustic map: fitted planes bindings")?;
        let set = Guard::new(set, |s| s.destroy(ctx));
        // Each texel's leaf key into the depth attachment, colour untouched.
        let (vs, fs) = (
            layout.spirv("leaf_keys.vert"),
            layout.spirv("leaf_keys.frag"),
        );
        let mut desc = GraphicsPipelineDesc::new(
            "caustic map: leaf keys pipeline",
            &vs,
            &fs,
            render_pass,
            set.pipeline,
        );
        desc.blend = Blend::None;
        desc.depth_test = true;
        desc.depth_write = true;
        desc.depth_compare = vk::CompareOp::ALWAYS;
        let keys = ctx.create_graphics_pipeline(&desc)?;
        let keys = Guard::new(keys, |p| ctx.destroy_pipeline(p));
        // Additive blending of the texels whose leaf key is the beam's own: the depth
        // test `==` keeps them before the fragment shader runs.
        let fs = layout.spirv("caustic_fitted.frag");
        let draw = |vertex: &str, name: &str| -> vk::Result<_> {
            let vs = layout.spirv(vertex);
            let mut desc = GraphicsPipelineDesc::new(name, &vs, &fs, render_pass, set.pipeline);
            desc.blend = Blend::Additive;
            desc.depth_test = true;
            desc.depth_compare = vk::CompareOp::EQUAL;
            let pipeline = ctx.create_graphics_pipeline(&desc)?;
            Ok(Guard::new(pipeline, move |p| ctx.destroy_pipeline(p)))
        };
        let draw_clipped = draw(
            "caustic_fitted_clipped.vert",
            "caustic map: fitted planes clipped beams pipeline",
        )?;
        let draw = draw("caustic_fitted.vert", "caustic map: fitted planes pipeline")?;
        let compute = |shader: &str, name: &str| compute_pipeline(ctx, layout, &set, shader, name);
        let reset = compute("fit_reset.comp", "caustic map: reset beam counts")?;
        let draws_pipeline = compute("fit_draws.comp", "caustic map: fitted beam draws")?;
        let bounds = compute("fitted_light_bounds.comp", "caustic map: light bounds")?;
        let beams_pipeline = compute("fitted_beams.comp", "caustic map: fitted beam lists")?;
        Ok(Self {
            fit: fit.keep(),
            reset: reset.keep(),
            bounds: bounds.keep(),
            draws_pipeline: draws_pipeline.keep(),
            beams_pipeline: beams_pipeline.keep(),
            keys: keys.keep(),
            draw: draw.keep(),
            draw_clipped: draw_clipped.keep(),
            beams: beams.keep(),
            draws: draws.keep(),
            set: set.keep(),
            capacity: (plan.bytes / objects.max(1) / ENTRY_BYTES / 2) as u32,
            plan,
        })
    }

    /// The frame's planes (with `keep_planes`, the last frame's: the depth textures are
    /// the same), then every object's beam lists, then one draw per object.
    pub(super) fn record(
        &self,
        f: &mut FrameRecorder<'_>,
        targets: &Targets<'_>,
        keep_planes: bool,
    ) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        let maps = targets.maps;
        let objects = maps.len() as u32;
        let size = maps.first().map_or(0, |m| m.extent().width);
        let compute = |f: &FrameRecorder<'_>| {
            f.rec.memory_barrier(
                S::COMPUTE_SHADER,
                A::SHADER_WRITE,
                S::COMPUTE_SHADER,
                A::SHADER_READ | A::SHADER_WRITE,
            )
        };
        f.begin(&format!("{}: fitted planes", CausticMap::NAME), f.info.fine);
        if keep_planes {
            // The previous frame's draws and beam lists have read the counts before they
            // are reset.
            f.rec.memory_barrier(
                S::VERTEX_SHADER | S::DRAW_INDIRECT | S::COMPUTE_SHADER,
                A::SHADER_WRITE,
                S::COMPUTE_SHADER,
                A::SHADER_READ | A::SHADER_WRITE,
            );
        } else {
            self.fit.record(f, objects, size);
        }
        f.bind_compute_with(&self.set, self.reset, [0; 4]);
        f.rec.dispatch(1, 1);
        compute(f);
        f.end();

        f.begin(&format!("{}: beam lists", CausticMap::NAME), f.info.fine);
        let vertices = f.info.water_vertices;
        let (x, y) = groups_2d(f.limits(), vertices.div_ceil(64));
        f.bind_compute_with(&self.set, self.bounds, [0, vertices, 0, 0]);
        f.rec.dispatch(x, y);
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::COMPUTE_SHADER | S::DRAW_INDIRECT,
            A::SHADER_READ | A::SHADER_WRITE | A::INDIRECT_COMMAND_READ,
        );
        // The water grid's cells a side, two triangles each.
        let cells = ((f.info.water_triangles / 2) as f64).sqrt().round() as u32;
        f.bind_compute_with(&self.set, self.beams_pipeline, [0, cells, 0, self.capacity]);
        f.rec
            .dispatch_indirect(&self.fit.stats, LIST_DISPATCH_OFFSET);
        compute(f);
        f.bind_compute_with(&self.set, self.draws_pipeline, [0, 0, 0, self.capacity]);
        f.rec.dispatch(objects.div_ceil(64), 1);
        f.end();
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::DRAW_INDIRECT | S::VERTEX_SHADER,
            A::INDIRECT_COMMAND_READ | A::SHADER_READ,
        );

        for (o, m) in maps.iter().enumerate() {
            f.begin(&format!("{}: {}", CausticMap::NAME, m.name), f.info.fine);
            // Kept planes keep their leaves, and so the keys the last frame made.
            targets.begin_fitted(f, o, keep_planes);
            if !keep_planes {
                f.bind_with(&self.set, self.keys, [o as u32, 0, 0, 0]);
                f.rec.draw_indirect(&self.fit.stats, KEY_DRAW_OFFSET);
            }
            f.bind_with(&self.set, self.draw, [o as u32, 0, 0, self.capacity]);
            f.rec.draw_indirect(&self.draws, o as u64 * 16);
            f.bind_with(
                &self.set,
                self.draw_clipped,
                [o as u32, 0, 0, self.capacity],
            );
            f.rec
                .draw_indirect(&self.draws, (MAX_OBJECTS + o) as u64 * 16);
            f.rec.end_render_pass();
            f.end();
        }
    }

    /// The planes of the last frame rendered (see [`PlaneFit::read`]).
    pub(super) fn read(
        &self,
        ctx: &Context,
        names: &[String],
        texture_size: u32,
    ) -> vk::Result<Vec<ObjectPlanes>> {
        self.fit.read(ctx, names, texture_size)
    }

    pub(super) fn destroy(self, ctx: &Context) {
        for p in [
            self.draw,
            self.draw_clipped,
            self.keys,
            self.beams_pipeline,
            self.draws_pipeline,
            self.bounds,
            self.reset,
        ] {
            ctx.destroy_pipeline(p);
        }
        self.set.destroy(ctx);
        for b in [self.draws, self.beams] {
            ctx.destroy_buffer(b);
        }
        self.fit.destroy(ctx);
    }
}
