//! Step 4 (paper 3.3, Fig. 5): the frame seen from the eye. A compute step meets each
//! pixel's eye ray with the water mesh and writes the water surface it sees into two
//! images, its world position (and depth) and normal (`glsl/water_surface.comp`):
//! rasterising the mesh would set up each of its many small triangles, and shade them in
//! blocks their edges leave partly empty. Geometry above the water is drawn directly.
//! Then, in a render pass of its own, each pixel that sees water in front of that
//! geometry (the depth test, at the water's depth) refracts the eye ray and marches it
//! through every object's reference planes (`glsl/water.frag`). That draw covers only
//! the faces of the water's box that face the eye (`glsl/water_box.vert`): a software
//! rasteriser runs a fragment shader's every branch for each group of fragments, so
//! pixels that cannot see water would pay for the whole refraction to discard it.

use crate::vk::{
    self, AttachmentDesc, Buffer, Clear, Context, GraphicsPipelineDesc, Guard, Image, ImageDesc,
};

use super::debug_view::DebugView;
use super::{FrameRecorder, GpuMesh, Layout};

pub const FRAME_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
/// The water surface's position (and depth) and normal, in full floats.
const SURFACE_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;
/// Where the frame waits after the pass: ready to be copied out.
pub const FRAME_LAYOUT: vk::ImageLayout = vk::ImageLayout::TRANSFER_SRC_OPTIMAL;

/// How the camera pass lights what it sees.
#[derive(Clone, Copy, Debug)]
pub struct Light {
    /// The sky where nothing else is seen (with reflection on).
    pub sky: bool,
    /// The caustic map lights the objects; off, flat water's even light.
    pub caustics: bool,
}

/// What the camera pass may draw over the eye's view.
#[derive(Clone, Copy, Debug, Default)]
pub struct Overlays {
    /// The water surface's wireframe (where the device draws lines).
    pub wireframe: bool,
    /// An object texture over the whole frame instead (the wireframe is then left out).
    pub debug_view: Option<DebugView>,
}

/// The water surface as the camera pass sees it: this frame's vertices and the shared
/// indices (the wireframe draws them; the surface step reads the vertices as a grid).
#[derive(Clone, Copy)]
pub struct WaterMesh<'a> {
    pub vertices: &'a Buffer,
    pub indices: &'a Buffer,
    pub index_count: u32,
    /// Clicked ripples move it this frame: its heights reach `RIPPLE_HEIGHT` beyond the
    /// waves'.
    pub rippled: bool,
}

pub struct CameraPass {
    /// The eye's view above the water: the frame and its depth.
    render_pass: vk::RenderPass,
    /// The refraction: the frame and the depth, loaded.
    refraction_pass: vk::RenderPass,
    direct: vk::Pipeline,
    /// The water surface into its two images (compute).
    surface: vk::Pipeline,
    /// Per pixel that sees water: the refracted (and reflected) eye ray, the object it
    /// meets shaded by eq. 4 with the caustic map's light.
    refraction: vk::Pipeline,
    /// The same with caustics off: flat water's even light.
    refraction_uniform: vk::Pipeline,
    /// The sky where nothing else is seen, with reflection on.
    sky: vk::Pipeline,
    /// An object texture over the whole frame ([`super::debug_view`]).
    debug: vk::Pipeline,
    /// The water surface in polygon mode LINE; `None` without `fillModeNonSolid`.
    wireframe: Option<vk::Pipeline>,
    pub frame: Image,
    /// The water surface per pixel: world position (w: 1 where water is seen), normal.
    pub surface_images: [Image; 2],
    depth: Image,
    framebuffer: vk::Framebuffer,
    refraction_framebuffer: vk::Framebuffer,
}

impl CameraPass {
    pub const NAME: &str = "camera pass";

