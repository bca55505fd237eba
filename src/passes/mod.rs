//! The paper's four steps, one module each, and the [`Renderer`] that runs them.
//!
//! `Renderer::record_frame` shows a frame in order:
//! 1. [`object_textures`]: depth texture and diffuse map of every object;
//! 2. [`caustic_map`]: beams of every water triangle through every reference plane (or,
//!    with [`Method::ImageSpace`], to where their light rays meet the depth texture);
//! 3. [`composite`]: eq. 4 into each object's shaded map;
//! 4. [`camera`]: the eye's view through the water.
//!
//! Every texture is rebuilt every frame, as in the paper; the water mesh is evaluated on
//! the CPU each frame and written to a host-visible buffer the passes read. All passes
//! share one descriptor set (see `glsl/common.glsl` for its bindings).

pub mod camera;
pub mod caustic_map;
pub mod composite;
pub mod debug_view;
pub mod object_maps;
pub mod object_textures;
pub mod ripples;

use bytemuck::{Pod, Zeroable};
use glam::{Vec3, Vec4};

use crate::gpu_shared::{WATER_VERTEX_BYTES, binding};
use crate::optics::{self, TextureFrame};
use crate::scene::{MAX_OBJECTS, Mesh, Scene};
use crate::shader_compiler::ShaderSet;
use crate::vk::{
    self, Buffer, Context, DescriptorWrite, Guard, MemoryLocation, Recorder, TimestampPool,
};

use camera::CameraPass;
use caustic_map::CausticMap;
use composite::Composite;
use debug_view::DebugView;
use object_maps::GpuObjectMaps;
use object_textures::ObjectTextures;
use ripples::Ripples;

/// Most reference planes: the slab index must fit the 8-bit stencil.
pub use crate::gpu_shared::MAX_PLANES;

/// How the caustic pass tests a fragment against its plane's slab (DESIGN: a fragment
/// is kept where the depth texture's value lies in plane k's slab).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SlabTest {
    /// The object pass writes each texel's slab index into stencil
    /// (`VK_EXT_shader_stencil_export`), and the caustic pass draws plane k with
    /// stencil test `== k`: rejected fragments never reach the fragment shader.
    Stencil,
    /// The caustic fragment shader reads the depth texture and discards (the paper's
    /// formulation), for devices without stencil export.
    Discard,
}

impl SlabTest {
    /// The slab test a context runs: the stencil test where it enabled stencil export.
    pub fn of(ctx: &Context) -> Self {
        if ctx.info.stencil_export {
            SlabTest::Stencil
        } else {
            SlabTest::Discard
        }
    }

    /// What a context must enable for `test` ([`vk::ContextDesc::stencil_export`]);
    /// `None` leaves the choice to the device.
    pub fn stencil_export(test: Option<SlabTest>) -> Option<bool> {
        test.map(|t| t == SlabTest::Stencil)
    }
}

/// How the caustic map finds where each beam lands (see [`caustic_map`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The paper's: every beam meets every reference plane; a plane keeps the fragments
    /// whose depth lies in its slab.
    #[default]
    Planes,
    /// Image-space caustic mapping (Shah et al., Wallace): every water vertex's light ray
    /// is marched through the depth texture to the surface it meets first, and each water
    /// triangle is drawn at its vertices' hit points.
    ImageSpace,
}

impl Method {
    pub const ALL: [Method; 2] = [Method::Planes, Method::ImageSpace];

    /// The name the command line and the results files use.
    pub fn name(self) -> &'static str {
        match self {
            Method::Planes => "planes",
            Method::ImageSpace => "image-space",
        }
    }

    /// The other method (the viewer's M key).
    pub fn other(self) -> Method {
        match self {
            Method::Planes => Method::ImageSpace,
            Method::ImageSpace => Method::Planes,
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown method {s:?}: expected planes or image-space"))
    }
}

/// What a frame is rendered with, apart from the scene.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Settings {
    /// How the caustic map is made.
    pub method: Method,
    /// Number of reference planes `N` per object (with [`Method::ImageSpace`]: samples of
    /// each light ray's march, at the planes' depths).
    pub planes: u32,
    /// Output width and height.
    pub size: [u32; 2],
    /// Width and height of every object texture.
    pub texture_size: u32,
    /// Water vertices per side.
    pub water_grid: u32,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            method: Method::Planes,
            planes: 16,
            size: [512, 512],
            texture_size: 512,
            water_grid: 128,
        }
    }
}

