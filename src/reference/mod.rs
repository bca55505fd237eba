//! The CPU ground truth of one frame: photon tracing through the same water mesh, with
//! exact ray-mesh intersections, against which the GPU's caustic maps and frame are
//! measured (DESIGN "Reference and accuracy").
//!
//! This module owns:
//! - the reference **caustic maps** ([`ReferenceMap`]): per object, per texel of its
//!   texture frame, the two quantities of the GPU's caustic map, estimated from the
//!   photons that land on the texel's visible surface patch:
//!   - `I_c`, the flux per unit area perpendicular to the refracted sunlight at that
//!     surface (paper eq. 3's quantity): each photon of flux `w` adds
//!     `w |n . v_r| / (texel_area |n . t|)`, `n` the face normal, `t` its direction
//!     (`texel_area / |n . v_r|` is the patch's area, `|n . t|` turns irradiance into
//!     flux per perpendicular area; `|n . t|` is clamped at
//!     [`crate::optics::MIN_CROSS_COS`], as on the GPU). On flat water this is the analytic
//!     `E0 |L.y| T / |t.y| exp(-K s)` on any receiver, as the GPU's beams give;
//!   - the flux landed per unit plane area, `w / texel_area`: summed times
//!     `texel_area` it is the map's flux exactly. (The GPU's beams give `I_c |t . v_r|`,
//!     which equals it only where the surface faces `v_r`: a tilted receiver takes in
//!     more or less flux than the planes catch, a model error the comparison shows);
//! - the reference **depth textures**: `z'` of the surface visible along `v_r` at each
//!   texel centre, by an exact ray cast, and there the face's **landing factor**
//!   `|n . t_mean| / |n . v_r|`, with which `crate::accuracy` turns either map's `I_c`
//!   into landed flux;
//! - the reference **image** ([`ReferenceImage`]): eye rays through the water, lit by a
//!   photon-map density estimate of the irradiance;
//! - the **flux budget** ([`Flux`]) of the photons, which closes exactly;
//! - the files a reference run writes and its report ([`summary`]).
//!
//! The model is the GPU's (`glsl/`): the same water triangles with interpolated normals,
//! `eta`, absorption `K` and Fresnel choice, the same texture frames
//! ([`FrameInputs::new`]), the same shading formulas. Where the GPU approximates, the
//! reference is exact: each photon is refracted at its own point with its own
//! interpolated normal (not per beam corner), hits the first surface along its path
//! (objects shadow each other and the pool's rim above the water shadows the water),
//! and lands only where that surface is visible in the object's texture (what the
//! depth texture holds: the first of the object's own triangles along `v_r` that faces
//! against `v_r` by its winding, the object pass culling back faces, at or below the
//! highest water level). What the GPU does not model, neither does this: one bounce of
//! light. Absorption is per colour, along each photon's own path (its weight carries
//! green's, which the caustic maps hold; the image takes red's and blue's from its
//! path) and along eye rays under the water. Surfaces seen directly above the water are
//! shaded as `glsl/direct.frag` shades them, sunlit where a ray to the sun is free. The image's irradiance under water is
//! `sum w / (pi r^2)` over the photons within `r` that landed on surfaces facing the
//! same way (normals within 60 degrees), so that light does not leak round corners.
//!
//! Photon emission: a water triangle is chosen with probability proportional to its
//! projected area `A_w |n_W . L|`, a point uniformly in it; its normal is the normalised
//! barycentric blend of the vertex normals, its direction `refract(L, n, 1/eta)`. Every
//! photon carries `E0 sum(A_w |n_W . L|) / N_h` (times the Fresnel transmittance at
//! its normal when the scene asks for it), `N_h` the photons of its half.
//!
//! Determinism: photons come in fixed chunks of [`CHUNK`], each with its own PCG stream
//! seeded from `(seed, half, chunk)`; chunks run in parallel but are summed in chunk
//! order in `f64`, so that the result is bit-identical for the same `(photons, seed)`
//! whatever the number of threads. Half A is the first `N/2` photons, half B the rest,
//! from independent streams; each half is normalised as a full estimate and the result
//! is their mean, their difference the noise estimate.

mod bvh;
mod image;
mod photons;
pub mod summary;

use std::time::Instant;

