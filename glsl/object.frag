#version 450
// Diffuse map: albedo in rgb, the cosine max(0, n . -t_mean) in alpha, so that
// eq. 4 can form both I_d = albedo * cos and the ambient term albedo * I_a.
// With stencil export, the texel's slab index goes to stencil for the caustic pass.
#ifdef STENCIL_EXPORT
#extension GL_ARB_shader_stencil_export : require
#endif
#include "common.glsl"

layout(location = 0) in vec3 world;
layout(location = 1) in vec3 world_normal;
layout(location = 0) out vec4 diffuse;

void main() {
    // Above the highest wave an object is only ever seen directly, never through water
    // (within WATER_CONTACT of it, only through water).
    if (world.y > frame.deep.w + WATER_CONTACT) discard;
    ObjectFrame f = objects[pc.indices.x];
    vec3 n = normalize(world_normal);
    float c = max(0.0, dot(n, -frame.t_mean.xyz));
    diffuse = vec4(albedo_at(f, world, n), c);
#ifdef STENCIL_EXPORT
    gl_FragStencilRefARB = int(slab_of(gl_FragCoord.z, planes()));
#endif
}
