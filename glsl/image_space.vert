#version 450
// Image-space caustic mapping (Shah et al., Wallace), drawing step: water triangle j
// (vertex 3j+i is its corner i) drawn at the points where its three vertices' refracted
// light rays first meet object o's surface (image_space_hits.comp), with paper eq. 3 at
// the corners taken on the surface: I_c,i = Phi / A_i e^{-K s_i}, A_i the hit triangle's
// area across ray i (see caustic_corner), and the same one-texel splat below a texel as
// caustic.vert. Every corner computes the whole triangle so that all three agree on
// A_d. A triangle with a vertex
// whose ray met no surface draws nothing. pc.indices: (object, water vertices, -, first
// object of the batch the hit buffer holds).
#define IMAGE_SPACE_METHOD
#include "common.glsl"

layout(location = 0) out float intensity;         // I_c (paper eq. 3)
layout(location = 1) out float plane_irradiance;  // Phi exp(-K s) / A_d: flux per plane area

void main() {
    uint o = pc.indices.x;
    uint vertices = pc.indices.y;
    uint slot = o - pc.indices.z;
    ObjectFrame f = objects[o];
    uint tri = uint(gl_VertexIndex) / 3u;
    uint corner = uint(gl_VertexIndex) % 3u;

    vec3 p[3];
    vec3 t[3];
    vec3 q[3];
    float s[3];
    load_beam(tri, p, t);
    bool ok = true;
    for (int i = 0; i < 3; ++i) {
        vec4 h = hits[slot * vertices + water_indices[3u * tri + uint(i)]].point;
        q[i] = h.xyz;
        s[i] = h.w;
        ok = ok && h.w >= 0.0;
    }
    // The surface's normal where this corner's ray meets it (a beam under a texel has
    // its corners within that texel).
    vec3 n = hits[slot * vertices + water_indices[3u * tri + corner]].normal.xyz;
    vec2 tex;
    if (!ok || !caustic_corner(f, t, beam_flux(tri), q, s, corner, true, n, tex, intensity, plane_irradiance)) {
        gl_Position = NOWHERE;
        intensity = 0.0;
        plane_irradiance = 0.0;
        return;
    }
    // Depth 1 is the depth texture's "no surface": the depth test (!=) rejects those texels.
    gl_Position = vec4(2.0 * tex - 1.0, 1.0, 1.0);
}
