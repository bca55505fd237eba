//! The viewer's camera and sun controls as pure math: an orbit of the eye around its
//! target (drag to turn, wheel to zoom) and the sun's direction from azimuth and
//! elevation (kept above the horizon, so the light always points down).

use glam::{Vec2, Vec3, Vec3Swizzles, Vec4Swizzles};

use crate::scene::Camera;

/// Radians turned per pixel dragged.
pub const RADIANS_PER_PIXEL: f32 = 0.005;
/// Distance factor per wheel step (one line).
pub const ZOOM_PER_STEP: f32 = 0.9;
/// The eye stays between these elevations above the target (radians): never exactly
/// overhead, where "up" on screen would flip, and never below the horizon.
pub const MIN_PITCH: f32 = 0.05;
pub const MAX_PITCH: f32 = 1.55;
/// The sun's elevation range (radians): at least 5 degrees above the horizon.
pub const MIN_ELEVATION: f32 = 0.087;
pub const MAX_ELEVATION: f32 = std::f32::consts::FRAC_PI_2;

/// The eye on a sphere around `target`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    pub target: Vec3,
    pub distance: f32,
    /// Angle around the vertical axis, from +x towards +z.
    pub yaw: f32,
    /// Elevation of the eye above the target's horizontal plane.
    pub pitch: f32,
    pub min_distance: f32,
    pub max_distance: f32,
}

impl Orbit {
    /// The orbit through `eye`; zoom is limited to 1/20 to 20 times that distance.
    pub fn new(eye: Vec3, target: Vec3) -> Self {
        let d = eye - target;
        let distance = d.length().max(1e-3);
        Self {
            target,
            distance,
            yaw: d.z.atan2(d.x),
            pitch: (d.y / distance).clamp(-1.0, 1.0).asin(),
            min_distance: distance / 20.0,
            max_distance: distance * 20.0,
        }
    }

    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(cp * cy, sp, cp * sy)
    }

    /// Turned by a drag of `(dx, dy)` pixels: right turns the eye around the target,
    /// down raises it.
    pub fn dragged(self, dx: f32, dy: f32) -> Self {
        Self {
            yaw: (self.yaw + dx * RADIANS_PER_PIXEL).rem_euclid(std::f32::consts::TAU),
            pitch: (self.pitch + dy * RADIANS_PER_PIXEL).clamp(MIN_PITCH, MAX_PITCH),
            ..self
        }
    }

    /// Zoomed by `steps` wheel steps: positive steps move closer.
    pub fn zoomed(self, steps: f32) -> Self {
        Self {
            distance: (self.distance * ZOOM_PER_STEP.powf(steps))
                .clamp(self.min_distance, self.max_distance),
            ..self
        }
    }
}

/// The sun, as the direction its light travels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sun {
    /// Angle around the vertical of the direction towards the sun.
    pub azimuth: f32,
    /// Height of the sun above the horizon.
    pub elevation: f32,
}

impl Sun {
    /// From the direction light travels (any length, pointing down).
    pub fn from_direction(direction: Vec3) -> Self {
        let to_sun = -direction.normalize_or(Vec3::NEG_Y);
        Self {
            azimuth: to_sun.z.atan2(to_sun.x),
            elevation: to_sun.y.clamp(-1.0, 1.0).asin(),
        }
    }

    /// Unit direction the light travels: always downwards (negative y).
    pub fn direction(&self) -> Vec3 {
        let e = self.elevation.clamp(MIN_ELEVATION, MAX_ELEVATION);
        let (sa, ca) = self.azimuth.sin_cos();
        let (se, ce) = e.sin_cos();
        -Vec3::new(ce * ca, se, ce * sa)
    }

    /// Moved by a drag of `(dx, dy)` pixels: right turns it, up raises it.
    pub fn dragged(self, dx: f32, dy: f32) -> Self {
        Self {
            azimuth: (self.azimuth + dx * RADIANS_PER_PIXEL).rem_euclid(std::f32::consts::TAU),
            elevation: (self.elevation - dy * RADIANS_PER_PIXEL)
                .clamp(MIN_ELEVATION, MAX_ELEVATION),
        }
    }
}

/// Where the eye's ray through pixel `(x, y)` of a `width x height` frame meets the
/// water's rest plane y = 0, as world `(x, z)`; `None` where it misses the `size`
/// (x, z extents) rectangle of water centred at the origin, or points away from it.
pub fn water_hit(camera: &Camera, pixel: Vec2, frame: Vec2, size: [f32; 2]) -> Option<Vec2> {
    let ndc = pixel / frame.max(Vec2::ONE) * 2.0 - Vec2::ONE;
    let inverse = (camera.proj * camera.view).inverse();
    let point = |depth: f32| {
        let p = inverse * ndc.extend(depth).extend(1.0);
        p.xyz() / p.w
    };
    let (near, far) = (point(0.0), point(1.0));
    let dir = far - near;
    if dir.y.abs() < 1e-9 {
        return None;
    }
    let s = -near.y / dir.y;
    if s < 0.0 {
        return None;
    }
    let hit = (near + s * dir).xz();
    let inside = hit.x.abs() <= 0.5 * size[0] && hit.y.abs() <= 0.5 * size[1];
    inside.then_some(hit)
}

