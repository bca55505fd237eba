//! While only the water moves, a renderer keeps the object textures and the light's
//! depth and visibility maps its last frame left (it compares the frame's uniforms, time
//! aside, and its object frames). Drawn after a frame at another time, or after a
//! frame with the camera elsewhere, every map and the picture are those a fresh
//! renderer draws: both methods, even and fitted planes, shadows on and off.

mod common;

use caustics::output;
use caustics::passes::{Method, PlaneChoice, Planes, Renderer, Settings, Toggles};
use caustics::scene::Scene;

/// Every map of every object, and the picture (its bytes), as numbers.
fn snapshot(ctx: &caustics::vk::Context, renderer: &mut Renderer) -> Vec<(String, Vec<f32>)> {
    let mut all = Vec::new();
    for m in output::read_object_maps(ctx, renderer).expect("maps read back") {
        all.push((format!("{} depth", m.name), m.depth.clone()));
        all.push((
            format!("{} diffuse", m.name),
            m.diffuse.as_flattened().to_vec(),
        ));
        all.push((
            format!("{} caustic", m.name),
            m.caustic.as_flattened().to_vec(),
        ));
        all.push((
            format!("{} shaded", m.name),
            m.shaded.as_flattened().to_vec(),
        ));
        all.push((format!("{} visibility", m.name), m.visibility.clone()));
    }
    let frame = output::read_frame(ctx, renderer).expect("frame reads back");
    all.push((
        "picture".to_string(),
        frame.into_raw().into_iter().map(f32::from).collect(),
    ));
    all
}

/// What a kept map must equal exactly; the caustic map, drawn anew in both, only to
/// the order of its additions: the beam lists are appended to atomically, so the
/// beams' order, and the last bits of a texel's sum, differ from run to run (1e-5 of
/// the map's largest value), and the shaded map and the picture by the rounding of
/// such a texel (1e-3 of the largest, one step of 255).
fn assert_same(kept: &[(String, Vec<f32>)], fresh: &[(String, Vec<f32>)], what: &str) {
    assert_eq!(kept.len(), fresh.len());
    for ((name, a), (_, b)) in kept.iter().zip(fresh) {
        let largest = a.iter().chain(b).fold(0.0f32, |m, x| m.max(x.abs()));
        let tolerance = if name.ends_with("caustic") {
            1e-5 * largest
        } else if name.ends_with("shaded") {
            1e-3 * largest
        } else if name == "picture" {
            1.0
        } else {
            0.0
        };
        let differ = a
            .iter()
            .zip(b)
            .filter(|(x, y)| (*x - *y).abs() > tolerance)
            .count();
        assert!(
            a.len() == b.len() && differ == 0,
            "{what}: {name} differs from a fresh renderer's in {differ} values (tolerance {tolerance})"
        );
    }
}

#[test]
fn kept_textures_give_the_frame_a_fresh_renderer_draws() {
    let still = Scene::default_scene().unwrap();
    let moved = common::scene(
        &caustics::scene::DEFAULT_SCENE.replace("eye = [1.3, 3.4, 3.1]", "eye = [0.9, 3.7, 2.8]"),
    );
    let base = Settings {
        size: [64, 64],
        texture_size: 128,
        water_grid: 32,
        ..Settings::default()
    };
    let ctx = common::context();
    for (label, settings) in [
        ("16 even planes", base),
        (
            "fitted planes",
            base.with_planes(Planes::Auto, PlaneChoice::default()),
        ),
        (
            "image-space",
            Settings {
                method: Method::ImageSpace,
                ..base
            },
        ),
    ] {
        for shadows in [true, false] {
            let toggles = Toggles {
                shadows,
                ..Toggles::default()
            };
            let fresh = |scene: &Scene, time: f32| {
                let mut r = Renderer::new(&ctx, scene, settings).expect("renderer");
                r.toggles = toggles;
                r.render(&ctx, scene, time).expect("frame");
                let s = snapshot(&ctx, &mut r);
                r.destroy(&ctx);
                s
            };
            let mut renderer = Renderer::new(&ctx, &still, settings).expect("renderer");
            renderer.toggles = toggles;
            renderer.render(&ctx, &still, 1.0).expect("frame");
            assert!(
                !renderer.kept_static_passes(),
                "a first frame kept textures"
            );
            // The water alone moves: the textures are kept.
            renderer.render(&ctx, &still, 1.5).expect("frame");
            assert!(
                renderer.kept_static_passes(),
                "the textures were drawn again"
            );
            let kept = snapshot(&ctx, &mut renderer);
            // The camera moves: they are drawn again.
            renderer.render(&ctx, &moved, 1.5).expect("frame");
            assert!(
                !renderer.kept_static_passes(),
                "a moved camera kept the textures"
            );
            let redrawn = snapshot(&ctx, &mut renderer);
            renderer.destroy(&ctx);
            let what = format!("{label}, shadows {shadows}");
            assert_same(&kept, &fresh(&still, 1.5), &format!("{what}, water moved"));
            assert_same(
                &redrawn,
                &fresh(&moved, 1.5),
                &format!("{what}, camera moved"),
            );
            // The water did move: the caustic maps of 1 and 1.5 differ.
            let first = fresh(&still, 1.0);
            assert!(
                first
                    .iter()
                    .zip(&kept)
                    .any(|((n, a), (_, b))| n.ends_with("caustic") && a != b),
                "{what}: the caustic maps did not move with the water"
            );
        }
    }
    common::assert_no_validation_errors(&ctx);
}
