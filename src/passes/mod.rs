//! The paper's four steps and light visibility, one module each, and the [`Renderer`]
//! that runs them.
//!
//! `Renderer::record_frame` shows a frame in order:
//! 1. [`object_textures`]: depth texture and diffuse map of every object;
//!    then [`light_visibility`] (not in the paper): depth maps along the sun and along
//!    the refracted sun, the share of each water triangle the sun reaches, and each
//!    object's visibility map;
//! 2. [`caustic_map`]: beams of every water triangle through every reference plane (or,
//!    with [`Method::ImageSpace`], to where their light rays meet the depth texture);
//! 3. [`composite`]: eq. 4, `I_o = I_c * I_d + I_a`; the camera pass evaluates it at
//!    each pixel's hit, and the composite writes it per texel into each object's shaded
//!    map only when that is read back (`Renderer::write_shaded_maps`);
//! 4. [`camera`]: the eye's view through the water; before it, [`reflection`] (not in
//!    the paper): the mirror view of the geometry above the water, which the water's
//!    reflected eye rays march through.
//!
//! The paper rebuilds every texture every frame. Here, while only the water moves (the
//! frame's uniforms, time aside, and the object frames are the last frame's), what
//! depends on the objects, the eye and the sun alone is kept: the object textures, the
//! light's depth and visibility maps, the slab tiles or fitted planes, and the mirror
//! view. The water mesh is evaluated on the CPU each frame and written to a
//! host-visible buffer the passes read.
//!
//! Beside the steps: [`object_maps`] makes each object's five textures; `settings.rs`
//! holds what a frame is rendered with; `frame.rs` the frame's bindings (set 0, shared
//! by every pass; numbers in [`crate::gpu_shared`]), a pass's own set ([`PassSet`], set
//! 1), the [`FrameRecorder`] and the timings; `gpu_layout.rs` the blocks the GPU reads as
//! the CPU packs them; `renderer.rs` the [`Renderer`] and its frames in flight.

pub mod camera;
pub mod caustic_map;
pub mod composite;
pub mod debug_view;
mod frame;
mod gpu_layout;
pub mod light_visibility;
pub mod object_maps;
pub mod object_textures;
pub mod reflection;
mod renderer;
pub mod ripples;
mod settings;

pub use caustic_map::PlaneChoice;
pub use frame::{
    FRAMES_IN_FLIGHT, FrameInfo, FrameRecorder, FrameTimings, Layout, PASSES, PassSet,
};
pub use gpu_layout::{
    FrameUniforms, GpuLightFrame, GpuMesh, GpuObjectFrame, WATER_VERTEX_INPUT, tone_map,
};
pub(crate) use renderer::spirv;
pub use renderer::{FrameInputs, Renderer};
pub use settings::{Method, Planes, Settings, SlabTest, Toggles, check_limits};

/// Most reference planes: the slab index must fit the 8-bit stencil.
pub use crate::gpu_shared::MAX_PLANES;
