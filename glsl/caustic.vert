#version 450
// Caustic map, step 2: the intersection triangle of one water triangle's illumination
// volume with reference plane k (pc.indices.y). Vertex 3t+i is corner i of water
// triangle t; every corner computes the whole triangle so that all three agree on
// whether it exists and on its area A_d.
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
    ObjectFrame f = objects[pc.indices.x];
    uint tri = uint(gl_VertexIndex) / 3u;
    uint corner = uint(gl_VertexIndex) % 3u;
    vec3 L = frame.light.xyz;
    float inv_eta = 1.0 / frame.water.x;
    vec3 v = f.v.xyz;
    float plane = f.v.w + plane_depth(pc.indices.y, planes()) * f.extent.z;

    vec3 p[3];
    vec3 q[3];
    vec3 t[3];
    float s[3];
    bool ok = true;
    for (int i = 0; i < 3; ++i) {
        uint vi = water_indices[3u * tri + uint(i)];
        p[i] = water_vertices[2u * vi].xyz;
        t[i] = refract(L, water_vertices[2u * vi + 1u].xyz, inv_eta);
        float d = dot(t[i], v);
        ok = ok && abs(d) > 1e-6;
        s[i] = (plane - dot(p[i], v)) / (abs(d) > 1e-6 ? d : 1.0);
        // The plane must lie below the water along the ray.
        ok = ok && s[i] >= 0.0;
        q[i] = p[i] + s[i] * t[i];
    }
    vec3 w = cross(p[1] - p[0], p[2] - p[0]);
    float area_w = 0.5 * length(w);
    float area_d = 0.5 * abs(dot(cross(q[1] - q[0], q[2] - q[0]), v));
    // Beams folded past a focus keep |A_d| (no culling).
    float texel_area = f.extent.x * f.extent.y / float(frame.counts.w * frame.counts.w);
    ok = ok && area_w > 0.0;
    if (!ok) {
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
    // Skip beams whose triangle lands only on tiles where slab k has no surface, with a
    // texel to spare (all corners agree: each tests the same triangle).
    vec2 t0 = to_texture(f, q[0]).xy, t1 = to_texture(f, q[1]).xy, t2 = to_texture(f, q[2]).xy;
    float margin = 1.0 / float(frame.counts.w);
    ivec2 lo = ivec2(floor((min(min(t0, t1), t2) - margin) * float(SLAB_TILES)));
    ivec2 hi = ivec2(floor((max(max(t0, t1), t2) + margin) * float(SLAB_TILES)));
    lo = max(lo, ivec2(0));
    hi = min(hi, ivec2(SLAB_TILES - 1u));
    // Large triangles are kept without looking (the loop would cost more than it saves).
    bool lands = any(greaterThan(hi - lo, ivec2(3)));
    for (int y = lo.y; y <= hi.y && !lands; ++y) {
        for (int x = lo.x; x <= hi.x && !lands; ++x) {
            uint word = slab_tiles[slab_tile_word(pc.indices.x, uvec2(x, y), pc.indices.y)];
            lands = (word & (1u << (pc.indices.y % 32u))) != 0u;
        }
    }
    if (!lands) {
        gl_Position = NOWHERE;
        return;
    }
    gl_Position = vec4(2.0 * tex - 1.0, 1.0, 1.0);
}
