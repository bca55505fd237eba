//! What leaves the renderer: the frame as PNG, every intermediate texture (`--dump`)
//! as PNG for a person and float EXR for a program, and `export`'s geometry and frames.
//!
//! Every file the program writes goes through [`Staged`] (or [`write_atomic`], one file
//! staged alone): it is written to a temporary file in its destination's folder and
//! renamed over the destination only once the whole command has succeeded, so a failed
//! command leaves no file behind, neither a partial one nor a stale temporary.

use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use glam::Vec3;
use image::{ImageBuffer, Rgb, Rgba};
use serde::Serialize;
use tempfile::NamedTempFile;

use crate::optics::TextureFrame;
use crate::passes::{FrameInputs, Renderer, Settings, camera};
use crate::scene::{Mesh, Scene};
use crate::vk::{self, Context};

/// What a staged file's contents are written into: a buffered temporary file beside the
/// destination (it can seek, as image encoders need).
pub type StagedWriter = BufWriter<NamedTempFile>;

/// A file [`Staged::start`] opened and [`Staged::finish`] will stage: its contents go
/// to `writer`, a temporary file beside `path`.
pub struct PendingFile {
    pub writer: StagedWriter,
    path: PathBuf,
}

impl PendingFile {
    /// Where the file goes at the commit.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary file being written (for a program that writes it by name).
    pub fn temporary_path(&self) -> &Path {
        self.writer.get_ref().path()
    }
}

/// Files one command writes, made visible together. Each is written at once to a
/// temporary file in its destination's folder; [`Staged::commit`] renames them all over
/// their destinations. Dropped without a commit (the command failed), it deletes the
/// temporary files and the folders it created, so nothing is left behind.
#[derive(Default)]
pub struct Staged {
    files: Vec<(NamedTempFile, PathBuf)>,
    /// Folders [`Staged::create_dir`] made, outermost first.
    created_dirs: Vec<PathBuf>,
}

impl Staged {
    pub fn new() -> Self {
        Self::default()
    }

    /// Creates `dir` and its missing parents; those made here are removed again (when
    /// empty) if the command fails.
    pub fn create_dir(&mut self, dir: &Path) -> anyhow::Result<()> {
        let missing: Vec<PathBuf> = dir
            .ancestors()
            .filter(|d| !d.as_os_str().is_empty() && std::fs::symlink_metadata(d).is_err())
            .map(Path::to_path_buf)
            .collect();
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        self.created_dirs.extend(missing.into_iter().rev());
        Ok(())
    }

    /// Stages `path` with the contents `write` writes. Fails, leaving nothing, if
    /// `write` fails, if `path` is a folder, or if this command already staged `path`.
    pub fn write_with(
        &mut self,
        path: &Path,
        write: impl FnOnce(&mut StagedWriter) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        let mut file = self.start(path)?;
        write(&mut file.writer).with_context(|| format!("cannot write {}", path.display()))?;
        self.finish(file)
    }

    /// Opens `path` to be written over several steps (an animation, frame by frame);
    /// [`Staged::finish`] stages it. Dropped unfinished, its temporary file is deleted.
    /// Refused, as in [`Staged::write_with`], for a folder or a path already staged.
    pub fn start(&self, path: &Path) -> anyhow::Result<PendingFile> {
        let what = || format!("cannot write {}", path.display());
        anyhow::ensure!(
            !self.files.iter().any(|(_, p)| p == path),
            "{} would be written twice",
            path.display()
        );
        anyhow::ensure!(
            !path.is_dir(),
            "cannot write {}: it is a folder",
            path.display()
        );
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let mut builder = tempfile::Builder::new();
        builder.prefix(".caustics-").suffix(".tmp");
        // The file gets the mode a plainly created one would have (0666 less the umask),
        // not the temporary file's private 0600.
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let tmp = builder.tempfile_in(dir).with_context(what)?;
        Ok(PendingFile {
            writer: BufWriter::new(tmp),
            path: path.to_path_buf(),
        })
    }

