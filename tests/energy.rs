//! Physics of the caustic map: flux is conserved and flat water gives the analytic
//! irradiance.
//!
//! The receiver is a large flat floor 1 m under a 2 m x 2 m water surface, seen from
//! straight above, so the refracted viewing ray is -y, every reference plane is
//! parallel to the floor, and the floor lies in one slab. Every beam then lands on the
//! floor, and the caustic map's second channel (flux per unit plane area, Phi
//! exp(-K s) / A_d, additively blended) summed over texels times the texel area must
//! equal the flux entering the water.
//!
//! Both caustic methods must pass: the paper's planes and image-space caustic mapping,
//! whose light rays meet the floor itself rather than a reference plane.

mod common;

use caustics::optics::{self, Beam};
use caustics::passes::{Method, Settings, Toggles};
use caustics::scene::Scene;
use glam::Vec3;

fn floor_scene(waves: &str) -> Scene {
    common::floor_scene(waves, 0.1)
}

fn settings(method: Method, planes: u32) -> Settings {
    Settings {
        method,
        planes,
        fitted: None,
        size: [64, 64],
        texture_size: 1024,
        water_grid: 96,
    }
}

/// Flux that enters the water, `sum Phi * exp(-K s)`, with `s` averaged over each beam's
/// corners as the rasteriser's linear interpolation averages it; and how many beams fold
/// over (reach the floor with flipped orientation) on the way.
fn expected_flux(scene: &Scene, frame: &common::Frame, plane_depth: f32) -> (f64, usize) {
    let water = &frame.inputs.water;
    let v = frame.inputs.frames[0].v;
    let light = scene.light_dir();
    let (eta, k) = (scene.desc.water.eta, scene.desc.water.map_absorption());
    let mut total = 0.0f64;
    let mut folded = 0;
    for t in water.indices.chunks_exact(3) {
        let p = [0, 1, 2].map(|i| water.positions[t[i] as usize]);
        let n = [0, 1, 2].map(|i| water.normals[t[i] as usize]);
        let sunlit = t
            .iter()
            .map(|i| frame.inputs.sunlit[*i as usize])
            .sum::<f32>()
            / 3.0;
        let beam = Beam::new(p, n, sunlit, light, 1.0, eta, false).expect("beam exists");
        let (q, s) = beam
            .meet_plane(v, plane_depth)
            .expect("beam meets the floor");
        let before = (p[1] - p[0]).cross(p[2] - p[0]).y;
        let after = (q[1] - q[0]).cross(q[2] - q[0]).y;
        if before * after < 0.0 {
            folded += 1;
        }
        let absorbed = s.iter().map(|s| (-k * s).exp()).sum::<f32>() / 3.0;
        total += (beam.flux * absorbed) as f64;
    }
    (total, folded)
}

fn deposited_flux(frame: &common::Frame) -> f64 {
    let m = common::map(frame, "floor");
    let area = frame.inputs.frames[0].texel_area([m.size, m.size]) as f64;
    m.caustic.iter().map(|c| c[1] as f64).sum::<f64>() * area
}

fn check_flux(method: Method, waves: &str, planes: u32, expect_folds: bool) {
    let ctx = common::context();
    let scene = floor_scene(waves);
    let frame = common::render(&ctx, &scene, settings(method, planes), 0.7);
    let f = frame.inputs.frames[0];
    assert!(
        (f.v - Vec3::NEG_Y).length() < 1e-5,
        "the floor must be seen straight down"
    );
    let floor_depth = match method {
        // With an odd number of planes the middle plane lies exactly on the floor.
        Method::Planes => f.min.z + optics::plane_depth(planes / 2, planes) * f.extent.z,
        // The rays meet the floor (y = -1) itself, whatever the planes.
        Method::ImageSpace => f.v.dot(Vec3::new(0.0, -1.0, 0.0)),
    };
    let (expected, folded) = expected_flux(&scene, &frame, floor_depth);
    if expect_folds {
        assert!(
            folded > 100,
            "the waves must focus above the floor ({folded} folded beams)"
        );
    }
    let got = deposited_flux(&frame);
    let error = (got - expected).abs() / expected;
    println!(
        "{method}, planes {planes}: deposited {got:.6}, entering {expected:.6}, error {:.3}%, {folded} folded",
        100.0 * error
    );
    assert!(
        error < 0.01,
        "flux error {:.3}% (deposited {got}, entering {expected})",
        100.0 * error
    );
}

#[test]
fn flat_water_conserves_flux() {
    check_flux(Method::Planes, "", 1, false);
}

#[test]
fn wavy_water_focusing_above_the_floor_conserves_flux() {
    check_flux(Method::Planes, common::FOCUSING_WAVES, 1, true);
}

