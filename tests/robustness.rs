//! Where such methods fail, for both caustic methods: one plane or 256, fitted planes at
//! any tolerance, flat water, waves, and a steep wave that focuses inside the teapot.
//! Every target must stay finite (no NaN, no Inf), and the caustic map must keep its
//! flux finite and positive.

mod common;

use caustics::passes::{Method, PlaneChoice, Planes, Settings};

#[test]
fn every_target_stays_finite_for_any_plane_count_and_water() {
    let ctx = common::context();
    for (water, waves) in [
        ("flat", ""),
        ("wavy", common::WAVY),
        ("steep", common::STEEP_WAVE),
    ] {
        let scene = common::default_with_waves(waves);
        let even = [1, 2, 5, 50, 256].map(|n| (Planes::Even(n), PlaneChoice::default()));
        // Fitted planes at a fine, the default and a coarse tolerance.
        let fitted = [0.1, 0.5, 4.0].map(|tolerance| {
            let choice = PlaneChoice {
                tolerance,
                ..PlaneChoice::default()
            };
            (Planes::Auto, choice)
        });
        let points = even.into_iter().chain(fitted);
        for ((planes, choice), method) in points.flat_map(|p| Method::ALL.map(|m| (p, m))) {
            let settings = Settings {
                method,
                size: [64, 64],
                texture_size: 96,
                water_grid: 24,
                ..Settings::default()
            }
            .with_planes(planes, choice);
            let planes = format!("{method} {}", settings.planes_label());
            let frame = common::render(&ctx, &scene, settings, 1.3);
            for m in &frame.maps {
                let what = format!("{water} water, {planes} planes, {}", m.name);
                assert!(
                    m.depth.iter().all(|d| d.is_finite()),
                    "depth texture: {what}"
                );
                assert!(
                    m.diffuse.iter().flatten().all(|v| v.is_finite()),
                    "diffuse map: {what}"
                );
                assert!(
                    m.caustic.iter().flatten().all(|v| v.is_finite()),
                    "caustic map: {what}"
                );
                assert!(
                    m.shaded.iter().flatten().all(|v| v.is_finite()),
                    "shaded map: {what}"
                );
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
        }
    }
}