use glam::Vec3;
use serde::Serialize;

use crate::optics::TextureFrame;
use crate::passes::{FrameInputs, Settings};
use crate::scene::{Object, Scene};

use bvh::Triangles;

/// Photons per chunk: the unit of parallel work and of the random streams.
pub const CHUNK: u64 = 1 << 16;

/// How the reference is computed.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Config {
    /// Photons traced, both halves together.
    pub photons: u64,
    pub seed: u64,
    /// Density-estimation radius, metres; None = from photon density.
    pub radius: Option<f32>,
    /// Also render the final image.
    pub image: bool,
    /// The image's water reflects the sky, the sun and the geometry above it
    /// ([`crate::passes::Toggles::reflection`]).
    pub reflection: bool,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            photons: 4_000_000,
            seed: 1,
            radius: None,
            image: true,
            reflection: true,
        }
    }
}

/// Where the sunlight entering through the water surface goes, in units of `E0 m^2`.
/// `emitted = shadowed_above_water + absorbed + missed + hidden + in_maps`.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Flux {
    /// Flux of all photons as emitted: through the water surface's projected area,
    /// after the Fresnel transmittance where the scene has it on.
    pub emitted: f64,
    /// Photons whose path to the sun is blocked above the water (pool rim, deck, or a
    /// wave crest at a low sun).
    pub shadowed_above_water: f64,
    /// Lost to absorption in the water before the first hit.
    pub absorbed: f64,
    /// Hit nothing.
    pub missed: f64,
    /// Landed on a surface not visible in its object's texture frame.
    pub hidden: f64,
    /// Landed on visible texels, after absorption.
    pub in_maps: f64,
    /// Not part of `emitted`: reflected at the surface by Fresnel (0 with Fresnel off).
    pub reflected: f64,
}

impl Flux {
    /// `emitted` less the sum of where it went, relative to `emitted`.
    pub fn imbalance(&self) -> f64 {
        let out =
            self.shadowed_above_water + self.absorbed + self.missed + self.hidden + self.in_maps;
        (self.emitted - out) / self.emitted.abs().max(f64::MIN_POSITIVE)
    }
}

/// One object's reference maps, texel `(i, j)` at `(x', y') = ((i + 1/2) / size, (j + 1/2) / size)`, row-major.
#[derive(Clone, Debug)]
pub struct ReferenceMap {
    pub name: String,
    pub size: u32,
    /// Per texel, same layout as output::ObjectMaps::caustic: [I_c, flux per unit plane
    /// area]; the full estimate (mean of the halves). `I_c` is the flux per unit area
    /// perpendicular to the light at the texel's visible surface, the flux is what
    /// landed on that surface per unit texel area (see the module docs).
    pub caustic: Vec<[f32; 2]>,
    /// The same from each of two independent halves of the photons (noise estimate).
    pub halves: [Vec<[f32; 2]>; 2],
    /// z' of the surface visible along v_r at each texel centre (exact ray cast), 1.0
    /// where none: the twin of the GPU depth texture.
    pub depth: Vec<f32>,
    /// Per texel, the visible face's area across mean sunlight `t_mean` per unit texel
    /// area, `|n . t_mean| / |n . v_r|` (0 where no surface, and on faces within 15
    /// degrees of edge-on to `v_r`, silhouettes): `I_c` times it is the flux landed per
    /// texel area, were every photon travelling along `t_mean`.
    pub landing: Vec<f32>,
    /// Flux landed in this map, `E0 m^2` (its share of [`Flux::in_maps`]).
    pub flux: f64,
}

impl ReferenceMap {
    /// Mean `I_c` over the texels with a visible surface, and the relative noise of the
    /// full estimate at texel scale, `rms(A - B) / 2 / mean` over the same texels.
    pub fn noise(&self) -> (f64, f64) {
        let (mut n, mut sum, mut sq) = (0u64, 0.0f64, 0.0f64);
        for (k, d) in self.depth.iter().enumerate() {
            if *d < 1.0 {
                n += 1;
                sum += self.caustic[k][0] as f64;
                let diff = self.halves[0][k][0] as f64 - self.halves[1][k][0] as f64;
                sq += diff * diff;
            }
        }
        if n == 0 {
            return (0.0, 0.0);
        }
        let mean = sum / n as f64;
        let rms = (sq / n as f64).sqrt();
        (mean, if mean > 0.0 { rms / 2.0 / mean } else { 0.0 })
    }
}