impl Settings {
    pub fn validate(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            (1..=MAX_PLANES).contains(&self.planes),
            "the number of reference planes must be within 1..={MAX_PLANES}, got {}",
            self.planes
        );
        anyhow::ensure!(
            self.size.iter().all(|s| (1..=8192).contains(s)),
            "the output size must be within 1..=8192 per side"
        );
        anyhow::ensure!(
            (8..=8192).contains(&self.texture_size),
            "the texture size must be within 8..=8192"
        );
        anyhow::ensure!(
            (2..=2048).contains(&self.water_grid),
            "the water grid must be within 2..=2048 vertices per side"
        );
        Ok(())
    }
}

/// The bindings every pass shares (one descriptor set per frame in flight), the
/// pipeline layout built on them, and the shaders the passes build their pipelines from.
pub struct Layout {
    set_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    pub pipeline: vk::PipelineLayout,
    shaders: ShaderSet,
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
const BINDINGS: [(vk::DescriptorType, u32); binding::COUNT] = {
    use vk::DescriptorType as D;
    let per_object = MAX_OBJECTS as u32;
    let mut all = [(D::STORAGE_BUFFER, 1); binding::COUNT];
    all[binding::FRAME as usize] = (D::UNIFORM_BUFFER, 1);
    all[binding::DEPTH_TEXTURES as usize] = (D::COMBINED_IMAGE_SAMPLER, per_object);
    all[binding::DIFFUSE_MAPS as usize] = (D::COMBINED_IMAGE_SAMPLER, per_object);
    all[binding::CAUSTIC_MAPS as usize] = (D::COMBINED_IMAGE_SAMPLER, per_object);
    all[binding::SHADED_MAPS as usize] = (D::COMBINED_IMAGE_SAMPLER, per_object);
    all
};

/// A mesh on the GPU: interleaved vertices and 32-bit indices.
pub struct GpuMesh {
    pub vertices: Buffer,
    pub indices: Buffer,
    pub index_count: u32,
}

impl GpuMesh {
    /// Object meshes: position and normal, three floats each.
    pub const VERTEX_INPUT: vk::VertexInput = (
        24,
        &[
            (0, vk::Format::R32G32B32_SFLOAT, 0),
            (1, vk::Format::R32G32B32_SFLOAT, 12),
        ],
    );

    fn new(ctx: &Context, mesh: &Mesh, name: &str) -> vk::Result<Self> {
        let vertices: Vec<[f32; 6]> = mesh
            .positions
            .iter()
            .zip(&mesh.normals)
            .map(|(p, n)| [p.x, p.y, p.z, n.x, n.y, n.z])
            .collect();
        let buffer = |data: &[u8], usage, what: &str| -> vk::Result<_> {
            let buffer = ctx.create_buffer_with_data(data, usage, &format!("{name}: {what}"))?;
            Ok(Guard::new(buffer, move |b| ctx.destroy_buffer(b)))
        };
        let vertices = buffer(
            bytemuck::cast_slice(&vertices),
            vk::BufferUsageFlags::VERTEX_BUFFER,
            "vertices",
        )?;
        let indices = buffer(
            bytemuck::cast_slice(&mesh.indices),
            vk::BufferUsageFlags::INDEX_BUFFER,
            "indices",
        )?;
        Ok(Self {
            vertices: vertices.keep(),
            indices: indices.keep(),
            index_count: mesh.indices.len() as u32,
        })
    }

    fn destroy(self, ctx: &Context) {
        ctx.destroy_buffer(self.indices);
        ctx.destroy_buffer(self.vertices);
    }
}

/// Water vertices: position and normal as `vec4`s, shared with the caustic pass's
/// storage-buffer reads.
pub const WATER_VERTEX_INPUT: vk::VertexInput = (
    32,
    &[
        (0, vk::Format::R32G32B32A32_SFLOAT, 0),
        (1, vk::Format::R32G32B32A32_SFLOAT, 16),
    ],
);

/// Steps of the picture the viewer turns on and off.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Toggles {
    /// Off: the composite lights objects as flat water would, evenly (`glsl/composite.frag`).
    pub caustics: bool,
    /// Off: eye rays go straight through the water surface.
    pub refraction: bool,
    /// A wireframe of the water surface over the frame, where the device draws lines
    /// (`fillModeNonSolid`).
    pub wireframe: bool,
}

