#version 450
// Composite, step 3 (paper eq. 4): I_o = I_c * I_d + I_a, with I_d = albedo * cos and
// I_a = albedo * ambient, in units of E0.
#include "common.glsl"

layout(location = 0) out vec4 shaded;

void main() {
    uint o = pc.indices.x;
    ivec2 texel = ivec2(gl_FragCoord.xy);
    vec4 d = texelFetch(diffuse_maps[o], texel, 0);
    float ic = texelFetch(caustic_maps[o], texel, 0).r;
    vec3 i_d = d.rgb * d.a;
    vec3 i_a = d.rgb * frame.t_mean.w * frame.light.w;
    shaded = vec4(ic * i_d + i_a, 1.0);
}
