// Shared math and bindings of every pass: the GPU twin of src/optics.rs.
//
// Conventions (DESIGN.md): y up, metres, water rest level y = 0, L the direction the
// sunlight travels, v_r the object's refracted viewing ray. An object's texture frame
// maps a world point p to (x', y', z') = ((p.a, p.b, p.v_r) - min) / extent; x', y' are
// the texel coordinates of all of its textures, z' the normalised depth.

// MAX_OBJECTS, MAX_PLANES, SLAB_TILES, MIN_CROSS_COS, WATER_CONTACT, CLIPPED_HALF and
// the BINDING_* numbers come from src/gpu_shared.rs as macro definitions: see there for
// what each means.

// A light frame: an orthographic box along direction v (the sun's L in air, t_mean
// under the water), mapping world p to ((p.a, p.b, p.v) - min) / extent as an object's
// texture frame does; its depth map holds the first surface along v.
struct LightFrame {
    vec4 a;        // xyz: axis a, w: a_min
    vec4 b;        // xyz: axis b, w: b_min
    vec4 v;        // xyz: direction, w: z_min
    vec4 extent;   // xyz: (a_ext, b_ext, z_ext), w: texels a side of its depth map
};

layout(set = 0, binding = BINDING_FRAME, std140) uniform Frame {
    mat4 view_proj;
    vec4 eye;      // xyz: eye position, w: time
    vec4 light;    // xyz: L, w: E0
    vec4 t_mean;   // xyz: refract(L, +y, 1/eta), w: ambient I_a relative to E0
    vec4 water;    // x: eta, y: K of the caustic maps (green's), z: Fresnel on (1) or off (0),
                   // w: lowest water height
    vec4 sky;      // rgb: sky colour, w: exposure
    vec4 deep;     // rgb: colour of water where no object is hit, w: highest water height
    uvec4 counts;  // x: planes N, y: objects, z: water triangles, w: object texture size
    uvec4 toggles; // x: caustics on (1) or flat-water light (0; the composite and the
                   // debug view read it, the camera pass has a variant for each), y:
                   // refraction on (1) or off (0), z: light visibility (shadows) on (1)
                   // or the paper's model (0), w: the full walk (full_walk)
    LightFrame sun;          // along L, over the water and what stands above it
    LightFrame under_water;  // along t_mean, over every object under the water
    mat4 inverse_view_proj;  // clip space back to the world
    mat4 mirror_view_proj;   // the eye's view, widened, of the world mirrored in y = 0
    vec4 reflection;         // x: reflection on (1) or off (0), y: highest point of any
                             // object, zw: frame (and mirror view) size in pixels
    vec4 absorption;         // rgb: K per colour, 1/m
} frame;

struct ObjectFrame {
    vec4 a;        // xyz: axis a, w: a_min
    vec4 b;        // xyz: axis b, w: b_min
    vec4 v;        // xyz: v_r, w: z_min
    vec4 extent;   // xyz: (a_ext, b_ext, z_ext)
    vec4 albedo;   // rgb: albedo, w: 1 if tiled
    vec4 tiles;    // x: tile size, y: grout width
    vec4 grout;    // rgb: grout albedo
    vec4 plane;    // n . p + w = 0 holds every surface under the water; n = 0: none does
};

layout(set = 0, binding = BINDING_OBJECTS, std140) uniform Objects { ObjectFrame objects[MAX_OBJECTS]; };
// Water vertices interleaved: position (xyz, 1), normal (xyz, w: 1 where the sun
// reaches the vertex, 0 in a crest's shadow).
#ifndef WRITES_WATER_VERTICES
readonly
#endif
layout(set = 0, binding = BINDING_WATER_VERTICES, std430) buffer WaterVertices { vec4 water_vertices[]; };
layout(set = 0, binding = BINDING_WATER_INDICES, std430) readonly buffer WaterIndices { uint water_indices[]; };

