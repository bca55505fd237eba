//! The edges of the method and of the device: buffers split to fit the device's limits
//! give the same caustic map, a scene with nothing under the water renders cleanly, at
//! a grazing sun the water takes in no more light than the sun delivers, and a grazing
//! eye sees the water mesh's first crest.

mod common;

use caustics::optics;
use caustics::output;
use caustics::passes::{FrameInputs, Method, PlaneChoice, Planes, Settings, Toggles};
use caustics::scene::Scene;
use glam::{DVec2, DVec3, Vec3};

fn settings(method: Method, planes: u32) -> Settings {
    Settings {
        method,
        planes,
        fitted: None,
        size: [96, 96],
        texture_size: 256,
        water_grid: 64,
    }
}

/// Relative L1 difference of two maps' `I_c` and flux channels.
fn relative_l1(a: &[[f32; 2]], b: &[[f32; 2]]) -> f64 {
    let diff: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| ((x[0] - y[0]).abs() + (x[1] - y[1]).abs()) as f64)
        .sum();
    let total: f64 = a.iter().map(|x| (x[0].abs() + x[1].abs()) as f64).sum();
    diff / total.max(f64::MIN_POSITIVE)
}

/// A device whose storage buffers are small: the planes method lists its beams a few
/// planes at a time, image-space caustic mapping marches one object at a time (also at
/// fitted planes' depths, chosen once for all objects). The caustic maps are those of
/// one batch, up to the order of the additions (1e-5).
#[test]
fn buffers_split_into_batches_draw_the_same_caustic_maps() {
    let whole = common::context();
    let mut small = common::context();
    let scene = common::default_with_waves(common::WAVY);
    let objects = scene.objects.len() as u64;
    let triangles = 2 * 63u64 * 63;
    let even = Planes::Even(16);
    for (method, planes, limit) in [
        // Three planes of beam lists for every object (two 4-byte entries a triangle):
        // 16 planes in six batches.
        (Method::Planes, even, 3 * objects * triangles * 2 * 4),
        // One object's hits (a hit and a normal per water vertex).
        (Method::ImageSpace, even, 64 * 64 * 32),
        (Method::ImageSpace, Planes::Auto, 64 * 64 * 32),
    ] {
        small.info.limits.max_storage_buffer_range = limit;
        let s = settings(method, 16).with_planes(planes, PlaneChoice::default());
        let method = format!("{method} {}", s.planes_label());
        let plan = caustics::passes::caustic_map::plan_buffers(&small.info.limits, 2, &s).unwrap();
        assert!(
            plan.planes_per_batch < 16 || plan.objects_per_batch < 2,
            "{method}: the limit must split the work ({plan:?})"
        );
        let a = common::render(&whole, &scene, s, 1.3);
        let b = common::render(&small, &scene, s, 1.3);
        for (ma, mb) in a.maps.iter().zip(&b.maps) {
            let d = relative_l1(&ma.caustic, &mb.caustic);
            println!("{method}, {}: {plan:?}, relative L1 {d:.2e}", ma.name);
            assert!(d < 1e-5, "{method}, {}: maps differ by {d}", ma.name);
        }
        assert_eq!(a.image, b.image, "{method}: the frames differ");
    }
}

/// Only the water and the sky: nothing to texture, every per-object descriptor bound to
/// a placeholder, no validation error, and the water's deep colour on screen.
#[test]
fn a_scene_with_nothing_under_the_water_renders_cleanly() {
    let ctx = common::context();
    let text = caustics::scene::DEFAULT_SCENE;
    let scene = common::scene(&text[..text.find("[[objects]]").unwrap()]);
    assert!(scene.objects.is_empty());
    let fitted =
        Method::ALL.map(|m| settings(m, 4).with_planes(Planes::Auto, PlaneChoice::default()));
    for s in Method::ALL
        .map(|m| settings(m, 4))
        .into_iter()
        .chain(fitted)
    {
        let method = format!("{} {}", s.method, s.planes_label());
        let frame = common::render(&ctx, &scene, s, 1.0);
        assert!(frame.maps.is_empty());
        let lit = frame
            .image
            .pixels()
            .filter(|p| p.0[..3] != [0, 0, 0])
            .count();
        assert!(
            lit > frame.image.pixels().len() / 2,
            "{method}: the frame is empty"
        );
    }
}

