#version 450
// Fitted planes, the beam lists, in two steps (one source, one define each):
// - LIGHT_BOUNDS: per water vertex (pc.indices.y of them), the slope t.xz / -t.y of its
//   refracted light ray and its height, into the frame's least and greatest
//   (light_bounds);
// - otherwise, per leaf (FIT_LIST_CHUNKS workgroups each): the water triangles whose
//   beams can land on its texels, found by following the leaf's corners back up to the
//   water within those bounds (water_cells). Each (triangle, leaf) whose beam lands
//   within the leaf's texels goes on the leaf's object's list (room for pc.indices.w),
//   for each layer of a sliced leaf, twice where the plane meets the beam partly above
//   the water. The water has pc.indices.y cells a side, two triangles each.
#define WRITES_BEAM_LISTS
#define WRITES_PLANE_STATS
#define FITTED_PLANES
#include "common.glsl"

layout(local_size_x = 64) in;

#ifdef LIGHT_BOUNDS
// The workgroup's least and greatest keys, gathered here first: one invocation in 64 then
// meets the frame's bounds with atomics (every invocation's atomics on the same six
// words took about a third of the beam lists' time on lavapipe).
shared uvec3 least[64];
shared uvec3 greatest[64];

void main() {
    uint i = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x
        + gl_GlobalInvocationID.x;
    uvec3 key_lo = uvec3(0xffffffffu);
    uvec3 key_hi = uvec3(0u);
    if (i < pc.indices.y) {
        vec3 p = water_vertices[2u * i].xyz;
        vec3 t = refract(frame.light.xyz, water_vertices[2u * i + 1u].xyz, 1.0 / frame.water.x);
        // A ray almost along the water has a slope of up to 1e6: every leaf then takes
        // about the whole water (water_cells clamps its box to it).
        vec2 m = t.xz / max(-t.y, 1e-6);
        key_lo = uvec3(order_key(m.x), order_key(m.y), order_key(p.y));
        key_hi = key_lo;
    }
    uint l = gl_LocalInvocationIndex;
    least[l] = key_lo;
    greatest[l] = key_hi;
    barrier();
    // Eight invocations gather eight keys each, then the first gathers theirs.
    if (l < 8u) {
        for (uint k = 1u; k < 8u; ++k) {
            key_lo = min(key_lo, least[8u * l + k]);
            key_hi = max(key_hi, greatest[8u * l + k]);
        }
        key_lo = min(key_lo, least[8u * l]);
        key_hi = max(key_hi, greatest[8u * l]);
    }
    barrier();
    if (l < 8u) {
        least[l] = key_lo;
        greatest[l] = key_hi;
    }
    barrier();
    if (l != 0u) return;
    for (uint k = 1u; k < 8u; ++k) {
        key_lo = min(key_lo, least[k]);
        key_hi = max(key_hi, greatest[k]);
    }
    atomicMin(light_bounds[0].x, key_lo.x);
    atomicMin(light_bounds[0].y, key_lo.y);
    atomicMin(light_bounds[0].z, key_lo.z);
    atomicMax(light_bounds[1].x, key_hi.x);
    atomicMax(light_bounds[1].y, key_hi.y);
    atomicMax(light_bounds[1].z, key_hi.z);
}
#else

// Texels of slack around a footprint: the one-texel splat of a beam under a texel lands
// on the texel centre nearest its centroid.
const float MARGIN = 1.5;

// Whether the texel box lo..hi (texel units) touches rect r, with MARGIN to spare.
bool touches(vec2 lo, vec2 hi, ivec4 r) {
    return all(lessThanEqual(lo - MARGIN, vec2(r.zw))) && all(greaterThanEqual(hi + MARGIN, vec2(r.xy)));
}

float max4(vec4 v) { return max(max(v.x, v.y), max(v.z, v.w)); }
float min4(vec4 v) { return min(min(v.x, v.y), min(v.z, v.w)); }

