//! The method's formulas on the CPU, the twins of `glsl/common.glsl`.
//!
//! The GPU computes these per vertex and per fragment; the CPU computes them for each
//! object's texture frame (once a frame), for `export`, and in tests that check the
//! GPU against analytic values. Keep the two files in step: tests compare them.

use glam::{Vec2, Vec3};
use serde::Serialize;

use crate::scene::Mesh;

/// GLSL's `refract`: `i` the incident direction, `n` the normal facing against it,
/// `eta` the ratio of indices (from / to). `None` on total internal reflection.
pub fn refract(i: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos = n.dot(i);
    let k = 1.0 - eta * eta * (1.0 - cos * cos);
    (k >= 0.0).then(|| eta * i - (eta * cos + k.sqrt()) * n)
}

/// Unpolarised Fresnel reflectance at an interface from index 1 to index `eta`, for a
/// ray meeting it with `cos_i = |cos|` of the incidence angle.
pub fn fresnel_reflectance(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin_t2 = (1.0 - cos_i * cos_i) / (eta * eta);
    let cos_t = (1.0 - sin_t2).max(0.0).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// Radiance of the sky along unit direction `d`, in units of `E0` (`sky_radiance` of
/// `glsl/common.glsl`): the colour `sky` overhead, paler toward the horizon (directions
/// below it see the horizon's), an aureole round the sun (`light` is the direction
/// sunlight travels), and the sun's disc, whose radiance `E0 / (pi r^2)` delivers `E0`
/// over its solid angle.
pub fn sky_radiance(d: Vec3, sky: Vec3, light: Vec3) -> Vec3 {
    let whitest = sky.max_element();
    let horizon = sky.lerp(Vec3::splat(whitest), 0.6);
    let base = horizon.lerp(sky, d.y.clamp(0.0, 1.0).sqrt());
    let c = d.dot(-light).max(0.0);
    let aureole = 0.5 * c.powf(12.0) + 2.0 * c.powf(400.0);
    let r = crate::gpu_shared::SUN_ANGULAR_RADIUS;
    let disc = if c >= r.cos() {
        1.0 / (std::f32::consts::PI * r * r)
    } else {
        0.0
    };
    base + Vec3::splat(aureole + disc)
}

/// The direction in which sunlight travels under flat water, `t_mean` in DESIGN: what
/// the diffuse map's cosine is taken against.
pub fn mean_transmitted(light: Vec3, eta: f32) -> Vec3 {
    refract(light, Vec3::Y, 1.0 / eta).unwrap_or(light)
}

/// An object's texture frame (DESIGN "the object frame"): the orthonormal basis
/// `(a, b, v_r)` with `a x b = v_r`, and the object's box in it. A texel `(x', y')` of
/// any of the object's textures and a depth `z'` map to the world point
/// `a (a_min + x' a_ext) + b (b_min + y' b_ext) + v_r (z_min + z' z_ext)`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TextureFrame {
    pub a: Vec3,
    pub b: Vec3,
    /// The refracted viewing ray `v_r` the box is aligned to.
    pub v: Vec3,
    /// `(a_min, b_min, z_min)`: the box's corner, in the basis.
    pub min: Vec3,
    /// `(a_ext, b_ext, z_ext)`: the box's size, in the basis.
    pub extent: Vec3,
}

impl TextureFrame {
    /// The frame of the part of `mesh` below `clip_y` (the highest the water reaches:
    /// what is above is seen directly, never through the water), seen from `eye` through
    /// the rest plane of water with index `eta`.
    pub fn of_mesh(eye: Vec3, mesh: &Mesh, clip_y: f32, eta: f32) -> TextureFrame {
        Self::of_clipped(eye, mesh, &clipped_points(mesh, clip_y, true), eta)
    }

    /// As [`TextureFrame::of_mesh`], from the part of `mesh` below the clip already
    /// found (`clipped_points(mesh, clip_y, true)`); the whole mesh where that is empty.
    pub fn of_clipped(eye: Vec3, mesh: &Mesh, below: &[Vec3], eta: f32) -> TextureFrame {
        let points = if below.is_empty() {
            &mesh.positions[..]
        } else {
            below
        };
        Self::new(eye, points, eta)
    }

