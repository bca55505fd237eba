//! The picture: the default scene against a committed golden image, caustic contrast
//! with waves and none without, and the two slab tests drawing the same caustic map.

mod common;

use caustics::passes::SlabTest;
use caustics::passes::{Settings, Toggles};
use image::{Rgba, RgbaImage};

/// With light visibility and reflection (the default): the teapot's shadow on the
/// floor, the walls above the water and the sky in the water.
const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/default-256.png");
/// `--no-reflection`, on the grey-water scene below.
const GOLDEN_NO_REFLECTION: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/golden/default-256-no-reflection.png"
);
/// The paper's model and picture (`--no-shadows --no-reflection`), on the grey-water
/// scene below.
const GOLDEN_NO_SHADOWS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/golden/default-256-no-shadows.png"
);
/// The default scene as it was before water colour (grey absorption 0.15 1/m, longer
/// waves, paler tiles): the older goldens' scene, so that they guard the paper's model
/// whatever the default scene becomes.
const GREY_WATER: &str = include_str!("scenes/grey-water.toml");

fn golden_settings() -> Settings {
    Settings {
        size: [256, 256],
        ..Settings::default()
    }
}

/// The default scene at t = 1 s, 256x256, default settings, against the golden image,
/// drawn with each slab test the device has: the stencil test (the default where
/// `VK_EXT_shader_stencil_export` exists, and what made the golden image) and the
/// discard test. The test prints which ran; a device without stencil export says so.
///
/// Tolerance: lavapipe's rasteriser is exact fixed-point, but its shader math (exp,
/// sqrt, refract in LLVM-compiled SIMD) may round differently on another CPU or Mesa
/// build. One flipped rounding moves a slab decision or a beam's edge by a texel, which
/// changes isolated pixels, not the picture. So: mean absolute error under 1.5/255 per
/// channel and under 1% of pixels off by more than 24/255. A wrong pass (no caustics, a
/// missing object, a wrong refraction) changes tens of per cent of the pixels by far more.
/// `UPDATE_GOLDEN=1` rewrites the golden images from the stencil path and then fails,
/// so that a refresh is never reported as a pass.
#[test]
fn default_scene_matches_the_golden_image() {
    let no_reflection = Toggles {
        reflection: false,
        ..Toggles::default()
    };
    let paper = Toggles {
        shadows: false,
        reflection: false,
        ..Toggles::default()
    };
    let default = caustics::scene::Scene::default_scene().unwrap();
    let before = common::scene(GREY_WATER);
    let goldens = [
        (GOLDEN, &default, Toggles::default()),
        (GOLDEN_NO_REFLECTION, &before, no_reflection),
        (GOLDEN_NO_SHADOWS, &before, paper),
    ];
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        for (path, scene, toggles) in goldens {
            update_golden(path, scene, toggles);
        }
        panic!("the golden images were rewritten; run again without UPDATE_GOLDEN to compare");
    }
    for (path, scene, toggles) in goldens {
        check_golden(path, scene, toggles);
    }
}

fn update_golden(path: &str, scene: &caustics::scene::Scene, toggles: Toggles) {
    assert_eq!(
        SlabTest::of(&common::context()),
        SlabTest::Stencil,
        "the golden image is made with the stencil slab test, which this device lacks"
    );
    let frame = common::render_with(&common::context(), scene, golden_settings(), 1.0, toggles);
    frame.image.save(path).unwrap();
}

fn check_golden(path: &str, scene: &caustics::scene::Scene, toggles: Toggles) {
    let default_path = SlabTest::of(&common::context());
    let golden = image::open(path)
        .unwrap_or_else(|e| panic!("{path}: {e} (UPDATE_GOLDEN=1 makes the default one)"))
        .to_rgba8();
    let mut compared = 0;
    for slab in [SlabTest::Stencil, SlabTest::Discard] {
        if slab == SlabTest::Stencil && default_path != SlabTest::Stencil {
            println!("golden: no stencil export here: only the discard slab test is compared");
            continue;
        }
        let ctx = common::context_with(Some(slab));
        assert_eq!(SlabTest::of(&ctx), slab);
        let frame = common::render_with(&ctx, scene, golden_settings(), 1.0, toggles);
        let name = format!(
            "{}{}",
            if toggles.shadows { "" } else { ", no shadows" },
            if toggles.reflection {
                ""
            } else {
                ", no reflection"
            }
        );
        compare_with_golden(
            &frame.image,
            &golden,
            &format!("{}{name}", format!("{slab:?}").to_lowercase()),
        );
        compared += 1;
    }
    assert!(compared > 0, "no slab test ran");
}

/// Fails, writing the frame and a difference picture, unless `image` is within the
/// golden test's tolerance of `golden`; prints the figures either way.
fn compare_with_golden(image: &RgbaImage, golden: &RgbaImage, path: &str) {
    assert_eq!(golden.dimensions(), image.dimensions());
    let mut diff = RgbaImage::new(256, 256);
    let (mut sum, mut far) = (0u64, 0usize);
    for (x, y, a) in image.enumerate_pixels() {
        let b = golden.get_pixel(x, y);
        let d: Vec<u8> = (0..3).map(|c| a[c].abs_diff(b[c])).collect();
        sum += d.iter().map(|v| *v as u64).sum::<u64>();
        if d.iter().any(|v| *v > 24) {
            far += 1;
        }
        diff.put_pixel(
            x,
            y,
            Rgba([
                d[0].saturating_mul(4),
                d[1].saturating_mul(4),
                d[2].saturating_mul(4),
                255,
            ]),
        );
    }
    let mean = sum as f64 / (256.0 * 256.0 * 3.0);
    let far_fraction = far as f64 / (256.0 * 256.0);
    println!(
        "golden, {path} slab test: mean abs error {mean:.3}/255, {:.3}% of pixels off by > 24/255",
        100.0 * far_fraction
    );
    if mean > 1.5 || far_fraction > 0.01 {
        let dir = common::output_dir();
        image
            .save(dir.join(format!("default-256-{path}-actual.png")))
            .unwrap();
        diff.save(dir.join(format!("default-256-{path}-difference.png")))
            .unwrap();
        panic!(
            "{path} slab test: frame differs from the golden image (mean {mean:.3}/255, {:.2}% far); see {}",
            100.0 * far_fraction,
            dir.display()
        );
    }
}

