#version 450
// Fitted planes, the leaf keys of object pc.indices.x: vertex 6j+i is corner i of the
// two triangles over the texels of the frame's leaf j (fitted_leaves), or nothing where
// that leaf is another object's.
#define FITTED_PLANES
#include "common.glsl"

layout(location = 0) flat out uint slot;

void main() {
    slot = uint(gl_VertexIndex) / 6u;
    uint node = fitted_leaves[slot];
    gl_Position = NOWHERE;
    if (node / FIT_NODES != pc.indices.x) return;
    const uvec2 CORNERS[6] =
        uvec2[](uvec2(0, 0), uvec2(1, 0), uvec2(1, 1), uvec2(0, 0), uvec2(1, 1), uvec2(0, 1));
    uvec2 c = CORNERS[uint(gl_VertexIndex) % 6u];
    ivec4 r = rect_of(nodes[node]);
    vec2 texel = vec2(c.x == 0u ? r.x : r.z, c.y == 0u ? r.y : r.w);
    gl_Position = vec4(2.0 * texel / float(frame.counts.w) - 1.0, 0.5, 1.0);
}