// How far (metres, in x and z) a point of a beam's triangle on the plane
// dot(x, normal) = depth (over depths `depths`) may lie off the positive combinations
// of its rays from its water triangle (see water_cells), or -1 where it is not bounded.
// Rays are p + u (m, -1) for slopes m within the frame's bounds. Where each water
// triangle lies on one side of the plane, every corner meets it at u of one sign: none.
// A water triangle the plane passes through has its corners within diam of the plane,
// so they meet it within u = diam / |normal . (m, -1)|, of either sign, and the part of
// the triangle below the water lies off the positive combinations by at most that
// times the spread of the slopes. A plane some ray runs along: not bounded.
vec2 off_rays(vec3 normal, vec2 depths, vec2 m_lo, vec2 m_hi, vec2 heights, vec2 water,
              uint cells) {
    float along_lo = 1e30, along_hi = -1e30;
    for (int c = 0; c < 4; ++c) {
        vec2 m = vec2((c & 1) != 0 ? m_hi.x : m_lo.x, (c & 2) != 0 ? m_hi.y : m_lo.y);
        float a = dot(normal, vec3(m.x, -1.0, m.y));
        along_lo = min(along_lo, a);
        along_hi = max(along_hi, a);
    }
    float along = along_lo > 0.0 ? along_lo : -along_hi;
    if (!(along > 1e-4)) return vec2(-1.0);
    float ahead_lo = 1e30, ahead_hi = -1e30;
    for (int c = 0; c < 16; ++c) {
        vec3 p = vec3(((c & 1) != 0 ? 0.5 : -0.5) * water.x, (c & 2) != 0 ? heights.y : heights.x,
                      ((c & 4) != 0 ? 0.5 : -0.5) * water.y);
        float a = ((c & 8) != 0 ? depths.y : depths.x) - dot(normal, p);
        ahead_lo = min(ahead_lo, a);
        ahead_hi = max(ahead_hi, a);
    }
    // Within rounding of the plane (a wall through the water's edge) counts as either side.
    float slack = 1e-5 * (abs(depths.x) + abs(depths.y) + length(water) + abs(heights.x) + abs(heights.y));
    if (ahead_lo >= -slack || ahead_hi <= slack) return vec2(0.0);
    vec2 cell = water / float(cells);
    float diam = length(vec3(cell.x, heights.y - heights.x, cell.y));
    return diam / along * (m_hi - m_lo);
}