// The box the water surface lies in: over the water's size (the grid is centred on the
// origin, its first vertex at the (-x, -z) corner), between its lowest and highest
// heights, with `rippled` RIPPLE_HEIGHT beyond them, and 0.1 mm to spare.
void water_box(bool rippled, out vec3 lower, out vec3 upper) {
    vec2 size = -2.0 * water_vertices[0].xz;
    float margin = rippled ? RIPPLE_HEIGHT : 0.0;
    float lo = frame.water.w - margin - 1e-4, hi = frame.deep.w + margin + 1e-4;
    lower = vec3(-0.5 * size.x, lo, -0.5 * size.y);
    upper = vec3(0.5 * size.x, hi, 0.5 * size.y);
}
layout(set = 0, binding = BINDING_DEPTH_TEXTURES) uniform sampler2D depth_textures[MAX_OBJECTS];
layout(set = 0, binding = BINDING_DIFFUSE_MAPS) uniform sampler2D diffuse_maps[MAX_OBJECTS];
layout(set = 0, binding = BINDING_CAUSTIC_MAPS) uniform sampler2D caustic_maps[MAX_OBJECTS];
// Light visibility (light_visibility.rs): the depth maps along the sun and along t_mean
// (copied from their depth images: storage buffers, since the per-object arrays above
// take most of the 32 images a stage may see on some devices), each object's
// visibility map (the share of each texel the refracted sun reaches), and per water
// triangle the share of it the sun reaches. Row-major, `extent.w` texels a side for the
// depth maps, `counts.w` for the visibility maps (object o's from o counts.w^2).
#ifndef WRITES_VISIBILITY
#define VISIBILITY_ACCESS readonly
#else
#define VISIBILITY_ACCESS
#endif
layout(set = 0, binding = BINDING_SUN_DEPTH, std430) readonly buffer SunDepth { float sun_depth[]; };
layout(set = 0, binding = BINDING_UNDER_WATER_DEPTH, std430) readonly buffer UnderWaterDepth { float under_water_depth[]; };
layout(set = 0, binding = BINDING_VISIBILITY_MAPS, std430) VISIBILITY_ACCESS buffer Visibility { float visibility[]; };
#ifndef WRITES_WATER_SUNLIT
readonly
#endif
layout(set = 0, binding = BINDING_WATER_SUNLIT, std430) buffer WaterSunlit { float water_sunlit[]; };
// Each water triangle's beam (water_beams.comp makes them at the start of the caustic
// map): its corners p (p[0].w: its flux Phi) and refracted edge rays t.
struct Beam {
    vec4 p[3];
    vec4 t[3];
};
#ifndef WRITES_BEAMS
readonly
#endif
layout(set = 0, binding = BINDING_BEAMS, std430) buffer Beams { Beam beams[]; };
// The mirror view (reflection.rs): per pixel of the frame, the radiance of the nearest
// mirrored surface above the water and its distance from the eye, as half floats
// (rg, ba), or distance 65504 where there is none. Copied out of its image, for the
// reason above.
layout(set = 0, binding = BINDING_REFLECTION_VIEW, std430) readonly buffer ReflectionView { uvec2 reflection_view[]; };
// Per tile of REFLECTION_TILE pixels a side of the mirror view (row-major), the nearest
// distance in it (reflection_tiles.comp writes it).
#ifndef WRITES_REFLECTION_TILES
readonly
#endif
layout(set = 0, binding = BINDING_REFLECTION_TILES, std430) buffer ReflectionTiles { float reflection_tiles[]; };

// Tiles of the mirror view across and down.
uvec2 reflection_tile_count() { return (uvec2(frame.reflection.zw) + REFLECTION_TILE - 1u) / REFLECTION_TILE; }
#ifdef PLANES_METHOD
// The planes method's own set. Which slabs hold surface in each tile of an object's
// textures: per object, per tile of SLAB_TILES x SLAB_TILES, a 256-bit set of slabs
// (slab_tiles.comp writes it).
#ifndef WRITES_BEAM_LISTS
#define BEAM_ACCESS readonly
#else
#define BEAM_ACCESS
#endif
#ifndef WRITES_SLAB_TILES
readonly
#endif
layout(set = PASS_SET, binding = BINDING_SLAB_TILES, std430) buffer SlabTiles { uint slab_tiles[]; };
// Per object and plane, the water triangles whose beams land where that plane's slab
// has surface (beams.comp writes them), and the indirect draw of each list.
layout(set = PASS_SET, binding = BINDING_BEAM_LISTS, std430) BEAM_ACCESS buffer BeamLists { uint beam_lists[]; };
layout(set = PASS_SET, binding = BINDING_BEAM_DRAWS, std430) BEAM_ACCESS buffer BeamDraws { uvec4 beam_draws[]; };
#endif
#ifdef FITTED_PLANES
#define PLANE_FIT
#endif
#ifdef PLANE_FIT
// The fitted planes' choice (fitted.rs, PlaneFit), bound first in the set of each method
// that uses it. Per object, a quadtree over its depth texture:
// level l has 2^l x 2^l nodes, and each node holds the least-squares plane
// z' = c + a u + b w of the surface texels in it (u, w: the texel centre across the
// node, -1 to 1) and the plane's worst depth residual there. fit_planes.comp builds it
// from the depth textures and picks the leaves, the planes whose texels' beams are drawn
// on them.
#ifndef WRITES_BEAM_LISTS
#define BEAM_ACCESS readonly
#else
#define BEAM_ACCESS
#endif
struct PlaneNode {
    vec4 m0;      // surface texels n; sums of u, w, z'
    vec4 m1;      // sums of u u, w w, u w; w: layers (the leaf choice writes it)
    vec4 m2;      // sums of u z', w z'; z' min, z' max
    vec4 fit;     // a, b, c of the plane; w: its error in texels (the leaf choice writes it)
    uvec4 state;  // x: NODE_*, y: worst |z' - plane| as float bits, z: level, w: x | y << 16
};
const uint NODE_NONE = 0u;   // no surface, or under a leaf: nothing drawn on its plane
const uint NODE_SPLIT = 1u;  // its children are (or hold) leaves
const uint NODE_LEAF = 2u;   // a fitted plane: its texels' beams are drawn on it
#ifndef WRITES_PLANE_NODES
readonly
#endif
layout(set = PASS_SET, binding = BINDING_PLANE_NODES, std430) buffer PlaneNodes { PlaneNode nodes[]; };
#ifdef FITTED_PLANES
// Per object, the listed beams (water triangle, maybe with CLIPPED_HALF; leaf) on the
// two sides of its list, capacity (pc.indices.w) entries each (fitted_list_side): those
// met wholly below the water, and the clipped ones (see clipped_list_entry); and the
// indirect draws of the two sides, at o and MAX_OBJECTS + o.
layout(set = PASS_SET, binding = BINDING_FITTED_BEAMS, std430) BEAM_ACCESS buffer FittedBeams { uvec2 fitted_beams[]; };
layout(set = PASS_SET, binding = BINDING_FITTED_DRAWS, std430) BEAM_ACCESS buffer FittedDraws { uvec4 fitted_draws[]; };
#endif
// Per object: x leaves, y the worst leaf's error in texels (float bits), z beams listed,
// w beams dropped for want of room (while the lists are made, z and w count the two
// sides of the list). Then, over all objects: where the refracted light
// leaves the water (light_bounds[0] and [1]: order_key of the least and greatest of its
// slope t.xz / -t.y and of the water's height), the beam lists' dispatch (a leaf a
// workgroup), the leaf keys' draw (a rect a leaf), each leaf's planes (the beam
// lists write them, normal and depth, at slot * FIT_MAX_LAYERS + layer, so that the
// beams' draw reads one plane a vertex, not the leaf's node); per object, the depths
// z' its planes lie at, nearest first (march_depths, march_counts: image-space caustic
// mapping marches its rays there); and the leaves chosen (nodes, object o's from
// o * FIT_NODES), by slot.
#ifndef WRITES_PLANE_STATS
readonly
#endif
layout(set = PASS_SET, binding = BINDING_PLANE_STATS, std430) buffer PlaneStats {
    uvec4 plane_stats[MAX_OBJECTS];
    uvec4 light_bounds[2];
    uvec4 list_dispatch;
    uvec4 key_draw;
    vec4 leaf_planes[MAX_PLANE_BUDGET * FIT_MAX_LAYERS];
    float march_depths[MAX_OBJECTS * MARCH_DEPTHS];
    uint march_counts[MAX_OBJECTS];
    uint fitted_leaves[];
};
// Where side `clipped` of object o's fitted beam list starts.
uint fitted_list_side(uint o, bool clipped, uint capacity) {
    return (2u * o + (clipped ? 1u : 0u)) * capacity;
}

