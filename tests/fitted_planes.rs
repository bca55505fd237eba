//! Fitted planes (`--planes auto`): planes chosen per object from its own surfaces.
//!
//! - An oblique floor under focusing waves: the fitted planes' floor caustic matches the
//!   CPU reference at least as well as 50 even planes, with one plane and each beam drawn
//!   once.
//! - A water lens focusing on an oblique floor: peak and centroid as the reference's.
//! - The leaves tile every texel with surface exactly once, within the budget.
//! - The choice holds still while the water moves: the caustic maps change from frame to
//!   frame no more than even planes' do.

mod common;

use caustics::accuracy;
use caustics::gpu_shared::FIT_MAX_LAYERS;
use caustics::passes::{PlaneChoice, Planes, Renderer, Settings};
use caustics::reference;
use caustics::scene::Scene;

/// The default scene's camera over a flat floor 1.5 m down (the pool's depth), waves
/// focusing about 1.1 m down: the floor spans every even slab.
fn oblique_floor() -> Scene {
    Scene::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/oblique-floor.toml"
    )))
    .expect("assets/oblique-floor.toml loads")
}

fn auto(tolerance: f32) -> Settings {
    Settings::default().with_planes(
        Planes::Auto,
        PlaneChoice {
            tolerance,
            ..PlaneChoice::default()
        },
    )
}

#[test]
fn an_oblique_floor_needs_one_fitted_plane_for_the_error_of_fifty_even_ones() {
    let scene = oblique_floor();
    let base = Settings::default();
    let config = reference::Config {
        photons: 4_000_000,
        seed: 11,
        radius: None,
        image: false,
        reflection: true,
    };
    let reference = reference::render(&scene, &base, 0.0, &config, false).expect("reference");
    let halves = accuracy::reference_halves(&reference);
    let ctx = common::context();
    let filter = 8;
    let mut rows = Vec::new();
    for settings in [
        base.with_planes(Planes::Even(8), PlaneChoice::default()),
        base.with_planes(Planes::Even(16), PlaneChoice::default()),
        base.with_planes(Planes::Even(50), PlaneChoice::default()),
        auto(0.25),
        auto(0.5),
        auto(2.0),
    ] {
        let gpu = accuracy::render_gpu(&ctx, &scene, settings, 0.0).expect("GPU frame");
        let (_, objects, _) = accuracy::compare(&gpu, &reference, halves.as_ref(), filter);
        let e = objects[0].1;
        println!(
            "{:>12}: floor caustic rel RMSE {:.4} (reference noise {:.4}), flux {:+.4}",
            settings.planes_label(),
            e.rel_rmse,
            e.noise_rel_rmse,
            e.flux_error
        );
        rows.push((settings, e));
    }
    common::assert_no_validation_errors(&ctx);
    let even_50 = rows[2].1;
    for (settings, e) in &rows[3..] {
        // The reference's own noise is 0.025 at these photons: what is left is the beams'
        // rasterisation at foci, the same at every plane count.
        assert!(
            e.rel_rmse <= even_50.rel_rmse && e.rel_rmse < 0.12,
            "{}: floor error {} against 50 even planes' {}",
            settings.planes_label(),
            e.rel_rmse,
            even_50.rel_rmse
        );
        assert!(
            e.flux_error.abs() < 0.01,
            "{}: flux {:+}",
            settings.planes_label(),
            e.flux_error
        );
    }
    // One plane fits the floor, and each beam is drawn once.
    let objects = planes_of(&scene, auto(0.5));
    let (_, floor) = &objects[0];
    let triangles = 2 * (Settings::default().water_grid - 1).pow(2);
    println!(
        "fitted: {} planes, worst error {:.3} texels, {} beams listed of {triangles} water triangles",
        floor.planes(),
        floor.worst_error,
        floor.beams
    );
    assert_eq!(floor.planes(), 1, "{floor:?}");
    assert!(floor.worst_error < 0.5, "{floor:?}");
    assert!(floor.beams <= triangles, "{} beams", floor.beams);
}

