#version 450
// Object textures, step 1: the object seen orthographically along its refracted viewing
// ray v_r, into its depth texture and diffuse map. With COVERAGE only its position:
// the composite shades the texels the object covers.
#include "common.glsl"

layout(location = 0) in vec3 position;
#ifndef COVERAGE
layout(location = 1) in vec3 normal;
layout(location = 0) out vec3 world;
layout(location = 1) out vec3 world_normal;
#endif

void main() {
    ObjectFrame f = objects[pc.indices.x];
    vec3 t = to_texture(f, position);
#ifndef COVERAGE
    world = position;
    world_normal = normal;
#endif
    gl_Position = vec4(2.0 * t.xy - 1.0, t.z, 1.0);
}