    /// The frame of an object with vertices `points`, seen from `eye` through the rest
    /// plane of water with index `eta`.
    pub fn new(eye: Vec3, points: &[Vec3], eta: f32) -> TextureFrame {
        let (lo, hi) = points.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let centre = 0.5 * (lo + hi);
        let view = (centre - eye).normalize_or(Vec3::NEG_Y);
        // Eye rays to an object above the eye never cross the water: no refraction.
        let v = if view.y < 0.0 {
            refract(view, Vec3::Y, 1.0 / eta).unwrap_or(view)
        } else {
            view
        };
        Self::along(v, points)
    }

    /// The box along direction `v` (normalised) around `points`: a light's frame.
    pub fn along(v: Vec3, points: &[Vec3]) -> TextureFrame {
        let hint = if v.cross(Vec3::Y).length() < 1e-3 {
            Vec3::NEG_Z
        } else {
            Vec3::Y
        };
        let a = v.cross(hint).normalize();
        let b = v.cross(a);
        let (mut min, mut max) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for p in points {
            let q = Vec3::new(p.dot(a), p.dot(b), p.dot(v));
            min = min.min(q);
            max = max.max(q);
        }
        // A margin keeps surfaces off the box's faces, where z' = 0 or 1 would sit on a
        // slab boundary and silhouettes on the texture's edge.
        let margin = 0.01 * (max - min).max_element() + 1e-3;
        let min = min - Vec3::splat(margin);
        let extent = max - min + Vec3::splat(margin);
        TextureFrame {
            a,
            b,
            v,
            min,
            extent,
        }
    }

    /// `(x', y', z')` of a world point.
    pub fn to_texture(&self, p: Vec3) -> Vec3 {
        (Vec3::new(p.dot(self.a), p.dot(self.b), p.dot(self.v)) - self.min) / self.extent
    }

    pub fn to_world(&self, t: Vec3) -> Vec3 {
        let q = self.min + t * self.extent;
        self.a * q.x + self.b * q.y + self.v * q.z
    }

    /// World area of one texel on a reference plane, for a `size` texture.
    pub fn texel_area(&self, size: [u32; 2]) -> f32 {
        self.extent.x / size[0] as f32 * self.extent.y / size[1] as f32
    }
}

/// The part of `mesh` below height `y` (`below`) or above it: its vertices there, and
/// where its edges cross `y`.
pub fn clipped_points(mesh: &Mesh, y: f32, below: bool) -> Vec<Vec3> {
    let keep = |p: &Vec3| if below { p.y <= y } else { p.y >= y };
    let mut points: Vec<Vec3> = mesh.positions.iter().copied().filter(keep).collect();
    for t in mesh.indices.chunks_exact(3) {
        for (i, j) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (p, q) = (mesh.positions[i as usize], mesh.positions[j as usize]);
            if (p.y - y) * (q.y - y) < 0.0 {
                points.push(p + (q - p) * ((y - p.y) / (q.y - p.y)));
            }
        }
    }
    points
}

/// Smallest `|n . t|` an intensity on a surface divides by, and the water contact
/// distance under which a surface counts as under the water: shared with the shaders.
pub use crate::gpu_shared::{MIN_CROSS_COS, WATER_CONTACT};

/// `z'_k` of reference plane `k` of `n`: the middle of its slab `[k/n, (k+1)/n)`.
pub fn plane_depth(k: u32, n: u32) -> f32 {
    (k as f32 + 0.5) / n as f32
}

/// The slab of `n` that holds normalised depth `z`, or `None` outside `[0, 1)`.
pub fn slab_of(z: f32, n: u32) -> Option<u32> {
    (0.0..1.0)
        .contains(&z)
        .then(|| ((z * n as f32) as u32).min(n - 1))
}

/// `|A_d|`: the area of triangle `q` across `v` (beams folded past a focus keep theirs).
pub fn area_across(q: [Vec3; 3], v: Vec3) -> f32 {
    0.5 * (q[1] - q[0]).cross(q[2] - q[0]).dot(v).abs()
}

/// Paper eq. 3's `I_c` (flux per unit area across the ray) where the receiver is a
/// surface of normal `n` rather than the plane across `v`: `plane` is the flux per unit
/// area of that plane. The surface over a unit of plane area has area `1 / |n . v|` and
/// meets light along `t` at `|n . t|` (clamped at [`MIN_CROSS_COS`] for grazing rays).
/// In `f64` for the reference's sums; the shaders' `caustic_corner` does the same in `f32`.
pub fn surface_intensity(plane: f64, n: Vec3, v: Vec3, t: Vec3) -> f64 {
    plane * n.dot(v).abs() as f64 / n.dot(t).abs().max(MIN_CROSS_COS) as f64
}

