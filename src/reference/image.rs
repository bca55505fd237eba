//! The reference depth textures (exact casts along `v_r`) and the reference image: eye
//! rays through the water, lit by a photon-map estimate of the irradiance.

use glam::{DVec3, Vec2, Vec3, Vec4};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use super::bvh::Hit;
use super::photons::Photon;
use super::{Geometry, ReferenceImage};
use crate::gpu_shared::WATER_CONTACT;
use crate::optics::{self, fresnel_reflectance, refract};
use crate::output::srgb_image;
use crate::passes::Settings;
use crate::scene::{Object, Scene};

/// Per object, per texel centre: `z'` of the first of its front faces (facing against
/// `v_r`) along `+v_r` at or below the highest water level (what the object pass
/// draws), 1 where there is none; and that face's `|n . t_mean| / |n . v_r|`, its area
/// across mean sunlight per unit texel area (0 where none, or where the face is within
/// 15 degrees of edge-on to `v_r`).
pub(crate) fn depth_textures(
    geometry: &Geometry,
    size: u32,
    t_mean: Vec3,
) -> Vec<(Vec<f32>, Vec<f32>)> {
    let highest = geometry.highest;
    geometry
        .frames
        .iter()
        .enumerate()
        .map(|(o, f)| {
            let (own, front) = (&geometry.own[o], &geometry.front[o]);
            (0..size * size)
                .into_par_iter()
                .map(|k| {
                    let (i, j) = (k % size, k / size);
                    let x = (i as f32 + 0.5) / size as f32;
                    let y = (j as f32 + 0.5) / size as f32;
                    let origin = f.to_world(Vec3::new(x, y, 0.0));
                    own.cast(origin, f.v, 0.0, f32::INFINITY, |tri, p| {
                        front[tri as usize] && p.y <= highest
                    })
                    .map_or((1.0, 0.0), |h| {
                        let c = geometry.corners[(geometry.first[o] + h.triangle) as usize];
                        let n = (c[1] - c[0]).cross(c[2] - c[0]).normalize_or(f.v);
                        // Faces within 75 degrees of edge-on: a texel there spans more
                        // surface than its I_c can speak for (silhouettes); left out.
                        let facing = n.dot(f.v).abs();
                        let landing = if facing < 0.25 {
                            0.0
                        } else {
                            n.dot(t_mean).abs() / facing
                        };
                        (f.to_texture(origin + h.t * f.v).z.min(1.0), landing)
                    })
                })
                .unzip()
        })
        .collect()
}

/// The procedural albedo of `glsl/common.glsl`'s `albedo_at`.
pub(crate) fn albedo_at(object: &Object, p: Vec3, n: Vec3) -> Vec3 {
    let Some(t) = object.tiles else {
        return object.albedo;
    };
    let an = n.abs();
    let uv = if an.y > an.x.max(an.z) {
        Vec2::new(p.x, p.z)
    } else if an.x > an.z {
        Vec2::new(p.z, p.y)
    } else {
        Vec2::new(p.x, p.y)
    };
    let s = uv / t.size + 0.5;
    let cell = s - s.floor();
    let edge = cell.min(Vec2::ONE - cell) * t.size;
    if edge.x.min(edge.y) < 0.5 * t.grout_width {
        Vec3::from(t.grout)
    } else {
        object.albedo
    }
}

/// The photon map: irradiance at a surface point from the photons within `radius`.
pub(crate) struct PhotonMap<'a> {
    photons: &'a [Photon],
    tree: Option<ImmutableKdTree<f32, 3>>,
    radius: f32,
    /// Per colour, its absorption beyond green's (which the weights carry), 1/m.
    beyond_green: DVec3,
}

impl<'a> PhotonMap<'a> {
    pub(crate) fn new(photons: &'a [Photon], radius: f32, absorption: [f32; 3]) -> Self {
        let positions: Vec<[f32; 3]> = photons.iter().map(|p| p.position).collect();
        let k = Vec3::from(absorption).as_dvec3();
        Self {
            photons,
            tree: (!positions.is_empty()).then(|| ImmutableKdTree::new_from_slice(&positions)),
            radius,
            beyond_green: k - DVec3::splat(k.y),
        }
    }

    /// Irradiance of each colour at `p` with shading normal `n` from each half (`E0`
    /// units): `sum w e^(-(K - K_g) s) / (pi r^2)` over the photons within `r` that
    /// landed on a surface facing the same way (so that light does not leak round
    /// corners and through thin walls), `s` each photon's own path under the water.
    pub(crate) fn irradiance(&self, p: Vec3, n: Vec3) -> [DVec3; 2] {
        let mut sum = [DVec3::ZERO; 2];
        let Some(tree) = &self.tree else {
            return sum;
        };
        let r2 = self.radius * self.radius;
        for nb in tree.within_unsorted::<SquaredEuclidean>(&p.to_array(), r2) {
            let ph = &self.photons[nb.item as usize];
            if Vec3::from(ph.normal).dot(n) > 0.5 {
                let colour = (-self.beyond_green * ph.path as f64).exp();
                sum[ph.half as usize] += ph.weight as f64 * colour;
            }
        }
        let disc = std::f64::consts::PI * (r2 as f64);
        sum.map(|s| s / disc)
    }
}

