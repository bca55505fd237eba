//! Shared by the GPU tests: a validated context on the test machine's device (lavapipe
//! in CI), one-frame renders with every texture read back, and small statistics.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::{Condvar, Mutex};
use std::thread::ThreadId;

use caustics::output::{self, ObjectMaps};
use caustics::passes::SlabTest;
use caustics::passes::{FrameInputs, Renderer, Settings, Toggles};
use caustics::scene::Scene;
use caustics::vk::{Context, ContextDesc};

/// A context with the validation layers on: every test that renders also proves the
/// frame is free of validation errors.
pub fn context() -> TestContext {
    context_with(None)
}

pub fn context_with(slab_test: Option<SlabTest>) -> TestContext {
    validated(slab_test, false, None)
}

/// A validated context whose camera pass visits every object, as on a device without
/// subgroup operations in fragment shaders (see `ContextDesc::fragment_subgroups`).
pub fn context_without_fragment_subgroups() -> TestContext {
    validated(None, false, Some(false))
}

/// A context with GPU-assisted validation on as well, for tests that build their own
/// pipelines (see `ContextDesc::gpu_assisted`).
pub fn context_gpu_assisted() -> TestContext {
    validated(None, true, None)
}

fn validated(
    slab_test: Option<SlabTest>,
    gpu_assisted: bool,
    fragment_subgroups: Option<bool>,
) -> TestContext {
    // Taken before the context is made, released after it is dropped (field order).
    let serial = ValidatedThread::acquire();
    let ctx = Context::new(&ContextDesc {
        validate: true,
        device: None,
        stencil_export: SlabTest::stencil_export(slab_test),
        gpu_assisted,
        fragment_subgroups,
    })
    .unwrap_or_else(|e| panic!("the tests need a Vulkan device with validation layers: {e}"));
    TestContext {
        ctx,
        _serial: serial,
    }
}

/// A validated context that only one thread of the test binary holds at a time. The
/// validation layer of Debian 12 (1.3.239) keeps per-device state in process-wide
/// tables: a device made or destroyed on one thread while another thread calls into
/// its own device crashed the suite (SIGSEGV inside the layer, during
/// `vkCreateBuffer`). Tests in one binary still run on several threads; those that hold
/// a validated context take turns. One thread may hold several.
pub struct TestContext {
    ctx: Context,
    _serial: ValidatedThread,
}

impl std::ops::Deref for TestContext {
    type Target = Context;
    fn deref(&self) -> &Context {
        &self.ctx
    }
}

impl std::ops::DerefMut for TestContext {
    fn deref_mut(&mut self) -> &mut Context {
        &mut self.ctx
    }
}

/// The thread that holds the validated contexts, and how many it holds.
static VALIDATED: Mutex<(Option<ThreadId>, usize)> = Mutex::new((None, 0));
static VALIDATED_FREE: Condvar = Condvar::new();

/// One hold on the right to make validated contexts; re-entrant within a thread.
pub struct ValidatedThread;

impl ValidatedThread {
    fn acquire() -> Self {
        let me = std::thread::current().id();
        // A test that panicked released its hold while unwinding: the state is whole.
        let mut held = VALIDATED.lock().unwrap_or_else(|e| e.into_inner());
        while held.0.is_some_and(|owner| owner != me) {
            held = VALIDATED_FREE.wait(held).unwrap_or_else(|e| e.into_inner());
        }
        *held = (Some(me), held.1 + 1);
        ValidatedThread
    }
}

impl Drop for ValidatedThread {
    fn drop(&mut self) {
        let mut held = VALIDATED.lock().unwrap_or_else(|e| e.into_inner());
        held.1 -= 1;
        if held.1 == 0 {
            held.0 = None;
            VALIDATED_FREE.notify_all();
        }
    }
}

pub struct Frame {
    pub image: image::RgbaImage,
    pub maps: Vec<ObjectMaps>,
    pub inputs: FrameInputs,
}

/// Renders the frame at `time` and reads back the picture and every object texture.
pub fn render(ctx: &Context, scene: &Scene, settings: Settings, time: f32) -> Frame {
    render_with(ctx, scene, settings, time, Toggles::default())
}

/// As [`render`], with `toggles` (shadows off: the paper's model).
pub fn render_with(
    ctx: &Context,
    scene: &Scene,
    settings: Settings,
    time: f32,
    toggles: Toggles,
) -> Frame {
    let mut renderer = Renderer::new(ctx, scene, settings).expect("renderer builds");
    renderer.toggles = toggles;
    renderer.render(ctx, scene, time).expect("frame renders");
    let image = output::read_frame(ctx, &renderer).expect("frame reads back");
    let maps = output::read_object_maps(ctx, &mut renderer).expect("textures read back");
    renderer.destroy(ctx);
    assert_no_validation_errors(ctx);
    Frame {
        image,
        maps,
        inputs: FrameInputs::new(scene, &settings, time),
    }
}

pub fn assert_no_validation_errors(ctx: &Context) {
    let v = ctx.validation();
    assert_eq!(
        v.errors(),
        0,
        "validation errors:\n{}",
        v.messages().join("\n")
    );
}

