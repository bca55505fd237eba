//! A pool's walls, each drawn with a texture frame of its own: seen straight down (every
//! wall parallel to the centre's refracted eye ray) and from the default camera (the
//! right-hand wall seen, through the water, from the side one frame for the whole pool
//! sees from behind), the frame's wall pixels against the reference's.

mod common;

use caustics::optics::refract;
use caustics::output::srgb8;
use caustics::passes::{Settings, Toggles};
use caustics::reference::{self, Reference};
use caustics::scene::Scene;
use glam::Vec3;
use image::RgbaImage;

const SIZE: [u32; 2] = [256, 256];
/// Eye and target: straight down, and the default scene's camera.
const STRAIGHT_DOWN: ([f32; 3], [f32; 3]) = ([0.0, 4.5, 0.0], [0.0, -1.5, 0.0]);
const DEFAULT_CAMERA: ([f32; 3], [f32; 3]) = ([1.3, 3.4, 3.1], [-0.1, -1.3, -0.3]);
const HALF: f32 = 2.0;
const DEPTH: f32 = 1.5;

/// The default scene's pool without its teapot or tiles, under flat water, seen from
/// `eye` towards `target`.
fn pool_scene((eye, target): ([f32; 3], [f32; 3])) -> Scene {
    common::scene(&format!(
        r#"
[camera]
eye = {eye:?}
target = {target:?}
fov_y_deg = 50.0

[light]
direction = [0.35, -1.0, 0.3]

[water]
size = [4.0, 4.0]
fresnel = true

[[objects]]
name = "pool"
shape = {{ kind = "pool", size = [4.0, 4.0], depth = {DEPTH}, rim = 0.12, deck = 0.4 }}
albedo = [0.45, 0.74, 0.92]
"#
    ))
}

fn settings() -> Settings {
    Settings {
        size: SIZE,
        texture_size: 256,
        ..Settings::default()
    }
}

/// The pixels whose refracted eye ray (flat water) meets a wall, at least 5 cm from the
/// wall's edges (the floor, the water, the other walls), found from the geometry.
fn wall_pixels(scene: &Scene) -> Vec<usize> {
    let eta = scene.desc.water.eta;
    let mut pixels = Vec::new();
    for (pixel, (near, dir)) in common::eye_rays(scene, SIZE).into_iter().enumerate() {
        if dir.y >= 0.0 {
            continue;
        }
        let p = near + (-near.y / dir.y) * dir;
        if p.x.abs() >= HALF || p.z.abs() >= HALF {
            continue;
        }
        let Some(r) = refract(dir, Vec3::Y, 1.0 / eta) else {
            continue;
        };
        // The first of the four wall planes and the floor the ray meets.
        let to_plane = |d: f32, at: f32| {
            if d.abs() < 1e-9 {
                f32::INFINITY
            } else {
                (HALF * d.signum() - at) / d
            }
        };
        let (to_x, to_z) = (to_plane(r.x, p.x), to_plane(r.z, p.z));
        let to_floor = (-DEPTH - p.y) / r.y;
        if to_x.min(to_z) >= to_floor {
            continue;
        }
        let q = p + to_x.min(to_z) * r;
        let along = if to_x < to_z { q.z } else { q.x };
        if q.y < -DEPTH + 0.05 || q.y > -0.05 || along.abs() > HALF - 0.05 {
            continue;
        }
        pixels.push(pixel);
    }
    pixels
}

fn reference_image(scene: &Scene) -> Reference {
    let config = reference::Config {
        photons: 4_000_000,
        seed: 5,
        radius: Some(0.05),
        image: true,
        reflection: true,
    };
    reference::render(scene, &settings(), 0.0, &config, false).expect("reference renders")
}

/// Mean over `pixels` of the largest channel difference, in 8-bit steps.
fn mean_difference(a: &RgbaImage, b: &RgbaImage, pixels: &[usize]) -> f64 {
    let (a, b) = (a.as_raw(), b.as_raw());
    pixels
        .iter()
        .map(|&i| {
            (0..3)
                .map(|c| a[4 * i + c].abs_diff(b[4 * i + c]))
                .max()
                .unwrap() as f64
        })
        .sum::<f64>()
        / pixels.len() as f64
}

