//! Building a renderer that fails part way leaves nothing behind. The context makes the
//! k-th Vulkan creation fail, for every k until the renderer builds: after each failure
//! the error names the injected call, gpu-allocator holds no allocation, and the
//! validation layers report no error, not even the objects still alive when the device
//! is destroyed.

mod common;

use caustics::passes::{Method, Renderer, Settings};

/// Fails creation k = 0, 1, 2, ... of `Renderer::new` until it succeeds; the number of
/// creations it takes.
fn fail_every_creation(method: Method) -> u64 {
    let scene = caustics::scene::Scene::default_scene().unwrap();
    let settings = Settings {
        method,
        planes: 4,
        fitted: None,
        size: [16, 16],
        texture_size: 16,
        water_grid: 8,
    };
    for k in 0.. {
        let ctx = common::context();
        let report = ctx.validation_report();
        ctx.fail_creation_after(Some(k));
        let built = Renderer::new(&ctx, &scene, settings);
        ctx.fail_creation_after(None);
        let done = match built {
            Ok(renderer) => {
                renderer.destroy(&ctx);
                true
            }
            Err(e) => {
                let message = format!("{e:#}");
                assert!(
                    message.contains("injected"),
                    "{method}, creation {k}: the error is not the injected one: {message}"
                );
                false
            }
        };
        let left = ctx.memory_report();
        assert!(
            left.is_empty(),
            "{method}, failing creation {k}: allocations left: {left:?}"
        );
        drop(ctx);
        assert_eq!(
            report.errors(),
            0,
            "{method}, failing creation {k}: validation errors (objects left alive?):\n{}",
            report.messages().join("\n")
        );
        if done {
            return k;
        }
    }
    unreachable!()
}

#[test]
fn a_renderer_that_fails_at_any_creation_leaves_nothing() {
    for method in Method::ALL {
        let creations = fail_every_creation(method);
        println!("{method}: {creations} creations, each failed once, nothing left");
        // The renderer makes dozens of objects; a count this low would mean the hook
        // missed most of them.
        assert!(creations > 30, "{method}: only {creations} creations seen");
    }
}