/// The reference frame as the eye sees it.
#[derive(Clone, Debug)]
pub struct ReferenceImage {
    pub width: u32,
    pub height: u32,
    /// Linear radiance before tone map, units of E0, row-major from the top row.
    pub linear: Vec<Vec3>,
    pub halves: [Vec<Vec3>; 2],
    /// Tone-mapped sRGB 8-bit, what the GPU frame PNG is.
    pub srgb: ::image::RgbaImage,
}

/// Everything the reference computed for one frame.
#[derive(Clone, Debug)]
pub struct Reference {
    pub maps: Vec<ReferenceMap>,
    pub image: Option<ReferenceImage>,
    pub flux: Flux,
    pub photons: u64,
    pub seed: u64,
    /// Density-estimation radius used for the image, metres.
    pub radius: f32,
    /// Wall-clock seconds of the whole computation.
    pub seconds: f64,
}

/// The frame's geometry, ready for ray casts.
pub(crate) struct Geometry<'a> {
    pub objects: &'a [Object],
    /// Every object's triangles together: what light and eye rays hit.
    pub all: Triangles,
    /// Per triangle of `all`: its object.
    pub owner: Vec<u32>,
    /// Per triangle of `all`: corners and vertex normals.
    pub corners: Vec<[Vec3; 3]>,
    pub normals: Vec<[Vec3; 3]>,
    /// Per object: its own triangles (the texture pass sees only these), indices of
    /// `all` from `first[o]` on.
    pub own: Vec<Triangles>,
    pub first: Vec<u32>,
    /// Per object, per own triangle: whether it faces against `v_r` by its winding,
    /// the faces the object pass draws (it culls back faces).
    pub front: Vec<Vec<bool>>,
    /// The water triangles, their corners and vertex normals.
    pub water: Triangles,
    pub water_corners: Vec<[Vec3; 3]>,
    pub water_normals: Vec<[Vec3; 3]>,
    pub frames: Vec<TextureFrame>,
    pub highest: f32,
    pub lowest: f32,
}

fn triangles_of(mesh: &crate::scene::Mesh) -> (Vec<[Vec3; 3]>, Vec<[Vec3; 3]>) {
    mesh.indices
        .chunks_exact(3)
        .map(|t| {
            let i = [t[0] as usize, t[1] as usize, t[2] as usize];
            (
                i.map(|i| mesh.positions[i]),
                i.map(|i| mesh.normals.get(i).copied().unwrap_or(Vec3::Y)),
            )
        })
        .unzip()
}

impl<'a> Geometry<'a> {
    fn new(scene: &'a Scene, inputs: FrameInputs) -> Self {
        let mut corners = Vec::new();
        let mut normals = Vec::new();
        let mut owner = Vec::new();
        let mut own = Vec::new();
        let mut first = Vec::new();
        for (o, object) in scene.objects.iter().enumerate() {
            let (c, n) = triangles_of(&object.mesh);
            first.push(corners.len() as u32);
            own.push(Triangles::new(&c));
            owner.extend(std::iter::repeat_n(o as u32, c.len()));
            corners.extend(c);
            normals.extend(n);
        }
        let (water_corners, water_normals) = triangles_of(&inputs.water);
        let front = inputs
            .frames
            .iter()
            .enumerate()
            .map(|(o, f)| {
                let end = first.get(o + 1).map_or(corners.len(), |e| *e as usize);
                corners[first[o] as usize..end]
                    .iter()
                    .map(|c| (c[1] - c[0]).cross(c[2] - c[0]).dot(f.v) < 0.0)
                    .collect()
            })
            .collect();
        Self {
            objects: &scene.objects,
            all: Triangles::new(&corners),
            owner,
            corners,
            normals,
            own,
            first,
            front,
            water: Triangles::new(&water_corners),
            water_corners,
            water_normals,
            frames: inputs.frames,
            highest: scene.surface.highest(),
            lowest: scene.surface.lowest(),
        }
    }

    /// The interpolated (shading) normal of triangle `tri` of `all` at `p`.
    pub fn normal(&self, tri: u32, p: Vec3) -> Vec3 {
        interpolate(self.corners[tri as usize], self.normals[tri as usize], p)
    }
}

