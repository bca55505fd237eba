use std::path::Path;

use glam::{DVec3, Vec3};

use super::*;
use crate::optics::{fresnel_reflectance, refract};

fn settings(texture_size: u32, water_grid: u32, size: u32) -> Settings {
    Settings {
        planes: 1,
        size: [size, size],
        texture_size,
        water_grid,
        ..Settings::default()
    }
}

fn flat_scene() -> Scene {
    let mut desc = Scene::default_scene().unwrap().desc;
    desc.water.waves.clear();
    Scene::from_desc(desc, Path::new(".")).unwrap()
}

#[test]
fn flat_water_lights_the_floor_with_the_analytic_intensity() {
    let scene = flat_scene();
    let s = settings(64, 8, 16);
    let config = Config {
        photons: 400_000,
        seed: 7,
        radius: None,
        image: false,
        reflection: true,
    };
    let r = render(&scene, &s, 0.0, &config, false).unwrap();
    let d = &scene.desc;
    let light = scene.light_dir();
    let eta = d.water.eta;
    let t = refract(light, Vec3::Y, 1.0 / eta).unwrap();
    let depth = 1.5;
    let transmit = 1.0 - fresnel_reflectance(light.y.abs(), eta);
    let path = depth / t.y.abs();
    let analytic = d.light.irradiance * light.y.abs() * transmit / t.y.abs()
        * (-d.water.map_absorption() * path).exp();

    // Floor texels lit through the water: the floor is what the texel shows, and the
    // way back to the sun (refracted at the flat surface) is free.
    let geometry = Geometry::new(&scene, FrameInputs::new(&scene, &s, 0.0));
    let pool = &r.maps[0];
    assert_eq!(pool.name, "pool");
    let f = &geometry.frames[0];
    let n = s.texture_size as i32;
    let lit: Vec<bool> = (0..n * n)
        .map(|k| {
            let z = pool.depth[k as usize];
            if z >= 1.0 {
                return false;
            }
            let (i, j) = (k % n, k / n);
            let x = Vec3::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32, z);
            let p = f.to_world(x);
            if (p.y + depth).abs() > 1e-3 {
                return false;
            }
            let up = depth / t.y.abs();
            let w = p - up * t;
            let blocked_below = geometry.all.first(p, -t, 1e-3, up).is_some();
            let blocked_above = geometry.all.first(w, -light, 1e-4, f32::INFINITY).is_some();
            w.x.abs() < 2.0 && w.z.abs() < 2.0 && !blocked_below && !blocked_above
        })
        .collect();
    let (mut count, mut sum, mut noise) = (0usize, 0.0f64, 0.0f64);
    for j in 1..n - 1 {
        for i in 1..n - 1 {
            let all_lit =
                (-1..=1).all(|dj| (-1..=1).all(|di| lit[((j + dj) * n + i + di) as usize]));
            if !all_lit {
                continue;
            }
            let k = (j * n + i) as usize;
            count += 1;
            sum += pool.caustic[k][0] as f64;
            let half_diff = 0.5 * (pool.halves[0][k][0] as f64 - pool.halves[1][k][0] as f64);
            noise += half_diff * half_diff;
        }
    }
    assert!(count > 500, "only {count} lit floor texels");
    let mean = sum / count as f64;
    let sigma_mean = (noise / count as f64).sqrt() / (count as f64).sqrt();
    let error = (mean - analytic as f64).abs();
    assert!(
        error <= 4.0 * sigma_mean + 1e-4 * analytic as f64,
        "floor I_c {mean} vs analytic {analytic}: off by {error}, noise of the mean {sigma_mean} over {count} texels"
    );
    // The noise is what the photon count predicts, not zero (the halves are independent).
    assert!(sigma_mean > 0.0 && sigma_mean < 0.01 * analytic as f64);
}

