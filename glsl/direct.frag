#version 450
// Camera pass: sunlit diffuse shading above the water. Below the lowest the water can
// reach, the surface is seen only through the water (the water pass draws it); so is a
// surface within 0.1 mm above it, which would otherwise fight the water surface for the
// same depth where the two lie in one plane (a plate at the level of flat water):
// direct.vert clips both away. With shadows on, the sun lights it only where its depth
// map along L shows it first.
//
// MIRRORED (the reflection pass): the same surfaces, drawn in the mirror view, keep
// their linear radiance and their mirror image's distance from the eye, which the
// water's reflected rays march against (water.frag).
#include "common.glsl"

layout(location = 0) in vec3 world;
layout(location = 1) in vec3 world_normal;
layout(location = 0) out vec4 colour;

void main() {
#ifdef MIRRORED
    // Seen from the eye's mirror image: the side the water's reflected rays meet.
    vec3 viewer = vec3(frame.eye.x, -frame.eye.y, frame.eye.z);
#else
    vec3 viewer = frame.eye.xyz;
#endif
    // The side facing the viewer is the one lit or not (a plane seen from below).
    vec3 n = normalize(world_normal);
    if (dot(n, world - viewer) > 0.0) n = -n;
    vec3 radiance = shade_in_air(objects[pc.indices.x], world, n);
#ifdef MIRRORED
    colour = vec4(radiance, length(vec3(world.x, -world.y, world.z) - frame.eye.xyz));
#else
    colour = vec4(tone_map(radiance), 1.0);
#endif
}
