#version 450
// Camera pass: geometry above the water, drawn directly from the eye (MIRRORED: in the
// mirror view, the reflection pass).
#include "common.glsl"

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 0) out vec3 world;
layout(location = 1) out vec3 world_normal;

void main() {
    world = position;
    world_normal = normal;
    // Below the lowest the water can reach (and within WATER_CONTACT above it), the
    // surface is seen only through the water: clipped here rather than discarded per
    // fragment, so that the pool's floor and walls under the water cost no fragments
    // (camera pass 71-76 -> 57-61 ms, bench -n 5).
    gl_ClipDistance[0] = position.y - (frame.water.w + WATER_CONTACT);
#ifdef MIRRORED
    gl_Position = frame.mirror_view_proj * vec4(position, 1.0);
#else
    gl_Position = frame.view_proj * vec4(position, 1.0);
#endif
}
