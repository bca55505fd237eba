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
    self, AttachmentDesc, Blend, Buffer, Clear, Context, GraphicsPipelineDesc, Image, ImageDesc,
    MemoryLocation, SlabTest,
};

use super::object_textures::ObjectTextures;
use super::{FrameRecorder, Layout, MAX_PLANES, Method, Settings};
use crate::scene::MAX_OBJECTS;

pub const CAUSTIC_FORMAT: vk::Format = vk::Format::R32G32_SFLOAT;

/// Planes per labelled (and, with `--fine`, timed) batch.
pub const PLANE_BATCH: u32 = 8;

/// Tiles per side of the slab-tile grid (`SLAB_TILES` in `glsl/common.glsl`).
const SLAB_TILES: usize = 32;

/// Largest beam-list buffer a renderer may allocate.
const MAX_BEAM_LIST_BYTES: u64 = 512 << 20;

/// Bytes of beam lists `objects` objects need at `settings`, or why they cannot have
/// them. Every list has room for every triangle: a beam lands on a plane at most once.
pub fn check_beam_lists(objects: usize, settings: &Settings) -> anyhow::Result<u64> {
    let triangles = 2 * (settings.water_grid as u64 - 1).pow(2);
    let bytes = objects.max(1) as u64 * settings.planes as u64 * triangles * 4;
    anyhow::ensure!(
        bytes <= MAX_BEAM_LIST_BYTES,
        "{} planes x {triangles} water triangles x {objects} objects need {} MiB of beam lists, more than {} MiB: lower --planes or --water-grid",
        settings.planes,
        bytes >> 20,
        MAX_BEAM_LIST_BYTES >> 20
    );
    Ok(bytes)
}

/// Largest hit buffer a renderer may allocate.
const MAX_HIT_BYTES: u64 = 512 << 20;

/// Bytes of the image-space hit buffer (one `vec4` per object and water vertex) that
/// `objects` objects need at `settings`, or why they cannot have them.
pub fn check_hits(objects: usize, settings: &Settings) -> anyhow::Result<u64> {
    let vertices = (settings.water_grid as u64).pow(2);
    // Per vertex and object: the hit and s, and the surface normal (two vec4s).
    let bytes = objects.max(1) as u64 * vertices * 32;
    anyhow::ensure!(
        bytes <= MAX_HIT_BYTES,
        "{vertices} water vertices x {objects} objects need {} MiB of ray hits, more than {} MiB: lower --water-grid",
        bytes >> 20,
        MAX_HIT_BYTES >> 20
    );
    Ok(bytes)
}

/// Checks what `settings.method` allocates in proportion to the scene: the beam lists
/// of the planes method, the ray hits of image-space caustic mapping.
pub fn check_buffers(objects: usize, settings: &Settings) -> anyhow::Result<()> {
    match settings.method {
        Method::Planes => check_beam_lists(objects, settings).map(drop),
        Method::ImageSpace => check_hits(objects, settings).map(drop),
    }
}

/// The size of a buffer the method in use does not read (bindings must stay valid).
const UNUSED_BYTES: u64 = 16;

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
    /// Per object: (caustic map, framebuffer).
    pub targets: Vec<(Image, vk::Framebuffer)>,
}

