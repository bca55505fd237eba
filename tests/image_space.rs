//! Image-space caustic mapping (`--method image-space`) where such methods fail: one
//! sample or 256, waves that focus, with the validation layers on; its command line; and
//! what it allocates in place of the planes method's beam lists. Its physics (flat-water
//! irradiance, flux) is checked beside the planes method's in `tests/energy.rs`.

mod common;

use std::path::Path;
use std::process::Command;

use caustics::passes::caustic_map::plan_buffers;
use caustics::passes::{Method, PlaneChoice, Planes, Renderer, Settings};
use caustics::vk::Limits;

#[test]
fn every_target_stays_finite_for_any_sample_count() {
    let ctx = common::context();
    for (water, waves) in [("wavy", common::WAVY), ("steep", common::STEEP_WAVE)] {
        let scene = common::default_with_waves(waves);
        let even = [1, 2, 16, 256].map(Planes::Even);
        for planes in even.into_iter().chain([Planes::Auto]) {
            let settings = Settings {
                method: Method::ImageSpace,
                size: [64, 64],
                texture_size: 96,
                water_grid: 24,
                ..Settings::default()
            }
            .with_planes(planes, PlaneChoice::default());
            let planes = format!("{planes:?}");
            // Validated: common::render fails on any validation error.
            let frame = common::render(&ctx, &scene, settings, 1.3);
            for m in &frame.maps {
                let what = format!("{water} water, {planes} samples, {}", m.name);
                for (name, finite) in [
                    (
                        "caustic map",
                        m.caustic.iter().flatten().all(|v| v.is_finite()),
                    ),
                    (
                        "shaded map",
                        m.shaded.iter().flatten().all(|v| v.is_finite()),
                    ),
                ] {
                    assert!(finite, "{name}: {what}");
                }
                // A part seen only from behind (a pool's near wall) holds no surface,
                // and a wall facing away from the sun has none it could light.
                let faces_the_sun = m.diffuse.iter().any(|d| d[3] > 0.05);
                let flux: f64 = m.caustic.iter().map(|c| c[1] as f64).sum();
                assert!(
                    flux > 0.0 || !faces_the_sun,
                    "no light reached the {}: {what}",
                    m.name
                );
            }
            assert!(
                frame.image.pixels().any(|p| p[0] > 0),
                "black frame: {water} water, {planes} samples"
            );
        }
    }
}

/// Two frames in a row (the second starts from what the first left behind), every
/// object texture read back, no validation error.
#[test]
fn two_frames_have_no_validation_errors() {
    let ctx = common::context();
    let scene = caustics::scene::Scene::default_scene().unwrap();
    let settings = Settings {
        method: Method::ImageSpace,
        size: [128, 128],
        ..Default::default()
    };
    let mut renderer = caustics::passes::Renderer::new(&ctx, &scene, settings).unwrap();
    for t in [0.0, 0.5] {
        let timings = renderer.render(&ctx, &scene, t).unwrap();
        assert!(
            timings.get("caustic map").is_some(),
            "the pass is timed as the caustic map"
        );
    }
    caustics::output::read_object_maps(&ctx, &mut renderer).unwrap();
    renderer.destroy(&ctx);
    common::assert_no_validation_errors(&ctx);
}

fn render(dir: &Path, method: &str) -> image::RgbaImage {
    let png = dir.join(format!("{method}.png"));
    let out = Command::new(env!("CARGO_BIN_EXE_caustics"))
        .args([
            "render",
            "--validate",
            "--size",
            "128x128",
            "--method",
            method,
        ])
        .arg("-o")
        .arg(&png)
        .output()
        .expect("the binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "render --method {method}:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains(&format!("{method} caustics")),
        "the summary names the method:\n{stdout}"
    );
    image::open(&png).unwrap().to_rgba8()
}

