#version 450
// Debug view: one object texture of object pc.indices.x over the whole frame, square,
// centred. pc.indices.y picks the map: 0 depth texture, 1 diffuse map I_d = rgb * a,
// 2 caustic map I_c (tone-mapped with the frame's fixed exposure), 3 shaded map (eq. 4
// at the nearest texel, tone-mapped). pc.indices.zw: the frame's width and height in
// pixels.
#include "common.glsl"

layout(location = 0) out vec4 colour;

void main() {
    uint o = pc.indices.x;
    vec2 size = vec2(pc.indices.zw);
    float side = min(size.x, size.y);
    vec2 uv = (gl_FragCoord.xy - 0.5 * (size - side)) / side;
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThanEqual(uv, vec2(1.0)))) {
        colour = vec4(0.05, 0.05, 0.05, 1.0);
        return;
    }
    vec3 c;
    switch (pc.indices.y) {
    case 0u:
        c = vec3(texture(depth_textures[o], uv).r);
        break;
    case 1u: {
        vec4 d = texture(diffuse_maps[o], uv);
        c = d.rgb * d.a;
        break;
    }
    case 2u:
        c = tone_map(vec3(texture(caustic_maps[o], uv).r));
        break;
    default:
        c = tone_map(shaded_texel(o, ivec2(uv * float(frame.counts.w))));
        break;
    }
    colour = vec4(c, 1.0);
}
