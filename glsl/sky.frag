#version 450
// Camera pass: the sky, where the eye sees nothing else (drawn last, at the far plane,
// kept where the depth buffer is still clear).
#include "common.glsl"

layout(location = 0) out vec4 colour;

void main() {
    vec2 ndc = 2.0 * gl_FragCoord.xy / frame.reflection.zw - 1.0;
    vec4 near = frame.inverse_view_proj * vec4(ndc, 0.0, 1.0);
    vec4 far = frame.inverse_view_proj * vec4(ndc, 1.0, 1.0);
    vec3 d = normalize(far.xyz / far.w - near.xyz / near.w);
    colour = vec4(tone_map(sky_radiance(d)), 1.0);
}
