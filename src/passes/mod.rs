//! The paper's four steps, one module each, and the [`Renderer`] that runs them.
//!
//! [`Renderer::record_frame`] shows a frame in order:
//! 1. [`object_textures`]: depth texture and diffuse map of every object;
//! 2. [`caustic_map`]: beams of every water triangle through every reference plane;
//! 3. [`composite`]: eq. 4 into each object's shaded map;
//! 4. [`camera`]: the eye's view through the water.
//!
//! Every texture is rebuilt every frame, as in the paper; the water mesh is evaluated on
//! the CPU each frame and written to a host-visible buffer the passes read. All passes
//! share one descriptor set (see `glsl/common.glsl` for its bindings).

pub mod camera;
pub mod caustic_map;
pub mod composite;
pub mod object_textures;

use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use glam::{Vec3, Vec4};

use crate::optics::{self, TextureFrame};
use crate::scene::{MAX_OBJECTS, Mesh, Scene};
use crate::vk::{self, Buffer, Context, DescriptorWrite, MemoryLocation, Recorder, TimestampPool};

use camera::CameraPass;
use caustic_map::CausticMap;
use composite::Composite;
use object_textures::ObjectTextures;

/// Most reference planes: the slab index must fit the 8-bit stencil.
pub const MAX_PLANES: u32 = 256;

/// What a frame is rendered with, apart from the scene.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Settings {
    /// Number of reference planes `N` per object.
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

/// The shared descriptor set and pipeline layout.
pub struct Layout {
    set_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    pub set: vk::DescriptorSet,
    pub pipeline: vk::PipelineLayout,
}

