//! Photon tracing: emission at the water surface, the first hit under water, deposits
//! into the caustic maps and the photon map (see the module docs of [`super`]).

use glam::Vec3;
use rand::RngExt as _;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use super::{CHUNK, Config, Flux, Geometry};
use crate::optics::{fresnel_reflectance, refract};
use crate::passes::Settings;
use crate::scene::Scene;

/// A photon where it landed, for the image's density estimate.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Photon {
    pub position: [f32; 3],
    /// Flux after green's absorption (the caustic maps'), normalised as its half's
    /// estimate (`E0 m^2`).
    pub weight: f32,
    /// Metres it travelled under the water: red and blue are absorbed along it too.
    pub path: f32,
    /// Shading normal of the surface it landed on.
    pub normal: [f32; 3],
    pub half: u8,
}

/// What tracing all photons gives.
pub(crate) struct Traced {
    /// Per object, per half, per texel: `[I_c, flux per plane area]`.
    pub maps: Vec<[Vec<[f64; 2]>; 2]>,
    /// Per object: flux landed in its map (full estimate).
    pub map_flux: Vec<f64>,
    pub flux: Flux,
    /// Every photon that landed, in emission order (empty without the image).
    pub photons: Vec<Photon>,
    /// `sum(A_w |n_W . L|)` over the water triangles.
    pub projected_area: f64,
}

/// Where one chunk's photons went.
#[derive(Default)]
struct ChunkOut {
    /// `(object, texel, I_c, flux per plane area)`.
    deposits: Vec<(u32, u32, f32, f32)>,
    flux: Flux,
    map_flux: Vec<f64>,
    photons: Vec<Photon>,
}

/// One chunk's job: `count` photons of half `half`, chunk index `index` in that half.
#[derive(Clone, Copy)]
struct Job {
    half: u8,
    index: u64,
    count: u64,
}

/// A PCG stream that depends only on `(seed, half, chunk)`.
fn stream(seed: u64, half: u8, index: u64) -> Pcg64 {
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let state = ((mix(seed) as u128) << 64) | mix(seed ^ 0x9e37_79b9_7f4a_7c15) as u128;
    let stream = ((half as u128) << 64) | index as u128;
    Pcg64::new(state, stream)
}

/// Emission over the water: the cumulative projected area of its triangles.
struct Emitter {
    cdf: Vec<f64>,
    total: f64,
}

impl Emitter {
    fn new(geometry: &Geometry, light: Vec3) -> Self {
        let mut cdf = Vec::with_capacity(geometry.water_corners.len());
        let mut total = 0.0f64;
        for c in &geometry.water_corners {
            let cross = (c[1] - c[0]).cross(c[2] - c[0]);
            // A_w max(0, n_W . -L) = max(0, -cross . L) / 2: only the side facing the
            // sun takes in light (the triangles wind counter-clockwise seen from above).
            let projected = 0.5 * (-cross.dot(light)).max(0.0) as f64;
            if projected.is_finite() {
                total += projected;
            }
            cdf.push(total);
        }
        Self { cdf, total }
    }

    /// The triangle whose share of the total holds `u` in `[0, 1)`.
    fn pick(&self, u: f64) -> usize {
        let x = u * self.total;
        self.cdf
            .partition_point(|c| *c <= x)
            .min(self.cdf.len().saturating_sub(1))
    }
}

pub(crate) fn trace(
    scene: &Scene,
    settings: &Settings,
    geometry: &Geometry,
    config: &Config,
    progress: bool,
) -> Traced {
    let d = &scene.desc;
    let light = scene.light_dir();
    let emitter = Emitter::new(geometry, light);
    let size = settings.texture_size;
    let texels = (size * size) as usize;
    let objects = geometry.objects.len();
    let halves = [config.photons / 2, config.photons - config.photons / 2];
    let mut jobs = Vec::new();
    for (h, &n) in halves.iter().enumerate() {
        for index in 0..n.div_ceil(CHUNK) {
            jobs.push(Job {
                half: h as u8,
                index,
                count: CHUNK.min(n - index * CHUNK),
            });
        }
    }
    let mut traced = Traced {
        maps: (0..objects)
            .map(|_| [vec![[0.0; 2]; texels], vec![[0.0; 2]; texels]])
            .collect(),
        map_flux: vec![0.0; objects],
        flux: Flux::default(),
        photons: Vec::new(),
        projected_area: emitter.total,
    };
    if emitter.total <= 0.0 {
        return traced;
    }
    let e0 = d.light.irradiance as f64;
    let ctx = Context {
        geometry,
        emitter: &emitter,
        light,
        eta: d.water.eta,
        absorption: d.water.map_absorption(),
        fresnel: d.water.fresnel,
        size,
        // The flux a photon of each half carries as that half's estimate.
        weights: halves.map(|n| e0 * emitter.total / n.max(1) as f64),
        keep_photons: config.image,
        seed: config.seed,
    };
    let bar = super::bar(config.photons, "photons", progress);
    // Batches of chunks in parallel, summed in chunk order.
    let batch = 2 * rayon::current_num_threads().max(1);
    for group in jobs.chunks(batch) {
        let outs: Vec<ChunkOut> = group.par_iter().map(|job| ctx.chunk(*job)).collect();
        for (job, out) in group.iter().zip(outs) {
            let h = job.half as usize;
            for (o, texel, ic, plane) in out.deposits {
                let t = &mut traced.maps[o as usize][h][texel as usize];
                t[0] += ic as f64;
                t[1] += plane as f64;
            }
            let (f, g) = (&mut traced.flux, &out.flux);
            f.emitted += g.emitted;
            f.shadowed_above_water += g.shadowed_above_water;
            f.absorbed += g.absorbed;
            f.missed += g.missed;
            f.hidden += g.hidden;
            f.in_maps += g.in_maps;
            f.reflected += g.reflected;
            for (a, b) in traced.map_flux.iter_mut().zip(&out.map_flux) {
                *a += b;
            }
            traced.photons.extend(out.photons);
            bar.inc(job.count);
        }
    }
    bar.finish_and_clear();
    traced
}