// In a listed beam's leaf (fitted_beams[].y: slot, layer << 16), where the leaf's plane
// is its fitted plane on the surface, not one across v_r of a sliced leaf.
const uint LEAF_ON_SURFACE = 0x8000u;

// The depth that keys a leaf's slot and layer (leaf_keys.frag writes it per texel, a
// beam drawn on it is kept where it is the same): exact in a 16-bit depth, and below
// the clear value 1 (no surface).
float leaf_key(uint slot, uint layer) { return float(slot * FIT_MAX_LAYERS + layer + 1u) / 65535.0; }

// Keys whose unsigned order is the floats' order, for atomicMin and atomicMax.
uint order_key(float x) {
    uint b = floatBitsToUint(x);
    return (b & 0x80000000u) != 0u ? ~b : b | 0x80000000u;
}
float from_order_key(uint k) { return uintBitsToFloat((k & 0x80000000u) != 0u ? k & 0x7fffffffu : ~k); }

// Levels below the root: as many as keep a node FIT_MIN_TEXELS texels a side.
uint fit_levels() {
    uint size = frame.counts.w;
    uint l = 0u;
    while (l < FIT_MAX_LEVELS && (size >> (l + 1u)) >= FIT_MIN_TEXELS) ++l;
    return l;
}

// Node (x, y) of level l, as an index into an object's quadtree.
uint node_index(uint l, uvec2 xy) { return ((1u << (2u * l)) - 1u) / 3u + (xy.y << l) + xy.x; }

// The texels [x0, x1) x [y0, y1) of node (x, y) of level l; children share their
// parent's edges exactly.
ivec4 node_rect(uint l, uvec2 xy) {
    uint size = frame.counts.w;
    return ivec4(uvec4((xy * size) >> l, ((xy + 1u) * size) >> l));
}

ivec4 rect_of(PlaneNode n) { return node_rect(n.state.z, uvec2(n.state.w & 0xffffu, n.state.w >> 16)); }

// A texel centre's coordinates across rect r, -1 to 1.
vec2 node_coords(ivec4 r, vec2 texel_centre) {
    vec2 lo = vec2(r.xy), hi = vec2(r.zw);
    return (texel_centre - 0.5 * (lo + hi)) / max(0.5 * (hi - lo), vec2(0.5));
}

// The least-squares plane (a, b, c) of a node's sums; flat (a = b = 0) along an axis
// the texels do not span.
vec3 solve_fit(PlaneNode n) {
    float count = n.m0.x;
    if (!(count > 0.0)) return vec3(0.0);
    vec3 mean = n.m0.yzw / count;
    float cuu = max(n.m1.x / count - mean.x * mean.x, 0.0);
    float cww = max(n.m1.y / count - mean.y * mean.y, 0.0);
    float cuw = n.m1.z / count - mean.x * mean.y;
    float cuz = n.m2.x / count - mean.x * mean.z;
    float cwz = n.m2.y / count - mean.y * mean.z;
    float det = cuu * cww - cuw * cuw;
    float a = 0.0, b = 0.0;
    if (det > 1e-6 * max(cuu * cww, 1e-12)) {
        a = (cuz * cww - cwz * cuw) / det;
        b = (cwz * cuu - cuz * cuw) / det;
    } else if (cuu >= cww && cuu > 1e-8) {
        a = cuz / cuu;
    } else if (cww > 1e-8) {
        b = cwz / cww;
    }
    return vec3(a, b, mean.z - a * mean.x - b * mean.y);
}

