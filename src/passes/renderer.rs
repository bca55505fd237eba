//! The [`Renderer`]: every pass and the buffers they share for one scene and one set
//! of settings, the frames in flight, and `record_frame`, which shows a frame in order.

use glam::Vec3;

use crate::gpu_shared::{WATER_VERTEX_BYTES, binding};
use crate::optics::{self, TextureFrame};
use crate::scene::{MAX_OBJECTS, Mesh, Scene};
use crate::shader_compiler::ShaderSet;
use crate::vk::{
    self, Buffer, Context, DescriptorWrite, Guard, MemoryLocation, Recorder, TimestampPool,
};

use super::camera::{self, CameraPass};
use super::caustic_map::{self, CausticMap};
use super::composite::Composite;
use super::debug_view::DebugView;
use super::frame::{
    BINDINGS, FRAMES_IN_FLIGHT, FrameInfo, FrameRecorder, FrameTimings, Layout,
    PUSH_CONSTANT_BYTES, timestamp_scopes,
};
use super::gpu_layout::{self, GpuMesh, tone_map};
use super::light_visibility::{LightFrames, LightVisibility};
use super::object_maps::GpuObjectMaps;
use super::object_textures::ObjectTextures;
use super::reflection::Reflection;
use super::ripples::{self, Ripples};
use super::{Settings, Toggles, check_limits};

/// One frame's inputs, computed on the CPU: what `export` writes and tests inspect.
pub struct FrameInputs {
    pub time: f32,
    pub water: Mesh,
    /// Per water vertex, 1 where the sun reaches it and 0 in a crest's shadow.
    pub sunlit: Vec<f32>,
    pub frames: Vec<TextureFrame>,
    /// The boxes of the light visibility's depth maps.
    pub light: LightFrames,
}

impl FrameInputs {
    pub fn new(scene: &Scene, settings: &Settings, time: f32) -> Self {
        let eye = scene.camera(settings.size[0], settings.size[1]).eye;
        let eta = scene.desc.water.eta;
        let water = scene.surface.mesh(settings.water_grid, time);
        // Each object's part under the water, which both its texture frame and the
        // under-water light frame are fitted to.
        let clip = scene.surface.highest() + optics::WATER_CONTACT;
        let below: Vec<Vec<Vec3>> = scene
            .objects
            .iter()
            .map(|o| optics::clipped_points(&o.mesh, clip, true))
            .collect();
        Self {
            time,
            sunlit: scene.surface.sunlit(&water, scene.light_dir(), time),
            water,
            frames: scene
                .objects
                .iter()
                .zip(&below)
                .map(|(o, below)| TextureFrame::of_clipped(eye, &o.mesh, below, eta))
                .collect(),
            light: LightFrames::new(scene, &below),
        }
    }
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
    water_indices: Buffer,
    water_index_count: u32,
    meshes: Vec<GpuMesh>,
    /// Every object's depth texture, diffuse, caustic and shaded maps.
    maps: Vec<GpuObjectMaps>,
    pub object_textures: ObjectTextures,
    pub light_visibility: LightVisibility,
    pub caustic_map: CausticMap,
    pub composite: Composite,
    pub reflection: Reflection,
    pub camera: CameraPass,
    /// Clicked ripples on the water, stepped on the GPU (see [`ripples`]).
    pub ripples: Ripples,
    slots: Vec<FrameSlot>,
    next_slot: usize,
    /// The frame uniforms and object frames of the last frame recorded: while they stay
    /// the same (the water alone moves), the object textures and the light's depth and
    /// visibility maps it left are kept, not drawn again.
    static_inputs: Option<Vec<u8>>,
    /// Whether the last frame recorded kept them.
    kept_static: bool,
    names: Vec<String>,
    /// What the per-object textures bind in a scene with no objects.
    placeholder: Option<vk::Image>,
}