// The water cells [x0, x1) x [y0, y1) (of `cells` a side) of every water triangle whose
// beam can land on leaf n (its plane dot(x, normal) = depth, or its layers'). A point
// of a beam's triangle on a plane the beam meets below the water is a point p' of the
// water triangle plus a positive combination of its corners' rays, so its slope
// t.xz / -t.y lies within the corners' bounds, and p' at a height within the water's.
// Back up from each corner x of the leaf's patch (its plane over its texels widened by
// MARGIN, or the box of its depths for a sliced leaf), p' = x - (h - x.y) m for such a
// slope m and height h: the cells holding that box over all corners, widened by
// off_rays (a plane through the water), and one more each side for rounding; the whole
// water where a ray may run along the plane.
ivec4 water_cells(ObjectFrame f, PlaneNode n, ivec4 r, uint cells, vec3 normal, float depth) {
    if (full_walk()) return ivec4(0, 0, ivec2(cells));
    vec3 lo_key = vec3(from_order_key(light_bounds[0].x), from_order_key(light_bounds[0].y),
                       from_order_key(light_bounds[0].z));
    vec3 hi_key = vec3(from_order_key(light_bounds[1].x), from_order_key(light_bounds[1].y),
                       from_order_key(light_bounds[1].z));
    // Water vertex 0 is the surface's corner (-x/2, -z/2).
    vec2 water = -2.0 * water_vertices[0].xz;
    bool sliced = n.m1.w >= 0.5;
    vec2 depths = vec2(depth);
    if (sliced) {
        normal = f.v.xyz;
        depths = f.v.w + n.m2.zw * f.extent.z;
    }
    vec2 off = off_rays(normal, depths, lo_key.xy, hi_key.xy, vec2(lo_key.z, hi_key.z), water, cells);
    if (off.x < 0.0) return ivec4(0, 0, ivec2(cells));
    vec2 m_lo = lo_key.xy, m_hi = hi_key.xy;
    float size = float(frame.counts.w);
    vec2 lo = vec2(1e30), hi = vec2(-1e30);
    for (int c = 0; c < 8; ++c) {
        if (!sliced && c >= 4) break;
        vec2 x = vec2((c & 1) != 0 ? float(r.z) + MARGIN : float(r.x) - MARGIN,
                      (c & 2) != 0 ? float(r.w) + MARGIN : float(r.y) - MARGIN);
        float z = sliced ? ((c & 4) != 0 ? n.m2.w : n.m2.z)
                         : n.fit.z + dot(n.fit.xy, node_coords(r, x));
        vec3 p = from_texture(f, vec3(x / size, z));
        // (h - p.y) m over both ranges takes its extremes at their ends.
        vec2 rise = vec2(lo_key.z, hi_key.z) - p.y;
        vec4 along_x = vec4(rise.x * m_lo.x, rise.x * m_hi.x, rise.y * m_lo.x, rise.y * m_hi.x);
        vec4 along_z = vec4(rise.x * m_lo.y, rise.x * m_hi.y, rise.y * m_lo.y, rise.y * m_hi.y);
        lo = min(lo, p.xz - vec2(max4(along_x), max4(along_z)));
        hi = max(hi, p.xz - vec2(min4(along_x), min4(along_z)));
    }
    vec2 a = floor(((lo - off) / water + 0.5) * float(cells)) - 1.0;
    vec2 b = floor(((hi + off) / water + 0.5) * float(cells)) + 2.0;
    // NaN-proof: a bound that is not a number takes the whole water.
    a = all(greaterThanEqual(a, vec2(-1e9))) ? a : vec2(0.0);
    b = all(lessThanEqual(b, vec2(1e9))) ? b : vec2(float(cells));
    return ivec4(clamp(a, vec2(0.0), vec2(float(cells))), clamp(b, vec2(0.0), vec2(float(cells))));
}

// Whether a beam over texels lo..hi (widened by MARGIN) of object o's leaf rect r can
// land on surface in the slab `range` of one of the leaf's layers (layer_plane; every
// depth for a leaf without layers): whether a node under it holds depths in that slab,
// of the finest level (at most `levels`) at which at most 4 x 4 nodes cover the beam.
// A curved body sliced whole: each beam is drawn only on the layers under it, as the
// even planes' slab tiles keep theirs; a flat one: only where it has texels (an oblique
// floor or a wall fills half its texture or less).
bool slab_under(uint o, vec2 range, uint levels, vec2 lo, vec2 hi, ivec4 r) {
    vec2 a = max(lo - MARGIN, vec2(r.xy));
    vec2 b = min(hi + MARGIN, vec2(r.zw) - 0.5);
    // Loops of fixed trip counts, without early exits: with them, lavapipe listed a
    // beam or not depending on the beams run beside it (the culled and the full walk's
    // lists differed, tests/fitted_planes.rs).
    // The finest level whose nodes are over a third of the box a side: at most 4 of
    // them cover it.
    float size = float(frame.counts.w);
    float widest = max(max(b.x - a.x, b.y - a.y), 1e-3);
    uint level = uint(clamp(floor(log2(3.0 * size / widest) - 1e-3), 0.0, float(levels)));
    float per_texel = float(1u << level) / size;
    ivec2 first = max(ivec2(floor(a * per_texel)), ivec2(0));
    ivec2 last = min(ivec2(floor(b * per_texel)), ivec2((1 << level) - 1));
    bool holds = false;
    for (int i = 0; i < 16; ++i) {
        ivec2 xy = first + ivec2(i & 3, i >> 2);
        if (all(lessThanEqual(xy, last))) {
            vec4 m2 = nodes[o * FIT_NODES + node_index(level, uvec2(xy))].m2;
            // An empty node's range is (1e30, -1e30): it holds no slab.
            holds = holds || (m2.z < range.y && m2.w >= range.x);
        }
    }
    return holds;
}