    pub fn new(ctx: &Context, layout: &Layout, size: [u32; 2]) -> vk::Result<Self> {
        let render_pass = ctx.create_render_pass(
            &[AttachmentDesc {
                format: FRAME_FORMAT,
                clear: true,
                store: true,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            }],
            Some(AttachmentDesc {
                format: DEPTH_FORMAT,
                clear: true,
                // The refraction's depth test.
                store: true,
                initial: vk::ImageLayout::UNDEFINED,
                layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
            }),
            "camera pass: render pass",
        )?;
        let render_pass = Guard::new(render_pass, |rp| ctx.destroy_render_pass(rp));
        let refraction_pass = ctx.create_render_pass(
            &[AttachmentDesc {
                format: FRAME_FORMAT,
                clear: false,
                store: true,
                initial: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                final_layout: FRAME_LAYOUT,
            }],
            Some(AttachmentDesc {
                format: DEPTH_FORMAT,
                clear: false,
                store: false,
                initial: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
                layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
                final_layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
            }),
            "camera pass: refraction render pass",
        )?;
        let refraction_pass = Guard::new(refraction_pass, |rp| ctx.destroy_render_pass(rp));
        let pipeline = |desc: &GraphicsPipelineDesc<'_>| -> vk::Result<_> {
            let pipeline = ctx.create_graphics_pipeline(desc)?;
            Ok(Guard::new(pipeline, move |p| ctx.destroy_pipeline(p)))
        };
        // The eye's view above the water.
        let (dvs, dfs) = (layout.spirv("direct.vert"), layout.spirv("direct.frag"));
        let mut desc = GraphicsPipelineDesc::new(
            "camera pass: above water",
            &dvs,
            &dfs,
            *render_pass,
            layout.pipeline,
        );
        desc.vertex_input = Some(GpuMesh::VERTEX_INPUT);
        desc.depth_test = true;
        desc.depth_write = true;
        let direct = pipeline(&desc)?;
        let surface = ctx.create_compute_pipeline(
            &layout.spirv("water_surface.comp"),
            layout.pipeline,
            "camera pass: water surface",
        )?;
        let surface = Guard::new(surface, |p| ctx.destroy_pipeline(p));
        let (svs, sky_fs) = (layout.spirv("sky.vert"), layout.spirv("sky.frag"));
        let mut desc = GraphicsPipelineDesc::new(
            "camera pass: sky",
            &svs,
            &sky_fs,
            *render_pass,
            layout.pipeline,
        );
        // At the far plane, where the depth buffer is still clear.
        desc.depth_test = true;
        desc.depth_compare = vk::CompareOp::LESS_OR_EQUAL;
        let sky = pipeline(&desc)?;

        // The refraction and the overlays, over the frame alone.
        let fvs = layout.spirv("fullscreen.vert");
        // Without subgroups every water pixel visits every object.
        let subgroups = if ctx.info.fragment_subgroups {
            ""
        } else {
            "_no_subgroups"
        };
        // Over the water's box as the eye sees it (`glsl/water_box.vert`).
        let bvs = layout.spirv("water_box.vert");
        let refraction_pipeline = |name: &str, light: &str| {
            let rfs = layout.spirv(&format!("water{subgroups}{light}.frag"));
            let mut desc =
                GraphicsPipelineDesc::new(name, &bvs, &rfs, *refraction_pass, layout.pipeline);
            // At the water's depth (`gl_FragDepth`), in front of what was drawn above it.
            desc.depth_test = true;
            pipeline(&desc)
        };
        let refraction = refraction_pipeline("camera pass: refraction", "")?;
        let refraction_uniform =
            refraction_pipeline("camera pass: refraction, uniform light", "_uniform")?;
        let (wvs, wire_fs) = (layout.spirv("water.vert"), layout.spirv("wireframe.frag"));
        let wireframe = if ctx.info.wireframe {
            let mut desc = GraphicsPipelineDesc::new(
                "camera pass: water wireframe",
                &wvs,
                &wire_fs,
                *refraction_pass,
                layout.pipeline,
            );
            desc.vertex_input = Some(super::WATER_VERTEX_INPUT);
            desc.polygon_mode = vk::PolygonMode::LINE;
            Some(ctx.create_graphics_pipeline(&desc)?)
        } else {
            None
        };
        let wireframe = Guard::new(wireframe, |p| {
            if let Some(p) = p {
                ctx.destroy_pipeline(p);
            }
        });
        let dbg = layout.spirv("debug_view.frag");
        let desc = GraphicsPipelineDesc::new(
            "camera pass: debug view",
            &fvs,
            &dbg,
            *refraction_pass,
            layout.pipeline,
        );
        let debug = pipeline(&desc)?;