/// The peak of `I_c` over 2 x 2 blocks, and the centroid (texels) of `I_c` over the
/// blocks above a tenth of it.
fn spot(caustic: &[[f32; 2]], size: u32) -> (f64, [f64; 2]) {
    let cell = 2;
    let means =
        caustics::accuracy::metrics::block_means(size, cell, |i| caustic[i][0] as f64, |_| true);
    let peak = means.iter().flatten().fold(0.0f64, |a, b| a.max(*b));
    let cells = size / cell;
    let (mut w, mut x, mut y) = (0.0, 0.0, 0.0);
    for (i, m) in means.iter().enumerate() {
        let Some(m) = m.filter(|m| *m > 0.1 * peak) else {
            continue;
        };
        let (cx, cy) = ((i as u32 % cells) as f64, (i as u32 / cells) as f64);
        w += m;
        x += m * (cx + 0.5) * cell as f64;
        y += m * (cy + 0.5) * cell as f64;
    }
    (peak, [x / w, y / w])
}

#[test]
fn a_lens_over_an_oblique_floor_focuses_where_the_reference_does() {
    // assets/oblique-lens.toml: a lens over a floor at 0.98 of its focal depth, where
    // spherical aberration puts the brightest spot, seen at 45 degrees.
    let lens = caustics::scene::Lens {
        center: [0.0, 0.0],
        radius: 0.2,
        aperture: 0.04,
    };
    let scene = Scene::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/oblique-lens.toml"
    )))
    .expect("assets/oblique-lens.toml loads");
    let depth = -scene.desc.objects[0].position[1];
    assert!(
        (depth / lens.focal_depth(1.333) - 0.98).abs() < 1e-4,
        "the asset's floor lies at {depth} m"
    );
    let base = Settings {
        size: [64, 64],
        texture_size: 512,
        water_grid: 160,
        ..Settings::default()
    };
    let config = reference::Config {
        photons: 1_000_000,
        seed: 5,
        radius: None,
        image: false,
        reflection: true,
    };
    let reference = reference::render(&scene, &base, 0.0, &config, false).expect("reference");
    let (peak_ref, at_ref) = spot(&reference.maps[0].caustic, 512);
    println!("reference: peak I_c {peak_ref:.1} at {at_ref:.2?}");
    let ctx = common::context();
    let mut results = Vec::new();
    for settings in [
        base.with_planes(Planes::Even(16), PlaneChoice::default()),
        auto(PlaneChoice::default().tolerance),
    ] {
        let gpu = accuracy::render_gpu(&ctx, &scene, settings, 0.0).expect("GPU frame");
        let (peak, at) = spot(&gpu.maps[0].caustic, 512);
        let off = ((at[0] - at_ref[0]).powi(2) + (at[1] - at_ref[1]).powi(2)).sqrt();
        println!(
            "{:>12}: peak I_c {peak:.1} ({:+.1}%) at {at:.2?}, {off:.2} texels from the reference's",
            settings.planes_label(),
            100.0 * (peak / peak_ref - 1.0)
        );
        results.push((settings, peak, off));
    }
    common::assert_no_validation_errors(&ctx);
    let (_, peak, off) = results[1];
    assert!(
        (peak / peak_ref - 1.0).abs() < 0.2,
        "fitted planes: peak {peak}, the reference's {peak_ref}"
    );
    assert!(off < 1.0, "fitted planes: the spot is {off} texels off");
}

/// Renders `scene` with `settings`; every object's depth texture and its fitted planes.
fn planes_of(
    scene: &Scene,
    settings: Settings,
) -> Vec<(Vec<f32>, caustics::passes::caustic_map::ObjectPlanes)> {
    let ctx = common::context();
    let mut renderer = Renderer::new(&ctx, scene, settings).expect("renderer");
    renderer.render(&ctx, scene, 1.0).expect("frame");
    let planes = renderer
        .fitted_planes(&ctx)
        .expect("fitted planes")
        .expect("read back");
    let maps = caustics::output::read_object_maps(&ctx, &mut renderer).expect("maps");
    renderer.destroy(&ctx);
    common::assert_no_validation_errors(&ctx);
    maps.into_iter().map(|m| m.depth).zip(planes).collect()
}

