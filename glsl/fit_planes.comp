#version 450
// Fitted planes, built from every object's depth texture whenever it is drawn anew
// (one source, one define each step):
// - FIT_CELLS: per finest node, the sums of its surface texels and their plane;
// - FIT_MERGE: per node of level pc.indices.y, its four children's sums, moved into its
//   own coordinates, and its plane;
// - FIT_RESIDUAL: per finest node, the worst |z' - plane| of every node above it;
// - FIT_SELECT: one invocation picks the leaves of all objects: from the roots, while
//   leaves exceed the tolerance (pc.indices.z, float bits; errors in texels,
//   plane_error_texels) and the frame's planes stay within the budget (pc.indices.y),
//   the leaf whose step takes the most error off the most texels per plane takes it: a
//   split into its children, or one more plane across v_r (layer_plane), whichever
//   takes more off per plane (a finest leaf can only be sliced). Each leaf lies on its
//   fitted plane or on one or more across v_r, whichever errs less; then each object's
//   march depths, where its planes lie (image-space caustic mapping marches there);
// - FIT_RESET: each frame, whether the planes were chosen anew or kept (the depth
//   textures were), the counters the beam lists fill and the light's bounds;
// - FIT_DRAWS: per object, the indirect draws of its beam list's two sides
//   (fitted_beams.comp counts the beams; the list holds pc.indices.w).
// Cells and residuals dispatch an invocation per finest node (x) and object (y).
#define FITTED_PLANES
#define WRITES_PLANE_NODES
#define WRITES_PLANE_STATS
#define WRITES_BEAM_LISTS
#include "common.glsl"

layout(local_size_x = 64) in;

#if defined(FIT_CELLS) || defined(FIT_RESIDUAL)
// This invocation's finest node, of object gl_GlobalInvocationID.y; false past the last.
// One invocation walks a node's texels: no shared memory or barriers, which cost more
// than the sums on some devices.
bool cell(out uvec2 xy) {
    uint side = 1u << fit_levels();
    uint id = gl_GlobalInvocationID.x;
    xy = uvec2(id % side, id / side);
    return id < side * side;
}
#endif

#ifdef FIT_CELLS
void main() {
    uint o = gl_GlobalInvocationID.y;
    uint levels = fit_levels();
    uvec2 xy;
    if (!cell(xy)) return;
    ivec4 r = node_rect(levels, xy);
    PlaneNode n;
    n.m0 = vec4(0.0);
    n.m1 = vec4(0.0);
    n.m2 = vec4(0.0, 0.0, 1e30, -1e30);
    for (int y = r.y; y < r.w; ++y) {
        for (int x = r.x; x < r.z; ++x) {
            float z = texelFetch(depth_textures[o], ivec2(x, y), 0).r;
            if (!(z < 1.0)) continue;
            vec2 uw = node_coords(r, vec2(x, y) + 0.5);
            n.m0 += vec4(1.0, uw, z);
            n.m1 += vec4(uw.x * uw.x, uw.y * uw.y, uw.x * uw.y, 0.0);
            n.m2.xy += uw * z;
            n.m2.z = min(n.m2.z, z);
            n.m2.w = max(n.m2.w, z);
        }
    }
    n.state = uvec4(NODE_NONE, 0u, levels, xy.x | (xy.y << 16));
    n.fit = vec4(solve_fit(n), 0.0);
    nodes[o * FIT_NODES + node_index(levels, xy)] = n;
}
#endif

