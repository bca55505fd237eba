//! How passes record a frame: the frame's shared bindings ([`Layout`]), a pass's own
//! bindings ([`PassSet`]), the [`FrameRecorder`] that binds them and opens labelled,
//! timed scopes, and the timings those scopes give ([`FrameTimings`]).

use crate::gpu_shared::binding;
use crate::scene::MAX_OBJECTS;
use crate::shader_compiler::ShaderSet;
use crate::vk::{self, Buffer, Context, DescriptorWrite, Guard, Recorder, TimestampPool};

use super::MAX_PLANES;
use super::camera::CameraPass;
use super::caustic_map::{self, CausticMap};
use super::composite::Composite;
use super::light_visibility::LightVisibility;
use super::object_textures::ObjectTextures;
use super::reflection::Reflection;

/// The bindings every pass shares (one descriptor set per frame in flight), the
/// pipeline layout built on them, and the shaders the passes build their pipelines from.
pub struct Layout {
    pub(super) set_layout: vk::DescriptorSetLayout,
    pub(super) pool: vk::DescriptorPool,
    pub pipeline: vk::PipelineLayout,
    pub(super) shaders: ShaderSet,
}

impl Layout {
    /// The SPIR-V of shader `name` (as `src/shader_sources.rs` names it).
    pub fn spirv(&self, name: &str) -> Vec<u32> {
        self.shaders.get(name)
    }
}

/// Frames the CPU may record ahead of the GPU.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// The frame's bindings: descriptor type and count, at index `binding::*`.
pub(super) const BINDINGS: [(vk::DescriptorType, u32); binding::COUNT] = {
    use vk::DescriptorType as D;
    let per_object = MAX_OBJECTS as u32;
    let mut all = [(D::STORAGE_BUFFER, 1); binding::COUNT];
    all[binding::FRAME as usize] = (D::UNIFORM_BUFFER, 1);
    all[binding::OBJECTS as usize] = (D::UNIFORM_BUFFER, 1);
    all[binding::DEPTH_TEXTURES as usize] = (D::COMBINED_IMAGE_SAMPLER, per_object);
    all[binding::DIFFUSE_MAPS as usize] = (D::COMBINED_IMAGE_SAMPLER, per_object);
    all[binding::CAUSTIC_MAPS as usize] = (D::COMBINED_IMAGE_SAMPLER, per_object);
    all[binding::WATER_SURFACE as usize] = (D::STORAGE_IMAGE, 2);
    all
};

/// Per-frame values every pass's recording needs.
pub struct FrameInfo<'a> {
    pub names: &'a [String],
    pub planes: u32,
    pub water_vertices: u32,
    pub water_triangles: u32,
    pub sky: [f32; 4],
    /// Time every object and batch of planes, not only the passes.
    pub fine: bool,
}

/// What a pass records a frame with: the command buffer, the frame's bindings, and the
/// scopes that label (and time) its work.
pub struct FrameRecorder<'a> {
    pub rec: Recorder<'a>,
    pub info: &'a FrameInfo<'a>,
    pub(super) layout: vk::PipelineLayout,
    pub(super) set: vk::DescriptorSet,
    pub(super) scopes: &'a mut TimestampPool,
}

impl FrameRecorder<'_> {
    /// Opens a labelled scope, in its pass's colour; `timed` also brackets it with
    /// timestamps.
    pub fn begin(&mut self, name: &str, timed: bool) {
        let colour = label_colour(name);
        self.scopes
            .begin(self.rec.ctx, self.rec.cmd, name, colour, timed);
    }

    pub fn end(&mut self) {
        self.scopes.end(self.rec.ctx, self.rec.cmd);
    }

    /// The device's limits, which dispatches stay within.
    pub fn limits(&self) -> &vk::Limits {
        &self.rec.ctx.info.limits
    }

    /// Binds a compute `pipeline` with the frame's bindings for object `object`.
    pub fn bind_compute(&self, pipeline: vk::Pipeline, object: u32) {
        self.bind_compute_indices(pipeline, [object, 0, 0, 0]);
    }

    /// Binds `pipeline` with the frame's bindings and selects object `object`, plane `plane`.
    pub fn bind(&self, pipeline: vk::Pipeline, object: u32, plane: u32) {
        self.bind_indices(pipeline, [object, plane, 0, 0]);
    }

    /// Binds a compute `pipeline` with the frame's bindings and all four push-constant
    /// indices.
    pub fn bind_compute_indices(&self, pipeline: vk::Pipeline, indices: [u32; 4]) {
        self.rec
            .bind_compute_pipeline(pipeline, self.layout, &[self.set]);
        self.rec.push_constants(self.layout, &indices);
    }

    /// Binds `pipeline` with the frame's bindings and all four push-constant indices.
    pub fn bind_indices(&self, pipeline: vk::Pipeline, indices: [u32; 4]) {
        self.rec.bind_pipeline(pipeline, self.layout, &[self.set]);
        self.rec.push_constants(self.layout, &indices);
    }

    /// Binds a compute `pipeline` built on `pass`'s layout: the frame's bindings (set 0),
    /// the pass's own (set 1), and all four push-constant indices.
    pub fn bind_compute_with(&self, pass: &PassSet, pipeline: vk::Pipeline, indices: [u32; 4]) {
        self.rec
            .bind_compute_pipeline(pipeline, pass.pipeline, &[self.set, pass.set]);
        self.rec.push_constants(pass.pipeline, &indices);
    }

    /// New push-constant indices for the pipeline bound last with `pass`'s layout.
    pub fn push_with(&self, pass: &PassSet, indices: [u32; 4]) {
        self.rec.push_constants(pass.pipeline, &indices);
    }

    /// As [`FrameRecorder::bind_compute_with`], for a graphics `pipeline`.
    pub fn bind_with(&self, pass: &PassSet, pipeline: vk::Pipeline, indices: [u32; 4]) {
        self.rec
            .bind_pipeline(pipeline, pass.pipeline, &[self.set, pass.set]);
        self.rec.push_constants(pass.pipeline, &indices);
    }
}