/// The frame's wall pixels against the reference's must be within 3/255 on average, and
/// the reference's against the water's "deep" colour, which the frame showed where a
/// wall went missing, at least three times that (else the comparison cannot tell).
fn assert_walls_match_the_reference(name: &str, scene: &Scene) {
    let pixels = wall_pixels(scene);
    let frame = common::render_with(
        &common::context(),
        scene,
        settings(),
        0.0,
        Toggles::default(),
    )
    .image;
    let reference = reference_image(scene);
    let reference = &reference.image.as_ref().expect("image").srgb;
    let deep = caustics::passes::tone_map(Vec3::from(scene.desc.water.deep));
    let deep = image::Rgba([srgb8(deep.x), srgb8(deep.y), srgb8(deep.z), 255]);
    let missing = RgbaImage::from_pixel(SIZE[0], SIZE[1], deep);
    let (against_reference, against_deep) = (
        mean_difference(&frame, reference, &pixels),
        mean_difference(&missing, reference, &pixels),
    );
    let dir = common::output_dir().join("walls");
    std::fs::create_dir_all(&dir).unwrap();
    frame.save(dir.join(format!("{name}-gpu.png"))).unwrap();
    reference
        .save(dir.join(format!("{name}-reference.png")))
        .unwrap();
    println!(
        "{name}: {} wall pixels; frame against the reference {against_reference:.2}/255, \
         the deep colour against it {against_deep:.2}/255",
        pixels.len()
    );
    assert!(pixels.len() > 5_000, "{name}: {} wall pixels", pixels.len());
    assert!(
        against_reference < 3.0,
        "{name}: the walls are off by {against_reference:.2}/255"
    );
    assert!(
        against_deep > 3.0 * against_reference,
        "{name}: the comparison cannot tell: {against_deep:.2}/255"
    );
}

/// Measured: 0.84/255 over 18 912 wall pixels; the deep colour, which one frame for
/// the whole pool showed there, is 41.1/255 off.
#[test]
fn walls_seen_straight_down_are_there() {
    assert_walls_match_the_reference("straight-down", &pool_scene(STRAIGHT_DOWN));
}

/// Measured: 0.58/255 over 10 661 wall pixels; the deep colour 35.8/255.
#[test]
fn the_wall_one_frame_sees_from_behind_is_there() {
    assert_walls_match_the_reference("default-camera", &pool_scene(DEFAULT_CAMERA));
}

/// Both caustic methods light the right-hand wall (from the default camera, flat water)
/// as the reference does, in the wall's own frame: caustic map relative RMSE at 4x4
/// texels. Image-space caustic mapping took the wall's normal from its depth texture,
/// where a wall seen along its length reads as an edge and the normal as `v_r`: 7.7
/// times too bright (`caustics accuracy`, before the flat object's plane gave it).
#[test]
fn both_methods_light_the_right_hand_wall_as_the_reference_does() {
    use caustics::accuracy;
    use caustics::passes::{Method, PlaneChoice, Planes};
    let scene = pool_scene(DEFAULT_CAMERA);
    let config = reference::Config {
        photons: 4_000_000,
        seed: 9,
        radius: None,
        image: false,
        reflection: true,
    };
    let reference =
        reference::render(&scene, &settings(), 0.0, &config, false).expect("reference renders");
    let halves = accuracy::reference_halves(&reference);
    let ctx = common::context();
    for method in [Method::Planes, Method::ImageSpace] {
        let settings = Settings {
            method,
            ..settings()
        }
        .with_planes(Planes::Auto, PlaneChoice::default());
        let gpu = accuracy::render_gpu(&ctx, &scene, settings, 0.0).expect("GPU frame");
        let (_, objects, _) = accuracy::compare(&gpu, &reference, halves.as_ref(), 4);
        let (_, wall) = objects
            .iter()
            .find(|(name, _)| name == "pool wall xmax")
            .expect("the wall's map");
        println!(
            "{}: pool wall xmax caustic rel RMSE {:.3} (reference noise {:.3})",
            method.name(),
            wall.rel_rmse,
            wall.noise_rel_rmse
        );
        assert!(
            wall.rel_rmse < 0.3,
            "{}: {:.3}",
            method.name(),
            wall.rel_rmse
        );
    }
    common::assert_no_validation_errors(&ctx);
}
