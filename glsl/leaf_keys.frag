#version 450
// Fitted planes, the leaf keys: each texel of a leaf's rect that holds surface takes the
// key of the leaf and of the layer whose slab holds its depth (one layer for a fitted
// plane); a texel without surface keeps the clear value, which no beam's key matches.
#define FITTED_PLANES
#include "common.glsl"

layout(location = 0) flat in uint slot;

void main() {
    PlaneNode n = nodes[fitted_leaves[slot]];
    float d = texelFetch(depth_textures[pc.indices.x], ivec2(gl_FragCoord.xy), 0).r;
    if (!(d < 1.0)) discard;
    uint layers = uint(n.m1.w);
    uint layer = 0u;
    // The slab that holds d, as layer_plane bounds them (open at both ends).
    for (uint k = 0u; k + 1u < layers; ++k) {
        vec3 normal;
        float depth;
        vec2 range;
        layer_plane(objects[pc.indices.x], n, k, layers, normal, depth, range);
        if (d < range.y) break;
        layer = k + 1u;
    }
    gl_FragDepth = leaf_key(slot, layer);
}