#[test]
fn the_photon_map_gives_the_floor_irradiance_of_flat_water() {
    let scene = flat_scene();
    let s = settings(16, 8, 16);
    let config = Config {
        photons: 400_000,
        seed: 5,
        radius: None,
        image: true,
        reflection: true,
    };
    let geometry = Geometry::new(&scene, FrameInputs::new(&scene, &s, 0.0));
    let traced = photons::trace(&scene, &s, &geometry, &config, false);
    let d = &scene.desc;
    let map = image::PhotonMap::new(&traced.photons, 0.06, d.water.absorption);
    let light = scene.light_dir();
    let eta = d.water.eta;
    let t = refract(light, Vec3::Y, 1.0 / eta).unwrap();
    let transmit = 1.0 - fresnel_reflectance(light.y.abs(), eta);
    // Per colour: each absorbed along the same path, red 37 times faster than blue.
    let analytic = (Vec3::from(d.water.absorption) * (-1.5 / t.y.abs()))
        .exp()
        .as_dvec3()
        * (d.light.irradiance * light.y.abs() * transmit) as f64;
    // Points on the floor clear of the teapot's shadow and of the strip by the -x and
    // -z walls where the light would have had to come through the wall.
    let (mut sum, mut noise, mut count) = (DVec3::ZERO, DVec3::ZERO, 0);
    for i in 0..12 {
        for j in 0..12 {
            let p = Vec3::new(-1.3 + 0.25 * i as f32, -1.5, -1.3 + 0.25 * j as f32);
            if (p.x - 0.25).abs() < 0.9 && (p.z + 0.3).abs() < 0.9 {
                continue;
            }
            let e = map.irradiance(p, Vec3::Y);
            sum += 0.5 * (e[0] + e[1]);
            noise += (0.5 * (e[0] - e[1])).powf(2.0);
            count += 1;
        }
    }
    let mean = sum / count as f64;
    let sigma_mean = (noise / count as f64).powf(0.5) / (count as f64).sqrt();
    for c in 0..3 {
        assert!(
            (mean[c] - analytic[c]).abs() <= 4.0 * sigma_mean[c] + 1e-3 * analytic[c],
            "colour {c}: floor irradiance {mean} vs analytic {analytic}, noise of the mean {sigma_mean}"
        );
    }
    // A point facing the other way gathers nothing.
    let e = map.irradiance(Vec3::new(-1.0, -1.5, -1.0), Vec3::NEG_Y);
    assert_eq!(e, [DVec3::ZERO; 2]);
}

#[test]
fn the_flux_budget_closes() {
    let scene = Scene::default_scene().unwrap();
    let s = settings(32, 16, 16);
    let config = Config {
        photons: 100_000,
        seed: 3,
        radius: None,
        image: false,
        reflection: true,
    };
    let r = render(&scene, &s, 1.0, &config, false).unwrap();
    let f = r.flux;
    for v in [
        f.emitted,
        f.shadowed_above_water,
        f.absorbed,
        f.missed,
        f.hidden,
        f.in_maps,
        f.reflected,
    ] {
        assert!(v.is_finite() && v >= 0.0, "{f:?}");
    }
    assert!(f.imbalance().abs() < 1e-6, "{f:?}");
    // Sunlight on the whole water surface, less what the surface reflects.
    let d = &scene.desc;
    let projected = d.water.size[0] * d.water.size[1] * scene.light_dir().y.abs();
    let total = f.emitted + f.reflected;
    assert!(
        (total - (d.light.irradiance * projected) as f64).abs() < 1e-3 * total,
        "{total} vs {projected}"
    );
    // The rim shades some water, the walls and teapot hide some light, most is seen.
    assert!(
        f.shadowed_above_water > 0.0 && f.hidden > 0.0 && f.absorbed > 0.0,
        "{f:?}"
    );
    assert!(f.in_maps > 0.5 * f.emitted, "{f:?}");
    let mut maps = 0.0;
    for (m, frame) in r.maps.iter().zip(&FrameInputs::new(&scene, &s, 1.0).frames) {
        let area = frame.texel_area([m.size, m.size]) as f64;
        let sum: f64 = m.caustic.iter().map(|c| c[1] as f64 * area).sum();
        assert!(
            (sum - m.flux).abs() <= 1e-4 * m.flux,
            "{}: {sum} vs {}",
            m.name,
            m.flux
        );
        for c in m.caustic.iter().chain(m.halves.iter().flatten()) {
            assert!(c[0].is_finite() && c[1].is_finite() && c[0] >= 0.0 && c[1] >= 0.0);
        }
        maps += m.flux;
    }
    assert!(
        (maps - f.in_maps).abs() <= 1e-9 * f.in_maps,
        "{maps} vs {}",
        f.in_maps
    );
}

