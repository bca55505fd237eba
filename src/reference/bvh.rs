//! Exact ray-triangle casts through a BVH (obvhs), the one place that crosses from
//! the project's glam to the one obvhs is built on: every value passes through arrays.

use glam::Vec3;
use obvhs::BvhBuildParams;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;

/// A ray's first accepted hit: the triangle (index into the list the set was built
/// from) and the distance along the (unit) direction.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub triangle: u32,
    pub t: f32,
}

/// A set of triangles to cast rays against.
pub struct Triangles {
    tris: Vec<Triangle>,
    bvh: Option<CwBvh>,
}

impl Triangles {
    /// The triangles `corners` (three world points each), in order.
    pub fn new(corners: &[[Vec3; 3]]) -> Self {
        let tris: Vec<Triangle> = corners
            .iter()
            .map(|c| Triangle {
                v0: c[0].to_array().into(),
                v1: c[1].to_array().into(),
                v2: c[2].to_array().into(),
            })
            .collect();
        let bvh = (!tris.is_empty()).then(|| {
            build_cwbvh_from_tris(
                &tris,
                BvhBuildParams::medium_build(),
                &mut std::time::Duration::default(),
            )
        });
        Self { tris, bvh }
    }

    /// The first hit of `origin + t dir`, `t` in `[t_min, t_max]`, among the hits
    /// `accept(triangle, point)` takes; the others are passed through.
    pub fn cast(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
        accept: impl Fn(u32, Vec3) -> bool,
    ) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        if !(origin.is_finite() && dir.is_finite()) {
            return None;
        }
        let ray = Ray::new(
            origin.to_array().into(),
            dir.to_array().into(),
            t_min,
            t_max,
        );
        let mut hit = RayHit::none();
        let found = bvh.ray_traverse(ray, &mut hit, |ray, id| {
            let triangle = bvh.primitive_indices[id];
            let t = self.tris[triangle as usize].intersect(ray);
            if t.is_finite() && accept(triangle, origin + t * dir) {
                t
            } else {
                f32::INFINITY
            }
        });
        found.then(|| Hit {
            triangle: bvh.primitive_indices[hit.primitive_id as usize],
            t: hit.t,
        })
    }

    /// The first hit of every kind (see [`Triangles::cast`]).
    pub fn first(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Option<Hit> {
        self.cast(origin, dir, t_min, t_max, |_, _| true)
    }
}
