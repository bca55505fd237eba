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
//!    methods share the knob; with fitted planes, at the depths their choice put each
//!    object's planes), the first one behind the surface bracketed with the one before
//!    and refined by bisection;
//! 2. per object, one draw of every water triangle at its vertices' hit points
//!    (`glsl/image_space.vert`), with the same eq. 3 corners and one-texel splats
//!    (`caustic_corner` in `glsl/common.glsl`), and no slab test: the depth test alone
//!    keeps texels where there is surface.
//!
//! Its known artefacts: a triangle whose vertices hit surfaces at different depths (a
//! silhouette over the floor) is stretched across the gap between them, and light
//! reaches only the first surface along each vertex's ray, whatever lies between the
//! vertices. As in the paper's method, objects do not shadow each other.
//!
//! This module owns what both methods share: each water triangle's beam (its corners,
//! refracted edge rays and flux, `glsl/water_beams.comp`, made once per frame and read
//! by every later step instead of each working it out again), the caustic map's render
//! passes and the framebuffers over each object's caustic map. Each method (`planes.rs`,
//! `image_space.rs`) owns its pipelines and buffers, and binds its buffers as a set of
//! its own ([`PassSet`]) beside the frame's.

mod fitted;
mod image_space;
mod planes;

pub use fitted::{Leaf, ObjectPlanes, PlaneChoice, fit_levels};

use crate::vk::{
    self, AttachmentDesc, Buffer, Clear, Context, Guard, Image, ImageDesc, MemoryLocation,
};

use super::object_maps::{CAUSTIC_FORMAT, GpuObjectMaps};
use super::{FrameRecorder, Layout, Method, PassSet, Settings, SlabTest};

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
    match settings.method {
        Method::Planes if settings.fitted.is_some() => fitted::plan(limits, cap, objects, settings),
        Method::Planes => planes::plan(limits, cap, objects, settings),
        Method::ImageSpace => image_space::plan(limits, cap, objects, settings),
    }
}

/// A compute pipeline on a method's own set, destroyed unless kept.
pub(super) fn compute_pipeline<'a>(
    ctx: &'a Context,
    layout: &Layout,
    set: &PassSet,
    shader: &str,
    name: &str,
) -> vk::Result<Guard<vk::Pipeline, impl FnOnce(vk::Pipeline) + use<'a>>> {
    let pipeline = ctx.create_compute_pipeline(&layout.spirv(shader), set.pipeline, name)?;
    Ok(Guard::new(pipeline, move |p| ctx.destroy_pipeline(p)))
}

/// Work groups `(x, y)` covering `groups` one-dimensional groups within the device's
/// `maxComputeWorkGroupCount` (the shader folds `y` back into its index).
fn groups_2d(limits: &vk::Limits, groups: u32) -> (u32, u32) {
    let x = groups.clamp(1, limits.max_compute_work_groups[0]);
    (x, groups.div_ceil(x).max(1))
}

/// The method a renderer is built for, with what it owns.
enum MethodPass {
    // Boxed: each holds several buffers and pipelines.
    Planes(Box<planes::Planes>),
    Fitted(Box<fitted::FittedPlanes>),
    ImageSpace(Box<image_space::ImageSpace>),
}

impl MethodPass {
    fn destroy(self, ctx: &Context) {
        match self {
            MethodPass::Planes(m) => (*m).destroy(ctx),
            MethodPass::Fitted(m) => (*m).destroy(ctx),
            MethodPass::ImageSpace(m) => (*m).destroy(ctx),
        }
    }
}

pub struct CausticMap {
    render_pass: vk::RenderPass,
    /// The same target kept, for the second and later batches of planes.
    load_pass: vk::RenderPass,
    /// Per object: the framebuffer over its caustic map (and depth texture, read-only,
    /// or the leaf keys).
    framebuffers: Vec<vk::Framebuffer>,
    /// With fitted planes, per object: per texel, the key of the leaf plane (and layer)
    /// that owns it, as depth, for the beams' depth test `==` (`fitted.rs`). Made
    /// whenever the planes are chosen, and kept with them.
    leaf_keys: Vec<Image>,
    /// With fitted planes, the pass that clears the caustic map over the leaf keys the
    /// last frame made (its planes are kept).
    keys_kept_pass: Option<vk::RenderPass>,
    /// Each water triangle's beam (`Beam` in `glsl/common.glsl`), bound in the frame's
    /// set, and the step that makes them.
    pub beams: Buffer,
    beams_pipeline: vk::Pipeline,
    method: MethodPass,
}