#[test]
fn the_leaves_tile_every_texel_with_surface_once_within_the_budget() {
    let scene = Scene::default_scene().unwrap();
    let size = 256;
    let levels = caustics::passes::caustic_map::fit_levels(size);
    for budget in [1, 8, 64, 256] {
        let choice = PlaneChoice {
            tolerance: 0.5,
            budget,
        };
        let settings = Settings {
            texture_size: size,
            size: [128, 128],
            ..Settings::default()
        }
        .with_planes(Planes::Auto, choice);
        let objects = planes_of(&scene, settings);
        let total: usize = objects.iter().map(|(_, p)| p.planes() as usize).sum();
        println!(
            "budget {budget}: {}",
            objects
                .iter()
                .map(|(_, p)| format!(
                    "{} {} planes on {} leaves, worst {:.2} texels",
                    p.object,
                    p.planes(),
                    p.leaves.len(),
                    p.worst_error
                ))
                .collect::<Vec<_>>()
                .join("; ")
        );
        // Every object keeps one plane, whatever the budget.
        assert!(
            total <= (budget as usize).max(objects.len()),
            "{total} planes for budget {budget}"
        );
        for (depth, p) in &objects {
            // A part seen only from behind (the pool's near wall) holds no surface.
            if depth.iter().all(|d| *d >= 1.0) {
                assert!(
                    p.leaves.is_empty(),
                    "{} has planes but no surface",
                    p.object
                );
                continue;
            }
            assert!(!p.leaves.is_empty(), "{} has no plane", p.object);
            assert_eq!(p.dropped, 0, "{}: beams dropped", p.object);
            let mut owners = vec![0u32; (size * size) as usize];
            for leaf in &p.leaves {
                let [x0, y0, x1, y1] = leaf.rect;
                assert!(x0 < x1 && y0 < y1 && x1 <= size && y1 <= size, "{leaf:?}");
                assert!(leaf.texels > 0, "a leaf without surface: {leaf:?}");
                assert!(leaf.error.is_finite() && leaf.error >= 0.0, "{leaf:?}");
                for y in y0..y1 {
                    for x in x0..x1 {
                        owners[(y * size + x) as usize] += 1;
                    }
                }
            }
            for (i, d) in depth.iter().enumerate() {
                if *d < 1.0 {
                    assert_eq!(
                        owners[i], 1,
                        "{}: texel {i} has {} planes",
                        p.object, owners[i]
                    );
                } else {
                    assert!(
                        owners[i] <= 1,
                        "{}: texel {i} has {} planes",
                        p.object,
                        owners[i]
                    );
                }
            }
            // With the budget to spare, every leaf over the tolerance is as small as
            // leaves get, or sliced into as many layers as a leaf takes (a curved body
            // sliced whole: a split would leave each child most of its depth range).
            if total + 3 <= budget as usize {
                for leaf in p.leaves.iter().filter(|l| l.error > choice.tolerance) {
                    assert!(
                        leaf.level == levels || leaf.layers == FIT_MAX_LAYERS,
                        "{}: {leaf:?} could have split or taken another layer",
                        p.object
                    );
                }
            }
        }
    }
}

/// Relative L1 change of `I_c` between two caustic maps.
fn change(a: &[[f32; 2]], b: &[[f32; 2]]) -> f64 {
    let diff: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x[0] - y[0]).abs() as f64)
        .sum();
    let total: f64 = a.iter().map(|x| x[0].abs() as f64).sum();
    diff / total.max(f64::MIN_POSITIVE)
}

/// The planes follow the surfaces, not the water: with the camera and sun still, the
/// choice is the same every frame, and the caustic maps change from frame to frame no
/// more than the water's motion changes 50 even planes' (a choice that jumped would add
/// its own change on top). Each frame has a renderer of its own: one renderer keeps
/// its planes while only the water moves, and would not choose again.
#[test]
fn the_plane_choice_holds_still_while_the_water_moves() {
    let scene = Scene::default_scene().unwrap();
    let base = Settings {
        size: [128, 128],
        texture_size: 256,
        ..Settings::default()
    };
    let ctx = common::context();
    let times = [1.0, 1.0 + 1.0 / 60.0, 1.0 + 2.0 / 60.0];
    let mut changes = Vec::new();
    for settings in [
        base.with_planes(Planes::Even(50), PlaneChoice::default()),
        base.with_planes(Planes::Auto, PlaneChoice::default()),
    ] {
        let mut frames = Vec::new();
        for t in times {
            let mut renderer = Renderer::new(&ctx, &scene, settings).expect("renderer");
            renderer.render(&ctx, &scene, t).expect("frame");
            let maps = caustics::output::read_object_maps(&ctx, &mut renderer).expect("maps");
            let planes = renderer.fitted_planes(&ctx).transpose().expect("planes");
            frames.push((maps, planes));
            renderer.destroy(&ctx);
        }
        if let Some(first) = &frames[0].1 {
            for (_, later) in &frames[1..] {
                let later = later.as_ref().unwrap();
                for (a, b) in first.iter().zip(later) {
                    let rects = |p: &caustics::passes::caustic_map::ObjectPlanes| {
                        p.leaves
                            .iter()
                            .map(|l| (l.rect, l.layers))
                            .collect::<Vec<_>>()
                    };
                    assert_eq!(rects(a), rects(b), "{}: the planes changed", a.object);
                }
            }
        }
        let mut worst = 0.0f64;
        for pair in frames.windows(2) {
            for (a, b) in pair[0].0.iter().zip(&pair[1].0) {
                worst = worst.max(change(&a.caustic, &b.caustic));
            }
        }
        println!(
            "{:>12}: frame-to-frame change of I_c up to {worst:.4}",
            settings.planes_label()
        );
        changes.push(worst);
    }
    common::assert_no_validation_errors(&ctx);
    assert!(
        changes[1] <= 1.25 * changes[0],
        "fitted planes change {} from frame to frame, 50 even planes {}",
        changes[1],
        changes[0]
    );
}