#ifdef FIT_MERGE
void main() {
    uint l = pc.indices.y;
    uint per_object = 1u << (2u * l);
    uint id = gl_GlobalInvocationID.x;
    if (id >= per_object * frame.counts.y) return;
    uint o = id / per_object;
    uint side = 1u << l;
    uvec2 xy = uvec2((id % per_object) % side, (id % per_object) / side);
    ivec4 r = node_rect(l, xy);
    vec2 lo = vec2(r.xy), hi = vec2(r.zw);
    vec2 centre = 0.5 * (lo + hi), half_side = max(0.5 * (hi - lo), vec2(0.5));
    PlaneNode n;
    n.m0 = vec4(0.0);
    n.m1 = vec4(0.0);
    n.m2 = vec4(0.0, 0.0, 1e30, -1e30);
    for (uint c = 0u; c < 4u; ++c) {
        uvec2 cxy = 2u * xy + uvec2(c & 1u, c >> 1);
        PlaneNode k = nodes[o * FIT_NODES + node_index(l + 1u, cxy)];
        if (!(k.m0.x > 0.0)) continue;
        // The child's coordinates in the parent's: u = s u_c + d.
        ivec4 cr = node_rect(l + 1u, cxy);
        vec2 clo = vec2(cr.xy), chi = vec2(cr.zw);
        vec2 s = max(0.5 * (chi - clo), vec2(0.5)) / half_side;
        vec2 d = (0.5 * (clo + chi) - centre) / half_side;
        float count = k.m0.x;
        n.m0 += vec4(count, s.x * k.m0.y + d.x * count, s.y * k.m0.z + d.y * count, k.m0.w);
        n.m1.x += s.x * s.x * k.m1.x + 2.0 * s.x * d.x * k.m0.y + d.x * d.x * count;
        n.m1.y += s.y * s.y * k.m1.y + 2.0 * s.y * d.y * k.m0.z + d.y * d.y * count;
        n.m1.z += s.x * s.y * k.m1.z + s.x * d.y * k.m0.y + d.x * s.y * k.m0.z + d.x * d.y * count;
        n.m2.x += s.x * k.m2.x + d.x * k.m0.w;
        n.m2.y += s.y * k.m2.y + d.y * k.m0.w;
        n.m2.z = min(n.m2.z, k.m2.z);
        n.m2.w = max(n.m2.w, k.m2.w);
    }
    n.state = uvec4(NODE_NONE, 0u, l, xy.x | (xy.y << 16));
    n.fit = vec4(solve_fit(n), 0.0);
    nodes[o * FIT_NODES + node_index(l, xy)] = n;
}
#endif

#ifdef FIT_RESIDUAL
void main() {
    uint o = gl_GlobalInvocationID.y;
    uint levels = fit_levels();
    uvec2 xy;
    if (!cell(xy)) return;
    ivec4 r = node_rect(levels, xy);
    // Each level's plane and rect, from the root down to this node.
    vec4 fits[FIT_MAX_LEVELS + 1u];
    ivec4 rects[FIT_MAX_LEVELS + 1u];
    float worst[FIT_MAX_LEVELS + 1u];
    for (uint l = 0u; l <= levels; ++l) {
        uvec2 a = xy >> (levels - l);
        fits[l] = nodes[o * FIT_NODES + node_index(l, a)].fit;
        rects[l] = node_rect(l, a);
        worst[l] = 0.0;
    }
    for (int y = r.y; y < r.w; ++y) {
        for (int x = r.x; x < r.z; ++x) {
            float z = texelFetch(depth_textures[o], ivec2(x, y), 0).r;
            if (!(z < 1.0)) continue;
            for (uint l = 0u; l <= levels; ++l) {
                vec2 uw = node_coords(rects[l], vec2(x, y) + 0.5);
                float plane = fits[l].z + fits[l].x * uw.x + fits[l].y * uw.y;
                worst[l] = max(worst[l], abs(z - plane));
            }
        }
    }
    // Non-negative floats order as their bits do.
    for (uint l = 0u; l <= levels; ++l) {
        if (worst[l] > 0.0) {
            uint node = o * FIT_NODES + node_index(l, xy >> (levels - l));
            atomicMax(nodes[node].state.y, floatBitsToUint(worst[l]));
        }
    }
}
#endif