// A node's plane in the world: dot(x, normal) = depth, normal a unit vector.
void node_plane(ObjectFrame f, PlaneNode n, out vec3 normal, out float depth) {
    ivec4 r = rect_of(n);
    float size = float(frame.counts.w);
    vec2 centre = 0.5 * vec2(r.xy + r.zw);
    vec2 half_side = max(0.5 * vec2(r.zw - r.xy), vec2(0.5));
    // z' - a u - b w = c with u = (size (p.a - a_min) / a_ext - centre.x) / half_side.x.
    vec2 slope = n.fit.xy * size / (half_side * f.extent.xy);
    vec3 m = f.v.xyz / f.extent.z - slope.x * f.a.xyz - slope.y * f.b.xyz;
    float d = f.v.w / f.extent.z + n.fit.z
        - n.fit.x * (size * f.a.w / f.extent.x + centre.x) / half_side.x
        - n.fit.y * (size * f.b.w / f.extent.y + centre.y) / half_side.y;
    float len = length(m);
    normal = m / len;
    depth = d / len;
}

// A leaf holds one fitted plane (layers 0), or, where planes across v_r err less (a
// curved body, a depth jump: a spout in front of the body), `layers` of them evenly
// over its depth range, each owning the surface texels in its slab, as the paper's
// planes do. Layer k's plane, and the z' range [lo, hi) of its slab (open at
// both ends of the range, so that every surface texel falls in one slab).
void layer_plane(ObjectFrame f, PlaneNode n, uint k, uint layers, out vec3 normal, out float depth,
                 out vec2 range) {
    float step = (n.m2.w - n.m2.z) / float(layers);
    normal = f.v.xyz;
    depth = f.v.w + (n.m2.z + (float(k) + 0.5) * step) * f.extent.z;
    range = vec2(k == 0u ? -1e30 : n.m2.z + float(k) * step,
                 k + 1u == layers ? 1e30 : n.m2.z + float(k + 1u) * step);
}

// Texels a beam along t_mean lands away from where a plane puts it, for a surface
// residual z' off the node's plane: the ray from the surface meets the plane
// residual z_ext |n . v| / |n . t| along it, and moves its component across v_r.
float plane_error_texels(ObjectFrame f, vec3 normal, float residual) {
    vec3 t = frame.t_mean.xyz;
    vec3 v = f.v.xyz;
    float across = length(t - dot(t, v) * v);
    float along = abs(dot(normal, v)) / max(abs(dot(normal, t)), MIN_CROSS_COS);
    float texel = min(f.extent.x, f.extent.y) / float(frame.counts.w);
    return residual * f.extent.z * across * along / texel;
}
#endif
// The ripple height fields, one value per water vertex: ping-pong buffers of the
// damped wave equation (ripples.comp steps and applies them).
#ifndef WRITES_RIPPLES
#define RIPPLE_ACCESS readonly
#else
#define RIPPLE_ACCESS
#endif
layout(set = 0, binding = BINDING_RIPPLE_A, std430) RIPPLE_ACCESS buffer RippleA { float ripple_a[]; };
layout(set = 0, binding = BINDING_RIPPLE_B, std430) RIPPLE_ACCESS buffer RippleB { float ripple_b[]; };
// Image-space caustic mapping: per object and water vertex (index o * vertices + i),
// where the vertex's refracted light ray first meets the object's surface: world xyz
// and the distance s along the ray, or s < 0 where it meets none, and the surface's
// normal there (image_space_hits.comp writes them, once per vertex).
struct Hit {
    vec4 point;   // xyz: hit, w: s
    vec4 normal;  // xyz: surface normal at the hit
};
#ifdef IMAGE_SPACE_METHOD
// Image-space caustic mapping's own set, after the plane choice's two buffers.
#ifndef WRITES_HITS
readonly
#endif
layout(set = PASS_SET, binding = BINDING_HITS, std430) buffer Hits { Hit hits[]; };
#endif

// x: object index, y: reference plane k (image-space caustic mapping: water vertices),
// z and w: the planes method's batch of beam lists (its first plane and its capacity;
// image-space: the batch's first object, whose hits come first in the hit buffer, and
// whether the planes are fitted).
layout(push_constant) uniform Push { uvec4 indices; } pc;

uint planes() { return frame.counts.x; }
// Whether the caustic map lights the objects (else flat water's even light does, eq4):
// the frame's toggle, or fixed when compiled (CAUSTICS_ON or CAUSTICS_OFF: the camera
// pass's two variants), since lavapipe runs both sides of a branch.
bool caustics_on() {
#if defined(CAUSTICS_OFF)
    return false;
#elif defined(CAUSTICS_ON)
    return true;
#else
    return frame.toggles.x != 0u;
#endif
}
bool refraction_on() { return frame.toggles.y != 0u; }
bool shadows_on() { return frame.toggles.z != 0u; }
// The fitted planes' beam lists take every water triangle for every leaf and layer,
// whatever the quadtree's nodes under its beam hold (tests check the lists' culling
// against it).
bool full_walk() { return frame.toggles.w != 0u; }
bool reflection_on() { return frame.reflection.x > 0.5; }

// The position a vertex shader gives every corner of a triangle it drops: one point
// inside the clip volume, so the triangle has no area and no fragments. A corner outside
// the clip volume would send the triangle through the clipper, which costs lavapipe far
// more than setup's rejection of a zero-area triangle (caustic map 80 -> 60-71 ms,
// `bench -n 16 --fine`).
const vec4 NOWHERE = vec4(-1.0, -1.0, 0.5, 1.0);

