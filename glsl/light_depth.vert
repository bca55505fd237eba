#version 450
// Light visibility: an object seen orthographically along the light, into the depth map
// of light frame pc.indices.y (0: the sun's in air, 1: t_mean's under the water).
#include "common.glsl"

layout(location = 0) in vec3 position;
layout(location = 0) out float height;

void main() {
    vec3 t = pc.indices.y == 0u ? to_light(frame.sun, position) : to_light(frame.under_water, position);
    height = position.y;
    gl_Position = vec4(2.0 * t.xy - 1.0, t.z, 1.0);
}
