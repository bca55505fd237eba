//! Light visibility: what stands in the light's way shadows what lies behind it.
//!
//! - A plate held over a floor under flat water: inside its shadow (its corners carried
//!   along the refracted sun onto the floor) the floor's `I_c` is zero, outside it the
//!   map without shadows, which is the analytic flat-water value; within two texels of
//!   the outline either may hold (the depth map's texels and its filtering). Level and
//!   tilted, both caustic methods.
//! - A rim standing above the water, the sun low: the flux the floor takes in equals the
//!   reference's flux through the water less what the rim shadows, within 1%.
//! - Nothing in the way: the maps with and without shadows agree.
//! - The default scene: the pool's landed flux within 2% of the reference's, both
//!   methods; the teapot's within 4% (planes) and 10% (image-space), where what is left
//!   is not visibility (README, "Light visibility").

mod common;

use std::path::Path;

use caustics::accuracy;
use caustics::optics;
use caustics::passes::{Method, Settings, Toggles};
use caustics::reference;
use caustics::scene::Scene;
use glam::Vec3;

const NO_SHADOWS: Toggles = Toggles {
    caustics: true,
    refraction: true,
    wireframe: false,
    shadows: false,
    full_walk: false,
    reflection: true,
};

fn settings(method: Method, planes: u32) -> Settings {
    Settings {
        method,
        planes,
        fitted: None,
        size: [64, 64],
        texture_size: 512,
        water_grid: 64,
    }
}

/// A floor 1 m under flat 2 m x 2 m water, seen from straight above, with `extra`
/// objects (TOML), reading OBJ files from `dir`; the sun from `light`.
fn scene_with(dir: &Path, light: [f32; 3], extra: &str) -> Scene {
    let text = format!(
        r#"
[camera]
eye = [0.0, 6.0, 0.0]
target = [0.0, -1.0, 0.0]
fov_y_deg = 40.0

[light]
direction = {light:?}
irradiance = 1.0
ambient = 0.1

[water]
size = [2.0, 2.0]
eta = 1.333
absorption = 0.0
fresnel = false

[[objects]]
name = "floor"
shape = {{ kind = "plane", size = [8.0, 8.0] }}
position = [0.0, -1.0, 0.0]
albedo = [0.8, 0.8, 0.8]
{extra}
"#
    );
    Scene::from_toml(&text, dir, "shadow test scene").expect("test scene parses")
}