#[test]
fn wavy_water_conserves_flux_with_many_planes() {
    check_flux(Method::Planes, common::FOCUSING_WAVES, 5, true);
}

#[test]
fn image_space_flat_water_conserves_flux() {
    check_flux(Method::ImageSpace, "", 1, false);
}

#[test]
fn image_space_wavy_water_focusing_above_the_floor_conserves_flux() {
    check_flux(Method::ImageSpace, common::FOCUSING_WAVES, 1, true);
}

/// An even number of samples: the floor lies between two of them, so the bisection
/// finds it.
#[test]
fn image_space_wavy_water_conserves_flux_with_many_samples() {
    check_flux(Method::ImageSpace, common::FOCUSING_WAVES, 4, true);
}

#[test]
fn flat_water_gives_the_analytic_uniform_irradiance() {
    check_analytic(Method::Planes, 1);
}

#[test]
fn image_space_flat_water_gives_the_analytic_uniform_irradiance() {
    check_analytic(Method::ImageSpace, 1);
    check_analytic(Method::ImageSpace, 4);
}

fn check_analytic(method: Method, planes: u32) {
    let ctx = common::context();
    let scene = floor_scene("");
    let frame = common::render(&ctx, &scene, settings(method, planes), 0.0);
    let light = scene.light_dir();
    let eta = scene.desc.water.eta;
    let t = optics::mean_transmitted(light, eta);
    let s = 1.0 / t.y.abs();
    let k = scene.desc.water.map_absorption();
    let analytic = light.y.abs() / t.y.abs() * (-k * s).exp();

    // Texels well inside the lit footprint: lit, and so are all neighbours two away.
    let m = common::map(&frame, "floor");
    let n = m.size as usize;
    let lit = |i: usize, j: usize| m.caustic[j * n + i][0] > 0.5 * analytic;
    let mut inside = Vec::new();
    for j in 2..n - 2 {
        for i in 2..n - 2 {
            if lit(i, j) && lit(i - 2, j) && lit(i + 2, j) && lit(i, j - 2) && lit(i, j + 2) {
                inside.push(m.caustic[j * n + i][0]);
            }
        }
    }
    // The footprint is the 2 m x 2 m opening, 0.0064 m^2 per texel at this size.
    assert!(
        inside.len() > 40_000,
        "lit footprint too small: {} texels",
        inside.len()
    );
    let (mean, cv) = common::mean_and_cv(&inside);
    println!(
        "{method}, planes {planes}, flat water: I_c mean {mean:.6}, analytic {analytic:.6}, std/mean {cv:.2e}"
    );
    assert!(
        cv < 0.01,
        "flat water must light the floor uniformly (std/mean {cv})"
    );
    assert!(
        ((mean - analytic as f64) / analytic as f64).abs() < 0.01,
        "I_c {mean} differs from the analytic E0 |L.y| / |t.y| exp(-K s) = {analytic}"
    );
}

/// Caustics off (eq. 4's flat-water light, `eq4` in `glsl/common.glsl`) lights the
/// floor under focusing waves as flat water lights it with caustics on: the same shaded
/// texels, without the waves' pattern. Checked inside the flat water's lit footprint,
/// where its caustic map is within 1% of the analytic irradiance (above), to two steps
/// of the shaded map's half floats (measured: equal); water that absorbs nothing, since
/// caustics off leaves absorption out.
#[test]
fn caustics_off_lights_the_floor_as_flat_water_does() {
    let ctx = common::context();
    let settings = settings(Method::Planes, 1);
    let flat = common::render(&ctx, &common::floor_scene("", 0.0), settings, 0.0);
    let off = Toggles {
        caustics: false,
        ..Toggles::default()
    };
    let waves = common::floor_scene(common::FOCUSING_WAVES, 0.0);
    let uniform = common::render_with(&ctx, &waves, settings, 0.0, off);
    let (flat, uniform) = (common::map(&flat, "floor"), common::map(&uniform, "floor"));
    let n = flat.size as usize;
    let peak = flat.caustic.iter().map(|c| c[0]).fold(0.0, f32::max);
    let lit = |i: usize, j: usize| flat.caustic[j * n + i][0] > 0.5 * peak;
    let (mut green, mut worst) = (Vec::new(), 0.0f32);
    for j in 2..n - 2 {
        for i in 2..n - 2 {
            if !(lit(i, j) && lit(i - 2, j) && lit(i + 2, j) && lit(i, j - 2) && lit(i, j + 2)) {
                continue;
            }
            let (a, b) = (flat.shaded[j * n + i], uniform.shaded[j * n + i]);
            for c in 0..3 {
                worst = worst.max((b[c] / a[c] - 1.0).abs());
            }
            green.push(b[1]);
        }
    }
    let (mean, cv) = common::mean_and_cv(&green);
    let inside = green.len();
    println!(
        "{inside} texels: caustics off within {worst:.1e} of flat water; I_o {mean:.5}, std/mean {cv:.1e}"
    );
    assert!(inside > 40_000, "lit footprint too small: {inside} texels");
    assert!(
        worst < 1e-3,
        "caustics off differs from flat water by {worst}"
    );
    assert!(
        cv < 1e-3,
        "caustics off must light the floor evenly (std/mean {cv})"
    );
}