impl Default for Toggles {
    fn default() -> Self {
        Self {
            caustics: true,
            refraction: true,
            wireframe: false,
        }
    }
}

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
    layout: vk::PipelineLayout,
    set: vk::DescriptorSet,
    scopes: &'a mut TimestampPool,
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
const PUSH_CONSTANT_BYTES: u32 = 16;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FrameUniforms {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    light: [f32; 4],
    t_mean: [f32; 4],
    water: [f32; 4],
    sky: [f32; 4],
    deep: [f32; 4],
    counts: [u32; 4],
    toggles: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GpuObjectFrame {
    a: [f32; 4],
    b: [f32; 4],
    v: [f32; 4],
    extent: [f32; 4],
    albedo: [f32; 4],
    tiles: [f32; 4],
    grout: [f32; 4],
}

// The blocks as `glsl/common.glsl` lays them out (std140 `Frame`, std430 `ObjectFrame`):
// vec4s and a mat4 only, so each field sits at 16 bytes times its index.
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<FrameUniforms>() == 192);
    assert!(offset_of!(FrameUniforms, eye) == 64);
    assert!(offset_of!(FrameUniforms, light) == 80);
    assert!(offset_of!(FrameUniforms, t_mean) == 96);
    assert!(offset_of!(FrameUniforms, water) == 112);
    assert!(offset_of!(FrameUniforms, sky) == 128);
    assert!(offset_of!(FrameUniforms, deep) == 144);
    assert!(offset_of!(FrameUniforms, counts) == 160);
    assert!(offset_of!(FrameUniforms, toggles) == 176);
    assert!(size_of::<GpuObjectFrame>() == 7 * 16);
    assert!(offset_of!(GpuObjectFrame, extent) == 48);
    assert!(offset_of!(GpuObjectFrame, grout) == 96);
    assert!(size_of::<[f32; 8]>() as u64 == WATER_VERTEX_BYTES);
};

/// Display exposure of the tone map `1 - exp(-exposure x)`.
const EXPOSURE: f32 = 1.0;

/// One frame's inputs, computed on the CPU: what `export` writes and tests inspect.
pub struct FrameInputs {
    pub time: f32,
    pub water: Mesh,
    /// Per water vertex, 1 where the sun reaches it and 0 in a crest's shadow.
    pub sunlit: Vec<f32>,
    pub frames: Vec<TextureFrame>,
}

impl FrameInputs {
    pub fn new(scene: &Scene, settings: &Settings, time: f32) -> Self {
        let eye = scene.camera(settings.size[0], settings.size[1]).eye;
        let eta = scene.desc.water.eta;
        let water = scene.surface.mesh(settings.water_grid, time);
        Self {
            time,
            sunlit: scene.surface.sunlit(&water, scene.light_dir(), time),
            water,
            frames: scene
                .objects
                .iter()
                .map(|o| {
                    let clip = scene.surface.highest() + optics::WATER_CONTACT;
                    TextureFrame::of_mesh(eye, &o.mesh, clip, eta)
                })
                .collect(),
        }
    }
}

/// GPU milliseconds of each timed scope of one frame: `frame`, then the four passes,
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

    /// The four steps of the paper, in order.
    pub fn passes(&self) -> Vec<(String, f64)> {
        PASSES
            .iter()
            .map(|p| (p.to_string(), self.get(p).unwrap_or_default()))
            .collect()
    }
}

/// The paper's steps, as scopes and labels name them.
pub const PASSES: [&str; 4] = [
    ObjectTextures::NAME,
    CausticMap::NAME,
    Composite::NAME,
    CameraPass::NAME,
];

/// Each step's label colour, so that the passes are easy to tell apart in RenderDoc.
const PASS_COLOURS: [[f32; 4]; 4] = [
    [0.2, 0.6, 1.0, 1.0],
    [1.0, 0.85, 0.2, 1.0],
    [0.4, 0.9, 0.4, 1.0],
    [0.9, 0.4, 0.8, 1.0],
];

/// The colour of a scope: its pass's (the name's part before the first `:`), or grey.
fn label_colour(scope: &str) -> [f32; 4] {
    let pass = scope.split(':').next().unwrap_or(scope);
    PASSES
        .iter()
        .position(|p| *p == pass)
        .map_or([0.7, 0.7, 0.7, 1.0], |i| PASS_COLOURS[i])
}

/// What one frame in flight owns: its commands, its fence, its timestamps, and the
/// host-written buffers the CPU fills while the GPU still renders the other frame.
struct FrameSlot {
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    timestamps: TimestampPool,
    uniforms: Buffer,
    object_frames: Buffer,
    water_vertices: Buffer,
    set: vk::DescriptorSet,
    /// Scene time of the frame it holds, while that frame is on the GPU.
    pending: Option<f32>,
}

impl FrameSlot {
    /// Destroys what the slot owns, in reverse order of creation; its set goes with the
    /// renderer's pool.
    fn destroy(self, ctx: &Context) {
        ctx.destroy_buffer(self.water_vertices);
        ctx.destroy_buffer(self.object_frames);
        ctx.destroy_buffer(self.uniforms);
        self.timestamps.destroy(ctx);
        ctx.destroy_fence(self.fence);
        ctx.free_command_buffer(self.cmd);
    }
}