/// The one-texel splat's corners around the texel centre, in texels: legs of 1.35
/// texels, so that the centre is inside and every other centre outside.
pub const SPLAT_OFFSETS: [Vec2; 3] = [
    Vec2::new(-0.45, -0.45),
    Vec2::new(0.9, -0.45),
    Vec2::new(-0.45, 0.9),
];

/// One corner of the triangle a beam draws into an object's caustic map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CausticCorner {
    /// Where the corner lies in the map (`x'`, `y'`).
    pub tex: Vec2,
    /// `I_c`: flux per unit area across the corner's ray (or the beam's mean ray).
    pub intensity: f32,
    /// Flux per unit area of the plane across `v_r`.
    pub plane_irradiance: f32,
}

/// Sunlight entering the water through one triangle, the source of one beam.
#[derive(Clone, Copy, Debug)]
pub struct Beam {
    pub corners: [Vec3; 3],
    /// Refracted edge rays `t_i` (unit).
    pub rays: [Vec3; 3],
    /// Flux `Phi` through the water triangle.
    pub flux: f32,
}

impl Beam {
    /// The beam of water triangle `p` (counter-clockwise seen from above) with vertex
    /// normals `n`, lit by irradiance `e0` along `light`; `sunlit` is the share of its
    /// corners the sun reaches ([`crate::scene::Surface::sunlit`]). Only the side facing
    /// the sun takes in light. `fresnel` multiplies in the transmittance (1 in the paper).
    pub fn new(
        p: [Vec3; 3],
        n: [Vec3; 3],
        sunlit: f32,
        light: Vec3,
        e0: f32,
        eta: f32,
        fresnel: bool,
    ) -> Option<Beam> {
        let cross = (p[1] - p[0]).cross(p[2] - p[0]);
        let area = 0.5 * cross.length();
        if area <= 0.0 {
            return None;
        }
        let cos = (-cross.normalize().dot(light)).max(0.0);
        let t = if fresnel {
            1.0 - fresnel_reflectance(cos, eta)
        } else {
            1.0
        };
        let rays = [0, 1, 2].map(|i| refract(light, n[i], 1.0 / eta));
        Some(Beam {
            corners: p,
            rays: [rays[0]?, rays[1]?, rays[2]?],
            flux: e0 * area * cos * t * sunlit,
        })
    }

    /// Where the beam meets the plane `dot(x, v) = depth`: the intersection triangle's
    /// corners and their distances `s_i` along the rays. `None` where a ray runs parallel
    /// to the plane or meets it above the water (DESIGN).
    pub fn meet_plane(&self, v: Vec3, depth: f32) -> Option<([Vec3; 3], [f32; 3])> {
        let mut q = [Vec3::ZERO; 3];
        let mut s = [0.0; 3];
        for i in 0..3 {
            let d = self.rays[i].dot(v);
            if d.abs() < 1e-6 {
                return None;
            }
            s[i] = (depth - self.corners[i].dot(v)) / d;
            if s[i] < 0.0 {
                return None;
            }
            q[i] = self.corners[i] + s[i] * self.rays[i];
        }
        Some((q, s))
    }

    /// Paper eq. 3 at corner `i` of the intersection triangle `q` on a plane of normal `v`:
    /// `I_c = Phi / (|A_d| |t_i . v|) exp(-K s_i)`.
    pub fn intensity(&self, q: [Vec3; 3], s: [f32; 3], v: Vec3, absorption: f32, i: usize) -> f32 {
        self.flux / (area_across(q, v) * self.rays[i].dot(v).abs()) * (-absorption * s[i]).exp()
    }
}