const BINDINGS: [(vk::DescriptorType, u32); 8] = [
    (vk::DescriptorType::UNIFORM_BUFFER, 1),
    (vk::DescriptorType::STORAGE_BUFFER, 1),
    (vk::DescriptorType::STORAGE_BUFFER, 1),
    (vk::DescriptorType::STORAGE_BUFFER, 1),
    (
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        MAX_OBJECTS as u32,
    ),
    (
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        MAX_OBJECTS as u32,
    ),
    (
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        MAX_OBJECTS as u32,
    ),
    (
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        MAX_OBJECTS as u32,
    ),
];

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
        Ok(Self {
            vertices: ctx.create_buffer_with_data(
                bytemuck::cast_slice(&vertices),
                vk::BufferUsageFlags::VERTEX_BUFFER,
                &format!("{name}: vertices"),
            )?,
            indices: ctx.create_buffer_with_data(
                bytemuck::cast_slice(&mesh.indices),
                vk::BufferUsageFlags::INDEX_BUFFER,
                &format!("{name}: indices"),
            )?,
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

/// Per-frame values every pass's recording needs.
pub struct Targets {
    pub names: Vec<String>,
    pub planes: u32,
    pub water_triangles: u32,
    pub sky: [f32; 4],
}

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

/// Display exposure of the tone map `1 - exp(-exposure x)`.
const EXPOSURE: f32 = 1.0;

/// One frame's inputs, computed on the CPU: what `export` writes and tests inspect.
pub struct FrameInputs {
    pub time: f32,
    pub water: Mesh,
    pub frames: Vec<TextureFrame>,
}

impl FrameInputs {
    pub fn new(scene: &Scene, settings: &Settings, time: f32) -> Self {
        let eye = scene.camera(settings.size[0], settings.size[1]).eye;
        let eta = scene.desc.water.eta;
        Self {
            time,
            water: scene.surface.mesh(settings.water_grid, time),
            frames: scene
                .objects
                .iter()
                .map(|o| TextureFrame::of_mesh(eye, &o.mesh, scene.surface.highest(), eta))
                .collect(),
        }
    }
}

/// GPU time of each step of one frame, and the CPU's wall time for the whole frame.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameTimings {
    pub passes: Vec<(String, f64)>,
    pub cpu_ms: f64,
}

/// Every pass and the buffers they share, for one scene and one set of settings.
pub struct Renderer {
    pub settings: Settings,
    layout: Layout,
    nearest: vk::Sampler,
    linear: vk::Sampler,
    uniforms: Buffer,
    object_frames: Buffer,
    water: GpuMesh,
    meshes: Vec<GpuMesh>,
    pub object_textures: ObjectTextures,
    pub caustic_map: CausticMap,
    pub composite: Composite,
    pub camera: CameraPass,
    timestamps: TimestampPool,
    names: Vec<String>,
}

pub(crate) fn spirv(bytes: &[u8]) -> Vec<u32> {
    ash::util::read_spv(&mut std::io::Cursor::new(bytes)).expect("build.rs emits valid SPIR-V")
}

impl Renderer {
    pub fn new(ctx: &Context, scene: &Scene, settings: Settings) -> anyhow::Result<Self> {
        settings.validate()?;
        let names: Vec<String> = scene.objects.iter().map(|o| o.name.clone()).collect();
        let set_layout = ctx.create_descriptor_set_layout(&BINDINGS, "frame bindings")?;
        let (pool, sets) =
            ctx.create_descriptor_sets(set_layout, &BINDINGS, 1, "frame bindings")?;
        let pipeline = ctx.create_pipeline_layout(&[set_layout], 16, "frame pipeline layout")?;
        let layout = Layout {
            set_layout,
            pool,
            set: sets[0],
            pipeline,
        };
        let nearest =
            ctx.create_sampler(vk::Filter::NEAREST, "nearest sampler (depth textures)")?;
        let linear = ctx.create_sampler(vk::Filter::LINEAR, "linear sampler (maps)")?;

        let uniforms = ctx.create_buffer(
            std::mem::size_of::<FrameUniforms>() as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
            "frame uniforms",
        )?;
        let object_frames = ctx.create_buffer(
            (std::mem::size_of::<GpuObjectFrame>() * names.len().max(1)) as u64,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::CpuToGpu,
            "object texture frames",
        )?;
        let grid = settings.water_grid;
        let water_mesh = scene.surface.mesh(grid, 0.0);
        let water = GpuMesh {
            vertices: ctx.create_buffer(
                (water_mesh.positions.len() * 32) as u64,
                vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::CpuToGpu,
                "water surface: vertices",
            )?,
            indices: ctx.create_buffer_with_data(
                bytemuck::cast_slice(&water_mesh.indices),
                vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER,
                "water surface: indices",
            )?,
            index_count: water_mesh.indices.len() as u32,
        };
        let meshes = scene
            .objects
            .iter()
            .map(|o| GpuMesh::new(ctx, &o.mesh, &o.name))
            .collect::<vk::Result<Vec<_>>>()?;

        let object_textures = ObjectTextures::new(ctx, &layout, &names, settings.texture_size)?;
        let caustic_map = CausticMap::new(ctx, &layout, &names, &object_textures)?;
        let composite = Composite::new(ctx, &layout, &names, settings.texture_size)?;
        let camera = CameraPass::new(ctx, &layout, settings.size)?;
        let timestamps = TimestampPool::new(ctx, 4, "pass timestamps")?;

        let renderer = Self {
            settings,
            layout,
            nearest,
            linear,
            uniforms,
            object_frames,
            water,
            meshes,
            object_textures,
            caustic_map,
            composite,
            camera,
            timestamps,
            names,
        };
        renderer.write_descriptors(ctx);
        Ok(renderer)
    }

    fn write_descriptors(&self, ctx: &Context) {
        let read_only = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
        let depth_read = vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL;
        // Unused array elements repeat the first object's views so every descriptor is
        // valid; with no objects at all, the frame's own image stands in.
        let fill = |views: Vec<vk::ImageView>, layout: vk::ImageLayout, fallback: vk::ImageView| {
            (0..MAX_OBJECTS)
                .map(|i| {
                    (
                        views.get(i).or(views.first()).copied().unwrap_or(fallback),
                        layout,
                    )
                })
                .collect::<Vec<_>>()
        };
        let ot = &self.object_textures.targets;
        let frame_view = self.camera.frame.sampled_view;
        let (fallback_depth, fallback_layout) = (frame_view, vk::ImageLayout::GENERAL);
        let depth_views = ot.iter().map(|t| t.0.sampled_view).collect::<Vec<_>>();
        let depth_images = if depth_views.is_empty() {
            fill(vec![], fallback_layout, fallback_depth)
        } else {
            fill(depth_views, depth_read, frame_view)
        };
        let fallback = |layout| {
            if ot.is_empty() {
                fallback_layout
            } else {
                layout
            }
        };
        ctx.write_descriptors(
            self.layout.set,
            &[
                DescriptorWrite::Uniform(0, &self.uniforms),
                DescriptorWrite::Storage(1, &self.object_frames),
                DescriptorWrite::Storage(2, &self.water.vertices),
                DescriptorWrite::Storage(3, &self.water.indices),
                DescriptorWrite::Images(4, self.nearest, depth_images),
                DescriptorWrite::Images(
                    5,
                    self.nearest,
                    fill(
                        ot.iter().map(|t| t.1.sampled_view).collect(),
                        fallback(read_only),
                        frame_view,
                    ),
                ),
                DescriptorWrite::Images(
                    6,
                    self.nearest,
                    fill(
                        self.caustic_map
                            .targets
                            .iter()
                            .map(|t| t.0.sampled_view)
                            .collect(),
                        fallback(read_only),
                        frame_view,
                    ),
                ),
                DescriptorWrite::Images(
                    7,
                    self.linear,
                    fill(
                        self.composite
                            .targets
                            .iter()
                            .map(|t| t.0.sampled_view)
                            .collect(),
                        fallback(read_only),
                        frame_view,
                    ),
                ),
            ],
        );
    }

    /// Writes one frame's inputs into the buffers the passes read.
    fn upload(&mut self, scene: &Scene, inputs: &FrameInputs) {
        let s = &self.settings;
        let d = &scene.desc;
        let camera = scene.camera(s.size[0], s.size[1]);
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
            deep: Vec3::from(d.water.deep).extend(0.0).to_array(),
            counts: [
                s.planes,
                self.names.len() as u32,
                inputs.water.triangle_count() as u32,
                s.texture_size,
            ],
        };
        self.uniforms.write(bytemuck::bytes_of(&uniforms));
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
            self.object_frames.write(bytemuck::cast_slice(&frames));
        }
        let vertices: Vec<[f32; 8]> = inputs
            .water
            .positions
            .iter()
            .zip(&inputs.water.normals)
            .map(|(p, n)| [p.x, p.y, p.z, 1.0, n.x, n.y, n.z, 0.0])
            .collect();
        self.water.vertices.write(bytemuck::cast_slice(&vertices));
    }

    /// Renders the frame at `time` and waits for it: what `render` and the tests run.
    pub fn render(
        &mut self,
        ctx: &Context,
        scene: &Scene,
        time: f32,
    ) -> anyhow::Result<FrameTimings> {
        let start = Instant::now();
        let inputs = FrameInputs::new(scene, &self.settings, time);
        self.upload(scene, &inputs);
        let sky = tone_map(Vec3::from(scene.desc.light.sky) * scene.desc.light.irradiance);
        let targets = Targets {
            names: self.names.clone(),
            planes: self.settings.planes,
            water_triangles: inputs.water.triangle_count() as u32,
            sky: [sky.x, sky.y, sky.z, 1.0],
        };
        ctx.submit_and_wait(|cmd| {
            self.record_frame(&Recorder::new(ctx, cmd), &targets);
            Ok(())
        })?;
        let passes = self.timestamps.read(ctx)?;
        Ok(FrameTimings {
            passes,
            cpu_ms: start.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// The whole frame, in the paper's order.
    fn record_frame(&mut self, rec: &Recorder<'_>, t: &Targets) {
        let ctx = rec.ctx;
        self.timestamps.reset(ctx, rec.cmd);
        rec.host_to_shaders_barrier();

        let scope = self.timestamps.begin(ctx, rec.cmd, "object textures");
        self.object_textures
            .record(rec, &self.layout, &self.meshes, t);
        self.timestamps.end(ctx, rec.cmd, scope);

        let scope = self.timestamps.begin(ctx, rec.cmd, "caustic map");
        self.caustic_map.record(rec, &self.layout, t);
        self.timestamps.end(ctx, rec.cmd, scope);

        let scope = self.timestamps.begin(ctx, rec.cmd, "composite");
        self.composite.record(rec, &self.layout, t);
        self.timestamps.end(ctx, rec.cmd, scope);

        let scope = self.timestamps.begin(ctx, rec.cmd, "camera pass");
        self.camera
            .record(rec, &self.layout, &self.meshes, &self.water, t);
        self.timestamps.end(ctx, rec.cmd, scope);
    }

    pub fn object_names(&self) -> &[String] {
        &self.names
    }

    pub fn destroy(self, ctx: &Context) {
        self.timestamps.destroy(ctx);
        self.camera.destroy(ctx);
        self.composite.destroy(ctx);
        self.caustic_map.destroy(ctx);
        self.object_textures.destroy(ctx);
        for m in self.meshes {
            m.destroy(ctx);
        }
        self.water.destroy(ctx);
        ctx.destroy_buffer(self.object_frames);
        ctx.destroy_buffer(self.uniforms);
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
