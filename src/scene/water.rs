//! The animated water surface: a sum of directional sine waves, deterministic in time.
//!
//! `h(x, z, t) = sum_i A_i sin(k_i (d_i . (x, z)) - w_i t + phase_i)`, `k = 2 pi / lambda`,
//! `w = k c`. Normals are analytic (`normalize(-dh/dx, 1, -dh/dz)`), so the caustic pass's
//! edge rays see the true slope rather than a finite-difference estimate.
//!
//! A surface may also carry still lenses: spherical caps standing on the rest level, whose
//! paraxial focus is known in closed form ([`Lens::focal_depth`]); tests use them to check
//! where caustics focus.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use super::mesh::Mesh;

/// Gravity, for the deep-water dispersion relation that gives a wave its default speed.
const G: f32 = 9.81;

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Wave {
    /// Amplitude, metres.
    pub amplitude: f32,
    /// Wavelength, metres.
    pub wavelength: f32,
    /// Direction of travel in the xz plane (normalised on use).
    pub direction: [f32; 2],
    /// Phase speed, m/s; deep-water gravity waves (`sqrt(g lambda / 2 pi)`) if absent.
    #[serde(default)]
    pub speed: Option<f32>,
    /// Phase offset, radians.
    #[serde(default)]
    pub phase: f32,
}

impl Wave {
    fn wavenumber(&self) -> f32 {
        std::f32::consts::TAU / self.wavelength
    }

    fn angular_speed(&self) -> f32 {
        let c = self
            .speed
            .unwrap_or_else(|| (G * self.wavelength / std::f32::consts::TAU).sqrt());
        self.wavenumber() * c
    }

    /// `w t` reduced to one period, in f64: in f32 the product loses every digit of
    /// the phase long before `t` reaches 1e6 s, and the waves break up.
    fn time_phase(&self, t: f32) -> f32 {
        (self.angular_speed() as f64 * t as f64).rem_euclid(std::f64::consts::TAU) as f32
    }
}

/// A still spherical cap on the water: the sphere of radius `radius` cut at the rest
/// level in a disc of radius `aperture` around `center`.
#[derive(Clone, Copy, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Lens {
    /// Centre of the disc in the xz plane, metres.
    pub center: [f32; 2],
    /// Radius of curvature of the cap, metres.
    pub radius: f32,
    /// Radius of the cap's disc on the rest level, metres (less than `radius`).
    pub aperture: f32,
}

impl Lens {
    /// Height of the cap's apex above the rest level.
    pub fn sag(&self) -> f32 {
        self.radius - (self.radius * self.radius - self.aperture * self.aperture).sqrt()
    }

    /// Height and gradient at `p`; zero outside the disc.
    fn height(&self, p: Vec2) -> (f32, Vec2) {
        let d = p - Vec2::from(self.center);
        if d.length() >= self.aperture {
            return (0.0, Vec2::ZERO);
        }
        let root = (self.radius * self.radius - d.length_squared()).sqrt();
        (root - (self.radius - self.sag()), -d / root)
    }

    /// Depth below the rest level of the paraxial focus of sunlight falling straight
    /// down through the cap, for water of index `eta`: a single refracting surface
    /// focuses at `eta R / (eta - 1)` behind its apex.
    pub fn focal_depth(&self, eta: f32) -> f32 {
        eta * self.radius / (eta - 1.0) - self.sag()
    }
}

/// The water's surface over the pool's opening, `size` wide, centred on the origin.
#[derive(Clone, Debug)]
pub struct Surface {
    pub size: [f32; 2],
    pub waves: Vec<Wave>,
    pub lenses: Vec<Lens>,
}