/// Storage buffers a pass owns and binds as set 1 beside the frame's set 0, and the
/// pipeline layout its pipelines are built on. The buffers are written by the GPU and
/// read within the frame, so one set serves every frame in flight.
pub struct PassSet {
    set_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
    pub pipeline: vk::PipelineLayout,
}

impl PassSet {
    /// A set binding `buffers` as storage buffers 0, 1, ... (`PASS_SET` in the shaders).
    pub fn new(
        ctx: &Context,
        layout: &Layout,
        buffers: &[&Buffer],
        name: &str,
    ) -> vk::Result<Self> {
        let bindings = vec![(vk::DescriptorType::STORAGE_BUFFER, 1); buffers.len()];
        let set_layout = ctx.create_descriptor_set_layout(&bindings, name)?;
        let set_layout = Guard::new(set_layout, |l| ctx.destroy_descriptor_set_layout(l));
        let (pool, sets) = ctx.create_descriptor_sets(*set_layout, &bindings, 1, name)?;
        let pool = Guard::new(pool, |p| ctx.destroy_descriptor_pool(p));
        let pipeline = ctx.create_pipeline_layout(
            &[layout.set_layout, *set_layout],
            PUSH_CONSTANT_BYTES,
            &format!("{name}: pipeline layout"),
        )?;
        let pipeline = Guard::new(pipeline, |p| ctx.destroy_pipeline_layout(p));
        let set = sets[0];
        let writes: Vec<_> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| DescriptorWrite::Storage(i as u32, b))
            .collect();
        ctx.write_descriptors(set, &writes);
        Ok(Self {
            set_layout: set_layout.keep(),
            pool: pool.keep(),
            set,
            pipeline: pipeline.keep(),
        })
    }

    pub fn destroy(self, ctx: &Context) {
        ctx.destroy_pipeline_layout(self.pipeline);
        ctx.destroy_descriptor_pool(self.pool);
        ctx.destroy_descriptor_set_layout(self.set_layout);
    }
}

/// Bytes of push constants: four indices (glsl/common.glsl's `Push` block).
pub(super) const PUSH_CONSTANT_BYTES: u32 = 16;

/// GPU milliseconds of each timed scope of one frame: `frame`, then the five passes,
/// then (with `fine`) objects and batches of planes, named `pass: object: planes a-b`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameTimings {
    pub time: f32,
    pub scopes: Vec<(String, f64)>,
}

impl FrameTimings {
    /// The whole frame on the GPU.
    pub fn frame_ms(&self) -> f64 {
        self.get("frame").unwrap_or_default()
    }

    pub fn get(&self, scope: &str) -> Option<f64> {
        self.scopes.iter().find(|s| s.0 == scope).map(|s| s.1)
    }

    /// The passes, in order.
    pub fn passes(&self) -> Vec<(String, f64)> {
        PASSES
            .iter()
            .map(|p| (p.to_string(), self.get(p).unwrap_or_default()))
            .collect()
    }
}

/// The frame's passes, in its order, as scopes and labels name them: the paper's steps
/// (step 3, eq. 4, runs inside the camera pass), light visibility and reflection.
pub const PASSES: [&str; 5] = [
    ObjectTextures::NAME,
    LightVisibility::NAME,
    CausticMap::NAME,
    Reflection::NAME,
    CameraPass::NAME,
];

/// Each step's label colour, so that the passes are easy to tell apart in RenderDoc.
const PASS_COLOURS: [[f32; 4]; PASSES.len()] = [
    [0.2, 0.6, 1.0, 1.0],
    [0.45, 0.3, 0.8, 1.0],
    [1.0, 0.85, 0.2, 1.0],
    [0.3, 0.85, 0.85, 1.0],
    [0.9, 0.4, 0.8, 1.0],
];

/// The composite's label colour (it runs outside the frame, when the shaded maps are read
/// back).
const COMPOSITE_COLOUR: [f32; 4] = [0.4, 0.9, 0.4, 1.0];

/// The colour of a scope: its pass's (the name's part before the first `:`), or grey.
fn label_colour(scope: &str) -> [f32; 4] {
    let pass = scope.split(':').next().unwrap_or(scope);
    if pass == Composite::NAME {
        return COMPOSITE_COLOUR;
    }
    PASSES
        .iter()
        .position(|p| *p == pass)
        .map_or([0.7, 0.7, 0.7, 1.0], |i| PASS_COLOURS[i])
}

/// Timed scopes a frame may open: the frame, the passes, per object one scope in each
/// pass plus one per batch of planes, the light visibility's three shared steps, and
/// the reflection's three steps and the camera pass's sky.
pub(super) fn timestamp_scopes() -> u32 {
    let batches = MAX_PLANES.div_ceil(caustic_map::PLANE_BATCH);
    1 + PASSES.len() as u32 + MAX_OBJECTS as u32 * (5 + batches) + 3 + 3 + 4
}
