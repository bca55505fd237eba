//! Step 2 (paper 3.2, Fig. 4a): the caustic map of each object.
//!
//! Every water triangle's beam meets every reference plane `k` in an intersection
//! triangle, drawn with eq. 3 at its corners and added into an `R32G32_SFLOAT` target
//! (`r`: `I_c`; `g`: flux per unit plane area, which tests sum to check energy). The
//! slab test keeps a fragment only where the depth texture lies in plane `k`'s slab.
//!
//! The paper's loop is planes x triangles; most of those pairs land where plane `k`'s
//! slab has no surface at all. So the pass runs in three steps:
//! 1. `slab tiles` (compute): which slabs hold surface in each 1/32 x 1/32 tile;
//! 2. `beam lists` (compute): per water triangle, the planes where its intersection
//!    triangle touches such a tile; it goes on those planes' lists, each with an
//!    indirect draw;
//! 3. per plane, one indirect draw of its list. With [`SlabTest::Stencil`] the slab test
//!    is the stencil test `== k` against the slab indices the object pass wrote, run
//!    before the fragment shader; otherwise the fragment shader reads the depth texture
//!    and discards.
//!
//! Culling only drops triangles that could not pass the slab test anywhere, so the
//! caustic map is the paper's. Beams whose intersection triangle is smaller than a texel
//! are drawn into exactly one texel (see `glsl/caustic.vert`), so that foci keep their
//! flux instead of falling between samples.
//!
//! With [`Method::ImageSpace`] the pass is image-space caustic mapping instead (Shah et
//! al., Wallace), in two steps:
//! 1. `image-space hits` (compute, `glsl/image_space_hits.comp`): per object, every water
//!    vertex's refracted light ray is marched through the depth texture to the first
//!    point behind its surface: samples at the `N` reference planes' depths (the two
//!    methods share the knob), the first one behind the surface bracketed with the one
//!    before and refined by bisection;
//! 2. per object, one draw of every water triangle at its vertices' hit points
//!    (`glsl/image_space.vert`), with the same eq. 3 corners and one-texel splats
//!    (`caustic_corner` in `glsl/common.glsl`), and no slab test: the depth test alone
//!    keeps texels where there is surface.
//!
//! Its known artefacts: a triangle whose vertices hit surfaces at different depths (a
//! silhouette over the floor) is stretched across the gap between them, and light
//! reaches only the first surface along each vertex's ray, whatever lies between the
//! vertices. As in the paper's method, objects do not shadow each other.

use crate::vk::{
    self, AttachmentDesc, Blend, Buffer, Clear, Context, GraphicsPipelineDesc, MemoryLocation,
    SlabTest,
};

use super::object_maps::{CAUSTIC_FORMAT, GpuObjectMaps};
use super::{FrameRecorder, Layout, MAX_PLANES, Method, Settings};
use crate::gpu_shared::{HIT_BYTES, SLAB_TILES};
use crate::scene::MAX_OBJECTS;

/// Planes per labelled (and, with `--fine`, timed) batch.
pub const PLANE_BATCH: u32 = 8;

/// Largest beam-list or hit buffer a renderer allocates, whatever the device allows.
const MAX_METHOD_BUFFER_BYTES: u64 = 512 << 20;

/// How the method's per-frame buffer is split so that it fits the device: the planes
/// method's beam lists hold `planes_per_batch` planes of every object at a time (each
/// batch listed, then drawn), image-space caustic mapping's hit buffer holds the hits of
/// `objects_per_batch` objects at a time. One batch covers everything unless the
/// buffer would exceed the device's `maxStorageBufferRange` or `maxMemoryAllocationSize`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BufferPlan {
    pub planes_per_batch: u32,
    pub objects_per_batch: u32,
    /// Bytes of the method's buffer.
    pub bytes: u64,
}