/// Every pass and the buffers they share, for one scene and one set of settings.
pub struct Renderer {
    pub settings: Settings,
    /// Time every object and batch of planes too (see [`FrameTimings`]).
    pub fine_timestamps: bool,
    /// Draw this object texture over the frame instead of the eye's view.
    pub debug_view: Option<DebugView>,
    /// What the viewer turns on and off; `render` keeps the defaults.
    pub toggles: Toggles,
    layout: Layout,
    nearest: vk::Sampler,
    linear: vk::Sampler,
    water_indices: Buffer,
    water_index_count: u32,
    meshes: Vec<GpuMesh>,
    /// Every object's depth texture, diffuse, caustic and shaded maps.
    maps: Vec<GpuObjectMaps>,
    pub object_textures: ObjectTextures,
    pub caustic_map: CausticMap,
    pub composite: Composite,
    pub camera: CameraPass,
    /// Clicked ripples on the water, stepped on the GPU (see [`ripples`]).
    pub ripples: Ripples,
    slots: Vec<FrameSlot>,
    next_slot: usize,
    names: Vec<String>,
    /// What the per-object textures bind in a scene with no objects.
    placeholder: Option<vk::Image>,
}

pub(crate) fn spirv(bytes: &[u8]) -> Vec<u32> {
    ash::util::read_spv(&mut std::io::Cursor::new(bytes)).expect("build.rs emits valid SPIR-V")
}

/// Timed scopes a frame may open: the frame, four passes, and per object one scope in
/// each pass plus one per batch of planes.
fn timestamp_scopes() -> u32 {
    let batches = MAX_PLANES.div_ceil(caustic_map::PLANE_BATCH);
    1 + PASSES.len() as u32 + MAX_OBJECTS as u32 * (4 + batches) + 3
}

/// Checks the sizes `settings` ask for against the device's limits (the method's
/// buffers are checked by [`caustic_map::plan_buffers`], which splits them first).
pub fn check_limits(limits: &vk::Limits, settings: &Settings) -> anyhow::Result<()> {
    let max = limits.max_image_dimension_2d;
    anyhow::ensure!(
        settings.size.iter().all(|s| *s <= max),
        "the output size {}x{} exceeds this device's largest image side (maxImageDimension2D {max}): lower --size",
        settings.size[0],
        settings.size[1]
    );
    anyhow::ensure!(
        settings.texture_size <= max,
        "the texture size {} exceeds this device's largest image side (maxImageDimension2D {max}): lower --texture-size",
        settings.texture_size
    );
    // The push constants: four indices (glsl/common.glsl's Push block).
    anyhow::ensure!(
        limits.max_push_constants_size >= 16,
        "this device allows {} bytes of push constants; the renderer needs 16",
        limits.max_push_constants_size
    );
    let water_bytes = (settings.water_grid as u64).pow(2) * WATER_VERTEX_BYTES;
    anyhow::ensure!(
        water_bytes <= limits.max_storage_buffer(),
        "the water grid {} needs {} MiB of water vertices, more than this device's storage buffers hold ({} MiB): lower --water-grid",
        settings.water_grid,
        water_bytes >> 20,
        limits.max_storage_buffer() >> 20
    );
    Ok(())
}

impl Renderer {
    pub fn new(ctx: &Context, scene: &Scene, settings: Settings) -> anyhow::Result<Self> {
        Self::with_shaders(ctx, scene, settings, &ShaderSet::built_in())
    }

