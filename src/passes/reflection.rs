//! Step 4's reflection (not in the paper): the geometry above the water as the water
//! reflects it. The eye's view of the world mirrored in the rest level `y = 0`, its
//! frustum widened by [`MIRROR_WIDENING`], is drawn once per frame with the direct
//! shading (`glsl/direct.frag`, `MIRRORED`): per pixel, the radiance of the nearest
//! mirrored surface above the water and that mirror image's distance from the eye. The
//! camera pass steps each reflected eye ray's mirror image through it
//! (`glsl/water.frag`); where it meets nothing the ray sees the sky. A compute step
//! keeps the nearest distance in each tile of the view (`glsl/reflection_tiles.comp`):
//! a ray that stays nearer than every tile it crosses is not marched.
//!
//! The shaders read the view as a storage buffer copied out of its image, as they read
//! the light's depth maps (the frame's image arrays take the images a stage may see).
//!
//! The approximation: a reflected ray sees only what the mirror view shows first, so a
//! surface hidden behind another from the mirrored eye, or outside the widened view, or
//! more than 100 m along the ray, is not reflected (the sky is seen instead). On flat
//! water every reflected ray's mirror image runs along its own pixel, and the picture
//! is exact up to the view's pixels (nearest sampling, 1.25 times as coarse as the
//! frame's).

use glam::{Mat4, Vec3};

use crate::gpu_shared::{MIRROR_WIDENING, REFLECTION_TILE};
use crate::scene::Camera;
use crate::vk::{
    self, AttachmentDesc, Buffer, Clear, Context, GraphicsPipelineDesc, Guard, Image, ImageDesc,
    MemoryLocation, Recorder,
};

use super::{FrameRecorder, GpuMesh, Layout};

/// Radiance (rgb) and distance (a) per pixel.
pub const REFLECTION_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
/// The distance where no surface is: the largest half float.
const NOTHING: f32 = 65504.0;

/// The eye's view, widened, of the world mirrored in `y = 0`: a world point `p` is drawn
/// where the eye would see `(p.x, -p.y, p.z)`.
pub fn mirror_view_proj(camera: &Camera) -> Mat4 {
    let widen = Mat4::from_scale(Vec3::new(1.0 / MIRROR_WIDENING, 1.0 / MIRROR_WIDENING, 1.0));
    widen * camera.proj * camera.view * Mat4::from_scale(Vec3::new(1.0, -1.0, 1.0))
}

pub struct Reflection {
    render_pass: vk::RenderPass,
    pipeline: vk::Pipeline,
    colour: Image,
    depth: Image,
    framebuffer: vk::Framebuffer,
    /// The mirror view as the shaders read it: half floats, four per pixel.
    pub view: Buffer,
    /// The nearest distance in each tile of the view.
    pub tiles: Buffer,
    tiles_pipeline: vk::Pipeline,
    /// Tiles across and down.
    tile_count: [u32; 2],
}

impl Reflection {
    pub const NAME: &str = "reflection";

