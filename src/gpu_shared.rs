// What the renderer's Rust code and its shaders both see, defined once. build.rs and the
// viewer's hot reload (through `src/shader_sources.rs`) hand every item here to glslang
// as a macro definition, so `glsl/` holds no copy. Plain items only: build.rs
// `include!`s this file.

/// Most objects a scene holds: the length of the shaders' per-object texture arrays.
pub const MAX_OBJECTS: usize = 8;

/// Most reference planes: the slab index must fit the 8-bit stencil.
pub const MAX_PLANES: u32 = 256;

/// Tiles per side of the caustic map's slab-tile grid.
pub const SLAB_TILES: u32 = 32;

/// Smallest `|n . t|` an intensity on a surface divides by (rays grazing it at 87
/// degrees); the reference uses it too.
pub const MIN_CROSS_COS: f32 = 0.05;

/// Metres: a surface this close above the water level counts as under the water: it is
/// in the object textures, seen through the water, and not drawn directly; the eye
/// ray's march takes it from where it enters the water.
pub const WATER_CONTACT: f32 = 1e-4;

/// The bit of a beam-list entry that marks the second triangle of a beam clipped at the
/// water (a plane meets it partly above the water).
pub const CLIPPED_HALF: u32 = 0x8000_0000;

/// Points per side of a water triangle at which the sun's depth map is tested, at least
/// (the centroids of its equal sub-triangles: at least 16; more where a side spans
/// more texels of the map).
pub const SUN_SAMPLES_PER_SIDE: u32 = 4;

/// Fitted planes: the side of a finest quadtree node, at least, in texels, and the most
/// levels below the root (a 512-texel texture: 6 levels, nodes down to 8 x 8 texels).
pub const FIT_MIN_TEXELS: u32 = 8;
pub const FIT_MAX_LEVELS: u32 = 6;

/// Most planes across `v_r` a fitted planes' leaf is sliced into (a curved body, a depth
/// jump no plane fits).
pub const FIT_MAX_LAYERS: u32 = 16;

/// Nodes of one object's quadtree of fitted planes, at most (every level to
/// `FIT_MAX_LEVELS`).
pub const FIT_NODES: u32 = ((1 << (2 * (FIT_MAX_LEVELS + 1))) - 1) / 3;

/// With fitted planes, the samples of the camera pass's march, and the fewest depths
/// image-space caustic mapping marches an object at (a flat object's aside).
pub const AUTO_MARCH_SAMPLES: u32 = 8;

/// Most depths image-space caustic mapping marches an object's rays at with fitted
/// planes (its planes' depths; more fall back to as many evenly over its surface's).
pub const MARCH_DEPTHS: u32 = 32;

/// Most fitted planes a frame may hold, over all objects (`--plane-budget`): the
/// choice keeps one frontier entry per plane in workgroup memory, and with budgets over
/// 512 lavapipe chose wrong planes (cause not found).
pub const MAX_PLANE_BUDGET: u32 = 512;

/// Workgroups each fitted plane's beam list is built by (`glsl/fitted_beams.comp`): a
/// plane over the whole floor takes most of the water's triangles, and one workgroup
/// runs on one core.
pub const FIT_LIST_CHUNKS: u32 = 8;

/// Radians: the sun's angular radius as seen from the earth. The sky's sun disc has
/// this radius and the radiance `E0 / (pi r^2)` that delivers `E0` over it.
pub const SUN_ANGULAR_RADIUS: f32 = 0.004_65;

/// Steps of a reflected eye ray's march through the mirror view, from the water up to
/// the highest geometry above it, one every `REFLECTION_STEP_PIXELS` pixels of the
/// view and at most `REFLECTION_STEPS` (then five halvings at the first crossing).
pub const REFLECTION_STEPS: u32 = 16;
pub const REFLECTION_STEP_PIXELS: f32 = 3.0;

/// Metres: the most a clicked ripple raises or lowers the water (`glsl/ripples.comp`
/// keeps it within), so that the camera pass's walk over the water's heights
/// (`glsl/water_surface.comp`) still spans the surface while ripples run.
pub const RIPPLE_HEIGHT: f32 = 0.1;