/// Coefficient of variation of `I_c` over the texels of `object` that receive light.
fn caustic_contrast(frame: &common::Frame, object: &str) -> f64 {
    let m = common::map(frame, object);
    let lit: Vec<f32> = m
        .caustic
        .iter()
        .map(|c| c[0])
        .filter(|i| *i > 0.0)
        .collect();
    assert!(
        lit.len() > 1000,
        "{object}: too few lit texels ({})",
        lit.len()
    );
    common::mean_and_cv(&lit).1
}

#[test]
fn waves_make_caustics_and_flat_water_none() {
    let ctx = common::context();
    let settings = Settings {
        size: [64, 64],
        texture_size: 256,
        ..Settings::default()
    };
    // Without absorption and without shadows (the teapot's on the floor, the lid's knob's
    // on the lid), so that only focusing can vary I_c across a surface.
    let no_shadows = Toggles {
        shadows: false,
        ..Toggles::default()
    };
    let clear = |scene: caustics::scene::Scene| {
        let mut desc = scene.desc;
        desc.water.absorption = [0.0; 3];
        caustics::scene::Scene::from_desc(desc, std::path::Path::new(".")).unwrap()
    };
    let wavy = common::render_with(
        &ctx,
        &clear(caustics::scene::Scene::default_scene().unwrap()),
        settings,
        1.0,
        no_shadows,
    );
    let flat = common::render_with(
        &ctx,
        &clear(common::default_with_waves("")),
        settings,
        1.0,
        no_shadows,
    );
    for object in ["pool", "teapot"] {
        let (w, f) = (
            caustic_contrast(&wavy, object),
            caustic_contrast(&flat, object),
        );
        println!("{object}: std/mean of I_c, wavy {w:.3}, flat {f:.2e}");
        // Measured on lavapipe: pool 1.16, teapot 0.58 with waves; 2e-6 flat. The bounds
        // sit far from both, so only a lost pattern or a spurious one fails.
        assert!(
            w > 0.15,
            "{object}: waves should focus light into caustics (std/mean {w})"
        );
        assert!(
            f < 0.01,
            "{object}: flat water should light it evenly (std/mean {f})"
        );
    }
}

#[test]
fn stencil_and_discard_slab_tests_draw_the_same_caustic_map() {
    let settings = Settings {
        size: [64, 64],
        texture_size: 128,
        water_grid: 48,
        planes: 7,
        ..Settings::default()
    };
    let scene = caustics::scene::Scene::default_scene().unwrap();
    let stencil_ctx = common::context_with(None);
    if SlabTest::of(&stencil_ctx) != SlabTest::Stencil {
        eprintln!("skipped: {} has no stencil export", stencil_ctx.info.name);
        return;
    }
    let a = common::render(&stencil_ctx, &scene, settings, 0.5);
    drop(stencil_ctx);
    let b = common::render(
        &common::context_with(Some(SlabTest::Discard)),
        &scene,
        settings,
        0.5,
    );
    for (ma, mb) in a.maps.iter().zip(&b.maps) {
        let peak = ma.caustic.iter().map(|c| c[0]).fold(0.0f32, f32::max);
        let worst = ma
            .caustic
            .iter()
            .zip(&mb.caustic)
            .map(|(x, y)| (x[0] - y[0]).abs())
            .fold(0.0f32, f32::max);
        assert!(
            worst <= 1e-5 * peak,
            "{}: slab tests disagree by {worst} (peak {peak})",
            ma.name
        );
    }
}

/// The camera pass visits only the objects some ray of a subgroup may meet
/// (`glsl/water.frag`); without subgroups it visits every object. An object left out
/// is one whose plane test and march find nothing for every ray of the subgroup, so the
/// two give the same frame, pixel for pixel: the default scene (a teapot in front of the
/// pool's parts), the pool seen straight down (its walls met at their planes) and the
/// default scene with image-space caustics.
#[test]
fn the_camera_pass_draws_the_same_frame_without_subgroups() {
    let with = common::context();
    if !with.info.fragment_subgroups {
        eprintln!(
            "{} has no subgroup arithmetic in fragment shaders: only the plain camera pass runs",
            with.info.name
        );
    }
    let without = common::context_without_fragment_subgroups();
    assert!(!without.info.fragment_subgroups);
    let default = caustics::scene::Scene::default_scene().unwrap();
    let straight_down = common::scene(include_str!("../assets/straight-down.toml"));
    let image_space = Settings {
        method: caustics::passes::Method::ImageSpace,
        ..golden_settings()
    };
    for (name, scene, settings) in [
        ("default", &default, golden_settings()),
        ("straight down", &straight_down, golden_settings()),
        ("default, image-space", &default, image_space),
    ] {
        let a = common::render(&with, scene, settings, 1.0);
        let b = common::render(&without, scene, settings, 1.0);
        let differing = a
            .image
            .pixels()
            .zip(b.image.pixels())
            .filter(|(p, q)| p != q)
            .count();
        println!("{name}: {differing} pixels differ without subgroups");
        assert_eq!(differing, 0, "{name}: the frames differ");
    }
}
