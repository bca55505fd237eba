//! Triangle meshes: the one geometry type every object and the water share.
//!
//! A mesh is indexed triangles with per-vertex normals, counter-clockwise seen from the
//! side the normals point to. Shapes the scene can name (pool, plane, OBJ file) are built
//! here; the teapot has its own module.

use std::path::Path;

use glam::{Mat4, Vec3};

/// Indexed triangle mesh with per-vertex normals, in the object's or the world's space.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub indices: Vec<u32>,
}

/// Axis-aligned bounds of a point set.
#[derive(Clone, Copy, Debug)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub fn centre(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }
}

impl Mesh {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    pub fn bounds(&self) -> Option<Aabb> {
        let first = *self.positions.first()?;
        let (min, max) = self
            .positions
            .iter()
            .fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        Some(Aabb { min, max })
    }

    /// The mesh moved by an affine transform; normals follow the inverse transpose.
    pub fn transformed(&self, m: Mat4) -> Mesh {
        let normal_m = m.inverse().transpose();
        Mesh {
            positions: self
                .positions
                .iter()
                .map(|p| m.transform_point3(*p))
                .collect(),
            normals: self
                .normals
                .iter()
                .map(|n| normal_m.transform_vector3(*n).normalize_or_zero())
                .collect(),
            indices: self.indices.clone(),
        }
    }

    /// Appends `other`, re-basing its indices.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    /// A flat rectangle of `size` (x, z extents) centred at the origin, normal `+y`,
    /// split into `cells x cells` quads so that large receivers still tessellate finely.
    pub fn plane(size: [f32; 2], cells: u32) -> Mesh {
        Self::quad_grid(
            Vec3::new(-0.5 * size[0], 0.0, 0.5 * size[1]),
            Vec3::new(size[0], 0.0, 0.0),
            Vec3::new(0.0, 0.0, -size[1]),
            cells,
        )
    }

    /// A `cells x cells` grid spanning `origin + u*s + v*t`, `s, t` in `[0, 1]`, with its
    /// normal along `u x v`.
    fn quad_grid(origin: Vec3, u: Vec3, v: Vec3, cells: u32) -> Mesh {
        let n = u.cross(v).normalize();
        let cells = cells.max(1);
        let row = cells + 1;
        let mut mesh = Mesh::default();
        for j in 0..row {
            for i in 0..row {
                let (s, t) = (i as f32 / cells as f32, j as f32 / cells as f32);
                mesh.positions.push(origin + u * s + v * t);
                mesh.normals.push(n);
            }
        }
        for j in 0..cells {
            for i in 0..cells {
                let a = j * row + i;
                mesh.indices
                    .extend_from_slice(&[a, a + 1, a + row + 1, a, a + row + 1, a + row]);
            }
        }
        mesh
    }

    /// Where each wall of [`Mesh::pool_parts`] stands, in the pool's own axes (`zmin`:
    /// the wall at its smallest z): the suffixes of its parts' names.
    pub const POOL_WALLS: [&str; 4] = ["zmin", "xmax", "zmax", "xmin"];

    /// An open pool: a floor `depth` below the rest water level, four walls facing
    /// inwards up to `rim` above it, and a deck `deck` wide around the opening. Only the
    /// inside faces exist: the method sees the pool from inside the water.
    pub fn pool(size: [f32; 2], depth: f32, rim: f32, deck: f32) -> Mesh {
        let mut mesh = Mesh::default();
        for part in Self::pool_parts(size, depth, rim, deck) {
            mesh.append(&part);
        }
        mesh
    }

