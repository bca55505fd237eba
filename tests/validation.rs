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
