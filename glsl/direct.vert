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
#ifdef MIRRORED
    gl_Position = frame.mirror_view_proj * vec4(position, 1.0);
#else
    gl_Position = frame.view_proj * vec4(position, 1.0);
#endif
}
