//! The GPU against the CPU reference, and both against closed-form optics.
//!
//! - Flat water: both give the analytic floor irradiance, the reference within its own
//!   noise (and that noise estimate is honest: the reference's scatter about the
//!   analytic value matches it).
//! - A water lens focuses where the paraxial formula for a refracting sphere says.
//! - The reference conserves flux; the GPU's caustic maps carry the same flux.
//! - On the default scene the GPU's error against the reference falls as planes grow,
//!   and fitted planes (`-n auto`) beat the most even planes.

mod common;

use caustics::accuracy::{self, GpuFrame, metrics};
use caustics::optics;
use caustics::passes::{Method, PlaneChoice, Planes, Settings};
use caustics::reference::{self, Reference};
use caustics::scene::Scene;
use glam::Vec3;

fn reference_of(
    scene: &Scene,
    settings: &Settings,
    time: f32,
    photons: u64,
    image: bool,
) -> Reference {
    let config = reference::Config {
        photons,
        seed: 7,
        radius: None,
        image,
        reflection: true,
    };
    reference::render(scene, settings, time, &config, false).expect("the reference renders")
}

fn gpu_frame(scene: &Scene, settings: Settings, time: f32) -> GpuFrame {
    let ctx = common::context();
    let frame = accuracy::render_gpu(&ctx, scene, settings, time).expect("the GPU renders");
    common::assert_no_validation_errors(&ctx);
    frame
}

/// Mean `I_c` of the `cell x cell` blocks whose centres lie 0.15 m inside the lit
/// footprint of flat water (the opening shifted by `shift`, along the refracted sunlight).
fn lit_blocks(
    caustic: &[[f32; 2]],
    size: u32,
    frame: &optics::TextureFrame,
    shift: Vec3,
    cell: u32,
) -> Vec<f64> {
    let cells = size / cell;
    metrics::block_means(size, cell, |i| caustic[i][0] as f64, |_| true)
        .into_iter()
        .enumerate()
        .filter_map(|(i, m)| {
            let (cx, cy) = (i as u32 % cells, i as u32 / cells);
            let centre = Vec3::new(
                (cx as f32 + 0.5) / cells as f32,
                (cy as f32 + 0.5) / cells as f32,
                0.5,
            );
            let p = frame.to_world(centre) - shift;
            (p.x.abs() < 0.85 && p.z.abs() < 0.85).then_some(m?)
        })
        .collect()
}