/// Pixels a side of a tile of the mirror view's nearest distances.
pub const REFLECTION_TILE: u32 = 16;

/// The mirror view's frustum is this much wider (in tangent) than the eye's, so that
/// rays the waves tilt away from the mirror direction stay in it.
pub const MIRROR_WIDENING: f32 = 1.25;

/// Bytes of one image-space hit (`Hit`: the point and `s`, and the surface normal).
pub const HIT_BYTES: u64 = 32;

/// Bytes of one water vertex (position and normal as `vec4`s; normal.w: sunlit).
pub const WATER_VERTEX_BYTES: u64 = 32;

/// Binding numbers of the frame's descriptor set, set 0 (`BINDING_*` in the shaders).
pub mod binding {
    /// `Frame` uniforms.
    pub const FRAME: u32 = 0;
    /// Per-object texture frames (`ObjectFrame`).
    pub const OBJECTS: u32 = 1;
    pub const WATER_VERTICES: u32 = 2;
    pub const WATER_INDICES: u32 = 3;
    /// The object maps the shaders read, `MAX_OBJECTS` each (the shaded maps are only
    /// written, and read back).
    pub const DEPTH_TEXTURES: u32 = 4;
    pub const DIFFUSE_MAPS: u32 = 5;
    pub const CAUSTIC_MAPS: u32 = 6;
    /// The ripples' ping-pong height fields.
    pub const RIPPLE_A: u32 = 7;
    pub const RIPPLE_B: u32 = 8;
    /// Light visibility, as storage buffers: the depth maps along the sun in air and
    /// along `t_mean` under the water, every object's visibility map, and the sunlit
    /// share of each water triangle.
    pub const SUN_DEPTH: u32 = 9;
    pub const UNDER_WATER_DEPTH: u32 = 10;
    pub const VISIBILITY_MAPS: u32 = 11;
    pub const WATER_SUNLIT: u32 = 12;
    /// The mirror view of the geometry above the water (radiance and distance per
    /// pixel, as half floats), copied out of its image: what reflected eye rays march
    /// through.
    pub const REFLECTION_VIEW: u32 = 13;
    /// Per tile of `REFLECTION_TILE` pixels a side of the mirror view, the nearest
    /// surface's distance in it: a reflected ray that stays nearer than that over the
    /// tiles it crosses meets nothing, and is not marched.
    pub const REFLECTION_TILES: u32 = 14;
    /// The water surface as the camera pass's first step leaves it per pixel: its
    /// world position (w: its depth, 0 where the eye sees no water) and its normal, as
    /// storage images that the refraction step reads.
    pub const WATER_SURFACE: u32 = 15;
    /// Each water triangle's beam (`Beam` in the shaders): its corners, refracted edge
    /// rays and flux, made once per frame for the caustic map's steps.
    pub const BEAMS: u32 = 16;
    pub const COUNT: usize = 17;
}

/// Binding numbers of the set a caustic method owns (`PASS_SET`, `BINDING_*` in the
/// shaders that define `PLANES_METHOD` or `IMAGE_SPACE_METHOD`).
pub mod method_binding {
    /// The set index of a pass's own bindings, after the frame's set 0.
    pub const PASS_SET: u32 = 1;
    /// The planes method: slab tiles, beam lists and their indirect draws.
    pub const SLAB_TILES: u32 = 0;
    pub const BEAM_LISTS: u32 = 1;
    pub const BEAM_DRAWS: u32 = 2;
    /// The fitted planes' choice, first in the set of each method that uses it: every
    /// object's quadtree of planes and what was chosen per object.
    pub const PLANE_NODES: u32 = 0;
    pub const PLANE_STATS: u32 = 1;
    /// Fitted planes: the beam list of each object (water triangle and leaf) and its
    /// indirect draws.
    pub const FITTED_BEAMS: u32 = 2;
    pub const FITTED_DRAWS: u32 = 3;
    /// Image-space caustic mapping: the hits, after the choice (which its march reads
    /// with fitted planes).
    pub const HITS: u32 = 2;
}

