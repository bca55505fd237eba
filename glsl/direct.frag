#version 450
// Camera pass: sunlit diffuse shading above the water. Below the lowest the water can
// reach, the surface is seen only through the water (the water pass draws it); so is a
// surface within 0.1 mm above it, which would otherwise fight the water surface for the
// same depth where the two lie in one plane (a plate at the level of flat water). With
// shadows on, the sun lights it only where its depth map along L shows it first.
#include "common.glsl"

layout(location = 0) in vec3 world;
layout(location = 1) in vec3 world_normal;
layout(location = 0) out vec4 colour;

void main() {
    if (world.y < frame.water.w + WATER_CONTACT) discard;
    ObjectFrame f = objects[pc.indices.x];
    vec3 n = normalize(world_normal);
    vec3 albedo = albedo_at(f, world, n);
    float sun = max(0.0, dot(n, -frame.light.xyz));
    if (shadows_on() && sun > 0.0) sun *= light_reaches(SUN, world, sun);
    float lit = sun + frame.t_mean.w;
    colour = vec4(tone_map(albedo * lit * frame.light.w), 1.0);
}