impl Beam {
    /// `caustic_corner` of `glsl/common.glsl`: paper eq. 3 at corner `i` of the receiver
    /// triangle `q` (distances `s` along the rays) in `frame`'s `size` x `size` caustic
    /// map. The receiver is the plane across `v_r` (`surface` `None`) or a surface of
    /// normal `n` through `q` ([`surface_intensity`]). A beam whose `|A_d|` is under a
    /// texel becomes the one-texel splat: the texel centre nearest the centroid plus
    /// [`SPLAT_OFFSETS`], the whole flux over one texel, absorbed along the mean `s`, and
    /// the mean ray. `None` where the beam carries no flux.
    #[allow(clippy::too_many_arguments)]
    pub fn caustic_corner(
        &self,
        frame: &TextureFrame,
        size: u32,
        q: [Vec3; 3],
        s: [f32; 3],
        i: usize,
        absorption: f32,
        surface: Option<Vec3>,
    ) -> Option<CausticCorner> {
        // NaN flux draws nothing too, as the shader's `!(flux > 0.0)`.
        if self.flux.is_nan() || self.flux <= 0.0 {
            return None;
        }
        let v = frame.v;
        let area_d = area_across(q, v);
        let texel = frame.texel_area([size, size]);
        let receive = |plane: f32, t: Vec3| match surface {
            Some(n) => surface_intensity(plane as f64, n, v, t) as f32,
            None => plane / t.dot(v).abs(),
        };
        if area_d >= texel {
            let plane = self.flux / area_d * (-absorption * s[i]).exp();
            Some(CausticCorner {
                tex: frame.to_texture(q[i]).truncate(),
                intensity: receive(plane, self.rays[i]),
                plane_irradiance: plane,
            })
        } else {
            let plane = self.flux / texel * (-absorption * (s[0] + s[1] + s[2]) / 3.0).exp();
            let mean_t = (self.rays[0] + self.rays[1] + self.rays[2]).normalize();
            let size = size as f32;
            let centroid = frame.to_texture((q[0] + q[1] + q[2]) / 3.0).truncate();
            let centre = ((centroid * size).floor() + 0.5) / size;
            Some(CausticCorner {
                tex: centre + SPLAT_OFFSETS[i] / size,
                intensity: receive(plane, mean_t),
                plane_irradiance: plane,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refraction_obeys_snell() {
        let eta = 1.333;
        let i = Vec3::new(0.6, -0.8, 0.0);
        let t = refract(i, Vec3::Y, 1.0 / eta).unwrap();
        let sin_i = i.x;
        let sin_t = t.x / t.length();
        assert!((sin_i - eta * sin_t).abs() < 1e-5);
        assert!((t.length() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn fresnel_matches_normal_incidence_formula() {
        let eta = 1.333_f32;
        let r0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
        assert!((fresnel_reflectance(1.0, eta) - r0).abs() < 1e-6);
        assert!(fresnel_reflectance(0.0, eta) > 0.999);
    }

    #[test]
    fn texture_frame_round_trips_and_is_right_handed() {
        let pts = [
            Vec3::new(-1.0, -2.0, -1.0),
            Vec3::new(1.0, -1.0, 0.5),
            Vec3::new(0.2, -1.5, 1.0),
        ];
        let f = TextureFrame::new(Vec3::new(0.0, 3.0, 4.0), &pts, 1.333);
        assert!((f.a.cross(f.b) - f.v).length() < 1e-5);
        for p in pts {
            let t = f.to_texture(p);
            assert!(t.min_element() > 0.0 && t.max_element() < 1.0, "{t}");
            assert!((f.to_world(t) - p).length() < 1e-4);
        }
    }

    #[test]
    fn flat_water_beam_intensity_is_the_analytic_value() {
        let light = Vec3::new(0.3, -1.0, 0.2).normalize();
        let eta = 1.333;
        // Counter-clockwise seen from above, as the water mesh winds its triangles.
        let p = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 0.1),
            Vec3::new(0.1, 0.0, 0.0),
        ];
        let beam = Beam::new(p, [Vec3::Y; 3], 1.0, light, 1.0, eta, false).unwrap();
        let (q, s) = beam.meet_plane(Vec3::NEG_Y, 1.0).unwrap();
        let t = mean_transmitted(light, eta);
        let k = 0.2;
        let expected = light.y.abs() / t.y.abs() * (-k * s[0]).exp();
        let got = beam.intensity(q, s, Vec3::NEG_Y, k, 0);
        assert!(
            (got - expected).abs() < 1e-4 * expected,
            "{got} vs {expected}"
        );
        assert!((s[0] - 1.0 / t.y.abs()).abs() < 1e-5);
    }

    #[test]
    fn slabs_partition_the_unit_interval() {
        let n = 7;
        for i in 0..1000 {
            let z = i as f32 / 1000.0;
            let k = slab_of(z, n).unwrap();
            assert!(k as f32 / n as f32 <= z + 1e-6 && z < (k + 1) as f32 / n as f32 + 1e-6);
        }
        assert_eq!(slab_of(1.0, n), None);
    }
}
