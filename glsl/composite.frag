#version 450
// Composite, step 3 (paper eq. 4, `eq4` in common.glsl): each texel of object
// pc.indices.x's surface shaded into its shaded map, I_o = I_c * I_d + I_a. The camera
// pass evaluates the same eq. 4 where the eye sees an object, from the diffuse and
// caustic maps; this pass writes it per texel when the shaded maps are read (`--dump`,
// the tests).
#include "common.glsl"

layout(location = 0) out vec4 shaded;

void main() {
    uint o = pc.indices.x;
    ivec2 texel = ivec2(gl_FragCoord.xy);
#ifdef FLOOR
    // The floor: the two maps read, the shaded map written.
    vec4 d = texelFetch(diffuse_maps[o], texel, 0);
    float ic = texelFetch(caustic_maps[o], texel, 0).r;
    shaded = vec4(ic * d.rgb, 1.0);
    return;
#endif
    shaded = vec4(shaded_texel(o, texel), 1.0);
}
