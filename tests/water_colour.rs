//! Water colour: absorption per colour along the sunlight's path (the caustic map
//! carries green's, eq. 4 turns it into red's and blue's) and along the eye's,
//! against the analytic value under flat water and against the reference, which
//! absorbs each photon and eye ray along its own path.

mod common;

use caustics::optics;
use caustics::passes::{Settings, Toggles};
use caustics::reference;
use caustics::scene::Scene;
use glam::Vec3;

/// Strongly coloured water (red 24 times blue), a grey floor 1 m down seen from above.
const ABSORPTION: [f32; 3] = [1.2, 0.3, 0.05];

fn scene(waves: &str, absorption: [f32; 3], ambient: f32) -> Scene {
    common::scene(&format!(
        r#"
[camera]
eye = [0.0, 6.0, 0.0]
target = [0.0, -1.0, 0.0]
fov_y_deg = 30.0

[light]
direction = [0.3, -1.0, 0.2]
ambient = {ambient:?}

[water]
size = [2.0, 2.0]
absorption = {absorption:?}
fresnel = true
{waves}

[[objects]]
name = "floor"
shape = {{ kind = "plane", size = [8.0, 8.0] }}
position = [0.0, -1.0, 0.0]
albedo = [0.8, 0.8, 0.8]
"#
    ))
}

fn settings() -> Settings {
    Settings {
        size: [128, 128],
        texture_size: 256,
        ..Settings::default()
    }
}

/// Under flat water every beam reaches the floor along `t_mean`: each colour of the
/// shaded map (no ambient light) is green's times `e^(-(K - K_g) s)`, `s = 1 m / |t.y|`,
/// to the half float's precision (measured: 5.8e-4 at most).
#[test]
fn flat_water_absorbs_each_colour_along_the_sunlight_s_path() {
    let scene = scene("", ABSORPTION, 0.0);
    let frame = common::render(&common::context(), &scene, settings(), 0.0);
    let floor = common::map(&frame, "floor");
    let t = optics::mean_transmitted(scene.light_dir(), scene.desc.water.eta);
    let path = 1.0 / t.y.abs();
    let k = Vec3::from(ABSORPTION);
    let expected = (-(k - Vec3::splat(k.y)) * path).exp();
    let (mut lit, mut worst) = (0, 0.0f32);
    for texel in &floor.shaded {
        if texel[1] < 0.05 {
            continue;
        }
        lit += 1;
        for c in [0, 2] {
            let ratio = texel[c] / texel[1];
            worst = worst.max((ratio / expected[c] - 1.0).abs());
        }
    }
    println!("{lit} lit texels; red/green and blue/green within {worst:.1e} of {expected}");
    assert!(lit > 2_000, "only {lit} floor texels are lit");
    assert!(worst < 2e-3, "colour ratios off by {worst}");
}

