#version 450
// Camera pass: the water mesh seen from the eye, for its wireframe overlay (the surface
// the refraction sees is met per pixel, `water_surface.comp`).
#include "common.glsl"

layout(location = 0) in vec4 position;
layout(location = 1) in vec4 normal;
layout(location = 0) out vec3 world;
layout(location = 1) out vec3 world_normal;

void main() {
    world = position.xyz;
    world_normal = normal.xyz;
    gl_Position = frame.view_proj * vec4(position.xyz, 1.0);
}
