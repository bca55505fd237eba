#version 450
// Caustic map, third step: the intersection triangle of one listed beam with reference
// plane k (pc.indices.y), with paper eq. 3 at its corners (`caustic_corner` in
// common.glsl, shared with image-space caustic mapping). Vertex 3j+i is corner i of the
// j-th triangle on plane k's list; every corner computes the whole triangle so that all
// three agree on its area A_d. With CLIPPED_BEAMS it draws the list's clipped side: the
// beams the plane meets partly above the water, clipped there (clipped_list_entry).
//
// An intersection triangle smaller than a texel (near a focus) would be rasterised
// hit-or-miss, and one below the rasteriser's sub-pixel precision not at all: its flux
// would vanish. Such a beam is drawn instead as a small triangle that covers exactly
// one sample, the texel centre nearest its centroid, carrying the beam's whole flux.
//
// With FITTED_PLANES the plane is the listed beam's leaf of the object's quadtree of
// fitted planes (fitted.rs), one draw per object: the receiver is that plane, tilted as
// the surface is, and eq. 3 takes the cross-section on it (`caustic_corner` on a
// surface, or a plane across v_r for a sliced leaf's layer), at the depth of its leaf
// key, which the depth test == keeps to the leaf's texels (in the layer's slab).
#ifndef FITTED_PLANES
#define PLANES_METHOD
#endif
#include "common.glsl"

layout(location = 0) out float intensity;         // I_c (paper eq. 3)
layout(location = 1) out float plane_irradiance;  // Phi exp(-K s) / A_d: flux per plane area

// The corners of the intersection triangle's part below the water (s >= 0), in order,
// each with its texel position, I_c and plane irradiance: the corners the rays meet
// below the water, and where its edges cross s = 0. `ic` and `irr` come without
// absorption: along a cut edge they are interpolated, as the rasteriser interpolates
// them inside the triangle, and each output corner is then absorbed along its own s
// (none at a cut), so that e^{-K s} of a corner above the water (s < 0, a gain) never
// enters. Returns how many there are (3 or 4).
uint clip_at_water(float s[3], vec2 tex[3], float ic[3], float irr[3], out vec2 ctex[4],
                   out float cic[4], out float cirr[4]) {
    uint n = 0u;
    for (int i = 0; i < 3; ++i) {
        int j = (i + 1) % 3;
        if (s[i] >= 0.0 && n < 4u) {
            float absorbed = exp(-frame.water.y * s[i]);
            ctex[n] = tex[i];
            cic[n] = ic[i] * absorbed;
            cirr[n] = irr[i] * absorbed;
            n++;
        }
        if ((s[i] >= 0.0) != (s[j] >= 0.0) && n < 4u) {
            float u = s[i] / (s[i] - s[j]);
            ctex[n] = mix(tex[i], tex[j], u);
            cic[n] = mix(ic[i], ic[j], u);
            cirr[n] = mix(irr[i], irr[j], u);
            n++;
        }
    }
    return n;
}

// Paper eq. 3 at corner `corner` of the intersection triangle q of a beam (edge rays t,
// flux) that the plane meets partly above the water: eq. 3 at all three corners
// without absorption (s = 0), then the part below, absorbed corner by corner; the listed
// entry `entry` is the first triangle of its fan (0, 1, 2), or with CLIPPED_HALF the second
// (0, 2, 3). A beam under a texel there (its one-texel splat) is left out: it lights the
// plane right at the water, where no surface lies below the water.
bool partly_above_water(ObjectFrame f, vec3 t[3], float flux, vec3 q[3], float s[3], uint corner,
                        bool on_surface, vec3 normal, uint entry, out vec2 tex) {
    tex = vec2(0.0);
    if (area_across(q, f.v.xyz) < texel_area(f)) return false;
    const float AT_WATER[3] = float[](0.0, 0.0, 0.0);
    vec2 tx[3];
    float ic[3];
    float irr[3];
    for (uint i = 0u; i < 3u; ++i) {
        if (!caustic_corner(f, t, flux, q, AT_WATER, i, on_surface, normal, tx[i], ic[i], irr[i])) return false;
    }
    vec2 ctex[4];
    float cic[4];
    float cirr[4];
    uint n = clip_at_water(s, tx, ic, irr, ctex, cic, cirr);
    uint second = (entry & CLIPPED_HALF) != 0u ? 1u : 0u;
    if (second == 1u && n < 4u) return false;
    uint c = corner == 0u ? 0u : corner + second;
    tex = ctex[c];
    intensity = cic[c];
    plane_irradiance = cirr[c];
    return true;
}

void main() {
    uint o = pc.indices.x;
    ObjectFrame f = objects[o];
    // The receiving plane dot(x, normal) = depth.
    vec3 normal;
    float depth;
#ifdef FITTED_PLANES
    uint i = uint(gl_VertexIndex) / 3u;
#ifdef CLIPPED_BEAMS
    uvec2 listed = fitted_beams[fitted_list_side(o, true, pc.indices.w) + i];
#else
    uvec2 listed = fitted_beams[fitted_list_side(o, false, pc.indices.w) + i];
#endif
    uint entry = listed.x;
    uint slot = listed.y & 0xffffu & ~LEAF_ON_SURFACE, layer = listed.y >> 16;
    float key = leaf_key(slot, layer);
    // A fitted plane lies on the surface; a sliced leaf's planes lie across v_r.
    bool ON_SURFACE = (listed.y & LEAF_ON_SURFACE) != 0u;
    vec4 plane = leaf_planes[slot * FIT_MAX_LAYERS + layer];
    normal = plane.xyz;
    depth = plane.w;
#else
    uint k = pc.indices.y;
    uint i = uint(gl_VertexIndex) / 3u;
#ifdef CLIPPED_BEAMS
    uint entry = beam_lists[clipped_list_entry(o, k, pc.indices.z, pc.indices.w, i)];
#else
    uint entry = beam_lists[beam_list_start(o, k, pc.indices.z, pc.indices.w) + i];
#endif
    normal = f.v.xyz;
    depth = f.v.w + plane_depth(k, planes()) * f.extent.z;
    const bool ON_SURFACE = false;
#endif
    uint tri = entry & ~CLIPPED_HALF;
    uint corner = uint(gl_VertexIndex) % 3u;

    vec3 p[3];
    vec3 t[3];
    vec3 q[3];
    float s[3];
    load_beam(tri, p, t);
    float flux = beam_flux(tri);
    bool ok = meet_plane(p, t, normal, depth, q, s);
    gl_Position = NOWHERE;
    intensity = 0.0;
    plane_irradiance = 0.0;
    if (!ok) return;
    vec2 tex;
#ifdef CLIPPED_BEAMS
    if (!partly_above_water(f, t, flux, q, s, corner, ON_SURFACE, normal, entry, tex)) return;
#else
    if (!caustic_corner(f, t, flux, q, s, corner, ON_SURFACE, normal, tex, intensity, plane_irradiance)) return;
#endif
#ifdef FITTED_PLANES
    gl_Position = vec4(2.0 * tex - 1.0, key, 1.0);
#else
    // Depth 1 is the depth texture's "no surface": the depth test (!=) rejects those texels.
    gl_Position = vec4(2.0 * tex - 1.0, 1.0, 1.0);
#endif
}