/// The frame against the reference image, colour by colour, over the water. Under
/// flat water both are exact up to the reference's noise (measured: 0.85, 1.83 and
/// 1.93/255 for red, green, blue; about 1.6% noise at 3 900 photons a disc). Under
/// waves the method's own caustic error adds the same to every colour (2.08, 4.23,
/// 4.50; green's is the same for grey water), and red's paths, taken as the texel's
/// own, add nothing visible. Grey water at green's `K` is 58 to 62/255 off in red: what
/// the comparison would see if the colours were not absorbed each their own way.
#[test]
fn the_water_s_colour_matches_the_reference() {
    let waves = "[[water.waves]]\namplitude = 0.012\nwavelength = 0.5\ndirection = [1.0, 0.3]\n\n\
                 [[water.waves]]\namplitude = 0.008\nwavelength = 0.35\ndirection = [-0.4, 1.0]\n";
    let ctx = common::context();
    let config = reference::Config {
        photons: 2_000_000,
        seed: 9,
        radius: Some(0.05),
        image: true,
        reflection: true,
    };
    let mean_difference = |gpu: &image::RgbaImage, reference: &image::RgbaImage| {
        // The water's central square, clear of its edges.
        let (mut sum, mut n) = ([0.0f64; 3], 0);
        for y in 24..104 {
            for x in 24..104 {
                let (a, b) = (gpu.get_pixel(x, y), reference.get_pixel(x, y));
                for c in 0..3 {
                    sum[c] += a[c].abs_diff(b[c]) as f64;
                }
                n += 1;
            }
        }
        sum.map(|s| s / n as f64)
    };
    for (name, waves, bound) in [("flat", "", 3.0), ("waves", waves, 6.0)] {
        let scene = scene(waves, ABSORPTION, 0.12);
        let truth = reference::render(&scene, &settings(), 0.0, &config, false).expect("reference");
        let truth = &truth.image.as_ref().expect("image").srgb;
        let gpu = common::render_with(&ctx, &scene, settings(), 0.0, Toggles::default()).image;
        let grey = scene_with_grey(&scene);
        let grey = common::render_with(&ctx, &grey, settings(), 0.0, Toggles::default()).image;
        let (with, without) = (mean_difference(&gpu, truth), mean_difference(&grey, truth));
        println!(
            "{name}: mean difference from the reference per colour {with:.2?}/255; grey water {without:.2?}"
        );
        assert!(with.iter().all(|d| *d < bound), "{name}: {with:?}");
        assert!(
            without[0] > 8.0,
            "{name}: the comparison cannot tell: {without:?}"
        );
    }
}

/// `scene` with grey water at green's absorption.
fn scene_with_grey(scene: &Scene) -> Scene {
    let mut desc = scene.desc.clone();
    desc.water.absorption = [desc.water.absorption[1]; 3];
    Scene::from_desc(desc, std::path::Path::new(".")).expect("grey water")
}

/// The default water grid resolves the default waves (0.26 to 0.62 m long, 8 grid
/// spacings on the shortest): at the accuracy study's scale (8 x 8 texel boxes) the
/// pool's caustic map at 128 vertices a side lies within 8% of a three times finer
/// grid's (measured 6.9%, and 4.5% at 192; README, "Water colour and waves").
#[test]
fn the_default_grid_resolves_the_default_waves() {
    let scene = Scene::default_scene().unwrap();
    let ctx = common::context();
    let pool = |water_grid: u32| {
        let settings = Settings {
            size: [64, 64],
            water_grid,
            ..Settings::default()
        };
        let frame = common::render(&ctx, &scene, settings, 1.0);
        let m = common::map(&frame, "pool");
        let (n, cell) = (m.size as usize, 8);
        let mut boxes = vec![0.0f64; (n / cell) * (n / cell)];
        for (k, c) in m.caustic.iter().enumerate() {
            let (i, j) = (k % n / cell, k / n / cell);
            boxes[j * (n / cell) + i] += c[0] as f64 / (cell * cell) as f64;
        }
        boxes
    };
    let fine = pool(384);
    let lit: Vec<usize> = (0..fine.len()).filter(|&i| fine[i] > 0.0).collect();
    assert!(lit.len() > 1000, "only {} lit boxes", lit.len());
    let mean = lit.iter().map(|&i| fine[i]).sum::<f64>() / lit.len() as f64;
    let error = |grid: u32| {
        let coarse = pool(grid);
        let squares = lit.iter().map(|&i| (coarse[i] - fine[i]).powi(2));
        (squares.sum::<f64>() / lit.len() as f64).sqrt() / mean
    };
    let (default, finer) = (error(Settings::default().water_grid), error(192));
    println!(
        "pool caustic map, 8x8 texels, relative RMSE against a 384 grid: {default:.3} at 128, {finer:.3} at 192"
    );
    assert!(default < 0.08, "grid 128 is {default:.3} off a 384 grid");
    assert!(finer < default, "a finer grid is further off: {finer:.3}");
}