#[test]
fn render_with_image_space_passes_validation_and_differs_from_planes() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("image-space-render");
    std::fs::create_dir_all(&dir).unwrap();
    let planes = render(&dir, "planes");
    let image_space = render(&dir, "image-space");
    assert_eq!(planes.dimensions(), image_space.dimensions());
    let differing = planes
        .pixels()
        .zip(image_space.pixels())
        .filter(|(a, b)| a != b)
        .count();
    println!("{differing} of {} pixels differ", 128 * 128);
    assert!(
        differing > 100,
        "the two methods drew the same picture ({differing} pixels differ)"
    );
}

#[test]
fn an_unknown_method_is_one_clear_line() {
    let out = Command::new(env!("CARGO_BIN_EXE_caustics"))
        .args(["render", "--method", "photons"])
        .output()
        .expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("error:") && stderr.contains("planes or image-space"),
        "{stderr}"
    );
}

/// A device whose storage buffers hold 128 MiB (lavapipe's `maxStorageBufferRange`).
fn limits_128_mib() -> Limits {
    Limits {
        max_storage_buffer_range: 128 << 20,
        max_memory_allocation_size: u64::MAX,
        max_image_dimension_2d: 16384,
        max_compute_work_groups: [65535; 2],
        max_push_constants_size: 128,
    }
}

/// The beam lists grow with planes x water triangles and belong to the planes method
/// only; image-space caustic mapping holds one hit per water vertex instead. Where the
/// buffer would exceed the device's limit the work is split into batches (planes, or
/// objects), and only a single plane or object too large for it is refused.
#[test]
fn method_buffers_are_split_to_fit_the_device() {
    let limits = limits_128_mib();
    let planes = Settings {
        planes: 256,
        water_grid: 1024,
        ..Default::default()
    };
    // 2 x 1023^2 triangles x 4 bytes x 2 objects = 16 MiB a plane: 8 planes a batch.
    // 2 x 1023^2 triangles x 2 entries x 4 bytes x 2 objects = 32 MiB a plane: 4 a batch.
    let plan = plan_buffers(&limits, 2, &planes).unwrap();
    assert_eq!(plan.planes_per_batch, 4, "{plan:?}");
    assert!(plan.bytes <= 128 << 20);
    let few = Settings {
        planes: 16,
        water_grid: 128,
        ..planes
    };
    // The default settings fit in one batch: the frame is drawn as before.
    assert_eq!(plan_buffers(&limits, 2, &few).unwrap().planes_per_batch, 16);
    let too_large = Settings {
        water_grid: 2048,
        ..planes
    };
    // 2 x 2047^2 x 8 x 8 objects = 512 MiB for one plane: refused, naming the flag.
    let err = plan_buffers(&limits, 8, &too_large)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("maxStorageBufferRange") && err.contains("--water-grid"),
        "{err}"
    );
    let image_space = Settings {
        method: Method::ImageSpace,
        water_grid: 1024,
        ..planes
    };
    // 1024^2 vertices x 32 bytes = 32 MiB an object: four objects a batch.
    let plan = plan_buffers(&limits, 8, &image_space).unwrap();
    assert_eq!((plan.objects_per_batch, plan.bytes), (4, 128 << 20));
    let too_many_vertices = Settings {
        water_grid: 2048,
        ..image_space
    };
    // 2048^2 vertices hold 128 MiB of hits and normals per object: one at a time.
    let plan = plan_buffers(&limits, 2, &too_many_vertices).unwrap();
    assert_eq!((plan.objects_per_batch, plan.bytes), (1, 128 << 20));
    let smaller = Limits {
        max_storage_buffer_range: 64 << 20,
        ..limits
    };
    let err = plan_buffers(&smaller, 1, &too_many_vertices)
        .unwrap_err()
        .to_string();
    assert!(err.contains("--water-grid"), "{err}");
}