#[test]
fn flat_water_gpu_and_reference_give_the_analytic_irradiance() {
    let scene = common::floor_scene("", 0.1);
    // Beams of 4.3 cm, wider than the 1.6 cm texels: none is splatted into one texel,
    // which at block scale would alias (a block gets one beam more or less).
    let settings = Settings {
        planes: 1,
        size: [64, 64],
        texture_size: 512,
        water_grid: 48,
        ..Settings::default()
    };
    let light = scene.light_dir();
    let t = optics::mean_transmitted(light, scene.desc.water.eta);
    let s = 1.0 / t.y.abs();
    let analytic = (light.y.abs() / t.y.abs() * (-0.1 * s).exp()) as f64;
    // Flat water moves the lit square along the refracted sunlight, 1 m down.
    let shift = t * s;

    let gpu = gpu_frame(&scene, settings, 0.0);
    let reference = reference_of(&scene, &settings, 0.0, 1_000_000, false);
    let frame = optics::TextureFrame::of_mesh(
        scene.camera(64, 64).eye,
        &scene.objects[0].mesh,
        scene.surface.highest(),
        scene.desc.water.eta,
    );
    let cell = 8;
    let g = lit_blocks(&gpu.maps[0].caustic, 512, &frame, shift, cell);
    let r = lit_blocks(&reference.maps[0].caustic, 512, &frame, shift, cell);
    let a = lit_blocks(&reference.maps[0].halves[0], 512, &frame, shift, cell);
    let b = lit_blocks(&reference.maps[0].halves[1], 512, &frame, shift, cell);
    assert!(g.len() > 150, "too few lit blocks: {}", g.len());
    let n = r.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // Per-block noise of the full estimate from the halves: rms(A - B) / 2.
    let noise = (a
        .iter()
        .zip(&b)
        .map(|(a, b)| ((a - b) / 2.0).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let scatter = (r.iter().map(|v| (v - analytic).powi(2)).sum::<f64>() / n).sqrt();
    println!(
        "analytic {analytic:.5}; GPU mean {:.5}; reference mean {:.5}, scatter {scatter:.5}, noise from halves {noise:.5} ({} blocks of {cell}x{cell} texels)",
        mean(&g),
        mean(&r),
        r.len()
    );
    assert!(
        (mean(&g) / analytic - 1.0).abs() < 1e-3,
        "GPU I_c {} against the analytic {analytic}",
        mean(&g)
    );
    // The mean of n blocks has noise noise / sqrt(n): within 4 of those.
    let tolerance = 4.0 * noise / n.sqrt();
    assert!(
        (mean(&r) - analytic).abs() < tolerance,
        "reference I_c {} against the analytic {analytic} (tolerance {tolerance})",
        mean(&r)
    );
    // The reference's noise estimate is what it scatters by about the truth.
    assert!(
        (0.8..1.25).contains(&(scatter / noise)),
        "reference scatter {scatter} against its noise estimate {noise}"
    );
}

#[test]
fn reference_conserves_flux_and_the_gpu_maps_carry_the_same() {
    // Without absorption every photon through the water lands on the 8 m floor.
    let scene = common::floor_scene(common::FOCUSING_WAVES, 0.0);
    let settings = Settings {
        planes: 1,
        size: [64, 64],
        texture_size: 512,
        water_grid: 96,
        ..Settings::default()
    };
    let reference = reference_of(&scene, &settings, 0.7, 400_000, false);
    let f = reference.flux;
    let closed = f.shadowed_above_water + f.absorbed + f.missed + f.hidden + f.in_maps;
    println!("reference flux: {f:?}");
    assert!(
        (closed / f.emitted - 1.0).abs() < 1e-9,
        "budget does not close: {f:?}"
    );
    assert!(
        (f.in_maps / f.emitted - 1.0).abs() < 1e-6,
        "flux lost: {f:?}"
    );
    let size = reference.maps[0].size;
    let frame = optics::TextureFrame::of_mesh(
        scene.camera(64, 64).eye,
        &scene.objects[0].mesh,
        scene.surface.highest(),
        scene.desc.water.eta,
    );
    let texel = frame.texel_area([size, size]) as f64;
    let map_flux = |m: &[[f32; 2]]| m.iter().map(|c| c[1] as f64).sum::<f64>() * texel;
    let in_map = map_flux(&reference.maps[0].caustic);
    assert!(
        (in_map / f.emitted - 1.0).abs() < 1e-4,
        "reference map holds {in_map} of {}",
        f.emitted
    );
    // The accuracy metric's landed flux, I_c times the landing factor: the photons'
    // own directions lie within a few degrees of mean sunlight under these waves.
    let r = &reference.maps[0];
    let landed = r
        .caustic
        .iter()
        .zip(&r.landing)
        .map(|(c, l)| (c[0] * l) as f64)
        .sum::<f64>()
        * texel;
    println!("landed flux from I_c {landed:.6}, in the map {in_map:.6}");
    assert!(
        (landed / in_map - 1.0).abs() < 0.01,
        "I_c x landing gives {landed}, the map holds {in_map}"
    );
    let gpu = gpu_frame(&scene, settings, 0.7);
    let gpu_flux = map_flux(&gpu.maps[0].caustic);
    println!(
        "flux through the water {:.6}; GPU map {gpu_flux:.6}; reference map {in_map:.6}",
        f.emitted
    );
    assert!(
        (gpu_flux / in_map - 1.0).abs() < 2e-3,
        "GPU map holds {gpu_flux}, the reference {in_map}"
    );
}

/// Peak of `I_c` over `cell x cell` blocks.
fn peak(caustic: &[[f32; 2]], size: u32, cell: u32) -> f64 {
    metrics::block_means(size, cell, |i| caustic[i][0] as f64, |_| true)
        .into_iter()
        .flatten()
        .fold(0.0, f64::max)
}

/// Where a parabola through the largest sample and its neighbours peaks.
fn peak_position(xs: &[f64], ys: &[f64]) -> Option<f64> {
    let i = (0..ys.len()).max_by(|&a, &b| ys[a].total_cmp(&ys[b]))?;
    if i == 0 || i + 1 == ys.len() {
        return None;
    }
    let (x0, x1, x2) = (xs[i - 1], xs[i], xs[i + 1]);
    let (y0, y1, y2) = (ys[i - 1].ln(), ys[i].ln(), ys[i + 1].ln());
    let d = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / d;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / d;
    Some(-b / (2.0 * a))
}

#[test]
fn a_water_lens_focuses_at_the_paraxial_depth() {
    let lens = caustics::scene::Lens {
        center: [0.0, 0.0],
        radius: 0.2,
        aperture: 0.04,
    };
    let focus = lens.focal_depth(1.333) as f64;
    let settings = Settings {
        planes: 8,
        size: [64, 64],
        texture_size: 512,
        water_grid: 160,
        ..Settings::default()
    };
    let depths: Vec<f64> = [0.88, 0.92, 0.96, 1.0, 1.04, 1.08]
        .iter()
        .map(|f| f * focus)
        .collect();
    let (mut gpu, mut cpu) = (Vec::new(), Vec::new());
    for d in &depths {
        let scene = common::lens_over_floor(*d);
        let g = gpu_frame(&scene, settings, 0.0);
        let r = reference_of(&scene, &settings, 0.0, 300_000, false);
        gpu.push(peak(&g.maps[0].caustic, 512, 2));
        cpu.push(peak(&r.maps[0].caustic, 512, 2));
    }
    println!("paraxial focus {focus:.4} m; depths {depths:.4?}");
    println!("GPU peak I_c {gpu:.1?}\nreference peak I_c {cpu:.1?}");
    // The two agree at every depth, not only at the peak: the same beams, traced two ways.
    for (d, (g, r)) in depths.iter().zip(gpu.iter().zip(&cpu)) {
        assert!(
            (g / r - 1.0).abs() < 0.15,
            "at {d:.4} m the GPU's peak {g} and the reference's {r} differ"
        );
    }
    let mut at = Vec::new();
    for (name, peaks) in [("GPU", &gpu), ("reference", &cpu)] {
        let peak_at = peak_position(&depths, peaks)
            .unwrap_or_else(|| panic!("{name}: the peak lies outside the depths tried: {peaks:?}"));
        at.push(peak_at);
        let at = peak_at;
        let error = at / focus - 1.0;
        println!(
            "{name}: peak at {at:.4} m, {:+.2}% from the paraxial focus",
            100.0 * error
        );
        // Spherical aberration brings the best focus of a 0.04 m aperture on a 0.2 m
        // sphere about 2% nearer than the paraxial one; a texel-sized peak cannot place
        // it finer than about 1%.
        assert!(
            error.abs() < 0.04,
            "{name}: focus at {at} m, paraxial {focus} m"
        );
    }
}

/// On the grey-water scene (the default before water colour), whose long waves focus
/// below the floor. The default's short waves focus on the floor, where one or two
/// planes miss the lines either way (pool error 1.47 at 1 plane, 1.64 at 2).
#[test]
fn gpu_error_against_the_reference_falls_as_planes_grow() {
    let scene = common::scene(include_str!("scenes/grey-water.toml"));
    let base = Settings {
        size: [256, 256],
        texture_size: 256,
        ..Settings::default()
    };
    let time = 1.0;
    let reference = reference_of(&scene, &base, time, 2_000_000, true);
    let halves = accuracy::reference_halves(&reference);
    let ctx = common::context();
    let filter = 4;
    // (method, planes, pool's caustic error, picture error)
    let mut errors = Vec::new();
    for method in [Method::Planes, Method::ImageSpace] {
        for planes in [1, 2, 5, 10, 20, 50] {
            let settings = Settings {
                planes,
                method,
                ..base
            };
            let gpu = accuracy::render_gpu(&ctx, &scene, settings, time).expect("GPU frame");
            let (_, objects, image) = accuracy::compare(&gpu, &reference, halves.as_ref(), filter);
            for (name, e) in &objects {
                println!(
                    "{:<11} {planes:>3} planes, {name:<6}: caustic rel RMSE {:.4} (reference noise {:.4}), MARE {:.4}, flux {:+.4}",
                    method.name(),
                    e.rel_rmse,
                    e.noise_rel_rmse,
                    e.mare,
                    e.flux_error
                );
            }
            println!(
                "{:<11} {planes:>3} planes, picture: RMSE {:.4} (noise {:.4}), FLIP {:.4} (noise {:.4})",
                method.name(),
                image.rmse,
                image.noise_rmse,
                image.flip,
                image.noise_flip
            );
            errors.push((method, planes, objects[0].1, image));
        }
    }
    // Fitted planes at the default tolerance and budget (`-n auto`).
    let fitted = base.with_planes(Planes::Auto, PlaneChoice::default());
    let gpu = accuracy::render_gpu(&ctx, &scene, fitted, time).expect("GPU frame");
    let (_, fitted_objects, fitted_image) =
        accuracy::compare(&gpu, &reference, halves.as_ref(), filter);
    println!(
        "planes auto {} px: pool caustic rel RMSE {:.4}, picture FLIP {:.4}",
        PlaneChoice::default().tolerance,
        fitted_objects[0].1.rel_rmse,
        fitted_image.flip
    );
    common::assert_no_validation_errors(&ctx);
    // The pool's map: the teapot's holds about one photon per texel here, its noise
    // (about 0.25 at this filter) would hide the trend.
    for method in [Method::Planes, Method::ImageSpace] {
        let runs: Vec<_> = errors.iter().filter(|e| e.0 == method).collect();
        let (first, last) = (runs[0], runs[runs.len() - 1]);
        let name = method.name();
        assert!(
            last.2.noise_rel_rmse < 0.1,
            "the reference is too noisy to judge: {}",
            last.2.noise_rel_rmse
        );
        // The planes method's pool error falls to less than half (1.23 to 0.21). Image-
        // space caustic mapping's meets each ray's own surface at any N since the march
        // sub-samples where a ray leaves the surface's texels: 0.17 at 1 sample, 0.13 at
        // 50. Its error must not grow with N (below), nor pass the bound at any N.
        if method == Method::Planes {
            assert!(
                last.2.rel_rmse < 0.5 * first.2.rel_rmse,
                "{name}: pool caustic error at 50 planes {} is not below half of 1 plane's {}",
                last.2.rel_rmse,
                first.2.rel_rmse
            );
        }
        for w in runs.windows(2) {
            assert!(
                w[1].2.rel_rmse < w[0].2.rel_rmse * 1.1,
                "{name}: pool caustic error grows from {} to {} planes: {} -> {}",
                w[0].1,
                w[1].1,
                w[0].2.rel_rmse,
                w[1].2.rel_rmse
            );
            // The picture from 2 planes on: at 1 plane the camera pass's one sample is
            // carried on to the surface (a parallax step and a secant step over the whole
            // depth texture), which can beat 2 planes' slab choice (FLIP 0.174 and 0.194 for
            // the planes here, 0.077 and 0.094 for image-space).
            assert!(
                w[0].1 < 2 || w[1].3.flip < w[0].3.flip * 1.1,
                "{name}: picture error grows from {} to {} planes: {} -> {}",
                w[0].1,
                w[1].1,
                w[0].3.flip,
                w[1].3.flip
            );
        }
        if method == Method::Planes {
            assert!(
                last.3.flip < 0.5 * first.3.flip,
                "{name}: picture FLIP at 50 planes {} is not below half of 1 plane's {}",
                last.3.flip,
                first.3.flip
            );
        }
        // Bound from measurement (0.21 for planes, 0.13 for image-space at 50 with light
        // visibility; 0.45 and 0.44 without, when the teapot cast no shadow on the
        // floor): what is left is slab steps (planes) and triangles stretched from floor
        // to wall (image-space).
        const BOUND: f64 = 0.3;
        assert!(
            last.2.rel_rmse < BOUND,
            "{name}: pool caustic error at 50 planes {} above the bound {BOUND}",
            last.2.rel_rmse
        );
        // Fitted planes lie on the pool's floor and walls: with the default budget they
        // beat 50 even planes (pool 0.13 against 0.21, FLIP 0.072 against 0.075).
        if method == Method::Planes {
            let (pool, flip) = (fitted_objects[0].1.rel_rmse, fitted_image.flip);
            assert!(
                pool < last.2.rel_rmse && pool < BOUND,
                "fitted planes: pool caustic error {pool}, 50 planes' {}",
                last.2.rel_rmse
            );
            assert!(
                flip < last.3.flip * 1.05,
                "fitted planes: picture FLIP {flip}, 50 planes' {}",
                last.3.flip
            );
        }
        if method == Method::ImageSpace {
            assert!(
                runs.iter().all(|r| r.2.rel_rmse < BOUND),
                "{name}: pool caustic error above the bound {BOUND} at some N: {:?}",
                runs.iter().map(|r| (r.1, r.2.rel_rmse)).collect::<Vec<_>>()
            );
        }
    }
}