vec3 to_box(vec4 a, vec4 b, vec4 v, vec4 extent, vec3 p) {
    return (vec3(dot(p, a.xyz), dot(p, b.xyz), dot(p, v.xyz)) - vec3(a.w, b.w, v.w)) / extent.xyz;
}

vec3 to_texture(ObjectFrame f, vec3 p) { return to_box(f.a, f.b, f.v, f.extent, p); }

// Distance along r to flat object f's plane, or -1 where the ray runs along it or away
// from it.
float to_plane(ObjectFrame f, vec3 origin, vec3 r) {
    float toward = dot(f.plane.xyz, r);
    if (abs(toward) < 1e-6) return -1.0;
    float s = -(dot(f.plane.xyz, origin) + f.plane.w) / toward;
    return s >= 0.0 ? s : -1.0;
}

// The world point at (x', y', z') of object frame f.
vec3 from_texture(ObjectFrame f, vec3 t) {
    vec3 q = vec3(f.a.w, f.b.w, f.v.w) + t * f.extent.xyz;
    return f.a.xyz * q.x + f.b.xyz * q.y + f.v.xyz * q.z;
}

vec3 to_light(LightFrame f, vec3 p) { return to_box(f.a, f.b, f.v, f.extent, p); }

// Light frames by index (pc.indices.y of the light's depth pass): 0 the sun's, 1 t_mean's.
const uint SUN = 0u;
const uint UNDER_WATER = 1u;

LightFrame light_frame(uint light) {
    if (light == SUN) return frame.sun;
    return frame.under_water;
}

// Texels a side of light `light`'s depth map.
int light_map_size(uint light) { return int(light_frame(light).extent.w); }

// The first surface's z' along light `light` at texel t (clamped to the map).
float light_depth(uint light, ivec2 t) {
    int size = light_map_size(light);
    t = clamp(t, ivec2(0), ivec2(size - 1));
    uint i = uint(t.y * size + t.x);
    return light == SUN ? sun_depth[i] : under_water_depth[i];
}

// The tolerance of a depth-map test at a surface whose normal makes cosine cos_n with
// the light, so that a surface does not shadow itself where its depth changes across
// the taps (1.5 texels apart at most): 2 mm, plus two texels' width times the slope's
// tangent (at most 8), in the frame's normalised depth.
float light_tolerance(uint light, float cos_n) {
    LightFrame f = light_frame(light);
    float c = clamp(cos_n, 0.01, 1.0);
    float tangent = min(sqrt(1.0 - c * c) / c, 8.0);
    float texel = max(f.extent.x, f.extent.y) / f.extent.w;
    return (0.002 + 2.0 * texel * tangent) / f.extent.z;
}

// Whether light `light`'s depth map shows world point p first, within `tolerance` (the
// texel holding p). Outside the box's sides nothing is in the way.
bool light_reaches_point(uint light, vec3 p, float tolerance) {
    vec3 c = to_light(light_frame(light), p);
    if (any(lessThan(c.xy, vec2(0.0))) || any(greaterThanEqual(c.xy, vec2(1.0)))) return true;
    return light_depth(light, ivec2(c.xy * float(light_map_size(light)))) >= c.z - tolerance;
}

// How much of world point p, on a surface whose normal makes cosine cos_n with the
// light, light `light` reaches: the share of the four depth-map texels around p
// (bilinear weights) that do not hold a surface in front of it (percentage-closer
// filtering: a shadow's edge is a ramp one texel wide).
float light_reaches(uint light, vec3 p, float cos_n) {
    vec3 c = to_light(light_frame(light), p);
    if (any(lessThan(c.xy, vec2(0.0))) || any(greaterThan(c.xy, vec2(1.0)))) return 1.0;
    float tolerance = light_tolerance(light, cos_n);
    vec2 x = c.xy * float(light_map_size(light)) - 0.5;
    vec2 base = floor(x);
    vec2 w = x - base;
    // The shadowed share, so that a point with no tap in shadow is lit by exactly 1 (and
    // one with every tap in shadow by exactly 0, below the weights' rounding).
    float shadowed = 0.0;
    for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 2; ++i) {
            float d = light_depth(light, ivec2(base) + ivec2(i, j));
            float weight = (i == 0 ? 1.0 - w.x : w.x) * (j == 0 ? 1.0 - w.y : w.y);
            shadowed += d >= c.z - tolerance ? 0.0 : weight;
        }
    }
    float lit = 1.0 - shadowed;
    return lit < 1e-5 ? 0.0 : min(lit, 1.0);
}

// Object o's visibility map at texel t.
float visibility_at(uint o, ivec2 t) {
    uint size = frame.counts.w;
    return visibility[(o * size + uint(t.y)) * size + uint(t.x)];
}

// z'_k: the middle of plane k's slab [k/N, (k+1)/N).
float plane_depth(uint k, uint n) { return (float(k) + 0.5) / float(n); }

// The slab holding normalised depth z; n (no slab) for z outside [0, 1).
uint slab_of(float z, uint n) {
    if (z < 0.0 || z >= 1.0) return n;
    return min(uint(z * float(n)), n - 1u);
}

// Unpolarised Fresnel reflectance from index 1 into index eta.
float fresnel_reflectance(float cos_i, float eta) {
    cos_i = clamp(cos_i, 0.0, 1.0);
    float sin_t2 = (1.0 - cos_i * cos_i) / (eta * eta);
    float cos_t = sqrt(max(0.0, 1.0 - sin_t2));
    float rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    float rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    return 0.5 * (rs * rs + rp * rp);
}