/// How the shared knob `N` moves each method's caustic map: the relative L1 difference
/// of the floor's flux per texel (channel g) against image-space caustic mapping at 256
/// samples. The image-space map converges as the march's samples get finer; the planes
/// method's stays apart by its slab shifts and by lighting surfaces a ray would not
/// reach first.
#[test]
fn caustic_maps_against_the_finest_image_space_map() {
    let ctx = common::context();
    let scene = common::default_with_waves(common::WAVY);
    let map = |method: Method, planes: u32| {
        let settings = Settings {
            method,
            planes,
            fitted: None,
            size: [32, 32],
            texture_size: 256,
            water_grid: 64,
        };
        let frame = common::render(&ctx, &scene, settings, 1.0);
        common::map(&frame, "pool")
            .caustic
            .iter()
            .map(|c| c[1] as f64)
            .collect::<Vec<_>>()
    };
    let finest = map(Method::ImageSpace, 256);
    let total: f64 = finest.iter().sum();
    let error = |m: &[f64]| {
        m.iter()
            .zip(&finest)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>()
            / total
    };
    let (mut image_space, mut planes_method) = (Vec::new(), Vec::new());
    for planes in [1, 4, 16, 64] {
        let e = error(&map(Method::ImageSpace, planes));
        let p = error(&map(Method::Planes, planes));
        println!(
            "N = {planes:>3}: image-space {:.2}%, planes {:.2}%",
            100.0 * e,
            100.0 * p
        );
        image_space.push(e);
        planes_method.push(p);
    }
    assert!(
        image_space[3] < image_space[0],
        "image-space caustic mapping must converge with N: {image_space:?}"
    );
    // Measured on lavapipe: planes 81% at N = 1 down to 43% at 64, image-space 12% to
    // 4%. The planes method's slab shifts shrink with N, but its model (a beam lights
    // every surface in a lit slab) keeps it farther from the first-hit map than
    // image-space caustic mapping at every N.
    assert!(
        planes_method[3] < planes_method[0],
        "the planes method must come closer with N: {planes_method:?}"
    );
    for (n, (p, e)) in planes_method.iter().zip(&image_space).enumerate() {
        assert!(
            p > e,
            "case {n}: the planes method ({p}) should differ more than image-space ({e})"
        );
    }
}

/// With fitted planes (`--planes auto`) a flat object's light rays meet its plane,
/// which is its one fitted plane, instead of being marched: each water triangle is then
/// drawn where its beam meets the floor, as the planes method draws it on the floor's
/// fitted plane. Two methods that share nothing past the beams give the oblique floor
/// the same caustic map (8x8-texel blocks within 1e-3 of its mean; measured 9e-7, the
/// order of the additions), where the march's 50 samples stay 22% off (the depth
/// texture's texel steps, its clamped edges).
#[test]
fn fitted_planes_light_a_flat_floor_alike_in_both_methods() {
    let ctx = common::context();
    let scene = caustics::scene::Scene::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/oblique-floor.toml"),
    )
    .unwrap();
    let map = |method: Method, planes: Planes| {
        let settings = Settings {
            method,
            size: [64, 64],
            texture_size: 256,
            water_grid: 64,
            ..Settings::default()
        }
        .with_planes(planes, PlaneChoice::default());
        let frame = common::render(&ctx, &scene, settings, 1.0);
        let size = 256 / 8;
        let mut blocks = vec![0.0f64; size * size];
        for (i, c) in common::map(&frame, "floor").caustic.iter().enumerate() {
            let (x, y) = (i % 256, i / 256);
            blocks[(y / 8) * size + x / 8] += c[1] as f64 / 64.0;
        }
        blocks
    };
    let planes = map(Method::Planes, Planes::Auto);
    let mean = planes.iter().sum::<f64>() / planes.len() as f64;
    assert!(mean > 0.0, "the floor is dark");
    let off = |m: &[f64]| {
        (m.iter()
            .zip(&planes)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / m.len() as f64)
            .sqrt()
            / mean
    };
    let at_plane = off(&map(Method::ImageSpace, Planes::Auto));
    let marched = off(&map(Method::ImageSpace, Planes::Even(50)));
    println!(
        "against the planes method's fitted plane: at the plane {at_plane:.2e}, marched (50) {marched:.3}"
    );
    assert!(
        at_plane < 1e-3,
        "image-space at the floor's plane is {at_plane} off"
    );
    assert!(
        marched > 10.0 * at_plane,
        "the march ({marched}) is as close"
    );
}