    /// The mirror view for a frame of `size` pixels.
    pub fn new(ctx: &Context, layout: &Layout, size: [u32; 2]) -> vk::Result<Self> {
        let render_pass = ctx.create_render_pass(
            &[AttachmentDesc {
                format: REFLECTION_FORMAT,
                clear: true,
                store: true,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            }],
            Some(AttachmentDesc {
                format: DEPTH_FORMAT,
                clear: true,
                store: false,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
            }),
            "reflection: render pass",
        )?;
        let render_pass = Guard::new(render_pass, |rp| ctx.destroy_render_pass(rp));
        let (vs, fs) = (layout.spirv("mirrored.vert"), layout.spirv("mirrored.frag"));
        let mut desc = GraphicsPipelineDesc::new(
            "reflection: above water, mirrored",
            &vs,
            &fs,
            *render_pass,
            layout.pipeline,
        );
        desc.vertex_input = Some(GpuMesh::VERTEX_INPUT);
        desc.depth_test = true;
        desc.depth_write = true;
        let pipeline = Guard::new(ctx.create_graphics_pipeline(&desc)?, |p| {
            ctx.destroy_pipeline(p)
        });
        let extent = vk::Extent2D {
            width: size[0],
            height: size[1],
        };
        let image = |desc: ImageDesc, name: &str| -> vk::Result<_> {
            let image = ctx.create_image(desc, name)?;
            Ok(Guard::new(image, move |image| ctx.destroy_image(image)))
        };
        let colour = image(
            ImageDesc::colour(REFLECTION_FORMAT, extent),
            "reflection: mirror view",
        )?;
        let depth = image(
            ImageDesc::depth_attachment(DEPTH_FORMAT, extent),
            "reflection: mirror depth",
        )?;
        let framebuffer = ctx.create_framebuffer(
            *render_pass,
            &[colour.view, depth.view],
            extent,
            "reflection: framebuffer",
        )?;
        let framebuffer = Guard::new(framebuffer, |fb| ctx.destroy_framebuffer(fb));
        let bytes = 8 * u64::from(size[0]) * u64::from(size[1]);
        let view = ctx.create_buffer(
            bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
            "reflection: mirror view",
        )?;
        let view = Guard::new(view, |b| ctx.destroy_buffer(b));
        let tile_count = size.map(|s| s.div_ceil(REFLECTION_TILE));
        let tiles = ctx.create_buffer(
            4 * u64::from(tile_count[0]) * u64::from(tile_count[1]),
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
            "reflection: nearest distance per tile",
        )?;
        let tiles = Guard::new(tiles, |b| ctx.destroy_buffer(b));
        let tiles_pipeline = ctx.create_compute_pipeline(
            &layout.spirv("reflection_tiles.comp"),
            layout.pipeline,
            "reflection: tiles",
        )?;
        let tiles_pipeline = Guard::new(tiles_pipeline, |p| ctx.destroy_pipeline(p));
        // Nothing mirrored until the first frame draws it.
        ctx.submit_and_wait(|cmd| {
            let rec = Recorder::new(ctx, cmd);
            // Half floats (0, 65504) in every word: red and blue 0, green and the
            // distance NOTHING (where the distance says nothing is, no colour is read).
            rec.fill_buffer(&view, 0x7bff_0000);
            rec.fill_buffer(&tiles, NOTHING.to_bits());
            Ok(())
        })?;
        Ok(Self {
            render_pass: render_pass.keep(),
            pipeline: pipeline.keep(),
            colour: colour.keep(),
            depth: depth.keep(),
            framebuffer: framebuffer.keep(),
            view: view.keep(),
            tiles: tiles.keep(),
            tiles_pipeline: tiles_pipeline.keep(),
            tile_count,
        })
    }

    /// Bytes of device memory the pass holds.
    pub fn bytes(&self) -> u64 {
        self.colour.bytes() + self.depth.bytes() + self.view.size + self.tiles.size
    }

    /// The mirror view of every mesh's part above the water, its copy into the buffer
    /// the camera pass reads, and its tiles' nearest distances.
    pub fn record(&self, f: &mut FrameRecorder<'_>, meshes: &[GpuMesh]) {
        use vk::{AccessFlags as A, PipelineStageFlags as S};
        // The copy overwrites what the last frame's camera pass read.
        f.rec
            .memory_barrier(S::FRAGMENT_SHADER, A::empty(), S::TRANSFER, A::empty());
        f.begin(
            &format!("{}: above water, mirrored", Self::NAME),
            f.info.fine,
        );
        f.rec.begin_render_pass(
            self.render_pass,
            self.framebuffer,
            self.colour.extent(),
            &[
                Clear::Colour([0.0, 0.0, 0.0, NOTHING]),
                Clear::DepthStencil(1.0, 0),
            ],
        );
        for (o, mesh) in meshes.iter().enumerate() {
            f.bind(self.pipeline, o as u32, 0);
            f.rec.bind_mesh(&mesh.vertices, &mesh.indices);
            f.rec.draw_indexed(mesh.index_count);
        }
        f.rec.end_render_pass();
        f.end();
        f.begin(&format!("{}: copy", Self::NAME), f.info.fine);
        f.rec.copy_image_to_buffer(
            &self.colour,
            vk::ImageAspectFlags::COLOR,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            &self.view,
        );
        f.rec.memory_barrier(
            S::TRANSFER,
            A::TRANSFER_WRITE,
            S::FRAGMENT_SHADER | S::COMPUTE_SHADER,
            A::SHADER_READ,
        );
        f.end();
        f.begin(&format!("{}: tiles", Self::NAME), f.info.fine);
        f.bind_compute(self.tiles_pipeline, 0);
        f.rec.dispatch(
            self.tile_count[0].div_ceil(8),
            self.tile_count[1].div_ceil(8),
        );
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::FRAGMENT_SHADER,
            A::SHADER_READ,
        );
        f.end();
    }

    pub fn destroy(self, ctx: &Context) {
        ctx.destroy_pipeline(self.tiles_pipeline);
        ctx.destroy_buffer(self.tiles);
        ctx.destroy_buffer(self.view);
        ctx.destroy_framebuffer(self.framebuffer);
        ctx.destroy_image(self.depth);
        ctx.destroy_image(self.colour);
        ctx.destroy_pipeline(self.pipeline);
        ctx.destroy_render_pass(self.render_pass);
    }
}
