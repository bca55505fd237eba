#version 450
// Fitted planes, the beam lists: for one water triangle of object pc.indices.x, every
// leaf plane (each layer of a sliced leaf) where its beam lands within the leaf's texels. The walk descends the
// object's quadtree only into nodes that the beam's footprint over the depths its
// leaves' planes take (planes across v_r at the nearest and farthest) touches. Each (triangle, leaf) goes on the object's list (room for
// pc.indices.w), twice where the plane meets the beam partly above the water. The
// dispatch may be two-dimensional.
#define WRITES_BEAM_LISTS
#define WRITES_PLANE_STATS
#define FITTED_PLANES
#include "common.glsl"

layout(local_size_x = 64) in;

// Texels of slack around a footprint: the one-texel splat of a beam under a texel lands
// on the texel centre nearest its centroid.
const float MARGIN = 1.5;

// Whether the texel box lo..hi (texel units) touches rect r, with MARGIN to spare.
bool touches(vec2 lo, vec2 hi, ivec4 r) {
    return all(lessThanEqual(lo - MARGIN, vec2(r.zw))) && all(greaterThanEqual(hi + MARGIN, vec2(r.xy)));
}

// The beam's footprint across v_r, in texels, between normalised depths z0 and z1: the
// box around its intersection triangles with the planes across v_r at both (the beam
// between them lies in their hull). Corner i's texel position is affine in the depth,
// c[i] + z d[i] (see main).
void footprint(vec2 c[3], vec2 d[3], float z0, float z1, out vec2 lo, out vec2 hi) {
    lo = vec2(1e30);
    hi = vec2(-1e30);
    for (int i = 0; i < 3; ++i) {
        vec2 a = c[i] + z0 * d[i], b = c[i] + z1 * d[i];
        lo = min(lo, min(a, b));
        hi = max(hi, max(a, b));
    }
}

void main() {
    uint o = pc.indices.x;
    uint capacity = pc.indices.w;
    uint tri = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x
        + gl_GlobalInvocationID.x;
    // A beam in a crest's shadow carries nothing (caustic_corner would draw nothing).
    if (tri >= frame.counts.z || !(beam_sunlit(tri) > 0.0)) return;
    uint base = o * FIT_NODES;
    if (nodes[base].state.x == NODE_NONE) return;
    ObjectFrame f = objects[o];
    float size = float(frame.counts.w);
    vec3 p[3];
    vec3 t[3];
    load_beam(tri, p, t);
    // Where each edge ray crosses depth z' across v_r, in texels: c + z' d. A ray running
    // across v_r has no such point: then every node's footprint is taken as touching.
    vec2 c[3], d[3];
    bool known = true;
    for (int i = 0; i < 3; ++i) {
        float along = dot(t[i], f.v.xyz);
        known = known && abs(along) > 1e-6;
        along = abs(along) > 1e-6 ? along : 1.0;
        vec2 dir = vec2(dot(t[i], f.a.xyz), dot(t[i], f.b.xyz)) / f.extent.xy * size;
        c[i] = to_texture(f, p[i]).xy * size + (f.v.w - dot(p[i], f.v.xyz)) / along * dir;
        d[i] = f.extent.z / along * dir;
    }
    // Depth-first: at most three siblings wait per level.
    uint stack[4u * FIT_MAX_LEVELS + 4u];
    uint top = 0u;
    stack[top++] = base;
    while (top > 0u) {
        uint node = stack[--top];
        PlaneNode n = nodes[node];
        ivec4 r = rect_of(n);
        if (n.state.x == NODE_SPLIT) {
            vec2 lo, hi;
            footprint(c, d, n.reach.x - 1e-3, n.reach.y + 1e-3, lo, hi);
            // A leaf's triangle runs between the rays' crossings of its plane, which may lie
            // outside the depths its plane takes over its texels (more so the more the
            // light grazes it; fit_planes.comp keeps that above 8.6 degrees): a beam is
            // only passed by where it stays its own size (and two texels) away.
            vec2 slack = hi - lo + 2.0;
            if (known && !touches(lo - slack, hi + slack, r)) continue;
            uvec2 xy = 2u * uvec2(n.state.w & 0xffffu, n.state.w >> 16);
            for (uint c = 0u; c < 4u; ++c) {
                uint k = base + node_index(n.state.z + 1u, xy + uvec2(c & 1u, c >> 1));
                if (nodes[k].state.x != NODE_NONE) stack[top++] = k;
            }
        } else if (n.state.x == NODE_LEAF) {
            uint layers = uint(n.m1.w);
            for (uint k = 0u; k < max(layers, 1u); ++k) {
                vec3 normal;
                float depth;
                vec2 range;
                if (layers == 0u) {
                    node_plane(f, n, normal, depth);
                } else {
                    layer_plane(f, n, k, layers, normal, depth, range);
                }
                vec3 q[3];
                float s[3];
                if (!meet_plane(p, t, normal, depth, q, s)) continue;
                uint entries = clipped_triangles(s);
                if (entries == 0u) continue;
                vec2 t0 = to_texture(f, q[0]).xy * size, t1 = to_texture(f, q[1]).xy * size,
                     t2 = to_texture(f, q[2]).xy * size;
                if (!touches(min(min(t0, t1), t2), max(max(t0, t1), t2), r)) continue;
                uint slot = atomicAdd(plane_stats[o].z, entries);
                // The leaf, and its layer in the high half.
                uint leaf = (node - base) | (k << 16);
                if (slot < capacity) fitted_beams[o * capacity + slot] = uvec2(tri, leaf);
                if (entries == 2u && slot + 1u < capacity)
                    fitted_beams[o * capacity + slot + 1u] = uvec2(tri | CLIPPED_HALF, leaf);
            }
        }
    }
}