    /// Flushes `file` and stages it for the commit.
    pub fn finish(&mut self, file: PendingFile) -> anyhow::Result<()> {
        let PendingFile { writer, path } = file;
        let what = || format!("cannot write {}", path.display());
        anyhow::ensure!(
            !self.files.iter().any(|(_, p)| *p == path),
            "{} would be written twice",
            path.display()
        );
        let tmp = writer
            .into_inner()
            .map_err(|e| anyhow::Error::new(e.into_error()))
            .with_context(what)?;
        self.files.push((tmp, path));
        Ok(())
    }

    /// Stages `path` with `contents`.
    pub fn write(&mut self, path: &Path, contents: impl AsRef<[u8]>) -> anyhow::Result<()> {
        self.write_with(path, |w| Ok(w.write_all(contents.as_ref())?))
    }

    /// Stages an image, encoded as its file name's extension says (PNG or EXR; another
    /// extension fails).
    pub fn image<P>(
        &mut self,
        path: &Path,
        img: &ImageBuffer<P, Vec<P::Subpixel>>,
    ) -> anyhow::Result<()>
    where
        P: image::PixelWithColorType,
        [P::Subpixel]: image::EncodableLayout,
    {
        self.write_with(path, |w| {
            let format = image::ImageFormat::from_path(path)?;
            img.write_to(w, format)?;
            Ok(())
        })
    }

    /// How many files are staged.
    pub fn len(&self) -> usize {
        self.files.len()
    }

    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    /// Renames every staged file over its destination, in the order staged; the paths
    /// written.
    pub fn commit(mut self) -> anyhow::Result<Vec<String>> {
        let files = std::mem::take(&mut self.files);
        let mut written = Vec::with_capacity(files.len());
        for (tmp, path) in files {
            tmp.persist(&path)
                .map_err(|e| anyhow::Error::new(e.error))
                .with_context(|| format!("cannot write {}", path.display()))?;
            // Something is in the created folders now: they stay.
            self.created_dirs.clear();
            written.push(path.display().to_string());
        }
        Ok(written)
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        // Deletes the temporary files first, so that the folders are empty again.
        self.files.clear();
        for dir in self.created_dirs.iter().rev() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

/// Writes one file atomically: the contents `write` writes replace `path` only once
/// they are all written.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut StagedWriter) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let mut staged = Staged::new();
    staged.write_with(path, write)?;
    staged.commit().map(drop)
}

/// Writes one image atomically, encoded as its extension says.
pub fn write_image<P>(path: &Path, img: &ImageBuffer<P, Vec<P::Subpixel>>) -> anyhow::Result<()>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let mut staged = Staged::new();
    staged.image(path, img)?;
    staged.commit().map(drop)
}

/// Whether `path` names a PNG file (`.png`, any case): `render -o` and the viewer's
/// screenshots write nothing else.
pub fn is_png_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
}

/// Refuses objects whose files would collide: two names with the same [`file_stem`]
/// (ignoring case, as some file systems do), or a name whose stem is one of `reserved`
/// (`(stem, what it is)`: files the command writes beside the objects').
pub fn check_file_stems<'a>(
    names: impl IntoIterator<Item = &'a str>,
    reserved: &[(&str, &str)],
) -> anyhow::Result<()> {
    let mut seen: Vec<(String, &str)> = Vec::new();
    for name in names {
        let stem = file_stem(name);
        anyhow::ensure!(
            !stem.is_empty(),
            "an object has an empty name: its files need one"
        );
        let key = stem.to_ascii_lowercase();
        if let Some((_, other)) = seen.iter().find(|(k, _)| *k == key) {
            anyhow::bail!(
                "objects {other:?} and {name:?} would both write their files as {stem:?} \
                 (file names keep only letters, digits and '-'); rename one"
            );
        }
        if let Some((_, what)) = reserved.iter().find(|(r, _)| r.eq_ignore_ascii_case(&key)) {
            anyhow::bail!("object {name:?} would overwrite {what}; rename it");
        }
        seen.push((key, name));
    }
    Ok(())
}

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
    /// The share of each texel's surface the refracted sun reaches (light visibility).
    pub visibility: Vec<f32>,
}

