//! What leaves the renderer: the frame as PNG, every intermediate texture (`--dump`)
//! as PNG for a person and float EXR for a program, and `export`'s geometry and frames.

use std::io::Write as _;
use std::path::Path;

use anyhow::Context as _;
use glam::Vec3;
use image::{ImageBuffer, Rgb, Rgba};
use serde::Serialize;

use crate::optics::TextureFrame;
use crate::passes::{FrameInputs, Renderer, Settings, camera};
use crate::scene::{Mesh, Scene};
use crate::vk::{self, Context};

/// One object's textures read back (the diffuse and shaded maps are half floats), from the GPU, row-major, texel `(i, j)` at
/// `(x', y') = ((i + 1/2) / size, (j + 1/2) / size)`.
pub struct ObjectMaps {
    pub name: String,
    pub size: u32,
    /// Normalised depth `z'` (1 where no surface).
    pub depth: Vec<f32>,
    /// Albedo (rgb) and the cosine term (a).
    pub diffuse: Vec<[f32; 4]>,
    /// `I_c` and the flux per unit plane area.
    pub caustic: Vec<[f32; 2]>,
    /// `I_o`.
    pub shaded: Vec<[f32; 4]>,
}

impl ObjectMaps {
    /// `I_d = albedo * cos` at each texel.
    pub fn diffuse_term(&self) -> Vec<Vec3> {
        self.diffuse
            .iter()
            .map(|d| Vec3::new(d[0], d[1], d[2]) * d[3])
            .collect()
    }
}

/// Reads the frame back as 8-bit sRGB.
pub fn read_frame(ctx: &Context, renderer: &Renderer) -> anyhow::Result<image::RgbaImage> {
    let image = &renderer.camera.frame;
    let bytes = ctx.read_image(
        image,
        vk::vk::ImageAspectFlags::COLOR,
        camera::FRAME_LAYOUT,
        4,
    )?;
    let e = image.extent();
    ImageBuffer::from_raw(e.width, e.height, bytes).context("frame readback has the wrong size")
}

/// Reads back every object's textures of the last frame.
pub fn read_object_maps(ctx: &Context, renderer: &Renderer) -> anyhow::Result<Vec<ObjectMaps>> {
    use vk::vk::{ImageAspectFlags as A, ImageLayout as L};
    let mut out = Vec::new();
    let ot = &renderer.object_textures.targets;
    for (o, name) in renderer.object_names().iter().enumerate() {
        let (depth, diffuse, _) = &ot[o];
        let caustic = &renderer.caustic_map.targets[o].0;
        let shaded = &renderer.composite.targets[o].0;
        let size = depth.extent().width;
        let d = ctx.read_image(depth, A::DEPTH, L::DEPTH_STENCIL_READ_ONLY_OPTIMAL, 4)?;
        let c = ctx.read_image(diffuse, A::COLOR, L::SHADER_READ_ONLY_OPTIMAL, 8)?;
        let k = ctx.read_image(caustic, A::COLOR, L::SHADER_READ_ONLY_OPTIMAL, 8)?;
        let s = ctx.read_image(shaded, A::COLOR, L::SHADER_READ_ONLY_OPTIMAL, 8)?;
        let half4 = |bytes: &[u8]| -> Vec<[f32; 4]> {
            bytemuck::cast_slice::<u8, [u16; 4]>(bytes)
                .iter()
                .map(|t| t.map(|h| half::f16::from_bits(h).to_f32()))
                .collect()
        };
        out.push(ObjectMaps {
            name: name.clone(),
            size,
            depth: bytemuck::cast_slice::<u8, f32>(&d).to_vec(),
            diffuse: half4(&c),
            caustic: bytemuck::cast_slice::<u8, [f32; 2]>(&k).to_vec(),
            shaded: half4(&s),
        });
    }
    Ok(out)
}

/// A linear picture in units of `E0` (row-major), tone-mapped and encoded as the camera
/// pass's sRGB target does: what the GPU's frame would be.
pub fn srgb_image(width: u32, height: u32, linear: &[Vec3]) -> image::RgbaImage {
    ImageBuffer::from_fn(width, height, |x, y| {
        let c = crate::passes::tone_map(linear[(y * width + x) as usize]);
        Rgba([srgb8(c.x), srgb8(c.y), srgb8(c.z), 255])
    })
}