/// The split of the method's buffer for `objects` objects at `settings` on a device with
/// `limits`, or why even one plane (one object) does not fit, with the flag to change.
pub fn plan_buffers(
    limits: &vk::Limits,
    objects: usize,
    settings: &Settings,
) -> anyhow::Result<BufferPlan> {
    let cap = limits.max_storage_buffer().min(MAX_METHOD_BUFFER_BYTES);
    let objects = objects.max(1) as u64;
    let grid = settings.water_grid as u64;
    match settings.method {
        Method::Planes => {
            // Every list has room for two entries per triangle: a beam lands on a plane at
            // most once, as one triangle, or two where the plane meets it partly above
            // the water and it is clipped there.
            let triangles = 2 * (grid - 1).pow(2);
            let per_plane = objects * triangles * 2 * 4;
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
        Method::ImageSpace => {
            // Per vertex and object: the hit and s, and the surface normal (two vec4s).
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
    }
}

/// The size of a buffer the method in use does not read (bindings must stay valid).
const UNUSED_BYTES: u64 = 16;

/// Work groups `(x, y)` covering `groups` one-dimensional groups within the device's
/// `maxComputeWorkGroupCount` (the shader folds `y` back into its index).
fn groups_2d(limits: &vk::Limits, groups: u32) -> (u32, u32) {
    let x = groups.clamp(1, limits.max_compute_work_groups[0]);
    (x, groups.div_ceil(x).max(1))
}

/// Byte offset of the indirect draw of object `o`'s list for plane `k`.
fn draw_offset(o: usize, k: u32) -> u64 {
    ((o * MAX_PLANES as usize + k as usize) * 16) as u64
}

/// The pipelines of the method a renderer is built for.
enum Pipelines {
    /// The paper's: slab tiles and beam lists (compute), then each plane's draw.
    Planes {
        tiles: vk::Pipeline,
        beams: vk::Pipeline,
        draw: vk::Pipeline,
    },
    /// Image-space caustic mapping: each vertex's ray hit (compute), then one draw of
    /// every water triangle at its vertices' hits.
    ImageSpace {
        hits: vk::Pipeline,
        draw: vk::Pipeline,
    },
}

pub struct CausticMap {
    render_pass: vk::RenderPass,
    pipelines: Pipelines,
    /// Per object and tile, the slabs holding surface there (`glsl/slab_tiles.comp`).
    pub slab_tiles: Buffer,
    /// Per object and plane, the triangles whose beams may land on it (`glsl/beams.comp`).
    pub beam_lists: Buffer,
    /// Per object and plane, the indirect draw of its list.
    pub beam_draws: Buffer,
    /// Image-space caustic mapping: per object and water vertex, where its light ray
    /// meets the surface (`glsl/image_space_hits.comp`).
    pub hits: Buffer,
    stencil: bool,
    /// How the method's buffer is split into batches.
    pub plan: BufferPlan,
    /// The same target kept, for the second and later batches of planes.
    load_pass: vk::RenderPass,
    /// Per object: the framebuffer over its caustic map (and depth texture, read-only).
    framebuffers: Vec<vk::Framebuffer>,
}

impl CausticMap {
    pub const NAME: &str = "caustic map";

    pub fn new(
        ctx: &Context,
        layout: &Layout,
        maps: &[GpuObjectMaps],
        settings: &Settings,
        plan: BufferPlan,
    ) -> anyhow::Result<Self> {
        let stencil = ctx.info.slab_test == SlabTest::Stencil;
        let depth_format = GpuObjectMaps::depth_format(ctx)?;
        let with_depth = stencil || settings.method == Method::ImageSpace;
        let read_only = vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL;
        let pass = |clear: bool, name: &str| {
            ctx.create_render_pass(
                &[AttachmentDesc {
                    format: CAUSTIC_FORMAT,
                    clear,
                    store: true,
                    initial: if clear {
                        vk::ImageLayout::UNDEFINED
                    } else {
                        vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL
                    },
                    layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                    final_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                }],
                // The depth texture, read-only: its stencil holds the slab indices, and
                // its depth test rejects texels without surface. The discard slab test
                // samples the depth texture in the fragment shader instead, and that
                // rejects them too: there, attaching it as well would make the render
                // pass's store a write after the shader's reads.
                with_depth.then_some(AttachmentDesc {
                    format: depth_format,
                    clear: false,
                    store: true,
                    initial: read_only,
                    layout: read_only,
                    final_layout: read_only,
                }),
                name,
            )
        };
        let render_pass = pass(true, "caustic map: render pass")?;
        let load_pass = pass(false, "caustic map: render pass, later batches")?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let slab_tiles = ctx.create_buffer(
            MAX_OBJECTS as u64 * (SLAB_TILES * SLAB_TILES) as u64 * MAX_PLANES as u64 / 8,
            storage,
            MemoryLocation::GpuOnly,
            "caustic map: slab tiles",
        )?;
        let method = settings.method;
        let (list_bytes, hit_bytes) = match method {
            Method::Planes => (plan.bytes, UNUSED_BYTES),
            Method::ImageSpace => (UNUSED_BYTES, plan.bytes),
        };
        let hits = ctx.create_buffer(
            hit_bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::GpuOnly,
            "caustic map: image-space hits",
        )?;
        let beam_lists = ctx.create_buffer(
            list_bytes,
            storage,
            MemoryLocation::GpuOnly,
            "caustic map: beam lists",
        )?;
        let beam_draws = ctx.create_buffer(
            (MAX_OBJECTS * MAX_PLANES as usize * 16) as u64,
            storage | vk::BufferUsageFlags::INDIRECT_BUFFER,
            MemoryLocation::GpuOnly,
            "caustic map: beam draws",
        )?;
        // One draw pipeline either way: additive blending, and fragments at depth 1, the
        // depth texture's clear value, so that `!=` rejects texels where no surface was
        // drawn before the fragment shader runs. The planes method adds its slab test;
        // image-space caustic mapping has none.
        let (vertex, fragment, name) = match method {
            Method::Planes if stencil => ("caustic.vert", "caustic.frag", "caustic map: pipeline"),
            Method::Planes => (
                "caustic.vert",
                "caustic_discard.frag",
                "caustic map: pipeline",
            ),
            Method::ImageSpace => (
                "image_space.vert",
                "caustic.frag",
                "caustic map: image-space pipeline",
            ),
        };
        let (vs, fs) = (layout.spirv(vertex), layout.spirv(fragment));
        let mut desc = GraphicsPipelineDesc::new(name, &vs, &fs, render_pass, layout.pipeline);
        desc.blend = Blend::Additive;
        desc.stencil_equal = stencil && method == Method::Planes;
        desc.depth_test = with_depth;
        desc.depth_compare = vk::CompareOp::NOT_EQUAL;
        let draw = ctx.create_graphics_pipeline(&desc)?;
        let compute = |shader: &str, name: &str| {
            ctx.create_compute_pipeline(&layout.spirv(shader), layout.pipeline, name)
        };
        let pipelines = match method {
            Method::Planes => Pipelines::Planes {
                tiles: compute("slab_tiles.comp", "caustic map: slab tiles")?,
                beams: compute("beams.comp", "caustic map: beam lists")?,
                draw,
            },
            Method::ImageSpace => Pipelines::ImageSpace {
                hits: compute("image_space_hits.comp", "caustic map: image-space hits")?,
                draw,
            },
        };
        let mut framebuffers = Vec::new();
        for m in maps {
            let views = [m.caustic.view, m.depth.view];
            framebuffers.push(ctx.create_framebuffer(
                render_pass,
                &views[..if with_depth { 2 } else { 1 }],
                m.extent(),
                &format!("{}: caustic map framebuffer", m.name),
            )?);
        }
        Ok(Self {
            render_pass,
            pipelines,
            slab_tiles,
            beam_lists,
            beam_draws,
            hits,
            stencil,
            plan,
            load_pass,
            framebuffers,
        })
    }

    /// Reads every object's depth texture (and the water), writes its caustic map.
    pub fn record(&self, f: &mut FrameRecorder<'_>, maps: &[GpuObjectMaps]) {
        match self.pipelines {
            Pipelines::Planes { tiles, beams, draw } => {
                self.record_planes(f, maps, tiles, beams, draw)
            }
            Pipelines::ImageSpace { hits, draw } => self.record_image_space(f, maps, hits, draw),
        }
    }

    /// Opens object `o`'s caustic map: cleared by the first batch, kept by later ones.
    fn begin_map(&self, f: &FrameRecorder<'_>, maps: &[GpuObjectMaps], o: usize, first: bool) {
        let pass = if first {
            self.render_pass
        } else {
            self.load_pass
        };
        f.rec.begin_render_pass(
            pass,
            self.framebuffers[o],
            maps[o].extent(),
            &[Clear::Colour([0.0; 4]), Clear::DepthStencil(1.0, 0)],
        );
    }

    /// Image-space caustic mapping: per batch of objects, every vertex's ray hit, then
    /// per object one draw of every water triangle at its vertices' hits.
    fn record_image_space(
        &self,
        f: &mut FrameRecorder<'_>,
        maps: &[GpuObjectMaps],
        hits: vk::Pipeline,
        draw: vk::Pipeline,
    ) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        let vertices = f.info.water_vertices;
        let objects = maps.len() as u32;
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
            f.begin(&format!("{}: image-space hits", Self::NAME), f.info.fine);
            for o in first..last {
                f.bind_compute_indices(hits, [o, vertices, first, 0]);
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
                f.begin(&format!("{}: {}", Self::NAME, m.name), f.info.fine);
                self.begin_map(f, maps, o as usize, true);
                f.bind_indices(draw, [o, vertices, first, 0]);
                f.rec.draw(3 * f.info.water_triangles);
                f.rec.end_render_pass();
                f.end();
            }
        }
    }

    /// The paper's method: slab tiles, then per batch of planes (one, unless the beam
    /// lists would not fit the device) the beam lists and, per object and plane, one
    /// indirect draw of the plane's list.
    fn record_planes(
        &self,
        f: &mut FrameRecorder<'_>,
        maps: &[GpuObjectMaps],
        tiles: vk::Pipeline,
        beams: vk::Pipeline,
        draw: vk::Pipeline,
    ) {
        self.record_slab_tiles(f, maps, tiles);
        let planes = f.info.planes;
        let capacity = self.plan.planes_per_batch;
        for first in (0..planes).step_by(capacity as usize) {
            let end = (first + capacity).min(planes);
            self.record_beam_lists(f, maps.len(), beams, first);
            for (o, m) in maps.iter().enumerate() {
                let object = format!("{}: {}", Self::NAME, m.name);
                f.begin(&object, f.info.fine);
                self.begin_map(f, maps, o, first == 0);
                // Labelled batches of planes; with `--fine` also timed, which gives the
                // cost of one plane on GPUs that run draws as they are recorded.
                for from in (first..end).step_by(PLANE_BATCH as usize) {
                    let to = (from + PLANE_BATCH).min(end) - 1;
                    f.begin(&format!("{object}: planes {from}-{to}"), f.info.fine);
                    for k in from..=to {
                        f.bind_indices(draw, [o as u32, k, first, capacity]);
                        if self.stencil {
                            f.rec.set_stencil_reference(k);
                        }
                        f.rec.draw_indirect(&self.beam_draws, draw_offset(o, k));
                    }
                    f.end();
                }
                f.rec.end_render_pass();
                f.end();
            }
        }
    }

    /// Step 1: which slabs hold surface in each tile of every object's depth texture.
    fn record_slab_tiles(
        &self,
        f: &mut FrameRecorder<'_>,
        maps: &[GpuObjectMaps],
        tiles: vk::Pipeline,
    ) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        // The previous frame's caustic pass has written and read the tiles before they
        // reset.
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::TRANSFER,
            A::TRANSFER_WRITE,
        );
        f.rec.fill_buffer(&self.slab_tiles, 0);
        f.rec.memory_barrier(
            S::TRANSFER,
            A::TRANSFER_WRITE,
            S::COMPUTE_SHADER,
            A::SHADER_READ | A::SHADER_WRITE,
        );
        f.begin(&format!("{}: slab tiles", Self::NAME), f.info.fine);
        for (o, m) in maps.iter().enumerate() {
            f.bind_compute(tiles, o as u32);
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
    fn record_beam_lists(
        &self,
        f: &mut FrameRecorder<'_>,
        objects: usize,
        beams: vk::Pipeline,
        first: u32,
    ) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        // Earlier draws (the previous frame's, or batch's) have read the lists and their
        // draws, and the compute writes that made them are done, before they reset.
        f.rec.memory_barrier(
            S::VERTEX_SHADER | S::DRAW_INDIRECT | S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::TRANSFER | S::COMPUTE_SHADER,
            A::TRANSFER_WRITE | A::SHADER_WRITE,
        );
        f.rec.fill_buffer(&self.beam_draws, 0);
        f.rec.memory_barrier(
            S::TRANSFER,
            A::TRANSFER_WRITE,
            S::COMPUTE_SHADER,
            A::SHADER_READ | A::SHADER_WRITE,
        );
        f.begin(&format!("{}: beam lists", Self::NAME), f.info.fine);
        let (x, y) = groups_2d(f.limits(), f.info.water_triangles.div_ceil(64));
        for o in 0..objects {
            f.bind_compute_indices(beams, [o as u32, 0, first, self.plan.planes_per_batch]);
            f.rec.dispatch(x, y);
        }
        f.end();
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::DRAW_INDIRECT | S::VERTEX_SHADER,
            A::INDIRECT_COMMAND_READ | A::SHADER_READ,
        );
    }

    pub fn destroy(self, ctx: &Context) {
        for fb in self.framebuffers {
            ctx.destroy_framebuffer(fb);
        }
        ctx.destroy_buffer(self.hits);
        match self.pipelines {
            Pipelines::Planes { tiles, beams, draw } => {
                ctx.destroy_pipeline(draw);
                ctx.destroy_pipeline(beams);
                ctx.destroy_pipeline(tiles);
            }
            Pipelines::ImageSpace { hits, draw } => {
                ctx.destroy_pipeline(draw);
                ctx.destroy_pipeline(hits);
            }
        }
        ctx.destroy_buffer(self.beam_draws);
        ctx.destroy_buffer(self.beam_lists);
        ctx.destroy_buffer(self.slab_tiles);
        ctx.destroy_render_pass(self.load_pass);
        ctx.destroy_render_pass(self.render_pass);
    }
}