/// The default floor under steep waves with the sun 5 degrees above the horizon.
fn grazing_scene() -> Scene {
    let elevation = 5f32.to_radians();
    let mut desc = common::floor_scene(common::WAVY, 0.0).desc;
    desc.light.direction = [elevation.cos(), -elevation.sin(), 0.0];
    Scene::from_desc(desc, std::path::Path::new(".")).unwrap()
}

/// At a grazing sun the sunlit sides of the waves, less the troughs behind crests, take
/// in what the sun delivers to the water's opening, `E0 |L.y| A` (weighting both sides
/// of every triangle by `|n . L|`, without crest shadows, made it 1.28 times as much).
/// One frame differs from it by the light its edges catch or give away: where the water
/// stands higher at the sunward edge than at the far one, it intercepts the sunlight
/// through that step, `E0 cos(5 deg) x 2 m x dh`, up to about 2% for these waves'
/// few-millimetre edge heights; so a frame stays within 3%, and the mean over 24 frames
/// across the waves' periods within 1%. The GPU's floor map holds the entering flux.
#[test]
fn the_water_never_takes_in_more_light_than_the_sun_delivers() {
    let ctx = common::context();
    let scene = grazing_scene();
    let area = scene.desc.water.size[0] * scene.desc.water.size[1];
    let delivered = (scene.light_dir().y.abs() * area) as f64;
    let mut mean = 0.0;
    for i in 0..24 {
        let time = i as f32 * 0.1;
        let inputs = FrameInputs::new(&scene, &settings(Method::Planes, 1), time);
        let entering = common::entering_flux(&scene, &inputs);
        let shadowed = inputs.sunlit.iter().filter(|l| **l == 0.0).count();
        let ratio = entering / delivered;
        mean += ratio / 24.0;
        // The weighting before: both sides of every triangle by |n . L|, no shadows.
        let water = &inputs.water;
        let both_sides: f64 = water
            .indices
            .chunks_exact(3)
            .map(|t| {
                let p = [0, 1, 2].map(|i| water.positions[t[i] as usize]);
                0.5 * (p[1] - p[0])
                    .cross(p[2] - p[0])
                    .dot(scene.light_dir())
                    .abs() as f64
            })
            .sum();
        println!(
            "t = {time:.1}: entering / delivered {ratio:.4} (both sides, no shadows: {:.4}), {shadowed} vertices in crest shadow",
            both_sides / delivered
        );
        assert!(shadowed > 0, "the crests must shadow some troughs");
        assert!(
            (ratio - 1.0).abs() < 0.03,
            "t = {time}: the water takes in {entering}, the sun delivers {delivered}"
        );
        if i % 8 != 0 {
            continue;
        }
        for method in Method::ALL {
            let frame = common::render(&ctx, &scene, settings(method, 1), time);
            let m = common::map(&frame, "floor");
            let texel = frame.inputs.frames[0].texel_area([m.size, m.size]) as f64;
            let landed = m.caustic.iter().map(|c| c[1] as f64).sum::<f64>() * texel;
            println!(
                "  {method}: the floor's map holds {:.4} of it",
                landed / entering
            );
            assert!(
                landed <= entering * 1.01,
                "{method}: the floor holds {landed}, more than the {entering} entering"
            );
        }
    }
    println!("mean entering / delivered {mean:.4}");
    assert!((mean - 1.0).abs() < 0.01, "mean {mean}");
}