#ifdef FIT_SELECT
// One invocation chooses. The frontier: the current leaves, each with its step's
// priority (-1 where none is due) and the planes the step adds, kept here so that each
// step's search reads no node.
shared uint frontier[MAX_PLANE_BUDGET];
shared float frontier_error[MAX_PLANE_BUDGET];
shared uint frontier_cost[MAX_PLANE_BUDGET];

// A node's error in texels sliced into `layers` planes across v_r.
float sliced_error(ObjectFrame f, PlaneNode n, uint layers) {
    return plane_error_texels(f, f.v.xyz, 0.5 * (n.m2.w - n.m2.z) / float(layers));
}

// Child c of a node, as an index into every object's nodes.
uint child(uint node, uint c) {
    uint o = node / FIT_NODES;
    uvec4 s = nodes[node].state;
    uvec2 xy = 2u * uvec2(s.w & 0xffffu, s.w >> 16) + uvec2(c & 1u, c >> 1);
    return o * FIT_NODES + node_index(s.z + 1u, xy);
}

// A node's error on the better of its fitted plane and one plane across v_r, and
// which (`sliced`). A fit the sunlight grazes (within 8.6 degrees) turns each beam into
// a long sliver across its texels, drawn whole and kept only inside them: a plane
// across v_r costs less there, and errs less where a steep fit spans a depth jump.
float node_choice(uint node, out bool sliced) {
    PlaneNode n = nodes[node];
    ObjectFrame f = objects[node / FIT_NODES];
    vec3 normal;
    float depth;
    node_plane(f, n, normal, depth);
    // Its fitted plane's error: its worst residual, as plane_error_texels counts it.
    float fitted = plane_error_texels(f, normal, uintBitsToFloat(n.state.y));
    float across = sliced_error(f, n, 1u);
    bool grazed = abs(dot(normal, frame.t_mean.xyz)) < 0.15;
    sliced = across < fitted || grazed;
    return sliced ? across : fitted;
}

// The planes a step on node adds, and its error afterwards through `after` (-1 where no
// step improves it); `slice`: the step slices it into one more layer across v_r, else it
// splits it into its children with surface (their errors weighted by their texels). A
// node is sliced where that takes more error off per plane than splitting does (a
// curved body, whose children keep most of its depth range) and where it cannot split
// (a finest node: a depth jump); a node of two or more layers is only sliced further.
uint step_cost(uint node, uint levels, out float after, out bool slice) {
    PlaneNode n = nodes[node];
    uint layers = uint(n.m1.w);
    slice = true;
    after = -1.0;
    if (layers < FIT_MAX_LAYERS) {
        float e = sliced_error(objects[node / FIT_NODES], n, layers == 0u ? 2u : layers + 1u);
        if (e < n.fit.w) after = e;
    }
    if (n.state.z >= levels || layers >= 2u) return 1u;
    uint children = 0u;
    float split = 0.0;
    for (uint c = 0u; c < 4u; ++c) {
        uint k = child(node, c);
        if (!(nodes[k].m0.x > 0.0)) continue;
        children++;
        bool sliced;
        split += node_choice(k, sliced) * nodes[k].m0.x;
    }
    split /= n.m0.x;
    uint cost = children - 1u;
    // Error taken off per plane added (the texels are the node's either way).
    float by_slice = after >= 0.0 ? 0.5 * (n.fit.w - after) : -1.0;
    float by_split = max(n.fit.w - split, 0.0) / float(cost + 1u);
    if (by_slice > by_split) return 1u;
    slice = false;
    after = split;
    return cost;
}

// How much a step on node is worth: the error it takes off, times the texels it takes
// it off, per plane it adds (so that a floor split off a wall goes before a curved
// spout that stays over the tolerance); -1 for a node within the tolerance or one no
// step improves. A step that improves nothing still goes, last, while the budget lasts.
float priority(uint node, uint cost, float after, float tolerance) {
    PlaneNode n = nodes[node];
    if (n.fit.w <= tolerance || !(after >= 0.0)) return -1.0;
    float gain = max(n.fit.w - after, 0.0) * n.m0.x / float(cost + 1u);
    return gain + 1e-6 * n.fit.w;
}

