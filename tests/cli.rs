//! The command line as a user meets it: bad input gives one clear line and a non-zero
//! exit, never a panic; good input writes what it says it writes.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::tree;

fn caustics(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_caustics"));
    cmd.args(args).env("RUST_BACKTRACE", "1");
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("the binary runs")
}

/// Fails unless the run failed with exactly one line on stderr starting with "error:"
/// and containing `expected`.
fn assert_clear_error(out: &Output, expected: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "should fail: {stderr}");
    assert!(
        !stderr.contains("panicked") && !stderr.contains("backtrace"),
        "panic: {stderr}"
    );
    let lines: Vec<_> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line expected, got:\n{stderr}");
    assert!(lines[0].starts_with("error:"), "{stderr}");
    assert!(
        lines[0].contains(expected),
        "expected \"{expected}\" in: {stderr}"
    );
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn missing_scene_file() {
    let out = caustics(&["render", "--scene", "/no/such/scene.toml"], &[]);
    assert_clear_error(&out, "cannot read scene file /no/such/scene.toml");
}

#[test]
fn malformed_toml_names_file_and_line() {
    let dir = temp_dir("malformed-toml");
    let path = dir.join("bad.toml");
    std::fs::write(&path, "[camera]\neye = [0.0, 1.0\n").unwrap();
    let out = caustics(&["render", "--scene", path.to_str().unwrap()], &[]);
    assert_clear_error(&out, "line 2");
    let text = caustics::scene::DEFAULT_SCENE.replace("[light]", "[light]\nbrightness = 3.0");
    std::fs::write(&path, text).unwrap();
    let out = caustics(&["render", "--scene", path.to_str().unwrap()], &[]);
    assert_clear_error(&out, "unknown field `brightness`");
}

