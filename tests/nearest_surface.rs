//! The camera pass decides which object is in front by its surface, not its planes.
//!
//! Each object's hit is carried from its accepted plane on to the surface its depth
//! texture holds, and the nearest surface wins. A plate 1 mm above a floor, and one
//! lying on it (at the same height: the object listed later wins a tie), must show as
//! the plate wherever the eye ray through flat water meets it, at any plane count:
//! compared with the plate's outline traced on the CPU, 3 cm (about 3 texels) of margin
//! on either side of it. Before, each object's hit lay on its own plane, rounded to its
//! own slab spacing, and the plate showed as bands of plate and floor.

mod common;

use caustics::passes::{Method, PlaneChoice, Planes, Settings, Toggles};
use caustics::scene::Scene;
use glam::Vec3;

fn scene(plate_height: f32) -> Scene {
    common::scene(&format!(
        r#"
[camera]
eye = [1.3, 3.4, 3.1]
target = [-0.1, -1.3, -0.3]
fov_y_deg = 50.0

[light]
direction = [0.35, -1.0, 0.3]
irradiance = 1.0
ambient = 0.2

[water]
size = [4.0, 4.0]
eta = 1.333
absorption = 0.0
fresnel = false

[[objects]]
name = "floor"
shape = {{ kind = "plane", size = [6.0, 6.0] }}
position = [0.0, -1.0, 0.0]
albedo = [0.5, 0.5, 0.5]

[[objects]]
name = "plate"
shape = {{ kind = "plane", size = [1.0, 1.0] }}
position = [0.0, {plate_height:?}, 0.0]
albedo = [0.9, 0.1, 0.1]
"#
    ))
}

/// Per pixel of a `size` frame of `scene`: `Some(true)` where the eye ray, refracted by
/// the flat water, meets the plate 3 cm or more inside its outline, `Some(false)` where
/// it meets the floor 3 cm or more outside it, `None` elsewhere.
fn expected(scene: &Scene, size: [u32; 2]) -> Vec<Option<bool>> {
    let eta = scene.desc.water.eta;
    let mut out = Vec::new();
    for (near, dir) in common::eye_rays(scene, size) {
        let at_water = near + dir * (-near.y / dir.y);
        let inside_water = at_water.x.abs() < 1.95 && at_water.z.abs() < 1.95;
        let r = caustics::optics::refract(dir, Vec3::Y, 1.0 / eta).expect("refracts");
        let q = at_water + r * ((-1.0 - at_water.y) / r.y);
        let d = q.x.abs().max(q.z.abs());
        out.push(match (inside_water, d) {
            (false, _) => None,
            (true, d) if d < 0.47 => Some(true),
            (true, d) if d > 0.53 && d < 2.5 => Some(false),
            _ => None,
        });
    }
    out
}

fn check(plate_height: f32, what: &str) {
    let scene = scene(plate_height);
    let ctx = common::context();
    let size = [128, 128];
    let expect = expected(&scene, size);
    for method in [Method::Planes, Method::ImageSpace] {
        let even = [1, 2, 16, 256].map(Planes::Even);
        for planes in even.into_iter().chain([Planes::Auto]) {
            let settings = Settings {
                method,
                size,
                texture_size: 512,
                water_grid: 32,
                ..Settings::default()
            }
            .with_planes(planes, PlaneChoice::default());
            // Without reflection: the sun's glint on the water whitens plate pixels.
            let toggles = Toggles {
                reflection: false,
                ..Toggles::default()
            };
            let frame = common::render_with(&ctx, &scene, settings, 0.0, toggles);
            let (mut plate, mut floor, mut wrong) = (0, 0, 0);
            for (k, e) in expect.iter().enumerate() {
                let Some(is_plate) = e else { continue };
                let p = frame
                    .image
                    .get_pixel(k as u32 % size[0], k as u32 / size[0]);
                let red = i32::from(p[0]) - i32::from(p[1]) > 60;
                if *is_plate {
                    plate += 1;
                } else {
                    floor += 1;
                }
                if red != *is_plate {
                    wrong += 1;
                }
            }
            println!(
                "{what}, {method}, {planes} planes: {plate} plate and {floor} floor pixels, {wrong} wrong"
            );
            assert!(
                plate > 300 && floor > 2000,
                "the plate or the floor is off screen"
            );
            assert!(
                wrong == 0,
                "{what}, {method}, {planes} planes: {wrong} pixels show the wrong object"
            );
        }
    }
}

#[test]
fn a_plate_1_mm_over_the_floor_is_a_plate_at_any_plane_count() {
    check(-0.999, "plate 1 mm up");
}

#[test]
fn a_plate_lying_on_the_floor_is_a_plate_at_any_plane_count() {
    check(-1.0, "plate on the floor");
}

/// At 1 plane the teapot's single plane used to lie behind the pool's, and the teapot
/// vanished: now it covers as many pixels as at 50 planes, within 5%. On the
/// grey-water scene, where the teapot stays orange under the water.
#[test]
fn the_teapot_stays_visible_at_one_plane() {
    let scene = common::scene(include_str!("scenes/grey-water.toml"));
    let ctx = common::context();
    let teapot = |planes: u32| {
        let settings = Settings {
            planes,
            size: [128, 128],
            texture_size: 256,
            ..Settings::default()
        };
        let frame = common::render(&ctx, &scene, settings, 1.0);
        // The teapot's orange against the pool's blue-grey tiles.
        frame
            .image
            .pixels()
            .filter(|p| i32::from(p[0]) - i32::from(p[2]) > 25)
            .count()
    };
    let (one, fifty) = (teapot(1), teapot(50));
    println!("teapot pixels: {one} at 1 plane, {fifty} at 50");
    assert!(
        fifty > 300,
        "the teapot covers only {fifty} pixels at 50 planes"
    );
    assert!(
        (one as f64 - fifty as f64).abs() < 0.05 * fifty as f64,
        "the teapot covers {one} pixels at 1 plane, {fifty} at 50"
    );
}