/// Every shared item as a GLSL macro definition: name and literal.
pub fn macro_definitions() -> Vec<(String, String)> {
    let uint = |v: u32| format!("{v}u");
    // `{:?}` keeps a decimal point (0.05, 0.0001), which GLSL needs for a float.
    let float = |v: f32| format!("{v:?}");
    let mut all = vec![
        ("MAX_OBJECTS".to_string(), MAX_OBJECTS.to_string()),
        ("MAX_PLANES".to_string(), uint(MAX_PLANES)),
        ("SLAB_TILES".to_string(), uint(SLAB_TILES)),
        ("MIN_CROSS_COS".to_string(), float(MIN_CROSS_COS)),
        ("WATER_CONTACT".to_string(), float(WATER_CONTACT)),
        ("CLIPPED_HALF".to_string(), format!("{CLIPPED_HALF:#x}u")),
        (
            "SUN_SAMPLES_PER_SIDE".to_string(),
            uint(SUN_SAMPLES_PER_SIDE),
        ),
        ("FIT_MIN_TEXELS".to_string(), uint(FIT_MIN_TEXELS)),
        ("FIT_MAX_LEVELS".to_string(), uint(FIT_MAX_LEVELS)),
        ("FIT_NODES".to_string(), uint(FIT_NODES)),
        ("FIT_MAX_LAYERS".to_string(), uint(FIT_MAX_LAYERS)),
        ("MAX_PLANE_BUDGET".to_string(), uint(MAX_PLANE_BUDGET)),
        ("MARCH_DEPTHS".to_string(), uint(MARCH_DEPTHS)),
        ("AUTO_MARCH_SAMPLES".to_string(), uint(AUTO_MARCH_SAMPLES)),
        ("FIT_LIST_CHUNKS".to_string(), uint(FIT_LIST_CHUNKS)),
        ("SUN_ANGULAR_RADIUS".to_string(), float(SUN_ANGULAR_RADIUS)),
        ("REFLECTION_STEPS".to_string(), uint(REFLECTION_STEPS)),
        ("REFLECTION_TILE".to_string(), uint(REFLECTION_TILE)),
        ("RIPPLE_HEIGHT".to_string(), float(RIPPLE_HEIGHT)),
        (
            "REFLECTION_STEP_PIXELS".to_string(),
            float(REFLECTION_STEP_PIXELS),
        ),
    ];
    let bindings = [
        ("FRAME", binding::FRAME),
        ("OBJECTS", binding::OBJECTS),
        ("WATER_VERTICES", binding::WATER_VERTICES),
        ("WATER_INDICES", binding::WATER_INDICES),
        ("DEPTH_TEXTURES", binding::DEPTH_TEXTURES),
        ("DIFFUSE_MAPS", binding::DIFFUSE_MAPS),
        ("CAUSTIC_MAPS", binding::CAUSTIC_MAPS),
        ("RIPPLE_A", binding::RIPPLE_A),
        ("RIPPLE_B", binding::RIPPLE_B),
        ("SUN_DEPTH", binding::SUN_DEPTH),
        ("UNDER_WATER_DEPTH", binding::UNDER_WATER_DEPTH),
        ("VISIBILITY_MAPS", binding::VISIBILITY_MAPS),
        ("WATER_SUNLIT", binding::WATER_SUNLIT),
        ("REFLECTION_VIEW", binding::REFLECTION_VIEW),
        ("REFLECTION_TILES", binding::REFLECTION_TILES),
        ("WATER_SURFACE", binding::WATER_SURFACE),
        ("BEAMS", binding::BEAMS),
        ("SLAB_TILES", method_binding::SLAB_TILES),
        ("BEAM_LISTS", method_binding::BEAM_LISTS),
        ("BEAM_DRAWS", method_binding::BEAM_DRAWS),
        ("HITS", method_binding::HITS),
        ("PLANE_NODES", method_binding::PLANE_NODES),
        ("FITTED_BEAMS", method_binding::FITTED_BEAMS),
        ("FITTED_DRAWS", method_binding::FITTED_DRAWS),
        ("PLANE_STATS", method_binding::PLANE_STATS),
    ];
    all.push(("PASS_SET".to_string(), method_binding::PASS_SET.to_string()));
    // Layout qualifiers take plain integers.
    all.extend(
        bindings
            .iter()
            .map(|(name, b)| (format!("BINDING_{name}"), b.to_string())),
    );
    all
}
