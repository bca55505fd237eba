#version 450
// Caustic map, second step: for one water triangle, every reference plane where its
// beam lands on a tile holding that plane's slab. The triangle goes on that plane's
// list, and the list's indirect draw grows by one triangle. One invocation walks the
// planes of one batch (pc.indices.z the first, .w how many the lists hold), so the
// refraction is computed once per beam and batch, not once per plane. The dispatch may
// be two-dimensional (more groups than maxComputeWorkGroupCount[0]).
#define WRITES_BEAM_LISTS
#define PLANES_METHOD
#include "common.glsl"

layout(local_size_x = 64) in;

void main() {
    uint o = pc.indices.x;
    uint tri = gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x
        + gl_GlobalInvocationID.x;
    uint n = planes();
    uint first = pc.indices.z;
    uint capacity = pc.indices.w;
    uint last = min(n, first + capacity);
    if (tri == 0u) {
        // Each list is drawn once; its vertex count was cleared to 0 before this pass.
        for (uint k = first; k < last; ++k) beam_draws[o * MAX_PLANES + k].y = 1u;
    }
    // A beam in a crest's shadow carries nothing (caustic_corner would draw nothing).
    if (tri >= frame.counts.z || !(beam_sunlit(tri) > 0.0)) return;
    ObjectFrame f = objects[o];
    vec3 p[3];
    vec3 t[3];
    load_beam(tri, p, t);
    for (uint k = first; k < last; ++k) {
        vec3 q[3];
        float s[3];
        float depth = f.v.w + plane_depth(k, n) * f.extent.z;
        if (!meet_plane(p, t, f.v.xyz, depth, q, s)) continue;
        uint entries = clipped_triangles(s);
        if (entries == 0u) continue;
        vec2 t0 = to_texture(f, q[0]).xy, t1 = to_texture(f, q[1]).xy, t2 = to_texture(f, q[2]).xy;
        if (!lands_on_slab(o, k, t0, t1, t2)) continue;
        uint slot = atomicAdd(beam_draws[o * MAX_PLANES + k].x, 3u * entries) / 3u;
        uint start = beam_list_start(o, k, first, capacity) + slot;
        beam_lists[start] = tri;
        if (entries == 2u) beam_lists[start + 1u] = tri | CLIPPED_HALF;
    }
}