/// Barycentric coordinates of `p` (on or near the triangle's plane) in `c`.
pub(crate) fn barycentric(c: [Vec3; 3], p: Vec3) -> [f32; 3] {
    let n = (c[1] - c[0]).cross(c[2] - c[0]);
    let nn = n.length_squared();
    if nn <= 0.0 {
        return [1.0 / 3.0; 3];
    }
    let b1 = (p - c[0]).cross(c[2] - c[0]).dot(n) / nn;
    let b2 = (c[1] - c[0]).cross(p - c[0]).dot(n) / nn;
    [1.0 - b1 - b2, b1, b2]
}

/// The normalised blend of vertex normals `n` at `p` in triangle `c`; the face normal
/// where the blend vanishes.
pub(crate) fn interpolate(c: [Vec3; 3], n: [Vec3; 3], p: Vec3) -> Vec3 {
    let b = barycentric(c, p);
    let blend = b[0] * n[0] + b[1] * n[1] + b[2] * n[2];
    blend
        .try_normalize()
        .unwrap_or_else(|| (c[1] - c[0]).cross(c[2] - c[0]).normalize_or(Vec3::Y))
}

fn bar(len: u64, what: &str, progress: bool) -> indicatif::ProgressBar {
    if !progress {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(len),
        indicatif::ProgressDrawTarget::stderr(),
    );
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{msg:>8} {elapsed_precise} [{wide_bar}] {pos}/{len} (eta {eta})",
    ) {
        bar.set_style(style);
    }
    bar.set_message(what.to_string());
    bar
}

/// Computes the reference of the frame at `time`: caustic maps and depth of every
/// object, the flux budget and (with `config.image`) the image.
pub fn render(
    scene: &Scene,
    settings: &Settings,
    time: f32,
    config: &Config,
    progress: bool,
) -> anyhow::Result<Reference> {
    let start = Instant::now();
    settings.validate()?;
    anyhow::ensure!(
        config.photons >= 2,
        "the reference needs at least 2 photons (one per half), got {}",
        config.photons
    );
    if let Some(r) = config.radius {
        anyhow::ensure!(
            r.is_finite() && r > 0.0,
            "the density-estimation radius must be a positive number of metres, got {r}"
        );
    }
    anyhow::ensure!(time.is_finite(), "the time must be finite");
    let inputs = FrameInputs::new(scene, settings, time);
    let geometry = Geometry::new(scene, inputs);

    let traced = photons::trace(scene, settings, &geometry, config, progress);
    let t_mean = crate::optics::mean_transmitted(scene.light_dir(), scene.desc.water.eta);
    let depth = image::depth_textures(&geometry, settings.texture_size, t_mean);
    let size = settings.texture_size;
    let maps = scene
        .objects
        .iter()
        .enumerate()
        .map(|(o, object)| {
            let halves = traced.maps[o].clone().map(|h| {
                h.iter()
                    .map(|t| [t[0] as f32, t[1] as f32])
                    .collect::<Vec<_>>()
            });
            let caustic = traced.maps[o][0]
                .iter()
                .zip(&traced.maps[o][1])
                .map(|(a, b)| [(0.5 * (a[0] + b[0])) as f32, (0.5 * (a[1] + b[1])) as f32])
                .collect();
            ReferenceMap {
                name: object.name.clone(),
                size,
                caustic,
                halves,
                depth: depth[o].0.clone(),
                landing: depth[o].1.clone(),
                flux: traced.map_flux[o],
            }
        })
        .collect();

    // About 64 photons per disc on flat water.
    let radius = config.radius.unwrap_or_else(|| {
        (64.0 * traced.projected_area / (std::f64::consts::PI * config.photons as f64)).sqrt()
            as f32
    });
    let radius = if radius.is_finite() && radius > 0.0 {
        radius
    } else {
        1e-3
    };
    let image = config.image.then(|| {
        image::render_image(
            scene,
            settings,
            &geometry,
            &traced.photons,
            radius,
            config,
            progress,
        )
    });
    Ok(Reference {
        maps,
        image,
        flux: traced.flux,
        photons: config.photons,
        seed: config.seed,
        radius,
        seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests;
