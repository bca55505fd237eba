//! The viewer's camera and sun controls as pure math: an orbit of the eye around its
//! target (drag to turn, wheel to zoom) and the sun's direction from azimuth and
//! elevation (kept above the horizon, so the light always points down).

use glam::Vec3;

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