/// Under flat water every beam is the same parallel light, so the caustic maps cannot
/// depend on how finely the water is cut into beams. Reference planes across the pool's
/// walls meet the big beams of a coarse grid partly above the water: clipped there
/// (rather than dropped), the two triangles of a 2 x 2 grid light the pool as 63^2 x 2
/// do, texel for texel: the relative L1 difference is 4e-5 (float rounding where the
/// cuts fall), asserted under 1e-3. Dropped, they lit almost nothing.
#[test]
fn beams_partly_above_the_water_are_clipped_not_dropped() {
    let ctx = common::context();
    // No absorption: the rasteriser interpolates e^{-K s} linearly across a beam, which
    // over a beam 2 m wide is an error of its own.
    let mut desc = common::default_with_waves("").desc;
    desc.water.absorption = [0.0; 3];
    let scene = Scene::from_desc(desc, std::path::Path::new(".")).unwrap();
    let s = settings(Method::Planes, 16);
    // Without shadows: a water triangle's share of sunlight is one number, so the 2 x 2
    // grid spreads the rim's shadow over each whole triangle's beam (its flux is still
    // within 0.5% of the fine grid's), where the fine grid keeps it in a strip.
    let paper = caustics::passes::Toggles {
        shadows: false,
        ..Default::default()
    };
    let fine = common::render_with(&ctx, &scene, s, 0.0, paper);
    let coarse = common::render_with(&ctx, &scene, Settings { water_grid: 2, ..s }, 0.0, paper);
    for (a, b) in fine.maps.iter().zip(&coarse.maps) {
        let flux =
            |m: &caustics::output::ObjectMaps| m.caustic.iter().map(|c| c[1] as f64).sum::<f64>();
        let d = relative_l1(&a.caustic, &b.caustic);
        println!(
            "{}: flux {:.4} (grid 64) and {:.4} (grid 2), relative L1 {d:.2e}",
            a.name,
            flux(a),
            flux(b)
        );
        assert!(d < 1e-3, "{}: the 2 x 2 grid's map differs by {d}", a.name);
    }
}

/// A plate lying exactly at the level of flat water, or half a millimetre under it: seen
/// through the water over its whole footprint. At the water level it fought the water
/// surface for the same depth (speckles); half a millimetre down, the eye ray's march
/// skipped the slabs whose plane lay above the water, and the floor showed through in
/// bands. The pixels well inside the plate's outline on screen are the plate's red, all
/// but at most two of 225 samples.
#[test]
fn a_plate_at_the_water_level_is_seen_whole() {
    let ctx = common::context();
    for depth in [0.0f32, 0.0005] {
        // The default pool under flat water, without the teapot.
        let mut text = caustics::scene::DEFAULT_SCENE.to_string();
        let teapot = text.find("name = \"teapot\"").unwrap();
        let header = text[..teapot].rfind("[[objects]]").unwrap();
        text.truncate(header);
        let waves = text.find("[[water.waves]]").unwrap();
        let objects = text.find("[[objects]]").unwrap();
        text.replace_range(waves..objects, "");
        text += &format!(
            "\n[[objects]]\nname = \"plate\"\nshape = {{ kind = \"plane\", size = [1.0, 1.0] }}\nposition = [0.5, {}, 0.5]\nalbedo = [0.9, 0.2, 0.2]\n",
            -depth
        );
        let scene = common::scene(&text);
        let s = Settings {
            size: [160, 160],
            ..settings(Method::Planes, 16)
        };
        let frame = common::render(&ctx, &scene, s, 0.0);
        let camera = scene.camera(160, 160);
        let to_screen = |x: f32, z: f32| {
            let c = camera.proj * camera.view * glam::Vec4::new(x, -depth, z, 1.0);
            glam::Vec2::new(c.x / c.w * 0.5 + 0.5, c.y / c.w * 0.5 + 0.5) * 160.0
        };
        // The outline shrunk to 60% about its centre: refraction moves the plate on
        // screen by less than that margin, this close to the surface.
        let (mut inside, mut red) = (0, 0);
        for j in 0..15 {
            for i in 0..15 {
                let (u, v) = (i as f32 / 14.0 - 0.5, j as f32 / 14.0 - 0.5);
                let p = to_screen(0.5 + 0.6 * u, 0.5 + 0.6 * v);
                let px = frame.image.get_pixel(p.x as u32, p.y as u32);
                inside += 1;
                red += usize::from(px[0] as i32 > px[1] as i32 + 20);
            }
        }
        println!("plate {depth} m under the water: {red} of {inside} samples red");
        // One sample may fall where a slab boundary meets the plate's edge of a texel.
        assert!(
            red + 2 >= inside,
            "plate {depth} m down: {red} of {inside} samples show the plate"
        );
    }
}