// Puts a node with surface on the frontier at slot i, on the better of its fitted plane
// and one plane across v_r.
void put(uint i, uint node, uint levels, float tolerance) {
    bool sliced;
    float e = node_choice(node, sliced);
    nodes[node].m1.w = sliced ? 1.0 : 0.0;
    nodes[node].fit.w = e;
    frontier[i] = node;
    float after;
    bool slice;
    uint cost = step_cost(node, levels, after, slice);
    frontier_cost[i] = cost;
    frontier_error[i] = priority(node, cost, after, tolerance);
}

// Object o's march depths (march_depths, march_counts): the depths z' its leaves' planes
// lie at, nearest first, for image-space caustic mapping's march. A sliced leaf gives
// its planes across v_r and the far end of its depth range, a leaf on its fitted plane
// the far end alone (a ray over it crosses the plane once: one sample behind it
// brackets the crossing). Depths within MARCH_MERGE of one taken are one sample. An
// object marched at fewer than AUTO_MARCH_SAMPLES (leaves on fitted planes, each one
// depth) also takes that many evenly over its surface's depths: between two far ends a
// ray may pass behind a thin part unseen, and no object is sampled by fewer depths
// than the camera pass's march takes with fitted planes. A flat object is met at its
// plane, not marched, and keeps its one. Past MARCH_DEPTHS of them, as many evenly
// over the object's surface, to its far end.
const float MARCH_MERGE = 1e-4;

// Puts z among object `base`'s m depths, nearest first, unless one within MARCH_MERGE
// is there; false where it would be one past MARCH_DEPTHS.
bool put_march_depth(uint base, inout uint m, float z) {
    uint j = 0u;
    while (j < m && march_depths[base + j] < z) ++j;
    bool taken = (j < m && march_depths[base + j] - z < MARCH_MERGE)
        || (j > 0u && z - march_depths[base + j - 1u] < MARCH_MERGE);
    if (taken) return true;
    if (m == MARCH_DEPTHS) return false;
    for (uint q = m; q > j; --q) march_depths[base + q] = march_depths[base + q - 1u];
    march_depths[base + j] = z;
    m++;
    return true;
}

void put_march_depths(uint o, uint leaves) {
    uint base = o * MARCH_DEPTHS;
    uint m = 0u;
    bool fits = true;
    for (uint i = 0u; i < leaves && fits; ++i) {
        uint node = frontier[i];
        if (node / FIT_NODES != o) continue;
        PlaneNode n = nodes[node];
        uint layers = uint(n.m1.w);
        float step = (n.m2.w - n.m2.z) / float(max(layers, 1u));
        for (uint k = 0u; k <= layers && fits; ++k) {
            fits = put_march_depth(base, m, k < layers ? n.m2.z + (float(k) + 0.5) * step : n.m2.w);
        }
    }
    PlaneNode root = nodes[o * FIT_NODES];
    bool in_one_plane = dot(objects[o].plane.xyz, objects[o].plane.xyz) > 0.5;
    if (fits && m > 0u && m < AUTO_MARCH_SAMPLES && !in_one_plane) {
        for (uint k = 1u; k <= AUTO_MARCH_SAMPLES; ++k) {
            put_march_depth(base, m, mix(root.m2.z, root.m2.w, float(k) / float(AUTO_MARCH_SAMPLES)));
        }
    }
    if (!fits) {
        for (uint k = 0u; k < MARCH_DEPTHS; ++k) {
            march_depths[base + k] = mix(root.m2.z, root.m2.w, float(k + 1u) / float(MARCH_DEPTHS));
        }
        m = MARCH_DEPTHS;
    }
    march_counts[o] = m;
}

