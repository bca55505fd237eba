//! Reflection on the water: the renderer's mirror-view march against the reference's
//! exact reflected rays, the sun's glint where the mirror law puts it, and the paper's
//! picture with `reflection` off.

mod common;

use caustics::passes::{Settings, Toggles};
use caustics::reference::{self, Reference};
use caustics::scene::Scene;
use glam::Vec3;
use image::RgbaImage;

/// A red wall standing in the water (1.6 m tall, 0.6 m of it above the rest level) in
/// front of a grey floor 1 m down, seen from in front and above; the sun behind the eye
/// lights the wall's face. `waves`: TOML `[[water.waves]]` tables.
fn wall_scene(name: &str, waves: &str) -> Scene {
    let dir = common::output_dir().join("reflection").join(name);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("wall.obj"),
        "v -1 -1 -1.2\nv 1 -1 -1.2\nv 1 0.6 -1.2\nv -1 0.6 -1.2\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n",
    )
    .unwrap();
    let toml = format!(
        r#"
[camera]
eye = [0.0, 0.7, 3.4]
target = [0.0, -0.1, -1.0]
fov_y_deg = 50.0

[light]
direction = [0.2, -1.0, -0.6]
irradiance = 1.0
ambient = 0.2

[water]
size = [4.0, 4.0]
eta = 1.333
absorption = 0.0
fresnel = true
{waves}

[[objects]]
name = "floor"
shape = {{ kind = "plane", size = [6.0, 6.0] }}
position = [0.0, -1.0, 0.0]
albedo = [0.5, 0.5, 0.5]

[[objects]]
name = "wall"
shape = {{ kind = "obj", path = "wall.obj" }}
albedo = [0.8, 0.3, 0.2]
"#
    );
    std::fs::write(dir.join("wall.toml"), &toml).unwrap();
    Scene::load(&dir.join("wall.toml")).expect("wall scene loads")
}

const SIZE: [u32; 2] = [256, 256];

fn settings() -> Settings {
    Settings {
        size: SIZE,
        texture_size: 256,
        ..Settings::default()
    }
}

fn frame(scene: &Scene, reflection: bool) -> RgbaImage {
    let toggles = Toggles {
        reflection,
        ..Toggles::default()
    };
    common::render_with(&common::context(), scene, settings(), 1.0, toggles).image
}

/// The reference image, its density estimate over 0.15 m: under flat water the floor's
/// irradiance is even, so a wide disc costs no bias and leaves about 1% noise.
fn reference_image(scene: &Scene, reflection: bool) -> Reference {
    let config = reference::Config {
        photons: 2_000_000,
        seed: 3,
        radius: Some(0.15),
        image: true,
        reflection,
    };
    reference::render(scene, &settings(), 1.0, &config, false).expect("reference renders")
}