#[test]
fn malformed_obj() {
    let dir = temp_dir("malformed-obj");
    std::fs::write(dir.join("rock.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    std::fs::write(dir.join("empty.obj"), "# nothing\n").unwrap();
    for (file, expected) in [
        ("rock.obj", "rock.obj"),
        ("empty.obj", "no triangles"),
        ("missing.obj", "missing.obj"),
    ] {
        let scene = caustics::scene::DEFAULT_SCENE.replace(
            "shape = { kind = \"teapot\", tessellation = 8 }",
            &format!("shape = {{ kind = \"obj\", path = \"{file}\" }}"),
        );
        let path = dir.join("scene.toml");
        std::fs::write(&path, scene).unwrap();
        let out = caustics(&["render", "--scene", path.to_str().unwrap()], &[]);
        assert_clear_error(&out, expected);
    }
}

#[test]
fn zero_planes() {
    assert_clear_error(&caustics(&["render", "--planes", "0"], &[]), "--planes");
    assert_clear_error(&caustics(&["render", "--planes", "257"], &[]), "--planes");
}

/// `--plane-tolerance` and `--plane-budget` out of range are usage errors (exit 2, one
/// line naming the flag) for every command that takes them, before any work is done.
#[test]
fn bad_plane_tolerances_and_budgets_are_refused() {
    let dir = temp_dir("bad-plane-flags");
    let out_dir = dir.join("out");
    let out = out_dir.to_str().unwrap();
    for command in ["render", "view", "export", "bench", "accuracy"] {
        let mut cases = vec![];
        for bad in ["0", "-1", "nan", "inf"] {
            cases.push((["--plane-tolerance", bad], "positive number of texels"));
        }
        for bad in ["0", "5000"] {
            cases.push((["--plane-budget", bad], "--plane-budget"));
        }
        for (flag, expected) in cases {
            let mut args = vec![command, "-n", "auto"];
            args.extend(flag);
            if command != "view" {
                args.extend(["--out", out]);
            }
            let result = caustics(&args, &[]);
            assert_clear_error(&result, expected);
            assert_clear_error(&result, flag[0]);
            assert_eq!(result.status.code(), Some(2), "{args:?}");
        }
    }
    assert!(tree(&dir).is_empty(), "{:?}", tree(&dir));
}

#[test]
fn unknown_device_lists_the_available_ones() {
    let out = caustics(&["render", "--device", "no-such-gpu"], &[]);
    assert_clear_error(&out, "no Vulkan device matches \"no-such-gpu\"; available:");
}

#[test]
fn no_vulkan_driver() {
    let none = "/nonexistent/icd.json";
    let out = caustics(
        &["render"],
        &[("VK_DRIVER_FILES", none), ("VK_ICD_FILENAMES", none)],
    );
    assert_clear_error(&out, "no Vulkan device found");
}

#[test]
fn render_writes_the_frame_and_every_texture() {
    let dir = temp_dir("render");
    let png = dir.join("frame.png");
    let dump = dir.join("dump");
    let out = caustics(
        &[
            "render",
            "--validate",
            "--size",
            "96x64",
            "--texture-size",
            "64",
            "--water-grid",
            "16",
            "--planes",
            "3",
            "-o",
            png.to_str().unwrap(),
            "--dump",
            dump.to_str().unwrap(),
        ],
        &[],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for pass in [
        "object textures",
        "light visibility",
        "caustic map",
        "reflection",
        "camera pass",
    ] {
        // "  caustic map       12.345 ms": the pass ran and was timed.
        let timed = stdout.lines().any(|l| {
            l.trim_start()
                .strip_prefix(pass)
                .and_then(|rest| rest.trim().strip_suffix(" ms"))
                .is_some_and(|ms| ms.trim().parse::<f64>().is_ok_and(|ms| ms >= 0.0))
        });
        assert!(timed, "no per-pass time of {pass}:\n{stdout}");
    }
    assert!(
        !stdout.contains("not in this frame"),
        "a pass did not run:\n{stdout}"
    );
    // 16 vertices over the default's 4 m put about one cell on its shortest wave.
    assert!(
        stdout.contains(
            "the water grid (16) is too coarse for these waves: --water-grid auto gives 128"
        ),
        "no word of the coarse grid:\n{stdout}"
    );
    assert_eq!(image::open(&png).unwrap().to_rgba8().dimensions(), (96, 64));
    for object in ["pool", "teapot"] {
        for map in ["depth", "diffuse", "caustic", "shaded"] {
            let png = image::open(dump.join(format!("{object}-{map}.png"))).unwrap();
            assert_eq!(png.width(), 64);
            let exr = image::open(dump.join(format!("{object}-{map}.exr")))
                .unwrap()
                .to_rgba32f();
            assert!(exr.pixels().all(|p| p.0.iter().all(|v| v.is_finite())));
        }
    }
    assert_no_temporaries(&dir);
}

/// `--no-shadows`: the paper's model, without the light visibility pass.
#[test]
fn render_without_shadows_writes_the_frame() {
    let dir = temp_dir("render-no-shadows");
    let png = dir.join("frame.png");
    let out = caustics(
        &[
            "render",
            "--no-shadows",
            "--validate",
            "--size",
            "64x48",
            "--texture-size",
            "32",
            "--water-grid",
            "8",
            "--planes",
            "2",
            "-o",
            png.to_str().unwrap(),
        ],
        &[],
    );
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(image::open(&png).unwrap().to_rgba8().dimensions(), (64, 48));
    assert_no_temporaries(&dir);
}

#[test]
fn export_writes_meshes_and_texture_frames() {
    let dir = temp_dir("export");
    let out = caustics(
        &[
            "export",
            "--time",
            "2.5",
            "--water-grid",
            "20",
            "--planes",
            "4",
            "--out",
            dir.to_str().unwrap(),
        ],
        &[],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("frame.json")).unwrap()).unwrap();
    assert_eq!(json["time"], 2.5);
    assert!((json["eta"].as_f64().unwrap() - 1.333).abs() < 1e-6);
    assert!(json["light"]["direction"][1].as_f64().unwrap() < 0.0);
    let objects = json["objects"].as_array().unwrap();
    // The pool's floor and four walls, and the teapot.
    assert_eq!(objects.len(), 6);
    for o in objects {
        let f = &o["texture_frame"];
        for key in ["a", "b", "v", "min", "extent"] {
            assert_eq!(f[key].as_array().unwrap().len(), 3, "{key}");
        }
        assert_eq!(o["plane_depths"].as_array().unwrap().len(), 4);
        let (models, _) = tobj::load_obj(
            dir.join(o["obj"].as_str().unwrap()),
            &tobj::GPU_LOAD_OPTIONS,
        )
        .unwrap();
        assert!(!models[0].mesh.indices.is_empty());
    }
    let (water, _) = tobj::load_obj(dir.join("water.obj"), &tobj::GPU_LOAD_OPTIONS).unwrap();
    assert_eq!(water[0].mesh.positions.len(), 3 * 20 * 20);
    assert_eq!(water[0].mesh.normals.len(), 3 * 20 * 20);
    assert_no_temporaries(&dir);
}

/// Beam lists or ray hits beyond the device's largest storage buffer are split into
/// batches; only one plane's lists or one object's hits that alone exceed it are refused,
/// before anything is made, naming the limit and the flag. Which case that is depends on
/// the device: the test asks the device what the renderer will decide and checks that
/// the binary does just that. One plane's beam lists for eight objects at water grid 2048
/// (512 MiB) are refused on lavapipe (128 MiB) and beyond the renderer's own 512 MiB.
#[test]
fn settings_too_large_for_the_device_are_refused_before_anything_is_made() {
    use caustics::passes::Settings;
    let ctx =
        caustics::vk::Context::new(&caustics::vk::ContextDesc::default()).expect("a Vulkan device");
    let settings = Settings {
        water_grid: 2048,
        ..Settings::default()
    };
    let refused = caustics::passes::caustic_map::plan_buffers(&ctx.info.limits, 8, &settings);
    drop(ctx);
    let Err(reason) = refused else {
        println!(
            "this device holds a plane's beam lists for 8 objects at grid 2048: nothing to refuse"
        );
        return;
    };
    assert!(
        reason.to_string().contains("maxStorageBufferRange"),
        "{reason}"
    );
    let dir = temp_dir("too-large");
    let scene = dir.join("eight.toml");
    let mut text = caustics::scene::DEFAULT_SCENE
        [..caustics::scene::DEFAULT_SCENE.find("[[objects]]").unwrap()]
        .to_string();
    for i in 0..8 {
        text += &format!(
            "[[objects]]\nname = \"plate {i}\"\nshape = {{ kind = \"plane\", size = [0.2, 0.2] }}\nposition = [0.0, -{}, 0.0]\nalbedo = [0.5, 0.5, 0.5]\n",
            0.2 + 0.1 * i as f32
        );
    }
    std::fs::write(&scene, text).unwrap();
    let frame = dir.join("frame.png");
    let out = caustics(
        &[
            "render",
            "--scene",
            scene.to_str().unwrap(),
            "--water-grid",
            "2048",
            "-o",
            frame.to_str().unwrap(),
        ],
        &[],
    );
    assert_clear_error(&out, "maxStorageBufferRange");
    assert_clear_error(&out, "--water-grid");
    assert!(!frame.exists(), "nothing is written");
}

#[test]
fn accuracy_and_reference_refuse_bad_input() {
    let out = caustics(&["accuracy", "--photons", "1"], &[]);
    assert_clear_error(&out, "--photons");
    let out = caustics(&["accuracy", "--radius", "-1"], &[]);
    assert_clear_error(&out, "--radius must be a positive");
    let out = caustics(&["accuracy", "--method", "volumetric"], &[]);
    assert_clear_error(&out, "volumetric");
    let out = caustics(&["accuracy", "--planes", "0"], &[]);
    assert_clear_error(&out, "--planes");
    let out = caustics(&["accuracy", "--planes", "2,fitted"], &[]);
    assert_clear_error(&out, "expected auto or a number of planes");
    for bad in ["maybe", "on,yes", ""] {
        let out = caustics(&["accuracy", "--shadows", bad], &[]);
        assert_clear_error(&out, "--shadows");
        assert_clear_error(&out, "expected on or off");
    }
    for args in [
        ["accuracy", "--no-shadows", "--shadows", "on"],
        ["accuracy", "--shadows", "off", "--no-shadows"],
    ] {
        let out = caustics(&args, &[]);
        assert_clear_error(&out, "cannot be used with");
        assert_clear_error(&out, "--no-shadows");
    }
    let out = caustics(&["reference", "--scene", "/no/such/scene.toml"], &[]);
    assert_clear_error(&out, "cannot read scene file /no/such/scene.toml");
}

#[test]
fn accuracy_writes_its_results_charts_and_pictures() {
    let dir = temp_dir("accuracy");
    let out = caustics(
        &[
            "accuracy",
            "--size",
            "48x48",
            "--texture-size",
            "32",
            "--water-grid",
            "16",
            "-n",
            "1,4",
            "--photons",
            "40000",
            "--frames",
            "1",
            "--filter",
            "4",
            "--shadows",
            "on,off",
            "--out",
            dir.to_str().unwrap(),
        ],
        &[],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("ref. noise"), "{stdout}");
    let mut csv = csv::Reader::from_path(dir.join("accuracy.csv")).unwrap();
    let header: Vec<String> = csv.headers().unwrap().iter().map(String::from).collect();
    for column in [
        "method",
        "shadows",
        "planes",
        "caustic_rel_rmse",
        "caustic_flux_error",
        "caustic_noise_rel_rmse",
        "image_flip",
        "image_noise_flip",
        "gpu_frame_ms",
    ] {
        assert!(
            header.iter().any(|h| h == column),
            "no column {column} in {header:?}"
        );
    }
    let rows: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    assert_eq!(
        rows.len(),
        8,
        "two methods x shadows on and off x two plane counts"
    );
    let shadows = header.iter().position(|h| h == "shadows").unwrap();
    for (i, row) in rows.iter().enumerate() {
        // Per method: shadows on at both plane counts, then off.
        let on = (i / 2) % 2 == 0;
        assert_eq!(&row[shadows], if on { "true" } else { "false" }, "row {i}");
    }
    let at = |row: &csv::StringRecord, column: &str| -> f64 {
        row[header.iter().position(|h| h == column).unwrap()]
            .parse()
            .unwrap()
    };
    for row in &rows {
        for column in ["caustic_rel_rmse", "image_flip", "gpu_frame_ms"] {
            let v = at(row, column);
            assert!(v.is_finite() && v > 0.0, "{column} = {v}");
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("accuracy.json")).unwrap()).unwrap();
    assert_eq!(json["photons"], 40000);
    let points = json["points"].as_array().unwrap();
    assert_eq!(points.len(), 8);
    assert_eq!(
        points.iter().filter(|p| p["shadows"] == false).count(),
        4,
        "half the points without shadows"
    );
    for file in [
        "error.png",
        "error.svg",
        "pareto.png",
        "pareto.svg",
        "compare-planes-1.png",
        "compare-image-space-4.png",
        "compare-planes-no-shadows-1.png",
        "compare-image-space-no-shadows-4.png",
    ] {
        let meta = std::fs::metadata(dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(meta.len() > 1000, "{file} is nearly empty");
    }
    assert_no_temporaries(&dir);
}

/// `accuracy -n 2,auto --plane-tolerance 0.5,8`: per method one even point and one
/// fitted point per tolerance. The CSV, the JSON and the summary say `auto` with the
/// tolerance and budget (empty for even planes) and the planes chosen (the planes
/// method's: at least one per object, more at the finer tolerance; image-space chooses
/// none); every fitted point gets its side-by-side picture.
#[test]
fn accuracy_compares_fitted_planes_per_tolerance() {
    let dir = temp_dir("accuracy-fitted");
    let out = caustics(
        &[
            "accuracy",
            "--size",
            "48x48",
            "--texture-size",
            "64",
            "--water-grid",
            "16",
            "-n",
            "2,auto",
            "--plane-tolerance",
            "0.5,8",
            "--plane-budget",
            "200",
            "--photons",
            "40000",
            "--frames",
            "1",
            "--filter",
            "4",
            "--out",
            dir.to_str().unwrap(),
        ],
        &[],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table: Vec<Vec<&str>> = stdout
        .lines()
        .map(|l| l.split_whitespace().collect())
        .filter(|w: &Vec<&str>| matches!(w.first(), Some(&"planes" | &"image-space")))
        .collect();
    let planes: Vec<(&str, &str)> = table.iter().map(|w| (w[2], w[3])).collect();
    assert_eq!(
        planes,
        [
            ("2", "-"),
            ("auto", "0.5"),
            ("auto", "8"),
            ("2", "-"),
            ("auto", "0.5"),
            ("auto", "8")
        ],
        "{stdout}"
    );

    let mut csv = csv::Reader::from_path(dir.join("accuracy.csv")).unwrap();
    let header: Vec<String> = csv.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    assert_eq!(
        rows.len(),
        6,
        "two methods x (2 planes, auto at two tolerances)"
    );
    let col = |row: usize, column: &str| -> &str {
        let i = header.iter().position(|h| h == column);
        &rows[row][i.unwrap_or_else(|| panic!("no column {column} in {header:?}"))]
    };
    let columns = ["method", "planes", "plane_tolerance", "plane_budget"];
    let expected = [
        ["planes", "2", "", ""],
        ["planes", "auto", "0.5", "200"],
        ["planes", "auto", "8.0", "200"],
        ["image-space", "2", "", ""],
        ["image-space", "auto", "0.5", "200"],
        ["image-space", "auto", "8.0", "200"],
    ];
    for (row, want) in expected.iter().enumerate() {
        assert_eq!(columns.map(|c| col(row, c)), *want, "row {row}");
        for column in ["caustic_rel_rmse", "image_flip", "gpu_frame_ms"] {
            let v: f64 = col(row, column).parse().unwrap();
            assert!(v.is_finite() && v > 0.0, "row {row}: {column} = {v}");
        }
    }
    let chosen = |row: usize| col(row, "fitted_planes").parse::<u32>().unwrap();
    assert!(
        chosen(2) >= 2 && chosen(1) >= chosen(2) && chosen(1) <= 200,
        "planes chosen: {} at 0.5 px, {} at 8 px",
        chosen(1),
        chosen(2)
    );
    // Image-space caustic mapping marches at the same planes' depths: the same choice,
    // from the same depth textures.
    assert_eq!((chosen(4), chosen(5)), (chosen(1), chosen(2)));
    for row in [0, 3] {
        assert_eq!(col(row, "fitted_planes"), "", "row {row}");
    }

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("accuracy.json")).unwrap()).unwrap();
    let points = json["points"].as_array().unwrap();
    assert_eq!(points[0]["planes"], 2);
    assert!(points[0]["plane_tolerance"].is_null());
    assert_eq!(points[1]["planes"], "auto");
    assert_eq!(points[1]["plane_tolerance"], 0.5);
    assert_eq!(points[1]["fitted_planes"].as_array().unwrap().len(), 6);
    for file in [
        "error.png",
        "pareto.png",
        "compare-planes-2.png",
        "compare-planes-auto-0.5.png",
        "compare-planes-auto-8.png",
        "compare-image-space-auto-0.5.png",
    ] {
        let meta = std::fs::metadata(dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(meta.len() > 1000, "{file} is nearly empty");
    }
    assert_no_temporaries(&dir);
}

/// Fails if a temporary file of the atomic writes is left anywhere under `dir`.
fn assert_no_temporaries(dir: &Path) {
    let left: Vec<_> = tree(dir)
        .into_iter()
        .filter(|p| p.contains(".caustics-") || p.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

#[test]
fn an_output_that_is_not_png_is_refused_before_anything_is_written() {
    let dir = temp_dir("out-not-png");
    for name in ["frame.xyz", "frame.jpg", "frame"] {
        let path = dir.join(name);
        let out = caustics(&["render", "-o", path.to_str().unwrap()], &[]);
        assert_clear_error(&out, "--out");
        assert_clear_error(&out, "use a .png file name");
        assert!(!path.exists(), "{name} was written");
    }
    let out = caustics(&["view", "--screenshot", "shot.bmp"], &[]);
    assert_clear_error(&out, "--screenshot");
    assert!(tree(&dir).is_empty(), "{:?}", tree(&dir));
}

#[test]
fn a_dump_folder_that_cannot_be_made_leaves_no_frame() {
    let dir = temp_dir("dump-is-a-file");
    let taken = dir.join("taken");
    std::fs::write(&taken, "not a folder").unwrap();
    let png = dir.join("frame.png");
    for dump in [taken.clone(), taken.join("below")] {
        let out = caustics(
            &[
                "render",
                "-o",
                png.to_str().unwrap(),
                "--dump",
                dump.to_str().unwrap(),
            ],
            &[],
        );
        assert_clear_error(&out, &format!("cannot create {}", dump.display()));
    }
    assert_eq!(
        tree(&dir),
        ["taken"],
        "frame.png or a temporary was written"
    );
    assert_eq!(std::fs::read_to_string(&taken).unwrap(), "not a folder");
}

#[test]
fn objects_whose_files_would_collide_are_refused_and_nothing_is_written() {
    let dir = temp_dir("colliding-names");
    let head = caustics::scene::DEFAULT_SCENE
        .split("[[objects]]")
        .next()
        .unwrap();
    let plane = |name: &str, x: f32| {
        format!(
            "[[objects]]\nname = \"{name}\"\nshape = {{ kind = \"plane\", size = [1.0, 1.0] }}\n\
             position = [{x}, -1.0, 0.0]\nalbedo = [0.5, 0.5, 0.5]\n\n"
        )
    };
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        format!("{head}{}{}", plane("a b", -1.0), plane("a_b", 1.0)),
    )
    .unwrap();
    let scene = scene.to_str().unwrap();
    let png = dir.join("frame.png");
    let dump = dir.join("dump");
    let exported = dir.join("export");
    let expected = "objects \"a b\" and \"a_b\" would both write their files as \"a_b\"";
    let out = caustics(
        &[
            "render",
            "--scene",
            scene,
            "-o",
            png.to_str().unwrap(),
            "--dump",
            dump.to_str().unwrap(),
        ],
        &[],
    );
    assert_clear_error(&out, expected);
    let out = caustics(
        &[
            "export",
            "--scene",
            scene,
            "--out",
            exported.to_str().unwrap(),
        ],
        &[],
    );
    assert_clear_error(&out, expected);
    assert_eq!(tree(&dir), ["scene.toml"], "something was written");

    // An object that would overwrite the water's mesh.
    std::fs::write(
        dir.join("scene.toml"),
        format!("{head}{}", plane("Water", 0.0)),
    )
    .unwrap();
    let out = caustics(
        &[
            "export",
            "--scene",
            scene,
            "--out",
            exported.to_str().unwrap(),
        ],
        &[],
    );
    assert_clear_error(
        &out,
        "object \"Water\" would overwrite the water's water.obj",
    );
    assert_eq!(tree(&dir), ["scene.toml"], "something was written");
}

#[test]
fn a_field_out_of_range_names_file_line_and_field_and_writes_nothing() {
    let dir = temp_dir("fov-zero");
    let scene = dir.join("bad.toml");
    let text = caustics::scene::DEFAULT_SCENE.replace("fov_y_deg = 50.0", "fov_y_deg = 0");
    let line = text[..text.find("fov_y_deg = 0").unwrap()]
        .matches('\n')
        .count()
        + 1;
    std::fs::write(&scene, &text).unwrap();
    let png = dir.join("frame.png");
    let out = caustics(
        &[
            "render",
            "--scene",
            scene.to_str().unwrap(),
            "-o",
            png.to_str().unwrap(),
        ],
        &[],
    );
    assert_clear_error(
        &out,
        &format!(
            "{}:{line}: camera.fov_y_deg must be in (0, 180), got 0",
            scene.display()
        ),
    );
    assert!(!png.exists(), "the frame was written");
    assert_eq!(tree(&dir), ["bad.toml"], "something was written");
}

#[test]
fn time_must_be_finite_and_may_be_negative() {
    let dir = temp_dir("time");
    for bad in [
        ["-t", "nan"],
        ["--time", "inf"],
        ["-t", "-inf"],
        ["-t", "1e39"],
    ] {
        let out = caustics(
            &["export", bad[0], bad[1], "--out", dir.to_str().unwrap()],
            &[],
        );
        assert_clear_error(&out, "--time");
        assert_clear_error(&out, "finite number of seconds");
    }
    let out = caustics(&["export", "-t", "x", "--out", dir.to_str().unwrap()], &[]);
    assert_clear_error(&out, "expected a number of seconds");
    assert!(tree(&dir).is_empty(), "{:?}", tree(&dir));
    // Export needs no GPU: the water and the objects are evaluated on the CPU.
    let out = caustics(
        &[
            "export",
            "-t",
            "-5",
            "--water-grid",
            "8",
            "--planes",
            "1",
            "--out",
            dir.to_str().unwrap(),
        ],
        &[],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("frame.json")).unwrap()).unwrap();
    assert_eq!(json["time"], -5.0);
}
