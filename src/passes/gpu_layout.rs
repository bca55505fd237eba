//! What the GPU reads as the CPU lays it out: the `Frame` and `ObjectFrame` blocks of
//! `glsl/common.glsl` (sizes and offsets checked at compile time), the water and mesh
//! vertices, and the tone map the clear colour shares with the shaders.

use bytemuck::{Pod, Zeroable};
use glam::{Vec3, Vec4};

use crate::gpu_shared::WATER_VERTEX_BYTES;
use crate::optics;
use crate::scene::{Mesh, Scene};
use crate::vk::{self, Buffer, Context, Guard};

use super::{FrameInputs, Settings, Toggles};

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

    /// Object meshes read for their positions only (the light's depth maps).
    pub const POSITION_INPUT: vk::VertexInput = (24, &[(0, vk::Format::R32G32B32_SFLOAT, 0)]);

    pub(super) fn new(ctx: &Context, mesh: &Mesh, name: &str) -> vk::Result<Self> {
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

    pub(super) fn destroy(self, ctx: &Context) {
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

/// `Frame` of `glsl/common.glsl` (std140: a mat4 and vec4s), as the CPU fills it.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub struct FrameUniforms {
    pub view_proj: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub light: [f32; 4],
    pub t_mean: [f32; 4],
    pub water: [f32; 4],
    pub sky: [f32; 4],
    pub deep: [f32; 4],
    pub counts: [u32; 4],
    pub toggles: [u32; 4],
    pub sun: GpuLightFrame,
    pub under_water: GpuLightFrame,
    /// Clip space back to the world: the sky's view directions.
    pub inverse_view_proj: [[f32; 4]; 4],
    /// The eye's view, widened, of the world mirrored in the rest level
    /// ([`super::reflection`]).
    pub mirror_view_proj: [[f32; 4]; 4],
    /// x: reflection on (1) or off (0), y: the highest point of any object, z and w:
    /// the frame's width and height in pixels (the mirror view's too).
    pub reflection: [f32; 4],
    /// rgb: the water's absorption `K` per colour, 1/m (`water.y` is green's, which
    /// the caustic maps carry).
    pub absorption: [f32; 4],
}

/// `LightFrame` of `glsl/common.glsl`: a light frame's basis and box, as an
/// `ObjectFrame` begins.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub struct GpuLightFrame {
    pub a: [f32; 4],
    pub b: [f32; 4],
    pub v: [f32; 4],
    pub extent: [f32; 4],
}

impl GpuLightFrame {
    /// Frame `f`, its depth map `size` texels a side (in `extent.w`; 0 for an object's
    /// frame).
    fn of(f: &optics::TextureFrame, size: u32) -> Self {
        Self {
            a: f.a.extend(f.min.x).to_array(),
            b: f.b.extend(f.min.y).to_array(),
            v: f.v.extend(f.min.z).to_array(),
            extent: f.extent.extend(size as f32).to_array(),
        }
    }
}

/// `ObjectFrame` of `glsl/common.glsl` (std430: vec4s), one per object.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub struct GpuObjectFrame {
    pub a: [f32; 4],
    pub b: [f32; 4],
    pub v: [f32; 4],
    pub extent: [f32; 4],
    pub albedo: [f32; 4],
    pub tiles: [f32; 4],
    pub grout: [f32; 4],
    /// The plane that holds the object's surfaces under the water (`n . p + w = 0`), or
    /// zero.
    pub plane: [f32; 4],
}