// Albedo at world point p with normal n: constant, or tiles with grout lines on the two
// axes tangent to the surface.
vec3 albedo_at(ObjectFrame f, vec3 p, vec3 n) {
    if (f.albedo.w < 0.5) return f.albedo.rgb;
    vec3 an = abs(n);
    vec2 uv = an.y > max(an.x, an.z) ? p.xz : (an.x > an.z ? p.zy : p.xy);
    vec2 cell = fract(uv / f.tiles.x + 0.5);
    vec2 edge = min(cell, 1.0 - cell) * f.tiles.x;
    return min(edge.x, edge.y) < 0.5 * f.tiles.y ? f.grout.rgb : f.albedo.rgb;
}

uint slab_tile_word(uint object, uvec2 tile, uint k) {
    return ((object * SLAB_TILES + tile.y) * SLAB_TILES + tile.x) * (MAX_PLANES / 32u) + k / 32u;
}

// Where beam list (object, plane k) starts. The lists hold one batch of planes at a
// time, `capacity` planes from plane `first` (a batch fits the device's largest storage
// buffer); every list has room for two entries per triangle (a beam the plane meets
// partly above the water is drawn as two triangles, see CLIPPED_HALF).
uint beam_list_start(uint object, uint k, uint first, uint capacity) {
    return (object * capacity + (k - first)) * 2u * frame.counts.z;
}

// Entry i of the beams plane k meets partly above the water, which list (object, k) holds
// from its end down (the others from its start up): they are drawn apart, by a vertex
// shader that clips them at the water (caustic_clipped.vert), since a shader compiled for
// a CPU (lavapipe) runs both sides of a branch, and one shader for both would cost every
// beam the clipping. A beam takes at most two entries of a list, so the two never meet.
uint clipped_list_entry(uint object, uint k, uint first, uint capacity, uint i) {
    return beam_list_start(object, k, first, capacity) + 2u * frame.counts.z - 1u - i;
}

// The indirect draw of list (object, plane k): of its beams wholly below the water, or of
// those it meets partly above (`clipped`).
uint beam_draw(uint object, uint k, bool clipped) {
    return (clipped ? MAX_OBJECTS * MAX_PLANES : 0u) + object * MAX_PLANES + k;
}

// The beam of water triangle `tri` from the water itself: its corners p and refracted
// edge rays t (DESIGN: t_i = refract(L, n_i, 1/eta)).
void water_beam(uint tri, out vec3 p[3], out vec3 t[3]) {
    float inv_eta = 1.0 / frame.water.x;
    for (int i = 0; i < 3; ++i) {
        uint vi = water_indices[3u * tri + uint(i)];
        p[i] = water_vertices[2u * vi].xyz;
        t[i] = refract(frame.light.xyz, water_vertices[2u * vi + 1u].xyz, inv_eta);
    }
}

// The share of water triangle `tri`'s corners that no crest hides from the sun
// (Surface::sunlit).
float crest_sunlit(uint tri) {
    float lit = 0.0;
    for (int i = 0; i < 3; ++i) lit += water_vertices[2u * water_indices[3u * tri + uint(i)] + 1u].w;
    return lit / 3.0;
}

// The share of water triangle `tri` that the sun reaches: with shadows on, what the
// light visibility pass measured (crests and whatever stands above the water), else
// the crests' share alone.
float beam_sunlit(uint tri) { return shadows_on() ? water_sunlit[tri] : crest_sunlit(tri); }

// The flux Phi = E0 A_w max(0, n_W . -L) T of the beam of water triangle p, times the
// share `sunlit` of it that the sun reaches; 0 for a degenerate triangle. Only the side
// facing the sun takes in light (w points up: the triangles wind counter-clockwise seen
// from above).
float beam_flux_of(vec3 p[3], float sunlit) {
    vec3 w = cross(p[1] - p[0], p[2] - p[0]);
    float area_w = 0.5 * length(w);
    if (!(area_w > 0.0)) return 0.0;
    float cos_w = max(0.0, -dot(w / (2.0 * area_w), frame.light.xyz));
    float transmit = frame.water.z > 0.5 ? 1.0 - fresnel_reflectance(cos_w, frame.water.x) : 1.0;
    return frame.light.w * area_w * cos_w * transmit * sunlit;
}

// Water triangle `tri`'s beam as this frame's `beams` hold it: corners p, edge rays t.
void load_beam(uint tri, out vec3 p[3], out vec3 t[3]) {
    Beam b = beams[tri];
    for (int i = 0; i < 3; ++i) {
        p[i] = b.p[i].xyz;
        t[i] = b.t[i].xyz;
    }
}

// Water triangle `tri`'s beam's flux (beam_flux_of), as `beams` hold it.
float beam_flux(uint tri) { return beams[tri].p[0].w; }

// Where the beam's edge rays, extended both ways, meet the plane dot(x, v) = depth:
// corners q and signed distances s along the rays (s < 0: the plane meets that ray above
// the water, and the part of the intersection triangle there is clipped off, see
// clip_at_water). False where a ray runs parallel to the plane.
bool meet_plane(vec3 p[3], vec3 t[3], vec3 v, float depth, out vec3 q[3], out float s[3]) {
    bool ok = true;
    for (int i = 0; i < 3; ++i) {
        float d = dot(t[i], v);
        ok = ok && abs(d) > 1e-6;
        s[i] = (depth - dot(p[i], v)) / (abs(d) > 1e-6 ? d : 1.0);
        q[i] = p[i] + s[i] * t[i];
    }
    return ok;
}