/// A coarse water grid's beams are wide and land on many leaves: none is dropped for
/// want of room in the beam list.
#[test]
fn wide_beams_of_a_coarse_grid_all_find_room() {
    let scene = Scene::default_scene().unwrap();
    for water_grid in [2, 3, 8] {
        let settings = Settings {
            texture_size: 256,
            size: [64, 64],
            water_grid,
            ..Settings::default()
        }
        .with_planes(Planes::Auto, PlaneChoice::default());
        for (depth, p) in planes_of(&scene, settings) {
            println!(
                "grid {water_grid}: {} {} beams listed, {} dropped",
                p.object, p.beams, p.dropped
            );
            // A part seen only from behind (the pool's near wall) holds no surface.
            let surface = depth.iter().any(|d| *d < 1.0);
            assert!(
                p.beams > 0 || !surface,
                "grid {water_grid}: {} lists no beam",
                p.object
            );
            assert_eq!(p.dropped, 0, "grid {water_grid}: {}", p.object);
        }
    }
}

/// Each leaf's beam list takes only the water cells its light can come from, and of
/// their beams only those over nodes that hold surface (in the layer's slab, for a
/// sliced leaf; `glsl/fitted_beams.comp`), and with even planes a flat object's beams go only to
/// the planes whose slab they can share with its surface (`glsl/beams.comp`); taking
/// every water triangle for every leaf, and every plane for every beam, instead changes
/// no caustic map beyond the order of its additions (1e-5 of the map's largest value):
/// fitted planes and 16 and 64 even planes, at the default, low and grazing suns, over
/// a lens, on a plate on a floor, the pool seen straight down (walls along `v_r`), a
/// lens over a floor seen straight down (the floor on a slab boundary),
/// under short steep waves, at coarse and fine grids, shadows on and off.
#[test]
fn the_beam_lists_cull_no_beam_that_lands() {
    let asset = |name: &str| {
        Scene::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("assets")
                .join(name),
        )
        .unwrap_or_else(|e| panic!("{name}: {e:#}"))
    };
    let grazing = {
        let text = caustics::scene::DEFAULT_SCENE.replace(
            "direction = [0.35, -1.0, 0.3]",
            "direction = [1.0, -0.09, 0.2]",
        );
        common::scene(&text)
    };
    let steep = common::default_with_waves(
        r#"
[[water.waves]]
amplitude = 0.02
wavelength = 0.15
direction = [1.0, 0.3]

[[water.waves]]
amplitude = 0.015
wavelength = 0.11
direction = [-0.4, 1.0]
"#,
    );
    let scenes = [
        ("default", Scene::default_scene().unwrap(), 48),
        ("low sun", asset("low-sun.toml"), 48),
        ("grazing sun", grazing, 32),
        ("oblique lens", asset("oblique-lens.toml"), 48),
        ("plate on floor", asset("plate-on-floor.toml"), 32),
        ("steep waves", steep, 32),
        ("grid 3", Scene::default_scene().unwrap(), 3),
        ("straight down", asset("straight-down.toml"), 32),
        (
            "lens seen straight down",
            common::lens_over_floor(0.7647),
            48,
        ),
    ];
    let ctx = common::context();
    for (name, scene, water_grid) in &scenes {
        let mut lit = false;
        for (planes, shadows) in [
            (Planes::Auto, true),
            (Planes::Auto, false),
            (Planes::Even(16), true),
            (Planes::Even(64), false),
        ] {
            let settings = Settings {
                size: [64, 64],
                texture_size: 128,
                water_grid: *water_grid,
                ..Settings::default()
            }
            .with_planes(planes, PlaneChoice::default());
            let name = format!("{name}, {planes} planes");
            let toggles = |full_walk| caustics::passes::Toggles {
                shadows,
                full_walk,
                ..Default::default()
            };
            let culled = common::render_with(&ctx, scene, settings, 1.0, toggles(false));
            let full = common::render_with(&ctx, scene, settings, 1.0, toggles(true));
            for (a, b) in culled.maps.iter().zip(&full.maps) {
                let largest = b.caustic.iter().map(|c| c[0].abs()).fold(0.0f32, f32::max);
                let worst = a
                    .caustic
                    .iter()
                    .zip(&b.caustic)
                    .map(|(x, y)| (x[0] - y[0]).abs().max((x[1] - y[1]).abs()))
                    .fold(0.0f32, f32::max);
                println!(
                    "{name}, shadows {shadows}: {} differs by {worst:.3e} of up to {largest:.3e}",
                    a.name
                );
                lit |= largest > 0.0;
                assert!(
                    worst <= 1e-5 * largest.max(1e-6),
                    "{name}, shadows {shadows}: {}'s culled lists differ from the full walk's by {worst} (largest {largest})",
                    a.name
                );
            }
        }
        assert!(lit, "{name}: every caustic map is dark");
    }
    common::assert_no_validation_errors(&ctx);
}