/// Renders `scene` once with image-space caustic mapping at fitted planes; what each
/// object's planes were, and whether it lies in one plane.
fn marched_planes(
    ctx: &caustics::vk::Context,
    scene: &caustics::scene::Scene,
    base: Settings,
    tolerance: f32,
) -> Vec<(caustics::passes::caustic_map::ObjectPlanes, bool)> {
    let choice = PlaneChoice {
        tolerance,
        ..PlaneChoice::default()
    };
    let settings = base.with_planes(Planes::Auto, choice);
    let mut renderer = Renderer::new(ctx, scene, settings).expect("renderer");
    renderer.render(ctx, scene, 1.0).expect("frame");
    let planes = renderer
        .fitted_planes(ctx)
        .expect("image-space marches at fitted planes")
        .expect("read back");
    renderer.destroy(ctx);
    common::assert_no_validation_errors(ctx);
    let flat = scene.objects.iter().map(|o| o.plane.is_some());
    planes.into_iter().zip(flat).collect()
}

/// The march depths the module docs of `glsl/fit_planes.comp` (`put_march_depths`)
/// give an object: its leaves' planes across `v_r` and their far ends, at least 8 over
/// its surface unless it lies in one plane, and past 32 of them, 32 evenly to its far
/// end. Depths within 1e-4 are one; which one stays depends on the order the leaves
/// are visited in, so the comparison below allows twice that.
fn expected_march_depths(p: &caustics::passes::caustic_map::ObjectPlanes, flat: bool) -> Vec<f32> {
    const MERGE: f32 = 1e-4;
    let put = |depths: &mut Vec<f32>, z: f32| {
        if depths.iter().all(|d| (d - z).abs() >= MERGE) {
            depths.push(z);
        }
    };
    let mut depths = Vec::new();
    for leaf in &p.leaves {
        let [lo, hi] = leaf.depth_range;
        let step = (hi - lo) / leaf.layers.max(1) as f32;
        for z in (0..leaf.layers)
            .map(|k| lo + (k as f32 + 0.5) * step)
            .chain([hi])
        {
            put(&mut depths, z);
        }
    }
    let near = p
        .leaves
        .iter()
        .map(|l| l.depth_range[0])
        .fold(f32::MAX, f32::min);
    let far = p
        .leaves
        .iter()
        .map(|l| l.depth_range[1])
        .fold(f32::MIN, f32::max);
    let evenly = |n: u32, k: u32| near + (far - near) * k as f32 / n as f32;
    if depths.len() > 32 {
        return (1..=32).map(|k| evenly(32, k)).collect();
    }
    if !depths.is_empty() && depths.len() < 8 && !flat {
        for k in 1..=8 {
            put(&mut depths, evenly(8, k));
        }
    }
    depths.sort_by(f32::total_cmp);
    depths
}

/// The default scene's water, sun and camera over one object, `name`, from OBJ text.
fn scene_with_obj(name: &str, obj: &str) -> caustics::scene::Scene {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("object.obj"), obj).unwrap();
    let text = caustics::scene::DEFAULT_SCENE;
    let scene = format!(
        "{}[[objects]]\nname = \"{name}\"\nshape = {{ kind = \"obj\", path = \"object.obj\" }}\nalbedo = [0.6, 0.6, 0.6]\n",
        &text[..text.find("[[objects]]").unwrap()]
    );
    let path = dir.path().join("scene.toml");
    std::fs::write(&path, scene).unwrap();
    caustics::scene::Scene::load(&path).unwrap()
}

/// `n x n` small quads scattered over the pool's floor at different heights and tilts:
/// each lies in a plane of its own, and together in none.
fn scattered_quads(n: u32) -> caustics::scene::Scene {
    let mut obj = String::new();
    let mut faces = String::new();
    for i in 0..n * n {
        let (x, z) = ((i % n) as f32, (i / n) as f32);
        let centre = [
            -1.2 + 2.4 * (x + 0.5) / n as f32,
            -1.2 + 2.4 * (z + 0.5) / n as f32,
        ];
        let height = -1.45 + 0.9 * ((i * 7919) % 97) as f32 / 97.0;
        let tilt = 0.6 * (((i * 104_729) % 89) as f32 / 89.0 - 0.5);
        let half = 0.9 / n as f32;
        for (dx, dz) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let y = height + tilt * dx * half;
            obj += &format!(
                "v {} {y} {}\n",
                centre[0] + dx * half,
                centre[1] + dz * half
            );
        }
        let v = 4 * i + 1;
        faces += &format!("f {} {} {} {}\n", v, v + 3, v + 2, v + 1);
    }
    scene_with_obj("quads", &(obj + &faces))
}