/// A square plate 0.6 m wide centred 0.5 m over the floor, tilted `tilt_deg` about x,
/// as an OBJ in `dir`; its corners.
fn plate(dir: &Path, tilt_deg: f32) -> [Vec3; 4] {
    let (s, c) = tilt_deg.to_radians().sin_cos();
    let corners = [(-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3)]
        .map(|(x, z): (f32, f32)| Vec3::new(x, -0.5 + z * s, z * c));
    let mut obj = String::new();
    for p in corners {
        obj += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    // Facing up (counter-clockwise seen from above).
    obj += "f 1 4 3\nf 1 3 2\n";
    std::fs::write(dir.join("plate.obj"), obj).expect("plate OBJ written");
    corners
}

const PLATE: &str = r#"
[[objects]]
name = "plate"
shape = { kind = "obj", path = "plate.obj" }
albedo = [0.5, 0.5, 0.5]
"#;

/// Whether point `p` lies inside convex polygon `poly` (in x, z, either winding), and
/// its distance to the polygon's outline.
fn inside_and_distance(p: Vec3, poly: &[Vec3]) -> (bool, f32) {
    let q = p.with_y(0.0);
    let (mut left, mut right) = (true, true);
    let mut distance = f32::INFINITY;
    for i in 0..poly.len() {
        let (a, b) = (poly[i].with_y(0.0), poly[(i + 1) % poly.len()].with_y(0.0));
        let edge = b - a;
        let side = edge.cross(q - a).y;
        left &= side >= 0.0;
        right &= side <= 0.0;
        let u = ((q - a).dot(edge) / edge.length_squared()).clamp(0.0, 1.0);
        distance = distance.min((a + u * edge - q).length());
    }
    (left || right, distance)
}

fn check_plate(method: Method, tilt_deg: f32) {
    let dir = tempfile::tempdir().expect("temporary folder");
    let corners = plate(dir.path(), tilt_deg);
    let light = [0.3, -1.0, 0.2];
    let scene = scene_with(dir.path(), light, PLATE);
    let ctx = common::context();
    let settings = settings(method, 4);
    let lit = common::render(&ctx, &scene, settings, 0.0);
    let paper = common::render_with(&ctx, &scene, settings, 0.0, NO_SHADOWS);
    let t = optics::mean_transmitted(scene.light_dir(), scene.desc.water.eta);
    let analytic = scene.light_dir().y.abs() / t.y.abs();
    // The shadow's outline: the plate's corners along t down to the floor.
    let outline: Vec<Vec3> = corners
        .iter()
        .map(|c| *c + t * ((-1.0 - c.y) / t.y))
        .collect();
    let (on, off) = (common::map(&lit, "floor"), common::map(&paper, "floor"));
    let frame = lit.inputs.frames[0];
    let n = on.size as usize;
    let texel = frame.extent.x / n as f32;
    let (mut shadowed, mut outside, mut bad) = (0, 0, Vec::new());
    for j in 0..n {
        for i in 0..n {
            let k = j * n + i;
            if on.depth[k] >= 1.0 {
                continue;
            }
            let x = frame.to_world(Vec3::new(
                (i as f32 + 0.5) / n as f32,
                (j as f32 + 0.5) / n as f32,
                on.depth[k],
            ));
            let (inside, distance) = inside_and_distance(x, &outline);
            if distance < 2.0 * texel {
                continue;
            }
            let (c, expected) = (on.caustic[k][0], off.caustic[k][0]);
            if inside {
                shadowed += 1;
                if c != 0.0 {
                    bad.push(format!("({i}, {j}) in the shadow: I_c {c}"));
                }
            } else {
                if expected > 0.5 * analytic {
                    outside += 1;
                    if ((expected - analytic) / analytic).abs() > 0.01 {
                        bad.push(format!(
                            "({i}, {j}) without shadows: I_c {expected}, analytic {analytic}"
                        ));
                    }
                }
                if (c - expected).abs() > 1e-4 * expected.max(1e-3) {
                    bad.push(format!(
                        "({i}, {j}) outside the shadow: I_c {c}, without shadows {expected}"
                    ));
                }
            }
        }
    }
    println!(
        "{method}, plate tilted {tilt_deg} degrees: {shadowed} texels in its shadow, {outside} lit outside, {} wrong",
        bad.len()
    );
    assert!(
        shadowed > 500,
        "the plate's shadow holds only {shadowed} texels"
    );
    assert!(
        outside > 10_000,
        "only {outside} lit texels outside the shadow"
    );
    assert!(
        bad.is_empty(),
        "{} texels wrong, first: {:?}",
        bad.len(),
        &bad[..bad.len().min(5)]
    );
}

#[test]
fn a_level_plate_shadows_the_floor() {
    check_plate(Method::Planes, 0.0);
    check_plate(Method::ImageSpace, 0.0);
}

#[test]
fn a_tilted_plate_shadows_the_floor() {
    check_plate(Method::Planes, 35.0);
    check_plate(Method::ImageSpace, 35.0);
}

#[test]
fn nothing_in_the_way_changes_nothing() {
    for (waves, what) in [
        ("", "flat water"),
        (common::FOCUSING_WAVES, "focusing waves"),
    ] {
        let scene = common::floor_scene(waves, 0.1);
        let ctx = common::context();
        for method in [Method::Planes, Method::ImageSpace] {
            let s = settings(method, 4);
            let on = common::render(&ctx, &scene, s, 0.7);
            let off = common::render_with(&ctx, &scene, s, 0.7, NO_SHADOWS);
            let (a, b) = (common::map(&on, "floor"), common::map(&off, "floor"));
            let worst = a
                .caustic
                .iter()
                .zip(&b.caustic)
                .map(|(x, y)| (x[0] - y[0]).abs() / y[0].abs().max(1e-3))
                .fold(0.0f32, f32::max);
            println!("{method}, {what}: worst relative change {worst:.2e}");
            assert!(
                worst < 1e-5,
                "{method}, {what}: shadows changed a floor with nothing above it by {worst}"
            );
        }
    }
}

/// Four walls 0.3 m high around the water's edge, above the water only.
fn rim(dir: &Path) {
    let mut obj = String::new();
    let walls = [
        [(-1.0, -1.0), (1.0, -1.0)],
        [(1.0, -1.0), (1.0, 1.0)],
        [(1.0, 1.0), (-1.0, 1.0)],
        [(-1.0, 1.0), (-1.0, -1.0)],
    ];
    for (w, [(x0, z0), (x1, z1)]) in walls.iter().enumerate() {
        for (x, y, z) in [(x0, 0.0, z0), (x1, 0.0, z1), (x1, 0.3, z1), (x0, 0.3, z0)] {
            obj += &format!("v {x} {y} {z}\n");
        }
        let b = 4 * w + 1;
        obj += &format!("f {} {} {}\nf {} {} {}\n", b, b + 1, b + 2, b, b + 2, b + 3);
    }
    std::fs::write(dir.join("rim.obj"), obj).expect("rim OBJ written");
}

#[test]
fn the_rim_shadows_the_water() {
    let dir = tempfile::tempdir().expect("temporary folder");
    rim(dir.path());
    let extra = r#"
[[objects]]
name = "rim"
shape = { kind = "obj", path = "rim.obj" }
albedo = [0.6, 0.6, 0.6]
"#;
    // The sun 31 degrees above the horizon: the rim's shadow on the water is 0.5 m wide.
    let scene = scene_with(dir.path(), [1.0, -0.6, 0.2], extra);
    let settings = Settings {
        texture_size: 1024,
        water_grid: 128,
        ..settings(Method::Planes, 1)
    };
    let config = reference::Config {
        photons: 1_000_000,
        seed: 3,
        radius: None,
        image: false,
        reflection: true,
    };
    let truth = reference::render(&scene, &settings, 0.0, &config, false).expect("reference");
    let expected = truth.flux.emitted - truth.flux.shadowed_above_water;
    let share = truth.flux.shadowed_above_water / truth.flux.emitted;
    let ctx = common::context();
    for method in [Method::Planes, Method::ImageSpace] {
        let frame = common::render(&ctx, &scene, Settings { method, ..settings }, 0.0);
        let m = common::map(&frame, "floor");
        let area = frame.inputs.frames[0].texel_area([m.size, m.size]) as f64;
        let landed = m.caustic.iter().map(|c| c[1] as f64).sum::<f64>() * area;
        let error = landed / expected - 1.0;
        println!(
            "{method}: floor flux {landed:.5}, reference through unshadowed water {expected:.5} ({:.1}% shadowed): {error:+.4}",
            100.0 * share
        );
        assert!(share > 0.15, "the rim shadows only {share} of the water");
        assert!(
            error.abs() < 0.01,
            "{method}: the floor takes in {landed}, the reference's unshadowed water {expected}"
        );
    }
}

#[test]
fn the_default_scene_lands_the_reference_flux() {
    let scene = Scene::default_scene().expect("default scene");
    let base = Settings::default();
    let config = reference::Config {
        photons: 2_000_000,
        seed: 5,
        radius: None,
        image: false,
        reflection: true,
    };
    let truth = reference::render(&scene, &base, 1.0, &config, false).expect("reference");
    let ctx = common::context();
    let mut failures = Vec::new();
    for method in [Method::Planes, Method::ImageSpace] {
        for planes in [16, 50] {
            let settings = Settings {
                method,
                planes,
                ..base
            };
            let gpu = accuracy::render_gpu(&ctx, &scene, settings, 1.0).expect("GPU frame");
            let (_, objects, _) = accuracy::compare(&gpu, &truth, None, 8);
            for (name, e) in objects {
                println!(
                    "{method}, {planes} planes, {name}: landed flux {:+.4}",
                    e.flux_error
                );
                let bound = match (name.as_str(), method) {
                    ("pool", _) => 0.02,
                    (_, Method::Planes) => 0.04,
                    _ => 0.10,
                };
                if e.flux_error.abs() > bound {
                    failures.push(format!("{method} {planes} {name}: {:+.4}", e.flux_error));
                }
            }
        }
    }
    common::assert_no_validation_errors(&ctx);
    assert!(
        failures.is_empty(),
        "landed flux off the reference's: {failures:?}"
    );
}