/// The light visibility's depth maps read back (`size` square, row-major, texel `(i, j)`
/// at `((i + 1/2) / size, (j + 1/2) / size)` of its light frame; 1 where nothing is).
pub struct LightMaps {
    pub size: u32,
    /// Along the sun in air (`LightFrames::sun`).
    pub sun: Vec<f32>,
    /// Along `t_mean` under the water (`LightFrames::under_water`).
    pub under_water: Vec<f32>,
}

/// Object names whose dump files would overwrite the light maps' `sun-depth` and
/// `under-water-depth` files.
pub const LIGHT_MAP_STEMS: [(&str, &str); 2] = [
    ("sun", "the sun's depth map sun-depth"),
    ("under-water", "the under-water depth map under-water-depth"),
];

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

/// Reads back every object's textures of the last frame, its shaded maps written first.
pub fn read_object_maps(ctx: &Context, renderer: &mut Renderer) -> anyhow::Result<Vec<ObjectMaps>> {
    renderer.write_shaded_maps(ctx)?;
    use vk::vk::{ImageAspectFlags as A, ImageLayout as L};
    let visibility = ctx.read_buffer(&renderer.light_visibility.visibility)?;
    let visibility: &[f32] = bytemuck::cast_slice(&visibility);
    let mut out = Vec::new();
    for (o, m) in renderer.object_maps().iter().enumerate() {
        let size = m.extent().width;
        let d = ctx.read_image(&m.depth, A::DEPTH, L::DEPTH_STENCIL_READ_ONLY_OPTIMAL, 4)?;
        let c = ctx.read_image(&m.diffuse, A::COLOR, L::SHADER_READ_ONLY_OPTIMAL, 8)?;
        let k = ctx.read_image(&m.caustic, A::COLOR, L::SHADER_READ_ONLY_OPTIMAL, 8)?;
        let s = ctx.read_image(&m.shaded, A::COLOR, L::SHADER_READ_ONLY_OPTIMAL, 8)?;
        let half4 = |bytes: &[u8]| -> Vec<[f32; 4]> {
            bytemuck::cast_slice::<u8, [u16; 4]>(bytes)
                .iter()
                .map(|t| t.map(|h| half::f16::from_bits(h).to_f32()))
                .collect()
        };
        out.push(ObjectMaps {
            name: m.name.clone(),
            size,
            depth: bytemuck::cast_slice::<u8, f32>(&d).to_vec(),
            diffuse: half4(&c),
            caustic: bytemuck::cast_slice::<u8, [f32; 2]>(&k).to_vec(),
            shaded: half4(&s),
            visibility: visibility[o * (size * size) as usize..(o + 1) * (size * size) as usize]
                .to_vec(),
        });
    }
    Ok(out)
}

