#version 450
// Caustic map, third step: the intersection triangle of one listed beam with reference
// plane k (pc.indices.y), with paper eq. 3 at its corners. Vertex 3j+i is corner i of the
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
    uint tri = beam_lists[beam_list_start(o, k) + uint(gl_VertexIndex) / 3u];
    uint corner = uint(gl_VertexIndex) % 3u;
    vec3 L = frame.light.xyz;
    vec3 v = f.v.xyz;

    vec3 p[3];
    vec3 t[3];
    vec3 q[3];
    float s[3];
    load_beam(tri, p, t);
    bool ok = meet_plane(p, t, v, f.v.w + plane_depth(k, planes()) * f.extent.z, q, s);
    vec3 w = cross(p[1] - p[0], p[2] - p[0]);
    float area_w = 0.5 * length(w);
    // Beams folded past a focus keep |A_d| (no culling).
    float area_d = 0.5 * abs(dot(cross(q[1] - q[0], q[2] - q[0]), v));
    float texel_area = f.extent.x * f.extent.y / float(frame.counts.w * frame.counts.w);
    if (!ok || !(area_w > 0.0)) {
        gl_Position = NOWHERE;
        intensity = 0.0;
        plane_irradiance = 0.0;
        return;
    }
    float cos_w = abs(dot(w / (2.0 * area_w), L));
    float transmit = frame.water.z > 0.5 ? 1.0 - fresnel_reflectance(cos_w, frame.water.x) : 1.0;
    float flux = frame.light.w * area_w * cos_w * transmit;
    vec2 tex;
    if (area_d >= texel_area) {
        float absorbed = exp(-frame.water.y * s[corner]);
        plane_irradiance = flux / area_d * absorbed;
        intensity = plane_irradiance / abs(dot(t[corner], v));
        tex = to_texture(f, q[corner]).xy;
    } else {
        float absorbed = exp(-frame.water.y * (s[0] + s[1] + s[2]) / 3.0);
        plane_irradiance = flux / texel_area * absorbed;
        intensity = plane_irradiance / abs(dot(normalize(t[0] + t[1] + t[2]), v));
        // Legs of 1.35 texels around the centre: it is inside, every other centre out.
        const vec2 OFFSETS[3] = vec2[](vec2(-0.45, -0.45), vec2(0.9, -0.45), vec2(-0.45, 0.9));
        float size = float(frame.counts.w);
        vec2 centre = (floor(to_texture(f, (q[0] + q[1] + q[2]) / 3.0).xy * size) + 0.5) / size;
        tex = centre + OFFSETS[corner] / size;
    }
    // Depth 1 is the depth texture's "no surface": the depth test (!=) rejects those texels.
    gl_Position = vec4(2.0 * tex - 1.0, 1.0, 1.0);
}
