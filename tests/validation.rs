//! One frame of the default scene, at the default settings, with the validation layers
//! on: any validation error fails.

mod common;

#[test]
fn default_frame_has_no_validation_errors() {
    let ctx = common::context();
    let scene = caustics::scene::Scene::default_scene().unwrap();
    let settings = caustics::passes::Settings {
        size: [128, 128],
        ..Default::default()
    };
    // Two frames: the second starts from the layouts the first left behind.
    let mut renderer = caustics::passes::Renderer::new(&ctx, &scene, settings).unwrap();
    for t in [0.0, 0.5] {
        renderer.render(&ctx, &scene, t).unwrap();
    }
    caustics::output::read_object_maps(&ctx, &mut renderer).unwrap();
    renderer.destroy(&ctx);
    common::assert_no_validation_errors(&ctx);
}

/// The shaded maps are written for the last frame rendered (eq. 4 per texel); before
/// any frame, reading the maps back is an error that says so, not a panic or a read of
/// undefined uniforms.
#[test]
fn reading_maps_before_any_frame_is_a_clear_error() {
    let ctx = common::context();
    let scene = caustics::scene::Scene::default_scene().unwrap();
    let settings = caustics::passes::Settings {
        size: [64, 64],
        texture_size: 64,
        ..Default::default()
    };
    let mut renderer = caustics::passes::Renderer::new(&ctx, &scene, settings).unwrap();
    let error = caustics::output::read_object_maps(&ctx, &mut renderer)
        .err()
        .expect("no frame, no maps");
    assert!(
        format!("{error:#}").contains("no frame was rendered"),
        "{error:#}"
    );
    renderer.render(&ctx, &scene, 0.0).unwrap();
    let maps = caustics::output::read_object_maps(&ctx, &mut renderer).unwrap();
    assert!(maps.iter().any(|m| m.shaded.iter().any(|t| t[1] > 0.0)));
    renderer.destroy(&ctx);
    common::assert_no_validation_errors(&ctx);
}