/// Reads back the light visibility's two depth maps of the last frame.
pub fn read_light_maps(ctx: &Context, renderer: &Renderer) -> anyhow::Result<LightMaps> {
    use crate::passes::light_visibility::LIGHT_DEPTH_LAYOUT;
    use vk::vk::ImageAspectFlags as A;
    let pass = &renderer.light_visibility;
    let read = |image| -> anyhow::Result<Vec<f32>> {
        let bytes = ctx.read_image(image, A::DEPTH, LIGHT_DEPTH_LAYOUT, 4)?;
        Ok(bytemuck::cast_slice::<u8, f32>(&bytes).to_vec())
    };
    Ok(LightMaps {
        size: pass.sun_depth.extent().width,
        sun: read(&pass.sun_depth)?,
        under_water: read(&pass.under_water_depth)?,
    })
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

fn write_png_rgb(
    staged: &mut Staged,
    path: &Path,
    size: u32,
    texels: impl Iterator<Item = Vec3>,
) -> anyhow::Result<()> {
    let data: Vec<u8> = texels
        .flat_map(|c| [srgb8(c.x), srgb8(c.y), srgb8(c.z)])
        .collect();
    let img: ImageBuffer<Rgb<u8>, _> =
        ImageBuffer::from_raw(size, size, data).context("texture has the wrong size")?;
    staged.image(path, &img)
}

fn write_exr(
    staged: &mut Staged,
    path: &Path,
    size: u32,
    texels: impl Iterator<Item = [f32; 4]>,
) -> anyhow::Result<()> {
    let data: Vec<f32> = texels.flatten().collect();
    let img: ImageBuffer<Rgba<f32>, _> =
        ImageBuffer::from_raw(size, size, data).context("texture has the wrong size")?;
    staged.image(path, &img)
}

/// Writes each object's depth texture, diffuse map, caustic map, shaded map and
/// visibility map, and the light's two depth maps, as PNG (tone-mapped for the eye)
/// and/or EXR (raw floats: depth in every channel; diffuse as albedo and cosine; caustic
/// as `I_c`, plane irradiance, 0, 1; shaded as `I_o`; visibility in every channel),
/// staged into `staged`; the files staged. Objects whose files would collide are
/// refused before anything is staged.
pub fn write_dump(
    staged: &mut Staged,
    dir: &Path,
    maps: &[ObjectMaps],
    light: &LightMaps,
    png: bool,
    exr: bool,
) -> anyhow::Result<Vec<String>> {
    check_file_stems(maps.iter().map(|m| m.name.as_str()), &LIGHT_MAP_STEMS)?;
    staged.create_dir(dir)?;
    let mut written = Vec::new();
    for (stem, depth) in [("sun", &light.sun), ("under-water", &light.under_water)] {
        if png {
            let path = dir.join(format!("{stem}-depth.png"));
            write_png_rgb(staged, &path, light.size, depth_picture(depth).into_iter())?;
            written.push(path.display().to_string());
        }
        if exr {
            let path = dir.join(format!("{stem}-depth.exr"));
            write_exr(
                staged,
                &path,
                light.size,
                depth.iter().map(|d| [*d, *d, *d, 1.0]),
            )?;
            written.push(path.display().to_string());
        }
    }
    for m in maps {
        let stem = file_stem(&m.name);
        let size = m.size;
        let mut save =
            |what: &str, picture: Vec<Vec3>, floats: Vec<[f32; 4]>| -> anyhow::Result<()> {
                if png {
                    let path = dir.join(format!("{stem}-{what}.png"));
                    write_png_rgb(staged, &path, size, picture.into_iter())?;
                    written.push(path.display().to_string());
                }
                if exr {
                    let path = dir.join(format!("{stem}-{what}.exr"));
                    write_exr(staged, &path, size, floats.into_iter())?;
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

        save(
            "visibility",
            m.visibility.iter().map(|v| Vec3::splat(*v)).collect(),
            m.visibility.iter().map(|v| [*v, *v, *v, 1.0]).collect(),
        )?;
    }
    Ok(written)
}

/// Writes the fitted planes of a frame (`--planes auto`): `DIR/planes.json` (every
/// object's leaves: texels, plane, depth range, error) and, with `png`, per object
/// `DIR/<name>-planes.png`: its depth texture with each plane's texels outlined, tinted
/// green where the plane's error is within `tolerance` texels and red where it is not.
pub fn write_fitted_planes(
    staged: &mut Staged,
    dir: &Path,
    maps: &[ObjectMaps],
    planes: &[crate::passes::caustic_map::ObjectPlanes],
    tolerance: f32,
    png: bool,
) -> anyhow::Result<Vec<String>> {
    let mut written = Vec::new();
    let path = dir.join("planes.json");
    let json = serde_json::json!({ "tolerance_texels": tolerance, "objects": planes });
    staged.write(&path, serde_json::to_string_pretty(&json)?)?;
    written.push(path.display().to_string());
    if !png {
        return Ok(written);
    }
    for (m, p) in maps.iter().zip(planes) {
        let size = m.size as usize;
        let mut picture = depth_picture(&m.depth);
        for leaf in &p.leaves {
            let [x0, y0, x1, y1] = leaf.rect.map(|v| v as usize);
            let tint = if leaf.error <= tolerance {
                Vec3::new(0.55, 1.0, 0.55)
            } else {
                Vec3::new(1.0, 0.45, 0.45)
            };
            // A sliced leaf's planes across v_r: every other slab darker.
            let [lo, hi] = leaf.depth_range;
            let layer = |d: f32| {
                let k = ((d - lo) / (hi - lo).max(1e-9) * leaf.layers as f32).floor();
                (k.max(0.0) as u32).min(leaf.layers.saturating_sub(1))
            };
            for y in y0..y1.min(size) {
                for x in x0..x1.min(size) {
                    let edge = x == x0 || y == y0 || x + 1 == x1 || y + 1 == y1;
                    let d = m.depth[y * size + x];
                    let band = if leaf.layers >= 2 && d < 1.0 && layer(d) % 2 == 1 {
                        0.7
                    } else {
                        1.0
                    };
                    let px = &mut picture[y * size + x];
                    *px = if edge {
                        Vec3::splat(0.9)
                    } else {
                        *px * tint * band
                    };
                }
            }
        }
        let path = dir.join(format!("{}-planes.png", file_stem(&m.name)));
        write_png_rgb(staged, &path, m.size, picture.into_iter())?;
        written.push(path.display().to_string());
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
/// staged into `staged`; returns the files staged.
pub fn write_depth_texture(
    staged: &mut Staged,
    dir: &Path,
    name: &str,
    size: u32,
    depth: &[f32],
) -> anyhow::Result<Vec<String>> {
    staged.create_dir(dir)?;
    let stem = file_stem(name);
    let png = dir.join(format!("{stem}-depth.png"));
    write_png_rgb(staged, &png, size, depth_picture(depth).into_iter())?;
    let exr = dir.join(format!("{stem}-depth.exr"));
    write_exr(staged, &exr, size, depth.iter().map(|d| [*d, *d, *d, 1.0]))?;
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
/// 0, 1), staged into `staged`; returns the files staged.
pub fn write_caustic_map(
    staged: &mut Staged,
    dir: &Path,
    name: &str,
    size: u32,
    caustic: &[[f32; 2]],
) -> anyhow::Result<Vec<String>> {
    staged.create_dir(dir)?;
    let stem = file_stem(name);
    let png = dir.join(format!("{stem}-caustic.png"));
    write_png_rgb(staged, &png, size, caustic_picture(caustic).into_iter())?;
    let exr = dir.join(format!("{stem}-caustic.exr"));
    write_exr(
        staged,
        &exr,
        size,
        caustic.iter().map(|c| [c[0], c[1], 0.0, 1.0]),
    )?;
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
    /// `K` of red, green and blue, 1/m.
    absorption: [f32; 3],
    fresnel: bool,
    light: ExportLight,
    camera: ExportCamera,
    water: ExportWater,
    objects: Vec<ExportObject<'a>>,
    /// The light visibility's depth maps: their frames (as an object's texture frame,
    /// `v` the light's direction) and their size in texels.
    light_frames: crate::passes::light_visibility::LightFrames,
    light_map_size: u32,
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
    /// The view's up vector (y, or -z looking straight down).
    up: [f32; 3],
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
    albedo: [f32; 3],
    /// `world = a (a_min + x' a_ext) + b (b_min + y' b_ext) + v_r (z_min + z' z_ext)`.
    texture_frame: &'a TextureFrame,
    texture_size: u32,
    /// `v_r (z_min + z'_k z_ext)` per reference plane, `z'_k = (k + 1/2) / N`.
    plane_depths: Vec<f32>,
}

/// Refuses objects whose OBJ files would collide, with each other or with the water's
/// `water.obj`.
pub fn check_export_names(scene: &Scene) -> anyhow::Result<()> {
    check_file_stems(
        scene.objects.iter().map(|o| o.name.as_str()),
        &[("water", "the water's water.obj")],
    )
}

/// What `export` writes beside the OBJ files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExportFormat {
    /// `frame.json`: light, camera, water and every texture frame.
    #[default]
    Obj,
    /// `scene.xml`: the frame as a Mitsuba 3 scene ([`crate::mitsuba`]).
    Mitsuba,
}

/// The file `format` writes beside the OBJ files.
pub fn export_description_file(format: ExportFormat) -> &'static str {
    match format {
        ExportFormat::Obj => "frame.json",
        ExportFormat::Mitsuba => "scene.xml",
    }
}

/// Writes the frame's water mesh, every object in world space (OBJ) and `frame.json`
/// (or, for [`ExportFormat::Mitsuba`], `scene.xml`): all of them, or (on any error)
/// none; the files written.
pub fn export(
    dir: &Path,
    scene: &Scene,
    settings: &Settings,
    time: f32,
    format: ExportFormat,
) -> anyhow::Result<Vec<String>> {
    check_export_names(scene)?;
    let mut staged = Staged::new();
    staged.create_dir(dir)?;
    let inputs = FrameInputs::new(scene, settings, time);
    let water_file = "water.obj".to_string();
    write_obj(&mut staged, &dir.join(&water_file), "water", &inputs.water)?;
    let mut objects = Vec::new();
    for (o, frame) in scene.objects.iter().zip(&inputs.frames) {
        let obj = format!("{}.obj", file_stem(&o.name));
        write_obj(&mut staged, &dir.join(&obj), &o.name, &o.mesh)?;
        objects.push(ExportObject {
            name: &o.name,
            obj,
            albedo: o.albedo.to_array(),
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
        absorption: d.water.absorption,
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
            up: scene.camera_up().to_array(),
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
        light_frames: inputs.light,
        light_map_size: settings.texture_size,
    };
    let text = match format {
        ExportFormat::Obj => serde_json::to_string_pretty(&json)?,
        ExportFormat::Mitsuba => mitsuba_scene(&json, scene),
    };
    staged.write(&dir.join(export_description_file(format)), text)?;
    staged.commit()
}

/// `scene.xml` of the frame `json` describes.
fn mitsuba_scene(json: &ExportFrame<'_>, scene: &Scene) -> String {
    let stems: Vec<String> = scene.objects.iter().map(|o| file_stem(&o.name)).collect();
    let objects = json
        .objects
        .iter()
        .zip(&scene.objects)
        .zip(&stems)
        .map(|((e, o), stem)| crate::mitsuba::Object {
            stem,
            obj: &e.obj,
            albedo: e.albedo,
            tiled: o.tiles.is_some(),
        })
        .collect();
    crate::mitsuba::scene_xml(&crate::mitsuba::Frame {
        time: json.time,
        size: json.settings.size,
        eye: json.camera.eye,
        target: json.camera.target,
        up: json.camera.up,
        fov_y_deg: json.camera.fov_y_deg,
        clip: [crate::scene::NEAR_PLANE, scene.far_plane()],
        light_direction: json.light.direction,
        irradiance: json.light.irradiance_e0,
        ambient: json.light.ambient,
        eta: json.eta,
        absorption: json.absorption,
        fresnel: json.fresnel,
        water_obj: &json.water.obj,
        objects,
    })
}

fn write_obj(staged: &mut Staged, path: &Path, name: &str, mesh: &Mesh) -> anyhow::Result<()> {
    staged.write_with(path, |w| {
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
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every entry of `dir`, by name, sorted.
    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_failing_write_leaves_neither_the_destination_nor_a_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("frame.json");
        let error = write_atomic(&path, |w| {
            w.write_all(b"half of it")?;
            anyhow::bail!("the encoder failed")
        })
        .unwrap_err();
        assert!(
            format!("{error:#}").contains("the encoder failed"),
            "{error:#}"
        );
        assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));

        // An existing file is kept as it was.
        std::fs::write(&path, "old").unwrap();
        assert!(write_atomic(&path, |_| anyhow::bail!("no")).is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(entries(dir.path()), ["frame.json"]);

        // A successful one replaces it, leaving nothing else.
        write_atomic(&path, |w| Ok(w.write_all(b"new")?)).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(entries(dir.path()), ["frame.json"]);
    }

    #[test]
    fn an_image_of_an_unsupported_format_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let img = image::RgbaImage::new(4, 4);
        for name in ["frame.xyz", "frame.jpg", "frame"] {
            assert!(write_image(&dir.path().join(name), &img).is_err(), "{name}");
        }
        assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));
        write_image(&dir.path().join("frame.png"), &img).unwrap();
        assert_eq!(
            image::open(dir.path().join("frame.png")).unwrap().width(),
            4
        );
        assert_eq!(entries(dir.path()), ["frame.png"]);
    }

    #[test]
    fn staged_files_appear_together_at_the_commit_or_not_at_all() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("out/dump");
        {
            let mut staged = Staged::new();
            staged.create_dir(&out).unwrap();
            staged.write(&out.join("a.txt"), "a").unwrap();
            staged.write(&out.join("b.txt"), "b").unwrap();
            assert_eq!(staged.len(), 2);
            assert!(!out.join("a.txt").exists(), "visible before the commit");
            // Dropped without a commit, as a failing command does.
        }
        assert!(
            entries(root.path()).is_empty(),
            "{:?}",
            entries(root.path())
        );

        let mut staged = Staged::new();
        staged.create_dir(&out).unwrap();
        staged.write(&out.join("a.txt"), "a").unwrap();
        let twice = staged.write(&out.join("a.txt"), "again").unwrap_err();
        assert!(twice.to_string().contains("written twice"), "{twice}");
        staged.write(&out.join("b.txt"), "b").unwrap();
        let written = staged.commit().unwrap();
        assert_eq!(written.len(), 2);
        assert_eq!(entries(&out), ["a.txt", "b.txt"]);
        assert_eq!(std::fs::read_to_string(out.join("a.txt")).unwrap(), "a");

        // The mode of a plainly created file, not a temporary file's 0600.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            let plain = root.path().join("plain");
            std::fs::File::create(&plain).unwrap();
            let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode(&out.join("a.txt")), mode(&plain));
        }
    }

    #[test]
    fn a_folder_that_cannot_be_made_is_an_error_and_leaves_nothing() {
        let root = tempfile::tempdir().unwrap();
        let file = root.path().join("taken");
        std::fs::write(&file, "x").unwrap();
        let mut staged = Staged::new();
        staged
            .write(&root.path().join("frame.png.txt"), "frame")
            .unwrap();
        let error = staged.create_dir(&file).unwrap_err();
        assert!(error.to_string().contains("cannot create"), "{error}");
        assert!(staged.create_dir(&file.join("below")).is_err());
        drop(staged);
        assert_eq!(entries(root.path()), ["taken"]);
        // A destination that is a folder is refused when staged.
        let mut staged = Staged::new();
        assert!(staged.write(root.path(), "x").is_err());
    }

    #[test]
    fn names_that_share_a_file_stem_are_refused() {
        for (a, b) in [
            ("a b", "a_b"),
            ("a.b", "a_b"),
            ("a b", "a.b"),
            ("Pool", "pool"),
        ] {
            let error = check_file_stems([a, b], &[]).unwrap_err().to_string();
            assert!(
                error.contains(&format!("{a:?}")) && error.contains(&format!("{b:?}")),
                "{error}"
            );
        }
        check_file_stems(["pool", "teapot", "a-b", "a_b"], &[]).unwrap();
        let error = check_file_stems(["pool", "Water"], &[("water", "water.obj")])
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("\"Water\"") && error.contains("water.obj"),
            "{error}"
        );
        assert!(check_file_stems([""], &[]).is_err());
    }
}
