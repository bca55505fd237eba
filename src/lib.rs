//! Refractive water caustics with colour and depth textures (Tipprasert and
//! Kanongchaiyos): each underwater object becomes a depth texture and a diffuse map
//! rendered along its refracted viewing ray, sunlight beams from every water triangle are
//! accumulated into a caustic map through reference planes, and the eye sees the result
//! through the moving water.
//!
//! - [`vk`]: the Vulkan layer (all `unsafe` lives there).
//! - [`scene`]: scene files, meshes, the teapot, the water surface, the camera.
//! - [`optics`]: the method's formulas on the CPU, twins of `glsl/common.glsl`.
//! - [`gpu_shared`]: the constants and binding numbers the shaders see, defined once.
//! - [`passes`]: one module per step of the paper, and [`passes::Renderer`], whose
//!   `record_frame` shows a frame in order.
//! - [`output`]: PNG and EXR files, the `--dump` of every intermediate texture, `export`.
//! - [`mitsuba`]: `export --format mitsuba`'s Mitsuba 3 scene.
//! - [`animation`]: `render --frames`: the frames' times and the GIF, APNG, PNG-sequence
//!   and MP4 outputs.
//! - [`reference`](mod@reference): the CPU ground truth: photon-traced caustic maps, depth and image.
//! - [`capture`]: RenderDoc frame captures.
//! - [`shader_compiler`]: shaders compiled at run time, for the viewer's hot reload.
//! - [`bench`](mod@bench): the profiling harness: sweeps, statistics, results files and charts.
//! - [`accuracy`]: error against the reference beside GPU time, per method and plane count.
//! - [`viewer`]: `caustics view`, the renderer in a window with mouse and key controls.

pub mod accuracy;
pub mod animation;
pub mod bench;
pub mod capture;
pub mod gpu_shared;
pub mod mitsuba;
pub mod optics;
pub mod output;
pub mod passes;
pub mod reference;
pub mod scene;
pub mod shader_compiler;
pub mod viewer;
pub mod vk;

/// SPIR-V of every shader, compiled from `glsl/` by `build.rs`.
pub mod shaders {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}
