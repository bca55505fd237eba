#version 450
// Object textures, step 1: the object seen orthographically along its refracted viewing
// ray v_r, into its depth texture and diffuse map.
#include "common.glsl"

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(location = 0) out vec3 world;
layout(location = 1) out vec3 world_normal;

void main() {
    ObjectFrame f = objects[pc.indices.x];
    vec3 t = to_texture(f, position);
    world = position;
    world_normal = normal;
    gl_Position = vec4(2.0 * t.xy - 1.0, t.z, 1.0);
}
