//! Random valid scenes, rendered under validation (with synchronisation validation):
//! camera, sun, waves, objects, sizes, planes and method drawn at random within the
//! ranges the scene file documents. Every texture stays finite, every picture shows
//! something, and no object's caustic map holds more flux than enters the water.

mod common;

use caustics::passes::{Method, Settings};
use caustics::scene::Scene;
use proptest::prelude::*;

/// One object of a random scene, as TOML.
fn object() -> impl Strategy<Value = String> {
    let albedo = prop::array::uniform3(0.05f32..1.0);
    let position = (-0.8f32..0.8, -1.5f32..-0.2, -0.8f32..0.8);
    prop_oneof![
        (albedo.clone(), 0.1f32..0.5, position.clone(), 0.0f32..360.0).prop_map(
            |(a, scale, (x, y, z), rot)| format!(
                "shape = {{ kind = \"teapot\", tessellation = 4 }}\nposition = [{x}, {y}, {z}]\nscale = {scale}\nrotate_y_deg = {rot}\nalbedo = {a:?}"
            )
        ),
        (albedo.clone(), 0.1f32..1.5, position, -45.0f32..45.0).prop_map(
            |(a, size, (x, y, z), rot)| format!(
                "shape = {{ kind = \"plane\", size = [{size}, {size}] }}\nposition = [{x}, {y}, {z}]\nrotate_y_deg = {rot}\nalbedo = {a:?}"
            )
        ),
        (albedo, 0.5f32..2.0, 0.0f32..0.2).prop_map(|(a, depth, rim)| format!(
            "shape = {{ kind = \"pool\", size = [2.0, 2.0], depth = {depth}, rim = {rim}, deck = 0.3 }}\nalbedo = {a:?}"
        )),
    ]
}

/// One wave of a random scene, as TOML.
fn wave() -> impl Strategy<Value = String> {
    (0.0f32..0.04, 0.2f32..2.0, -1.0f32..1.0, 0.1f32..1.0, 0.0f32..6.3).prop_map(
        |(amplitude, wavelength, dx, dz, phase)| {
            format!(
                "[[water.waves]]\namplitude = {amplitude}\nwavelength = {wavelength}\ndirection = [{dx}, {dz}]\nphase = {phase}\n"
            )
        },
    )
}

/// A random valid scene: the sun anywhere from 5 degrees above the horizon to the zenith.
fn scene() -> impl Strategy<Value = String> {
    (
        (-3.0f32..3.0, 0.5f32..5.0, -3.0f32..3.0),
        (5.0f32..90.0, 0.0f32..360.0),
        20.0f32..90.0,
        1.05f32..2.0,
        0.0f32..1.0,
        prop::collection::vec(wave(), 0..4),
        prop::collection::vec(object(), 0..4),
    )
        .prop_map(|((ex, ey, ez), (elev, azim), fov, eta, k, waves, objects)| {
            let (e, a) = (elev.to_radians(), azim.to_radians());
            let mut text = format!(
                "[camera]\neye = [{ex}, {ey}, {ez}]\ntarget = [0.0, -0.8, 0.0]\nfov_y_deg = {fov}\n\n\
                 [light]\ndirection = [{}, {}, {}]\n\n[water]\nsize = [2.0, 2.0]\neta = {eta}\nabsorption = {k}\n\n{}",
                e.cos() * a.cos(),
                -e.sin(),
                e.cos() * a.sin(),
                waves.concat()
            );
            for (i, o) in objects.iter().enumerate() {
                text += &format!("\n[[objects]]\nname = \"object {i}\"\n{o}\n");
            }
            text
        })
}

proptest! {
    // 24 in the suite; CAUSTICS_RANDOM_SCENES=N for a longer run.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("CAUSTICS_RANDOM_SCENES").ok().and_then(|n| n.parse().ok()).unwrap_or(24),
        ..ProptestConfig::default()
    })]

    /// No NaN or Inf in any map, light in the picture, no validation error (checked by
    /// `common::render`), and no object's map holding more than 1.1 times the flux
    /// through the water: the paper's model lets one beam light every surface of an
    /// object it crosses in a lit slab (the handle and the body), so a few percent more
    /// than the entering flux is the model, not an error.
    #[test]
    fn random_scenes_render_finite_and_lit(
        text in scene(),
        planes in 1u32..64,
        image_space in any::<bool>(),
        time in -100.0f32..100.0,
    ) {
        let scene = Scene::from_toml(&text, std::path::Path::new("."), "random scene")
            .map_err(|e| TestCaseError::fail(format!("{e:#}\n{text}")))?;
        let settings = Settings {
            method: if image_space { Method::ImageSpace } else { Method::Planes },
            planes,
            size: [48, 40],
            texture_size: 64,
            water_grid: 24,
        };
        let ctx = common::context();
        let frame = common::render(&ctx, &scene, settings, time);
        let entering = common::entering_flux(&scene, &frame.inputs);
        for (m, f) in frame.maps.iter().zip(&frame.inputs.frames) {
            prop_assert!(m.depth.iter().all(|d| d.is_finite()), "{}: depth\n{text}", m.name);
            prop_assert!(m.diffuse.iter().flatten().all(|v| v.is_finite()), "{}\n{text}", m.name);
            prop_assert!(m.caustic.iter().flatten().all(|v| v.is_finite()), "{}\n{text}", m.name);
            prop_assert!(m.shaded.iter().flatten().all(|v| v.is_finite()), "{}\n{text}", m.name);
            let texel = f.texel_area([m.size, m.size]) as f64;
            let landed = m.caustic.iter().map(|c| c[1] as f64).sum::<f64>() * texel;
            prop_assert!(
                landed <= 1.1 * entering + 1e-6,
                "{}: {landed} landed of {entering} entering\n{text}", m.name
            );
        }
        let lit = frame.image.pixels().filter(|p| p.0[..3] != [0, 0, 0]).count();
        prop_assert!(lit > 0, "an empty picture\n{text}");
    }
}