        let extent = vk::Extent2D {
            width: size[0],
            height: size[1],
        };
        let image = |desc: ImageDesc, name: &str| -> vk::Result<_> {
            let image = ctx.create_image(desc, name)?;
            Ok(Guard::new(image, move |image| ctx.destroy_image(image)))
        };
        let frame = image(ImageDesc::colour(FRAME_FORMAT, extent), "frame")?;
        let surface_image = |name| {
            let colour = ImageDesc::colour(SURFACE_FORMAT, extent);
            let desc = ImageDesc {
                usage: vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC,
                ..colour
            };
            image(desc, name)
        };
        let position = surface_image("water surface: position")?;
        let normal = surface_image("water surface: normal")?;
        let depth = image(ImageDesc::depth(DEPTH_FORMAT, extent), "camera depth")?;
        let framebuffer = ctx.create_framebuffer(
            *render_pass,
            &[frame.view, depth.view],
            extent,
            "camera pass framebuffer",
        )?;
        let framebuffer = Guard::new(framebuffer, |fb| ctx.destroy_framebuffer(fb));
        let refraction_framebuffer = ctx.create_framebuffer(
            *refraction_pass,
            &[frame.view, depth.view],
            extent,
            "camera pass: refraction framebuffer",
        )?;
        let refraction_framebuffer =
            Guard::new(refraction_framebuffer, |fb| ctx.destroy_framebuffer(fb));
        Ok(Self {
            render_pass: render_pass.keep(),
            refraction_pass: refraction_pass.keep(),
            direct: direct.keep(),
            surface: surface.keep(),
            refraction: refraction.keep(),
            refraction_uniform: refraction_uniform.keep(),
            sky: sky.keep(),
            debug: debug.keep(),
            wireframe: wireframe.keep(),
            frame: frame.keep(),
            surface_images: [position.keep(), normal.keep()],
            depth: depth.keep(),
            framebuffer: framebuffer.keep(),
            refraction_framebuffer: refraction_framebuffer.keep(),
        })
    }

    /// Whether the device draws the wireframe (`fillModeNonSolid`).
    pub fn has_wireframe(&self) -> bool {
        self.wireframe.is_some()
    }

    /// The eye's view: the water surface into its images, geometry above the water,
    /// then (`sky`) the sky where nothing else was drawn; then the refraction over the
    /// water's box, at every pixel that sees water in front of them (objects lit by the
    /// caustic map, or with `caustics` off evenly), and the overlays.
    pub fn record(
        &self,
        f: &mut FrameRecorder<'_>,
        meshes: &[GpuMesh],
        water: WaterMesh<'_>,
        light: Light,
        overlays: Overlays,
    ) {
        let Light { sky, caustics } = light;
        let Overlays {
            wireframe,
            debug_view,
        } = overlays;
        use vk::{AccessFlags as A, ImageLayout as L, PipelineStageFlags as S};
        let extent = self.frame.extent();
        f.begin(&format!("{}: water surface", Self::NAME), f.info.fine);
        // Every pixel is written: last frame's surface, which the refraction read, goes.
        for image in &self.surface_images {
            f.rec.image_barrier(
                image,
                (L::UNDEFINED, L::GENERAL),
                (S::FRAGMENT_SHADER, A::empty()),
                (S::COMPUTE_SHADER, A::SHADER_WRITE),
            );
        }
        f.bind_compute_indices(self.surface, [u32::from(water.rippled), 0, 0, 0]);
        f.rec
            .dispatch(extent.width.div_ceil(8), extent.height.div_ceil(8));
        f.rec.memory_barrier(
            S::COMPUTE_SHADER,
            A::SHADER_WRITE,
            S::FRAGMENT_SHADER,
            A::SHADER_READ,
        );
        f.end();
        f.rec.begin_render_pass(
            self.render_pass,
            self.framebuffer,
            extent,
            &[Clear::Colour(f.info.sky), Clear::DepthStencil(1.0, 0)],
        );
        f.begin(&format!("{}: above water", Self::NAME), f.info.fine);
        for (o, mesh) in meshes.iter().enumerate() {
            f.bind(self.direct, o as u32, 0);
            f.rec.bind_mesh(&mesh.vertices, &mesh.indices);
            f.rec.draw_indexed(mesh.index_count);
        }
        f.end();
        if sky {
            f.begin(&format!("{}: sky", Self::NAME), f.info.fine);
            f.bind(self.sky, 0, 0);
            f.rec.draw(3);
            f.end();
        }
        f.rec.end_render_pass();
        // The render passes' external dependencies order the depth buffer's writes
        // before the refraction's depth test.
        f.rec.begin_render_pass(
            self.refraction_pass,
            self.refraction_framebuffer,
            extent,
            &[],
        );
        f.begin(&format!("{}: refraction", Self::NAME), f.info.fine);
        let refraction = if caustics {
            self.refraction
        } else {
            self.refraction_uniform
        };
        f.bind(refraction, u32::from(water.rippled), 0);
        // The faces of the water's box: six, two triangles each.
        f.rec.draw(36);
        f.end();
        if let Some(wire) = self.wireframe.filter(|_| wireframe && debug_view.is_none()) {
            f.begin(&format!("{}: water wireframe", Self::NAME), false);
            f.bind(wire, 0, 0);
            f.rec.bind_mesh(water.vertices, water.indices);
            f.rec.draw_indexed(water.index_count);
            f.end();
        }
        if let Some(d) = debug_view {
            let name = &f.info.names[d.object as usize];
            f.begin(&format!("debug view: {name} {}", d.map.name()), false);
            let e = self.frame.extent();
            f.bind_indices(self.debug, [d.object, d.map.index(), e.width, e.height]);
            f.rec.draw(3);
            f.end();
        }
        f.rec.end_render_pass();
    }

    pub fn destroy(self, ctx: &Context) {
        ctx.destroy_framebuffer(self.refraction_framebuffer);
        ctx.destroy_framebuffer(self.framebuffer);
        ctx.destroy_image(self.depth);
        for image in self.surface_images {
            ctx.destroy_image(image);
        }
        ctx.destroy_image(self.frame);
        if let Some(p) = self.wireframe {
            ctx.destroy_pipeline(p);
        }
        ctx.destroy_pipeline(self.debug);
        ctx.destroy_pipeline(self.sky);
        ctx.destroy_pipeline(self.refraction_uniform);
        ctx.destroy_pipeline(self.refraction);
        ctx.destroy_pipeline(self.surface);
        ctx.destroy_pipeline(self.direct);
        ctx.destroy_render_pass(self.refraction_pass);
        ctx.destroy_render_pass(self.render_pass);
    }
}
