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

    shaded = vec4(shaded_texel(o, texel), 1.0);
}