// Layer l's plane of leaf n and its slab's range (its fitted plane, and every depth,
// where it has no layers).
void leaf_plane(ObjectFrame f, PlaneNode n, uint l, uint layers, vec3 fitted_normal,
                float fitted_depth, out vec3 normal, out float depth, out vec2 range) {
    normal = fitted_normal;
    depth = fitted_depth;
    range = vec2(-1e30, 1e30);
    if (layers > 0u) layer_plane(f, n, l, layers, normal, depth, range);
}

// The leaf's water cells, found once per workgroup.
shared ivec4 leaf_cells;

void main() {
    uint node = fitted_leaves[gl_WorkGroupID.x];
    uint o = node / FIT_NODES;
    uint capacity = pc.indices.w;
    uint cells = pc.indices.y;
    PlaneNode n = nodes[node];
    ObjectFrame f = objects[o];
    ivec4 r = rect_of(n);
    float size = float(frame.counts.w);
    uint layers = uint(n.m1.w);
    vec3 fitted_normal;
    float fitted_depth;
    node_plane(f, n, fitted_normal, fitted_depth);
    if (gl_LocalInvocationIndex == 0u) leaf_cells = water_cells(f, n, r, cells, fitted_normal, fitted_depth);
    barrier();
    if (gl_WorkGroupID.y == 0u && gl_LocalInvocationIndex < max(layers, 1u)) {
        uint l = gl_LocalInvocationIndex;
        vec3 normal;
        float depth;
        vec2 range;
        leaf_plane(f, n, l, layers, fitted_normal, fitted_depth, normal, depth, range);
        leaf_planes[gl_WorkGroupID.x * FIT_MAX_LAYERS + l] = vec4(normal, depth);
    }
    ivec4 w = leaf_cells;
    uint across = uint(max(w.z - w.x, 0));
    uint count = 2u * across * uint(max(w.w - w.y, 0));
    uint stride = gl_WorkGroupSize.x * gl_NumWorkGroups.y;
    uint levels = fit_levels();
    for (uint k = gl_WorkGroupID.y * gl_WorkGroupSize.x + gl_LocalInvocationIndex; k < count;
         k += stride) {
        uint cell = k >> 1u;
        uint tri = 2u * ((uint(w.y) + cell / across) * cells + uint(w.x) + cell % across) + (k & 1u);
        // A beam without flux (in a shadow, facing away from the sun) draws nothing.
        if (!(beam_flux(tri) > 0.0)) continue;
        vec3 p[3];
        vec3 t[3];
        load_beam(tri, p, t);
        for (uint l = 0u; l < max(layers, 1u); ++l) {
            vec3 normal;
            float depth;
            vec2 range;
            leaf_plane(f, n, l, layers, fitted_normal, fitted_depth, normal, depth, range);
            vec3 q[3];
            float s[3];
            if (!meet_plane(p, t, normal, depth, q, s)) continue;
            uint entries = clipped_triangles(s);
            if (entries == 0u) continue;
            vec2 t0 = to_texture(f, q[0]).xy * size, t1 = to_texture(f, q[1]).xy * size,
                 t2 = to_texture(f, q[2]).xy * size;
            vec2 lo = min(min(t0, t1), t2), hi = max(max(t0, t1), t2);
            if (!touches(lo, hi, r)) continue;
            if (!full_walk() && !slab_under(o, range, levels, lo, hi, r)) continue;
            // The leaf's slot, and its layer in the high half.
            uint leaf = gl_WorkGroupID.x | (l << 16) | (layers == 0u ? LEAF_ON_SURFACE : 0u);
            // Beams met wholly below the water on one side of the list (counted in z),
            // the others on the other (in w), for the draws of the two (caustic.vert).
            bool whole = wholly_below(s);
            uint slot = whole ? atomicAdd(plane_stats[o].z, 1u) : atomicAdd(plane_stats[o].w, entries);
            uint side = fitted_list_side(o, !whole, capacity);
            if (slot < capacity) fitted_beams[side + slot] = uvec2(tri, leaf);
            if (entries == 2u && slot + 1u < capacity)
                fitted_beams[side + slot + 1u] = uvec2(tri | CLIPPED_HALF, leaf);
        }
    }
}
#endif