    /// The pool of [`Mesh::pool`] in the parts that get texture frames of their own: the
    /// floor with the deck, then the walls in the order of [`Mesh::POOL_WALLS`]. One frame
    /// along the refracted eye ray sees the walls edge-on or from behind (all four, looking
    /// straight down); each wall's own frame sees it as the eye does.
    pub fn pool_parts(size: [f32; 2], depth: f32, rim: f32, deck: f32) -> Vec<Mesh> {
        let (hx, hz) = (0.5 * size[0], 0.5 * size[1]);
        let (bottom, top) = (-depth, rim);
        let h = top - bottom;
        let cells = 16;
        let mut mesh = Mesh::plane(size, cells);
        for p in &mut mesh.positions {
            p.y = bottom;
        }
        let walls = [
            // (origin, along the wall, up): each wall's inside normal points into the pool.
            (Vec3::new(-hx, bottom, -hz), Vec3::new(size[0], 0.0, 0.0)),
            (Vec3::new(hx, bottom, -hz), Vec3::new(0.0, 0.0, size[1])),
            (Vec3::new(hx, bottom, hz), Vec3::new(-size[0], 0.0, 0.0)),
            (Vec3::new(-hx, bottom, hz), Vec3::new(0.0, 0.0, -size[1])),
        ];
        let walls: Vec<Mesh> = walls
            .into_iter()
            .map(|(origin, along)| Self::quad_grid(origin, along, Vec3::new(0.0, h, 0.0), cells))
            .collect();
        if deck > 0.0 {
            let (ox, oz) = (hx + deck, hz + deck);
            // Four strips around the opening, normal +y.
            let strips = [
                (
                    Vec3::new(-ox, top, -hz),
                    Vec3::new(2.0 * ox, 0.0, 0.0),
                    -deck,
                ),
                (
                    Vec3::new(-ox, top, oz),
                    Vec3::new(2.0 * ox, 0.0, 0.0),
                    -deck,
                ),
                (
                    Vec3::new(-ox, top, hz),
                    Vec3::new(deck, 0.0, 0.0),
                    -2.0 * hz,
                ),
                (Vec3::new(hx, top, hz), Vec3::new(deck, 0.0, 0.0), -2.0 * hz),
            ];
            for (origin, along, depth_z) in strips {
                mesh.append(&Self::quad_grid(
                    origin,
                    along,
                    Vec3::new(0.0, 0.0, depth_z),
                    4,
                ));
            }
        }
        std::iter::once(mesh).chain(walls).collect()
    }

    /// Loads every shape of a Wavefront OBJ file into one mesh. Missing normals are
    /// computed from the faces.
    pub fn load_obj(path: &Path) -> anyhow::Result<Mesh> {
        use anyhow::Context as _;
        let options = tobj::LoadOptions {
            single_index: true,
            triangulate: true,
            ..Default::default()
        };
        let (models, _) = tobj::load_obj(path, &options)
            .with_context(|| format!("cannot read OBJ file {}", path.display()))?;
        let mut mesh = Mesh::default();
        for model in models {
            let m = &model.mesh;
            if m.positions.len() % 3 != 0
                || m.indices
                    .iter()
                    .any(|&i| 3 * i as usize >= m.positions.len())
            {
                anyhow::bail!("malformed OBJ file {}: index out of range", path.display());
            }
            let mut part = Mesh {
                positions: m
                    .positions
                    .chunks_exact(3)
                    .map(|p| Vec3::new(p[0], p[1], p[2]))
                    .collect(),
                normals: Vec::new(),
                indices: m.indices.clone(),
            };
            if m.normals.len() == m.positions.len() {
                part.normals = m
                    .normals
                    .chunks_exact(3)
                    .map(|n| Vec3::new(n[0], n[1], n[2]).normalize_or_zero())
                    .collect();
            } else {
                part.compute_normals();
            }
            mesh.append(&part);
        }
        if mesh.indices.is_empty() {
            anyhow::bail!("OBJ file {} holds no triangles", path.display());
        }
        if mesh.positions.iter().any(|p| !p.is_finite()) {
            anyhow::bail!("OBJ file {} holds a non-finite vertex", path.display());
        }
        Ok(mesh)
    }

    /// Area-weighted vertex normals from the faces, replacing any there were.
    pub fn compute_normals(&mut self) {
        let mut normals = vec![Vec3::ZERO; self.positions.len()];
        for tri in self.indices.chunks_exact(3) {
            let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| self.positions[i as usize]);
            let n = (b - a).cross(c - a);
            for &i in tri {
                normals[i as usize] += n;
            }
        }
        self.normals = normals
            .into_iter()
            .map(|n| n.normalize_or(Vec3::Y))
            .collect();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signed_area_y(mesh: &Mesh) -> f32 {
        mesh.indices
            .chunks_exact(3)
            .map(|t| {
                let [a, b, c] = [t[0], t[1], t[2]].map(|i| mesh.positions[i as usize]);
                0.5 * (b - a).cross(c - a).y
            })
            .sum()
    }

    #[test]
    fn plane_faces_up_with_its_full_area() {
        let m = Mesh::plane([3.0, 2.0], 4);
        assert!((signed_area_y(&m) - 6.0).abs() < 1e-4);
        assert!(m.normals.iter().all(|n| (*n - Vec3::Y).length() < 1e-6));
    }

    #[test]
    fn pool_walls_face_inwards() {
        let m = Mesh::pool([4.0, 4.0], 1.5, 0.1, 0.0);
        for t in m.indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| m.positions[i as usize]);
            let n = (b - a).cross(c - a).normalize();
            let centre = (a + b + c) / 3.0;
            // The inside of the pool is towards the axis and up from the floor.
            let inward = Vec3::new(-centre.x, 0.0, -centre.z);
            if n.y.abs() < 0.5 {
                assert!(n.dot(inward) > 0.0, "wall normal {n} at {centre} faces out");
            } else {
                assert!(n.y > 0.0);
            }
        }
    }
}