#[test]
fn the_same_seed_gives_the_same_result_on_any_number_of_threads() {
    let scene = Scene::default_scene().unwrap();
    let s = settings(16, 8, 12);
    let config = Config {
        // Five chunks per half and a ragged last one: chunk order and grouping matter.
        photons: 11 * CHUNK + 17,
        seed: 11,
        radius: Some(0.05),
        image: true,
        reflection: true,
    };
    let on = |threads: usize, config: Config| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&scene, &s, 0.5, &config, false).unwrap())
    };
    let bits = |r: &Reference| {
        let mut v: Vec<u32> = Vec::new();
        for m in &r.maps {
            v.extend(m.caustic.iter().flatten().map(|x| x.to_bits()));
            v.extend(m.halves.iter().flatten().flatten().map(|x| x.to_bits()));
            v.extend(m.depth.iter().map(|x| x.to_bits()));
        }
        if let Some(img) = &r.image {
            v.extend(
                img.linear
                    .iter()
                    .flat_map(|c| c.to_array())
                    .map(|x| x.to_bits()),
            );
        }
        v
    };
    let one = on(1, config);
    let three = on(3, config);
    assert_eq!(bits(&one), bits(&three));
    assert_eq!(one.flux.emitted.to_bits(), three.flux.emitted.to_bits());
    assert_eq!(one.flux.in_maps.to_bits(), three.flux.in_maps.to_bits());
    let image = one.image.as_ref().unwrap();
    assert_eq!(
        image.srgb.as_raw(),
        three.image.as_ref().unwrap().srgb.as_raw()
    );
    assert!(image.linear.iter().all(|c| c.is_finite()));
    let other = on(2, Config { seed: 12, ..config });
    assert_ne!(
        bits(&one)[..one.maps[0].caustic.len() * 2],
        bits(&other)[..other.maps[0].caustic.len() * 2]
    );
}

#[test]
fn bad_configurations_are_refused() {
    let scene = Scene::default_scene().unwrap();
    let s = settings(16, 8, 8);
    let few = Config {
        photons: 1,
        ..Config::default()
    };
    assert!(render(&scene, &s, 0.0, &few, false).is_err());
    let radius = Config {
        photons: 10,
        radius: Some(-1.0),
        ..Config::default()
    };
    assert!(render(&scene, &s, 0.0, &radius, false).is_err());
}

#[test]
fn tiles_match_the_shader() {
    let scene = Scene::default_scene().unwrap();
    let pool = &scene.objects[0];
    let tiles = pool.tiles.unwrap();
    // Tiles are centred on multiples of their size, grout runs between them, on the
    // floor (x, z) and on a wall facing x (z, y).
    let size = tiles.size;
    let floor = |x: f32, z: f32| image::albedo_at(pool, Vec3::new(x, -1.5, z), Vec3::Y);
    assert_eq!(floor(size, 2.0 * size), pool.albedo);
    assert_eq!(floor(0.5 * size, 0.0), Vec3::from(tiles.grout));
    assert_eq!(floor(0.0, -1.5 * size), Vec3::from(tiles.grout));
    let wall = |y: f32, z: f32| image::albedo_at(pool, Vec3::new(2.0, y, z), Vec3::X);
    assert_eq!(wall(-size, 0.0), pool.albedo);
    assert_eq!(wall(-size, 0.5 * size), Vec3::from(tiles.grout));
    assert_eq!(wall(-0.5 * size, 0.0), Vec3::from(tiles.grout));
}

#[test]
fn an_empty_pool_of_water_loses_all_light_and_shows_deep_water() {
    let mut desc = Scene::default_scene().unwrap().desc;
    desc.objects.clear();
    let scene = Scene::from_desc(desc, Path::new(".")).unwrap();
    let s = settings(16, 8, 8);
    let config = Config {
        photons: 1000,
        seed: 1,
        radius: None,
        image: true,
        reflection: true,
    };
    let r = render(&scene, &s, 0.0, &config, false).unwrap();
    assert!(r.maps.is_empty());
    let f = r.flux;
    assert!(
        f.emitted > 0.0 && (f.missed - f.emitted).abs() <= 1e-9 * f.emitted,
        "{f:?}"
    );
    let image = r.image.unwrap();
    assert_eq!(image.linear.len(), 64);
    assert!(
        image
            .linear
            .iter()
            .all(|c| c.is_finite() && c.min_element() >= 0.0)
    );
}