    /// As [`Renderer::new`], with pipelines built from `shaders` (the viewer's hot reload).
    pub fn with_shaders(
        ctx: &Context,
        scene: &Scene,
        settings: Settings,
        shaders: &ShaderSet,
    ) -> anyhow::Result<Self> {
        settings.validate()?;
        // Checked before anything is created, so that a refusal leaves nothing behind.
        check_limits(&ctx.info.limits, &settings)?;
        let plan = caustic_map::plan_buffers(&ctx.info.limits, scene.objects.len(), &settings)?;
        let names: Vec<String> = scene.objects.iter().map(|o| o.name.clone()).collect();
        // Each object is guarded as it is made, so that a failure part way destroys what
        // was made so far, in reverse order.
        let set_layout = ctx.create_descriptor_set_layout(&BINDINGS, "frame bindings")?;
        let set_layout = Guard::new(set_layout, |l| ctx.destroy_descriptor_set_layout(l));
        let (pool, sets) = ctx.create_descriptor_sets(
            *set_layout,
            &BINDINGS,
            FRAMES_IN_FLIGHT as u32,
            "frame bindings",
        )?;
        let pool = Guard::new(pool, |p| ctx.destroy_descriptor_pool(p));
        let pipeline = ctx.create_pipeline_layout(
            &[*set_layout],
            PUSH_CONSTANT_BYTES,
            "frame pipeline layout",
        )?;
        let pipeline = Guard::new(pipeline, |p| ctx.destroy_pipeline_layout(p));
        // The passes' view of the layout; the guards above still own its handles.
        let layout = Layout {
            set_layout: *set_layout,
            pool: *pool,
            pipeline: *pipeline,
            shaders: shaders.clone(),
        };
        let sampler = |filter, name: &str| -> vk::Result<_> {
            let sampler = ctx.create_sampler(filter, name)?;
            Ok(Guard::new(sampler, move |s| ctx.destroy_sampler(s)))
        };
        let nearest = sampler(vk::Filter::NEAREST, "nearest sampler (depth textures)")?;
        let linear = sampler(vk::Filter::LINEAR, "linear sampler (maps)")?;

        let water_mesh = scene.surface.mesh(settings.water_grid, 0.0);
        let water_indices = ctx.create_buffer_with_data(
            bytemuck::cast_slice(&water_mesh.indices),
            vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER,
            "water surface: indices",
        )?;
        let water_indices = Guard::new(water_indices, |b| ctx.destroy_buffer(b));
        let mut meshes = Guard::new(
            Vec::with_capacity(scene.objects.len()),
            |meshes: Vec<GpuMesh>| meshes.into_iter().rev().for_each(|m| m.destroy(ctx)),
        );
        for o in &scene.objects {
            meshes.push(GpuMesh::new(ctx, &o.mesh, &o.name)?);
        }

        let maps = GpuObjectMaps::create_all(ctx, &names, settings.texture_size)?;
        let maps = Guard::new(maps, |maps| {
            maps.into_iter().rev().for_each(|m| m.destroy(ctx))
        });
        let object_textures = ObjectTextures::new(ctx, &layout, &maps)?;
        let object_textures = Guard::new(object_textures, |p| p.destroy(ctx));
        let caustic_map = CausticMap::new(ctx, &layout, &maps, &settings, plan)?;
        let caustic_map = Guard::new(caustic_map, |p| p.destroy(ctx));
        let composite = Composite::new(ctx, &layout, &maps)?;
        let composite = Guard::new(composite, |p| p.destroy(ctx));
        let camera = CameraPass::new(ctx, &layout, settings.size)?;
        let camera = Guard::new(camera, |p| p.destroy(ctx));
        let ripples = Ripples::new(ctx, &layout, settings.water_grid)?;
        let ripples = Guard::new(ripples, |p| p.destroy(ctx));
        let placeholder = if names.is_empty() {
            Some(ctx.create_placeholder_texture("no objects: placeholder texture")?)
        } else {
            None
        };
        let placeholder = Guard::new(placeholder, |p| {
            if let Some(p) = p {
                ctx.destroy_image(p);
            }
        });

        let mut slots = Guard::new(
            Vec::with_capacity(FRAMES_IN_FLIGHT),
            |slots: Vec<FrameSlot>| slots.into_iter().rev().for_each(|s| s.destroy(ctx)),
        );
        for (i, set) in sets.into_iter().enumerate() {
            let host = MemoryLocation::CpuToGpu;
            let cmd = ctx.allocate_command_buffer(&format!("frame {i}: commands"))?;
            let cmd = Guard::new(cmd, |c| ctx.free_command_buffer(c));
            let fence = ctx.create_fence(&format!("frame {i}: fence"))?;
            let fence = Guard::new(fence, |f| ctx.destroy_fence(f));
            let timestamps =
                TimestampPool::new(ctx, timestamp_scopes(), &format!("frame {i}: timestamps"))?;
            let timestamps = Guard::new(timestamps, |t| t.destroy(ctx));
            let buffer = |bytes: u64, usage, name: String| -> vk::Result<_> {
                let buffer = ctx.create_buffer(bytes, usage, host, &name)?;
                Ok(Guard::new(buffer, move |b| ctx.destroy_buffer(b)))
            };
            let uniforms = buffer(
                std::mem::size_of::<FrameUniforms>() as u64,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                format!("frame {i}: uniforms"),
            )?;
            let object_frames = buffer(
                (std::mem::size_of::<GpuObjectFrame>() * names.len().max(1)) as u64,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                format!("frame {i}: object texture frames"),
            )?;
            let water_vertices = buffer(
                water_mesh.positions.len() as u64 * WATER_VERTEX_BYTES,
                vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER,
                format!("frame {i}: water surface vertices"),
            )?;
            // From here the slot owns them, and `slots` destroys it on a later failure.
            slots.push(FrameSlot {
                cmd: cmd.keep(),
                fence: fence.keep(),
                timestamps: timestamps.keep(),
                uniforms: uniforms.keep(),
                object_frames: object_frames.keep(),
                water_vertices: water_vertices.keep(),
                set,
                pending: None,
            });
        }

        // Nothing fails from here on: the renderer takes everything over.
        let renderer = Self {
            settings,
            fine_timestamps: false,
            debug_view: None,
            toggles: Toggles::default(),
            layout: Layout {
                set_layout: set_layout.keep(),
                pool: pool.keep(),
                pipeline: pipeline.keep(),
                shaders: layout.shaders,
            },
            nearest: nearest.keep(),
            linear: linear.keep(),
            water_indices: water_indices.keep(),
            water_index_count: water_mesh.indices.len() as u32,
            meshes: meshes.keep(),
            maps: maps.keep(),
            object_textures: object_textures.keep(),
            caustic_map: caustic_map.keep(),
            composite: composite.keep(),
            camera: camera.keep(),
            ripples: ripples.keep(),
            slots: slots.keep(),
            next_slot: 0,
            names,
            placeholder: placeholder.keep(),
        };
        for slot in &renderer.slots {
            renderer.write_descriptors(ctx, slot);
        }
        Ok(renderer)
    }