/// Per pixel, the largest channel difference, in 8-bit steps.
fn differences(a: &RgbaImage, b: &RgbaImage) -> Vec<u8> {
    a.pixels()
        .zip(b.pixels())
        .map(|(p, q)| (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap())
        .collect()
}

/// Over the pixels that reflection changes by more than 8/255 (the sky and the wall in
/// the water), how far the frame lies from the reference image: the mean largest
/// channel difference in 8-bit steps, and the share of pixels off by more than 24. The
/// same for the frame without reflection, against the same reference, which shows what
/// the comparison would see if reflection were wrong or missing.
fn compare_with_reference(scene: &Scene, name: &str) -> ([f64; 2], [f64; 2]) {
    let on = frame(scene, true);
    let off = frame(scene, false);
    let reference = reference_image(scene, true);
    let ref_srgb = &reference.image.as_ref().expect("image").srgb;
    let footprint: Vec<usize> = differences(&on, &off)
        .iter()
        .enumerate()
        .filter(|(_, d)| **d > 8)
        .map(|(i, _)| i)
        .collect();
    assert!(
        footprint.len() > 10_000,
        "{name}: reflection changes only {} pixels",
        footprint.len()
    );
    let stats = |frame: &RgbaImage| {
        let d = differences(frame, ref_srgb);
        let n = footprint.len() as f64;
        let mean = footprint.iter().map(|&i| d[i] as f64).sum::<f64>() / n;
        let far = footprint.iter().filter(|&&i| d[i] > 24).count() as f64 / n;
        [mean, far]
    };
    let (with, without) = (stats(&on), stats(&off));
    println!(
        "{name}: {} pixels reflect; GPU against the reference there: mean {:.2}/255, {:.2}% over 24; \
         without reflection: mean {:.2}/255, {:.2}% over 24",
        footprint.len(),
        with[0],
        100.0 * with[1],
        without[0],
        100.0 * without[1]
    );
    let dir = common::output_dir().join("reflection");
    on.save(dir.join(format!("{name}-gpu.png"))).unwrap();
    ref_srgb
        .save(dir.join(format!("{name}-reference.png")))
        .unwrap();
    (with, without)
}

/// On flat water each reflected ray's mirror image runs along one pixel of the mirror
/// view, so the march is exact: what is left is the rasteriser's edges and the
/// reference's 1% photon noise (measured: mean 0.32/255, 0.03% of pixels over 24).
/// Without reflection the same pixels are off by 17.8/255 on average.
#[test]
fn flat_water_reflects_the_wall_as_the_reference_does() {
    let (with, without) = compare_with_reference(&wall_scene("flat", ""), "flat");
    assert!(with[0] < 1.5 && with[1] < 0.005, "flat water: {with:?}");
    assert!(without[0] > 8.0, "the comparison cannot tell: {without:?}");
}

/// Under waves the mirror view misses what it hides and the floor's caustics carry the
/// method's own error (measured: mean 1.14/255, 0.86% of pixels over 24; without
/// reflection 17.4/255).
#[test]
fn wavy_water_reflects_the_wall_as_the_reference_does() {
    let scene = wall_scene(
        "wavy",
        "[[water.waves]]\namplitude = 0.01\nwavelength = 0.6\ndirection = [0.3, 1.0]\n\n\
         [[water.waves]]\namplitude = 0.006\nwavelength = 0.37\ndirection = [1.0, -0.4]\n",
    );
    let (with, without) = compare_with_reference(&scene, "wavy");
    assert!(with[0] < 3.0 && with[1] < 0.02, "wavy water: {with:?}");
    assert!(without[0] > 8.0, "the comparison cannot tell: {without:?}");
}

/// Flat water, the eye looking down at the angle the sun stands above the horizon on
/// the far side: the mirror law puts the sun's disc at the centre of the frame, where
/// both the renderer and the reference show it white, a few pixels across (the disc's
/// radiance, E0 over its solid angle, saturates even 2% of it); without reflection it
/// is not there.
#[test]
fn the_sun_glints_where_the_mirror_law_puts_it() {
    let light = Vec3::new(0.0, -0.6, 0.8);
    let eye = Vec3::new(0.0, 2.0, 3.0);
    let view = Vec3::new(0.0, -0.6, -0.8);
    let target = eye + 5.0 * view;
    let scene = common::scene(&format!(
        r#"
[camera]
eye = {eye:?}
target = {target:?}
fov_y_deg = 40.0

[light]
direction = {light:?}

[water]
size = [6.0, 6.0]
fresnel = true

[[objects]]
name = "floor"
shape = {{ kind = "plane", size = [8.0, 8.0] }}
position = [0.0, -1.0, 0.0]
albedo = [0.3, 0.3, 0.3]
"#,
        eye = eye.to_array(),
        target = target.to_array(),
        light = light.to_array(),
    ));
    let centre = |image: &RgbaImage| *image.get_pixel(SIZE[0] / 2, SIZE[1] / 2);
    // The white pixels: how many, and their centroid's distance from the centre.
    let glint = |image: &RgbaImage| {
        let white: Vec<(f32, f32)> = image
            .enumerate_pixels()
            .filter(|(_, _, p)| p.0[..3].iter().all(|v| *v >= 250))
            .map(|(x, y, _)| (x as f32 + 0.5, y as f32 + 0.5))
            .collect();
        let n = white.len().max(1) as f32;
        let (sx, sy) = white.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let off = (sx / n - SIZE[0] as f32 / 2.0).hypot(sy / n - SIZE[1] as f32 / 2.0);
        (white.len(), off)
    };
    let on = frame(&scene, true);
    let reference = reference_image(&scene, true);
    let reference = &reference.image.as_ref().expect("image").srgb;
    for (what, image) in [("renderer", &on), ("reference", reference)] {
        let c = centre(image);
        assert!(
            c.0[..3].iter().all(|v| *v >= 250),
            "{what}: the frame's centre is {c:?}"
        );
        // The disc, 0.53 degrees across, spans 3.4 pixels of this 40-degree view.
        let (white, off) = glint(image);
        println!("{what}: {white} white pixels, centroid {off:.2} px from the centre");
        assert!(
            (1..=40).contains(&white) && off <= 1.0,
            "{what}: {white} white pixels, {off} px off"
        );
    }
    let off = frame(&scene, false);
    let c = centre(&off);
    assert!(
        c.0[..3].iter().any(|v| *v < 200),
        "without reflection the centre is {c:?}"
    );
}
