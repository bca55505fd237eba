//! `render --renderdoc-capture 0` writes a RenderDoc capture whose debug labels show the
//! frame's passes, each with its draws: checked by replaying the capture's action list
//! with `tools/inspect_capture.py` (RenderDoc's Python module).
//!
//! Needs RenderDoc (`librenderdoc`) and its Python module (`python3-renderdoc`), which
//! `tools/setup.sh` installs; without them the test fails saying so, it does not skip.

mod common;

use std::path::Path;
use std::process::Command;

const LIBRARY: &str = "/usr/lib/librenderdoc.so";
const PYTHON: &str = "/usr/bin/python3";

fn require_renderdoc() {
    assert!(
        Path::new(LIBRARY).is_file(),
        "{LIBRARY} is missing: install RenderDoc (Debian/Ubuntu: apt-get install librenderdoc \
         python3-renderdoc, or run tools/setup.sh)"
    );
    let probe = Command::new(PYTHON)
        .args(["-c", "import renderdoc"])
        .output()
        .unwrap_or_else(|e| panic!("cannot run {PYTHON}: {e} (install python3)"));
    assert!(
        probe.status.success(),
        "RenderDoc's Python module is missing for {PYTHON}: install it (Debian/Ubuntu: \
         apt-get install python3-renderdoc, or run tools/setup.sh): {}",
        String::from_utf8_lossy(&probe.stderr).trim()
    );
}

#[test]
fn capture_has_labelled_passes_with_draws() {
    require_renderdoc();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("renderdoc-capture");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let template = dir.join("cap");
    let png = dir.join("f.png");

    let out = Command::new(env!("CARGO_BIN_EXE_caustics"))
        .args([
            "render",
            "--size",
            "64x64",
            "--texture-size",
            "64",
            "--water-grid",
            "16",
        ])
        .args(["--planes", "3", "--renderdoc-capture", "0"])
        .arg("--renderdoc-template")
        .arg(&template)
        .arg("-o")
        .arg(&png)
        .output()
        .expect("the binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "render with a capture failed:\n{stdout}\n{stderr}"
    );
    assert!(png.is_file(), "no frame written:\n{stdout}");
    let capture = stdout
        .lines()
        .find_map(|l| l.strip_prefix("RenderDoc capture: "))
        .unwrap_or_else(|| panic!("no \"RenderDoc capture: PATH\" line in:\n{stdout}\n{stderr}"));
    let capture = Path::new(capture.trim());
    assert!(capture.is_file(), "{} does not exist", capture.display());
    assert!(
        capture.starts_with(&dir),
        "{} is not under the template's folder {}",
        capture.display(),
        dir.display()
    );

    let summary = common::inspect_capture(capture);
    let json = summary.to_string();
    let labels = summary["labels"].as_array().expect("a labels array");
    let draws = |name: &str| -> u64 {
        labels
            .iter()
            .find(|l| l["name"] == name)
            .unwrap_or_else(|| panic!("no label \"{name}\" in the capture:\n{json}"))["draws"]
            .as_u64()
            .expect("a draw count")
    };

    let passes = [
        "object textures",
        "light visibility",
        "caustic map",
        "reflection",
        "camera pass",
    ];
    for pass in passes {
        assert!(draws(pass) >= 1, "label \"{pass}\" holds no draw:\n{json}");
    }
    for object in ["pool", "teapot"] {
        for pass in ["object textures", "caustic map"] {
            let name = format!("{pass}: {object}");
            assert!(draws(&name) >= 1, "label \"{name}\" holds no draw:\n{json}");
        }
        // Two caustic draws per reference plane: the beams it meets wholly below the
        // water, and those it meets partly above, clipped there.
        assert_eq!(draws(&format!("caustic map: {object}")), 2 * 3, "{json}");
    }
    // Light visibility: each depth map draws every object; the water's shares and each
    // object's visibility map are dispatches.
    for depth in ["sun depth", "under-water depth"] {
        let name = format!("light visibility: {depth}");
        assert_eq!(draws(&name), 6, "{json}");
    }
    // The mirror view draws every object: the pool's floor, its four walls, the teapot.
    assert_eq!(draws("reflection: above water, mirrored"), 6, "{json}");
    for step in [
        "camera pass: above water",
        "camera pass: sky",
        "camera pass: refraction",
    ] {
        assert!(draws(step) >= 1, "label \"{step}\" holds no draw:\n{json}");
    }
    // The water surface the eye sees is met per pixel, in one dispatch.
    let surface = labels
        .iter()
        .find(|l| l["name"] == "camera pass: water surface")
        .unwrap_or_else(|| panic!("no water surface label:\n{json}"));
    assert_eq!(surface["dispatches"].as_u64(), Some(1), "{json}");
    // Every draw of the frame is inside one of the pass labels.
    let total = summary["totals"]["draws"].as_u64().expect("total draws");
    let in_passes: u64 = passes.iter().map(|p| draws(p)).sum();
    assert_eq!(in_passes, total, "draws outside the pass labels:\n{json}");
}