/// What every chunk reads.
struct Context<'a> {
    geometry: &'a Geometry<'a>,
    emitter: &'a Emitter,
    light: Vec3,
    eta: f32,
    absorption: f32,
    fresnel: bool,
    size: u32,
    weights: [f64; 2],
    keep_photons: bool,
    seed: u64,
}

/// Distances below this along a ray count as the ray's own start (metres).
const EPSILON: f32 = 1e-4;

impl Context<'_> {
    fn chunk(&self, job: Job) -> ChunkOut {
        let g = self.geometry;
        let mut rng = stream(self.seed, job.half, job.index);
        let mut out = ChunkOut {
            map_flux: vec![0.0; g.objects.len()],
            ..Default::default()
        };
        let weight = self.weights[job.half as usize];
        // Each photon's share of the full estimate (the mean of the halves).
        let share = 0.5 * weight;
        for _ in 0..job.count {
            let tri = self.emitter.pick(rng.random::<f64>());
            let (u1, u2): (f32, f32) = (rng.random(), rng.random());
            let c = g.water_corners[tri];
            let r = u1.sqrt();
            let b = [1.0 - r, r * (1.0 - u2), r * u2];
            let p = b[0] * c[0] + b[1] * c[1] + b[2] * c[2];
            let n = super::interpolate(c, g.water_normals[tri], p);
            let transmit = if self.fresnel {
                1.0 - fresnel_reflectance(n.dot(self.light).abs(), self.eta) as f64
            } else {
                1.0
            };
            out.flux.reflected += share * (1.0 - transmit);
            let flux = share * transmit;
            out.flux.emitted += flux;
            // Blocked above the water by an object, or by a crest of the water itself.
            let crest = |other: u32, _: Vec3| other as usize != tri;
            if g.all
                .first(p, -self.light, EPSILON, f32::INFINITY)
                .is_some()
                || g.water
                    .cast(p, -self.light, EPSILON, f32::INFINITY, crest)
                    .is_some()
            {
                out.flux.shadowed_above_water += flux;
                continue;
            }
            let Some(t) = refract(self.light, n, 1.0 / self.eta).and_then(|t| t.try_normalize())
            else {
                out.flux.missed += flux;
                continue;
            };
            let Some(hit) = g.all.first(p, t, 1e-6, f32::INFINITY) else {
                out.flux.missed += flux;
                continue;
            };
            let q = p + hit.t * t;
            let kept = (-(self.absorption as f64) * hit.t as f64).exp();
            out.flux.absorbed += flux * (1.0 - kept);
            let landed = flux * kept;
            let o = g.owner[hit.triangle as usize] as usize;
            if self.keep_photons {
                out.photons.push(Photon {
                    position: q.to_array(),
                    weight: (weight * transmit * kept) as f32,
                    path: hit.t,
                    normal: g.normal(hit.triangle, q).to_array(),
                    half: job.half,
                });
            }
            match self.texel(o, hit.triangle - g.first[o], q) {
                Some(texel) => {
                    let f = &g.frames[o];
                    let area = f.texel_area([self.size, self.size]) as f64;
                    // Flux landed per unit plane area: the texel's surface patch
                    // projects onto `texel_area` along v_r.
                    let plane = weight * transmit * kept / area;
                    // Per unit area perpendicular to the photon's ray: the patch's own
                    // area is `texel_area / |n . v_r|`, its irradiance `|n . t|` of that.
                    let c = g.corners[hit.triangle as usize];
                    let n = (c[1] - c[0]).cross(c[2] - c[0]).normalize_or(Vec3::Y);
                    let intensity = crate::optics::surface_intensity(plane, n, f.v, t);
                    out.deposits
                        .push((o as u32, texel, intensity as f32, plane as f32));
                    out.flux.in_maps += landed;
                    out.map_flux[o] += landed;
                }
                None => out.flux.hidden += landed,
            }
        }
        out
    }

    /// The texel of object `o`'s maps where point `q` on its own triangle `local` lands,
    /// if `q` is what its texture shows there: on a triangle facing against `v_r` (the
    /// object pass culls back faces), below the highest water level (it draws nothing
    /// above it) and not hidden along `v_r` by the object's own such faces.
    fn texel(&self, o: usize, local: u32, q: Vec3) -> Option<u32> {
        let g = self.geometry;
        if q.y > g.highest {
            return None;
        }
        let front = &g.front[o];
        if !front[local as usize] {
            return None;
        }
        let f = &g.frames[o];
        let highest = g.highest;
        let blocked = g.own[o].cast(q, -f.v, EPSILON, f32::INFINITY, |tri, p| {
            tri != local && front[tri as usize] && p.y <= highest
        });
        if blocked.is_some() {
            return None;
        }
        let x = f.to_texture(q);
        let size = self.size as f32;
        let (i, j) = ((x.x * size).floor(), (x.y * size).floor());
        if !(0.0..size).contains(&i) || !(0.0..size).contains(&j) {
            return None;
        }
        Some(j as u32 * self.size + i as u32)
    }
}