pub fn scene(toml: &str) -> Scene {
    Scene::from_toml(toml, Path::new("."), "test scene").expect("test scene parses")
}

/// A water lens (a spherical cap, `R` 0.2 m, aperture 0.04 m) straight under the sun and
/// the eye, over a floor `depth` metres down. Seen straight down, the floor's box is a
/// few millimetres deep along `v_r` and the floor lies at its middle, on a slab boundary
/// for every even plane count.
pub fn lens_over_floor(depth: f64) -> Scene {
    scene(&format!(
        r#"
[camera]
eye = [0.0, 1.5, 0.0]
target = [0.0, -1.0, 0.0]
fov_y_deg = 20.0

[light]
direction = [0.0, -1.0, 0.0]

[water]
size = [0.12, 0.12]
eta = 1.333
lenses = [{{ center = [0.0, 0.0], radius = 0.2, aperture = 0.04 }}]

[[objects]]
name = "floor"
shape = {{ kind = "plane", size = [0.12, 0.12] }}
position = [0.0, {:.5}, 0.0]
albedo = [0.8, 0.8, 0.8]
"#,
        -depth
    ))
}

/// The default scene with its waves replaced by `waves` (TOML `[[water.waves]]` tables).
pub fn default_with_waves(waves: &str) -> Scene {
    let text = caustics::scene::DEFAULT_SCENE;
    let start = text
        .find("[[water.waves]]")
        .expect("default scene has waves");
    let end = text.find("[[objects]]").expect("default scene has objects");
    scene(&format!("{}{}\n{}", &text[..start], waves, &text[end..]))
}

/// A large flat floor 1 m under a 2 m x 2 m water surface with `waves` (TOML
/// `[[water.waves]]` tables) and absorption `absorption`, seen from straight above:
/// every beam lands on the floor, and the floor faces the refracted viewing ray.
pub fn floor_scene(waves: &str, absorption: f32) -> Scene {
    floor_scene_with(waves, absorption, 8.0, 40.0)
}

/// [`floor_scene`] with a floor `floor` metres square, seen with a vertical field of
/// view of `fov_y_deg` degrees.
pub fn floor_scene_with(waves: &str, absorption: f32, floor: f32, fov_y_deg: f32) -> Scene {
    scene(&format!(
        r#"
[camera]
eye = [0.0, 6.0, 0.0]
target = [0.0, -1.0, 0.0]
fov_y_deg = {fov_y_deg:?}

[light]
direction = [0.3, -1.0, 0.2]
irradiance = 1.0
ambient = 0.1

[water]
size = [2.0, 2.0]
eta = 1.333
absorption = {absorption:?}
fresnel = false
{waves}

[[objects]]
name = "floor"
shape = {{ kind = "plane", size = [{floor:?}, {floor:?}] }}
position = [0.0, -1.0, 0.0]
albedo = [0.8, 0.8, 0.8]
"#
    ))
}

/// Two crossing waves steep enough that beams focus about 0.5 m down, above the floor
/// of [`floor_scene`].
pub const FOCUSING_WAVES: &str = r#"
[[water.waves]]
amplitude = 0.03
wavelength = 0.6
direction = [1.0, 0.3]
[[water.waves]]
amplitude = 0.025
wavelength = 0.45
direction = [-0.4, 1.0]
phase = 1.0
"#;

/// Two moderate waves for the default scene (`default_with_waves`).
pub const WAVY: &str = r#"
[[water.waves]]
amplitude = 0.02
wavelength = 0.9
direction = [1.0, 0.35]
[[water.waves]]
amplitude = 0.012
wavelength = 0.5
direction = [-0.45, 1.0]
phase = 1.3
"#;

/// One steep wave: curvature `A k^2` = 3.6 /m focuses about 1.1 m down, inside the
/// default scene's teapot.
pub const STEEP_WAVE: &str = r#"
[[water.waves]]
amplitude = 0.09
wavelength = 1.0
direction = [1.0, 0.2]
"#;

/// Where tests write pictures for a person to look at when they fail.
pub fn output_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("test-output");
    std::fs::create_dir_all(&dir).expect("create test output folder");
    dir
}

/// The eye ray through each pixel's centre of a `size` frame of `scene`, row by row:
/// its origin on the near plane and its direction (as the reference casts them).
pub fn eye_rays(scene: &Scene, size: [u32; 2]) -> Vec<(glam::Vec3, glam::Vec3)> {
    let camera = scene.camera(size[0], size[1]);
    let inverse = (camera.proj * camera.view).inverse();
    let unproject = |x: f32, y: f32, z: f32| {
        let h = inverse * glam::Vec4::new(x, y, z, 1.0);
        h.truncate() / h.w
    };
    let mut rays = Vec::with_capacity((size[0] * size[1]) as usize);
    for j in 0..size[1] {
        for i in 0..size[0] {
            let x = (i as f32 + 0.5) / size[0] as f32 * 2.0 - 1.0;
            let y = (j as f32 + 0.5) / size[1] as f32 * 2.0 - 1.0;
            let near = unproject(x, y, 0.0);
            rays.push((near, (unproject(x, y, 1.0) - near).normalize()));
        }
    }
    rays
}

