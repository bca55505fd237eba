//! `export --format mitsuba`: scene.xml, read back as XML, names files that are there
//! (the OBJ files the plain export writes, byte for byte), and every number in it is
//! the plain export's `frame.json` of the same frame; `tools/render_mitsuba.py` says
//! clearly when Mitsuba is not installed.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn caustics(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_caustics"))
        .args(args)
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("mitsuba")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Exports the frame both ways; the Mitsuba folder, its scene.xml and `frame.json`.
fn export_both(name: &str, args: &[&str]) -> (PathBuf, PathBuf, String, serde_json::Value) {
    let dir = temp_dir(name);
    let (xml_dir, json_dir) = (dir.join("mitsuba"), dir.join("plain"));
    for (out, format) in [(&xml_dir, "mitsuba"), (&json_dir, "obj")] {
        let mut all = vec!["export", "--format", format, "--out", out.to_str().unwrap()];
        all.extend(args);
        caustics(&all);
    }
    let xml = std::fs::read_to_string(xml_dir.join("scene.xml")).unwrap();
    let json = std::fs::read_to_string(json_dir.join("frame.json")).unwrap();
    (xml_dir, json_dir, xml, serde_json::from_str(&json).unwrap())
}

/// The numbers of a Mitsuba value: "x, y, z" or one number.
fn numbers(text: &str) -> Vec<f64> {
    text.split([',', ' '])
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse()
                .unwrap_or_else(|_| panic!("not a number: {text:?}"))
        })
        .collect()
}

fn json_numbers(v: &serde_json::Value) -> Vec<f64> {
    match v {
        serde_json::Value::Array(a) => a.iter().map(|x| x.as_f64().unwrap()).collect(),
        x => vec![x.as_f64().unwrap_or_else(|| panic!("not a number: {x}"))],
    }
}

fn assert_close(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}: {got:?} against {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= 1e-6 * w.abs().max(1.0),
            "{what}: {got:?} against {want:?}"
        );
    }
}

type Node<'a, 'i> = roxmltree::Node<'a, 'i>;

/// The element children of `node` named `tag` whose `attr` is `value`.
fn children<'a, 'i>(node: Node<'a, 'i>, tag: &str, attr: (&str, &str)) -> Vec<Node<'a, 'i>> {
    node.children()
        .filter(|c| c.has_tag_name(tag) && c.attribute(attr.0) == Some(attr.1))
        .collect()
}

/// The one child `<tag name="name" value=".."/>`'s value.
fn property<'a>(node: Node<'a, '_>, tag: &str, name: &str) -> &'a str {
    let found = children(node, tag, ("name", name));
    assert_eq!(found.len(), 1, "<{tag} name=\"{name}\"> in {node:?}");
    found[0].attribute("value").expect("a value")
}

fn one<'a, 'i>(node: Node<'a, 'i>, tag: &str, kind: &str) -> Node<'a, 'i> {
    let found = children(node, tag, ("type", kind));
    assert_eq!(found.len(), 1, "one <{tag} type=\"{kind}\">");
    found[0]
}

/// The shape whose OBJ file is `file`.
fn shape_of<'a, 'i>(scene: Node<'a, 'i>, file: &str) -> Node<'a, 'i> {
    let shapes: Vec<_> = children(scene, "shape", ("type", "obj"))
        .into_iter()
        .filter(|s| property(*s, "string", "filename") == file)
        .collect();
    assert_eq!(shapes.len(), 1, "one shape for {file}");
    shapes[0]
}

/// Vertices, normals and triangles.
type Triangles = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<[usize; 3]>);

/// The vertices, normals and triangles of an OBJ file `export` wrote.
fn read_obj(path: &Path) -> Triangles {
    let (models, _) = tobj::load_obj(path, &tobj::GPU_LOAD_OPTIONS).unwrap();
    let m = &models[0].mesh;
    let triple = |v: &[f32]| -> Vec<[f64; 3]> {
        v.chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]].map(f64::from))
            .collect()
    };
    let faces = m
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]].map(|i| i as usize))
        .collect();
    (triple(&m.positions), triple(&m.normals), faces)
}