// The blocks as `glsl/common.glsl` lays them out (std140 `Frame`, std430 `ObjectFrame`):
// vec4s and a mat4 only, so each field sits at 16 bytes times its index.
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<FrameUniforms>() == 480);
    assert!(offset_of!(FrameUniforms, absorption) == 464);
    assert!(offset_of!(FrameUniforms, inverse_view_proj) == 320);
    assert!(offset_of!(FrameUniforms, mirror_view_proj) == 384);
    assert!(offset_of!(FrameUniforms, reflection) == 448);
    assert!(offset_of!(FrameUniforms, sun) == 192);
    assert!(offset_of!(FrameUniforms, under_water) == 256);
    assert!(offset_of!(FrameUniforms, eye) == 64);
    assert!(offset_of!(FrameUniforms, light) == 80);
    assert!(offset_of!(FrameUniforms, t_mean) == 96);
    assert!(offset_of!(FrameUniforms, water) == 112);
    assert!(offset_of!(FrameUniforms, sky) == 128);
    assert!(offset_of!(FrameUniforms, deep) == 144);
    assert!(offset_of!(FrameUniforms, counts) == 160);
    assert!(offset_of!(FrameUniforms, toggles) == 176);
    assert!(size_of::<GpuObjectFrame>() == 8 * 16);
    assert!(offset_of!(GpuObjectFrame, plane) == 112);
    assert!(offset_of!(GpuObjectFrame, extent) == 48);
    assert!(offset_of!(GpuObjectFrame, grout) == 96);
    assert!(size_of::<[f32; 8]>() as u64 == WATER_VERTEX_BYTES);
};

/// Display exposure of the tone map `1 - exp(-exposure x)`.
const EXPOSURE: f32 = 1.0;

/// The tone map of `glsl/common.glsl`, for the clear colour.
pub fn tone_map(c: Vec3) -> Vec3 {
    Vec3::ONE - (-EXPOSURE * c).exp()
}

/// The `Frame` uniforms of one frame.
pub(super) fn frame_uniforms(
    scene: &Scene,
    settings: &Settings,
    toggles: Toggles,
    inputs: &FrameInputs,
) -> FrameUniforms {
    let d = &scene.desc;
    let camera = scene.camera(settings.size[0], settings.size[1]);
    let light = scene.light_dir();
    let t_mean = optics::mean_transmitted(light, d.water.eta);
    let view_proj = camera.proj * camera.view;
    FrameUniforms {
        view_proj: view_proj.to_cols_array_2d(),
        eye: camera.eye.extend(inputs.time).to_array(),
        light: light.extend(d.light.irradiance).to_array(),
        t_mean: t_mean.extend(d.light.ambient).to_array(),
        water: [
            d.water.eta,
            d.water.map_absorption(),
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
            u32::from(toggles.shadows),
            u32::from(toggles.full_walk),
        ],
        sun: GpuLightFrame::of(&inputs.light.sun, settings.texture_size),
        under_water: GpuLightFrame::of(&inputs.light.under_water, settings.texture_size),
        inverse_view_proj: view_proj.inverse().to_cols_array_2d(),
        mirror_view_proj: super::reflection::mirror_view_proj(&camera).to_cols_array_2d(),
        reflection: [
            if toggles.reflection { 1.0 } else { 0.0 },
            scene.highest_point,
            settings.size[0] as f32,
            settings.size[1] as f32,
        ],
        absorption: Vec3::from(d.water.absorption).extend(0.0).to_array(),
    }
}

/// Each object's `ObjectFrame`: its texture frame and its surface's colours.
pub(super) fn object_frames(scene: &Scene, inputs: &FrameInputs) -> Vec<GpuObjectFrame> {
    inputs
        .frames
        .iter()
        .zip(&scene.objects)
        .map(|(f, o)| {
            let tiles = o.tiles;
            let basis = GpuLightFrame::of(f, 0);
            GpuObjectFrame {
                a: basis.a,
                b: basis.b,
                v: basis.v,
                extent: basis.extent,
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
                plane: o.plane.unwrap_or(Vec4::ZERO).to_array(),
            }
        })
        .collect()
}

/// The water vertices as the shaders read them: position, and normal with `w` sunlit.
pub(super) fn water_vertices(inputs: &FrameInputs) -> Vec<[f32; 8]> {
    inputs
        .water
        .positions
        .iter()
        .zip(&inputs.water.normals)
        .zip(&inputs.sunlit)
        .map(|((p, n), lit)| [p.x, p.y, p.z, 1.0, n.x, n.y, n.z, *lit])
        .collect()
}