/// How the water grid's own error grows with its cell size `h`: as `S h^1.3`, for `S`
/// the greatest curvature the waves reach together (`sum A k^2`, 1/m). Measured against
/// 512-vertex grids (README, "The grid a scene's water needs"): the relative RMSE of the
/// floor's caustic map at 8x8 texels is 0.09 for the default scene at 128 vertices and
/// 0.08 for `assets/oblique-floor.toml` at 160; the law holds both scenes' grids from 64
/// to 256 vertices within 12%, but not every scene's (see [`CELLS_PER_WAVE`]).
pub const GRID_ERROR_EXPONENT: f32 = 1.3;

/// `S h^1.3` (`GRID_ERROR_EXPONENT`) of the default scene's waves (`S` = 6.707 1/m) at its
/// 128 vertices over 4 m: [`Surface::grid_needed`] holds every surface to that error.
pub const GRID_ERROR_BUDGET: f32 = 0.074_86;

/// Cells on the shortest wave [`Surface::grid_needed`] gives at the least, the default
/// scene's 8: the grid's error does not fall with the waves' amplitude everywhere
/// (`assets/poolside.toml`, the default's wavelengths at a third of their amplitudes,
/// errs 0.085 at 128 vertices and 0.23 at 64, where `S h^1.3` promises a third).
pub const CELLS_PER_WAVE: f32 = 8.0;

/// Cells across a lens's diameter that [`Surface::grid_needed`] asks for: the lens
/// tests' 160 vertices over 12 cm put 106 across their 8 cm lens, and its focus on the
/// reference's texel.
pub const CELLS_PER_LENS: f32 = 96.0;

/// The water grids (vertices per side) [`Surface::grid_needed`] chooses from: flat water
/// keeps enough vertices for clicked ripples (6 cm cells over the default's 4 m), and
/// the finest (522 242 triangles) keeps frames within seconds on a CPU device.
pub const NEEDED_GRIDS: std::ops::RangeInclusive<u32> = 64..=512;

impl Surface {
    /// The greatest curvature the waves reach together, `sum A k^2` (1/m).
    fn curvature_bound(&self) -> f32 {
        self.waves
            .iter()
            .map(|w| w.amplitude.abs() * w.wavenumber().powi(2))
            .sum()
    }

    /// Water grid cells (per side, over the longer side) that hold the grid's error to
    /// [`GRID_ERROR_BUDGET`], put [`CELLS_PER_WAVE`] on the shortest wave and
    /// [`CELLS_PER_LENS`] across the smallest lens; 0 for flat water.
    pub fn cells_needed(&self) -> f32 {
        let side = self.size[0].max(self.size[1]);
        let curvature = self.curvature_bound();
        let error = if curvature > 0.0 {
            side / (GRID_ERROR_BUDGET / curvature).powf(1.0 / GRID_ERROR_EXPONENT)
        } else {
            0.0
        };
        let waves = self
            .waves
            .iter()
            .filter(|w| w.amplitude != 0.0)
            .map(|w| CELLS_PER_WAVE * side / w.wavelength);
        let lenses = self
            .lenses
            .iter()
            .map(|l| CELLS_PER_LENS * side / (2.0 * l.aperture));
        waves.chain(lenses).fold(error, f32::max)
    }

    /// The water grid (vertices per side) this surface needs (`--water-grid auto`): as
    /// many cells as [`Self::cells_needed`] (to the nearest), rounded up to a multiple of
    /// 16 vertices, within [`NEEDED_GRIDS`].
    pub fn grid_needed(&self) -> u32 {
        let cells = self.cells_needed().round().min(1e6) as u32;
        (cells + 1)
            .next_multiple_of(16)
            .clamp(*NEEDED_GRIDS.start(), *NEEDED_GRIDS.end())
    }

    /// Whether `grid` vertices per side hold fewer than half of [`Self::cells_needed`]:
    /// the grid's error is then about 2.5 times the default scene's, or the shortest wave
    /// aliases, or a lens's focus spreads.
    pub fn grid_too_coarse(&self, grid: u32) -> bool {
        (grid.saturating_sub(1) as f32) < 0.5 * self.cells_needed()
    }

