#version 450
// Light visibility: the share of each water triangle the sun reaches. The crests' share
// of its corners (Surface::sunlit) times the share of S^2 points, the centroids of its
// equal sub-triangles (each side cut in S, at least SUN_SAMPLES_PER_SIDE and one per
// texel of the map), that the sun's depth map shows lit (one texel each: the points
// themselves filter the edge): the pool's rim, its deck and objects above the water
// shadow the water.
#define WRITES_WATER_SUNLIT
#include "common.glsl"

layout(local_size_x = 256) in;

float lit_at(vec3 p[3], vec2 uv, float tolerance) {
    vec3 x = p[0] + uv.x * (p[1] - p[0]) + uv.y * (p[2] - p[0]);
    return light_reaches_point(SUN, x, tolerance) ? 1.0 : 0.0;
}

void main() {
    uint tri = gl_GlobalInvocationID.x;
    if (tri >= frame.counts.z) return;
    float crest = crest_sunlit(tri);
    if (!(crest > 0.0)) {
        water_sunlit[tri] = 0.0;
        return;
    }
    vec3 p[3];
    for (int i = 0; i < 3; ++i) p[i] = water_vertices[2u * water_indices[3u * tri + uint(i)]].xyz;
    // The water itself is not in the map: the tolerance only absorbs the depth map's
    // rounding where the water touches a wall.
    vec3 w = cross(p[1] - p[0], p[2] - p[0]);
    float tolerance = light_tolerance(SUN, abs(dot(normalize(w), frame.light.xyz)));
    // At least one point per texel of the map along each side: a coarse water grid's
    // large triangles see the rim's shadow as finely as a fine grid's.
    float texel = min(frame.sun.extent.x, frame.sun.extent.y) / frame.sun.extent.w;
    float side = max(max(length(p[1] - p[0]), length(p[2] - p[1])), length(p[0] - p[2]));
    uint S = clamp(uint(ceil(side / texel)), SUN_SAMPLES_PER_SIDE, 1024u);
    float lit = 0.0;
    for (uint i = 0u; i < S; ++i) {
        for (uint j = 0u; i + j < S; ++j) {
            // The sub-triangle pointing like the triangle, and the one turned against it.
            lit += lit_at(p, (vec2(i, j) + 1.0 / 3.0) / float(S), tolerance);
            if (i + j + 1u < S) lit += lit_at(p, (vec2(i, j) + 2.0 / 3.0) / float(S), tolerance);
        }
    }
    water_sunlit[tri] = crest * lit / float(S * S);
}