/// An object's fitted beam list with too little room: each of its two sides (the beams
/// wholly below the water, the clipped ones) keeps what it has room for (`FIT_DRAWS` in
/// `glsl/fit_planes.comp`). What is drawn is then a part of what a list with room draws:
/// no texel takes more light than there, every beam left out is counted as dropped, and
/// the list keeps its room's worth at least.
#[test]
fn an_overfull_fitted_list_draws_no_beam_it_does_not_hold() {
    let scene = Scene::default_scene().unwrap();
    let settings = Settings {
        texture_size: 256,
        size: [64, 64],
        water_grid: 8,
        ..Settings::default()
    }
    .with_planes(Planes::Auto, PlaneChoice::default());
    let planes_and_maps = |ctx: &caustics::vk::Context| {
        let mut renderer = Renderer::new(ctx, &scene, settings).expect("renderer");
        renderer.render(ctx, &scene, 1.0).expect("frame");
        let planes = renderer
            .fitted_planes(ctx)
            .expect("fitted planes")
            .expect("read back");
        let maps = caustics::output::read_object_maps(ctx, &mut renderer).expect("maps");
        renderer.destroy(ctx);
        common::assert_no_validation_errors(ctx);
        (planes, maps)
    };
    let roomy = common::context();
    let (roomy_planes, roomy_maps) = planes_and_maps(&roomy);
    // Room for one entry per water triangle on each side of every object's list: the
    // coarse grid's wide beams land on many of the teapot's leaves.
    let room = settings.water_triangles();
    let mut tight = common::context();
    tight.info.limits.max_storage_buffer_range = 2 * roomy_maps.len() as u64 * room * 8;
    let (tight_planes, tight_maps) = planes_and_maps(&tight);
    let mut dropped = 0;
    for (r, t) in roomy_planes.iter().zip(&tight_planes) {
        println!(
            "{}: {} beams listed with room; {} kept, {} dropped without",
            r.object, r.beams, t.beams, t.dropped
        );
        assert_eq!(r.dropped, 0, "{}: dropped with room", r.object);
        assert_eq!(
            t.beams + t.dropped,
            r.beams,
            "{}: beams lost count",
            r.object
        );
        assert!(
            t.beams as u64 >= (r.beams as u64).min(room),
            "{}: {} of {} beams kept",
            r.object,
            t.beams,
            r.beams
        );
        dropped += t.dropped;
    }
    assert!(dropped > 0, "the tight lists must overflow");
    for (r, t) in roomy_maps.iter().zip(&tight_maps) {
        let peak = r.caustic.iter().map(|c| c[0]).fold(0.0f32, f32::max);
        for (i, (a, b)) in r.caustic.iter().zip(&t.caustic).enumerate() {
            assert!(
                b[0] <= a[0] * (1.0 + 1e-4) + 1e-5 * peak,
                "{}: texel {i} takes {} without room, {} with",
                r.name,
                b[0],
                a[0]
            );
        }
    }
}