// How many list entries (triangles) the intersection triangle with corner distances s
// takes once clipped at the water (s >= 0): 1 whole or with two corners cut off (a
// triangle), 2 with one corner cut off (a quadrilateral), 0 entirely above the water.
uint clipped_triangles(float s[3]) {
    uint below = uint(s[0] >= 0.0) + uint(s[1] >= 0.0) + uint(s[2] >= 0.0);
    return below == 2u ? 2u : min(below, 1u);
}

// Whether the plane meets the beam wholly below the water (s >= 0 at every corner): its
// list entry goes on the side caustic.vert draws, the others on the clipped side.
bool wholly_below(float s[3]) { return min(min(s[0], s[1]), s[2]) >= 0.0; }

// The area of one texel of object f's textures, across v_r.
float texel_area(ObjectFrame f) {
    return f.extent.x * f.extent.y / float(frame.counts.w * frame.counts.w);
}

// |A_d|: the area of triangle q across v (beams folded past a focus keep theirs).
float area_across(vec3 q[3], vec3 v) {
    return 0.5 * abs(dot(cross(q[1] - q[0], q[2] - q[0]), v));
}

// Paper eq. 3 at corner `corner` of the triangle a beam draws into object f's caustic
// map: a beam with edge rays t and flux Phi (`flux`, beam_flux_of) meets the receiver
// at q, at distances s along the rays, and I_c is Phi over the beam's cross-section
// across the corner's ray, times e^{-K s}. The planes method's receiver
// is a reference plane across v_r (`on_surface` false): the cross-section is
// |A_d| |t . v_r|, A_d the area of q on the plane, as in the paper. Image-space caustic
// mapping's receiver is the surface itself (`on_surface` true): q lies on it, and the
// cross-section is |A_d| |n . t| / |n . v_r|, n the surface's normal there (eq. 3's
// form would count the surface's tilt against v_r as focusing). The surface's, not the
// hit triangle's: a triangle stretched across a depth discontinuity lies along the rays. A beam whose A_d is under a texel is drawn instead as a small triangle that
// covers exactly one sample, the texel centre nearest its centroid, carrying the beam's
// whole flux. `tex`: the corner's position in the caustic map; `plane_irradiance`:
// flux per area of the plane across v_r. False for a beam without flux (a degenerate
// water triangle, or one the sun does not light): nothing drawn.
bool caustic_corner(ObjectFrame f, vec3 t[3], float flux, vec3 q[3], float s[3],
                    uint corner, bool on_surface, vec3 n, out vec2 tex, out float intensity,
                    out float plane_irradiance) {
    vec3 v = f.v.xyz;
    float area_d = area_across(q, v);
    // Across the ray per area across v_r, on the surface: |n . v| / |n . t|.
    float n_v = abs(dot(n, v));
    float texel = texel_area(f);
    tex = vec2(0.0);
    intensity = 0.0;
    plane_irradiance = 0.0;
    if (!(flux > 0.0)) return false;
    if (area_d >= texel) {
        float absorbed = exp(-frame.water.y * s[corner]);
        plane_irradiance = flux / area_d * absorbed;
        intensity = on_surface ? plane_irradiance * n_v / max(abs(dot(n, t[corner])), MIN_CROSS_COS)
                               : plane_irradiance / abs(dot(t[corner], v));
        tex = to_texture(f, q[corner]).xy;
    } else {
        float absorbed = exp(-frame.water.y * (s[0] + s[1] + s[2]) / 3.0);
        plane_irradiance = flux / texel * absorbed;
        vec3 mean_t = normalize(t[0] + t[1] + t[2]);
        intensity = on_surface ? plane_irradiance * n_v / max(abs(dot(n, mean_t)), MIN_CROSS_COS)
                               : plane_irradiance / abs(dot(mean_t, v));
        // Legs of 1.35 texels around the centre: it is inside, every other centre out.
        const vec2 OFFSETS[3] = vec2[](vec2(-0.45, -0.45), vec2(0.9, -0.45), vec2(-0.45, 0.9));
        float size = float(frame.counts.w);
        vec2 centre = (floor(to_texture(f, (q[0] + q[1] + q[2]) / 3.0).xy * size) + 0.5) / size;
        tex = centre + OFFSETS[corner] / size;
    }
    return true;
}

#ifdef PLANES_METHOD
// Whether an intersection triangle with texel coordinates t0, t1, t2 touches a tile
// where slab k of object o has surface (with a texel to spare). Triangles over more
// than 4 x 4 tiles are kept without looking.
bool lands_on_slab(uint o, uint k, vec2 t0, vec2 t1, vec2 t2) {
    float margin = 1.0 / float(frame.counts.w);
    ivec2 lo = ivec2(floor((min(min(t0, t1), t2) - margin) * float(SLAB_TILES)));
    ivec2 hi = ivec2(floor((max(max(t0, t1), t2) + margin) * float(SLAB_TILES)));
    lo = max(lo, ivec2(0));
    hi = min(hi, ivec2(SLAB_TILES - 1u));
    if (any(lessThan(hi, lo))) return false;
    if (any(greaterThan(hi - lo, ivec2(3)))) return true;
    for (int y = lo.y; y <= hi.y; ++y) {
        for (int x = lo.x; x <= hi.x; ++x) {
            if ((slab_tiles[slab_tile_word(o, uvec2(x, y), k)] & (1u << (k % 32u))) != 0u) return true;
        }
    }
    return false;
}
#endif