/// Linear to 8-bit sRGB, the encoding of the GPU's sRGB targets.
pub fn srgb8(x: f32) -> u8 {
    let x = x.clamp(0.0, 1.0);
    let s = if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

fn write_png_rgb(path: &Path, size: u32, texels: impl Iterator<Item = Vec3>) -> anyhow::Result<()> {
    let data: Vec<u8> = texels
        .flat_map(|c| [srgb8(c.x), srgb8(c.y), srgb8(c.z)])
        .collect();
    let img: ImageBuffer<Rgb<u8>, _> =
        ImageBuffer::from_raw(size, size, data).context("texture has the wrong size")?;
    img.save(path)
        .with_context(|| format!("cannot write {}", path.display()))
}

fn write_exr(path: &Path, size: u32, texels: impl Iterator<Item = [f32; 4]>) -> anyhow::Result<()> {
    let data: Vec<f32> = texels.flatten().collect();
    let img: ImageBuffer<Rgba<f32>, _> =
        ImageBuffer::from_raw(size, size, data).context("texture has the wrong size")?;
    img.save(path)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Writes each object's depth texture, diffuse map, caustic map and shaded map as PNG
/// (tone-mapped for the eye) and/or EXR (raw floats: depth in every channel; diffuse as
/// albedo and cosine; caustic as `I_c`, plane irradiance, 0, 1; shaded as `I_o`).
pub fn write_dump(
    dir: &Path,
    maps: &[ObjectMaps],
    png: bool,
    exr: bool,
) -> anyhow::Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut written = Vec::new();
    for m in maps {
        let stem = file_stem(&m.name);
        let size = m.size;
        let mut save =
            |what: &str, picture: Vec<Vec3>, floats: Vec<[f32; 4]>| -> anyhow::Result<()> {
                if png {
                    let path = dir.join(format!("{stem}-{what}.png"));
                    write_png_rgb(&path, size, picture.into_iter())?;
                    written.push(path.display().to_string());
                }
                if exr {
                    let path = dir.join(format!("{stem}-{what}.exr"));
                    write_exr(&path, size, floats.into_iter())?;
                    written.push(path.display().to_string());
                }
                Ok(())
            };

        save(
            "depth",
            depth_picture(&m.depth),
            m.depth.iter().map(|d| [*d, *d, *d, 1.0]).collect(),
        )?;

        save("diffuse", m.diffuse_term(), m.diffuse.clone())?;

        save(
            "caustic",
            caustic_picture(&m.caustic),
            m.caustic.iter().map(|c| [c[0], c[1], 0.0, 1.0]).collect(),
        )?;

        let shaded_picture = m
            .shaded
            .iter()
            .map(|s| crate::passes::tone_map(Vec3::new(s[0], s[1], s[2])))
            .collect();
        save("shaded", shaded_picture, m.shaded.clone())?;
    }
    Ok(written)
}

/// A depth texture for the eye: near is bright; no surface is black.
fn depth_picture(depth: &[f32]) -> Vec<Vec3> {
    let (lo, hi) = depth
        .iter()
        .filter(|d| **d < 1.0)
        .fold((1.0f32, 0.0f32), |(lo, hi), d| (lo.min(*d), hi.max(*d)));
    let span = (hi - lo).max(1e-6);
    depth
        .iter()
        .map(|d| {
            if *d >= 1.0 {
                Vec3::ZERO
            } else {
                Vec3::splat(0.15 + 0.85 * (1.0 - (d - lo) / span)).powf(2.2)
            }
        })
        .collect()
}

/// Writes one depth texture (`z'` per texel, 1 where no surface) as
/// `DIR/<name>-depth.png` (as `--dump` draws it) and `.exr` (`z'` in every channel);
/// returns the files written.
pub fn write_depth_texture(
    dir: &Path,
    name: &str,
    size: u32,
    depth: &[f32],
) -> anyhow::Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let stem = file_stem(name);
    let png = dir.join(format!("{stem}-depth.png"));
    write_png_rgb(&png, size, depth_picture(depth).into_iter())?;
    let exr = dir.join(format!("{stem}-depth.exr"));
    write_exr(&exr, size, depth.iter().map(|d| [*d, *d, *d, 1.0]))?;
    Ok(vec![png.display().to_string(), exr.display().to_string()])
}

/// A caustic map for the eye: `I_c` relative to its mean over lit texels, so that
/// patterns read the same whatever the sun's strength.
fn caustic_picture(caustic: &[[f32; 2]]) -> Vec<Vec3> {
    let lit: Vec<f32> = caustic.iter().map(|c| c[0]).filter(|c| *c > 0.0).collect();
    let mean = (lit.iter().sum::<f32>() / lit.len().max(1) as f32).max(1e-9);
    caustic
        .iter()
        .map(|c| Vec3::splat(1.0 - (-0.6 * c[0] / mean).exp()))
        .collect()
}

/// Writes one caustic map (`[I_c, flux per plane area]` per texel, `size` x `size`) as
/// `DIR/<name>-caustic.png` (as `--dump` draws it) and `.exr` (`I_c`, plane irradiance,
/// 0, 1); returns the files written.
pub fn write_caustic_map(
    dir: &Path,
    name: &str,
    size: u32,
    caustic: &[[f32; 2]],
) -> anyhow::Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let stem = file_stem(name);
    let png = dir.join(format!("{stem}-caustic.png"));
    write_png_rgb(&png, size, caustic_picture(caustic).into_iter())?;
    let exr = dir.join(format!("{stem}-caustic.exr"));
    write_exr(&exr, size, caustic.iter().map(|c| [c[0], c[1], 0.0, 1.0]))?;
    Ok(vec![png.display().to_string(), exr.display().to_string()])
}