/// A low ridge across the floor: two planes meeting, in no one plane together.
fn ridge() -> caustics::scene::Scene {
    let obj = "v -1.2 -1.45 -1.2\nv 0 -1.2 -1.2\nv 1.2 -1.45 -1.2\n\
               v -1.2 -1.45 1.2\nv 0 -1.2 1.2\nv 1.2 -1.45 1.2\n\
               f 1 4 5 2\nf 2 5 6 3\n";
    scene_with_obj("ridge", obj)
}

/// With fitted planes the march samples each object's rays at the depths its planes lie
/// at: a sliced leaf's planes and the far end of every leaf's depth range, nearest first,
/// none before its surface or past it; at least 8 for an object not in one plane (a
/// ridge whose planes give fewer), and 32 evenly where its planes give more (quads
/// scattered at many depths). On the default scene the teapot's body
/// is sliced into 16 planes over its depth range, so its rays are sampled 17 times there
/// where 8 even samples spread over its whole box; against the finest march (256 even
/// samples) its caustic map comes closer than at 8 and no farther than at 16 (measured
/// on lavapipe: 8 samples 31%, 16 samples 14%, fitted 11%; the flat objects meet their
/// plane and are not compared).
#[test]
fn the_march_samples_the_fitted_planes_depths() {
    let ctx = common::context();
    let scene = common::default_with_waves(common::WAVY);
    let base = Settings {
        method: Method::ImageSpace,
        size: [32, 32],
        texture_size: 256,
        water_grid: 64,
        ..Settings::default()
    };
    let mut counts = Vec::new();
    // The ridge at a tolerance its two planes meet in one leaf or two.
    for (what, scene, tolerance) in [
        ("default", common::default_with_waves(common::WAVY), 0.5),
        ("ridge", ridge(), 64.0),
        ("quads", scattered_quads(6), 0.5),
    ] {
        for (p, flat) in marched_planes(&ctx, &scene, base, tolerance) {
            let depths = &p.march_depths;
            let what = format!("{what}, {}: {depths:?}", p.object);
            assert!(
                depths.windows(2).all(|w| w[0] < w[1]),
                "not nearest first: {what}"
            );
            let expected = expected_march_depths(&p, flat);
            assert_eq!(
                depths.len(),
                expected.len(),
                "{what}, expected {expected:?}"
            );
            for (d, e) in depths.iter().zip(&expected) {
                assert!((d - e).abs() < 2e-4, "{what}, expected {expected:?}");
            }
            let sliced = p.leaves.iter().filter(|l| l.layers > 0).count();
            println!(
                "{what}: {} leaves ({sliced} sliced), {} depths",
                p.leaves.len(),
                depths.len()
            );
            counts.push((what, depths.len()));
        }
    }
    // Both rules are reached: the ridge's planes give fewer than 8 depths, the quads'
    // more than 32.
    let count = |name: &str| counts.iter().find(|(w, _)| w.starts_with(name)).unwrap().1;
    assert!((8..=12).contains(&count("ridge")), "{counts:?}");
    assert_eq!(count("quads"), 32, "{counts:?}");

    let planes = marched_planes(&ctx, &scene, base, 0.5);
    let teapot = &planes.iter().find(|(p, _)| p.object == "teapot").unwrap().0;
    assert!(
        teapot.planes() >= 16,
        "the teapot's planes: {}",
        teapot.planes()
    );

    let map = |planes: Planes| {
        let frame = common::render(
            &ctx,
            &scene,
            base.with_planes(planes, PlaneChoice::default()),
            1.0,
        );
        common::map(&frame, "teapot")
            .caustic
            .iter()
            .map(|c| c[1] as f64)
            .collect::<Vec<_>>()
    };
    let finest = map(Planes::Even(256));
    let total: f64 = finest.iter().sum();
    let error = |planes: Planes| {
        let m = map(planes);
        m.iter()
            .zip(&finest)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>()
            / total
    };
    let (fitted, eight, sixteen) = (
        error(Planes::Auto),
        error(Planes::Even(8)),
        error(Planes::Even(16)),
    );
    println!(
        "the teapot against 256 samples: fitted {:.1}%, 8 samples {:.1}%, 16 samples {:.1}%",
        100.0 * fitted,
        100.0 * eight,
        100.0 * sixteen
    );
    assert!(fitted < eight, "fitted {fitted} against 8 samples' {eight}");
    assert!(
        fitted <= 1.1 * sixteen,
        "fitted {fitted} against 16 samples' {sixteen}"
    );
}