    /// Height and gradient `(dh/dx, dh/dz)` at `(x, z)` and time `t`.
    pub fn height(&self, x: f32, z: f32, t: f32) -> (f32, Vec2) {
        let p = Vec2::new(x, z);
        let mut h = 0.0;
        let mut grad = Vec2::ZERO;
        for w in &self.waves {
            let d = Vec2::from(w.direction).normalize_or(Vec2::X);
            let k = w.wavenumber();
            let arg = k * d.dot(p) + w.phase - w.time_phase(t);
            h += w.amplitude * arg.sin();
            grad += w.amplitude * k * arg.cos() * d;
        }
        for l in &self.lenses {
            let (lh, lg) = l.height(p);
            h += lh;
            grad += lg;
        }
        (h, grad)
    }

    fn wave_bound(&self) -> f32 {
        self.waves.iter().map(|w| w.amplitude.abs()).sum::<f32>()
    }

    /// Lowest height the surface can reach: a bound for "below the water".
    pub fn lowest(&self) -> f32 {
        -self.wave_bound()
    }

    /// Highest height the surface can reach: what is above is never under water.
    pub fn highest(&self) -> f32 {
        self.wave_bound() + self.lenses.iter().map(Lens::sag).fold(0.0, f32::max)
    }

    /// Per vertex of `mesh` (this surface at time `t`), 1 where sunlight travelling along
    /// `light` reaches it and 0 where a crest between it and the sun casts a shadow: the
    /// ray towards the sun is marched over the surface until it rises above the highest
    /// wave, in steps of an eighth of the shortest wave (or lens). The waves run on past
    /// the water's edge, as the sea they model does, so that near the sunward edge too
    /// a trough lies behind a crest. At a high sun the ray clears the waves within a
    /// step; at a grazing one, troughs behind crests go dark, so that the water takes in
    /// what the sun delivers to its opening, `E0 |L.y|` per area, not more.
    pub fn sunlit(&self, mesh: &Mesh, light: Vec3, t: f32) -> Vec<f32> {
        let towards = Vec2::new(-light.x, -light.z);
        let run = towards.length();
        if run < 1e-6 || light.y >= 0.0 {
            return vec![1.0; mesh.positions.len()];
        }
        let dir = towards / run;
        // Height gained per metre travelled across the water towards the sun.
        let rise = -light.y / run;
        let shortest = self
            .waves
            .iter()
            .map(|w| w.wavelength)
            .chain(self.lenses.iter().map(|l| 2.0 * l.aperture))
            .fold(f32::INFINITY, f32::min);
        let step = (shortest / 8.0).max(1e-4);
        let top = self.highest();
        mesh.positions
            .iter()
            .map(|p| {
                let start = Vec2::new(p.x, p.z);
                let reach = (top - p.y) / rise;
                // At most 256 steps a vertex, whatever the waves' steepness and the sun.
                let step = step.max(reach / 256.0);
                let mut u = step;
                while u < reach {
                    let q = start + u * dir;
                    if self.height(q.x, q.y, t).0 > p.y + u * rise {
                        return 0.0;
                    }
                    u += step;
                }
                1.0
            })
            .collect()
    }