    fn write_descriptors(&self, ctx: &Context, slot: &FrameSlot) {
        let read_only = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
        let depth_read = vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL;
        // Unused array elements repeat the first object's views so that every
        // descriptor is valid; a scene with no objects binds a placeholder instead.
        let placeholder = self.placeholder.as_ref().map(|p| p.sampled_view);
        let fill = |views: Vec<vk::ImageView>, layout: vk::ImageLayout| {
            (0..MAX_OBJECTS)
                .map(|i| match (views.get(i).or(views.first()), placeholder) {
                    (Some(v), _) => (*v, layout),
                    (None, Some(p)) => (p, read_only),
                    (None, None) => unreachable!("a scene without objects has a placeholder"),
                })
                .collect::<Vec<_>>()
        };
        let views = |image: fn(&GpuObjectMaps) -> &vk::Image| {
            self.maps
                .iter()
                .map(|m| image(m).sampled_view)
                .collect::<Vec<_>>()
        };
        ctx.write_descriptors(
            slot.set,
            &[
                DescriptorWrite::Uniform(binding::FRAME, &slot.uniforms),
                DescriptorWrite::Storage(binding::OBJECTS, &slot.object_frames),
                DescriptorWrite::Storage(binding::WATER_VERTICES, &slot.water_vertices),
                DescriptorWrite::Storage(binding::WATER_INDICES, &self.water_indices),
                DescriptorWrite::Images(
                    binding::DEPTH_TEXTURES,
                    self.nearest,
                    fill(views(|m| &m.depth), depth_read),
                ),
                DescriptorWrite::Images(
                    binding::DIFFUSE_MAPS,
                    self.nearest,
                    fill(views(|m| &m.diffuse), read_only),
                ),
                DescriptorWrite::Images(
                    binding::CAUSTIC_MAPS,
                    self.nearest,
                    fill(views(|m| &m.caustic), read_only),
                ),
                DescriptorWrite::Images(
                    binding::SHADED_MAPS,
                    self.linear,
                    fill(views(|m| &m.shaded), read_only),
                ),
                DescriptorWrite::Storage(binding::RIPPLE_A, &self.ripples.fields[0]),
                DescriptorWrite::Storage(binding::RIPPLE_B, &self.ripples.fields[1]),
            ],
        );
    }