#[test]
fn the_mitsuba_scene_is_the_frame_of_the_plain_export() {
    let args = ["-t", "2.5", "--size", "96x64", "--water-grid", "20"];
    let (xml_dir, json_dir, xml, json) = export_both("default", &args);
    let doc = roxmltree::Document::parse(&xml).expect("scene.xml is well-formed XML");
    let scene = doc.root_element();
    assert!(scene.has_tag_name("scene"));
    assert_eq!(scene.attribute("version"), Some("3.0.0"));

    // Every file it names is there, and is the plain export's OBJ file byte for byte.
    let mut named = vec!["scene.xml".to_string()];
    for s in scene
        .descendants()
        .filter(|n| n.has_tag_name("string") && n.attribute("name") == Some("filename"))
    {
        let file = s.attribute("value").unwrap();
        let mine = std::fs::read(xml_dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(mine, std::fs::read(json_dir.join(file)).unwrap(), "{file}");
        named.push(file.to_string());
    }
    named.sort();
    assert_eq!(
        common::tree(&xml_dir),
        named,
        "files written and named differ"
    );
    assert_eq!(
        named.len(),
        1 + 1 + json["objects"].as_array().unwrap().len()
    );

    // The water: a dielectric from air (1) into water (eta), absorbing inside (K > 0).
    let k = json_numbers(&json["absorption"]);
    assert!(k.iter().all(|k| *k > 0.0), "the default scene absorbs");
    let water = shape_of(scene, json["water"]["obj"].as_str().unwrap());
    let dielectric = one(water, "bsdf", "dielectric");
    let eta = json_numbers(&json["eta"]);
    assert_close(
        "int_ior",
        &numbers(property(dielectric, "float", "int_ior")),
        &eta,
    );
    assert_close(
        "ext_ior",
        &numbers(property(dielectric, "float", "ext_ior")),
        &[1.0],
    );
    let interior = children(water, "ref", ("name", "interior"));
    assert_eq!(interior.len(), 1, "the water's interior medium");
    let id = interior[0].attribute("id").unwrap();
    let medium = one(scene, "medium", "homogeneous");
    assert_eq!(medium.attribute("id"), Some(id));
    let sigma_t = numbers(property(medium, "rgb", "sigma_t"));
    assert_close("sigma_t", &sigma_t, &k);
    assert_close(
        "albedo",
        &numbers(property(medium, "rgb", "albedo")),
        &[0.0; 3],
    );
    // The medium is inside, where the normals do not point: the triangles' winding
    // agrees with the normals (up), as Mitsuba takes the outside from the winding.
    let (positions, normals, faces) = read_obj(&xml_dir.join("water.obj"));
    assert_eq!(faces.len(), 2 * 19 * 19);
    for f in &faces {
        let [a, b, c] = f.map(|i| positions[i]);
        let (u, v) = (
            [0, 1, 2].map(|i| b[i] - a[i]),
            [0, 1, 2].map(|i| c[i] - a[i]),
        );
        let cross_y = u[2] * v[0] - u[0] * v[2];
        let normal_y: f64 = f.iter().map(|&i| normals[i][1]).sum();
        assert!(
            cross_y > 0.0 && normal_y > 0.0,
            "a water triangle faces down"
        );
    }

    // Every object: a diffuse surface of its albedo, in its OBJ file.
    for o in json["objects"].as_array().unwrap() {
        let shape = shape_of(scene, o["obj"].as_str().unwrap());
        let diffuse = one(one(shape, "bsdf", "twosided"), "bsdf", "diffuse");
        assert_close(
            o["name"].as_str().unwrap(),
            &numbers(property(diffuse, "rgb", "reflectance")),
            &json_numbers(&o["albedo"]),
        );
    }

    // The sun: along the light, E0 on a plane across it; the ambient term.
    let light = &json["light"];
    let e0 = light["irradiance_e0"].as_f64().unwrap();
    let sun = one(scene, "emitter", "directional");
    assert_close(
        "sun direction",
        &numbers(property(sun, "vector", "direction")),
        &json_numbers(&light["direction"]),
    );
    assert_close(
        "irradiance",
        &numbers(property(sun, "rgb", "irradiance")),
        &[e0; 3],
    );
    let ambient = one(scene, "emitter", "constant");
    let sky = light["ambient"].as_f64().unwrap() * e0 / std::f64::consts::PI;
    assert_close(
        "ambient",
        &numbers(property(ambient, "rgb", "radiance")),
        &[sky; 3],
    );

    // The camera: the renderer's eye, target, up and vertical fov; the film its size.
    let camera = &json["camera"];
    let sensor = one(scene, "sensor", "perspective");
    assert_eq!(property(sensor, "string", "fov_axis"), "y");
    assert_close(
        "fov",
        &numbers(property(sensor, "float", "fov")),
        &json_numbers(&camera["fov_y_deg"]),
    );
    let to_world = children(sensor, "transform", ("name", "to_world"));
    assert_eq!(to_world.len(), 1);
    let lookat: Vec<_> = to_world[0]
        .children()
        .filter(|c| c.has_tag_name("lookat"))
        .collect();
    assert_eq!(lookat.len(), 1, "one lookat");
    for (attr, key) in [("origin", "eye"), ("target", "target"), ("up", "up")] {
        let got = numbers(lookat[0].attribute(attr).unwrap());
        assert_close(attr, &got, &json_numbers(&camera[key]));
    }
    let film = one(sensor, "film", "hdrfilm");
    let size = json_numbers(&json["settings"]["size"]);
    assert_eq!(size, [96.0, 64.0]);
    assert_close(
        "width",
        &numbers(property(film, "integer", "width")),
        &size[..1],
    );
    assert_close(
        "height",
        &numbers(property(film, "integer", "height")),
        &size[1..],
    );
    // Sample count and depth come from the scene's defaults.
    for (name, tag) in [("spp", "sensor"), ("max_depth", "integrator")] {
        let defaults = children(scene, "default", ("name", name));
        assert_eq!(defaults.len(), 1, "<default name=\"{name}\">");
        assert!(
            doc.descendants()
                .any(|n| n.attribute("value") == Some(&format!("${name}")) && {
                    n.ancestors().any(|a| a.has_tag_name(tag))
                }),
            "${name} is used in the {tag}"
        );
    }
    assert_eq!(
        one(scene, "integrator", "volpath").tag_name().name(),
        "integrator"
    );
}

/// Clear water exports no medium; a name that needs escaping (as a file name it is
/// letters and underscores) still gives well-formed XML.
#[test]
fn clear_water_has_no_medium_and_odd_names_stay_well_formed() {
    let dir = temp_dir("clear-water");
    let text = caustics::scene::DEFAULT_SCENE
        .replace("absorption = [0.340, 0.0565, 0.00922]", "absorption = 0.0")
        .replace("name = \"teapot\"", "name = \"tea & <pot> \\\"x\\\"\"");
    assert!(text.contains("absorption = 0.0") && text.contains("tea & <pot>"));
    let file = dir.join("clear.toml");
    std::fs::write(&file, text).unwrap();
    let (xml_dir, _, xml, json) = export_both(
        "clear-water-export",
        &["--scene", file.to_str().unwrap(), "--water-grid", "8"],
    );
    assert_eq!(json["absorption"], serde_json::json!([0.0, 0.0, 0.0]));
    let doc = roxmltree::Document::parse(&xml).expect("well-formed");
    let scene = doc.root_element();
    assert!(children(scene, "medium", ("type", "homogeneous")).is_empty());
    let water = shape_of(scene, "water.obj");
    assert!(children(water, "ref", ("name", "interior")).is_empty());
    // After the pool's floor and its four walls.
    let teapot = json["objects"][5]["obj"].as_str().unwrap();
    let stem = caustics::output::file_stem("tea & <pot> \"x\"");
    assert_eq!(teapot, format!("{stem}.obj"));
    shape_of(scene, teapot);
    assert!(xml_dir.join(teapot).is_file());
}

/// Where Mitsuba is not installed (as here), the script says so and exits non-zero;
/// where it is, this prints that the check was skipped.
#[test]
fn the_render_script_says_clearly_when_mitsuba_is_missing() {
    let python = Command::new("python3")
        .args(["-c", "import mitsuba"])
        .output();
    let Ok(probe) = python else {
        println!("no python3: the script's check is not run");
        return;
    };
    if probe.status.success() {
        println!("Mitsuba is installed: the missing-module message is not checked");
        return;
    }
    let dir = temp_dir("script");
    caustics(&[
        "export",
        "--format",
        "mitsuba",
        "--water-grid",
        "4",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/render_mitsuba.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let lines: Vec<_> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(
        lines[0].starts_with("error: cannot import mitsuba"),
        "{stderr}"
    );
    assert!(lines[0].contains("pip install mitsuba"), "{stderr}");
    assert!(!dir.join("mitsuba.png").exists() && !dir.join("mitsuba.exr").exists());
}
