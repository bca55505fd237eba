#version 450
// Caustic map: additive blending of every accepted fragment. A fragment is accepted
// where the depth texture's value lies in plane k's slab: with SLAB_DISCARD by reading
// the depth texture here, otherwise by the stencil test before this shader runs. With
// shadows on, only the share of the texel the refracted sun reaches takes the beam in
// (its visibility map). With FITTED_PLANES, a fragment is accepted where its texel
// belongs to the fragment's leaf plane and holds surface (in its slab, for a layer):
// the depth test == against the texels' leaf keys, before this shader runs.
#include "common.glsl"

#ifndef SLAB_DISCARD
layout(early_fragment_tests) in;
#endif

layout(location = 0) in float intensity;
layout(location = 1) in float plane_irradiance;
layout(location = 0) out vec2 caustic;

void main() {
#if defined(SLAB_DISCARD)
    float d = texelFetch(depth_textures[pc.indices.x], ivec2(gl_FragCoord.xy), 0).r;
    if (slab_of(d, planes()) != pc.indices.y) discard;
#endif
#ifdef FLOOR
    // The floor: the slab test and the blend, without the visibility map.
    float visible = 1.0;
#else
    float visible = shadows_on() ? visibility_at(pc.indices.x, ivec2(gl_FragCoord.xy)) : 1.0;
#endif
    caustic = visible * vec2(intensity, plane_irradiance);
}