/// A 1.2 m floor 1 m under 2 m of clear water with `waves`, seen straight down at 25
/// degrees: inside the refracted sun's footprint, and seen only through the water.
fn floor_under_water(waves: &str) -> caustics::scene::Scene {
    common::floor_scene_with(waves, 0.0, 1.2, 25.0)
}

/// The camera pass's caustics-off variant (`water_uniform.frag`) draws the pixels that
/// flat water lights with caustics on, where eq. 4 evaluated per pixel takes `I_c` from
/// the caustic map (within 1% of the analytic irradiance, above): the same flat,
/// non-absorbing water, so that only the light's source differs. Compared where the
/// eye sees the floor through the water (in the frame's middle half, the pixels
/// brighter than the midpoint between the frame's darkest and brightest, with their
/// neighbours two pixels away: the floor but its edges). Bound: 0.5/255
/// on average and 2/255 at any pixel, for the 1% (about 1/255 at this exposure) and the
/// sRGB rounding. Under focusing waves the same pixels must then differ between the
/// two (by more than 8/255 on average; measured 41), so that a frame that ignored the
/// toggle fails.
#[test]
fn caustics_off_draws_the_lit_floor_as_flat_water_does() {
    let ctx = common::context();
    let settings = Settings {
        size: [128, 128],
        ..settings(Method::Planes, 1)
    };
    // A floor smaller than the water and inside the lit footprint: every pixel that
    // sees it sees it through the water.
    let flat = floor_under_water("");
    let on = common::render(&ctx, &flat, settings, 0.0);
    let off = Toggles {
        caustics: false,
        ..Toggles::default()
    };
    let uniform = common::render_with(&ctx, &flat, settings, 0.0, off);
    let (w, h) = on.image.dimensions();
    let green = |x: u32, y: u32| on.image.get_pixel(x, y)[1];
    let (lo, hi) = on
        .image
        .pixels()
        .fold((255, 0), |(lo, hi), p| (p[1].min(lo), p[1].max(hi)));
    let mid = ((lo as u32 + hi as u32) / 2) as u8;
    let lit = |x: u32, y: u32| green(x, y) > mid;
    let (mut sum, mut compared, mut worst) = (0u64, 0u64, 0u8);
    let mut floor_pixels = Vec::new();
    // The middle half of the frame sees the water (the floor spans about its middle
    // 40%); around the water the frame sees the sky.
    for y in h / 4..3 * h / 4 {
        for x in w / 4..3 * w / 4 {
            if !(lit(x, y) && lit(x - 2, y) && lit(x + 2, y) && lit(x, y - 2) && lit(x, y + 2)) {
                continue;
            }
            floor_pixels.push((x, y));
            let (a, b) = (on.image.get_pixel(x, y), uniform.image.get_pixel(x, y));
            for c in 0..3 {
                let d = a[c].abs_diff(b[c]);
                sum += d as u64;
                worst = worst.max(d);
            }
            compared += 1;
        }
    }
    let mean = sum as f64 / (3 * compared.max(1)) as f64;
    println!(
        "{compared} lit pixels: caustics off against on under flat water, mean {mean:.3}/255, worst {worst}/255"
    );
    assert!(compared > 2000, "lit floor too small: {compared} pixels");
    assert!(mean < 0.5, "mean difference {mean}/255");
    assert!(worst <= 2, "a pixel off by {worst}/255");

    // Under focusing waves the toggle must pick the variant: the waves' pattern with
    // caustics on, flat water's even light with caustics off, so the two frames differ
    // over the floor (through the same waves), where under flat water they are equal.
    let waves = floor_under_water(common::FOCUSING_WAVES);
    let patterned = common::render(&ctx, &waves, settings, 0.0);
    let even = common::render_with(&ctx, &waves, settings, 0.0, off);
    let apart = floor_pixels
        .iter()
        .map(|&(x, y)| {
            let (a, b) = (patterned.image.get_pixel(x, y), even.image.get_pixel(x, y));
            (0..3).map(|c| a[c].abs_diff(b[c]) as f64).sum::<f64>() / 3.0
        })
        .sum::<f64>()
        / floor_pixels.len() as f64;
    println!("under waves, caustics on against off over the floor: mean {apart:.1}/255");
    assert!(
        apart > 8.0,
        "caustics on and off draw the floor alike under waves ({apart}/255)"
    );
}