/// Water only, under steep crossing waves (crests 9 cm high, 0.5 m apart), seen from
/// `eye`, low above it, looking across: eye rays cross many of the grid's cells before
/// they meet it, and crests hide the troughs behind them.
fn grazing_eye_scene(eye: [f32; 3]) -> Scene {
    common::scene(&format!(
        r#"
[camera]
eye = {eye:?}
target = [0.0, 0.0, -1.0]
fov_y_deg = 40.0

[light]
direction = [0.3, -1.0, 0.2]

[water]
size = [2.0, 2.0]
fresnel = true

[[water.waves]]
amplitude = 0.05
wavelength = 0.5
direction = [0.2, 1.0]

[[water.waves]]
amplitude = 0.04
wavelength = 0.37
direction = [1.0, -0.3]
"#
    ))
}

/// Distance along `d` from `e` to triangle `t`, if the ray meets it; the barycentric
/// weights of its second and third corners.
fn ray_triangle(e: DVec3, d: DVec3, t: [DVec3; 3]) -> Option<(f64, f64, f64)> {
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let h = d.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-18 {
        return None;
    }
    let q = e - t[0];
    let u = q.dot(h) / det;
    let c = q.cross(e1);
    let v = d.dot(c) / det;
    let s = e2.dot(c) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && s >= 0.0).then_some((s, u, v))
}

/// The camera pass's water surface is the water mesh's: rasterised, its position and
/// normal interpolated at each pixel's centre. With nothing under the water and no
/// reflection, a pixel's colour says where its eye ray first meets the mesh: the water's
/// colour mixed with the sky's by Fresnel's reflectance at the interpolated normal
/// there, or the clear colour where it misses. Against the same rays met with every
/// triangle on the CPU, from a grazing eye over steep waves, every pixel agrees to
/// 2/255 but those whose ray passes within rounding of a crest's outline or the water's
/// edge (at most one in 500; measured: none of 12 288 from each eye below).
///
/// The refraction is drawn over the faces of the water's box that face the eye, or over
/// the whole frame where the eye is inside that box or the box reaches behind the near
/// plane. Three eyes take those paths: beyond the water's edge (the faces), over the
/// water with the box reaching behind it (the whole frame), and below the crests'
/// height, inside the box (the whole frame; drawn over the faces instead, 7 285 of its
/// pixels went wrong).
#[test]
fn a_grazing_eye_sees_the_water_mesh_s_first_crest() {
    for eye in [[0.0, 0.3, 1.4], [0.0, 0.3, 0.9], [0.0, 0.06, 0.9]] {
        eye_rays_meet_the_water_mesh(eye);
    }
}