pub fn mean_and_cv(values: &[f32]) -> (f64, f64) {
    let n = values.len().max(1) as f64;
    let mean = values.iter().map(|v| *v as f64).sum::<f64>() / n;
    let var = values
        .iter()
        .map(|v| (*v as f64 - mean).powi(2))
        .sum::<f64>()
        / n;
    (mean, var.sqrt() / mean.abs().max(1e-30))
}

pub fn map<'a>(frame: &'a Frame, name: &str) -> &'a ObjectMaps {
    frame
        .maps
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("no object {name}"))
}

/// What `tools/inspect_capture.py` (RenderDoc's Python module, which only
/// `/usr/bin/python3` loads) reads from a capture: its labels and their draws.
///
/// The script has been seen to fail with no output at all (no Python traceback: a crash
/// inside RenderDoc's replay on lavapipe) once in about twenty runs, and the same
/// capture to replay on the next try: such a failure is retried once and reported on
/// stderr; any other failure, or a second one, fails the test.
pub fn inspect_capture(capture: &Path) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/inspect_capture.py");
    let run = || {
        std::process::Command::new("/usr/bin/python3")
            .arg(&script)
            .arg(capture)
            .output()
            .expect("the inspection script runs")
    };
    let mut out = run();
    if !out.status.success() && out.stdout.is_empty() && out.stderr.is_empty() {
        eprintln!(
            "the capture's inspection failed ({}) with no output; inspecting it again",
            out.status
        );
        out = run();
    }
    let json = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{} failed ({}):\n{json}\n{}",
        script.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&json).unwrap_or_else(|e| panic!("not JSON ({e}):\n{json}"))
}

/// An Xvfb server of the test's own, killed when dropped: the window tests' display.
pub struct Xvfb {
    child: std::process::Child,
    pub display: String,
}

impl Xvfb {
    /// Starts Xvfb; `-displayfd` lets it pick a free display number itself (no race
    /// between tests running in parallel) and tells us which once it accepts clients.
    /// `-noreset`: by default the server resets when its last client leaves, and a
    /// client connecting meanwhile (the next `view` of a test) is refused.
    pub fn start() -> Self {
        use std::io::{BufRead, BufReader};
        use std::process::{Command, Stdio};
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1024x768x24",
                "-nolisten",
                "tcp",
                "-noreset",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| {
                panic!("cannot start Xvfb ({e}): install xvfb (apt-get install xvfb, or run tools/setup.sh)")
            });
        let mut line = String::new();
        BufReader::new(child.stdout.take().expect("piped"))
            .read_line(&mut line)
            .expect("read Xvfb's display number");
        let number = line.trim();
        assert!(
            !number.is_empty() && number.chars().all(|c| c.is_ascii_digit()),
            "Xvfb did not report a display (got \"{line}\"; exit: {:?})",
            child.try_wait()
        );
        Self {
            display: format!(":{number}"),
            child,
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Flux through the water, `sum Phi` over its beams (sunlit sides, crest shadows and
/// Fresnel as the scene has them), in units of `E0 m^2`.
pub fn entering_flux(scene: &Scene, inputs: &FrameInputs) -> f64 {
    let water = &inputs.water;
    let (light, eta) = (scene.light_dir(), scene.desc.water.eta);
    water
        .indices
        .chunks_exact(3)
        .filter_map(|t| {
            let p = [0, 1, 2].map(|i| water.positions[t[i] as usize]);
            let n = [0, 1, 2].map(|i| water.normals[t[i] as usize]);
            let lit = t.iter().map(|i| inputs.sunlit[*i as usize]).sum::<f32>() / 3.0;
            caustics::optics::Beam::new(p, n, lit, light, 1.0, eta, scene.desc.water.fresnel)
        })
        .map(|b| b.flux as f64)
        .sum()
}

/// Every entry under `dir`, recursively, as paths relative to it, sorted.
pub fn tree(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let path = e.unwrap().path();
            found.push(path.strip_prefix(dir).unwrap().display().to_string());
            if path.is_dir() {
                stack.push(path);
            }
        }
    }
    found.sort();
    found
}

/// `tests/shaders/<name>`, compiled as the renderer's shaders are (includes from `glsl`).
pub fn test_shader(name: &str) -> Vec<u32> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shader = root.join("tests/shaders").join(name);
    let compiler = shaderc::Compiler::new().expect("shaderc initialises");
    // An absolute source path replaces `glsl` in the join; includes still come from it.
    let spirv = caustics::shader_compiler::compile_shader(
        &compiler,
        &root.join("glsl"),
        shader.to_str().expect("UTF-8 path"),
        &[],
    )
    .unwrap_or_else(|e| panic!("{name} compiles:\n{e}"));
    ash::util::read_spv(&mut std::io::Cursor::new(spirv)).expect("SPIR-V")
}