/// Under flat water every floor texel the sun reaches is lit. The march samples each
/// light ray at the planes' depths; a ray heading for a wall the texture does not hold
/// (a near wall, turned away from the eye) meets the floor just before the floor's edge
/// in the texture, and at few samples the next sample lay past that edge, over no
/// surface: its vertex met nothing, its triangles were dropped, and wedges of floor
/// along the near walls stayed dark (of the texels counted below: 43% at 1 sample, 18%
/// at 4, 1.5% at 16). The interval in which a ray leaves the surface's texels is now
/// sub-sampled (none dark at any of them). Against the reference (2 million
/// photons, 128^2 texels: about 100 photons a lit texel), at most 1% of the texels the
/// reference lights more than two texels inside the floor's edge are dark in the GPU's
/// map, at 1, 4 and 16 samples.
#[test]
fn flat_water_lights_the_floor_up_to_the_near_walls() {
    let ctx = common::context();
    let scene = common::default_with_waves("");
    let settings = Settings {
        method: Method::ImageSpace,
        planes: 16,
        fitted: None,
        size: [64, 64],
        texture_size: 128,
        water_grid: 96,
    };
    let config = caustics::reference::Config {
        photons: 2_000_000,
        seed: 7,
        radius: None,
        image: false,
        reflection: true,
    };
    let reference = caustics::reference::render(&scene, &settings, 0.0, &config, false).unwrap();
    let truth = &reference.maps[0];
    let mut lit: Vec<f32> = truth
        .caustic
        .iter()
        .map(|c| c[0])
        .filter(|c| *c > 0.0)
        .collect();
    lit.sort_by(f32::total_cmp);
    let median = lit[lit.len() / 2];
    // Within two texels of the floor's edge in the texture (where the reference sees no
    // surface): a water triangle there straddles the floor and the wall the texture does
    // not hold, and a vertex whose ray meets that wall meets nothing in the texture.
    let size = truth.size as i64;
    let near_edge = |i: usize| {
        let (x, y) = (i as i64 % size, i as i64 / size);
        (-2..=2).any(|dy| {
            (-2..=2).any(|dx| {
                let (u, v) = (x + dx, y + dy);
                !(0..size).contains(&u)
                    || !(0..size).contains(&v)
                    || truth.depth[(v * size + u) as usize] >= 1.0
            })
        })
    };
    let mut shares = Vec::new();
    for planes in [1, 4, 16] {
        let frame = common::render(&ctx, &scene, Settings { planes, ..settings }, 0.0);
        let gpu = common::map(&frame, "pool");
        let (mut reached, mut dark) = (0, 0);
        for (i, (r, g)) in truth.caustic.iter().zip(&gpu.caustic).enumerate() {
            if r[0] > 0.5 * median && !near_edge(i) {
                reached += 1;
                dark += usize::from(g[0] <= 0.0);
            }
        }
        let share = dark as f64 / reached as f64;
        println!(
            "{planes} samples: {dark} of {reached} lit floor texels dark ({:.2}%)",
            100.0 * share
        );
        shares.push((planes, share));
    }
    for (planes, share) in shares {
        assert!(
            share < 0.01,
            "{planes} samples: {:.2}% of the lit floor dark",
            100.0 * share
        );
    }
}