fn eye_rays_meet_the_water_mesh(eye: [f32; 3]) {
    let scene = grazing_eye_scene(eye);
    let settings = Settings {
        size: [128, 96],
        water_grid: 48,
        ..settings(Method::Planes, 1)
    };
    let toggles = Toggles {
        reflection: false,
        ..Toggles::default()
    };
    let frame = common::render_with(&common::context(), &scene, settings, 0.5, toggles);
    let [w, h] = settings.size;
    let camera = scene.camera(w, h);
    let inverse = (camera.proj * camera.view).as_dmat4().inverse();
    let mesh = &frame.inputs.water;
    let triangles: Vec<[u32; 3]> = mesh.indices.chunks(3).map(|t| [t[0], t[1], t[2]]).collect();
    let d = &scene.desc;
    let (deep, sky) = (
        Vec3::from(d.water.deep),
        Vec3::from(d.light.sky) * d.light.irradiance,
    );
    let (mut water, mut wrong, mut worst) = (0, 0, 0u8);
    let mut clear = None;
    for (x, y, pixel) in frame.image.enumerate_pixels() {
        let ndc = DVec2::new(
            2.0 * (x as f64 + 0.5) / w as f64 - 1.0,
            2.0 * (y as f64 + 0.5) / h as f64 - 1.0,
        );
        let near = inverse.project_point3(ndc.extend(0.0));
        let dir = inverse.project_point3(ndc.extend(1.0)) - near;
        let p = |i: u32| mesh.positions[i as usize].as_dvec3();
        let first = triangles
            .iter()
            .filter_map(|t| ray_triangle(near, dir, t.map(p)).map(|hit| (hit, t)))
            .min_by(|a, b| a.0.0.total_cmp(&b.0.0));
        let Some(((s, u, v), t)) = first else {
            // Missed: the clear colour, the same at every such pixel.
            if *clear.get_or_insert(pixel.0) != pixel.0 {
                wrong += 1;
            }
            continue;
        };
        water += 1;
        let n = t.map(|i| mesh.normals[i as usize].as_dvec3());
        let normal = ((1.0 - u - v) * n[0] + u * n[1] + v * n[2]).normalize();
        let i = (near + s * dir - camera.eye.as_dvec3()).normalize();
        let r = optics::fresnel_reflectance(normal.dot(i).abs() as f32, d.water.eta);
        let expected = output::srgb_image(1, 1, &[deep.lerp(sky, r)])
            .get_pixel(0, 0)
            .0;
        let off = (0..3)
            .map(|c| pixel.0[c].abs_diff(expected[c]))
            .max()
            .unwrap();
        if off > 2 {
            wrong += 1;
        }
        worst = worst.max(off);
    }
    let pixels = (w * h) as usize;
    println!(
        "eye {eye:?}: {water} of {pixels} pixels see water; {wrong} differ from the CPU's rays (worst water pixel {worst}/255)"
    );
    assert!(
        water > pixels / 3 && water < pixels,
        "eye {eye:?}: {water} of {pixels} pixels see water"
    );
    assert!(
        wrong <= pixels / 500,
        "eye {eye:?}: {wrong} pixels differ from the mesh the CPU's rays meet"
    );
}

/// Scene coordinates reach 1000 m. From an eye about 700 m from a 4 m pool, its
/// water fills a few hundred pixels of a narrow view: the far plane reaches past the
/// scene (Scene::far_plane), where a fixed 100 m left the frame empty.
#[test]
fn a_camera_hundreds_of_metres_away_sees_the_water() {
    let scene = common::scene(
        r#"
[camera]
eye = [400.0, 300.0, 500.0]
target = [0.0, 0.0, 0.0]
fov_y_deg = 2.0

[light]
direction = [0.35, -1.0, 0.3]

[water]
size = [4.0, 4.0]

[[water.waves]]
amplitude = 0.02
wavelength = 0.6
direction = [1.0, 0.2]
"#,
    );
    let settings = Settings {
        size: [128, 128],
        water_grid: 24,
        ..settings(Method::Planes, 1)
    };
    let frame = common::render(&common::context(), &scene, settings, 0.5);
    let background = frame.image.get_pixel(0, 0).0;
    let water = frame.image.pixels().filter(|p| p.0 != background).count();
    println!("{water} of {} pixels see the water", 128 * 128);
    // The pool is about 21 pixels across at this distance, foreshortened to about 9.
    assert!(
        (50..1000).contains(&water),
        "{water} pixels differ from the background"
    );
}