// Radiance of the sky along unit direction d, in units of E0 (optics.rs's twin): the
// sky colour overhead, paler toward the horizon (directions below it see the
// horizon's), an aureole round the sun, and the sun's disc, whose radiance delivers E0
// over its solid angle.
vec3 sky_radiance(vec3 d) {
    vec3 zenith = frame.sky.rgb;
    float whitest = max(max(zenith.r, zenith.g), zenith.b);
    vec3 horizon = mix(zenith, vec3(whitest), 0.6);
    vec3 base = mix(horizon, zenith, sqrt(clamp(d.y, 0.0, 1.0)));
    float c = max(dot(d, -frame.light.xyz), 0.0);
    float aureole = 0.5 * pow(c, 12.0) + 2.0 * pow(c, 400.0);
    float disc = c >= cos(SUN_ANGULAR_RADIUS)
        ? 1.0 / (3.14159265 * SUN_ANGULAR_RADIUS * SUN_ANGULAR_RADIUS) : 0.0;
    return (base + vec3(aureole + disc)) * frame.light.w;
}

// A surface above the water as the eye sees it, directly or in the water's
// reflection: diffuse, lit by the sun where its depth map shows the point first (with
// shadows on) and by the ambient light.
vec3 shade_in_air(ObjectFrame f, vec3 p, vec3 n) {
    vec3 albedo = albedo_at(f, p, n);
    float sun = max(0.0, dot(n, -frame.light.xyz));
    if (shadows_on() && sun > 0.0) sun *= light_reaches(SUN, p, sun);
    return albedo * (sun + frame.t_mean.w) * frame.light.w;
}

// Step 3, paper eq. 4: I_o = I_c * I_d + I_a at texel `texel` of object o, with
// I_d = albedo * cos and I_a = albedo * ambient, in units of E0; `path`: the surface's
// path under flat water, from its point up along t_mean to the rest level (the texel's
// own in the shaded map, the eye ray's hit in the camera pass). The caustic
// map's I_c (`ic`) carries green's absorption along each beam; red and blue take theirs
// here, over `path`. Beams reach a texel along paths that differ from it by the waves'
// height and tilt (a few cm), so red is off by about (K_r - K_g) times that (README,
// "Water colour"). With caustics off, I_c is that of flat water lit evenly,
// E0 |L.y| T / |t_mean.y| with T the Fresnel transmittance at the sun's angle and no
// absorption, so that the picture keeps its brightness without the caustic pattern;
// with shadows on, only where the refracted sun reaches (the visibility map).
vec3 eq4(uint o, ivec2 texel, float ic, float path) {
    vec4 d = texelFetch(diffuse_maps[o], texel, 0);
    vec3 colour = exp(-(frame.absorption.rgb - frame.water.y) * path);
    if (!caustics_on()) {
        float cos_l = abs(frame.light.y);
        float transmit = frame.water.z > 0.5 ? 1.0 - fresnel_reflectance(cos_l, frame.water.x) : 1.0;
        ic = frame.light.w * cos_l * transmit / max(abs(frame.t_mean.y), 1e-6);
        if (shadows_on()) ic *= visibility_at(o, texel);
        colour = vec3(1.0);
    }
    return ic * colour * d.rgb * d.a + d.rgb * frame.t_mean.w * frame.light.w;
}

// The path under flat water (eq4's) of a surface point at height y.
float path_under_water(float y) {
    return max(-y, 0.0) / max(abs(frame.t_mean.y), 1e-3);
}

// Eq. 4 at texel `texel` of object o, its path from its depth texture: the shaded map's
// texel.
vec3 shaded_texel(uint o, ivec2 texel) {
    float size = float(frame.counts.w);
    float z = texelFetch(depth_textures[o], texel, 0).r;
    vec3 p = from_texture(objects[o], vec3((vec2(texel) + 0.5) / size, min(z, 1.0)));
    return eq4(o, texel, texelFetch(caustic_maps[o], texel, 0).r, path_under_water(p.y));
}

// Eq. 4 at texture position uv of object o, whose surface there lies `path` under flat
// water: the four texels around uv shaded and weighted as a linear sampler weighs them
// (clamped at the edges), so that eq. 4 is evaluated only where the eye sees it.
vec3 shaded_at(uint o, vec2 uv, float path) {
    float size = float(frame.counts.w);
    int last = int(frame.counts.w) - 1;
    vec2 f = uv * size - 0.5;
    vec2 w = fract(f);
    ivec2 lo = clamp(ivec2(floor(f)), ivec2(0), ivec2(last));
    ivec2 hi = clamp(ivec2(floor(f)) + 1, ivec2(0), ivec2(last));
    // x: (i, j+1), y: (i+1, j+1), z: (i+1, j), w: (i, j), of the four texels around uv:
    // gathered at their shared corner, so that the sampler's sub-texel rounding picks
    // the same four as lo and hi.
    vec4 ic = textureGather(caustic_maps[o], (floor(f) + 1.0) / size, 0);
    vec3 below = mix(eq4(o, lo, ic.w, path), eq4(o, ivec2(hi.x, lo.y), ic.z, path), w.x);
    vec3 above = mix(eq4(o, ivec2(lo.x, hi.y), ic.x, path), eq4(o, hi, ic.y, path), w.x);
    return mix(below, above, w.y);
}

// Linear radiance to the display's range (applied before the sRGB target encodes).
vec3 tone_map(vec3 c) { return vec3(1.0) - exp(-frame.sky.w * c); }