    /// Writes one frame's inputs into the slot's host-visible buffers.
    fn upload(
        slot: &mut FrameSlot,
        scene: &Scene,
        settings: &Settings,
        toggles: Toggles,
        inputs: &FrameInputs,
    ) {
        let d = &scene.desc;
        let camera = scene.camera(settings.size[0], settings.size[1]);
        let light = scene.light_dir();
        let t_mean = optics::mean_transmitted(light, d.water.eta);
        let uniforms = FrameUniforms {
            view_proj: (camera.proj * camera.view).to_cols_array_2d(),
            eye: camera.eye.extend(inputs.time).to_array(),
            light: light.extend(d.light.irradiance).to_array(),
            t_mean: t_mean.extend(d.light.ambient).to_array(),
            water: [
                d.water.eta,
                d.water.absorption,
                if d.water.fresnel { 1.0 } else { 0.0 },
                scene.surface.lowest(),
            ],
            sky: Vec3::from(d.light.sky).extend(EXPOSURE).to_array(),
            deep: Vec3::from(d.water.deep)
                .extend(scene.surface.highest())
                .to_array(),
            counts: [
                settings.planes,
                scene.objects.len() as u32,
                inputs.water.triangle_count() as u32,
                settings.texture_size,
            ],
            toggles: [
                u32::from(toggles.caustics),
                u32::from(toggles.refraction),
                0,
                0,
            ],
        };
        slot.uniforms.write(bytemuck::bytes_of(&uniforms));
        let frames: Vec<GpuObjectFrame> = inputs
            .frames
            .iter()
            .zip(&scene.objects)
            .map(|(f, o)| {
                let tiles = o.tiles;
                GpuObjectFrame {
                    a: f.a.extend(f.min.x).to_array(),
                    b: f.b.extend(f.min.y).to_array(),
                    v: f.v.extend(f.min.z).to_array(),
                    extent: f.extent.extend(0.0).to_array(),
                    albedo: o
                        .albedo
                        .extend(if tiles.is_some() { 1.0 } else { 0.0 })
                        .to_array(),
                    tiles: tiles
                        .map_or(Vec4::ZERO, |t| Vec4::new(t.size, t.grout_width, 0.0, 0.0))
                        .to_array(),
                    grout: tiles
                        .map_or(Vec3::ZERO, |t| Vec3::from(t.grout))
                        .extend(0.0)
                        .to_array(),
                }
            })
            .collect();
        if !frames.is_empty() {
            slot.object_frames.write(bytemuck::cast_slice(&frames));
        }
        let vertices: Vec<[f32; 8]> = inputs
            .water
            .positions
            .iter()
            .zip(&inputs.water.normals)
            .zip(&inputs.sunlit)
            .map(|((p, n), lit)| [p.x, p.y, p.z, 1.0, n.x, n.y, n.z, *lit])
            .collect();
        slot.water_vertices.write(bytemuck::cast_slice(&vertices));
    }

    /// Submits the frame at `time` without waiting for it, as a real-time renderer
    /// does: the CPU prepares this frame while the GPU renders the previous one. Returns
    /// the timings of the frame that last used this slot, now complete.
    pub fn submit(
        &mut self,
        ctx: &Context,
        scene: &Scene,
        time: f32,
    ) -> anyhow::Result<Option<FrameTimings>> {
        self.submit_with(ctx, scene, time, &[], &[], |_, _| {})
    }

    /// The frame slot the next [`Renderer::submit_with`] uses.
    pub fn next_slot(&self) -> usize {
        self.next_slot
    }

    /// Waits for the frame that last used the next slot, so that what belongs to that
    /// slot outside the renderer (a swapchain's acquire semaphore) is free; its timings.
    pub fn wait_next(&mut self, ctx: &Context) -> anyhow::Result<Option<FrameTimings>> {
        self.wait_slot(ctx, self.next_slot)
    }