/// Bytes of one water triangle's `Beam`: three corners and three edge rays, as vec4.
const BEAM_BYTES: u64 = 6 * 16;

/// What a method records into: the caustic maps, opened per object.
struct Targets<'a> {
    map: &'a CausticMap,
    maps: &'a [GpuObjectMaps],
}

impl Targets<'_> {
    /// Opens object `o`'s caustic map: cleared by the first batch, kept by later ones.
    fn begin(&self, f: &FrameRecorder<'_>, o: usize, first_batch: bool) {
        let pass = if first_batch {
            self.map.render_pass
        } else {
            self.map.load_pass
        };
        self.open(f, o, pass);
    }

    /// Opens object `o`'s caustic map, cleared, with fitted planes: over leaf keys made
    /// anew (cleared) or, with `keys_kept`, those the last frame made.
    fn begin_fitted(&self, f: &FrameRecorder<'_>, o: usize, keys_kept: bool) {
        let pass = if keys_kept {
            self.map
                .keys_kept_pass
                .expect("a caustic map for fitted planes has the keys-kept pass")
        } else {
            self.map.render_pass
        };
        self.open(f, o, pass);
    }

    fn open(&self, f: &FrameRecorder<'_>, o: usize, pass: vk::RenderPass) {
        f.rec.begin_render_pass(
            pass,
            self.map.framebuffers[o],
            self.maps[o].extent(),
            &[Clear::Colour([0.0; 4]), Clear::DepthStencil(1.0, 0)],
        );
    }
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
        let stencil = SlabTest::of(ctx) == SlabTest::Stencil;
        let depth_format = GpuObjectMaps::depth_format(ctx)?;
        let fitted = settings.method == Method::Planes && settings.fitted.is_some();
        let with_depth = (stencil && !fitted) || settings.method == Method::ImageSpace;
        let read_only = vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL;
        let attached = vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
        let mut leaf_keys = Guard::new(Vec::new(), |keys: Vec<Image>| {
            keys.into_iter().for_each(|i| ctx.destroy_image(i))
        });
        if fitted && !maps.is_empty() {
            let format = ctx.pick_format(
                &[fitted::LEAF_KEY_FORMAT],
                vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT,
                "the fitted planes' leaf keys",
            )?;
            for m in maps {
                leaf_keys.push(ctx.create_image(
                    ImageDesc::depth_attachment(format, m.extent()),
                    &format!("{}: caustic map: leaf keys", m.name),
                )?);
            }
        }
        // `clear_keys`: with fitted planes, whether the pass clears the leaf keys (to
        // make them anew) or loads the last frame's.
        let pass = |clear: bool, clear_keys: bool, name: &str| -> vk::Result<_> {
            let render_pass = ctx.create_render_pass(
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
                // Fitted planes: the leaf keys (no surface: the clear value 1, which no
                // key takes), stored for the frames that keep the planes.
                if fitted {
                    Some(AttachmentDesc {
                        format: fitted::LEAF_KEY_FORMAT,
                        clear: clear_keys,
                        store: true,
                        initial: if clear_keys {
                            vk::ImageLayout::UNDEFINED
                        } else {
                            attached
                        },
                        layout: attached,
                        final_layout: attached,
                    })
                } else {
                    with_depth.then_some(AttachmentDesc {
                        format: depth_format,
                        clear: false,
                        store: true,
                        initial: read_only,
                        layout: read_only,
                        final_layout: read_only,
                    })
                },
                name,
            )?;
            Ok(Guard::new(render_pass, move |rp| {
                ctx.destroy_render_pass(rp)
            }))
        };
        let beams = ctx.create_buffer(
            BEAM_BYTES * settings.water_triangles(),
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::GpuOnly,
            "caustic map: beams",
        )?;
        let beams = Guard::new(beams, |b| ctx.destroy_buffer(b));
        let beams_pipeline = ctx.create_compute_pipeline(
            &layout.spirv("water_beams.comp"),
            layout.pipeline,
            "caustic map: beams",
        )?;
        let beams_pipeline = Guard::new(beams_pipeline, |p| ctx.destroy_pipeline(p));
        let render_pass = pass(true, true, "caustic map: render pass")?;
        let load_pass = pass(false, true, "caustic map: render pass, later batches")?;
        let keys_kept_pass = match fitted {
            true => Some(pass(
                true,
                false,
                "caustic map: render pass, leaf keys kept",
            )?),
            false => None,
        };
        let method =
            match settings.method {
                Method::Planes if fitted => MethodPass::Fitted(Box::new(
                    fitted::FittedPlanes::new(ctx, layout, *render_pass, settings, plan)?,
                )),
                Method::Planes => MethodPass::Planes(Box::new(planes::Planes::new(
                    ctx,
                    layout,
                    *render_pass,
                    stencil,
                    plan,
                )?)),
                Method::ImageSpace => MethodPass::ImageSpace(Box::new(
                    image_space::ImageSpace::new(ctx, layout, *render_pass, plan, settings)?,
                )),
            };
        let method = Guard::new(method, |m| m.destroy(ctx));
        let framebuffers = GpuObjectMaps::framebuffers(
            ctx,
            *render_pass,
            maps,
            Self::NAME,
            |o, m| match leaf_keys.get(o) {
                Some(keys) => vec![m.caustic.view, keys.view],
                None if with_depth => vec![m.caustic.view, m.depth.view],
                None => vec![m.caustic.view],
            },
        )?;
        Ok(Self {
            render_pass: render_pass.keep(),
            load_pass: load_pass.keep(),
            framebuffers,
            leaf_keys: leaf_keys.keep(),
            keys_kept_pass: keys_kept_pass.map(Guard::keep),
            beams: beams.keep(),
            beams_pipeline: beams_pipeline.keep(),
            method: method.keep(),
        })
    }

    /// How the method's buffer is split into batches.
    pub fn plan(&self) -> BufferPlan {
        match &self.method {
            MethodPass::Planes(m) => m.plan,
            MethodPass::Fitted(m) => m.plan,
            MethodPass::ImageSpace(m) => m.plan,
        }
    }

    /// With fitted planes, the planes each object had in the last frame rendered
    /// (`names` in object order; the device must be idle).
    pub fn fitted_planes(
        &self,
        ctx: &Context,
        names: &[String],
        texture_size: u32,
    ) -> Option<vk::Result<Vec<ObjectPlanes>>> {
        match &self.method {
            MethodPass::Fitted(m) => Some(m.read(ctx, names, texture_size)),
            MethodPass::ImageSpace(m) => m.read(ctx, names, texture_size),
            MethodPass::Planes(_) => None,
        }
    }

    /// Reads every object's depth texture (and the water), writes its caustic map.
    /// With `keep_planes`, the depth textures are the last frame's: so are the slab
    /// tiles or the fitted planes built from them.
    pub fn record(&self, f: &mut FrameRecorder<'_>, maps: &[GpuObjectMaps], keep_planes: bool) {
        self.record_beams(f);
        let targets = Targets { map: self, maps };
        match &self.method {
            MethodPass::Planes(m) => m.record(f, &targets, keep_planes),
            MethodPass::Fitted(m) => m.record(f, &targets, keep_planes),
            MethodPass::ImageSpace(m) => m.record(f, &targets, keep_planes),
        }
    }

    /// Every water triangle's beam, for the method's compute and vertex shaders.
    fn record_beams(&self, f: &mut FrameRecorder<'_>) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        // The previous frame's steps have read the beams before they are made again.
        f.rec.memory_barrier(
            S::COMPUTE_SHADER | S::VERTEX_SHADER,
            A::SHADER_READ,
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
        );
        f.begin(&format!("{}: beams", Self::NAME), f.info.fine);
        let (x, y) = groups_2d(f.limits(), f.info.water_triangles.div_ceil(64));
        f.bind_compute(self.beams_pipeline, 0);
        f.rec.dispatch(x, y);
        f.end();
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::COMPUTE_SHADER | S::VERTEX_SHADER,
            A::SHADER_READ,
        );
    }

    pub fn destroy(self, ctx: &Context) {
        ctx.destroy_pipeline(self.beams_pipeline);
        ctx.destroy_buffer(self.beams);
        for fb in self.framebuffers {
            ctx.destroy_framebuffer(fb);
        }
        self.method.destroy(ctx);
        for keys in self.leaf_keys {
            ctx.destroy_image(keys);
        }
        if let Some(pass) = self.keys_kept_pass {
            ctx.destroy_render_pass(pass);
        }
        ctx.destroy_render_pass(self.load_pass);
        ctx.destroy_render_pass(self.render_pass);
    }
}