pub(crate) fn spirv(bytes: &[u8]) -> Vec<u32> {
    ash::util::read_spv(&mut std::io::Cursor::new(bytes)).expect("build.rs emits valid SPIR-V")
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
        // Every object map is read texel by texel (eq. 4 filters its results itself).
        let nearest = ctx.create_sampler(vk::Filter::NEAREST, "nearest sampler (object maps)")?;
        let nearest = Guard::new(nearest, |s| ctx.destroy_sampler(s));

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
        let light_visibility = LightVisibility::new(
            ctx,
            &layout,
            maps.len(),
            settings.texture_size,
            water_mesh.triangle_count() as u32,
        )?;
        let light_visibility = Guard::new(light_visibility, |p| p.destroy(ctx));
        let caustic_map = CausticMap::new(ctx, &layout, &maps, &settings, plan)?;
        let caustic_map = Guard::new(caustic_map, |p| p.destroy(ctx));
        let composite = Composite::new(ctx, &layout, &maps)?;
        let composite = Guard::new(composite, |p| p.destroy(ctx));
        let reflection = Reflection::new(ctx, &layout, settings.size)?;
        let reflection = Guard::new(reflection, |p| p.destroy(ctx));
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
                std::mem::size_of::<gpu_layout::FrameUniforms>() as u64,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                format!("frame {i}: uniforms"),
            )?;
            let object_frames = buffer(
                (std::mem::size_of::<gpu_layout::GpuObjectFrame>() * MAX_OBJECTS) as u64,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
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
            water_indices: water_indices.keep(),
            water_index_count: water_mesh.indices.len() as u32,
            meshes: meshes.keep(),
            maps: maps.keep(),
            object_textures: object_textures.keep(),
            light_visibility: light_visibility.keep(),
            caustic_map: caustic_map.keep(),
            composite: composite.keep(),
            reflection: reflection.keep(),
            camera: camera.keep(),
            ripples: ripples.keep(),
            slots: slots.keep(),
            next_slot: 0,
            static_inputs: None,
            kept_static: false,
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
                DescriptorWrite::Uniform(binding::OBJECTS, &slot.object_frames),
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
                DescriptorWrite::Storage(binding::RIPPLE_A, &self.ripples.fields[0]),
                DescriptorWrite::Storage(binding::RIPPLE_B, &self.ripples.fields[1]),
                DescriptorWrite::Storage(
                    binding::SUN_DEPTH,
                    &self.light_visibility.sun_depth_buffer,
                ),
                DescriptorWrite::Storage(
                    binding::UNDER_WATER_DEPTH,
                    &self.light_visibility.under_water_depth_buffer,
                ),
                DescriptorWrite::Storage(
                    binding::VISIBILITY_MAPS,
                    &self.light_visibility.visibility,
                ),
                DescriptorWrite::Storage(
                    binding::WATER_SUNLIT,
                    &self.light_visibility.water_sunlit,
                ),
                DescriptorWrite::Storage(binding::REFLECTION_VIEW, &self.reflection.view),
                DescriptorWrite::Storage(binding::REFLECTION_TILES, &self.reflection.tiles),
                DescriptorWrite::StorageImages(
                    binding::WATER_SURFACE,
                    self.camera.surface_images.iter().map(|i| i.view).collect(),
                ),
                DescriptorWrite::Storage(binding::BEAMS, &self.caustic_map.beams),
            ],
        );
    }

    /// Writes one frame's inputs into the slot's host-visible buffers; what of them the
    /// object textures and the light's maps depend on (everything but the water).
    fn upload(
        slot: &mut FrameSlot,
        scene: &Scene,
        settings: &Settings,
        toggles: Toggles,
        inputs: &FrameInputs,
    ) -> Vec<u8> {
        let uniforms = gpu_layout::frame_uniforms(scene, settings, toggles, inputs);
        slot.uniforms.write(bytemuck::bytes_of(&uniforms));
        let frames = gpu_layout::object_frames(scene, inputs);
        if !frames.is_empty() {
            slot.object_frames.write(bytemuck::cast_slice(&frames));
        }
        let vertices = gpu_layout::water_vertices(inputs);
        slot.water_vertices.write(bytemuck::cast_slice(&vertices));
        // The time (eye.w) moves only the water.
        let mut still = uniforms;
        still.eye[3] = 0.0;
        [bytemuck::bytes_of(&still), bytemuck::cast_slice(&frames)].concat()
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
        let static_inputs = Self::upload(slot, scene, &self.settings, self.toggles, &inputs);
        let keep = self.static_inputs.as_ref() == Some(&static_inputs);
        self.kept_static = keep;
        // Until this frame is recorded, what the maps hold is unknown.
        self.static_inputs = None;
        let ripple_step = self.ripples.next_step();
        let recorded = ctx.begin_commands(slot.cmd).and_then(|()| {
            self.record_frame(ctx, slot, &info, ripple_step, keep);
            extra(&Recorder::new(ctx, slot.cmd), &self.camera.frame);
            ctx.end_and_submit_with(slot.cmd, slot.fence, waits, signals)
        });
        if recorded.is_ok() {
            slot.pending = Some(time);
            self.static_inputs = Some(static_inputs);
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

    /// Step 3 into every object's shaded map, for the last frame rendered: eq. 4 per
    /// texel, as the camera pass evaluates it at each pixel's hit. The frame itself
    /// does not write the shaded maps; what reads them (`--dump`, the tests) asks for
    /// them here. Waits for the frames in flight (their timings are dropped: call it
    /// after `render` or `finish`) and for the maps.
    pub fn write_shaded_maps(&mut self, ctx: &Context) -> anyhow::Result<()> {
        self.finish(ctx)?;
        // The last slot's uniforms are that frame's only once it was recorded.
        anyhow::ensure!(
            self.static_inputs.is_some(),
            "no frame was rendered to shade the maps of"
        );
        let last = (self.next_slot + self.slots.len() - 1) % self.slots.len();
        let grid = self.settings.water_grid;
        // The composite draws no water and clears to black: the sky is not read.
        let info = FrameInfo {
            names: &self.names,
            planes: self.settings.planes,
            water_vertices: grid * grid,
            water_triangles: self.water_index_count / 3,
            sky: [0.0; 4],
            fine: false,
        };
        let FrameSlot {
            timestamps, set, ..
        } = &mut self.slots[last];
        let (composite, meshes, maps, layout) = (
            &self.composite,
            &self.meshes,
            &self.maps,
            self.layout.pipeline,
        );
        ctx.submit_and_wait(|cmd| {
            let mut f = FrameRecorder {
                rec: Recorder::new(ctx, cmd),
                info: &info,
                layout,
                set: *set,
                scopes: timestamps,
            };
            f.begin(Composite::NAME, false);
            composite.record(&mut f, meshes, maps);
            f.end();
            Ok(())
        })?;
        Ok(())
    }

    /// The whole frame, in the paper's order; with `keep`, the object textures and the
    /// light's depth and visibility maps are those the last frame left (its inputs but
    /// the water were the same).
    fn record_frame(
        &self,
        ctx: &Context,
        slot: &mut FrameSlot,
        info: &FrameInfo<'_>,
        ripple_step: ripples::Step,
        keep: bool,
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
        if !keep {
            self.object_textures
                .record(&mut f, &self.meshes, &self.maps);
        }
        f.end();

        if self.toggles.shadows {
            f.begin(LightVisibility::NAME, true);
            self.light_visibility
                .record(&mut f, &self.meshes, &self.maps, keep);
            f.end();
        }

        f.begin(CausticMap::NAME, true);
        self.caustic_map.record(&mut f, &self.maps, keep);
        f.end();

        // The mirror view depends on the eye, the sun and the objects only.
        if self.toggles.reflection {
            f.begin(Reflection::NAME, true);
            if !keep {
                self.reflection.record(&mut f, &self.meshes);
            }
            f.end();
        }

        f.begin(CameraPass::NAME, true);
        self.camera.record(
            &mut f,
            &self.meshes,
            camera::WaterMesh {
                vertices: water_vertices,
                indices: &self.water_indices,
                index_count: self.water_index_count,
                rippled: self.ripples.active(),
            },
            camera::Light {
                sky: self.toggles.reflection,
                caustics: self.toggles.caustics,
            },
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

    /// Whether the last frame recorded kept the object textures and the light's depth
    /// and visibility maps of the frame before (only the water had moved).
    pub fn kept_static_passes(&self) -> bool {
        self.kept_static
    }

    pub fn object_names(&self) -> &[String] {
        &self.names
    }

    /// With fitted planes (`--planes auto`), the planes each object had in the last frame
    /// rendered (waits for the GPU).
    pub fn fitted_planes(
        &self,
        ctx: &Context,
    ) -> Option<anyhow::Result<Vec<caustic_map::ObjectPlanes>>> {
        if let Err(e) = ctx.wait_idle() {
            return Some(Err(e.into()));
        }
        self.caustic_map
            .fitted_planes(ctx, &self.names, self.settings.texture_size)
            .map(|r| r.map_err(Into::into))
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

    /// Bytes of the light visibility's depth maps, visibility maps and water shares.
    pub fn light_visibility_bytes(&self) -> u64 {
        self.light_visibility.bytes()
    }

    /// Bytes of the reflection's mirror view: its image and depth, its buffer and tiles.
    pub fn reflection_bytes(&self) -> u64 {
        self.reflection.bytes()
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
        self.reflection.destroy(ctx);
        self.composite.destroy(ctx);
        self.caustic_map.destroy(ctx);
        self.light_visibility.destroy(ctx);
        self.object_textures.destroy(ctx);
        for m in self.maps {
            m.destroy(ctx);
        }
        for m in self.meshes {
            m.destroy(ctx);
        }
        ctx.destroy_buffer(self.water_indices);
        ctx.destroy_sampler(self.nearest);
        ctx.destroy_pipeline_layout(self.layout.pipeline);
        ctx.destroy_descriptor_pool(self.layout.pool);
        ctx.destroy_descriptor_set_layout(self.layout.set_layout);
    }
}