    /// As [`Renderer::submit`], for a window: the submission waits for `waits` (each
    /// before its stage) and signals `signals`, and `extra` records commands after the
    /// camera pass, outside the timed frame (the blit to a swapchain image). It gets the
    /// frame image, in [`camera::FRAME_LAYOUT`].
    pub fn submit_with(
        &mut self,
        ctx: &Context,
        scene: &Scene,
        time: f32,
        waits: &[(vk::Semaphore, vk::PipelineStageFlags)],
        signals: &[vk::Semaphore],
        extra: impl FnOnce(&Recorder<'_>, &vk::Image),
    ) -> anyhow::Result<Option<FrameTimings>> {
        let index = self.next_slot;
        self.next_slot = (index + 1) % self.slots.len();
        let finished = self.wait_slot(ctx, index)?;

        let inputs = FrameInputs::new(scene, &self.settings, time);
        let sky = tone_map(Vec3::from(scene.desc.light.sky) * scene.desc.light.irradiance);
        let info = FrameInfo {
            names: &self.names,
            planes: self.settings.planes,
            water_vertices: inputs.water.positions.len() as u32,
            water_triangles: inputs.water.triangle_count() as u32,
            sky: [sky.x, sky.y, sky.z, 1.0],
            fine: self.fine_timestamps,
        };
        // The slots leave `self` while one is recorded, so that the passes can be borrowed.
        let mut slots = std::mem::take(&mut self.slots);
        let slot = &mut slots[index];
        Self::upload(slot, scene, &self.settings, self.toggles, &inputs);
        let ripple_step = self.ripples.next_step();
        let recorded = ctx.begin_commands(slot.cmd).and_then(|()| {
            self.record_frame(ctx, slot, &info, ripple_step);
            extra(&Recorder::new(ctx, slot.cmd), &self.camera.frame);
            ctx.end_and_submit_with(slot.cmd, slot.fence, waits, signals)
        });
        if recorded.is_ok() {
            slot.pending = Some(time);
        }
        self.slots = slots;
        recorded?;
        Ok(finished)
    }

    /// Waits for the frame in slot `index`, if any, and reads its timestamps.
    fn wait_slot(&mut self, ctx: &Context, index: usize) -> anyhow::Result<Option<FrameTimings>> {
        let slot = &mut self.slots[index];
        let Some(time) = slot.pending.take() else {
            return Ok(None);
        };
        ctx.wait_and_reset(slot.fence)?;
        Ok(Some(FrameTimings {
            time,
            scopes: slot.timestamps.read(ctx)?,
        }))
    }

    /// Waits for every frame in flight; their timings, oldest first.
    pub fn finish(&mut self, ctx: &Context) -> anyhow::Result<Vec<FrameTimings>> {
        let n = self.slots.len();
        let mut done = Vec::new();
        for i in 0..n {
            if let Some(t) = self.wait_slot(ctx, (self.next_slot + i) % n)? {
                done.push(t);
            }
        }
        Ok(done)
    }

    /// Renders the frame at `time` and waits for it: what `render` and the tests run.
    pub fn render(
        &mut self,
        ctx: &Context,
        scene: &Scene,
        time: f32,
    ) -> anyhow::Result<FrameTimings> {
        self.finish(ctx)?;
        self.submit(ctx, scene, time)?;
        self.finish(ctx)?
            .pop()
            .ok_or_else(|| anyhow::anyhow!("the frame was not submitted"))
    }

    /// The whole frame, in the paper's order.
    fn record_frame(
        &self,
        ctx: &Context,
        slot: &mut FrameSlot,
        info: &FrameInfo<'_>,
        ripple_step: ripples::Step,
    ) {
        let FrameSlot {
            cmd,
            timestamps,
            water_vertices,
            set,
            ..
        } = slot;
        let rec = Recorder::new(ctx, *cmd);
        timestamps.reset(ctx, *cmd);
        rec.host_to_shaders_barrier();
        let mut f = FrameRecorder {
            rec,
            info,
            layout: self.layout.pipeline,
            set: *set,
            scopes: timestamps,
        };
        f.begin("frame", true);

        self.ripples.record(&mut f, ripple_step);

        f.begin(ObjectTextures::NAME, true);
        self.object_textures
            .record(&mut f, &self.meshes, &self.maps);
        f.end();

        f.begin(CausticMap::NAME, true);
        self.caustic_map.record(&mut f, &self.maps);
        f.end();

        f.begin(Composite::NAME, true);
        self.composite.record(&mut f, &self.maps);
        f.end();

        f.begin(CameraPass::NAME, true);
        self.camera.record(
            &mut f,
            &self.meshes,
            water_vertices,
            &self.water_indices,
            self.water_index_count,
            camera::Overlays {
                wireframe: self.toggles.wireframe,
                debug_view: self
                    .debug_view
                    .filter(|d| (d.object as usize) < self.meshes.len()),
            },
        );
        f.end();

        f.end();
    }

    pub fn object_names(&self) -> &[String] {
        &self.names
    }

    /// Every object's textures, as the last frame left them.
    pub fn object_maps(&self) -> &[GpuObjectMaps] {
        &self.maps
    }

    /// Bytes of GPU memory each object's textures hold:
    /// `(object, depth texture + diffuse map + caustic map + shaded map)`.
    pub fn texture_bytes(&self) -> Vec<(String, u64)> {
        self.maps
            .iter()
            .map(|m| (m.name.clone(), m.bytes()))
            .collect()
    }

    /// Bytes of the caustic pass's beam lists, which grow with planes x water triangles.
    pub fn beam_list_bytes(&self, ctx: &Context) -> u64 {
        ctx.memory_report()
            .iter()
            .filter(|(n, _)| n == "caustic map: beam lists")
            .map(|(_, b)| b)
            .sum()
    }

    /// Waits for the GPU, then destroys everything in reverse order of creation.
    pub fn destroy(mut self, ctx: &Context) {
        let _ = self.finish(ctx);
        for slot in self.slots {
            slot.destroy(ctx);
        }
        if let Some(p) = self.placeholder {
            ctx.destroy_image(p);
        }
        self.ripples.destroy(ctx);
        self.camera.destroy(ctx);
        self.composite.destroy(ctx);
        self.caustic_map.destroy(ctx);
        self.object_textures.destroy(ctx);
        for m in self.maps {
            m.destroy(ctx);
        }
        for m in self.meshes {
            m.destroy(ctx);
        }
        ctx.destroy_buffer(self.water_indices);
        ctx.destroy_sampler(self.linear);
        ctx.destroy_sampler(self.nearest);
        ctx.destroy_pipeline_layout(self.layout.pipeline);
        ctx.destroy_descriptor_pool(self.layout.pool);
        ctx.destroy_descriptor_set_layout(self.layout.set_layout);
    }
}

/// The tone map of `glsl/common.glsl`, for the clear colour.
pub fn tone_map(c: Vec3) -> Vec3 {
    Vec3::ONE - (-EXPOSURE * c).exp()
}