/// An object's name as a file name.
pub fn file_stem(name: &str) -> String {
    name.replace(|c: char| !c.is_ascii_alphanumeric() && c != '-', "_")
}

/// What `export` writes beside the OBJ files: everything a program needs to put the
/// frame's textures back into the world.
#[derive(Serialize)]
struct ExportFrame<'a> {
    time: f32,
    settings: &'a Settings,
    eta: f32,
    absorption_k: f32,
    fresnel: bool,
    light: ExportLight,
    camera: ExportCamera,
    water: ExportWater,
    objects: Vec<ExportObject<'a>>,
}

#[derive(Serialize)]
struct ExportLight {
    direction: [f32; 3],
    irradiance_e0: f32,
    ambient: f32,
    mean_transmitted_direction: [f32; 3],
}

#[derive(Serialize)]
struct ExportCamera {
    eye: [f32; 3],
    target: [f32; 3],
    fov_y_deg: f32,
    view: [[f32; 4]; 4],
    proj: [[f32; 4]; 4],
}

#[derive(Serialize)]
struct ExportWater {
    obj: String,
    grid: u32,
    triangles: usize,
}

#[derive(Serialize)]
struct ExportObject<'a> {
    name: &'a str,
    obj: String,
    /// `world = a (a_min + x' a_ext) + b (b_min + y' b_ext) + v_r (z_min + z' z_ext)`.
    texture_frame: &'a TextureFrame,
    texture_size: u32,
    /// `v_r (z_min + z'_k z_ext)` per reference plane, `z'_k = (k + 1/2) / N`.
    plane_depths: Vec<f32>,
}

/// Writes the frame's water mesh, every object in world space (OBJ) and `frame.json`.
pub fn export(
    dir: &Path,
    scene: &Scene,
    settings: &Settings,
    time: f32,
) -> anyhow::Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let inputs = FrameInputs::new(scene, settings, time);
    let mut written = Vec::new();
    let water_file = "water.obj".to_string();
    write_obj(&dir.join(&water_file), "water", &inputs.water)?;
    written.push(dir.join(&water_file).display().to_string());
    let mut objects = Vec::new();
    for (o, frame) in scene.objects.iter().zip(&inputs.frames) {
        let stem = o
            .name
            .replace(|c: char| !c.is_ascii_alphanumeric() && c != '-', "_");
        let obj = format!("{stem}.obj");
        write_obj(&dir.join(&obj), &o.name, &o.mesh)?;
        written.push(dir.join(&obj).display().to_string());
        objects.push(ExportObject {
            name: &o.name,
            obj,
            texture_frame: frame,
            texture_size: settings.texture_size,
            plane_depths: (0..settings.planes)
                .map(|k| {
                    frame.min.z + crate::optics::plane_depth(k, settings.planes) * frame.extent.z
                })
                .collect(),
        });
    }
    let camera = scene.camera(settings.size[0], settings.size[1]);
    let light = scene.light_dir();
    let d = &scene.desc;
    let json = ExportFrame {
        time,
        settings,
        eta: d.water.eta,
        absorption_k: d.water.absorption,
        fresnel: d.water.fresnel,
        light: ExportLight {
            direction: light.to_array(),
            irradiance_e0: d.light.irradiance,
            ambient: d.light.ambient,
            mean_transmitted_direction: crate::optics::mean_transmitted(light, d.water.eta)
                .to_array(),
        },
        camera: ExportCamera {
            eye: d.camera.eye,
            target: d.camera.target,
            fov_y_deg: d.camera.fov_y_deg,
            view: camera.view.to_cols_array_2d(),
            proj: camera.proj.to_cols_array_2d(),
        },
        water: ExportWater {
            obj: water_file,
            grid: settings.water_grid,
            triangles: inputs.water.triangle_count(),
        },
        objects,
    };
    let path = dir.join("frame.json");
    std::fs::write(&path, serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path.display().to_string());
    Ok(written)
}

fn write_obj(path: &Path, name: &str, mesh: &Mesh) -> anyhow::Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "# caustics export: {name}, world space, metres, y up")?;
    writeln!(w, "o {name}")?;
    for p in &mesh.positions {
        writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
    }
    for n in &mesh.normals {
        writeln!(w, "vn {} {} {}", n.x, n.y, n.z)?;
    }
    for t in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [t[0] + 1, t[1] + 1, t[2] + 1];
        writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?;
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))
}