impl CausticMap {
    pub fn new(
        ctx: &Context,
        layout: &Layout,
        names: &[String],
        objects: &ObjectTextures,
        settings: &Settings,
    ) -> anyhow::Result<Self> {
        let stencil = ctx.info.slab_test == SlabTest::Stencil;
        ctx.require_format(
            CAUSTIC_FORMAT,
            vk::FormatFeatureFlags::COLOR_ATTACHMENT_BLEND | vk::FormatFeatureFlags::SAMPLED_IMAGE,
            "the caustic map's additive blending",
        )?;
        let read_only = vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL;
        let render_pass = ctx.create_render_pass(
            &[AttachmentDesc {
                format: CAUSTIC_FORMAT,
                clear: true,
                store: true,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            }],
            // The depth texture, read-only: its stencil holds the slab indices.
            Some(AttachmentDesc {
                format: objects.depth_format,
                clear: false,
                store: true,
                initial: read_only,
                layout: read_only,
                final_layout: read_only,
            }),
            "caustic map: render pass",
        )?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        let slab_tiles = ctx.create_buffer(
            (MAX_OBJECTS * SLAB_TILES * SLAB_TILES * MAX_PLANES as usize / 8) as u64,
            storage,
            MemoryLocation::GpuOnly,
            "caustic map: slab tiles",
        )?;
        let method = settings.method;
        let list_bytes = match method {
            Method::Planes => check_beam_lists(names.len(), settings)?,
            Method::ImageSpace => UNUSED_BYTES,
        };
        let hit_bytes = match method {
            Method::Planes => UNUSED_BYTES,
            Method::ImageSpace => check_hits(names.len(), settings)?,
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
        desc.depth_test = true;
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
        let mut targets = Vec::new();
        for (name, (depth, _, _)) in names.iter().zip(&objects.targets) {
            let map = ctx.create_image(
                ImageDesc::colour(CAUSTIC_FORMAT, depth.extent()),
                &format!("{name}: caustic map"),
            )?;
            let fb = ctx.create_framebuffer(
                render_pass,
                &[map.view, depth.view],
                depth.extent(),
                &format!("{name}: caustic map framebuffer"),
            )?;
            targets.push((map, fb));
        }
        Ok(Self {
            render_pass,
            pipelines,
            slab_tiles,
            beam_lists,
            beam_draws,
            hits,
            stencil,
            targets,
        })
    }

    pub fn record(&self, f: &mut FrameRecorder<'_>) {
        match self.pipelines {
            Pipelines::Planes { tiles, beams, draw } => self.record_planes(f, tiles, beams, draw),
            Pipelines::ImageSpace { hits, draw } => self.record_image_space(f, hits, draw),
        }
    }

    /// Image-space caustic mapping: every vertex's ray hit, then per object one draw of
    /// every water triangle at its vertices' hits.
    fn record_image_space(
        &self,
        f: &mut FrameRecorder<'_>,
        hits: vk::Pipeline,
        draw: vk::Pipeline,
    ) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        let vertices = f.info.water_vertices;
        // The previous frame's draws have read the hits before they are written again.
        f.rec
            .memory_barrier(S::VERTEX_SHADER, A::empty(), S::COMPUTE_SHADER, A::empty());
        f.begin("caustic map: image-space hits", f.info.fine);
        for o in 0..self.targets.len() {
            f.bind_compute_indices(hits, [o as u32, vertices, 0, 0]);
            f.rec.dispatch(vertices.div_ceil(256).max(1), 1);
        }
        f.end();
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::VERTEX_SHADER,
            A::SHADER_READ,
        );
        for (o, (map, fb)) in self.targets.iter().enumerate() {
            f.begin(&format!("caustic map: {}", f.info.names[o]), f.info.fine);
            f.rec.begin_render_pass(
                self.render_pass,
                *fb,
                map.extent(),
                &[Clear::Colour([0.0; 4]), Clear::DepthStencil(1.0, 0)],
            );
            f.bind_indices(draw, [o as u32, vertices, 0, 0]);
            f.rec.draw(3 * f.info.water_triangles);
            f.rec.end_render_pass();
            f.end();
        }
    }

    /// The paper's method: slab tiles, beam lists, then per object and plane one
    /// indirect draw of the plane's list.
    fn record_planes(
        &self,
        f: &mut FrameRecorder<'_>,
        tiles: vk::Pipeline,
        beams: vk::Pipeline,
        draw: vk::Pipeline,
    ) {
        self.record_beam_lists(f, tiles, beams);
        let planes = f.info.planes;
        for (o, (map, fb)) in self.targets.iter().enumerate() {
            let object = format!("caustic map: {}", f.info.names[o]);
            f.begin(&object, f.info.fine);
            f.rec.begin_render_pass(
                self.render_pass,
                *fb,
                map.extent(),
                &[Clear::Colour([0.0; 4]), Clear::DepthStencil(1.0, 0)],
            );
            // Labelled batches of planes; with `--fine` also timed, which gives the
            // cost of one plane on GPUs that run draws as they are recorded.
            for first in (0..planes).step_by(PLANE_BATCH as usize) {
                let last = (first + PLANE_BATCH).min(planes) - 1;
                f.begin(&format!("{object}: planes {first}-{last}"), f.info.fine);
                for k in first..=last {
                    f.bind(draw, o as u32, k);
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

    /// Steps 1 and 2: every object's slab tiles, then its beam lists and their draws.
    fn record_beam_lists(
        &self,
        f: &mut FrameRecorder<'_>,
        tiles: vk::Pipeline,
        beams: vk::Pipeline,
    ) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        // The previous frame's caustic pass has read the tiles and lists before they reset.
        f.rec.memory_barrier(
            S::VERTEX_SHADER | S::DRAW_INDIRECT | S::COMPUTE_SHADER,
            A::empty(),
            S::TRANSFER,
            A::empty(),
        );
        f.rec.fill_buffer(&self.slab_tiles, 0);
        f.rec.fill_buffer(&self.beam_draws, 0);
        f.rec.memory_barrier(
            S::TRANSFER,
            A::TRANSFER_WRITE,
            S::COMPUTE_SHADER,
            A::SHADER_READ | A::SHADER_WRITE,
        );
        f.begin("caustic map: slab tiles", f.info.fine);
        for (o, (map, _)) in self.targets.iter().enumerate() {
            f.bind_compute(tiles, o as u32);
            let e = map.extent();
            f.rec.dispatch(e.width.div_ceil(8), e.height.div_ceil(8));
        }
        f.end();
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::COMPUTE_SHADER,
            A::SHADER_READ | A::SHADER_WRITE,
        );
        f.begin("caustic map: beam lists", f.info.fine);
        for o in 0..self.targets.len() {
            f.bind_compute(beams, o as u32);
            f.rec
                .dispatch(f.info.water_triangles.div_ceil(64).max(1), 1);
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
        for (map, fb) in self.targets {
            ctx.destroy_framebuffer(fb);
            ctx.destroy_image(map);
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
        ctx.destroy_render_pass(self.render_pass);
    }
}