/// The plane count after `+` (doubled) or `-` (halved), within `1..=max`.
pub fn planes_after(planes: u32, more: bool, max: u32) -> u32 {
    if more {
        planes.saturating_mul(2).min(max)
    } else {
        (planes / 2).max(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frame_centre_hits_the_water_under_the_target() {
        let eye = Vec3::new(0.0, 2.0, 2.0);
        let mut proj = glam::Mat4::perspective_rh(1.0, 1.0, 0.05, 100.0);
        proj.y_axis.y *= -1.0;
        let camera = Camera {
            eye,
            view: glam::Mat4::look_at_rh(eye, Vec3::new(0.3, 0.0, -0.2), Vec3::Y),
            proj,
        };
        let frame = Vec2::new(400.0, 400.0);
        let hit = water_hit(&camera, frame / 2.0, frame, [2.0, 2.0]).unwrap();
        assert!((hit - Vec2::new(0.3, -0.2)).length() < 1e-3, "{hit}");
        assert_eq!(water_hit(&camera, frame / 2.0, frame, [0.2, 0.2]), None);
        // The top row looks above the horizon here.
        let sky = water_hit(&camera, Vec2::new(200.0, 0.0), frame, [100.0, 100.0]);
        assert!(sky.is_none_or(|h| h.y < -2.0), "{sky:?}");
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4
    }

    #[test]
    fn orbit_round_trips_the_eye() {
        let (eye, target) = (Vec3::new(1.5, 3.0, -2.0), Vec3::new(0.0, -0.5, 0.25));
        let o = Orbit::new(eye, target);
        assert!(close(o.eye(), eye), "{} vs {eye}", o.eye());
    }

    #[test]
    fn drag_keeps_distance_and_target_and_clamps_pitch() {
        let o = Orbit::new(Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO);
        let turned = o.dragged(300.0, 0.0);
        assert!(((turned.eye() - o.target).length() - o.distance).abs() < 1e-4);
        assert!(
            (turned.eye().y - o.eye().y).abs() < 1e-4,
            "yaw alone keeps height"
        );
        assert!(!close(turned.eye(), o.eye()));
        let high = o.dragged(0.0, 1e6);
        assert_eq!(high.pitch, MAX_PITCH);
        assert!(high.eye().y > 0.0);
        let low = o.dragged(0.0, -1e6);
        assert_eq!(low.pitch, MIN_PITCH);
        assert!(low.eye().y > o.target.y, "never below the target's horizon");
    }

    #[test]
    fn zoom_moves_along_the_view_ray_within_limits() {
        let o = Orbit::new(Vec3::new(0.0, 2.0, 3.0), Vec3::ZERO);
        let near = o.zoomed(1.0);
        assert!((near.distance - o.distance * ZOOM_PER_STEP).abs() < 1e-5);
        assert!(close(near.eye().normalize(), o.eye().normalize()));
        assert_eq!(o.zoomed(1e4).distance, o.min_distance);
        assert_eq!(o.zoomed(-1e4).distance, o.max_distance);
        assert!(close(o.zoomed(2.0).zoomed(-2.0).eye(), o.eye()));
    }

    #[test]
    fn sun_round_trips_and_always_points_down() {
        let d = Vec3::new(0.3, -1.0, 0.2).normalize();
        let sun = Sun::from_direction(d);
        assert!(close(sun.direction(), d), "{} vs {d}", sun.direction());
        for (dx, dy) in [(0.0, 1e6), (0.0, -1e6), (1234.0, 77.0), (-50.0, 3e3)] {
            let l = sun.dragged(dx, dy).direction();
            assert!((l.length() - 1.0).abs() < 1e-5);
            assert!(l.y <= -MIN_ELEVATION.sin() + 1e-5, "{l} must point down");
        }
        let overhead = sun.dragged(0.0, -1e6).direction();
        assert!(close(overhead, Vec3::NEG_Y), "{overhead}");
    }

    #[test]
    fn planes_double_and_halve_within_range() {
        assert_eq!(planes_after(16, true, 256), 32);
        assert_eq!(planes_after(200, true, 256), 256);
        assert_eq!(planes_after(256, true, 256), 256);
        assert_eq!(planes_after(16, false, 256), 8);
        assert_eq!(planes_after(1, false, 256), 1);
        assert_eq!(planes_after(3, false, 256), 1);
    }
}