pub(crate) fn render_image(
    scene: &Scene,
    settings: &Settings,
    geometry: &Geometry,
    photons: &[Photon],
    radius: f32,
    config: &super::Config,
    progress: bool,
) -> ReferenceImage {
    let [width, height] = settings.size;
    let d = &scene.desc;
    let camera = scene.camera(width, height);
    let inverse = (camera.proj * camera.view).inverse();
    let light = scene.light_dir();
    let e0 = d.light.irradiance;
    let ambient = d.light.ambient;
    let sky = Vec3::from(d.light.sky) * e0;
    let deep = Vec3::from(d.water.deep);
    let eta = d.water.eta;
    let absorption = Vec3::from(d.water.absorption);
    let map = PhotonMap::new(photons, radius, d.water.absorption);
    let lowest = geometry.lowest;
    let unproject = |x: f32, y: f32, z: f32| {
        let h = inverse * Vec4::new(x, y, z, 1.0);
        h.truncate() / h.w
    };
    let reflection = config.reflection;
    // What the eye sees of the sky along `dir` (a constant colour without reflection).
    let sky_along = |dir: Vec3| {
        if reflection {
            optics::sky_radiance(dir, Vec3::from(d.light.sky), light) * e0
        } else {
            sky
        }
    };
    // A surface above the water hit at `hit` along the ray from `origin` in `dir`,
    // shaded as `glsl/direct.frag` shades it: sunlit only where nothing stands between
    // the point and the sun.
    let in_air = |hit: Hit, origin: Vec3, dir: Vec3| {
        let p = origin + hit.t * dir;
        // The side the ray meets (a plane seen from below is not sunlit).
        let mut n = geometry.normal(hit.triangle, p);
        if n.dot(dir) > 0.0 {
            n = -n;
        }
        let obj = &geometry.objects[geometry.owner[hit.triangle as usize] as usize];
        let cos = n.dot(-light).max(0.0);
        let sun = if cos > 0.0
            && geometry
                .all
                .first(p + 1e-4 * n, -light, 1e-4, f32::INFINITY)
                .is_some()
        {
            0.0
        } else {
            cos
        };
        albedo_at(obj, p, n) * (sun + ambient) * e0
    };
    // Along the reflected ray from water point `p`: the first surface above the water,
    // else the sky (`reflected` of `glsl/water.frag`, which marches the mirror view).
    let reflected = |p: Vec3, r: Vec3| {
        if r.y > 1e-4 {
            let above = lowest + WATER_CONTACT;
            if let Some(hit) = geometry
                .all
                .cast(p, r, 1e-6, f32::INFINITY, |_, q| q.y >= above)
            {
                return in_air(hit, p, r);
            }
        }
        sky_along(r)
    };
    let bar = super::bar(height as u64, "image", progress);
    let pixel = |i: u32, j: u32| -> [Vec3; 2] {
        let x = (i as f32 + 0.5) / width as f32 * 2.0 - 1.0;
        let y = (j as f32 + 0.5) / height as f32 * 2.0 - 1.0;
        let near = unproject(x, y, 0.0);
        let far = unproject(x, y, 1.0);
        let Some(dir) = (far - near).try_normalize() else {
            return [sky_along(Vec3::Y); 2];
        };
        let water = geometry.water.first(near, dir, 0.0, f32::INFINITY);
        // Below the lowest water level objects are seen only through the water.
        let object = geometry
            .all
            .cast(near, dir, 0.0, f32::INFINITY, |_, p| p.y >= lowest);
        if let Some(o) = object.filter(|o| water.is_none_or(|w| o.t <= w.t)) {
            [in_air(o, near, dir); 2]
        } else if let Some(w) = water {
            let p = near + w.t * dir;
            let tri = w.triangle as usize;
            let mut n =
                super::interpolate(geometry.water_corners[tri], geometry.water_normals[tri], p);
            if n.dot(dir) > 0.0 {
                n = -n;
            }
            let seen = refract(dir, n, 1.0 / eta)
                .and_then(|r| r.try_normalize())
                .and_then(|r| {
                    let hit = geometry.all.first(p, r, 1e-6, f32::INFINITY)?;
                    let q = p + hit.t * r;
                    let nq = geometry.normal(hit.triangle, q);
                    let obj = &geometry.objects[geometry.owner[hit.triangle as usize] as usize];
                    let albedo = albedo_at(obj, q, nq);
                    let e = map.irradiance(q, nq);
                    // Absorbed along the eye's path under the water, per colour.
                    let eye_path = (-absorption * hit.t).exp();
                    Some(e.map(|e| albedo * (e.as_vec3() + Vec3::splat(ambient * e0)) * eye_path))
                })
                .unwrap_or([deep; 2]);
            let reflectance = fresnel_reflectance(n.dot(dir).abs(), eta);
            if reflection {
                let r = dir - 2.0 * n.dot(dir) * n;
                let seen_above = reflected(p, r);
                seen.map(|s| s.lerp(seen_above, reflectance))
            } else if d.water.fresnel {
                seen.map(|s| s.lerp(sky, reflectance))
            } else {
                seen
            }
        } else {
            [sky_along(dir); 2]
        }
    };
    let rows: Vec<Vec<[Vec3; 2]>> = (0..height)
        .into_par_iter()
        .map(|j| {
            let row = (0..width).map(|i| pixel(i, j)).collect();
            bar.inc(1);
            row
        })
        .collect();
    bar.finish_and_clear();
    let halves: [Vec<Vec3>; 2] =
        [0, 1].map(|h| rows.iter().flatten().map(|p| p[h]).collect::<Vec<_>>());
    let linear: Vec<Vec3> = halves[0]
        .iter()
        .zip(&halves[1])
        .map(|(a, b)| 0.5 * (*a + *b))
        .collect();
    let srgb = srgb_image(width, height, &linear);
    ReferenceImage {
        width,
        height,
        linear,
        halves,
        srgb,
    }
}