    /// The surface at time `t` as a `grid x grid` vertex mesh (two triangles a cell),
    /// normals pointing up.
    pub fn mesh(&self, grid: u32, t: f32) -> Mesh {
        let grid = grid.max(2);
        let cells = grid - 1;
        let mut mesh = Mesh::default();
        mesh.positions.reserve((grid * grid) as usize);
        mesh.normals.reserve((grid * grid) as usize);
        for j in 0..grid {
            for i in 0..grid {
                let x = (i as f32 / cells as f32 - 0.5) * self.size[0];
                let z = (j as f32 / cells as f32 - 0.5) * self.size[1];
                let (h, g) = self.height(x, z, t);
                mesh.positions.push(Vec3::new(x, h, z));
                mesh.normals.push(Vec3::new(-g.x, 1.0, -g.y).normalize());
            }
        }
        mesh.indices.reserve((cells * cells * 6) as usize);
        for j in 0..cells {
            for i in 0..cells {
                let a = j * grid + i;
                // Counter-clockwise seen from above (+y): z grows towards the viewer.
                mesh.indices.extend_from_slice(&[
                    a,
                    a + grid,
                    a + grid + 1,
                    a,
                    a + grid + 1,
                    a + 1,
                ]);
            }
        }
        mesh
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wavy() -> Surface {
        Surface {
            size: [2.0, 2.0],
            waves: vec![
                Wave {
                    amplitude: 0.03,
                    wavelength: 0.9,
                    direction: [1.0, 0.2],
                    speed: None,
                    phase: 0.3,
                },
                Wave {
                    amplitude: 0.02,
                    wavelength: 0.5,
                    direction: [-0.3, 1.0],
                    speed: Some(0.5),
                    phase: 0.0,
                },
            ],
            lenses: vec![],
        }
    }

    #[test]
    fn the_grid_needed_follows_the_waves_curvature_and_the_smallest_lens() {
        // sum A k^2 = 4.62 1/m over 2 m: 47.7 cells, 49 vertices, the least 64.
        assert_eq!(wavy().grid_needed(), 64);
        let mut s = wavy();
        // Four times the curvature: 138 cells, 139 vertices, rounded up to 144.
        s.waves[0].amplitude *= 4.0;
        s.waves[1].amplitude *= 4.0;
        assert_eq!(s.grid_needed(), 144);
        assert!(!s.grid_too_coarse(71) && s.grid_too_coarse(70));
        // A wave far shorter than any grid takes the finest; a still one needs nothing.
        s.waves[1].wavelength = 0.001;
        assert_eq!(s.grid_needed(), *NEEDED_GRIDS.end());
        s.waves[1].amplitude = 0.0;
        s.waves[0].amplitude = 0.0;
        assert_eq!(s.grid_needed(), *NEEDED_GRIDS.start());
        // The default scene's waves need its default grid, 128.
        let default = crate::scene::Scene::default_scene().unwrap();
        assert_eq!(default.surface.grid_needed(), 128);
        // A lens 8 cm across on 12 cm of water: 144 cells, 160 vertices.
        let lens = Surface {
            size: [0.12, 0.12],
            waves: vec![],
            lenses: vec![Lens {
                center: [0.0, 0.0],
                radius: 0.2,
                aperture: 0.04,
            }],
        };
        assert_eq!(lens.grid_needed(), 160);
        assert!(!lens.grid_too_coarse(128) && lens.grid_too_coarse(64));
    }

    #[test]
    fn flat_water_is_flat_and_faces_up() {
        let s = Surface {
            size: [2.0, 2.0],
            waves: vec![],
            lenses: vec![],
        };
        let m = s.mesh(8, 3.0);
        assert!(m.positions.iter().all(|p| p.y == 0.0));
        assert!(m.normals.iter().all(|n| *n == Vec3::Y));
    }

    #[test]
    fn analytic_gradient_matches_finite_differences() {
        let s = wavy();
        let e = 1e-3;
        for &(x, z, t) in &[(0.1, 0.2, 0.0), (-0.7, 0.4, 1.3), (0.9, -0.9, 7.0)] {
            let (_, g) = s.height(x, z, t);
            let gx = (s.height(x + e, z, t).0 - s.height(x - e, z, t).0) / (2.0 * e);
            let gz = (s.height(x, z + e, t).0 - s.height(x, z - e, t).0) / (2.0 * e);
            assert!(
                (g.x - gx).abs() < 2e-3 && (g.y - gz).abs() < 2e-3,
                "{g} vs ({gx}, {gz})"
            );
        }
    }

    /// The phase `w t` reduced in f64: at `t` = 1e9 s the surface is still a smooth sum of
    /// waves (its gradient matches finite differences, its heights span the amplitudes);
    /// computed in f32 it broke up beyond 1e6 s.
    #[test]
    fn waves_stay_waves_at_huge_times() {
        let s = wavy();
        for t in [1e6f32, 1e9] {
            let e = 1e-3;
            for &(x, z) in &[(0.1, 0.2), (-0.7, 0.4), (0.9, -0.9)] {
                let (_, g) = s.height(x, z, t);
                let gx = (s.height(x + e, z, t).0 - s.height(x - e, z, t).0) / (2.0 * e);
                assert!((g.x - gx).abs() < 2e-3, "t = {t}: {} vs {gx}", g.x);
            }
            let m = s.mesh(64, t);
            let (lo, hi) = m
                .positions
                .iter()
                .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
                    (lo.min(p.y), hi.max(p.y))
                });
            assert!(hi - lo > 0.05, "t = {t}: heights span only {}", hi - lo);
        }
    }

    /// A low sun: troughs behind crests go dark, and the crests themselves stay lit; a
    /// high sun lights every vertex.
    #[test]
    fn crests_shadow_troughs_at_a_low_sun() {
        let s = wavy();
        let m = s.mesh(64, 0.5);
        let low = Vec3::new(5f32.to_radians().cos(), -5f32.to_radians().sin(), 0.0);
        let lit = s.sunlit(&m, low, 0.5);
        let dark = lit.iter().filter(|l| **l == 0.0).count();
        assert!(dark > 0 && dark < lit.len(), "{dark} of {} dark", lit.len());
        let top = m
            .positions
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.y.total_cmp(&b.1.y))
            .unwrap()
            .0;
        assert_eq!(lit[top], 1.0, "the highest crest is lit");
        let high = Vec3::new(0.35, -1.0, 0.3).normalize();
        assert!(s.sunlit(&m, high, 0.5).iter().all(|l| *l == 1.0));
    }

    #[test]
    fn triangles_face_up_and_heights_stay_bounded() {
        let s = wavy();
        let m = s.mesh(16, 2.0);
        for t in m.indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| m.positions[i as usize]);
            assert!((b - a).cross(c - a).y > 0.0);
        }
        assert!(m.positions.iter().all(|p| p.y >= s.lowest() - 1e-6));
    }

    #[test]
    fn a_lens_is_a_spherical_cap_with_its_normals() {
        let lens = Lens {
            center: [0.1, -0.2],
            radius: 0.2,
            aperture: 0.04,
        };
        let s = Surface {
            size: [1.0, 1.0],
            waves: vec![],
            lenses: vec![lens],
        };
        let (apex, g) = s.height(0.1, -0.2, 0.0);
        assert!((apex - lens.sag()).abs() < 1e-6 && g.length() < 1e-6);
        assert!((s.highest() - lens.sag()).abs() < 1e-7);
        // Every point of the cap lies on the sphere centred R below the apex.
        let centre = Vec3::new(0.1, apex - 0.2, -0.2);
        for &(x, z) in &[(0.12, -0.2), (0.1, -0.17), (0.13, -0.18)] {
            let (h, g) = s.height(x, z, 0.0);
            let p = Vec3::new(x, h, z);
            assert!(((p - centre).length() - 0.2).abs() < 1e-5);
            let n = Vec3::new(-g.x, 1.0, -g.y).normalize();
            assert!((n - (p - centre).normalize()).length() < 1e-4);
        }
        assert_eq!(s.height(0.2, 0.2, 0.0).0, 0.0);
        // eta R / (eta - 1) behind the apex, 4 R for eta = 4/3.
        let f = lens.focal_depth(4.0 / 3.0);
        assert!((f + lens.sag() - 0.8).abs() < 1e-5);
    }
}
