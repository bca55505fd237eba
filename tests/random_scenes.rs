//! Random valid scenes, rendered under validation (with synchronisation validation):
//! camera, sun, waves, objects, sizes, planes and method drawn at random within the
//! ranges the scene file documents. Every texture stays finite, every picture shows
//! something, and no object's caustic map holds more flux than enters the water.

mod common;

use caustics::passes::{Method, PlaneChoice, Planes, Settings};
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

/// No NaN or Inf in any map, light in the picture, no validation error (checked by
/// `common::render`), and no more flux on a receiver than enters the water (2% over for
/// the rasteriser's coverage of many small triangles): image-space caustic mapping draws
/// each beam once, onto the surface, so an object's whole map holds at most the entering
/// flux; the planes method draws each beam once per plane, and the paper's model lets one
/// beam light surfaces of an object in several slabs (a pool's floor and its walls), so
/// there the bound holds slab by slab, each slab's texels lit by its own plane. Fitted
/// planes (`planes` 0: `--planes auto`) light each texel from its own leaf's plane, and
/// with the light's visibility on a texel takes only what reaches it: the whole map at
/// most the entering flux, as image-space's.
fn check(text: &str, planes: u32, image_space: bool, time: f32) -> Result<(), TestCaseError> {
    let scene = Scene::from_toml(text, std::path::Path::new("."), "random scene")
        .map_err(|e| TestCaseError::fail(format!("{e:#}\n{text}")))?;
    let fitted = planes == 0 && !image_space;
    let settings = Settings {
        method: if image_space {
            Method::ImageSpace
        } else {
            Method::Planes
        },
        planes: planes.max(1),
        fitted: None,
        size: [48, 40],
        texture_size: 64,
        water_grid: 24,
    };
    let settings = if fitted {
        settings.with_planes(Planes::Auto, PlaneChoice::default())
    } else {
        settings
    };
    let ctx = common::context();
    let frame = common::render(&ctx, &scene, settings, time);
    let entering = common::entering_flux(&scene, &frame.inputs);
    for (m, f) in frame.maps.iter().zip(&frame.inputs.frames) {
        prop_assert!(
            m.depth.iter().all(|d| d.is_finite()),
            "{}: depth\n{text}",
            m.name
        );
        prop_assert!(
            m.diffuse.iter().flatten().all(|v| v.is_finite()),
            "{}\n{text}",
            m.name
        );
        prop_assert!(
            m.caustic.iter().flatten().all(|v| v.is_finite()),
            "{}\n{text}",
            m.name
        );
        prop_assert!(
            m.shaded.iter().flatten().all(|v| v.is_finite()),
            "{}\n{text}",
            m.name
        );
        let texel = f.texel_area([m.size, m.size]) as f64;
        // Per slab (planes), or the whole map as one (image-space).
        let slabs = if image_space || fitted { 1 } else { planes };
        let mut landed = vec![0.0f64; slabs as usize];
        for (c, d) in m.caustic.iter().zip(&m.depth) {
            if let Some(k) = caustics::optics::slab_of(*d, slabs) {
                landed[k as usize] += c[1] as f64 * texel;
            }
        }
        let most = landed.iter().copied().fold(0.0, f64::max);
        println!(
            "{}: at most {:.4} of the entering flux on a slab",
            m.name,
            most / entering
        );
        prop_assert!(
            most <= 1.02 * entering + 1e-6,
            "{}: {most} landed (in one slab of {slabs}) of {entering} entering\n{text}",
            m.name
        );
    }
    let lit = frame
        .image
        .pixels()
        .filter(|p| p.0[..3] != [0, 0, 0])
        .count();
    prop_assert!(lit > 0, "an empty picture\n{text}");
    Ok(())
}

proptest! {
    // 24 in the suite; CAUSTICS_RANDOM_SCENES=N for a longer run.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("CAUSTICS_RANDOM_SCENES").ok().and_then(|n| n.parse().ok()).unwrap_or(24),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_scenes_render_finite_and_lit(
        text in scene(),
        // Half the time 0: fitted planes (the planes method), or 1 plane's march
        // (image-space).
        planes in prop_oneof![Just(0u32), 1u32..64],
        image_space in any::<bool>(),
        time in -100.0f32..100.0,
    ) {
        check(&text, planes, image_space, time)?;
    }
}

/// Found by the random scenes: a plate under absorbing water at a 5-degree sun, one
/// plane. The plane meets most beams partly above the water, where `s < 0` and
/// `e^{-K s}` exceeds 1; interpolated from such a corner to the cut at the water, the
/// absorption made the plate's map hold 1.33 times the entering flux (now 0.016).
#[test]
fn beams_clipped_at_the_water_are_not_amplified_by_absorption() {
    let text = "[camera]\neye = [-0.7872559, 1.498141, -1.2462053]\ntarget = [0.0, -0.8, 0.0]\nfov_y_deg = 20\n\n[light]\ndirection = [-0.17560738, -0.08715574, -0.9805947]\n\n[water]\nsize = [2.0, 2.0]\neta = 1.05\nabsorption = 0.6018395\n\n[[water.waves]]\namplitude = 0.033921845\nwavelength = 0.2\ndirection = [0, 0.1]\nphase = 0\n\n[[objects]]\nname = \"object 0\"\nshape = { kind = \"plane\", size = [1.1478585, 1.1478585] }\nposition = [0, -1.4928243, -0.4210129]\nrotate_y_deg = 0\nalbedo = [0.05, 0.05, 0.05]\n";
    check(text, 1, false, 0.0).unwrap();
}
