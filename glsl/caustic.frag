#version 450
// Caustic map: additive blending of every accepted fragment. A fragment is accepted
// where the depth texture's value lies in plane k's slab: with SLAB_DISCARD by reading
// the depth texture here, otherwise by the stencil test before this shader runs. With
// shadows on, only the share of the texel the refracted sun reaches takes the beam in
// (its visibility map). With FITTED_PLANES, a fragment is accepted where its texel
// belongs to the fragment's leaf plane and holds surface (in its slab, for a layer).
#include "common.glsl"

#if !defined(SLAB_DISCARD) && !defined(FITTED_PLANES)
layout(early_fragment_tests) in;
#endif

layout(location = 0) in float intensity;
layout(location = 1) in float plane_irradiance;
#ifdef FITTED_PLANES
layout(location = 2) flat in ivec4 leaf_rect;
layout(location = 3) flat in vec2 leaf_depths;
#endif
layout(location = 0) out vec2 caustic;

void main() {
#ifdef FITTED_PLANES
    // Each texel belongs to the one leaf whose rect holds it; the render pass has no depth
    // attachment, so texels without surface are left out here.
    ivec2 texel = ivec2(gl_FragCoord.xy);
    if (any(lessThan(texel, leaf_rect.xy)) || any(greaterThanEqual(texel, leaf_rect.zw))) discard;
    float d = texelFetch(depth_textures[pc.indices.x], texel, 0).r;
    if (!(d < 1.0) || d < leaf_depths.x || d >= leaf_depths.y) discard;
#elif defined(SLAB_DISCARD)
    float d = texelFetch(depth_textures[pc.indices.x], ivec2(gl_FragCoord.xy), 0).r;
    if (slab_of(d, planes()) != pc.indices.y) discard;
#endif
    float visible = shadows_on() ? visibility_at(pc.indices.x, ivec2(gl_FragCoord.xy)) : 1.0;
    caustic = visible * vec2(intensity, plane_irradiance);
}
