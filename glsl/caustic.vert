#version 450
// Caustic map, third step: the intersection triangle of one listed beam with reference
// plane k (pc.indices.y), with paper eq. 3 at its corners (`caustic_corner` in
// common.glsl, shared with image-space caustic mapping). Vertex 3j+i is corner i of the
// j-th triangle on plane k's list; every corner computes the whole triangle so that all
// three agree on its area A_d.
//
// An intersection triangle smaller than a texel (near a focus) would be rasterised
// hit-or-miss, and one below the rasteriser's sub-pixel precision not at all: its flux
// would vanish. Such a beam is drawn instead as a small triangle that covers exactly
// one sample, the texel centre nearest its centroid, carrying the beam's whole flux.
#include "common.glsl"

layout(location = 0) out float intensity;         // I_c (paper eq. 3)
layout(location = 1) out float plane_irradiance;  // Phi exp(-K s) / A_d: flux per plane area

// A triangle outside the clip volume: no fragments.
const vec4 NOWHERE = vec4(2.0, 2.0, 0.5, 1.0);

void main() {
    uint o = pc.indices.x;
    uint k = pc.indices.y;
    ObjectFrame f = objects[o];
    uint tri = beam_lists[beam_list_start(o, k, pc.indices.z, pc.indices.w) + uint(gl_VertexIndex) / 3u];
    uint corner = uint(gl_VertexIndex) % 3u;

    vec3 p[3];
    vec3 t[3];
    vec3 q[3];
    float s[3];
    load_beam(tri, p, t);
    bool ok = meet_plane(p, t, f.v.xyz, f.v.w + plane_depth(k, planes()) * f.extent.z, q, s);
    vec2 tex;
    if (!ok || !caustic_corner(f, p, t, beam_sunlit(tri), q, s, corner, false, f.v.xyz, tex, intensity, plane_irradiance)) {
        gl_Position = NOWHERE;
        intensity = 0.0;
        plane_irradiance = 0.0;
        return;
    }
    // Depth 1 is the depth texture's "no surface": the depth test (!=) rejects those texels.
    gl_Position = vec4(2.0 * tex - 1.0, 1.0, 1.0);
}