void main() {
    if (gl_LocalInvocationIndex != 0u) return;
    uint budget = min(pc.indices.y, MAX_PLANE_BUDGET);
    float tolerance = uintBitsToFloat(pc.indices.z);
    uint levels = fit_levels();
    uint count = 0u;
    uint planes = 0u;
    for (uint o = 0u; o < frame.counts.y; ++o) {
        // Beams listed (z, w) are counted anew by the beam lists; none without them.
        plane_stats[o] = uvec4(0u);
        uint root = o * FIT_NODES;
        if (nodes[root].m0.x > 0.0) {
            put(count++, root, levels, tolerance);
            planes++;
        }
    }
    // Every object with surface keeps its root, whatever the budget. While a leaf is over
    // the tolerance, the one whose step is worth most and fits the budget is split or
    // sliced into one more layer across v_r (step_cost).
    for (uint step = 0u; step < 4u * MAX_PLANE_BUDGET; ++step) {
        int best = -1;
        float most = 0.0;
        for (uint i = 0u; i < count; ++i) {
            float e = frontier_error[i];
            if (e <= most || planes + frontier_cost[i] > budget) continue;
            most = e;
            best = int(i);
        }
        if (best < 0) break;
        uint node = frontier[best];
        PlaneNode n = nodes[node];
        float after;
        bool slice;
        uint cost = step_cost(node, levels, after, slice);
        planes += cost;
        if (slice) {
            uint layers = uint(n.m1.w);
            nodes[node].m1.w = float(layers == 0u ? 2u : layers + 1u);
            nodes[node].fit.w = after;
            float next;
            uint next_cost = step_cost(node, levels, next, slice);
            frontier_cost[best] = next_cost;
            frontier_error[best] = priority(node, next_cost, next, tolerance);
            continue;
        }
        nodes[node].state.x = NODE_SPLIT;
        count--;
        if (uint(best) != count) {
            frontier[best] = frontier[count];
            frontier_error[best] = frontier_error[count];
            frontier_cost[best] = frontier_cost[count];
        }
        for (uint c = 0u; c < 4u; ++c) {
            uint k = child(node, c);
            if (nodes[k].m0.x > 0.0) put(count++, k, levels, tolerance);
        }
    }
    for (uint i = 0u; i < count; ++i) {
        uint node = frontier[i];
        uint o = node / FIT_NODES;
        nodes[node].state.x = NODE_LEAF;
        fitted_leaves[i] = node;
        plane_stats[o].x += max(uint(nodes[node].m1.w), 1u);
        plane_stats[o].y = max(plane_stats[o].y, floatBitsToUint(nodes[node].fit.w));
    }
    for (uint o = 0u; o < frame.counts.y; ++o) put_march_depths(o, count);
    list_dispatch = uvec4(count, FIT_LIST_CHUNKS, 1u, 0u);
    key_draw = uvec4(6u * count, 1u, 0u, 0u);
}
#endif

#ifdef FIT_RESET
void main() {
    if (gl_GlobalInvocationID.x != 0u) return;
    for (uint o = 0u; o < frame.counts.y; ++o) plane_stats[o].zw = uvec2(0u);
    light_bounds[0] = uvec4(0xffffffffu);
    light_bounds[1] = uvec4(0u);
}
#endif

#ifdef FIT_DRAWS
void main() {
    uint o = gl_GlobalInvocationID.x;
    if (o >= frame.counts.y) return;
    uint capacity = pc.indices.w;
    // fitted_beams.comp counted the two sides of the list in z and w.
    uint whole = plane_stats[o].z, clipped = plane_stats[o].w;
    uint kept_whole = min(whole, capacity);
    uint kept_clipped = min(clipped, capacity);
    fitted_draws[o] = uvec4(3u * kept_whole, 1u, 0u, 0u);
    fitted_draws[MAX_OBJECTS + o] = uvec4(3u * kept_clipped, 1u, 0u, 0u);
    plane_stats[o].zw = uvec2(whole + clipped, whole + clipped - kept_whole - kept_clipped);
}
#endif
